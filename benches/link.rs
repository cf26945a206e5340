//! The serial link's figures.
//!
//! - Round trip of one robot command (`TICK`, answered with the whole sensor state; `WHEELS`,
//!   answered `OK`) through `robot::remote::Remote` to the simulator behind the protocol, over a
//!   pseudo-terminal set to 115200 baud and over TCP loopback; beside it, the floor: a bare
//!   line echoed by a thread on the same kind of link (no protocol, no robot).
//! - Requests per second `errand serve` accepts (each journaled with fsync before its `OK`)
//!   while a mission runs, one request after another from the terminal.
//! - Journal cost per event (append + fsync), on the disk the project lives on.
//!
//! Run with `cargo bench --bench link`.

#[path = "support/quick.rs"]
mod quick;

use std::os::fd::AsRawFd;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use errand::line::{Got, Lines, Port};
use errand::robot::Robot;
use errand::robot::remote::{Remote, RemoteConfig};
use errand::sim::serve::{LinkOptions, RobotServer};
use errand::world::Ward;
use serialport::TTYPort;

const N_FULL: usize = 3000;

fn pct(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn us(v: &[f64]) -> String {
    format!(
        "median {:.1} µs, p99 {:.1} µs",
        pct(v.to_vec(), 0.5) * 1e6,
        pct(v.to_vec(), 0.99) * 1e6
    )
}

fn pty() -> (TTYPort, TTYPort, String) {
    let (m, s) = TTYPort::pair().unwrap();
    for fd in [m.as_raw_fd(), s.as_raw_fd()] {
        unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
    }
    let name = serialport::SerialPort::name(&s).unwrap();
    (m, s, name)
}

/// Times `TICK` and `WHEELS` through `Remote` to the simulator served on `port`.
fn commands<P: Port + 'static>(ward: &Ward, serve_on: P, client: Box<dyn Port>, what: &str) {
    let (sim, _) = errand::session::sim_robot(ward, errand::sim::Scenario::default(), 1).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let server = std::thread::spawn(move || {
        let mut srv = RobotServer::new(sim, LinkOptions::default());
        srv.serve(serve_on, &s2);
    });
    let mut robot = Remote::over(client, what, RemoteConfig::default()).unwrap();
    let (mut tick, mut wheels) = (Vec::new(), Vec::new());
    for i in 0..quick::scale(N_FULL, 20) {
        let t0 = Instant::now();
        robot.advance(Duration::from_millis(50));
        tick.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        // Turning on the spot, slowly: the robot stays clear of the walls.
        let v = if i % 2 == 0 { 0.05 } else { -0.05 };
        robot.set_wheels(v, -v);
        wheels.push(t0.elapsed().as_secs_f64());
    }
    assert!(robot.lost().is_none());
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    drop(robot);
    let _ = server.join();
    println!(
        "{what}: TICK (state reply) {}; WHEELS {}",
        us(&tick),
        us(&wheels)
    );
}

