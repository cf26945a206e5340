//! `align`: image-based visual servoing of the gripper camera onto the target's code.

use super::RobotWorld;
use super::target::Target;
use super::{DURATION, FLOAT};
use crate::bt::{ActionContext, Status};
use crate::bt::{ActionSpec, ArgSpec, ArgType, OutputSpec, ValueType};
use crate::robot::{ArmCamera, Robot};

/// `align`: its signature, which `check` validates missions against.
pub const ALIGN: ActionSpec = ActionSpec {
    name: "align",
    doc: "Visual servoing: moves the gripper camera until the target's code corners reach where they must be seen from above its pick point (v = −λ L⁺ e with the point interaction matrix, or the seed's set-based law with `mode: set`; translation only), then corrects the target's pick point. Fails on divergence, a lost code or timeout.",
    args: &[
        ArgSpec::optional("gain", FLOAT, "2.0", "λ of the control law, 1/s"),
        ArgSpec::optional(
            "mode",
            ArgType::Choice(&["ibvs", "set"]),
            "ibvs",
            "`ibvs`: v = −λ L⁺ e, corner to corner; `set`: the seed's set-based (non-vector space) law, the corners as a set, no corner paired with its desired one",
        ),
        ArgSpec::optional(
            "tolerance",
            FLOAT,
            "0.005",
            "feature error (normalised image units, 4 corners) at which it has converged",
        ),
        ArgSpec::optional(
            "height",
            FLOAT,
            crate::grip::APPROACH,
            "the gripper's height above the pick point, m",
        ),
        ArgSpec::optional("timeout", DURATION, "10s", "give up after this long"),
    ],
    outputs: &[OutputSpec {
        name: "target",
        ty: ValueType::Any,
        doc: "the target, its pick point corrected to where the gripper camera saw its code",
    }],
    shorthand: None,
};

/// `align`: servo state.
#[derive(Default)]
pub(super) struct Align {
    /// Where the corners must be seen, normalised image coordinates.
    desired: Vec<[f64; 2]>,
    /// The code to look for.
    text: String,
    /// Phase: false while going above the believed pick point.
    servoing: bool,
    started: f64,
    last: f64,
    first_error: Option<f64>,
    misses: u32,
    steps: u32,
    /// Where the servo began, for the note.
    from: [f64; 2],
    /// `mode: set`: the seed's set-based law, the corners as a set.
    set_based: bool,
}

impl Align {
    /// The gripper camera, if the arm has one.
    fn camera<R: Robot>(w: &RobotWorld<R>) -> Option<ArmCamera> {
        w.robot
            .geometry()
            .arm
            .as_ref()
            .and_then(|a| a.camera.clone())
    }

    fn stop_arm<R: Robot>(w: &mut RobotWorld<R>) {
        if let Some(p) = w.robot.arm_position() {
            let _ = w.robot.move_arm(p);
        }
    }

    /// Converged: the arm stops and the target's pick point is where it stands.
    fn aligned<R: Robot>(
        &self,
        cx: &mut ActionContext<'_, RobotWorld<R>>,
        pos: [f64; 3],
        e: f64,
    ) -> Status {
        Self::stop_arm(cx.world);
        let (dx, dy) = (pos[0] - self.from[0], pos[1] - self.from[1]);
        cx.note(format!(
            "aligned on {} in {} steps: pick point moved by ({:.1}, {:.1}) mm, feature error {e:.4} ({})",
            self.text,
            self.steps,
            dx * 1000.0,
            dy * 1000.0,
            if self.set_based { "set-based" } else { "IBVS" }
        ));
        let mut t = match Target::read(cx) {
            Ok(t) => t,
            Err(why) => return cx.fail(format!("the target changed while aligning: {why}")),
        };
        (t.x, t.y, t.aligned) = (pos[0], pos[1], true);
        match t.write(cx) {
            Ok(()) => Status::Success,
            Err(why) => cx.fail(why),
        }
    }

    /// One servo step: the law's velocity for the corners `s` seen at `depth`, no faster than
    /// the arm goes, for `dt`.
    fn step_arm<R: Robot>(
        &mut self,
        cx: &mut ActionContext<'_, RobotWorld<R>>,
        s: &[[f64; 2]],
        depth: f64,
        dt: f64,
        pos: [f64; 3],
    ) -> Status {
        let gain = match cx.number("gain") {
            Ok(g) => g,
            Err(e) => return cx.fail(e),
        };
        let z = vec![depth; 4];
        let translate = [true, true, true, false, false, false];
        let v = if self.set_based {
            crate::servo::set_velocity(s, &self.desired, &z, gain, translate, Some(dt))
        } else {
            crate::servo::velocity(s, &self.desired, &z, gain, translate)
        };
        let Some(v) = v else {
            Self::stop_arm(cx.world);
            return cx.fail(if self.set_based {
                "the set-based law cannot tell which way to go (D(S) = 0 away from the goal)"
            } else {
                "the interaction matrix has no usable rank"
            });
        };
        let mut vr = ArmCamera::velocity_to_robot([v[0], v[1], v[2]]);
        // No faster than the arm goes.
        let speed = cx
            .world
            .robot
            .geometry()
            .arm
            .as_ref()
            .map_or(0.25, |a| a.speed_mps);
        let n = (vr[0] * vr[0] + vr[1] * vr[1] + vr[2] * vr[2]).sqrt();
        if n > speed {
            vr.iter_mut().for_each(|c| *c *= speed / n);
        }
        self.steps += 1;
        let next = [
            pos[0] + vr[0] * dt,
            pos[1] + vr[1] * dt,
            (pos[2] + vr[2] * dt).max(0.02),
        ];
        if let Err(e) = cx.world.robot.move_arm(next) {
            return cx.fail(format!("the arm: {e}"));
        }
        Status::Running
    }
}

