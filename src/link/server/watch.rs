//! What a person watching `errand serve --live` sees of the server, and what they may change:
//! the pace of simulated missions ([`Pace`]: pause, one tick, speed) and a stream of events
//! ([`Watch`]): each mission's trace events, then the server's own `serve` events — every line
//! heard on the request port and every line said, each with the queue as it then stands.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use crate::trace::Event;

/// The pace of simulated missions, changed while they run (by a live view's keys).
#[derive(Debug)]
pub struct Pace {
    state: Mutex<PaceState>,
    changed: Condvar,
}

#[derive(Debug, Clone, Copy)]
struct PaceState {
    paused: bool,
    /// × real time; infinite: as fast as it goes.
    speed: f64,
    /// Ticks that may still run while paused (one per `s`).
    steps: u32,
    /// Bumped on every change, so a waiting mission starts its clock again from there.
    generation: u64,
    /// Mission time of the last tick run.
    t: f64,
}

/// Where a mission's clock was last set against the wall clock: (wall, mission time, the
/// pace's generation then).
#[derive(Debug, Clone, Copy)]
pub struct Anchor(Instant, f64, u64);

impl Anchor {
    /// A mission starting now at mission time 0.
    pub fn now() -> Self {
        Anchor(Instant::now(), 0.0, u64::MAX)
    }
}

impl Pace {
    /// Running at `speed` × real time (infinite: as fast as it goes).
    pub fn new(speed: f64) -> Self {
        Pace {
            state: Mutex::new(PaceState {
                paused: false,
                speed,
                steps: 0,
                generation: 0,
                t: 0.0,
            }),
            changed: Condvar::new(),
        }
    }

    fn change(&self, f: impl FnOnce(&mut PaceState)) {
        if let Ok(mut s) = self.state.lock() {
            f(&mut s);
            s.generation = s.generation.wrapping_add(1);
        }
        self.changed.notify_all();
    }

    /// Pauses, or resumes.
    pub fn toggle_pause(&self) {
        self.change(|s| s.paused = !s.paused);
    }

    /// Lets one more tick run, and pauses after it.
    pub fn step(&self) {
        self.change(|s| {
            s.paused = true;
            s.steps = s.steps.saturating_add(1);
        });
    }

    /// Sets the speed.
    pub fn set_speed(&self, speed: f64) {
        self.change(|s| s.speed = speed);
    }

    /// Paused, and the speed.
    pub fn get(&self) -> (bool, f64) {
        self.state
            .lock()
            .map_or((false, f64::INFINITY), |s| (s.paused, s.speed))
    }

    /// Mission time of the last tick run (0 until a mission's first tick).
    pub fn now(&self) -> f64 {
        self.state.lock().map_or(0.0, |s| s.t)
    }

    /// A new mission starts: its clock at 0.
    pub fn begin(&self) {
        if let Ok(mut s) = self.state.lock() {
            s.t = 0.0;
        }
    }

    /// Waits before the tick after mission time `t`: while paused (unless a step is left), and
    /// until the wall clock has caught up with `t` at the chosen speed. Returns at once when
    /// `stop` is set.
    pub fn wait(&self, anchor: &mut Anchor, t: f64, stop: &AtomicBool) {
        let Ok(mut s) = self.state.lock() else { return };
        s.t = t;
        loop {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            if s.generation != anchor.2 {
                *anchor = Anchor(Instant::now(), t, s.generation);
            }
            let slice = Duration::from_millis(50);
            let wait = if s.paused {
                if s.steps > 0 {
                    s.steps -= 1;
                    // The clock starts again from the stepped tick.
                    anchor.2 = u64::MAX;
                    return;
                }
                slice
            } else if !s.speed.is_finite() || s.speed <= 0.0 {
                return;
            } else {
                let due = anchor.0 + crate::bt::seconds((t - anchor.1) / s.speed);
                let left = due.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    return;
                }
                left.min(slice)
            };
            s = match self.changed.wait_timeout(s, wait) {
                Ok((g, _)) => g,
                Err(_) => return,
            };
        }
    }
}

