//! The per-frame measurement path (silhouettes -> hull -> groups -> planes -> angles), the
//! angle records it writes, and their scoring against ground truth.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::DigitizeError;
use crate::angles::{Side, WingAngles, angles_from_axes, stroke_plane_frame, wrap_half_turn};
use crate::camera::{Camera, triangulate};
use crate::carve::{CarveParams, Hull, carve_with_tables};
use crate::segment::{SegmentParams, body_estimate, segment};
use crate::silhouette::{Integral, Mask};
use crate::synth::{ChordTable, ModelInsect};
use crate::wing_fit::fit_wing;
use crate::wing_fit::refine::{PlateProblem, Targets};

/// Default voxel edge, in pixel footprints at the insect. The wing angles are fitted to the
/// silhouettes themselves, pixel by pixel (see [`crate::wing_fit::refine`]); the voxels
/// only find the body and start each wing's fit, and two pixels do that as well as one at
/// an eighth of the voxels. Mean wing-angle error on the synthetic benchmark at 2 px (1 px):
/// Drosophila over 64 frames 0.43 (0.45) deg, with the occlusion 1.34 (1.31) deg,
/// Calliphora 0.74 (0.62) deg; digitizing is 4.7 times faster (see the `throughput`
/// benchmark).
pub const DEFAULT_VOXEL_PIXELS: f64 = 2.0;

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
    /// Morphology prior (body template, wing planform), when the silhouettes should be
    /// used to refine the wing angles (see [`crate::wing_fit::refine`]).
    pub morphology: Option<ModelInsect>,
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
                min_wing_voxels: min_wing_voxels(m.wing_length_m, voxel_m),
                forward_hint: [1.0, 0.0, 0.0],
                right_hint: [0.0, 1.0, 0.0],
                wing_seed_distance_m: 0.6 * m.wing_length_m,
                body_ellipsoids: vec![m.head, m.thorax, m.abdomen],
            },
            hinge_body_m: m.hinge_body_m,
            outboard_min_m: 0.3 * m.wing_length_m,
            body_to_stroke_plane_rad: m.body_to_stroke_plane_rad(),
            morphology: Some(m.clone()),
        }
    }
}

/// Fewest voxels a wing group (and a wing's outboard part) may have: the volume of 20
/// voxels of R/100 (a patch of a wing one voxel thick, well under a hundredth of it), but
/// at least 8 (a 2 x 2 x 2 block), so that the plane fit has points off any one line.
fn min_wing_voxels(wing_length_m: f64, voxel_m: f64) -> usize {
    let fine = wing_length_m / 100.0;
    (20.0 * (fine / voxel_m).powi(3)).round().max(8.0) as usize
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
    let sats: Vec<Integral> = masks.iter().map(Integral::new).collect();
    search_centre_of(cams, &sats)
}

