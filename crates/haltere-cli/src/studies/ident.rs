//! Identification from simulated sweeps: the dissertation's route from the within-stroke
//! simulation to an identified linear model (Faruque 2011, sec 3.3-3.4 and Fig 3.7; MODEL
//! sec 6-7; CIFER practice, Tischler and Remple 2012, ch 7-12).
//!
//! 1. [`Flight`] holds a trimmed vehicle, its averaged Jacobians and the loops closed during
//!    the sweeps: the haltere rate feedback and, where the airframe needs it, the low-gain
//!    hold controller of MODEL sec 6.
//! 2. [`Flight::fly`] flies one run of the nonlinear, time-periodic simulator and resamples
//!    it ([`Flown`]): the body states as deviations from trim, and for every input channel
//!    the identification input (sweep + hold, point A of Fig 3.7; `cmd:`) and the input the
//!    wings receive (that plus the haltere feedback; `applied:`). Recording is locked to the
//!    stroke (8 samples per wingbeat), so every harmonic of the wingbeat frequency `f` aliases
//!    onto a harmonic of `f`; an anti-aliasing decimation by 4 (Blackman-windowed sinc, about
//!    -74 dB from below the new Nyquist frequency, [`haltere_sysid::signal::decimate`]) then
//!    leaves an analysis rate of `2 f` with the wingbeat ripple at `f` and above removed
//!    before it can alias into the 0.1-40 Hz band. The inputs are held over each stroke; a
//!    sample on a stroke boundary takes the mean of the two strokes' values (the sampled
//!    piecewise-constant input then has no half-sample delay). Input and output pass the
//!    same filter, which therefore cancels in every frequency response.
//! 3. [`responses`] estimates the conditioned MIMO responses from several runs, one swept
//!    input per run, by summing each window's spectral matrices over the runs (CIFER's
//!    concatenation of records at the spectral level) before the multi-window composite.
//! 4. [`structure`] builds a structure whose free entries are those of a published table
//!    and whose fixed entries and starting values come from our linearized model.
//!
//! Record lengths: one log sweep of `sweep_s` (16 s in the full studies) per input after a
//! fade-in, with 2 s of settling. The longest of CIFER's five windows is half the record,
//! so the lowest fitted frequency is two periods of it (0.2-0.25 Hz for 18 s, below the
//! heave mode of about 0.9 Hz). The simulator flies about 1250 wingbeats per second per core
//! in release, so one 18 s run of the 250 Hz Drosophila costs about 3.6 core-seconds and
//! every identification study stays within the reproduction's ~60 s on two cores.

use std::collections::BTreeMap;

use anyhow::{Context, Result, anyhow, bail};
use haltere_flight::Vehicle;
use haltere_flight::body::BodyState;
use haltere_flight::haltere::HaltereFeedback;
use haltere_flight::hold::{HoldBandwidths, HoldController};
use haltere_flight::input::{Excitation, Series as InputSeries};
use haltere_flight::kinematics::Input;
use haltere_flight::linearize::Jacobians;
use haltere_flight::sim::{
    DEFAULT_STEPS_PER_WINGBEAT, Limits, RunSpec, SimError, SimSettings, Simulator, from_vec, to_vec,
};
use haltere_flight::trim::Trim;
use haltere_lti::StateSpace;
use haltere_lti::uncertainty::{Matrix, Parameter, pole_spread};
use haltere_report::plot::{Mark, Plot, Series};
use haltere_sysid::fit::{FitResult, TfData};
use haltere_sysid::frf::{self, Frf};
use haltere_sysid::identify::Settings;
use haltere_sysid::signal::{Sweep, SweepLaw, decimate};
use haltere_sysid::spectra::{self, FreqGrid, SpectralMatrix, Welch};
use haltere_sysid::structure::{RawEntry, Structure};
use nalgebra::Vector3;
use num_complex::Complex64;
use rayon::prelude::*;

