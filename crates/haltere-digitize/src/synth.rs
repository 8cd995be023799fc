//! Synthetic benchmark: silhouettes of a model insect at prescribed wing angles.
//!
//! The model is the dissertation's manufactured reference model in software (Faruque 2011,
//! sec 2.3.4; Ristroph et al. 2009 use synthetic views the same way): ellipsoid head, thorax
//! and abdomen and two flat wings of a beta-distribution planform (Ellington 1984), seen by
//! calibrated cameras, with optional blur, pixel noise and a deliberate occlusion.
//!
//! Wing planform convention: the span axis (hinge to tip) is the chordwise midline, so the
//! leading edge is at +c/2 and the trailing edge at -c/2. The measured span of a flat wing is
//! then its principal axis; a real wing's pitch axis sits nearer the leading edge, which only
//! shifts where the measured span axis is drawn, not its direction's definition.

use nalgebra::{Matrix3, Vector2, Vector3};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::DigitizeError;
use crate::angles::{Side, WingAngles, rot_y, stroke_plane_frame, wing_axes, wrap_half_turn};
use crate::camera::Camera;
use crate::curve_fit::Program;
use crate::silhouette::Mask;

/// An ellipsoid with axes along the body axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ellipsoid {
    /// Centre in body axes (x forward along the long axis, y right, z down), m.
    pub centre_body_m: [f64; 3],
    /// Semi-axes along body x, y, z, m.
    pub semi_axes_m: [f64; 3],
}

/// Morphology of a model insect.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelInsect {
    /// Name.
    pub name: String,
    /// Head.
    pub head: Ellipsoid,
    /// Thorax.
    pub thorax: Ellipsoid,
    /// Abdomen.
    pub abdomen: Ellipsoid,
    /// Right wing hinge in body axes, m (left hinge mirrored in y).
    pub hinge_body_m: [f64; 3],
    /// Wing length R, m.
    pub wing_length_m: f64,
    /// Mean chord c = S / R, m.
    pub mean_chord_m: f64,
    /// Non-dimensional first moment of wing area r1hat (Ellington 1984).
    pub r1_hat: f64,
    /// Non-dimensional radius of gyration of wing area r2hat (Ellington 1984).
    pub r2_hat: f64,
    /// Optical thickness of the wing seen edge-on (costa and motion blur), m.
    pub wing_thickness_m: f64,
    /// Body angle chi: long axis pitched up from the stability x axis, rad.
    pub body_angle_rad: f64,
    /// Stroke-plane inclination beta from the stability x axis (eq 3.13), rad.
    pub stroke_plane_rad: f64,
}

impl ModelInsect {
    /// Male *Drosophila melanogaster* hovering: R = 2.12 mm (Faruque 2011, Table 3.4 /
    /// MODEL.md sec 10), mean chord 0.7 mm (aspect ratio R/c ~ 3, typical of Drosophila),
    /// r1hat = 0.49, r2hat = 0.55 (dipteran range in Ellington 1984, Table 1); body about
    /// 2.4 mm long; beta0 = 0 (MODEL.md sec 10); body angle 45 deg (a representative hover
    /// posture; the dissertation's chi is ambiguous, MODEL.md sec 1).
    pub fn drosophila() -> Self {
        Self::from_mm(
            "drosophila-male",
            [
                ([0.95, 0.0, 0.0], [0.22, 0.32, 0.25]),
                ([0.35, 0.0, 0.0], [0.45, 0.33, 0.36]),
                ([-0.55, 0.0, 0.05], [0.65, 0.33, 0.33]),
            ],
            [0.45, 0.25, -0.22],
            [2.12, 0.7, 0.02],
            [45.0, 0.0],
        )
    }

    /// Calliphorid blowfly in forward flight: wing length 9.5 mm and mean chord 3.0 mm
    /// (representative of *Calliphora* with R ~ 9-10 mm), r1hat = 0.49, r2hat = 0.55
    /// (Ellington 1984 dipteran range), body about 10 mm long, stroke plane 20 deg (the
    /// dissertation's straight-and-level 19.5-21.4 deg, published.toml `[digitization]`),
    /// body angle 30 deg.
    pub fn calliphora() -> Self {
        Self::from_mm(
            "calliphora",
            [
                ([4.0, 0.0, 0.0], [1.0, 1.6, 1.3]),
                ([1.4, 0.0, 0.0], [1.9, 1.6, 1.7]),
                ([-2.5, 0.0, 0.2], [2.6, 1.7, 1.5]),
            ],
            [1.8, 1.1, -1.0],
            [9.5, 3.0, 0.08],
            [30.0, 20.0],
        )
    }