/// [`search_centre`] from the silhouettes' summed-area tables (which hold the centroids).
fn search_centre_of(cams: &[Camera], sats: &[Integral]) -> Option<Vector3<f64>> {
    let rays: Vec<_> = cams
        .iter()
        .zip(sats)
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

/// Digitizes one frame, given the body (origin, long axis) expected there (if known).
pub fn digitize_frame(
    cams: &[Camera],
    masks: &[Mask],
    p: &DigitizeParams,
    frame: usize,
    t_s: f64,
    prior: Option<(Vector3<f64>, Vector3<f64>)>,
) -> Result<AngleRecord, DigitizeError> {
    let carved = carve_frame(cams, masks, p, frame)?;
    let chord = p.morphology.as_ref().map(ModelInsect::chord_table);
    let f = fit_frame(cams, &carved, chord.as_ref(), p, frame, t_s, prior)?;
    match unfitted_wing(&f) {
        Some(e) => Err(e),
        None => Ok(f.record),
    }
}

/// The error of a frame in which a wing has no candidate pose: its hull was too thin for a
/// plane and no neighbouring frame gave it a start.
fn unfitted_wing(f: &FrameFit) -> Option<DigitizeError> {
    let k = f.cands.iter().position(Vec::is_empty)?;
    Some(DigitizeError::Frame {
        frame: f.record.frame,
        reason: format!(
            "{} wing: too few outboard voxels for a plane, and no neighbouring frame's pose to \
             start from",
            Side::BOTH[k].name()
        ),
    })
}

/// One frame's silhouettes as summed-area tables (all the wing refinement needs of them,
/// so the masks themselves are dropped once carved) and the hull carved from them.
struct Carved {
    sats: Vec<Integral>,
    hull: Hull,
}

/// Carves one frame's hull around its triangulated silhouette centroid.
fn carve_frame(
    cams: &[Camera],
    masks: &[Mask],
    p: &DigitizeParams,
    frame: usize,
) -> Result<Carved, DigitizeError> {
    let sats: Vec<Integral> = masks.iter().map(Integral::new).collect();
    let centre = search_centre_of(cams, &sats).ok_or_else(|| DigitizeError::Frame {
        frame,
        reason: "no silhouette in two views".into(),
    })?;
    let hull = carve_with_tables(cams, masks, &sats, &centre, &p.carve)?;
    Ok(Carved { sats, hull })
}

/// What the silhouette refinement of one wing needs besides the images.
struct WingContext {
    stroke_plane: nalgebra::Matrix3<f64>,
    hinge_m: Vector3<f64>,
    targets: Targets,
    side: Side,
    wing_length_m: f64,
    r_min_frac: f64,
}

/// One frame's fit: the record, each wing's candidates and refinement context.
struct FrameFit {
    record: AngleRecord,
    cands: [Candidates; 2],
    context: [Option<WingContext>; 2],
}

impl WingContext {
    fn problem<'a>(
        &'a self,
        cams: &'a [Camera],
        sats: &'a [Integral],
        chord: &'a ChordTable,
    ) -> PlateProblem<'a> {
        PlateProblem {
            cams,
            sats,
            targets: &self.targets,
            stroke_plane: self.stroke_plane,
            hinge_m: self.hinge_m,
            side: self.side,
            chord,
            wing_length_m: self.wing_length_m,
            r_min_frac: self.r_min_frac,
        }
    }
}

/// Segmentation, wing fits and angles of one carved frame, with each wing's candidates.
fn fit_frame(
    cams: &[Camera],
    carved: &Carved,
    chord: Option<&ChordTable>,
    p: &DigitizeParams,
    frame: usize,
    t_s: f64,
    prior: Option<(Vector3<f64>, Vector3<f64>)>,
) -> Result<FrameFit, DigitizeError> {
    let fail = |reason: String| DigitizeError::Frame { frame, reason };
    let hull = &carved.hull;
    let seg = segment(hull, &p.segment, None, prior, frame)?;
    let b = seg.body_frame;
    let sp = stroke_plane_frame(&b, p.body_to_stroke_plane_rad);
    let mut wings = [WingAngles::default(); 2];
    let mut cands: [Candidates; 2] = [Vec::new(), Vec::new()];
    let mut context: [Option<WingContext>; 2] = [None, None];
    for (k, side) in Side::BOTH.iter().enumerate() {
        let h = p.hinge_body_m;
        let hinge = seg.body_origin_m + b * Vector3::new(h[0], side.sign() * h[1], h[2]);
        let hull_angles = fit_wing(
            &seg.wings[k],
            &hinge,
            p.outboard_min_m,
            p.segment.min_wing_voxels,
        )
        .map(|fit| {
            let s = sp.transpose() * fit.span;
            let n = sp.transpose() * fit.normal;
            angles_from_axes(*side, &s, &n)
        });
        let too_few = || fail(format!("{} wing: too few outboard voxels", side.name()));
        let (Some(m), Some(chord)) = (&p.morphology, chord) else {
            wings[k] = hull_angles.ok_or_else(too_few)?;
            cands[k] = vec![(wings[k], 0.0)];
            continue;
        };
        let outboard: Vec<Vector3<f64>> = seg.wings[k]
            .iter()
            .filter(|v| (*v - hinge).norm() >= p.outboard_min_m)
            .copied()
            .collect();
        let ctx = WingContext {
            stroke_plane: sp,
            hinge_m: hinge,
            targets: Targets::new(cams, &outboard),
            side: *side,
            wing_length_m: m.wing_length_m,
            r_min_frac: p.outboard_min_m / m.wing_length_m,
        };
        // A wing whose hull is too thin for a plane (edge-on, and partly lost to blur in a
        // view) has no candidates of its own; the exchange with the neighbouring frames
        // (see `exchange_candidates`) may start it from theirs.
        if let Some(a) = hull_angles {
            cands[k] = ctx.problem(cams, &carved.sats, chord).refine(a);
            wings[k] = cands[k].first().map_or(a, |c| c.0);
        }
        context[k] = Some(ctx);
    }
    Ok(FrameFit {
        record: AngleRecord { frame, t_s, wings },
        cands,
        context,
    })
}

