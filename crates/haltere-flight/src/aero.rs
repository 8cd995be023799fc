//! Quasi-steady blade-element aerodynamics placed in the context of body motion.
//!
//! Each blade element of each wing sees the incident flow of Faruque (2011, sec 3.2.4):
//! `v = v_flap + v_G + w_B x r_G/P`, the flapping velocity plus the body's translation and
//! rotation at the element. The angle of attack follows from that flow and the chord line
//! (eq 3.14, `alpha = alpha_g + atan(v_z / v_x)` in the chordwise plane), the dynamic pressure
//! from its chordwise components, and lift and drag use the Sane & Dickinson (2002)
//! coefficients (eq 3.4, 3.6). Without the body terms the element sum reduces exactly to the
//! classic quasi-steady lift of eq 3.3, `L = 1/2 rho S (phi_dot R)^2 r2^2 C_L`.
//!
//! The span follows the stroke and the deviation angle ([`WingAxes`]); the element velocity is
//! the rate of the span direction times the radius, so a deviating wing's flow, angle of
//! attack and force directions include the deviation. At zero deviation the arithmetic is
//! that of eq 3.13 to the last bit.
//!
//! The chord line is taken as a flat plate: the angle of attack is the angle between the
//! incident flow and the chord line folded into [0, 90] deg, so flow from behind (reverse
//! flow) is treated like flow from ahead, which is how the dissertation neglects it (MODEL
//! sec 3). Rotational lift, added mass and wake capture are not modelled.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::kinematics::{Programs, Side, WingInputs, WingState};
use crate::vehicle::{BladeElement, Vehicle};

/// Switches of the aerodynamic model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroOptions {
    /// Include body translation and rotation in each element's flow (Faruque 2011 sec 3.2.4).
    /// Off gives the classic model, in which `X_u = Z_w = M_q = 0` (sec 3.2.7).
    pub perturbation_velocities: bool,
    /// Add the spanwise component of the flow to the dynamic pressure. Off by default: the
    /// independence principle of sec 5.2.0.3.
    pub spanwise_flow: bool,
}

impl Default for AeroOptions {
    fn default() -> Self {
        Self {
            perturbation_velocities: true,
            spanwise_flow: false,
        }
    }
}

/// Body translation and rotation, in the stability frame S.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyMotion {
    /// Velocity of the centre of mass `(u, v, w)`, m/s.
    pub velocity_m_s: Vector3<f64>,
    /// Angular rates `(p, q, r)`, rad/s.
    pub rates_rad_s: Vector3<f64>,
}

/// A force and a moment about the centre of mass, in S.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Load {
    /// Force `(X, Y, Z)`, N.
    pub force_n: Vector3<f64>,
    /// Moment `(L, M, N)` about the centre of mass, N m.
    pub moment_n_m: Vector3<f64>,
}

impl std::ops::Add for Load {
    type Output = Load;
    fn add(self, o: Load) -> Load {
        Load {
            force_n: self.force_n + o.force_n,
            moment_n_m: self.moment_n_m + o.moment_n_m,
        }
    }
}

impl std::ops::AddAssign for Load {
    fn add_assign(&mut self, o: Load) {
        self.force_n += o.force_n;
        self.moment_n_m += o.moment_n_m;
    }
}

impl std::ops::Mul<f64> for Load {
    type Output = Load;
    fn mul(self, k: f64) -> Load {
        Load {
            force_n: self.force_n * k,
            moment_n_m: self.moment_n_m * k,
        }
    }
}

/// Lift coefficient of Sane & Dickinson (2002), eq 3.4: `0.225 + 1.58 sin(2.13 alpha - 7.20)`
/// with `alpha` in degrees; here `alpha` is in rad.
pub fn lift_coefficient(alpha_rad: f64) -> f64 {
    0.225 + 1.58 * (2.13 * alpha_rad - 7.20f64.to_radians()).sin()
}

/// Drag coefficient of Sane & Dickinson (2002), eq 3.6: `1.92 - 1.55 cos(2.04 alpha - 9.82)`
/// with `alpha` in degrees; here `alpha` is in rad.
pub fn drag_coefficient(alpha_rad: f64) -> f64 {
    1.92 - 1.55 * (2.04 * alpha_rad - 9.82f64.to_radians()).cos()
}

