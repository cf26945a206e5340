//! `pick`, `place`, `deliver` and `release`: the gripper's manoeuvres (`grip`) on the
//! blackboard's `target`, with the world's record of what is held, given up and put down.

use super::{FLOAT, LOCATION, TEXT};
use crate::bt::{ActionSpec, ArgSpec, ArgType, OutputSpec, ValueType};

/// `held` once an instrument is down: empty (nothing held).
const LET_GO: &[OutputSpec] = &[OutputSpec {
    name: "held",
    ty: crate::world::types::ITEM,
    doc: "empty once the instrument is down (nothing held)",
}];

/// `release`: its signature, which `check` validates missions against.
pub const RELEASE: ActionSpec = ActionSpec {
    name: "release",
    doc: "Releases whatever the gripper holds, with the demagnetizing waveform I = I0·e^(−t)·cos(ωt).",
    args: &[],
    outputs: LET_GO,
    shorthand: None,
};

/// `deliver`: its signature, which `check` validates missions against.
pub const DELIVER: ActionSpec = ActionSpec {
    name: "deliver",
    doc: "Places the held instrument in the destination's bin for its kind and releases it with the demagnetizing waveform, again stronger and with a small shake while the load cell says it is still stuck (up to `releases` times). The robot must be at the destination (navigate there first).",
    args: &[
        ArgSpec::required("at", LOCATION, "the destination"),
        ArgSpec::maybe(
            "bin",
            TEXT,
            "the bin; the one for the instrument's kind when not given",
        ),
        RELEASES_ARG,
    ],
    outputs: LET_GO,
    shorthand: Some("at"),
};

/// `place`: its signature, which `check` validates missions against.
pub const PLACE: ActionSpec = ActionSpec {
    name: "place",
    doc: "Puts the held instrument down here (a staging area or a bin) and releases it with the demagnetizing waveform, again stronger and with a small shake while the load cell says it is still stuck (up to `releases` times).",
    args: &[
        ArgSpec::maybe(
            "bin",
            TEXT,
            "the bin to place into; the one for the instrument's kind when not given",
        ),
        RELEASES_ARG,
        ArgSpec::optional(
            "onto_pile",
            ArgType::Value(ValueType::Bool),
            "false",
            "put it back where it was picked, on purpose (check refuses a place there otherwise)",
        ),
    ],
    outputs: LET_GO,
    shorthand: Some("bin"),
};

/// `set_aside`: its signature, which `check` validates missions against.
pub const SET_ASIDE: ActionSpec = ActionSpec {
    name: "set_aside",
    doc: "Puts the held instrument in the exception bin here (a location of `kind: exceptions`) for a person to look at, recording why: the summary, `--json`, `serve`'s journal and VDA 5050's state list it. Releases as `place` does. An instrument whose code could not be read (`identify: { unknown: true }`) has that as its reason unless `reason` says more.",
    args: &[
        ArgSpec::maybe(
            "reason",
            TEXT,
            "why it is set aside (for an instrument with no readable code, that)",
        ),
        RELEASES_ARG,
    ],
    outputs: LET_GO,
    shorthand: Some("reason"),
};

/// `releases:` of `place` and `deliver` (`grip::RELEASES`).
const RELEASES_ARG: ArgSpec = ArgSpec::optional(
    "releases",
    ArgType::Count,
    "3",
    "waveforms to try before an instrument stuck to the magnet fails the place",
);

/// `pick`: its signature, which `check` validates missions against.
pub const PICK: ActionSpec = ActionSpec {
    name: "pick",
    doc: "Picks the identified `target` with the electromagnetic gripper: above the point at the approach height, down until contact force, energize at the instrument's calibrated current, lift, verify by load cell (its weight, and nearer it than any other instrument identify saw: otherwise the magnet took another, which is put back) and by the gripper camera (`verify`). Retries the same instrument, then fails so identify moves on.",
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
            crate::grip::APPROACH,
            "height above the pick point before descending, m",
        ),
        ArgSpec::optional(
            "look",
            ArgType::Value(ValueType::Bool),
            "true",
            "above the point, look with the gripper camera where the gripper truly is (its picture registered on identify's) and aim again if the arm is out of calibration; later picks aim corrected. Skipped on a robot without a gripper camera and after `align`",
        ),
        ArgSpec::optional(
            "verify",
            ArgType::Value(ValueType::Bool),
            "true",
            "lifted and weighed, look with the gripper camera at what hangs under the magnet: its code when it reads, else its shape against the template and against every instrument beside it the magnet could have taken; another one, or one it cannot tell, is put back and the attempt fails. Skipped on a robot without a gripper camera",
        ),
    ],
    outputs: &[OutputSpec {
        name: "held",
        ty: crate::world::types::ITEM,
        doc: "the instrument in the gripper",
    }],
    shorthand: None,
};