/// Score below a frame's best within which a wing candidate stays admissible for the
/// continuity pass (the score is coverage + inside, at most 2; 0.05 is about the spread
/// between a plate and its mirror image when both fit the silhouettes).
const CONTINUITY_TOLERANCE: f64 = 0.05;

/// Fraction of the sequence's median best score below which a wing's best plate counts as
/// not explaining the silhouettes, and the frame is reported instead of kept. The score is
/// coverage + inside, each averaged over the three views: a wing missing from one view
/// costs the right plate at most a third of each term (a typical best of 1.75 falls to
/// about 1.2), so a best below half the typical is inconsistent with more than one view.
const POOR_FIT_FRACTION: f64 = 0.5;

/// Pitch separation (mod 180 deg) below which two candidates count as the same branch.
const SAME_BRANCH_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// Stroke or deviation separation below which two candidates count as the same pose: a
/// wing's stroke moves at most 2 pi f Phi per second, 13.4 deg per frame for the
/// Drosophila benchmark (f = 200 Hz, Phi = 74.9 deg) at 7002 frames/s, so neighbouring
/// frames' candidates of one pose lie within this.
const SAME_POSE_RAD: f64 = 20.0 * std::f64::consts::PI / 180.0;

/// Whether candidates `a` and `b` are one branch of one pose, with the separations above
/// scaled by `scale`.
fn same_branch(a: &WingAngles, b: &WingAngles, scale: f64) -> bool {
    wrap_half_turn(a.pitch_rad - b.pitch_rad).abs() <= scale * SAME_BRANCH_RAD
        && (a.stroke_rad - b.stroke_rad).abs() <= scale * SAME_POSE_RAD
        && (a.deviation_rad - b.deviation_rad).abs() <= scale * SAME_POSE_RAD
}

/// Candidate exchange between consecutive frames of a chunk (forward, then backward):
/// each admissible candidate of a neighbour whose branch frame `i` lacks (see
/// [`same_branch`]) is refined in frame `i` by descent from the neighbour's angles and
/// added. The per-frame pitch scan can miss the true branch altogether near stroke
/// reversal (where a plate and its mirror image fit three orthogonal silhouettes almost
/// equally), and where an occlusion adds hull around a wing the hull's plane, the scan's
/// start, can be tens of degrees off in stroke; a wing cannot move that far in 1/7002 s,
/// so the neighbour's pose is a better start there. Only missing poses cost a refinement,
/// so the common case adds no silhouette evaluations.
fn exchange_candidates(
    cams: &[Camera],
    chord: Option<&ChordTable>,
    frames: &mut [(Option<&[Integral]>, Option<FrameFit>)],
) {
    let Some(chord) = chord else {
        return;
    };
    let n = frames.len();
    let frame_no =
        |f: &(Option<&[Integral]>, Option<FrameFit>)| f.1.as_ref().map(|x| x.record.frame);
    let order: Vec<(usize, usize)> = (1..n)
        .map(|i| (i - 1, i))
        .chain((0..n.saturating_sub(1)).rev().map(|i| (i + 1, i)))
        .collect();
    for (j, i) in order {
        let (Some(a), Some(b)) = (frame_no(&frames[j]), frame_no(&frames[i])) else {
            continue;
        };
        if a.abs_diff(b) != 1 {
            continue;
        }
        let fj = frames[j].1.as_ref().expect("checked above");
        let starts: [Vec<WingAngles>; 2] = std::array::from_fn(|k| {
            let best = fj.cands[k].first().map_or(0.0, |c| c.1);
            fj.cands[k]
                .iter()
                .filter(|c| c.1 >= best - CONTINUITY_TOLERANCE)
                .map(|c| c.0)
                .collect()
        });
        offer(cams, chord, &mut frames[i], &starts);
    }
    // Where a frame's silhouettes hold little of a wing (edge-on and thinned by blur in a
    // view, mid-rotation) neither neighbour's pose may lie in the basin of the right one,
    // while the pose half way between them does (a wing's angles change smoothly over
    // three frames): that is offered too.
    for i in 1..n.saturating_sub(1) {
        let nos = [i - 1, i, i + 1].map(|k| frame_no(&frames[k]));
        let [Some(x), Some(y), Some(z)] = nos else {
            continue;
        };
        if y != x + 1 || z != y + 1 {
            continue;
        }
        let (before, after) = (
            frames[i - 1].1.as_ref().expect("checked above"),
            frames[i + 1].1.as_ref().expect("checked above"),
        );
        let starts: [Vec<WingAngles>; 2] =
            std::array::from_fn(
                |k| match (before.cands[k].first(), after.cands[k].first()) {
                    (Some(a), Some(b)) => vec![WingAngles {
                        stroke_rad: 0.5 * (a.0.stroke_rad + b.0.stroke_rad),
                        deviation_rad: 0.5 * (a.0.deviation_rad + b.0.deviation_rad),
                        pitch_rad: a.0.pitch_rad
                            + 0.5 * wrap_half_turn(b.0.pitch_rad - a.0.pitch_rad),
                    }],
                    _ => Vec::new(),
                },
            );
        offer(cams, chord, &mut frames[i], &starts);
    }
}

