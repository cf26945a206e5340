//! The serial link end to end, over real pseudo-terminals (and TCP loopback): `errand serve`
//! taking requests, `errand robot-sim` behind the robot protocol, `errand run --robot serial:`.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use errand::line::{Framed, unframe, with_checksum};

#[path = "support/ward_terminal.rs"]
mod ward_terminal;
use ward_terminal::Terminal;

const BIN: &str = env!("CARGO_BIN_EXE_errand");

/// A child process killed when the test ends, however it ends.
struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Proc {
    fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([sig, &self.0.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill {sig}");
    }
}

fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("errand-link-{name}-"))
        .tempdir()
        .unwrap()
}

fn serve(port: &str, journal: &Path, extra: &[&str]) -> Proc {
    let mut args = vec![
        "serve",
        "--port",
        port,
        "--journal",
        journal.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    // What the server says on stderr goes beside the journal, for a failing test's reader.
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(journal.with_extension("log"))
        .unwrap();
    Proc(
        Command::new(BIN)
            .args(&args)
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap(),
    )
}

fn journal_events(p: &Path) -> Vec<String> {
    std::fs::read_to_string(p)
        .unwrap_or_default()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            format!("{} {}", v["event"].as_str().unwrap(), v["id"])
        })
        // Where the robot stood between missions: not a request's event.
        .filter(|e| !e.starts_with("robot "))
        .collect()
}

/// The quick request: the Adson forceps lie free in the central supply tray (seed 1).
const QUICK: &str = "FETCH forceps-adson FROM central_supply TO or_3";

#[test]
fn a_fetch_from_request_line_to_done_with_checksums() {
    let d_tmp = scratch("fetch");
    let d = d_tmp.path().to_path_buf();
    let journal = d.join("journal.jsonl");
    let mut t = Terminal::new();
    let _s = serve(&t.path, &journal, &[]);
    std::thread::sleep(Duration::from_millis(300));
    t.type_line(&with_checksum(QUICK));
    let ok = t.expect(20, |l| l.starts_with("OK"));
    // Checksummed request, checksummed answers.
    assert_eq!(unframe(&ok), Framed::Checked("OK 1"));
    t.expect(20, |l| l.starts_with("PROGRESS 1 started"));
    let done = t.expect(120, |l| l.starts_with("DONE") || l.starts_with("FAILED"));
    assert_eq!(unframe(&done), Framed::Checked("DONE 1"), "{:?}", t.seen);
    assert!(t.seen.iter().any(|l| l.starts_with("PROGRESS 1 deliver")));
    assert_eq!(
        journal_events(&journal),
        ["accepted 1", "started 1", "done 1"]
    );
    // Plain lines get plain answers.
    t.type_line("status");
    assert_eq!(t.expect(10, |l| l.starts_with("STATUS")), "STATUS idle");
}

