//! Behavior-tree benchmarks: tick overhead per node, prepared Rhai conditions, and `errand check`
//! as a whole process. Run with `cargo bench --bench bt`; `benches/peers/bt_peers.py` runs the
//! same tree in BehaviorTree.CPP 4 (through its Python bindings) and py_trees, side by side.
//!
//! A plain harness (no criterion): each figure is the median of several timed batches.

#[path = "support/quick.rs"]
mod quick;

use std::hint::black_box;
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use errand::bt::{Action, ActionContext, ActionSpec, Executor, Registry, Status};
use errand::script::ScriptEngine;
use rhai::Scope;

struct Instant_(Status);

impl Action<()> for Instant_ {
    fn start(&mut self, _: &mut ActionContext<'_, ()>) -> Status {
        self.0
    }
}

const SUCCEED: ActionSpec = ActionSpec {
    name: "succeed",
    doc: "succeeds at once",
    args: &[],
    outputs: &[],
    shorthand: None,
};
const FAIL: ActionSpec = ActionSpec {
    name: "fail_now",
    doc: "fails at once",
    args: &[],
    outputs: &[],
    shorthand: None,
};

/// The benchmark tree: a root sequence over 10 groups; even groups are a sequence of 10
/// sequences of 9 succeeding leaves, odd groups a force_success over a fallback of 10 fallbacks
/// of 9 failing leaves. Every one of its 1,016 nodes is ticked on every tick.
pub fn tree_yaml() -> String {
    let mut y = String::from("mission: bench\ntree:\n  sequence:\n");
    for g in 0..10 {
        if g % 2 == 0 {
            y.push_str("    - sequence:\n");
            for _ in 0..10 {
                y.push_str("        - sequence:\n");
                for _ in 0..9 {
                    y.push_str("            - succeed: {}\n");
                }
            }
        } else {
            y.push_str("    - force_success:\n        fallback:\n");
            for _ in 0..10 {
                y.push_str("          - fallback:\n");
                for _ in 0..9 {
                    y.push_str("              - fail_now: {}\n");
                }
            }
        }
    }
    y
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn tick_overhead() {
    let mut reg: Registry<()> = Registry::new();
    reg.register(SUCCEED, Box::new(|| Box::new(Instant_(Status::Success))));
    reg.register(FAIL, Box::new(|| Box::new(Instant_(Status::Failure))));
    let tree = errand::mission::load_text("bench.yaml", &tree_yaml(), &reg.specs()).unwrap();
    let engine = ScriptEngine::default();
    let mut ex = Executor::new(&tree, &reg, &engine, ()).unwrap();
    let nodes = tree.len() as f64;
    for _ in 0..quick::scale(2_000, 10) {
        black_box(ex.tick());
    }
    let ticks = quick::scale(2_000, 10);
    let mut samples = Vec::new();
    for _ in 0..quick::scale(15, 1) {
        let t = Instant::now();
        for _ in 0..ticks {
            black_box(ex.tick());
        }
        samples.push(t.elapsed().as_secs_f64() * 1e9 / (ticks as f64 * nodes));
    }
    println!(
        "tick overhead: {:.1} ns per node tick (tree of {} nodes, every node ticked, no trace)",
        median(samples),
        tree.len()
    );
}

fn conditions() {
    let engine = ScriptEngine::default();
    let mut scope = Scope::new();
    scope.push("battery", 0.5_f64);
    scope.push("retries", 1_i64);
    let src = "battery > 0.2 && retries < 2";
    let ast = engine.compile_condition(src, &scope).unwrap();
    let n = quick::scale(200_000, 200);
    let mut prepared = Vec::new();
    for _ in 0..quick::scale(9, 1) {
        let t = Instant::now();
        for k in 0..n {
            // The evaluations of one control tick share a 250 ms budget (docs/safety.md); a
            // tick of the control loop renews it, and so does this, every 1,000 of them.
            if k % 1000 == 0 {
                engine.begin_tick();
            }
            black_box(engine.eval_condition(&ast, &mut scope).unwrap());
        }
        prepared.push(t.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    let mut parsed = Vec::new();
    for _ in 0..quick::scale(5, 1) {
        let t = Instant::now();
        for k in 0..n / 10 {
            if k % 1000 == 0 {
                engine.begin_tick();
            }
            let ast = engine.compile_condition(black_box(src), &scope).unwrap();
            black_box(engine.eval_condition(&ast, &mut scope).unwrap());
        }
        parsed.push(t.elapsed().as_secs_f64() * 1e9 / (n / 10) as f64);
    }
    println!(
        "rhai condition `{src}`: {:.0} ns prepared (scope reused), {:.0} ns compiled every time",
        median(prepared),
        median(parsed)
    );
}

/// A mission of about 200 nodes that uses every kind of node.
fn mission_200() -> String {
    let mut y = String::from(
        "mission: big\nparams: { item: scissors-mayo, attempts: 2, battery: 0.9 }\nblackboard: { n: 0 }\ntree:\n  sequence:\n",
    );
    // Each round looks at a tray (trays are at the source locations: `check` refuses an
    // identify anywhere else) and delivers to a theatre.
    for i in 0..17 {
        y.push_str(&format!(
            "    - fallback:\n        - sequence:\n            - condition: \"battery > 0.2 && n < {i} + 100\"\n            - navigate: {{ to: {} }}\n            - retry:\n                times: 3\n                do:\n                  sequence:\n                    - identify: {{ item: $item }}\n                    - pick: {{ attempts: $attempts }}\n            - timeout: {{ after: 2min, do: {{ sequence: [{{ navigate: {{ to: or_{} }} }}, {{ deliver: {{ at: or_{} }} }}] }} }}\n            - script: \"n += 1\"\n        - log: \"round {i} failed after {{n}}\"\n",
            if i % 2 == 0 { "central_supply" } else { "sterile_store" },
            i % 3 + 1,
            i % 3 + 1
        ));
    }
    y
}

fn check_process() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join("mission_200.yaml");
    std::fs::write(&path, mission_200()).unwrap();
    let specs = errand::actions::declared::<()>().specs();
    let nodes = errand::mission::load(&path, &specs).unwrap().len();
    let bin = env!("CARGO_BIN_EXE_errand");
    let mut samples = Vec::new();
    for _ in 0..quick::scale(30, 1) {
        let t = Instant::now();
        let o = Command::new(bin).arg("check").arg(&path).output().unwrap();
        assert!(
            o.status.success(),
            "the bench's mission does not check: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        samples.push(t.elapsed());
    }
    let ms: Vec<f64> = samples
        .iter()
        .map(Duration::as_secs_f64)
        .map(|s| s * 1e3)
        .collect();
    let t = Instant::now();
    for _ in 0..quick::scale(50, 1) {
        black_box(errand::mission::load(&path, &specs).unwrap());
    }
    println!(
        "errand check on a {nodes}-node mission: {:.1} ms wall, whole process (median of 30); {:.2} ms of it loading and checking",
        median(ms),
        t.elapsed().as_secs_f64() * 1e3 / quick::scale(50.0, 1.0)
    );
}

fn main() {
    if std::env::args().any(|a| a == "--print-tree") {
        print!("{}", tree_yaml());
        return;
    }
    tick_overhead();
    conditions();
    check_process();
}
