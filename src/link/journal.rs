//! The request journal: every accepted request and what became of it, one JSON line per event,
//! flushed to disk (`fsync`) before the requester hears `OK`. A server restarted on the same
//! journal knows what was waiting (it runs it) and what was running when it stopped (it reports
//! it failed, explicitly: the robot's state then is unknown).
//!
//! A line torn by a crash mid-write (the last, without its line end) was never acknowledged and
//! is dropped; any other line that does not parse is a diagnostic at its line and column.

// Bytes from a serial line flow through here: no indexing that could panic.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::diag::{Diagnostic, SourceFile, Span};

/// One event in the journal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case", deny_unknown_fields)]
pub enum Entry {
    /// A request was accepted (before its `OK`).
    Accepted {
        /// Its id.
        id: u64,
        /// The instrument.
        item: String,
        /// Source, if given.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        from: Option<String>,
        /// Destination, if given.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        to: Option<String>,
        /// When, milliseconds since the Unix epoch.
        at_ms: u64,
    },
    /// Its mission started.
    Started {
        /// The request.
        id: u64,
    },
    /// It succeeded.
    Done {
        /// The request.
        id: u64,
    },
    /// It failed (or was cancelled, or interrupted).
    Failed {
        /// The request.
        id: u64,
        /// Why.
        reason: String,
    },
    /// Where the robot stood after a mission (or a technician's HOMED / POSE / RELEASE).
    Robot {
        /// The dead-reckoned pose, map frame.
        pose: [f64; 3],
        /// Left and right encoder counts.
        enc: [i64; 2],
        /// The instrument held, if any.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        held: Option<String>,
    },
}

impl Entry {
    /// The request the event is about.
    pub fn id(&self) -> u64 {
        match self {
            Entry::Accepted { id, .. }
            | Entry::Started { id }
            | Entry::Done { id }
            | Entry::Failed { id, .. } => *id,
            Entry::Robot { .. } => 0,
        }
    }
}

/// Where the robot stood between missions, by errand's account, with the controller's
/// encoder counts then: a restart that finds the same counts knows the robot has not moved.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Standing {
    /// The dead-reckoned pose, map frame.
    pub pose: [f64; 3],
    /// Left and right encoder counts.
    pub enc: [i64; 2],
    /// The instrument the gripper held (its name in the picture), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held: Option<String>,
}

/// An accepted request as the journal holds it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Accepted {
    /// Its id.
    pub id: u64,
    /// The instrument.
    pub item: String,
    /// Source, if given.
    pub from: Option<String>,
    /// Destination, if given.
    pub to: Option<String>,
}

/// What the journal says, read back.
#[derive(Debug, Clone, Default)]
pub struct Replay {
    /// The id the next request gets.
    pub next_id: u64,
    /// Accepted and not finished, in order; `true`: its mission had started.
    pub pending: Vec<(Accepted, bool)>,
    /// Finished requests: id → `None` done, `Some(reason)` failed.
    pub finished: BTreeMap<u64, Option<String>>,
    /// A torn last line was dropped.
    pub torn: bool,
    /// The journal was empty: the first start, with the robot at its dock.
    pub first_start: bool,
    /// Where the robot stood when the last mission ended, unless another started after it.
    pub standing: Option<Standing>,
}

/// The journal file, open for appending.
#[derive(Debug)]
pub struct Journal {
    file: File,
    path: PathBuf,
}

/// The largest journal `serve` reads at start (about two million requests).
pub const MAX_JOURNAL_BYTES: u64 = 256 * 1024 * 1024;

fn corrupt(src: &std::sync::Arc<SourceFile>, start: usize, len: usize, msg: String) -> Diagnostic {
    Diagnostic::at(
        "journal::corrupt",
        src,
        Span::new(start, len),
        msg,
        "this line",
    )
    .with_help(
        "the journal is errand's record of accepted requests: repair or delete this line (keep a copy), or start with a new --journal",
    )
}

/// The journal file at `path`, opened (or created) and locked before it is read: one server
/// per journal, for as long as the process lives (the lock goes with the file when the process
/// ends, however). Refused: not a regular file, locked by another server, or too large to read.
fn open_locked(path: &Path) -> Result<std::fs::File, Vec<Diagnostic>> {
    let io = |e: std::io::Error| {
        vec![Diagnostic::new(
            "journal::io",
            format!("cannot use the journal {}: {e}", path.display()),
        )]
    };
    let file = OpenOptions::new()
        .create(true)
        .read(true)
        .append(true)
        .open(path)
        .map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if !meta.is_file() {
        return Err(vec![
            Diagnostic::new(
                "journal::not_a_file",
                format!("the journal {} is not a regular file", path.display()),
            )
            .with_help("--journal names a file errand appends to (it is created if missing)"),
        ]);
    }
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(vec![
                Diagnostic::new(
                    "journal::locked",
                    format!(
                        "the journal {} is in use by another `errand serve`",
                        path.display()
                    ),
                )
                .with_help(
                    "one server per journal: stop the other server first, or give this one its own --journal",
                ),
            ]);
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
    }
    if meta.len() > MAX_JOURNAL_BYTES {
        return Err(vec![
            Diagnostic::new(
                "journal::too_large",
                format!(
                    "the journal {} is {} MB, more than errand reads ({} MB)",
                    path.display(),
                    meta.len() / 1_000_000,
                    MAX_JOURNAL_BYTES / 1_000_000
                ),
            )
            .with_help("archive it and start with a new --journal (the queue's pending requests are at its end)"),
        ]);
    }
    Ok(file)
}

