//! Benches' quick mode: under `cargo test --benches` (cargo passes `--bench` only under
//! `cargo bench`) or with `--quick`, each bench runs everything it measures a few times, so
//! `.ci/run` keeps every bench running; its figures then mean nothing and are not asserted.

/// Whether this run is the quick one.
pub fn quick() -> bool {
    let args: Vec<String> = std::env::args().collect();
    args.iter().any(|a| a == "--quick") || !args.iter().any(|a| a == "--bench")
}

/// `full`, or `small` in the quick mode.
#[allow(dead_code)]
pub fn scale<T>(full: T, small: T) -> T {
    if quick() { small } else { full }
}
