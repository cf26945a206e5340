//! The robot as errand's logic sees it: sensors and actuators only.
//!
//! Everything above this trait — planning, path following, avoidance, dead reckoning — is errand's
//! own code and runs unchanged against the simulator (`sim::SimRobot`) and a real robot. The
//! trait is deliberately low level: wheel speeds in, encoder ticks, a heading and ultrasonic
//! ranges out, a camera looking down at the tray in front of it, and an arm carrying the compliant
//! electromagnetic gripper (position, contact force, load cell, magnet current).

use std::time::Duration;

pub mod remote;
pub mod truth;
pub mod wire;

pub use truth::TruthSummary;

/// The robot's fixed geometry: what dead reckoning and the sensor model need to know.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    /// Distance between the wheels' contact points, metres.
    pub wheel_base_m: f64,
    /// Wheel radius, metres.
    pub wheel_radius_m: f64,
    /// Encoder ticks per wheel revolution.
    pub ticks_per_rev: u32,
    /// The robot's footprint radius, metres.
    pub radius_m: f64,
    /// Fastest wheel speed, m/s.
    pub max_speed_mps: f64,
    /// The ultrasonic sensors, in the order [`Robot::ultrasonic`] reports them.
    pub sonars: Vec<Sonar>,
    /// The tray camera, if the robot has one.
    pub camera: Option<Camera>,
    /// The arm with the electromagnetic gripper, if the robot has one.
    pub arm: Option<Arm>,
}

/// The arm: it carries the electromagnetic gripper (passive compliance in z and two tilts, a
/// load cell above the magnet) over the work surface in front of the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    /// Gripper speed, m/s.
    pub speed_mps: f64,
    /// Where the gripper rests, robot frame `[x forward, y left, z up]`, metres (z above the
    /// work surface).
    pub rest: [f64; 3],
    /// The strongest magnet current the driver gives, amperes.
    pub max_current_a: f64,
    /// Bin pitch at a destination: bin `i` of `n` lies at `[bin_ahead_m, pitch · (i − (n − 1)/2)]`.
    pub bin_pitch_m: f64,
    /// How far ahead the bins are.
    pub bin_ahead_m: f64,
    /// The camera in the gripper, if it has one.
    pub camera: Option<ArmCamera>,
}

/// A camera in the gripper's axis, looking straight down past the magnet (eye in hand): image
/// up is the robot's forward, image right its right, as for the tray camera.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmCamera {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length, pixels.
    pub focal_px: f64,
    /// How far the lens sits above the magnet's face, metres.
    pub lens_m: f64,
}

impl ArmCamera {
    /// A pixel in normalised image coordinates (unit focal length; x right, y down).
    pub fn normalised(&self, px: [f64; 2]) -> [f64; 2] {
        [
            (px[0] - self.width as f64 / 2.0) / self.focal_px,
            (px[1] - self.height as f64 / 2.0) / self.focal_px,
        ]
    }

    /// The point of the work surface at normalised image coordinates `x` seen from the camera
    /// at depth `depth`, as an offset from the gripper's axis in the robot frame (metres).
    pub fn to_robot_offset(&self, x: [f64; 2], depth: f64) -> [f64; 2] {
        [-x[1] * depth, -x[0] * depth]
    }

    /// A camera velocity (its own frame: x right, y down, z down the optical axis) as a gripper
    /// velocity in the robot frame (x forward, y left, z up).
    pub fn velocity_to_robot(v: [f64; 3]) -> [f64; 3] {
        [-v[1], -v[0], -v[2]]
    }
}

impl Arm {
    /// Where bin `i` of `n` at a location lies in the robot frame (x, y), metres.
    pub fn bin_position(&self, i: usize, n: usize) -> [f64; 2] {
        [
            self.bin_ahead_m,
            self.bin_pitch_m * (i as f64 - (n.max(1) - 1) as f64 / 2.0),
        ]
    }
}

