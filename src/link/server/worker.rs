//! The worker side of `errand serve`: requests taken off the queue and run, one after another,
//! as missions on one robot, their progress and outcome journaled and reported.

use super::port::describe;
use super::*;
use crate::link::journal::Standing as JournalStanding;

/// Journals where the robot stands (and what it holds) when errand knows, so a restart can tell
/// whether it has moved since; remembers it for a reconnection.
fn record<R: Robot>(shared: &Shared, standing: &mut Standing<R>) {
    let (Some(r), Some(pose)) = (&standing.robot, standing.pose) else {
        return;
    };
    let (l, rr) = r.encoders();
    let held = standing.held.as_ref().map(|h| h.instance.clone());
    standing.mark = Some(JournalStanding {
        pose,
        enc: [l, rr],
        held: held.clone(),
    });
    if let Ok(mut st) = shared.state.lock() {
        let entry = Entry::Robot {
            pose,
            enc: [l, rr],
            held,
        };
        if let Err(why) = Shared::journal(&mut st, &entry) {
            shared.say(format!("ERR {why}"), false);
        }
    }
}

/// How often an idle server shows a connected robot it is still there.
const KEEP_ALIVE: Duration = Duration::from_secs(2);

/// What the worker knows of the robot between missions.
pub(super) struct Standing<R> {
    robot: Option<R>,
    /// Where it stands, by errand's account; `None`: unknown (requests wait).
    pose: Option<[f64; 3]>,
    /// What the gripper holds (the magnet on).
    held: Option<crate::grip::Held>,
    /// The first connection of a server on a new journal: the robot stands at its dock.
    first_start: bool,
    /// Where it stood when it was last seen, with the encoder counts then.
    mark: Option<JournalStanding>,
    /// Why the position is unknown, for the technician.
    unknown_why: String,
    /// What the gripper's load cell read on connecting, grams, when something hung there.
    hanging_g: Option<f64>,
}

impl<R: Robot> Standing<R> {
    /// What a server knows at its start, from its journal.
    pub(super) fn at_start((first_start, mark): &(bool, Option<JournalStanding>)) -> Self {
        Standing {
            robot: None,
            pose: None,
            held: None,
            first_start: *first_start,
            mark: mark.clone(),
            unknown_why: String::new(),
            hanging_g: None,
        }
    }

    /// Connects when there is no robot, and works out where it stands: where the simulator
    /// starts; the dock on a new journal; where it was last seen if its encoders still count
    /// the same (it has not moved); else unknown.
    fn connect(
        &mut self,
        cfg: &ServeConfig,
        connect: &mut impl FnMut() -> Result<(R, Option<[f64; 3]>), String>,
    ) -> Result<(), String> {
        if self.robot.is_some() {
            return Ok(());
        }
        let (r, start) = connect().map_err(|e| format!("cannot reach the robot: {e}"))?;
        let (l, rr) = r.encoders();
        self.pose = match (start, &self.mark) {
            (Some(p), _) => Some(p),
            (None, _) if self.first_start => cfg.ward.location(&cfg.ward.dock).map(|l| l.pose),
            (None, Some(m)) if m.enc == [l, rr] => Some(m.pose),
            (None, Some(m)) => {
                self.unknown_why = format!(
                    "the robot's position is unknown: its encoders read {l},{rr}, not {},{} as when it was last seen at ({:.2}, {:.2})",
                    m.enc[0], m.enc[1], m.pose[0], m.pose[1]
                );
                None
            }
            (None, None) => {
                self.unknown_why = "the robot's position is unknown: errand serve restarted (or lost its robot) while a mission ran".into();
                None
            }
        };
        self.first_start = false;
        let g = r.load_cell();
        self.hanging_g = (self.held.is_none() && g > 3.0).then_some(g);
        self.robot = Some(r);
        Ok(())
    }

    /// Why requests may not run now, if they may not.
    fn blocked(&self) -> Option<String> {
        if self.robot.is_some() && self.pose.is_none() {
            return Some(format!(
                "{}; when it stands at its dock send HOMED, or POSE <x> <y> <theta>",
                self.unknown_why
            ));
        }
        if let Some(h) = &self.held {
            return Some(format!(
                "the gripper still holds {} (picked at {}; the magnet is on): send RELEASE with a hand under it",
                h.instance, h.from
            ));
        }
        if let Some(g) = self.hanging_g {
            return Some(format!(
                "the gripper holds something ({g:.0} g on its load cell, the magnet on): send RELEASE with a hand under it"
            ));
        }
        None
    }