#[test]
fn bad_lines_are_answered_and_never_acted_on() {
    let d_tmp = scratch("bad");
    let d = d_tmp.path().to_path_buf();
    let journal = d.join("journal.jsonl");
    let mut t = Terminal::new();
    let _s = serve(&t.path, &journal, &[]);
    std::thread::sleep(Duration::from_millis(300));
    // A corrupted line: one character changed after the checksum was computed.
    let good = with_checksum("FETCH forceps-adson");
    t.type_line(&good.replace("adson", "adsom"));
    assert_eq!(t.expect(10, |l| l.starts_with("ERR")), "ERR checksum");
    t.type_line("FETCH forceps-adsom");
    let e = t.expect(10, |l| l.starts_with("ERR"));
    assert!(e.contains("did you mean `forceps-adson`"), "{e}");
    t.type_line("FETCH forceps-adson TO nowhere");
    let e = t.expect(10, |l| l.starts_with("ERR"));
    assert!(
        e.contains("unknown location `nowhere`") && e.contains("or_3"),
        "{e}"
    );
    t.type_line("FETCH forceps-adson FROM or_3");
    let e = t.expect(10, |l| l.starts_with("ERR"));
    assert!(
        e.contains("or_3 is a destination, not a source") && e.contains("central_supply"),
        "{e}"
    );
    t.type_line("FECTH forceps-adson");
    assert!(
        t.expect(10, |l| l.starts_with("ERR"))
            .contains("did you mean FETCH")
    );
    std::io::Write::write_all(t.lines.port(), &[0xff, 0x00, b'\r']).unwrap();
    t.expect(10, |l| l.starts_with("ERR"));
    let long = format!("FETCH {}\r", "x".repeat(5000));
    std::io::Write::write_all(t.lines.port(), long.as_bytes()).unwrap();
    assert!(t.expect(10, |l| l.starts_with("ERR")).contains("too long"));
    t.type_line("CANCEL 1");
    assert!(
        t.expect(10, |l| l.starts_with("ERR"))
            .contains("no request 1")
    );
    t.type_line("HELP");
    t.expect(10, |l| l == "OK");
    assert!(t.seen.iter().any(|l| l.starts_with("HELP FETCH")));
    assert!(journal_events(&journal).is_empty(), "nothing was accepted");
}

#[test]
fn requests_queue_and_cancel() {
    let d_tmp = scratch("cancel");
    let d = d_tmp.path().to_path_buf();
    let journal = d.join("journal.jsonl");
    let mut t = Terminal::new();
    // Real time: the first mission is still running while the others arrive.
    let _s = serve(&t.path, &journal, &["--realtime"]);
    std::thread::sleep(Duration::from_millis(300));
    t.type_line(QUICK);
    assert_eq!(t.expect(10, |l| l.starts_with("OK")), "OK 1");
    t.expect(10, |l| l.starts_with("PROGRESS 1 started"));
    t.type_line("FETCH scissors-mayo");
    assert_eq!(t.expect(10, |l| l.starts_with("OK")), "OK 2");
    t.type_line("STATUS");
    let running = t.expect(10, |l| l.starts_with("STATUS 1"));
    assert!(running.contains("running forceps-adson"), "{running}");
    let queued = t.expect(10, |l| l.starts_with("STATUS 2"));
    assert!(queued.contains("queued scissors-mayo"), "{queued}");
    t.type_line("CANCEL 2");
    t.expect(10, |l| l == "OK 2");
    assert_eq!(
        t.expect(10, |l| l.starts_with("FAILED 2")),
        "FAILED 2 cancelled before it started"
    );
    t.type_line("CANCEL 1");
    t.expect(10, |l| l == "OK 1");
    let f = t.expect(20, |l| l.starts_with("FAILED 1") || l.starts_with("DONE 1"));
    assert!(f.contains("cancelled by request"), "{f}");
    t.type_line("CANCEL 1");
    assert!(
        t.expect(10, |l| l.starts_with("ERR"))
            .contains("already finished")
    );
    assert_eq!(
        journal_events(&journal),
        [
            "accepted 1",
            "started 1",
            "accepted 2",
            "failed 2",
            "failed 1"
        ]
    );
}

#[test]
fn a_killed_server_restarted_on_its_journal_reports_and_resumes() {
    let d_tmp = scratch("restart");
    let d = d_tmp.path().to_path_buf();
    let journal = d.join("journal.jsonl");
    let mut t = Terminal::new();
    let s = serve(&t.path, &journal, &["--realtime"]);
    std::thread::sleep(Duration::from_millis(300));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 1");
    t.expect(10, |l| l.starts_with("PROGRESS 1 started"));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 2");
    // Killed mid-mission: no chance to write anything more.
    s.signal("-KILL");
    drop(s);
    assert_eq!(
        journal_events(&journal),
        ["accepted 1", "started 1", "accepted 2"]
    );
    let _s = serve(&t.path, &journal, &[]);
    let f = t.expect(20, |l| l.starts_with("FAILED 1"));
    assert!(f.contains("interrupted"), "{f}");
    t.expect(20, |l| l == "PROGRESS 2 resumed from the journal");
    t.expect(120, |l| l == "DONE 2");
    // New requests get new ids.
    t.type_line("FETCH forceps-adson");
    t.expect(10, |l| l == "OK 3");
    assert_eq!(
        &journal_events(&journal)[..6],
        [
            "accepted 1",
            "started 1",
            "accepted 2",
            "failed 1",
            "started 2",
            "done 2"
        ]
    );
}

