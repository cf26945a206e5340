//! The robot link's messages: what errand (the host) and a robot controller say to each other,
//! one checksummed ASCII line each. `docs/robot-protocol.md` is the specification for a firmware
//! author; this module is its single implementation, used by both ends (the host,
//! [`super::remote`], and the simulator behind the link, `sim::serve`).
//!
//! ```text
//! host:        <seq> <COMMAND> [args...]*HH
//! controller:  <seq> OK [payload]*HH  |  <seq> ERR <reason>*HH  |  <seq> DATA <i> <base64>*HH
//! ```
//! Numbers are decimal, SI units (m, m/s, rad, s, N, A; grams on the load cell); reals are
//! written so they parse back to the same `f64`, which keeps a lockstep run over the link
//! identical to one in-process.

// Bytes from a serial line flow through here: no indexing that could panic.

use crate::robot::{Arm, ArmCamera, Camera, Geometry, Sonar};

/// The protocol's version, sent in `HELLO`.
pub const VERSION: u32 = 1;

/// Picture bytes per `DATA` line (base64: 4/3 as many characters).
pub const CHUNK_BYTES: usize = 2304;

/// The longest line either side sends (a `DATA` line, a `TRUTH` reply).
pub const MAX_WIRE_LINE: usize = 65_536;

/// Why a line of the robot link does not parse: said back as `ERR <reason>` by the controller's
/// side, reported as the link's fault by errand's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    /// A line with no command.
    #[error("empty command")]
    Empty,
    /// A command nobody speaks (escaped for the line).
    #[error("unknown command `{0}`")]
    Unknown(String),
    /// A command given the wrong arguments: what it takes.
    #[error("{command} takes {takes}")]
    Takes {
        /// The command.
        command: String,
        /// What it takes, as a phrase.
        takes: String,
    },
    /// A value that is not what its field needs (`problem` says how).
    #[error("{field}: `{value}` {problem}")]
    Value {
        /// The command or key.
        field: String,
        /// The value as written.
        value: String,
        /// What is wrong, as a phrase (`is not a finite number`).
        problem: &'static str,
    },
    /// A list of numbers of the wrong length.
    #[error("{field}: {expected} numbers expected, got {got}")]
    Count {
        /// The key.
        field: String,
        /// How many it needs.
        expected: usize,
        /// How many it has.
        got: usize,
    },
    /// A word of a `HELLO` answer or a state that is not `key=value`.
    #[error("`{0}` is not key=value")]
    NotKeyValue(String),
    /// A `HELLO` in a protocol version errand does not speak.
    #[error("protocol version {0} is not spoken here (this is {VERSION})")]
    Version(String),
    /// A controller answering `HELLO` in another protocol version.
    #[error("the controller speaks protocol version {0}, errand speaks {VERSION}")]
    ControllerVersion(String),
    /// An answer to `HELLO` from something that is not an errand robot.
    #[error("the answer to HELLO does not start with `errand-robot`")]
    NotARobot,
    /// An answer to `HELLO` without a key errand needs.
    #[error("the answer to HELLO lacks `{0}=`")]
    Lacks(&'static str),
    /// A state without the encoders or the heading.
    #[error("a state needs enc= and hdg=")]
    Incomplete,
}

/// What a robot errand drives can be: the range of each `HELLO` number (a value outside is a
/// controller's fault, refused at the link rather than blamed later on something else).
const HELLO_RANGES: &[(&str, f64, f64, &str)] = &[
    (
        "wheel_base",
        0.05,
        5.0,
        "is not a wheel base between 0.05 and 5 m",
    ),
    (
        "wheel_radius",
        0.005,
        1.0,
        "is not a wheel radius between 0.005 and 1 m",
    ),
    (
        "radius",
        0.05,
        5.0,
        "is not a robot radius between 0.05 and 5 m",
    ),
    (
        "max_speed",
        0.01,
        10.0,
        "is not a top speed between 0.01 and 10 m/s",
    ),
];

/// The longest sonar range, force (N) and load (g) a state may report.
const MAX_RANGE_M: f64 = 100.0;
const MAX_FORCE_N: f64 = 10_000.0;
const MAX_LOAD_G: f64 = 1_000_000.0;