/// What the server shows a person watching it.
pub struct Watch {
    /// Where the events go.
    pub events: Sender<Event>,
    /// Set by the watcher when it stops the server (with the server's stop flag), so the
    /// running mission says it was stopped from the view, not by a signal.
    pub quit: Arc<AtomicBool>,
    /// Set when the watcher has gone, so nothing more is sent.
    gone: AtomicBool,
}

impl Watch {
    /// Events to `events`; `quit` set by the watcher when it stops the server.
    pub fn new(events: Sender<Event>, quit: Arc<AtomicBool>) -> Self {
        Watch {
            events,
            quit,
            gone: AtomicBool::new(false),
        }
    }

    /// Sends one event, unless the watcher has gone.
    pub fn send(&self, e: Event) {
        if !self.gone.load(Ordering::Relaxed) && self.events.send(e).is_err() {
            self.gone.store(true, Ordering::Relaxed);
        }
    }
}

/// The queue as a `serve` event shows it.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Queue {
    /// Requests waiting.
    pub waiting: usize,
    /// The request running: `#id FETCH …`.
    pub running: Option<String>,
    /// Requests done.
    pub done: usize,
    /// Requests failed.
    pub failed: usize,
    /// Why waiting requests do not run.
    pub blocked: Option<String>,
}

/// A `serve` event: `line` heard (`<`) or said (`>`) on the request port, at `clock` (UTC,
/// `HH:MM:SS`).
pub fn line(dir: char, line: &str) -> Event {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
        % 86_400;
    let clock = format!("{:02}:{:02}:{:02}", secs / 3600, secs / 60 % 60, secs % 60);
    Event::data(
        Duration::ZERO,
        "serve",
        serde_json::json!({ "dir": dir.to_string(), "line": line, "clock": clock }),
    )
}

/// A `queue` event: the requests as they now stand.
pub fn queue(q: &Queue) -> Event {
    Event::data(Duration::ZERO, "queue", serde_json::json!(q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_paused_pace_lets_one_tick_through_per_step_and_a_stop_ends_any_wait() {
        let pace = Arc::new(Pace::new(f64::INFINITY));
        let stop = AtomicBool::new(false);
        let mut anchor = Anchor::now();
        let t0 = Instant::now();
        pace.wait(&mut anchor, 0.05, &stop);
        assert!(
            t0.elapsed() < Duration::from_millis(40),
            "as fast as it goes"
        );
        assert_eq!(pace.now(), 0.05, "the last tick's time");
        pace.toggle_pause();
        pace.step();
        let t0 = Instant::now();
        pace.wait(&mut anchor, 0.10, &stop);
        assert!(t0.elapsed() < Duration::from_millis(40), "the step runs");
        // Paused now: the next tick waits until resumed.
        let p = pace.clone();
        let resumer = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(200));
            p.toggle_pause();
        });
        let t0 = Instant::now();
        pace.wait(&mut anchor, 0.15, &stop);
        assert!(
            t0.elapsed() >= Duration::from_millis(150),
            "held while paused"
        );
        let _ = resumer.join();
        // At ×2, a second of mission time takes half a second.
        pace.set_speed(2.0);
        pace.wait(&mut anchor, 0.15, &stop);
        let t0 = Instant::now();
        pace.wait(&mut anchor, 1.15, &stop);
        let took = t0.elapsed();
        assert!(
            took >= Duration::from_millis(450) && took < Duration::from_secs(3),
            "{took:?}"
        );
        pace.toggle_pause();
        stop.store(true, Ordering::Relaxed);
        let t0 = Instant::now();
        pace.wait(&mut anchor, 2.0, &stop);
        assert!(
            t0.elapsed() < Duration::from_millis(40),
            "a stop ends the wait"
        );
    }
}
