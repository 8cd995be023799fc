//! `haltere analyze`: modes, margins and bandwidth of every input/output pair, and
//! controllability of a linear model.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use haltere::analysis::ModelAnalysis;
use haltere::lti::analysis::{Analysis, analyze};

/// Arguments of `haltere analyze`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model file (JSON), or `published:<section>[.<prefix>]` for a published model.
    #[arg(long)]
    pub model: String,
    /// Which published numbers `published:` reads.
    #[command(flatten)]
    pub published: crate::PublishedArgs,
    /// Reverse the sign of these inputs (comma separated) before analysis, so that a loop
    /// through a negative control derivative is a negative-feedback loop.
    #[arg(long, value_delimiter = ',')]
    pub reverse_sign: Vec<String>,
    /// Output format and destination.
    #[command(flatten)]
    pub out: OutputArgs,
}

/// Where and how a command prints its results.
#[derive(clap::Args, Debug)]
pub struct OutputArgs {
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write the output to this file instead of standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    pub force: bool,
}

fn hz(v: Option<f64>) -> Option<f64> {
    v.map(|w| w / (2.0 * std::f64::consts::PI))
}

/// The analysis as text.
pub fn to_text(a: &Analysis) -> String {
    let mut s = String::new();
    let m = &a.model;
    let _ = writeln!(
        s,
        "model: {} states ({}), {} inputs ({}), {} outputs",
        m.n_states(),
        m.states.join(", "),
        m.n_inputs(),
        m.inputs.join(", "),
        m.n_outputs()
    );
    for (k, v) in &m.provenance {
        let _ = writeln!(s, "  {k}: {v}");
    }
    let _ = writeln!(s, "\nmodes (least stable first):");
    for md in &a.modes {
        let _ = write!(
            s,
            "  {:>11.4} {:+11.4}i  wn {:9.4} rad/s",
            md.re, md.im, md.omega_n_rad_s
        );
        if let Some(z) = md.damping_ratio {
            let _ = write!(s, "  zeta {z:7.4}");
        }
        if let Some(t) = md.time_constant_s {
            let _ = write!(s, "  T {t:.4} s");
        }
        if let Some(t) = md.time_to_double_s {
            let _ = write!(s, "  T2 {t:.4} s (unstable)");
        }
        if let Some(t) = md.period_s {
            let _ = write!(s, "  period {t:.4} s");
        }
        let shape: Vec<String> = md
            .shape
            .iter()
            .map(|p| format!("{} {:.4}/{:.1}deg", p.state, p.magnitude, p.phase_deg))
            .collect();
        let _ = writeln!(s, "\n      eigenvector: {}", shape.join(", "));
    }
    let f = |v: Option<f64>, prec: usize| v.map_or("inf".to_string(), |x| format!("{x:.prec$}"));
    let _ = writeln!(
        s,
        "\nhandling qualities (loop = input -> output, unit negative feedback; inf = no crossing):"
    );
    let _ = writeln!(
        s,
        "  {:<16} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>9}",
        "input->output", "GM dB", "w_gm", "PM deg", "w_pm", "BWgain Hz", "BWphase Hz", "tau_p ms"
    );
    for r in &a.responses {
        let (i, o, h) = (&r.input, &r.output, &r.qualities);
        let mg = &h.margins;
        let _ = writeln!(
            s,
            "  {:<16} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>9}",
            format!("{i}->{o}"),
            f(mg.gain_margin_db, 2),
            f(mg.phase_crossover_rad_s, 2),
            f(mg.phase_margin_deg, 1),
            f(mg.gain_crossover_rad_s, 2),
            f(hz(h.bandwidth_gain_rad_s), 2),
            f(hz(h.bandwidth_phase_rad_s), 2),
            h.phase_delay_s
                .map_or("n/a".into(), |t| format!("{:.2}", t * 1e3)),
        );
    }
    let _ = writeln!(s, "\ncontrollability:");
    for c in &a.controllability {
        let _ = write!(
            s,
            "  [{}] rank {}/{}{}",
            c.inputs.join(", "),
            c.rank.rank,
            c.rank.n,
            if c.rank.full() { " (controllable)" } else { "" }
        );
        match (&c.reachability, &c.reachability_error) {
            (Some(r), _) => {
                let _ = writeln!(
                    s,
                    "  det(Xc^1/2) {:.6e}  ||Xc^1/2||_F {:.6e}",
                    r.det_sqrt_gramian, r.frobenius_sqrt_gramian
                );
            }
            (None, Some(e)) => {
                let _ = writeln!(s, "  no gramian: {e}");
            }
            (None, None) => {
                let _ = writeln!(s);
            }
        }
    }
    s
}

/// Writes `text` to the output file, or prints it.
///
/// # Errors
/// When the file exists without `--force` or cannot be written.
pub fn emit(text: &str, out: &OutputArgs) -> Result<()> {
    match &out.output {
        Some(p) => crate::output::write_new_file(p, text, out.force),
        None => {
            print!("{text}");
            Ok(())
        }
    }
}

/// Runs `haltere analyze`.
///
/// # Errors
/// Model loading and analysis errors, output errors.
pub fn run(args: &Args) -> Result<()> {
    let mut model = haltere::published::load_model(&args.model, &args.published.load()?)?;
    haltere::analysis::reverse_signs(&mut model, &args.reverse_sign)?;
    let a = analyze(model)?;
    let text = if args.out.json {
        haltere::to_json_pretty(&ModelAnalysis::from(&a))? + "\n"
    } else {
        to_text(&a)
    };
    emit(&text, &args.out)
}
