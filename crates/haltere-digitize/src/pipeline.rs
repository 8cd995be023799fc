//! The per-frame measurement path (silhouettes -> hull -> groups -> planes -> angles), the
//! angle records it writes, and their scoring against ground truth.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::DigitizeError;
use crate::angles::{Side, WingAngles, angles_from_axes, stroke_plane_frame, wrap_half_turn};
use crate::camera::{Camera, triangulate};
use crate::carve::{CarveParams, Hull, carve};
use crate::segment::{SegmentParams, segment};
use crate::silhouette::Mask;
use crate::synth::ModelInsect;
use crate::wing_fit::fit_wing;

/// Everything the measurement needs besides images and cameras.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DigitizeParams {
    /// Carving grid and search volume.
    pub carve: CarveParams,
    /// Body/wing grouping.
    pub segment: SegmentParams,
    /// Right hinge in body axes, m (left mirrored).
    pub hinge_body_m: [f64; 3],
    /// Voxels nearer the hinge than this are not used in the wing plane fit, m.
    pub outboard_min_m: f64,
    /// Angle from the stroke plane's x axis up to the body long axis (chi - beta), rad.
    pub body_to_stroke_plane_rad: f64,
}

impl DigitizeParams {
    /// Settings scaled to a model insect: search cube of half-edge 1.3 (R + body half
    /// length); exclusion sphere reaching past the thorax; outboard voxels beyond 0.3 R from
    /// the hinge (the root, where wing and body hulls merge, is left out); erosion by a
    /// third of the thorax half-width.
    pub fn for_model(m: &ModelInsect, voxel_m: f64) -> Self {
        let body_half = [m.head, m.thorax, m.abdomen]
            .iter()
            .map(|e| e.centre_body_m[0].abs() + e.semi_axes_m[0])
            .fold(0.0, f64::max);
        let thorax_half_width = m.thorax.semi_axes_m[1].min(m.thorax.semi_axes_m[2]);
        Self {
            carve: CarveParams {
                voxel_m,
                half_extent_m: 1.15 * (m.wing_length_m + body_half),
            },
            segment: SegmentParams {
                erosion_voxels: ((thorax_half_width / 3.0) / voxel_m).round().max(2.0) as usize,
                body_exclusion_radius_m: Vector3::from(m.hinge_body_m).norm()
                    + 0.15 * m.wing_length_m,
                min_wing_voxels: 20,
                forward_hint: [1.0, 0.0, 0.0],
                right_hint: [0.0, 1.0, 0.0],
                wing_seed_distance_m: 0.6 * m.wing_length_m,
                body_half_length_m: 0.5 * body_length(m) - body_radius(m),
                body_radius_m: 1.15 * body_radius(m),
            },
            hinge_body_m: m.hinge_body_m,
            outboard_min_m: 0.3 * m.wing_length_m,
            body_to_stroke_plane_rad: m.body_to_stroke_plane_rad(),
        }
    }
}

/// Length of the body along its long axis, m.
fn body_length(m: &ModelInsect) -> f64 {
    let parts = [m.head, m.thorax, m.abdomen];
    let front = parts
        .iter()
        .map(|e| e.centre_body_m[0] + e.semi_axes_m[0])
        .fold(f64::MIN, f64::max);
    let back = parts
        .iter()
        .map(|e| e.centre_body_m[0] - e.semi_axes_m[0])
        .fold(f64::MAX, f64::min);
    front - back
}

/// Largest cross-section radius of the body, m.
fn body_radius(m: &ModelInsect) -> f64 {
    [m.head, m.thorax, m.abdomen]
        .iter()
        .map(|e| e.semi_axes_m[1].max(e.semi_axes_m[2]))
        .fold(0.0, f64::max)
}

/// One digitized frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AngleRecord {
    /// Frame index.
    pub frame: usize,
    /// Time, s.
    pub t_s: f64,
    /// Angles (right, left).
    pub wings: [WingAngles; 2],
}

/// Where to carve: the least-squares intersection of the rays through each silhouette's
/// centroid (each frame on its own, so frames can be processed in parallel).
pub fn search_centre(cams: &[Camera], masks: &[Mask]) -> Option<Vector3<f64>> {
    let rays: Vec<_> = cams
        .iter()
        .zip(masks)
        .filter_map(|(c, m)| {
            let (col, row) = m.centroid()?;
            Some(c.ray(&nalgebra::Vector2::new(col, c.height_px as f64 - row)))
        })
        .collect();
    if rays.len() < 2 {
        return None;
    }
    triangulate(&rays)
}

/// Digitizes one frame, given the body long axis expected there (if known).
pub fn digitize_frame(
    cams: &[Camera],
    masks: &[Mask],
    p: &DigitizeParams,
    frame: usize,
    t_s: f64,
    prior_axis: Option<Vector3<f64>>,
) -> Result<AngleRecord, DigitizeError> {
    let hull = carve_frame(cams, masks, p, frame)?;
    angles_from_hull(&hull, p, frame, t_s, prior_axis)
}