fn value(field: &str, value: &str, problem: &'static str) -> WireError {
    WireError::Value {
        field: field.to_string(),
        value: value.to_string(),
        problem,
    }
}

fn takes(command: &str, takes: &str) -> WireError {
    WireError::Takes {
        command: command.to_string(),
        takes: takes.to_string(),
    }
}

/// A command from the host.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Who are you: the controller's clock, geometry and sensors.
    Hello,
    /// Let this many microseconds pass (lockstep) / the host's period (real time); answered with
    /// the sensor state.
    Tick(u64),
    /// The sensor state now.
    State,
    /// Wheel speeds, m/s.
    Wheels(f64, f64),
    /// Send the gripper towards this point (robot frame, m).
    Arm([f64; 3]),
    /// Magnet current, A.
    Magnet(f64),
    /// Stop the wheels now.
    Stop,
    /// A picture from the tray camera.
    Capture,
    /// A picture from the gripper's camera.
    ArmCapture,
    /// Part `i` of the last picture again (one that arrived garbled).
    Chunk(usize),
    /// What truly happened (simulators only).
    Truth,
}

impl Command {
    /// The command as sent, without sequence number and checksum.
    pub fn text(&self) -> String {
        match self {
            Command::Hello => format!("HELLO {VERSION}"),
            Command::Tick(us) => format!("TICK {us}"),
            Command::State => "STATE".into(),
            Command::Wheels(l, r) => format!("WHEELS {l} {r}"),
            Command::Arm(p) => format!("ARM {} {} {}", p[0], p[1], p[2]),
            Command::Magnet(a) => format!("MAGNET {a}"),
            Command::Stop => "STOP".into(),
            Command::Capture => "CAPTURE".into(),
            Command::ArmCapture => "CAPTURE ARM".into(),
            Command::Chunk(i) => format!("CHUNK {i}"),
            Command::Truth => "TRUTH".into(),
        }
    }

    /// Parses a command (the part after the sequence number).
    pub fn parse(text: &str) -> Result<Command, WireError> {
        let mut words = text.split_ascii_whitespace();
        let name = words.next().ok_or(WireError::Empty)?;
        let args: Vec<&str> = words.collect();
        let none = |c: Command| {
            if args.is_empty() {
                Ok(c)
            } else {
                Err(takes(name, "no arguments"))
            }
        };
        match name {
            "HELLO" => match args.as_slice() {
                [v] if v.parse() == Ok(VERSION) => Ok(Command::Hello),
                [v] => Err(WireError::Version(v.to_string())),
                _ => Err(takes("HELLO", "the protocol version")),
            },
            "TICK" => match args.as_slice() {
                [us] => us
                    .parse()
                    .ok()
                    .filter(|&us| us <= 10_000_000)
                    .map(Command::Tick)
                    .ok_or_else(|| value("TICK", us, "is not a number of microseconds up to 10 s")),
                _ => Err(takes("TICK", "microseconds")),
            },
            "STATE" => none(Command::State),
            "WHEELS" => numbers(name, &args).map(|[l, r]| Command::Wheels(l, r)),
            "ARM" => numbers(name, &args).map(Command::Arm),
            "MAGNET" => numbers(name, &args).map(|[a]| Command::Magnet(a)),
            "STOP" => none(Command::Stop),
            "CAPTURE" => match args.as_slice() {
                [] => Ok(Command::Capture),
                ["ARM"] => Ok(Command::ArmCapture),
                _ => Err(takes("CAPTURE", "nothing, or ARM for the gripper's camera")),
            },
            "CHUNK" => match args.as_slice() {
                [i] => i
                    .parse()
                    .map(Command::Chunk)
                    .map_err(|_| value("CHUNK", i, "is not a part number")),
                _ => Err(takes("CHUNK", "a part number")),
            },
            "TRUTH" => none(Command::Truth),
            _ => Err(WireError::Unknown(name.escape_default().to_string())),
        }
    }
}

/// A command's `N` finite numbers.
fn numbers<const N: usize>(name: &str, args: &[&str]) -> Result<[f64; N], WireError> {
    let mut v = [0.0; N];
    if args.len() != N {
        return Err(takes(name, &format!("{N} numbers, got {}", args.len())));
    }
    for (slot, a) in v.iter_mut().zip(args) {
        *slot = a
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| value(name, a, "is not a finite number"))?;
    }
    Ok(v)
}