/// `pick`: the pick manoeuvre on `target`, `attempts` times on the same instrument.
pub(super) struct Pick {
    pub(super) man: Option<crate::grip::PickManoeuvre>,
    pub(super) attempt: u32,
    /// What identify chose, read once when the pick starts.
    pub(super) target: Option<super::target::Target>,
    /// How the instrument meant hangs under the magnet, once the camera confirmed it.
    pub(super) hangs: Option<Hangs>,
}

impl<R: crate::robot::Robot> crate::bt::Action<super::RobotWorld<R>> for Pick {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        if let Some(h) = &cx.world.grip.held {
            return cx.fail(format!("the gripper already holds {}", h.instance));
        }
        let t = match super::target::Target::read(cx) {
            Ok(t) => t,
            Err(why) => return cx.fail(format!("nothing to pick: {why}")),
        };
        self.attempt = 1;
        let now = cx.now.as_secs_f64();
        self.man = match Self::manoeuvre(cx, &t, now) {
            Ok(m) => Some(m),
            Err(e) => return cx.fail(e),
        };
        cx.note(format!(
            "picking {} at ({:.3}, {:.3}), attempt 1",
            t.instance, t.x, t.y
        ));
        self.target = Some(t);
        self.running(cx)
    }

    fn running(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let now = cx.now.as_secs_f64();
        let (Some(man), Some(t)) = (self.man.as_mut(), self.target.clone()) else {
            return cx.fail("pick was not started");
        };
        let here = cx
            .world
            .nav
            .location_here()
            .map(|l| l.name.clone())
            .unwrap_or_default();
        if man.hovering() {
            let aimed = man.aimed_at();
            match super::handeye::look(cx.world, &here) {
                Some(Ok(look)) => {
                    let e = learn(&mut cx.world.grip, look.error);
                    let aim = [t.x - e[0], t.y - e[1]];
                    let moved = (aim[0] - aimed[0]).hypot(aim[1] - aimed[1]);
                    if moved > 0.001 {
                        cx.note(format!(
                            "the gripper camera sees the arm {:.1} mm {}, {:.1} mm {} of where it reports (correlation {:.2}): aiming {:.1} mm over",
                            look.error[0].abs() * 1000.0,
                            if look.error[0] >= 0.0 { "ahead" } else { "behind" },
                            look.error[1].abs() * 1000.0,
                            if look.error[1] >= 0.0 { "left" } else { "right" },
                            look.score,
                            moved * 1000.0
                        ));
                        man.aim(aim, now);
                    } else {
                        man.descend(now);
                    }
                }
                Some(Err(why)) => {
                    cx.note(format!("{why}: going down as aimed"));
                    man.descend(now);
                }
                None => man.descend(now),
            }
        }
        if man.seeing() {
            match check_held(cx.world, &t, &here) {
                Some((super::verify::Verdict::Same(how), hangs)) => {
                    cx.note(format!("the gripper camera: {} {how}", t.instance));
                    self.hangs = hangs;
                    man.confirm(now);
                }
                Some((super::verify::Verdict::Other(_, why), _))
                | Some((super::verify::Verdict::Unsure(why), _)) => {
                    man.reject(
                        format!("the gripper camera: what the magnet holds {why}"),
                        now,
                    );
                }
                None => man.confirm(now),
            }
        }
        let step = man.step(&mut cx.world.robot, now);
        let (id, instance) = (t.id.clone(), t.instance.clone());
        match step {
            crate::grip::Step::Running => crate::bt::Status::Running,
            crate::grip::Step::Done => {
                self.man = None;
                cx.world.grip.current_a = t.current_a;
                cx.world.grip.held = Some(crate::grip::Held {
                    id: id.clone(),
                    instance: instance.clone(),
                    kind: t.kind.clone(),
                    // Unknown by its code: what the load cell weighed.
                    weight_g: if t.known() {
                        t.weight_g
                    } else {
                        cx.world.robot.load_cell()
                    },
                    current_a: t.current_a,
                    from: here.clone(),
                    hangs: self.hangs.take(),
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
                let attempts = match cx.count("attempts") {
                    Ok(n) => n,
                    Err(e) => return cx.fail(e),
                };
                if self.attempt < attempts {
                    self.attempt += 1;
                    cx.note(format!("{why}; attempt {} on {instance}", self.attempt));
                    self.man = match Self::manoeuvre(cx, &t, now) {
                        Ok(m) => Some(m),
                        Err(e) => return cx.fail(e),
                    };
                    return crate::bt::Status::Running;
                }
                self.man = None;
                let px = [t.cx, t.cy];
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
                    "{why} after {} on {instance}",
                    crate::diag::count(self.attempt as usize, "attempt", "attempts")
                ))
            }
        }
    }

    fn halt(&mut self, cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>) {
        if self.man.take().is_some() {
            safe_release(cx);
        }
    }
}

