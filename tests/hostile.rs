//! The hostile-input campaign's second round (issue #33), one test per defect, through the
//! command line as a technician, a shard file or an editor meets them: escapes that reached the
//! terminal, panics on sizes and durations, readers that waited on a pipe, shards that did not
//! belong to their study, the language server's transport.

mod support;

use std::io::{Read, Write};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use support::{BIN, errand, errand_in, root};

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn no_panic(o: &Output) {
    let t = text(o);
    assert!(!t.contains("panicked"), "{t}");
    assert_ne!(o.status.code(), Some(101), "{t}");
    assert!(o.status.code().is_some(), "killed by a signal: {t}");
}

fn no_escape(o: &Output) {
    for (what, bytes) in [("stdout", &o.stdout), ("stderr", &o.stderr)] {
        assert!(
            !bytes.iter().any(|b| *b == 0x1b || *b == 0x07),
            "an escape or a bell reached the terminal on {what}: {:?}",
            String::from_utf8_lossy(bytes)
        );
    }
}

const EVIL: &str = "9\u{1b}]0;PWNED\u{07}\u{1b}[2J";

/// A ward of its own: the demo ward's map and locations without templates, and `missions`.
fn ward(missions: &[(&str, &str)]) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    for f in ["maps/ward.yaml", "maps/ward.pgm"] {
        std::fs::create_dir_all(d.path().join(f).parent().unwrap()).unwrap();
        std::fs::copy(root().join(f), d.path().join(f)).unwrap();
    }
    let locations = std::fs::read_to_string(root().join("locations.yaml"))
        .unwrap()
        .replace("templates: templates/\n", "");
    std::fs::write(d.path().join("locations.yaml"), locations).unwrap();
    for (name, text) in missions {
        std::fs::write(d.path().join(name), text).unwrap();
    }
    d
}

/// #33 (6): a mission's `log:` text and name, a trace's mission name and node paths, a shard's
/// mission name: each reached the terminal with its escapes.
#[test]
fn escapes_from_files_never_reach_the_terminal() {
    let mission =
        "mission: \"x\\e]0;PWNED\\a\\e[2J\"\ntree:\n  log: \"hello \\e[31mred\\e[0m \\a\"\n";
    let d = ward(&[("evil.yaml", mission)]);
    let run = errand_in(d.path(), &["run", "evil.yaml", "--trace", "t.jsonl"]);
    no_panic(&run);
    assert!(run.status.success(), "{}", text(&run));
    assert!(text(&run).contains("hello ?[31mred"), "{}", text(&run));
    no_escape(&run);
    let summary = errand_in(d.path(), &["trace", "summary", "t.jsonl"]);
    no_panic(&summary);
    no_escape(&summary);
    assert!(
        text(&summary).contains("mission `x?]0;PWNED??[2J`"),
        "{}",
        text(&summary)
    );

    // A trace whose node path is an escape.
    let trace = format!(
        "{}\n{}\n{}\n",
        json!({"t": 0.0, "event": "start", "path": "", "data": {"mission": EVIL, "nodes": [{"depth": 0, "path": EVIL, "type": "log"}]}}),
        json!({"t": 0.0, "event": "status", "path": EVIL, "from": "idle", "to": "running"}),
        json!({"t": 1.0, "event": "end", "path": "", "data": {"status": "success"}}),
    );
    std::fs::write(d.path().join("evil.jsonl"), trace).unwrap();
    let o = errand_in(d.path(), &["trace", "summary", "evil.jsonl"]);
    no_panic(&o);
    no_escape(&o);

    // A shard whose mission name carries escapes.
    let o = errand_in(
        d.path(),
        &[
            "sim",
            "evil.yaml",
            "--runs",
            "2",
            "--shard",
            "1/2",
            "--json",
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let mut shard: Value = serde_json::from_slice(&o.stdout).unwrap();
    shard["inputs"]["mission"] = EVIL.into();
    std::fs::write(d.path().join("a.json"), shard.to_string()).unwrap();
    let o = errand_in(d.path(), &["sim", "merge", "a.json"]);
    no_panic(&o);
    no_escape(&o);
    assert!(text(&o).contains("9?]0;PWNED"), "{}", text(&o));
}

/// #33 (9): a node path of 65,536 characters or more panicked `trace summary` (a format width).
#[test]
fn a_long_node_path_is_cut_not_a_panic() {
    let d = tempfile::tempdir().unwrap();
    let path = "n".repeat(70_000);
    let trace = format!(
        "{}\n{}\n{}\n{}\n",
        json!({"t": 0.0, "event": "start", "path": "", "data": {"mission": "m", "nodes": [{"depth": 0, "path": path, "type": "log"}]}}),
        json!({"t": 0.0, "event": "status", "path": path, "from": "idle", "to": "running"}),
        json!({"t": 1.0, "event": "status", "path": path, "from": "running", "to": "success"}),
        json!({"t": 1.0, "event": "end", "path": "", "data": {"status": "success"}}),
    );
    std::fs::write(d.path().join("t.jsonl"), trace).unwrap();
    let o = errand_in(d.path(), &["trace", "summary", "t.jsonl"]);
    no_panic(&o);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("nnn…"), "{}", text(&o));
}

/// #33 (10): durations and rates past what a Duration holds panicked; a rate of 1e-9 Hz ran
/// for ever. Each is a usage error now, saying the range.
#[test]
fn absurd_durations_rates_and_speeds_are_usage_errors() {
    let d = ward(&[]);
    let patrol = root().join("missions/patrol.yaml");
    let patrol = patrol.to_str().unwrap();
    for (args, says) in [
        (
            vec!["run", patrol, "--max-time", "99999999999999999999999h"],
            "at most 30 days",
        ),
        (vec!["run", patrol, "--max-time", "0s"], "above 0"),
        (
            vec!["run", patrol, "--rate", "1e-300"],
            "--rate must be from 1 to 10000",
        ),
        (
            vec!["run", patrol, "--rate", "1e-9"],
            "--rate must be from 1",
        ),
        (
            vec![
                "sim",
                patrol,
                "--runs",
                "2",
                "--max-time",
                "99999999999999999999999h",
            ],
            "at most 30 days",
        ),
        (
            vec!["sim", patrol, "--runs", "2", "--rate", "1e-300"],
            "--rate",
        ),
        (
            vec!["serve", "--max-time", "99999999999999999999999h"],
            "at most 30 days",
        ),
        (
            vec!["robot-sim", "--idle-timeout", "99999999999999999999999h"],
            "at most 30 days",
        ),
        (
            vec![
                "vehicle",
                "--broker",
                "mqtt://127.0.0.1:9",
                "--manufacturer",
                "m",
                "--serial",
                "s",
                "--step-limit",
                "99999999999999999999999h",
            ],
            "at most 30 days",
        ),
        (
            vec![
                "vehicle",
                "--broker",
                "mqtt://127.0.0.1:9",
                "--manufacturer",
                "m",
                "--serial",
                "s",
                "--speed",
                "1e-300",
            ],
            "--speed must be a factor from 0.01",
        ),
        (
            vec!["run", patrol, "--live", "--speed", "1e-300"],
            "from 0.01 to 100000",
        ),
    ] {
        let t0 = Instant::now();
        let o = errand_in(d.path(), &args);
        no_panic(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains(says),
            "{args:?}: {says:?} in {}",
            text(&o)
        );
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "{args:?} took {:?}",
            t0.elapsed()
        );
    }
}

