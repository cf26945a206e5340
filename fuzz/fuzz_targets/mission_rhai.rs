//! The Rhai mission front end: any text ends in a tree (exported, printed) or in diagnostics.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match errand::mission::load_text("m.rhai", &text, common::specs()) {
        Ok(tree) => {
            let _ = errand::bt::export::text(&tree);
            let _ = errand::bt::export::btcpp(&tree, common::specs());
        }
        Err(d) => common::render(d),
    }
});
