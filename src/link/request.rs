//! The ward's request protocol, one line each way, as a technician types it in a serial terminal
//! (`docs/serial-requests.md`):
//!
//! ```text
//! FETCH <item> [FROM <location>] [TO <location>]   → OK <id>, PROGRESS <id> …, DONE <id> | FAILED <id> <reason>
//! STATUS                                           → STATUS … lines, then OK
//! CANCEL <id>                                      → OK <id> (then FAILED <id> cancelled …)
//! HELP                                             → HELP … lines, then OK
//! HOMED                                            → OK (a technician: the robot stands at its dock)
//! POSE <x> <y> <theta>                             → OK (a technician: the robot stands there)
//! RELEASE                                          → OK (a technician: let go of what the gripper holds, here)
//! ```
//! Words are case-insensitive (item and location names are not changed, only matched); an
//! optional `*HH` checksum makes the server check the line and checksum its answers; backspace
//! edits the line as typed. Anything else is answered `ERR <why>` and never acted on.

// Bytes from a serial line flow through here: no indexing that could panic.

use crate::line::{Framed, unframe};

/// A request, parsed.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// Fetch an instrument.
    Fetch {
        /// Library id.
        item: String,
        /// Source location (default: the mission's).
        from: Option<String>,
        /// Destination (default: the mission's).
        to: Option<String>,
    },
    /// What is running and queued.
    Status,
    /// Cancel a request by id.
    Cancel(u64),
    /// The commands.
    Help,
    /// A technician says the robot stands at its dock.
    Homed,
    /// A technician says the robot stands at this pose (map frame: metres, metres, radians).
    Pose([f64; 3]),
    /// A technician asks the gripper to let go of what it holds, where the robot stands.
    Release,
}

/// A received line, understood.
#[derive(Debug, Clone, PartialEq)]
pub struct Parsed {
    /// The request.
    pub request: Request,
    /// Whether it carried a (good) checksum: answers then carry one too.
    pub checked: bool,
}

/// The longest item or location name accepted.
const MAX_NAME: usize = 64;

/// Applies the line editing a terminal leaves to the other side: backspace / delete remove the
/// character before them.
fn edited(raw: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(raw.len());
    for &b in raw {
        match b {
            0x08 | 0x7f => {
                out.pop();
            }
            _ => out.push(b),
        }
    }
    out
}

/// Why a request line is refused: answered `ERR <reason>`, and nothing changes.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RequestError {
    /// Bytes that are not ASCII text.
    #[error("not ASCII text")]
    NotAscii,
    /// A control character (shown escaped).
    #[error("control character {0} in the line")]
    Control(String),
    /// A `*HH` checksum that does not match.
    #[error("checksum")]
    Checksum,
    /// A command given the wrong arguments: what it takes.
    #[error("{verb} takes {takes}")]
    Takes {
        /// The command.
        verb: &'static str,
        /// What it takes, as a phrase.
        takes: String,
    },
    /// A verb nobody speaks, with the likeliest meant one.
    #[error("unknown command `{word}`: did you mean {meant}?")]
    Misspelt {
        /// As typed (cut short).
        word: String,
        /// The verb it looks like.
        meant: &'static str,
    },
    /// A verb nobody speaks.
    #[error("unknown command `{0}` (HELP lists the commands)")]
    Unknown(String),
    /// A name longer than a name may be.
    #[error("the {what} name is longer than {MAX_NAME} characters")]
    NameTooLong {
        /// `instrument` or `location`.
        what: &'static str,
    },
    /// A name with characters a name may not have.
    #[error("`{name}` is not a valid {what} name (letters, digits, - _ .)")]
    BadName {
        /// As typed (cut short).
        name: String,
        /// `instrument` or `location`.
        what: &'static str,
    },
    /// A word after the instrument that is neither FROM nor TO.
    #[error("`{0}` after the instrument: expected FROM <location> or TO <location>")]
    Unexpected(String),
    /// FROM or TO without a location.
    #[error("{0} needs a location")]
    NoLocation(String),
    /// FROM or TO twice.
    #[error("{0} given twice")]
    Twice(String),
}

fn takes(verb: &'static str, takes: &str) -> RequestError {
    RequestError::Takes {
        verb,
        takes: takes.to_string(),
    }
}

