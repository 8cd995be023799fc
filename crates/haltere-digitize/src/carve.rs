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

use crate::camera::Camera;
use crate::silhouette::{Integral, Mask};
use crate::{DigitizeError, floor_i64};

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
const LEVELS: u32 = 6;

/// One camera prepared for a grid: since projection is linear in homogeneous coordinates,
/// the image of grid point (i, j, k) is `ax[i] + ay[j] + az[k]` (each the product of one
/// column of the camera's 3x4 matrix with that coordinate, the last column folded into
/// `ax`), for cube corners and voxel centres alike. Three additions and a division per
/// point instead of a general projection, for pinhole and orthographic cameras alike.
struct View<'a> {
    mask: &'a Mask,
    sat: &'a Integral,
    /// Homogeneous image terms of grid-plane coordinates (index t at t h from the origin).
    corner: [Vec<Vector3<f64>>; 3],
    /// The same at voxel centres ((t + 0.5) h).
    centre: [Vec<Vector3<f64>>; 3],
    width: f64,
    height: f64,
}

impl<'a> View<'a> {
    fn new(
        cam: &Camera,
        mask: &'a Mask,
        sat: &'a Integral,
        origin: &Vector3<f64>,
        h: f64,
        n: i32,
    ) -> Self {
        let p = cam.homogeneous();
        let terms = |off: f64| -> [Vec<Vector3<f64>>; 3] {
            std::array::from_fn(|a| {
                (0..=n)
                    .map(|t| {
                        let c = p.column(a) * (origin[a] + (t as f64 + off) * h);
                        if a == 0 { c + p.column(3) } else { c }
                    })
                    .collect()
            })
        };
        Self {
            mask,
            sat,
            corner: terms(0.0),
            centre: terms(0.5),
            width: cam.width_px as f64,
            height: cam.height_px as f64,
        }
    }

    /// Pixel coordinates (u, image row) of a homogeneous image point; `None` in the focal
    /// plane (as [`Camera::project`]).
    fn image(hw: &Vector3<f64>, height: f64) -> Option<(f64, f64)> {
        if hw.z.abs() < 1e-300 {
            return None;
        }
        Some((hw.x / hw.z, height - hw.y / hw.z))
    }
}

/// Result of testing a cube against one view.
#[derive(PartialEq)]
enum Seen {
    Empty,
    Full,
    Partial,
}

