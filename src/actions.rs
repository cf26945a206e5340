//! The robot actions a mission can use, declared with their arguments and outputs.
//!
//! This is the registry's robot half: `check` validates missions against these signatures, and
//! `tree --format btcpp` declares them as ports. Their behaviour lives in `nav`, `vision` and
//! `grip` and reaches the robot only through the `Robot` trait; an action declared here without an
//! implementation in this build makes `errand run` refuse the mission with the action's name.

use crate::bt::{ActionSpec, ArgSpec, ArgType, OutputSpec, Registry, ValueType};

const LOCATION: ArgType = ArgType::Value(ValueType::Location);
const PLACE: ArgType = ArgType::Value(ValueType::Place);
const DURATION: ArgType = ArgType::Value(ValueType::Duration);
const FLOAT: ArgType = ArgType::Value(ValueType::Float);
const ITEM: ArgType = ArgType::Value(ValueType::Item);
const TEXT: ArgType = ArgType::Value(ValueType::Text);

/// Every robot action, in the order of the reference.
pub const ROBOT_ACTIONS: &[ActionSpec] = &[
    ActionSpec {
        name: "navigate",
        doc: "Plans with A* from the dead-reckoned pose to the location and follows the path, stopping for and replanning around obstacles the ultrasonic sensors see. Succeeds within tolerance of the goal; fails when no path is left or the time is up.",
        args: &[
            ArgSpec::required(
                "to",
                PLACE,
                "where to go: a name from the location library, or a pose [x, y, theta]",
            ),
            ArgSpec::optional("timeout", DURATION, "10min", "give up after this long"),
            ArgSpec::optional("speed", FLOAT, "0.5", "cruise speed, m/s"),
        ],
        outputs: &[],
        shorthand: Some("to"),
    },
    ActionSpec {
        name: "dock",
        doc: "Navigates to the robot's dock (`robot.dock` in the location library) and docks.",
        args: &[ArgSpec::optional(
            "timeout",
            DURATION,
            "10min",
            "give up after this long",
        )],
        outputs: &[],
        shorthand: None,
    },
    ActionSpec {
        name: "identify",
        doc: "Captures the tray, reads every DataMatrix code, estimates poses, reasons about occlusion and chooses an instrument that nothing lies on, with its pick point. Fails with the reason (e.g. \"occluded by X, Y\") when nothing pickable is seen.",
        args: &[
            ArgSpec::maybe(
                "item",
                ITEM,
                "the instrument wanted; any pickable one when not given",
            ),
            ArgSpec::maybe(
                "kind",
                TEXT,
                "only instruments of this kind (scissors, forceps, ...)",
            ),
            ArgSpec::maybe(
                "on_kind",
                TEXT,
                "only instruments lying on instruments of this kind (to dig one out), as `on` does for one instrument",
            ),
            ArgSpec::maybe(
                "on",
                ITEM,
                "only instruments lying on this one (to dig it out); when its code is hidden, those lying on unidentified parts of the pile",
            ),
        ],
        outputs: &[
            OutputSpec {
                name: "target",
                ty: ValueType::Any,
                doc: "the chosen instrument: id, kind, pick point in the robot frame",
            },
            OutputSpec {
                name: "seen",
                ty: ValueType::Int,
                doc: "how many instruments the camera saw (written even when identify fails: 0 is an empty tray)",
            },
        ],
        shorthand: Some("item"),
    },
    ActionSpec {
        name: "pick",
        doc: "Picks the identified `target` with the electromagnetic gripper: above the point at the approach height, down until contact force, energize at the instrument's calibrated current, lift, verify by load cell. Retries the same instrument, then fails so identify moves on.",
        args: &[
            ArgSpec::optional(
                "attempts",
                ArgType::Count,
                "2",
                "tries on the same instrument",
            ),
            ArgSpec::optional(
                "approach",
                FLOAT,
                "0.08",
                "height above the pick point before descending, m",
            ),
        ],
        outputs: &[OutputSpec {
            name: "held",
            ty: ValueType::Item,
            doc: "the instrument in the gripper",
        }],
        shorthand: None,
    },
    ActionSpec {
        name: "place",
        doc: "Puts the held instrument down here (a staging area or a bin) and releases it with the demagnetizing waveform.",
        args: &[ArgSpec::maybe(
            "bin",
            TEXT,
            "the bin to place into; the one for the instrument's kind when not given",
        )],
        outputs: &[],
        shorthand: Some("bin"),
    },
    ActionSpec {
        name: "deliver",
        doc: "Places the held instrument in the destination's bin for its kind and releases it with the demagnetizing waveform. The robot must be at the destination (navigate there first).",
        args: &[
            ArgSpec::required("at", LOCATION, "the destination"),
            ArgSpec::maybe(
                "bin",
                TEXT,
                "the bin; the one for the instrument's kind when not given",
            ),
        ],
        outputs: &[],
        shorthand: Some("at"),
    },
    ActionSpec {
        name: "release",
        doc: "Releases whatever the gripper holds, with the demagnetizing waveform I = I0·e^(−t)·cos(ωt).",
        args: &[],
        outputs: &[],
        shorthand: None,
    },
    ActionSpec {
        name: "align",
        doc: "Visual servoing: moves the arm camera until the target's image features reach their desired positions (v = −λ L⁺ e). Fails on divergence or timeout.",
        args: &[
            ArgSpec::optional("gain", FLOAT, "0.5", "λ of the control law"),
            ArgSpec::optional(
                "tolerance",
                FLOAT,
                "0.001",
                "feature error at which it has converged",
            ),
            ArgSpec::optional("timeout", DURATION, "10s", "give up after this long"),
        ],
        outputs: &[],
        shorthand: None,
    },
    ActionSpec {
        name: "detect_circles",
        doc: "Finds circles in the camera image with the gradient-direction Hough transform (e.g. the two finger rings of closed scissors).",
        args: &[
            ArgSpec::optional("min_r", FLOAT, "5", "smallest radius, px"),
            ArgSpec::optional("max_r", FLOAT, "60", "largest radius, px"),
            ArgSpec::maybe(
                "expect",
                ArgType::Count,
                "fail unless at least this many are found",
            ),
        ],
        outputs: &[OutputSpec {
            name: "circles",
            ty: ValueType::Any,
            doc: "the circles found: centre, radius, score",
        }],
        shorthand: None,
    },
    ActionSpec {
        name: "wait_for_request",
        doc: "Waits for the next request from the serial link and puts it on the blackboard.",
        args: &[ArgSpec::maybe(
            "timeout",
            DURATION,
            "give up after this long; wait for ever when not given",
        )],
        outputs: &[OutputSpec {
            name: "request",
            ty: ValueType::Any,
            doc: "the request: item, from, to, id",
        }],
        shorthand: None,
    },
];

