#![no_main]
//! The body is `haltere_lti::fuzz_entry::table_toml`, which the crate's corpus replay test runs too.

libfuzzer_sys::fuzz_target!(|data: &[u8]| haltere_lti::fuzz_entry::table_toml(data));
