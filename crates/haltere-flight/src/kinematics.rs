//! Wing kinematic programs and the biologically inspired control inputs.
//!
//! Each wing moves by 2-3-2 Euler angles (Faruque 2011, sec 2.3.1, eq 3.13): the stroke plane
//! is inclined by `beta` about the pitch axis, the wing sweeps through the stroke angle `phi`
//! within that plane, and pitches about its span by the geometric angle `alpha_g`.
//!
//! Sign conventions (fixed here once, used everywhere):
//! - `phi > 0` sweeps the wing toward the head. This is the sense in which eq 3.11 and the
//!   positive pitch control derivative `M_phioff` (eq 3.23) hold: moving the mean wing position
//!   forward pitches the nose up.
//! - `beta > 0` is a right-handed rotation of the stroke plane about `y_S` (eq 3.13): the
//!   front of the stroke plane rises and the mean lift tilts backward, so `X_beta = -g` at a
//!   level-stroke hover (the dissertation quotes `X_beta = g` as a magnitude).
//! - `alpha_g > 0` is the pitch of the half-stroke on which `phi` decreases (the upstroke, with
//!   the wing moving toward the tail); on the other half-stroke `alpha_g < 0`. The
//!   aerodynamics take the chord line at `alpha_g` to the stroke plane and work out the angle
//!   of attack from the incident flow, so either sign gives lift when it matches the motion.
//! - The pitch asymmetry `u_d` is added to `alpha_g` (eq 8.3), so `u_d > 0` raises the angle
//!   of attack on the upstroke and lowers it on the downstroke: `u_d = (alpha_u - alpha_d)/2`.
//!
//! The tanh pitch programs are used as the dissertation writes them, without dividing by
//! `tanh(2.7) = 0.991`: `alpha_max` is the amplitude parameter and the true peak is 0.991 of it.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::series::{AngleHistory, FourierSeries, PeriodicTable};

/// Control inputs of one wing, or their collective / differential parts (eq 3.2).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WingInputs {
    /// Flapping frequency `f`, Hz.
    pub f_hz: f64,
    /// Stroke amplitude `Phi`, rad (the stroke is `Phi cos(2 pi f t) + phi_off`).
    pub stroke_amplitude_rad: f64,
    /// Stroke-plane inclination `beta`, rad.
    pub stroke_plane_rad: f64,
    /// Stroke offset `phi_off`, rad.
    pub stroke_offset_rad: f64,
    /// Up/down pitch asymmetry `u_d`, rad.
    pub pitch_asymmetry_rad: f64,
}

impl WingInputs {
    fn zip(self, o: Self, op: impl Fn(f64, f64) -> f64) -> Self {
        Self {
            f_hz: op(self.f_hz, o.f_hz),
            stroke_amplitude_rad: op(self.stroke_amplitude_rad, o.stroke_amplitude_rad),
            stroke_plane_rad: op(self.stroke_plane_rad, o.stroke_plane_rad),
            stroke_offset_rad: op(self.stroke_offset_rad, o.stroke_offset_rad),
            pitch_asymmetry_rad: op(self.pitch_asymmetry_rad, o.pitch_asymmetry_rad),
        }
    }

    /// A copy with the input of index `k` ([`Input::ALL_COLLECTIVE`] order) changed by
    /// `delta`.
    pub(crate) fn perturbed(&self, k: usize, delta: f64) -> Self {
        let mut p = *self;
        *p.get_mut(k) = self.get(k) + delta;
        p
    }

    /// The input by its index in [`Input::ALL_COLLECTIVE`] order.
    fn get(&self, k: usize) -> f64 {
        [
            self.f_hz,
            self.stroke_amplitude_rad,
            self.stroke_plane_rad,
            self.stroke_offset_rad,
            self.pitch_asymmetry_rad,
        ][k]
    }

    fn get_mut(&mut self, k: usize) -> &mut f64 {
        match k {
            0 => &mut self.f_hz,
            1 => &mut self.stroke_amplitude_rad,
            2 => &mut self.stroke_plane_rad,
            3 => &mut self.stroke_offset_rad,
            _ => &mut self.pitch_asymmetry_rad,
        }
    }
}