/// The tray camera looking down at the work surface in front of the robot. Without a
/// [`Lens`] its image plane is parallel to the surface and a pixel maps to the robot's frame by
/// a scale and an offset; with one (a calibrated camera), through the lens: undistorted, then
/// projected with the pinhole model onto the surface at the camera's height and tilt. Every
/// pixel → robot frame conversion goes through [`Camera::to_robot`].
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Millimetres of surface per pixel (at the image centre, with a lens).
    pub mm_per_px: f64,
    /// How far ahead of the robot's centre the image centre lies, metres (with a lens: where
    /// the optical axis meets the surface).
    pub ahead_m: f64,
    /// The calibrated lens, if the camera has been calibrated.
    pub lens: Option<Lens>,
}

pub use crate::geom::Lens;

impl Camera {
    /// A pixel (x right, y down; the image's top edge is the far side) in the robot's frame:
    /// metres forward and to the left of its centre.
    pub fn to_robot(&self, px: [f64; 2]) -> [f64; 2] {
        if let Some(lens) = &self.lens
            && let Some([f, l]) = lens.on_surface(lens.normalised(px))
        {
            return [self.ahead_m + f, l];
        }
        self.orthographic(px)
    }

    /// [`Camera::to_robot`] for a camera with no lens: a scale and an offset.
    pub fn orthographic(&self, px: [f64; 2]) -> [f64; 2] {
        let m = self.mm_per_px / 1000.0;
        let (cx, cy) = (self.width as f64 / 2.0, self.height as f64 / 2.0);
        [self.ahead_m + (cy - px[1]) * m, (cx - px[0]) * m]
    }

    /// Where a point of the surface (robot frame, metres) appears in the picture; `None`
    /// behind the camera. The inverse of [`Camera::to_robot`].
    pub fn to_pixel(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        match &self.lens {
            Some(lens) => lens
                .seen_at([p[0] - self.ahead_m, p[1]])
                .map(|n| lens.pixel(n)),
            None => {
                let m = self.mm_per_px / 1000.0;
                let (cx, cy) = (self.width as f64 / 2.0, self.height as f64 / 2.0);
                Some([cx - p[1] / m, cy - (p[0] - self.ahead_m) / m])
            }
        }
    }

    /// A direction in the image (radians, x right, y down) in the robot's frame.
    pub fn angle_to_robot(&self, image_angle: f64) -> f64 {
        // Image x is the robot's −y, image y its −x: a turn of −90° and a mirror.
        let (s, c) = image_angle.sin_cos();
        (-c).atan2(-s)
    }

    /// A direction in the image at pixel `px` in the robot's frame: through the lens when
    /// there is one (a tilted, distorted view turns directions where it bends them).
    pub fn angle_to_robot_at(&self, px: [f64; 2], image_angle: f64) -> f64 {
        if self.lens.is_none() {
            return self.angle_to_robot(image_angle);
        }
        let (s, c) = image_angle.sin_cos();
        let a = self.to_robot(px);
        let b = self.to_robot([px[0] + 10.0 * c, px[1] + 10.0 * s]);
        (b[1] - a[1]).atan2(b[0] - a[0])
    }
}

impl Geometry {
    /// Metres a wheel travels per encoder tick.
    pub fn metres_per_tick(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.wheel_radius_m / self.ticks_per_rev as f64
    }
}

/// One ultrasonic sensor on the robot's rim.
#[derive(Debug, Clone, PartialEq)]
pub struct Sonar {
    /// Its direction relative to the robot's heading, radians (positive: left).
    pub angle: f64,
    /// The full width of its cone, radians.
    pub cone: f64,
    /// Nearest range it reports, metres.
    pub min_m: f64,
    /// Farthest range it reports, metres.
    pub max_m: f64,
}

