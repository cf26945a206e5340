//! `errand identify` on arbitrary picture bytes, against the demo template library.
#![no_main]
#[path = "common.rs"]
mod common;

use std::sync::OnceLock;

fn library() -> &'static errand::vision::library::Library {
    static LIB: OnceLock<errand::vision::library::Library> = OnceLock::new();
    LIB.get_or_init(|| {
        errand::vision::library::Library::load(&common::repo().join("templates")).unwrap()
    })
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Some(img) = common::picture(data) {
        let opt = errand::vision::identify::Options::default();
        let _ = errand::vision::identify::identify(&img, library(), &opt);
    }
});
