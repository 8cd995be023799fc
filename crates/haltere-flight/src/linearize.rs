//! Numerical linearization of the stroke-averaged flight dynamics about trim (Faruque 2011,
//! sec 3.2.6-3.2.8, eq 3.19): `x_dot = A x + B u`.
//!
//! The derivatives are central differences of the full rigid-body right-hand side (gravity,
//! Coriolis and Euler-angle kinematics included, so `-g cos theta0` appears in the `u` row and
//! the inertia coupling of the primed lateral derivatives comes with `I^-1`). Every column is
//! computed at step `h` and `h/2`; the Richardson combination `(4 D(h/2) - D(h)) / 3` is
//! returned and the largest relative difference between the two is reported as a check of
//! the step: central differences have error `O(h^2)`, so the two differ by about 3/4 of the
//! error of `D(h)`.
//!
//! Step sizes are 1e-3 of each variable's natural scale (tip speed for velocities, flapping
//! angular rate for body rates, 1e-3 rad for angles and the trimmed frequency for `f`): large
//! enough that the quadrature's rounding (~1e-15 of the load) is far below the difference,
//! small enough that the `O(h^2)` truncation is ~1e-6 relative.

use nalgebra::Vector3;

use crate::aero::BodyMotion;
use crate::average::Averager;
use crate::body::{BodyState, rigid_body_rhs};
use crate::error::FlightError;
use crate::kinematics::{Input, Inputs};
use crate::trim::Trim;

use haltere_lti::StateSpace;

/// A state of the linear models.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum State {
    U,
    V,
    W,
    P,
    Q,
    R,
    Phi,
    Theta,
}

impl State {
    /// All states of the full 6-DOF set, in order (`psi` and position do not enter the
    /// dynamics and are left out).
    pub const FULL: [State; 8] = [
        State::U,
        State::V,
        State::W,
        State::P,
        State::Q,
        State::R,
        State::Phi,
        State::Theta,
    ];

    /// Name in model files.
    pub fn name(self) -> &'static str {
        match self {
            State::U => "u",
            State::V => "v",
            State::W => "w",
            State::P => "p",
            State::Q => "q",
            State::R => "r",
            State::Phi => "phi",
            State::Theta => "theta",
        }
    }

    /// Unit.
    pub fn unit(self) -> &'static str {
        match self {
            State::U | State::V | State::W => "m/s",
            State::P | State::Q | State::R => "rad/s",
            State::Phi | State::Theta => "rad",
        }
    }

    fn index(self) -> usize {
        State::FULL
            .iter()
            .position(|s| *s == self)
            .expect("every state is in FULL")
    }
}

/// Which decoupled set to build.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateSet {
    /// `(u, w, q, theta)` with the collective inputs.
    Longitudinal,
    /// `(v, p, phi, r)` with the differential inputs.
    Lateral,
    /// All eight states with all ten inputs.
    Full,
}

impl StateSet {
    /// The states of the set.
    pub fn states(self) -> Vec<State> {
        match self {
            StateSet::Longitudinal => vec![State::U, State::W, State::Q, State::Theta],
            StateSet::Lateral => vec![State::V, State::P, State::Phi, State::R],
            StateSet::Full => State::FULL.to_vec(),
        }
    }

    /// The inputs of the set.
    pub fn inputs(self) -> Vec<Input> {
        match self {
            StateSet::Longitudinal => Input::ALL_COLLECTIVE.to_vec(),
            StateSet::Lateral => Input::ALL_DIFFERENTIAL.to_vec(),
            StateSet::Full => Input::ALL_COLLECTIVE
                .iter()
                .chain(Input::ALL_DIFFERENTIAL.iter())
                .copied()
                .collect(),
        }
    }

    /// Name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            StateSet::Longitudinal => "longitudinal",
            StateSet::Lateral => "lateral",
            StateSet::Full => "full",
        }
    }
}

/// The Jacobians of the full state (all eight states, all ten inputs) at trim.
#[derive(Debug, Clone)]
pub struct Jacobians {
    /// `d x_dot / d x`, 8 x 8, in [`State::FULL`] order.
    pub a: [[f64; 8]; 8],
    /// `d x_dot / d u`, 8 x 10, inputs collective then differential.
    pub b: [[f64; 10]; 8],
    /// Largest relative difference between the central differences at `h` and `h/2`, over
    /// columns whose entries are not negligible.
    pub step_check: f64,
}

fn state_vector(trim: &Trim) -> [f64; 8] {
    crate::body::dynamic(&trim.body_state())
}

