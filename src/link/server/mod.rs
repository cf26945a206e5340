//! `errand serve`: requests from the ward over a serial line, queued, journaled, run one after
//! another as missions on one robot.
//!
//! Two threads. The *port* thread owns the request port: it answers each line at once (a
//! request is journaled before its `OK`), writes what the missions report, and when the port
//! vanishes (a pulled cable) it keeps the answers and reopens the port until it is back. The
//! *worker* thread takes requests off the queue and runs the mission for each, with the request's
//! parameters, on the same robot — the simulator (kept from one request to the next, as a real
//! robot is) or a controller over its link (reconnected when the link was lost).

mod port;
mod watch;
mod worker;

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use super::journal::{Accepted, Entry, Journal};
use super::request::{self, Request};
use crate::bt::Tree;
use crate::line::{Got, Lines, Port, open_serial, with_checksum};
use crate::robot::Robot;
use crate::robot::remote::{Link, RemoteConfig};
use crate::session::{RunConfig, RunEnd};
use crate::sim::Scenario;
use crate::world::Ward;
use port::{port_loop, send};
pub use watch::{Anchor, Pace, Queue, Watch};
use worker::work;

/// How the worker gets its robot, whenever it has none: the robot, and where it starts when
/// it knows (the simulator does; a real robot stands where it was left). `session::sim_robot`
/// and `session::remote_robot` make both kinds; the command line chooses.
pub trait RobotFactory<R>:
    FnMut() -> Result<(R, Option<[f64; 3]>), String> + Send + 'static
{
}
impl<R, F: FnMut() -> Result<(R, Option<[f64; 3]>), String> + Send + 'static> RobotFactory<R>
    for F
{
}

/// The simulator as `serve`'s robot: started afresh with every server (it knows where it starts).
pub fn sim_factory(
    ward: Arc<Ward>,
    scenario: Scenario,
    seed: u64,
) -> impl RobotFactory<crate::sim::SimRobot> {
    move || {
        crate::session::sim_robot(&ward, scenario.clone(), seed)
            .map(|(r, start)| (r, Some(start)))
            .map_err(|d| said(&d, "the simulator cannot start", false))
    }
}

/// A controller over `link` as `serve`'s robot: connected again whenever the link was lost.
pub fn link_factory(
    ward: Arc<Ward>,
    link: Link,
) -> impl RobotFactory<crate::robot::remote::Remote> {
    move || {
        crate::session::remote_robot(&ward, &link, RemoteConfig::default())
            .map(|r| (r, None))
            .map_err(|e| e.to_string())
    }
}

/// How to serve.
pub struct ServeConfig {
    /// The request port's device path.
    pub port: String,
    /// Its baud rate.
    pub baud: u32,
    /// The mission file each request runs, with parameters `item`, `from`, `to` (already checked
    /// to load: each thread loads its own copy, as Rhai's values stay on their thread).
    pub mission: std::path::PathBuf,
    /// The ward.
    pub ward: Arc<Ward>,
    /// The simulator's seed, for the runs' summaries (a real robot's runs have none: 0).
    pub seed: u64,
    /// Control period.
    pub period: Duration,
    /// A mission that runs longer fails.
    pub max_time: Duration,
    /// The pace of missions: × real time (infinite: as fast as they go), paused, one tick at a
    /// time. A robot that keeps real time runs in real time whatever it says.
    pub pace: Arc<Pace>,
    /// A person watching (`serve --live`): each mission's trace events, the lines heard and
    /// said on the request port, the queue.
    pub watch: Option<Watch>,
    /// The most requests that may wait; more are answered `ERR` (the queue is full).
    pub max_queue: usize,
}

/// One line to send, checksummed or not.
struct Out {
    text: String,
    checked: bool,
}

struct Job {
    req: Accepted,
    checked: bool,
}

struct Running {
    job: Job,
    node: String,
    t: f64,
    cancel: Arc<AtomicBool>,
}

struct State {
    queue: VecDeque<Job>,
    running: Option<Running>,
    finished: std::collections::BTreeMap<u64, Option<String>>,
    journal: Journal,
    next_id: u64,
    closing: bool,
    /// Why the server had to stop (the journal could not be written): `serve` then fails.
    failure: Option<String>,
    /// A technician's word about the robot, for the worker to act on.
    fix: Option<Fix>,
    /// Why waiting requests do not run (the robot's position unknown, an instrument held).
    blocked: Option<String>,
}

