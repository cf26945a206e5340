//! The simulated robot behind the robot link (`errand robot-sim`): hardware-in-the-loop testing
//! without hardware. It answers the protocol of `robot::wire` exactly as a controller must, in
//! lockstep (time passes only on `TICK`), so a mission run through `--robot serial:` against it
//! gives the same outcome and trace as `--robot sim` with the same seed.
//!
//! A repeated sequence number is answered from memory without acting again (the host resends
//! when an answer was lost). `--line-noise P` garbles each line it sends with probability `P`,
//! to exercise the host's retries.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::SimRobot;
use crate::line::{Framed, Got, Lines, Port, unframe, with_checksum};
use crate::rng::Rng;
use crate::robot::Robot;
use crate::robot::wire::{self, Clock, Command, Hello, State};

/// How the simulator behaves on the link.
#[derive(Debug, Clone, Default)]
pub struct LinkOptions {
    /// Probability that a line it sends is garbled on the way.
    pub line_noise: f64,
    /// Seed of the garbling.
    pub seed: u64,
    /// Send pictures as JPEG at this quality (1–100); `None`: PNG.
    pub jpeg_quality: Option<u8>,
}

/// A grey picture as the controller sends it: PNG (fast compression), or JPEG at `quality`.
pub fn encode_picture(
    img: &image::GrayImage,
    jpeg_quality: Option<u8>,
) -> Result<(wire::PictureFormat, Vec<u8>), image::ImageError> {
    let mut bytes = Vec::new();
    let (w, h) = (img.width(), img.height());
    match jpeg_quality {
        Some(q) => {
            let enc =
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, q.clamp(1, 100));
            image::ImageEncoder::write_image(
                enc,
                img.as_raw(),
                w,
                h,
                image::ExtendedColorType::L8,
            )?;
            Ok((wire::PictureFormat::Jpeg, bytes))
        }
        None => {
            let enc = image::codecs::png::PngEncoder::new_with_quality(
                &mut bytes,
                image::codecs::png::CompressionType::Fast,
                image::codecs::png::FilterType::Sub,
            );
            image::ImageEncoder::write_image(
                enc,
                img.as_raw(),
                w,
                h,
                image::ExtendedColorType::L8,
            )?;
            Ok((wire::PictureFormat::Png, bytes))
        }
    }
}

/// What the simulator counted on one connection.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ServeStats {
    /// Commands acted on.
    pub commands: u64,
    /// Answers repeated from memory.
    pub repeated: u64,
    /// Lines refused (bad checksum, not the protocol).
    pub refused: u64,
    /// Lines garbled on purpose.
    pub garbled: u64,
}

/// Serves the robot on one connection until it closes or `stop` is set; says why it ended.
pub struct RobotServer {
    /// The robot.
    pub robot: SimRobot,
    opts: LinkOptions,
    rng: Rng,
    last: Option<(u32, Vec<String>)>,
    /// The last picture (PNG or JPEG), for `CHUNK`.
    picture: Vec<u8>,
    /// What happened.
    pub stats: ServeStats,
}

impl RobotServer {
    /// The simulator `robot`, ready to serve.
    pub fn new(robot: SimRobot, opts: LinkOptions) -> Self {
        RobotServer {
            robot,
            rng: Rng::new(opts.seed ^ 0x11fe_0015e),
            opts,
            last: None,
            picture: Vec::new(),
            stats: ServeStats::default(),
        }
    }

    /// Serves one connection until it closes (the reason) or `stop` is set (`None`).
    pub fn serve<P: Port>(&mut self, port: P, stop: &AtomicBool) -> Option<String> {
        self.serve_for(port, stop, None)
    }