#[test]
fn a_vanished_port_is_reopened_and_nothing_said_is_lost() {
    let d_tmp = scratch("vanish");
    let d = d_tmp.path().to_path_buf();
    let journal = d.join("journal.jsonl");
    let link = d.join("ward-port");
    let mut t = Terminal::new();
    std::os::unix::fs::symlink(&t.path, &link).unwrap();
    // At 20× real time the mission (a minute) outlasts the unplugged cable.
    let _s = serve(link.to_str().unwrap(), &journal, &["--speed", "20"]);
    std::thread::sleep(Duration::from_millis(300));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 1");
    t.expect(10, |l| l.starts_with("PROGRESS 1 started"));
    // The cable is pulled mid-mission (udev removes the by-id link as the device goes, so the
    // server cannot reopen a recycled /dev/pts number another test holds); the mission ends
    // while it is out ...
    std::fs::remove_file(&link).unwrap();
    drop(t);
    std::thread::sleep(Duration::from_millis(4000));
    // ... and plugged in again, the device reappearing under the same name (as udev's
    // /dev/serial/by-id links do).
    let mut t = Terminal::new();
    let tmp = d.join("ward-port.new");
    std::os::unix::fs::symlink(&t.path, &tmp).unwrap();
    std::fs::rename(&tmp, &link).unwrap();
    let done = t.expect(120, |l| {
        l.starts_with("DONE 1") || l.starts_with("FAILED 1")
    });
    assert_eq!(done, "DONE 1", "{:?}", t.seen);
    t.type_line("STATUS");
    assert_eq!(t.expect(10, |l| l.starts_with("STATUS")), "STATUS idle");
}

/// `errand robot-sim` with `args`; the address it serves on (its first line).
/// A loopback address whose port is free now (for a robot-sim that must come back on it).
fn free_loopback_address() -> String {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    format!("127.0.0.1:{port}")
}

fn robot_sim(args: &[&str]) -> (Proc, String) {
    let mut child = Command::new(BIN)
        .arg("robot-sim")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let at = first
        .split_whitespace()
        .last()
        .unwrap_or_default()
        .to_string();
    assert!(first.starts_with("robot-sim: serving"), "{first}");
    (Proc(child), at)
}

fn run(args: &[&str]) -> (std::process::Output, serde_json::Value) {
    let out = Command::new(BIN)
        .arg("run")
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    let mut doc: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|_| panic!("no JSON; stderr: {}", String::from_utf8_lossy(&out.stderr)));
    // What names the run's inputs differs by design (the robot, and a seed only the simulator
    // has); the outcome is what must be the same.
    if let Some(o) = doc.as_object_mut() {
        for key in ["robot", "seed"] {
            o.remove(key);
        }
    }
    (out, doc)
}

/// The quick mission of the link tests: fetch the Adson forceps, seed 1.
const FETCH_FORCEPS: [&str; 5] = [
    "missions/fetch.yaml",
    "--param",
    "item=forceps-adson",
    "--seed",
    "1",
];