/// What a technician tells the server about the robot between missions.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fix {
    /// It stands at its dock.
    Homed,
    /// It stands here.
    Pose([f64; 3]),
    /// Let go of what the gripper holds, here.
    Release,
}

struct Shared {
    state: Mutex<State>,
    wake: Condvar,
    out: Mutex<Sender<Out>>,
}

impl Shared {
    fn say(&self, text: String, checked: bool) {
        if let Ok(tx) = self.out.lock() {
            let _ = tx.send(Out { text, checked });
        }
    }

    /// Appends to the journal; a journal that cannot be written stops the server (nothing may
    /// be accepted that is not on disk).
    fn journal(st: &mut State, e: &Entry) -> Result<(), String> {
        let why = match st.journal.append(e) {
            Ok(()) => return Ok(()),
            Err(err) => format!(
                "cannot write the journal {}: {err}",
                st.journal.path().display()
            ),
        };
        st.failure.get_or_insert_with(|| why.clone());
        Err(why)
    }
}

fn unix_ms() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64)
}

/// The mission for a request: the template with the request's parameters, checked against the
/// ward. `Err`: why not, in one line.
pub fn mission_for(template: &Tree, ward: &Ward, req: &Accepted) -> Result<Tree, String> {
    use crate::world::LocationKind as K;
    // Instruments come from a tray and go to a bin or a table.
    for (word, name, kinds) in [
        ("FROM", &req.from, &[K::Source][..]),
        ("TO", &req.to, &[K::Destination, K::Staging][..]),
    ] {
        let Some(name) = name else { continue };
        let Some(loc) = ward.location(name) else {
            continue;
        };
        if !kinds.contains(&loc.kind) {
            let fit: Vec<&str> = ward
                .locations
                .iter()
                .filter(|l| kinds.contains(&l.kind))
                .map(|l| l.name.as_str())
                .collect();
            return Err(format!(
                "{word} {name}: {name} is a {}, not a {} ({}: {})",
                loc.kind.name(),
                kinds
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(" or "),
                if word == "FROM" {
                    "sources"
                } else {
                    "destinations"
                },
                fit.join(", ")
            ));
        }
    }
    let mut params = vec![("item".to_string(), req.item.clone())];
    if let Some(f) = &req.from {
        params.push(("from".into(), f.clone()));
    }
    if let Some(t) = &req.to {
        params.push(("to".into(), t.clone()));
    }
    crate::mission::prepare(template, ward, &params)
        .map_err(|d| said(&d, "the mission cannot run", true))
}

/// Several diagnostics said on one line: each problem (with its help when `help`), at most
/// three, then how many more; `fallback` when there are none.
pub(super) fn said(ds: &[crate::diag::Diagnostic], fallback: &str, help: bool) -> String {
    const SHOWN: usize = 3;
    let mut parts: Vec<String> = ds
        .iter()
        .take(SHOWN)
        .map(|d| match (&d.help, help) {
            (Some(h), true) => format!("{}: {h}", d.message),
            _ => d.message.clone(),
        })
        .collect();
    if ds.len() > SHOWN {
        parts.push(format!("and {} more", ds.len() - SHOWN));
    }
    if parts.is_empty() {
        fallback.to_string()
    } else {
        parts.join("; ")
    }
}

/// Loads the mission file for this thread.
fn load_mission(cfg: &ServeConfig) -> Result<Tree, String> {
    let specs = crate::actions::declared::<()>().specs();
    crate::mission::load_in(&cfg.mission, &specs, &cfg.ward).map_err(|d| {
        let lines: Vec<String> = d.iter().map(crate::diag::Diagnostic::one_line).collect();
        match lines.as_slice() {
            [] => "the mission does not load".into(),
            [one] => one.clone(),
            [first, rest @ ..] => format!("{first} (and {} more problems)", rest.len()),
        }
    })
}

/// Why `serve` could not start, or had to stop.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// It ran, then had to stop (what was accepted stays in the journal).
    #[error("stopped: {0}; the requests accepted are in the journal and run at the next start")]
    Stopped(String),
    /// The mission each request runs does not load.
    #[error("{0}")]
    Mission(String),
    /// The journal cannot be written.
    #[error("{0}")]
    Journal(String),
    /// The request port does not open.
    #[error(transparent)]
    Port(#[from] crate::line::OpenError),
    /// The mission thread could not be started.
    #[error("cannot start the mission thread: {0}")]
    Thread(std::io::Error),
    /// A thread panicked holding the queue.
    #[error("state poisoned")]
    Poisoned,
}

