//! The worker side of `errand serve`: requests taken off the queue and run, one after another,
//! as missions on one robot, their progress and outcome journaled and reported.

use super::port::describe;
use super::*;

/// The worker: runs queued requests one after another on one robot.
pub(super) fn work<R: Robot + 'static>(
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
pub(super) fn run_one<R: Robot + 'static>(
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
    let interrupt = Arc::new(std::sync::atomic::AtomicUsize::new(0));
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
                interrupt.store(15, Ordering::Relaxed);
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