impl<R: Robot> crate::bt::Action<RobotWorld<R>> for Align {
    fn start(&mut self, cx: &mut ActionContext<'_, RobotWorld<R>>) -> Status {
        let Some(cam) = Self::camera(cx.world) else {
            return cx.fail("this robot has no camera in its gripper");
        };
        let t = match Target::read(cx) {
            Ok(t) => t,
            Err(why) => return cx.fail(format!("nothing to align on: {why}")),
        };
        let (x, y, text, corners) = (t.x, t.y, t.code_text, t.code);
        if corners.len() != 4 {
            return cx.fail(if t.by == "shape" {
                "the target was identified by its shape: it has no code for the gripper camera to align on"
            } else {
                "the target's code has no four corners"
            });
        }
        let h = match cx.number("height") {
            Ok(h) => h.clamp(0.02, 0.4),
            Err(e) => return cx.fail(e),
        };
        // Seen from straight above the pick point at height h, a corner at offset (dx, dy)
        // (robot frame) is at normalised x = −dy/Z, y = −dx/Z.
        let z = h + cam.lens_m;
        self.desired = corners
            .iter()
            .map(|c| [-(c[1] - y) / z, -(c[0] - x) / z])
            .collect();
        self.text = text;
        self.set_based = cx.text("mode").is_some_and(|m| m == "set");
        self.servoing = false;
        self.started = cx.now.as_secs_f64();
        self.last = self.started;
        self.first_error = None;
        self.misses = 0;
        self.steps = 0;
        self.from = [x, y];
        if let Err(e) = cx.world.robot.move_arm([x, y, h]) {
            return cx.fail(format!("cannot move the arm above the target: {e}"));
        }
        self.running(cx)
    }

    fn running(&mut self, cx: &mut ActionContext<'_, RobotWorld<R>>) -> Status {
        let now = cx.now.as_secs_f64();
        let dt = (now - self.last).max(1e-3);
        self.last = now;
        let timeout = match cx.number("timeout") {
            Ok(t) => t,
            Err(e) => return cx.fail(e),
        };
        if now - self.started > timeout {
            Self::stop_arm(cx.world);
            return cx.fail(format!(
                "did not converge in {timeout:.1} s ({} steps, feature error {:.4})",
                self.steps,
                self.first_error.unwrap_or(f64::NAN)
            ));
        }
        let Some(pos) = cx.world.robot.arm_position() else {
            return cx.fail("the arm reports no position");
        };
        if !self.servoing {
            let h = match cx.number("height") {
                Ok(h) => h.clamp(0.02, 0.4),
                Err(e) => return cx.fail(e),
            };
            let d = (pos[0] - self.from[0])
                .hypot(pos[1] - self.from[1])
                .hypot(pos[2] - h);
            if d > 0.002 {
                return Status::Running;
            }
            self.servoing = true;
        }
        let Some(cam) = Self::camera(cx.world) else {
            return cx.fail("this robot has no camera in its gripper");
        };
        let img = match cx.world.robot.capture_arm() {
            Ok(i) => i,
            Err(e) => {
                Self::stop_arm(cx.world);
                return cx.fail(format!("the gripper camera: {e}"));
            }
        };
        let seen = crate::vision::datamatrix::read(&img)
            .into_iter()
            .find(|c| c.text == self.text);
        let Some(code) = seen else {
            self.misses += 1;
            if self.misses > 5 {
                Self::stop_arm(cx.world);
                return cx.fail(format!(
                    "lost sight of the code {} in the gripper camera",
                    self.text
                ));
            }
            return Status::Running;
        };
        self.misses = 0;
        let s: Vec<[f64; 2]> = code.corners.iter().map(|c| cam.normalised(*c)).collect();
        let depth = pos[2] + cam.lens_m;
        // As sets, the error is √(W/2): ‖s − s*‖ again when each corner's nearest is its own.
        let e = if self.set_based {
            (crate::servo::set_distance(&s, &self.desired) / 2.0).sqrt()
        } else {
            crate::servo::error(&s, &self.desired)
        };
        let e0 = *self.first_error.get_or_insert(e);
        let tol = match cx.number("tolerance") {
            Ok(t) => t,
            Err(e) => return cx.fail(e),
        };
        if e < tol {
            return self.aligned(cx, pos, e);
        }
        if e > 3.0 * e0.max(tol) {
            Self::stop_arm(cx.world);
            return cx.fail(format!("diverged: feature error {e:.4}, from {e0:.4}"));
        }
        self.step_arm(cx, &s, depth, dt, pos)
    }

    fn halt(&mut self, cx: &mut ActionContext<'_, RobotWorld<R>>) {
        Self::stop_arm(cx.world);
    }
}
