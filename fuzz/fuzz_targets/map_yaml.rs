//! map_server YAML: any text, beside a real image, loads or is a diagnostic.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let p = common::file("maps/fuzz.yaml", data);
    if let Err(d) = errand::world::load_map(&p) {
        common::render(d);
    }
});
