//! Nothing panics on any input: every mission we have, cut short at many places and with bytes
//! changed at random (a fixed seed, so a failure reproduces), goes through the loader and, when it
//! loads, through a bounded run. Each must end in a tree or in diagnostics, never in a panic.

mod support;

use std::path::Path;
use std::time::Duration;

use errand::bt::Executor;
use errand::script::ScriptEngine;

/// A small deterministic generator (xorshift), enough to pick places and bytes.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn inputs() -> Vec<(String, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    for dir in ["missions", "tests/cases"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "yaml" || x == "rhai") {
                out.push((
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

fn try_one(name: &str, bytes: &[u8]) {
    let registry = support::registry();
    let specs = registry.specs();
    let text = String::from_utf8_lossy(bytes);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        if let Ok(tree) = errand::mission::load_text(name, &text, &specs) {
            let engine = ScriptEngine::default();
            if let Ok(mut ex) =
                Executor::new(&tree, &registry, &engine, support::TestWorld::default())
            {
                ex.run(Duration::from_secs(5));
            }
            let _ = errand::bt::export::btcpp(&tree, &specs);
            let _ = errand::bt::export::text(&tree);
        } else if let Err(diags) = errand::mission::load_text(name, &text, &specs) {
            for d in diags {
                let _ = format!("{:?}", miette::Report::new(d));
            }
        }
    }));
    assert!(result.is_ok(), "{name} panicked on:\n{text}");
}

#[test]
fn truncated_missions_never_panic() {
    for (name, bytes) in inputs() {
        let step = (bytes.len() / 40).max(1);
        for cut in (0..bytes.len()).step_by(step) {
            try_one(&name, &bytes[..cut]);
        }
    }
}

#[test]
fn mutated_missions_never_panic() {
    const NOISE: &[u8] = b" \t\n:-[]{}#$\"'|>&*!%@`0123456789.,=()+\\\xff\xc3";
    let mut rng = Rng(0x5eed_e77a_d000_0001);
    for (name, bytes) in inputs() {
        for _ in 0..40 {
            let mut b = bytes.clone();
            for _ in 0..1 + rng.below(4) {
                if b.is_empty() {
                    break;
                }
                let i = rng.below(b.len());
                match rng.below(3) {
                    0 => b[i] = NOISE[rng.below(NOISE.len())],
                    1 => {
                        b.remove(i);
                    }
                    _ => b.insert(i, NOISE[rng.below(NOISE.len())]),
                }
            }
            try_one(&name, &b);
        }
    }
}