    /// Acts on a technician's word.
    fn apply(&mut self, fix: Fix, cfg: &ServeConfig) -> String {
        match fix {
            Fix::Homed => {
                let Some(dock) = cfg.ward.location(&cfg.ward.dock).map(|l| l.pose) else {
                    return "ERR the ward has no dock".into();
                };
                self.pose = Some(dock);
                format!(
                    "STATUS robot at its dock `{}` ({:.2}, {:.2})",
                    cfg.ward.dock, dock[0], dock[1]
                )
            }
            Fix::Pose(p) => {
                self.pose = Some(p);
                format!(
                    "STATUS robot at ({:.2}, {:.2}) heading {:.2} rad",
                    p[0], p[1], p[2]
                )
            }
            Fix::Release => {
                let Some(r) = self.robot.as_mut() else {
                    return "ERR no robot to release".into();
                };
                let i0 = self.held.as_ref().map_or(1.0, |h| h.current_a);
                let g = crate::session::release_here(r, i0, cfg.period);
                let what = self
                    .held
                    .take()
                    .map_or("what the gripper held".to_string(), |h| h.instance);
                if g > 3.0 {
                    self.hanging_g = Some(g);
                    format!("ERR released {what}, but {g:.0} g still hang on the gripper")
                } else {
                    self.hanging_g = None;
                    format!("STATUS released {what}; the gripper is empty")
                }
            }
        }
    }
}

/// The worker: runs queued requests one after another on one robot.
pub(super) fn work<R: Robot + 'static>(
    shared: &Shared,
    cfg: &ServeConfig,
    stop: &AtomicBool,
    mut standing: Standing<R>,
    mut connect: impl FnMut() -> Result<(R, Option<[f64; 3]>), String>,
) {
    let template = match load_mission(cfg) {
        Ok(t) => t,
        Err(why) => {
            shared.say(format!("ERR {why}"), false);
            stop.store(true, Ordering::Relaxed);
            return;
        }
    };
    let mut said_blocked: Option<String> = None;
    let mut alive = Instant::now();
    loop {
        // A technician's word, or the next job, journaled as started.
        let Some(next) = next(shared, stop, &standing, alive, &mut said_blocked) else {
            return;
        };
        let (job, cancel) = match next {
            Next::KeepAlive => {
                alive = Instant::now();
                if let Some(r) = standing.robot.as_mut() {
                    r.keep_alive();
                    if let Some(why) = r.lost() {
                        // It stood still: where it was last seen holds if its encoders agree.
                        standing.robot = None;
                        shared.say(
                            crate::line::printable(
                                &format!("ERR lost the robot while idle: {why}"),
                                ' ',
                            ),
                            false,
                        );
                    }
                }
                continue;
            }
            Next::Connect => {
                let connected = standing.connect(cfg, &mut connect);
                if connected.is_ok() {
                    record(shared, &mut standing);
                }
                if let Err(why) = connected {
                    fail_first_waiting(shared, &why);
                }
                continue;
            }
            Next::Fix(fix) => {
                if let Err(why) = standing.connect(cfg, &mut connect) {
                    shared.say(format!("ERR {why}"), false);
                    continue;
                }
                let said = standing.apply(fix, cfg);
                shared.say(said, false);
                said_blocked = None;
                record(shared, &mut standing);
                continue;
            }
            Next::Job(job, cancel) => {
                let Ok(mut st) = shared.state.lock() else {
                    return;
                };
                if let Err(why) = Shared::journal(&mut st, &Entry::Started { id: job.req.id }) {
                    // Not on disk: do not run it; it stays accepted and waiting for the next start.
                    shared.say(format!("ERR {why}"), job.checked);
                    st.closing = true;
                    stop.store(true, Ordering::Relaxed);
                    return;
                }
                // The robot moves from here on: where it was last seen no longer holds.
                standing.mark = None;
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
            }
        };
        let id = job.req.id;
        let checked = job.checked;
        shared.say(
            format!("PROGRESS {id} started: {}", describe(&job.req)),
            checked,
        );
        let outcome = run_one(shared, cfg, &template, &job, cancel, stop, &mut standing);
        record(shared, &mut standing);
        if !finish(shared, stop, id, checked, outcome) {
            return;
        }
    }
}

/// What the worker does next.
enum Next {
    /// A technician's word (`HERE`, `RELEASED`, ...).
    Fix(Fix),
    /// The next request, with its cancel flag.
    Job(Job, Arc<AtomicBool>),
    /// Requests wait and there is no robot.
    Connect,
    /// Idle long enough to tell the robot the link is there.
    KeepAlive,
}