/// A registry with every robot action declared (signatures only).
pub fn declared<W>() -> Registry<W> {
    let mut r = Registry::new();
    for spec in ROBOT_ACTIONS {
        r.declare(*spec);
    }
    r
}

/// `navigate` and `dock` over a robot in a ward.
struct Navigate {
    nav: Option<crate::nav::Navigator>,
    to_dock: bool,
}

impl<R: crate::robot::Robot> crate::bt::Action<crate::nav::RobotWorld<R>> for Navigate {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let to = cx.arg("to");
        let (name, goal) = match (self.to_dock, crate::mission::pose_value(&to)) {
            (false, Some(pose)) => (format!("({:.2}, {:.2})", pose[0], pose[1]), pose),
            _ => {
                let name = if self.to_dock {
                    cx.world.ward.dock.clone()
                } else {
                    to.into_string().unwrap_or_default()
                };
                let Some(loc) = cx.world.ward.location(&name) else {
                    return cx.fail(format!("unknown location `{name}`"));
                };
                (name, loc.pose)
            }
        };
        let timeout = cx.float("timeout").unwrap_or(600.0);
        let speed = cx.float("speed").unwrap_or(0.5);
        let now = cx.now.as_secs_f64();
        match crate::nav::Navigator::start(cx.world, goal, &name, timeout, speed, now) {
            Ok(nav) => {
                cx.note(format!(
                    "to {name}: {:.1} m planned",
                    nav.distance_left(cx.world)
                ));
                self.nav = Some(nav);
                self.running(cx)
            }
            Err(e) => {
                cx.world.robot.stop();
                cx.fail(e)
            }
        }
    }

    fn running(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let Some(nav) = self.nav.as_mut() else {
            return cx.fail("navigate was not started");
        };
        match nav.step(cx.world, cx.now.as_secs_f64()) {
            crate::nav::NavStep::Running => crate::bt::Status::Running,
            crate::nav::NavStep::Arrived => {
                self.nav = None;
                cx.world.log.distance_left = None;
                crate::bt::Status::Success
            }
            crate::nav::NavStep::Failed(why) => {
                self.nav = None;
                cx.world.log.distance_left = None;
                cx.fail(why)
            }
        }
    }

    fn halt(&mut self, cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>) {
        self.nav = None;
        cx.world.log.distance_left = None;
        cx.world.robot.stop();
    }
}

