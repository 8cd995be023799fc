//! Body pose from the silhouettes themselves: the body template (head, thorax and abdomen
//! ellipsoids of the morphology prior) is projected into every view, and its position and
//! long axis are moved until the outline of the projected template lies on the edges of
//! the silhouettes.
//!
//! The voxel fit of [`crate::segment`] places the template in the hull, which is a few
//! pixels coarse (the voxel is two pixel footprints, the template sampled every three
//! voxels) and fattened where the views do not cut it; the silhouettes are the data at the
//! pixel. An ellipsoid projects to an ellipse exactly (the image of a dual quadric
//! `Q*` under a 3x4 projection `P` is the dual conic `P Q* P^T`; Hartley and Zisserman
//! 2004, *Multiple View Geometry in Computer Vision*, 2nd ed., ch. 8), so the template's
//! outline in a view is the part of each ellipse's boundary not inside another's. Each
//! view's silhouette is turned into a signed distance to its edge (exact Euclidean distance
//! transform, Felzenszwalb and Huttenlocher 2012, Theory of Computing 8:415), and the cost
//! of a pose is the mean truncated square of that distance over the outline points in all
//! views. Truncation makes the cost blind to stretches of the outline the wings cover
//! (there the outline is deep inside the silhouette) and to places where the template's
//! shape differs from the animal's by more than the truncation.
//!
//! The pose has five free coordinates, origin and long axis; roll about the long axis is
//! left as the up hint fixes it, since the template is nearly a solid of revolution about
//! its long axis and its silhouettes say little about roll. The cost is minimised by the
//! Nelder-Mead simplex (Nelder and Mead 1965, Computer Journal 7:308, with the standard
//! coefficients of Lagarias et al. 1998, SIAM J Optim 9:112): the cost is piecewise smooth
//! (outline points change sides of the ellipses and cross the truncation), so a
//! derivative-free search is used; the workspace's one optimiser, levenberg-marquardt,
//! needs a Jacobian that would be only piecewise defined here. Two stages, first with a
//! wide truncation that sees an initial error of several pixels, then a tight one.

use serde::{Deserialize, Serialize};

use nalgebra::{Matrix2, Matrix3, Matrix3x4, Matrix4, Vector2, Vector3};

use crate::camera::Camera;
use crate::silhouette::Integral;
use crate::synth::Ellipsoid;

/// Signed distance to a silhouette's edge over a rectangle of an image, px: positive inside
/// the silhouette, negative outside, zero half-way between a foreground pixel centre and a
/// background one.
#[derive(Debug, Clone)]
pub struct SignedDistance {
    c0: i64,
    r0: i64,
    w: usize,
    h: usize,
    d: Vec<f32>,
}

/// Stands in for "no feature pixel" in the squared distance transform: far beyond any
/// squared distance in an image (a 2^20-pixel-wide image gives 2^40), and finite, so that
/// the parabola intersections stay finite.
const FAR: f64 = 1e30;

