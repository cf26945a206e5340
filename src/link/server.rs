//! `errand serve`: requests from the ward over a serial line, queued, journaled, run one after
//! another as missions on one robot.
//!
//! Two threads. The *port* thread owns the request port: it answers each line at once (a
//! request is journaled before its `OK`), writes what the missions report, and when the port
//! vanishes (a pulled cable) it keeps the answers and reopens the port until it is back. The
//! *worker* thread takes requests off the queue and runs the mission for each, with the request's
//! parameters, on the same robot — the simulator (kept from one request to the next, as a real
//! robot is) or a controller over its link (reconnected when the link was lost).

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
use crate::robot::remote::{Link, Remote, RemoteConfig};
use crate::session::{RunConfig, RunEnd};
use crate::sim::Scenario;
use crate::world::Ward;

/// Which robot the missions run on.
#[derive(Debug, Clone)]
pub enum RobotChoice {
    /// The simulator, with this scenario and seed.
    Sim(Box<Scenario>, u64),
    /// A controller over its link.
    Link(Link),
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
    /// The robot.
    pub robot: RobotChoice,
    /// Control period.
    pub period: Duration,
    /// A mission that runs longer fails.
    pub max_time: Duration,
    /// Pace simulated missions at this many times real time (`None`: as fast as they go). A
    /// robot that keeps real time is always run in real time.
    pub speed: Option<f64>,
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
        st.journal.append(e).map_err(|err| {
            format!(
                "cannot write the journal {}: {err}",
                st.journal.path().display()
            )
        })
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
    crate::mission::prepare(template, ward, &params).map_err(|d| match d.first() {
        Some(d) => match &d.help {
            Some(h) => format!("{}: {h}", d.message),
            None => d.message.clone(),
        },
        None => "the mission cannot run".into(),
    })
}

/// Loads the mission file for this thread.
fn load_mission(cfg: &ServeConfig) -> Result<Tree, String> {
    let specs = crate::actions::declared::<()>().specs();
    crate::mission::load_in(&cfg.mission, &specs, &cfg.ward).map_err(|d| {
        d.first()
            .map_or("the mission does not load".into(), |d| d.one_line())
    })
}