/// Parses one line (line end already removed). `Ok(None)`: nothing to answer (blank).
pub fn parse(raw: &[u8]) -> Result<Option<Parsed>, RequestError> {
    let bytes = edited(raw);
    let Ok(text) = std::str::from_utf8(&bytes) else {
        return Err(RequestError::NotAscii);
    };
    if let Some(c) = text
        .chars()
        .find(|c| !(c.is_ascii_graphic() || *c == ' ' || *c == '\t'))
    {
        return Err(if c.is_ascii() {
            RequestError::Control(c.escape_default().to_string())
        } else {
            RequestError::NotAscii
        });
    }
    let (body, checked) = match unframe(text.trim()) {
        Framed::Checked(b) => (b, true),
        Framed::Plain(b) => (b, false),
        Framed::BadChecksum => return Err(RequestError::Checksum),
    };
    let words: Vec<&str> = body.split_ascii_whitespace().collect();
    let Some(verb) = words.first() else {
        return Ok(None);
    };
    let args = words.get(1..).unwrap_or_default();
    let request = match verb.to_ascii_uppercase().as_str() {
        "FETCH" => fetch(args)?,
        "STATUS" => no_args("STATUS", args, Request::Status)?,
        "HELP" | "?" => no_args("HELP", args, Request::Help)?,
        "HOMED" => no_args("HOMED", args, Request::Homed)?,
        "RELEASE" => no_args("RELEASE", args, Request::Release)?,
        "POSE" => pose(args)?,
        "CANCEL" => match args {
            [id] => Request::Cancel(id.parse().map_err(|_| {
                takes(
                    "CANCEL",
                    &format!("a request id (a number), not `{}`", shown(id)),
                )
            })?),
            [] => {
                return Err(takes(
                    "CANCEL",
                    "the id of the request to cancel (see STATUS)",
                ));
            }
            _ => return Err(takes("CANCEL", "one request id")),
        },
        other => {
            let verbs = [
                "FETCH", "STATUS", "CANCEL", "HELP", "HOMED", "POSE", "RELEASE",
            ];
            return Err(
                match crate::diag::did_you_mean(other, verbs.iter().copied()) {
                    Some(meant) => RequestError::Misspelt {
                        word: shown(verb),
                        meant,
                    },
                    None => RequestError::Unknown(shown(verb)),
                },
            );
        }
    };
    Ok(Some(Parsed { request, checked }))
}

/// A word as the user typed it, cut short for an answer.
fn shown(w: &str) -> String {
    if w.chars().count() > 24 {
        format!("{}…", w.chars().take(24).collect::<String>())
    } else {
        w.to_string()
    }
}

fn no_args(verb: &'static str, args: &[&str], r: Request) -> Result<Request, RequestError> {
    if args.is_empty() {
        Ok(r)
    } else {
        Err(takes(verb, "no arguments"))
    }
}