impl Pick {
    fn manoeuvre<R: crate::robot::Robot>(
        cx: &crate::bt::ActionContext<'_, super::RobotWorld<R>>,
        t: &super::target::Target,
        now: f64,
    ) -> Result<crate::grip::PickManoeuvre, String> {
        // `approach` is declared with the seed's h as its default: the builder fills it.
        let cfg = crate::grip::GripConfig {
            approach_m: cx.number("approach")?,
            ..crate::grip::GripConfig::default()
        };
        let others = cx
            .world
            .grip
            .seen_g
            .iter()
            .filter(|(id, _)| *id != t.id)
            .cloned()
            .collect();
        // Aimed where the gripper truly goes, as far as looks have measured; `align` has
        // already put the point where the gripper camera saw it.
        let e = match (&cx.world.grip.arm_error, t.aligned) {
            (Some((e, _)), false) => *e,
            _ => [0.0, 0.0],
        };
        let man = crate::grip::PickManoeuvre::new(
            [t.x - e[0], t.y - e[1]],
            t.current_a,
            t.weight_g,
            cfg,
            now,
        )
        .with_others(others);
        // An instrument whose code could not be read weighs what any of the library's may.
        let man = match (t.known(), &cx.world.nav.ward.library) {
            (false, Some(lib)) => {
                let w = lib.instruments.iter().map(|i| i.weight_g);
                let lo = w.clone().fold(f64::INFINITY, f64::min);
                let hi = w.fold(0.0, f64::max);
                man.with_others(Vec::new()).weighing_between(lo.min(hi), hi)
            }
            _ => man,
        };
        let man = if cx.flag("look")? && !t.aligned {
            man.looking()
        } else {
            man
        };
        let camera = cx
            .world
            .robot
            .geometry()
            .arm
            .as_ref()
            .is_some_and(|a| a.camera.is_some());
        Ok(if cx.flag("verify")? && camera {
            man.checking()
        } else {
            man
        })
    }
}

/// How an instrument hangs under the magnet: its side up, and magnet-relative metres → its
/// template's pixels (`grip::Held::hangs`).
type Hangs = (String, [[f64; 3]; 2]);

/// How far beside the pick point an instrument the magnet could have taken instead may lie,
/// metres.
const NEIGHBOUR_M: f64 = 0.025;

