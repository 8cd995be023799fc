//! Voxel carving of the visual hull (Faruque 2011 sec 2.3.2; Laurentini 1994 for the hull).
//!
//! A voxel is kept when its centre projects onto the silhouette in every camera. The search
//! volume is a cube around a given centre (the previous frame's centroid), carved
//! hierarchically: cubes of 2^k voxels are tested against each silhouette's summed-area
//! table over the bounding rectangle of their projected corners; a cube that sees no
//! silhouette pixel in some camera is dropped whole, one whose rectangles are all silhouette
//! is kept whole, and only the rest is split. Time and memory therefore scale with the
//! hull's surface inside the search volume, never with the capture volume.

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::DigitizeError;
use crate::camera::Camera;
use crate::silhouette::{Integral, Mask};

/// Carving settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CarveParams {
    /// Voxel edge, m.
    pub voxel_m: f64,
    /// Half the edge of the cubic search volume, m.
    pub half_extent_m: f64,
}

impl CarveParams {
    /// Checks both lengths are positive and the grid is not absurdly fine.
    pub fn validate(&self) -> Result<(), DigitizeError> {
        crate::error::positive("voxel_m", self.voxel_m)?;
        crate::error::positive("half_extent_m", self.half_extent_m)?;
        let n = 2.0 * self.half_extent_m / self.voxel_m;
        if n > 4096.0 {
            return Err(DigitizeError::BadParameter {
                name: "half_extent_m / voxel_m",
                value: n / 2.0,
                allowed: "<= 2048 voxels per half-extent",
            });
        }
        Ok(())
    }
}

/// The carved hull: integer voxel indices on a grid.
#[derive(Debug, Clone)]
pub struct Hull {
    /// World position of the corner of voxel (0, 0, 0), m.
    pub origin_m: Vector3<f64>,
    /// Voxel edge, m.
    pub voxel_m: f64,
    /// Occupied voxels.
    pub voxels: Vec<[i32; 3]>,
}

impl Hull {
    /// World centre of a voxel.
    pub fn centre(&self, v: &[i32; 3]) -> Vector3<f64> {
        self.origin_m
            + Vector3::new(v[0] as f64 + 0.5, v[1] as f64 + 0.5, v[2] as f64 + 0.5) * self.voxel_m
    }

    /// Volume, m^3.
    pub fn volume_m3(&self) -> f64 {
        self.voxels.len() as f64 * self.voxel_m.powi(3)
    }
}

/// Levels of the octree below a top cell (top cells are 2^LEVELS voxels on a side).
const LEVELS: u32 = 4;

struct View<'a> {
    cam: &'a Camera,
    mask: &'a Mask,
    sat: Integral,
}

/// Result of testing a cube against one view.
#[derive(PartialEq)]
enum Seen {
    Empty,
    Full,
    Partial,
}

fn test_cube(v: &View, lo: &Vector3<f64>, size: f64) -> Seen {
    let (mut umin, mut umax, mut vmin, mut vmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for i in 0..8 {
        let c = lo
            + Vector3::new(
                if i & 1 == 0 { 0.0 } else { size },
                if i & 2 == 0 { 0.0 } else { size },
                if i & 4 == 0 { 0.0 } else { size },
            );
        let Some(uv) = v.cam.project(&c) else {
            return Seen::Partial;
        };
        umin = umin.min(uv.x);
        umax = umax.max(uv.x);
        vmin = vmin.min(uv.y);
        vmax = vmax.max(uv.y);
    }
    let h = v.cam.height_px as f64;
    let (c0, c1) = (umin.floor() as i64, umax.ceil() as i64);
    let (r0, r1) = ((h - vmax).floor() as i64, (h - vmin).ceil() as i64);
    let n = v.sat.count(c0, c1, r0, r1);
    if n == 0 {
        return Seen::Empty;
    }
    let inside = c0 >= 0 && r0 >= 0 && c1 <= v.sat.width() as i64 && r1 <= v.sat.height() as i64;
    if inside && n as i64 == (c1 - c0) * (r1 - r0) {
        Seen::Full
    } else {
        Seen::Partial
    }
}

fn voxel_in_all(views: &[View], centre: &Vector3<f64>) -> bool {
    views.iter().all(|v| {
        v.cam
            .project(centre)
            .and_then(|uv| v.cam.pixel_index(&uv))
            .is_some_and(|(c, r)| v.mask.get(c as i64, r as i64))
    })
}

fn carve_cube(
    views: &[View],
    origin: &Vector3<f64>,
    h: f64,
    idx: [i32; 3],
    level: u32,
    out: &mut Vec<[i32; 3]>,
) {
    let n = 1i32 << level;
    let lo = origin + Vector3::new(idx[0] as f64, idx[1] as f64, idx[2] as f64) * h;
    if level == 0 {
        if voxel_in_all(views, &(lo + Vector3::repeat(0.5 * h))) {
            out.push(idx);
        }
        return;
    }
    let mut all_full = true;
    for v in views {
        match test_cube(v, &lo, n as f64 * h) {
            Seen::Empty => return,
            Seen::Partial => all_full = false,
            Seen::Full => {}
        }
    }
    if all_full {
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    out.push([idx[0] + i, idx[1] + j, idx[2] + k]);
                }
            }
        }
        return;
    }
    let m = n / 2;
    for c in 0..8 {
        let child = [
            idx[0] + if c & 1 == 0 { 0 } else { m },
            idx[1] + if c & 2 == 0 { 0 } else { m },
            idx[2] + if c & 4 == 0 { 0 } else { m },
        ];
        carve_cube(views, origin, h, child, level - 1, out);
    }
}

