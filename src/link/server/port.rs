//! The port side of `errand serve`: the thread that owns the request port, answers each line at
//! once (a request journaled before its `OK`), writes what the missions report, and keeps the
//! answers while a vanished port is reopened.

use super::*;

#[allow(clippy::too_many_arguments)]
pub(super) fn port_loop(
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
    let mut shown = None;
    loop {
        if stop.load(Ordering::Relaxed) {
            return (lines, unsent);
        }
        if let Some(w) = &cfg.watch {
            show_queue(shared, w, &mut shown);
        }
        let said = unsent.len();
        unsent.extend(rx.try_iter());
        tell(cfg, unsent.range(said..));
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
        let said = unsent.len();
        match l.next_line(Instant::now() + Duration::from_millis(40)) {
            Got::Line(bytes) => {
                if let Some(w) = &cfg.watch {
                    w.send(watch::line(
                        '<',
                        &crate::line::printable(&String::from_utf8_lossy(&bytes), '?'),
                    ));
                }
                match answer(shared, cfg, mission, &bytes) {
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
                }
            }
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
        tell(cfg, unsent.range(said..));
    }
}

/// Shows a watcher the lines about to be said.
pub(super) fn tell<'a>(cfg: &ServeConfig, said: impl Iterator<Item = &'a Out>) {
    if let Some(w) = &cfg.watch {
        for o in said {
            w.send(watch::line('>', &crate::line::printable(&o.text, '?')));
        }
    }
}

/// Shows a watcher the queue when it has changed since `shown`.
pub(super) fn show_queue(shared: &Shared, w: &Watch, shown: &mut Option<Queue>) {
    let Ok(st) = shared.state.lock() else { return };
    let (mut done, mut failed) = (0, 0);
    for f in st.finished.values() {
        if f.is_some() {
            failed += 1;
        } else {
            done += 1;
        }
    }
    let q = Queue {
        waiting: st.queue.len(),
        running: st
            .running
            .as_ref()
            .map(|r| format!("#{} {}", r.job.req.id, describe(&r.job.req))),
        done,
        failed,
        blocked: st.blocked.clone(),
    };
    drop(st);
    if shown.as_ref() != Some(&q) {
        w.send(watch::queue(&q));
        *shown = Some(q);
    }
}

pub(super) fn send<P: Port>(l: &mut Lines<P>, o: &Out) -> std::io::Result<()> {
    // One line of printable ASCII, whatever it quotes (a journal's text, a controller's reason):
    // no line end and no terminal escape reaches the ward's terminal.
    let text = crate::line::printable(&o.text, '?');
    if o.checked {
        l.send(&with_checksum(&text))
    } else {
        l.send(&text)
    }
}

/// The answer to one line; `Err` only when the journal cannot be written.
pub(super) fn answer(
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
            let checked = bytes.contains(&b'*') && why != request::RequestError::Checksum;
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
        Request::Status => status(&st, checked),
        Request::Homed | Request::Pose(_) | Request::Release => {
            let fix = match parsed.request {
                Request::Homed => Fix::Homed,
                Request::Pose(p) => Fix::Pose(p),
                _ => Fix::Release,
            };
            if let Some(r) = &st.running {
                vec![out(format!(
                    "ERR request {} is running: the robot is moving (CANCEL it first)",
                    r.job.req.id
                ))]
            } else if let Fix::Pose(p) = fix
                && let Some(why) = cfg.ward.problem_at(p[0], p[1])
            {
                vec![out(format!("ERR POSE {:.2} {:.2}: {why}", p[0], p[1]))]
            } else {
                st.fix = Some(fix);
                shared.wake.notify_all();
                vec![out("OK".into())]
            }
        }
        Request::Cancel(id) => cancel(&mut st, id, checked)?,
        Request::Fetch { item, from, to } => fetch(
            shared,
            cfg,
            mission,
            &mut st,
            Accepted {
                id: 0,
                item,
                from,
                to,
            },
            checked,
        )?,
    })
}

/// `STATUS`: what runs, what waits and why.
fn status(st: &State, checked: bool) -> Vec<Out> {
    let out = |text: String| Out { text, checked };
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
    if let Some(why) = &st.blocked {
        v.push(out(format!("STATUS waiting: {why}")));
    }
    if v.is_empty() {
        v.push(out("STATUS idle".into()));
    }
    v.push(out("OK".into()));
    v
}

/// `CANCEL id`: a running request is halted, a waiting one fails before it starts.
fn cancel(st: &mut State, id: u64, checked: bool) -> Result<Vec<Out>, String> {
    let out = |text: String| Out { text, checked };
    Ok(
        if let Some(r) = st.running.as_ref().filter(|r| r.job.req.id == id) {
            r.cancel.store(true, Ordering::Relaxed);
            vec![out(format!("OK {id}"))]
        } else if let Some(i) = st.queue.iter().position(|j| j.req.id == id) {
            let reason = "cancelled before it started".to_string();
            Shared::journal(
                st,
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
        },
    )
}

/// `FETCH`: checked against the mission and the ward, on disk, then queued.
fn fetch(
    shared: &Shared,
    cfg: &ServeConfig,
    mission: &Tree,
    st: &mut State,
    req: Accepted,
    checked: bool,
) -> Result<Vec<Out>, String> {
    let out = |text: String| Out { text, checked };
    if st.closing {
        return Ok(vec![out("ERR the server is stopping".into())]);
    }
    if st.queue.len() >= cfg.max_queue {
        return Ok(vec![out(format!(
            "ERR the queue is full ({} requests waiting): try again later, or CANCEL one",
            st.queue.len()
        ))]);
    }
    let req = Accepted {
        id: st.next_id,
        ..req
    };
    if let Err(why) = mission_for(mission, &cfg.ward, &req) {
        return Ok(vec![out(format!("ERR {why}"))]);
    }
    // On disk before the requester hears OK.
    Shared::journal(
        st,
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
    Ok(v)
}

pub(super) fn describe(r: &Accepted) -> String {
    let mut s = r.item.clone();
    if let Some(f) = &r.from {
        s += &format!(" FROM {f}");
    }
    if let Some(t) = &r.to {
        s += &format!(" TO {t}");
    }
    s
}
