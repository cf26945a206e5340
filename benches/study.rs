//! Dry-run study figures (issue #17), through the command line as a technician runs it:
//! - a whole `errand run` process per shipped mission: wall time and real-time factor (median
//!   of 3);
//! - `errand sim` at 1 and 2 jobs: runs per second and the scaling between them;
//! - the peak memory of `errand sim` at two run counts (flat in N).
//!
//! `cargo bench --bench study -- --rates` adds the success rate and the top failure causes of
//! every shipped mission under `faults/default.yaml`, 200 runs each (tens of minutes).

#[path = "support/quick.rs"]
mod quick;

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs errand with `args` in the checkout: (stdout, wall seconds, peak resident KB).
fn errand(args: &[&str]) -> (Vec<u8>, f64, i64) {
    let out_file = tempfile::NamedTempFile::new().unwrap();
    let started = Instant::now();
    #[allow(
        clippy::zombie_processes,
        reason = "wait4 below reaps it, and gives its peak memory"
    )]
    let child = Command::new(env!("CARGO_BIN_EXE_errand"))
        .current_dir(root())
        .args(args)
        .stdout(out_file.reopen().unwrap())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value; wait4 fills it for the child just spawned.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: waiting on our own child's pid, with valid pointers.
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as i32, "wait4");
    let wall = started.elapsed().as_secs_f64();
    (
        std::fs::read(out_file.path()).unwrap(),
        wall,
        usage.ru_maxrss,
    )
}

fn json(bytes: &[u8]) -> serde_json::Value {
    serde_json::from_slice(bytes).expect("errand prints JSON")
}

const MISSIONS: [&str; 6] = [
    "missions/fetch.yaml",
    "missions/fetch_aligned.yaml",
    "missions/singulate.yaml",
    "missions/inspect.yaml",
    "missions/restock.rhai",
    "missions/patrol.yaml",
];

fn main() {
    let rates = std::env::args().any(|a| a == "--rates");
    println!(
        "machine: {} cores ({})",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(
                |c| c.lines().find(|l| l.starts_with("model name")).map(|l| l
                    .split(':')
                    .nth(1)
                    .unwrap_or("")
                    .trim()
                    .to_string())
            )
            .unwrap_or_default()
    );
    println!("\n## one dry run, whole process (`errand run MISSION --json`, median of 3)");
    println!("| mission | mission time s | wall s | real-time factor | peak RSS MB |");
    println!("|---|---|---|---|---|");
    let missions = quick::scale(&MISSIONS[..], &MISSIONS[5..]);
    for m in missions {
        let mut walls = Vec::new();
        let (mut sim, mut rss) = (0.0, 0);
        for _ in 0..quick::scale(3, 1) {
            let (out, wall, kb) = errand(&["run", m, "--json", "-q"]);
            sim = json(&out)
                .get("sim_time_s")
                .and_then(|v| v.as_f64())
                .unwrap();
            walls.push(wall);
            rss = rss.max(kb);
        }
        let w = median(walls);
        println!(
            "| {m} | {sim:.0} | {w:.2} | {:.0}× | {:.0} |",
            sim / w,
            rss as f64 / 1024.0
        );
    }
    println!("\n## `errand sim MISSION --runs N --jobs J` (no faults), runs per second");
    println!("| mission | runs | 1 job runs/s | 2 jobs runs/s | scaling | peak RSS MB (2 jobs) |");
    println!("|---|---|---|---|---|---|");
    let sims = [
        ("missions/fetch.yaml", 8),
        ("missions/singulate.yaml", 8),
        ("missions/patrol.yaml", 40),
    ];
    for (m, n) in quick::scale(&sims[..], &[("missions/patrol.yaml", 2)][..]) {
        let n = n.to_string();
        let mut rps = Vec::new();
        let mut rss = 0;
        for jobs in ["1", "2"] {
            let (out, wall, kb) = errand(&["sim", m, "--runs", &n, "--jobs", jobs, "--json", "-q"]);
            let s = json(&out);
            let runs = s.pointer("/stats/runs").and_then(|v| v.as_u64()).unwrap() as f64;
            rps.push(runs / wall);
            rss = kb;
        }
        println!(
            "| {m} | {n} | {:.3} | {:.3} | {:.2}× | {:.0} |",
            rps[0],
            rps[1],
            rps[1] / rps[0],
            rss as f64 / 1024.0
        );
    }
    println!("\n## memory against N (`errand sim missions/patrol.yaml --runs N --jobs 2`)");
    for n in quick::scale(["20", "200"], ["2", "4"]) {
        let (_, wall, kb) = errand(&["sim", "missions/patrol.yaml", "--runs", n, "--json", "-q"]);
        println!(
            "runs {n}: peak RSS {:.1} MB, {wall:.1} s",
            kb as f64 / 1024.0
        );
    }
    if !rates {
        println!("\n(add `-- --rates` for the success rates under faults/default.yaml)");
        return;
    }
    println!("\n## `errand sim MISSION --runs 200 --faults faults/default.yaml`");
    for m in MISSIONS {
        let (out, wall, _) = errand(&[
            "sim",
            m,
            "--runs",
            "200",
            "--faults",
            "faults/default.yaml",
            "--json",
            "-q",
        ]);
        let s = json(&out);
        let st = s.get("stats").unwrap();
        let f = |p: &str| st.pointer(p).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
        println!(
            "\n{m}: {:.0}/{:.0} succeeded, {:.1} % (Wilson {:.1}–{:.1} %), time median {:.0} s p95 {:.0} s, {wall:.0} s wall",
            f("/successes"),
            f("/runs"),
            100.0 * f("/success_rate"),
            100.0 * f("/wilson95/0"),
            100.0 * f("/wilson95/1"),
            f("/mission_time_s/median"),
            f("/mission_time_s/p95"),
        );
        for c in st
            .get("failures")
            .and_then(|v| v.as_array())
            .into_iter()
            .flatten()
            .take(4)
        {
            println!(
                "  {} × {} — {}",
                c.get("count").and_then(|v| v.as_u64()).unwrap_or(0),
                c.get("node").and_then(|v| v.as_str()).unwrap_or(""),
                c.get("pattern").and_then(|v| v.as_str()).unwrap_or("")
            );
        }
    }
}
