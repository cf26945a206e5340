//! `errand lsp` as an editor feels it: the time from `didChange` to the published diagnostics
//! on a 241-node mission, the completion latency, and the server's memory holding 20 open
//! missions. Drives the real binary over stdio (tests/support/lsp_client.rs).
//!
//! `cargo bench --bench lsp`

#[path = "support/quick.rs"]
mod quick;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde_json::{Value, json};

#[path = "../tests/support/lsp_client.rs"]
mod lsp_client;
use lsp_client::Client;

/// A mission of `1 + 240` nodes: a sequence of navigations, waits and logs over the demo ward.
fn mission(variant: usize) -> String {
    let stops = ["or_1", "or_2", "or_3", "central_supply", "staging", "dock"];
    let mut s = String::from(
        "mission: long\nparams:\n  pause: { type: duration, default: 2s }\ntree:\n  sequence:\n",
    );
    for i in 0..240 {
        match i % 3 {
            0 => s.push_str(&format!("    - navigate: {}\n", stops[i / 3 % stops.len()])),
            1 => s.push_str(&format!("    - wait: {}s\n", 1 + (i + variant) % 7)),
            _ => s.push_str(&format!("    - log: \"step {i} of {variant}\"\n")),
        }
    }
    s
}

fn percentile(v: &mut [Duration], p: f64) -> Duration {
    v.sort();
    let i = ((v.len() as f64 - 1.0) * p).round() as usize;
    v.get(i).copied().unwrap_or_default()
}

fn rss_mb(pid: u32) -> f64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let uri = |name: &str| format!("file://{}/missions/{name}", root.display());
    let mut c = Client::start_at(env!("CARGO_BIN_EXE_errand"));
    c.request(
        "initialize",
        json!({"processId": null, "rootUri": format!("file://{}", root.display()), "capabilities": {}}),
    );
    c.notify("initialized", json!({}));

    let doc = uri("bench_long.yaml");
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": doc, "languageId": "yaml", "version": 1, "text": mission(0)}}),
    );
    let first = c.diagnostics_for(&doc);
    assert!(
        first.is_empty(),
        "the bench mission has problems: {first:?}"
    );

    let mut changes = Vec::new();
    for v in 1..=quick::scale(60, 2) {
        let t0 = Instant::now();
        c.notify(
            "textDocument/didChange",
            json!({"textDocument": {"uri": doc, "version": v + 1}, "contentChanges": [{"text": mission(v as usize)}]}),
        );
        let d = c.diagnostics_for(&doc);
        changes.push(t0.elapsed());
        assert!(d.is_empty());
    }
    let mut completions = Vec::new();
    for _ in 0..quick::scale(100, 2) {
        let t0 = Instant::now();
        let r: Value = c.request(
            "textDocument/completion",
            json!({"textDocument": {"uri": doc}, "position": {"line": 5, "character": 16}}),
        );
        completions.push(t0.elapsed());
        assert!(r["items"].as_array().is_some_and(|i| !i.is_empty()));
    }
    for k in 0..19 {
        let u = uri(&format!("bench_open_{k}.yaml"));
        c.notify(
            "textDocument/didOpen",
            json!({"textDocument": {"uri": u, "languageId": "yaml", "version": 1, "text": mission(k)}}),
        );
        let _ = c.diagnostics_for(&u);
    }
    let rss = rss_mb(c.child.id());

    let ms = |d: Duration| d.as_secs_f64() * 1000.0;
    println!("errand lsp, a 241-node YAML mission on the demo ward:");
    println!(
        "  didChange -> publishDiagnostics: median {:.2} ms, p95 {:.2} ms (60 changes)",
        ms(percentile(&mut changes, 0.5)),
        ms(percentile(&mut changes, 0.95))
    );
    println!(
        "  completion (locations): median {:.3} ms, p95 {:.3} ms (100 requests)",
        ms(percentile(&mut completions, 0.5)),
        ms(percentile(&mut completions, 0.95))
    );
    println!("  resident memory with 20 open missions: {rss:.1} MB");
    c.request("shutdown", Value::Null);
    c.notify("exit", Value::Null);
    let _ = c.child.wait();
}
