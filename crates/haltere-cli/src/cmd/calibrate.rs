//! `haltere calibrate SPEC.toml [SPEC2.toml ...]`: fit numeric vehicle keys to published or
//! measured numbers of the trimmed, linearized vehicle and to recorded flights, and write
//! the calibrated vehicle file.
//! Several files are stages: each starts from the vehicle the one before it calibrated.

use std::path::PathBuf;

use anyhow::{Context, Result, ensure};
use haltere::calibrate::{Calibration, Spec, calibrate_vehicle, vehicle_text};
use haltere::flight::Vehicle;

use crate::output::outln;

/// Arguments of `haltere calibrate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The calibration file: vehicle, [[free]] keys with bounds, [[target]] numbers and
    /// [[record]] flights (a CSV record and a structure file, relative to it). With
    /// several files, each is a stage that starts from the vehicle the one before it
    /// calibrated; all must name the same vehicle.
    #[arg(required = true, num_args = 1..)]
    specs: Vec<PathBuf>,
    /// The `name` of the written vehicle file (default: the calibrated vehicle's own).
    #[arg(long)]
    name: Option<String>,
    /// The `description` of the written vehicle file (default: the calibrated vehicle's own).
    #[arg(long)]
    description: Option<String>,
    /// Write the calibrated vehicle file here (refused if it exists, without --force).
    #[arg(short = 'o', long)]
    output: Option<PathBuf>,
    /// Replace an existing output file.
    #[arg(long)]
    force: bool,
    /// Print the result as JSON instead of tables.
    #[arg(long)]
    json: bool,
}

/// Model evaluations (trim and linearizations at every condition) between progress lines.
const PROGRESS_EVERY: usize = 200;

/// Runs `haltere calibrate`.
pub fn run(args: &Args) -> Result<()> {
    let specs: Vec<Spec> = args
        .specs
        .iter()
        .map(|p| Spec::load(p))
        .collect::<Result<_>>()?;
    let first = &specs[0].vehicle;
    for (i, (s, p)) in specs.iter().zip(&args.specs).enumerate().skip(1) {
        ensure!(
            s.vehicle == *first,
            "stage {} ({}) names vehicle {:?}; a staged calibration continues from stage 1's \
             vehicle {first:?}, so every stage must name it",
            i + 1,
            p.display(),
            s.vehicle
        );
    }
    let command = format!(
        "haltere calibrate {}",
        args.specs
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" ")
    );
    let mut text = vehicle_text(first)?;
    let mut o = String::new();
    let mut results = Vec::new();
    for (i, (spec, path)) in specs.iter().zip(&args.specs).enumerate() {
        let base = Vehicle::from_toml_str(&text, first)
            .with_context(|| format!("the vehicle entering stage {}", i + 1))?;
        eprintln!(
            "stage {} ({}): calibrating {} keys of {} to {} targets and {} records",
            i + 1,
            path.display(),
            spec.free.len(),
            spec.vehicle,
            spec.target.len(),
            spec.record.len()
        );
        // A line every few hundred evaluations (a large calibration makes thousands).
        let shown = std::cell::Cell::new(0);
        let c = calibrate_vehicle(spec, &base, &|n| {
            if n >= shown.get() + PROGRESS_EVERY {
                shown.set(n);
                eprintln!("  {n} model evaluations");
            }
        })?;
        eprintln!("  done: {} model evaluations", c.evaluations);
        text = c.rewrite(&text, &command)?;
        if !args.json {
            if specs.len() > 1 {
                outln!(o, "stage {}: {}", i + 1, path.display());
            }
            table(&mut o, &c);
        }
        results.push(c);
    }
    if args.json {
        if results.len() == 1 {
            outln!(o, "{}", haltere::to_json_pretty(&results[0])?);
        } else {
            outln!(o, "{}", haltere::to_json_pretty(&results)?);
        }
    }
    if let Some(path) = &args.output {
        if let Some(name) = &args.name {
            text = replace_line(&text, "name", name)?;
        }
        if let Some(description) = &args.description {
            text = replace_line(&text, "description", description)?;
        }
        let keys: Vec<&str> = results
            .iter()
            .flat_map(|c| c.parameters.iter().map(|p| p.key.as_str()))
            .collect();
        text = format!(
            "# Calibrated from {first} by `{command}`: {} (each with its fit in a comment above it).\n{text}",
            keys.join(", ")
        );
        Vehicle::from_toml_str(&text, &path.display().to_string())
            .context("the calibrated vehicle file")?;
        haltere::io::write_new_file(path, &text, args.force)?;
        eprintln!("wrote {}", path.display());
    }
    crate::output::print(&o)
}

