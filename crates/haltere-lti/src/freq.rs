//! Frequency response, gain and phase margins, ADS-33 bandwidth and phase delay.
//!
//! Conventions (fixed here once):
//! - frequency in rad/s unless a name ends in `_hz`; magnitude in dB (`20 log10 |G|`);
//!   phase in deg, unwrapped along the grid starting from the principal value
//!   (-180, 180] at the lowest frequency (as `numpy.unwrap` of `angle`).
//! - Margins are those of the loop `G` closed with unit negative feedback. At a phase
//!   crossover (phase = -180 + 360 k, `G(jw)` on the negative real axis) the gain margin is
//!   `-20 log10 |G|` dB; at a gain crossover (|G| = 1) the phase margin is
//!   `mod(phase, 360) - 180` deg. When there are several crossings the margin of least
//!   magnitude is reported, as python-control's `stability_margins` does. No crossing in
//!   the grid means an infinite margin, written `None`.
//! - ADS-33E-PRF bandwidth (US Army AVSCOM, 2000, sec 3.4; Hoh et al.): `w_180` is the
//!   lowest frequency where the unwrapped phase is -180 deg; the phase bandwidth is the
//!   lowest frequency where the phase is -135 deg (45 deg phase margin); the gain bandwidth
//!   is the frequency below `w_180` where the gain is 6 dB above the gain at `w_180`
//!   (6 dB gain margin); the bandwidth is the lesser of the two. The phase delay is
//!   `tau_p = (phi(w_180) - phi(2 w_180)) / (57.3 * 2 w_180)` s with phases in deg (we
//!   use 180/pi for 57.3). Without `w_180` the gain bandwidth and phase delay are
//!   undefined and reported `None` (the "infinite" of Faruque 2011, Table 3.3).

use num_complex::Complex64;
use serde::Serialize;

use crate::error::AnalysisError;
use crate::model::StateSpace;

/// `n` frequencies spaced evenly in log between `omega_lo_rad_s` and `omega_hi_rad_s`.
///
/// # Errors
/// [`AnalysisError::OutOfRange`] unless `0 < lo < hi` are finite and `n >= 2`.
pub fn log_grid(
    omega_lo_rad_s: f64,
    omega_hi_rad_s: f64,
    n: usize,
) -> Result<Vec<f64>, AnalysisError> {
    AnalysisError::check(
        omega_lo_rad_s > 0.0 && omega_lo_rad_s.is_finite(),
        "omega_lo_rad_s",
        omega_lo_rad_s,
        "(0, omega_hi_rad_s)",
    )?;
    AnalysisError::check(
        omega_hi_rad_s > omega_lo_rad_s && omega_hi_rad_s.is_finite(),
        "omega_hi_rad_s",
        omega_hi_rad_s,
        "(omega_lo_rad_s, inf)",
    )?;
    AnalysisError::check(n >= 2, "n", n as f64, "[2, inf)")?;
    let (l0, l1) = (omega_lo_rad_s.ln(), omega_hi_rad_s.ln());
    Ok((0..n)
        .map(|i| (l0 + (l1 - l0) * i as f64 / (n - 1) as f64).exp())
        .collect())
}

/// A grid that covers the dynamics of a model: 200 points per decade from 1/100 of its
/// slowest nonzero pole to 100 times its fastest (0.01 to 1000 rad/s for a model with no
/// nonzero pole).
///
/// # Errors
/// As [`crate::modes::eigenvalues`].
pub fn default_grid(ss: &StateSpace) -> Result<Vec<f64>, AnalysisError> {
    let mags: Vec<f64> = crate::modes::eigenvalues(&ss.a)?
        .iter()
        .map(|z| z.norm())
        .filter(|&m| m > 0.0)
        .collect();
    let lo = mags.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = mags.iter().copied().fold(0.0, f64::max);
    let (lo, hi) = if mags.is_empty() {
        (1e-2, 1e3)
    } else {
        (lo / 100.0, hi * 100.0)
    };
    let decades = (hi / lo).log10();
    log_grid(lo, hi, (decades * 200.0).ceil() as usize + 1)
}

/// Phases in deg unwrapped so that consecutive values differ by less than 180 deg.
pub fn unwrap_deg(phase_deg: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(phase_deg.len());
    let mut offset = 0.0;
    for (i, &p) in phase_deg.iter().enumerate() {
        if i > 0 {
            let prev = phase_deg[i - 1];
            offset -= 360.0 * ((p - prev) / 360.0).round();
        }
        out.push(p + offset);
    }
    out
}

