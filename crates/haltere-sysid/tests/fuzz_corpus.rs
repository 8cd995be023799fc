//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`) through the fuzz targets'
//! entry points: every file must be refused or accepted without a panic, and what is
//! accepted must be valid (see `haltere_sysid::fuzz_entry`).

use std::path::PathBuf;

use haltere_sysid::fuzz_entry;

fn replay(target: &str, entry: fn(&[u8])) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{}: no corpus files", dir.display());
    for f in files {
        // Printed so that a failing replay names the input (test output is shown on failure).
        println!("{}", f.display());
        entry(&std::fs::read(&f).expect("readable corpus file"));
    }
}

#[test]
fn structure_toml_corpus_replays() {
    replay("structure_toml", fuzz_entry::structure_toml);
}
