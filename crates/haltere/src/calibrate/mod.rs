//! Physical-parameter identification of a vehicle: the numeric keys of a vehicle file that
//! the dissertation leaves unstated (inertia, hinge position, wing shape, feedback gains)
//! fitted to published or measured numbers of the trimmed, linearized vehicle.
//!
//! A calibration file names the vehicle, the free keys (dotted TOML paths, with bounds; by
//! default the vehicle's allowed range) and the targets: entries of the stroke-averaged
//! linear model (bare airframe or with the static haltere loop of eq 6.3, in the
//! dissertation's sign convention) and trim values, each with its sigma.
//!
//! ```toml
//! vehicle = "drosophila-male"
//! speed_m_s = 0.0
//!
//! [[free]]
//! key = "body.inertia_yy_kg_m2"
//! lower = 1e-13          # optional: the vehicle's allowed range by default
//! upper = 5e-12
//!
//! [[target]]
//! name = "Mq"
//! set = "longitudinal"   # or "lateral"
//! entry = ["q", "q"]     # (row, column) of A, or (row, input) of B
//! haltere = false        # the bare airframe (default) or A - B K
//! value = -6.37
//! sigma_percent = 10.0   # or sigma = ..., in the entry's unit
//! source = "Table 5.1, quasi-steady"
//!
//! [[target]]
//! name = "theta"
//! trim = "theta"         # a trim row: f, Phi, beta, phi_off, u_d (deg for angles) or theta
//! value = 1.58
//! sigma = 1.0
//! ```
//!
//! Targets are taken at the trim by default. With `trimmed = false` they are taken at the
//! vehicle's nominal inputs, with `[inputs]` overriding some (`f` in Hz, angles in deg),
//! at zero attitude and body velocity, untrimmed: the derivatives of the averaged loads as
//! Chapter 5 evaluates Table 5.1 (trim rows are then refused).
//!
//! Targets published at other conditions name a `[[condition]]` (its own `speed_m_s`,
//! `trimmed` and `inputs`; the file's fields above are the default condition), so that one
//! fit weighs them all at once, where stages would fit them one after the other:
//!
//! ```toml
//! [[condition]]
//! name = "table-5-1"
//! trimmed = false
//! inputs = { f = 200.0, Phi = 74.9 }
//!
//! [[target]]
//! name = "Mq, Table 5.1"
//! condition = "table-5-1"
//! entry = ["q", "q"]
//! value = -6.37
//! sigma_percent = 10.0
//! ```
//!
//! The cost is half the sum of squared normalized residuals `(model - value) / sigma`,
//! minimized by Levenberg-Marquardt (the `levenberg-marquardt` crate, after Moré 1978) over
//! transformed parameters that keep each key inside its bounds (a logistic map between
//! finite bounds, logarithmic for positive ones; an exponential for a half-open range).
//! The Jacobian is by central differences in the transformed parameters.
//!
//! At the optimum the Cramer-Rao bounds are the square roots of the diagonal of
//! `(J^T J)^-1` with `J` the Jacobian of the normalized residuals in the keys' own units
//! (Tischler & Remple 2006, eq 11.39, with the targets' sigmas as measurement deviations);
//! the correlation matrix, the rank and condition number of the sensitivity matrix (its
//! columns scaled by the parameter values) and every pair with |correlation| > 0.95 are
//! reported. A parameter that the targets cannot determine (the sensitivity matrix loses
//! rank along it) is reported as unidentifiable, fixed at its starting value, and the rest
//! fitted again: it is never silently returned as fitted. Targets that no setting of the
//! keys meets together are reported as [`Conflict`]s: the pairs whose shares of the cost
//! pull the keys in opposite directions at the optimum.
//!
//! Recorded flight is a target too: a `[[record]]` gives a CSV record and a structure file,
//! and the vehicle's linearized frequency responses are fitted to the record's with the
//! CIFER cost ([`record`]).

use anyhow::{Context, Result, anyhow, bail, ensure};
use haltere_flight::Vehicle;
use haltere_flight::average::{AverageSettings, Averager};
use haltere_flight::linearize::{StateSet, linearize};
use haltere_flight::trim::{Trim, TrimRequest, trim};
use haltere_lti::StateSpace;
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use serde::{Deserialize, Serialize};

use crate::studies::convention::dissertation_convention;

pub mod record;
pub use record::{RecordFit, RecordResponse, RecordTarget};

/// Correlations above this magnitude are reported as pairs the targets cannot separate
/// well (the CIFER guideline of Tischler & Remple 2006, sec 11.6).
pub const HIGH_CORRELATION: f64 = 0.95;

/// Singular values of the column-scaled sensitivity matrix below this fraction of the
/// largest one count as lost rank. The sensitivities are central differences of a model
/// whose trim converges to 1e-10 with a step of 1e-4, so each carries noise
/// of about 1e-10 / 1e-4 = 1e-6 of its scale: a direction weaker than that cannot be told
/// from none. (An exact invariance, such as mass, inertias and wing area scaled together,
/// which leaves every derivative per unit mass and the trim unchanged, shows up near 1e-8.)
pub const RANK_TOLERANCE: f64 = 1e-6;

/// A free key.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Free {
    /// Dotted TOML path of a numeric vehicle key.
    pub key: String,
    /// Lower bound, in the key's unit (default: the vehicle's allowed range).
    pub lower: Option<f64>,
    /// Upper bound (default: the vehicle's allowed range).
    pub upper: Option<f64>,
}

/// One number the calibrated vehicle should reproduce.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// Name in reports.
    pub name: String,
    /// `longitudinal` or `lateral`, for an `entry` target.
    pub set: Option<String>,
    /// `(row, column)` of the linear model: a state and a state (A) or an input (B).
    pub entry: Option<[String; 2]>,
    /// With the static haltere loop (A - B K, eq 6.3) instead of the bare airframe.
    #[serde(default)]
    pub haltere: bool,
    /// A trim row instead: `f` (Hz), `Phi`, `beta`, `phi_off`, `u_d` (deg) or `theta` (deg).
    pub trim: Option<String>,
    /// The value to reproduce.
    pub value: f64,
    /// Its standard deviation, in its unit.
    pub sigma: Option<f64>,
    /// Its standard deviation, in percent of `value`.
    pub sigma_percent: Option<f64>,
    /// Where the value comes from.
    #[serde(default)]
    pub source: String,
    /// The `[[condition]]` it is taken at (default: the file's own speed, trim and inputs).
    pub condition: Option<String>,
}

/// A flight condition that targets may name: one calibration can then fit numbers published
/// at several speeds, or untrimmed and trimmed ones together (Table 5.1 beside Table 3.5),
/// where stages fit them one after the other.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Condition {
    /// Name that targets give as `condition`.
    pub name: String,
    /// Flight speed of the trim, m/s.
    #[serde(default)]
    pub speed_m_s: f64,
    /// At the trim (default), or at fixed inputs, untrimmed.
    #[serde(default = "yes")]
    pub trimmed: bool,
    /// With `trimmed = false`: inputs by name (`f` in Hz, angles in deg) over the nominal.
    #[serde(default)]
    pub inputs: std::collections::BTreeMap<String, f64>,
}

/// A calibration file.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Vehicle name or path.
    pub vehicle: String,
    /// Flight speed of the trim, m/s.
    #[serde(default)]
    pub speed_m_s: f64,
    /// Time steps per stroke of the averaging (default: the model's).
    pub time_steps: Option<usize>,
    /// Blade elements per wing (default: the model's).
    pub blade_elements: Option<usize>,
    /// Take the targets at the trim (default) or, when false, at fixed inputs, untrimmed.
    #[serde(default = "yes")]
    pub trimmed: bool,
    /// With `trimmed = false`: inputs by name (`f` in Hz, angles in deg) over the nominal.
    #[serde(default)]
    pub inputs: std::collections::BTreeMap<String, f64>,
    /// Further flight conditions, by name (the file's own fields above are the default one).
    #[serde(default)]
    pub condition: Vec<Condition>,
    /// The free keys.
    pub free: Vec<Free>,
    /// The targets.
    #[serde(default)]
    pub target: Vec<Target>,
    /// Recorded flights to reproduce ([`record`]).
    #[serde(default)]
    pub record: Vec<RecordTarget>,
    /// The folder that records' paths are relative to: the calibration file's, when it
    /// was loaded from one ([`Spec::load`]), else the working folder.
    #[serde(skip)]
    pub base_dir: std::path::PathBuf,
}

fn yes() -> bool {
    true
}