fn rhs(avg: &Averager, x: &[f64; 8], inputs: &Inputs) -> Result<[f64; 8], FlightError> {
    let state = BodyState {
        velocity_m_s: Vector3::new(x[0], x[1], x[2]),
        rates_rad_s: Vector3::new(x[3], x[4], x[5]),
        euler_rad: Vector3::new(x[6], x[7], 0.0),
        position_m: Vector3::zeros(),
    };
    let motion = BodyMotion {
        velocity_m_s: state.velocity_m_s,
        rates_rad_s: state.rates_rad_s,
    };
    let load = avg.load(&motion, inputs)?;
    let d = rigid_body_rhs(avg.vehicle(), &state, &load);
    Ok([
        d.accel_m_s2.x,
        d.accel_m_s2.y,
        d.accel_m_s2.z,
        d.ang_accel_rad_s2.x,
        d.ang_accel_rad_s2.y,
        d.ang_accel_rad_s2.z,
        d.euler_rates_rad_s.x,
        d.euler_rates_rad_s.y,
    ])
}

/// The natural scale of each state, for step sizes: tip speed for velocities, flapping
/// angular rate `2 pi f Phi` for body rates, 1 rad for angles.
fn state_scales(avg: &Averager, trim: &Trim) -> [f64; 8] {
    let c = trim.inputs.collective;
    let omega = 2.0 * std::f64::consts::PI * c.f_hz * c.stroke_amplitude_rad;
    let tip = omega * avg.vehicle().spec.wing.length_m;
    [tip, tip, tip, omega, omega, omega, 1.0, 1.0]
}

fn input_scale(trim: &Trim, i: Input) -> f64 {
    match i {
        Input::F | Input::FD => trim.inputs.collective.f_hz,
        _ => 1.0,
    }
}

/// Relative step of every derivative (of the variable's scale).
pub const RELATIVE_STEP: f64 = 1e-3;

fn central<F>(h: f64, mut f: F) -> Result<[f64; 8], FlightError>
where
    F: FnMut(f64) -> Result<[f64; 8], FlightError>,
{
    let p = f(h)?;
    let m = f(-h)?;
    let mut d = [0.0; 8];
    for k in 0..8 {
        d[k] = (p[k] - m[k]) / (2.0 * h);
    }
    Ok(d)
}

/// Richardson-combined central difference and the relative difference between steps `h`
/// and `h/2` (entries below `floor` in magnitude are not compared).
fn derivative<F>(h: f64, floor: &[f64; 8], mut f: F) -> Result<([f64; 8], f64), FlightError>
where
    F: FnMut(f64) -> Result<[f64; 8], FlightError>,
{
    let d1 = central(h, &mut f)?;
    let d2 = central(0.5 * h, &mut f)?;
    let mut out = [0.0; 8];
    let mut worst: f64 = 0.0;
    for k in 0..8 {
        out[k] = (4.0 * d2[k] - d1[k]) / 3.0;
        if out[k].abs() > floor[k] {
            worst = worst.max((d1[k] - d2[k]).abs() / out[k].abs());
        }
    }
    Ok((out, worst))
}

/// Computes the full Jacobians at trim.
///
/// # Errors
/// Propagates evaluation errors of the averaged model; [`FlightError::NotFinite`] if a
/// derivative is not finite.
pub fn jacobians(avg: &Averager, trim: &Trim) -> Result<Jacobians, FlightError> {
    let x0 = state_vector(trim);
    let scales = state_scales(avg, trim);
    // Entries smaller than 1e-9 of the row's natural magnitude (g for accelerations, g / R
    // for angular accelerations, omega for angle rates) are treated as zero in the step check.
    let g = avg.vehicle().gravity();
    let len = avg.vehicle().spec.wing.length_m;
    let om = scales[3];
    let row_scale = [g, g, g, g / len, g / len, g / len, om, om];
    let mut a = [[0.0; 8]; 8];
    let mut b = [[0.0; 10]; 8];
    let mut step_check: f64 = 0.0;
    for (j, s) in State::FULL.iter().enumerate() {
        let h = RELATIVE_STEP * scales[s.index()];
        let floor = row_scale.map(|r| 1e-9 * r / scales[j]);
        let (col, check) = derivative(h, &floor, |dh| {
            let mut x = x0;
            x[j] += dh;
            rhs(avg, &x, &trim.inputs)
        })?;
        step_check = step_check.max(check);
        for i in 0..8 {
            a[i][j] = col[i];
        }
    }
    let all_inputs = StateSet::Full.inputs();
    for (j, inp) in all_inputs.iter().enumerate() {
        let scale = input_scale(trim, *inp);
        let h = RELATIVE_STEP * scale;
        let floor = row_scale.map(|r| 1e-9 * r / scale);
        let (col, check) = derivative(h, &floor, |dh| {
            rhs(avg, &x0, &trim.inputs.perturbed(*inp, dh))
        })?;
        step_check = step_check.max(check);
        for i in 0..8 {
            b[i][j] = col[i];
        }
    }
    let entries = a.iter().flatten().chain(b.iter().flatten());
    if let Some(&x) = entries.clone().find(|x| !x.is_finite()) {
        return Err(FlightError::NotFinite {
            what: "a stability or control derivative".into(),
            value: x,
            context: "the linearization at trim".into(),
        });
    }
    Ok(Jacobians { a, b, step_check })
}