/// Waits for what the worker does next; `None` when the server closes.
fn next<R: Robot>(
    shared: &Shared,
    stop: &AtomicBool,
    standing: &Standing<R>,
    alive: Instant,
    said_blocked: &mut Option<String>,
) -> Option<Next> {
    let Ok(mut st) = shared.state.lock() else {
        return None;
    };
    loop {
        if st.closing || stop.load(Ordering::Relaxed) {
            return None;
        }
        if let Some(fix) = st.fix.take() {
            break Some(Next::Fix(fix));
        }
        if standing.robot.is_some() && alive.elapsed() > KEEP_ALIVE {
            break Some(Next::KeepAlive);
        }
        if !st.queue.is_empty() {
            if standing.robot.is_none() {
                break Some(Next::Connect);
            }
            st.blocked = standing.blocked();
            if st.blocked.is_none() {
                break Some(Next::Job(
                    match st.queue.pop_front() {
                        Some(j) => j,
                        None => continue,
                    },
                    Arc::new(AtomicBool::new(false)),
                ));
            }
            if *said_blocked != st.blocked {
                said_blocked.clone_from(&st.blocked);
                if let Some(why) = &st.blocked {
                    shared.say(
                        format!("ERR {} request(s) wait: {why}", st.queue.len()),
                        false,
                    );
                }
            }
        }
        st = match shared.wake.wait_timeout(st, Duration::from_millis(200)) {
            Ok((g, _)) => g,
            Err(_) => return None,
        };
    }
}

/// The robot cannot be reached: the first waiting request fails (each in turn, as before).
fn fail_first_waiting(shared: &Shared, why: &str) {
    let Ok(mut st) = shared.state.lock() else {
        return;
    };
    if let Some(job) = st.queue.pop_front() {
        let id = job.req.id;
        let entry = Entry::Failed {
            id,
            reason: why.to_string(),
        };
        if let Err(e) = Shared::journal(&mut st, &entry) {
            shared.say(format!("ERR {e}"), job.checked);
        }
        st.finished.insert(id, Some(why.to_string()));
        shared.say(format!("FAILED {id} {why}"), job.checked);
    }
}

/// Journals and says how request `id` ended; false when the state is gone.
fn finish(
    shared: &Shared,
    stop: &AtomicBool,
    id: u64,
    checked: bool,
    outcome: Result<(), String>,
) -> bool {
    let Ok(mut st) = shared.state.lock() else {
        return false;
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
    true
}

#[allow(clippy::too_many_arguments)]
pub(super) fn run_one<R: Robot + 'static>(
    shared: &Shared,
    cfg: &ServeConfig,
    template: &Tree,
    job: &Job,
    cancel: Arc<AtomicBool>,
    stop: &AtomicBool,
    standing: &mut Standing<R>,
) -> Result<(), String> {
    let tree = mission_for(template, &cfg.ward, &job.req)?;
    let (Some(r), Some(start)) = (standing.robot.take(), standing.pose) else {
        return Err("the robot is not connected or its position is unknown".into());
    };
    let id = job.req.id;
    let checked = job.checked;
    let mut last_leaf = String::new();
    let mut last_status = Instant::now();
    let interrupt = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let run_cfg = RunConfig {
        seed: cfg.seed,
        period: cfg.period,
        max_time: cfg.max_time,
        interrupt: Some(interrupt.clone()),
        cancel: Some(cancel),
        held: standing.held.take(),
        trace: cfg
            .watch
            .as_ref()
            .map(|w| crate::trace::Trace::tapped(w.events.clone())),
        ..RunConfig::default()
    };
    let mut anchor = Anchor::now();
    cfg.pace.begin();
    let end: RunEnd<R> =
        crate::session::run_robot(&tree, cfg.ward.clone(), r, start, run_cfg, |p| {
            if stop.load(Ordering::Relaxed) {
                let quit = cfg
                    .watch
                    .as_ref()
                    .is_some_and(|w| w.quit.load(Ordering::Relaxed));
                interrupt.store(
                    if quit { crate::session::QUIT } else { 15 },
                    Ordering::Relaxed,
                );
            }
            cfg.pace.wait(&mut anchor, p.t, stop);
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
        .map_err(|d| super::said(&d, "the mission cannot run", false))?;
    // A robot whose link was lost is let go; the next request connects again and finds out
    // where it stands (its encoders), or waits for a technician's HOMED / POSE.
    standing.held = end.held;
    if end.robot.lost().is_none() {
        standing.pose = Some(end.pose);
        standing.robot = Some(end.robot);
    } else {
        standing.pose = None;
        standing.unknown_why =
            "the robot's position is unknown: its link was lost during a mission".into();
    }
    if end.summary.ok() {
        Ok(())
    } else {
        Err(end.summary.failure.map_or("failed".into(), |f| {
            crate::line::printable(&format!("{}: {}", f.path, f.reason), ' ')
        }))
    }
}
