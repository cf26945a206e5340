//! The ward's request line.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Err(e) = errand::link::request::parse(data) {
        let _ = e.to_string();
    }
});