    /// A model with r1hat = 0.49, r2hat = 0.55 from lengths in mm: (centre, semi-axes) of
    /// head, thorax and abdomen; the right hinge; wing length, mean chord and wing
    /// thickness; and angles in deg: body angle, stroke plane.
    fn from_mm(
        name: &str,
        parts: [([f64; 3], [f64; 3]); 3],
        hinge: [f64; 3],
        [r, chord, thickness]: [f64; 3],
        [body_deg, beta_deg]: [f64; 2],
    ) -> Self {
        let m = |v: [f64; 3]| v.map(|x| x * 1e-3);
        let [head, thorax, abdomen] = parts.map(|(c, a)| Ellipsoid {
            centre_body_m: m(c),
            semi_axes_m: m(a),
        });
        Self {
            name: name.into(),
            head,
            thorax,
            abdomen,
            hinge_body_m: m(hinge),
            wing_length_m: r * 1e-3,
            mean_chord_m: chord * 1e-3,
            r1_hat: 0.49,
            r2_hat: 0.55,
            wing_thickness_m: thickness * 1e-3,
            body_angle_rad: body_deg.to_radians(),
            stroke_plane_rad: beta_deg.to_radians(),
        }
    }

    /// This body shape carrying the wing planform `wing_length_m`, `area_m2` (mean chord
    /// S / R), `r1_hat`, `r2_hat` (Ellington 1984), with the body, hinge and wing thickness
    /// scaled by the ratio of wing lengths (geometric similarity), so the body keeps its
    /// proportion to the wing that the segmentation settings of
    /// [`crate::pipeline::DigitizeParams::for_model`] scale with. Errors name a value out of
    /// range: lengths positive, 0 < r1_hat < 1, and r1_hat < r2_hat < sqrt(r1_hat) (the
    /// chord is a beta distribution of mean r1_hat and variance r2_hat^2 - r1_hat^2, which
    /// must lie between 0 and r1_hat (1 - r1_hat)).
    pub fn with_planform(
        &self,
        name: &str,
        wing_length_m: f64,
        area_m2: f64,
        r1_hat: f64,
        r2_hat: f64,
    ) -> Result<Self, DigitizeError> {
        crate::error::positive("wing length_m", wing_length_m)?;
        crate::error::positive("wing area_m2", area_m2)?;
        if !(r1_hat > 0.0 && r1_hat < 1.0) {
            return Err(DigitizeError::BadParameter {
                name: "wing r1_hat",
                value: r1_hat,
                allowed: "(0, 1)",
            });
        }
        if !(r2_hat > r1_hat && r2_hat * r2_hat < r1_hat) {
            return Err(DigitizeError::BadParameter {
                name: "wing r2_hat",
                value: r2_hat,
                allowed: "(r1_hat, sqrt(r1_hat))",
            });
        }
        let k = wing_length_m / self.wing_length_m;
        let scale = |e: &Ellipsoid| Ellipsoid {
            centre_body_m: e.centre_body_m.map(|x| x * k),
            semi_axes_m: e.semi_axes_m.map(|x| x * k),
        };
        Ok(Self {
            name: name.to_string(),
            head: scale(&self.head),
            thorax: scale(&self.thorax),
            abdomen: scale(&self.abdomen),
            hinge_body_m: self.hinge_body_m.map(|x| x * k),
            wing_length_m,
            mean_chord_m: area_m2 / wing_length_m,
            r1_hat,
            r2_hat,
            wing_thickness_m: self.wing_thickness_m * k,
            body_angle_rad: self.body_angle_rad,
            stroke_plane_rad: self.stroke_plane_rad,
        })
    }

    /// By name: `drosophila-male` (or `drosophila`) and `calliphora`.
    pub fn by_name(name: &str) -> Result<Self, DigitizeError> {
        match name {
            "drosophila-male" | "drosophila" => Ok(Self::drosophila()),
            "calliphora" => Ok(Self::calliphora()),
            other => Err(DigitizeError::Views(format!(
                "unknown model insect {other:?}; known: drosophila-male, calliphora"
            ))),
        }
    }