/// Refines in `frame` each start of `starts` (per wing) whose pose the frame's candidates
/// lack (see [`same_branch`]), by descent on the frame's silhouettes, and adds the results.
fn offer(
    cams: &[Camera],
    chord: &ChordTable,
    frame: &mut (Option<&[Integral]>, Option<FrameFit>),
    starts: &[Vec<WingAngles>; 2],
) {
    let (Some(sats), Some(fi)) = (frame.0, &mut frame.1) else {
        return;
    };
    for (k, starts) in starts.iter().enumerate() {
        let Some(ctx) = &fi.context[k] else {
            continue;
        };
        let missing: Vec<WingAngles> = starts
            .iter()
            .filter(|c| fi.cands[k].iter().all(|d| !same_branch(c, &d.0, 1.0)))
            .copied()
            .collect();
        if missing.is_empty() {
            continue;
        }
        let new = ctx.problem(cams, sats, chord).refine_from(&missing);
        for c in new {
            if fi.cands[k].iter().all(|d| !same_branch(&c.0, &d.0, 0.5)) {
                fi.cands[k].push(c);
            }
        }
        fi.cands[k].sort_by(|a, b| b.1.total_cmp(&a.1));
        fi.record.wings[k] = fi.cands[k].first().map_or(fi.record.wings[k], |c| c.0);
    }
}

/// Candidate angles of one wing with their silhouette scores, best first.
pub type Candidates = Vec<(WingAngles, f64)>;

/// The median over frames of each frame's best candidate score (0 without candidates): a
/// typical frame's evidence, against which weak frames are judged.
fn median_best<'a>(frames: impl Iterator<Item = &'a Candidates>) -> f64 {
    let mut bests: Vec<f64> = frames.filter_map(|c| c.first()).map(|x| x.1).collect();
    bests.sort_by(f64::total_cmp);
    bests.get(bests.len() / 2).copied().unwrap_or(0.0)
}

