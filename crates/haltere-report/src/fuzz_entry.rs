//! Entry point of the `results_json` fuzz target (`fuzz/fuzz_targets/`) and of the test that
//! replays its committed corpus (`tests/fuzz_corpus.rs`), shared so the two cannot drift.
//!
//! It takes arbitrary bytes and must return without panicking whatever they are. It panics
//! only when the reader accepts a file that does not survive a write and a second read:
//! that is the bug the fuzzer looks for.

use crate::results::Results;

/// A `results.json`: an accepted file writes, reads back, and writes again to the same text.
pub fn results_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(r) = Results::from_json_str(text, "fuzz.json") else {
        return;
    };
    let written = r.to_json_string();
    match Results::from_json_str(&written, "rewritten") {
        Ok(back) => assert_eq!(back.to_json_string(), written, "not a fixed point"),
        Err(e) => panic!("an accepted results file does not read back once written: {e}"),
    }
}
