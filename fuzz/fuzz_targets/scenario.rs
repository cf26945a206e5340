//! Scenario files.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let p = common::file("scenario.yaml", data);
    if let Err(d) = errand::sim::Scenario::load(&p) {
        common::render(d);
    }
});