/// Carves one frame's hull around its triangulated silhouette centroid.
pub fn carve_frame(
    cams: &[Camera],
    masks: &[Mask],
    p: &DigitizeParams,
    frame: usize,
) -> Result<Hull, DigitizeError> {
    let centre = search_centre(cams, masks).ok_or_else(|| DigitizeError::Frame {
        frame,
        reason: "no silhouette in two views".into(),
    })?;
    carve(cams, masks, &centre, &p.carve)
}

/// Segmentation, wing fits and angles of one carved frame.
pub fn angles_from_hull(
    hull: &Hull,
    p: &DigitizeParams,
    frame: usize,
    t_s: f64,
    prior_axis: Option<Vector3<f64>>,
) -> Result<AngleRecord, DigitizeError> {
    let fail = |reason: String| DigitizeError::Frame { frame, reason };
    let seg = segment(hull, &p.segment, None, prior_axis, frame)?;
    let b = seg.body_frame;
    let sp = stroke_plane_frame(&b, p.body_to_stroke_plane_rad);
    let mut wings = [WingAngles::default(); 2];
    for (k, side) in Side::BOTH.iter().enumerate() {
        let h = p.hinge_body_m;
        let hinge = seg.body_centroid_m + b * Vector3::new(h[0], side.sign() * h[1], h[2]);
        let fit = fit_wing(
            &seg.wings[k],
            &hinge,
            p.outboard_min_m,
            p.segment.min_wing_voxels,
        )
        .ok_or_else(|| fail(format!("{} wing: too few outboard voxels", side.name())))?;
        let s = sp.transpose() * fit.span;
        let n = sp.transpose() * fit.normal;
        wings[k] = angles_from_axes(*side, &s, &n);
    }
    Ok(AngleRecord { frame, t_s, wings })
}

/// Body long axis per frame from the frames around it: the sign-aligned mean of the
/// unconstrained per-frame axes within `half_window` frames whose body group is at least as
/// elongated as the window's median (those are the frames where the wings are clear of
/// the body).
fn smoothed_axes(
    first: &[Option<(Vector3<f64>, f64)>],
    half_window: usize,
) -> Vec<Option<Vector3<f64>>> {
    (0..first.len())
        .map(|i| {
            let lo = i.saturating_sub(half_window);
            let hi = (i + half_window + 1).min(first.len());
            let win: Vec<(Vector3<f64>, f64)> = first[lo..hi].iter().flatten().copied().collect();
            if win.is_empty() {
                return None;
            }
            let mut el: Vec<f64> = win.iter().map(|w| w.1).collect();
            el.sort_by(f64::total_cmp);
            let med = el[el.len() / 2];
            let good: Vec<Vector3<f64>> = win.iter().filter(|w| w.1 >= med).map(|w| w.0).collect();
            let r = good[0];
            let sum: Vector3<f64> = good
                .iter()
                .map(|a| if a.dot(&r) < 0.0 { -a } else { *a })
                .sum();
            Some(sum.normalize())
        })
        .collect()
}

/// Digitizes frames `0..n`, getting each frame's masks from `masks(i)`. Two passes, each
/// parallel over frames: carving and an unconstrained body estimate, then segmentation and
/// fits with the body axis smoothed over `body_window_frames` (about one wingbeat).
/// Returns the records of the frames that worked and the errors of those that did not
/// (never filled in). Frames are processed in chunks of 64 so memory stays bounded.
pub fn digitize_sequence<F>(
    cams: &[Camera],
    n: usize,
    frame_rate_hz: f64,
    p: &DigitizeParams,
    body_window_frames: usize,
    masks: F,
    progress: &(dyn Fn() + Sync),
) -> (Vec<AngleRecord>, Vec<DigitizeError>)
where
    F: Fn(usize) -> Result<Vec<Mask>, DigitizeError> + Sync,
{
    let half = body_window_frames / 2;
    let chunk = 64.max(2 * half + 1);
    let mut ok = Vec::new();
    let mut bad = Vec::new();
    let mut start = 0;
    while start < n {
        // carve [start - half, end + half) so each kept frame sees its whole window
        let lo = start.saturating_sub(half);
        let end = (start + chunk).min(n);
        let hi = (end + half).min(n);
        let hulls: Vec<Result<Hull, DigitizeError>> = (lo..hi)
            .into_par_iter()
            .map(|i| masks(i).and_then(|m| carve_frame(cams, &m, p, i)))
            .collect();
        let first: Vec<Option<(Vector3<f64>, f64)>> = hulls
            .par_iter()
            .enumerate()
            .map(|(k, h)| {
                let h = h.as_ref().ok()?;
                let s = segment(h, &p.segment, None, None, lo + k).ok()?;
                Some((s.body_frame.column(0).into(), s.body_elongation))
            })
            .collect();
        let prior = smoothed_axes(&first, half);
        let fwd_hint = Vector3::from(p.segment.forward_hint);
        let res: Vec<Result<AngleRecord, DigitizeError>> = (start..end)
            .into_par_iter()
            .map(|i| {
                let k = i - lo;
                let axis = prior[k].map(|a| if a.dot(&fwd_hint) < 0.0 { -a } else { a });
                let r = match &hulls[k] {
                    Ok(h) => angles_from_hull(h, p, i, i as f64 / frame_rate_hz, axis),
                    Err(e) => Err(DigitizeError::Frame {
                        frame: i,
                        reason: e.to_string(),
                    }),
                };
                progress();
                r
            })
            .collect();
        for r in res {
            match r {
                Ok(a) => ok.push(a),
                Err(e) => bad.push(e),
            }
        }
        start = end;
    }
    (ok, bad)
}

