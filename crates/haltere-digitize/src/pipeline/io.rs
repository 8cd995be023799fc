//! The angles CSV: one row per frame, stroke, deviation and pitch of each wing.

use serde::{Deserialize, Serialize};

use crate::DigitizeError;
use crate::angles::WingAngles;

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

pub(super) const COLUMNS: [&str; 8] = [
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
