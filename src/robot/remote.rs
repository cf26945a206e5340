//! A robot behind a link: the `Robot` trait spoken over a serial port (`serial:PATH`) or TCP
//! (`tcp:HOST:PORT`) in the protocol of [`super::wire`].
//!
//! Every command carries a sequence number and a checksum and waits for its answer: a lost,
//! garbled or late answer makes the host send the same command again with the same number (the
//! controller answers a repeated number from its memory without acting twice), up to
//! [`RemoteConfig::tries`] times. Then — or at once, when the port itself is gone — the link is
//! *lost*: [`Robot::lost`] says why, the run halts its mission, and the host still tries to
//! command the robot safe (`STOP`, `MAGNET 0`) without waiting for answers.
//!
//! Sensors are read from the state the controller sends with each `TICK`; a `MAGNET` command
//! (which may drop what the gripper holds) makes the next reading ask for a fresh `STATE`.

use std::cell::RefCell;
use std::time::{Duration, Instant};

use super::wire::{self, Clock, Command, Hello, Reply, State};
use super::{Geometry, Robot, RobotError, TruthSummary};
use crate::line::{Framed, Got, Lines, Port, open_serial, open_tcp, unframe, with_checksum};

/// Timeouts and retries of the link.
#[derive(Debug, Clone)]
pub struct RemoteConfig {
    /// How long an answer may take, for every command but `CAPTURE`.
    pub timeout: Duration,
    /// How long a picture may take to arrive.
    pub capture_timeout: Duration,
    /// How many times a command is sent before the link counts as lost.
    pub tries: u32,
}

impl Default for RemoteConfig {
    fn default() -> Self {
        RemoteConfig {
            timeout: Duration::from_millis(500),
            capture_timeout: Duration::from_secs(20),
            tries: 3,
        }
    }
}

/// Counts of what happened on the link.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Commands answered.
    pub commands: u64,
    /// Commands sent again (timeout, garbled answer, the controller saw a bad checksum).
    pub resent: u64,
    /// Lines from the controller thrown away (bad checksum, not the protocol, stale).
    pub bad_lines: u64,
}

/// How many garbled answers a command gets before the line counts as too noisy to use.
const GARBLED_TRIES: u32 = 12;

/// What came back while waiting for an answer.
enum Heard {
    /// The answer.
    Answer(Result<String, Failed>),
    /// Nothing before the deadline.
    Silence,
    /// Something that may have been the answer, garbled.
    Garbled,
}

enum Failed {
    /// The controller answered `ERR`.
    Refused(String),
    /// The link is gone.
    Lost(String),
}

struct Conn {
    lines: Lines<Box<dyn Port>>,
    seq: u32,
    cfg: RemoteConfig,
    stats: LinkStats,
    what: String,
}

impl Conn {
    /// Sends `cmd` and waits for its answer; for `CAPTURE` the picture's bytes are appended to
    /// `picture`.
    fn call(&mut self, cmd: &Command, mut picture: Option<&mut Vec<u8>>) -> Result<String, Failed> {
        self.seq = self.seq.wrapping_add(1).max(1);
        let seq = self.seq;
        let line = with_checksum(&format!("{seq} {}", cmd.text()));
        let timeout = if matches!(cmd, Command::Capture | Command::ArmCapture) {
            self.cfg.capture_timeout
        } else {
            self.cfg.timeout
        };
        // Silence counts against `tries`; a garbled answer shows the controller is there, and
        // gets more patience (a noisy line), but not for ever.
        let (mut silent, mut garbled) = (0, 0);
        let mut first = true;
        while silent < self.cfg.tries.max(1) && garbled < GARBLED_TRIES {
            if !first {
                self.stats.resent += 1;
            }
            first = false;
            if let Err(e) = self.lines.send(&line) {
                return Err(Failed::Lost(format!(
                    "{}: the link is gone (cannot send: {e})",
                    self.what
                )));
            }
            let deadline = Instant::now() + timeout;
            match self.answer(seq, deadline, picture.as_deref_mut()) {
                Ok(Heard::Answer(r)) => {
                    self.stats.commands += 1;
                    return r;
                }
                Ok(Heard::Silence) => silent += 1,
                Ok(Heard::Garbled) => garbled += 1,
                Err(lost) => return Err(Failed::Lost(format!("{}: {lost}", self.what))),
            }
        }
        Err(Failed::Lost(if garbled >= GARBLED_TRIES {
            format!(
                "{}: every answer to `{}` arrived garbled ({GARBLED_TRIES} tries): the line is too noisy",
                self.what,
                cmd.text()
            )
        } else {
            format!(
                "{}: the controller does not answer (`{}` sent {} times, {} ms each)",
                self.what,
                cmd.text(),
                silent + garbled,
                timeout.as_millis()
            )
        }))
    }