/// Squared Euclidean distance transform of a sampled function in one dimension
/// (Felzenszwalb and Huttenlocher 2012, algorithm DT(f)): `out[q] = min_p (q - p)^2 +
/// f[p]`, by the lower envelope of the parabolas rooted at each sample.
fn dt_1d(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let meet = |q: usize, p: usize| {
        let (qf, pf) = (q as f64, p as f64);
        ((f[q] + qf * qf) - (f[p] + pf * pf)) / (2.0 * (qf - pf))
    };
    for q in 1..n {
        // z[0] is -inf, so the envelope never loses its first parabola
        let mut s = meet(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = meet(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        let qf = q as f64;
        while z[k + 1] < qf {
            k += 1;
        }
        let p = v[k] as f64;
        *o = (qf - p) * (qf - p) + f[v[k]];
    }
}

/// Two-dimensional squared distance transform of `f` (`w` x `h`, row-major), in place:
/// columns then rows (the transform is separable).
fn dt_2d(f: &mut [f64], w: usize, h: usize) {
    let n = w.max(h);
    let (mut col, mut out) = (vec![0.0; n], vec![0.0; n]);
    let (mut v, mut z) = (vec![0usize; n], vec![0.0; n + 1]);
    for c in 0..w {
        for r in 0..h {
            col[r] = f[r * w + c];
        }
        dt_1d(&col[..h], &mut out[..h], &mut v, &mut z);
        for r in 0..h {
            f[r * w + c] = out[r];
        }
    }
    for r in 0..h {
        col[..w].copy_from_slice(&f[r * w..(r + 1) * w]);
        dt_1d(&col[..w], &mut out[..w], &mut v, &mut z);
        f[r * w..(r + 1) * w].copy_from_slice(&out[..w]);
    }
}

impl SignedDistance {
    /// The signed distance over columns `c0..c1` and rows `r0..r1` of the silhouette whose
    /// summed-area table is `sat` (pixels outside the image are background). Distances are
    /// to pixels within the rectangle only, so give it a margin beyond where it is read.
    pub fn new(sat: &Integral, c0: i64, c1: i64, r0: i64, r1: i64) -> Self {
        let (w, h) = ((c1 - c0).max(1) as usize, (r1 - r0).max(1) as usize);
        let fg: Vec<bool> = (0..w * h)
            .map(|i| {
                let (c, r) = (c0 + (i % w) as i64, r0 + (i / w) as i64);
                sat.count(c, c + 1, r, r + 1) > 0
            })
            .collect();
        let mut to_fg: Vec<f64> = fg.iter().map(|&f| if f { 0.0 } else { FAR }).collect();
        let mut to_bg: Vec<f64> = fg.iter().map(|&f| if f { FAR } else { 0.0 }).collect();
        dt_2d(&mut to_fg, w, h);
        dt_2d(&mut to_bg, w, h);
        let d = fg
            .iter()
            .zip(to_fg.iter().zip(&to_bg))
            .map(|(&f, (a, b))| {
                if f {
                    (b.sqrt() - 0.5) as f32
                } else {
                    (0.5 - a.sqrt()) as f32
                }
            })
            .collect();
        Self { c0, r0, w, h, d }
    }

    /// The signed distance at image point (`col`, `row`) (pixel (c, r) has its centre at
    /// (c + 0.5, r + 0.5)), bilinear between pixel centres; `None` outside the rectangle.
    pub fn at(&self, col: f64, row: f64) -> Option<f64> {
        let x = col - 0.5 - self.c0 as f64;
        let y = row - 0.5 - self.r0 as f64;
        if x.is_nan() || y.is_nan() || x < 0.0 || y < 0.0 {
            return None;
        }
        let (i, j) = (x as usize, y as usize);
        if i + 1 >= self.w || j + 1 >= self.h {
            return None;
        }
        let (fx, fy) = (x - i as f64, y - j as f64);
        let g = |a: usize, b: usize| f64::from(self.d[b * self.w + a]);
        Some(
            (g(i, j) * (1.0 - fx) + g(i + 1, j) * fx) * (1.0 - fy)
                + (g(i, j + 1) * (1.0 - fx) + g(i + 1, j + 1) * fx) * fy,
        )
    }
}

/// An ellipse in pixel coordinates (u right, v up): the points `m + l (cos t, sin t)`.
#[derive(Debug, Clone, Copy)]
struct Ellipse {
    m: Vector2<f64>,
    l: Matrix2<f64>,
    l_inv: Matrix2<f64>,
}

impl Ellipse {
    fn contains(&self, x: &Vector2<f64>) -> bool {
        (self.l_inv * (x - self.m)).norm_squared() < 1.0
    }
}

/// The image of the ellipsoid `{c + a s : |s| = 1}` (`a` has the world semi-axes as
/// columns) under the homogeneous projection `p`: the dual conic `p Q* p^T` of its dual
/// quadric `Q* = H diag(1, 1, 1, -1) H^T`, `H = [a c; 0 1]`. `None` when the camera
/// centre is inside the ellipsoid or the outline is not an ellipse.
fn project_ellipsoid(p: &Matrix3x4<f64>, c: &Vector3<f64>, a: &Matrix3<f64>) -> Option<Ellipse> {
    let mut h = Matrix4::identity();
    h.fixed_view_mut::<3, 3>(0, 0).copy_from(a);
    h.fixed_view_mut::<3, 1>(0, 3).copy_from(c);
    let q =
        h * Matrix4::from_diagonal(&nalgebra::Vector4::new(1.0, 1.0, 1.0, -1.0)) * h.transpose();
    let cs = p * q * p.transpose();
    let s = -cs[(2, 2)];
    if s.is_nan() || s <= 0.0 {
        return None;
    }
    let cs = cs / s;
    let m = -Vector2::new(cs[(0, 2)], cs[(1, 2)]);
    let shape = cs.fixed_view::<2, 2>(0, 0).into_owned() + m * m.transpose();
    let l = shape.cholesky()?.l();
    let l_inv = l.try_inverse()?;
    Some(Ellipse { m, l, l_inv })
}

/// Points sampled on each projected ellipse of the template.
const OUTLINE_SAMPLES: usize = 64;

/// The simplex stops when it is smaller than this along every coordinate (in simplex
/// steps: 0.02 of a voxel in origin, 0.04 deg in axis, far below the data's resolution)
/// and its costs agree to within this fraction of a px^2.
const FIT_TOLERANCE: f64 = 0.02;

/// Most cost evaluations per stage of the fit.
const MAX_EVALUATIONS: usize = 300;

/// Settings of the silhouette fit of the body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodyFitParams {
    /// Truncation of the edge distance in the first and second stage, px.
    pub truncation_px: [f64; 2],
    /// Initial simplex steps: origin, m, and axis, rad.
    pub step_m: f64,
    /// See `step_m`.
    pub step_rad: f64,
}

impl BodyFitParams {
    /// Truncations of 6 and 2 px: the first stage sees an initial error of several pixels
    /// (a few degrees of axis at the template's tips), the second keeps only the outline
    /// within 2 px of an edge, about the template's fit to the true body's outline where the
    /// two shapes agree. Simplex steps of a voxel and 2 deg, the hull fit's resolution.
    pub fn for_voxel(voxel_m: f64) -> Self {
        Self {
            truncation_px: [6.0, 2.0],
            step_m: voxel_m,
            step_rad: 2f64.to_radians(),
        }
    }
}

/// The body's silhouettes prepared for the fit: each view's signed distance around the
/// body's expected place.
pub struct BodySilhouettes<'a> {
    cams: &'a [Camera],
    homs: Vec<Matrix3x4<f64>>,
    sdf: Vec<Option<SignedDistance>>,
    ells: &'a [Ellipsoid],
    up: Vector3<f64>,
    /// (sin, cos) of the outline's sample angles.
    trig: Vec<(f64, f64)>,
}

