//! Ours against theirs: one published number, or one published pole set.
//!
//! A number [`Status::Matches`] when `|ours - theirs| <= tolerance`, where the tolerance is
//! either the published uncertainty (a Cramer-Rao standard deviation in percent, taken at
//! [`CRAMER_RAO_SIGMAS`] standard deviations) or a stated relative tolerance, each with an
//! optional absolute floor for published zeros. Outside it, a number with the same sign as the
//! published one is [`Status::SameSign`] ("same sign and structure"), otherwise
//! [`Status::Differs`]. A number we cannot compute yet is [`Status::NotReproduced`] and must
//! say why.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// Standard deviations of a Cramer-Rao bound within which an estimate "matches": two, the
/// usual ~95 % band of an asymptotically normal estimator (Tischler & Remple 2006, sec 11.5).
pub const CRAMER_RAO_SIGMAS: f64 = 2.0;

// JSON has no NaN or infinity: serde_json writes a non-finite f64 as `null`. These read
// such a `null` back as NaN, so every results file reads back as its own schema.

fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn vec_nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v = Vec::<Option<f64>>::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

fn pairs_nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
    let v = Vec::<[Option<f64>; 2]>::deserialize(d)?;
    Ok(v.into_iter()
        .map(|p| p.map(|x| x.unwrap_or(f64::NAN)))
        .collect())
}

/// The verdict on one comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Within the tolerance.
    Matches,
    /// Outside the tolerance, but the same sign (for numbers) or the same pole structure.
    SameSign,
    /// Opposite sign, or a different pole structure.
    Differs,
    /// Not computed; the comparison carries the reason.
    NotReproduced,
}

impl Status {
    /// Every status, in report order.
    pub const ALL: [Status; 4] = [
        Status::Matches,
        Status::SameSign,
        Status::Differs,
        Status::NotReproduced,
    ];

    /// The label in the report and in `results.json`.
    pub fn label(self) -> &'static str {
        match self {
            Status::Matches => "matches",
            Status::SameSign => "same sign and structure",
            Status::Differs => "differs",
            Status::NotReproduced => "not reproduced",
        }
    }
}

/// How close is close enough.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Tolerance {
    /// A stated relative tolerance (fraction of |theirs|), with an absolute floor.
    Relative {
        /// Fraction of |theirs|.
        #[serde(deserialize_with = "nan_if_null")]
        rel: f64,
        /// Absolute floor, in the number's unit.
        #[serde(deserialize_with = "nan_if_null")]
        abs: f64,
    },
    /// The published Cramer-Rao standard deviation, in percent of the value, taken at
    /// [`CRAMER_RAO_SIGMAS`].
    CramerRao {
        /// Standard deviation, % of the published value.
        #[serde(deserialize_with = "nan_if_null")]
        std_percent: f64,
    },
}

impl Tolerance {
    /// A relative tolerance without a floor.
    pub fn rel(rel: f64) -> Self {
        Tolerance::Relative { rel, abs: 0.0 }
    }

    /// The allowed absolute difference for a published value.
    pub fn allowed(&self, theirs: f64) -> f64 {
        match *self {
            Tolerance::Relative { rel, abs } => (rel * theirs.abs()).max(abs),
            Tolerance::CramerRao { std_percent } => {
                CRAMER_RAO_SIGMAS * std_percent / 100.0 * theirs.abs()
            }
        }
    }
}

/// One published number next to ours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Stable key, `study/group/name` (e.g. `ch3-hover-longitudinal/analytic/Z_Phi`).
    pub key: String,
    /// Where the published value is printed (equation, table, figure).
    pub source: String,
    /// Unit of both values.
    pub unit: String,
    /// Our value; `None` when not reproduced.
    pub ours: Option<f64>,
    /// The published value.
    #[serde(deserialize_with = "nan_if_null")]
    pub theirs: f64,
    /// `ours - theirs`.
    pub difference: Option<f64>,
    /// `(ours - theirs) / |theirs|`; `None` for a published zero or no value of ours.
    pub relative_difference: Option<f64>,
    /// The tolerance used.
    pub tolerance: Tolerance,
    /// The verdict.
    pub status: Status,
    /// Why a value differs or is not reproduced, when that is understood.
    pub reason: Option<String>,
}

impl Comparison {
    /// Compares `ours` with `theirs` under `tolerance`.
    pub fn new(
        key: impl Into<String>,
        source: impl Into<String>,
        unit: impl Into<String>,
        ours: f64,
        theirs: f64,
        tolerance: Tolerance,
    ) -> Self {
        let d = ours - theirs;
        let status = if !ours.is_finite() {
            Status::Differs
        } else if d.abs() <= tolerance.allowed(theirs) {
            Status::Matches
        } else if ours.signum() == theirs.signum() && ours != 0.0 && theirs != 0.0 {
            Status::SameSign
        } else {
            Status::Differs
        };
        Self {
            key: key.into(),
            source: source.into(),
            unit: unit.into(),
            ours: Some(ours),
            theirs,
            difference: Some(d),
            relative_difference: (theirs != 0.0).then(|| d / theirs.abs()),
            tolerance,
            status,
            reason: None,
        }
    }