/// `identify`: the tray camera's picture through the vision pipeline; the chosen instrument
/// goes to the blackboard as `target`.
struct Identify;

impl<R: crate::robot::Robot> crate::bt::Action<crate::nav::RobotWorld<R>> for Identify {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
    ) -> crate::bt::Status {
        use crate::vision::identify::{self, NoPick};
        let Some(lib) = cx.world.ward.library.clone() else {
            return cx.fail(match &cx.world.ward.templates {
                Some(dir) => format!(
                    "the ward has no template library: {} holds no library.yaml",
                    dir.display()
                ),
                None => "the ward names no template library (`templates:` in its location library)"
                    .to_string(),
            });
        };
        let Some(camera) = cx.world.robot.geometry().camera.clone() else {
            return cx.fail("this robot has no camera");
        };
        let img = match cx.world.robot.capture() {
            Ok(i) => i,
            Err(e) => return cx.fail(format!("cannot see a tray: {e}")),
        };
        // An empty name (a text parameter left empty) means any.
        let item = cx.text("item").filter(|s| !s.trim().is_empty());
        let kind = cx.text("kind").filter(|s| !s.trim().is_empty());
        let opt = identify::Options::default();
        let mut id = identify::identify(&img, &lib, &opt);
        // A pick that found its instrument held down is evidence against the vision: only a
        // heavier instrument holds a magnet pick down, so of the decisions that put it on a
        // heavier one, the least sure is turned round — one more for every time a pick gave up
        // on it here.
        let here = cx
            .world
            .location_here()
            .map(|l| l.name.clone())
            .unwrap_or_default();
        let mut flipped = false;
        for k in 0..id.instruments.len() {
            let f = &id.instruments[k];
            let times = cx
                .world
                .grip
                .times_given_up(&here, &f.instrument, [f.pose.x, f.pose.y]);
            if times == 0 {
                continue;
            }
            let weight = |j: usize| {
                lib.instrument(&id.instruments[j].instrument)
                    .map_or(0.0, |i| i.weight_g)
            };
            let mut above: Vec<usize> = (0..id.occlusions.len())
                .filter(|&i| {
                    id.occlusions[i].upper == k && weight(id.occlusions[i].lower) > weight(k)
                })
                .collect();
            let sure = |o: &identify::Occlusion| {
                (o.distances.1 - o.distances.0) / (o.distances.1 + o.distances.0).max(1e-9)
            };
            above.sort_by(|&a, &b| sure(&id.occlusions[a]).total_cmp(&sure(&id.occlusions[b])));
            for &i in above.iter().take(times) {
                let o = &mut id.occlusions[i];
                std::mem::swap(&mut o.upper, &mut o.lower);
                flipped = true;
            }
        }
        if flipped {
            let edges: Vec<[usize; 2]> = id.occlusions.iter().map(|o| [o.upper, o.lower]).collect();
            id.cycles = crate::vision::scene::cycles_of(id.instruments.len(), &edges);
        }
        let seen: Vec<String> = id.instruments.iter().map(|f| f.id.clone()).collect();
        // Unidentified parts of the pile count as one more: the tray is not empty.
        let count = seen.len() as i64 + (id.unexplained_px > 0) as i64;
        if let Err(e) = cx.set("seen", rhai::Dynamic::from(count)) {
            return cx.fail(e);
        }
        let cycles: Vec<String> = id
            .cycles
            .iter()
            .map(|c| {
                c.iter()
                    .map(|&k| id.instruments[k].id.as_str())
                    .collect::<Vec<_>>()
                    .join(" > ")
            })
            .collect();
        // No wall-clock time here: the trace is the same for the same seed, byte for byte.
        cx.note(if cycles.is_empty() {
            format!("{} instruments seen", seen.len())
        } else {
            format!(
                "{} instruments seen; occlusion cycles: {}",
                seen.len(),
                cycles.join("; ")
            )
        });
        let on = cx.text("on").filter(|s| !s.trim().is_empty());
        let on_kind = cx.text("on_kind").filter(|s| !s.trim().is_empty());
        let n = id.instruments.len();
        // Digging: whatever lies on `on` (or on any `on_kind`), and on those, and so on (so that
        // the free one on top of the heap is taken first). When none is seen (codes hidden),
        // instruments lying on or beside parts of the pile no code explains come first, then any.
        let mut pools: Vec<Vec<usize>> = Vec::new();
        let buried: Option<(String, Vec<usize>)> = match (&on, &on_kind) {
            (Some(o), _) => Some((
                o.clone(),
                (0..n)
                    .filter(|&k| &id.instruments[k].instrument == o)
                    .collect(),
            )),
            (None, Some(kd)) => Some((
                format!("every {kd}"),
                (0..n).filter(|&k| &id.instruments[k].kind == kd).collect(),
            )),
            (None, None) => None,
        };
        match buried {
            None => pools.push((0..n).collect()),
            Some((what, roots)) if !roots.is_empty() => {
                let mut heap: Vec<usize> = Vec::new();
                let mut todo: Vec<usize> = roots.iter().flat_map(|&k| id.occluders(k)).collect();
                while let Some(j) = todo.pop() {
                    if !roots.contains(&j) && !heap.contains(&j) {
                        heap.push(j);
                        todo.extend(id.occluders(j));
                    }
                }
                if heap.is_empty() {
                    return cx.fail(format!("{what}: not buried, nothing lies on it"));
                }
                pools.push(heap);
            }
            Some(_) => {
                pools.push(
                    (0..n)
                        .filter(|&k| id.instruments[k].touches_unknown)
                        .collect(),
                );
                pools.push((0..n).collect());
            }
        }
        let grip = &cx.world.grip;
        let index_of = |f: &identify::Found| id.instruments.iter().position(|g| std::ptr::eq(g, f));
        let wanted = |f: &identify::Found, pool: &[usize], skip_failed: bool| {
            item.as_deref().is_none_or(|i| f.instrument == i)
                && kind.as_deref().is_none_or(|k| f.kind == k)
                && index_of(f).is_some_and(|k| pool.contains(&k))
                && !(skip_failed && grip.gave_up_on(&here, &f.instrument, [f.pose.x, f.pose.y]))
        };
        // Each pool in turn, skipping instruments a pick gave up on; then the same pools with
        // them (a slip is not forever). The first pool's failure is the one reported.
        let mut choice = None;
        let mut first_err = None;
        'pools: for skip_failed in [true, false] {
            for pool in &pools {
                match id.choose(|f| wanted(f, pool, skip_failed), &opt) {
                    Ok(p) => {
                        choice = Some(Ok(p));
                        break 'pools;
                    }
                    Err(e) => {
                        first_err.get_or_insert(e);
                    }
                }
            }
        }
        let choice = choice.unwrap_or_else(|| Err(first_err.unwrap_or(identify::NoPick::NotSeen)));
        match choice {
            Ok(pick) => {
                let f = &id.instruments[pick.index];
                let inst = lib.instrument(&f.instrument);
                let [x, y] = camera.to_robot(pick.point);
                let mut m = rhai::Map::new();
                m.insert("id".into(), f.instrument.clone().into());
                m.insert("instance".into(), f.id.clone().into());
                m.insert("kind".into(), f.kind.clone().into());
                m.insert("side".into(), f.side.clone().into());
                m.insert("x".into(), x.into());
                m.insert("y".into(), y.into());
                m.insert("angle".into(), camera.angle_to_robot(f.pose.angle).into());
                m.insert("u".into(), pick.point[0].into());
                m.insert("v".into(), pick.point[1].into());
                m.insert(
                    "current_a".into(),
                    inst.map_or(0.0, |i| i.magnet_current_a).into(),
                );
                m.insert("weight_g".into(), inst.map_or(0.0, |i| i.weight_g).into());
                m.insert("on_top".into(), id.occluders(pick.index).is_empty().into());
                m.insert("cx".into(), f.pose.x.into());
                m.insert("cy".into(), f.pose.y.into());
                cx.note(format!(
                    "chose {} ({}) at pixel ({:.0}, {:.0}) = {:.3} m ahead, {:.3} m left",
                    f.id, f.side, pick.point[0], pick.point[1], x, y
                ));
                match cx.set("target", rhai::Dynamic::from_map(m)) {
                    Ok(()) => crate::bt::Status::Success,
                    Err(e) => cx.fail(e),
                }
            }
            Err(NoPick::NotSeen) => {
                let wanted = match (&item, &kind) {
                    (Some(i), _) => format!("{i} not seen"),
                    (None, Some(k)) => format!("no {k} seen"),
                    (None, None) => "no instrument seen".to_string(),
                };
                let hidden: Vec<&str> = id
                    .instruments
                    .iter()
                    .filter(|f| f.touches_unknown)
                    .map(|f| f.id.as_str())
                    .collect();
                let unexplained = if id.unexplained_px == 0 {
                    String::new()
                } else if hidden.is_empty() {
                    "; part of the pile carries no readable code".to_string()
                } else {
                    format!(
                        "; instruments with hidden codes lie under or beside {}",
                        hidden.join(", ")
                    )
                };
                if seen.is_empty() && id.unexplained_px == 0 {
                    cx.fail(format!("{wanted}: nothing in the tray"))
                } else {
                    cx.fail(format!(
                        "{wanted} in the tray (seen: {}){unexplained}",
                        seen.join(", ")
                    ))
                }
            }
            Err(NoPick::Occluded(on)) => {
                let wanted = match (&item, &kind) {
                    (Some(i), _) => i.clone(),
                    (None, Some(k)) => format!("every {k}"),
                    (None, None) => "every instrument".to_string(),
                };
                cx.fail(format!("{wanted} occluded by {}", on.join(", ")))
            }
        }
    }

    fn running(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
    ) -> crate::bt::Status {
        self.start(cx)
    }

    fn halt(&mut self, _cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>) {}
}