/// Samples recorded per wingbeat (the step count must be a multiple).
const SAMPLES_PER_STROKE: usize = 8;
/// Decimation to the analysis rate: 8 f / 4 = 2 f.
const DECIMATION: usize = 4;
/// Quiet time after each sweep, s, so the record ends near trim.
pub const SETTLE_S: f64 = 2.0;
/// Fade-in and fade-out of each sweep, s.
const FADE_S: f64 = 1.0;

/// The state names of a resampled run, in the simulator's order (deviations from trim).
pub const STATES: [&str; 9] = ["u", "v", "w", "p", "q", "r", "phi", "theta", "psi"];

/// A trimmed vehicle ready to fly sweeps.
#[derive(Debug, Clone)]
pub struct Flight<'a> {
    /// The vehicle.
    pub vehicle: &'a Vehicle,
    /// Its trim.
    pub trim: &'a Trim,
    /// Its averaged Jacobians at trim (for the hold controller).
    pub jac: &'a Jacobians,
    /// Haltere loop closed during the runs.
    pub haltere: Option<HaltereFeedback>,
    /// Whether the hold controller is closed.
    pub hold: bool,
    /// Its loop bandwidths.
    pub bandwidths: HoldBandwidths,
}

/// A resampled run.
#[derive(Debug, Clone)]
pub struct Flown {
    /// Analysis sample rate, Hz.
    pub fs_hz: f64,
    /// Series by name: the states of [`STATES`], `cmd:<input>` and `applied:<input>`.
    pub series: BTreeMap<String, Vec<f64>>,
}

impl Flown {
    /// A series by name.
    ///
    /// # Errors
    /// Names the series that is missing and those there are.
    pub fn get(&self, name: &str) -> Result<&[f64]> {
        self.series.get(name).map(Vec::as_slice).with_context(|| {
            format!(
                "run has no series {name:?} (has {:?})",
                self.series.keys().collect::<Vec<_>>()
            )
        })
    }
}

/// A log sweep of `amplitude` on `channel` from `f0_hz` to `f1_hz` over `sweep_s`, with
/// fades, sampled at `fs_hz` and followed by [`SETTLE_S`] of nothing.
///
/// # Errors
/// Bad sweep settings (see [`Sweep::sample`]).
pub fn sweep(
    channel: Input,
    amplitude: f64,
    band_hz: (f64, f64),
    sweep_s: f64,
    fs_hz: f64,
) -> Result<Excitation> {
    let s = Sweep {
        f0_hz: band_hz.0,
        f1_hz: band_hz.1,
        duration_s: sweep_s,
        amplitude,
        fade_s: FADE_S.min(0.25 * sweep_s),
        law: SweepLaw::Log,
    };
    let values = s.sample(fs_hz)?;
    let t_s = (0..values.len()).map(|k| k as f64 / fs_hz).collect();
    Ok(Excitation {
        channel,
        signal: Box::new(InputSeries { t_s, values }),
    })
}