    /// Beta-distribution exponents (p, q) of the chord: mean r1hat, variance r2hat^2 - r1hat^2.
    fn beta_pq(&self) -> (f64, f64) {
        let nu =
            self.r1_hat * (1.0 - self.r1_hat) / (self.r2_hat.powi(2) - self.r1_hat.powi(2)) - 1.0;
        (self.r1_hat * nu, (1.0 - self.r1_hat) * nu)
    }

    /// Chord at span fraction `r_hat` in [0, 1], m; integrates to the mean chord.
    pub fn chord_m(&self, r_hat: f64) -> f64 {
        self.chord_table().chord_m(r_hat)
    }

    /// The chord as a precomputed table (for rendering, which needs it per ray sample).
    pub fn chord_table(&self) -> ChordTable {
        let (p, q) = self.beta_pq();
        // B(p, q) by the midpoint rule on 4000 cells: std has no gamma function, p, q > 1.
        let n = 4000;
        let norm = (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) / n as f64;
                r.powf(p - 1.0) * (1.0 - r).powf(q - 1.0)
            })
            .sum::<f64>()
            / n as f64;
        let m = ChordTable::SAMPLES;
        let c = (0..=m)
            .map(|i| {
                let r = i as f64 / m as f64;
                self.mean_chord_m * r.powf(p - 1.0) * (1.0 - r).powf(q - 1.0) / norm
            })
            .collect();
        ChordTable { c }
    }

    /// Largest chord, m.
    pub fn max_chord_m(&self) -> f64 {
        self.chord_table().c.iter().copied().fold(0.0, f64::max)
    }

    /// Checks the morphology is physical.
    pub fn validate(&self) -> Result<(), DigitizeError> {
        use crate::error::positive;
        positive("wing_length_m", self.wing_length_m)?;
        positive("mean_chord_m", self.mean_chord_m)?;
        positive("wing_thickness_m", self.wing_thickness_m)?;
        for e in [&self.head, &self.thorax, &self.abdomen] {
            for a in e.semi_axes_m {
                positive("semi_axes_m", a)?;
            }
        }
        if !(self.r1_hat > 0.0 && self.r1_hat < 1.0 && self.r2_hat > self.r1_hat) {
            return Err(DigitizeError::BadParameter {
                name: "r2_hat",
                value: self.r2_hat,
                allowed: "0 < r1_hat < 1 and r2_hat > r1_hat",
            });
        }
        let (p, q) = self.beta_pq();
        if p <= 1.0 || q <= 1.0 {
            return Err(DigitizeError::BadParameter {
                name: "r2_hat",
                value: self.r2_hat,
                allowed: "small enough that the beta chord exponents p, q exceed 1",
            });
        }
        Ok(())
    }

    /// Body frame in world (columns: long axis forward, right, down), level and unyawed.
    pub fn body_frame(&self) -> Matrix3<f64> {
        rot_y(self.body_angle_rad)
    }

    /// Angle from the stroke plane's x axis up to the body long axis, chi - beta.
    pub fn body_to_stroke_plane_rad(&self) -> f64 {
        self.body_angle_rad - self.stroke_plane_rad
    }
}

/// Chord of the beta planform sampled at 2049 span stations, linearly interpolated
/// (interpolation error below 1e-4 of the mean chord away from the root singularity of the
/// slope, negligible against a pixel).
#[derive(Debug, Clone)]
pub struct ChordTable {
    c: Vec<f64>,
}

impl ChordTable {
    const SAMPLES: usize = 2048;

    /// Chord at span fraction `r_hat` (0 outside [0, 1]), m.
    pub fn chord_m(&self, r_hat: f64) -> f64 {
        if !(0.0..=1.0).contains(&r_hat) {
            return 0.0;
        }
        let x = r_hat * Self::SAMPLES as f64;
        let i = (x.floor() as usize).min(Self::SAMPLES - 1);
        let f = x - i as f64;
        self.c[i] * (1.0 - f) + self.c[i + 1] * f
    }

    /// Largest chord, m.
    pub fn max_m(&self) -> f64 {
        self.c.iter().copied().fold(0.0, f64::max)
    }
}