/// The gripper camera's look at what hangs under the magnet after a pick of `t`: the verdict,
/// and how the instrument meant hangs (for a later `verify`). `None` when there is nothing to
/// look with or compare with (no gripper camera, no picture of this tray from identify).
fn check_held<R: crate::robot::Robot>(
    w: &mut super::RobotWorld<R>,
    t: &super::target::Target,
    here: &str,
) -> Option<(super::verify::Verdict, Option<Hangs>)> {
    use super::verify;
    let geometry = w.robot.geometry();
    let cam = geometry.arm.as_ref()?.camera.clone()?;
    let tray_cam = geometry.camera.clone()?;
    let lib = w.nav.ward.library.clone()?;
    let shot = w.tray_shot.as_ref().filter(|s| s.location == here)?;
    let (picture, found) = (shot.picture.clone(), shot.found.clone());
    let meant = found.iter().find(|f| f.id == t.instance)?;
    let at = [t.x, t.y];
    let touch = [t.u, t.v];
    let mut hyps = vec![verify::hypothesis(&tray_cam, at, touch, meant)?];
    let reach = NEIGHBOUR_M * 1000.0 / tray_cam.mm_per_px;
    for f in found.iter().filter(|f| f.id != t.instance) {
        if let Some(p) = verify::nearest_point(&lib, f, touch, reach)
            && let Some(h) = verify::hypothesis(&tray_cam, at, p, f)
        {
            hyps.push(h);
        }
    }
    let pos = w.robot.arm_position()?;
    let view = match w.robot.capture_arm() {
        Ok(v) => v,
        Err(e) => {
            return Some((
                verify::Verdict::Unsure(format!("cannot be seen ({e})")),
                None,
            ));
        }
    };
    // Where the magnet truly is, as far as the looks have measured the arm.
    let e = w.grip.arm_error.map_or([0.0, 0.0], |(e, _)| e);
    let behind = verify::Behind {
        picture: &picture,
        camera: &tray_cam,
    };
    let verdict = verify::judge(
        &lib,
        &cam,
        &view,
        [pos[0] + e[0], pos[1] + e[1]],
        pos[2],
        Some(&behind),
        &hyps,
        verify::MIN_MATCH,
    );
    let hangs = hyps.first().map(|h| (h.side.clone(), h.to_template.0));
    Some((verdict, hangs))
}

/// Folds a look's measurement of the arm's error into the running mean; the mean it gives.
fn learn(grip: &mut crate::grip::GripState, error: [f64; 2]) -> [f64; 2] {
    let (mean, n) = grip.arm_error.unwrap_or(([0.0, 0.0], 0));
    let k = f64::from(n) + 1.0;
    let mean = [
        mean[0] + (error[0] - mean[0]) / k,
        mean[1] + (error[1] - mean[1]) / k,
    ];
    grip.arm_error = Some((mean, n.saturating_add(1)));
    mean
}

/// Halting while the magnet may be on: the demagnetizing release runs on from the next tick
/// (the world steps it), so the robot is left safe.
fn safe_release<R: crate::robot::Robot>(
    cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
) {
    let now = cx.now.as_secs_f64();
    cx.world.grip.begin_release(now);
}

/// `place` and `deliver`: the held instrument into a bin here (or onto the table where there are
/// no bins).
pub(super) struct Place {
    pub(super) man: Option<crate::grip::PlaceManoeuvre>,
    pub(super) deliver: bool,
    /// `set_aside`: into the exception bin here.
    pub(super) aside: bool,
    pub(super) to: (String, String),
    /// `set_aside`'s reason, once started.
    pub(super) reason: Option<String>,
}

impl<R: crate::robot::Robot> crate::bt::Action<super::RobotWorld<R>> for Place {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let Some(held) = cx.world.grip.held.clone() else {
            return cx.fail("the gripper holds nothing to place");
        };
        let Some(loc) = cx.world.nav.location_here().cloned() else {
            return cx.fail("not at a location: navigate to one first");
        };
        self.reason = None;
        if self.aside {
            if loc.kind != crate::world::LocationKind::Exceptions {
                return cx.fail(format!(
                    "{} is a {} location, not an exception bin: navigate to one (`kind: exceptions` in locations.yaml) first",
                    loc.name,
                    loc.kind.name()
                ));
            }
            let given = cx.text("reason").filter(|r| !r.trim().is_empty());
            self.reason = Some(match given {
                Some(r) => r,
                None if held.id == super::target::UNKNOWN => "no readable code".to_string(),
                None => "set aside by the mission".to_string(),
            });
        }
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
        let spot = if self.aside || loc.bins.is_empty() {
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
        let cfg = crate::grip::GripConfig {
            releases: match cx.count("releases") {
                Ok(n) => n.min(100),
                Err(e) => return cx.fail(e),
            },
            ..crate::grip::GripConfig::default()
        };
        self.man = Some(crate::grip::PlaceManoeuvre::new(
            spot,
            held.current_a,
            cfg,
            now,
        ));
        self.running(cx)
    }