    /// Reads until the answer to `seq`; `Err` when the link is gone.
    fn answer(
        &mut self,
        seq: u32,
        deadline: Instant,
        mut picture: Option<&mut Vec<u8>>,
    ) -> Result<Heard, String> {
        loop {
            let body = match self.lines.next_line(deadline) {
                Got::Line(bytes) => match String::from_utf8(bytes) {
                    Ok(s) => s,
                    Err(_) => {
                        self.stats.bad_lines += 1;
                        continue;
                    }
                },
                Got::TooLong => {
                    self.stats.bad_lines += 1;
                    continue;
                }
                Got::Timeout => return Ok(Heard::Silence),
                Got::Closed(why) => return Err(format!("the link is gone ({why})")),
            };
            let body = match unframe(&body) {
                Framed::Checked(b) => b,
                Framed::BadChecksum | Framed::Plain(_) => {
                    // Most likely our answer, garbled (a controller checksums every line): ask
                    // again now rather than at the timeout (the controller answers a repeated
                    // number without acting twice).
                    self.stats.bad_lines += 1;
                    return Ok(Heard::Garbled);
                }
            };
            let Some((s, reply)) = wire::parse_reply(body) else {
                self.stats.bad_lines += 1;
                continue;
            };
            match reply {
                // The controller got a garbled line (maybe ours): send again at once.
                Reply::Err(why) if why == "checksum" && (s == seq || s == 0) => {
                    return Ok(Heard::Garbled);
                }
                _ if s != seq => {
                    // An answer to an earlier command, repeated: not ours.
                    self.stats.bad_lines += 1;
                }
                Reply::Err(why) => return Ok(Heard::Answer(Err(Failed::Refused(why)))),
                Reply::Data(..) => self.stats.bad_lines += 1,
                Reply::Ok(payload) => {
                    let Some(out) = picture.as_deref_mut() else {
                        return Ok(Heard::Answer(Ok(payload)));
                    };
                    return Ok(if self.picture(seq, &payload, deadline, out)? {
                        Heard::Answer(Ok(payload))
                    } else {
                        Heard::Garbled
                    });
                }
            }
        }
    }

    /// Reads a picture's `DATA` lines as they stream in, then asks for each part that did not
    /// arrive intact again (`CHUNK i`), so a noisy line costs a few parts, not the picture.
    fn picture(
        &mut self,
        seq: u32,
        header: &str,
        deadline: Instant,
        out: &mut Vec<u8>,
    ) -> Result<bool, String> {
        let Some(wire::PictureHeader {
            format,
            len,
            crc,
            chunks,
        }) = wire::parse_picture_header(header)
        else {
            self.stats.bad_lines += 1;
            return Ok(false);
        };
        let mut parts: Vec<Option<Vec<u8>>> = vec![None; chunks];
        while parts.last().is_some_and(Option::is_none) {
            // Each part should follow the one before quickly; a long gap means the stream is over.
            let gap = (Instant::now() + self.cfg.timeout).min(deadline);
            let line = match self.lines.next_line(gap) {
                Got::Line(b) => String::from_utf8(b).unwrap_or_default(),
                Got::TooLong => String::new(),
                Got::Timeout => break,
                Got::Closed(why) => return Err(format!("the link is gone ({why})")),
            };
            match unframe(&line) {
                Framed::Checked(body) => match wire::parse_reply(body) {
                    Some((s, Reply::Data(i, d))) if s == seq && i < chunks => {
                        if let Some(part) = parts.get_mut(i) {
                            *part = wire::unbase64(&d);
                        }
                        if i + 1 == chunks {
                            break;
                        }
                    }
                    _ => self.stats.bad_lines += 1,
                },
                _ => self.stats.bad_lines += 1,
            }
        }
        for round in 0..2 {
            let missing: Vec<usize> = (0..chunks)
                .filter(|&i| parts.get(i).is_some_and(Option::is_none))
                .collect();
            for i in missing {
                self.stats.bad_lines += 1;
                let again = self.call(&Command::Chunk(i), None);
                match again {
                    Ok(d) => {
                        if let Some(part) = parts.get_mut(i) {
                            *part = wire::unbase64(&d);
                        }
                    }
                    Err(Failed::Refused(why)) => {
                        return Err(format!("part {i} of the picture: {why}"));
                    }
                    Err(Failed::Lost(why)) => return Err(why),
                }
            }
            out.clear();
            for p in parts.iter().flatten() {
                out.extend_from_slice(p);
            }
            if parts.iter().all(Option::is_some) && out.len() == len && crc32fast::hash(out) == crc
            {
                if !format.matches(out) {
                    return Err(format!(
                        "the picture was announced as {} but its bytes are not one",
                        format.word()
                    ));
                }
                return Ok(true);
            }
            if round == 0 {
                // Every part checked, the whole not: fetch every part once more.
                parts.iter_mut().for_each(|p| *p = None);
            }
        }
        Err("the picture arrived corrupt twice (CRC-32 mismatch)".into())
    }
}