/// Collective and differential inputs for the wing pair (eq 3.2):
/// `x_r = x_c + x_d`, `x_l = x_c - x_d`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inputs {
    /// Collective part `x_c = (x_r + x_l) / 2`.
    pub collective: WingInputs,
    /// Differential part `x_d = (x_r - x_l) / 2`.
    pub differential: WingInputs,
}

impl Inputs {
    /// Purely collective inputs.
    pub fn collective(c: WingInputs) -> Self {
        Self {
            collective: c,
            differential: WingInputs::default(),
        }
    }

    /// The right wing's inputs, `x_c + x_d`.
    pub fn right(&self) -> WingInputs {
        self.collective.zip(self.differential, |c, d| c + d)
    }

    /// The left wing's inputs, `x_c - x_d`.
    pub fn left(&self) -> WingInputs {
        self.collective.zip(self.differential, |c, d| c - d)
    }

    /// The inputs of one side.
    pub fn side(&self, side: Side) -> WingInputs {
        match side {
            Side::Right => self.right(),
            Side::Left => self.left(),
        }
    }

    /// Collective and differential parts recovered from per-wing inputs.
    pub fn from_wings(right: WingInputs, left: WingInputs) -> Self {
        Self {
            collective: right.zip(left, |r, l| 0.5 * (r + l)),
            differential: right.zip(left, |r, l| 0.5 * (r - l)),
        }
    }

    /// The value of one named input.
    pub fn get(&self, input: Input) -> f64 {
        let (diff, k) = input.slot();
        if diff {
            self.differential.get(k)
        } else {
            self.collective.get(k)
        }
    }

    /// Sets one named input.
    pub fn set(&mut self, input: Input, value: f64) {
        let (diff, k) = input.slot();
        let w = if diff {
            &mut self.differential
        } else {
            &mut self.collective
        };
        *w.get_mut(k) = value;
    }

    /// A copy with one input changed by `delta`.
    pub fn perturbed(&self, input: Input, delta: f64) -> Self {
        let mut p = *self;
        p.set(input, self.get(input) + delta);
        p
    }
}

/// A named control input, collective or differential.
///
/// Names follow one convention everywhere: `f` (Hz), `Phi`, `beta`, `phi_off`, `u_d` (rad) for
/// collective inputs and the same with `_d` for differential ones (`Phi_d`, `beta_d`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Input {
    F,
    Phi,
    Beta,
    PhiOff,
    UD,
    FD,
    PhiD,
    BetaD,
    PhiOffD,
    UDD,
}

impl Input {
    /// The collective inputs, in model-file order.
    pub const ALL_COLLECTIVE: [Input; 5] =
        [Input::F, Input::Phi, Input::Beta, Input::PhiOff, Input::UD];
    /// The differential inputs, in model-file order.
    pub const ALL_DIFFERENTIAL: [Input; 5] = [
        Input::FD,
        Input::PhiD,
        Input::BetaD,
        Input::PhiOffD,
        Input::UDD,
    ];

    fn slot(self) -> (bool, usize) {
        match self {
            Input::F => (false, 0),
            Input::Phi => (false, 1),
            Input::Beta => (false, 2),
            Input::PhiOff => (false, 3),
            Input::UD => (false, 4),
            Input::FD => (true, 0),
            Input::PhiD => (true, 1),
            Input::BetaD => (true, 2),
            Input::PhiOffD => (true, 3),
            Input::UDD => (true, 4),
        }
    }

    /// The input's name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Input::F => "f",
            Input::Phi => "Phi",
            Input::Beta => "beta",
            Input::PhiOff => "phi_off",
            Input::UD => "u_d",
            Input::FD => "f_d",
            Input::PhiD => "Phi_d",
            Input::BetaD => "beta_d",
            Input::PhiOffD => "phi_off_d",
            Input::UDD => "u_d_d",
        }
    }

    /// The input's unit.
    pub fn unit(self) -> &'static str {
        match self {
            Input::F | Input::FD => "Hz",
            _ => "rad",
        }
    }

    /// The input with this name, if any.
    pub fn from_name(name: &str) -> Option<Input> {
        Self::ALL_COLLECTIVE
            .iter()
            .chain(Self::ALL_DIFFERENTIAL.iter())
            .copied()
            .find(|i| i.name() == name)
    }
}

/// Which wing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The right wing (on `+y_S`).
    Right,
    /// The left wing (on `-y_S`).
    Left,
}