impl Flight<'_> {
    /// Trim wingbeat frequency, Hz.
    pub fn f_hz(&self) -> f64 {
        self.trim.inputs.collective.f_hz
    }

    /// The rate at which excitations are sampled (the recording rate), Hz.
    pub fn record_hz(&self) -> f64 {
        SAMPLES_PER_STROKE as f64 * self.f_hz()
    }

    /// Flies `excitations` for `duration_s` from the mean-matched trim start and resamples
    /// the run to the analysis rate `2 f`.
    ///
    /// # Errors
    /// A divergence, named with its time, state and limit (and how far the run got).
    pub fn fly(&self, excitations: &[Excitation], duration_s: f64) -> Result<Flown> {
        let trim = self.trim;
        let settings = SimSettings {
            record_every: DEFAULT_STEPS_PER_WINGBEAT / SAMPLES_PER_STROKE,
            limits: Limits {
                advance_ratio: (trim.speed_m_s == 0.0).then_some(0.1),
                ..Default::default()
            },
            ..Default::default()
        };
        let sim = Simulator::new(self.vehicle, settings)?;
        let v_trim = Vector3::new(trim.velocity_m_s[0], 0.0, trim.velocity_m_s[2]);
        let x_trim = trim_state(trim);
        let start = sim.mean_matched_start(&x_trim, &trim.inputs);
        let hold = self
            .hold
            .then(|| HoldController::design(self.vehicle, trim, self.jac, self.bandwidths, &start));
        let rec = sim
            .run(
                RunSpec {
                    initial: from_vec(&start),
                    base_inputs: trim.inputs,
                    trim_velocity_m_s: v_trim,
                    excitations,
                    haltere: self.haltere.clone(),
                    hold,
                    duration_s,
                },
                |_| true,
            )
            .map_err(|e| match e {
                SimError::Diverged(d) => anyhow!(
                    "the nonlinear simulation diverged {:.3} s into a {duration_s:.1} s run \
                     (stroke {}): {} = {:.4e} passed {}",
                    d.time_s,
                    d.stroke,
                    d.state,
                    d.value,
                    d.limit
                ),
                other => anyhow!(other),
            })?;
        self.resample(&rec, &x_trim)
    }

    fn resample(&self, rec: &haltere_flight::sim::Record, x_trim: &[f64; 12]) -> Result<Flown> {
        let n = rec.t_s.len();
        if n < 2 || rec.strokes.is_empty() {
            bail!("the run recorded fewer than two samples");
        }
        // Raw series at the recorded (stroke-locked) times.
        let mut raw: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for (i, name) in STATES.iter().enumerate() {
            raw.insert(
                (*name).to_string(),
                rec.states.iter().map(|x| x[i] - x_trim[i]).collect(),
            );
        }
        let held = |k: usize, pick: &dyn Fn(&haltere_flight::sim::StrokeRecord) -> f64| {
            let s = rec.stroke_of_sample[k];
            let st = &rec.strokes[s];
            let at_end = (rec.t_s[k] - (st.t_s + st.duration_s)).abs() < 1e-9 * st.duration_s;
            match rec.strokes.get(s + 1) {
                Some(next) if at_end => 0.5 * (pick(st) + pick(next)),
                _ => pick(st),
            }
        };
        let base = self.trim.inputs;
        for &c in Input::ALL_COLLECTIVE.iter().chain(&Input::ALL_DIFFERENTIAL) {
            raw.insert(
                format!("cmd:{}", c.name()),
                (0..n).map(|k| held(k, &|s| s.command.get(c))).collect(),
            );
            raw.insert(
                format!("applied:{}", c.name()),
                (0..n)
                    .map(|k| held(k, &|s| s.kinematic.get(c) - base.get(c)))
                    .collect(),
            );
        }
        // Uniform grid at the nominal recording rate (exact when f is not swept), then
        // anti-aliased decimation.
        let dt = 1.0 / self.record_hz();
        let t_end = rec.t_s[n - 1];
        let m = (t_end / dt).floor() as usize + 1;
        let mut series = BTreeMap::new();
        for (name, x) in raw {
            let mut k = 0usize;
            let uniform: Vec<f64> = (0..m)
                .map(|j| {
                    let t = j as f64 * dt;
                    while k + 2 < n && rec.t_s[k + 1] < t {
                        k += 1;
                    }
                    let (t0, t1) = (rec.t_s[k], rec.t_s[k + 1]);
                    let a = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
                    x[k] * (1.0 - a) + x[k + 1] * a
                })
                .collect();
            let d: Vec<f64> = decimate(&uniform, DECIMATION)?;
            series.insert(name, d);
        }
        Ok(Flown {
            fs_hz: self.record_hz() / DECIMATION as f64,
            series,
        })
    }
}

/// The runs of a set of sweeps by channel name, and why the others did not complete.
#[derive(Debug, Default)]
pub struct Sweeps {
    /// Completed runs.
    pub flown: BTreeMap<&'static str, Flown>,
    /// Runs that diverged or failed, with the reason (time, state, limit).
    pub failed: BTreeMap<&'static str, String>,
}

