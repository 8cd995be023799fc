//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`) through the fuzz targets'
//! entry points: every file must be refused or accepted without a panic, and what is
//! accepted must be valid (see `haltere_report::fuzz_entry`).

use haltere_report::fuzz_entry;

fn replay(target: &str, entry: fn(&[u8])) {
    haltere_lti::fuzz_entry::replay_corpus(env!("CARGO_MANIFEST_DIR"), target, entry);
}

#[test]
fn results_json_corpus_replays() {
    replay("results_json", fuzz_entry::results_json);
}