    /// A published number we do not compute yet, and why.
    pub fn not_reproduced(
        key: impl Into<String>,
        source: impl Into<String>,
        unit: impl Into<String>,
        theirs: f64,
        reason: impl Into<String>,
    ) -> Self {
        Self {
            key: key.into(),
            source: source.into(),
            unit: unit.into(),
            ours: None,
            theirs,
            difference: None,
            relative_difference: None,
            tolerance: Tolerance::rel(0.0),
            status: Status::NotReproduced,
            reason: Some(reason.into()),
        }
    }

    /// Attaches the reason for a difference (kept only when the status is not `Matches`).
    pub fn because(mut self, reason: impl Into<String>) -> Self {
        if self.status != Status::Matches {
            self.reason = Some(reason.into());
        }
        self
    }
}

/// Pole counts that describe a model's qualitative dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct PoleCounts {
    /// Real poles with negative real part.
    pub stable_real: usize,
    /// Real poles with non-negative real part.
    pub unstable_real: usize,
    /// Complex poles (each of a pair counted) with negative real part.
    pub stable_complex: usize,
    /// Complex poles with non-negative real part.
    pub unstable_complex: usize,
}

impl PoleCounts {
    /// Counts a pole set. A pole is complex when `|im| > rel_im * |pole|`, so a pair split
    /// by round-off into two nearly equal reals, or a real pole printed with `im = 0.0`,
    /// counts the same way on both sides; `rel_im = 1e-9` suits eigenvalues of well-scaled
    /// matrices.
    pub fn of(poles: &[Complex64], rel_im: f64) -> Self {
        let mut c = Self::default();
        for z in poles {
            let complex = z.im.abs() > rel_im * z.norm();
            let stable = z.re < 0.0;
            match (complex, stable) {
                (false, true) => c.stable_real += 1,
                (false, false) => c.unstable_real += 1,
                (true, true) => c.stable_complex += 1,
                (true, false) => c.unstable_complex += 1,
            }
        }
        c
    }
}

/// Our poles against published poles: structure and the distance of each published pole to
/// our nearest one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoleComparison {
    /// Stable key, `study/poles/name`.
    pub key: String,
    /// Where the published poles are printed.
    pub source: String,
    /// Our poles as `[re, im]`, rad/s.
    #[serde(deserialize_with = "pairs_nan_if_null")]
    pub ours: Vec<[f64; 2]>,
    /// Published poles as `[re, im]`, rad/s.
    #[serde(deserialize_with = "pairs_nan_if_null")]
    pub theirs: Vec<[f64; 2]>,
    /// Our structure.
    pub ours_counts: PoleCounts,
    /// Their structure.
    pub theirs_counts: PoleCounts,
    /// For each published pole, `|ours - theirs| / |theirs|` to our nearest pole (infinite,
    /// written `null`, when we have no pole).
    #[serde(deserialize_with = "vec_nan_if_null")]
    pub nearest_relative_distance: Vec<f64>,
    /// The relative distance within which all poles "match".
    #[serde(deserialize_with = "nan_if_null")]
    pub tolerance_rel: f64,
    /// `Matches` (same structure, every pole within tolerance), `SameSign` (same structure),
    /// `Differs` (different structure).
    pub status: Status,
    /// Why the poles differ, when that is understood.
    pub reason: Option<String>,
}