/// #33 (11): three readers skipped the input guard and waited on a pipe for ever.
#[test]
fn pipes_and_devices_are_refused_by_every_reader() {
    let d = tempfile::tempdir().unwrap();
    let fifo = |p: &Path| {
        let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    };
    // identify --eval DIR with a FIFO as a scene.
    let scenes = d.path().join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    fifo(&scenes.join("zz.json"));
    // check DIR with a FIFO and /dev/zero named as missions.
    let missions = d.path().join("missions");
    std::fs::create_dir_all(&missions).unwrap();
    std::fs::copy(
        root().join("missions/patrol.yaml"),
        missions.join("patrol.yaml"),
    )
    .unwrap();
    fifo(&missions.join("pipe.yaml"));
    std::os::unix::fs::symlink("/dev/zero", missions.join("zero.yaml")).unwrap();
    let locations = root().join("locations.yaml");
    let locations = locations.to_str().unwrap();
    let png = root().join("templates/clamp-kelly.front.png");
    for args in [
        vec![
            "--locations",
            locations,
            "identify",
            "--eval",
            scenes.to_str().unwrap(),
        ],
        vec![
            "--locations",
            locations,
            "check",
            missions.to_str().unwrap(),
        ],
        vec![
            "--locations",
            "/dev/zero",
            "identify",
            png.to_str().unwrap(),
        ],
    ] {
        let mut child = Command::new(BIN)
            .args(&args)
            .current_dir(d.path())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if t0.elapsed() > Duration::from_secs(30) {
                let _ = child.kill();
                panic!("{args:?} still reads after 30 s");
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert_ne!(status.code(), Some(101), "{args:?}: {err}");
    }
}

/// A study's shard as `sim --shard i/n --json` writes it, in `dir` as `name`.
fn shard(dir: &Path, i: u32, n: u32, runs: u32, name: &str) -> Value {
    let patrol = root().join("missions/patrol.yaml");
    let o = errand_in(
        dir,
        &[
            "--locations",
            root().join("locations.yaml").to_str().unwrap(),
            "sim",
            patrol.to_str().unwrap(),
            "--runs",
            &runs.to_string(),
            "--shard",
            &format!("{i}/{n}"),
            "--json",
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    std::fs::write(dir.join(name), v.to_string()).unwrap();
    v
}

/// #33 (12): a shard carrying a run the study never had (index 999, seed 4242) merged into a
/// 4-run study as "5 runs (seeds 1–4242)"; a shard 7/5 merged; seeds were never checked.
#[test]
fn sim_merge_refuses_runs_that_are_not_the_studys() {
    let d = tempfile::tempdir().unwrap();
    let a = shard(d.path(), 1, 2, 4, "a.json");
    shard(d.path(), 2, 2, 4, "b.json");
    let merge = |files: &[&str]| {
        let mut args = vec!["sim", "merge"];
        args.extend(files);
        let o = errand_in(d.path(), &args);
        no_panic(&o);
        o
    };
    let o = merge(&["a.json", "b.json"]);
    assert!(o.status.success(), "{}", text(&o));
    for (name, change, says) in [
        (
            "foreign.json",
            Box::new(|v: &mut Value| {
                let mut r = v["runs"][0].clone();
                r["index"] = 999.into();
                r["seed"] = 4242.into();
                v["runs"].as_array_mut().unwrap().push(r);
            }) as Box<dyn Fn(&mut Value)>,
            "run 999 is not in its study of 4 runs",
        ),
        (
            "seven.json",
            Box::new(|v: &mut Value| v["shard"] = json!({"index": 7, "of": 5})),
            "shard 7/5 is not one",
        ),
        (
            "seed.json",
            Box::new(|v: &mut Value| v["runs"][0]["seed"] = 77.into()),
            "has seed 77; in a study from seed 1 it has seed 1",
        ),
        (
            "other.json",
            Box::new(|v: &mut Value| v["runs"][0]["index"] = 1.into()),
            "is not one of shard 1/2's",
        ),
    ] {
        let mut v = a.clone();
        change(&mut v);
        std::fs::write(d.path().join(name), v.to_string()).unwrap();
        let o = merge(&[name, "b.json"]);
        assert_eq!(o.status.code(), Some(1), "{name}: {}", text(&o));
        assert!(text(&o).contains(says), "{name}: {says:?} in {}", text(&o));
    }
}

/// #33 (13): `--runs 300000000` allocated 4 GB of indices before the first run; `--runs
/// 2^64−1 --shard 1/2^64−1` walked every index, deaf to SIGTERM.
#[test]
fn huge_studies_are_refused_or_cost_nothing_before_their_runs() {
    let patrol = root().join("missions/patrol.yaml");
    let patrol = patrol.to_str().unwrap();
    for args in [
        vec!["sim", patrol, "--runs", "300000000"],
        vec![
            "sim",
            patrol,
            "--runs",
            "18446744073709551615",
            "--shard",
            "1/18446744073709551615",
        ],
    ] {
        let o = errand(&args);
        no_panic(&o);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(
            text(&o).contains("--runs must be from 1 to 10000000"),
            "{}",
            text(&o)
        );
    }
    // The largest study's last shard has one run: it is made at once.
    let t0 = Instant::now();
    let o = errand(&[
        "sim",
        patrol,
        "--runs",
        "10000000",
        "--shard",
        "10000000/10000000",
        "--json",
        "-q",
        "--max-time",
        "1s",
    ]);
    assert!(t0.elapsed() < Duration::from_secs(60), "{:?}", t0.elapsed());
    let v: Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|_| panic!("{}", text(&o)));
    assert_eq!(v["runs"].as_array().unwrap().len(), 1);
    assert_eq!(v["runs"][0]["index"], 9_999_999);
}

/// The language server, started under a 1 GB address-space limit, spoken to with raw bytes.
struct Lsp {
    child: std::process::Child,
    out: std::sync::mpsc::Receiver<Value>,
}

impl Lsp {
    fn start() -> Lsp {
        let mut child = Command::new("sh")
            .args(["-c", &format!("ulimit -v 1000000; exec {BIN} lsp")])
            .current_dir(std::env::temp_dir())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
        let (tx, out) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            use std::io::BufRead;
            loop {
                let mut len = 0;
                loop {
                    let mut line = String::new();
                    if stdout.read_line(&mut line).unwrap_or(0) == 0 {
                        return;
                    }
                    let l = line.trim_end();
                    if l.is_empty() {
                        break;
                    }
                    if let Some(v) = l.strip_prefix("Content-Length: ") {
                        len = v.parse().unwrap();
                    }
                }
                let mut body = vec![0; len];
                if stdout.read_exact(&mut body).is_err() {
                    return;
                }
                if tx.send(serde_json::from_slice(&body).unwrap()).is_err() {
                    return;
                }
            }
        });
        Lsp { child, out }
    }

    fn raw(&mut self, bytes: &[u8]) {
        let stdin = self.child.stdin.as_mut().unwrap();
        stdin.write_all(bytes).unwrap();
        stdin.flush().unwrap();
    }

    fn send(&mut self, v: Value) {
        let body = v.to_string();
        self.raw(format!("Content-Length: {}\r\n\r\n{body}", body.len()).as_bytes());
    }

    fn next(&self) -> Value {
        self.out
            .recv_timeout(Duration::from_secs(20))
            .expect("an answer from errand lsp")
    }

    /// The next response, past any notifications (diagnostics for the files a mission names).
    fn reply(&self) -> Value {
        loop {
            let v = self.next();
            if v.get("id").is_some() {
                return v;
            }
        }
    }

    fn exit_code(mut self) -> Option<i32> {
        drop(self.child.stdin.take());
        let t0 = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s.code();
            }
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "errand lsp did not end"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

fn init(id: i64) -> Value {
    json!({"jsonrpc": "2.0", "id": id, "method": "initialize", "params": {"processId": null, "rootUri": null, "capabilities": {}}})
}

/// #33 (7): a header announcing 2.2 GB held the memory (aborting under a 1 GB limit); the
/// largest u64 panicked; one bad body ended the session; `exit` without `shutdown` exited 0; a
/// request after `shutdown` killed the server; positions ≥ 2³² wrapped.
#[test]
fn the_language_server_survives_its_transport() {
    let mut s = Lsp::start();
    s.raw(b"Content-Length: 2200000000\r\n\r\n");
    s.raw(&vec![b' '; 1 << 20]);
    drop(s.child.stdin.take());
    let e = s.next();
    assert_eq!(e["error"]["code"], -32700, "{e}");
    assert_eq!(s.exit_code(), Some(1), "no shutdown was asked");

    let mut s = Lsp::start();
    s.raw(b"Content-Length: 18446744073709551615\r\n\r\n");
    drop(s.child.stdin.take());
    assert_eq!(s.next()["error"]["code"], -32700);
    assert_eq!(s.exit_code(), Some(1));

    let mut s = Lsp::start();
    s.raw(b"Content-Length: 9\r\n\r\n{not json");
    assert_eq!(s.next()["error"]["code"], -32700);
    s.raw(b"Content-Length: 8\r\n\r\n\"\\ud800\"");
    assert_eq!(s.next()["error"]["code"], -32700);
    s.raw(b"Content-Length: 2\r\n\r\n\xff\xfe");
    assert_eq!(s.next()["error"]["code"], -32700);
    s.send(json!({"jsonrpc": "2.0", "id": 1, "method": "textDocument/hover", "params": {}}));
    assert_eq!(s.next()["error"]["code"], -32002, "before initialize");
    let body = init(2).to_string();
    s.raw(format!("Content-Length: {}\n\n{body}", body.len()).as_bytes());
    let r = s.next();
    assert_eq!(r["id"], 2, "{r}");
    assert!(r["result"]["capabilities"].is_object(), "{r}");
    s.send(json!({"jsonrpc": "2.0", "method": "initialized", "params": {}}));
    let uri = format!("file://{}", root().join("missions/patrol.yaml").display());
    let patrol = std::fs::read_to_string(root().join("missions/patrol.yaml")).unwrap();
    s.send(json!({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": {"uri": uri, "languageId": "yaml", "version": 1, "text": patrol}}}));
    let d = s.next();
    assert_eq!(d["method"], "textDocument/publishDiagnostics", "{d}");
    s.send(json!({"jsonrpc": "2.0", "id": 3, "method": "textDocument/hover",
                  "params": {"textDocument": {"uri": uri}, "position": {"line": 4294967298u64, "character": 3}}}));
    let r = s.reply();
    assert_eq!(
        (r["id"].clone(), r["error"]["code"].clone()),
        (json!(3), json!(-32602)),
        "{r}"
    );
    s.send(json!({"jsonrpc": "2.0", "id": 4, "method": "shutdown"}));
    assert_eq!(s.reply()["id"], 4);
    s.send(json!({"jsonrpc": "2.0", "id": 5, "method": "textDocument/hover", "params": {}}));
    let r = s.reply();
    assert_eq!(
        (r["id"].clone(), r["error"]["code"].clone()),
        (json!(5), json!(-32600)),
        "{r}"
    );
    s.send(json!({"jsonrpc": "2.0", "method": "exit"}));
    assert_eq!(s.exit_code(), Some(0), "exit after shutdown");

    let mut s = Lsp::start();
    s.send(init(1));
    s.next();
    s.send(json!({"jsonrpc": "2.0", "method": "exit"}));
    assert_eq!(s.exit_code(), Some(1), "exit without shutdown");
}