/// A field of the blackboard's `target` map.
fn target_field(cx: &crate::bt::ActionContext<'_, impl Sized>, key: &str) -> Option<rhai::Dynamic> {
    let t = cx.get("target")?;
    let m = t.try_cast::<rhai::Map>()?;
    m.get(key).cloned()
}

fn target_f64(cx: &crate::bt::ActionContext<'_, impl Sized>, key: &str) -> Option<f64> {
    target_field(cx, key)?.as_float().ok()
}

fn target_text(cx: &crate::bt::ActionContext<'_, impl Sized>, key: &str) -> Option<String> {
    target_field(cx, key)?.into_string().ok()
}

/// `pick`: the pick manoeuvre on `target`, `attempts` times on the same instrument.
struct Pick {
    man: Option<crate::grip::PickManoeuvre>,
    attempt: u32,
}

impl<R: crate::robot::Robot> crate::bt::Action<crate::nav::RobotWorld<R>> for Pick {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
    ) -> crate::bt::Status {
        if let Some(h) = &cx.world.grip.held {
            return cx.fail(format!("the gripper already holds {}", h.instance));
        }
        let (Some(x), Some(y), Some(id)) = (
            target_f64(cx, "x"),
            target_f64(cx, "y"),
            target_text(cx, "id"),
        ) else {
            return cx.fail("no `target` to pick: identify one first");
        };
        self.attempt = 1;
        let now = cx.now.as_secs_f64();
        self.man = Some(self.manoeuvre(cx, x, y, now));
        let instance = target_text(cx, "instance").unwrap_or(id);
        cx.note(format!("picking {instance} at ({x:.3}, {y:.3}), attempt 1"));
        self.running(cx)
    }

    fn running(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let now = cx.now.as_secs_f64();
        let Some(man) = self.man.as_mut() else {
            return cx.fail("pick was not started");
        };
        let step = man.step(&mut cx.world.robot, now);
        let id = target_text(cx, "id").unwrap_or_default();
        let instance = target_text(cx, "instance").unwrap_or_else(|| id.clone());
        let here = cx
            .world
            .location_here()
            .map(|l| l.name.clone())
            .unwrap_or_default();
        match step {
            crate::grip::Step::Running => crate::bt::Status::Running,
            crate::grip::Step::Done => {
                self.man = None;
                let current = target_f64(cx, "current_a").unwrap_or(0.0);
                cx.world.grip.current_a = current;
                cx.world.grip.held = Some(crate::grip::Held {
                    id: id.clone(),
                    instance: instance.clone(),
                    kind: target_text(cx, "kind").unwrap_or_default(),
                    weight_g: target_f64(cx, "weight_g").unwrap_or(0.0),
                    current_a: current,
                    from: here.clone(),
                });
                cx.world.grip.picks.push(crate::grip::PickRecord {
                    id: instance.clone(),
                    at: here,
                    attempts: self.attempt,
                    ok: true,
                    reason: None,
                });
                cx.note(format!(
                    "holding {instance} ({:.0} g on the load cell)",
                    cx.world.robot.load_cell()
                ));
                match cx.set("held", rhai::Dynamic::from(id)) {
                    Ok(()) => crate::bt::Status::Success,
                    Err(e) => cx.fail(e),
                }
            }
            crate::grip::Step::Failed(why) => {
                let attempts = cx.int("attempts").unwrap_or(2).max(1) as u32;
                if self.attempt < attempts {
                    self.attempt += 1;
                    cx.note(format!("{why}; attempt {} on {instance}", self.attempt));
                    let (x, y) = (
                        target_f64(cx, "x").unwrap_or(0.0),
                        target_f64(cx, "y").unwrap_or(0.0),
                    );
                    self.man = Some(self.manoeuvre(cx, x, y, now));
                    return crate::bt::Status::Running;
                }
                self.man = None;
                let px = [
                    target_f64(cx, "cx").unwrap_or(0.0),
                    target_f64(cx, "cy").unwrap_or(0.0),
                ];
                cx.world.grip.failed.push((here.clone(), id, px));
                cx.world.grip.picks.push(crate::grip::PickRecord {
                    id: instance.clone(),
                    at: here,
                    attempts: self.attempt,
                    ok: false,
                    reason: Some(why.clone()),
                });
                let _ = cx.world.robot.move_arm(
                    cx.world
                        .robot
                        .geometry()
                        .arm
                        .as_ref()
                        .map_or([0.25, 0.0, 0.3], |a| a.rest),
                );
                cx.fail(format!(
                    "{why} after {} attempts on {instance}",
                    self.attempt
                ))
            }
        }
    }

    fn halt(&mut self, cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>) {
        if self.man.take().is_some() {
            safe_release(cx);
        }
    }
}

