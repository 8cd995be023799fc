//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`) through the fuzz targets'
//! entry points: every file must be refused or accepted without a panic, and what is
//! accepted must be valid (see `haltere_sysid::fuzz_entry`).

use haltere_sysid::fuzz_entry;

fn replay(target: &str, entry: fn(&[u8])) {
    haltere_lti::fuzz_entry::replay_corpus(env!("CARGO_MANIFEST_DIR"), target, entry);
}

#[test]
fn structure_toml_corpus_replays() {
    replay("structure_toml", fuzz_entry::structure_toml);
}