/// What the journal's lines say so far, read in order.
#[derive(Default)]
struct Reading {
    problems: Vec<Diagnostic>,
    /// Each accepted request, and whether it started.
    started: BTreeMap<u64, bool>,
    order: Vec<Accepted>,
    finished: BTreeMap<u64, Option<String>>,
    next_id: u64,
}

impl Reading {
    /// Whether `entry` (a `Started`) starts a request accepted and not finished.
    fn starts(&self, entry: &Entry) -> bool {
        let id = entry.id();
        self.started.contains_key(&id) && !self.finished.contains_key(&id)
    }

    /// One request's entry, at byte `start` of `src` (the line `line`): a request is accepted
    /// once, with names a request could have, then starts, then ends; anything else is a
    /// problem at its line.
    fn apply(&mut self, src: &std::sync::Arc<SourceFile>, start: usize, line: &str, entry: Entry) {
        let id = entry.id();
        let known = self.started.contains_key(&id);
        let finished = self.finished.contains_key(&id);
        match entry {
            Entry::Accepted {
                id, item, from, to, ..
            } => {
                let names_ok = std::iter::once(&item)
                    .chain(from.iter())
                    .chain(to.iter())
                    .all(|n| crate::link::request::valid_name(n));
                let refused = if !names_ok {
                    Some("names an instrument or location no request could")
                } else if known || finished {
                    Some("is accepted twice")
                } else {
                    None
                };
                if let Some(why) = refused {
                    let msg = format!("request {id} {why}");
                    self.problems.push(corrupt(src, start, line.len(), msg));
                    return;
                }
                self.started.insert(id, false);
                self.next_id = self.next_id.max(id + 1);
                self.order.push(Accepted { id, item, from, to });
            }
            Entry::Started { id } if known && !finished => {
                self.started.insert(id, true);
            }
            Entry::Done { id } if known && !finished => {
                self.finished.insert(id, None);
            }
            Entry::Failed { id, reason } if known && !finished => {
                self.finished.insert(id, Some(reason));
            }
            other => self.problems.push(corrupt(
                src,
                start,
                line.len(),
                format!(
                    "request {} {} before it was accepted or after it finished",
                    other.id(),
                    match other {
                        Entry::Started { .. } => "starts",
                        Entry::Done { .. } => "is done",
                        _ => "fails",
                    }
                ),
            )),
        }
    }
}