    /// [`Self::serve`], closing a connection that has sent nothing for `idle` (a host that
    /// stopped talking must not keep the robot from the next one).
    pub fn serve_for<P: Port>(
        &mut self,
        port: P,
        stop: &AtomicBool,
        idle: Option<Duration>,
    ) -> Option<String> {
        let mut lines = Lines::with_max(port, crate::line::MAX_LINE);
        let mut heard = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed) {
                return None;
            }
            if let Some(idle) = idle
                && heard.elapsed() > idle
            {
                return Some(format!(
                    "nothing received for {:.0} s: closed, for the next host",
                    idle.as_secs_f64()
                ));
            }
            let line = match lines.next_line(Instant::now() + Duration::from_millis(200)) {
                Got::Line(b) => b,
                Got::TooLong => {
                    self.stats.refused += 1;
                    self.send(&mut lines, &["0 ERR line too long".into()]);
                    continue;
                }
                Got::Timeout => continue,
                Got::Closed(why) => return Some(why),
            };
            heard = Instant::now();
            let answer = self.answer(&line);
            self.send(&mut lines, &answer);
        }
    }

    /// The lines that answer one received line (no checksums yet).
    pub fn answer(&mut self, line: &[u8]) -> Vec<String> {
        let Ok(text) = std::str::from_utf8(line) else {
            self.stats.refused += 1;
            return vec!["0 ERR checksum".into()];
        };
        let body = match unframe(text) {
            Framed::Checked(b) => b,
            Framed::BadChecksum => {
                self.stats.refused += 1;
                // The number may be garbled too; the host resends on `0` as well.
                let seq = text
                    .split(' ')
                    .next()
                    .and_then(|s| s.parse::<u32>().ok())
                    .unwrap_or(0);
                return vec![format!("{seq} ERR checksum")];
            }
            Framed::Plain(_) => {
                self.stats.refused += 1;
                return vec!["0 ERR a checksum (*HH) is required on this link".into()];
            }
        };
        let (seq, rest) = body.split_once(' ').unwrap_or((body, ""));
        let Ok(seq) = seq.parse::<u32>() else {
            self.stats.refused += 1;
            return vec![format!(
                "0 ERR `{}` is not a sequence number",
                seq.escape_default()
            )];
        };
        if let Some((last, lines)) = &self.last
            && *last == seq
            && !rest.starts_with("HELLO")
        {
            self.stats.repeated += 1;
            return lines.clone();
        }
        let lines = match Command::parse(rest) {
            Ok(cmd) => {
                self.stats.commands += 1;
                self.act(seq, &cmd)
            }
            Err(why) => vec![format!("{seq} ERR {why}")],
        };
        self.last = Some((seq, lines.clone()));
        lines
    }

    fn act(&mut self, seq: u32, cmd: &Command) -> Vec<String> {
        let ok = |p: String| {
            if p.is_empty() {
                vec![format!("{seq} OK")]
            } else {
                vec![format!("{seq} OK {p}")]
            }
        };
        let r = &mut self.robot;
        match cmd {
            Command::Hello => ok(Hello {
                name: "errand-robot-sim".into(),
                clock: Clock::Lockstep,
                geometry: r.geometry().clone(),
            }
            .text()),
            Command::Tick(us) => {
                r.advance(Duration::from_micros(*us));
                ok(self.state().text())
            }
            Command::State => ok(self.state().text()),
            Command::Wheels(lm, rm) => {
                r.set_wheels(*lm, *rm);
                ok(String::new())
            }
            Command::Arm(p) => match r.move_arm(*p) {
                Ok(()) => ok(String::new()),
                Err(e) => vec![format!(
                    "{seq} ERR {}",
                    crate::line::printable(&fault_text(&e), '?')
                )],
            },
            Command::Magnet(a) => {
                r.set_magnet(*a);
                ok(String::new())
            }
            Command::Stop => {
                r.stop();
                ok(String::new())
            }
            Command::Capture | Command::ArmCapture => {
                let shot = if matches!(cmd, Command::Capture) {
                    r.capture()
                } else {
                    r.capture_arm()
                };
                match shot {
                    Ok(img) => {
                        let (format, bytes) = match encode_picture(&img, self.opts.jpeg_quality) {
                            Ok(x) => x,
                            Err(e) => {
                                return vec![format!("{seq} ERR cannot encode the picture: {e}")];
                            }
                        };
                        let mut lines =
                            vec![format!("{seq} OK {}", wire::picture_header(format, &bytes))];
                        for (i, c) in bytes.chunks(wire::CHUNK_BYTES).enumerate() {
                            lines.push(format!("{seq} DATA {i} {}", wire::base64(c)));
                        }
                        self.picture = bytes;
                        lines
                    }
                    Err(e) => vec![format!(
                        "{seq} ERR {}",
                        crate::line::printable(&fault_text(&e), '?')
                    )],
                }
            }
            Command::Chunk(i) => match self.picture.chunks(wire::CHUNK_BYTES).nth(*i) {
                Some(c) => ok(wire::base64(c)),
                None => vec![format!("{seq} ERR the last picture has no part {i}")],
            },
            Command::Truth => match r.truth_summary() {
                Some(t) => ok(serde_json::to_string(&t).unwrap_or_default()),
                None => vec![format!("{seq} ERR no truth")],
            },
        }
    }

    fn state(&mut self) -> State {
        let r = &mut self.robot;
        State {
            t: r.time(),
            encoders: r.encoders(),
            heading: r.heading(),
            sonar: r.ultrasonic(),
            arm: r.arm_position(),
            force: r.contact_force(),
            load: r.load_cell(),
            truth: Some(r.true_pose()),
            fault: r.fault().map(|e| e.to_string()),
        }
    }

    fn send<P: Port>(&mut self, lines: &mut Lines<P>, out: &[String]) {
        // One write for the whole answer: one segment on TCP, one wake-up for the host.
        let mut buf = Vec::new();
        for l in out {
            let start = buf.len();
            buf.extend_from_slice(with_checksum(l).as_bytes());
            if self.opts.line_noise > 0.0 && self.rng.uniform() < self.opts.line_noise {
                self.stats.garbled += 1;
                let n = buf.len() - start;
                let i = start + (self.rng.uniform() * n as f64) as usize % n;
                if let Some(b) = buf.get_mut(i) {
                    *b = if *b == b'#' { b'%' } else { b'#' };
                }
            }
            buf.extend_from_slice(b"\r\n");
        }
        let _ = std::io::Write::write_all(lines.port(), &buf);
        let _ = std::io::Write::flush(lines.port());
    }
}

