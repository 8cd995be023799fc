//! Entry points of the fuzz targets (`fuzz/fuzz_targets/`) and of the tests that replay their
//! committed corpus (`tests/fuzz_corpus.rs`), shared so the two cannot drift.
//!
//! Each function takes arbitrary bytes and must return without panicking whatever they are.
//! It panics only when a parser accepts an input that breaks the parser's own promise: that
//! is the bug the fuzzer looks for.

use nalgebra::{Vector2, Vector3};

use crate::camera::{Camera, read_dlt_csv, write_dlt_csv};
use crate::pipeline::{read_angles_csv, write_angles_csv};
use crate::silhouette::grey_from_bytes;

/// A DLT calibration CSV: an accepted file has finite coefficients, writes and reads back
/// the same; each camera is then built, and one that is accepted projects and back-projects
/// without panicking.
pub fn dlt_csv(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(cams) = read_dlt_csv(text) else {
        return;
    };
    assert!(
        cams.iter().flatten().all(|c| c.is_finite()),
        "accepted coefficients {cams:?}"
    );
    match read_dlt_csv(&write_dlt_csv(&cams)) {
        Ok(back) => assert_eq!(back, cams),
        Err(e) => panic!("accepted coefficients do not read back: {e}"),
    }
    for l in cams {
        if let Ok(cam) = Camera::dlt(l, 64, 48) {
            let uv = cam.project(&Vector3::new(1e-3, -2e-3, 3e-3));
            let _ = cam.ray(&uv.unwrap_or(Vector2::new(32.0, 24.0)));
            let _ = cam.pixel_footprint_m(&Vector3::zeros());
        }
    }
}

/// Same to the precision the angles file is written with (6 decimals of a degree, 10
/// significant digits of a time).
fn close(x: f64, y: f64, abs: f64) -> bool {
    (x - y).abs() <= abs + 1e-9 * x.abs().max(y.abs())
}

/// An angles CSV: accepted records are finite, write, and read back as the same records
/// to the written precision.
pub fn angles_csv(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(recs) = read_angles_csv(text) else {
        return;
    };
    for r in &recs {
        assert!(r.t_s.is_finite(), "{r:?}");
        for w in &r.wings {
            assert!(
                [w.stroke_rad, w.deviation_rad, w.pitch_rad]
                    .iter()
                    .all(|a| a.is_finite()),
                "{r:?}"
            );
        }
    }
    let back = match read_angles_csv(&write_angles_csv(&recs)) {
        Ok(b) => b,
        Err(e) => panic!("accepted angles do not read back: {e}"),
    };
    assert_eq!(back.len(), recs.len());
    for (a, b) in recs.iter().zip(&back) {
        assert_eq!(a.frame, b.frame);
        assert_eq!(a.pitch_weak, b.pitch_weak, "{a:?} vs {b:?}");
        assert!(close(a.t_s, b.t_s, 0.0), "{a:?} vs {b:?}");
        for (x, y) in a.wings.iter().zip(&b.wings) {
            for (p, q) in [
                (x.stroke_rad, y.stroke_rad),
                (x.deviation_rad, y.deviation_rad),
                (x.pitch_rad, y.pitch_rad),
            ] {
                assert!(
                    close(p.to_degrees(), q.to_degrees(), 1e-6),
                    "{a:?} vs {b:?}"
                );
            }
        }
    }
}

/// A PNG or TIFF frame: a decoded frame has one grey value in [0, 1] per pixel.
pub fn frame_image(data: &[u8]) {
    let Ok(g) = grey_from_bytes(data, "fuzz-frame") else {
        return;
    };
    assert_eq!(g.data.len(), g.width as usize * g.height as usize);
    assert!(g.data.iter().all(|v| (0.0..=1.0).contains(v)));
}