/// One single-input single-output frequency response on a grid.
#[derive(Debug, Clone, Serialize)]
pub struct FrequencyResponse {
    /// Input name.
    pub input: String,
    /// Output name.
    pub output: String,
    /// Frequencies, rad/s.
    pub omega_rad_s: Vec<f64>,
    /// Frequencies, Hz.
    pub freq_hz: Vec<f64>,
    /// Magnitude, dB.
    pub magnitude_db: Vec<f64>,
    /// Unwrapped phase, deg.
    pub phase_deg: Vec<f64>,
    /// The complex response itself.
    #[serde(skip)]
    pub response: Vec<Complex64>,
}

fn db(z: Complex64) -> f64 {
    20.0 * z.norm().log10()
}

impl FrequencyResponse {
    /// The response of `g` sampled on `omega_rad_s`.
    ///
    /// # Errors
    /// Whatever `g` returns; [`AnalysisError::BadArgument`] for a grid that is empty, not
    /// positive or not increasing.
    pub fn sample<F>(
        input: &str,
        output: &str,
        g: &F,
        omega_rad_s: &[f64],
    ) -> Result<Self, AnalysisError>
    where
        F: Fn(f64) -> Result<Complex64, AnalysisError>,
    {
        check_grid(omega_rad_s)?;
        let response = omega_rad_s
            .iter()
            .map(|&w| g(w))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self::from_response(
            input,
            output,
            omega_rad_s.to_vec(),
            response,
        ))
    }

    fn from_response(
        input: &str,
        output: &str,
        omega_rad_s: Vec<f64>,
        response: Vec<Complex64>,
    ) -> Self {
        let raw: Vec<f64> = response.iter().map(|z| z.arg().to_degrees()).collect();
        Self {
            input: input.to_string(),
            output: output.to_string(),
            freq_hz: omega_rad_s
                .iter()
                .map(|w| w / (2.0 * std::f64::consts::PI))
                .collect(),
            omega_rad_s,
            magnitude_db: response.iter().map(|&z| db(z)).collect(),
            phase_deg: unwrap_deg(&raw),
            response,
        }
    }
}

fn check_grid(omega_rad_s: &[f64]) -> Result<(), AnalysisError> {
    if omega_rad_s.len() < 2 {
        return Err(AnalysisError::BadArgument {
            name: "omega_rad_s",
            message: format!("needs at least 2 frequencies, has {}", omega_rad_s.len()),
        });
    }
    let ok = omega_rad_s[0] > 0.0
        && omega_rad_s.windows(2).all(|w| w[1] > w[0])
        && omega_rad_s.iter().all(|w| w.is_finite());
    if !ok {
        return Err(AnalysisError::BadArgument {
            name: "omega_rad_s",
            message: "frequencies must be finite, positive and increasing".into(),
        });
    }
    Ok(())
}

/// The response from one named input to one named output of a model.
///
/// # Errors
/// [`crate::ModelError::UnknownName`] for a name the model lacks;
/// [`crate::ModelError::SingularAt`] when a grid frequency is a pole on the imaginary axis.
pub fn frequency_response(
    ss: &StateSpace,
    input: &str,
    output: &str,
    omega_rad_s: &[f64],
) -> Result<FrequencyResponse, AnalysisError> {
    let g = siso(ss, input, output)?;
    FrequencyResponse::sample(input, output, &g, omega_rad_s)
}

/// The responses of every (output, input) pair on one grid, from one factorisation of
/// `(jw I - A)` per frequency. Indexed `[output][input]`.
///
/// # Errors
/// As [`frequency_response`].
pub fn frequency_response_all(
    ss: &StateSpace,
    omega_rad_s: &[f64],
) -> Result<Vec<Vec<FrequencyResponse>>, AnalysisError> {
    check_grid(omega_rad_s)?;
    let mats = omega_rad_s
        .iter()
        .map(|&w| ss.transfer_at(Complex64::new(0.0, w)))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((0..ss.n_outputs())
        .map(|o| {
            (0..ss.n_inputs())
                .map(|i| {
                    FrequencyResponse::from_response(
                        &ss.inputs[i],
                        &ss.outputs[o],
                        omega_rad_s.to_vec(),
                        mats.iter().map(|m| m[(o, i)]).collect(),
                    )
                })
                .collect()
        })
        .collect())
}

