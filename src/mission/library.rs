//! errand's standard library of subtrees: missions shipped inside the binary, which any mission
//! (YAML or Rhai) includes with `subtree: { file: "errand:NAME", params: { … } }`. Their text is
//! `missions/lib/NAME.yaml`, embedded at build time, so a technician can read what they do and a
//! mission in any directory gets the same robustness in one line.

use std::path::{Path, PathBuf};

/// How a `subtree`'s `file` names a library subtree.
pub const PREFIX: &str = "errand:";

/// A library subtree.
#[derive(Debug, Clone, Copy)]
pub struct Subtree {
    /// Its name (`file: "errand:NAME"`).
    pub name: &'static str,
    /// Its mission text.
    pub text: &'static str,
}

/// Every library subtree, in the reference's order.
pub const SUBTREES: &[Subtree] = &[
    Subtree {
        name: "take",
        text: include_str!("../../missions/lib/take.yaml"),
    },
    Subtree {
        name: "clear_tray",
        text: include_str!("../../missions/lib/clear_tray.yaml"),
    },
];

/// The library name `file` refers to (`errand:take` → `take`), if it is a library reference.
pub fn reference(file: &str) -> Option<&str> {
    file.strip_prefix(PREFIX)
}

/// The subtree of that name.
pub fn named(name: &str) -> Option<&'static Subtree> {
    SUBTREES.iter().find(|s| s.name == name)
}

/// The path a library subtree is known by (in diagnostics and traces): `errand:NAME.yaml`.
pub fn path_of(name: &str) -> PathBuf {
    PathBuf::from(format!("{PREFIX}{name}.yaml"))
}

/// Where a subtree's `file` leads from the directory `dir` of the file that names it: a library
/// subtree's own path, or the file relative to `dir`.
pub fn target(dir: &Path, file: &str) -> PathBuf {
    match reference(file) {
        Some(name) => path_of(name),
        None => super::normalize(&dir.join(file)),
    }
}
