//! The simulated cameras: the tray camera renders the tray the robot stands at (fresh sensor noise
//! each picture), the gripper camera warps a clean picture of the tray, cached per tray state.

use super::{SimRobot, TRAY_VIEW};
use crate::rng::Rng;
use crate::robot::RobotError;

impl SimRobot {
    /// What the tray camera sees now.
    pub(super) fn tray_picture(&mut self) -> Result<image::GrayImage, RobotError> {
        let Some(lib) = self.library.clone() else {
            return Err(RobotError::Fault(
                "the simulator has no template library to draw trays with".into(),
            ));
        };
        // The same test as the arm's reach: the tray the robot stands at.
        let Some(t) = self.tray_here() else {
            let near = self
                .trays
                .iter()
                .map(|t| ((t.pose[0] - self.x).hypot(t.pose[1] - self.y), t))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let Some((d, tray)) = near else {
                return Err(RobotError::Fault(
                    "there is no tray anywhere in this ward".into(),
                ));
            };
            let turn = crate::geom::angle_diff(self.theta, tray.pose[2]).abs();
            return Err(RobotError::Fault(format!(
                "no tray in view: the nearest is at {}, {d:.2} m away{}",
                tray.location,
                if d <= TRAY_VIEW.0 {
                    format!(", and the robot faces {:.0}° off it", turn.to_degrees())
                } else {
                    String::new()
                }
            )));
        };
        // A new picture each time: the same light, fresh sensor noise.
        self.captures += 1;
        let Some(mut shot) = self.trays.get(t).map(|t| t.tray.clone()) else {
            return Err(RobotError::Fault("the simulator lost its tray".into()));
        };
        shot.lighting.seed ^= self.captures.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        crate::vision::scene::render(&lib, &shot)
            .map(|(img, _, _)| img)
            .map_err(RobotError::Fault)
    }

    /// What the gripper camera sees now.
    pub(super) fn gripper_picture(&mut self) -> Result<image::GrayImage, RobotError> {
        let Some(cam) = self.geometry.arm.as_ref().and_then(|a| a.camera.clone()) else {
            return Err(RobotError::Fault(
                "this robot has no camera in its gripper".into(),
            ));
        };
        let Some(lib) = self.library.clone() else {
            return Err(RobotError::Fault(
                "the simulator has no template library to draw trays with".into(),
            ));
        };
        let Some(t) = self.tray_here() else {
            return Err(RobotError::Fault(
                "the gripper's camera sees no tray: the robot is not at one".into(),
            ));
        };
        // The tray as the tray camera would see it, clean (rendered once per state of the tray),
        // looked at from the gripper: the surface is parallel to the image, so the view is a
        // scale and a shift of that picture; then fresh sensor noise.
        let Some(tray) = self.trays.get(t).map(|t| t.tray.clone()) else {
            return Err(RobotError::Fault("the simulator lost its tray".into()));
        };
        let key = tray_key(&tray);
        if self.arm_view.as_ref().is_none_or(|(k, _)| *k != key) {
            let mut clean = tray;
            clean.lighting.noise = 0.0;
            let img = crate::vision::scene::render(&lib, &clean)
                .map(|(img, _, _)| img)
                .map_err(RobotError::Fault)?;
            self.arm_view = Some((key, img));
        }
        let Some((_, top)) = &self.arm_view else {
            unreachable!()
        };
        let tip = self.tip_at(self.gripper.pos);
        let depth = (self.gripper.pos[2] + cam.lens_m).max(0.01);
        let top_px: Vec<f32> = top.as_raw().iter().map(|&v| v as f32).collect();
        let (tw, th) = (top.width() as usize, top.height() as usize);
        self.captures += 1;
        let mut rng = Rng::new(self.captures.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xa2c);
        let mut raw = Vec::with_capacity((cam.width * cam.height) as usize);
        for v in 0..cam.height {
            for u in 0..cam.width {
                let x = cam.normalised([u as f64 + 0.5, v as f64 + 0.5]);
                let off = cam.to_robot_offset(x, depth);
                let p = [tip[0] + off[0], tip[1] + off[1]];
                let g = self
                    .pixel_of(p)
                    .and_then(|q| crate::vision::raster::sample(&top_px, tw, th, q[0], q[1]))
                    .unwrap_or(40.0) as f64;
                raw.push((g + 2.0 * rng.normal()).round().clamp(0.0, 255.0) as u8);
            }
        }
        #[allow(clippy::expect_used)] // `raw` has exactly one value per pixel.
        Ok(image::GrayImage::from_raw(cam.width, cam.height, raw).expect("w*h pixels"))
    }
}

/// What identifies a tray's state for the gripper camera's cache: its instruments and poses.
fn tray_key(t: &crate::vision::scene::Tray) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in &t.placed {
        for v in [p.pose.x, p.pose.y, p.pose.angle, p.z] {
            h = (h ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
        }
        for b in p.id.bytes() {
            h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h ^ t.placed.len() as u64
}