/// The SISO transfer function `w -> G(jw)` from a named input to a named output, evaluated
/// on a single-input single-output copy of the model (one solve per frequency).
///
/// # Errors
/// [`crate::ModelError::UnknownName`] for a name the model lacks.
pub fn siso(
    ss: &StateSpace,
    input: &str,
    output: &str,
) -> Result<impl Fn(f64) -> Result<Complex64, AnalysisError> + use<>, AnalysisError> {
    let i = ss.input_index(input)?;
    let o = ss.output_index(output)?;
    let n = ss.n_states();
    let one = StateSpace::with_outputs(
        ss.a.clone(),
        faer::Mat::from_fn(n, 1, |r, _| ss.b[(r, i)]),
        faer::Mat::from_fn(1, n, |_, c| ss.c[(o, c)]),
        faer::Mat::from_fn(1, 1, |_, _| ss.d[(o, i)]),
        ss.states.clone(),
        vec![input.to_string()],
        vec![output.to_string()],
    )?;
    Ok(move |w: f64| Ok(one.transfer_at(Complex64::new(0.0, w))?[(0, 0)]))
}

/// A crossing of a level by the gain or the phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crossing {
    /// Where it happens, rad/s.
    pub omega_rad_s: f64,
    /// The margin there: gain margin in dB at a phase crossover, phase margin in deg at a
    /// gain crossover.
    pub margin: f64,
}

/// Gain and phase margins of a loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Margins {
    /// Gain margin, dB, of least magnitude over the phase crossovers; `None` (infinite) if
    /// the phase never reaches -180 + 360 k deg on the grid.
    pub gain_margin_db: Option<f64>,
    /// Its phase-crossover frequency, rad/s.
    pub phase_crossover_rad_s: Option<f64>,
    /// Phase margin, deg, of least magnitude over the gain crossovers; `None` (infinite) if
    /// the gain never crosses 0 dB on the grid.
    pub phase_margin_deg: Option<f64>,
    /// Its gain-crossover frequency, rad/s.
    pub gain_crossover_rad_s: Option<f64>,
    /// Every phase crossover with its gain margin (dB), by increasing frequency.
    pub phase_crossovers: Vec<Crossing>,
    /// Every gain crossover with its phase margin (deg), by increasing frequency.
    pub gain_crossovers: Vec<Crossing>,
}

/// ADS-33 handling-qualities measures of one response, with its margins.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HandlingQualities {
    /// Gain and phase margins.
    pub margins: Margins,
    /// Lowest frequency where the unwrapped phase is -180 deg, rad/s.
    pub omega_180_rad_s: Option<f64>,
    /// Phase bandwidth (phase = -135 deg), rad/s; `None` if never reached (infinite).
    pub bandwidth_phase_rad_s: Option<f64>,
    /// Gain bandwidth (gain 6 dB above that at `w_180`), rad/s; `None` without `w_180`.
    pub bandwidth_gain_rad_s: Option<f64>,
    /// The lesser of the two; `None` if both are infinite.
    pub bandwidth_rad_s: Option<f64>,
    /// ADS-33 phase delay, s; `None` without `w_180`.
    pub phase_delay_s: Option<f64>,
}

/// A sampled response that can be refined between grid points.
struct Refiner<'g, F> {
    g: &'g F,
    fr: FrequencyResponse,
}

/// Bisection in log frequency for the zero of `f` on `[lo, hi]` where `f(lo)` and `f(hi)`
/// differ in sign. 100 halvings of at most a decade reach the f64 resolution of w.
fn bisect<E>(
    mut lo: f64,
    mut hi: f64,
    f_lo: f64,
    f: impl Fn(f64) -> Result<f64, E>,
) -> Result<f64, E> {
    let mut s_lo = f_lo.signum();
    for _ in 0..100 {
        let mid = (lo * hi).sqrt();
        if mid <= lo || mid >= hi {
            break;
        }
        let v = f(mid)?;
        if v == 0.0 {
            return Ok(mid);
        }
        if v.signum() == s_lo {
            lo = mid;
            s_lo = v.signum();
        } else {
            hi = mid;
        }
    }
    Ok((lo * hi).sqrt())
}

