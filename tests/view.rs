//! Seeing a run as a person does: `run --live` and `trace replay` on a real terminal (tmux,
//! driven with send-keys and read with capture-pane), the trace followed while it is written,
//! `trace summary`, and the fallback without a terminal.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scratch directory with a short mission: drive to the supply room, choose an instrument.
fn scratch() -> tempfile::TempDir {
    let dir = tempfile::Builder::new()
        .prefix("errand-view-")
        .tempdir()
        .unwrap();
    std::fs::write(
        dir.path().join("look.yaml"),
        "mission: look\ntree:\n  sequence:\n    - navigate: { to: central_supply }\n    - identify: {}\n",
    )
    .unwrap();
    dir
}

fn errand(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_errand"))
        .current_dir(dir)
        .arg("--locations")
        .arg(root().join("locations.yaml"))
        .args(args)
        .output()
        .expect("errand runs")
}

/// A tmux server of the test's own, one window running `command` in `dir`.
struct Tmux {
    sock: PathBuf,
    session: String,
}

impl Tmux {
    fn start(dir: &Path, name: &str, command: &str) -> Tmux {
        let have = Command::new("tmux").arg("-V").output();
        assert!(
            have.is_ok_and(|o| o.status.success()),
            "this test needs tmux (apt-get install tmux; .ci/run installs it)"
        );
        let t = Tmux {
            sock: dir.join("tmux.sock"),
            session: format!("errand-{name}-{}", std::process::id()),
        };
        let cmd = format!(
            "{} --locations {} {command}; echo EXIT=$?; sleep 60",
            env!("CARGO_BIN_EXE_errand"),
            root().join("locations.yaml").display()
        );
        let out = t.run(&[
            "new-session",
            "-d",
            "-s",
            &t.session,
            "-x",
            "160",
            "-y",
            "48",
            "-c",
            dir.to_str().unwrap(),
            &cmd,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        t
    }

    fn run(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .arg("-S")
            .arg(&self.sock)
            .args(args)
            .output()
            .expect("tmux runs")
    }

    fn screen(&self) -> String {
        String::from_utf8_lossy(
            &self
                .run(&["capture-pane", "-p", "-t", &self.session])
                .stdout,
        )
        .into_owned()
    }

    fn keys(&self, keys: &[&str]) {
        let mut args = vec!["send-keys", "-t", &self.session];
        args.extend(keys);
        self.run(&args);
    }

    /// The screen once `seen` holds for it, within `limit`; panics with the last screen.
    fn wait_for(&self, what: &str, limit: Duration, seen: impl Fn(&str) -> bool) -> String {
        let t0 = Instant::now();
        loop {
            let s = self.screen();
            if seen(&s) {
                return s;
            }
            assert!(
                t0.elapsed() < limit,
                "waited {limit:?} for {what}; the screen:\n{s}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        self.run(&["kill-server"]);
    }
}

/// The mission time in the title line (`t 12.3 s` live, `t 12.3 / 24.0 s` in a replay).
fn title_time(screen: &str) -> f64 {
    let title = screen.lines().next().unwrap_or_default();
    let at = title.find(" t ").expect("a time in the title") + 3;
    title[at..]
        .split_whitespace()
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no time in {title:?}"))
}

const LONG: Duration = Duration::from_secs(120);

#[test]
fn a_live_run_pauses_steps_speeds_up_ends_and_replays_with_seeking() {
    let dir = scratch();
    let tmux = Tmux::start(
        dir.path(),
        "live",
        "run look.yaml --live --speed 2 --trace look.jsonl",
    );
    let s = tmux.wait_for("the live view", LONG, |s| {
        s.contains("dry run") && s.contains("▶ navigate") && s.contains(" Map ")
    });
    assert!(
        s.contains("Tree") && s.contains("Blackboard") && s.contains("Log"),
        "{s}"
    );
    assert!(
        s.contains("central_supply"),
        "locations named on the map:\n{s}"
    );
    assert!(s.contains("×2"), "the speed in the footer:\n{s}");
    // Pause: time stands still, and the trace so far is on disk (tail -f would show it).
    tmux.keys(&["Space"]);
    let s = tmux.wait_for("PAUSED", LONG, |s| s.contains("PAUSED"));
    let paused_at = title_time(&s);
    std::thread::sleep(Duration::from_millis(700));
    let s = tmux.screen();
    assert_eq!(title_time(&s), paused_at, "paused, time moved:\n{s}");
    let written = std::fs::read_to_string(dir.path().join("look.jsonl")).unwrap();
    assert!(
        written.lines().count() > 3 && written.ends_with('\n'),
        "the trace is written event by event, whole lines: {written:?}"
    );
    assert!(written.contains("\"event\":\"pose\""), "{written}");
    // One tick: 50 ms of mission time, paused again.
    tmux.keys(&["s"]);
    let s = tmux.wait_for("one tick later", LONG, |s| {
        s.contains("PAUSED") && title_time(s) > paused_at
    });
    let stepped = title_time(&s) - paused_at;
    assert!(
        (stepped - 0.05).abs() < 0.011,
        "a step is one tick, not {stepped} s:\n{s}"
    );
    // Faster, resume, and watch it end.
    tmux.keys(&["+", "+", "+", "Space"]);
    let s = tmux.wait_for("the end of the run", LONG, |s| s.contains("SUCCESS"));
    assert!(s.contains("×20") || s.contains("q leave"), "{s}");
    assert!(s.contains("✔ identify"), "{s}");
    assert!(
        s.contains("seen ") && s.contains("pick "),
        "the identify panel:\n{s}"
    );
    assert!(s.contains("target = "), "the blackboard:\n{s}");
    tmux.keys(&["q"]);
    let s = tmux.wait_for("the summary", LONG, |s| s.contains("EXIT="));
    assert!(
        s.contains("mission `look`: success") && s.contains("EXIT=0"),
        "{s}"
    );
    drop(tmux);

    // The same run replayed, with seeking.
    let tmux = Tmux::start(dir.path(), "replay", "trace replay look.jsonl --speed 1000");
    let s = tmux.wait_for("the replay's end", LONG, |s| s.contains("SUCCESS"));
    assert!(s.contains("replay look") && s.contains("PAUSED"), "{s}");
    let end = title_time(&s);
    assert!(s.contains(&format!("t {end:.2} / {end:.2} s")), "{s}");
    tmux.keys(&["Home"]);
    let s = tmux.wait_for("the start", LONG, |s| s.contains("t 0.00 / "));
    assert!(s.contains("· navigate") || s.contains("▶ navigate"), "{s}");
    tmux.keys(&["Right"]);
    let s = tmux.wait_for("ten seconds in", LONG, |s| s.contains("t 10.00 / "));
    assert!(s.contains("▶ navigate") && !s.contains("SUCCESS"), "{s}");
    tmux.keys(&["q"]);
    let s = tmux.wait_for("the exit", LONG, |s| s.contains("EXIT="));
    assert!(s.contains("EXIT=0"), "{s}");
}

#[test]
fn quitting_the_live_view_halts_the_tree_and_completes_the_trace() {
    let dir = scratch();
    let tmux = Tmux::start(
        dir.path(),
        "quit",
        "run look.yaml --live --trace quit.jsonl",
    );
    tmux.wait_for("the live view", LONG, |s| s.contains("▶ navigate"));
    tmux.keys(&["q"]);
    let s = tmux.wait_for("the summary", LONG, |s| s.contains("EXIT="));
    assert!(
        s.contains("quit from the live view") && s.contains("EXIT=1"),
        "{s}"
    );
    let trace = std::fs::read_to_string(dir.path().join("quit.jsonl")).unwrap();
    let last: serde_json::Value = serde_json::from_str(trace.lines().last().unwrap()).unwrap();
    assert_eq!(last["event"], "end", "{last}");
    assert_eq!(last["data"]["status"], "failure");
    assert!(
        last["data"]["reason"]
            .as_str()
            .unwrap()
            .contains("quit from the live view"),
        "{last}"
    );
    let out = errand(dir.path(), &["trace", "summary", "quit.jsonl"]);
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.starts_with("mission `look`: failure: sequence/navigate[0]: quit from the live view"),
        "{text}"
    );
}

#[test]
fn a_trace_summary_names_the_outcome_the_failure_and_the_time_in_each_node() {
    let dir = scratch();
    std::fs::write(
        dir.path().join("lost.yaml"),
        "mission: lost\ntree:\n  sequence:\n    - navigate: { to: central_supply }\n    - identify: { item: scissors-mayo }\n",
    )
    .unwrap();
    let out = errand(dir.path(), &["run", "lost.yaml", "--trace", "lost.jsonl"]);
    assert_eq!(out.status.code(), Some(1));
    let out = errand(dir.path(), &["trace", "summary", "lost.jsonl", "--json"]);
    assert_eq!(out.status.code(), Some(1));
    let d: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(d["mission"], "lost");
    assert_eq!(d["status"], "failure");
    assert_eq!(d["failed_node"], "sequence/identify[1]");
    assert!(
        d["reason"]
            .as_str()
            .unwrap()
            .contains("scissors-mayo not seen"),
        "{d}"
    );
    let nodes = d["nodes"].as_array().unwrap();
    let time = |p: &str| {
        nodes
            .iter()
            .find(|n| n["path"] == p)
            .unwrap_or_else(|| panic!("{p} in {d}"))["running_s"]
            .as_f64()
            .unwrap()
    };
    // The root ran the whole time, the drive most of it; the statuses say so.
    let trace = std::fs::read_to_string(dir.path().join("lost.jsonl")).unwrap();
    let end: serde_json::Value = serde_json::from_str(trace.lines().last().unwrap()).unwrap();
    let total = end["t"].as_f64().unwrap();
    assert!((time("sequence") - total).abs() < 0.1, "{d}");
    assert!(time("sequence/navigate[0]") > 0.8 * total, "{d}");
    assert_eq!(nodes[0]["path"], "sequence", "most time first: {d}");
    let text = errand(dir.path(), &["trace", "summary", "lost.jsonl"]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.starts_with("mission `lost`: failure: sequence/identify[1]: scissors-mayo not seen"),
        "{text}"
    );
    assert!(text.contains("time per node"), "{text}");
    // A line that is no event is pointed at.
    std::fs::write(
        dir.path().join("bad.jsonl"),
        format!("{}\nnot json\n", trace.lines().next().unwrap()),
    )
    .unwrap();
    let out = errand(dir.path(), &["trace", "summary", "bad.jsonl"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.jsonl:2:1") && err.contains("line 2 is not a trace event"),
        "{err}"
    );
}

#[test]
fn without_a_terminal_live_falls_back_to_lines_and_replay_says_what_to_use() {
    let dir = scratch();
    let out = errand(dir.path(), &["run", "look.yaml", "--live"]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--live needs a terminal"), "{err}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("mission `look`: success"));
    let out = errand(dir.path(), &["run", "look.yaml", "--trace", "t.jsonl"]);
    assert!(out.status.success());
    let out = errand(dir.path(), &["trace", "replay", "t.jsonl"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("trace summary"), "{err}");
    let out = errand(dir.path(), &["run", "look.yaml", "--live", "--speed", "0"]);
    assert_eq!(out.status.code(), Some(2));
}
