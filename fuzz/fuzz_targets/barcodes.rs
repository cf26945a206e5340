//! `errand barcodes` on arbitrary picture bytes.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Some(img) = common::picture(data) {
        let _ = errand::vision::datamatrix::read(&img);
    }
});
