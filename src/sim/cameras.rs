//! The simulated cameras: the tray camera shows the tray the robot stands at — drawn once per
//! state of the tray (its contents and light), fresh sensor noise on each picture — and the
//! gripper camera warps the same clean picture.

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
        // A new picture each time: the same tray and light, fresh sensor noise.
        self.captures += 1;
        let sigma = self.trays.get(t).map_or(0.0, |t| t.tray.lighting.noise);
        let seed = self.captures.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x7a1;
        let view = self.clean_view(&lib, t)?;
        // Through the lens when the camera is calibrated, else the flat picture itself.
        let plane = view.lensed.as_ref().unwrap_or(&view.plane);
        Ok(if sigma > 0.0 {
            crate::vision::scene::with_noise(plane, sigma, seed)
        } else {
            plane.to_gray()
        })
    }

    /// The flat picture of the surface as a calibrated tray camera sees it: each pixel's ray
    /// through the lens (distortion and tilt) met with the surface, sampled there; `None` for a
    /// camera without a lens.
    fn through_lens(
        &mut self,
        flat: &crate::vision::raster::Plane,
    ) -> Option<crate::vision::raster::Plane> {
        let cam = self.geometry.camera.clone()?;
        cam.lens.as_ref()?;
        let map = match &self.lens_map {
            Some(m) => m.clone(),
            None => {
                let mut m = Vec::with_capacity((cam.width * cam.height) as usize);
                for v in 0..cam.height {
                    for u in 0..cam.width {
                        let p = cam.to_robot([f64::from(u) + 0.5, f64::from(v) + 0.5]);
                        let q = self.pixel_of(p).unwrap_or([-1e6, -1e6]);
                        m.push([q[0] as f32, q[1] as f32]);
                    }
                }
                let m = std::sync::Arc::new(m);
                self.lens_map = Some(m.clone());
                m
            }
        };
        // Beyond the flat picture lies more of the same tray surface: its nearest edge.
        let edge = |q: f32, n: usize| f64::from(q).clamp(0.5, n as f64 - 0.5);
        let px = map
            .iter()
            .map(|q| {
                flat.sample(edge(q[0], flat.w), edge(q[1], flat.h))
                    .unwrap_or(0.0)
            })
            .collect();
        Some(crate::vision::raster::Plane {
            w: cam.width as usize,
            h: cam.height as usize,
            px,
        })
    }

    /// The clean picture of tray `t` as it is now, drawn when the tray changed since the last.
    fn clean_view(
        &mut self,
        lib: &crate::vision::library::Library,
        t: usize,
    ) -> Result<&View, RobotError> {
        let Some(tray) = self.trays.get(t).map(|t| &t.tray) else {
            return Err(RobotError::Fault("the simulator lost its tray".into()));
        };
        let key = tray_key(tray);
        if self.view.as_ref().is_none_or(|v| v.key != key) {
            let mut clean = tray.clone();
            clean.lighting.noise = 0.0;
            // Drawn again only around what changed since the last picture (an instrument
            // taken out, put back), when the last picture was of this tray.
            let old = self.view.take().filter(|v| v.tray_index == t);
            let mut updated = None;
            if let Some(mut v) = old
                && crate::vision::scene::update_plane(lib, &v.tray, &mut v.plane, &clean)
                    .map_err(RobotError::Fault)?
            {
                updated = Some(v.plane);
            }
            let plane = match updated {
                Some(p) => p,
                None => {
                    crate::vision::scene::clean_plane(lib, &clean).map_err(RobotError::Fault)?
                }
            };
            let lensed = self.through_lens(&plane);
            self.view = Some(View {
                key,
                tray_index: t,
                tray: clean,
                plane,
                lensed,
                grey: None,
            });
        }
        match &self.view {
            Some(v) => Ok(v),
            None => Err(RobotError::Fault("the simulator lost its tray".into())),
        }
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
        let (tw, th) = {
            let v = self.clean_view(&lib, t)?;
            (v.plane.w, v.plane.h)
        };
        let mut view = self.view.take();
        // What the gripper camera samples: the clean picture as grey levels (made the first
        // time the gripper camera looks at this state of the tray).
        if let Some(v) = view.as_mut().filter(|v| v.grey.is_none()) {
            v.grey = Some(
                v.plane
                    .px
                    .iter()
                    .map(|&g| f32::from(crate::vision::raster::round_u8(g)))
                    .collect(),
            );
        }
        let top_px: &[f32] = view.as_ref().and_then(|v| v.grey.as_deref()).unwrap_or(&[]);
        let tip = self.tip_at(self.gripper.pos);
        let depth = (self.gripper.pos[2] + cam.lens_m).max(0.01);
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
                    .and_then(|q| crate::vision::raster::sample(top_px, tw, th, q[0], q[1]))
                    .unwrap_or(40.0) as f64;
                raw.push((g + 2.0 * rng.normal()).round().clamp(0.0, 255.0) as u8);
            }
        }
        self.view = view;
        #[allow(clippy::expect_used)] // `raw` has exactly one value per pixel.
        Ok(image::GrayImage::from_raw(cam.width, cam.height, raw).expect("w*h pixels"))
    }
}

/// A tray's clean picture (before sensor noise), for the state `key` of the tray.
pub(super) struct View {
    key: u64,
    /// Which of the simulator's trays, as it was.
    tray_index: usize,
    tray: crate::vision::scene::Tray,
    plane: crate::vision::raster::Plane,
    /// `plane` as a calibrated tray camera sees it (distorted, tilted), when it is calibrated.
    lensed: Option<crate::vision::raster::Plane>,
    /// `plane` rounded to grey levels: what the gripper camera's view is warped from (made
    /// when it first looks).
    grey: Option<Vec<f32>>,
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
    let l = &t.lighting;
    for v in [
        l.gain,
        l.gradient[0],
        l.gradient[1],
        l.shadow[0],
        l.shadow[1],
        l.shadow_depth,
        l.blur,
    ] {
        h = (h ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
    }
    for v in [
        l.seed,
        u64::from(l.highlights),
        t.width as u64,
        t.height as u64,
    ] {
        h = (h ^ v).wrapping_mul(0x0100_0000_01b3);
    }
    h ^ t.placed.len() as u64
}