/// Carves the visual hull of `masks` (one per camera, same order) in the cube of half-edge
/// `params.half_extent_m` around `centre_m`.
pub fn carve(
    cams: &[Camera],
    masks: &[Mask],
    centre_m: &Vector3<f64>,
    params: &CarveParams,
) -> Result<Hull, DigitizeError> {
    params.validate()?;
    if cams.len() != masks.len() || cams.len() < 2 {
        return Err(DigitizeError::Views(format!(
            "{} cameras and {} masks; need the same number, at least 2",
            cams.len(),
            masks.len()
        )));
    }
    for (i, (c, m)) in cams.iter().zip(masks).enumerate() {
        if c.width_px != m.width || c.height_px != m.height {
            return Err(DigitizeError::Views(format!(
                "camera {i} is {}x{} but its mask is {}x{}",
                c.width_px, c.height_px, m.width, m.height
            )));
        }
    }
    let views: Vec<View> = cams
        .iter()
        .zip(masks)
        .map(|(cam, mask)| View {
            cam,
            mask,
            sat: Integral::new(mask),
        })
        .collect();
    let h = params.voxel_m;
    let top = 1i32 << LEVELS;
    let ntop = ((2.0 * params.half_extent_m / h) / top as f64)
        .ceil()
        .max(1.0) as i32;
    let origin = centre_m - Vector3::repeat(0.5 * (ntop * top) as f64 * h);
    let tops: Vec<[i32; 3]> = (0..ntop)
        .flat_map(|i| {
            (0..ntop).flat_map(move |j| (0..ntop).map(move |k| [i * top, j * top, k * top]))
        })
        .collect();
    let voxels: Vec<[i32; 3]> = tops
        .par_iter()
        .flat_map_iter(|t| {
            let mut out = Vec::new();
            carve_cube(&views, &origin, h, *t, LEVELS, &mut out);
            out
        })
        .collect();
    Ok(Hull {
        origin_m: origin,
        voxel_m: h,
        voxels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;

    /// Three orthographic views of a sphere: the visual hull is the intersection of three
    /// cylinders of radius r (the Steinmetz solid), of volume 8 (2 - sqrt 2) r^3.
    /// Voxelisation error is about the surface area times half a voxel times a small factor;
    /// with r = 40 voxels the relative error is below 2 %. The hierarchical carve must also
    /// give exactly the same voxels as testing every voxel individually.
    #[test]
    fn steinmetz_volume_and_octree_equals_brute_force() {
        let pix = 1e-5;
        let r = 40.0 * pix;
        let (w, h) = (200u32, 200u32);
        let cams = vec![
            Camera::orthographic(Vector3::x(), Vector3::y(), pix, w, h).expect("camera"),
            Camera::orthographic(Vector3::y(), Vector3::z(), pix, w, h).expect("camera"),
            Camera::orthographic(Vector3::z(), Vector3::x(), pix, w, h).expect("camera"),
        ];
        let masks: Vec<Mask> = cams
            .iter()
            .map(|c| {
                Mask::from_fn(w, h, |i| {
                    let p = c.pixel_centre((i % w as usize) as u32, (i / w as usize) as u32);
                    let d = (p - nalgebra::Vector2::new(w as f64 / 2.0, h as f64 / 2.0)) * pix;
                    d.norm() <= r
                })
            })
            .collect();
        let params = CarveParams {
            voxel_m: pix,
            half_extent_m: 1.3 * r,
        };
        let hull = carve(&cams, &masks, &Vector3::zeros(), &params).expect("carve");
        let exact = 8.0 * (2.0 - 2f64.sqrt()) * r.powi(3);
        let rel = hull.volume_m3() / exact - 1.0;
        assert!(rel.abs() < 0.02, "volume error {rel}");

        let views: Vec<View> = cams
            .iter()
            .zip(&masks)
            .map(|(cam, mask)| View {
                cam,
                mask,
                sat: Integral::new(mask),
            })
            .collect();
        let n = (hull.voxels.iter().flatten().copied().max().unwrap_or(0) + 40) as i32;
        let mut brute = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let v = [i, j, k];
                    if voxel_in_all(&views, &hull.centre(&v)) {
                        brute.push(v);
                    }
                }
            }
        }
        let mut got = hull.voxels.clone();
        got.sort();
        brute.sort();
        assert_eq!(got, brute);
    }
}