/// Angle programs of one wing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WingPrograms {
    /// Stroke phi(t).
    pub stroke: Program,
    /// Deviation theta(t).
    pub deviation: Program,
    /// Pitch alpha(t).
    pub pitch: Program,
}

impl WingPrograms {
    /// Angles at time `t_s`.
    pub fn at(&self, freq_hz: f64, t_s: f64) -> WingAngles {
        WingAngles {
            stroke_rad: self.stroke.eval(freq_hz, t_s),
            deviation_rad: self.deviation.eval(freq_hz, t_s),
            pitch_rad: self.pitch.eval(freq_hz, t_s),
        }
    }
}

/// Prescribed kinematics of both wings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Kinematics {
    /// Wingbeat frequency, Hz.
    pub freq_hz: f64,
    /// Right wing.
    pub right: WingPrograms,
    /// Left wing.
    pub left: WingPrograms,
}

impl Kinematics {
    /// Hovering Drosophila (MODEL.md sec 2 and 10; Faruque 2011 Ch 5): f = 200 Hz,
    /// Phi = 74.9 deg sinusoid, pitch 45 tanh(2.7 sin(2 pi f t + 66 deg)), plus a 5 deg
    /// deviation so that all three angles are exercised.
    pub fn drosophila_hover() -> Self {
        let w = WingPrograms {
            stroke: Program::Sinusoid {
                amplitude_rad: 74.9f64.to_radians(),
                phase_rad: 0.0,
                offset_rad: 0.0,
            },
            deviation: Program::Sinusoid {
                amplitude_rad: 5f64.to_radians(),
                phase_rad: 0.5,
                offset_rad: 0.0,
            },
            pitch: Program::Tanh {
                amplitude_rad: 45f64.to_radians(),
                sharpness: 2.7,
                phase_rad: 66f64.to_radians(),
                offset_rad: 0.0,
            },
        };
        Self {
            freq_hz: 200.0,
            right: w,
            left: w,
        }
    }

    /// Calliphorid forward flight (published.toml `[digitization]`): f = 213 Hz, stroke by
    /// eq 2.2 with half of the 107-112 deg total amplitude and 3 deg offset, stretch 0.3;
    /// pitch square wave of 56 deg with u_d = (58.7 - 54.0)/2 deg (the fore/aft means).
    pub fn calliphora_forward() -> Self {
        let w = WingPrograms {
            stroke: Program::Eq22 {
                amplitude_rad: 55f64.to_radians(),
                phase1_rad: 0.0,
                stretch: 0.3,
                phase2_rad: 0.4,
                offset_rad: 3f64.to_radians(),
            },
            deviation: Program::Sinusoid {
                amplitude_rad: 6f64.to_radians(),
                phase_rad: 0.8,
                offset_rad: 0.0,
            },
            pitch: Program::Tanh {
                amplitude_rad: 56f64.to_radians(),
                sharpness: 2.7,
                phase_rad: 70f64.to_radians(),
                offset_rad: 2.35f64.to_radians(),
            },
        };
        Self {
            freq_hz: 213.0,
            right: w,
            left: w,
        }
    }

    /// Angles of one wing at time `t_s`, pitch wrapped to (-90, 90] deg as measured.
    pub fn angles(&self, side: Side, t_s: f64) -> WingAngles {
        let p = match side {
            Side::Right => &self.right,
            Side::Left => &self.left,
        };
        let mut a = p.at(self.freq_hz, t_s);
        a.pitch_rad = wrap_half_turn(a.pitch_rad);
        a
    }
}

/// A dark disc drawn in one camera's images: something between that camera and the insect
/// (the dissertation's occlusion case, sec 2.3.4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Occlusion {
    /// Camera whose view is blocked.
    pub camera: usize,
    /// World point (m) on whose projection the disc is centred.
    pub centre_m: [f64; 3],
    /// Disc radius, pixels.
    pub radius_px: f64,
}

impl Occlusion {
    /// The benchmark's occlusion case: a disc of `radius_px` in camera `camera` centred on
    /// the left wing's point at 60 % span at mid-downstroke (a quarter beat).
    pub fn over_left_wing(
        model: &ModelInsect,
        kin: &Kinematics,
        camera: usize,
        radius_px: f64,
    ) -> Self {
        let mid = kin.angles(Side::Left, 0.25 / kin.freq_hz);
        let ps = pose(model, Vector3::zeros(), [mid, mid]);
        let (w, h) = ps.wings[1];
        let c = h + w.column(1) * (0.6 * model.wing_length_m);
        Self {
            camera,
            centre_m: [c.x, c.y, c.z],
            radius_px,
        }
    }
}

