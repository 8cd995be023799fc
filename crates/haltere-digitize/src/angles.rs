//! Stroke-plane frame and wing angles (stroke, deviation, pitch) per wing.
//!
//! Frames follow MODEL.md section 2 (Faruque 2011, eq 3.13): stability axes S (x forward,
//! y right, z down); the stroke-plane frame P is S rotated by the stroke-plane inclination
//! beta about y, so `p_x = (cos b, 0, -sin b)`. The body long axis is pitched up from S by the
//! body angle chi, so P is the body frame rotated by `beta - chi` about its y axis.
//!
//! Right wing, in P coordinates, with stroke `phi`, deviation `theta` (tip towards -p_z, i.e.
//! up, positive) and pitch `alpha` about the span axis:
//! `W = Rz(phi) Rx(-theta) Ry(alpha)`, whose columns are the chord, span and normal directions.
//! At `theta = 0` the span is `(-sin phi, cos phi, 0)`, the second row of eq 3.13, so positive
//! stroke moves the tip backward. The left wing is the mirror image through the x-z plane,
//! so symmetric flapping has equal angles on both wings. Pitch is the angle of the wing plane
//! to the stroke plane about the span: a plane cannot tell leading from trailing edge, so
//! measured pitch is reported in (-90, 90] deg.

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// Which wing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Side {
    /// Right wing (+y).
    Right,
    /// Left wing (-y).
    Left,
}

impl Side {
    /// Both sides, right first.
    pub const BOTH: [Side; 2] = [Side::Right, Side::Left];
    /// +1 for right, -1 for left.
    pub fn sign(self) -> f64 {
        match self {
            Side::Right => 1.0,
            Side::Left => -1.0,
        }
    }
    /// "right" / "left".
    pub fn name(self) -> &'static str {
        match self {
            Side::Right => "right",
            Side::Left => "left",
        }
    }
}

/// Angles of one wing (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WingAngles {
    /// Stroke angle phi within the stroke plane.
    pub stroke_rad: f64,
    /// Deviation theta out of the stroke plane (tip up positive).
    pub deviation_rad: f64,
    /// Geometric pitch alpha of the wing plane about the span axis.
    pub pitch_rad: f64,
}

/// Rotation about y that takes x to `(cos a, 0, -sin a)`: pitch up by `a` in z-down axes.
pub fn rot_y(a: f64) -> Matrix3<f64> {
    *Rotation3::from_axis_angle(&Vector3::y_axis(), a).matrix()
}

fn rot_z(a: f64) -> Matrix3<f64> {
    *Rotation3::from_axis_angle(&Vector3::z_axis(), a).matrix()
}

fn rot_x(a: f64) -> Matrix3<f64> {
    *Rotation3::from_axis_angle(&Vector3::x_axis(), a).matrix()
}

/// Mirror through the x-z plane.
fn mirror(v: Vector3<f64>, side: Side) -> Vector3<f64> {
    Vector3::new(v.x, side.sign() * v.y, v.z)
}

/// Chord, span and normal unit vectors of a wing, in stroke-plane coordinates.
pub fn wing_axes(side: Side, a: &WingAngles) -> [Vector3<f64>; 3] {
    let w = rot_z(a.stroke_rad) * rot_x(-a.deviation_rad) * rot_y(a.pitch_rad);
    [
        mirror(w.column(0).into(), side),
        mirror(w.column(1).into(), side),
        mirror(w.column(2).into(), side),
    ]
}

/// Wraps an angle to (-pi/2, pi/2] (the ambiguity of a plane's orientation).
pub fn wrap_half_turn(a: f64) -> f64 {
    let mut a = a.rem_euclid(std::f64::consts::PI);
    if a > std::f64::consts::FRAC_PI_2 {
        a -= std::f64::consts::PI;
    }
    a
}

/// Angles of a wing from its span direction (hinge to tip) and plane normal (either sign),
/// both in stroke-plane coordinates. The inverse of [`wing_axes`] with pitch wrapped to
/// (-90, 90] deg.
pub fn angles_from_axes(side: Side, span: &Vector3<f64>, normal: &Vector3<f64>) -> WingAngles {
    let s = mirror(span.normalize(), side);
    let n = mirror(*normal, side);
    let stroke = (-s.x).atan2(s.y);
    let deviation = (-s.z).clamp(-1.0, 1.0).asin();
    // c0, n0: chord and normal at zero pitch; n = sin(a) c0 + cos(a) n0.
    let c0 = Vector3::new(stroke.cos(), stroke.sin(), 0.0);
    let n0 = c0.cross(&s);
    let n = n - s * s.dot(&n);
    let pitch = wrap_half_turn(n.dot(&c0).atan2(n.dot(&n0)));
    WingAngles {
        stroke_rad: stroke,
        deviation_rad: deviation,
        pitch_rad: pitch,
    }
}

/// Stroke-plane frame in world coordinates (columns p_x, p_y, p_z) from the body frame
/// (columns: long axis forward, right, down) and the angle `chi - beta` from the stroke
/// plane's x axis up to the body long axis.
pub fn stroke_plane_frame(body: &Matrix3<f64>, body_to_stroke_plane_rad: f64) -> Matrix3<f64> {
    body * rot_y(-body_to_stroke_plane_rad)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq 3.13 of the dissertation (MODEL.md sec 2): with theta = alpha = 0 and beta = 0
    /// the span is the second row of R_RS and the chord its first row.
    #[test]
    fn matches_eq_3_13_rows() {
        let phi: f64 = 0.7;
        let [c, s, n] = wing_axes(
            Side::Right,
            &WingAngles {
                stroke_rad: phi,
                ..Default::default()
            },
        );
        assert!((c - Vector3::new(phi.cos(), phi.sin(), 0.0)).norm() < 1e-15);
        assert!((s - Vector3::new(-phi.sin(), phi.cos(), 0.0)).norm() < 1e-15);
        assert!((n - Vector3::z()).norm() < 1e-15);
        // rot_y pitches x up (towards -z) as eq 3.13's stroke-plane rotation does
        let b: f64 = 0.3;
        assert!((rot_y(b) * Vector3::x() - Vector3::new(b.cos(), 0.0, -b.sin())).norm() < 1e-15);
    }

    /// Round trip over a grid of angles on both wings, with the normal's sign flipped.
    #[test]
    fn angles_round_trip() {
        for side in Side::BOTH {
            for &phi in &[-1.3, -0.4, 0.0, 0.9, 1.4] {
                for &th in &[-0.4, 0.0, 0.25] {
                    for &al in &[-1.2, -0.5, 0.0, 0.8, 1.5] {
                        let a = WingAngles {
                            stroke_rad: phi,
                            deviation_rad: th,
                            pitch_rad: al,
                        };
                        let [_, s, n] = wing_axes(side, &a);
                        let b = angles_from_axes(side, &s, &(-n));
                        assert!((b.stroke_rad - phi).abs() < 1e-12);
                        assert!((b.deviation_rad - th).abs() < 1e-12);
                        assert!((b.pitch_rad - al).abs() < 1e-12, "{al} -> {}", b.pitch_rad);
                    }
                }
            }
        }
    }

    #[test]
    fn left_wing_is_mirror_image() {
        let a = WingAngles {
            stroke_rad: 0.5,
            deviation_rad: 0.1,
            pitch_rad: 0.4,
        };
        let r = wing_axes(Side::Right, &a);
        let l = wing_axes(Side::Left, &a);
        for k in 0..3 {
            assert_eq!(l[k], Vector3::new(r[k].x, -r[k].y, r[k].z));
        }
    }
}