/// A fault as the controller words it (`collision: …`, `robot fault: …`, anything else).
fn fault_from(text: &str) -> RobotError {
    if let Some(c) = text.strip_prefix("collision: ") {
        RobotError::Collision(c.to_string())
    } else {
        RobotError::Fault(
            text.strip_prefix("robot fault: ")
                .unwrap_or(text)
                .to_string(),
        )
    }
}

/// A robot controller at the other end of a serial line or a TCP connection.
pub struct Remote {
    conn: RefCell<Conn>,
    hello: Hello,
    state: RefCell<State>,
    /// A state has been accepted (the next must follow from it).
    seen: RefCell<bool>,
    stale: RefCell<bool>,
    faults: RefCell<Vec<RobotError>>,
    lost: RefCell<Option<String>>,
    trail: Vec<(f64, f64, f64)>,
}

impl std::fmt::Debug for Remote {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Remote")
            .field("link", &self.conn.borrow().what)
            .field("name", &self.hello.name)
            .finish()
    }
}

/// Why a `--robot` value names no link.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SpecError {
    /// `serial:PATH@BAUD` with a baud rate that is not a positive number.
    #[error("`{0}` is not a baud rate")]
    Baud(String),
    /// `serial:` alone.
    #[error("serial: needs a device path, e.g. serial:/dev/ttyUSB0")]
    NoPath,
    /// `tcp:` without a port.
    #[error("tcp: needs HOST:PORT, e.g. tcp:127.0.0.1:7070")]
    NoPort,
    /// Neither `serial:` nor `tcp:`.
    #[error("`{0}` is not a robot: use sim, serial:PATH[@BAUD] or tcp:HOST:PORT")]
    Unknown(String),
}

/// Why a controller could not be reached.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    /// The port did not open.
    #[error(transparent)]
    Open(#[from] crate::line::OpenError),
    /// The controller's `HELLO` could not be read.
    #[error("{link}: {why}")]
    Hello {
        /// The link, as `serial:PATH` or `tcp:ADDR`.
        link: String,
        /// What was wrong with it.
        why: super::wire::WireError,
    },
    /// The controller refused `HELLO`.
    #[error("{link}: HELLO refused: {why}")]
    Refused {
        /// The link.
        link: String,
        /// The controller's reason.
        why: String,
    },
    /// The link went silent or garbled beyond the retries.
    #[error("{0}")]
    Lost(String),
}

/// Parses a `--robot` value naming a link: `serial:PATH[@BAUD]` or `tcp:HOST:PORT`.
pub fn parse_spec(spec: &str) -> Result<Link, SpecError> {
    if let Some(rest) = spec.strip_prefix("serial:") {
        let (path, baud) = match rest.rsplit_once('@') {
            Some((p, b)) => (
                p,
                b.parse()
                    .ok()
                    .filter(|&b| b > 0)
                    .ok_or_else(|| SpecError::Baud(b.to_string()))?,
            ),
            None => (rest, 115_200),
        };
        if path.is_empty() {
            return Err(SpecError::NoPath);
        }
        Ok(Link::Serial(path.to_string(), baud))
    } else if let Some(addr) = spec.strip_prefix("tcp:") {
        if !addr.contains(':') {
            return Err(SpecError::NoPort);
        }
        Ok(Link::Tcp(addr.to_string()))
    } else {
        Err(SpecError::Unknown(spec.to_string()))
    }
}

