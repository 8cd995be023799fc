//! Silhouettes: binary masks from image sequences by background subtraction, threshold and
//! morphological clean-up (Faruque 2011, sec 2.3.2), with a summed-area table for fast
//! rectangle queries during carving.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::DigitizeError;

/// A binary image, row-major, row 0 at the top of the image file.
#[derive(Debug, Clone, PartialEq)]
pub struct Mask {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `true` where the animal is.
    pub data: Vec<bool>,
}

impl Mask {
    /// A mask from a per-pixel predicate on the row-major index.
    pub fn from_fn(width: u32, height: u32, f: impl Fn(usize) -> bool) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            data: (0..n).map(f).collect(),
        }
    }

    /// Value at (col, row); outside the image is background.
    pub fn get(&self, col: i64, row: i64) -> bool {
        col >= 0
            && row >= 0
            && (col as u32) < self.width
            && (row as u32) < self.height
            && self.data[row as usize * self.width as usize + col as usize]
    }

    /// Number of foreground pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }

    /// Centroid (col, row) of the foreground, pixel-centre coordinates.
    pub fn centroid(&self) -> Option<(f64, f64)> {
        let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
        let w = self.width as usize;
        for (i, _) in self.data.iter().enumerate().filter(|(_, b)| **b) {
            n += 1;
            sx += (i % w) as f64 + 0.5;
            sy += (i / w) as f64 + 0.5;
        }
        (n > 0).then(|| (sx / n as f64, sy / n as f64))
    }

    /// Binary erosion then dilation (opening) with a 3x3 square, `passes` times each:
    /// removes isolated noise pixels narrower than 2 * passes + 1.
    pub fn open(&self, passes: usize) -> Self {
        let mut m = self.clone();
        for _ in 0..passes {
            m = m.morph(false);
        }
        for _ in 0..passes {
            m = m.morph(true);
        }
        m
    }

    /// Binary dilation then erosion (closing) with a 3x3 square: fills pinholes.
    pub fn close(&self, passes: usize) -> Self {
        let mut m = self.clone();
        for _ in 0..passes {
            m = m.morph(true);
        }
        for _ in 0..passes {
            m = m.morph(false);
        }
        m
    }

    fn morph(&self, dilate: bool) -> Self {
        let w = self.width as i64;
        Self::from_fn(self.width, self.height, |i| {
            let (c, r) = (i as i64 % w, i as i64 / w);
            let mut any = false;
            let mut all = true;
            for dr in -1..=1 {
                for dc in -1..=1 {
                    let v = self.get(c + dc, r + dr);
                    any |= v;
                    all &= v;
                }
            }
            if dilate { any } else { all }
        })
    }
}

/// Summed-area table of a mask: O(1) count of foreground pixels in any rectangle. The
/// table covers only the bounding box of the foreground (counts outside it are zero), so
/// building it costs the silhouette's extent, not the image's.
#[derive(Debug, Clone)]
pub struct Integral {
    w: usize,
    h: usize,
    /// Bounding box of the foreground: first column and row, width and height.
    c0: usize,
    r0: usize,
    bw: usize,
    bh: usize,
    s: Vec<u32>,
    /// Foreground centroid (col, row), pixel-centre coordinates.
    centroid: Option<(f64, f64)>,
}

impl Integral {
    /// Builds the table.
    pub fn new(m: &Mask) -> Self {
        let (w, h) = (m.width as usize, m.height as usize);
        let (mut c0, mut c1, mut r0, mut r1) = (w, 0, h, 0);
        for (r, row) in m.data.chunks(w.max(1)).enumerate() {
            // most rows are empty: an OR over the row (no early exit, so it vectorizes)
            // settles those before the searches from either end
            if !row.iter().fold(false, |acc, &x| acc | x) {
                continue;
            }
            if let (Some(a), Some(b)) = (row.iter().position(|&x| x), row.iter().rposition(|&x| x))
            {
                c0 = c0.min(a);
                c1 = c1.max(b + 1);
                r0 = r0.min(r);
                r1 = r1.max(r + 1);
            }
        }
        let (bw, bh) = (c1.saturating_sub(c0), r1.saturating_sub(r0));
        let mut s = vec![0u32; (bw + 1) * (bh + 1)];
        let (mut sc, mut sr) = (0.0, 0.0);
        for r in 0..bh {
            let mut row = 0u32;
            let mut col_sum = 0u64;
            for c in 0..bw {
                let f = u32::from(m.data[(r + r0) * w + c + c0]);
                row += f;
                col_sum += u64::from(f) * c as u64;
                s[(r + 1) * (bw + 1) + c + 1] = s[r * (bw + 1) + c + 1] + row;
            }
            sc += col_sum as f64 + f64::from(row) * (c0 as f64 + 0.5);
            sr += f64::from(row) * ((r + r0) as f64 + 0.5);
        }
        let n = s[bh * (bw + 1) + bw];
        let centroid = (n > 0).then(|| (sc / f64::from(n), sr / f64::from(n)));
        Self {
            w,
            h,
            c0,
            r0,
            bw,
            bh,
            s,
            centroid,
        }
    }