/// The largest value of [`lift_coefficient`] and the angle (rad) where it occurs.
pub fn max_lift_coefficient() -> (f64, f64) {
    let alpha = (90.0f64 + 7.20).to_radians() / 2.13;
    (lift_coefficient(alpha), alpha)
}

/// The stroke-plane axes `(x_p, z_p)` in S for an inclination `beta` (eq 3.13): a right-handed
/// rotation of S about `y_S`.
pub fn stroke_plane_axes(beta: f64) -> (Vector3<f64>, Vector3<f64>) {
    let (s, c) = beta.sin_cos();
    (Vector3::new(c, 0.0, -s), Vector3::new(s, 0.0, c))
}

/// The wing's axes at an instant, in S.
///
/// The span follows the stroke `phi` within the stroke plane and the deviation `theta` out
/// of it, toward `-z_p` for `theta > 0`:
/// `e_span = cos(theta) (x_p sin(phi) + sigma y_p cos(phi)) - sin(theta) z_p`.
/// `e_stroke = x_p cos(phi) - sigma y_p sin(phi)` is the direction of increasing `phi` (it is
/// perpendicular to the span for every `theta`), and `e_normal = cos(theta) z_p +
/// sin(theta) (x_p sin(phi) + sigma y_p cos(phi))` completes the chordwise plane. The chord
/// line lies at `alpha_g` from `e_stroke` toward `e_normal`: `chord = cos(alpha_g) e_stroke +
/// sin(alpha_g) e_normal`. At `theta = 0` these are the axes of eq 3.13.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WingAxes {
    /// Unit vector from the hinge to the tip.
    pub span: Vector3<f64>,
    /// Unit vector of increasing stroke angle, perpendicular to the span.
    pub stroke: Vector3<f64>,
    /// Unit vector completing the chordwise plane (`+z_p` at zero deviation).
    pub normal: Vector3<f64>,
}

impl WingAxes {
    /// The axes for stroke `phi`, deviation `theta`, stroke-plane inclination `beta` and
    /// side sign `sigma` (+1 right, -1 left).
    pub fn new(phi: f64, theta: f64, beta: f64, sigma: f64) -> Self {
        let (x_p, z_p) = stroke_plane_axes(beta);
        let y_p = Vector3::new(0.0, 1.0, 0.0);
        let (sphi, cphi) = phi.sin_cos();
        let radial = x_p * sphi + y_p * (sigma * cphi);
        let stroke = x_p * cphi - y_p * (sigma * sphi);
        let (sth, cth) = theta.sin_cos();
        Self {
            span: radial * cth - z_p * sth,
            stroke,
            normal: z_p * cth + radial * sth,
        }
    }

    /// The chord line (leading edge direction) at geometric pitch `alpha_g`.
    pub fn chord(&self, alpha_g: f64) -> Vector3<f64> {
        let (sa, ca) = alpha_g.sin_cos();
        self.stroke * ca + self.normal * sa
    }

    /// The velocity of the span point at unit distance from the hinge for rates
    /// `phi_dot` and `theta_dot`: `d e_span / dt = cos(theta) phi_dot e_stroke -
    /// theta_dot e_normal`.
    pub fn span_rate(&self, theta: f64, phi_dot: f64, theta_dot: f64) -> Vector3<f64> {
        self.stroke * (phi_dot * theta.cos()) - self.normal * theta_dot
    }
}

/// The instantaneous aerodynamic load of one wing at time `t` (s).
///
/// `elements` are the wing's blade elements ([`Vehicle::blade_elements`]).
#[allow(clippy::too_many_arguments)]
pub fn wing_load(
    vehicle: &Vehicle,
    elements: &[BladeElement],
    programs: &Programs,
    inputs: &WingInputs,
    side: Side,
    t: f64,
    motion: &BodyMotion,
    opts: AeroOptions,
) -> Load {
    let ws = programs.wing_state(inputs, t);
    wing_load_at(
        vehicle,
        elements,
        &ws,
        inputs.stroke_plane_rad,
        side,
        motion,
        opts,
    )
}