impl Spec {
    /// Parses and checks a calibration file; `source` names it in errors.
    ///
    /// # Errors
    /// Malformed TOML, unknown keys, no free key or target, a target without exactly one
    /// of `entry`/`trim`, without a positive finite sigma, or with an unknown set.
    pub fn parse(text: &str, source: &str) -> Result<Self> {
        let s: Spec = toml::from_str(text).with_context(|| format!("calibration file {source}"))?;
        ensure!(!s.free.is_empty(), "{source}: no [[free]] key to fit");
        ensure!(
            !s.target.is_empty() || !s.record.is_empty(),
            "{source}: no [[target]] or [[record]] to fit to"
        );
        for f in &s.free {
            if let (Some(lo), Some(hi)) = (f.lower, f.upper) {
                ensure!(
                    lo < hi,
                    "{source}: free {}: lower = {lo} must be below upper = {hi}",
                    f.key
                );
            }
        }
        for (i, c) in s.condition.iter().enumerate() {
            ensure!(
                !c.name.is_empty() && !s.condition[..i].iter().any(|d| d.name == c.name),
                "{source}: [[condition]] name = {:?} must be non-empty and unique",
                c.name
            );
        }
        let conditions = || {
            s.condition
                .iter()
                .map(|d| d.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        for t in &s.target {
            if let Some(c) = &t.condition {
                ensure!(
                    s.condition.iter().any(|d| d.name == *c),
                    "{source}: target {}: condition = {c:?} names no [[condition]] (have: {})",
                    t.name,
                    conditions()
                );
            }
        }
        for (i, r) in s.record.iter().enumerate() {
            ensure!(
                !r.name.is_empty() && !s.record[..i].iter().any(|d| d.name == r.name),
                "{source}: [[record]] name = {:?} must be non-empty and unique",
                r.name
            );
            if let Some(c) = &r.condition {
                ensure!(
                    s.condition.iter().any(|d| d.name == *c),
                    "{source}: record {}: condition = {c:?} names no [[condition]] (have: {})",
                    r.name,
                    conditions()
                );
            }
            record_set(r).with_context(|| format!("{source}: record {}", r.name))?;
            ensure!(
                matches!(r.haltere_loop.as_deref(), None | Some("flown" | "static")),
                "{source}: record {}: haltere_loop = {:?}; expected \"flown\" or \"static\"",
                r.name,
                r.haltere_loop.as_deref().unwrap_or_default()
            );
            ensure!(
                r.haltere || r.haltere_loop.is_none(),
                "{source}: record {}: haltere_loop applies only with haltere = true",
                r.name
            );
        }
        for k in 0..=s.condition.len() {
            let p = s.point(k);
            let label = if k == 0 {
                source.to_string()
            } else {
                format!("{source}: [[condition]] {}", p.name)
            };
            let trims = s
                .target
                .iter()
                .any(|t| t.trim.is_some() && s.point_index(t) == k);
            ensure!(
                p.trimmed || !trims,
                "{label}: trim targets need trimmed = true"
            );
            ensure!(
                p.speed_m_s.is_finite() && p.speed_m_s >= 0.0,
                "{label}: speed_m_s = {} must be in [0, inf)",
                p.speed_m_s
            );
            ensure!(
                p.trimmed || p.speed_m_s == 0.0,
                "{label}: trimmed = false is taken in hover; speed_m_s = {} must be 0",
                p.speed_m_s
            );
            ensure!(
                p.inputs.is_empty() || !p.trimmed,
                "{label}: [inputs] apply only with trimmed = false"
            );
            for (name, value) in p.inputs {
                let known = haltere_flight::kinematics::Input::from_name(name).is_some();
                ensure!(
                    known,
                    "{label}: [inputs] {name}: not an input name (f, Phi, beta, phi_off, u_d, ...)"
                );
                ensure!(
                    value.is_finite(),
                    "{label}: [inputs] {name} = {value} must be finite"
                );
            }
        }
        for t in &s.target {
            let n = &t.name;
            ensure!(
                t.entry.is_some() != t.trim.is_some(),
                "{source}: target {n}: give exactly one of entry = [row, column] or trim = \"name\""
            );
            if t.entry.is_some() {
                set_of(t).with_context(|| format!("{source}: target {n}"))?;
            }
            ensure!(
                t.value.is_finite(),
                "{source}: target {n}: value = {} must be finite",
                t.value
            );
            let sigma = t.sigma_abs();
            ensure!(
                sigma.is_finite() && sigma > 0.0,
                "{source}: target {n}: sigma = {sigma} must be in (0, inf) (give sigma or \
                 sigma_percent of a non-zero value)"
            );
        }
        Ok(s)
    }

    /// Flight condition `k`: 0 is the file's own fields, `k > 0` its `k`-th `[[condition]]`.
    fn point(&self, k: usize) -> Point<'_> {
        match k {
            0 => Point {
                name: "",
                speed_m_s: self.speed_m_s,
                trimmed: self.trimmed,
                inputs: &self.inputs,
            },
            k => {
                let c = &self.condition[k - 1];
                Point {
                    name: &c.name,
                    speed_m_s: c.speed_m_s,
                    trimmed: c.trimmed,
                    inputs: &c.inputs,
                }
            }
        }
    }

    /// The index of the condition a target is taken at (0 when it names none, or an unknown
    /// one, which [`Spec::parse`] refuses).
    fn point_index(&self, t: &Target) -> usize {
        self.condition_index(t.condition.as_deref())
    }

    /// The index of the condition named `name` (0 for none, or an unknown one).
    fn condition_index(&self, name: Option<&str>) -> usize {
        name.and_then(|c| self.condition.iter().position(|d| d.name == c))
            .map_or(0, |i| i + 1)
    }

    /// Reads a calibration file.
    ///
    /// # Errors
    /// Unreadable or invalid files.
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut s = Self::parse(&text, &path.display().to_string())?;
        s.base_dir = path
            .parent()
            .unwrap_or(std::path::Path::new(""))
            .to_path_buf();
        Ok(s)
    }

    /// The index of the condition a record was flown at (0 for the file's own).
    fn record_point_index(&self, r: &RecordTarget) -> usize {
        self.condition_index(r.condition.as_deref())
    }
}

/// One flight condition of a calibration file, the file's own or a named `[[condition]]`.
struct Point<'a> {
    name: &'a str,
    speed_m_s: f64,
    trimmed: bool,
    inputs: &'a std::collections::BTreeMap<String, f64>,
}

impl Target {
    /// The absolute sigma.
    pub fn sigma_abs(&self) -> f64 {
        match (self.sigma, self.sigma_percent) {
            (Some(s), _) => s,
            (None, Some(p)) => p / 100.0 * self.value.abs(),
            (None, None) => f64::NAN,
        }
    }
}

fn set_of(t: &Target) -> Result<StateSet> {
    set_named(t.set.as_deref())
}

fn record_set(r: &RecordTarget) -> Result<StateSet> {
    set_named(r.set.as_deref())
}

fn set_named(set: Option<&str>) -> Result<StateSet> {
    match set.unwrap_or("longitudinal") {
        "longitudinal" => Ok(StateSet::Longitudinal),
        "lateral" => Ok(StateSet::Lateral),
        other => bail!("set = {other:?}; expected \"longitudinal\" or \"lateral\""),
    }
}

/// Below this `dx/dz` in units of the range, the bound-keeping map is taken as flat (1e-9:
/// a central-difference step of 1e-4 in `z` would move the key by 1e-13 of its range).
const SATURATED: f64 = 1e-9;

/// How a transformed parameter `z` maps to a key's value inside its bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Map {
    /// `x = lo + (hi - lo) s(z)`, `s` the logistic function; in `ln x` when `log`.
    Logistic { lo: f64, hi: f64, log: bool },
    /// `x = lo + scale e^z` for `(lo, inf)`.
    Above { lo: f64, scale: f64 },
    /// `x = hi - scale e^z` for `(-inf, hi)`.
    Below { hi: f64, scale: f64 },
}

