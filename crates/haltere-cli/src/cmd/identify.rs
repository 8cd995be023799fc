//! `haltere identify`: a structured linear model with error bounds from a recorded run.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use haltere_sysid::fit::{self, FitResult, TfData};
use haltere_sysid::frf::Frf;
use haltere_sysid::identify::{self, Record, Settings};
use haltere_sysid::signal::decimate;
use haltere_sysid::structure::{Structure, StructureFile};
use haltere_sysid::verify;
use num_complex::Complex64;

use crate::output::write_new_file;

/// Identify a linear model from input/output time histories (CIFER-style frequency-domain
/// identification).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Record: CSV with a header row naming each column.
    #[arg(long)]
    pub data: PathBuf,
    /// Structure file (TOML): columns, band, windows, free/fixed parameters, starting values.
    #[arg(long)]
    pub structure: PathBuf,
    /// Write the identified model (model.json format) here.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write Bode plots with coherence (measured vs identified) and the parameter table here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Drop parameters past the guideline (CR > 20 %, insensitivity > 10 %) and refit.
    #[arg(long)]
    pub reduce: bool,
    /// Verify the identified model in the time domain against a second record (same
    /// columns; e.g. doublets it was not identified from): bias, RMS error and Theil
    /// inequality coefficient per output, and the time-domain cost.
    #[arg(long, value_name = "CSV")]
    pub verify: Option<PathBuf>,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

