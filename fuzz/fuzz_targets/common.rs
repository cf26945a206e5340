//! What the fuzz targets share: a scratch directory per process, the demo ward's files, and
//! rendering every diagnostic (miette's renderer must not panic either).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The checkout (the fuzz crate is `fuzz/` in it).
pub fn repo() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// A scratch directory for this process, with the demo ward's map in `maps/`.
pub fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("errand-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(d.join("maps")).unwrap();
        for f in ["maps/ward.yaml", "maps/ward.pgm"] {
            std::fs::copy(repo().join(f), d.join(f)).unwrap();
        }
        d
    })
}

/// Writes `bytes` to `name` in the scratch directory and gives its path.
pub fn file(name: &str, bytes: &[u8]) -> PathBuf {
    let p = scratch().join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Renders each diagnostic as the command line does.
pub fn render(diags: Vec<errand::diag::Diagnostic>) {
    for d in diags {
        let _ = format!("{:?}", miette::Report::new(d));
    }
}

/// The action signatures missions are checked against.
pub fn specs() -> &'static [errand::bt::ActionSpec] {
    static SPECS: OnceLock<Vec<errand::bt::ActionSpec>> = OnceLock::new();
    SPECS.get_or_init(|| errand::actions::declared::<()>().specs())
}

/// An image from arbitrary bytes, bounded as errand bounds pictures (a file, counted first).
pub fn picture(bytes: &[u8]) -> Option<image::GrayImage> {
    let p = file("picture.bin", bytes);
    errand::vision::picture::open(&p, "the picture", 4_000_000)
        .ok()
        .map(|i| i.to_luma8())
}
