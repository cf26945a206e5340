//! The ward's request protocol, one line each way, as a technician types it in a serial terminal
//! (`docs/serial-requests.md`):
//!
//! ```text
//! FETCH <item> [FROM <location>] [TO <location>]   → OK <id>, PROGRESS <id> …, DONE <id> | FAILED <id> <reason>
//! STATUS                                           → STATUS … lines, then OK
//! CANCEL <id>                                      → OK <id> (then FAILED <id> cancelled …)
//! HELP                                             → HELP … lines, then OK
//! ```
//! Words are case-insensitive (item and location names are not changed, only matched); an
//! optional `*HH` checksum makes the server check the line and checksum its answers; backspace
//! edits the line as typed. Anything else is answered `ERR <why>` and never acted on.

use crate::line::{Framed, unframe};

/// A request, parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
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
}

/// A received line, understood.
#[derive(Debug, Clone, PartialEq, Eq)]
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

/// Parses one line (line end already removed). `Ok(None)`: nothing to answer (blank).
pub fn parse(raw: &[u8]) -> Result<Option<Parsed>, String> {
    let bytes = edited(raw);
    let Ok(text) = std::str::from_utf8(&bytes) else {
        return Err("not ASCII text".into());
    };
    if let Some(c) = text
        .chars()
        .find(|c| !(c.is_ascii_graphic() || *c == ' ' || *c == '\t'))
    {
        return Err(if c.is_ascii() {
            format!("control character {} in the line", c.escape_default())
        } else {
            "not ASCII text".into()
        });
    }
    let (body, checked) = match unframe(text.trim()) {
        Framed::Checked(b) => (b, true),
        Framed::Plain(b) => (b, false),
        Framed::BadChecksum => return Err("checksum".into()),
    };
    let words: Vec<&str> = body.split_ascii_whitespace().collect();
    let Some(verb) = words.first() else {
        return Ok(None);
    };
    let args = &words[1..];
    let request = match verb.to_ascii_uppercase().as_str() {
        "FETCH" => fetch(args)?,
        "STATUS" => no_args("STATUS", args, Request::Status)?,
        "HELP" | "?" => no_args("HELP", args, Request::Help)?,
        "CANCEL" => match args {
            [id] => Request::Cancel(id.parse().map_err(|_| {
                format!("CANCEL takes a request id (a number), not `{}`", shown(id))
            })?),
            [] => return Err("CANCEL takes the id of the request to cancel (see STATUS)".into()),
            _ => return Err("CANCEL takes one request id".into()),
        },
        other => {
            let verbs = ["FETCH", "STATUS", "CANCEL", "HELP"];
            return Err(
                match crate::diag::did_you_mean(other, verbs.iter().copied()) {
                    Some(v) => format!("unknown command `{}`: did you mean {v}?", shown(verb)),
                    None => format!(
                        "unknown command `{}` (HELP lists the commands)",
                        shown(verb)
                    ),
                },
            );
        }
    };
    Ok(Some(Parsed { request, checked }))
}

/// A word as the user typed it, cut short for an answer.
fn shown(w: &str) -> String {
    if w.len() > 24 {
        format!("{}…", &w[..24])
    } else {
        w.to_string()
    }
}

fn no_args(verb: &str, args: &[&str], r: Request) -> Result<Request, String> {
    if args.is_empty() {
        Ok(r)
    } else {
        Err(format!("{verb} takes no arguments"))
    }
}

fn name(what: &str, w: &str) -> Result<String, String> {
    if w.len() > MAX_NAME {
        return Err(format!(
            "the {what} name is longer than {MAX_NAME} characters"
        ));
    }
    if !w
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
    {
        return Err(format!(
            "`{}` is not a valid {what} name (letters, digits, - _ .)",
            shown(w)
        ));
    }
    Ok(w.to_string())
}

fn fetch(args: &[&str]) -> Result<Request, String> {
    let Some((item, mut rest)) = args.split_first() else {
        return Err(
            "FETCH takes an instrument: FETCH <item> [FROM <location>] [TO <location>]".into(),
        );
    };
    if item.eq_ignore_ascii_case("FROM") || item.eq_ignore_ascii_case("TO") {
        return Err(
            "FETCH takes an instrument first: FETCH <item> [FROM <location>] [TO <location>]"
                .into(),
        );
    }
    let item = name("instrument", item)?;
    let (mut from, mut to) = (None, None);
    while let Some((kw, after)) = rest.split_first() {
        let slot = match kw.to_ascii_uppercase().as_str() {
            "FROM" => &mut from,
            "TO" => &mut to,
            _ => {
                return Err(format!(
                    "`{}` after the instrument: expected FROM <location> or TO <location>",
                    shown(kw)
                ));
            }
        };
        let kw = kw.to_ascii_uppercase();
        let Some((loc, after)) = after.split_first() else {
            return Err(format!("{kw} needs a location"));
        };
        if slot.is_some() {
            return Err(format!("{kw} given twice"));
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
        let err = |line: &[u8]| parse(line).unwrap_err();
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