impl Sweeps {
    /// The runs of the named swept inputs.
    ///
    /// # Errors
    /// Names a sweep that did not complete, with its reason.
    pub fn runs(&self, names: &[&str]) -> Result<Vec<&Flown>> {
        names
            .iter()
            .map(|n| match self.flown.get(*n) {
                Some(f) => Ok(f),
                None => Err(anyhow!(
                    "the {n} sweep did not complete: {}",
                    self.failed.get(*n).map_or("not flown", String::as_str)
                )),
            })
            .collect()
    }
}

/// Flies one sweep per `(channel, amplitude)` in parallel over `band_hz` for `sweep_s` (then
/// [`SETTLE_S`] of settling); a run that diverges is kept in [`Sweeps::failed`] with its
/// reason (time, state, limit), which is also pushed to `notes`.
pub fn fly_sweeps(
    flight: &Flight<'_>,
    amplitudes: &[(Input, f64)],
    band_hz: (f64, f64),
    sweep_s: f64,
    notes: &mut Vec<String>,
) -> Sweeps {
    let duration = sweep_s + SETTLE_S;
    let fs = flight.record_hz();
    let runs: Vec<(Input, Result<Flown>)> = amplitudes
        .par_iter()
        .map(|&(c, a)| {
            let e = sweep(c, a, band_hz, sweep_s, fs);
            (c, e.and_then(|e| flight.fly(&[e], duration)))
        })
        .collect();
    let mut out = Sweeps::default();
    for (c, run) in runs {
        match run {
            Ok(f) => {
                out.flown.insert(c.name(), f);
            }
            Err(e) => {
                notes.push(format!(
                    "{} {} sweep: {e:#}",
                    flight.vehicle.name(),
                    c.name()
                ));
                out.failed.insert(c.name(), format!("{e:#}"));
            }
        }
    }
    out
}

/// Records a parameter's Cramer-Rao and insensitivity percentages and our linearized value
/// under `key/...`.
pub fn record_bounds(
    r: &mut haltere_report::StudyResult,
    key: &str,
    par: &haltere_sysid::fit::Parameter,
    linearized: f64,
) {
    r.number(&format!("{key}/cr_percent"), par.cr_percent);
    r.number(
        &format!("{key}/insensitivity_percent"),
        par.insensitivity_percent,
    );
    r.number(&format!("{key}/linearized"), linearized);
}

/// The trim state of the simulator: trim body velocity and pitch attitude, at the origin.
pub fn trim_state(trim: &Trim) -> [f64; 12] {
    to_vec(&BodyState {
        velocity_m_s: Vector3::new(trim.velocity_m_s[0], 0.0, trim.velocity_m_s[2]),
        euler_rad: Vector3::new(0.0, trim.theta_rad, 0.0),
        ..Default::default()
    })
}

