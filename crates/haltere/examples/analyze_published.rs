//! Analyze a published model of the dissertation: modes, handling qualities of every
//! input/output pair and controllability, printed as JSON.
//!
//! `cargo run -p haltere --example analyze_published [SECTION]`
//! (default hover_longitudinal_haltere_on, eq 3.30-3.32).

use haltere::analysis::ModelAnalysis;
use haltere::published::{Published, load_model};

fn main() -> anyhow::Result<()> {
    let section = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "hover_longitudinal_haltere_on".into());
    let model = load_model(&format!("published:{section}"), &Published::embedded())?;
    let analysis = haltere::lti::analysis::analyze(model)?;
    for m in &analysis.modes {
        println!("mode {:>10.4} {:+10.4}i", m.re, m.im);
    }
    println!(
        "{}",
        haltere::to_json_pretty(&ModelAnalysis::from(&analysis))?
    );
    Ok(())
}