fn logistic(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

impl Map {
    fn new(lo: f64, hi: f64, x0: f64) -> Result<Self> {
        ensure!(
            x0 > lo && x0 < hi,
            "the starting value {x0} is not strictly inside the bounds ({lo}, {hi})"
        );
        Ok(match (lo.is_finite(), hi.is_finite()) {
            (true, true) => Map::Logistic {
                lo,
                hi,
                log: lo > 0.0,
            },
            (true, false) => Map::Above {
                lo,
                scale: (x0 - lo).abs(),
            },
            (false, true) => Map::Below {
                hi,
                scale: (hi - x0).abs(),
            },
            (false, false) => bail!("a parameter needs at least one finite bound"),
        })
    }

    fn x(&self, z: f64) -> f64 {
        match *self {
            Map::Logistic { lo, hi, log: true } => {
                (lo.ln() + (hi.ln() - lo.ln()) * logistic(z)).exp()
            }
            Map::Logistic { lo, hi, log: false } => lo + (hi - lo) * logistic(z),
            Map::Above { lo, scale } => lo + scale * z.exp(),
            Map::Below { hi, scale } => hi - scale * z.exp(),
        }
    }

    fn z(&self, x: f64) -> f64 {
        let logit = |s: f64| (s / (1.0 - s)).ln();
        match *self {
            Map::Logistic { lo, hi, log: true } => logit((x.ln() - lo.ln()) / (hi.ln() - lo.ln())),
            Map::Logistic { lo, hi, log: false } => logit((x - lo) / (hi - lo)),
            Map::Above { lo, scale } => ((x - lo) / scale).ln(),
            Map::Below { hi, scale } => ((hi - x) / scale).ln(),
        }
    }

    /// Whether the map is flat at `z` (a logistic beyond about 20 of its scales): the key is
    /// on its bound, and a step in `z` no longer moves it.
    fn saturated(&self, z: f64) -> bool {
        match *self {
            Map::Logistic { .. } => {
                let s = logistic(z);
                s * (1.0 - s) < SATURATED
            }
            Map::Above { .. } | Map::Below { .. } => z.exp() < SATURATED,
        }
    }

    /// `dx/dz` at `z`.
    fn slope(&self, z: f64) -> f64 {
        let s = logistic(z);
        match *self {
            Map::Logistic { lo, hi, log: true } => self.x(z) * (hi.ln() - lo.ln()) * s * (1.0 - s),
            Map::Logistic { lo, hi, log: false } => (hi - lo) * s * (1.0 - s),
            Map::Above { scale, .. } => scale * z.exp(),
            Map::Below { scale, .. } => -scale * z.exp(),
        }
    }
}

/// The allowed range of a vehicle key, as its validation states it. The ranges live in the
/// validation code, which formats them as `must be in (lo, hi)` or `[lo, hi]`; a NaN value
/// is refused by every check, so asking for one returns the key's range.
///
/// # Errors
/// A key that is not numeric, not in the file, or not range-checked.
pub fn allowed_range(v: &Vehicle, key: &str) -> Result<(f64, f64)> {
    let e = match v.with_params(&[(key, toml::Value::Float(f64::NAN))]) {
        Ok(_) => bail!("{key} has no allowed range to take as bounds; give lower and upper"),
        Err(e) => e,
    };
    let haltere_flight::FlightError::OutOfRange {
        allowed, key: k, ..
    } = &e
    else {
        bail!("{key}: {e}");
    };
    ensure!(k == key, "{key}: {e}");
    let inner = allowed
        .strip_prefix("must be in ")
        .and_then(|s| s.get(1..s.len().saturating_sub(1)))
        .ok_or_else(|| anyhow!("{key}: cannot read the range from {allowed:?}"))?;
    let (a, b) = inner
        .split_once(", ")
        .ok_or_else(|| anyhow!("{key}: cannot read the range from {allowed:?}"))?;
    let num = |s: &str| -> Result<f64> {
        match s {
            "inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            s => s
                .parse()
                .map_err(|_| anyhow!("{key}: cannot read the range from {allowed:?}")),
        }
    };
    Ok((num(a)?, num(b)?))
}

/// The value of a numeric key of a vehicle.
///
/// # Errors
/// A path that does not lead to a number.
pub fn key_value(v: &Vehicle, key: &str) -> Result<f64> {
    let doc = toml::Table::try_from(&v.spec)?;
    let mut cur = &toml::Value::Table(doc);
    for part in key.split('.') {
        cur = cur
            .get(part)
            .ok_or_else(|| anyhow!("{}: no key {key}", v.name()))?;
    }
    match cur {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => bail!("{}: {key} = {other} is not a number", v.name()),
    }
}

/// What the model gives for every target and record, at given key values.
struct Model<'a> {
    spec: &'a Spec,
    base: &'a Vehicle,
    keys: Vec<String>,
    settings: AverageSettings,
    /// The records, their responses estimated.
    records: Vec<record::Prepared>,
    /// The condition of each record.
    record_points: Vec<usize>,
    /// The pooled standard deviation each record's weighted errors are divided by.
    record_sd: Vec<std::cell::Cell<f64>>,
}

/// The model's value of every target, and every record's misfit (its errors not yet
/// divided by its standard deviation).
#[derive(Debug, Clone)]
struct Evaluated {
    values: Vec<f64>,
    records: Vec<record::Misfit>,
}

impl<'a> Model<'a> {
    /// The model of `spec`'s targets and records for `keys` of `base`, each record's
    /// responses estimated (its weight 1 until the fit sets it).
    fn new(
        spec: &'a Spec,
        base: &'a Vehicle,
        keys: Vec<String>,
        settings: AverageSettings,
    ) -> Result<Self> {
        let records = spec
            .record
            .iter()
            .map(|r| record::prepare(r, &spec.base_dir, record_set(r)?))
            .collect::<Result<Vec<_>>>()?;
        Ok(Model {
            spec,
            base,
            keys,
            settings,
            record_points: spec
                .record
                .iter()
                .map(|r| spec.record_point_index(r))
                .collect(),
            record_sd: vec![std::cell::Cell::new(1.0); records.len()],
            records,
        })
    }

    fn vehicle(&self, x: &[f64]) -> Result<Vehicle> {
        let overrides: Vec<(&str, toml::Value)> = self
            .keys
            .iter()
            .zip(x)
            .map(|(k, v)| (k.as_str(), toml::Value::Float(*v)))
            .collect();
        Ok(self.base.with_params(&overrides)?)
    }

    fn eval(&self, x: &[f64]) -> Result<Evaluated> {
        let v = self.vehicle(x)?;
        let avg = Averager::new(&v, self.settings)?;
        let mut out = Evaluated {
            values: vec![f64::NAN; self.spec.target.len()],
            records: vec![record::Misfit::default(); self.records.len()],
        };
        for k in 0..=self.spec.condition.len() {
            let targets: Vec<usize> = (0..self.spec.target.len())
                .filter(|&i| self.spec.point_index(&self.spec.target[i]) == k)
                .collect();
            let records: Vec<usize> = (0..self.records.len())
                .filter(|&i| self.record_points[i] == k)
                .collect();
            if targets.is_empty() && records.is_empty() {
                continue;
            }
            let point = self.spec.point(k);
            let at = if point.name.is_empty() {
                String::new()
            } else {
                format!("condition {}: ", point.name)
            };
            let t = operating_point(&v, &avg, &point)
                .with_context(|| format!("{at}the operating point"))?;
            let mut models = Models::default();
            for i in targets {
                let target = &self.spec.target[i];
                out.values[i] = target_value(&v, &avg, &t, target, &mut models)
                    .with_context(|| format!("{at}target {}", target.name))?;
            }
            let period_s = 1.0 / t.inputs.get(haltere_flight::kinematics::Input::F);
            for i in records {
                let r = &self.records[i];
                let lin = bare_model(&avg, &t, r.set, &mut models)?;
                out.records[i] = record::residuals(r, &v, &lin, period_s)
                    .with_context(|| format!("{at}record {}", r.name))?;
            }
        }
        Ok(out)
    }

    /// The targets' normalized residuals, then each record's weighted errors over its
    /// standard deviation.
    fn normalized(&self, e: &Evaluated) -> Vec<f64> {
        let mut r: Vec<f64> = e
            .values
            .iter()
            .zip(&self.spec.target)
            .map(|(m, t)| (m - t.value) / t.sigma_abs())
            .collect();
        for (misfit, sd) in e.records.iter().zip(&self.record_sd) {
            r.extend(misfit.errors.iter().map(|x| x / sd.get()));
        }
        r
    }

    fn residuals(&self, x: &[f64]) -> Result<Vec<f64>> {
        Ok(self.normalized(&self.eval(x)?))
    }

    /// Half the sum of the squared residuals of an evaluation.
    fn cost(&self, e: &Evaluated) -> f64 {
        0.5 * self.normalized(e).iter().map(|r| r * r).sum::<f64>()
    }
}

/// The trim at a condition's speed or, untrimmed, the given inputs at zero attitude and body
/// velocity (the trim then only supplies the rest of the record; its residuals are not used).
fn operating_point(v: &Vehicle, avg: &Averager, point: &Point<'_>) -> Result<Trim> {
    let mut t = trim(avg, &TrimRequest::for_vehicle(v, point.speed_m_s))?;
    if !point.trimmed {
        let mut inputs = v.nominal_inputs();
        for (name, value) in point.inputs {
            let input = haltere_flight::kinematics::Input::from_name(name)
                .ok_or_else(|| anyhow!("[inputs] {name}: not an input"))?;
            let si = if input.unit() == "rad" {
                value.to_radians()
            } else {
                *value
            };
            inputs.set(input, si);
        }
        t.inputs = inputs;
        t.theta_rad = 0.0;
        t.velocity_m_s = [0.0; 3];
    }
    Ok(t)
}

/// What the model gives for one target at an operating point; `models` keeps the linear
/// models already made there, by set and loop.
fn target_value(
    v: &Vehicle,
    avg: &Averager,
    t: &Trim,
    target: &Target,
    models: &mut Models,
) -> Result<f64> {
    if let Some(name) = &target.trim {
        let (_, value, unit) = t
            .rows()
            .into_iter()
            .find(|(n, ..)| n == name)
            .ok_or_else(|| {
                anyhow!(
                    "no trim row {name:?}; rows: {}",
                    t.rows().iter().map(|r| r.0).collect::<Vec<_>>().join(", ")
                )
            })?;
        return Ok(if unit == "rad" {
            value.to_degrees()
        } else {
            value
        });
    }
    let set = set_of(target)?;
    if let Some((.., ss)) = models
        .converted
        .iter()
        .find(|(s, h, _)| *s == set && *h == target.haltere)
    {
        return entry_of(ss, target);
    }
    let lin = bare_model(avg, t, set, models)?;
    let lin = if target.haltere {
        crate::derivatives::haltere_on(v, &lin)?
    } else {
        lin
    };
    let ss = dissertation_convention(lin)?;
    let value = entry_of(&ss, target);
    models.converted.push((set, target.haltere, ss));
    value
}

/// The bare airframe of `set` at `t`, in the simulator's convention: linearized once per
/// operating point, whichever target or record asks first.
fn bare_model(avg: &Averager, t: &Trim, set: StateSet, models: &mut Models) -> Result<StateSpace> {
    if let Some((_, lin)) = models.bare.iter().find(|(s, _)| *s == set) {
        return Ok(lin.clone());
    }
    let (lin, _) = linearize(avg, t, set)?;
    let lin = match set {
        StateSet::Lateral => lin.subsystem(&["v", "p", "phi", "r"], &["Phi_d", "beta_d"])?,
        _ => lin.subsystem(&["u", "w", "q", "theta"], &["Phi", "beta", "phi_off"])?,
    };
    models.bare.push((set, lin.clone()));
    Ok(lin)
}

