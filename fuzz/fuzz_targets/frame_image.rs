#![no_main]
//! The body is `haltere_digitize::fuzz_entry::frame_image`, which the crate's corpus replay test runs too.
//!
//! libfuzzer-sys turns every panic into an abort through its panic hook, even one the code
//! catches. The frame reader catches the TIFF decoder's own panic on a malformed SampleFormat
//! tag (tiff 0.10.3) and reports an image error; to fuzz past such inputs, the init block
//! restores the default hook. A panic that escapes the reader still fails the run:
//! libfuzzer-sys catches it around the target and aborts.

libfuzzer_sys::fuzz_target!(
    init: {
        let _ = std::panic::take_hook();
    },
    |data: &[u8]| haltere_digitize::fuzz_entry::frame_image(data)
);
