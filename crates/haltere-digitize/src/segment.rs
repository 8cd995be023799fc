//! Grouping hull voxels into body and two wings (Faruque 2011 sec 2.3.2-2.3.3).
//!
//! The body is what survives morphological erosion (wings are a few voxels thick, the body
//! many): the largest connected part of the eroded hull, dilated back inside the hull. The
//! spherical body-exclusion rule (sec 2.3.3, Fig 2.7) then removes every voxel within a radius
//! of the body centroid from the wing candidates, and the candidates are split into right
//! and left wings by iterative distance minimisation (two-means), seeded on either side of
//! the body or from the previous frame's wing centroids, so left/right identity is kept.
//! Body centroid and long axis come from a principal component analysis of the body voxels.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use crate::DigitizeError;
use crate::carve::Hull;

/// Segmentation settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegmentParams {
    /// Erosion passes (6-neighbour) that remove the wings but not the body.
    pub erosion_voxels: usize,
    /// Radius of the spherical body exclusion around the body centroid, m.
    pub body_exclusion_radius_m: f64,
    /// Fewest voxels a wing group may have.
    pub min_wing_voxels: usize,
    /// World direction the insect roughly faces (fixes the sign of the long axis).
    pub forward_hint: [f64; 3],
    /// World direction roughly to the insect's right (seeds the wing split).
    pub right_hint: [f64; 3],
    /// Seed distance of the wing groups from the body centroid, m.
    pub wing_seed_distance_m: f64,
    /// Half-length of the capsule that holds the body, m.
    pub body_half_length_m: f64,
    /// Radius of that capsule, m.
    pub body_radius_m: f64,
}

/// Body and wing groups of one frame.
#[derive(Debug, Clone)]
pub struct Segmentation {
    /// Body voxel centres, m.
    pub body: Vec<Vector3<f64>>,
    /// Wing voxel centres (right, left), m.
    pub wings: [Vec<Vector3<f64>>; 2],
    /// Body centroid, m.
    pub body_centroid_m: Vector3<f64>,
    /// Body frame (columns forward, right, down).
    pub body_frame: Matrix3<f64>,
    /// Elongation of the body group, largest over middle principal variance: high when
    /// the group is the body alone.
    pub body_elongation: f64,
}

/// Dense occupancy over the hull's bounding box.
struct Grid {
    lo: [i32; 3],
    dim: [usize; 3],
    bits: Vec<bool>,
}

impl Grid {
    fn new(voxels: &[[i32; 3]], pad: i32) -> Self {
        let mut lo = [i32::MAX; 3];
        let mut hi = [i32::MIN; 3];
        for v in voxels {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k] - pad);
                hi[k] = hi[k].max(v[k] + pad);
            }
        }
        let dim = std::array::from_fn(|k| (hi[k] - lo[k] + 1).max(0) as usize);
        let mut g = Self {
            lo,
            dim,
            bits: vec![false; dim[0] * dim[1] * dim[2]],
        };
        for v in voxels {
            let i = g.index(v).expect("voxel inside its own bounding box");
            g.bits[i] = true;
        }
        g
    }
    fn index(&self, v: &[i32; 3]) -> Option<usize> {
        let mut i = 0usize;
        for ((x, lo), dim) in v.iter().zip(&self.lo).zip(&self.dim) {
            let d = x - lo;
            if d < 0 || d as usize >= *dim {
                return None;
            }
            i = i * dim + d as usize;
        }
        Some(i)
    }
    fn get(&self, v: &[i32; 3]) -> bool {
        self.index(v).is_some_and(|i| self.bits[i])
    }
}

const N6: [[i32; 3]; 6] = [
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
];

