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
        ],
        outputs: &[OutputSpec {
            name: "target",
            ty: ValueType::Any,
            doc: "the chosen instrument: id, kind, pick point in the robot frame",
        }],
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
        let id = identify::identify(&img, &lib, &opt);
        let seen: Vec<String> = id.instruments.iter().map(|f| f.id.clone()).collect();
        cx.note(format!(
            // No wall-clock time here: the trace is the same for the same seed, byte for byte.
            "{} instruments seen{}",
            seen.len(),
            if id.cycles.is_empty() {
                String::new()
            } else {
                format!(
                    "; occlusion cycles: {}",
                    id.cycles
                        .iter()
                        .map(|c| c
                            .iter()
                            .map(|&k| id.instruments[k].id.as_str())
                            .collect::<Vec<_>>()
                            .join(" > "))
                        .collect::<Vec<_>>()
                        .join("; ")
                )
            }
        ));
        let wanted = |f: &identify::Found| {
            item.as_deref().is_none_or(|i| f.instrument == i)
                && kind.as_deref().is_none_or(|k| f.kind == k)
        };
        match id.choose(wanted, &opt) {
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
