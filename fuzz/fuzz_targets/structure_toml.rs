#![no_main]
//! The body is `haltere_sysid::fuzz_entry::structure_toml`, which the crate's corpus replay test runs too.

libfuzzer_sys::fuzz_target!(|data: &[u8]| haltere_sysid::fuzz_entry::structure_toml(data));
