//! Moving AI `.map` and `.scen` text.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(grid) = errand::world::movingai::parse(&text) {
        let _ = grid.passable(0.0);
    }
    let _ = errand::world::movingai::parse_scenarios(&text);
});