/// One line from the controller.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// Done; what it answers (may be empty).
    Ok(String),
    /// Refused or failed; why.
    Err(String),
    /// Part `i` of a picture, base64.
    Data(usize, String),
}

/// Splits a line body (checksum already removed) into sequence number and reply.
pub fn parse_reply(body: &str) -> Option<(u32, Reply)> {
    let (seq, rest) = body.split_once(' ').unwrap_or((body, ""));
    let seq: u32 = seq.parse().ok()?;
    let (kind, rest) = rest.split_once(' ').unwrap_or((rest, ""));
    Some((
        seq,
        match kind {
            "OK" => Reply::Ok(rest.to_string()),
            "ERR" => Reply::Err(rest.to_string()),
            "DATA" => {
                let (i, data) = rest.split_once(' ')?;
                Reply::Data(i.parse().ok()?, data.to_string())
            }
            _ => return None,
        },
    ))
}

/// How the controller keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// Time passes only on `TICK` (a simulator): the host need not pace itself.
    Lockstep,
    /// Time is the wall clock (real hardware): the host paces its ticks.
    Realtime,
}

/// The controller's `HELLO` answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Hello {
    /// What it calls itself (no spaces).
    pub name: String,
    /// Its clock.
    pub clock: Clock,
    /// Its geometry and sensors.
    pub geometry: Geometry,
}

fn join(v: &[f64], sep: &str) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(sep)
}

