#![no_main]
//! The body is `haltere::fuzz_entry::calibration_toml`, which the crate's corpus replay test
//! runs too.

libfuzzer_sys::fuzz_target!(|data: &[u8]| haltere::fuzz_entry::calibration_toml(data));
