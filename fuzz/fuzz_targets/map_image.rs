//! A map's image (PGM, PNG or BMP bytes) under a fixed YAML: a grid or a diagnostic.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    common::file("maps/fuzz.img", data);
    let p = common::file(
        "maps/fuzz_image.yaml",
        b"image: fuzz.img\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
    );
    if let Ok(grid) = errand::world::load_map(&p) {
        let _ = grid.passable(0.25);
    }
});
