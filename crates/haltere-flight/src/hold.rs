//! The identification controller: a low-gain outer loop that keeps the vehicle near its trim
//! during long sweeps (Faruque 2011, sec 3.3.1.1 and Fig 3.7; MODEL sec 6). Its output is
//! added to the sweep; the sum (point A of Fig 3.7) is the input the identification uses.
//!
//! Each loop is a proportional-derivative law placed by the averaged model's control
//! derivative of its input, so that, with that derivative alone, the held error obeys
//! `e'' + 2 zeta omega e' + omega^2 e = 0` at the loop's (low) bandwidth:
//! - heave: `d(heave input) = -(omega^2 e_down + (2 zeta omega + Z_w) w_down) / Z_input`
//!   (the plant's own heave damping `Z_w` is part of the placement);
//! - pitch attitude: `d(pitch input) = -omega^2 (theta - theta_cmd) / M_input` (the haltere
//!   provides the rate damping), with `theta_cmd = theta0 + (omega_x^2 e_north +
//!   2 zeta omega_x v_north) / g` holding the position (`u_dot = -g theta`);
//! - roll attitude by `Phi_d` with `phi_cmd = -(omega_y^2 e_east + 2 zeta omega_y v_east) / g`,
//!   and heading by `beta_d`, when those derivatives are not zero.
//!
//! The bandwidths default to well below the body modes (heave 3 rad/s, attitude 6 rad/s,
//! position 1 rad/s), so the loop moves the vehicle back to trim without shaping the
//! frequency responses in the identification band (0.1-30 Hz).

use serde::Serialize;

use crate::body::{StateVec, body_to_earth};
use crate::kinematics::{Input, Inputs};
use crate::linearize::Jacobians;
use crate::trim::Trim;
use crate::vehicle::{HeaveInput, PitchInput, Vehicle};

/// Loop bandwidths, rad/s, and the damping ratio of the placed loops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HoldBandwidths {
    /// Altitude loop.
    pub heave_rad_s: f64,
    /// Pitch, roll and heading attitude loops.
    pub attitude_rad_s: f64,
    /// Horizontal position loops (through the attitude commands).
    pub position_rad_s: f64,
    /// Damping ratio.
    pub zeta: f64,
}

impl Default for HoldBandwidths {
    fn default() -> Self {
        Self {
            heave_rad_s: 3.0,
            attitude_rad_s: 6.0,
            position_rad_s: 1.0,
            zeta: 0.7,
        }
    }
}

/// The hold controller, with its reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HoldController {
    /// Bandwidths.
    pub bandwidths: HoldBandwidths,
    #[serde(skip)]
    heave: Option<(Input, f64)>,
    #[serde(skip)]
    z_w: f64,
    #[serde(skip)]
    pitch: Option<(Input, f64)>,
    #[serde(skip)]
    roll: Option<f64>,
    #[serde(skip)]
    yaw: Option<f64>,
    /// Reference position (north, east, down), m.
    pub reference_position_m: [f64; 3],
    /// Reference pitch attitude, rad.
    pub theta0_rad: f64,
    /// Reference heading, rad.
    pub psi0_rad: f64,
    gravity: f64,
}

const W: usize = 2;
const P: usize = 3;
const Q: usize = 4;
const R: usize = 5;

fn input_column(i: Input) -> usize {
    Input::ALL_COLLECTIVE
        .iter()
        .chain(Input::ALL_DIFFERENTIAL.iter())
        .position(|x| *x == i)
        .expect("every input is collective or differential")
}

impl HoldController {
    /// Places the loops from the averaged model's control derivatives at trim, holding the
    /// state `x0` (position and heading) and the trim attitude.
    pub fn design(
        vehicle: &Vehicle,
        trim: &Trim,
        jac: &Jacobians,
        bandwidths: HoldBandwidths,
        x0: &StateVec,
    ) -> Self {
        let heave_in = match vehicle.spec.trim.heave {
            HeaveInput::Frequency => Input::F,
            HeaveInput::Amplitude => Input::Phi,
        };
        let pitch_in = match vehicle.spec.trim.pitch {
            PitchInput::StrokeOffset => Input::PhiOff,
            PitchInput::StrokePlane => Input::Beta,
        };
        let g = vehicle.gravity();
        let len = vehicle.spec.wing.length_m;
        // A derivative is usable when it is not negligible next to its row's natural scale
        // (g for forces, g / R for moments) per unit input.
        let usable = |row: usize, i: Input, scale: f64| {
            let d = jac.b[row][input_column(i)];
            (d.abs() > 1e-6 * scale).then_some(d)
        };
        Self {
            bandwidths,
            heave: usable(W, heave_in, g).map(|d| (heave_in, d)),
            z_w: jac.a[W][W],
            pitch: usable(Q, pitch_in, g / len).map(|d| (pitch_in, d)),
            roll: usable(P, Input::PhiD, g / len),
            yaw: usable(R, Input::BetaD, g / len),
            reference_position_m: [x0[9], x0[10], x0[11]],
            theta0_rad: trim.theta_rad,
            psi0_rad: x0[8],
            gravity: g,
        }
    }

    /// The inputs the controller moves.
    pub fn channels(&self) -> Vec<Input> {
        let mut c = Vec::new();
        if let Some((i, _)) = self.heave {
            c.push(i);
        }
        if let Some((i, _)) = self.pitch {
            c.push(i);
        }
        if self.roll.is_some() {
            c.push(Input::PhiD);
        }
        if self.yaw.is_some() {
            c.push(Input::BetaD);
        }
        c
    }

    /// The input increments for the next stroke, from the state at its start.
    pub fn command(&self, x: &StateVec) -> Inputs {
        let b = self.bandwidths;
        let z = b.zeta;
        let euler = nalgebra::Vector3::new(x[6], x[7], x[8]);
        let v_earth = body_to_earth(&euler) * nalgebra::Vector3::new(x[0], x[1], x[2]);
        let e = [
            x[9] - self.reference_position_m[0],
            x[10] - self.reference_position_m[1],
            x[11] - self.reference_position_m[2],
        ];
        let mut d = Inputs::default();
        if let Some((i, zd)) = self.heave {
            let w = b.heave_rad_s;
            d.set(
                i,
                -(w * w * e[2] + (2.0 * z * w + self.z_w) * v_earth.z) / zd,
            );
        }
        let wa = b.attitude_rad_s;
        let wp = b.position_rad_s;
        if let Some((i, md)) = self.pitch {
            let theta_cmd =
                self.theta0_rad + (wp * wp * e[0] + 2.0 * z * wp * v_earth.x) / self.gravity;
            d.set(i, -(wa * wa * (x[7] - theta_cmd)) / md);
        }
        if let Some(ld) = self.roll {
            let phi_cmd = -(wp * wp * e[1] + 2.0 * z * wp * v_earth.y) / self.gravity;
            d.set(
                Input::PhiD,
                -(wa * wa * (x[6] - phi_cmd) + 2.0 * z * wa * x[P]) / ld,
            );
        }
        if let Some(nd) = self.yaw {
            d.set(
                Input::BetaD,
                -(wa * wa * (x[8] - self.psi0_rad) + 2.0 * z * wa * x[R]) / nd,
            );
        }
        d
    }
}
