//! The trace: one JSON line per status change or event, with the time and the node's path.
//!
//! It is what a dry run leaves behind to read, replay and draw. Times are the executor's clock
//! (simulated seconds in a dry run), so the same mission with the same seed writes the same trace,
//! byte for byte.

use std::io::{self, BufWriter, Write};
use std::time::Duration;

use serde::{Deserialize, Serialize};

/// One line of the trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Time in seconds since the run started.
    pub t: f64,
    /// `status`, `halted`, `log`, `print` or `action`.
    pub event: String,
    /// The node's path in the tree.
    pub path: String,
    /// The status before (status events).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<String>,
    /// The status after (status events).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<String>,
    /// Why a node failed (status events to `failure`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// What was written (log, print, action events).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub text: Option<String>,
    /// Measurements (pose samples, planned paths, obstacles seen).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub data: Option<serde_json::Value>,
}

fn secs(t: Duration) -> f64 {
    // Microsecond resolution keeps lines short and stable across platforms.
    (t.as_secs_f64() * 1e6).round() / 1e6
}

impl Event {
    /// A node changed status.
    pub fn status(t: Duration, path: &str, from: &str, to: &str, reason: Option<String>) -> Self {
        Event {
            t: secs(t),
            event: "status".into(),
            path: path.into(),
            from: Some(from.into()),
            to: Some(to.into()),
            reason,
            text: None,
            data: None,
        }
    }

    /// A running node was halted by its parent.
    pub fn halted(t: Duration, path: &str) -> Self {
        Event {
            t: secs(t),
            event: "halted".into(),
            path: path.into(),
            from: Some("running".into()),
            to: Some("idle".into()),
            reason: None,
            text: None,
            data: None,
        }
    }

    /// A node wrote something (`log`, `print`, `action`).
    pub fn note(t: Duration, path: &str, kind: &str, text: String) -> Self {
        Event {
            t: secs(t),
            event: kind.into(),
            path: path.into(),
            from: None,
            to: None,
            reason: None,
            text: Some(text),
            data: None,
        }
    }

    /// A measurement (`pose`, `plan`, `hit`), not tied to a node.
    pub fn data(t: Duration, kind: &str, data: serde_json::Value) -> Self {
        Event {
            t: secs(t),
            event: kind.into(),
            path: String::new(),
            from: None,
            to: None,
            reason: None,
            text: None,
            data: Some(data),
        }
    }
}

/// Where trace events go: a JSON-lines writer, memory, or both.
pub struct Trace {
    out: Option<BufWriter<Box<dyn Write>>>,
    keep: bool,
    events: Vec<Event>,
    error: Option<io::Error>,
}

impl Trace {
    /// A trace kept in memory only.
    pub fn memory() -> Self {
        Trace {
            out: None,
            keep: true,
            events: Vec::new(),
            error: None,
        }
    }

    /// A trace written as JSON lines to `w` (a file, usually).
    pub fn writer(w: Box<dyn Write>) -> Self {
        Trace {
            out: Some(BufWriter::new(w)),
            keep: false,
            events: Vec::new(),
            error: None,
        }
    }

    /// Also keeps events in memory (for a picture or a summary at the end).
    pub fn keeping(mut self) -> Self {
        self.keep = true;
        self
    }

    /// Records one event.
    pub fn record(&mut self, e: Event) {
        if let Some(out) = &mut self.out
            && self.error.is_none()
        {
            let r = serde_json::to_writer(&mut *out, &e)
                .map_err(io::Error::other)
                .and_then(|()| out.write_all(b"\n"));
            if let Err(err) = r {
                self.error = Some(err);
            }
        }
        if self.keep {
            self.events.push(e);
        }
    }

    /// The events kept in memory.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Flushes the writer; reports the first write error, if any happened.
    pub fn finish(&mut self) -> io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        if let Some(out) = &mut self.out {
            out.flush()?;
        }
        Ok(())
    }
}

/// Reads a trace written by [`Trace::writer`]; a bad line is an error with its line number.
pub fn read(text: &str) -> Result<Vec<Event>, (usize, String)> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| serde_json::from_str(l).map_err(|e| (i + 1, e.to_string())))
        .collect()
}
