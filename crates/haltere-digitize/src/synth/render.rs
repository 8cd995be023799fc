//! Rendering silhouettes: posing the model, ray tests against its parts, anti-aliased
//! coverage, masks, blur.

use nalgebra::{Matrix3, Vector2, Vector3};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

use super::*;
use crate::angles::{Side, WingAngles, stroke_plane_frame, wing_axes};
use crate::camera::Camera;
use crate::silhouette::Mask;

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
pub(super) fn line_hits_ellipsoid(
    e: &Ellipsoid,
    pose: &Pose,
    o: &Vector3<f64>,
    d: &Vector3<f64>,
) -> bool {
    let to_local = (pose.body * e.axes()).transpose();
    let c = pose.origin_m + pose.body * Vector3::from(e.centre_body_m);
    let a = Vector3::from(e.semi_axes_m);
    let ol = (to_local * (o - c)).component_div(&a);
    let dl = (to_local * d).component_div(&a);
    let t = -ol.dot(&dl) / dl.norm_squared();
    (ol + dl * t).norm_squared() <= 1.0
}

/// Does the line pass through the wing (a slab of the planform and optical thickness)?
pub(super) fn line_hits_wing(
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

pub(super) fn draw_disc(cov: &mut [f32], cam: &Camera, occ: &Occlusion) {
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
pub(super) fn gaussian_blur(img: &[f32], w: usize, sigma: f64) -> Vec<f32> {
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