/// The linear model of one state set at trim, as a named state-space model with units,
/// provenance and the trim point.
///
/// # Errors
/// Propagates [`jacobians`] errors.
pub fn linearize(
    avg: &Averager,
    trim: &Trim,
    set: StateSet,
) -> Result<(StateSpace, Jacobians), FlightError> {
    let jac = jacobians(avg, trim)?;
    let states = set.states();
    let inputs = set.inputs();
    let all_inputs = StateSet::Full.inputs();
    let a = faer::Mat::from_fn(states.len(), states.len(), |i, j| {
        jac.a[states[i].index()][states[j].index()]
    });
    let b = faer::Mat::from_fn(states.len(), inputs.len(), |i, j| {
        let k = all_inputs
            .iter()
            .position(|x| *x == inputs[j])
            .expect("set inputs are a subset of the full inputs");
        jac.b[states[i].index()][k]
    });
    let mut ss = StateSpace::new(
        a,
        b,
        states.iter().map(|s| s.name().to_string()).collect(),
        inputs.iter().map(|i| i.name().to_string()).collect(),
    )?;
    for s in &states {
        ss.units.insert(s.name().into(), s.unit().into());
    }
    for i in &inputs {
        ss.units.insert(i.name().into(), i.unit().into());
    }
    let v = avg.vehicle();
    let st = avg.settings();
    ss.provenance.insert("vehicle".into(), v.name().into());
    ss.provenance
        .insert("vehicle_source".into(), v.source.clone());
    ss.provenance.insert(
        "condition".into(),
        if trim.speed_m_s == 0.0 {
            "hover".into()
        } else {
            format!("level flight at {} m/s", trim.speed_m_s)
        },
    );
    ss.provenance.insert(
        "method".into(),
        format!(
            "central differences of the stroke-averaged quasi-steady model (Richardson h, h/2; \
             relative step {RELATIVE_STEP}); {} blade elements, {} time steps per stroke; \
             perturbation velocities {}; spanwise flow {}",
            st.blade_elements,
            st.time_steps,
            if st.aero.perturbation_velocities {
                "on"
            } else {
                "off"
            },
            if st.aero.spanwise_flow { "on" } else { "off" },
        ),
    );
    ss.provenance.insert("state_set".into(), set.name().into());
    ss.provenance
        .insert("step_check".into(), format!("{:.3e}", jac.step_check));
    ss.provenance
        .insert("haltere_version".into(), env!("CARGO_PKG_VERSION").into());
    ss.trim = Some(trim_json(trim));
    Ok((ss, jac))
}

/// The trim as a JSON object: every collective input under its name, the attitude, the
/// speed and the residuals.
pub fn trim_json(trim: &Trim) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for (name, value, _) in trim.rows() {
        m.insert(name.into(), value.into());
    }
    for i in Input::ALL_DIFFERENTIAL {
        m.insert(i.name().into(), trim.inputs.get(i).into());
    }
    m.insert("speed_m_s".into(), trim.speed_m_s.into());
    m.insert(
        "velocity_m_s".into(),
        serde_json::to_value(trim.velocity_m_s).expect("floats serialise"),
    );
    m.insert(
        "residuals".into(),
        serde_json::json!({
            "force_over_weight": trim.force_residual,
            "moment_over_weight_length": trim.moment_residual,
        }),
    );
    m.insert(
        "lift_coefficient".into(),
        serde_json::to_value(trim.lift).expect("floats serialise"),
    );
    m.insert(
        "solved".into(),
        serde_json::json!([trim.solved[0].name(), trim.solved[1].name(), "theta"]),
    );
    serde_json::Value::Object(m)
}