impl Pick {
    fn manoeuvre<W>(
        &self,
        cx: &crate::bt::ActionContext<'_, W>,
        x: f64,
        y: f64,
        now: f64,
    ) -> crate::grip::PickManoeuvre {
        let cfg = crate::grip::GripConfig {
            approach_m: cx.float("approach").unwrap_or(0.08),
            ..Default::default()
        };
        crate::grip::PickManoeuvre::new(
            [x, y],
            target_f64(cx, "current_a").unwrap_or(0.8),
            target_f64(cx, "weight_g").unwrap_or(0.0),
            cfg,
            now,
        )
    }
}

/// Halting while the magnet may be on: the demagnetizing release runs on from the next tick
/// (the world steps it), so the robot is left safe.
fn safe_release<R: crate::robot::Robot>(
    cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
) {
    let now = cx.now.as_secs_f64();
    let i0 = cx
        .world
        .grip
        .current_a
        .max(cx.world.grip.held.as_ref().map_or(0.0, |h| h.current_a))
        .max(0.5);
    cx.world.grip.pending_release = Some(crate::grip::Release::new(
        i0,
        now,
        &crate::grip::GripConfig::default(),
    ));
    cx.world.grip.held = None;
}

/// `place` and `deliver`: the held instrument into a bin here (or onto the table where there are
/// no bins).
struct Place {
    man: Option<crate::grip::PlaceManoeuvre>,
    deliver: bool,
    to: (String, String),
}