impl Side {
    /// `+1` for the right wing, `-1` for the left.
    pub fn sign(self) -> f64 {
        match self {
            Side::Right => 1.0,
            Side::Left => -1.0,
        }
    }

    /// Both wings.
    pub const BOTH: [Side; 2] = [Side::Right, Side::Left];
}

/// The stroke-angle program `phi(t)` within the stroke plane.
///
/// The measured programs ([`StrokeProgram::Fourier`], [`StrokeProgram::Table`]) replay a
/// history `h(s)` of the wingbeat phase `s = f t`, with mean `m` and fundamental amplitude
/// `A` (the amplitude of its first harmonic). The inputs act on it as on the sinusoid:
/// `phi = m + phi_off + (Phi / A) (h(f t) - m)`. `Phi` scales the oscillating part so that
/// `Phi` is the amplitude of the stroke's fundamental (for a sinusoid, its amplitude), and
/// `phi_off` shifts the mean. A file replays the measured stroke exactly at
/// `stroke_amplitude_deg = A` and `stroke_offset_deg = 0`, which is what `kinematics fit
/// --program fourier` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "program", rename_all = "snake_case", deny_unknown_fields)]
pub enum StrokeProgram {
    /// `phi = Phi cos(2 pi f t) + phi_off` (eq 3.1 / 5.2).
    Sinusoid,
    /// `phi = Phi cos(2 pi f t + psi1) (d cos^2(pi f t + psi2) + 1) + phi_off` (eq 2.2), the
    /// stretched stroke fitted to Calliphora.
    Stretched {
        /// Phase `psi1`, deg.
        psi1_deg: f64,
        /// Stretch `d`, dimensionless.
        d: f64,
        /// Phase `psi2`, deg.
        psi2_deg: f64,
    },
    /// A Fourier series of the phase (`mean_deg`, `cos_deg`, `sin_deg`).
    Fourier(FourierSeries),
    /// A phase-periodic table (`phase`, `angle_deg`) on a periodic cubic spline.
    Table(PeriodicTable),
}

/// The sharpness `b` of the tanh pitch program, `alpha_g = alpha_max tanh(b sin(..))`:
/// Faruque (2011) eq 5.3 fixes it at 2.7; larger values flip the wing faster at reversal.
pub const TANH_SHARPNESS: f64 = 2.7;

/// The geometric pitch program `alpha_g(t)`.
///
/// The measured programs replay a history `h(s)` of the phase `s = f t` with the pitch
/// asymmetry added as in eq 8.3: `alpha_g = h(f t) + u_d`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "program", rename_all = "snake_case", deny_unknown_fields)]
pub enum PitchProgram {
    /// `alpha_g = alpha_max tanh(2.7 sin(2 pi f t + zeta)) + u_d` (eq 5.3 with eq 8.3).
    Tanh {
        /// Amplitude parameter `alpha_max`, deg.
        amplitude_deg: f64,
        /// Phase `zeta` of pitch relative to the stroke, deg.
        phase_deg: f64,
    },
    /// The combined program of eq 2.3 (Calliphora forward flight):
    /// `A1 [0.5 tanh(b1 sin(w t + psi_e)) + 0.48] sin^2(w t + psi + psi_e)
    ///  + A2 [0.5 tanh(b2 sin(w t + psi_c)) + 0.48] tanh(3 sin(w t + psi_c)) + d + u_d`.
    Combined {
        /// `A1`, deg.
        a1_deg: f64,
        /// `b1`.
        b1: f64,
        /// `psi_e`, deg.
        psi_e_deg: f64,
        /// `psi`, deg.
        psi_deg: f64,
        /// `A2`, deg.
        a2_deg: f64,
        /// `b2`.
        b2: f64,
        /// `psi_c`, deg.
        psi_c_deg: f64,
        /// Offset `d`, deg.
        d_deg: f64,
    },
    /// A Fourier series of the phase (`mean_deg`, `cos_deg`, `sin_deg`).
    Fourier(FourierSeries),
    /// A phase-periodic table (`phase`, `angle_deg`) on a periodic cubic spline.
    Table(PeriodicTable),
}

