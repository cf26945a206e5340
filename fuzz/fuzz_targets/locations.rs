//! `locations.yaml`: any text, beside the demo ward's map, is a ward or diagnostics.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let p = common::file("locations.yaml", data);
    match errand::world::Ward::load(&p) {
        Ok(w) => common::render(w.problems),
        Err(d) => common::render(d),
    }
});