/// Serves until `stop` is set. `Err`: the journal or the port could not be used at the start.
pub fn serve(
    cfg: ServeConfig,
    journal: Journal,
    replay: super::journal::Replay,
    stop: Arc<AtomicBool>,
) -> Result<(), String> {
    let mission = load_mission(&cfg)?;
    let (tx, rx) = channel();
    let shared = Arc::new(Shared {
        state: Mutex::new(State {
            queue: VecDeque::new(),
            running: None,
            finished: replay.finished.clone(),
            journal,
            next_id: replay.next_id.max(1),
            closing: false,
        }),
        wake: Condvar::new(),
        out: Mutex::new(tx),
    });
    // What the journal left: interrupted missions fail explicitly, waiting ones run.
    {
        let mut st = shared.state.lock().map_err(|_| "state poisoned")?;
        for (req, started) in replay.pending {
            if started {
                let reason = "interrupted: errand serve stopped while this mission ran; check where the robot is and what its gripper holds".to_string();
                Shared::journal(
                    &mut st,
                    &Entry::Failed {
                        id: req.id,
                        reason: reason.clone(),
                    },
                )?;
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
            .spawn(move || match &cfg.robot {
                RobotChoice::Sim(scenario, seed) => {
                    let (scenario, seed) = ((**scenario).clone(), *seed);
                    let ward = cfg.ward.clone();
                    work(&shared, &cfg, &stop, move || {
                        crate::session::sim_robot(&ward, scenario.clone(), seed)
                            .map(|(r, _)| r)
                            .map_err(|d| d.first().map_or(String::new(), |d| d.message.clone()))
                    })
                }
                RobotChoice::Link(link) => {
                    let link = link.clone();
                    work(&shared, &cfg, &stop, move || {
                        Remote::connect(&link, RemoteConfig::default())
                    })
                }
            })
            .map_err(|e| format!("cannot start the mission thread: {e}"))?
    };
    let (mut lines, mut unsent) = port_loop(&shared, &cfg, &mission, port, &rx, &stop);
    // Stopping: the running mission is halted (the worker sees `stop`), then whatever it and
    // the port had left to say is said, if the port is there.
    if let Ok(mut st) = shared.state.lock() {
        st.closing = true;
    }
    shared.wake.notify_all();
    let _ = worker.join();
    unsent.extend(rx.try_iter());
    if let Some(l) = lines.as_mut() {
        for o in unsent.drain(..) {
            if send(l, &o).is_err() {
                break;
            }
        }
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn port_loop(
    shared: &Shared,
    cfg: &ServeConfig,
    mission: &Tree,
    port: serialport::TTYPort,
    rx: &Receiver<Out>,
    stop: &AtomicBool,
) -> (Option<Lines<serialport::TTYPort>>, VecDeque<Out>) {
    let mut lines = Some(Lines::new(port));
    let mut unsent: VecDeque<Out> = VecDeque::new();
    let mut retry_at = Instant::now();
    loop {
        if stop.load(Ordering::Relaxed) {
            return (lines, unsent);
        }
        unsent.extend(rx.try_iter());
        let Some(l) = lines.as_mut() else {
            // The port is gone: try it again now and then, keeping what is to be said.
            if Instant::now() >= retry_at {
                retry_at = Instant::now() + Duration::from_millis(250);
                if let Ok(p) = open_serial(&cfg.port, cfg.baud) {
                    log::info!("{} is back", cfg.port);
                    lines = Some(Lines::new(p));
                    continue;
                }
            }
            std::thread::sleep(Duration::from_millis(50));
            continue;
        };
        while let Some(o) = unsent.front() {
            if send(l, o).is_err() {
                break;
            }
            unsent.pop_front();
        }
        if !unsent.is_empty() {
            log::warn!("cannot write to {}; waiting for it to return", cfg.port);
            lines = None;
            continue;
        }
        match l.next_line(Instant::now() + Duration::from_millis(40)) {
            Got::Line(bytes) => match answer(shared, cfg, mission, &bytes) {
                Ok(v) => unsent.extend(v),
                Err(why) => {
                    // The journal cannot be written: accept nothing more.
                    log::error!("{why}");
                    unsent.push_back(Out {
                        text: format!("ERR {why}; the server stops"),
                        checked: false,
                    });
                    stop.store(true, Ordering::Relaxed);
                }
            },
            Got::TooLong => unsent.push_back(Out {
                text: format!(
                    "ERR line too long (at most {} characters)",
                    crate::line::MAX_LINE
                ),
                checked: false,
            }),
            Got::Timeout => {}
            Got::Closed(why) => {
                log::warn!("{} is gone ({why}); waiting for it to return", cfg.port);
                lines = None;
            }
        }
    }
}

fn send<P: Port>(l: &mut Lines<P>, o: &Out) -> std::io::Result<()> {
    if o.checked {
        l.send(&with_checksum(&o.text))
    } else {
        l.send(&o.text)
    }
}

/// The answer to one line; `Err` only when the journal cannot be written.
fn answer(
    shared: &Shared,
    cfg: &ServeConfig,
    mission: &Tree,
    bytes: &[u8],
) -> Result<Vec<Out>, String> {
    let parsed = match request::parse(bytes) {
        Ok(Some(p)) => p,
        Ok(None) => return Ok(Vec::new()),
        Err(why) => {
            // A line with a checksum gets its error checksummed; a garbled one cannot tell.
            let checked = bytes.contains(&b'*') && why != "checksum";
            return Ok(vec![Out {
                text: format!("ERR {why}"),
                checked,
            }]);
        }
    };
    let checked = parsed.checked;
    let out = |text: String| Out { text, checked };
    let mut st = shared.state.lock().map_err(|_| "state poisoned")?;
    Ok(match parsed.request {
        Request::Help => {
            let mut v: Vec<Out> = request::help().into_iter().map(out).collect();
            v.push(out("OK".into()));
            v
        }
        Request::Status => {
            let mut v = Vec::new();
            if let Some(r) = &st.running {
                v.push(out(format!(
                    "STATUS {} running {} at {} ({:.1} s)",
                    r.job.req.id,
                    describe(&r.job.req),
                    if r.node.is_empty() { "start" } else { &r.node },
                    r.t
                )));
            }
            for (i, j) in st.queue.iter().enumerate() {
                v.push(out(format!(
                    "STATUS {} queued {} ({} ahead)",
                    j.req.id,
                    describe(&j.req),
                    i + usize::from(st.running.is_some())
                )));
            }
            if v.is_empty() {
                v.push(out("STATUS idle".into()));
            }
            v.push(out("OK".into()));
            v
        }
        Request::Cancel(id) => {
            if let Some(r) = st.running.as_ref().filter(|r| r.job.req.id == id) {
                r.cancel.store(true, Ordering::Relaxed);
                vec![out(format!("OK {id}"))]
            } else if let Some(i) = st.queue.iter().position(|j| j.req.id == id) {
                let reason = "cancelled before it started".to_string();
                Shared::journal(
                    &mut st,
                    &Entry::Failed {
                        id,
                        reason: reason.clone(),
                    },
                )?;
                let job = st.queue.remove(i).map_or(checked, |j| j.checked);
                st.finished.insert(id, Some(reason.clone()));
                vec![
                    out(format!("OK {id}")),
                    Out {
                        text: format!("FAILED {id} {reason}"),
                        checked: job,
                    },
                ]
            } else if let Some(f) = st.finished.get(&id) {
                vec![out(format!(
                    "ERR request {id} already finished ({})",
                    match f {
                        None => "done".to_string(),
                        Some(why) => format!("failed: {why}"),
                    }
                ))]
            } else {
                let mut ids: Vec<String> = st.queue.iter().map(|j| j.req.id.to_string()).collect();
                if let Some(r) = &st.running {
                    ids.insert(0, r.job.req.id.to_string());
                }
                vec![out(if ids.is_empty() {
                    format!("ERR no request {id}: nothing is running or waiting")
                } else {
                    format!(
                        "ERR no request {id} (running or waiting: {})",
                        ids.join(", ")
                    )
                })]
            }
        }
        Request::Fetch { item, from, to } => {
            if st.closing {
                return Ok(vec![out("ERR the server is stopping".into())]);
            }
            let req = Accepted {
                id: st.next_id,
                item,
                from,
                to,
            };
            if let Err(why) = mission_for(mission, &cfg.ward, &req) {
                return Ok(vec![out(format!("ERR {why}"))]);
            }
            // On disk before the requester hears OK.
            Shared::journal(
                &mut st,
                &Entry::Accepted {
                    id: req.id,
                    item: req.item.clone(),
                    from: req.from.clone(),
                    to: req.to.clone(),
                    at_ms: unix_ms(),
                },
            )?;
            st.next_id += 1;
            let id = req.id;
            let ahead = st.queue.len() + usize::from(st.running.is_some());
            st.queue.push_back(Job { req, checked });
            shared.wake.notify_all();
            let mut v = vec![out(format!("OK {id}"))];
            if ahead > 0 {
                v.push(out(format!("PROGRESS {id} queued, {ahead} ahead")));
            }
            v
        }
    })
}

fn describe(r: &Accepted) -> String {
    let mut s = r.item.clone();
    if let Some(f) = &r.from {
        s += &format!(" FROM {f}");
    }
    if let Some(t) = &r.to {
        s += &format!(" TO {t}");
    }
    s
}

/// The worker: runs queued requests one after another on one robot.
fn work<R: Robot + 'static>(
    shared: &Shared,
    cfg: &ServeConfig,
    stop: &AtomicBool,
    mut connect: impl FnMut() -> Result<R, String>,
) {
    let template = match load_mission(cfg) {
        Ok(t) => t,
        Err(why) => {
            shared.say(format!("ERR {why}"), false);
            stop.store(true, Ordering::Relaxed);
            return;
        }
    };
    let mut robot: Option<R> = None;
    let mut pose: Option<[f64; 3]> = None;
    loop {
        // The next job, journaled as started.
        let (job, cancel) = {
            let Ok(mut st) = shared.state.lock() else {
                return;
            };
            loop {
                if st.closing || stop.load(Ordering::Relaxed) {
                    return;
                }
                if !st.queue.is_empty() {
                    break;
                }
                st = match shared.wake.wait_timeout(st, Duration::from_millis(200)) {
                    Ok((g, _)) => g,
                    Err(_) => return,
                };
            }
            let Some(job) = st.queue.pop_front() else {
                continue;
            };
            if let Err(why) = Shared::journal(&mut st, &Entry::Started { id: job.req.id }) {
                // Not on disk: do not run it; it stays accepted and waiting for the next start.
                shared.say(format!("ERR {why}"), job.checked);
                st.closing = true;
                stop.store(true, Ordering::Relaxed);
                return;
            }
            let cancel = Arc::new(AtomicBool::new(false));
            st.running = Some(Running {
                job: Job {
                    req: job.req.clone(),
                    checked: job.checked,
                },
                node: String::new(),
                t: 0.0,
                cancel: cancel.clone(),
            });
            (job, cancel)
        };
        let id = job.req.id;
        let checked = job.checked;
        shared.say(
            format!("PROGRESS {id} started: {}", describe(&job.req)),
            checked,
        );
        let outcome = run_one(
            shared,
            cfg,
            &template,
            &job,
            cancel,
            stop,
            &mut robot,
            &mut pose,
            &mut connect,
        );
        let Ok(mut st) = shared.state.lock() else {
            return;
        };
        st.running = None;
        let interrupted = stop.load(Ordering::Relaxed) && outcome.is_err();
        let (entry, line) = match outcome {
            Ok(()) => (Entry::Done { id }, format!("DONE {id}")),
            Err(reason) => {
                let reason = if interrupted {
                    format!("interrupted: errand serve was stopped ({reason})")
                } else {
                    reason
                };
                (
                    Entry::Failed {
                        id,
                        reason: reason.clone(),
                    },
                    format!("FAILED {id} {reason}"),
                )
            }
        };
        if let Err(why) = Shared::journal(&mut st, &entry) {
            shared.say(format!("ERR {why}"), checked);
        }
        st.finished.insert(
            id,
            match &entry {
                Entry::Failed { reason, .. } => Some(reason.clone()),
                _ => None,
            },
        );
        shared.say(line, checked);
    }
}

#[allow(clippy::too_many_arguments)]
fn run_one<R: Robot + 'static>(
    shared: &Shared,
    cfg: &ServeConfig,
    template: &Tree,
    job: &Job,
    cancel: Arc<AtomicBool>,
    stop: &AtomicBool,
    robot: &mut Option<R>,
    pose: &mut Option<[f64; 3]>,
    connect: &mut impl FnMut() -> Result<R, String>,
) -> Result<(), String> {
    let tree = mission_for(template, &cfg.ward, &job.req)?;
    let r = match robot.take() {
        Some(r) => r,
        None => connect().map_err(|e| format!("cannot reach the robot: {e}"))?,
    };
    let start = match *pose {
        Some(p) => p,
        None => cfg
            .ward
            .location(&cfg.ward.dock)
            .map(|l| l.pose)
            .ok_or("the ward has no dock to start from")?,
    };
    let id = job.req.id;
    let checked = job.checked;
    let mut last_leaf = String::new();
    let mut last_status = Instant::now();
    let interrupt = Arc::new(AtomicBool::new(false));
    let run_cfg = RunConfig {
        seed: match &cfg.robot {
            RobotChoice::Sim(_, s) => *s,
            RobotChoice::Link(_) => 0,
        },
        period: cfg.period,
        max_time: cfg.max_time,
        interrupt: Some(interrupt.clone()),
        cancel: Some(cancel),
        ..RunConfig::default()
    };
    let wall = Instant::now();
    let end: RunEnd<R> =
        crate::session::run_robot(&tree, cfg.ward.clone(), r, start, run_cfg, |p| {
            if stop.load(Ordering::Relaxed) {
                interrupt.store(true, Ordering::Relaxed);
            }
            if let Some(speed) = cfg.speed
                && let Some(wait) = (wall + Duration::from_secs_f64(p.t / speed))
                    .checked_duration_since(Instant::now())
            {
                std::thread::sleep(wait);
            }
            for (_, note) in &p.notes {
                shared.say(
                    format!("PROGRESS {id} {}", crate::line::printable(note, ' ')),
                    checked,
                );
            }
            let leaf = p
                .node
                .rsplit('/')
                .next()
                .unwrap_or("")
                .split('[')
                .next()
                .unwrap_or("")
                .to_string();
            if !leaf.is_empty() && leaf != last_leaf {
                shared.say(format!("PROGRESS {id} {leaf} ({:.1} s)", p.t), checked);
                last_leaf = leaf;
            }
            if last_status.elapsed() > Duration::from_millis(100)
                && let Ok(mut st) = shared.state.lock()
                && let Some(run) = st.running.as_mut()
            {
                run.node = p.node.clone();
                run.t = p.t;
                last_status = Instant::now();
            }
        })
        .map_err(|d| {
            d.first()
                .map_or("the mission cannot run".into(), |d| d.message.clone())
        })?;
    // A robot whose link was lost is let go; the next request connects again, and assumes
    // the robot was brought back to the dock (where it is after a fault is anybody's guess).
    if end.robot.lost().is_none() {
        *pose = Some(end.pose);
        *robot = Some(end.robot);
    } else {
        *pose = None;
    }
    if end.summary.ok() {
        Ok(())
    } else {
        Err(end.summary.failure.map_or("failed".into(), |f| {
            crate::line::printable(&format!("{}: {}", f.path, f.reason), ' ')
        }))
    }
}
