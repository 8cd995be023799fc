//! The studies that reproduce the dissertation, chapter by chapter.
//!
//! A study is a TOML file in `studies/` (embedded in the binary by name; any other path
//! works too): `name`, `title`, `chapter`, `kind` and `[parameters]`. The kind selects the
//! code that runs it; identification-based kinds (Ch 3-4, 8 sweeps) are added as new kinds
//! when the identification crate lands, and until then each study lists the published
//! numbers it cannot reproduce yet, with the reason.

mod ch3;
mod ch3id;
mod ch4;
mod ch4id;
mod ch5;
mod ch6;
mod ch7;
mod ch8;
mod ch8id;
mod common;
mod ident;

pub use ident::trim_state;

use anyhow::{Context, Result, bail};
use haltere_report::StudyResult;
use serde::Deserialize;

/// The embedded study files, by name.
pub const EMBEDDED: [(&str, &str); 6] = [
    (
        "ch3-hover-longitudinal",
        include_str!("../../../../studies/ch3-hover-longitudinal.toml"),
    ),
    (
        "ch4-hover-lateral",
        include_str!("../../../../studies/ch4-hover-lateral.toml"),
    ),
    (
        "ch5-qs-vs-cfd",
        include_str!("../../../../studies/ch5-qs-vs-cfd.toml"),
    ),
    (
        "ch6-feedback",
        include_str!("../../../../studies/ch6-feedback.toml"),
    ),
    (
        "ch7-reachability",
        include_str!("../../../../studies/ch7-reachability.toml"),
    ),
    (
        "ch8-forward",
        include_str!("../../../../studies/ch8-forward.toml"),
    ),
];

/// What a study computes.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// Ch 3: trim, analytic and numerical hover longitudinal model, haltere loop, HQ.
    HoverLongitudinal,
    /// Ch 4: lateral model, eq 4.5, published lateral poles.
    HoverLateral,
    /// Ch 5: stroke-averaged loads over perturbations, Table 5.1.
    QsVsCfd,
    /// Ch 6: root locus over haltere gain, CFD-model gain factors, female lateral model.
    Feedback,
    /// Ch 7: controllability and gramian measures with u_d.
    Reachability,
    /// Ch 8: forward-flight trim, poles, roll/yaw damping over speed.
    Forward,
}

/// Settings a study may override; every field has the full-run default.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Vehicle name or path.
    pub vehicle: String,
    /// Monte Carlo draws for pole clouds.
    pub monte_carlo_samples: usize,
    /// Seed of the Monte Carlo draws.
    pub seed: u64,
    /// Time steps per stroke of the averaging (None: the model default).
    pub time_steps: Option<usize>,
    /// Blade elements per wing (None: the model default).
    pub blade_elements: Option<usize>,
    /// Points of a root locus or a load sweep.
    pub sweep_points: usize,
    /// Level-flight speeds, m/s.
    pub speeds_m_s: Vec<f64>,
    /// Length of each identification sweep, s (see `studies::ident` for the choice).
    pub sweep_s: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            vehicle: "drosophila-male".into(),
            monte_carlo_samples: 400,
            seed: 2011,
            time_steps: None,
            blade_elements: None,
            sweep_points: 41,
            speeds_m_s: vec![0.0, 1.0, 2.0],
            sweep_s: 16.0,
        }
    }
}

/// A study file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Name (the file stem).
    pub name: String,
    /// Title.
    pub title: String,
    /// Chapter of the dissertation.
    pub chapter: u32,
    /// What it computes.
    pub kind: Kind,
    /// Settings.
    #[serde(default)]
    pub parameters: Params,
}

impl StudyFile {
    /// Parses a study file.
    ///
    /// # Errors
    /// Malformed TOML, unknown keys or kinds.
    pub fn parse(text: &str, source: &str) -> Result<Self> {
        toml::from_str(text).with_context(|| format!("study file {source}"))
    }

    /// An embedded study by name, or a study file by path.
    ///
    /// # Errors
    /// Unknown names, unreadable or malformed files.
    pub fn load(name_or_path: &str) -> Result<Self> {
        if let Some((_, text)) = EMBEDDED.iter().find(|(n, _)| *n == name_or_path) {
            return Self::parse(text, name_or_path);
        }
        let p = std::path::Path::new(name_or_path);
        if p.is_file() {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            return Self::parse(&text, name_or_path);
        }
        bail!(
            "no study named {name_or_path:?}; embedded studies: {}",
            EMBEDDED
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        )
    }

    /// Runs the study against the published numbers; an error, or a panic inside the
    /// study, becomes a failed result of this study alone.
    pub fn run(&self, published: &toml::Table) -> StudyResult {
        let mut r = StudyResult::new(&self.name, &self.title, self.chapter);
        let out = guarded(|| self.run_kind(published, &mut r));
        match out {
            Ok(()) => r,
            Err(e) => {
                let mut f =
                    StudyResult::failed(&self.name, &self.title, self.chapter, format!("{e:#}"));
                f.notes = r.notes;
                f
            }
        }
    }

    fn run_kind(&self, published: &toml::Table, r: &mut StudyResult) -> Result<()> {
        let p = &self.parameters;
        match self.kind {
            Kind::HoverLongitudinal => ch3::run(p, published, r),
            Kind::HoverLateral => ch4::run(p, published, r),
            Kind::QsVsCfd => ch5::run(p, published, r),
            Kind::Feedback => ch6::run(p, published, r),
            Kind::Reachability => ch7::run(p, published, r),
            Kind::Forward => ch8::run(p, published, r),
        }
    }
}

/// Runs `f`, turning a panic inside it into an error, so that one study's internal error
/// is reported as that study's failure instead of ending the whole reproduction.
fn guarded(f: impl FnOnce() -> Result<()>) -> Result<()> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|payload| {
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("no message");
        Err(anyhow::anyhow!("internal error (panic): {msg}"))
    })
}

#[cfg(test)]
mod tests;