/// The deviation program `theta(t)`: the angle of the span out of the stroke plane,
/// positive toward the stroke plane's dorsal side (`-z_p`). No input acts on it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "program", rename_all = "snake_case", deny_unknown_fields)]
pub enum DeviationProgram {
    /// `theta = 0`: the span stays in the stroke plane (the dissertation's model).
    #[default]
    None,
    /// A Fourier series of the phase (`mean_deg`, `cos_deg`, `sin_deg`).
    Fourier(FourierSeries),
    /// A phase-periodic table (`phase`, `angle_deg`) on a periodic cubic spline.
    Table(PeriodicTable),
}

impl DeviationProgram {
    /// True for the dissertation's in-plane stroke.
    pub fn is_none(&self) -> bool {
        matches!(self, DeviationProgram::None)
    }

    /// The measured history, if any.
    pub fn history(&self) -> Option<&dyn AngleHistory> {
        match self {
            DeviationProgram::None => None,
            DeviationProgram::Fourier(f) => Some(f),
            DeviationProgram::Table(t) => Some(t),
        }
    }

    /// `(theta, theta_dot)` in rad and rad/s at time `t` (s).
    pub fn eval(&self, inp: &WingInputs, t: f64) -> (f64, f64) {
        match self.history() {
            None => (0.0, 0.0),
            Some(h) => {
                let (v, dv) = h.eval_phase(inp.f_hz * t);
                (v, dv * inp.f_hz)
            }
        }
    }
}

/// One wing's angles and rates at an instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WingState {
    /// Stroke angle `phi`, rad.
    pub phi: f64,
    /// Stroke rate `phi_dot`, rad/s.
    pub phi_dot: f64,
    /// Geometric pitch `alpha_g`, rad.
    pub alpha_g: f64,
    /// Pitch rate `alpha_g_dot`, rad/s.
    pub alpha_g_dot: f64,
    /// Deviation `theta`, rad (0 without a deviation program).
    pub theta: f64,
    /// Deviation rate `theta_dot`, rad/s.
    pub theta_dot: f64,
}

fn sech2(x: f64) -> f64 {
    let c = x.cosh();
    1.0 / (c * c)
}

impl StrokeProgram {
    /// The measured history, if any.
    pub fn history(&self) -> Option<&dyn AngleHistory> {
        match self {
            StrokeProgram::Fourier(f) => Some(f),
            StrokeProgram::Table(t) => Some(t),
            _ => None,
        }
    }

    /// `(phi, phi_dot)` at time `t` (s) for the given inputs. The derivative is analytic.
    pub fn eval(&self, inp: &WingInputs, t: f64) -> (f64, f64) {
        let w = 2.0 * PI * inp.f_hz;
        let amp = inp.stroke_amplitude_rad;
        match *self {
            StrokeProgram::Fourier(_) | StrokeProgram::Table(_) => {
                let Some(h) = self.history() else {
                    return (f64::NAN, f64::NAN);
                };
                let (v, dv) = h.eval_phase(inp.f_hz * t);
                let m = h.mean_rad();
                let k = amp / h.fundamental_rad();
                (m + inp.stroke_offset_rad + k * (v - m), k * dv * inp.f_hz)
            }
            StrokeProgram::Sinusoid => {
                let (s, c) = (w * t).sin_cos();
                (amp * c + inp.stroke_offset_rad, -amp * w * s)
            }
            StrokeProgram::Stretched {
                psi1_deg,
                d,
                psi2_deg,
            } => {
                let a = w * t + psi1_deg.to_radians();
                let b = PI * inp.f_hz * t + psi2_deg.to_radians();
                let (sa, ca) = a.sin_cos();
                let (sb, cb) = b.sin_cos();
                let g = d * cb * cb + 1.0;
                let phi = amp * ca * g + inp.stroke_offset_rad;
                // d/dt [cos a] = -w sin a;  d/dt [cos^2 b] = -2 cos b sin b (pi f) = -(pi f) sin 2b
                let dphi = -amp * w * sa * g - amp * ca * d * PI * inp.f_hz * (2.0 * sb * cb);
                (phi, dphi)
            }
        }
    }
}

impl PitchProgram {
    /// The measured history, if any.
    pub fn history(&self) -> Option<&dyn AngleHistory> {
        match self {
            PitchProgram::Fourier(f) => Some(f),
            PitchProgram::Table(t) => Some(t),
            _ => None,
        }
    }