fn add(a: &[i32; 3], b: &[i32; 3]) -> [i32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Voxels of `set` all of whose 6-neighbours are in `grid`.
fn erode(set: &[[i32; 3]], grid: &Grid) -> Vec<[i32; 3]> {
    set.iter()
        .filter(|v| N6.iter().all(|d| grid.get(&add(v, d))))
        .copied()
        .collect()
}

/// Largest 6-connected component.
fn largest_component(set: &[[i32; 3]]) -> Vec<[i32; 3]> {
    if set.is_empty() {
        return Vec::new();
    }
    let grid = Grid::new(set, 0);
    let mut seen = vec![false; grid.bits.len()];
    let mut best: Vec<[i32; 3]> = Vec::new();
    for v in set {
        let i = grid.index(v).expect("in grid");
        if seen[i] {
            continue;
        }
        seen[i] = true;
        let mut comp = vec![*v];
        let mut k = 0;
        while k < comp.len() {
            let c = comp[k];
            k += 1;
            for d in &N6 {
                let n = add(&c, d);
                if let Some(j) = grid.index(&n) {
                    if grid.bits[j] && !seen[j] {
                        seen[j] = true;
                        comp.push(n);
                    }
                }
            }
        }
        if comp.len() > best.len() {
            best = comp;
        }
    }
    best
}

/// Fraction of the inscribed body capsule (radius 0.8 of the body radius) that the hull
/// fills, for a capsule centred at `g` along `d`, sampled every two voxels.
fn capsule_fill(
    hull: &Hull,
    grid: &Grid,
    p: &SegmentParams,
    g: &Vector3<f64>,
    d: &Vector3<f64>,
) -> f64 {
    let h = hull.voxel_m;
    let step = 2.0 * h;
    let rho = 0.8 * p.body_radius_m / 1.15;
    let e1 = d
        .cross(&if d.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let e2 = d.cross(&e1);
    let (mut n, mut hit) = (0usize, 0usize);
    let nt = (p.body_half_length_m / step).ceil() as i32;
    let nr = (rho / step).ceil() as i32;
    for it in -nt..=nt {
        for ia in -nr..=nr {
            for ib in -nr..=nr {
                let (a, b) = (ia as f64 * step, ib as f64 * step);
                if a * a + b * b > rho * rho {
                    continue;
                }
                let x = g + d * (it as f64 * step) + e1 * a + e2 * b;
                let v = (x - hull.origin_m) / h;
                let idx = [v.x.floor() as i32, v.y.floor() as i32, v.z.floor() as i32];
                n += 1;
                hit += usize::from(grid.get(&idx));
            }
        }
    }
    hit as f64 / n.max(1) as f64
}

/// Body pose as the capsule (the model's body length and girth) the hull fills best:
/// a search over directions on a hemisphere (or around `prior_axis`), then coordinate
/// descent on direction and centre. A model-based replacement for principal axes, which
/// the wings' hulls bias near stroke reversal.
fn fit_body_capsule(
    hull: &Hull,
    grid: &Grid,
    p: &SegmentParams,
    start: Vector3<f64>,
    prior_axis: Option<Vector3<f64>>,
    fwd_hint: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let score = |g: &Vector3<f64>, d: &Vector3<f64>| capsule_fill(hull, grid, p, g, d);
    let mut g = start;
    let mut best_d = match prior_axis {
        Some(a) => a.normalize(),
        None => {
            // Fibonacci hemisphere of 300 directions
            let n = 600;
            let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
            let mut best = (f64::MIN, Vector3::x());
            for i in 0..n {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let d = Vector3::new(
                    r * (golden * i as f64).cos(),
                    r * (golden * i as f64).sin(),
                    z,
                );
                if d.dot(fwd_hint) < 0.0 {
                    continue;
                }
                let s = score(&g, &d);
                if s > best.0 {
                    best = (s, d);
                }
            }
            best.1
        }
    };
    let mut best = score(&g, &best_d);
    let h = hull.voxel_m;
    for &(ang, mv) in &[
        (0.06, 4.0 * h),
        (0.03, 2.0 * h),
        (0.015, h),
        (0.0075, 0.5 * h),
    ] {
        for _ in 0..6 {
            let mut improved = false;
            let e1 = best_d
                .cross(&if best_d.x.abs() < 0.9 {
                    Vector3::x()
                } else {
                    Vector3::y()
                })
                .normalize();
            let e2 = best_d.cross(&e1);
            if prior_axis.is_none() {
                for e in [e1, -e1, e2, -e2] {
                    let d = (best_d + e * ang).normalize();
                    let s = score(&g, &d);
                    if s > best {
                        best = s;
                        best_d = d;
                        improved = true;
                    }
                }
            }
            for e in [
                Vector3::x(),
                -Vector3::x(),
                Vector3::y(),
                -Vector3::y(),
                Vector3::z(),
                -Vector3::z(),
                best_d,
                -best_d,
            ] {
                let gg = g + e * mv;
                let s = score(&gg, &best_d);
                if s > best {
                    best = s;
                    g = gg;
                    improved = true;
                }
            }
            if !improved {
                break;
            }
        }
    }
    if best_d.dot(fwd_hint) < 0.0 {
        best_d = -best_d;
    }
    (g, best_d)
}

/// Mean and covariance of points.
pub fn mean_cov(p: &[Vector3<f64>]) -> (Vector3<f64>, Matrix3<f64>) {
    let n = p.len().max(1) as f64;
    let m = p.iter().sum::<Vector3<f64>>() / n;
    let c = p
        .iter()
        .map(|x| (x - m) * (x - m).transpose())
        .sum::<Matrix3<f64>>()
        / n;
    (m, c)
}

/// Eigenvectors of a symmetric 3x3 matrix sorted by decreasing eigenvalue.
pub fn principal_axes(c: &Matrix3<f64>) -> ([Vector3<f64>; 3], [f64; 3]) {
    let e = SymmetricEigen::new(*c);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
    (
        idx.map(|i| e.eigenvectors.column(i).into()),
        idx.map(|i| e.eigenvalues[i]),
    )
}

/// Splits the hull of frame `frame` into body and wings. `prior_wings` are the previous
/// frame's wing centroids (right, left), if any.
///
/// `prior_axis`, the body long axis expected from neighbouring frames, fixes the capsule's
/// direction: near stroke reversal the wings' hulls can outweigh the body, and a body cannot
/// turn appreciably within a frame (1/7002 s), so the axis is then taken from the prior and
/// only the centroid is refined.
pub fn segment(
    hull: &Hull,
    p: &SegmentParams,
    prior_wings: Option<[Vector3<f64>; 2]>,
    prior_axis: Option<Vector3<f64>>,
    frame: usize,
) -> Result<Segmentation, DigitizeError> {
    let fail = |reason: String| DigitizeError::Frame { frame, reason };
    if hull.voxels.is_empty() {
        return Err(fail("the visual hull is empty".into()));
    }
    let grid = Grid::new(&hull.voxels, 1);
    let mut core = hull.voxels.clone();
    let mut g = grid;
    for _ in 0..p.erosion_voxels {
        core = erode(&core, &g);
        if core.is_empty() {
            return Err(fail(format!(
                "nothing survives {} erosion passes: no body found",
                p.erosion_voxels
            )));
        }
        g = Grid::new(&core, 1);
    }
    let core = largest_component(&core);
    // Dilate back by erosion + 1 passes, inside the hull.
    let hull_grid = Grid::new(&hull.voxels, 1);
    let mut body_grid = Grid {
        lo: hull_grid.lo,
        dim: hull_grid.dim,
        bits: vec![false; hull_grid.bits.len()],
    };
    let mut front = core.clone();
    for v in &core {
        let i = body_grid.index(v).expect("core inside hull box");
        body_grid.bits[i] = true;
    }
    for _ in 0..=p.erosion_voxels {
        let mut next = Vec::new();
        for v in &front {
            for d in &N6 {
                let n = add(v, d);
                if let Some(j) = body_grid.index(&n) {
                    if hull_grid.bits[j] && !body_grid.bits[j] {
                        body_grid.bits[j] = true;
                        next.push(n);
                    }
                }
            }
        }
        front = next;
    }
    let body: Vec<Vector3<f64>> = hull
        .voxels
        .iter()
        .filter(|v| body_grid.get(v))
        .map(|v| hull.centre(v))
        .collect();
    let fwd_hint = Vector3::from(p.forward_hint);
    let all: Vec<Vector3<f64>> = hull.voxels.iter().map(|v| hull.centre(v)).collect();
    let (core_centre, _) = mean_cov(&body);
    let (g0, fwd) = fit_body_capsule(hull, &hull_grid, p, core_centre, prior_axis, &fwd_hint);
    let in_body: Vec<bool> = all
        .iter()
        .map(|x| {
            let d = x - g0;
            let t = d
                .dot(&fwd)
                .clamp(-p.body_half_length_m, p.body_half_length_m);
            (d - fwd * t).norm() <= p.body_radius_m
        })
        .collect();
    let body: Vec<Vector3<f64>> = all
        .iter()
        .zip(&in_body)
        .filter(|(_, f)| **f)
        .map(|(x, _)| *x)
        .collect();
    if body.len() < 4 {
        return Err(fail("the body capsule holds no voxels".into()));
    }
    let (_, cov) = mean_cov(&body);
    let (_, lam) = principal_axes(&cov);
    let body_elongation = lam[0] / lam[1].max(f64::MIN_POSITIVE);
    let rest: Vec<Vector3<f64>> = all
        .iter()
        .zip(&in_body)
        .filter(|(_, f)| !**f)
        .map(|(x, _)| *x)
        .collect();
    let right_hint = Vector3::from(p.right_hint);
    let r0 = right_hint - fwd * fwd.dot(&right_hint);
    if r0.norm() < 1e-9 {
        return Err(fail("right_hint is parallel to the body axis".into()));
    }
    let r0 = r0.normalize();
    let cand: Vec<Vector3<f64>> = rest
        .into_iter()
        .filter(|x| (x - g0).norm() > p.body_exclusion_radius_m)
        .collect();
    // Two-means, seeded from the previous frame or either side of the body.
    let mut cent = prior_wings.unwrap_or([
        g0 + r0 * p.wing_seed_distance_m,
        g0 - r0 * p.wing_seed_distance_m,
    ]);
    let mut assign = vec![0usize; cand.len()];
    for _ in 0..20 {
        let mut changed = false;
        for (a, x) in assign.iter_mut().zip(&cand) {
            let k = usize::from((x - cent[1]).norm_squared() < (x - cent[0]).norm_squared());
            changed |= *a != k;
            *a = k;
        }
        let mut sum = [Vector3::zeros(); 2];
        let mut n = [0usize; 2];
        for (a, x) in assign.iter().zip(&cand) {
            sum[*a] += x;
            n[*a] += 1;
        }
        for k in 0..2 {
            if n[k] > 0 {
                cent[k] = sum[k] / n[k] as f64;
            }
        }
        if !changed {
            break;
        }
    }
    let mut wings = [Vec::new(), Vec::new()];
    for (a, x) in assign.iter().zip(cand) {
        wings[*a].push(x);
    }
    for (k, w) in wings.iter().enumerate() {
        if w.len() < p.min_wing_voxels {
            return Err(fail(format!(
                "{} wing group has {} voxels (< {})",
                ["right", "left"][k],
                w.len(),
                p.min_wing_voxels
            )));
        }
    }
    // Keep identity: the right group must lie on the right.
    if (cent[0] - cent[1]).dot(&r0) < 0.0 {
        wings.swap(0, 1);
        cent.swap(0, 1);
    }
    let lat = cent[0] - cent[1];
    let lat = lat - fwd * fwd.dot(&lat);
    let right = if lat.norm() > 1e-12 {
        lat.normalize()
    } else {
        r0
    };
    let down = fwd.cross(&right);
    Ok(Segmentation {
        body,
        wings,
        body_centroid_m: g0,
        body_frame: Matrix3::from_columns(&[fwd, right, down]),
        body_elongation,
    })
}