impl<R: crate::robot::Robot> crate::bt::Action<crate::nav::RobotWorld<R>> for Place {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let Some(held) = cx.world.grip.held.clone() else {
            return cx.fail("the gripper holds nothing to place");
        };
        let Some(loc) = cx.world.location_here().cloned() else {
            return cx.fail("not at a location: navigate to one first");
        };
        if self.deliver {
            let at = cx.text("at").unwrap_or_default();
            if loc.name != at {
                return cx.fail(format!(
                    "the robot is at {}, not at {at}: navigate there first",
                    loc.name
                ));
            }
        }
        let Some(arm) = cx.world.robot.geometry().arm.clone() else {
            return cx.fail("this robot has no arm");
        };
        let bin = cx.text("bin").filter(|b| !b.trim().is_empty());
        let spot = if loc.bins.is_empty() {
            if let Some(b) = bin {
                return cx.fail(format!("{} has no bins (asked for `{b}`)", loc.name));
            }
            self.to = (loc.name.clone(), String::new());
            [arm.bin_ahead_m, 0.0]
        } else {
            let want = bin.unwrap_or_else(|| held.kind.clone());
            let Some(i) = loc.bins.iter().position(|b| *b == want) else {
                return cx.fail(format!(
                    "{} has no bin for {want} (bins: {})",
                    loc.name,
                    loc.bins.join(", ")
                ));
            };
            self.to = (loc.name.clone(), want);
            arm.bin_position(i, loc.bins.len())
        };
        let now = cx.now.as_secs_f64();
        self.man = Some(crate::grip::PlaceManoeuvre::new(
            spot,
            held.current_a,
            crate::grip::GripConfig::default(),
            now,
        ));
        self.running(cx)
    }

    fn running(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let now = cx.now.as_secs_f64();
        let Some(man) = self.man.as_mut() else {
            return cx.fail("place was not started");
        };
        match man.step(&mut cx.world.robot, now) {
            crate::grip::Step::Running => crate::bt::Status::Running,
            crate::grip::Step::Done => {
                self.man = None;
                let held = cx.world.grip.held.take();
                cx.world.grip.current_a = 0.0;
                let (to, bin) = self.to.clone();
                if let Some(h) = held {
                    cx.note(if bin.is_empty() {
                        format!("set {} down at {to}", h.instance)
                    } else {
                        format!("placed {} in the {bin} bin at {to}", h.instance)
                    });
                    cx.world
                        .grip
                        .deliveries
                        .push(crate::grip::Delivery { id: h.id, to, bin });
                }
                crate::bt::Status::Success
            }
            crate::grip::Step::Failed(why) => {
                self.man = None;
                cx.fail(why)
            }
        }
    }

    fn halt(&mut self, cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>) {
        if self.man.take().is_some() {
            safe_release(cx);
        }
    }
}