    /// Centroid (col, row) of the foreground, pixel-centre coordinates (as
    /// [`Mask::centroid`]), computed with the table.
    pub fn centroid(&self) -> Option<(f64, f64)> {
        self.centroid
    }

    /// Foreground pixels in columns `c0..c1` and rows `r0..r1` (clipped to the image).
    pub fn count(&self, c0: i64, c1: i64, r0: i64, r1: i64) -> u32 {
        // clip to the foreground's bounding box, in its own coordinates
        let cl = |v: i64, off: usize, hi: usize| (v - off as i64).clamp(0, hi as i64) as usize;
        let (c0, c1, r0, r1) = (
            cl(c0, self.c0, self.bw),
            cl(c1, self.c0, self.bw),
            cl(r0, self.r0, self.bh),
            cl(r1, self.r0, self.bh),
        );
        if c1 <= c0 || r1 <= r0 {
            return 0;
        }
        let i = |r: usize, c: usize| self.s[r * (self.bw + 1) + c];
        i(r1, c1) + i(r0, c0) - i(r0, c1) - i(r1, c0)
    }

    /// Image width.
    pub fn width(&self) -> usize {
        self.w
    }

    /// Image height.
    pub fn height(&self) -> usize {
        self.h
    }
}

/// How to separate the animal from the background.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SilhouetteParams {
    /// A pixel is foreground when it is darker than the background by more than this
    /// fraction of the background-to-darkest range.
    pub threshold_fraction: f64,
    /// Opening passes (3x3) to remove noise. Off by default: an opening also erases
    /// features one or two pixels wide, which is what a wing seen edge-on is.
    pub open_passes: usize,
    /// Closing passes (3x3) to fill pinholes.
    pub close_passes: usize,
}

impl Default for SilhouetteParams {
    fn default() -> Self {
        Self {
            threshold_fraction: 0.5,
            open_passes: 0,
            close_passes: 1,
        }
    }
}

/// A grey image as f32 (8- and 16-bit sources scaled to 0-1).
#[derive(Debug, Clone)]
pub struct Grey {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Row-major values in [0, 1].
    pub data: Vec<f32>,
}

/// Reads a PNG or TIFF (8 or 16 bit, grey or colour -> luma) as a grey image.
pub fn read_grey(path: &Path) -> Result<Grey, DigitizeError> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| DigitizeError::Io {
        path: shown.clone(),
        source,
    })?;
    grey_from_bytes(&bytes, &shown)
}

/// Decodes a PNG or TIFF held in memory (the format is recognised from its first bytes) as
/// a grey image, as [`read_grey`] does for a file; `source` names it in errors.
///
/// # Errors
/// [`DigitizeError::Image`] naming the source when the bytes are not a PNG or TIFF the
/// decoder reads (within its default memory limits), or when a floating-point image has a
/// pixel outside [0, 1] (NaN included).
pub fn grey_from_bytes(bytes: &[u8], source: &str) -> Result<Grey, DigitizeError> {
    let err = |message: String| DigitizeError::Image {
        path: source.to_string(),
        message,
    };
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))?;
    // The TIFF decoder (tiff 0.10.3) indexes an empty SampleFormat tag and panics: a
    // malformed frame must be an error, not the end of the run.
    let img = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| reader.decode()))
        .map_err(|_| err("the decoder failed on a malformed file".into()))?
        .map_err(|e| err(e.to_string()))?;
    let g = img.to_luma32f();
    let (width, height) = (g.width(), g.height());
    let data = g.into_raw();
    if let Some(i) = data.iter().position(|v| !(0.0..=1.0).contains(v)) {
        let w = width.max(1) as usize;
        return Err(err(format!(
            "pixel (column {}, row {}) has grey value {}, outside [0, 1]",
            i % w,
            i / w,
            data[i]
        )));
    }
    Ok(Grey {
        width,
        height,
        data,
    })
}

/// Writes an 8-bit grey PNG.
pub fn write_png(path: &Path, width: u32, height: u32, data: &[u8]) -> Result<(), DigitizeError> {
    image::save_buffer(path, data, width, height, image::ExtendedColorType::L8).map_err(|e| {
        DigitizeError::Image {
            path: path.display().to_string(),
            message: e.to_string(),
        }
    })
}

/// Per-pixel background: the temporal median of the frames (the animal must move across
/// each pixel for less than half the sequence).
pub fn median_background(frames: &[Grey]) -> Result<Grey, DigitizeError> {
    let first = frames
        .first()
        .ok_or_else(|| DigitizeError::NotEnoughData("no frames for a background".into()))?;
    if frames
        .iter()
        .any(|f| f.width != first.width || f.height != first.height)
    {
        return Err(DigitizeError::Views("frames differ in size".into()));
    }
    let n = first.data.len();
    let mut data = vec![0f32; n];
    let mut buf = Vec::with_capacity(frames.len());
    for (i, d) in data.iter_mut().enumerate() {
        buf.clear();
        buf.extend(frames.iter().map(|f| f.data[i]));
        buf.sort_by(f32::total_cmp);
        *d = buf[buf.len() / 2];
    }
    Ok(Grey {
        width: first.width,
        height: first.height,
        data,
    })
}