/// Whether `w` could be an instrument or location name in a request.
pub fn valid_name(w: &str) -> bool {
    !w.is_empty()
        && w.len() <= MAX_NAME
        && w.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

fn name(what: &'static str, w: &str) -> Result<String, RequestError> {
    if w.len() > MAX_NAME {
        return Err(RequestError::NameTooLong { what });
    }
    if !w
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
    {
        return Err(RequestError::BadName {
            name: shown(w),
            what,
        });
    }
    Ok(w.to_string())
}

/// The largest coordinate a `POSE` may give, metres (no ward is 10 km across).
const MAX_COORD_M: f64 = 10_000.0;

fn pose(args: &[&str]) -> Result<Request, RequestError> {
    const TAKES: &str = "x y theta: metres, metres, radians (e.g. POSE 12.5 3.0 1.57)";
    let [x, y, t] = args else {
        return Err(takes("POSE", TAKES));
    };
    let mut v = [0.0; 3];
    for (slot, w) in v.iter_mut().zip([x, y, t]) {
        match w.parse::<f64>() {
            Ok(n) if n.is_finite() && n.abs() <= MAX_COORD_M => *slot = n,
            _ => {
                return Err(takes(
                    "POSE",
                    &format!("numbers ({TAKES}), not `{}`", shown(w)),
                ));
            }
        }
    }
    Ok(Request::Pose(v))
}

fn fetch(args: &[&str]) -> Result<Request, RequestError> {
    let Some((item, mut rest)) = args.split_first() else {
        return Err(takes(
            "FETCH",
            "an instrument: FETCH <item> [FROM <location>] [TO <location>]",
        ));
    };
    if item.eq_ignore_ascii_case("FROM") || item.eq_ignore_ascii_case("TO") {
        return Err(takes(
            "FETCH",
            "an instrument first: FETCH <item> [FROM <location>] [TO <location>]",
        ));
    }
    let item = name("instrument", item)?;
    let (mut from, mut to) = (None, None);
    while let Some((kw, after)) = rest.split_first() {
        let slot = match kw.to_ascii_uppercase().as_str() {
            "FROM" => &mut from,
            "TO" => &mut to,
            _ => {
                return Err(RequestError::Unexpected(shown(kw)));
            }
        };
        let kw = kw.to_ascii_uppercase();
        let Some((loc, after)) = after.split_first() else {
            return Err(RequestError::NoLocation(kw));
        };
        if slot.is_some() {
            return Err(RequestError::Twice(kw));
        }
        *slot = Some(name("location", loc)?);
        rest = after;
    }
    Ok(Request::Fetch { item, from, to })
}

/// The answers to `HELP`.
pub fn help() -> Vec<String> {
    [
        "HELP FETCH <item> [FROM <location>] [TO <location>]  fetch an instrument; answered OK <id>, then DONE <id> or FAILED <id> <reason>",
        "HELP STATUS  what runs and what waits",
        "HELP CANCEL <id>  cancel a waiting or running request",
        "HELP HOMED  the robot stands at its dock (after a restart or a lost link, requests wait for this or POSE)",
        "HELP POSE <x> <y> <theta>  the robot stands at this pose (metres, metres, radians)",
        "HELP RELEASE  let go of what the gripper holds, where the robot stands (have a hand under it)",
        "HELP lines may end in *HH (XOR checksum of the text before it); answers then carry one too",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::line::with_checksum;

    fn req(line: &str) -> Request {
        parse(line.as_bytes()).unwrap().unwrap().request
    }

    #[test]
    fn requests_parse() {
        assert_eq!(
            req("FETCH scissors-mayo FROM central_supply TO or_3"),
            Request::Fetch {
                item: "scissors-mayo".into(),
                from: Some("central_supply".into()),
                to: Some("or_3".into()),
            }
        );
        assert_eq!(
            req("  fetch forceps-adson   to or_3 "),
            Request::Fetch {
                item: "forceps-adson".into(),
                from: None,
                to: Some("or_3".into()),
            }
        );
        assert_eq!(req("status"), Request::Status);
        assert_eq!(req("CANCEL 12"), Request::Cancel(12));
        assert_eq!(req("?"), Request::Help);
        assert_eq!(req("homed"), Request::Homed);
        assert_eq!(req("POSE 12.5 -3 1.57"), Request::Pose([12.5, -3.0, 1.57]));
        assert_eq!(req("release"), Request::Release);
        for bad in [
            "POSE 1 2",
            "POSE 1 2 nan",
            "POSE 1e300 2 0",
            "POSE a b c",
            "HOMED now",
        ] {
            assert!(parse(bad.as_bytes()).is_err(), "{bad}");
        }
        // Typed with a slip, corrected with backspace.
        assert_eq!(req("STATSU\x08\x08US"), Request::Status);
        let p = parse(with_checksum("FETCH scissors-mayo").as_bytes())
            .unwrap()
            .unwrap();
        assert!(p.checked);
        assert!(!parse(b"STATUS").unwrap().unwrap().checked);
        assert_eq!(parse(b"   ").unwrap(), None);
    }

    #[test]
    fn hostile_lines_are_answered_not_acted_on() {
        let err = |line: &[u8]| parse(line).unwrap_err().to_string();
        assert_eq!(err(b"FETCH scissors-mayo*00"), "checksum");
        assert_eq!(err(b"STATUS*4"), "checksum");
        assert!(err(b"FECTH scissors-mayo").contains("did you mean FETCH"));
        assert!(err(b"LAUNCH").contains("HELP lists"));
        assert!(err(b"FETCH").contains("takes an instrument"));
        assert!(err(b"FETCH FROM x").contains("instrument first"));
        assert!(err(b"FETCH a FROM").contains("FROM needs a location"));
        assert!(err(b"FETCH a FROM b FROM c").contains("given twice"));
        assert!(err(b"FETCH a TOWARDS b").contains("expected FROM"));
        assert!(err(b"FETCH a;rm -rf").contains("not a valid instrument name"));
        assert!(err(b"FETCH a\x00b").contains("control character"));
        assert!(err(b"FETCH \x1b[31mred").contains("control character"));
        assert_eq!(err(&[0x46, 0xff, 0xfe]), "not ASCII text");
        assert_eq!(err("FETCH ciseaux-à-mayo".as_bytes()), "not ASCII text");
        assert!(err(b"CANCEL x").contains("a number"));
        assert!(err(b"CANCEL").contains("the id"));
        assert!(err(b"CANCEL 99999999999999999999999").contains("a number"));
        assert!(err(b"STATUS now").contains("no arguments"));
        let long = format!("FETCH {}", "a".repeat(200));
        assert!(err(long.as_bytes()).contains("longer than"));
        // Every byte value alone, and a few random lines: never a panic.
        for b in 0..=255u8 {
            let _ = parse(&[b]);
            let _ = parse(&[b'F', b, b'*', b'4', b]);
        }
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..2000 {
            let line: Vec<u8> = (0..(x % 40) as usize)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    (x % 128) as u8
                })
                .collect();
            let _ = parse(&line);
        }
    }
}
