//! A template library's `library.yaml`, its images missing or present.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    std::fs::create_dir_all(common::scratch().join("templates")).unwrap();
    let p = common::file("templates/library.yaml", data);
    if let Err(d) = errand::vision::library::Library::load(&p) {
        common::render(d);
    }
});
