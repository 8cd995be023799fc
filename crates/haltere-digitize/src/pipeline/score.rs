//! Scoring measured angles against the truth of a synthetic benchmark.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::*;
use crate::DigitizeError;
use crate::angles::{Side, wrap_half_turn};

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
