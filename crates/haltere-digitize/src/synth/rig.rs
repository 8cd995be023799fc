//! The synthetic camera rig and imaging: orthogonal views, blur, noise and occlusion.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::*;
use crate::DigitizeError;
use crate::angles::Side;
use crate::camera::Camera;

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
