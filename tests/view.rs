//! Seeing a run as a person does: `run --live` and `trace replay` on a real terminal (tmux,
//! driven with send-keys and read with capture-pane), the trace followed while it is written,
//! `trace summary`, and the fallback without a terminal.

mod support;
use support::root;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

#[path = "support/ward_terminal.rs"]
mod ward_terminal;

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
            // A socket per server: a `kill-server` returns before the old server has gone, and
            // a new session on its socket can reach the dying one ("server exited unexpectedly").
            sock: dir.join(format!("tmux-{name}.sock")),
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

/// `s` on a view paused at `paused_at`: one tick (50 ms of mission time), paused again.
fn step_one_tick(tmux: &Tmux, paused_at: f64) {
    tmux.keys(&["s"]);
    let s = tmux.wait_for("one tick later", LONG, |s| {
        s.contains("PAUSED") && title_time(s) > paused_at
    });
    let stepped = title_time(&s) - paused_at;
    assert!(
        (stepped - 0.05).abs() < 0.011,
        "a step is one tick, not {stepped} s:\n{s}"
    );
}

#[test]
fn a_live_run_pauses_steps_speeds_up_ends_and_replays_with_seeking() {
    let dir = scratch();
    let tmux = Tmux::start(
        dir.path(),
        "live",
        "run look.yaml --live --speed 2 --trace look.jsonl",
    );
    let s = tmux.wait_for("the live view a second into the run", LONG, |s| {
        s.contains("dry run")
            && s.contains("▶ navigate")
            && s.contains(" Map ")
            && title_time(s) >= 1.0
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
    let s = tmux.wait_for("PAUSED in the title", LONG, |s| {
        s.lines().next().is_some_and(|l| l.contains("PAUSED"))
    });
    assert!(
        !s.lines().next().unwrap_or("").contains("running"),
        "the title says PAUSED, not running (#36):\n{s}"
    );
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
    step_one_tick(&tmux, paused_at);
    // Faster, resume, and watch it end.
    tmux.keys(&["+", "+", "+", "Space"]);
    // The title says SUCCESS first; the panels below it are written after, row by row, so wait
    // for all of them (a panel that never shows fails on the timeout, with the screen).
    let s = tmux.wait_for(
        "the end: the tree, identify panel and blackboard",
        LONG,
        |s| {
            s.contains("SUCCESS")
                && s.contains("✔ identify")
                && s.contains("seen ")
                && s.contains("pick ")
                && s.contains("target = ")
        },
    );
    assert!(s.contains("×20") || s.contains("q leave"), "{s}");
    tmux.keys(&["q"]);
    let s = tmux.wait_for("the summary", LONG, |s| s.contains("EXIT="));
    assert!(
        s.contains("mission `look`: success") && s.contains("EXIT=0"),
        "{s}"
    );
    drop(tmux);

    // The same run replayed, with seeking.
    let tmux = Tmux::start(dir.path(), "replay", "trace replay look.jsonl --speed 1000");
    // The title (SUCCESS) and the footer (PAUSED) are in one frame, but the terminal is written
    // top to bottom: a capture may fall between them.
    let s = tmux.wait_for("the replay's end, paused", LONG, |s| {
        s.contains("SUCCESS") && s.contains("PAUSED")
    });
    assert!(s.contains("replay look"), "{s}");
    let end = title_time(&s);
    assert!(s.contains(&format!("t {end:.2} / {end:.2} s")), "{s}");
    // A seek redraws the whole frame, title first: a capture may show the new time over the old
    // tree, so wait for the tree too (a wrong tree still fails, on the timeout, with the screen).
    tmux.keys(&["Home"]);
    let s = tmux.wait_for("the start, navigate not yet done", LONG, |s| {
        s.contains("t 0.00 / ") && (s.contains("· navigate") || s.contains("▶ navigate"))
    });
    assert!(!s.contains("✔ navigate"), "{s}");
    tmux.keys(&["Right"]);
    let s = tmux.wait_for("ten seconds in, navigating", LONG, |s| {
        s.contains("t 10.00 / ") && s.contains("▶ navigate")
    });
    assert!(!s.contains("SUCCESS"), "{s}");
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
fn serve_live_shows_the_requests_and_their_missions_pauses_steps_and_stops_safely() {
    let dir = scratch();
    let mut ward = ward_terminal::Terminal::new();
    let journal = dir.path().join("journal.jsonl");
    let tmux = Tmux::start(
        dir.path(),
        "serve",
        &format!(
            "serve --port {} --journal {} --mission {} --live --speed 5",
            ward.path,
            journal.display(),
            root().join("missions/fetch.yaml").display()
        ),
    );
    let s = tmux.wait_for("the server's view", LONG, |s| {
        s.contains("waiting for requests") && s.contains("Requests · 0 waiting")
    });
    assert!(s.contains(&format!("serve {}", ward.path)), "{s}");
    ward.type_line("FETCH forceps-adson FROM central_supply TO or_3");
    assert_eq!(ward.expect(LONG.as_secs(), |l| l.starts_with("OK")), "OK 1");
    let s = tmux.wait_for("the request's mission running", LONG, |s| {
        s.contains("< FETCH forceps-adson FROM central_supply TO or_3")
            && s.contains("> OK 1")
            && s.contains("running #1 forceps-adson")
            && s.contains("▶ navigate")
            && title_time(s) >= 1.0
    });
    assert!(s.contains("item = forceps-adson"), "the blackboard:\n{s}");
    assert!(s.contains("×5"), "the speed:\n{s}");
    // Paused: mission time stands still; one step is one tick.
    tmux.keys(&["Space"]);
    let s = tmux.wait_for("PAUSED", LONG, |s| s.contains("PAUSED"));
    std::thread::sleep(Duration::from_millis(300));
    let paused_at = title_time(&tmux.screen());
    std::thread::sleep(Duration::from_millis(700));
    let s2 = tmux.screen();
    assert_eq!(title_time(&s2), paused_at, "paused, time moved:\n{s}\n{s2}");
    step_one_tick(&tmux, paused_at);
    // Faster, resumed: the request is done, on the ward's terminal and on the screen.
    tmux.keys(&["+", "+", "+", "+", "+", "Space"]);
    assert_eq!(
        ward.expect(LONG.as_secs(), |l| l.starts_with("DONE")
            || l.starts_with("FAILED")),
        "DONE 1"
    );
    let s = tmux.wait_for("the request done", LONG, |s| {
        s.contains("> DONE 1") && s.contains("1 done")
    });
    assert!(s.contains("SUCCESS") && s.contains("×1000"), "{s}");
    // A second request, slower; `q` while it runs stops the server as SIGTERM would.
    tmux.keys(&["-", "-", "-", "-", "-"]);
    tmux.wait_for("×5 again", LONG, |s| s.contains("×5 "));
    ward.type_line("FETCH scissors-mayo FROM central_supply TO or_3");
    assert_eq!(ward.expect(LONG.as_secs(), |l| l.starts_with("OK")), "OK 2");
    tmux.wait_for("the second mission running", LONG, |s| {
        s.contains("running #2 scissors-mayo") && s.contains("▶ navigate")
    });
    tmux.keys(&["q"]);
    let failed = ward.expect(LONG.as_secs(), |l| {
        l.starts_with("FAILED") || l.starts_with("DONE")
    });
    assert!(
        failed.starts_with("FAILED 2 interrupted") && failed.contains("quit from the live view"),
        "{failed}"
    );
    let s = tmux.wait_for("the exit", LONG, |s| s.contains("EXIT="));
    assert!(
        s.contains("serve: stopped from the live view: 1 done, 1 failed") && s.contains("EXIT=0"),
        "{s}"
    );
    let events: Vec<String> = std::fs::read_to_string(&journal)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["event"] != "robot")
        .map(|v| format!("{} {}", v["event"].as_str().unwrap(), v["id"]))
        .collect();
    assert_eq!(
        events,
        [
            "accepted 1",
            "started 1",
            "done 1",
            "accepted 2",
            "started 2",
            "failed 2"
        ]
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

#[test]
fn a_watched_mission_runs_again_when_a_file_it_reads_is_saved() {
    use std::io::{BufRead, BufReader};
    use std::sync::{Arc, Mutex};
    let dir = scratch();
    let mut child = Command::new(env!("CARGO_BIN_EXE_errand"))
        .current_dir(dir.path())
        .arg("--locations")
        .arg(root().join("locations.yaml"))
        .args(["run", "look.yaml", "--watch", "--trace", "look.jsonl"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("errand runs");
    let seen = Arc::new(Mutex::new(String::new()));
    let readers: Vec<_> = [
        Box::new(child.stdout.take().unwrap()) as Box<dyn std::io::Read + Send>,
        Box::new(child.stderr.take().unwrap()),
    ]
    .into_iter()
    .map(|pipe| {
        let seen = seen.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                let mut s = seen.lock().unwrap();
                s.push_str(&line);
                s.push('\n');
            }
        })
    })
    .collect();
    let wait = |what: &str, ok: &dyn Fn(&str) -> bool| {
        let t0 = Instant::now();
        loop {
            let s = seen.lock().unwrap().clone();
            if ok(&s) {
                return;
            }
            assert!(t0.elapsed() < LONG, "waited for {what}; so far:\n{s}");
            std::thread::sleep(Duration::from_millis(50));
        }
    };
    let successes = |s: &str| s.matches("mission `look`: success").count();
    wait("the first run", &|s| {
        successes(s) == 1 && s.contains("watching for saves")
    });
    // The trace the run writes is not taken for an edit.
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(successes(&seen.lock().unwrap()), 1);
    // A typo saved: the new diagnostic, pointed at its place.
    let good = std::fs::read_to_string(dir.path().join("look.yaml")).unwrap();
    std::fs::write(
        dir.path().join("look.yaml"),
        good.replace("central_supply", "central_suply"),
    )
    .unwrap();
    wait("the diagnostic", &|s| {
        s.contains("look.yaml saved") && s.contains("central_suply") && s.contains("look.yaml:4")
    });
    // Fixed, saved the way editors do (a new file renamed over the old): a new run.
    std::fs::write(dir.path().join("look.yaml.tmp"), &good).unwrap();
    std::fs::rename(
        dir.path().join("look.yaml.tmp"),
        dir.path().join("look.yaml"),
    )
    .unwrap();
    wait("the second run", &|s| successes(s) == 2);
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let status = child.wait().unwrap();
    for r in readers {
        r.join().unwrap();
    }
    assert!(
        status.code().is_some(),
        "Ctrl-C ends the watch with an exit code"
    );
}

#[test]
fn a_trace_exported_as_mcap_has_each_kind_of_event_on_its_channel() {
    let dir = scratch();
    let out = errand(dir.path(), &["run", "look.yaml", "--trace", "look.jsonl"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = errand(
        dir.path(),
        &["trace", "export", "look.jsonl", "--mcap", "look.mcap"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.path().join("look.jsonl")).unwrap();
    let events: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let count = |kinds: &[&str]| {
        events
            .iter()
            .filter(|e| kinds.contains(&e["event"].as_str().unwrap()))
            .count() as u64
    };
    let bytes = std::fs::read(dir.path().join("look.mcap")).unwrap();
    let mut topics: std::collections::BTreeMap<String, u64> = Default::default();
    let mut schemas: std::collections::BTreeMap<String, String> = Default::default();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        let json_schema: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        let msg: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        let validator = jsonschema::validator_for(&json_schema).unwrap();
        assert!(
            validator.is_valid(&msg),
            "{} message does not fit its schema {}: {msg}",
            m.channel.topic,
            schema.name
        );
        *topics.entry(m.channel.topic.clone()).or_default() += 1;
        schemas.insert(m.channel.topic.clone(), schema.name.clone());
    }
    let poses = count(&["pose"]);
    assert!(poses > 10);
    assert_eq!(topics["/robot/pose/estimate"], poses);
    assert_eq!(topics["/robot/pose/true"], poses);
    assert_eq!(topics["/sonar"], poses);
    assert_eq!(topics["/plan"], count(&["plan"]));
    assert_eq!(topics["/tree/status"], count(&["status", "halted"]));
    assert_eq!(topics["/log"], count(&["log", "print", "action"]));
    assert_eq!(topics["/identify"], count(&["identify"]));
    assert_eq!(topics["/camera/tray"], 1, "the picture identify looked at");
    assert_eq!(schemas["/robot/pose/true"], "foxglove.PoseInFrame");
    assert_eq!(schemas["/camera/tray"], "foxglove.CompressedImage");
    assert_eq!(schemas["/log"], "foxglove.Log");
    // The picture is a PNG a viewer opens.
    let pic = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == "/camera/tray")
        .unwrap();
    let msg: serde_json::Value = serde_json::from_slice(&pic.data).unwrap();
    use base64::Engine as _;
    let png = base64::engine::general_purpose::STANDARD
        .decode(msg["data"].as_str().unwrap())
        .unwrap();
    let img = image::load_from_memory(&png).unwrap();
    assert!(
        img.width() >= 256 && img.height() >= 192,
        "{}×{}",
        img.width(),
        img.height()
    );
    // The ward's map, so Foxglove draws the walls (#36): a grid of the map's size whose
    // cells are the map's, the bottom row first, walls 100 and free floor 0.
    assert_eq!(topics["/map"], 1);
    assert_eq!(schemas["/map"], "foxglove.Grid");
    let grid = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == "/map")
        .unwrap();
    let g: serde_json::Value = serde_json::from_slice(&grid.data).unwrap();
    let cells = base64::engine::general_purpose::STANDARD
        .decode(g["data"].as_str().unwrap())
        .unwrap();
    let cols = g["column_count"].as_u64().unwrap() as usize;
    assert!(
        cols > 10 && cells.len().is_multiple_of(cols),
        "{cols} {}",
        cells.len()
    );
    let walls = cells.iter().filter(|&&c| c == 100).count();
    let free = cells.iter().filter(|&&c| c == 0).count();
    assert!(walls > 100 && free > walls, "walls {walls}, free {free}");
    assert_eq!(g["frame_id"], "map");
    // The summary section agrees (Foxglove reads it to list the channels).
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    let stats = summary.stats.expect("statistics");
    assert_eq!(stats.message_count, topics.values().sum::<u64>());
}