fn entry_of(ss: &StateSpace, target: &Target) -> Result<f64> {
    let [row, col] = target.entry.as_ref().ok_or_else(|| anyhow!("no entry"))?;
    Ok(ss.entry(row, col)?)
}

/// The linear models made at one operating point: each set's bare airframe as linearized,
/// and the models targets asked for, by set and loop, in the dissertation's convention.
#[derive(Default)]
struct Models {
    bare: Vec<(StateSet, StateSpace)>,
    converted: Vec<(StateSet, bool, StateSpace)>,
}

/// The scale of a key's sensitivity column: its value, so that columns are per relative
/// change; for a key at or near zero (a hinge on the axis), its range, when finite.
fn column_scale(x: f64, [lo, hi]: [f64; 2]) -> f64 {
    let span = hi - lo;
    if span.is_finite() && x.abs() < 1e-6 * span {
        span
    } else {
        x.abs().max(f64::MIN_POSITIVE)
    }
}

/// Iterations allowed to an SVD of the sensitivities (nalgebra's default is unbounded); a
/// well-posed matrix of this size converges in a few dozen.
const SVD_ITERATIONS: usize = 10_000;

/// The sensitivity of the normalized residuals to key `i` at `x`, by a one-sided difference
/// of 1e-4 of its range (or of its value, for a half-open range) toward the inside.
fn inward_sensitivity(
    model: &Model<'_>,
    x: &[f64],
    i: usize,
    [lo, hi]: [f64; 2],
) -> Result<DVector<f64>> {
    let span = if lo.is_finite() && hi.is_finite() {
        hi - lo
    } else {
        x[i].abs().max(f64::MIN_POSITIVE)
    };
    let h = if (x[i] - lo).abs() <= (hi - x[i]).abs() {
        DIFF_STEP * span
    } else {
        -DIFF_STEP * span
    };
    let r0 = model.residuals(x)?;
    let mut xs = x.to_vec();
    xs[i] += h;
    let r1 = model.residuals(&xs)?;
    Ok(DVector::from_iterator(
        r0.len(),
        r0.iter().zip(&r1).map(|(a, b)| (b - a) / h),
    ))
}

/// Steps of the central differences in the transformed parameters: the trim converges to
/// 1e-10, so a step of 1e-4 keeps its noise (1e-10 / 1e-4) far below the derivative while
/// the O(h^2) truncation stays near 1e-8 of it.
const DIFF_STEP: f64 = 1e-4;

struct Problem<'a> {
    model: &'a Model<'a>,
    maps: Vec<Map>,
    /// Which keys are free in this fit; the rest stay at `x_fixed`.
    free: Vec<usize>,
    x_fixed: Vec<f64>,
    z: DVector<f64>,
    cache: Option<(DVector<f64>, DMatrix<f64>)>,
    error: Option<String>,
    evaluations: usize,
    /// Told the running count of model evaluations (`offset` of them made before this fit).
    progress: &'a dyn Fn(usize),
    offset: usize,
}

impl Problem<'_> {
    fn x_of(&self, z: &DVector<f64>) -> Vec<f64> {
        let mut x = self.x_fixed.clone();
        for (k, &i) in self.free.iter().enumerate() {
            x[i] = self.maps[i].x(z[k]);
        }
        x
    }

    fn evaluate(&mut self, z: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let r0 = self.model.residuals(&self.x_of(z))?;
        let mut j = DMatrix::zeros(r0.len(), self.free.len());
        for k in 0..self.free.len() {
            let mut zp = z.clone();
            let mut zm = z.clone();
            zp[k] += DIFF_STEP;
            zm[k] -= DIFF_STEP;
            let rp = self.model.residuals(&self.x_of(&zp))?;
            let rm = self.model.residuals(&self.x_of(&zm))?;
            for i in 0..r0.len() {
                j[(i, k)] = (rp[i] - rm[i]) / (2.0 * DIFF_STEP);
            }
        }
        self.evaluations += 1 + 2 * self.free.len();
        (self.progress)(self.offset + self.evaluations);
        Ok((DVector::from_vec(r0), j))
    }
}

impl levenberg_marquardt::LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, z: &DVector<f64>) {
        self.z = z.clone();
        self.cache = match self.evaluate(z) {
            Ok(c) => Some(c),
            Err(e) => {
                // The optimizer treats a missing residual as a failed step and backs off;
                // the reason is kept in case the start itself fails.
                self.error = Some(format!("{e:#}"));
                None
            }
        };
    }

    fn params(&self) -> DVector<f64> {
        self.z.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.cache.as_ref().map(|(r, _)| r.clone())
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.cache.as_ref().map(|(_, j)| j.clone())
    }
}

/// One fitted key.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Fitted {
    /// The key.
    pub key: String,
    /// Its value in the vehicle file.
    pub start: f64,
    /// The calibrated value (the start, when unidentifiable).
    pub value: f64,
    /// Bounds used.
    pub bounds: [f64; 2],
    /// Cramer-Rao standard deviation, in the key's unit (NaN when unidentifiable).
    pub cr: f64,
    /// The same in percent of the value.
    pub cr_percent: f64,
    /// Whether the targets determine it; when not, it is fixed at `start`.
    pub identifiable: bool,
    /// True when the value sits within 1e-6 of its range of a bound (the bound, not the
    /// targets, decided it).
    pub at_bound: bool,
}

/// One target after the fit.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Residual {
    /// Target name.
    pub name: String,
    /// Where its value comes from.
    pub source: String,
    /// The value.
    pub value: f64,
    /// Its sigma.
    pub sigma: f64,
    /// The model before the fit.
    pub start_model: f64,
    /// The calibrated model.
    pub model: f64,
    /// `(model - value) / sigma`.
    pub normalized: f64,
}

/// Two targets that pull the keys in opposite directions at the optimum: the change of the
/// keys that lowers one's misfit raises the other's.
///
/// With `g_i` the gradient of target `i`'s normalized residual `r_i` in the identifiable keys'
/// relative changes, `p_i = r_i g_i` is the gradient of its share `r_i^2 / 2` of the cost. At
/// an optimum inside the bounds the `p_i` sum to zero, so whenever targets are missed some
/// must oppose: those are the entries that no setting of these keys meets at once.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Conflict {
    /// One target.
    pub a: String,
    /// The target it pulls against.
    pub b: String,
    /// Cosine of the angle between `p_a` and `p_b` (-1: exactly opposed).
    pub cosine: f64,
    /// `-p_a . p_b`: how strongly they oppose, in the cost's units per unit relative change.
    pub strength: f64,
}

/// Opposed pairs are listed when the cosine of their pulls is below this (120 deg apart).
pub const CONFLICT_COSINE: f64 = -0.5;

/// The opposed pairs among the targets, strongest first (at most `max`).
fn conflicts(
    groups: &[(String, std::ops::Range<usize>)],
    residuals: &[f64],
    jacobian: &DMatrix<f64>,
    max: usize,
) -> Vec<Conflict> {
    let names: Vec<&str> = groups.iter().map(|g| g.0.as_str()).collect();
    let pulls: Vec<DVector<f64>> = groups
        .iter()
        .map(|(_, rows)| {
            rows.clone()
                .map(|i| jacobian.row(i).transpose() * residuals[i])
                .fold(DVector::zeros(jacobian.ncols()), |a, b| a + b)
        })
        .collect();
    let mut out = Vec::new();
    for i in 0..pulls.len() {
        for j in i + 1..pulls.len() {
            let dot = pulls[i].dot(&pulls[j]);
            let norm = pulls[i].norm() * pulls[j].norm();
            if norm > 0.0 && dot / norm < CONFLICT_COSINE {
                out.push(Conflict {
                    a: names[i].to_string(),
                    b: names[j].to_string(),
                    cosine: dot / norm,
                    strength: -dot,
                });
            }
        }
    }
    out.sort_by(|x, y| y.strength.total_cmp(&x.strength));
    out.truncate(max);
    out
}

/// The outcome of a calibration.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Calibration {
    /// Vehicle calibrated.
    pub vehicle: String,
    /// The keys.
    pub parameters: Vec<Fitted>,
    /// The targets.
    pub residuals: Vec<Residual>,
    /// Half the sum of squared normalized residuals, before and after.
    pub cost_start: f64,
    /// After the fit.
    pub cost: f64,
    /// Correlation matrix of the identifiable keys, in `parameters` order (NaN rows and
    /// columns for unidentifiable ones).
    pub correlation: Vec<Vec<f64>>,
    /// Pairs of keys with |correlation| above [`HIGH_CORRELATION`].
    pub high_correlations: Vec<(String, String, f64)>,
    /// Targets that pull against each other at the optimum, strongest first (at most 12);
    /// a record's transfer functions count as one target each.
    pub conflicts: Vec<Conflict>,
    /// The records after the fit.
    pub records: Vec<RecordFit>,
    /// Rank of the column-scaled sensitivity matrix of all the keys at the optimum.
    pub rank: usize,
    /// Its condition number (largest over smallest singular value).
    pub condition: f64,
    /// Model evaluations (trims and linearizations) used.
    pub evaluations: usize,
}

