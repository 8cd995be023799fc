//! `haltere reach`: controllability gramian measures of a choice of inputs (Chapter 7).

use std::fmt::Write as _;

use anyhow::Result;
use haltere::analysis::{AngleUnit, reach, reach_ranking};
use haltere::lti::control::{Combination, percent_gain};

use super::analyze::{OutputArgs, emit};

/// Units in which the chosen inputs are measured.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Units {
    /// Degrees (Table 7.1 of the dissertation uses these).
    Deg,
    /// Radians, the unit of the model file unless it says otherwise.
    Rad,
}

/// Arguments of `haltere reach`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model file (JSON), or `published:<section>[.<prefix>]` for a published model.
    #[arg(long)]
    pub model: String,
    /// Which published numbers `published:` reads.
    #[command(flatten)]
    pub published: crate::PublishedArgs,
    /// Inputs to use, comma separated (e.g. `beta,phi_off`).
    #[arg(long, value_delimiter = ',', required = true)]
    pub inputs: Vec<String>,
    /// States of the sub-system, comma separated (default: all).
    #[arg(long, value_delimiter = ',')]
    pub states: Vec<String>,
    /// Units of the inputs: angle inputs are rescaled from the model's unit (rad unless the
    /// file says `deg`).
    #[arg(long, value_enum, default_value = "rad")]
    pub units: Units,
    /// Rank every non-empty combination of the inputs.
    #[arg(long)]
    pub all_combinations: bool,
    /// Output format and destination.
    #[command(flatten)]
    pub out: OutputArgs,
}

impl From<Units> for AngleUnit {
    fn from(u: Units) -> Self {
        match u {
            Units::Deg => AngleUnit::Deg,
            Units::Rad => AngleUnit::Rad,
        }
    }
}

fn measures(c: &Combination) -> Option<(f64, f64)> {
    c.reachability
        .as_ref()
        .map(|r| (r.det_sqrt_gramian, r.frobenius_sqrt_gramian))
}

/// Runs `haltere reach`.
///
/// # Errors
/// Model loading, names, units, and a non-Hurwitz A for a single combination.
pub fn run(args: &Args) -> Result<()> {
    let ss = haltere::published::load_model(&args.model, &args.published.load()?)?;
    let inputs: Vec<&str> = args.inputs.iter().map(String::as_str).collect();
    let states: Vec<&str> = args.states.iter().map(String::as_str).collect();
    let unit = AngleUnit::from(args.units);
    let units = unit.name();
    let mut text = String::new();
    if args.all_combinations {
        let (ranking, combos) = reach_ranking(ss, &inputs, &states, unit)?;
        if args.out.json {
            text = haltere::to_json_pretty(&ranking)? + "\n";
        } else {
            let _ = writeln!(
                text,
                "states ({}), inputs in {units}; ranked by det(Xc^1/2); gains in % over the next below",
                ranking.states.join(", ")
            );
            let _ = writeln!(
                text,
                "  {:<28} {:>6} {:>14} {:>14} {:>9} {:>9}",
                "inputs", "rank", "det(Xc^1/2)", "||Xc^1/2||_F", "det +%", "frob +%"
            );
            for (k, c) in combos.iter().enumerate() {
                let next = combos.get(k + 1).and_then(measures);
                let (det, frob, gd, gf) = match (measures(c), next) {
                    (Some((d, f)), Some((d2, f2))) => (
                        format!("{d:.4}"),
                        format!("{f:.4}"),
                        format!("{:.1}", percent_gain(d, d2)),
                        format!("{:.1}", percent_gain(f, f2)),
                    ),
                    (Some((d, f)), None) => {
                        (format!("{d:.4}"), format!("{f:.4}"), "".into(), "".into())
                    }
                    (None, _) => ("-".into(), "-".into(), "".into(), "".into()),
                };
                let _ = writeln!(
                    text,
                    "  {:<28} {:>6} {det:>14} {frob:>14} {gd:>9} {gf:>9}",
                    c.inputs.join(","),
                    format!("{}/{}", c.rank.rank, c.rank.n),
                );
                if let Some(e) = &c.reachability_error {
                    let _ = writeln!(text, "      {e}");
                }
            }
        }
    } else {
        let r = reach(ss, &inputs, &states, unit)?;
        if args.out.json {
            text = haltere::to_json_pretty(&r)? + "\n";
        } else {
            let c = &r.combination;
            let _ = writeln!(
                text,
                "states ({}), inputs ({}) in {units}\n  rank {}/{}{}\n  det(Xc^1/2)  {:.6}\n  ||Xc^1/2||_F {:.6}\n  reachable ellipsoid semi-axes (unit input energy):",
                r.states.join(", "),
                inputs.join(", "),
                c.rank,
                c.n,
                if c.controllable {
                    " (controllable)"
                } else {
                    ""
                },
                c.det_sqrt_gramian.unwrap_or(f64::NAN),
                c.frobenius_sqrt_gramian.unwrap_or(f64::NAN)
            );
            for a in &r.ellipsoid_axes {
                let dir: Vec<String> = a.direction.iter().map(|x| format!("{x:+.4}")).collect();
                let _ = writeln!(text, "    {:12.6}  along ({})", a.length, dir.join(", "));
            }
        }
    }
    emit(&text, &args.out)
}