impl Default for Geometry {
    /// A small hospital robot: 50 cm across, 40 cm wheel base, five sonars from −60° to +60°.
    fn default() -> Self {
        let deg = std::f64::consts::PI / 180.0;
        Geometry {
            wheel_base_m: 0.40,
            wheel_radius_m: 0.05,
            ticks_per_rev: 2048,
            radius_m: 0.25,
            max_speed_mps: 1.0,
            sonars: [-60.0, -30.0, 0.0, 30.0, 60.0]
                .iter()
                .map(|a| Sonar {
                    angle: a * deg,
                    cone: 15.0 * deg,
                    min_m: 0.02,
                    max_m: 4.0,
                })
                .collect(),
            camera: Some(Camera {
                width: 1600,
                height: 1200,
                mm_per_px: 0.3,
                ahead_m: 0.45,
                lens: None,
            }),
            arm: Some(Arm {
                speed_mps: 0.25,
                rest: [0.25, 0.0, 0.30],
                max_current_a: 2.0,
                bin_pitch_m: 0.12,
                bin_ahead_m: 0.45,
                camera: Some(ArmCamera {
                    width: 320,
                    height: 240,
                    focal_px: 400.0,
                    lens_m: 0.03,
                }),
            }),
        }
    }
}

/// Something that went wrong with the robot itself (a lost link, a fault it reports).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotError {
    /// The robot hit something.
    #[error("collision: {0}")]
    Collision(String),
    /// The robot (or its link) does not answer or reports a fault.
    #[error("robot fault: {0}")]
    Fault(String),
}

/// Sensors and actuators of a differential-drive robot.
pub trait Robot {
    /// The robot's geometry.
    fn geometry(&self) -> &Geometry;

    /// Commands the wheel speeds, m/s (positive: forward). The robot limits acceleration.
    fn set_wheels(&mut self, left_mps: f64, right_mps: f64);

    /// Cumulative encoder ticks of the left and right wheels.
    fn encoders(&self) -> (i64, i64);

    /// The heading sensor, radians (it drifts).
    fn heading(&self) -> f64;

    /// The latest range of each sonar, metres, in [`Geometry::sonars`] order (`None`: no echo).
    fn ultrasonic(&self) -> Vec<Option<f64>>;

    /// Lets `dt` of time pass: a simulator steps its physics; a real robot has nothing to do.
    fn advance(&mut self, dt: Duration);

    /// A fault the robot reports (a collision, a lost link), if any, since the last call.
    fn fault(&mut self) -> Option<RobotError>;

    /// The tray camera's picture (grey).
    fn capture(&mut self) -> Result<image::GrayImage, RobotError> {
        Err(RobotError::Fault("this robot has no camera".into()))
    }

    /// The gripper camera's picture (grey), if the arm has a camera.
    fn capture_arm(&mut self) -> Result<image::GrayImage, RobotError> {
        Err(RobotError::Fault(
            "this robot has no camera in its gripper".into(),
        ))
    }

    /// Sends the gripper towards `target` (robot frame, metres; z above the work surface). It
    /// moves at the arm's speed; it stops where it meets something (the compliant joint gives).
    fn move_arm(&mut self, target: [f64; 3]) -> Result<(), RobotError> {
        let _ = target;
        Err(RobotError::Fault("this robot has no arm".into()))
    }

    /// Where the gripper is (robot frame, metres), if the robot has an arm.
    fn arm_position(&self) -> Option<[f64; 3]> {
        None
    }

    /// The contact force on the gripper, newtons (0 in free air).
    fn contact_force(&self) -> f64 {
        0.0
    }

    /// The load cell: grams hanging from the gripper.
    fn load_cell(&self) -> f64 {
        0.0
    }

    /// Sets the electromagnet's current, amperes (negative reverses it).
    fn set_magnet(&mut self, current_a: f64) {
        let _ = current_a;
    }

    /// Stops the wheels at once.
    fn stop(&mut self) {
        self.set_wheels(0.0, 0.0);
    }

    /// Between missions: show the robot the host is still there (and learn whether it is),
    /// without moving it. A link sends `STATE`; a simulator in this process needs nothing.
    fn keep_alive(&mut self) {}

    /// The robot keeps wall-clock time (real hardware): a run paces its ticks to it. A
    /// simulator lets time pass only when told (`advance`).
    fn realtime(&self) -> bool {
        false
    }

    /// The link to the robot is gone for good (a pulled cable, a controller that stopped
    /// answering): the run halts the mission with this reason. Sticky; `None` for a simulator.
    fn lost(&self) -> Option<String> {
        None
    }

