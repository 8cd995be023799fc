#![no_main]
//! The body is `haltere_digitize::fuzz_entry::dlt_csv`, which the crate's corpus replay test runs too.

libfuzzer_sys::fuzz_target!(|data: &[u8]| haltere_digitize::fuzz_entry::dlt_csv(data));
