//! `haltere reproduce -o out/`: every study, one report (index.html with inline SVG figures,
//! the figures beside it, results.json), and a summary table in the terminal.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use haltere_report::html::fmt_num;
use haltere_report::{Results, Status};
use rayon::prelude::*;

use crate::output::{out, outln, write_new_file};
use crate::studies::{EMBEDDED, StudyFile};

/// Arguments of `haltere reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The report folder (created; an existing one is refused without --force).
    #[arg(short = 'o', long, default_value = "out")]
    output: PathBuf,
    /// Write into an existing folder, replacing its report files.
    #[arg(long)]
    force: bool,
    /// Run only these studies (embedded names or files); all by default.
    #[arg(long = "only")]
    only: Vec<String>,
    /// Which published numbers to compare against.
    #[command(flatten)]
    published: crate::published::Source,
}

/// Writes index.html, results.json and every figure into `dir`.
///
/// # Errors
/// An existing folder without `force`; write failures.
pub fn write_report(dir: &Path, results: &Results, force: bool) -> Result<()> {
    if dir.exists() && !force {
        bail!(
            "{} already exists; pass --force to write into it",
            dir.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for st in &results.studies {
        for f in &st.figures {
            write_new_file(&dir.join(&f.file), &f.svg, true)?;
        }
    }
    write_new_file(&dir.join("results.json"), &results.to_json_string(), true)?;
    write_new_file(
        &dir.join("index.html"),
        &haltere_report::html::render(results),
        true,
    )?;
    Ok(())
}

/// The comparison table: every published number (and pole set) with ours and the status.
pub fn comparison_table(results: &Results) -> String {
    let mut o = String::new();
    outln!(
        o,
        "{:<64} {:>11} {:>11} {:>8}  status",
        "key",
        "ours",
        "published",
        "diff"
    );
    for st in &results.studies {
        for c in &st.comparisons {
            let rel = c
                .relative_difference
                .map(|r| format!("{:+.1}%", 100.0 * r))
                .unwrap_or_else(|| "-".into());
            out!(
                o,
                "{:<64} {:>11} {:>11} {:>8}  {}",
                c.key,
                fmt_num(c.ours),
                fmt_num(Some(c.theirs)),
                rel,
                c.status.label()
            );
            if c.status == Status::NotReproduced
                && let Some(r) = &c.reason
            {
                out!(o, " ({r})");
            }
            outln!(o);
        }
        for p in &st.poles {
            let worst = p
                .nearest_relative_distance
                .iter()
                .copied()
                .fold(0.0, f64::max);
            outln!(
                o,
                "{:<64} {:>11} {:>11} {:>8}  {}",
                p.key,
                "poles",
                "poles",
                format!("{:.1}%", 100.0 * worst),
                p.status.label()
            );
        }
    }
    o
}

/// Runs `haltere reproduce`.
pub fn run(args: &Args) -> Result<()> {
    if args.output.exists() && !args.force {
        bail!(
            "{} already exists; pass --force to write into it",
            args.output.display()
        );
    }
    let start = Instant::now();
    let names: Vec<String> = if args.only.is_empty() {
        EMBEDDED.iter().map(|(n, _)| (*n).to_string()).collect()
    } else {
        args.only.clone()
    };
    let studies: Vec<StudyFile> = names
        .iter()
        .map(|n| StudyFile::load(n))
        .collect::<Result<_>>()?;
    let published = args.published.load()?;
    let (path, doc) = (&published.source, &published.doc);
    eprintln!(
        "running {} studies against the published numbers ({path})",
        studies.len()
    );
    let results: Vec<_> = studies
        .par_iter()
        .map(|s| {
            let t = Instant::now();
            let r = s.run(doc);
            let status = match &r.error {
                None => "ok".to_string(),
                Some(e) => format!("FAILED: {e}"),
            };
            eprintln!(
                "  {:<26} {:>6.2} s  {status}",
                s.name,
                t.elapsed().as_secs_f64()
            );
            r
        })
        .collect();
    let results = Results::new(env!("CARGO_PKG_VERSION"), path, results);
    write_report(&args.output, &results, args.force)?;
    print!("{}", comparison_table(&results));
    println!();
    print!("{}", haltere_report::terminal_summary(&results));
    println!(
        "report: {} ({:.1} s)",
        args.output.join("index.html").display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