const COLUMNS: [&str; 8] = [
    "frame",
    "t_s",
    "right_stroke_deg",
    "right_deviation_deg",
    "right_pitch_deg",
    "left_stroke_deg",
    "left_deviation_deg",
    "left_pitch_deg",
];

/// Writes angle records as CSV (degrees).
pub fn write_angles_csv(records: &[AngleRecord]) -> String {
    let mut s = COLUMNS.join(",");
    s.push('\n');
    for r in records {
        let mut row = vec![r.frame.to_string(), format!("{:.9e}", r.t_s)];
        for w in &r.wings {
            for a in [w.stroke_rad, w.deviation_rad, w.pitch_rad] {
                row.push(format!("{:.6}", a.to_degrees()));
            }
        }
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// Reads angle records written by [`write_angles_csv`].
pub fn read_angles_csv(text: &str) -> Result<Vec<AngleRecord>, DigitizeError> {
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let bad = |m: String| DigitizeError::Views(format!("angles file: {m}"));
    let header = rd.headers().map_err(|e| bad(e.to_string()))?.clone();
    let col: Vec<usize> = COLUMNS
        .iter()
        .map(|c| {
            header
                .iter()
                .position(|h| h == *c)
                .ok_or_else(|| bad(format!("missing column {c}")))
        })
        .collect::<Result<_, _>>()?;
    let mut out = Vec::new();
    for (line, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        let num = |k: usize| -> Result<f64, DigitizeError> {
            let s = rec.get(col[k]).unwrap_or("");
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    bad(format!(
                        "row {}: {} = {s:?} is not a finite number",
                        line + 2,
                        COLUMNS[k]
                    ))
                })
        };
        let w = |o: usize| -> Result<WingAngles, DigitizeError> {
            Ok(WingAngles {
                stroke_rad: num(o)?.to_radians(),
                deviation_rad: num(o + 1)?.to_radians(),
                pitch_rad: num(o + 2)?.to_radians(),
            })
        };
        out.push(AngleRecord {
            frame: num(0)? as usize,
            t_s: num(1)?,
            wings: [w(2)?, w(5)?],
        });
    }
    Ok(out)
}

/// Mean absolute errors of measured against true angles, deg.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Over all angles, wings and matched frames.
    pub mean_abs_error_deg: f64,
    /// Per `<wing>_<angle>` (e.g. `right_pitch`).
    pub per_angle_deg: BTreeMap<String, f64>,
    /// Frames compared (present in both files).
    pub frames_compared: usize,
    /// Truth frames missing from the measurement.
    pub frames_missing: usize,
}

/// Scores `measured` against `truth`, matching frames by index; pitch errors are taken
/// modulo 180 deg (a plane's orientation).
pub fn score(truth: &[AngleRecord], measured: &[AngleRecord]) -> Result<Score, DigitizeError> {
    let by_frame: BTreeMap<usize, &AngleRecord> = measured.iter().map(|r| (r.frame, r)).collect();
    let mut sums: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    let mut total = (0.0, 0usize);
    let mut missing = 0;
    let mut compared = 0;
    for t in truth {
        let Some(m) = by_frame.get(&t.frame) else {
            missing += 1;
            continue;
        };
        compared += 1;
        for (k, side) in Side::BOTH.iter().enumerate() {
            let (a, b) = (&t.wings[k], &m.wings[k]);
            let errs = [
                ("stroke", (a.stroke_rad - b.stroke_rad).abs()),
                ("deviation", (a.deviation_rad - b.deviation_rad).abs()),
                ("pitch", wrap_half_turn(a.pitch_rad - b.pitch_rad).abs()),
            ];
            for (name, e) in errs {
                let e = e.to_degrees();
                let s = sums
                    .entry(format!("{}_{name}", side.name()))
                    .or_insert((0.0, 0));
                s.0 += e;
                s.1 += 1;
                total.0 += e;
                total.1 += 1;
            }
        }
    }
    if compared == 0 {
        return Err(DigitizeError::NotEnoughData(
            "no frame appears in both the truth and the measurement".into(),
        ));
    }
    Ok(Score {
        mean_abs_error_deg: total.0 / total.1 as f64,
        per_angle_deg: sums
            .into_iter()
            .map(|(k, (s, n))| (k, s / n as f64))
            .collect(),
        frames_compared: compared,
        frames_missing: missing,
    })
}