/// Runs a calibration; `progress` is told the number of model evaluations so far.
///
/// # Errors
/// An unknown vehicle or key, a start outside the bounds, a vehicle that cannot trim or
/// linearize at the start.
pub fn calibrate(spec: &Spec, progress: &dyn Fn(usize)) -> Result<Calibration> {
    let base = Vehicle::load(&spec.vehicle)?;
    calibrate_vehicle(spec, &base, progress)
}

/// Runs a calibration from `base` instead of the vehicle that `spec` names: a later stage
/// of a staged calibration starts from the vehicle the stage before it calibrated (the
/// longitudinal keys fitted untrimmed to Table 5.1, say, then the lateral ones at trim).
///
/// # Errors
/// As [`calibrate`].
pub fn calibrate_vehicle(
    spec: &Spec,
    base: &Vehicle,
    progress: &dyn Fn(usize),
) -> Result<Calibration> {
    let mut settings = AverageSettings::default();
    if let Some(n) = spec.time_steps {
        settings.time_steps = n;
    }
    if let Some(n) = spec.blade_elements {
        settings.blade_elements = n;
    }
    let keys: Vec<String> = spec.free.iter().map(|f| f.key.clone()).collect();
    let x0: Vec<f64> = keys
        .iter()
        .map(|k| key_value(base, k))
        .collect::<Result<_>>()?;
    let mut maps = Vec::new();
    let mut bounds = Vec::new();
    for (f, &x) in spec.free.iter().zip(&x0) {
        let (lo, hi) = match (f.lower, f.upper) {
            (Some(lo), Some(hi)) => (lo, hi),
            (lo, hi) => {
                let (alo, ahi) = allowed_range(base, &f.key)?;
                (lo.unwrap_or(alo), hi.unwrap_or(ahi))
            }
        };
        maps.push(Map::new(lo, hi, x).with_context(|| format!("free key {}", f.key))?);
        bounds.push([lo, hi]);
    }
    let model = Model::new(spec, base, keys.clone(), settings)?;
    let start = model.eval(&x0).context("the vehicle as it is")?;
    for (sd, misfit) in model.record_sd.iter().zip(&start.records) {
        sd.set(record::pooled_sd(&misfit.errors, keys.len()));
    }
    let mut free: Vec<usize> = (0..keys.len()).collect();
    let mut identifiable = vec![true; keys.len()];
    // Keys the fit drove onto a bound, held there (their value in `x_base`).
    let mut pinned = vec![false; keys.len()];
    let mut x_base = x0.clone();
    let mut evaluations = 1;
    let mut passes = 0;
    // Fits until the records' weights settle (one fit without records).
    let (x, j_x) = loop {
        let (x, mut j_x) = loop {
            let mut p = Problem {
                model: &model,
                maps: maps.clone(),
                free: free.clone(),
                x_fixed: x_base.clone(),
                z: DVector::zeros(free.len()),
                cache: None,
                error: None,
                evaluations: 0,
                progress,
                offset: evaluations,
            };
            let z0 = DVector::from_iterator(free.len(), free.iter().map(|&i| maps[i].z(x_base[i])));
            levenberg_marquardt::LeastSquaresProblem::set_params(&mut p, &z0);
            if p.cache.is_none() {
                bail!(
                    "the model cannot be evaluated at the start: {}",
                    p.error.unwrap_or_default()
                );
            }
            let (done, _report) = levenberg_marquardt::LevenbergMarquardt::new()
                .with_patience(100)
                .minimize(p);
            evaluations += done.evaluations;
            let x = done.x_of(&done.z);
            // Sensitivities of every key (free or fixed) at the optimum, in the keys' units.
            let all = Problem {
                model: &model,
                maps: maps.clone(),
                free: (0..keys.len()).collect(),
                x_fixed: x.clone(),
                z: DVector::zeros(keys.len()),
                cache: None,
                error: None,
                evaluations: 0,
                progress,
                offset: evaluations,
            };
            let z_all =
                DVector::from_iterator(keys.len(), (0..keys.len()).map(|i| maps[i].z(x[i])));
            let mut all = all;
            let (_, j_z) = all.evaluate(&z_all)?;
            evaluations += all.evaluations;
            let mut j_x = j_z.clone();
            let mut newly_pinned = Vec::new();
            for i in 0..keys.len() {
                let s = maps[i].slope(z_all[i]);
                if maps[i].saturated(z_all[i]) {
                    // The transform is flat here: the key sits on a bound, and dr/dz says nothing
                    // of dr/dx. One-sided difference in the key itself, into the range.
                    let col = inward_sensitivity(&model, &x, i, bounds[i])?;
                    evaluations += 1;
                    j_x.set_column(i, &col);
                    if free.contains(&i) {
                        newly_pinned.push(i);
                    }
                } else {
                    j_x.column_mut(i).scale_mut(1.0 / s);
                }
            }
            ensure!(
                j_x.iter().all(|v| v.is_finite()),
                "the sensitivities at the optimum are not finite (a target's model value is NaN \
             or infinite near {:?})",
                x
            );
            if !newly_pinned.is_empty() {
                // Held at the bound, the rest fitted again.
                for &i in &newly_pinned {
                    pinned[i] = true;
                    x_base[i] = x[i];
                }
                free.retain(|i| !newly_pinned.contains(i));
                if free.is_empty() {
                    break (x, j_x);
                }
                continue;
            }
            // Lost rank among the still-free keys: fix the key that dominates the weakest
            // direction and fit again.
            // Padded with zero rows to at least square, so that with fewer targets than keys
            // the missing directions appear as zero singular values.
            let sub = DMatrix::from_fn(j_x.nrows().max(free.len()), free.len(), |r, c| {
                if r < j_x.nrows() {
                    j_x[(r, free[c])] * column_scale(x[free[c]], bounds[free[c]])
                } else {
                    0.0
                }
            });
            let svd = sub
                .clone()
                .try_svd(false, true, f64::EPSILON, SVD_ITERATIONS)
                .ok_or_else(|| anyhow!("the sensitivity matrix's SVD did not converge"))?;
            let smax = svd.singular_values.max();
            let (kmin, smin) =
                svd.singular_values
                    .iter()
                    .enumerate()
                    .fold(
                        (0, f64::INFINITY),
                        |a, (k, s)| if *s < a.1 { (k, *s) } else { a },
                    );
            if free.len() > 1 && (smin <= RANK_TOLERANCE * smax || !smin.is_finite())
                || free.len() == 1 && smax == 0.0
            {
                let v_t = svd
                    .v_t
                    .as_ref()
                    .ok_or_else(|| anyhow!("no singular vectors"))?;
                let weakest = (0..free.len())
                    .max_by(|a, b| v_t[(kmin, *a)].abs().total_cmp(&v_t[(kmin, *b)].abs()))
                    .unwrap_or(0);
                identifiable[free[weakest]] = false;
                x_base[free[weakest]] = x0[free[weakest]];
                free.remove(weakest);
                if free.is_empty() {
                    break (x_base.clone(), j_x);
                }
                continue;
            }
            break (x, j_x);
        };
        passes += 1;
        if model.records.is_empty() {
            break (x, j_x);
        }
        let at = model.eval(&x)?;
        evaluations += 1;
        let p = (0..keys.len())
            .filter(|&i| identifiable[i] && !pinned[i])
            .count();
        let mut settled = true;
        let mut row = spec.target.len();
        for (sd, misfit) in model.record_sd.iter().zip(&at.records) {
            let errors = &misfit.errors;
            let (old, new) = (sd.get(), record::pooled_sd(errors, p));
            settled &= (new / old - 1.0).abs() < record::WEIGHT_SETTLED;
            for r in row..row + errors.len() {
                j_x.row_mut(r).scale_mut(old / new);
            }
            row += errors.len();
            sd.set(new);
        }
        if spec.target.is_empty() || settled || passes == record::MAX_WEIGHT_PASSES {
            break (x, j_x);
        }
        for &i in &free {
            x_base[i] = x[i];
        }
    };
    let n = keys.len();
    // Rank and condition of all keys' column-scaled sensitivities.
    let scaled = DMatrix::from_fn(j_x.nrows().max(n), n, |r, c| {
        if r < j_x.nrows() {
            j_x[(r, c)] * column_scale(x[c], bounds[c])
        } else {
            0.0
        }
    });
    let sv = scaled
        .try_svd(false, false, f64::EPSILON, SVD_ITERATIONS)
        .ok_or_else(|| anyhow!("the sensitivity matrix's SVD did not converge"))?
        .singular_values;
    let smax = sv.max();
    let rank = sv.iter().filter(|s| **s > RANK_TOLERANCE * smax).count();
    let condition = smax / sv.min();
    // Covariance of the identifiable keys inside their bounds.
    let idx: Vec<usize> = (0..n).filter(|i| identifiable[*i] && !pinned[*i]).collect();
    let ji = DMatrix::from_fn(j_x.nrows(), idx.len(), |r, c| j_x[(r, idx[c])]);
    let fisher = ji.transpose() * &ji;
    let cov = fisher
        .clone()
        .try_inverse()
        .ok_or_else(|| anyhow!("the information matrix of the identifiable keys is singular"))?;
    let mut cr = vec![f64::NAN; n];
    let mut correlation = vec![vec![f64::NAN; n]; n];
    for (a, &i) in idx.iter().enumerate() {
        cr[i] = cov[(a, a)].sqrt();
        for (b, &j) in idx.iter().enumerate() {
            correlation[i][j] = cov[(a, b)] / (cov[(a, a)] * cov[(b, b)]).sqrt();
        }
    }
    let mut high_correlations = Vec::new();
    for (a, &i) in idx.iter().enumerate() {
        for &j in &idx[a + 1..] {
            if correlation[i][j].abs() > HIGH_CORRELATION {
                high_correlations.push((keys[i].clone(), keys[j].clone(), correlation[i][j]));
            }
        }
    }
    let end = model.eval(&x)?;
    evaluations += 1;
    let residuals: Vec<Residual> = spec
        .target
        .iter()
        .zip(start.values.iter().zip(&end.values))
        .map(|(t, (s, m))| Residual {
            name: t.name.clone(),
            source: t.source.clone(),
            value: t.value,
            sigma: t.sigma_abs(),
            start_model: *s,
            model: *m,
            normalized: (m - t.value) / t.sigma_abs(),
        })
        .collect();
    // The pulls in the identifiable keys' relative changes (columns scaled by |x|).
    let relative = DMatrix::from_fn(j_x.nrows(), idx.len(), |r, c| {
        j_x[(r, idx[c])] * column_scale(x[idx[c]], bounds[idx[c]])
    });
    // Each target is one group of rows; each transfer function of a record another.
    let mut groups: Vec<(String, std::ops::Range<usize>)> = spec
        .target
        .iter()
        .enumerate()
        .map(|(i, t)| (t.name.clone(), i..i + 1))
        .collect();
    let mut row = spec.target.len();
    for r in &model.records {
        for (pair, rows) in r.pair_names().into_iter().zip(r.rows()) {
            groups.push((
                format!("{}: {pair}", r.name),
                row + rows.start..row + rows.end,
            ));
        }
        row += r.len();
    }
    let conflicts = conflicts(&groups, &model.normalized(&end), &relative, 12);
    let records = model
        .records
        .iter()
        .enumerate()
        .map(|(i, r)| {
            RecordFit::new(
                r,
                &start.records[i],
                &end.records[i],
                model.record_sd[i].get(),
            )
        })
        .collect();
    let parameters = (0..n)
        .map(|i| {
            let [lo, hi] = bounds[i];
            let span = if lo.is_finite() && hi.is_finite() {
                hi - lo
            } else {
                x[i].abs().max(f64::MIN_POSITIVE)
            };
            Fitted {
                key: keys[i].clone(),
                start: x0[i],
                value: x[i],
                bounds: bounds[i],
                cr: cr[i],
                cr_percent: 100.0 * cr[i] / x[i].abs(),
                identifiable: identifiable[i],
                at_bound: pinned[i]
                    || (x[i] - lo).abs() < 1e-6 * span
                    || (hi - x[i]).abs() < 1e-6 * span,
            }
        })
        .collect();
    Ok(Calibration {
        vehicle: base.name().to_string(),
        parameters,
        residuals,
        cost_start: model.cost(&start),
        cost: model.cost(&end),
        records,
        correlation,
        high_correlations,
        conflicts,
        rank,
        condition,
        evaluations,
    })
}