/// A bare line echoed back: the link's own floor.
fn echo<P: Port + 'static>(mut far: P, near: Box<dyn Port>, what: &str) {
    let t = std::thread::spawn(move || {
        let mut buf = [0u8; 256];
        loop {
            let _ = far.set_read_timeout(Duration::from_secs(2));
            match far.read(&mut buf) {
                Ok(0) | Err(_) => return,
                Ok(n) => {
                    if far.write_all(&buf[..n]).is_err() {
                        return;
                    }
                }
            }
        }
    });
    let mut lines = Lines::new(near);
    let line = "17 STATE*3F";
    let mut v = Vec::new();
    for _ in 0..quick::scale(N_FULL, 20) {
        let t0 = Instant::now();
        lines.send(line).unwrap();
        match lines.next_line(Instant::now() + Duration::from_secs(1)) {
            Got::Line(_) => {}
            other => panic!("echo: {other:?}"),
        }
        v.push(t0.elapsed().as_secs_f64());
    }
    drop(lines);
    let _ = t.join();
    println!("{what}: bare line echo {}", us(&v));
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ward = Ward::load(&root.join("locations.yaml")).unwrap();
    // What a TICK exchange puts on the wire, and what that costs at 115200 baud (8N1: 10 bits
    // a byte) on a real serial line, which a pseudo-terminal does not throttle.
    let (sim, _) = errand::session::sim_robot(&ward, errand::sim::Scenario::default(), 1).unwrap();
    let mut srv = RobotServer::new(sim, LinkOptions::default());
    let req = errand::line::with_checksum("123 TICK 50000");
    let ans = srv.answer(req.as_bytes());
    let bytes = req.len() + 2 + errand::line::with_checksum(&ans[0]).len() + 2;
    println!(
        "a TICK exchange is {bytes} bytes: {:.1} ms on the wire at 115200 baud",
        bytes as f64 * 10.0 / 115_200.0 * 1e3
    );

    let (m, _s, name) = pty();
    let client = errand::line::open_serial(&name, 115_200).unwrap();
    commands(&ward, m, Box::new(client), "pty (115200 baud set)");
    let (m, _s, name) = pty();
    let client = errand::line::open_serial(&name, 115_200).unwrap();
    echo(m, Box::new(client), "pty (115200 baud set)");

    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let client = errand::line::open_tcp(&addr, Duration::from_secs(1)).unwrap();
    let (far, _) = listener.accept().unwrap();
    far.set_nodelay(true).unwrap();
    commands(&ward, far, Box::new(client), "TCP loopback");
    let client = errand::line::open_tcp(&addr, Duration::from_secs(1)).unwrap();
    let (far, _) = listener.accept().unwrap();
    far.set_nodelay(true).unwrap();
    echo(far, Box::new(client), "TCP loopback");

    journal_cost(root);
    server_rate(root);
}

fn journal_cost(root: &Path) {
    use errand::link::journal::{Entry, Journal};
    let dir = root.join("target/link-bench");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (mut j, _) = Journal::open(&dir.join("journal.jsonl")).unwrap();
    let mut v = Vec::new();
    for id in 1..=quick::scale(1000, 10) {
        let t0 = Instant::now();
        j.append(&Entry::Accepted {
            id,
            item: "scissors-mayo".into(),
            from: Some("central_supply".into()),
            to: Some("or_3".into()),
            at_ms: 1,
        })
        .unwrap();
        v.push(t0.elapsed().as_secs_f64());
    }
    println!(
        "journal append + fsync (on {}): {} (3 appends per request: accepted, started, finished)",
        dir.display(),
        us(&v)
    );
    // One server per journal (it is locked while open): close it, then replay it.
    drop(j);
    let t0 = Instant::now();
    let (_, r) = Journal::open(&dir.join("journal.jsonl")).unwrap();
    println!(
        "journal replay of {} pending requests: {:.2} ms",
        r.pending.len(),
        t0.elapsed().as_secs_f64() * 1e3
    );
}

fn server_rate(root: &Path) {
    let dir = root.join("target/link-bench");
    let journal = dir.join("serve.jsonl");
    let _ = std::fs::remove_file(&journal);
    let (m, _s, name) = pty();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_errand"))
        .current_dir(root)
        .args([
            "serve",
            "--port",
            &name,
            "--journal",
            journal.to_str().unwrap(),
            "--realtime",
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let mut t = Lines::new(m);
    let wait_for = |t: &mut Lines<TTYPort>, want: &dyn Fn(&str) -> bool| loop {
        match t.next_line(Instant::now() + Duration::from_secs(10)) {
            Got::Line(b) if want(&String::from_utf8_lossy(&b)) => return,
            Got::Line(_) => {}
            other => panic!("serve: {other:?}"),
        }
    };
    t.send("FETCH scissors-mayo").unwrap();
    wait_for(&mut t, &|l| l.starts_with("PROGRESS 1 started"));
    let mut v = Vec::new();
    let t_all = Instant::now();
    while t_all.elapsed() < quick::scale(Duration::from_secs(5), Duration::from_millis(200)) {
        let t0 = Instant::now();
        t.send("FETCH forceps-adson FROM central_supply TO or_3")
            .unwrap();
        wait_for(&mut t, &|l| l.starts_with("OK "));
        v.push(t0.elapsed().as_secs_f64());
    }
    let rate = v.len() as f64 / t_all.elapsed().as_secs_f64();
    t.send("STATUS").unwrap();
    wait_for(&mut t, &|l| l.starts_with("STATUS 1 running"));
    let _ = child.kill();
    let _ = child.wait();
    println!(
        "serve, a mission running: {} requests accepted in 5 s, {rate:.0} requests/s, request → OK {}",
        v.len(),
        us(&v)
    );
}
