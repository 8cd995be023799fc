//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`) through the fuzz targets'
//! entry points: every file must be refused or accepted without a panic, and what is
//! accepted must be valid (see `haltere_flight::fuzz_entry`).

use haltere_flight::fuzz_entry;

fn replay(target: &str, entry: fn(&[u8])) {
    haltere_lti::fuzz_entry::replay_corpus(env!("CARGO_MANIFEST_DIR"), target, entry);
}

#[test]
fn vehicle_toml_corpus_replays() {
    replay("vehicle_toml", fuzz_entry::vehicle_toml);
}

#[test]
fn input_toml_corpus_replays() {
    replay("input_toml", fuzz_entry::input_toml);
}

#[test]
fn input_csv_corpus_replays() {
    replay("input_csv", fuzz_entry::input_csv);
}