#[test]
fn a_mission_over_the_robot_link_runs_as_in_the_simulator() {
    let d_tmp = scratch("lockstep");
    let d = d_tmp.path().to_path_buf();
    let (sim_trace, pty_trace, tcp_trace) = (
        d.join("sim.jsonl"),
        d.join("pty.jsonl"),
        d.join("tcp.jsonl"),
    );
    let mission = FETCH_FORCEPS;
    let (o, sim) = run(&[&mission[..], &["--trace", sim_trace.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{sim}");
    // Over a pseudo-terminal, pictures as PNG: lossless, so the same to the byte.
    let (_rs, path) = robot_sim(&["--pty", "--seed", "1", "--picture", "png"]);
    let robot = format!("serial:{path}");
    let (o, pty) = run(&[
        &mission[..],
        &["--robot", &robot, "--trace", pty_trace.to_str().unwrap()],
    ]
    .concat());
    assert!(o.status.success(), "{pty}");
    assert_eq!(pty, sim);
    assert_eq!(
        std::fs::read(&pty_trace).unwrap(),
        std::fs::read(&sim_trace).unwrap()
    );
    // Over TCP, through a line that garbles 3 % of what the robot says.
    let (_rs, addr) = robot_sim(&[
        "--listen",
        "127.0.0.1:0",
        "--seed",
        "1",
        "--line-noise",
        "0.03",
        "--picture",
        "png",
    ]);
    let (o, tcp) = run(&[
        &mission[..],
        &["--robot", &addr, "--trace", tcp_trace.to_str().unwrap()],
    ]
    .concat());
    assert!(o.status.success(), "{tcp}");
    assert_eq!(tcp, sim);
    assert_eq!(
        std::fs::read(&tcp_trace).unwrap(),
        std::fs::read(&sim_trace).unwrap()
    );
}

#[test]
fn pictures_sent_as_jpeg_run_the_mission_as_png_does() {
    // robot-sim's default: JPEG at the quality BENCHMARKS.md chose.
    let mission = FETCH_FORCEPS;
    let (o, sim) = run(&mission);
    assert!(o.status.success(), "{sim}");
    for pictures in [&[][..], &["--picture", "jpeg:30"][..]] {
        let (_rs, addr) =
            robot_sim(&[&["--listen", "127.0.0.1:0", "--seed", "1"][..], pictures].concat());
        let (o, jpeg) = run(&[&mission[..], &["--robot", &addr]].concat());
        assert!(o.status.success(), "{pictures:?}: {jpeg}");
        assert_eq!(jpeg["status"], "success");
        assert_eq!(jpeg["delivered"], sim["delivered"], "{pictures:?}: {jpeg}");
    }
}

#[test]
fn a_pulled_cable_or_a_silent_controller_fails_the_mission_clearly() {
    for (signal, says) in [("-KILL", "the link is gone"), ("-STOP", "does not answer")] {
        let (rs, path) = robot_sim(&["--pty"]);
        let robot = format!("serial:{path}");
        let child = Command::new(BIN)
            .args([
                "run",
                "missions/fetch.yaml",
                "--robot",
                &robot,
                "--realtime",
                "--json",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        rs.signal(signal);
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(1));
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let reason = doc["reason"].as_str().unwrap();
        assert!(
            reason.starts_with("lost the robot") && reason.contains(says),
            "{signal}: {reason}"
        );
        assert!(
            doc["true_pose"].is_null(),
            "a robot over a link has no ground truth"
        );
        if signal == "-STOP" {
            rs.signal("-CONT");
        }
    }
    // Nobody there at all.
    let out = Command::new(BIN)
        .args([
            "run",
            "missions/fetch.yaml",
            "--robot",
            "serial:/dev/errand-no-such-port",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot open /dev/errand-no-such-port"));
    let out = Command::new(BIN)
        .args(["run", "missions/fetch.yaml", "--robot", "usb:3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn the_server_survives_losing_its_robot_and_reconnects() {
    let d_tmp = scratch("robotloss");
    let d = d_tmp.path().to_path_buf();
    let journal = d.join("journal.jsonl");
    let addr = free_loopback_address();
    let (rs, _) = robot_sim(&["--listen", &addr]);
    let mut t = Terminal::new();
    let robot = format!("tcp:{addr}");
    let _s = serve(&t.path, &journal, &["--robot", &robot, "--realtime"]);
    std::thread::sleep(Duration::from_millis(300));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 1");
    t.expect(10, |l| l.starts_with("PROGRESS 1 started"));
    std::thread::sleep(Duration::from_millis(800));
    rs.signal("-KILL");
    drop(rs);
    let f = t.expect(20, |l| l.starts_with("FAILED 1") || l.starts_with("DONE 1"));
    assert!(f.contains("lost the robot"), "{f}");
    // Still taking requests; a request while the robot is away fails saying so.
    t.type_line("FETCH forceps-adson");
    t.expect(10, |l| l == "OK 2");
    let f = t.expect(20, |l| l.starts_with("FAILED 2") || l.starts_with("DONE 2"));
    assert!(f.contains("cannot reach the robot"), "{f}");
    // The robot is back, but where it stands after losing it mid-mission nobody knows: the
    // next request waits for a technician, then runs.
    let (_rs, _) = robot_sim(&["--listen", &addr]);
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 3");
    let e = t.expect(20, |l| l.starts_with("ERR 1 request(s) wait"));
    assert!(
        e.contains("position is unknown") && e.contains("HOMED"),
        "{e}"
    );
    t.type_line("HOMED");
    t.expect(10, |l| l == "OK");
    t.expect(10, |l| l.starts_with("STATUS robot at its dock"));
    t.expect(20, |l| l.starts_with("PROGRESS 3 started"));
}

#[test]
fn a_restarted_server_does_not_move_a_robot_it_cannot_place() {
    let d_tmp = scratch("whereami");
    let d = d_tmp.path().to_path_buf();
    let journal = d.join("journal.jsonl");
    let addr = free_loopback_address();
    // The robot outlives the server, as a real one does.
    let (_rs, _) = robot_sim(&["--listen", &addr]);
    let robot = format!("tcp:{addr}");
    let mut t = Terminal::new();
    let s = serve(&t.path, &journal, &["--robot", &robot, "--realtime"]);
    std::thread::sleep(Duration::from_millis(300));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 1");
    t.expect(10, |l| l.starts_with("PROGRESS 1 started"));
    std::thread::sleep(Duration::from_millis(1500));
    s.signal("-KILL");
    drop(s);
    // Restarted: the robot has moved since it was last seen at the dock.
    let s = serve(&t.path, &journal, &["--robot", &robot, "--realtime"]);
    t.expect(20, |l| l.starts_with("FAILED 1"));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 2");
    let e = t.expect(20, |l| l.starts_with("ERR 1 request(s) wait"));
    assert!(
        e.contains("position is unknown") && e.contains("while a mission ran"),
        "{e}"
    );
    t.type_line("STATUS");
    t.expect(10, |l| {
        l.starts_with("STATUS waiting: the robot's position is unknown")
    });
    // Nothing moves until a technician says where it is; a pose in a wall is refused.
    std::thread::sleep(Duration::from_millis(1000));
    assert!(
        !t.seen.iter().any(|l| l.starts_with("PROGRESS 2 started")),
        "{:?}",
        t.seen
    );
    t.type_line("POSE 1000 1000 0");
    let e = t.expect(10, |l| l.starts_with("ERR POSE"));
    assert!(e.contains("off the map"), "{e}");
    t.type_line("HOMED");
    t.expect(10, |l| l == "OK");
    t.expect(10, |l| l.starts_with("STATUS robot at its dock"));
    t.expect(20, |l| l.starts_with("PROGRESS 2 started"));
    t.type_line("CANCEL 2");
    t.expect(20, |l| l.starts_with("FAILED 2"));
    // Stopped while idle and started again: the encoders count what they counted, so the
    // robot has not moved and requests run at once.
    s.signal("-TERM");
    drop(s);
    let _s = serve(&t.path, &journal, &["--robot", &robot, "--realtime"]);
    std::thread::sleep(Duration::from_millis(500));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 3");
    t.expect(20, |l| l.starts_with("PROGRESS 3 started"));
}

#[test]
fn an_instrument_left_held_by_a_halted_request_waits_for_a_technician() {
    let d_tmp = scratch("held");
    let d = d_tmp.path().to_path_buf();
    let journal = d.join("journal.jsonl");
    let mut t = Terminal::new();
    // Forty seconds: the forceps are picked and on their way when the time is up.
    let _s = serve(&t.path, &journal, &["--max-time", "40s"]);
    std::thread::sleep(Duration::from_millis(300));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 1");
    t.expect(60, |l| l.starts_with("FAILED 1"));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 2");
    let e = t.expect(20, |l| l.starts_with("ERR 1 request(s) wait"));
    assert!(e.contains("still holds forceps-adson"), "{e}");
    t.type_line("RELEASE");
    t.expect(10, |l| l == "OK");
    let r = t.expect(20, |l| l.starts_with("STATUS released"));
    assert!(r.contains("the gripper is empty"), "{r}");
    t.expect(20, |l| l.starts_with("PROGRESS 2 started"));
}

#[test]
fn a_second_server_on_the_same_journal_is_refused() {
    let d_tmp = scratch("lock");
    let journal = d_tmp.path().join("journal.jsonl");
    let t = Terminal::new();
    let _first = serve(&t.path, &journal, &[]);
    std::thread::sleep(Duration::from_millis(500));
    let second = Command::new(BIN)
        .args(["serve", "--port", &t.path, "--journal"])
        .arg(&journal)
        .output()
        .unwrap();
    assert_eq!(second.status.code(), Some(1));
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(err.contains("is in use by"), "{err}");
    // A journal that is no file at all.
    let o = Command::new(BIN)
        .args(["serve", "--port", &t.path, "--journal", "/dev/full"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("not a regular file"), "{err}");
}

/// A controller on loopback that answers `HELLO` with `hello` and every other command with the
/// next of `states` (the last one repeated).
fn scripted_controller(hello: String, states: Vec<String>) -> String {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    std::thread::spawn(move || {
        let Ok((stream, _)) = listener.accept() else {
            return;
        };
        let mut out = stream.try_clone().unwrap();
        let mut n = 0;
        for line in BufReader::new(stream).lines() {
            let Ok(line) = line else { return };
            let body = match unframe(line.trim()) {
                Framed::Checked(b) | Framed::Plain(b) => b.to_string(),
                Framed::BadChecksum => continue,
            };
            let mut words = body.split_whitespace();
            let seq = words.next().unwrap_or("0").to_string();
            let payload = if words.next() == Some("HELLO") {
                hello.clone()
            } else {
                let s = states[n.min(states.len() - 1)].clone();
                n += 1;
                s
            };
            let reply = with_checksum(&format!("{seq} OK {payload}"));
            if std::io::Write::write_all(&mut out, format!("{reply}\n").as_bytes()).is_err() {
                return;
            }
        }
    });
    addr
}

#[test]
fn impossible_controller_data_is_refused_at_the_link_with_the_reason() {
    use errand::robot::Robot;
    use errand::robot::remote::{Link, Remote, RemoteConfig};
    use errand::robot::wire::{Clock, Hello};
    let hello = || {
        Hello {
            name: "fake".into(),
            clock: Clock::Lockstep,
            geometry: errand::robot::Geometry::default(),
        }
        .text()
    };
    // A HELLO with an absurd radius: refused on connecting, naming the key.
    let bad_hello = hello().replacen(" radius=", " radius=1e300 old_radius=", 1);
    let addr = scripted_controller(bad_hello, vec!["t=0 enc=0,0 hdg=0".into()]);
    let Err(e) = Remote::connect(&Link::Tcp(addr), RemoteConfig::default()) else {
        panic!("connected to a controller that makes no sense");
    };
    let e = e.to_string();
    assert!(e.contains("radius: `1e300` is not a robot radius"), "{e}");
    // Encoders that jump to i64::MAX between two states 50 ms apart: a controller fault.
    let addr = scripted_controller(
        hello(),
        vec![
            "t=0 enc=0,0 hdg=0".into(),
            "t=0.05 enc=9223372036854775807,0 hdg=0".into(),
        ],
    );
    let mut r = Remote::connect(&Link::Tcp(addr), RemoteConfig::default()).unwrap();
    r.advance(Duration::from_millis(50));
    let _ = r.encoders();
    let why = r.lost().expect("lost");
    assert!(
        why.contains("controller fault") && why.contains("left encoder jumped"),
        "{why}"
    );
    // A NaN sonar range: the state makes no sense, and the link says which field.
    let addr = scripted_controller(hello(), vec!["t=0 enc=0,0 hdg=0 son=nan".into()]);
    let Err(e) = Remote::connect(&Link::Tcp(addr), RemoteConfig::default()) else {
        panic!("connected to a controller that makes no sense");
    };
    let e = e.to_string();
    assert!(e.contains("son") && e.contains("nan"), "{e}");
}

#[test]
fn robot_sim_listens_on_loopback_and_drops_an_idle_client() {
    let (_rs, at) = robot_sim(&["--listen", "0", "--idle-timeout", "1s"]);
    assert!(at.starts_with("tcp:127.0.0.1:"), "{at}");
    let addr = at.trim_start_matches("tcp:").to_string();
    // A client that connects and says nothing...
    let idle = std::net::TcpStream::connect(&addr).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    // ...does not keep the robot from the next host for long.
    let t0 = Instant::now();
    let r = errand::robot::remote::Remote::connect(
        &errand::robot::remote::Link::Tcp(addr),
        errand::robot::remote::RemoteConfig::default(),
    );
    assert!(r.is_ok(), "the next host got the robot");
    assert!(t0.elapsed() < Duration::from_secs(5), "{:?}", t0.elapsed());
    drop(idle);
}

#[test]
fn a_crafted_journal_never_reaches_the_terminal_raw() {
    let d_tmp = scratch("crafted");
    let journal = d_tmp.path().join("journal.jsonl");
    // A request whose "instrument" ends the line and clears the screen, then fakes an answer.
    std::fs::write(
        &journal,
        "{\"event\":\"accepted\",\"id\":1,\"item\":\"x\\r\\nDONE 999\\u001b[2J\",\"at_ms\":1}\n",
    )
    .unwrap();
    let t = Terminal::new();
    let o = Command::new(BIN)
        .args(["serve", "--port", &t.path, "--journal"])
        .arg(&journal)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no request could"), "{err}");
    assert!(
        !err.contains('\u{1b}'),
        "a terminal escape reached stderr: {err:?}"
    );
    // A raw escape in the journal's bytes is shown as `?` in the report.
    std::fs::write(&journal, "{\"event\":\"started\",\"id\":1}\u{1b}[2J\n").unwrap();
    let o = Command::new(BIN)
        .args(["serve", "--port", &t.path, "--journal"])
        .arg(&journal)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains('\u{1b}'), "{err:?}");
}

#[test]
fn the_queue_is_bounded() {
    let d_tmp = scratch("queue");
    let journal = d_tmp.path().join("journal.jsonl");
    let mut t = Terminal::new();
    let _s = serve(&t.path, &journal, &["--realtime", "--max-queue", "1"]);
    std::thread::sleep(Duration::from_millis(300));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 1");
    t.expect(10, |l| l.starts_with("PROGRESS 1 started"));
    t.type_line(QUICK);
    t.expect(10, |l| l == "OK 2");
    t.type_line(QUICK);
    let e = t.expect(10, |l| l.starts_with("ERR"));
    assert!(e.contains("the queue is full"), "{e}");
}