impl Journal {
    /// Opens (or creates) the journal at `path` and reads what it holds.
    pub fn open(path: &Path) -> Result<(Journal, Replay), Vec<Diagnostic>> {
        let io = |e: std::io::Error| {
            vec![Diagnostic::new(
                "journal::io",
                format!("cannot use the journal {}: {e}", path.display()),
            )]
        };
        let file = open_locked(path)?;
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut (&file), &mut bytes).map_err(io)?;
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let src = SourceFile::new(path.display().to_string(), text.clone());
        let mut replay = Replay {
            next_id: 1,
            first_start: text.trim().is_empty(),
            ..Replay::default()
        };
        let mut keep = text.len();
        let mut offset = 0;
        let mut reading = Reading::default();
        for raw in text.split_inclusive('\n') {
            let start = offset;
            offset += raw.len();
            let line = raw.trim_end_matches(['\n', '\r']);
            if line.trim().is_empty() {
                continue;
            }
            let entry: Entry = match serde_json::from_str(line) {
                Ok(e) => e,
                Err(_) if !raw.ends_with('\n') => {
                    // Torn by a crash mid-write: never acknowledged.
                    replay.torn = true;
                    keep = start;
                    break;
                }
                Err(e) => {
                    let col = e.column().saturating_sub(1).min(line.len());
                    reading.problems.push(corrupt(
                        &src,
                        start + col,
                        1,
                        format!("the journal's line does not parse: {e}"),
                    ));
                    continue;
                }
            };
            if let Entry::Robot { pose, enc, held } = entry {
                replay.standing = Some(Standing { pose, enc, held });
                continue;
            }
            if matches!(entry, Entry::Started { .. }) && reading.starts(&entry) {
                // The robot moves from here on: where it stood no longer holds.
                replay.standing = None;
            }
            reading.apply(&src, start, line, entry);
        }
        let Reading {
            problems,
            started,
            order,
            finished,
            next_id,
        } = reading;
        if !problems.is_empty() {
            return Err(problems);
        }
        replay.finished = finished;
        replay.next_id = next_id.max(1);
        replay.pending = order
            .into_iter()
            .filter(|a| !replay.finished.contains_key(&a.id))
            .map(|a| {
                let s = started.get(&a.id).copied().unwrap_or(false);
                (a, s)
            })
            .collect();
        if keep < bytes.len() {
            file.set_len(keep as u64).map_err(io)?;
        } else if !bytes.is_empty() && !bytes.ends_with(b"\n") {
            // The last line is whole but lacks its end: give it one.
            (&file).write_all(b"\n").map_err(io)?;
        }
        Ok((
            Journal {
                file,
                path: path.to_path_buf(),
            },
            replay,
        ))
    }

    /// Appends an event and waits until it is on disk.
    pub fn append(&mut self, e: &Entry) -> std::io::Result<()> {
        let mut line = serde_json::to_string(e).map_err(std::io::Error::other)?;
        line.push('\n');
        self.file.write_all(line.as_bytes())?;
        self.file.sync_data()
    }

    /// Where it is.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> tempfile::TempDir {
        tempfile::Builder::new()
            .prefix(&format!("errand-journal-{name}-"))
            .tempdir()
            .unwrap()
    }

    fn accepted(id: u64) -> Entry {
        Entry::Accepted {
            id,
            item: "scissors-mayo".into(),
            from: None,
            to: Some("or_3".into()),
            at_ms: 1,
        }
    }

    #[test]
    fn replays_what_was_pending() {
        let tmp = dir("replay");
        let p = tmp.path().join("j.jsonl");
        let (mut j, r) = Journal::open(&p).unwrap();
        assert_eq!((r.next_id, r.pending.len()), (1, 0));
        for e in [
            accepted(1),
            Entry::Started { id: 1 },
            Entry::Done { id: 1 },
            accepted(2),
            Entry::Started { id: 2 },
            accepted(3),
        ] {
            j.append(&e).unwrap();
        }
        drop(j);
        let (_, r) = Journal::open(&p).unwrap();
        assert_eq!(r.next_id, 4);
        assert_eq!(r.finished.get(&1), Some(&None));
        let pending: Vec<(u64, bool)> = r.pending.iter().map(|(a, s)| (a.id, *s)).collect();
        assert_eq!(pending, vec![(2, true), (3, false)]);
        assert_eq!(r.pending[0].0.to.as_deref(), Some("or_3"));
    }

    #[test]
    fn one_journal_one_server() {
        let tmp = dir("lock");
        let p = tmp.path().join("j.jsonl");
        let (mut first, _) = Journal::open(&p).unwrap();
        let e = Journal::open(&p).unwrap_err();
        assert_eq!(e[0].code, "journal::locked");
        assert!(
            e[0].message.contains("in use by another `errand serve`"),
            "{}",
            e[0].message
        );
        // The refused second server wrote nothing: the first goes on, and after it the journal
        // opens again.
        first.append(&accepted(1)).unwrap();
        drop(first);
        let (_, r) = Journal::open(&p).unwrap();
        assert_eq!(r.pending.len(), 1);
        // Not a regular file.
        let e = Journal::open(tmp.path()).unwrap_err();
        assert!(
            e[0].message.contains("cannot use the journal") || e[0].code == "journal::not_a_file",
            "{}",
            e[0].message
        );
    }

    #[test]
    fn a_torn_last_line_is_dropped_and_a_bad_one_pointed_at() {
        let d_tmp = dir("torn");
        let d = d_tmp.path().to_path_buf();
        let p = d.join("j.jsonl");
        let whole = serde_json::to_string(&accepted(1)).unwrap();
        std::fs::write(&p, format!("{whole}\n{{\"event\":\"acc")).unwrap();
        let (mut j, r) = Journal::open(&p).unwrap();
        assert!(r.torn);
        assert_eq!(r.pending.len(), 1);
        j.append(&Entry::Done { id: 1 }).unwrap();
        drop(j);
        let (_, r) = Journal::open(&p).unwrap();
        assert!(!r.torn && r.pending.is_empty());

        let p = d.join("bad.jsonl");
        std::fs::write(
            &p,
            format!("{whole}\n{{\"event\":\"done\",\"id\":\"one\"}}\n{whole}\n"),
        )
        .unwrap();
        let e = Journal::open(&p).unwrap_err();
        assert_eq!(e.len(), 2, "{e:?}");
        assert_eq!(e[0].line_col().unwrap().0, 2);
        assert!(e[1].message.contains("accepted twice"));
        assert_eq!(e[1].line_col(), Some((3, 1)));
        std::fs::write(&p, "{\"event\":\"done\",\"id\":5}\n").unwrap();
        assert!(
            Journal::open(&p).unwrap_err()[0]
                .message
                .contains("before it was accepted")
        );
    }
}