/// The text of a vehicle file: an embedded vehicle by name, or a file by path.
///
/// # Errors
/// An unknown name or unreadable file.
pub fn vehicle_text(name_or_path: &str) -> Result<String> {
    if let Some((_, t)) = haltere_flight::vehicle::EMBEDDED
        .iter()
        .find(|(n, _)| *n == name_or_path)
    {
        return Ok((*t).to_string());
    }
    std::fs::read_to_string(name_or_path).with_context(|| format!("reading vehicle {name_or_path}"))
}

impl Calibration {
    /// The vehicle file's text with each calibrated key's value replaced, and a comment
    /// above it: the old value, the targets, the bound and the final cost. `command` is the
    /// command that reproduces it. Only keys written as plain `key = value` lines inside
    /// their `[table]` can be rewritten.
    ///
    /// # Errors
    /// A key that is not such a line.
    pub fn rewrite(&self, text: &str, command: &str) -> Result<String> {
        let targets = self
            .residuals
            .iter()
            .map(|r| r.name.clone())
            .chain(self.records.iter().map(|r| format!("record {}", r.name)))
            .collect::<Vec<_>>()
            .join(", ");
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        for p in self.parameters.iter().filter(|p| p.identifiable) {
            let (table, key) = p
                .key
                .rsplit_once('.')
                .ok_or_else(|| anyhow!("{}: not a [table] key", p.key))?;
            let mut in_table = false;
            let mut at = None;
            for (i, l) in lines.iter().enumerate() {
                let t = l.trim();
                if t.starts_with('[') {
                    in_table = t.trim_matches(['[', ']']).trim() == table;
                    continue;
                }
                if in_table && t.split_once('=').is_some_and(|(k, _)| k.trim() == key) {
                    at = Some(i);
                    break;
                }
            }
            let i = at.ok_or_else(|| {
                anyhow!(
                    "{}: no plain `{key} = value` line in [{table}] to rewrite",
                    p.key
                )
            })?;
            let indent: String = lines[i].chars().take_while(|c| c.is_whitespace()).collect();
            lines[i] = format!("{indent}{key} = {:e}", p.value);
            let spread = if p.cr.is_nan() {
                "held at its bound by the fit, no Cramer-Rao bound".to_string()
            } else {
                format!("Cramer-Rao {:.1} %", p.cr_percent)
            };
            lines.insert(
                i,
                format!(
                    "{indent}# Calibrated by `{command}`: was {:e}; fitted to {targets}; bounds \
                     [{:e}, {:e}]; {spread}; final cost {:.4} (from {:.4}).",
                    p.start, p.bounds[0], p.bounds[1], self.cost, self.cost_start
                ),
            );
        }
        let mut out = lines.join("\n");
        out.push('\n');
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The coarse averaging of the test calibration files (`time_steps = 48`,
    /// `blade_elements = 6`), for models made beside them.
    pub(super) fn coarse() -> AverageSettings {
        AverageSettings {
            time_steps: 48,
            blade_elements: 6,
            ..Default::default()
        }
    }

    #[test]
    fn maps_keep_values_inside_their_bounds_and_invert() {
        for m in [
            Map::new(1e-13, 1e-11, 5.9e-13).expect("inside"),
            Map::new(-1e-3, 1e-3, -2.7e-4).expect("inside"),
            Map::new(0.0, f64::INFINITY, 5.9e-13).expect("inside"),
            Map::new(f64::NEG_INFINITY, 0.0, -2.7e-4).expect("inside"),
        ] {
            for z in [-30.0, -3.0, 0.0, 0.7, 3.0, 30.0] {
                let x = m.x(z);
                assert!(x.is_finite(), "{m:?} {z}");
                // the inverse, and the slope against a central difference (h = 1e-6:
                // truncation ~1e-12 relative)
                if z.abs() < 10.0 {
                    assert!((m.z(x) - z).abs() < 1e-9, "{m:?} {z}");
                    let h = 1e-6;
                    let fd = (m.x(z + h) - m.x(z - h)) / (2.0 * h);
                    assert!(
                        (fd - m.slope(z)).abs() <= 1e-6 * fd.abs().max(1e-300),
                        "{m:?} {z}"
                    );
                }
            }
        }
        assert!(Map::new(1.0, 2.0, 3.0).is_err());
    }

    #[test]
    fn allowed_ranges_are_read_from_the_validation() {
        let v = Vehicle::load("drosophila-male-estimates").expect("embedded");
        assert_eq!(
            allowed_range(&v, "body.inertia_yy_kg_m2").expect("range"),
            (0.0, f64::INFINITY)
        );
        assert!(allowed_range(&v, "body.no_such_key").is_err());
        assert_eq!(key_value(&v, "hinge.dz_m").expect("value"), -2.748e-4);
    }

    const SPEC: &str = r#"
vehicle = "drosophila-male-estimates"
time_steps = 48
blade_elements = 6
[[free]]
key = "body.inertia_yy_kg_m2"
[[target]]
name = "Mq"
entry = ["q", "q"]
value = -6.0
sigma_percent = 5.0
"#;

    #[test]
    fn bad_files_are_refused_by_field() {
        assert!(Spec::parse(SPEC, "t").is_ok());
        let e = Spec::parse(&SPEC.replace("sigma_percent = 5.0", ""), "t").expect_err("no sigma");
        assert!(e.to_string().contains("target Mq: sigma = NaN"), "{e}");
        let e =
            Spec::parse(&SPEC.replace("entry = [\"q\", \"q\"]", ""), "t").expect_err("no entry");
        assert!(e.to_string().contains("exactly one of entry"), "{e}");
        let e = Spec::parse(
            &SPEC.replace("[[free]]\nkey = \"body.inertia_yy_kg_m2\"", ""),
            "t",
        )
        .expect_err("nothing free");
        assert!(format!("{e:#}").contains("free"), "{e:#}");
        let e = Spec::parse(&format!("{SPEC}\nset = \"sideways\""), "t").expect_err("bad set");
        assert!(
            format!("{e:#}").contains("set = \"sideways\"; expected"),
            "{e:#}"
        );
        let e = Spec::parse(&format!("trimmed = false\n{SPEC}\n[[target]]\nname = \"f\"\ntrim = \"f\"\nvalue = 1.0\nsigma = 1.0\n"), "t")
            .expect_err("trim target untrimmed");
        assert!(
            format!("{e:#}").contains("trim targets need trimmed = true"),
            "{e:#}"
        );
        let e = Spec::parse(
            &format!("trimmed = false\ninputs = {{ freq = 200.0 }}\n{SPEC}"),
            "t",
        )
        .expect_err("unknown input");
        assert!(
            format!("{e:#}").contains("[inputs] freq: not an input name"),
            "{e:#}"
        );
        let e = Spec::parse(&format!("vehicel = \"x\"\n{SPEC}"), "t").expect_err("unknown");
        assert!(
            format!("{e:#}").contains("unknown field `vehicel`"),
            "{e:#}"
        );
    }

    /// Targets computed from the vehicle itself at known key values: the calibration from a
    /// perturbed start must return those values, within their Cramer-Rao bounds.
    #[test]
    fn recovers_known_parameters_from_its_own_linearization() {
        let v = Vehicle::load("drosophila-male-estimates").expect("embedded");
        let truth = [("body.inertia_yy_kg_m2", 7.0e-13), ("hinge.dz_m", -2.2e-4)];
        let mut spec = Spec::parse(SPEC, "t").expect("valid");
        spec.free = truth
            .iter()
            .map(|(k, _)| Free {
                key: k.to_string(),
                lower: None,
                upper: None,
            })
            .collect();
        spec.free[1].lower = Some(-1e-3);
        spec.free[1].upper = Some(1e-4);
        spec.target = ["Mq", "Mu", "M_beta", "M_phioff", "Xu"]
            .iter()
            .zip([
                ("q", "q"),
                ("q", "u"),
                ("q", "beta"),
                ("q", "phi_off"),
                ("u", "u"),
            ])
            .map(|(n, (r, c))| Target {
                name: n.to_string(),
                set: None,
                entry: Some([r.to_string(), c.to_string()]),
                haltere: false,
                trim: None,
                value: 0.0,
                sigma: None,
                sigma_percent: Some(2.0),
                source: "our own linearization at the true keys".into(),
                condition: None,
            })
            .collect();
        // The true model, through the same evaluation the calibration uses.
        let truth_vehicle = v
            .with_params(&truth.map(|(k, x)| (k, toml::Value::Float(x))))
            .expect("valid");
        let settings = coarse();
        let model = Model::new(&spec, &truth_vehicle, vec![], settings).expect("model");
        let values = model.eval(&[]).expect("evaluates").values;
        for (t, x) in spec.target.iter_mut().zip(values) {
            t.value = x;
        }
        let c = calibrate(&spec, &|_| {}).expect("fits");
        assert!(c.cost < 1e-8, "noise-free targets are met: cost {}", c.cost);
        for (p, (_, x)) in c.parameters.iter().zip(truth) {
            assert!(p.identifiable, "{}", p.key);
            assert!(p.start != x, "the start is perturbed");
            // Noise-free targets: the error is the optimizer's, far inside one CR sigma.
            assert!(
                (p.value - x).abs() < p.cr,
                "{}: {} against {x} (CR {})",
                p.key,
                p.value,
                p.cr
            );
            assert!(
                (p.value - x).abs() < 1e-4 * x.abs(),
                "{}: {} against {x}",
                p.key,
                p.value
            );
        }
        assert_eq!(c.rank, 2);
    }

    /// The roll inertia does not enter the longitudinal model: it must be reported as
    /// unidentifiable and left at its value, and the pitch inertia still fitted.
    #[test]
    fn an_unidentifiable_parameter_is_reported_and_fixed() {
        let mut spec = Spec::parse(SPEC, "t").expect("valid");
        spec.free.push(Free {
            key: "body.inertia_xx_kg_m2".into(),
            lower: None,
            upper: None,
        });
        let c = calibrate(&spec, &|_| {}).expect("fits");
        let yy = &c.parameters[0];
        let xx = &c.parameters[1];
        assert!(yy.identifiable && !xx.identifiable, "{c:#?}");
        assert_eq!(xx.value, xx.start);
        assert!(xx.cr.is_nan());
        assert_eq!(c.rank, 1);
        assert!(
            c.residuals[0].normalized.abs() < 1e-6,
            "one key meets one target"
        );
        let text = crate::calibrate::tests::male_text();
        let out = c
            .rewrite(&text, "haltere calibrate t.toml")
            .expect("rewrites");
        let again = Vehicle::from_toml_str(&out, "calibrated").expect("valid file");
        assert_eq!(again.spec.body.inertia_yy_kg_m2, yy.value);
        assert_eq!(again.spec.body.inertia_xx_kg_m2, xx.start);
        assert!(
            out.contains("# Calibrated by `haltere calibrate t.toml`: was 5.9e-13"),
            "{out}"
        );
    }

    /// One untrimmed target and one trimmed target, each alone too few for two keys: named
    /// conditions fit them together, and the keys they were computed at come back.
    #[test]
    fn targets_at_two_conditions_determine_what_neither_does_alone() {
        let truth = [("body.inertia_yy_kg_m2", 7.0e-13), ("hinge.dz_m", -2.2e-4)];
        let text = format!(
            "{}\n[[free]]\nkey = \"hinge.dz_m\"\nlower = -1e-3\nupper = 1e-4\n\
             [[condition]]\nname = \"ch5\"\ntrimmed = false\ninputs = {{ f = 200.0, Phi = 74.9 }}\n",
            SPEC.replace("name = \"Mq\"\n", "name = \"Mq\"\ncondition = \"ch5\"\n")
        );
        let mut spec = Spec::parse(&format!("{text}\n[[target]]\nname = \"Mu\"\nentry = [\"q\", \"u\"]\nhaltere = true\nvalue = 1.0\nsigma_percent = 2.0\n"), "t")
            .expect("valid");
        let truth_vehicle = Vehicle::load("drosophila-male-estimates")
            .expect("embedded")
            .with_params(&truth.map(|(k, x)| (k, toml::Value::Float(x))))
            .expect("valid");
        let settings = coarse();
        let eval = |spec: &Spec| {
            Model::new(spec, &truth_vehicle, vec![], settings)
                .expect("model")
                .eval(&[])
                .expect("evaluates")
                .values
        };
        let values = eval(&spec);
        for (t, x) in spec.target.iter_mut().zip(&values) {
            t.value = *x;
            t.sigma_percent = Some(2.0);
        }
        // The untrimmed Mq is the one of the untrimmed linearization, not the trim's.
        let mut trimmed_only = spec.clone();
        trimmed_only.target[0].condition = None;
        let at_trim = eval(&trimmed_only);
        assert!(
            (at_trim[0] - values[0]).abs() > 1e-3 * values[0].abs(),
            "the two conditions differ: {} and {}",
            at_trim[0],
            values[0]
        );
        let c = calibrate(&spec, &|_| {}).expect("fits");
        assert_eq!(c.rank, 2);
        for (p, (_, x)) in c.parameters.iter().zip(truth) {
            assert!(p.identifiable && p.start != x, "{}", p.key);
            // Noise-free targets: the optimizer's error, far inside one CR sigma.
            assert!(
                (p.value - x).abs() < p.cr && (p.value - x).abs() < 1e-4 * x.abs(),
                "{}: {} against {x} (CR {})",
                p.key,
                p.value,
                p.cr
            );
        }
        // The untrimmed target alone leaves one key undetermined.
        let mut one = spec.clone();
        one.target.truncate(1);
        let c = calibrate(&one, &|_| {}).expect("fits");
        assert_eq!(c.parameters.iter().filter(|p| !p.identifiable).count(), 1);
    }

    /// Two targets on the same entry at different values, one key: the fit lands between
    /// them, where their pulls are equal and opposite (a stationary point of the cost), so
    /// the pair is reported with cosine -1.
    #[test]
    fn targets_no_key_can_meet_together_are_reported_as_pulling_apart() {
        let mut spec = Spec::parse(SPEC, "t").expect("valid");
        let mut high = spec.target[0].clone();
        high.name = "Mq high".into();
        high.value = -9.0;
        spec.target[0].value = -5.0;
        spec.target[0].sigma_percent = None;
        spec.target[0].sigma = Some(1.0);
        high.sigma_percent = None;
        high.sigma = Some(1.0);
        spec.target.push(high);
        let c = calibrate(&spec, &|_| {}).expect("fits");
        let mq = c.residuals[0].model;
        // equal sigmas: the least-squares point is the mean, to the optimizer's tolerance
        assert!((mq + 7.0).abs() < 1e-4, "Mq = {mq}");
        assert_eq!(c.conflicts.len(), 1, "{:?}", c.conflicts);
        let k = &c.conflicts[0];
        assert_eq!((k.a.as_str(), k.b.as_str()), ("Mq", "Mq high"));
        assert!((k.cosine + 1.0).abs() < 1e-9, "{k:?}");
        assert!(k.strength > 0.0);
    }

    /// A target met only on a bound (the wing hinges on the body axis, lateral_m = 0): the
    /// bound-keeping map flattens there, so the key must be reported held at its bound with
    /// no Cramer-Rao bound, and the sensitivities stay finite (one-sided, into the range).
    #[test]
    fn a_key_driven_onto_its_bound_is_held_there_and_said_so() {
        let text = r#"
vehicle = "drosophila-male-estimates"
time_steps = 48
blade_elements = 6
[[free]]
key = "hinge.lateral_m"
lower = 0.0
upper = 1e-3
[[target]]
name = "L_Phi_d"
set = "lateral"
entry = ["p", "Phi_d"]
value = 1.0
sigma_percent = 1.0
"#;
        let mut spec = Spec::parse(text, "t").expect("valid");
        let on_axis = Vehicle::load("drosophila-male-estimates")
            .expect("embedded")
            .with_params(&[("hinge.lateral_m", toml::Value::Float(0.0))])
            .expect("valid");
        let settings = coarse();
        let model = Model::new(&spec, &on_axis, vec![], settings).expect("model");
        // Below the published roll control power: the fit wants the hinges closer to the axis
        // than the bound allows.
        let at_zero = model.eval(&[]).expect("evaluates").values[0];
        spec.target[0].value = 0.5 * at_zero;
        let c = calibrate(&spec, &|_| {}).expect("fits");
        let p = &c.parameters[0];
        assert!(p.at_bound, "{p:?}");
        assert!(p.value < 1e-6 * 1e-3, "{p:?}");
        assert!(
            p.identifiable && p.cr.is_nan(),
            "held at the bound, not unidentifiable: {p:?}"
        );
        assert!(c.condition.is_finite() || c.rank == 0, "{c:?}");
        let out = c
            .rewrite(&male_text(), "haltere calibrate t.toml")
            .expect("rewrites");
        assert!(out.contains("held at its bound by the fit"), "{out}");
    }

    /// A file that must be refused, with `expected` in the error.
    fn refused(text: &str, expected: &str) {
        let e = Spec::parse(text, "t").expect_err(expected);
        assert!(format!("{e:#}").contains(expected), "{e:#}");
    }

    #[test]
    fn records_are_checked_by_field() {
        let record = |fields: &str| {
            format!(
                "{}\n[[record]]\nname = \"sweep\"\ndata = \"r.csv\"\nstructure = \"s.toml\"\n{fields}",
                SPEC
            )
        };
        assert!(Spec::parse(&record(""), "t").is_ok());
        refused(
            &record("set = \"sideways\""),
            "record sweep: set = \"sideways\"",
        );
        refused(
            &record("condition = \"nowhere\""),
            "record sweep: condition = \"nowhere\"",
        );
        refused(
            &record("haltere = true\nhaltere_loop = \"late\""),
            "record sweep: haltere_loop = \"late\"",
        );
        refused(
            &record("haltere_loop = \"static\""),
            "haltere_loop applies only with haltere = true",
        );
        refused(
            &format!(
                "{}\n[[record]]\nname = \"sweep\"\ndata = \"b.csv\"\nstructure = \"s.toml\"\n",
                record("")
            ),
            "[[record]] name = \"sweep\" must be non-empty and unique",
        );
        refused(&record("colour = 1"), "unknown field `colour`");
        // A record alone is something to fit; nothing at all is not.
        let alone = record("").replace(
            "[[target]]\nname = \"Mq\"\nentry = [\"q\", \"q\"]\nvalue = -6.0\nsigma_percent = 5.0\n",
            "",
        );
        assert!(Spec::parse(&alone, "t").is_ok(), "{alone}");
        let nothing = SPEC.replace(
            "[[target]]\nname = \"Mq\"\nentry = [\"q\", \"q\"]\nvalue = -6.0\nsigma_percent = 5.0\n",
            "",
        );
        refused(&nothing, "no [[target]] or [[record]] to fit to");
        // A record whose file is missing is refused when the fit reads it, naming it.
        let e = calibrate(&Spec::parse(&alone, "t").expect("valid"), &|_| {})
            .expect_err("no such record");
        assert!(format!("{e:#}").contains("record sweep"), "{e:#}");
    }

    #[test]
    fn conditions_are_checked_by_name() {
        let named = format!("{SPEC}condition = \"ch5\"\n");
        refused(
            &named,
            "target Mq: condition = \"ch5\" names no [[condition]]",
        );
        refused(
            &format!("{named}[[condition]]\nname = \"ch5\"\n[[condition]]\nname = \"ch5\"\n"),
            "must be non-empty and unique",
        );
        refused(
            &format!(
                "{SPEC}[[target]]\nname = \"f\"\ncondition = \"ch5\"\ntrim = \"f\"\nvalue = 1.0\nsigma = 1.0\n\
                 [[condition]]\nname = \"ch5\"\ntrimmed = false\n"
            ),
            "[[condition]] ch5: trim targets need trimmed = true",
        );
        refused(
            &format!("{named}[[condition]]\nname = \"ch5\"\ntrimmed = false\nspeed_m_s = 2.0\n"),
            "speed_m_s = 2 must be 0",
        );
        let ok = format!("{named}[[condition]]\nname = \"ch5\"\ntrimmed = false\n");
        assert!(Spec::parse(&ok, "t").is_ok());
    }

    /// The committed calibration files (the findings the README and notes cite) are valid
    /// and name keys the vehicles have.
    #[test]
    fn committed_calibration_files_are_valid() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../calibrations");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).expect("calibrations/") {
            let path = entry.expect("entry").path();
            if path.extension().is_some_and(|e| e == "toml") {
                let spec = Spec::load(&path).expect("valid");
                let v = Vehicle::load(&spec.vehicle).expect("vehicle");
                for f in &spec.free {
                    key_value(&v, &f.key).expect("a numeric key");
                }
                n += 1;
            }
        }
        assert!(n >= 2, "{n} calibration files");
    }