fn reals<const N: usize>(text: &str, sep: char, what: &str) -> Result<[f64; N], WireError> {
    let v: Vec<f64> = text
        .split(sep)
        .map(|x| {
            x.parse::<f64>()
                .map_err(|_| value(what, x, "is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let got = v.len();
    v.try_into().map_err(|_| WireError::Count {
        field: what.to_string(),
        expected: N,
        got,
    })
}

impl Hello {
    /// The payload of the `OK` answer.
    pub fn text(&self) -> String {
        let g = &self.geometry;
        let mut s = format!(
            "errand-robot {VERSION} name={} clock={} wheel_base={} wheel_radius={} ticks_per_rev={} radius={} max_speed={} sonars={}",
            self.name,
            match self.clock {
                Clock::Lockstep => "lockstep",
                Clock::Realtime => "realtime",
            },
            g.wheel_base_m,
            g.wheel_radius_m,
            g.ticks_per_rev,
            g.radius_m,
            g.max_speed_mps,
            g.sonars
                .iter()
                .map(|s| join(&[s.angle, s.cone, s.min_m, s.max_m], ":"))
                .collect::<Vec<_>>()
                .join(","),
        );
        if let Some(c) = &g.camera {
            s += &format!(
                " camera={}:{}:{}:{}",
                c.width, c.height, c.mm_per_px, c.ahead_m
            );
        }
        if let Some(a) = &g.arm {
            s += &format!(
                " arm={}",
                join(
                    &[
                        a.speed_mps,
                        a.rest[0],
                        a.rest[1],
                        a.rest[2],
                        a.max_current_a,
                        a.bin_pitch_m,
                        a.bin_ahead_m
                    ],
                    ":"
                )
            );
            if let Some(c) = &a.camera {
                s += &format!(
                    " armcam={}:{}:{}:{}",
                    c.width, c.height, c.focal_px, c.lens_m
                );
            }
        }
        s
    }

    /// Parses the payload of the `OK` answer to `HELLO`.
    pub fn parse(text: &str) -> Result<Hello, WireError> {
        let mut words = text.split_ascii_whitespace();
        if words.next() != Some("errand-robot") {
            return Err(WireError::NotARobot);
        }
        match words.next() {
            Some(v) if v.parse() == Ok(VERSION) => {}
            v => {
                return Err(WireError::ControllerVersion(v.unwrap_or("?").to_string()));
            }
        }
        let mut name = String::from("robot");
        let mut clock = None;
        let mut g = Geometry {
            sonars: Vec::new(),
            camera: None,
            arm: None,
            ..Geometry::default()
        };
        let mut seen = Vec::new();
        let mut arm_camera = None;
        for w in words {
            let (k, v) = w
                .split_once('=')
                .ok_or_else(|| WireError::NotKeyValue(w.to_string()))?;
            let num = || -> Result<f64, WireError> {
                let x = v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .ok_or_else(|| value(k, v, "is not a positive number"))?;
                match HELLO_RANGES.iter().find(|(key, ..)| *key == k) {
                    Some((_, lo, hi, problem)) if !(*lo..=*hi).contains(&x) => {
                        Err(value(k, v, problem))
                    }
                    _ => Ok(x),
                }
            };
            match k {
                "name" => name = v.to_string(),
                "clock" => {
                    clock = Some(match v {
                        "lockstep" => Clock::Lockstep,
                        "realtime" => Clock::Realtime,
                        _ => return Err(value("clock", v, "is neither lockstep nor realtime")),
                    })
                }
                "wheel_base" => g.wheel_base_m = num()?,
                "wheel_radius" => g.wheel_radius_m = num()?,
                "ticks_per_rev" => {
                    g.ticks_per_rev = v
                        .parse()
                        .ok()
                        .filter(|&t| t > 0 && t <= 10_000_000)
                        .ok_or_else(|| {
                            value(
                                "ticks_per_rev",
                                v,
                                "is not an integer between 1 and 10000000",
                            )
                        })?
                }
                "radius" => g.radius_m = num()?,
                "max_speed" => g.max_speed_mps = num()?,
                "sonars" => {
                    for s in v.split(',').filter(|s| !s.is_empty()) {
                        let x = reals::<4>(s, ':', "sonars")?;
                        let plausible = x[0].abs() <= 7.0
                            && x[1] > 0.0
                            && x[1] <= 3.2
                            && (0.0..20.0).contains(&x[2])
                            && x[3] > x[2]
                            && x[3] <= 20.0;
                        if !plausible {
                            return Err(value(
                                "sonars",
                                s,
                                "is not angle:cone:min:max (radians, 0 < cone ≤ π, 0 ≤ min < max ≤ 20 m)",
                            ));
                        }
                        g.sonars.push(Sonar {
                            angle: x[0],
                            cone: x[1],
                            min_m: x[2],
                            max_m: x[3],
                        });
                    }
                }
                "camera" => {
                    let x = reals::<4>(v, ':', "camera")?;
                    if x[0] < 1.0
                        || x[1] < 1.0
                        || x[0] > 20_000.0
                        || x[1] > 20_000.0
                        || x[2] <= 0.0
                        || x[2] > 100.0
                        || x[3].abs() > 5.0
                    {
                        return Err(value("camera", v, "is not width:height:mm_per_px:ahead"));
                    }
                    g.camera = Some(Camera {
                        width: x[0] as u32,
                        height: x[1] as u32,
                        mm_per_px: x[2],
                        ahead_m: x[3],
                        // A calibration is the ward's (locations.yaml), not the controller's.
                        lens: None,
                    });
                }
                "arm" => {
                    let x = reals::<7>(v, ':', "arm")?;
                    if !(x[0] > 0.0 && x[0] <= 10.0)
                        || x[1..4].iter().any(|c| c.abs() > 3.0)
                        || !(x[4] > 0.0 && x[4] <= 100.0)
                        || !(x[5] > 0.0 && x[5] <= 2.0)
                        || x[6].abs() > 3.0
                    {
                        return Err(value(
                            "arm",
                            v,
                            "is not speed:x:y:z:max_current:bin_pitch:bin_ahead within an arm's reach (m/s ≤ 10, |m| ≤ 3, A ≤ 100)",
                        ));
                    }
                    g.arm = Some(Arm {
                        speed_mps: x[0],
                        rest: [x[1], x[2], x[3]],
                        max_current_a: x[4],
                        bin_pitch_m: x[5],
                        bin_ahead_m: x[6],
                        camera: arm_camera.take(),
                    });
                }
                "armcam" => {
                    let x = reals::<4>(v, ':', "armcam")?;
                    if x[0] < 1.0
                        || x[1] < 1.0
                        || x[0] > 20_000.0
                        || x[1] > 20_000.0
                        || x[2] <= 0.0
                        || x[2] > 100_000.0
                        || x[3].abs() > 3.0
                    {
                        return Err(value("armcam", v, "is not width:height:focal_px:lens"));
                    }
                    let c = ArmCamera {
                        width: x[0] as u32,
                        height: x[1] as u32,
                        focal_px: x[2],
                        lens_m: x[3],
                    };
                    match g.arm.as_mut() {
                        Some(a) => a.camera = Some(c),
                        None => arm_camera = Some(c),
                    }
                }
                // Keys from a newer controller are not errand's business.
                _ => {}
            }
            seen.push(k.to_string());
        }
        for need in [
            "clock",
            "wheel_base",
            "wheel_radius",
            "ticks_per_rev",
            "radius",
            "max_speed",
        ] {
            if !seen.iter().any(|s| s == need) {
                return Err(WireError::Lacks(need));
            }
        }
        Ok(Hello {
            name,
            clock: clock.unwrap_or(Clock::Realtime),
            geometry: g,
        })
    }
}

/// The sensors at one instant: the answer to `TICK` and `STATE`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct State {
    /// The controller's clock, s.
    pub t: f64,
    /// Cumulative encoder ticks, left and right.
    pub encoders: (i64, i64),
    /// Heading, rad.
    pub heading: f64,
    /// Each sonar's range, m (`None`: no echo).
    pub sonar: Vec<Option<f64>>,
    /// The gripper's position, m (robot frame).
    pub arm: Option<[f64; 3]>,
    /// Contact force, N.
    pub force: f64,
    /// Load cell, g.
    pub load: f64,
    /// The true pose (simulators only).
    pub truth: Option<[f64; 3]>,
    /// A fault since the last state (`collision: ...` or any text).
    pub fault: Option<String>,
}

impl State {
    /// The payload of the `OK` answer.
    pub fn text(&self) -> String {
        let mut s = format!(
            "t={} enc={},{} hdg={} son={} force={} load={}",
            self.t,
            self.encoders.0,
            self.encoders.1,
            self.heading,
            self.sonar
                .iter()
                .map(|r| r.map_or("-".to_string(), |r| r.to_string()))
                .collect::<Vec<_>>()
                .join(","),
            self.force,
            self.load
        );
        if let Some(a) = self.arm {
            s += &format!(" arm={}", join(&a, ","));
        }
        if let Some(p) = self.truth {
            s += &format!(" truth={}", join(&p, ","));
        }
        if let Some(f) = &self.fault {
            // The fault is the rest of the line: no line ends in it.
            let clean = crate::line::printable(f, '?');
            s += &format!(" fault={clean}");
        }
        s
    }

    /// Parses the payload of the `OK` answer to `TICK` / `STATE`.
    pub fn parse(text: &str) -> Result<State, WireError> {
        let (fields, fault) = match text.find("fault=") {
            Some(i) => (&text[..i], Some(text[i + 6..].trim().to_string())),
            None => (text, None),
        };
        let mut st = State {
            fault,
            ..State::default()
        };
        let mut have = 0u8;
        for w in fields.split_ascii_whitespace() {
            let (k, v) = w
                .split_once('=')
                .ok_or_else(|| WireError::NotKeyValue(w.to_string()))?;
            let real = |v: &str| -> Result<f64, WireError> {
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| value(k, v, "is not a finite number"))
            };
            match k {
                "t" => st.t = real(v)?,
                "enc" => {
                    let (l, r) = v
                        .split_once(',')
                        .ok_or_else(|| value("enc", v, "is not left,right"))?;
                    let tick = |x: &str| {
                        x.parse::<i64>()
                            .map_err(|_| value("enc", x, "is not an integer"))
                    };
                    st.encoders = (tick(l)?, tick(r)?);
                    have |= 1;
                }
                "hdg" => {
                    st.heading = real(v)?;
                    have |= 2;
                }
                "son" => {
                    st.sonar = v
                        .split(',')
                        .filter(|s| !s.is_empty())
                        .map(|r| {
                            if r == "-" {
                                Ok(None)
                            } else {
                                match real(r)? {
                                    x if (0.0..=MAX_RANGE_M).contains(&x) => Ok(Some(x)),
                                    _ => Err(value("son", r, "is not a range between 0 and 100 m")),
                                }
                            }
                        })
                        .collect::<Result<_, _>>()?;
                }
                "force" => match real(v)? {
                    x if x.abs() <= MAX_FORCE_N => st.force = x,
                    _ => return Err(value("force", v, "is beyond 10 kN")),
                },
                "load" => match real(v)? {
                    x if x.abs() <= MAX_LOAD_G => st.load = x,
                    _ => return Err(value("load", v, "is beyond 1000 kg")),
                },
                "arm" => {
                    let x = reals::<3>(v, ',', "arm")?;
                    st.arm = Some([x[0], x[1], x[2]]);
                }
                "truth" => {
                    let x = reals::<3>(v, ',', "truth")?;
                    st.truth = Some([x[0], x[1], x[2]]);
                }
                _ => {}
            }
        }
        if have != 3 {
            return Err(WireError::Incomplete);
        }
        Ok(st)
    }
}

/// Standard base64, written with padding and read with or without it; a last character with
/// bits the bytes do not use set is refused (a garbled line, not a picture part).
const BASE64: base64::engine::GeneralPurpose = base64::engine::GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    base64::engine::GeneralPurposeConfig::new()
        .with_decode_padding_mode(base64::engine::DecodePaddingMode::Indifferent),
);

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    base64::Engine::encode(&BASE64, bytes)
}