    fn running(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let now = cx.now.as_secs_f64();
        let Some(man) = self.man.as_mut() else {
            return cx.fail("place was not started");
        };
        match man.step(&mut cx.world.robot, now) {
            crate::grip::Step::Running => crate::bt::Status::Running,
            crate::grip::Step::Done => {
                let releases = man.releases();
                self.man = None;
                if releases > 1 {
                    cx.note(format!(
                        "stuck to the magnet; freed by release {releases} (stronger, with a shake)"
                    ));
                }
                let held = cx.world.grip.held.take();
                cx.world.grip.current_a = 0.0;
                let (to, bin) = self.to.clone();
                if let Some(h) = held {
                    cx.note(if let Some(why) = &self.reason {
                        format!("set {} aside at {to}: {why}", describe(&h))
                    } else if bin.is_empty() {
                        format!("set {} down at {to}", h.instance)
                    } else {
                        format!("placed {} in the {bin} bin at {to}", h.instance)
                    });
                    cx.world.grip.deliveries.push(crate::grip::Delivery {
                        id: h.id,
                        to,
                        bin,
                        on_halt: false,
                        set_aside: self.reason.clone(),
                    });
                }
                if let Err(e) = cx.set("held", rhai::Dynamic::from(String::new())) {
                    return cx.fail(e);
                }
                crate::bt::Status::Success
            }
            crate::grip::Step::Failed(why) => {
                self.man = None;
                cx.fail(why)
            }
        }
    }

    fn halt(&mut self, cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>) {
        let Some(man) = self.man.take() else {
            return;
        };
        if man.letting_go() {
            // Over the bin with the release under way: finish it; the instrument is put down
            // where it was meant to go.
            let held = cx.world.grip.held.clone();
            safe_release(cx);
            if let Some(h) = held {
                let (to, bin) = self.to.clone();
                cx.world.grip.deliveries.push(crate::grip::Delivery {
                    id: h.id,
                    to,
                    bin,
                    on_halt: true,
                    set_aside: self.reason.clone(),
                });
            }
        } else if cx.world.on_halt == crate::grip::OnHalt::Release {
            safe_release(cx);
        } else {
            keep_holding(cx);
        }
    }
}

/// A held instrument as a person reads it: its name, or what it weighed when its code could not
/// be read.
fn describe(h: &crate::grip::Held) -> String {
    if h.id == super::target::UNKNOWN {
        format!("an unidentified instrument ({:.0} g)", h.weight_g)
    } else {
        h.instance.clone()
    }
}

/// Halted before letting go: the instrument stays held (the magnet at its holding current),
/// the arm stops where it is.
fn keep_holding<R: crate::robot::Robot>(
    cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
) {
    if let Some(h) = &cx.world.grip.held {
        let i = h.current_a;
        cx.world.robot.set_magnet(i);
        cx.world.grip.current_a = i;
        if let Some(at) = cx.world.robot.arm_position() {
            let _ = cx.world.robot.move_arm(at);
        }
    }
}

/// `release`: the demagnetizing waveform, wherever the gripper is.
pub(super) struct ReleaseNow(pub(super) Option<crate::grip::Release>);

