//! What writing the trace event by event costs (issue #18): a pose event (the commonest) written
//! through `Trace::writer` — one whole line, flushed at once, so `tail -f` follows the run —
//! against the same events through a plain `BufWriter` flushed only at the end (how the trace
//! was written before), both into a file in a temp directory. Also what the live view pays to
//! take one event in (`View::apply`).
//!
//! `cargo bench --bench trace`

#[path = "support/quick.rs"]
mod quick;

use std::io::Write;
use std::time::{Duration, Instant};

use errand::trace::{Event, Trace};

const N_FULL: usize = 200_000;

fn pose(i: usize) -> Event {
    let t = i as f64 * 0.25;
    Event::data(
        Duration::from_secs_f64(t),
        "pose",
        serde_json::json!({
            "estimate": [3.0 + t * 0.001, 2.5, 0.3],
            "true": [3.01 + t * 0.001, 2.49, 0.31],
            "sonar": [1.234, null, 2.5, 0.75, null],
        }),
    )
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let n = quick::scale(N_FULL, 1000);
    let events: Vec<Event> = (0..n).map(pose).collect();
    let mut flushed = Vec::new();
    let mut buffered = Vec::new();
    for round in 0..quick::scale(5, 1) {
        let path = dir.path().join(format!("flushed-{round}.jsonl"));
        let t0 = Instant::now();
        let mut trace = Trace::writer(Box::new(std::fs::File::create(&path).unwrap()));
        for e in &events {
            trace.record(e.clone());
        }
        trace.finish().unwrap();
        flushed.push(t0.elapsed().as_secs_f64() * 1e9 / n as f64);

        let path = dir.path().join(format!("buffered-{round}.jsonl"));
        let t0 = Instant::now();
        let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        for e in &events {
            let e = e.clone();
            serde_json::to_writer(&mut out, &e).unwrap();
            out.write_all(b"\n").unwrap();
        }
        out.flush().unwrap();
        buffered.push(t0.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    let mut view = errand::view::View::new();
    let t0 = Instant::now();
    for e in &events {
        view.apply(e);
    }
    let apply = t0.elapsed().as_secs_f64() * 1e9 / n as f64;
    let bytes = std::fs::metadata(dir.path().join("flushed-0.jsonl"))
        .unwrap()
        .len();
    println!(
        "trace write, {n} pose events ({} bytes a line), median of 5:",
        bytes / n as u64
    );
    println!(
        "  Trace::writer, each line flushed:  {:>7.0} ns/event",
        median(flushed.clone())
    );
    println!(
        "  BufWriter, flushed at the end:     {:>7.0} ns/event",
        median(buffered.clone())
    );
    println!("  View::apply (the live view):       {apply:>7.0} ns/event");
}