    /// The embedded calibrated vehicles are their `-estimates` files with only the keys of
    /// their calibration stages changed, and those values sit at the calibration's optimum:
    /// started from the committed file, each stage's cost is already at its floor. The stages
    /// fit as many keys as targets, so the floor is zero; the committed values carry 16
    /// digits, so a normalized residual above 1e-4 (cost 1e-8) would mean a stale file.
    #[test]
    fn embedded_vehicles_are_their_estimates_calibrated() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../calibrations");
        let vehicle = "drosophila-male";
        let stages = [
            "drosophila-male-1-table-5-1.toml",
            "drosophila-male-2-lateral.toml",
        ];
        let calibrated = Vehicle::load(vehicle).expect("embedded");
        let estimates = Vehicle::load(&format!("{vehicle}-estimates")).expect("embedded");
        let specs: Vec<Spec> = stages
            .iter()
            .map(|f| Spec::load(&root.join(f)).expect("valid stage"))
            .collect();
        let a = toml::Value::try_from(&calibrated.spec).expect("serializes");
        let b = toml::Value::try_from(&estimates.spec).expect("serializes");
        let mut changed = Vec::new();
        diff_keys("", &a, &b, &mut changed);
        changed.retain(|k| k != "name" && k != "description");
        changed.sort();
        let mut expected: Vec<String> = specs
            .iter()
            .flat_map(|s| s.free.iter().map(|f| f.key.clone()))
            .collect();
        expected.sort();
        assert_eq!(
            changed, expected,
            "{vehicle}: keys that differ from the estimates"
        );
        for (spec, file) in specs.iter().zip(stages) {
            let c = calibrate_vehicle(spec, &calibrated, &|_| {}).expect("evaluates");
            assert!(
                c.cost_start < 1e-8,
                "{vehicle}, stage {file}: cost {} at the committed values",
                c.cost_start
            );
        }
    }

    /// Dotted paths of the leaves where two TOML values differ.
    fn diff_keys(prefix: &str, a: &toml::Value, b: &toml::Value, out: &mut Vec<String>) {
        match (a, b) {
            (toml::Value::Table(x), toml::Value::Table(y)) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    let path = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    match (x.get(k), y.get(k)) {
                        (Some(u), Some(v)) => diff_keys(&path, u, v, out),
                        _ => out.push(path),
                    }
                }
            }
            _ if a != b => out.push(prefix.to_string()),
            _ => {}
        }
    }

    /// The female is the calibrated male scaled, as her file says: inertia by
    /// (m_f / m_m) (R_f / R_m)^2 and the hinge height by R_f / R_m, to the 5 digits written
    /// (rounding to 5 digits moves a value by at most 5e-5 of itself; 1e-4 leaves room for
    /// the scale factor's own rounding in the file's comments).
    #[test]
    fn the_female_is_the_calibrated_male_scaled() {
        let m = Vehicle::load("drosophila-male").expect("embedded").spec;
        let f = Vehicle::load("drosophila-female").expect("embedded").spec;
        let length = f.wing.length_m / m.wing.length_m;
        let inertia = f.body.mass_kg / m.body.mass_kg * length * length;
        let close = |a: f64, b: f64| ((a - b) / b).abs() < 1e-4;
        assert!(close(
            f.body.inertia_yy_kg_m2,
            m.body.inertia_yy_kg_m2 * inertia
        ));
        assert!(close(
            f.body.inertia_xx_kg_m2,
            m.body.inertia_xx_kg_m2 * inertia
        ));
        assert!(close(
            f.body.inertia_zz_kg_m2,
            m.body.inertia_zz_kg_m2 * inertia
        ));
        assert!(close(f.hinge.dz_m, m.hinge.dz_m * length));
        assert_eq!(
            f.haltere.roll_rate_to_differential_amplitude,
            m.haltere.roll_rate_to_differential_amplitude
        );
    }

    fn male_text() -> String {
        haltere_flight::vehicle::EMBEDDED
            .iter()
            .find(|(n, _)| *n == "drosophila-male-estimates")
            .map(|(_, t)| t.to_string())
            .unwrap_or_default()
    }
}