impl<F> Refiner<'_, F>
where
    F: Fn(f64) -> Result<Complex64, AnalysisError>,
{
    /// Phase at `w` inside grid interval `k`, on the branch of the unwrapped grid phase.
    fn phase_in(&self, k: usize, w: f64) -> Result<f64, AnalysisError> {
        let (w0, w1) = (self.fr.omega_rad_s[k], self.fr.omega_rad_s[k + 1]);
        let (p0, p1) = (self.fr.phase_deg[k], self.fr.phase_deg[k + 1]);
        let t = (w / w0).ln() / (w1 / w0).ln();
        let reference = p0 + (p1 - p0) * t;
        let raw = (self.g)(w)?.arg().to_degrees();
        Ok(raw + 360.0 * ((reference - raw) / 360.0).round())
    }

    fn mag_db(&self, w: f64) -> Result<f64, AnalysisError> {
        Ok(db((self.g)(w)?))
    }

    /// Where, in interval `k`, the sampled curve `y` (phase or gain) crosses `level`, refined
    /// by bisection on the continuous `f(w) - level`.
    fn crossing(
        &self,
        k: usize,
        y: &[f64],
        level: f64,
        f: impl Fn(f64) -> Result<f64, AnalysisError>,
    ) -> Result<Option<f64>, AnalysisError> {
        let (y0, y1) = (y[k] - level, y[k + 1] - level);
        if y0 == 0.0 {
            return Ok(Some(self.fr.omega_rad_s[k]));
        }
        if y0.signum() == y1.signum() || y1 == 0.0 {
            return Ok(None);
        }
        let (w0, w1) = (self.fr.omega_rad_s[k], self.fr.omega_rad_s[k + 1]);
        bisect(w0, w1, y0, |w| Ok(f(w)? - level)).map(Some)
    }

    /// The frequency in interval `k` where the unwrapped phase equals `level` (deg).
    fn phase_level(&self, k: usize, level: f64) -> Result<Option<f64>, AnalysisError> {
        self.crossing(k, &self.fr.phase_deg, level, |w| self.phase_in(k, w))
    }

    /// The frequency in interval `k` where the gain equals `level_db`, if it crosses there.
    fn gain_level(&self, k: usize, level_db: f64) -> Result<Option<f64>, AnalysisError> {
        self.crossing(k, &self.fr.magnitude_db, level_db, |w| self.mag_db(w))
    }

    fn intervals(&self) -> usize {
        self.fr.omega_rad_s.len() - 1
    }

    fn margins(&self) -> Result<Margins, AnalysisError> {
        let mut phase_crossovers = Vec::new();
        for k in 0..self.intervals() {
            let (p0, p1) = (self.fr.phase_deg[k], self.fr.phase_deg[k + 1]);
            // Levels -180 + 360 j with min(p0, p1) <= level < max(p0, p1).
            let lo = ((p0.min(p1) + 180.0) / 360.0).ceil() as i64;
            let hi = ((p0.max(p1) + 180.0) / 360.0).floor() as i64;
            for j in lo..=hi {
                let level = -180.0 + 360.0 * j as f64;
                if let Some(w) = self.phase_level(k, level)? {
                    phase_crossovers.push(Crossing {
                        omega_rad_s: w,
                        margin: -self.mag_db(w)?,
                    });
                }
            }
        }
        let mut gain_crossovers = Vec::new();
        for k in 0..self.intervals() {
            if let Some(w) = self.gain_level(k, 0.0)? {
                let p = self.phase_in(k.min(self.intervals() - 1), w)?;
                gain_crossovers.push(Crossing {
                    omega_rad_s: w,
                    margin: p.rem_euclid(360.0) - 180.0,
                });
            }
        }
        let least = |v: &[Crossing]| {
            v.iter()
                .copied()
                .min_by(|a, b| a.margin.abs().total_cmp(&b.margin.abs()))
        };
        let gm = least(&phase_crossovers);
        let pm = least(&gain_crossovers);
        Ok(Margins {
            gain_margin_db: gm.map(|c| c.margin),
            phase_crossover_rad_s: gm.map(|c| c.omega_rad_s),
            phase_margin_deg: pm.map(|c| c.margin),
            gain_crossover_rad_s: pm.map(|c| c.omega_rad_s),
            phase_crossovers,
            gain_crossovers,
        })
    }

    /// Lowest frequency where the unwrapped phase is `level`, with its grid interval.
    fn first_phase(&self, level: f64) -> Result<Option<(usize, f64)>, AnalysisError> {
        for k in 0..self.intervals() {
            if let Some(w) = self.phase_level(k, level)? {
                return Ok(Some((k, w)));
            }
        }
        Ok(None)
    }

    /// Phase at `w_to >= w_from`, continued from the grid branch at `w_from` (interval `k`)
    /// through 100 log-spaced points per octave (finer than the 200 per decade of
    /// [`default_grid`]), so that it may leave the grid.
    fn phase_continued(&self, k: usize, w_from: f64, w_to: f64) -> Result<f64, AnalysisError> {
        let mut p = self.phase_in(k, w_from)?;
        let steps = (100.0 * (w_to / w_from).log2()).ceil().max(1.0) as usize;
        for i in 1..=steps {
            let w = w_from * (w_to / w_from).powf(i as f64 / steps as f64);
            let raw = (self.g)(w)?.arg().to_degrees();
            p = raw + 360.0 * ((p - raw) / 360.0).round();
        }
        Ok(p)
    }

    fn handling_qualities(&self) -> Result<HandlingQualities, AnalysisError> {
        let margins = self.margins()?;
        let bw_phase = self.first_phase(-135.0)?.map(|(_, w)| w);
        let w180 = self.first_phase(-180.0)?;
        let mut bw_gain = None;
        let mut phase_delay_s = None;
        if let Some((k180, w)) = w180 {
            let level = self.mag_db(w)? + 6.0;
            // The crossing of the +6 dB level nearest below w_180.
            let mut k = k180 + 1;
            while k > 0 {
                k -= 1;
                let hit = if k == k180 {
                    let m0 = self.fr.magnitude_db[k] - level;
                    let m1 = self.mag_db(w)? - level;
                    if m0.signum() != m1.signum() {
                        Some(bisect(self.fr.omega_rad_s[k], w, m0, |x| {
                            Ok::<_, AnalysisError>(self.mag_db(x)? - level)
                        })?)
                    } else {
                        None
                    }
                } else {
                    self.gain_level(k, level)?
                };
                if hit.is_some() {
                    bw_gain = hit;
                    break;
                }
            }
            let p2 = self.phase_continued(k180, w, 2.0 * w)?;
            phase_delay_s = Some((-180.0 - p2).to_radians() / (2.0 * w));
        }
        let bandwidth_rad_s = match (bw_phase, bw_gain) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        Ok(HandlingQualities {
            margins,
            omega_180_rad_s: w180.map(|(_, w)| w),
            bandwidth_phase_rad_s: bw_phase,
            bandwidth_gain_rad_s: bw_gain,
            bandwidth_rad_s,
            phase_delay_s,
        })
    }
}

