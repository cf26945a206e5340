//! The simulated robot: differential drive on the ward's map, with the imperfections that make
//! dead reckoning drift — per-wheel slip and encoder noise, a heading sensor whose bias wanders —
//! five ultrasonic sensors ray-cast against the map and the scenario's obstacles, and collisions
//! detected and reported, never passed through.
//!
//! Deterministic: everything random comes from one generator seeded by `--seed`, and time only
//! moves when [`Robot::advance`] is called, in fixed physics steps.
//!
//! Architecture invariant: nothing depends on `sim` but the command line and tests.

mod cameras;
mod gripper;
mod scenario;
pub mod serve;
mod sonar;
mod trays;

use std::time::Duration;

pub use gripper::{GripFaults, Station, THICKNESS_M};
pub use scenario::{
    FORMAT as SCENARIO_FORMAT, Faults, Noise, Obstacle, Scenario, TrayItem, TraySpec,
};
pub use trays::trays_for;

use crate::rng::Rng;
use crate::robot::truth::Shape;
use crate::robot::{Geometry, Robot, RobotError};
use crate::world::OccupancyGrid;

/// Physics step.
const STEP: f64 = 0.01;
/// Wheel acceleration limit, m/s².
pub const WHEEL_ACCEL_MPS2: f64 = 1.5;
const ACCEL: f64 = WHEEL_ACCEL_MPS2;

/// The simulated robot and the world it drives in.
pub struct SimRobot {
    geometry: Geometry,
    map: OccupancyGrid,
    scenario: Scenario,
    rng: Rng,
    /// True pose.
    x: f64,
    y: f64,
    theta: f64,
    /// Commanded and actual wheel speeds.
    cmd: (f64, f64),
    wheel: (f64, f64),
    /// Fixed per-run slip of each wheel (a worn tyre, a soft floor).
    slip: (f64, f64),
    /// Wheel rotation measured by the encoders, in ticks (fractional; reported rounded down).
    ticks: (f64, f64),
    heading_bias: f64,
    time: f64,
    sonar: Vec<Option<f64>>,
    fault: Option<RobotError>,
    collisions: u32,
    distance: f64,
    trail: Vec<(f64, f64, f64)>,
    clearance: crate::world::Clearance,
    /// The walls' range along each sonar ray (sonar by sonar, ray by ray) for the pose whose
    /// bits are first: what the sonars hear of the map while the robot stands there.
    walls_seen: ([u64; 3], Vec<f64>),
    /// Each sonar's ray that met the nearest wall when last cast: cast first next time (the
    /// nearest found first, the others stop there).
    nearest_ray: Vec<usize>,
    trays: Vec<SimTray>,
    library: Option<std::sync::Arc<crate::vision::library::Library>>,
    captures: u64,
    /// The clean picture of the tray last seen, by its state: both cameras' pictures come
    /// from it.
    view: Option<cameras::View>,
    /// With a calibrated tray camera: for each of its pixels, where on the flat picture of
    /// the surface its ray lands (worked out once).
    lens: Option<cameras::Lens>,
    /// The tray camera's next picture, drawn ahead on a spare core while the robot drives.
    ahead: Option<cameras::Ahead>,
    /// Whether pictures are drawn ahead: `None` when there is a spare core.
    ahead_on: Option<bool>,
    /// How many pictures were drawn ahead and taken.
    pictures_ahead: u64,
    gripper: gripper::Gripper,
}

fn geometry_rest() -> [f64; 3] {
    Geometry::default().arm.map_or([0.0; 3], |a| a.rest)
}

/// A tray of instruments at a location: what the camera sees when the robot stands there.
#[derive(Debug, Clone)]
pub struct SimTray {
    /// The location's name.
    pub location: String,
    /// The location's pose (where the robot stands to look at the tray).
    pub pose: [f64; 3],
    /// What lies in it, in camera pixels.
    pub tray: crate::vision::scene::Tray,
}

/// How close (metres) and how square-on (radians) the robot must stand at a tray's location for
/// the camera to see the tray.
const TRAY_VIEW: (f64, f64) = (0.35, 0.5);

impl std::fmt::Debug for SimRobot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimRobot")
            .field("pose", &(self.x, self.y, self.theta))
            .field("time", &self.time)
            .finish()
    }
}

