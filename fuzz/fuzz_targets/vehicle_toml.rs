#![no_main]
//! The body is `haltere_flight::fuzz_entry::vehicle_toml`, which the crate's corpus replay test runs too.

libfuzzer_sys::fuzz_target!(|data: &[u8]| haltere_flight::fuzz_entry::vehicle_toml(data));
