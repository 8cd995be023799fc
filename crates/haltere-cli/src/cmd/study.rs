//! `haltere study NAME`: one study of the dissertation, its comparison table in the terminal
//! (or its results as JSON), optionally the report in a folder.

use std::path::PathBuf;

use anyhow::Result;

use haltere::studies::{StudyFile, write_report};

/// Arguments of `haltere study`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// An embedded study name (e.g. ch3-hover-longitudinal) or a study TOML file.
    name: String,
    /// Also write index.html, results.json and the figures into this folder.
    #[arg(short = 'o', long)]
    output: Option<PathBuf>,
    /// Overwrite an existing output folder's files.
    #[arg(long)]
    force: bool,
    /// Print results.json instead of the table.
    #[arg(long)]
    json: bool,
    /// Which published numbers to compare against.
    #[command(flatten)]
    published: crate::PublishedArgs,
}

/// Runs `haltere study`.
pub fn run(args: &Args) -> Result<()> {
    let study = StudyFile::load(&args.name)?;
    let published = args.published.load()?;
    let result = study.run(&published.doc);
    let results =
        haltere::report::Results::new(env!("CARGO_PKG_VERSION"), &published.source, vec![result]);
    if let Some(dir) = &args.output {
        write_report(dir, &results, args.force)?;
    }
    if args.json {
        print!("{}", results.to_json_string());
    } else {
        print!("{}", super::reproduce::comparison_table(&results));
        print!("{}", haltere::report::terminal_summary(&results));
    }
    if results.summary.studies_failed > 0 {
        anyhow::bail!("study {} failed", study.name);
    }
    Ok(())
}