/// A fitted body pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyFit {
    /// Template origin, m.
    pub origin_m: Vector3<f64>,
    /// Unit long axis, toward the head.
    pub axis: Vector3<f64>,
    /// Root mean truncated square edge distance of the outline at the fit, px (second
    /// stage's truncation).
    pub rms_px: f64,
}

impl<'a> BodySilhouettes<'a> {
    /// Signed distances of the silhouettes `sats` over each view's rectangle around the
    /// template at (`origin`, `axis`), with a margin of `margin_px`; `up` fixes roll as in
    /// [`crate::segment`]. A view in which the template does not project (camera inside it)
    /// is left out.
    pub fn new(
        cams: &'a [Camera],
        sats: &[Integral],
        ells: &'a [Ellipsoid],
        up: Vector3<f64>,
        origin: &Vector3<f64>,
        axis: &Vector3<f64>,
        margin_px: f64,
    ) -> Self {
        let homs: Vec<Matrix3x4<f64>> = cams.iter().map(Camera::homogeneous).collect();
        let b = crate::segment::frame_from_axis(&axis.normalize(), &up);
        let sdf = cams
            .iter()
            .zip(&homs)
            .zip(sats)
            .map(|((cam, p), sat)| {
                let ell = world_ellipses(ells, origin, &b);
                let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
                for (c, a) in &ell {
                    let e = project_ellipsoid(p, c, a)?;
                    // the ellipse's bounding box: half-widths are the row norms of l
                    let half = Vector2::new(e.l.row(0).norm(), e.l.row(1).norm());
                    lo = lo.inf(&(e.m - half));
                    hi = hi.sup(&(e.m + half));
                }
                let hgt = cam.height_px as f64;
                let c0 = (lo.x - margin_px).floor() as i64;
                let c1 = (hi.x + margin_px).ceil() as i64;
                // rows count down from the top: v up maps to row = height - v
                let r0 = (hgt - hi.y - margin_px).floor() as i64;
                let r1 = (hgt - lo.y + margin_px).ceil() as i64;
                let big = 4 * (cam.width_px.max(cam.height_px) as i64);
                if c1 - c0 > big || r1 - r0 > big {
                    return None;
                }
                Some(SignedDistance::new(sat, c0, c1, r0, r1))
            })
            .collect();
        let trig = (0..OUTLINE_SAMPLES)
            .map(|i| (std::f64::consts::TAU * i as f64 / OUTLINE_SAMPLES as f64).sin_cos())
            .collect();
        Self {
            cams,
            homs,
            sdf,
            ells,
            up,
            trig,
        }
    }

