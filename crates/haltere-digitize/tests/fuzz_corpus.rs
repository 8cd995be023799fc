//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`) through the fuzz targets'
//! entry points: every file must be refused or accepted without a panic, and what is
//! accepted must be valid (see `haltere_digitize::fuzz_entry`).

use std::path::PathBuf;

use haltere_digitize::fuzz_entry;

fn replay(target: &str, entry: fn(&[u8])) {
    haltere_lti::fuzz_entry::replay_corpus(env!("CARGO_MANIFEST_DIR"), target, entry);
}

#[test]
fn dlt_csv_corpus_replays() {
    replay("dlt_csv", fuzz_entry::dlt_csv);
}

#[test]
fn angles_csv_corpus_replays() {
    replay("angles_csv", fuzz_entry::angles_csv);
}

#[test]
fn frame_image_corpus_replays() {
    replay("frame_image", fuzz_entry::frame_image);
}

/// A frame index that is negative or fractional is refused with its row and value (it was
/// cast to `usize`, so -1.5 read as frame 0).
#[test]
fn a_frame_that_is_not_a_whole_number_is_refused() {
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../fuzz/corpus/angles_csv/bad-frame.csv"),
    )
    .expect("corpus file");
    let e = haltere_digitize::pipeline::read_angles_csv(&text)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "views: angles file: row 2: frame = -1.5 is not a whole number from 0 to 2^53"
    );
}

/// A 32-bit float TIFF decodes to whatever its samples are; a NaN pixel is refused by
/// position instead of reaching the silhouette threshold.
#[test]
fn a_float_frame_with_a_nan_pixel_is_refused() {
    let bytes = include_bytes!("../../../fuzz/corpus/frame_image/rgb-f32-nan.tif");
    let e = haltere_digitize::silhouette::grey_from_bytes(bytes, "f.tif")
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "image f.tif: pixel (column 1, row 2) has grey value NaN, outside [0, 1]"
    );
}
