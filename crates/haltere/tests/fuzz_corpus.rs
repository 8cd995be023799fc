//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`) of this crate's parsers
//! through the fuzz targets' entry points (see `haltere::fuzz_entry`).

use haltere::fuzz_entry;

fn replay(target: &str, entry: fn(&[u8])) {
    haltere::lti::fuzz_entry::replay_corpus(env!("CARGO_MANIFEST_DIR"), target, entry);
}

#[test]
fn study_toml_corpus_replays() {
    replay("study_toml", fuzz_entry::study_toml);
}

#[test]
fn calibration_toml_corpus_replays() {
    replay("calibration_toml", fuzz_entry::calibration_toml);
}

#[test]
fn record_csv_corpus_replays() {
    replay("record_csv", fuzz_entry::record_csv);
}