/// Picks one candidate per frame so that the angle history is as continuous as possible
/// (least total absolute change in rad, pitch modulo 180 deg) plus 10 rad per unit of
/// score given up against the frame's best, among candidates scoring within a tolerance
/// of it: a Viterbi pass over consecutive frames.
///
/// The tolerance is `tolerance` plus how far the frame's best falls short of the median
/// best over the run. A frame whose best plate explains the silhouettes that much worse
/// than a typical frame (a wing seen edge-on and lost to blur in one view, an occlusion)
/// has its evidence weakened by about as much, so candidates within that distance are not
/// told apart by it and continuity decides among them.
pub fn resolve_by_continuity(cands: &[Candidates], tolerance: f64) -> Vec<WingAngles> {
    let typical = median_best(cands.iter());
    let adm: Vec<Vec<(WingAngles, f64)>> = cands
        .iter()
        .map(|c| {
            let best = c.first().map(|x| x.1).unwrap_or(0.0);
            let tol = tolerance + (typical - best).max(0.0);
            c.iter()
                .filter(|x| x.1 >= best - tol)
                .map(|x| (x.0, 10.0 * (best - x.1)))
                .collect()
        })
        .collect();
    let dist = |a: &(WingAngles, f64), b: &(WingAngles, f64)| {
        let (a, b) = (&a.0, &b.0);
        (a.stroke_rad - b.stroke_rad).abs()
            + (a.deviation_rad - b.deviation_rad).abs()
            + wrap_half_turn(a.pitch_rad - b.pitch_rad).abs()
    };
    let mut cost: Vec<Vec<f64>> = Vec::with_capacity(adm.len());
    let mut back: Vec<Vec<usize>> = Vec::with_capacity(adm.len());
    for (i, a) in adm.iter().enumerate() {
        if i == 0 {
            cost.push(a.iter().map(|x| x.1).collect());
            back.push(vec![0; a.len()]);
            continue;
        }
        let (mut c, mut b) = (Vec::new(), Vec::new());
        for x in a {
            let (j, v) = adm[i - 1]
                .iter()
                .enumerate()
                .map(|(j, y)| (j, cost[i - 1][j] + dist(x, y) + x.1))
                .min_by(|p, q| p.1.total_cmp(&q.1))
                .unwrap_or((0, 0.0));
            c.push(v);
            b.push(j);
        }
        cost.push(c);
        back.push(b);
    }
    let mut out = vec![WingAngles::default(); adm.len()];
    let Some(last) = cost.last() else {
        return out;
    };
    let mut k = last
        .iter()
        .enumerate()
        .min_by(|p, q| p.1.total_cmp(q.1))
        .map(|(k, _)| k)
        .unwrap_or(0);
    for i in (0..adm.len()).rev() {
        out[i] = adm[i][k].0;
        k = back[i][k];
    }
    out
}

/// Consecutive frames per block of the body pass: one full body search per block, local
/// searches seeded from the previous estimate for the rest (blocks run in parallel). A
/// seeded search stays near its seed where the template's score is flat, so a chain of
/// them drifts: with blocks of 32 frames (16 estimates) the body axis wandered up to 4.5
/// deg from the truth against 0.3-4 deg for full searches, and the mean wing-angle error
/// over 64 benchmark frames was 0.81 deg; with blocks of 8 it is 0.43 deg, for 12 % more
/// time.
pub const SEED_BLOCK_FRAMES: usize = 8;

/// Frames between body estimates in the body pass (frames whose index is a multiple of
/// this). The body pose a frame is digitized with is a line fitted through the estimates
/// of the frames around it where the wings are clear of the body (see `smoothed_poses`),
/// and a body moves smoothly over a wingbeat (35 frames of the 7002 frames/s benchmark),
/// so every second frame gives that line enough estimates at half the cost. (Every fourth
/// frame was too few: over two wingbeats of the benchmark the mean error rose from 0.77 to
/// 1.00 deg, and to 1.59 deg in the last 16 frames, where the window is one-sided; every
/// frame gives 0.74 deg.) A divisor of [`SEED_BLOCK_FRAMES`].
pub const BODY_STRIDE: usize = 2;

/// One frame's unconstrained body estimate: origin, long axis, template fill.
type BodyEstimate = (Vector3<f64>, Vector3<f64>, f64);