/// `release`: the demagnetizing waveform, wherever the gripper is.
struct ReleaseNow(Option<crate::grip::Release>);

impl<R: crate::robot::Robot> crate::bt::Action<crate::nav::RobotWorld<R>> for ReleaseNow {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let i0 = cx
            .world
            .grip
            .held
            .as_ref()
            .map_or(cx.world.grip.current_a, |h| h.current_a)
            .max(0.5);
        self.0 = Some(crate::grip::Release::new(
            i0,
            cx.now.as_secs_f64(),
            &crate::grip::GripConfig::default(),
        ));
        self.running(cx)
    }

    fn running(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let Some(r) = &self.0 else {
            return cx.fail("release was not started");
        };
        if !r.step(&mut cx.world.robot, cx.now.as_secs_f64()) {
            return crate::bt::Status::Running;
        }
        self.0 = None;
        cx.world.grip.current_a = 0.0;
        if let Some(h) = cx.world.grip.held.take() {
            let here = cx
                .world
                .location_here()
                .map(|l| l.name.clone())
                .unwrap_or_default();
            cx.note(format!(
                "released {} at {}",
                h.instance,
                if here.is_empty() {
                    "no location"
                } else {
                    &here
                }
            ));
            cx.world.grip.deliveries.push(crate::grip::Delivery {
                id: h.id,
                to: here,
                bin: String::new(),
            });
        }
        crate::bt::Status::Success
    }

    fn halt(&mut self, cx: &mut crate::bt::ActionContext<'_, crate::nav::RobotWorld<R>>) {
        if self.0.take().is_some() {
            safe_release(cx);
        }
    }
}