/// Dark-animal-on-bright-background silhouette: background subtraction, threshold, clean-up.
/// The threshold sits at `threshold_fraction` of the way from no change to the largest
/// darkening in the frame, but never below 5 % of full scale (so an empty frame stays empty).
pub fn extract(
    frame: &Grey,
    background: &Grey,
    p: &SilhouetteParams,
) -> Result<Mask, DigitizeError> {
    if frame.width != background.width || frame.height != background.height {
        return Err(DigitizeError::Views(format!(
            "frame {}x{} and background {}x{} differ",
            frame.width, frame.height, background.width, background.height
        )));
    }
    if !(p.threshold_fraction > 0.0 && p.threshold_fraction < 1.0) {
        return Err(DigitizeError::BadParameter {
            name: "threshold_fraction",
            value: p.threshold_fraction,
            allowed: "(0, 1)",
        });
    }
    let diff: Vec<f32> = background
        .data
        .iter()
        .zip(&frame.data)
        .map(|(b, f)| b - f)
        .collect();
    let max = diff.iter().copied().fold(0f32, f32::max);
    let thr = (max * p.threshold_fraction as f32).max(0.05);
    let m = Mask::from_fn(frame.width, frame.height, |i| diff[i] > thr);
    Ok(m.open(p.open_passes).close(p.close_passes))
}

/// Crops a mask to a region of interest (col0, row0, width, height); pixels outside become
/// background (the mask keeps its size so the calibration still applies).
pub fn apply_roi(m: &Mask, roi: [u32; 4]) -> Mask {
    let [c0, r0, w, h] = roi;
    let width = m.width as usize;
    Mask::from_fn(m.width, m.height, |i| {
        let (c, r) = ((i % width) as u32, (i / width) as u32);
        c >= c0 && c < c0.saturating_add(w) && r >= r0 && r < r0.saturating_add(h) && m.data[i]
    })
}

/// Image files (png, tif, tiff) in a folder, sorted by name.
pub fn list_frames(dir: &Path) -> Result<Vec<PathBuf>, DigitizeError> {
    let rd = std::fs::read_dir(dir).map_err(|source| DigitizeError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let ext = p
                .extension()
                .map(|e| e.to_string_lossy().to_ascii_lowercase())
                .unwrap_or_default();
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            matches!(ext.as_str(), "png" | "tif" | "tiff") && stem != "background"
        })
        .collect();
    v.sort();
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integral_counts_match_brute_force() {
        let full = Mask::from_fn(37, 23, |i| (i * 7919) % 5 < 2);
        // the same pattern confined to columns 5..30 and rows 3..17 (a cropped table)
        let boxed = Mask::from_fn(37, 23, |i| {
            let (c, r) = (i % 37, i / 37);
            (5..30).contains(&c) && (3..17).contains(&r) && (i * 7919) % 5 < 2
        });
        let empty = Mask::from_fn(37, 23, |_| false);
        for m in [&full, &boxed, &empty] {
            let s = Integral::new(m);
            for &(c0, c1, r0, r1) in &[
                (0, 37, 0, 23),
                (3, 9, 4, 20),
                (-5, 4, 10, 40),
                (8, 8, 0, 5),
                (20, 45, -3, 9),
                (29, 31, 16, 18),
            ] {
                let mut n = 0;
                for r in r0..r1 {
                    for c in c0..c1 {
                        n += u32::from(m.get(c, r));
                    }
                }
                assert_eq!(s.count(c0, c1, r0, r1), n, "{c0} {c1} {r0} {r1}");
            }
            // the table's centroid is the mask's, to rounding
            match (s.centroid(), m.centroid()) {
                (Some(a), Some(b)) => {
                    assert!((a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12)
                }
                (a, b) => assert_eq!(a, b),
            }
        }
    }

    /// A dark square on a noisy background comes back exactly after subtraction, threshold
    /// and clean-up; isolated noise spikes are removed by the opening.
    #[test]
    fn extraction_recovers_square() {
        let (w, h) = (60u32, 40u32);
        let inside = |i: usize| {
            let (c, r) = (i % w as usize, i / w as usize);
            (20..35).contains(&c) && (10..25).contains(&r)
        };
        let bg = Grey {
            width: w,
            height: h,
            data: vec![0.8; (w * h) as usize],
        };
        let mut data: Vec<f32> = (0..(w * h) as usize)
            .map(|i| if inside(i) { 0.2 } else { 0.8 })
            .collect();
        data[5] = 0.1; // a single dark noise pixel
        let fr = Grey {
            width: w,
            height: h,
            data,
        };
        let p = SilhouetteParams {
            open_passes: 1,
            ..SilhouetteParams::default()
        };
        let m = extract(&fr, &bg, &p).expect("same size");
        for i in 0..(w * h) as usize {
            assert_eq!(m.data[i], inside(i), "pixel {i}");
        }
        let roi = apply_roi(&m, [0, 0, 25, 40]);
        assert_eq!(roi.count(), 5 * 15);
    }
}
