//! The gripper camera's look before a pick descends: where the gripper truly is over the tray,
//! found by registering its picture on the tray camera's picture that `identify` took
//! (`vision::handeye`). An arm out of calibration by millimetres misses a thin instrument every
//! time at the same point; the look measures the error so the pick (and every later one) aims
//! where the gripper really goes.

use super::RobotWorld;
use crate::robot::Robot;

/// How far from where the arm reports the look searches, metres (a quarter of the gripper
/// camera's narrower view at the approach height).
const REACH_M: f64 = 0.015;
/// The least correlation a look is believed at.
const MIN_SCORE: f64 = 0.6;
/// How much better than anywhere else a quarter of the reach away the best shift must score.
const MIN_MARGIN: f64 = 0.05;

/// What a look measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Look {
    /// Where the gripper truly is minus where the arm reports (robot frame, metres).
    pub error: [f64; 2],
    /// The registration's correlation.
    pub score: f64,
}

/// Looks down with the gripper camera from where the arm is now. `None` when the robot has
/// nothing to look with (no gripper camera, no tray camera, no picture of this tray); `Err`
/// when it looked and could not tell.
pub(super) fn look<R: Robot>(w: &mut RobotWorld<R>, here: &str) -> Option<Result<Look, String>> {
    let geometry = w.robot.geometry();
    let cam = geometry.arm.as_ref()?.camera.clone()?;
    let tray_cam = geometry.camera.clone()?;
    let shot = w.tray_shot.as_ref().filter(|s| s.location == here)?;
    let picture = shot.picture.clone();
    let pos = w.robot.arm_position()?;
    let view = match w.robot.capture_arm() {
        Ok(v) => v,
        Err(e) => return Some(Err(format!("the gripper camera: {e}"))),
    };
    let depth = (pos[2] + cam.lens_m).max(0.01);
    let px_m = depth / cam.focal_px;
    let step_m = REACH_M / 12.0;
    let samples = crate::vision::handeye::samples(
        &view,
        4,
        (step_m / px_m).round().max(1.0) as usize,
        |px| {
            let off = cam.to_robot_offset(cam.normalised(px), depth);
            tray_cam.to_pixel([pos[0] + off[0], pos[1] + off[1]])
        },
    );
    // How a shift of the gripper moves the tray picture's pixel, per metre.
    let d = 0.001;
    let (Some(p0), Some(px), Some(py)) = (
        tray_cam.to_pixel([pos[0], pos[1]]),
        tray_cam.to_pixel([pos[0] + d, pos[1]]),
        tray_cam.to_pixel([pos[0], pos[1] + d]),
    ) else {
        return Some(Err("the gripper is outside the tray camera's view".into()));
    };
    let jac = [
        [(px[0] - p0[0]) / d, (py[0] - p0[0]) / d],
        [(px[1] - p0[1]) / d, (py[1] - p0[1]) / d],
    ];
    let Some(found) = crate::vision::handeye::register(&picture, &samples, jac, REACH_M) else {
        return Some(Err(
            "the gripper camera's picture shows too little of the tray to register".into(),
        ));
    };
    if found.score < MIN_SCORE || found.score - found.runner_up < MIN_MARGIN {
        return Some(Err(format!(
            "the gripper camera's picture matches the tray's too weakly (correlation {:.2}, {:.2} elsewhere)",
            found.score, found.runner_up
        )));
    }
    Some(Ok(Look {
        error: found.shift,
        score: found.score,
    }))
}