    /// `(alpha_g, alpha_g_dot)` at time `t` (s). The derivative is analytic.
    pub fn eval(&self, inp: &WingInputs, t: f64) -> (f64, f64) {
        let w = 2.0 * PI * inp.f_hz;
        let ud = inp.pitch_asymmetry_rad;
        match *self {
            PitchProgram::Fourier(_) | PitchProgram::Table(_) => {
                let Some(h) = self.history() else {
                    return (f64::NAN, f64::NAN);
                };
                let (v, dv) = h.eval_phase(inp.f_hz * t);
                (v + ud, dv * inp.f_hz)
            }
            PitchProgram::Tanh {
                amplitude_deg,
                phase_deg,
            } => {
                let amp = amplitude_deg.to_radians();
                let x = w * t + phase_deg.to_radians();
                let (s, c) = x.sin_cos();
                let b = TANH_SHARPNESS;
                let th = (b * s).tanh();
                (amp * th + ud, amp * sech2(b * s) * b * c * w)
            }
            PitchProgram::Combined {
                a1_deg,
                b1,
                psi_e_deg,
                psi_deg,
                a2_deg,
                b2,
                psi_c_deg,
                d_deg,
            } => {
                let (a1, a2) = (a1_deg.to_radians(), a2_deg.to_radians());
                let xe = w * t + psi_e_deg.to_radians();
                let xp = w * t + psi_deg.to_radians() + psi_e_deg.to_radians();
                let xc = w * t + psi_c_deg.to_radians();
                let (se, ce) = xe.sin_cos();
                let (sp, cp) = xp.sin_cos();
                let (sc, cc) = xc.sin_cos();
                let e1 = 0.5 * (b1 * se).tanh() + 0.48;
                let de1 = 0.5 * sech2(b1 * se) * b1 * ce * w;
                let s2 = sp * sp;
                let ds2 = 2.0 * sp * cp * w;
                let e2 = 0.5 * (b2 * sc).tanh() + 0.48;
                let de2 = 0.5 * sech2(b2 * sc) * b2 * cc * w;
                let t3 = (3.0 * sc).tanh();
                let dt3 = sech2(3.0 * sc) * 3.0 * cc * w;
                let alpha = a1 * e1 * s2 + a2 * e2 * t3 + d_deg.to_radians() + ud;
                let dalpha = a1 * (de1 * s2 + e1 * ds2) + a2 * (de2 * t3 + e2 * dt3);
                (alpha, dalpha)
            }
        }
    }
}

/// The kinematic programs of a vehicle: how `phi`, `alpha_g` and `theta` move within a
/// stroke.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Programs {
    /// Stroke-angle program.
    pub stroke: StrokeProgram,
    /// Geometric pitch program.
    pub pitch: PitchProgram,
    /// Deviation program (none by default).
    #[serde(default, skip_serializing_if = "DeviationProgram::is_none")]
    pub deviation: DeviationProgram,
    /// The left wing's own programs (`[kinematics.left]`), when the wings move differently
    /// (measured kinematics of a real fly); the programs above are then the right wing's.
    /// Without it both wings run the same programs, mirrored. The left wing's angles are in
    /// its mirrored frame, so symmetric flapping has equal angles on both wings. The control
    /// inputs act on each wing's programs alike.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left: Option<Box<Programs>>,
}

impl Programs {
    /// The programs one wing runs: the left wing's own, if given, else these.
    pub fn for_side(&self, side: Side) -> &Programs {
        match (side, &self.left) {
            (Side::Left, Some(left)) => left,
            _ => self,
        }
    }

    /// The wing's angles and rates at time `t` under inputs `inp`.
    pub fn wing_state(&self, inp: &WingInputs, t: f64) -> WingState {
        let (phi, phi_dot) = self.stroke.eval(inp, t);
        let (alpha_g, alpha_g_dot) = self.pitch.eval(inp, t);
        let (theta, theta_dot) = self.deviation.eval(inp, t);
        WingState {
            phi,
            phi_dot,
            alpha_g,
            alpha_g_dot,
            theta,
            theta_dot,
        }
    }
}