/// Where a robot controller is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Link {
    /// A serial device and its baud rate.
    Serial(String, u32),
    /// A TCP address.
    Tcp(String),
}

impl Link {
    /// Opens the port.
    pub fn open(&self, timeout: Duration) -> Result<Box<dyn Port>, crate::line::OpenError> {
        match self {
            Link::Serial(path, baud) => Ok(Box::new(open_serial(path, *baud)?)),
            Link::Tcp(addr) => Ok(Box::new(open_tcp(addr, timeout)?)),
        }
    }

    /// `serial:PATH` / `tcp:ADDR`, for messages.
    pub fn name(&self) -> String {
        match self {
            Link::Serial(p, _) => format!("serial:{p}"),
            Link::Tcp(a) => format!("tcp:{a}"),
        }
    }
}

impl Remote {
    /// The robot with its tray camera calibrated: a controller reports no lens in `HELLO`,
    /// the ward has it (checked against this camera first: `session::remote_robot`).
    pub fn with_tray_lens(mut self, lens: Option<super::Lens>) -> Remote {
        if let Some(c) = self.hello.geometry.camera.as_mut() {
            c.lens = lens;
        }
        self
    }

    /// Connects to the controller at `link` and asks it who it is.
    pub fn connect(link: &Link, cfg: RemoteConfig) -> Result<Remote, ConnectError> {
        let port = link.open(cfg.timeout.max(Duration::from_secs(2)))?;
        Remote::over(port, &link.name(), cfg)
    }

    /// Talks to a controller over an open port (`what` names it in messages).
    pub fn over(
        port: Box<dyn Port>,
        what: &str,
        cfg: RemoteConfig,
    ) -> Result<Remote, ConnectError> {
        let mut lines = Lines::with_max(port, wire::MAX_WIRE_LINE);
        lines.discard();
        let mut conn = Conn {
            lines,
            seq: 0,
            cfg,
            stats: LinkStats::default(),
            what: what.to_string(),
        };
        let hello = match conn.call(&Command::Hello, None) {
            Ok(p) => Hello::parse(&p).map_err(|why| ConnectError::Hello {
                link: what.to_string(),
                why,
            })?,
            Err(Failed::Refused(why)) => {
                return Err(ConnectError::Refused {
                    link: what.to_string(),
                    why,
                });
            }
            Err(Failed::Lost(why)) => return Err(ConnectError::Lost(why)),
        };
        let r = Remote {
            conn: RefCell::new(conn),
            hello,
            state: RefCell::new(State::default()),
            seen: RefCell::new(false),
            stale: RefCell::new(true),
            faults: RefCell::new(Vec::new()),
            lost: RefCell::new(None),
            trail: Vec::new(),
        };
        r.refresh();
        match r.lost() {
            Some(why) => Err(ConnectError::Lost(why)),
            None => Ok(r),
        }
    }

    /// How the controller keeps time.
    pub fn clock(&self) -> Clock {
        self.hello.clock
    }

    /// What the controller calls itself.
    pub fn name(&self) -> &str {
        &self.hello.name
    }

    /// What happened on the link so far.
    pub fn stats(&self) -> LinkStats {
        self.conn.borrow().stats.clone()
    }

    /// Sends a command unless the link is lost. Refusals come back as `Err(Some(why))`.
    fn command(&self, cmd: &Command) -> Result<String, Option<String>> {
        if self.lost.borrow().is_some() {
            return Err(None);
        }
        let r = self.conn.borrow_mut().call(cmd, None);
        match r {
            Ok(p) => Ok(p),
            Err(Failed::Refused(why)) => Err(Some(why)),
            Err(Failed::Lost(why)) => {
                self.lose(why);
                Err(None)
            }
        }
    }

    fn lose(&self, why: String) {
        let mut lost = self.lost.borrow_mut();
        if lost.is_none() {
            *lost = Some(why);
        }
    }

