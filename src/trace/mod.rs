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

/// Where trace events go: a JSON-lines writer, memory, a live view's channel, or several.
///
/// The writer gets each event as one whole line, flushed at once, so `tail -f` follows a run
/// and a run killed mid-way leaves every event before it on disk.
pub struct Trace {
    out: Option<BufWriter<Box<dyn Write>>>,
    keep: bool,
    events: Vec<Event>,
    error: Option<io::Error>,
    tap: Option<std::sync::mpsc::Sender<Event>>,
}

impl Trace {
    /// A trace kept in memory only.
    pub fn memory() -> Self {
        Trace {
            out: None,
            keep: true,
            events: Vec::new(),
            error: None,
            tap: None,
        }
    }

    /// A trace that only hands its events to a channel (a live view).
    pub fn tapped(tap: std::sync::mpsc::Sender<Event>) -> Self {
        Trace {
            out: None,
            keep: false,
            events: Vec::new(),
            error: None,
            tap: Some(tap),
        }
    }

    /// A trace written as JSON lines to `w` (a file, usually).
    pub fn writer(w: Box<dyn Write>) -> Self {
        Trace {
            out: Some(BufWriter::new(w)),
            keep: false,
            events: Vec::new(),
            error: None,
            tap: None,
        }
    }

    /// Also sends each event to `tap` (a live view reading the run as it goes).
    pub fn with_tap(mut self, tap: std::sync::mpsc::Sender<Event>) -> Self {
        self.tap = Some(tap);
        self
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
                .and_then(|()| out.write_all(b"\n"))
                .and_then(|()| out.flush());
            if let Err(err) = r {
                self.error = Some(err);
            }
        }
        if let Some(tap) = &self.tap
            && tap.send(e.clone()).is_err()
        {
            // The view has gone (quit): the run goes on without it.
            self.tap = None;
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

/// What a trace says of its run: how it ended, and where its time went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Digest {
    /// The mission's name (from the `start` event; empty in traces without one).
    pub mission: String,
    /// `success`, `failure`, or `unfinished` (the trace ends before the run did).
    pub status: String,
    /// The node whose failure ended the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed_node: Option<String>,
    /// Why it failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// How it came to fail, first cause to last, when there was a chain.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub because: Option<String>,
    /// Mission time of the last event, seconds.
    pub sim_time_s: f64,
    /// Events in the trace.
    pub events: usize,
    /// Every node that ran, most running time first.
    pub nodes: Vec<NodeTime>,
}

/// How long one node ran.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeTime {
    /// Its path.
    pub path: String,
    /// Times it started.
    pub runs: usize,
    /// Mission seconds it was running, all runs together.
    pub running_s: f64,
    /// Times it failed.
    pub failures: usize,
}

/// The digest of a run's events.
pub fn digest(events: &[Event]) -> Digest {
    use std::collections::HashMap;
    let mut open: HashMap<&str, f64> = HashMap::new();
    let mut order: Vec<&str> = Vec::new();
    let mut times: HashMap<&str, NodeTime> = HashMap::new();
    let mut mission = String::new();
    let mut end: Option<&serde_json::Value> = None;
    let mut last_failure: Option<(&str, &str)> = None;
    let mut root_status: Option<&str> = None;
    let last_t = events.iter().map(|e| e.t).fold(0.0, f64::max);
    for e in events {
        match e.event.as_str() {
            "start" => {
                mission = e
                    .data
                    .as_ref()
                    .and_then(|d| d.get("mission"))
                    .and_then(|m| m.as_str())
                    .unwrap_or_default()
                    .to_string();
            }
            "end" => end = e.data.as_ref(),
            "status" | "halted" => {
                let path = e.path.as_str();
                let to = e.to.as_deref().unwrap_or("idle");
                let entry = times.entry(path).or_insert_with(|| {
                    order.push(path);
                    NodeTime {
                        path: path.to_string(),
                        runs: 0,
                        running_s: 0.0,
                        failures: 0,
                    }
                });
                if let Some(t0) = open.remove(path) {
                    entry.running_s += e.t - t0;
                }
                // A start: out of idle (an action may succeed or fail at once, never running).
                if e.from.as_deref() == Some("idle") && to != "idle" {
                    entry.runs += 1;
                }
                if to == "running" {
                    open.insert(path, e.t);
                }
                if to == "failure" {
                    entry.failures += 1;
                    if let Some(r) = &e.reason {
                        last_failure = Some((path, r));
                    }
                }
                if !path.contains('/') {
                    root_status = Some(to);
                }
            }
            _ => {}
        }
    }
    for (path, t0) in open {
        if let Some(n) = times.get_mut(path) {
            n.running_s += last_t - t0;
        }
    }
    let text = |k: &str| {
        end.and_then(|d| d.get(k))
            .and_then(|v| v.as_str())
            .map(str::to_string)
    };
    let (status, failed_node, reason) = match end {
        Some(_) => (
            text("status").unwrap_or_else(|| "failure".into()),
            text("failed_node"),
            text("reason"),
        ),
        // An older trace, or one cut short: what its statuses say.
        None => match root_status {
            Some("success") | Some("skipped") => ("success".into(), None, None),
            Some("failure") => (
                "failure".into(),
                last_failure.map(|f| f.0.to_string()),
                last_failure.map(|f| f.1.to_string()),
            ),
            _ => ("unfinished".into(), None, None),
        },
    };
    let mut nodes: Vec<NodeTime> = order
        .into_iter()
        .filter_map(|p| times.remove(p))
        .filter(|n| n.runs > 0)
        .collect();
    for n in &mut nodes {
        n.running_s = (n.running_s * 1e3).round() / 1e3;
    }
    // A parent before a child that ran as long; otherwise in the order they first ran.
    let depth = |n: &NodeTime| n.path.matches('/').count();
    nodes.sort_by(|a, b| {
        b.running_s
            .total_cmp(&a.running_s)
            .then_with(|| depth(a).cmp(&depth(b)))
    });
    Digest {
        mission,
        status,
        failed_node,
        reason,
        because: text("because"),
        sim_time_s: last_t,
        events: events.len(),
        nodes,
    }
}

pub mod mcap;