/// Imaging settings for the synthetic views.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Imaging {
    /// Sub-samples per pixel side for anti-aliased coverage.
    pub supersample: u32,
    /// Background grey level (0-255).
    pub background: f64,
    /// Insect grey level (0-255).
    pub foreground: f64,
    /// Gaussian blur sigma, pixels (0 = none).
    pub blur_px: f64,
    /// Gaussian pixel noise sigma, grey levels (0 = none).
    pub noise: f64,
    /// Random seed for the noise.
    pub seed: u64,
    /// Optional occlusion.
    pub occlusion: Option<Occlusion>,
}

impl Default for Imaging {
    fn default() -> Self {
        Self {
            supersample: 2,
            background: 200.0,
            foreground: 40.0,
            blur_px: 0.0,
            noise: 0.0,
            seed: 1,
            occlusion: None,
        }
    }
}

/// Three orthogonal pinhole cameras at `distance_m` from the origin (top view from -z,
/// side view from +y, front view from +x), with focal lengths giving `pixel_m` per pixel at
/// the origin, images `width_px` x `height_px`.
pub fn orthogonal_rig(
    pixel_m: f64,
    distance_m: f64,
    width_px: u32,
    height_px: u32,
) -> Result<Vec<Camera>, DigitizeError> {
    crate::error::positive("pixel_m", pixel_m)?;
    crate::error::positive("distance_m", distance_m)?;
    let f = distance_m / pixel_m;
    let d = distance_m;
    Ok(vec![
        Camera::pinhole_looking_at(
            Vector3::new(0.0, 0.0, -d),
            Vector3::z(),
            Vector3::x(),
            f,
            width_px,
            height_px,
        )?,
        Camera::pinhole_looking_at(
            Vector3::new(0.0, d, 0.0),
            -Vector3::y(),
            -Vector3::z(),
            f,
            width_px,
            height_px,
        )?,
        Camera::pinhole_looking_at(
            Vector3::new(d, 0.0, 0.0),
            -Vector3::x(),
            -Vector3::z(),
            f,
            width_px,
            height_px,
        )?,
    ])
}

/// The model posed at one instant: world positions of its parts.
#[derive(Debug, Clone)]
pub struct Pose {
    /// Body frame (columns: forward, right, down).
    pub body: Matrix3<f64>,
    /// Body origin in world, m.
    pub origin_m: Vector3<f64>,
    /// Wing axes in world (columns chord, span, normal) and hinge, per side (right, left).
    pub wings: [(Matrix3<f64>, Vector3<f64>); 2],
}

/// Poses the model at the given wing angles with the body origin at `origin_m`.
pub fn pose(model: &ModelInsect, origin_m: Vector3<f64>, angles: [WingAngles; 2]) -> Pose {
    let body = model.body_frame();
    let p = stroke_plane_frame(&body, model.body_to_stroke_plane_rad());
    let wings = std::array::from_fn(|k| {
        let side = Side::BOTH[k];
        let [c, s, n] = wing_axes(side, &angles[k]);
        let w = Matrix3::from_columns(&[p * c, p * s, p * n]);
        let h = model.hinge_body_m;
        let h = origin_m + body * Vector3::new(h[0], side.sign() * h[1], h[2]);
        (w, h)
    });
    Pose {
        body,
        origin_m,
        wings,
    }
}

/// Does the line `o + t d` pass through the ellipsoid?
fn line_hits_ellipsoid(e: &Ellipsoid, pose: &Pose, o: &Vector3<f64>, d: &Vector3<f64>) -> bool {
    let c = pose.origin_m + pose.body * Vector3::from(e.centre_body_m);
    let a = Vector3::from(e.semi_axes_m);
    let ol = (pose.body.transpose() * (o - c)).component_div(&a);
    let dl = (pose.body.transpose() * d).component_div(&a);
    let t = -ol.dot(&dl) / dl.norm_squared();
    (ol + dl * t).norm_squared() <= 1.0
}