/// Decodes standard base64 (padding optional); `None` on any other byte.
pub fn unbase64(text: &str) -> Option<Vec<u8>> {
    base64::Engine::decode(&BASE64, text).ok()
}

/// How a picture travels over the link: lossless PNG, or JPEG at a quality the controller
/// chooses (a fraction of the bytes, so of the time on a slow line).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PictureFormat {
    /// An 8-bit greyscale PNG.
    Png,
    /// A greyscale (or colour) baseline or progressive JPEG.
    Jpeg,
}

impl PictureFormat {
    /// Its word in the header.
    pub fn word(self) -> &'static str {
        match self {
            PictureFormat::Png => "PNG",
            PictureFormat::Jpeg => "JPEG",
        }
    }

    /// Whether `bytes` begin as this format's files do.
    pub fn matches(self, bytes: &[u8]) -> bool {
        match self {
            PictureFormat::Png => bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
            PictureFormat::Jpeg => bytes.starts_with(&[0xff, 0xd8, 0xff]),
        }
    }
}

/// The first line of the answer to `CAPTURE`: `PNG|JPEG <bytes> <crc32 hex> <chunks>`.
pub fn picture_header(format: PictureFormat, bytes: &[u8]) -> String {
    format!(
        "{} {} {:08x} {}",
        format.word(),
        bytes.len(),
        crc32fast::hash(bytes),
        bytes.len().div_ceil(CHUNK_BYTES)
    )
}