impl PoleComparison {
    /// Compares pole sets; see [`PoleCounts::of`] for the real/complex decision.
    pub fn new(
        key: impl Into<String>,
        source: impl Into<String>,
        ours: &[Complex64],
        theirs: &[Complex64],
        tolerance_rel: f64,
    ) -> Self {
        const REL_IM: f64 = 1e-9;
        let oc = PoleCounts::of(ours, REL_IM);
        let tc = PoleCounts::of(theirs, REL_IM);
        let nearest: Vec<f64> = theirs
            .iter()
            .map(|t| {
                ours.iter()
                    .map(|o| (o - t).norm() / t.norm().max(f64::MIN_POSITIVE))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let status = if oc != tc || ours.len() != theirs.len() {
            Status::Differs
        } else if nearest.iter().all(|d| *d <= tolerance_rel) {
            Status::Matches
        } else {
            Status::SameSign
        };
        let pairs = |p: &[Complex64]| p.iter().map(|z| [z.re, z.im]).collect();
        Self {
            key: key.into(),
            source: source.into(),
            ours: pairs(ours),
            theirs: pairs(theirs),
            ours_counts: oc,
            theirs_counts: tc,
            nearest_relative_distance: nearest,
            tolerance_rel,
            status,
            reason: None,
        }
    }

    /// Attaches the reason for a difference (kept only when the status is not `Matches`).
    pub fn because(mut self, reason: impl Into<String>) -> Self {
        if self.status != Status::Matches {
            self.reason = Some(reason.into());
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    #[test]
    fn a_deliberately_wrong_value_differs() {
        // 10 % off a value published with a 4 % Cramer-Rao deviation is 2.5 sigma: outside
        // the 2-sigma band, same sign.
        let x = Comparison::new(
            "k",
            "T",
            "1/s",
            -13.53,
            -12.3,
            Tolerance::CramerRao { std_percent: 4.0 },
        );
        assert_eq!(x.status, Status::SameSign);
        // 7 % off is 1.75 sigma: inside.
        let x = Comparison::new(
            "k",
            "T",
            "1/s",
            -13.16,
            -12.3,
            Tolerance::CramerRao { std_percent: 4.0 },
        );
        assert_eq!(x.status, Status::Matches);
        let x = Comparison::new("k", "T", "", 2.0, 1.0, Tolerance::rel(0.05));
        assert_eq!(x.status, Status::SameSign);
        assert_eq!(x.difference, Some(1.0));
        assert_eq!(x.relative_difference, Some(1.0));
    }

    #[test]
    fn a_sign_flip_differs_even_when_small() {
        let x = Comparison::new("k", "T", "", 12.3, -12.3, Tolerance::rel(0.5));
        assert_eq!(x.status, Status::Differs);
        // within a 5 % tolerance of a published zero: matches via the absolute floor only
        let x = Comparison::new(
            "k",
            "T",
            "",
            -1e-4,
            0.0,
            Tolerance::Relative {
                rel: 0.05,
                abs: 1e-3,
            },
        );
        assert_eq!(x.status, Status::Matches);
        assert_eq!(x.relative_difference, None);
        let x = Comparison::new("k", "T", "", f64::NAN, 1.0, Tolerance::rel(1.0));
        assert_eq!(x.status, Status::Differs);
    }

    #[test]
    fn reasons_are_kept_only_for_mismatches() {
        let m = Comparison::new("k", "T", "", 1.0, 1.0, Tolerance::rel(0.0)).because("x");
        assert_eq!(m.reason, None);
        let d = Comparison::new("k", "T", "", -1.0, 1.0, Tolerance::rel(0.0)).because("x");
        assert_eq!(d.reason.as_deref(), Some("x"));
        let n = Comparison::not_reproduced("k", "T", "", 1.0, "needs identification");
        assert_eq!(n.status, Status::NotReproduced);
        assert_eq!(n.ours, None);
    }

    #[test]
    fn pole_structure_mismatch_is_detected() {
        let theirs = [
            c(-38.56, 0.0),
            c(-3.51, 11.26),
            c(-3.51, -11.26),
            c(-4.65, 0.0),
        ];
        // same poles, reordered, within 1 %
        let ours = [
            c(-4.66, 0.0),
            c(-3.52, -11.25),
            c(-38.5, 0.0),
            c(-3.52, 11.25),
        ];
        let p = PoleComparison::new("p", "eq", &ours, &theirs, 0.01);
        assert_eq!(p.status, Status::Matches);
        assert_eq!(
            p.theirs_counts,
            PoleCounts {
                stable_real: 2,
                unstable_real: 0,
                stable_complex: 2,
                unstable_complex: 0,
            }
        );
        // the oscillatory pair moved to the right half plane: structure differs
        let ours = [
            c(-4.66, 0.0),
            c(3.52, -11.25),
            c(-38.5, 0.0),
            c(3.52, 11.25),
        ];
        let p = PoleComparison::new("p", "eq", &ours, &theirs, 0.01);
        assert_eq!(p.status, Status::Differs);
        assert_eq!(p.ours_counts.unstable_complex, 2);
        // the pair split into two reals: structure differs
        let ours = [c(-4.66, 0.0), c(-2.0, 0.0), c(-38.5, 0.0), c(-5.0, 0.0)];
        assert_eq!(
            PoleComparison::new("p", "eq", &ours, &theirs, 0.01).status,
            Status::Differs
        );
        // same structure, poles 20 % away
        let ours = [c(-4.0, 0.0), c(-3.0, -13.0), c(-46.0, 0.0), c(-3.0, 13.0)];
        assert_eq!(
            PoleComparison::new("p", "eq", &ours, &theirs, 0.01).status,
            Status::SameSign
        );
    }
}