/// Checks the measured programs of `programs` (`path` names the file in errors): each
/// history's own ranges, and a stroke with a fundamental harmonic for `Phi` to scale.
///
/// # Errors
/// [`crate::FlightError::OutOfRange`] naming the key.
pub fn validate_measured(programs: &Programs, path: &str) -> Result<(), crate::FlightError> {
    validate_wing_programs(programs, path, "kinematics")?;
    if let Some(left) = &programs.left {
        if left.left.is_some() {
            return Err(crate::FlightError::Parse {
                path: path.to_string(),
                message: "kinematics.left.left: the left wing's programs cannot have a left \
                          wing of their own"
                    .into(),
            });
        }
        validate_wing_programs(left, path, "kinematics.left")?;
    }
    Ok(())
}

/// [`validate_measured`] for one wing's programs under the table `table`.
fn validate_wing_programs(
    programs: &Programs,
    path: &str,
    table: &str,
) -> Result<(), crate::FlightError> {
    let (stroke_key, pitch_key, deviation_key) = (
        format!("{table}.stroke"),
        format!("{table}.pitch"),
        format!("{table}.deviation"),
    );
    let all = [
        (&stroke_key, programs.stroke.history()),
        (&pitch_key, programs.pitch.history()),
        (&deviation_key, programs.deviation.history()),
    ];
    for (key, h) in all {
        if let Some(h) = h {
            h.validate(path, key)?;
        }
    }
    if let Some(h) = programs.stroke.history() {
        let a = h.fundamental_rad().to_degrees();
        // 0.01 deg: below it Phi / A would amplify measurement noise by 1e4 or more.
        if !(a.is_finite() && a >= 0.01) {
            return Err(crate::FlightError::OutOfRange {
                path: path.into(),
                key: stroke_key,
                value: a,
                allowed: "fundamental amplitude (deg) must be at least 0.01 deg, since the \
                          stroke amplitude Phi scales the history by Phi / fundamental"
                    .into(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> WingInputs {
        WingInputs {
            f_hz: 200.0,
            stroke_amplitude_rad: 1.3,
            stroke_plane_rad: 0.1,
            stroke_offset_rad: 0.05,
            pitch_asymmetry_rad: 0.02,
        }
    }

    fn fourier() -> FourierSeries {
        FourierSeries {
            mean_deg: 5.0,
            cos_deg: vec![70.0, -4.0, 3.0],
            sin_deg: vec![6.0, 9.0, -1.5],
        }
    }

    fn table() -> PeriodicTable {
        let phase: Vec<f64> = (0..31).map(|k| (k as f64 + 0.2) / 31.0).collect();
        let angle = phase
            .iter()
            .map(|&s| 40.0 * (2.0 * PI * s + 0.3).sin() + 8.0 * (4.0 * PI * s).cos() - 2.0)
            .collect();
        PeriodicTable::new(phase, angle).unwrap()
    }

    fn programs() -> Vec<Programs> {
        let strokes = [
            StrokeProgram::Sinusoid,
            StrokeProgram::Stretched {
                psi1_deg: 10.0,
                d: 0.3,
                psi2_deg: -25.0,
            },
            StrokeProgram::Fourier(fourier()),
            StrokeProgram::Table(table()),
        ];
        let pitches = [
            PitchProgram::Tanh {
                amplitude_deg: 45.0,
                phase_deg: 66.0,
            },
            PitchProgram::Combined {
                a1_deg: 40.0,
                b1: 2.0,
                psi_e_deg: 12.0,
                psi_deg: -30.0,
                a2_deg: 50.0,
                b2: 1.5,
                psi_c_deg: 20.0,
                d_deg: 5.0,
            },
            PitchProgram::Fourier(fourier()),
            PitchProgram::Table(table()),
        ];
        let deviations = [
            DeviationProgram::None,
            DeviationProgram::Fourier(FourierSeries {
                mean_deg: 2.0,
                cos_deg: vec![0.0, 10.0],
                sin_deg: vec![1.0, -3.0],
            }),
            DeviationProgram::Table(table()),
        ];
        let mut out = Vec::new();
        for (i, stroke) in strokes.iter().enumerate() {
            for pitch in &pitches {
                out.push(Programs {
                    stroke: stroke.clone(),
                    pitch: pitch.clone(),
                    deviation: deviations[i % deviations.len()].clone(),
                    left: None,
                });
            }
        }
        out
    }

    #[test]
    fn analytic_rates_match_central_differences() {
        // Central difference error is h^2/6 |x'''|; with x''' ~ A w^3 (w = 2 pi 200, plus the
        // tanh sharpening factor ~ 2.7^3) and h = 1e-8 s that is ~1e-6 rad/s, while rounding
        // contributes ~eps |x| / h ~ 2e-8. Compare with 1e-5 of the rate scale A w.
        let inp = inputs();
        let h = 1e-8;
        for p in programs() {
            for k in 0..50 {
                let t = k as f64 * 1.0 / (200.0 * 50.0) + 1.234e-5;
                let s = p.wing_state(&inp, t);
                let sp = p.wing_state(&inp, t + h);
                let sm = p.wing_state(&inp, t - h);
                let scale = 2.0 * PI * 200.0 * 1.3;
                let fd_phi = (sp.phi - sm.phi) / (2.0 * h);
                let fd_alpha = (sp.alpha_g - sm.alpha_g) / (2.0 * h);
                let fd_theta = (sp.theta - sm.theta) / (2.0 * h);
                assert!((fd_phi - s.phi_dot).abs() < 1e-5 * scale, "{p:?} t={t}");
                assert!((fd_theta - s.theta_dot).abs() < 1e-5 * scale, "{p:?} t={t}");
                assert!(
                    (fd_alpha - s.alpha_g_dot).abs() < 1e-5 * scale,
                    "{p:?} t={t}"
                );
            }
        }
    }

    #[test]
    fn inputs_act_on_measured_programs_as_on_the_sinusoid() {
        // A Fourier stroke with only a fundamental cosine is the sinusoid of eq 3.1 for any
        // inputs: same value and rate to rounding (a few ulp of Phi w).
        let inp = inputs();
        let cos_only = StrokeProgram::Fourier(FourierSeries {
            mean_deg: 0.0,
            cos_deg: vec![33.0],
            sin_deg: vec![0.0],
        });
        for k in 0..40 {
            let t = (k as f64 + 0.1) / (40.0 * inp.f_hz);
            let (a, da) = cos_only.eval(&inp, t);
            let (b, db) = StrokeProgram::Sinusoid.eval(&inp, t);
            assert!(
                (a - b).abs() < 1e-14 && (da - db).abs() < 1e-10,
                "{a} {b} {da} {db}"
            );
        }
        // Phi scales the oscillation about the history's mean, phi_off shifts that mean, and
        // u_d adds to the pitch (eq 8.3). Exact up to rounding of the affine map.
        for stroke in [
            StrokeProgram::Fourier(fourier()),
            StrokeProgram::Table(table()),
        ] {
            let h = stroke.history().unwrap();
            let (m, a) = (h.mean_rad(), h.fundamental_rad());
            let nominal = WingInputs {
                stroke_amplitude_rad: a,
                stroke_offset_rad: 0.0,
                ..inp
            };
            let doubled = WingInputs {
                stroke_amplitude_rad: 2.0 * a,
                stroke_offset_rad: 0.1,
                ..inp
            };
            for k in 0..25 {
                let t = k as f64 / (25.0 * inp.f_hz);
                let (raw, draw) = h.eval_phase(inp.f_hz * t);
                let (p0, d0) = stroke.eval(&nominal, t);
                assert!((p0 - raw).abs() < 1e-14 && (d0 - draw * inp.f_hz).abs() < 1e-9);
                let (p1, d1) = stroke.eval(&doubled, t);
                assert!((p1 - (m + 0.1 + 2.0 * (raw - m))).abs() < 1e-14);
                assert!((d1 - 2.0 * d0).abs() < 1e-9);
            }
        }
        let pitch = PitchProgram::Table(table());
        let (a0, _) = pitch.eval(
            &WingInputs {
                pitch_asymmetry_rad: 0.0,
                ..inp
            },
            1e-4,
        );
        let (a1, _) = pitch.eval(&inp, 1e-4);
        assert!((a1 - a0 - inp.pitch_asymmetry_rad).abs() < 1e-15);
    }

    #[test]
    fn measured_programs_read_from_toml() {
        let text = r#"
            stroke = { program = "fourier", mean_deg = 1.0, cos_deg = [60.0, 2.0], sin_deg = [0.0, 1.0] }
            pitch = { program = "table", phase = [0.0, 0.25, 0.5, 0.75], angle_deg = [0.0, 40.0, 0.0, -40.0] }
            deviation = { program = "fourier", mean_deg = 0.0, cos_deg = [], sin_deg = [] }
        "#;
        let p: Programs = toml::from_str(text).unwrap();
        assert_eq!(
            p.stroke.history().unwrap().fundamental_rad(),
            60f64.to_radians()
        );
        assert!(matches!(p.pitch, PitchProgram::Table(_)));
        assert!(matches!(p.deviation, DeviationProgram::Fourier(_)));
        // A program without deviation reads as before and writes no deviation key.
        let p: Programs = toml::from_str(
            r#"
            stroke = { program = "sinusoid" }
            pitch = { program = "tanh", amplitude_deg = 45.0, phase_deg = 24.0 }
        "#,
        )
        .unwrap();
        assert!(p.deviation.is_none());
        assert!(!toml::to_string(&p).unwrap().contains("deviation"));
        // A misspelt key is named.
        let e = toml::from_str::<Programs>(
            r#"
            stroke = { program = "fourier", mean_deg = 1.0, cos = [60.0], sin_deg = [0.0] }
            pitch = { program = "tanh", amplitude_deg = 45.0, phase_deg = 24.0 }
        "#,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("cos"), "{e}");
    }

    #[test]
    fn measured_programs_are_validated_by_key() {
        let mut p = Programs {
            stroke: StrokeProgram::Fourier(FourierSeries {
                mean_deg: 3.0,
                cos_deg: vec![0.0, 20.0],
                sin_deg: vec![0.0, 0.0],
            }),
            pitch: PitchProgram::Table(table()),
            deviation: DeviationProgram::None,
            left: None,
        };
        // No fundamental: Phi has nothing to scale.
        let e = validate_measured(&p, "v.toml").unwrap_err().to_string();
        assert!(
            e.contains("v.toml: kinematics.stroke = 0 ") && e.contains("0.01 deg"),
            "{e}"
        );
        p.stroke = StrokeProgram::Fourier(fourier());
        assert!(validate_measured(&p, "v.toml").is_ok());
        p.deviation = DeviationProgram::Table(PeriodicTable::from(crate::series::TableSpec {
            phase: vec![0.0, 0.3, 0.2, 0.9],
            angle_deg: vec![0.0; 4],
        }));
        let e = validate_measured(&p, "v.toml").unwrap_err().to_string();
        assert!(e.contains("kinematics.deviation.phase[2] = 0.2 "), "{e}");
    }

    #[test]
    fn collective_differential_round_trip() {
        let right = inputs();
        let left = WingInputs {
            f_hz: 190.0,
            stroke_amplitude_rad: 1.1,
            ..inputs()
        };
        let both = Inputs::from_wings(right, left);
        // (r + l)/2 + (r - l)/2 rounds at most twice: a few ulp of the inputs.
        let close = |a: WingInputs, b: WingInputs| {
            (0..5).all(|k| (a.get(k) - b.get(k)).abs() <= 4.0 * f64::EPSILON * b.get(k).abs())
        };
        assert!(close(both.right(), right), "{:?}", both.right());
        assert!(close(both.left(), left), "{:?}", both.left());
        assert_eq!(both.get(Input::PhiD), 0.5 * (1.3 - 1.1));
        for i in Input::ALL_COLLECTIVE
            .iter()
            .chain(Input::ALL_DIFFERENTIAL.iter())
        {
            assert_eq!(Input::from_name(i.name()), Some(*i));
            let p = both.perturbed(*i, 0.5);
            assert_eq!(p.get(*i), both.get(*i) + 0.5);
        }
    }

    #[test]
    fn sinusoid_is_eq_3_1_and_pitch_is_eq_5_3() {
        let inp = inputs();
        let p = Programs {
            stroke: StrokeProgram::Sinusoid,
            pitch: PitchProgram::Tanh {
                amplitude_deg: 45.0,
                phase_deg: 0.0,
            },
            deviation: DeviationProgram::None,
            left: None,
        };
        // At t = 0 the stroke is at its front extreme; a quarter period later at mid-stroke.
        let s0 = p.wing_state(&inp, 0.0);
        assert!((s0.phi - (1.3 + 0.05)).abs() < 1e-15);
        let sq = p.wing_state(&inp, 0.25 / 200.0);
        assert!((sq.phi - 0.05).abs() < 1e-14);
        let expected = 45f64.to_radians() * 2.7f64.tanh() + 0.02;
        assert!((sq.alpha_g - expected).abs() < 1e-14);
    }
}