/// Body (origin, long axis) per frame from the frames around it. Within `half_window`
/// frames, the frames whose template is wholly filled (fill at least the window's best less
/// 0.5 %) are the ones where the wings are clear of the body; their axes are averaged
/// (sign-aligned) and their origins fitted by a straight line in time (steady flight over a
/// wingbeat), evaluated at the frame (or at the nearest of those frames, if it lies beyond
/// them).
fn smoothed_poses(
    first: &[Option<BodyEstimate>],
    half_window: usize,
) -> Vec<Option<(Vector3<f64>, Vector3<f64>)>> {
    (0..first.len())
        .map(|i| {
            let lo = i.saturating_sub(half_window);
            let hi = (i + half_window + 1).min(first.len());
            let win: Vec<(f64, Vector3<f64>, Vector3<f64>, f64)> = (lo..hi)
                .filter_map(|k| first[k].map(|(o, a, f)| (k as f64 - i as f64, o, a, f)))
                .collect();
            let top = win.iter().map(|w| w.3).fold(f64::MIN, f64::max);
            let good: Vec<_> = win.iter().filter(|w| w.3 >= top - 0.005).collect();
            let r = good.first()?.2;
            let axis: Vector3<f64> = good
                .iter()
                .map(|w| if w.2.dot(&r) < 0.0 { -w.2 } else { w.2 })
                .sum();
            let n = good.len() as f64;
            let tm = good.iter().map(|w| w.0).sum::<f64>() / n;
            let om = good.iter().map(|w| w.1).sum::<Vector3<f64>>() / n;
            let stt = good.iter().map(|w| (w.0 - tm).powi(2)).sum::<f64>();
            // the line is evaluated at the frame, or at the nearest estimate's time when the
            // frame lies beyond them (near either end of the sequence): a slope fitted to
            // a few estimates on one side is not extrapolated
            let t_lo = good.iter().map(|w| w.0).fold(f64::MAX, f64::min);
            let t_hi = good.iter().map(|w| w.0).fold(f64::MIN, f64::max);
            let origin = if stt > 0.0 {
                let slope = good
                    .iter()
                    .map(|w| (w.1 - om) * (w.0 - tm))
                    .sum::<Vector3<f64>>()
                    / stt;
                om + slope * (0.0f64.clamp(t_lo, t_hi) - tm)
            } else {
                om
            };
            Some((origin, axis.normalize()))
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
    // Hulls and body estimates of frames `lo..lo + hulls.len()`, kept from one chunk to the
    // next so the margin a chunk shares with the one before is carved and body-fitted once.
    let mut hulls: Vec<Result<Carved, DigitizeError>> = Vec::new();
    let chord = p.morphology.as_ref().map(ModelInsect::chord_table);
    let mut first: Vec<Option<BodyEstimate>> = Vec::new();
    let mut lo = 0;
    let mut start = 0;
    while start < n {
        // frames [start - half, end + half) so each kept frame sees its whole window
        let new_lo = start.saturating_sub(half);
        let end = (start + chunk).min(n);
        let hi = (end + half).min(n);
        let drop = (new_lo - lo).min(hulls.len());
        hulls.drain(..drop);
        first.drain(..drop);
        lo = new_lo;
        let have = lo + hulls.len();
        hulls.par_extend(
            (have..hi)
                .into_par_iter()
                .map(|i| masks(i).and_then(|m| carve_frame(cams, &m, p, i))),
        );
        // Unconstrained body estimates of the new frames (every BODY_STRIDE-th), in
        // parallel blocks of consecutive frames aligned on multiples of SEED_BLOCK_FRAMES
        // (so a frame's estimate does not depend on where the chunks fall): the first
        // estimate of a block (or one after a failure) gets the full search, the others a
        // local search seeded from the estimate before (see `segment_seeded`); the wing
        // split waits for the second pass.
        let blocks: Vec<(usize, usize)> = {
            let mut b = Vec::new();
            let mut s = have;
            while s < hi {
                let e = ((s / SEED_BLOCK_FRAMES + 1) * SEED_BLOCK_FRAMES).min(hi);
                b.push((s, e));
                s = e;
            }
            b
        };
        let carried_seed = (lo..have)
            .rev()
            .find(|f| f % BODY_STRIDE == 0)
            .and_then(|f| first[f - lo]);
        let new_first: Vec<Option<BodyEstimate>> = blocks
            .into_par_iter()
            .flat_map_iter(|(s, e)| {
                let mut prev = if s % SEED_BLOCK_FRAMES == 0 {
                    None
                } else {
                    carried_seed
                };
                let mut out = Vec::with_capacity(e - s);
                for i in s..e {
                    if i % BODY_STRIDE != 0 {
                        out.push(None);
                        continue;
                    }
                    let est = hulls[i - lo].as_ref().ok().and_then(|c| {
                        let seed = prev.map(|(o, a, f)| ((o, a), f));
                        let (o, b, f) = body_estimate(&c.hull, &p.segment, seed, i).ok()?;
                        Some((o, b.column(0).into(), f))
                    });
                    prev = est;
                    out.push(est);
                }
                out
            })
            .collect();
        first.extend(new_first);
        let prior = smoothed_poses(&first, half);
        let fwd_hint = Vector3::from(p.segment.forward_hint);
        let res: Vec<Result<FrameFit, DigitizeError>> = (start..end)
            .into_par_iter()
            .map(|i| {
                let k = i - lo;
                let pose = prior[k].map(|(o, a)| (o, if a.dot(&fwd_hint) < 0.0 { -a } else { a }));
                let r = match &hulls[k] {
                    Ok(c) => fit_frame(
                        cams,
                        c,
                        chord.as_ref(),
                        p,
                        i,
                        i as f64 / frame_rate_hz,
                        pose,
                    ),
                    Err(e) => Err(DigitizeError::Frame {
                        frame: i,
                        reason: e.to_string(),
                    }),
                };
                progress();
                r
            })
            .collect();
        let mut fits: Vec<(Option<&[Integral]>, Option<FrameFit>)> = Vec::with_capacity(res.len());
        for (k, r) in res.into_iter().enumerate() {
            let sats = hulls[start - lo + k]
                .as_ref()
                .ok()
                .map(|c| c.sats.as_slice());
            match r {
                Ok(f) => fits.push((sats, Some(f))),
                Err(e) => bad.push(e),
            }
        }
        exchange_candidates(cams, chord.as_ref(), &mut fits);
        for f in &mut fits {
            if let Some(e) = f.1.as_ref().and_then(unfitted_wing) {
                bad.push(e);
                f.1 = None;
            }
        }
        ok.extend(
            fits.into_iter()
                .filter_map(|f| f.1)
                .map(|f| (f.record, f.cands)),
        );
        start = end;
    }
    // Frames where a wing's best plate explains the silhouettes far worse than in the
    // sequence's typical frame are reported, not kept.
    let typical: [f64; 2] = std::array::from_fn(|k| median_best(ok.iter().map(|r| &r.1[k])));
    ok.retain(|r| {
        let poor = (0..2).find(|&k| {
            r.1[k]
                .first()
                .is_some_and(|c| c.1 < POOR_FIT_FRACTION * typical[k])
        });
        if let Some(k) = poor {
            bad.push(DigitizeError::Frame {
                frame: r.0.frame,
                reason: format!(
                    "{} wing: the best plate scores {:.2} against the sequence's median {:.2} \
                     (below {POOR_FIT_FRACTION} of it: the wing is missing from a view)",
                    Side::BOTH[k].name(),
                    r.1[k][0].1,
                    typical[k]
                ),
            });
        }
        poor.is_none()
    });
    bad.sort_by_key(|e| match e {
        DigitizeError::Frame { frame, .. } => *frame,
        _ => usize::MAX,
    });
    // Mirror-image ambiguities resolved by continuity through runs of consecutive frames.
    let mut i = 0;
    while i < ok.len() {
        let mut j = i + 1;
        while j < ok.len() && ok[j].0.frame == ok[j - 1].0.frame + 1 {
            j += 1;
        }
        for k in 0..2 {
            let c: Vec<Candidates> = ok[i..j].iter().map(|r| r.1[k].clone()).collect();
            for (r, a) in ok[i..j]
                .iter_mut()
                .zip(resolve_by_continuity(&c, CONTINUITY_TOLERANCE))
            {
                r.0.wings[k] = a;
            }
        }
        i = j;
    }
    (ok.into_iter().map(|r| r.0).collect(), bad)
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
        // A frame index is a whole number; 2^53 is where f64 stops holding every one.
        let frame = num(0)?;
        if !(frame >= 0.0 && frame.fract() == 0.0 && frame <= 9_007_199_254_740_992.0) {
            return Err(bad(format!(
                "row {}: frame = {frame} is not a whole number from 0 to 2^53",
                line + 2
            )));
        }
        out.push(AngleRecord {
            frame: frame as usize,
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
