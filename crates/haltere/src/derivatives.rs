//! Closed-form derivatives of the dissertation that need a vehicle and a linear model
//! together: the hover model closed with the static haltere gain (Faruque 2011, eq 6.3) and
//! the flapping counter-torque yaw damping (Hedrick, Cheng & Deng 2009, Science 324:252).

use anyhow::{Result, bail};
use haltere_flight::Vehicle;
use haltere_flight::aero::drag_coefficient;
use haltere_flight::kinematics::{PitchProgram, StrokeProgram};
use haltere_flight::trim::Trim;
use haltere_lti::StateSpace;
use haltere_lti::feedback::{close_loop, gain_matrix};

/// Our male hover model closed with the static haltere gain (eq 6.3).
pub fn haltere_on(v: &Vehicle, bare: &StateSpace) -> Result<StateSpace> {
    let k = gain_matrix(
        bare,
        &[
            ("phi_off", "q", v.spec.haltere.pitch_rate_to_stroke_offset),
            ("beta", "q", v.spec.haltere.pitch_rate_to_stroke_plane),
        ],
    )?;
    Ok(close_loop(bare, &k)?)
}

/// The flapping counter-torque yaw damping (Hedrick, Cheng & Deng 2009, Science 324:252,
/// eq 1-2): a yaw rate `r` adds `r y` to the stroke speed of each blade element on one
/// half-stroke and subtracts it on the other, so the drag `1/2 rho C_D c (U +- r y)^2` no
/// longer cancels over the stroke. Linearized in `r` and averaged over a stroke of mean
/// flapping rate `|phi_dot|_mean = 4 Phi f` (sinusoidal stroke of half-amplitude `Phi`),
/// both wings together give `N = -2 rho C_D |phi_dot|_mean (sum c y^3 dy) r`, so
/// `N_r = -2 rho C_D 4 Phi f S R^3 rhat_3^3 / I_zz`, with `C_D` at the mid-stroke angle of
/// attack of the pitch program.
///
/// # Errors
/// Stroke or pitch programs for which the closed form does not hold.
pub fn fct_yaw_damping(v: &Vehicle, t: &Trim) -> Result<f64> {
    let programs = v.programs();
    if !matches!(programs.stroke, StrokeProgram::Sinusoid) {
        bail!("the flapping counter-torque closed form assumes a sinusoidal stroke");
    }
    let PitchProgram::Tanh { amplitude_deg, .. } = programs.pitch else {
        bail!("the flapping counter-torque closed form needs the tanh pitch program");
    };
    // Mid-stroke angle of attack of the tanh program (eq 5.3 at sin = 1).
    let alpha =
        (amplitude_deg.to_radians() * haltere_flight::kinematics::TANH_SHARPNESS.tanh()).abs();
    let c_d = drag_coefficient(alpha);
    let third_moment: f64 = v
        .blade_elements(200)?
        .iter()
        .map(|e| e.area_m2 * e.r_m.powi(3))
        .sum();
    let c = t.inputs.collective;
    let rho = v.spec.environment.air_density_kg_m3;
    let izz = v.inertia_s[(2, 2)];
    Ok(-2.0 * rho * c_d * 4.0 * c.stroke_amplitude_rad * c.f_hz * third_moment / izz)
}
