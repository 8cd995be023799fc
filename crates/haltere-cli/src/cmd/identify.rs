//! `haltere identify`: a structured linear model with error bounds from a recorded run.

use std::path::PathBuf;

use anyhow::Result;
use haltere::pipeline::record::{RecordRequest, identify_record};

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

/// Runs the command.
pub fn run(args: &Args) -> Result<()> {
    let request = RecordRequest {
        data: args.data.clone(),
        structure: args.structure.clone(),
        reduce: args.reduce,
        verify: args.verify.clone(),
    };
    let out = identify_record(&request)?;
    for s in &out.skipped {
        eprintln!("warning: {s}; that response is not fitted");
    }
    if args.json {
        println!("{}", haltere::to_json_pretty(&out.summary())?);
    } else {
        print!("{}", out.parameter_table());
    }
    if let Some(path) = &args.output {
        write_new_file(path, &out.model(&request).to_json_string(), args.force)?;
    }
    if let Some(dir) = &args.report {
        out.write_report(dir, args.force)?;
    }
    Ok(())
}