impl SimRobot {
    /// The tray camera calibrated with `lens` (the ward's): its pictures are drawn through it.
    pub fn with_tray_lens(mut self, lens: Option<crate::robot::Lens>) -> Self {
        if let Some(c) = self.geometry.camera.as_mut() {
            c.lens = lens;
        }
        self.lens = None;
        self.view = None;
        self.ahead = None;
        self
    }

    /// A robot at `start` on `map`, in `scenario`, with randomness from `seed`.
    pub fn new(map: OccupancyGrid, start: [f64; 3], scenario: Scenario, seed: u64) -> Self {
        let geometry = Geometry::default();
        let mut rng = Rng::new(seed);
        let n = &scenario.noise;
        let slip = (n.slip * rng.normal(), n.slip * rng.normal());
        let mut robot = SimRobot {
            clearance: map.clearance(),
            walls_seen: ([0; 3], Vec::new()),
            nearest_ray: Vec::new(),
            sonar: vec![None; geometry.sonars.len()],
            geometry,
            map,
            scenario,
            rng,
            x: start[0],
            y: start[1],
            theta: start[2],
            cmd: (0.0, 0.0),
            wheel: (0.0, 0.0),
            slip,
            ticks: (0.0, 0.0),
            heading_bias: 0.0,
            time: 0.0,
            fault: None,
            collisions: 0,
            distance: 0.0,
            trail: Vec::new(),
            trays: Vec::new(),
            library: None,
            captures: 0,
            view: None,
            lens: None,
            ahead: None,
            ahead_on: None,
            pictures_ahead: 0,
            gripper: gripper::Gripper::new(geometry_rest(), seed),
        };
        robot.sense();
        robot
    }

    /// Puts trays at their locations, drawn from `library`.
    pub fn with_trays(
        mut self,
        library: std::sync::Arc<crate::vision::library::Library>,
        trays: Vec<SimTray>,
    ) -> Self {
        self.library = Some(library);
        self.trays = trays;
        self
    }

    /// The trays, as they are now.
    pub fn trays(&self) -> &[SimTray] {
        &self.trays
    }

    /// The true pose `[x, y, theta]` (the simulator's ground truth, which errand's own logic never
    /// sees).
    pub fn true_pose(&self) -> [f64; 3] {
        [self.x, self.y, self.theta]
    }

    /// Metres actually driven.
    pub fn distance_driven(&self) -> f64 {
        self.distance
    }

    /// How many times the robot touched something.
    pub fn collisions(&self) -> u32 {
        self.collisions
    }

    /// Simulated seconds since the start.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The true trajectory, sampled every 0.1 s: (t, x, y).
    pub fn trail(&self) -> &[(f64, f64, f64)] {
        &self.trail
    }

    /// The scenario's obstacles that are there at time `t`, where they are.
    pub fn obstacles_at(&self, t: f64) -> Vec<(String, Shape)> {
        self.scenario
            .obstacles
            .iter()
            .filter_map(|o| o.at(t).map(|s| (o.name.clone(), s)))
            .collect()
    }
}

impl Robot for SimRobot {
    fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    fn set_wheels(&mut self, left_mps: f64, right_mps: f64) {
        let m = self.geometry.max_speed_mps;
        let clean = |v: f64| if v.is_finite() { v.clamp(-m, m) } else { 0.0 };
        self.cmd = (clean(left_mps), clean(right_mps));
    }

    fn encoders(&self) -> (i64, i64) {
        (self.ticks.0.floor() as i64, self.ticks.1.floor() as i64)
    }

    fn heading(&self) -> f64 {
        crate::geom::wrap_angle(self.theta + self.heading_bias)
    }

    fn ultrasonic(&self) -> Vec<Option<f64>> {
        self.sonar.clone()
    }