/// A fault as the link words it: `collision: …` or the fault's own text.
fn fault_text(e: &crate::robot::RobotError) -> String {
    match e {
        crate::robot::RobotError::Fault(s) => s.clone(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn server() -> RobotServer {
        let map = crate::world::OccupancyGrid::new(8, 8, 0.5, [0.0, 0.0, 0.0], vec![0; 64]);
        RobotServer::new(
            SimRobot::new(map, [0.5, 0.5, 0.0], super::super::Scenario::default(), 1),
            LinkOptions::default(),
        )
    }

    #[test]
    fn answers_each_number_once() {
        let mut s = server();
        let tick = with_checksum("7 TICK 50000");
        let a = s.answer(tick.as_bytes());
        assert!(a[0].starts_with("7 OK t=0.05"), "{a:?}");
        // The same number again: the same answer, and time did not move.
        assert_eq!(s.answer(tick.as_bytes()), a);
        assert_eq!(s.stats.repeated, 1);
        assert!((s.robot.time() - 0.05).abs() < 1e-9);
        let a = s.answer(with_checksum("8 TICK 50000").as_bytes());
        let st = State::parse(a[0].strip_prefix("8 OK ").unwrap()).unwrap();
        assert!((st.t - 0.1).abs() < 1e-9 && st.truth == Some(s.robot.true_pose()));
    }

    #[test]
    fn refuses_what_is_not_the_protocol() {
        let mut s = server();
        assert_eq!(s.answer(b"9 TICK 50000*00"), vec!["9 ERR checksum"]);
        assert!(s.answer(b"9 TICK 50000")[0].contains("checksum (*HH) is required"));
        assert!(s.answer(with_checksum("x TICK").as_bytes())[0].starts_with("0 ERR"));
        assert!(
            s.answer(with_checksum("3 FLY 1").as_bytes())[0].starts_with("3 ERR unknown command")
        );
        assert!(
            s.answer(with_checksum("4 ARM 5 0 0").as_bytes())[0]
                .starts_with("4 ERR the arm cannot reach")
        );
        assert_eq!(s.answer(&[0xff, 0xfe]), vec!["0 ERR checksum"]);
        assert_eq!(s.robot.time(), 0.0);
    }
}