/// Replaces the top-level `key = "..."` line of a vehicle file (before its first table).
fn replace_line(text: &str, key: &str, value: &str) -> Result<String> {
    let mut done = false;
    let mut in_table = false;
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        in_table |= line.trim_start().starts_with('[');
        let is_key = line
            .split_once('=')
            .is_some_and(|(k, _)| k.trim() == key && !line.trim_start().starts_with('#'));
        if !done && !in_table && is_key {
            out.push_str(&format!("{key} = {value:?}"));
            done = true;
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    ensure!(
        done,
        "the vehicle file has no top-level {key} line to replace with {value:?}"
    );
    Ok(out)
}

/// The tables of one stage: keys, correlations, targets.
fn table(o: &mut String, c: &Calibration) {
    outln!(
        o,
        "{}: cost {:.6} -> {:.6} ({} evaluations); sensitivity rank {} of {}, condition {:.3e}",
        c.vehicle,
        c.cost_start,
        c.cost,
        c.evaluations,
        c.rank,
        c.parameters.len(),
        c.condition
    );
    outln!(
        o,
        "{:<44} {:>13} {:>13} {:>9}  bounds",
        "key",
        "start",
        "calibrated",
        "CR %"
    );
    for p in &c.parameters {
        let note = if !p.identifiable {
            "  UNIDENTIFIABLE: fixed at its start"
        } else if p.at_bound {
            "  at a bound"
        } else {
            ""
        };
        outln!(
            o,
            "{:<44} {:>13.5e} {:>13.5e} {:>9.2}  [{:e}, {:e}]{note}",
            p.key,
            p.start,
            p.value,
            p.cr_percent,
            p.bounds[0],
            p.bounds[1]
        );
    }
    for (a, b, r) in &c.high_correlations {
        outln!(o, "correlated: {a} and {b}, {r:+.3}");
    }
    if !c.residuals.is_empty() {
        outln!(
            o,
            "{:<24} {:>13} {:>13} {:>13} {:>10}  source",
            "target",
            "value",
            "start",
            "calibrated",
            "resid/sig"
        );
    }
    for r in &c.residuals {
        outln!(
            o,
            "{:<24} {:>13.5e} {:>13.5e} {:>13.5e} {:>10.3}  {}",
            r.name,
            r.value,
            r.start_model,
            r.model,
            r.normalized,
            r.source
        );
    }
    for r in &c.records {
        outln!(
            o,
            "record {}: average CIFER cost {:.1} -> {:.1} (guideline <= 100), residual sd {:.3}{}",
            r.name,
            r.average_cost_start,
            r.average_cost,
            r.residual_sd,
            if r.source.is_empty() {
                String::new()
            } else {
                format!("  {}", r.source)
            }
        );
        for t in &r.responses {
            outln!(
                o,
                "  {:<22} {:>4} points  J {:>10.2} -> {:>10.2}",
                t.pair,
                t.points,
                t.cost_start,
                t.cost
            );
        }
        for s in &r.skipped {
            outln!(o, "  not fitted: {s}");
        }
    }
    // The report's factor-of-2 band, for the targets before and after.
    let within = |m: fn(&haltere::calibrate::Residual) -> f64| {
        c.residuals
            .iter()
            .filter(|r| {
                let ratio = m(r) / r.value;
                (0.5..=2.0).contains(&ratio)
            })
            .count()
    };
    if !c.residuals.is_empty() {
        outln!(
            o,
            "targets within 2x (same sign): {} of {} at the start, {} calibrated",
            within(|r| r.start_model),
            c.residuals.len(),
            within(|r| r.model)
        );
    }
    for k in &c.conflicts {
        outln!(
            o,
            "pull against each other: {} and {} (cosine {:+.2}, strength {:.3})",
            k.a,
            k.b,
            k.cosine,
            k.strength
        );
    }
}
