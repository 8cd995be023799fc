//! Least-squares wing planes (Faruque 2011 eq 2.1) through a wing's outboard voxels.

use nalgebra::{Matrix3, Vector3};

use crate::segment::{mean_cov, principal_axes};

/// Coefficients (b0, b1, b2) of the plane `x = b0 + b1 y + b2 z` minimising the squared
/// residuals in x (eq 2.1), from points given as (x, y, z). `None` if y and z are collinear.
pub fn fit_plane_eq21(points: &[Vector3<f64>]) -> Option<[f64; 3]> {
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for p in points {
        let row = Vector3::new(1.0, p.y, p.z);
        ata += row * row.transpose();
        atb += row * p.x;
    }
    let b = ata.try_inverse()? * atb;
    Some([b[0], b[1], b[2]])
}

/// A fitted wing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WingFit {
    /// Unit span direction, pointing away from the hinge.
    pub span: Vector3<f64>,
    /// Unit plane normal (sign arbitrary).
    pub normal: Vector3<f64>,
    /// Centroid of the voxels used, m.
    pub centroid_m: Vector3<f64>,
    /// Voxels used in the final fit.
    pub voxels_used: usize,
    /// RMS distance of those voxels from the plane, m.
    pub rms_m: f64,
}

/// Fits a wing: voxels at least `outboard_min_m` from the hinge; principal axes give the
/// span (largest) and a first normal (smallest); eq 2.1 is then solved in that frame, with
/// the coordinate along the first normal as the dependent "x" so that the regression is
/// well posed whatever the wing's orientation, and points beyond 2.5 RMS from the plane are
/// dropped and the plane refitted (twice), which limits hull artefacts such as occlusion
/// defects. `None` if fewer than `min_points` remain.
pub fn fit_wing(
    points: &[Vector3<f64>],
    hinge_m: &Vector3<f64>,
    outboard_min_m: f64,
    min_points: usize,
) -> Option<WingFit> {
    let mut pts: Vec<Vector3<f64>> = points
        .iter()
        .filter(|p| (*p - hinge_m).norm() >= outboard_min_m)
        .copied()
        .collect();
    if pts.len() < min_points.max(3) {
        return None;
    }
    let (m0, c0) = mean_cov(&pts);
    let (ax, _) = principal_axes(&c0);
    let mut span = ax[0];
    let mut normal = ax[2];
    let mut rms = 0.0;
    let mut centroid = m0;
    for pass in 0..3 {
        let (m, c) = mean_cov(&pts);
        centroid = m;
        let (ax, _) = principal_axes(&c);
        // local frame: x along the current normal, y along span, z along chord
        let sp = (ax[0] - normal * normal.dot(&ax[0])).normalize();
        let ch = normal.cross(&sp);
        let local: Vec<Vector3<f64>> = pts
            .iter()
            .map(|p| {
                let d = p - m;
                Vector3::new(d.dot(&normal), d.dot(&sp), d.dot(&ch))
            })
            .collect();
        let b = fit_plane_eq21(&local)?;
        let n_local = Vector3::new(1.0, -b[1], -b[2]).normalize();
        let n_new = (normal * n_local.x + sp * n_local.y + ch * n_local.z).normalize();
        let res: Vec<f64> = pts.iter().map(|p| (p - m).dot(&n_new)).collect();
        rms = (res.iter().map(|r| r * r).sum::<f64>() / res.len() as f64).sqrt();
        normal = n_new;
        span = (sp - normal * normal.dot(&sp)).normalize();
        if pass < 2 {
            let keep: Vec<Vector3<f64>> = pts
                .iter()
                .zip(&res)
                .filter(|(_, r)| r.abs() <= 2.5 * rms.max(1e-12))
                .map(|(p, _)| *p)
                .collect();
            if keep.len() < min_points.max(3) {
                break;
            }
            pts = keep;
        }
    }
    if span.dot(&(centroid - hinge_m)) < 0.0 {
        span = -span;
    }
    Some(WingFit {
        span,
        normal,
        centroid_m: centroid,
        voxels_used: pts.len(),
        rms_m: rms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points exactly on x = 1 + 2y - 3z give back those coefficients.
    #[test]
    fn eq21_recovers_exact_plane() {
        let pts: Vec<Vector3<f64>> = (0..50)
            .map(|i| {
                let (y, z) = ((i % 7) as f64 * 0.3, (i / 7) as f64 * 0.2 - 0.5);
                Vector3::new(1.0 + 2.0 * y - 3.0 * z, y, z)
            })
            .collect();
        let b = fit_plane_eq21(&pts).expect("well posed");
        assert!(
            (b[0] - 1.0).abs() < 1e-12 && (b[1] - 2.0).abs() < 1e-12 && (b[2] + 3.0).abs() < 1e-12
        );
    }

    /// A sampled rectangle with a 10 % layer of outliers on one side: the trimmed fit
    /// recovers the plane to better than 1 deg and the span points away from the hinge.
    #[test]
    fn wing_fit_recovers_plane_with_outliers() {
        let n = Vector3::new(0.3, -0.5, 0.8).normalize();
        let s = Vector3::new(0.0, 0.8, 0.5).normalize();
        let s = (s - n * n.dot(&s)).normalize();
        let c = n.cross(&s);
        let mut pts = Vec::new();
        for i in 0..60 {
            for j in 0..20 {
                for k in -1..=1 {
                    pts.push(
                        s * (i as f64 * 0.01)
                            + c * ((j as f64 - 10.0) * 0.01)
                            + n * (k as f64 * 0.004),
                    );
                }
            }
        }
        for i in 0..180 {
            pts.push(s * (0.3 + (i % 30) as f64 * 0.01) + n * (0.03 + (i / 30) as f64 * 0.004));
        }
        let f = fit_wing(&pts, &Vector3::zeros(), 0.1, 10).expect("enough points");
        let err = f.normal.dot(&n).abs().clamp(0.0, 1.0).acos().to_degrees();
        assert!(err < 1.0, "normal error {err} deg");
        assert!(f.span.dot(&s) > 0.999);
    }
}

/// Refinement of a wing's angles by silhouette consistency.
///
/// The visual hull of a thin wing seen by three orthogonal cameras is a thick slab at most
/// stroke angles (its cross-section is the box that bounds the chord), so a plane fitted to
/// hull voxels is biased towards the cameras' axes, mostly in pitch. The wing itself is a
/// thin plate of known planform: among plates hinged at the hinge, the right one projects
/// inside every silhouette and covers the silhouette pixels of the wing's voxels. This
/// searches stroke, deviation and pitch (coarse pitch scan over the half turn, then
/// coordinate descent on all three) for the best `coverage + inside` score, where
/// `coverage` is the fraction of the wing's silhouette pixels hit by the projected plate
/// and `inside` the fraction of plate samples that fall on silhouette in every view.
/// A model-based step in the spirit of Fontaine et al. (2009, J Exp Biol 212:1307).
pub mod refine {
    use std::collections::HashMap;

    use nalgebra::{Matrix3, Matrix3x4, Vector3};

    use crate::angles::{Side, WingAngles, wing_axes, wrap_half_turn};
    use crate::camera::Camera;
    use crate::silhouette::Mask;
    use crate::synth::ChordTable;

    /// The plate model and what it is compared with.
    pub struct PlateProblem<'a> {
        /// Cameras.
        pub cams: &'a [Camera],
        /// Silhouettes, one per camera.
        pub masks: &'a [Mask],
        /// Stroke-plane frame in world (columns).
        pub stroke_plane: Matrix3<f64>,
        /// Hinge position, m.
        pub hinge_m: Vector3<f64>,
        /// Which wing.
        pub side: Side,
        /// Chord profile.
        pub chord: &'a ChordTable,
        /// Wing length, m.
        pub wing_length_m: f64,
        /// Only the plate beyond this span fraction is compared (the root merges with the body).
        pub r_min_frac: f64,
        /// Sample spacing on the plate, m (about a pixel footprint).
        pub step_m: f64,
    }

    /// Flag of a silhouette pixel of the wing's voxels in [`Local`]'s window.
    const TARGET: u8 = 2;

    struct Local {
        c0: i64,
        r0: i64,
        w: i64,
        h: i64,
        flags: Vec<u8>,
        n_target: usize,
        hit: Vec<u32>,
        /// Target pixels hit by the plate being scored.
        covered: usize,
        /// Image width and height, pixels.
        width: f64,
        height: f64,
    }

    impl PlateProblem<'_> {
        /// Plate samples (span, chord position) every `step_m`.
        fn plate(&self, step_m: f64) -> Vec<(f64, f64)> {
            let mut pts = Vec::new();
            let r = self.wing_length_m;
            let cmax = self.chord.max_m();
            let nx = ((r * (1.0 - self.r_min_frac)) / step_m).ceil() as usize;
            let ny = (cmax / step_m).ceil() as usize;
            for i in 0..=nx {
                let xi = r * self.r_min_frac + i as f64 * step_m;
                let c = self.chord.chord_m(xi / r);
                for j in 0..=ny {
                    let eta = -0.5 * cmax + j as f64 * step_m;
                    if eta.abs() <= 0.5 * c {
                        pts.push((xi, eta));
                    }
                }
            }
            pts
        }

        /// The silhouette score of plates against the silhouette pixels of `wing_voxels`
        /// (those at least `r_min_frac` R from the hinge); `None` if there are none.
        fn scorer(&self, wing_voxels: &[Vector3<f64>]) -> Option<Scorer<'_>> {
            let r_min = self.r_min_frac * self.wing_length_m;
            let outboard: Vec<&Vector3<f64>> = wing_voxels
                .iter()
                .filter(|v| (*v - self.hinge_m).norm() >= r_min)
                .collect();
            if outboard.is_empty() {
                return None;
            }
            let locals: Vec<Local> = self
                .cams
                .iter()
                .zip(self.masks)
                .map(|(cam, mask)| {
                    let px: Vec<(i64, i64)> = outboard
                        .iter()
                        .filter_map(|v| cam.project(v).and_then(|uv| cam.pixel_index(&uv)))
                        .map(|(c, r)| (c as i64, r as i64))
                        .collect();
                    let pad = 40;
                    let c0 = px.iter().map(|p| p.0).min().unwrap_or(0) - pad;
                    let r0 = px.iter().map(|p| p.1).min().unwrap_or(0) - pad;
                    let c1 = px.iter().map(|p| p.0).max().unwrap_or(0) + pad;
                    let r1 = px.iter().map(|p| p.1).max().unwrap_or(0) + pad;
                    let (w, h) = (c1 - c0 + 1, r1 - r0 + 1);
                    // bit 0: silhouette (a copy of the window, so the inner loop reads one
                    // small array), bit 1: target
                    let mut flags: Vec<u8> = (0..h)
                        .flat_map(|r| (0..w).map(move |c| (c, r)))
                        .map(|(c, r)| u8::from(mask.get(c + c0, r + r0)))
                        .collect();
                    for (c, r) in &px {
                        flags[((r - r0) * w + (c - c0)) as usize] |= TARGET;
                    }
                    let n_target = flags.iter().filter(|f| **f & TARGET != 0).count();
                    Local {
                        c0,
                        r0,
                        w,
                        h,
                        flags,
                        n_target,
                        hit: vec![0; (w * h) as usize],
                        covered: 0,
                        width: cam.width_px as f64,
                        height: cam.height_px as f64,
                    }
                })
                .collect();
            Some(Scorer {
                prob: self,
                plate: self.plate(self.step_m),
                coarse: self.plate(2.0 * self.step_m),
                locals,
                homs: self.cams.iter().map(Camera::homogeneous).collect(),
                coarse_mode: false,
                stamp: 0,
            })
        }

        /// Refines `init` against the silhouette pixels of `wing_voxels`. Returns up to two
        /// candidates (angles, score), best first: the two best-separated peaks of the
        /// pitch scan, each refined. Three orthogonal views can leave a plate and its
        /// mirror image about a camera axis almost equally consistent; the caller picks
        /// between them by continuity in time.
        pub fn refine(
            &self,
            wing_voxels: &[Vector3<f64>],
            init: WingAngles,
        ) -> Vec<(WingAngles, f64)> {
            let Some(mut sc) = self.scorer(wing_voxels) else {
                return vec![(init, 0.0)];
            };
            // coarse pitch scan with the hull's stroke and deviation
            let scan: Vec<(f64, f64)> = (0..90)
                .map(|k| {
                    let mut a = init;
                    a.pitch_rad = (-90.0 + 2.0 * k as f64).to_radians();
                    (a.pitch_rad, sc.score_coarse(&a))
                })
                .collect();
            let n = scan.len();
            let mut peaks: Vec<(f64, f64)> = (0..n)
                .filter(|&k| {
                    scan[k].1 >= scan[(k + n - 1) % n].1 && scan[k].1 >= scan[(k + 1) % n].1
                })
                .map(|k| scan[k])
                .collect();
            peaks.sort_by(|a, b| b.1.total_cmp(&a.1));
            let mut starts: Vec<f64> = Vec::new();
            for (pitch, _) in peaks {
                if starts
                    .iter()
                    .all(|q| wrap_half_turn(q - pitch).abs() > 20f64.to_radians())
                {
                    starts.push(pitch);
                }
                if starts.len() == 2 {
                    break;
                }
            }
            let mut out: Vec<(WingAngles, f64)> = starts
                .into_iter()
                .map(|pitch| {
                    let mut a = init;
                    a.pitch_rad = pitch;
                    sc.descend(a)
                })
                .collect();
            out.sort_by(|a, b| b.1.total_cmp(&a.1));
            out
        }

        /// Refines each of `starts` by coordinate descent alone (no pitch scan): the
        /// candidates a neighbouring frame suggests. Returns (angles, score) per start, in
        /// order; empty if no wing voxel lies outboard.
        pub fn refine_from(
            &self,
            wing_voxels: &[Vector3<f64>],
            starts: &[WingAngles],
        ) -> Vec<(WingAngles, f64)> {
            let Some(mut sc) = self.scorer(wing_voxels) else {
                return Vec::new();
            };
            starts.iter().map(|a| sc.descend(*a)).collect()
        }
    }

    /// Plate score against one wing's silhouette pixels, with its scratch buffers.
    struct Scorer<'a> {
        prob: &'a PlateProblem<'a>,
        plate: Vec<(f64, f64)>,
        /// Samples at twice the spacing (a quarter as many), for the pitch scan.
        coarse: Vec<(f64, f64)>,
        locals: Vec<Local>,
        /// Each camera's homogeneous projection matrix.
        homs: Vec<Matrix3x4<f64>>,
        /// Whether the descent currently scores on the coarse plate.
        coarse_mode: bool,
        stamp: u32,
    }

    impl Scorer<'_> {
        /// `coverage + inside` of the plate at angles `a` (see the module docs).
        fn score(&mut self, a: &WingAngles) -> f64 {
            let plate = std::mem::take(&mut self.plate);
            let s = self.score_on(&plate, a);
            self.plate = plate;
            s
        }

        /// The score with the plate `coarse_mode` selects.
        fn score_mode(&mut self, a: &WingAngles) -> f64 {
            if self.coarse_mode {
                self.score_coarse(a)
            } else {
                self.score(a)
            }
        }

        /// The score with the coarse plate: coverage is then about a quarter of the full
        /// plate's (one sample per two pixels each way), but where the peaks of the pitch
        /// scan lie is kept, at a quarter of the cost; the descent that follows uses the
        /// full plate.
        fn score_coarse(&mut self, a: &WingAngles) -> f64 {
            let plate = std::mem::take(&mut self.coarse);
            let s = self.score_on(&plate, a);
            self.coarse = plate;
            s
        }

        fn score_on(&mut self, plate: &[(f64, f64)], a: &WingAngles) -> f64 {
            let pr = self.prob;
            self.stamp += 1;
            let stamp = self.stamp;
            let [c, s, _] = wing_axes(pr.side, a);
            let (c, s) = (pr.stroke_plane * c, pr.stroke_plane * s);
            // The plate point hinge + xi s + eta c has homogeneous image
            // P (hinge, 1) + xi P (s, 0) + eta P (c, 0): three vectors per camera and
            // pose, then two multiply-adds per coordinate per sample.
            let maps: Vec<[Vector3<f64>; 3]> = self
                .homs
                .iter()
                .map(|p| {
                    let m = p.fixed_view::<3, 3>(0, 0);
                    [m * pr.hinge_m + p.column(3), m * s, m * c]
                })
                .collect();
            let mut inside = 0usize;
            for (xi, eta) in plate {
                let mut all_in = true;
                for (k, loc) in self.locals.iter_mut().enumerate() {
                    let [o, ds, dc] = &maps[k];
                    let hw = o + ds * *xi + dc * *eta;
                    if hw.z.abs() < 1e-300 {
                        all_in = false;
                        continue;
                    }
                    let u = hw.x / hw.z;
                    let r = loc.height - hw.y / hw.z;
                    // floor(u) in [0, width) exactly when u is, and truncation is the
                    // floor there (as in Camera::pixel_index)
                    if !(u >= 0.0 && r >= 0.0 && u < loc.width && r < loc.height) {
                        all_in = false;
                        continue;
                    }
                    let (col, row) = (u as i64, r as i64);
                    let (lc, lr) = (col - loc.c0, row - loc.r0);
                    if lc >= 0 && lr >= 0 && lc < loc.w && lr < loc.h {
                        let i = (lr * loc.w + lc) as usize;
                        let f = loc.flags[i];
                        all_in &= f & 1 != 0;
                        if f & TARGET != 0 && loc.hit[i] != stamp {
                            loc.hit[i] = stamp;
                            loc.covered += 1;
                        }
                    } else {
                        let m = &pr.masks[k];
                        all_in &= m.data[row as usize * m.width as usize + col as usize];
                    }
                }
                inside += usize::from(all_in);
            }
            let cov: f64 = self
                .locals
                .iter_mut()
                .map(|l| std::mem::take(&mut l.covered) as f64 / l.n_target.max(1) as f64)
                .sum::<f64>()
                / self.locals.len() as f64;
            cov + inside as f64 / plate.len().max(1) as f64
        }

        /// Coordinate descent on stroke, deviation and pitch from `start`, steps 2, 1, 0.5
        /// and 0.25 deg, at most 12 sweeps per step; pitch wrapped to the half turn.
        fn descend(&mut self, start: WingAngles) -> (WingAngles, f64) {
            // Scores already computed in this descent, by angles rounded to 1e-9 rad
            // (distinct trial points are at least 0.25 deg apart): a sweep after a move
            // tries the point it came from again, and each step ends with a sweep whose
            // trials are mostly known. The score is a pure function of the angles, so this
            // changes nothing but the work.
            let key = |a: &WingAngles| {
                [a.stroke_rad, a.deviation_rad, a.pitch_rad].map(|x| (x * 1e9).round() as i64)
            };
            let mut seen: HashMap<[i64; 3], f64> = HashMap::new();
            let mut best = start;
            let mut best_s = 0.0;
            for (step_deg, coarse) in [(2.0f64, true), (1.0, true), (0.5, false), (0.25, false)] {
                if coarse != self.coarse_mode || seen.is_empty() {
                    self.coarse_mode = coarse;
                    seen.clear();
                    best_s = self.score_mode(&best);
                    seen.insert(key(&best), best_s);
                }
                let st = step_deg.to_radians();
                for _ in 0..12 {
                    let mut improved = false;
                    for (k, sgn) in [
                        (0, 1.0),
                        (0, -1.0),
                        (1, 1.0),
                        (1, -1.0),
                        (2, 1.0),
                        (2, -1.0),
                    ] {
                        let mut a = best;
                        match k {
                            0 => a.stroke_rad += sgn * st,
                            1 => a.deviation_rad += sgn * st,
                            _ => a.pitch_rad += sgn * st,
                        }
                        let s = match seen.get(&key(&a)) {
                            Some(s) => *s,
                            None => {
                                let s = self.score_mode(&a);
                                seen.insert(key(&a), s);
                                s
                            }
                        };
                        if s > best_s {
                            best_s = s;
                            best = a;
                            improved = true;
                        }
                    }
                    if !improved {
                        break;
                    }
                }
            }
            best.pitch_rad = wrap_half_turn(best.pitch_rad);
            (best, best_s)
        }
    }
}
