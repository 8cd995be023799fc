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