/// The registry for a robot in a ward: every robot action declared, the ones this build can run
/// implemented (`navigate`, `dock`, `identify`).
pub fn for_robot<R: crate::robot::Robot + 'static>() -> Registry<crate::nav::RobotWorld<R>> {
    let mut r = declared();
    let spec = |name: &str| {
        *ROBOT_ACTIONS
            .iter()
            .find(|a| a.name == name)
            .expect("declared above")
    };
    r.register(
        spec("navigate"),
        Box::new(|| {
            Box::new(Navigate {
                nav: None,
                to_dock: false,
            })
        }),
    );
    r.register(spec("identify"), Box::new(|| Box::new(Identify)));
    r.register(
        spec("pick"),
        Box::new(|| {
            Box::new(Pick {
                man: None,
                attempt: 0,
            })
        }),
    );
    r.register(
        spec("place"),
        Box::new(|| {
            Box::new(Place {
                man: None,
                deliver: false,
                to: Default::default(),
            })
        }),
    );
    r.register(
        spec("deliver"),
        Box::new(|| {
            Box::new(Place {
                man: None,
                deliver: true,
                to: Default::default(),
            })
        }),
    );
    r.register(spec("release"), Box::new(|| Box::new(ReleaseNow(None))));
    r.register(
        spec("dock"),
        Box::new(|| {
            Box::new(Navigate {
                nav: None,
                to_dock: true,
            })
        }),
    );
    r
}