/// Reads the named columns of a CSV file.
fn read_columns(path: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>> {
    let mut rd =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let header = rd
        .headers()
        .with_context(|| format!("{}: header row", path.display()))?
        .clone();
    let idx = names
        .iter()
        .map(|n| {
            header.iter().position(|h| h.trim() == *n).with_context(|| {
                format!(
                    "{}: no column {n:?}; columns are {:?}",
                    path.display(),
                    header.iter().collect::<Vec<_>>()
                )
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let mut cols = vec![Vec::new(); names.len()];
    for (row, rec) in rd.records().enumerate() {
        let rec = rec.with_context(|| format!("{}: row {}", path.display(), row + 2))?;
        for (c, &i) in idx.iter().enumerate() {
            let text = rec.get(i).unwrap_or("").trim();
            let v: f64 = text.parse().with_context(|| {
                format!(
                    "{}: row {}, column {:?}: {text:?} is not a number",
                    path.display(),
                    row + 2,
                    names[c]
                )
            })?;
            if !v.is_finite() {
                bail!(
                    "{}: row {}, column {:?} is {v}",
                    path.display(),
                    row + 2,
                    names[c]
                );
            }
            cols[c].push(v);
        }
    }
    Ok(cols)
}

/// Sample rate from a time column, which must be uniformly spaced.
fn sample_rate(t: &[f64]) -> Result<f64> {
    if t.len() < 2 {
        bail!("time column has {} samples; need a record", t.len());
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    if dt <= 0.0 {
        bail!("time column does not increase");
    }
    if let Some(k) = t
        .windows(2)
        .position(|w| ((w[1] - w[0]) - dt).abs() > 1e-3 * dt)
    {
        bail!(
            "time column is not uniformly sampled: step {} at row {} vs mean {dt}",
            t[k + 1] - t[k],
            k + 2
        );
    }
    Ok(1.0 / dt)
}

/// Everything the command computes, for printing and the report.
struct Outcome {
    structure: Structure,
    frf: Frf,
    data: Vec<TfData>,
    fit: FitResult,
    dropped: Vec<String>,
    settings: Settings,
    verification: Option<verify::Verification>,
}

fn run_chain(args: &Args) -> Result<Outcome> {
    let text = std::fs::read_to_string(&args.structure)
        .with_context(|| format!("reading {}", args.structure.display()))?;
    let base = args.structure.parent().unwrap_or(Path::new("."));
    let (file, structure) = StructureFile::parse(&text, base)
        .with_context(|| format!("{}", args.structure.display()))?;
    let mut names: Vec<&str> = vec![file.data.time.as_str()];
    names.extend(structure.inputs.iter().map(String::as_str));
    names.extend(structure.outputs.iter().map(String::as_str));
    let m = structure.inputs.len();
    if m == 0 || structure.outputs.is_empty() {
        bail!(
            "{}: the structure needs at least one input and one output (it has {m} inputs, {} outputs)",
            args.structure.display(),
            structure.outputs.len()
        );
    }
    let record = read_record(&args.data, &names, m, file.data.decimate)?;
    let fs = record.fs_hz;
    let record_s = record.inputs.first().map_or(0, Vec::len) as f64 / fs;
    let mut settings = Settings::for_record(record_s, file.band.min_hz, file.band.max_hz);
    if let Some(w) = &file.windows {
        if let Some(s) = &w.seconds {
            settings.windows_s = s.clone();
        }
        if let Some(o) = w.overlap {
            settings.overlap = o;
        }
        if let Some(p) = w.points {
            settings.grid_points = p;
        }
    }
    if let Some(f) = &file.fit {
        if let Some(c) = f.coherence_min {
            settings.coherence_min = c;
        }
        if let Some(p) = f.points {
            settings.points = p;
        }
        if let Some(c) = f.contiguous_band {
            settings.contiguous_band = c;
        }
    }
    let frf = identify::responses(&record, &settings)?;
    let (data, skipped) = identify::points(&frf, &structure, &settings);
    for s in &skipped {
        eprintln!("warning: {s}; that response is not fitted");
    }
    if data.is_empty() {
        bail!("no transfer function has usable coherence; nothing to fit");
    }
    let (fit, dropped) = if args.reduce {
        fit::reduce(&structure, &data)?
    } else {
        (fit::fit(&structure, &data)?, Vec::new())
    };
    let verification = match &args.verify {
        Some(path) => {
            let rec = read_record(path, &names, m, file.data.decimate)?;
            Some(
                verify::verify(
                    &fit.model,
                    &fit.delays_s,
                    &rec.inputs,
                    &rec.outputs,
                    1.0 / rec.fs_hz,
                )
                .with_context(|| format!("verifying against {}", path.display()))?,
            )
        }
        None => None,
    };
    Ok(Outcome {
        verification,
        structure,
        frf,
        data,
        fit,
        dropped,
        settings,
    })
}

/// Reads the time column and the input and output columns (in `names` order: time, the
/// `m` inputs, the outputs), decimated by the structure's factor.
fn read_record(path: &Path, names: &[&str], m: usize, factor: Option<usize>) -> Result<Record> {
    let mut cols = read_columns(path, names)?;
    let t = cols.remove(0);
    let mut fs = sample_rate(&t).with_context(|| format!("{}", path.display()))?;
    if let Some(factor) = factor.filter(|&f| f > 1) {
        cols = cols
            .iter()
            .map(|c| decimate(c, factor))
            .collect::<Result<_, _>>()?;
        fs /= factor as f64;
    }
    let outputs = cols.split_off(m);
    Ok(Record {
        fs_hz: fs,
        inputs: cols,
        outputs,
    })
}

fn tf_name(s: &Structure, o: usize, i: usize) -> String {
    format!("{}/{}", s.outputs[o], s.inputs[i])
}

/// Runs the command.
pub fn run(args: &Args) -> Result<()> {
    let out = run_chain(args)?;
    let fit = &out.fit;
    if args.json {
        let params: serde_json::Map<String, serde_json::Value> = fit
            .parameters
            .iter()
            .map(|p| {
                (
                    p.name.clone(),
                    serde_json::json!({
                        "value": p.value,
                        "cr_percent": p.cr_percent,
                        "insensitivity_percent": p.insensitivity_percent,
                    }),
                )
            })
            .collect();
        let mut cost = serde_json::Map::new();
        cost.insert("average".into(), fit.average_cost.into());
        for c in &fit.costs {
            cost.insert(tf_name(&out.structure, c.output, c.input), c.cost.into());
        }
        let mut obj =
            serde_json::json!({ "parameters": params, "cost": cost, "dropped": out.dropped });
        if let Some(v) = &out.verification {
            let outputs: serde_json::Map<String, serde_json::Value> = v
                .outputs
                .iter()
                .map(|o| {
                    (
                        o.name.clone(),
                        serde_json::json!({ "bias": o.bias, "rms_error": o.rms_error, "theil": o.theil }),
                    )
                })
                .collect();
            obj["verification"] = serde_json::json!({ "j_rms": v.j_rms, "outputs": outputs });
        }
        println!("{}", serde_json::to_string_pretty(&obj)?);
    } else {
        print!("{}", parameter_table(&out));
    }
    if let Some(path) = &args.output {
        let mut model = fit.model.clone();
        model.provenance.insert(
            "method".into(),
            "haltere identify: frequency-domain fit, CIFER cost".into(),
        );
        model
            .provenance
            .insert("data".into(), args.data.display().to_string());
        model
            .provenance
            .insert("structure".into(), args.structure.display().to_string());
        model
            .provenance
            .insert("average_cost".into(), format!("{:.3}", fit.average_cost));
        write_new_file(path, &model.to_json_string(), args.force)?;
    }
    if let Some(dir) = &args.report {
        write_report(dir, &out, args.force)?;
    }
    Ok(())
}

fn parameter_table(out: &Outcome) -> String {
    let fit = &out.fit;
    let mut s = String::from(
        "| parameter | value | CR % | insensitivity % | |\n| --- | ---: | ---: | ---: | --- |\n",
    );
    for p in &fit.parameters {
        s += &format!(
            "| {} | {:.6} | {:.2} | {:.2} | {} |\n",
            p.name,
            p.value,
            p.cr_percent,
            p.insensitivity_percent,
            if p.flagged() { "past guideline" } else { "" }
        );
    }
    s += "\n| transfer function | J | points |\n| --- | ---: | ---: |\n";
    for c in &fit.costs {
        s += &format!(
            "| {} | {:.2} | {} |\n",
            tf_name(&out.structure, c.output, c.input),
            c.cost,
            c.points
        );
    }
    s += &format!("| average | {:.2} | |\n", fit.average_cost);
    if let Some(v) = &out.verification {
        s += "\n| verified output | bias | RMS error | Theil |\n| --- | ---: | ---: | ---: |\n";
        for o in &v.outputs {
            s += &format!(
                "| {} | {:.4e} | {:.4e} | {:.3} |\n",
                o.name, o.bias, o.rms_error, o.theil
            );
        }
        s += &format!("| J_rms | {:.4e} | | |\n", v.j_rms);
        if v.outputs.iter().any(|o| o.theil > 0.3) {
            s += "\nTheil coefficient past 0.3 on some output: the model does not predict that record well\n";
        }
    }
    if !out.dropped.is_empty() {
        s += &format!("\ndropped (fixed at 0): {}\n", out.dropped.join(", "));
    } else if fit.parameters.iter().any(|p| p.flagged()) {
        s += "\nsome parameters are past the guideline; --reduce drops them and refits\n";
    }
    s
}

fn write_report(dir: &Path, out: &Outcome, force: bool) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_new_file(&dir.join("parameters.md"), &parameter_table(out), force)?;
    for d in &out.data {
        let name = tf_name(&out.structure, d.output, d.input);
        let svg = bode_svg(out, d.output, d.input, &name)?;
        let file = format!(
            "bode_{}_{}.svg",
            out.structure.outputs[d.output], out.structure.inputs[d.input]
        );
        write_new_file(&dir.join(file), &svg, force)?;
    }
    Ok(())
}

/// Points of one plotted curve.
type Curve = Vec<(f64, f64)>;

/// Bode magnitude, phase and coherence of the measured composite response against the
/// identified model, over the analysis band, with the fitted points marked.
fn bode_svg(out: &Outcome, o: usize, i: usize, title: &str) -> Result<String> {
    use plotters::prelude::*;
    let frf = &out.frf;
    let band = (out.settings.min_hz, out.settings.max_hz);
    let ks: Vec<usize> = (0..frf.freq_hz.len())
        .filter(|&k| {
            frf.freq_hz[k] >= band.0 && frf.freq_hz[k] <= band.1 && frf.h_at(o, i, k).norm() > 0.0
        })
        .collect();
    let model_h = |f: f64| -> Option<Complex64> {
        let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
        let t = out.fit.model.transfer_at(s).ok()?[(o, i)];
        Some(t * (-s * out.fit.delays_s[i]).exp())
    };
    let db = |h: Complex64| 20.0 * h.norm().log10();
    let deg = |h: Complex64| h.arg().to_degrees();
    let measured: Vec<(f64, Complex64, f64)> = ks
        .iter()
        .map(|&k| (frf.freq_hz[k], frf.h_at(o, i, k), frf.coherence_at(o, i, k)))
        .collect();
    let model: Vec<(f64, Complex64)> = measured
        .iter()
        .filter_map(|(f, _, _)| model_h(*f).map(|h| (*f, h)))
        .collect();
    let range = |v: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        if lo.is_finite() {
            (lo - 3.0, hi + 3.0)
        } else {
            (-1.0, 1.0)
        }
    };
    let mag_range = range(
        &mut measured
            .iter()
            .map(|m| db(m.1))
            .chain(model.iter().map(|m| db(m.1))),
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 900)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(title, ("sans-serif", 22))?;
        let panels = root.split_evenly((3, 1));
        let x = (band.0..band.1).log_scale();
        let specs: [(&str, (f64, f64)); 3] = [
            ("magnitude, dB", mag_range),
            ("phase, deg", (-185.0, 185.0)),
            ("coherence", (0.0, 1.05)),
        ];
        for (p, (label, yr)) in panels.iter().zip(specs) {
            let mut chart = ChartBuilder::on(p)
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(55)
                .build_cartesian_2d(x.clone(), yr.0..yr.1)?;
            chart
                .configure_mesh()
                .x_desc("frequency, Hz")
                .y_desc(label)
                .draw()?;
            let (meas, modl): (Curve, Curve) = match label {
                "magnitude, dB" => (
                    measured.iter().map(|m| (m.0, db(m.1))).collect(),
                    model.iter().map(|m| (m.0, db(m.1))).collect(),
                ),
                "phase, deg" => (
                    measured.iter().map(|m| (m.0, deg(m.1))).collect(),
                    model.iter().map(|m| (m.0, deg(m.1))).collect(),
                ),
                _ => (measured.iter().map(|m| (m.0, m.2)).collect(), Vec::new()),
            };
            chart
                .draw_series(LineSeries::new(meas, &BLUE))?
                .label("measured")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
            if !modl.is_empty() {
                chart
                    .draw_series(LineSeries::new(modl, &RED))?
                    .label("identified")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
                chart.configure_series_labels().border_style(BLACK).draw()?;
            } else {
                let thr = out.settings.coherence_min;
                chart.draw_series(LineSeries::new(vec![(band.0, thr), (band.1, thr)], &BLACK))?;
            }
        }
        root.present()?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_rate_needs_uniform_time() {
        assert!((sample_rate(&[0.0, 0.01, 0.02, 0.03]).expect("uniform") - 100.0).abs() < 1e-9);
        assert!(sample_rate(&[0.0, 0.01, 0.03]).is_err());
        assert!(sample_rate(&[0.0]).is_err());
    }
}
