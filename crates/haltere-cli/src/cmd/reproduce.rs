//! `haltere reproduce -o out/`: every study, one report (index.html with inline SVG figures,
//! the figures beside it, results.json), and a summary table in the terminal.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use haltere::report::html::fmt_num;
use haltere::report::{Results, Status};
use haltere::studies::{StudyFile, run_all, write_report};

use crate::output::{out, outln};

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
    published: crate::PublishedArgs,
}

/// The comparison table: every published number (and pole set) with ours and the status.
pub fn comparison_table(results: &Results) -> String {
    let mut o = String::new();
    outln!(
        o,
        "{:<64} {:>11} {:>11} {:>8}  {:<18} status",
        "key",
        "ours",
        "published",
        "diff",
        "role"
    );
    for st in &results.studies {
        for c in &st.comparisons {
            let rel = c
                .relative_difference
                .map(|r| format!("{:+.1}%", 100.0 * r))
                .unwrap_or_else(|| "-".into());
            out!(
                o,
                "{:<64} {:>11} {:>11} {:>8}  {:<18} {}",
                c.key,
                fmt_num(c.ours),
                fmt_num(Some(c.theirs)),
                rel,
                c.role.label(),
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
            let worst = p.worst_distance();
            outln!(
                o,
                "{:<64} {:>11} {:>11} {:>8}  {:<18} {}",
                p.key,
                "poles",
                "poles",
                if worst.is_finite() {
                    format!("{:.1}%", 100.0 * worst)
                } else {
                    "unmatched".into()
                },
                p.role.label(),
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
    let studies = StudyFile::load_all(&args.only)?;
    let published = args.published.load()?;
    eprintln!(
        "running {} studies against the published numbers ({})",
        studies.len(),
        published.source
    );
    let results = run_all(&studies, &published, &|s, r, seconds| {
        let status = match &r.error {
            None => "ok".to_string(),
            Some(e) => format!("FAILED: {e}"),
        };
        eprintln!("  {:<26} {seconds:>6.2} s  {status}", s.name);
    });
    write_report(&args.output, &results, args.force)?;
    print!("{}", comparison_table(&results));
    println!();
    print!("{}", haltere::report::terminal_summary(&results));
    println!(
        "report: {} ({:.1} s)",
        args.output.join("index.html").display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