impl<R: crate::robot::Robot> crate::bt::Action<super::RobotWorld<R>> for ReleaseNow {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let i0 = cx.world.grip.release_current();
        self.0 = Some(crate::grip::Release::new(
            i0,
            cx.now.as_secs_f64(),
            &crate::grip::GripConfig::default(),
        ));
        self.running(cx)
    }

    fn running(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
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
                .nav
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
                on_halt: false,
                set_aside: None,
            });
        }
        if let Err(e) = cx.set("held", rhai::Dynamic::from(String::new())) {
            return cx.fail(e);
        }
        crate::bt::Status::Success
    }

    fn halt(&mut self, cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>) {
        if self.0.take().is_some() {
            if cx.world.grip.held.is_some() && cx.world.on_halt != crate::grip::OnHalt::Release {
                // Halted mid-waveform: take hold again rather than let go here.
                keep_holding(cx);
            } else {
                safe_release(cx);
            }
        }
    }
}

/// `verify`: its signature, which `check` validates missions against.
pub const VERIFY: ActionSpec = ActionSpec {
    name: "verify",
    doc: "Looks with the gripper camera at what hangs under the magnet and checks it is the instrument the pick took: its code when it reads, else its shape against its template as the pick saw it hang. Fails with what it saw otherwise (the instrument stays held: `set_aside` or `release` it). Fails when nothing is held or the robot has no gripper camera.",
    args: &[ArgSpec::optional(
        "min_match",
        FLOAT,
        "0.5",
        "the least correlation of the picture with the template that counts as the same instrument, 0 to 1",
    )],
    outputs: &[],
    shorthand: None,
};

/// `verify`: the gripper camera's look at what the magnet holds.
pub(super) struct Verify;

impl<R: crate::robot::Robot> crate::bt::Action<super::RobotWorld<R>> for Verify {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        use super::verify::{self, Verdict};
        let min = match cx.number("min_match") {
            Ok(m) if (0.0..=1.0).contains(&m) => m,
            Ok(m) => return cx.fail(format!("min_match {m}: a correlation is from 0 to 1")),
            Err(e) => return cx.fail(e),
        };
        let Some(h) = cx.world.grip.held.clone() else {
            return cx.fail("nothing to verify: the gripper holds nothing");
        };
        let geometry = cx.world.robot.geometry().clone();
        let Some(cam) = geometry.arm.as_ref().and_then(|a| a.camera.clone()) else {
            return cx.fail("this robot has no camera in its gripper");
        };
        let Some(lib) = cx.world.nav.ward.library.clone() else {
            return cx.fail("the ward has no template library to compare with");
        };
        let Some((side, to_template)) = h.hangs.clone() else {
            return cx.fail(format!(
                "{} was not seen hanging when it was picked (a pick with `verify: false`, or no gripper camera then): nothing to compare with",
                h.instance
            ));
        };
        let Some(pos) = cx.world.robot.arm_position() else {
            return cx.fail("this robot has no arm");
        };
        let view = match cx.world.robot.capture_arm() {
            Ok(v) => v,
            Err(e) => return cx.fail(format!("the gripper camera: {e}")),
        };
        let here = cx
            .world
            .nav
            .location_here()
            .map(|l| l.name.clone())
            .unwrap_or_default();
        let e = cx.world.grip.arm_error.map_or([0.0, 0.0], |(e, _)| e);
        let tray_cam = geometry.camera.clone();
        let shot = cx
            .world
            .tray_shot
            .as_ref()
            .filter(|s| s.location == here && !here.is_empty())
            .map(|s| s.picture.clone());
        let behind = match (&shot, &tray_cam) {
            (Some(p), Some(c)) => Some(verify::Behind {
                picture: p,
                camera: c,
            }),
            _ => None,
        };
        let hyp = verify::Hypothesis {
            instance: h.instance.clone(),
            id: h.id.clone(),
            side,
            to_template: crate::vision::geometry::Affine(to_template),
        };
        match verify::judge(
            &lib,
            &cam,
            &view,
            [pos[0] + e[0], pos[1] + e[1]],
            pos[2],
            behind.as_ref(),
            &[hyp],
            min,
        ) {
            Verdict::Same(how) => {
                cx.note(format!("the gripper camera: {} {how}", h.instance));
                crate::bt::Status::Success
            }
            Verdict::Other(_, why) | Verdict::Unsure(why) => {
                cx.fail(format!("the gripper camera: what the magnet holds {why}"))
            }
        }
    }

    fn running(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        self.start(cx)
    }

    fn halt(&mut self, _cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>) {}
}