/// A picture header: format, bytes, CRC-32, chunks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PictureHeader {
    /// How the bytes are encoded.
    pub format: PictureFormat,
    /// How many bytes.
    pub len: usize,
    /// Their CRC-32.
    pub crc: u32,
    /// How many `DATA` parts carry them.
    pub chunks: usize,
}

/// Parses a picture header.
pub fn parse_picture_header(text: &str) -> Option<PictureHeader> {
    let w: Vec<&str> = text.split_ascii_whitespace().collect();
    let [word, n, crc, chunks] = w.as_slice() else {
        return None;
    };
    let format = match *word {
        "PNG" => PictureFormat::Png,
        "JPEG" => PictureFormat::Jpeg,
        _ => return None,
    };
    let len: usize = n.parse().ok()?;
    let chunks: usize = chunks.parse().ok()?;
    // At most a 64 MB picture; the chunk count must fit the size.
    (len <= 64 << 20 && chunks == len.div_ceil(CHUNK_BYTES)).then_some(PictureHeader {
        format,
        len,
        crc: u32::from_str_radix(crc, 16).ok()?,
        chunks,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picture_headers_name_their_format_and_must_fit_their_size() {
        let png = b"\x89PNG\r\n\x1a\nrest";
        let h = picture_header(PictureFormat::Png, png);
        let p = parse_picture_header(&h).unwrap();
        assert_eq!(
            (p.format, p.len, p.chunks),
            (PictureFormat::Png, png.len(), 1)
        );
        assert!(p.format.matches(png) && !PictureFormat::Jpeg.matches(png));
        let jpeg = [0xff, 0xd8, 0xff, 0xe0, 0, 0x10];
        let p = parse_picture_header(&picture_header(PictureFormat::Jpeg, &jpeg)).unwrap();
        assert_eq!(p.format, PictureFormat::Jpeg);
        assert!(p.format.matches(&jpeg) && !PictureFormat::Png.matches(&jpeg));
        for bad in [
            "GIF 10 0 1",
            "JPEG 10 0 2",
            "JPEG x 0 1",
            "PNG 10 zz 1",
            "JPEG 10 0",
        ] {
            assert_eq!(parse_picture_header(bad), None, "{bad}");
        }
    }

    #[test]
    fn commands_round_trip() {
        for c in [
            Command::Hello,
            Command::Tick(50_000),
            Command::State,
            Command::Wheels(0.1 + 0.2, -1.0 / 3.0),
            Command::Arm([0.45, -0.0123456789, 0.08]),
            Command::Magnet(-0.75),
            Command::Stop,
            Command::Capture,
            Command::ArmCapture,
            Command::Chunk(17),
            Command::Truth,
        ] {
            assert_eq!(Command::parse(&c.text()), Ok(c));
        }
        for bad in [
            "",
            "WHEELS 1",
            "WHEELS 1 nan",
            "ARM 1 2 inf",
            "TICK -5",
            "HELLO 9",
            "STOP now",
            "JUMP",
        ] {
            assert!(Command::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn hello_and_state_round_trip() {
        let h = Hello {
            name: "robot-sim".into(),
            clock: Clock::Lockstep,
            geometry: Geometry::default(),
        };
        assert_eq!(Hello::parse(&h.text()), Ok(h));
        let s = State {
            t: 12.05,
            encoders: (123_456, -7),
            heading: -3.0000000000000004,
            sonar: vec![Some(1.25), None, Some(0.1 + 0.2)],
            arm: Some([0.25, 0.0, 0.3]),
            force: 2.000001,
            load: 81.5,
            truth: Some([1.0, 2.0, 0.5]),
            fault: Some("collision: touched wall at (1.00, 2.00)".into()),
        };
        assert_eq!(State::parse(&s.text()), Ok(s));
        assert!(State::parse("t=1 hdg=0").is_err());
        assert!(State::parse("enc=1 hdg=0").is_err());
        assert!(State::parse("enc=1,2 hdg=x").is_err());
        // Impossible values are refused with the reason.
        for (bad, says) in [
            ("enc=1,2 hdg=0 son=nan", "not a finite number"),
            ("enc=1,2 hdg=0 son=-1", "not a range"),
            ("enc=1,2 hdg=0 son=1e300", "not a range"),
            ("enc=1,2 hdg=0 load=1e300", "beyond"),
            ("enc=99999999999999999999,0 hdg=0", "not an integer"),
        ] {
            let e = State::parse(bad).unwrap_err().to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
        let hello = Hello {
            name: "r".into(),
            clock: Clock::Lockstep,
            geometry: Geometry::default(),
        }
        .text();
        for (key, bad) in [
            ("radius", "1e300"),
            ("wheel_base", "1e-300"),
            ("max_speed", "1e9"),
            ("ticks_per_rev", "18446744073709551615"),
        ] {
            let text = hello
                .split(' ')
                .map(|w| match w.split_once('=') {
                    Some((k, _)) if k == key => format!("{k}={bad}"),
                    _ => w.to_string(),
                })
                .collect::<Vec<_>>()
                .join(" ");
            let e = Hello::parse(&text).unwrap_err().to_string();
            assert!(e.starts_with(key), "{key}={bad}: {e}");
        }
    }

    #[test]
    fn base64_round_trips() {
        for n in 0..40 {
            let bytes: Vec<u8> = (0..n).map(|i| (i * 37 + 11) as u8).collect();
            assert_eq!(unbase64(&base64(&bytes)).unwrap(), bytes);
        }
        assert_eq!(base64(b"Man"), "TWFu");
        assert_eq!(base64(b"Ma"), "TWE=");
        assert!(unbase64("TW!u").is_none());
        assert_eq!(unbase64("TWE").unwrap(), b"Ma");
        // `TWF` would be "Ma" with a stray bit in the last character: garbled, refused.
        assert!(unbase64("TWF=").is_none());
    }
}