/// The aerodynamic load of one wing in the state `ws` with stroke-plane inclination `beta`.
///
/// Each element's velocity is `r d e_span / dt` ([`WingAxes::span_rate`]) plus, with
/// perturbation velocities, the body's; the flow in the chordwise plane
/// (`e_stroke`, `e_normal`) sets the angle of attack against the chord line at `alpha_g`.
pub fn wing_load_at(
    vehicle: &Vehicle,
    elements: &[BladeElement],
    ws: &WingState,
    beta: f64,
    side: Side,
    motion: &BodyMotion,
    opts: AeroOptions,
) -> Load {
    let sigma = side.sign();
    let axes = WingAxes::new(ws.phi, ws.theta, beta, sigma);
    let (e_span, e_stroke, e_normal) = (axes.span, axes.stroke, axes.normal);
    // The element velocity r d e_span / dt, grouped as (phi_dot cos(theta) r) e_stroke so
    // that at theta = 0 it is eq 3.13's (phi_dot r) e_stroke to the last bit.
    let phi_rate = ws.phi_dot * ws.theta.cos();
    let (sa, ca) = ws.alpha_g.sin_cos();
    // Chord line and plate normal in the chordwise plane, as (stroke, normal) components.
    let (c_t, c_n) = (ca, sa);
    let (n_t, n_n) = (-sa, ca);
    let hinge = vehicle.hinge(sigma);
    let half_rho = 0.5 * vehicle.rho();
    let mut load = Load::default();
    for el in elements {
        let r_p = hinge + e_span * el.r_m;
        // Velocity of the element through the air; the incident flow is its opposite.
        let mut vel = e_stroke * (phi_rate * el.r_m) - e_normal * (ws.theta_dot * el.r_m);
        if opts.perturbation_velocities {
            vel += motion.velocity_m_s + motion.rates_rad_s.cross(&r_p);
        }
        let (u_t, u_n) = (-vel.dot(&e_stroke), -vel.dot(&e_normal));
        let speed2_chord = u_t * u_t + u_n * u_n;
        if speed2_chord == 0.0 {
            continue;
        }
        let speed2 = if opts.spanwise_flow {
            let u_s = vel.dot(&e_span);
            speed2_chord + u_s * u_s
        } else {
            speed2_chord
        };
        let speed_chord = speed2_chord.sqrt();
        let (dt, dn) = (u_t / speed_chord, u_n / speed_chord);
        let un = u_t * n_t + u_n * n_n;
        let uc = u_t * c_t + u_n * c_n;
        let alpha = un.abs().atan2(uc.abs());
        // Lift is perpendicular to the flow, on the side the plate deflects it from.
        let (mut l_t, mut l_n) = (-dn, dt);
        if un * (l_t * n_t + l_n * n_n) < 0.0 {
            l_t = -l_t;
            l_n = -l_n;
        }
        let q_area = half_rho * speed2 * el.area_m2;
        let cl = lift_coefficient(alpha);
        let cd = drag_coefficient(alpha);
        let f_t = q_area * (cl * l_t + cd * dt);
        let f_n = q_area * (cl * l_n + cd * dn);
        let force = e_stroke * f_t + e_normal * f_n;
        load.force_n += force;
        load.moment_n_m += r_p.cross(&force);
    }
    load
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_match_sane_dickinson_checks() {
        // MODEL sec 3: C_L(45 deg) = 1.80 (to the two decimals quoted).
        assert!((lift_coefficient(45f64.to_radians()) - 1.80).abs() < 0.005);
        let (cl_max, a) = max_lift_coefficient();
        assert!((cl_max - 1.805).abs() < 1e-12);
        assert!((a.to_degrees() - 45.634).abs() < 1e-3);
        // C_D(0) = 1.92 - 1.55 cos(9.82 deg) = 0.3925; C_D(90) = 1.92 - 1.55 cos(173.78 deg).
        assert!((drag_coefficient(0.0) - (1.92 - 1.55 * 9.82f64.to_radians().cos())).abs() < 1e-15);
    }

    #[test]
    fn classic_lift_equals_eq_3_3_exactly() {
        // Without perturbation velocities, and with a level stroke plane, the element sum is
        // 1/2 rho S (phi_dot R)^2 r2^2 C_L(|alpha_g|) upward, for any element count >= 2
        // (Gauss-Jacobi integrates the r^2 moment exactly): compare to rounding.
        let v = Vehicle::load("drosophila-male").unwrap();
        let p = v.programs();
        let inp = v.nominal_inputs().right();
        let opts = AeroOptions {
            perturbation_velocities: false,
            spanwise_flow: false,
        };
        let s = v.spec.wing.area_m2;
        let r = v.spec.wing.length_m;
        let r2 = v.spec.wing.r2_hat;
        for n in [2, 7, 20] {
            let el = v.blade_elements(n).unwrap();
            for k in 0..40 {
                let t = (k as f64 + 0.37) / (40.0 * inp.f_hz);
                let ws = p.wing_state(&inp, t);
                let load = wing_load(
                    &v,
                    &el,
                    &p,
                    &inp,
                    Side::Right,
                    t,
                    &BodyMotion::default(),
                    opts,
                );
                let lift_up = -load.force_n.z;
                let ut = ws.phi_dot * r;
                let expected_mag =
                    0.5 * v.rho() * s * ut * ut * r2 * r2 * lift_coefficient(ws.alpha_g.abs());
                // Lift is up when alpha_g matches the stroke direction (alpha_g > 0 on phi_dot < 0).
                let sign = if ws.alpha_g * ws.phi_dot < 0.0 {
                    1.0
                } else {
                    -1.0
                };
                let scale = 0.5 * v.rho() * s * ut * ut;
                assert!(
                    (lift_up - sign * expected_mag).abs() <= 1e-12 * scale,
                    "n={n} t={t}: {lift_up} vs {}",
                    sign * expected_mag
                );
            }
        }
    }

    #[test]
    fn wing_axes_are_the_euler_rotations_and_their_rates() {
        // Right wing: R = R_P Rz(-phi) Rx(-theta) Ry(-alpha_g) carries the wing's rest axes
        // (chord x, span y) to S; the left wing is its mirror in the x-z plane. Rounding only
        // (1e-15). The span rate against a central difference in time, h = 1e-7 s for rates
        // ~ 2 pi 400 rad/s: error h^2 |third derivative| / 6 ~ 1e-14 (2.5e3)^3 / 6 ~ 3e-5,
        // rounding 1e-16 / 1e-7 ~ 1e-9; bound 1e-4 of rates ~ 1e3.
        use nalgebra::{Rotation3, Vector3 as V};
        let (x, y, z) = (V::x_axis(), V::y_axis(), V::z_axis());
        for &(phi, theta, beta, alpha) in &[
            (0.3, 0.0, 0.0, 0.7),
            (-1.1, 0.25, 0.2, -0.4),
            (0.9, -0.4, -0.5, 1.3),
        ] {
            let r = Rotation3::from_axis_angle(&y, beta)
                * Rotation3::from_axis_angle(&z, -phi)
                * Rotation3::from_axis_angle(&x, -theta)
                * Rotation3::from_axis_angle(&y, -alpha);
            let a = WingAxes::new(phi, theta, beta, 1.0);
            assert!((a.span - r * V::y()).norm() < 1e-15);
            assert!((a.chord(alpha) - r * V::x()).norm() < 1e-15);
            let mirror = |v: V<f64>| V::new(v.x, -v.y, v.z);
            let l = WingAxes::new(phi, theta, beta, -1.0);
            assert!((l.span - mirror(r * V::y())).norm() < 1e-15);
            assert!((l.chord(alpha) - mirror(r * V::x())).norm() < 1e-15);
            assert!(a.span.dot(&a.stroke).abs() < 1e-15 && a.span.dot(&a.normal).abs() < 1e-15);
        }
        let w = 2.0 * std::f64::consts::PI * 200.0;
        let phi = |t: f64| 1.2 * (w * t).cos();
        let theta = |t: f64| 0.3 * (2.0 * w * t).sin();
        let h = 1e-7;
        for k in 0..20 {
            let t = k as f64 / (20.0 * 200.0);
            let a = WingAxes::new(phi(t), theta(t), 0.1, 1.0);
            let rate = a.span_rate(
                theta(t),
                -1.2 * w * (w * t).sin(),
                0.6 * w * (2.0 * w * t).cos(),
            );
            let fd = (WingAxes::new(phi(t + h), theta(t + h), 0.1, 1.0).span
                - WingAxes::new(phi(t - h), theta(t - h), 0.1, 1.0).span)
                / (2.0 * h);
            assert!((fd - rate).norm() < 1e-4, "t={t}: {fd} vs {rate}");
        }
    }

    #[test]
    fn constant_deviation_is_a_rotated_frame() {
        // At a constant deviation theta0 the span sweeps a cone: each element moves at
        // cos(theta0) phi_dot r along e_stroke, and the chordwise plane is the zero-deviation
        // one turned about e_stroke (by -theta0 on the right wing, its mirror on the left).
        // So the force is the zero-deviation wing's at phi_dot cos(theta0), rotated: the same
        // arithmetic in a turned frame, equal to rounding (1e-12 of the force).
        use nalgebra::{Rotation3, Unit};
        let v = Vehicle::load("drosophila-male").unwrap();
        let el = v.blade_elements(7).unwrap();
        let opts = AeroOptions {
            perturbation_velocities: false,
            spanwise_flow: false,
        };
        for &(phi, phi_dot, theta, alpha, beta) in &[
            (0.4, -900.0, 0.3, 0.8, 0.0),
            (-0.9, 1200.0, -0.2, -0.6, 0.3),
            (1.1, 300.0, 0.5, 0.2, -0.2),
        ] {
            for side in Side::BOTH {
                let tilted = WingState {
                    phi,
                    phi_dot,
                    alpha_g: alpha,
                    alpha_g_dot: 0.0,
                    theta,
                    theta_dot: 0.0,
                };
                let flat = WingState {
                    phi_dot: phi_dot * theta.cos(),
                    theta: 0.0,
                    ..tilted
                };
                let m = BodyMotion::default();
                let ft = wing_load_at(&v, &el, &tilted, beta, side, &m, opts).force_n;
                let ff = wing_load_at(&v, &el, &flat, beta, side, &m, opts).force_n;
                let axis = Unit::new_normalize(WingAxes::new(phi, 0.0, beta, side.sign()).stroke);
                let turned = Rotation3::from_axis_angle(&axis, -theta * side.sign()) * ff;
                assert!(
                    (ft - turned).norm() < 1e-12 * ff.norm(),
                    "{side:?}: {ft} {turned}"
                );
                // and the deviation matters: the turned force is not the flat one
                assert!(ff.norm() > 0.0 && (ft - ff).norm() > 1e-3 * ff.norm());
            }
        }
    }

    #[test]
    fn mirror_symmetry_of_the_wing_pair() {
        // The left wing is the mirror image of the right in the x-z plane: its force has the
        // same x, z and opposite y; its moment has opposite L, N and the same M. Holds with
        // perturbation velocities for a longitudinal motion (v = p = r = 0).
        let v = Vehicle::load("drosophila-male").unwrap();
        let p = v.programs();
        let inp = v.nominal_inputs().right();
        let el = v.blade_elements(9).unwrap();
        let motion = BodyMotion {
            velocity_m_s: Vector3::new(0.3, 0.0, -0.2),
            rates_rad_s: Vector3::new(0.0, 4.0, 0.0),
        };
        for k in 0..16 {
            let t = k as f64 / (16.0 * inp.f_hz);
            let opts = AeroOptions::default();
            let r = wing_load(&v, &el, &p, &inp, Side::Right, t, &motion, opts);
            let l = wing_load(&v, &el, &p, &inp, Side::Left, t, &motion, opts);
            let scale = r.force_n.norm() + 1e-12;
            let mscale = r.moment_n_m.norm() + 1e-15;
            assert!((r.force_n.x - l.force_n.x).abs() < 1e-12 * scale);
            assert!((r.force_n.y + l.force_n.y).abs() < 1e-12 * scale);
            assert!((r.force_n.z - l.force_n.z).abs() < 1e-12 * scale);
            assert!((r.moment_n_m.x + l.moment_n_m.x).abs() < 1e-12 * mscale);
            assert!((r.moment_n_m.y - l.moment_n_m.y).abs() < 1e-12 * mscale);
            assert!((r.moment_n_m.z + l.moment_n_m.z).abs() < 1e-12 * mscale);
        }
    }
}