    fn advance(&mut self, dt: Duration) {
        // Physics in steps of STEP; a period that is no whole number of them (a rate above
        // 100 Hz, or an odd one) is cut into equal shorter steps, so time is never stretched.
        let ratio = dt.as_secs_f64() / STEP;
        let (steps, h) = if ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-9 {
            (ratio.round() as u32, STEP)
        } else {
            let n = ratio.ceil().max(1.0);
            (n as u32, dt.as_secs_f64() / n)
        };
        let noise = self.scenario.noise.clone();
        let per_tick = 1.0 / self.geometry.metres_per_tick();
        for _ in 0..steps {
            // Wheels follow the command within the acceleration limit.
            let dv = ACCEL * h;
            self.wheel.0 += (self.cmd.0 - self.wheel.0).clamp(-dv, dv);
            self.wheel.1 += (self.cmd.1 - self.wheel.1).clamp(-dv, dv);
            // The encoders count wheel rotation; the ground moves less when a wheel slips.
            let (wl, wr) = (self.wheel.0 * h, self.wheel.1 * h);
            self.ticks.0 += wl * per_tick * (1.0 + noise.encoder * self.rng.normal());
            self.ticks.1 += wr * per_tick * (1.0 + noise.encoder * self.rng.normal());
            let gl = wl * (1.0 - self.slip.0.abs() - noise.slip * 0.1 * self.rng.normal().abs());
            let gr = wr * (1.0 - self.slip.1.abs() - noise.slip * 0.1 * self.rng.normal().abs());
            let d = (gl + gr) / 2.0;
            let dth = (gr - gl) / self.geometry.wheel_base_m;
            let mid = self.theta + dth / 2.0;
            let (nx, ny) = (self.x + d * mid.cos(), self.y + d * mid.sin());
            let t = self.time + h;
            if d.abs() > 1e-12
                && let Some(what) = self.touches(nx, ny, t)
            {
                // Never through: the robot stays where it was, its wheels stop.
                self.collisions += 1;
                self.wheel = (0.0, 0.0);
                self.cmd = (0.0, 0.0);
                self.fault = Some(RobotError::Collision(format!(
                    "touched {what} at ({:.2}, {:.2})",
                    self.x, self.y
                )));
            } else {
                self.distance += (nx - self.x).hypot(ny - self.y);
                self.x = nx;
                self.y = ny;
                self.theta = crate::geom::wrap_angle(self.theta + dth);
            }
            self.heading_bias += noise.heading_drift * h.sqrt() * self.rng.normal();
            self.time = t;
            if (self.time * 10.0).round() as i64 != ((self.time - h) * 10.0).round() as i64 {
                self.trail.push((self.time, self.x, self.y));
            }
        }
        self.step_arm(steps as f64 * h);
        self.sense();
        self.look_ahead();
    }

    fn move_arm(&mut self, target: [f64; 3]) -> Result<(), RobotError> {
        if !target.iter().all(|v| v.is_finite())
            || target[0].hypot(target[1]) > 1.0
            || target[2] > 0.6
        {
            return Err(RobotError::Fault(format!(
                "the arm cannot reach ({:.2}, {:.2}, {:.2})",
                target[0], target[1], target[2]
            )));
        }
        self.gripper.target = target;
        Ok(())
    }

    fn arm_position(&self) -> Option<[f64; 3]> {
        Some(self.gripper.pos)
    }

    fn contact_force(&self) -> f64 {
        self.gripper.force
    }

    fn load_cell(&self) -> f64 {
        self.held_grams()
    }

    fn set_magnet(&mut self, current_a: f64) {
        let max = self.geometry.arm.as_ref().map_or(0.0, |a| a.max_current_a);
        self.magnet(current_a.clamp(-max, max));
    }

    fn capture(&mut self) -> Result<image::GrayImage, RobotError> {
        self.tray_picture()
    }

    fn fault(&mut self) -> Option<RobotError> {
        self.fault.take()
    }

    fn capture_arm(&mut self) -> Result<image::GrayImage, RobotError> {
        self.gripper_picture()
    }

    fn truth(&self) -> Option<[f64; 3]> {
        Some(SimRobot::true_pose(self))
    }

    fn true_trail(&self) -> Vec<(f64, f64, f64)> {
        self.trail.clone()
    }

    fn scenario_obstacles(&self, t: f64) -> Vec<(String, Shape)> {
        SimRobot::obstacles_at(self, t)
    }

    fn truth_summary(&mut self) -> Option<crate::robot::TruthSummary> {
        Some(crate::robot::TruthSummary {
            distance_m: self.distance,
            collisions: self.collisions,
            magnet_a: self.magnet_current(),
            drops: self.drops().to_vec(),
        })
    }
}