    /// Sends without waiting (the link is lost; this is the last try at making it safe).
    fn shout(&self, cmd: &Command) {
        let mut c = self.conn.borrow_mut();
        c.seq = c.seq.wrapping_add(1).max(1);
        let line = with_checksum(&format!("{} {}", c.seq, cmd.text()));
        let _ = c.lines.send(&line);
    }

    /// Fetches the state if something may have changed it.
    fn refresh(&self) {
        if !*self.stale.borrow() {
            return;
        }
        if let Ok(p) = self.command(&Command::State) {
            self.accept(&p);
        }
    }

    fn accept(&self, payload: &str) {
        match State::parse(payload) {
            Ok(mut s) => {
                if let Some(why) = self.implausible(&s) {
                    return self.lose(format!(
                        "{}: a controller fault: {why}",
                        self.conn.borrow().what
                    ));
                }
                if let Some(f) = s.fault.take() {
                    self.faults.borrow_mut().push(fault_from(&f));
                }
                *self.seen.borrow_mut() = true;
                *self.state.borrow_mut() = s;
                *self.stale.borrow_mut() = false;
            }
            Err(e) => self.lose(format!(
                "{}: the controller's state makes no sense: {e}",
                self.conn.borrow().what
            )),
        }
    }

    /// Why a state cannot follow the last one, if it cannot: its clock went back, or the wheels
    /// turned further than the robot's top speed allows in the time between (with a generous
    /// margin for a late answer).
    fn implausible(&self, s: &State) -> Option<String> {
        if !*self.seen.borrow() {
            return None;
        }
        let prev = self.state.borrow();
        let dt = s.t - prev.t;
        if dt < -1e-6 {
            return Some(format!(
                "its clock went back from t={} to t={}",
                prev.t, s.t
            ));
        }
        let g = &self.hello.geometry;
        let allowed_m = 2.0 * g.max_speed_mps * dt.max(0.0) + 0.05;
        let per_tick = g.metres_per_tick();
        for (side, a, b) in [
            ("left", prev.encoders.0, s.encoders.0),
            ("right", prev.encoders.1, s.encoders.1),
        ] {
            let moved = (b as f64 - a as f64).abs() * per_tick;
            if moved.is_nan() || moved > allowed_m {
                return Some(format!(
                    "the {side} encoder jumped from {a} to {b} ({moved:.3e} m) in {dt:.3} s; the robot's top speed is {} m/s",
                    g.max_speed_mps
                ));
            }
        }
        None
    }

    /// A picture (`CAPTURE` or `CAPTURE ARM`), decoded.
    fn picture(&mut self, cmd: &Command) -> Result<image::GrayImage, RobotError> {
        if let Some(why) = self.lost() {
            return Err(RobotError::Fault(why));
        }
        let mut bytes = Vec::new();
        let r = self.conn.borrow_mut().call(cmd, Some(&mut bytes));
        match r {
            Ok(_) => {
                // The format was checked against the header's word when the bytes arrived.
                let format = if wire::PictureFormat::Jpeg.matches(&bytes) {
                    image::ImageFormat::Jpeg
                } else {
                    image::ImageFormat::Png
                };
                let img = image::load_from_memory_with_format(&bytes, format)
                    .map(|i| i.to_luma8())
                    .map_err(|e| {
                        RobotError::Fault(format!(
                            "the camera's picture ({format:?}, {} bytes) does not decode: {e}",
                            bytes.len()
                        ))
                    })?;
                // The camera HELLO described is the one that took it.
                let cam = match (&self.hello.geometry.camera, cmd) {
                    (Some(c), Command::Capture) => Some((c.width, c.height)),
                    _ => None,
                };
                match cam {
                    Some((w, h)) if (img.width(), img.height()) != (w, h) => {
                        Err(RobotError::Fault(format!(
                            "the tray camera's picture is {}×{}, not the {w}×{h} HELLO said",
                            img.width(),
                            img.height()
                        )))
                    }
                    _ => Ok(img),
                }
            }
            Err(Failed::Refused(why)) => Err(RobotError::Fault(why)),
            Err(Failed::Lost(why)) => {
                self.lose(why.clone());
                Err(RobotError::Fault(why))
            }
        }
    }

    fn note_refusal(&mut self, what: &str, r: Result<String, Option<String>>) {
        if let Err(Some(why)) = r {
            self.faults.borrow_mut().push(RobotError::Fault(format!(
                "the controller refused {what}: {why}"
            )));
        }
    }
}