    /// Where the robot truly is — only a simulator knows (a real robot: `None`). For traces and
    /// summaries; errand's own logic never reads it.
    fn truth(&self) -> Option<[f64; 3]> {
        None
    }

    /// The true trajectory, sampled every 0.1 s: (t, x, y), if known.
    fn true_trail(&self) -> Vec<(f64, f64, f64)> {
        Vec::new()
    }

    /// The scenario's obstacles that are there at time `t` (a simulator's truth).
    fn scenario_obstacles(&self, t: f64) -> Vec<(String, truth::Shape)> {
        let _ = t;
        Vec::new()
    }

    /// What only a simulator knows at the end of a run, if anything.
    fn truth_summary(&mut self) -> Option<TruthSummary> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_pixels_map_to_the_robot_frame() {
        let cam = Geometry::default().camera.unwrap();
        // The image centre is straight ahead.
        let c = cam.to_robot([800.0, 600.0]);
        assert!((c[0] - 0.45).abs() < 1e-12 && c[1].abs() < 1e-12);
        // Up the image is farther ahead; right in the image is to the robot's right.
        let up = cam.to_robot([800.0, 100.0]);
        assert!((up[0] - (0.45 + 0.15)).abs() < 1e-9 && up[1].abs() < 1e-12);
        let right = cam.to_robot([1300.0, 600.0]);
        assert!((right[1] + 0.15).abs() < 1e-9);
        // Directions: image up is the robot's forward, image right its right.
        let pi = std::f64::consts::PI;
        assert!(cam.angle_to_robot(-pi / 2.0).abs() < 1e-12);
        assert!((cam.angle_to_robot(0.0) + pi / 2.0).abs() < 1e-12);
    }

    fn lens(dist: [f64; 5], tilt_deg: f64) -> Lens {
        let tilt = tilt_deg.to_radians();
        Lens {
            fx: 400.0 / (0.3 * tilt.cos()),
            fy: 400.0 / (0.3 * tilt.cos()),
            cx: 800.0,
            cy: 600.0,
            dist,
            height_m: 0.4,
            tilt,
        }
    }

    #[test]
    fn a_lens_without_distortion_or_tilt_is_the_flat_camera_and_any_lens_inverts() {
        let flat = Geometry::default().camera.unwrap();
        let straight = Camera {
            lens: Some(lens([0.0; 5], 0.0)),
            ..flat.clone()
        };
        let bent = Camera {
            lens: Some(lens([-0.04, 0.01, 0.0008, -0.0005, 0.001], 6.0)),
            ..flat.clone()
        };
        for v in (0..=1200).step_by(150) {
            for u in (0..=1600).step_by(200) {
                let px = [f64::from(u), f64::from(v)];
                let (a, b) = (straight.to_robot(px), flat.to_robot(px));
                assert!(
                    (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-9,
                    "{px:?}: {a:?} {b:?}"
                );
                // Through the lens and back.
                let p = bent.to_robot(px);
                let q = bent.to_pixel(p).unwrap();
                assert!(
                    (q[0] - px[0]).hypot(q[1] - px[1]) < 1e-6,
                    "{px:?} → {p:?} → {q:?}"
                );
                let q = flat.to_pixel(flat.to_robot(px)).unwrap();
                assert!((q[0] - px[0]).hypot(q[1] - px[1]) < 1e-9);
            }
        }
        // Tilted forward, the top of the picture looks farther ahead than a flat camera's.
        let top = bent.to_robot([800.0, 0.0]);
        assert!(top[0] > flat.to_robot([800.0, 0.0])[0] + 0.005, "{top:?}");
        // Directions through a lens with no distortion or tilt are the flat camera's.
        let pi = std::f64::consts::PI;
        for a in [0.0, 0.3, -1.2, pi / 2.0] {
            let d = straight.angle_to_robot_at([300.0, 900.0], a) - flat.angle_to_robot(a);
            assert!(d.sin().atan2(d.cos()).abs() < 1e-6, "{a}");
        }
    }
}
