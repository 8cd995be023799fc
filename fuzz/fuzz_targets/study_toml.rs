#![no_main]
//! The body is `haltere::fuzz_entry::study_toml`, which the crate's corpus replay test runs too.

libfuzzer_sys::fuzz_target!(|data: &[u8]| haltere::fuzz_entry::study_toml(data));
