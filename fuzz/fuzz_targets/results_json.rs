#![no_main]
//! The body is `haltere_report::fuzz_entry::results_json`, which the crate's corpus replay test runs too.

libfuzzer_sys::fuzz_target!(|data: &[u8]| haltere_report::fuzz_entry::results_json(data));