/// Conditioned responses of `outputs` to `inputs` (series names) from several runs: each
/// window's spectral matrices are averaged over the runs, weighted by their segment counts,
/// then combined across windows (composite) and conditioned (MIMO).
///
/// # Errors
/// Missing series, records too short for the windows, singular input spectra.
pub fn responses(
    runs: &[&Flown],
    inputs: &[String],
    outputs: &[String],
    settings: &Settings,
) -> Result<Frf> {
    let first = runs.first().context("no runs to identify from")?;
    let fs = first.fs_hz;
    let grid = FreqGrid::Czt {
        f_start_hz: settings.min_hz,
        f_end_hz: settings.max_hz,
        count: settings.grid_points.max(2),
    };
    let mut parts = Vec::new();
    for &w in &settings.windows_s {
        let welch = Welch::from_seconds(w, settings.overlap, fs)?;
        let mut sum: Option<SpectralMatrix> = None;
        for run in runs {
            let channels: Vec<&[f64]> = inputs
                .iter()
                .chain(outputs)
                .map(|n| run.get(n))
                .collect::<Result<_>>()?;
            let sm = spectra::spectral_matrix(&channels, fs, welch, &grid)?;
            sum = Some(match sum {
                None => {
                    let mut s = sm.clone();
                    for (k, g) in s.g.iter_mut().enumerate() {
                        *g *= sm.averages[k / (sm.channels * sm.channels)];
                    }
                    s
                }
                Some(mut acc) => {
                    let c2 = sm.channels * sm.channels;
                    for (k, g) in acc.g.iter_mut().enumerate() {
                        *g += sm.g[k] * sm.averages[k / c2];
                    }
                    for (a, b) in acc.averages.iter_mut().zip(&sm.averages) {
                        *a += b;
                    }
                    acc
                }
            });
        }
        let mut s = sum.context("no runs")?;
        let c2 = s.channels * s.channels;
        let avgs = s.averages.clone();
        for (k, g) in s.g.iter_mut().enumerate() {
            *g /= avgs[k / c2].max(1e-300);
        }
        parts.push(s);
    }
    // Conditioned responses per window, then the per-pair composite (random error plus
    // resolution bias against the longest window), as `haltere identify` does.
    let per_window = parts
        .iter()
        .map(|p| frf::mimo(p, inputs.len()))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(frf::composite(&per_window, &settings.windows_s)?)
}

/// Analysis settings for runs of `record_s` seconds in the band `[min_hz, max_hz]`; the lower
/// edge is raised to two periods of the longest window (half the record) if needed.
pub fn settings(record_s: f64, min_hz: f64, max_hz: f64) -> Settings {
    let min_hz = min_hz.max(4.0 / record_s);
    Settings::for_record(record_s, min_hz, max_hz)
}

/// The index of input `name` of `ss`, matching either the full name or the part after a
/// series prefix (`Phi` finds `cmd:Phi`).
///
/// # Errors
/// Names the input and those there are.
pub fn input_col(ss: &StateSpace, name: &str) -> Result<usize> {
    ss.inputs
        .iter()
        .position(|x| x == name || x.split_once(':').is_some_and(|(_, i)| i == name))
        .with_context(|| format!("model has no input {name:?} (has {:?})", ss.inputs))
}

/// A structure on `start`'s states and inputs whose free entries are `free` (`(name, row,
/// column)`, the column a state for A or an input for B); every other entry is fixed at
/// `start`'s value, and the free ones start there.
///
/// # Errors
/// Unknown names.
pub fn structure(
    start: &StateSpace,
    outputs: &[&str],
    free: &[(&str, &str, &str)],
) -> Result<Structure> {
    let (n, m) = (start.n_states(), start.n_inputs());
    let mut a: Vec<Vec<RawEntry>> = (0..n)
        .map(|i| (0..n).map(|j| RawEntry::Number(start.a[(i, j)])).collect())
        .collect();
    let mut b: Vec<Vec<RawEntry>> = (0..n)
        .map(|i| (0..m).map(|j| RawEntry::Number(start.b[(i, j)])).collect())
        .collect();
    let mut values = BTreeMap::new();
    for (name, row, col) in free {
        let i = start.state_index(row)?;
        if let Ok(j) = start.state_index(col) {
            a[i][j] = RawEntry::Symbol((*name).to_string());
            values.insert((*name).to_string(), start.a[(i, j)]);
        } else {
            let j = input_col(start, col)?;
            b[i][j] = RawEntry::Symbol((*name).to_string());
            values.insert((*name).to_string(), start.b[(i, j)]);
        }
    }
    Ok(Structure::from_raw(
        start.states.clone(),
        start.inputs.clone(),
        outputs.iter().map(|s| (*s).to_string()).collect(),
        &a,
        &b,
        &BTreeMap::new(),
        &values,
        None,
    )?)
}