/// Does the line pass through the wing (a slab of the planform and optical thickness)?
fn line_hits_wing(
    model: &ModelInsect,
    chord: &ChordTable,
    w: &Matrix3<f64>,
    h: &Vector3<f64>,
    cmax: f64,
    o: &Vector3<f64>,
    d: &Vector3<f64>,
) -> bool {
    let ol = w.transpose() * (o - h);
    let dl = w.transpose() * d;
    let half_t = 0.5 * model.wing_thickness_m;
    let lo = [-0.5 * cmax, 0.0, -half_t];
    let hi = [0.5 * cmax, model.wing_length_m, half_t];
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..3 {
        if dl[k].abs() < 1e-300 {
            if ol[k] < lo[k] || ol[k] > hi[k] {
                return false;
            }
        } else {
            let (a, b) = ((lo[k] - ol[k]) / dl[k], (hi[k] - ol[k]) / dl[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    if t0 > t1 {
        return false;
    }
    // Sample the clipped segment finely enough to resolve the planform edge.
    let len = (t1 - t0) * dl.norm();
    let n = ((len / (0.05 * cmax)).ceil() as usize).clamp(1, 400);
    (0..=n).any(|i| {
        let p = ol + dl * (t0 + (t1 - t0) * i as f64 / n as f64);
        p.x.abs() <= 0.5 * chord.chord_m(p.y / model.wing_length_m)
    })
}

/// Per-pixel coverage (0-1) of the posed model in one camera, as a row-major image.
pub fn coverage(model: &ModelInsect, pose: &Pose, cam: &Camera, supersample: u32) -> Vec<f32> {
    let (w, h) = (cam.width_px as usize, cam.height_px as usize);
    let mut out = vec![0f32; w * h];
    let chord = model.chord_table();
    let cmax = chord.max_m();
    // Screen bounding box of the whole model from a bounding sphere's sample points.
    let body_reach = [model.head, model.thorax, model.abdomen]
        .iter()
        .map(|e| {
            Vector3::from(e.centre_body_m).norm()
                + e.semi_axes_m.iter().fold(0.0f64, |a, b| a.max(*b))
        })
        .fold(0.0, f64::max);
    let wing_reach = Vector3::from(model.hinge_body_m).norm() + model.wing_length_m + cmax;
    let reach = body_reach.max(wing_reach);
    let mut lo = Vector2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Vector2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for i in 0..8 {
        let corner = Vector3::new(
            if i & 1 == 0 { -reach } else { reach },
            if i & 2 == 0 { -reach } else { reach },
            if i & 4 == 0 { -reach } else { reach },
        );
        if let Some(uv) = cam.project(&(pose.origin_m + corner)) {
            lo = lo.inf(&uv);
            hi = hi.sup(&uv);
        }
    }
    let c0 = lo.x.floor().max(0.0) as usize;
    let c1 = (hi.x.ceil().max(0.0) as usize).min(w);
    let r0 = (h as f64 - hi.y).floor().max(0.0) as usize;
    let r1 = ((h as f64 - lo.y).ceil().max(0.0) as usize).min(h);
    let s = supersample.max(1);
    let inv = 1.0 / (s * s) as f32;
    out.par_chunks_mut(w)
        .enumerate()
        .skip(r0)
        .take(r1.saturating_sub(r0))
        .for_each(|(row, line)| {
            for (col, px) in line.iter_mut().enumerate().take(c1).skip(c0) {
                let mut hits = 0u32;
                for sy in 0..s {
                    for sx in 0..s {
                        let uv = Vector2::new(
                            col as f64 + (sx as f64 + 0.5) / s as f64,
                            h as f64 - (row as f64 + (sy as f64 + 0.5) / s as f64),
                        );
                        let ray = cam.ray(&uv);
                        let hit = [&model.head, &model.thorax, &model.abdomen]
                            .iter()
                            .any(|e| line_hits_ellipsoid(e, pose, &ray.origin, &ray.dir))
                            || pose.wings.iter().any(|(wm, hm)| {
                                line_hits_wing(model, &chord, wm, hm, cmax, &ray.origin, &ray.dir)
                            });
                        hits += u32::from(hit);
                    }
                }
                *px = hits as f32 * inv;
            }
        });
    out
}

/// One rendered frame in every camera: grey images and the true wing angles.
#[derive(Debug, Clone)]
pub struct SynthFrame {
    /// Time, s.
    pub t_s: f64,
    /// Grey images (row-major u8), one per camera.
    pub images: Vec<Vec<u8>>,
    /// True angles (right, left).
    pub truth: [WingAngles; 2],
}

/// Renders frame `t_s`: coverage turned into grey levels, occlusion, blur and noise.
pub fn render_frame(
    model: &ModelInsect,
    kin: &Kinematics,
    cams: &[Camera],
    imaging: &Imaging,
    t_s: f64,
    frame: usize,
) -> SynthFrame {
    let truth = [kin.angles(Side::Right, t_s), kin.angles(Side::Left, t_s)];
    let raw = [
        kin.right.at(kin.freq_hz, t_s),
        kin.left.at(kin.freq_hz, t_s),
    ];
    let ps = pose(model, Vector3::zeros(), raw);
    let images = cams
        .iter()
        .enumerate()
        .map(|(ci, cam)| {
            let mut cov = coverage(model, &ps, cam, imaging.supersample);
            if let Some(occ) = imaging.occlusion.filter(|o| o.camera == ci) {
                draw_disc(&mut cov, cam, &occ);
            }
            if imaging.blur_px > 0.0 {
                cov = gaussian_blur(&cov, cam.width_px as usize, imaging.blur_px);
            }
            let mut rng = StdRng::seed_from_u64(imaging.seed ^ ((frame as u64) << 8) ^ ci as u64);
            let noise = Normal::new(0.0, imaging.noise.max(0.0)).ok();
            cov.iter()
                .map(|&c| {
                    let mut g =
                        imaging.background + (imaging.foreground - imaging.background) * c as f64;
                    if let (Some(n), true) = (&noise, imaging.noise > 0.0) {
                        g += n.sample(&mut rng);
                    }
                    g.round().clamp(0.0, 255.0) as u8
                })
                .collect()
        })
        .collect();
    SynthFrame { t_s, images, truth }
}

/// Binary masks (coverage >= 1/2) of the model at the given angles, without imaging effects.
pub fn render_masks(
    model: &ModelInsect,
    kin: &Kinematics,
    cams: &[Camera],
    occlusion: Option<Occlusion>,
    supersample: u32,
    t_s: f64,
) -> Vec<Mask> {
    let raw = [
        kin.right.at(kin.freq_hz, t_s),
        kin.left.at(kin.freq_hz, t_s),
    ];
    let ps = pose(model, Vector3::zeros(), raw);
    cams.iter()
        .enumerate()
        .map(|(ci, cam)| {
            let mut cov = coverage(model, &ps, cam, supersample);
            if let Some(occ) = occlusion.filter(|o| o.camera == ci) {
                draw_disc(&mut cov, cam, &occ);
            }
            Mask::from_fn(cam.width_px, cam.height_px, |i| cov[i] >= 0.5)
        })
        .collect()
}

fn draw_disc(cov: &mut [f32], cam: &Camera, occ: &Occlusion) {
    let Some(c) = cam.project(&Vector3::from(occ.centre_m)) else {
        return;
    };
    let (w, h) = (cam.width_px as usize, cam.height_px as usize);
    for row in 0..h {
        for col in 0..w {
            let p = cam.pixel_centre(col as u32, row as u32);
            if (p - c).norm() <= occ.radius_px {
                cov[row * w + col] = 1.0;
            }
        }
    }
}

/// Separable Gaussian blur of a row-major image (truncated at 3 sigma, edges clamped).
fn gaussian_blur(img: &[f32], w: usize, sigma: f64) -> Vec<f32> {
    let h = img.len() / w;
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let ks: f32 = k.iter().sum();
    let k: Vec<f32> = k.iter().map(|x| x / ks).collect();
    let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
        let mut dst = vec![0f32; src.len()];
        dst.par_chunks_mut(w).enumerate().for_each(|(y, line)| {
            for (x, px) in line.iter_mut().enumerate() {
                let mut acc = 0f32;
                for (j, kv) in k.iter().enumerate() {
                    let o = j as isize - r;
                    let (xx, yy) = if horizontal {
                        ((x as isize + o).clamp(0, w as isize - 1) as usize, y)
                    } else {
                        (x, (y as isize + o).clamp(0, h as isize - 1) as usize)
                    };
                    acc += kv * src[yy * w + xx];
                }
                *px = acc;
            }
        });
        dst
    };
    let tmp = pass(img, true);
    pass(&tmp, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planform out of range is refused with the value named; a valid one keeps the
    /// body-to-wing proportions (thorax semi-axis / R unchanged).
    #[test]
    fn with_planform_checks_and_scales() {
        let t = ModelInsect::drosophila();
        let m = t
            .with_planform("big", 2.0 * t.wing_length_m, 3e-6, 0.5, 0.56)
            .expect("valid");
        assert!(
            (m.thorax.semi_axes_m[0] / m.wing_length_m - t.thorax.semi_axes_m[0] / t.wing_length_m)
                .abs()
                < 1e-15
        );
        for (r1, r2) in [(0.5, 0.45), (0.5, 0.75), (1.2, 1.3), (0.0, 0.1)] {
            assert!(matches!(
                t.with_planform("x", 2e-3, 1e-6, r1, r2),
                Err(DigitizeError::BadParameter { .. })
            ));
        }
        assert!(t.with_planform("x", -1.0, 1e-6, 0.5, 0.56).is_err());
    }

    /// The beta chord integrates to the mean chord (S = c R) and has first and second
    /// area moments r1hat and r2hat (Ellington 1984 definitions).
    #[test]
    fn chord_profile_has_its_moments() {
        let m = ModelInsect::drosophila();
        m.validate().expect("valid model");
        let n = 20000;
        let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
        let table = m.chord_table();
        for i in 0..n {
            let r = (i as f64 + 0.5) / n as f64;
            let c = table.chord_m(r);
            s0 += c;
            s1 += c * r;
            s2 += c * r * r;
        }
        let mean = s0 / n as f64;
        assert!((mean / m.mean_chord_m - 1.0).abs() < 1e-3);
        assert!((s1 / s0 - m.r1_hat).abs() < 1e-3);
        assert!(((s2 / s0).sqrt() - m.r2_hat).abs() < 1e-3);
    }

    /// The model planforms' chords are concave (second differences of the table at most
    /// rounding), so the wing plates are convex, as the rasterized plate score assumes
    /// (`wing_fit::refine`).
    #[test]
    fn model_chords_are_concave() {
        for m in [ModelInsect::drosophila(), ModelInsect::calliphora()] {
            let t = m.chord_table();
            let n = 1000;
            let c: Vec<f64> = (0..=n).map(|i| t.chord_m(i as f64 / n as f64)).collect();
            for i in 1..n {
                let d2 = c[i + 1] - 2.0 * c[i] + c[i - 1];
                assert!(
                    d2 <= 1e-12 * m.mean_chord_m,
                    "{}: convex at {i}: {d2}",
                    m.name
                );
            }
        }
    }

    /// The rendered silhouette of a wing seen face-on in an orthographic view has the
    /// planform's area S = c R to within the edge pixels.
    #[test]
    fn face_on_wing_area_matches_planform() {
        let mut m = ModelInsect::drosophila();
        // shrink the body to nothing so only the wings are seen
        for e in [&mut m.head, &mut m.thorax, &mut m.abdomen] {
            e.centre_body_m = [0.0; 3];
            e.semi_axes_m = [1e-12; 3];
        }
        m.body_angle_rad = 0.0;
        let pix = 10e-6;
        let cam =
            Camera::orthographic(Vector3::x(), Vector3::y(), pix, 800, 800).expect("valid camera");
        let ps = pose(&m, Vector3::zeros(), [WingAngles::default(); 2]);
        let cov = coverage(&m, &ps, &cam, 4);
        let area = cov.iter().map(|&c| c as f64).sum::<f64>() * pix * pix;
        let s = 2.0 * m.mean_chord_m * m.wing_length_m;
        // perimeter ~ 2 (R + c) per wing; each edge pixel contributes at most one pixel of
        // coverage error, and sub-sampling 4x4 brings that to ~1/8 pixel on average.
        let tol = 2.0 * 2.0 * (m.wing_length_m + m.max_chord_m()) * pix * 0.25;
        assert!(
            (area - s).abs() < tol,
            "area {area:e} vs {s:e} (tol {tol:e})"
        );
    }
}