fn test_cube(v: &View, idx: [i32; 3], n: i32) -> Seen {
    let (mut umin, mut umax, mut rmin, mut rmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let [i, j, k] = idx.map(|t| t as usize);
    let n = n as usize;
    for c in 0..8 {
        let hw = v.corner[0][if c & 1 == 0 { i } else { i + n }]
            + v.corner[1][if c & 2 == 0 { j } else { j + n }]
            + v.corner[2][if c & 4 == 0 { k } else { k + n }];
        let Some((u, r)) = View::image(&hw, v.height) else {
            return Seen::Partial;
        };
        umin = umin.min(u);
        umax = umax.max(u);
        rmin = rmin.min(r);
        rmax = rmax.max(r);
    }
    let (c0, c1) = (floor_i64(umin), -floor_i64(-umax));
    let (r0, r1) = (floor_i64(rmin), -floor_i64(-rmax));
    let cnt = v.sat.count(c0, c1, r0, r1);
    if cnt == 0 {
        return Seen::Empty;
    }
    let inside = c0 >= 0 && r0 >= 0 && c1 <= v.sat.width() as i64 && r1 <= v.sat.height() as i64;
    if inside && cnt as i64 == (c1 - c0) * (r1 - r0) {
        Seen::Full
    } else {
        Seen::Partial
    }
}

/// Is the centre of voxel `idx` on the silhouette in every view?
fn voxel_in_all(views: &[View], idx: [i32; 3]) -> bool {
    let [i, j, k] = idx.map(|t| t as usize);
    views.iter().all(|v| {
        let hw = v.centre[0][i] + v.centre[1][j] + v.centre[2][k];
        // floor(x) in [0, n) exactly when x is; truncation is the floor there
        View::image(&hw, v.height).is_some_and(|(u, r)| {
            u >= 0.0
                && r >= 0.0
                && u < v.width
                && r < v.height
                && v.mask.data[r as usize * v.mask.width as usize + u as usize]
        })
    })
}

fn carve_cube(views: &[View], idx: [i32; 3], level: u32, out: &mut Vec<[i32; 3]>) {
    let n = 1i32 << level;
    if level == 0 {
        if voxel_in_all(views, idx) {
            out.push(idx);
        }
        return;
    }
    let mut all_full = true;
    for v in views {
        match test_cube(v, idx, n) {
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
        carve_cube(views, child, level - 1, out);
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
    let sats: Vec<Integral> = masks.iter().map(Integral::new).collect();
    carve_with_tables(cams, masks, &sats, centre_m, params)
}

/// [`carve`] given each mask's summed-area table (`sats[i]` of `masks[i]`), for callers
/// that use the tables again.
pub fn carve_with_tables(
    cams: &[Camera],
    masks: &[Mask],
    sats: &[Integral],
    centre_m: &Vector3<f64>,
    params: &CarveParams,
) -> Result<Hull, DigitizeError> {
    params.validate()?;
    if cams.len() != masks.len() || cams.len() < 2 || sats.len() != masks.len() {
        return Err(DigitizeError::Views(format!(
            "{} cameras, {} masks and {} tables; need the same number, at least 2",
            cams.len(),
            masks.len(),
            sats.len()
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
    let h = params.voxel_m;
    let top = 1i32 << LEVELS;
    let ntop = ((2.0 * params.half_extent_m / h) / top as f64)
        .ceil()
        .max(1.0) as i32;
    let origin = centre_m - Vector3::repeat(0.5 * (ntop * top) as f64 * h);
    let views: Vec<View> = cams
        .iter()
        .zip(masks)
        .zip(sats)
        .map(|((cam, mask), sat)| View::new(cam, mask, sat, &origin, h, ntop * top))
        .collect();
    let tops: Vec<[i32; 3]> = (0..ntop)
        .flat_map(|i| {
            (0..ntop).flat_map(move |j| (0..ntop).map(move |k| [i * top, j * top, k * top]))
        })
        .collect();
    let voxels: Vec<[i32; 3]> = tops
        .par_iter()
        .flat_map_iter(|t| {
            let mut out = Vec::new();
            carve_cube(&views, *t, LEVELS, &mut out);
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

    /// Every voxel of the grid tested one by one through the general projection
    /// ([`Camera::project`], [`Camera::pixel_index`], [`Mask::get`]): the reference the
    /// hierarchical carve with its precomputed projection terms must reproduce exactly.
    fn brute_force(cams: &[Camera], masks: &[Mask], hull: &Hull, n: i32) -> Vec<[i32; 3]> {
        let mut out = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let v = [i, j, k];
                    let x = hull.centre(&v);
                    if cams.iter().zip(masks).all(|(c, m)| {
                        c.project(&x)
                            .and_then(|uv| c.pixel_index(&uv))
                            .is_some_and(|(col, row)| m.get(col as i64, row as i64))
                    }) {
                        out.push(v);
                    }
                }
            }
        }
        out
    }

    fn disc_masks(cams: &[Camera], centre_px: f64, r_px: f64) -> Vec<Mask> {
        cams.iter()
            .map(|c| {
                let w = c.width_px;
                Mask::from_fn(w, c.height_px, |i| {
                    let p = c.pixel_centre((i % w as usize) as u32, (i / w as usize) as u32);
                    (p - nalgebra::Vector2::new(centre_px, centre_px)).norm() <= r_px
                })
            })
            .collect()
    }

    fn sorted(mut v: Vec<[i32; 3]>) -> Vec<[i32; 3]> {
        v.sort();
        v
    }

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
        let masks = disc_masks(&cams, 100.0, 40.0);
        let params = CarveParams {
            voxel_m: pix,
            half_extent_m: 1.3 * r,
        };
        let hull = carve(&cams, &masks, &Vector3::zeros(), &params).expect("carve");
        let exact = 8.0 * (2.0 - 2f64.sqrt()) * r.powi(3);
        let rel = hull.volume_m3() / exact - 1.0;
        assert!(rel.abs() < 0.02, "volume error {rel}");
        let n = hull.voxels.iter().flatten().copied().max().unwrap_or(0) + 40;
        assert_eq!(
            sorted(hull.voxels.clone()),
            sorted(brute_force(&cams, &masks, &hull, n))
        );
    }

    /// Pinhole cameras, oblique to the grid and at different distances (the general
    /// projective case): the hierarchical carve equals the voxel-by-voxel test.
    #[test]
    fn pinhole_octree_equals_brute_force() {
        let (w, h) = (160u32, 160u32);
        let cams = vec![
            Camera::pinhole_looking_at(
                Vector3::new(0.0, 0.0, -0.05),
                Vector3::z(),
                Vector3::x(),
                4000.0,
                w,
                h,
            )
            .expect("camera"),
            Camera::pinhole_looking_at(
                Vector3::new(0.02, 0.04, 0.01),
                Vector3::new(-0.02, -0.04, -0.01),
                Vector3::z(),
                5000.0,
                w,
                h,
            )
            .expect("camera"),
            Camera::pinhole_looking_at(
                Vector3::new(0.06, 0.0, 0.0),
                -Vector3::x(),
                -Vector3::z(),
                6000.0,
                w,
                h,
            )
            .expect("camera"),
        ];
        let masks = disc_masks(&cams, 80.0, 30.0);
        let params = CarveParams {
            voxel_m: 2.5e-5,
            half_extent_m: 0.5e-3,
        };
        let hull = carve(&cams, &masks, &Vector3::zeros(), &params).expect("carve");
        assert!(hull.voxels.len() > 1000, "{} voxels", hull.voxels.len());
        let n = hull.voxels.iter().flatten().copied().max().unwrap_or(0) + 8;
        assert_eq!(
            sorted(hull.voxels.clone()),
            sorted(brute_force(&cams, &masks, &hull, n))
        );
    }
}