/// Serves until `stop` is set. `Err`: the journal or the port could not be used at the start.
pub fn serve<R: crate::robot::Robot + 'static>(
    cfg: ServeConfig,
    journal: Journal,
    replay: super::journal::Replay,
    stop: Arc<AtomicBool>,
    robots: impl RobotFactory<R>,
) -> Result<(), ServeError> {
    let mission = load_mission(&cfg).map_err(ServeError::Mission)?;
    let replay_standing = (replay.first_start, replay.standing.clone());
    let (tx, rx) = channel();
    let shared = Arc::new(Shared {
        state: Mutex::new(State {
            queue: VecDeque::new(),
            running: None,
            finished: replay.finished.clone(),
            journal,
            next_id: replay.next_id.max(1),
            closing: false,
            failure: None,
            fix: None,
            blocked: None,
        }),
        wake: Condvar::new(),
        out: Mutex::new(tx),
    });
    // What the journal left: interrupted missions fail explicitly, waiting ones run.
    {
        let mut st = shared.state.lock().map_err(|_| ServeError::Poisoned)?;
        for (req, started) in replay.pending {
            if started {
                let reason = "interrupted: errand serve stopped while this mission ran; check where the robot is and what its gripper holds".to_string();
                Shared::journal(
                    &mut st,
                    &Entry::Failed {
                        id: req.id,
                        reason: reason.clone(),
                    },
                )
                .map_err(ServeError::Journal)?;
                st.finished.insert(req.id, Some(reason.clone()));
                shared.say(format!("FAILED {} {reason}", req.id), false);
            } else {
                shared.say(
                    format!("PROGRESS {} resumed from the journal", req.id),
                    false,
                );
                st.queue.push_back(Job {
                    req,
                    checked: false,
                });
            }
        }
    }
    let port = open_serial(&cfg.port, cfg.baud)?;
    let cfg = Arc::new(cfg);
    let worker = {
        let (shared, cfg, stop) = (shared.clone(), cfg.clone(), stop.clone());
        std::thread::Builder::new()
            .name("errand-missions".into())
            .spawn(move || {
                let standing = worker::Standing::at_start(&replay_standing);
                work(&shared, &cfg, &stop, standing, robots)
            })
            .map_err(ServeError::Thread)?
    };
    let (mut lines, mut unsent) = port_loop(&shared, &cfg, &mission, port, &rx, &stop);
    // Stopping: the running mission is halted (the worker sees `stop`), then whatever it and
    // the port had left to say is said, if the port is there.
    if let Ok(mut st) = shared.state.lock() {
        st.closing = true;
    }
    shared.wake.notify_all();
    let _ = worker.join();
    let said = unsent.len();
    unsent.extend(rx.try_iter());
    port::tell(&cfg, unsent.range(said..));
    if let Some(w) = &cfg.watch {
        port::show_queue(&shared, w, &mut None);
    }
    if let Some(l) = lines.as_mut() {
        for o in unsent.drain(..) {
            if send(l, &o).is_err() {
                break;
            }
        }
    }
    match shared.state.lock().map(|mut st| st.failure.take()) {
        Ok(None) => Ok(()),
        Ok(Some(why)) => Err(ServeError::Stopped(why)),
        Err(_) => Err(ServeError::Poisoned),
    }
}

#[cfg(test)]
mod tests {
    use super::said;
    use crate::diag::Diagnostic;

    #[test]
    fn every_problem_reaches_the_line_not_only_the_first() {
        let d = |m: &str| Diagnostic::new("t", m.to_string()).with_help("fix it");
        assert_eq!(said(&[], "nothing", true), "nothing");
        assert_eq!(said(&[d("a")], "", false), "a");
        assert_eq!(said(&[d("a"), d("b")], "", true), "a: fix it; b: fix it");
        let five: Vec<Diagnostic> = ["a", "b", "c", "d", "e"].map(d).into();
        assert_eq!(said(&five, "", false), "a; b; c; and 2 more");
    }
}