/// Points of the pairs `keep` accepts (output, input names), each with coherence above the
/// threshold.
pub fn points(frf: &Frf, s: &Structure, settings: &Settings, keep: &[(&str, &str)]) -> Vec<TfData> {
    let (data, _) = haltere_sysid::identify::points(frf, s, settings);
    data.into_iter()
        .filter(|d| {
            keep.iter().any(|(o, i)| {
                s.outputs[d.output] == *o
                    && (s.inputs[d.input] == *i
                        || s.inputs[d.input]
                            .split_once(':')
                            .is_some_and(|(_, x)| x == *i))
            })
        })
        .collect()
}

/// One identification: the structure, the responses, the fitted points and the fit.
#[derive(Debug, Clone)]
pub struct Identified {
    /// The structure fitted.
    pub structure: Structure,
    /// The composite conditioned responses.
    pub frf: Frf,
    /// The fit.
    pub fit: FitResult,
    /// Parameters dropped by structure reduction (empty without reduction).
    pub dropped: Vec<String>,
}

impl Identified {
    /// A parameter by name.
    pub fn param(&self, name: &str) -> Option<&haltere_sysid::fit::Parameter> {
        self.fit.parameters.iter().find(|p| p.name == name)
    }
}

/// Responses, point selection and fit, with model-structure reduction among `reducible`
/// (empty: none): while one of them is past the CIFER guideline (Cramer-Rao > 20 % or
/// insensitivity > 10 %; Tischler and Remple 2012, sec 12.5), the worst (largest
/// insensitivity, then Cramer-Rao bound) is fixed at zero and the rest refitted from the
/// previous values. Only the named candidates (e.g. cross-coupling terms) may be dropped,
/// so a published table's entries are always identified.
///
/// # Errors
/// As [`responses`] and the fit; no coherent pair to fit.
pub fn identify(
    runs: &[&Flown],
    s: &Structure,
    set: &Settings,
    keep: &[(&str, &str)],
    reducible: &[&str],
) -> Result<Identified> {
    let frf = responses(runs, &s.inputs, &s.outputs, set)?;
    let data = points(&frf, s, set, keep);
    if data.is_empty() {
        bail!(
            "no response among {keep:?} reached coherence {} in {:.2}-{:.1} Hz",
            set.coherence_min,
            set.min_hz,
            set.max_hz
        );
    }
    let mut current = s.clone();
    let mut dropped = Vec::new();
    loop {
        let fit = haltere_sysid::fit::fit(&current, &data)?;
        let worst = fit
            .parameters
            .iter()
            .filter(|p| {
                reducible.contains(&p.name.as_str()) && (p.flagged() || p.cr_percent.is_nan())
            })
            .max_by(|a, b| {
                a.insensitivity_percent
                    .total_cmp(&b.insensitivity_percent)
                    .then(a.cr_percent.total_cmp(&b.cr_percent))
            })
            .map(|p| p.name.clone());
        let Some(name) = worst else {
            return Ok(Identified {
                structure: current,
                frf,
                fit,
                dropped,
            });
        };
        // Refit from the values just found (the dropped one is gone from the vector).
        let values: BTreeMap<&str, f64> = fit
            .parameters
            .iter()
            .map(|q| (q.name.as_str(), q.value))
            .collect();
        let mut next = current.fixed(&name, 0.0);
        next.start = next.params.iter().map(|n| values[n.as_str()]).collect();
        dropped.push(name);
        current = next;
    }
}

/// `start` with inputs renamed to series names `<prefix>:<input>`.
pub fn series_inputs(mut start: StateSpace, prefix: &str) -> StateSpace {
    start.inputs = start
        .inputs
        .iter()
        .map(|n| format!("{prefix}:{n}"))
        .collect();
    start
}