impl Robot for Remote {
    fn geometry(&self) -> &Geometry {
        &self.hello.geometry
    }

    fn set_wheels(&mut self, left_mps: f64, right_mps: f64) {
        let clean = |v: f64| if v.is_finite() { v } else { 0.0 };
        let r = self.command(&Command::Wheels(clean(left_mps), clean(right_mps)));
        self.note_refusal("WHEELS", r);
    }

    fn encoders(&self) -> (i64, i64) {
        self.refresh();
        self.state.borrow().encoders
    }

    fn heading(&self) -> f64 {
        self.refresh();
        self.state.borrow().heading
    }

    fn ultrasonic(&self) -> Vec<Option<f64>> {
        self.refresh();
        let mut s = self.state.borrow().sonar.clone();
        s.resize(self.hello.geometry.sonars.len(), None);
        s
    }

    fn advance(&mut self, dt: Duration) {
        let us = dt.as_micros().min(10_000_000) as u64;
        if let Ok(p) = self.command(&Command::Tick(us)) {
            self.accept(&p);
            let st = self.state.borrow();
            if let Some(p) = st.truth {
                // Sampled as the simulator samples its own trail: every 0.1 s.
                let slot = |t: f64| (t * 10.0).round() as i64;
                if self
                    .trail
                    .last()
                    .is_none_or(|&(t, _, _)| slot(t) != slot(st.t))
                {
                    self.trail.push((st.t, p[0], p[1]));
                }
            }
        }
    }

    fn fault(&mut self) -> Option<RobotError> {
        self.refresh();
        let mut f = self.faults.borrow_mut();
        if f.is_empty() {
            None
        } else {
            Some(f.remove(0))
        }
    }

    fn capture(&mut self) -> Result<image::GrayImage, RobotError> {
        self.picture(&Command::Capture)
    }

    fn capture_arm(&mut self) -> Result<image::GrayImage, RobotError> {
        self.picture(&Command::ArmCapture)
    }

    fn move_arm(&mut self, target: [f64; 3]) -> Result<(), RobotError> {
        if !target.iter().all(|v| v.is_finite()) {
            return Err(RobotError::Fault(
                "the arm was sent to a point that is not finite".into(),
            ));
        }
        match self.command(&Command::Arm(target)) {
            Ok(_) => Ok(()),
            Err(Some(why)) => Err(RobotError::Fault(why)),
            Err(None) => Err(RobotError::Fault(self.lost().unwrap_or_default())),
        }
    }

    fn arm_position(&self) -> Option<[f64; 3]> {
        self.hello.geometry.arm.as_ref()?;
        self.refresh();
        self.state.borrow().arm
    }

    fn contact_force(&self) -> f64 {
        self.refresh();
        self.state.borrow().force
    }

    fn load_cell(&self) -> f64 {
        self.refresh();
        self.state.borrow().load
    }

    fn set_magnet(&mut self, current_a: f64) {
        let a = if current_a.is_finite() {
            current_a
        } else {
            0.0
        };
        if self.lost().is_some() {
            self.shout(&Command::Magnet(if a == 0.0 { 0.0 } else { a }));
            return;
        }
        let r = self.command(&Command::Magnet(a));
        *self.stale.borrow_mut() = true;
        self.note_refusal("MAGNET", r);
    }

    fn stop(&mut self) {
        if self.lost().is_some() {
            self.shout(&Command::Stop);
            return;
        }
        let r = self.command(&Command::Stop);
        self.note_refusal("STOP", r);
    }

    fn lost(&self) -> Option<String> {
        self.lost.borrow().clone()
    }

    fn realtime(&self) -> bool {
        self.hello.clock == Clock::Realtime
    }

    fn keep_alive(&mut self) {
        *self.stale.borrow_mut() = true;
        self.refresh();
    }

    fn truth(&self) -> Option<[f64; 3]> {
        self.state.borrow().truth
    }

    fn true_trail(&self) -> Vec<(f64, f64, f64)> {
        self.trail.clone()
    }

    fn truth_summary(&mut self) -> Option<TruthSummary> {
        // A real controller answers `ERR`: it does not know.
        let p = self.command(&Command::Truth).ok()?;
        serde_json::from_str(&p).ok()
    }
}