    /// Mean truncated square edge distance (px^2) of the template's outline at
    /// (`origin`, `axis`) over the views, truncated at `tau` px; points outside a view's
    /// rectangle count as truncated.
    pub fn cost(&self, origin: &Vector3<f64>, axis: &Vector3<f64>, tau: f64) -> f64 {
        let b = crate::segment::frame_from_axis(&axis.normalize(), &self.up);
        let ell = world_ellipses(self.ells, origin, &b);
        let cap = tau * tau;
        let (mut sum, mut n) = (0.0, 0usize);
        let mut proj: Vec<Ellipse> = Vec::with_capacity(ell.len());
        for ((cam, p), sdf) in self.cams.iter().zip(&self.homs).zip(&self.sdf) {
            let Some(sdf) = sdf else { continue };
            proj.clear();
            proj.extend(ell.iter().filter_map(|(c, a)| project_ellipsoid(p, c, a)));
            let hgt = cam.height_px as f64;
            for (i, e) in proj.iter().enumerate() {
                for &(s, c) in &self.trig {
                    let x = e.m + e.l * Vector2::new(c, s);
                    if proj
                        .iter()
                        .enumerate()
                        .any(|(j, o)| j != i && o.contains(&x))
                    {
                        continue;
                    }
                    let d2 = sdf.at(x.x, hgt - x.y).map_or(cap, |d| (d * d).min(cap));
                    sum += d2;
                    n += 1;
                }
            }
        }
        if n == 0 { cap } else { sum / n as f64 }
    }

    /// Refines the pose (`origin`, `axis`) by the two-stage simplex search (see the module
    /// docs).
    pub fn fit(&self, origin: &Vector3<f64>, axis: &Vector3<f64>, p: &BodyFitParams) -> BodyFit {
        let a0 = axis.normalize();
        let b0 = crate::segment::frame_from_axis(&a0, &self.up);
        let (e1, e2): (Vector3<f64>, Vector3<f64>) = (b0.column(1).into(), b0.column(2).into());
        // coordinates: origin offset in units of step_m, axis tilt in units of step_rad
        let pose = |x: &[f64; 5]| {
            let o = origin + Vector3::new(x[0], x[1], x[2]) * p.step_m;
            let a = (a0 + (e1 * x[3] + e2 * x[4]) * p.step_rad.tan()).normalize();
            (o, a)
        };
        let mut x = [0.0; 5];
        for &tau in &p.truncation_px {
            x = nelder_mead(
                |x| {
                    let (o, a) = pose(x);
                    self.cost(&o, &a, tau)
                },
                x,
                1.0,
                FIT_TOLERANCE,
                MAX_EVALUATIONS,
            );
        }
        let (o, a) = pose(&x);
        BodyFit {
            origin_m: o,
            axis: a,
            rms_px: self.cost(&o, &a, p.truncation_px[1]).sqrt(),
        }
    }
}

/// The template's ellipsoids in the world at origin `o` and body frame `b`: (centre,
/// semi-axes as columns).
fn world_ellipses(
    ells: &[Ellipsoid],
    o: &Vector3<f64>,
    b: &Matrix3<f64>,
) -> Vec<(Vector3<f64>, Matrix3<f64>)> {
    ells.iter()
        .map(|e| {
            let c = o + b * Vector3::from(e.centre_body_m);
            let a = b * e.axes() * Matrix3::from_diagonal(&Vector3::from(e.semi_axes_m));
            (c, a)
        })
        .collect()
}