/// Bode figures (magnitude, phase, coherence over log10 frequency) of one pair: the measured
/// composite response at every grid point with coherence of at least 0.3 against the
/// identified model. Returns `(magnitude, phase, coherence)` SVGs.
///
/// # Errors
/// Unknown names, drawing errors.
pub fn bode(id: &Identified, output: &str, input: &str, title: &str) -> Result<[String; 3]> {
    let s = &id.structure;
    let o = s
        .outputs
        .iter()
        .position(|x| x == output)
        .with_context(|| format!("no output {output}"))?;
    let i = input_col(&id.fit.model, input)?;
    let frf = &id.frf;
    let mut mag = Vec::new();
    let mut ph = Vec::new();
    let mut coh = Vec::new();
    let mut mag_fit = Vec::new();
    let mut ph_fit = Vec::new();
    for k in 0..frf.freq_hz.len() {
        let f = frf.freq_hz[k];
        let x = f.log10();
        let g2 = frf.coherence_at(o, i, k);
        coh.push((x, g2));
        let model_h = id
            .fit
            .model
            .transfer_at(Complex64::new(0.0, 2.0 * std::f64::consts::PI * f))?[(o, i)];
        mag_fit.push((x, 20.0 * model_h.norm().log10()));
        ph_fit.push((x, model_h.arg().to_degrees()));
        if g2 >= 0.3 {
            let h = frf.h_at(o, i, k);
            mag.push((x, 20.0 * h.norm().log10()));
            ph.push((x, h.arg().to_degrees()));
        }
    }
    let xl = "log10 f (f in Hz)";
    let draw = |p: Plot| {
        p.to_svg(480, 300)
            .map_err(|e| anyhow!("drawing {title}: {e}"))
    };
    Ok([
        draw(
            Plot::new(&format!("{title}: magnitude"), xl, "|H| (dB, SI units)")
                .with(Series::new("measured (composite)", mag, Mark::Dot))
                .with(Series::new("identified", mag_fit, Mark::Line)),
        )?,
        draw(
            Plot::new(&format!("{title}: phase"), xl, "phase (deg)")
                .with(Series::new("measured (composite)", ph, Mark::Dot))
                .with(Series::new("identified", ph_fit, Mark::Line)),
        )?,
        draw(
            Plot::new(&format!("{title}: coherence"), xl, "partial coherence").with(Series::new(
                "gamma^2",
                coh,
                Mark::Line,
            )),
        )?,
    ])
}

/// Nominal poles, the Monte Carlo cloud as plot points, and the fraction of draws that keep
/// the nominal pole structure.
#[derive(Debug, Clone)]
pub struct PoleCloud {
    /// Poles of the identified model.
    pub nominal: Vec<Complex64>,
    /// Poles of every draw, `(re, im)`.
    pub cloud: Vec<(f64, f64)>,
    /// Share of draws with the nominal structure.
    pub fraction_kept: f64,
}

/// The poles of an identified model and a Monte Carlo cloud of them under normally
/// distributed errors at each parameter's Cramer-Rao standard deviation (MODEL sec 8,
/// Fig 3.16), as plot points, with the fraction of draws that keep the pole structure.
///
/// # Errors
/// Unknown parameter positions, eigenvalue failures.
pub fn pole_cloud(
    id: &Identified,
    free: &[(&str, &str, &str)],
    samples: usize,
    seed: u64,
) -> Result<PoleCloud> {
    let model = &id.fit.model;
    let mut params = Vec::new();
    for (name, row, col) in free {
        let Some(p) = id.param(name) else { continue };
        if !p.cr_percent.is_finite() {
            continue;
        }
        let par = if model.state_index(col).is_ok() {
            Parameter::new(model, Matrix::A, row, col, p.cr_percent)?
        } else {
            let j = input_col(model, col)?;
            Parameter {
                matrix: Matrix::B,
                row: model.state_index(row)?,
                col: j,
                std_percent: p.cr_percent,
            }
        };
        params.push(par);
    }
    let spread = pole_spread(model, &params, None, samples.max(1), seed)?;
    let cloud = spread
        .samples
        .iter()
        .flatten()
        .map(|z| (z.re, z.im))
        .collect();
    Ok(PoleCloud {
        nominal: spread.nominal.clone(),
        cloud,
        fraction_kept: spread.fraction_kept(),
    })
}
