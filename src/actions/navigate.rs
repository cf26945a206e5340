//! `navigate` and `dock`: the navigator (`nav`) driven one control tick at a time.

use super::{DURATION, FLOAT, WHERE};
use crate::bt::{ActionSpec, ArgSpec};

/// `dock`: its signature, which `check` validates missions against.
pub const DOCK: ActionSpec = ActionSpec {
    name: "dock",
    doc: "Navigates to the robot's dock (`robot.dock` in the location library) and docks.",
    args: &[TIMEOUT, WAIT, SPEED],
    outputs: &[],
    shorthand: None,
};

/// `timeout:` of `navigate` and `dock`.
const TIMEOUT: ArgSpec = ArgSpec::optional("timeout", DURATION, "10min", "give up after this long");
/// `wait:` of `navigate` and `dock`.
const WAIT: ArgSpec = ArgSpec::optional(
    "wait",
    DURATION,
    "5min",
    "how long to wait, getting no nearer, for a blocked way to clear (replanning around it once a second meanwhile, through another door when there is one) before giving up",
);
/// `speed:` of `navigate` and `dock`.
const SPEED: ArgSpec = ArgSpec::optional("speed", FLOAT, "0.5", "cruise speed, m/s");

/// `navigate`: its signature, which `check` validates missions against.
pub const NAVIGATE: ActionSpec = ActionSpec {
    name: "navigate",
    doc: "Plans with jump point search (optimal on the 8-connected grid) from the dead-reckoned pose to the location and follows the path, stopping for and replanning around obstacles the ultrasonic sensors see. Succeeds within tolerance of the goal; fails when no path is left or the time is up.",
    args: &[
        ArgSpec::required(
            "to",
            WHERE,
            "where to go: a name from the location library, or a pose [x, y, theta]",
        ),
        TIMEOUT,
        WAIT,
        SPEED,
    ],
    outputs: &[],
    shorthand: Some("to"),
};

/// `navigate` and `dock` over a robot in a ward.
pub(super) struct Navigate {
    pub(super) nav: Option<crate::nav::Navigator>,
    pub(super) to_dock: bool,
}

impl<R: crate::robot::Robot> crate::bt::Action<super::RobotWorld<R>> for Navigate {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let to = cx.arg("to");
        let (name, goal) = match (self.to_dock, crate::bt::vocabulary::pose_value(&to)) {
            (false, Some(pose)) => (format!("({:.2}, {:.2})", pose[0], pose[1]), pose),
            _ => {
                let name = if self.to_dock {
                    cx.world.nav.ward.dock.clone()
                } else {
                    to.into_string().unwrap_or_default()
                };
                let Some(loc) = cx.world.nav.ward.location(&name) else {
                    return cx.fail(format!("unknown location `{name}`"));
                };
                (name, loc.pose)
            }
        };
        let limits = match (cx.number("timeout"), cx.number("wait"), cx.number("speed")) {
            (Ok(timeout_s), Ok(wait_s), Ok(speed)) => crate::nav::Limits {
                timeout_s,
                wait_s,
                speed,
            },
            (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => return cx.fail(e),
        };
        let now = cx.now.as_secs_f64();
        match crate::nav::Navigator::start(
            &cx.world.robot,
            &mut cx.world.nav,
            goal,
            &name,
            limits,
            now,
        ) {
            Ok(nav) => {
                cx.note(format!(
                    "to {name}: {:.1} m planned",
                    nav.distance_left(&cx.world.nav)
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
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        let Some(nav) = self.nav.as_mut() else {
            return cx.fail("navigate was not started");
        };
        let fixes = cx.world.nav.log.fixes.len();
        let step = nav.step(&mut cx.world.robot, &mut cx.world.nav, cx.now.as_secs_f64());
        if let Some((_, s)) = cx.world.nav.log.fixes.get(fixes).copied() {
            cx.note(format!(
                "at the goal the sonars see the walls {:.2} m from where the estimate puts them: corrected by ({:+.2}, {:+.2}) m, driving the rest",
                s[0].hypot(s[1]),
                s[0],
                s[1]
            ));
        }
        match step {
            crate::nav::NavStep::Running => crate::bt::Status::Running,
            crate::nav::NavStep::Arrived => {
                self.nav = None;
                cx.world.nav.log.distance_left = None;
                crate::bt::Status::Success
            }
            crate::nav::NavStep::Failed(why) => {
                self.nav = None;
                cx.world.nav.log.distance_left = None;
                cx.fail(why)
            }
        }
    }

    fn halt(&mut self, cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>) {
        self.nav = None;
        cx.world.nav.log.distance_left = None;
        cx.world.robot.stop();
    }
}