/// Minimises `f` over five coordinates by the Nelder-Mead simplex from `x0`, initial
/// simplex `x0` plus `step` along each axis; stops when the simplex's cost spread falls
/// below `tol` (in the units of `f`) and its extent below `tol` `step`, or after `max_eval`
/// evaluations. Coefficients reflection 1, expansion 2, contraction 1/2, shrink 1/2
/// (Lagarias et al. 1998).
fn nelder_mead(
    f: impl Fn(&[f64; 5]) -> f64,
    x0: [f64; 5],
    step: f64,
    tol: f64,
    max_eval: usize,
) -> [f64; 5] {
    const N: usize = 5;
    let mut pts: Vec<([f64; N], f64)> = Vec::with_capacity(N + 1);
    pts.push((x0, f(&x0)));
    for k in 0..N {
        let mut x = x0;
        x[k] += step;
        pts.push((x, f(&x)));
    }
    let mut evals = N + 1;
    let lerp = |a: &[f64; N], b: &[f64; N], t: f64| -> [f64; N] {
        std::array::from_fn(|k| a[k] + t * (b[k] - a[k]))
    };
    while evals < max_eval {
        pts.sort_by(|a, b| a.1.total_cmp(&b.1));
        let spread = pts[N].1 - pts[0].1;
        let extent = pts[1..]
            .iter()
            .map(|p| {
                p.0.iter()
                    .zip(&pts[0].0)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        if spread <= tol && extent <= tol * step {
            break;
        }
        let centroid: [f64; N] =
            std::array::from_fn(|k| pts[..N].iter().map(|p| p.0[k]).sum::<f64>() / N as f64);
        let worst = pts[N];
        let xr = lerp(&centroid, &worst.0, -1.0);
        let fr = f(&xr);
        evals += 1;
        if fr < pts[0].1 {
            let xe = lerp(&centroid, &worst.0, -2.0);
            let fe = f(&xe);
            evals += 1;
            pts[N] = if fe < fr { (xe, fe) } else { (xr, fr) };
            continue;
        }
        if fr < pts[N - 1].1 {
            pts[N] = (xr, fr);
            continue;
        }
        // contraction: outside if the reflection beat the worst, inside otherwise
        let (xc, fc) = if fr < worst.1 {
            let xc = lerp(&centroid, &worst.0, -0.5);
            (xc, f(&xc))
        } else {
            let xc = lerp(&centroid, &worst.0, 0.5);
            (xc, f(&xc))
        };
        evals += 1;
        if fc < worst.1.min(fr) {
            pts[N] = (xc, fc);
            continue;
        }
        let best = pts[0].0;
        for p in pts.iter_mut().skip(1) {
            p.0 = lerp(&best, &p.0, 0.5);
            p.1 = f(&p.0);
        }
        evals += N;
    }
    pts.sort_by(|a, b| a.1.total_cmp(&b.1));
    pts[0].0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::silhouette::Mask;

    /// The signed distance of a disc is its radius less the distance from its centre, to
    /// within the half-pixel discretisation of its edge (a pixel is in when its centre is).
    #[test]
    fn signed_distance_of_a_disc() {
        let (w, h, cx, cy, rad) = (80u32, 70u32, 37.3, 31.8, 17.0);
        let m = Mask::from_fn(w, h, |i| {
            let (c, r) = ((i % w as usize) as f64 + 0.5, (i / w as usize) as f64 + 0.5);
            (c - cx).powi(2) + (r - cy).powi(2) <= rad * rad
        });
        let sat = Integral::new(&m);
        let sdf = SignedDistance::new(&sat, 0, w as i64, 0, h as i64);
        for (c, r) in [
            (37.5, 31.5),
            (50.2, 31.0),
            (20.7, 40.1),
            (60.5, 55.5),
            (10.0, 10.0),
        ] {
            let want = rad - ((c - cx).powi(2) + (r - cy).powi(2)).sqrt();
            let got = sdf.at(c, r).expect("inside the rectangle");
            assert!(
                (got - want).abs() < 0.75,
                "({c}, {r}): {got} against {want}"
            );
        }
        assert!(sdf.at(-1.0, 3.0).is_none());
    }

    /// The projected ellipse of an ellipsoid is its outline: in an orthographic view along
    /// z, a sphere of radius 5 px at (12, -3) px projects to that circle.
    #[test]
    fn projected_sphere_is_its_circle() {
        let cam = Camera::orthographic(Vector3::x(), Vector3::y(), 1.0, 100, 100)
            .expect("orthographic camera");
        let p = cam.homogeneous();
        let e = project_ellipsoid(
            &p,
            &Vector3::new(12.0, -3.0, 4.0),
            &(Matrix3::identity() * 5.0),
        )
        .expect("an ellipse");
        let centre = cam
            .project(&Vector3::new(12.0, -3.0, 4.0))
            .expect("projects");
        assert!((e.m - centre).norm() < 1e-9);
        let shape = e.l * e.l.transpose();
        assert!((shape - Matrix2::identity() * 25.0).norm() < 1e-9);
    }

    /// The simplex finds the minimum of a shifted, anisotropic quadratic.
    #[test]
    fn nelder_mead_minimises_a_quadratic() {
        let c = [0.3, -1.2, 2.0, 0.5, -0.7];
        let f = |x: &[f64; 5]| {
            x.iter()
                .zip(&c)
                .enumerate()
                .map(|(k, (a, b))| (k + 1) as f64 * (a - b).powi(2))
                .sum()
        };
        let x = nelder_mead(f, [0.0; 5], 1.0, 1e-6, 5000);
        for (a, b) in x.iter().zip(&c) {
            assert!((a - b).abs() < 1e-3, "{x:?}");
        }
    }
}