/// Gain and phase margins of the loop `g`, crossings located on `omega_rad_s` and refined by
/// bisection to f64 resolution.
///
/// # Errors
/// Whatever `g` returns; [`AnalysisError::BadArgument`] for a bad grid.
pub fn margins<F>(g: &F, omega_rad_s: &[f64]) -> Result<Margins, AnalysisError>
where
    F: Fn(f64) -> Result<Complex64, AnalysisError>,
{
    let fr = FrequencyResponse::sample("", "", g, omega_rad_s)?;
    Refiner { g, fr }.margins()
}

/// Margins, ADS-33 bandwidth and phase delay of the response `g` (see the module notes for
/// the definitions).
///
/// # Errors
/// As [`margins`].
pub fn handling_qualities<F>(g: &F, omega_rad_s: &[f64]) -> Result<HandlingQualities, AnalysisError>
where
    F: Fn(f64) -> Result<Complex64, AnalysisError>,
{
    let fr = FrequencyResponse::sample("", "", g, omega_rad_s)?;
    Refiner { g, fr }.handling_qualities()
}

/// As [`handling_qualities`], on a response already sampled from `g` (for example one of
/// [`frequency_response_all`]), so that many pairs share one factorisation per frequency.
///
/// # Errors
/// Whatever `g` returns while crossings are refined.
pub fn handling_qualities_sampled<F>(
    g: &F,
    fr: FrequencyResponse,
) -> Result<HandlingQualities, AnalysisError>
where
    F: Fn(f64) -> Result<Complex64, AnalysisError>,
{
    check_grid(&fr.omega_rad_s)?;
    Refiner { g, fr }.handling_qualities()
}
