//! The simulated robot: differential drive on the ward's map, with the imperfections that make
//! dead reckoning drift — per-wheel slip and encoder noise, a heading sensor whose bias wanders —
//! five ultrasonic sensors ray-cast against the map and the scenario's obstacles, and collisions
//! detected and reported, never passed through.
//!
//! Deterministic: everything random comes from one generator seeded by `--seed`, and time only
//! moves when [`Robot::advance`] is called, in fixed physics steps.
//!
//! Architecture invariant: nothing depends on `sim` but the command line and tests.

mod gripper;
mod scenario;
pub mod serve;

use std::time::Duration;

pub use gripper::{GripFaults, Station, THICKNESS_M};
pub use scenario::{Faults, Noise, Obstacle, Scenario, TrayItem, TraySpec};

use crate::rng::Rng;
use crate::robot::truth::Shape;
use crate::robot::{Geometry, Robot, RobotError};
use crate::world::OccupancyGrid;

/// Physics step.
const STEP: f64 = 0.01;
/// Wheel acceleration limit, m/s².
const ACCEL: f64 = 1.5;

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
    clearance: Vec<u16>,
    trays: Vec<SimTray>,
    library: Option<std::sync::Arc<crate::vision::library::Library>>,
    captures: u64,
    /// The gripper camera's view: a clean picture of the tray it was drawn from, by tray state.
    arm_view: Option<(u64, image::GrayImage)>,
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
    /// A robot at `start` on `map`, in `scenario`, with randomness from `seed`.
    pub fn new(map: OccupancyGrid, start: [f64; 3], scenario: Scenario, seed: u64) -> Self {
        let geometry = Geometry::default();
        let mut rng = Rng::new(seed);
        let n = &scenario.noise;
        let slip = (n.slip * rng.normal(), n.slip * rng.normal());
        let mut robot = SimRobot {
            clearance: map.clearance(),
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
            arm_view: None,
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

    /// Whether a disc of the robot's radius at (x, y) touches a wall or an obstacle; its name.
    fn touches(&self, x: f64, y: f64, t: f64) -> Option<String> {
        let r = self.geometry.radius_m;
        let res = self.map.resolution;
        let steps = (r / res).ceil() as i64 + 1;
        if let Some(c) = self.map.cell_at(x, y) {
            for dy in -steps..=steps {
                for dx in -steps..=steps {
                    let (cx, cy) = (c.0 as i64 + dx, c.1 as i64 + dy);
                    if cx < 0
                        || cy < 0
                        || cx >= self.map.width as i64
                        || cy >= self.map.height as i64
                    {
                        continue;
                    }
                    let cell = (cx as u32, cy as u32);
                    let v = self.map.get(cell);
                    if (0..50).contains(&v) {
                        continue;
                    }
                    // Distance from (x, y) to the cell's square.
                    let (mx, my) = self.map.centre(cell);
                    let ddx = ((x - mx).abs() - res / 2.0).max(0.0);
                    let ddy = ((y - my).abs() - res / 2.0).max(0.0);
                    if ddx * ddx + ddy * ddy < r * r {
                        return Some(if v < 0 {
                            "unknown space".into()
                        } else {
                            "a wall".into()
                        });
                    }
                }
            }
        } else {
            return Some("the edge of the map".into());
        }
        for o in &self.scenario.obstacles {
            if let Some(shape) = o.at(t)
                && shape.distance(x, y) < r
            {
                return Some(o.name.clone());
            }
        }
        None
    }

    /// Range along a ray from (x, y) in direction a to the first wall or obstacle, if within max.
    fn cast(&self, x: f64, y: f64, a: f64, max: f64) -> Option<f64> {
        let (s, c) = a.sin_cos();
        let mut best: Option<f64> = None;
        for o in &self.scenario.obstacles {
            if let Some(shape) = o.at(self.time)
                && let Some(hit) = shape.ray(x, y, c, s)
                && hit <= max
            {
                best = Some(best.map_or(hit, |b: f64| b.min(hit)));
            }
        }
        let wall = self.map.ray(&self.clearance, x, y, a, max);
        match best {
            Some(b) if b < wall => Some(b),
            _ if wall < max => Some(wall),
            _ => best,
        }
    }

    fn sense(&mut self) {
        let n_rays = 5;
        let noise = self.scenario.noise.sonar_m;
        for i in 0..self.geometry.sonars.len() {
            let sonar = self.geometry.sonars[i].clone();
            let a = self.theta + sonar.angle;
            // The sensor sits on the robot's rim; the echo is the nearest in its cone.
            let (sx, sy) = (
                self.x + self.geometry.radius_m * a.cos(),
                self.y + self.geometry.radius_m * a.sin(),
            );
            let mut nearest: Option<f64> = None;
            for k in 0..n_rays {
                let off = sonar.cone * (k as f64 / (n_rays - 1) as f64 - 0.5);
                if let Some(d) = self.cast(sx, sy, a + off, sonar.max_m) {
                    nearest = Some(nearest.map_or(d, |n: f64| n.min(d)));
                }
            }
            self.sonar[i] =
                nearest.map(|d| (d + noise * self.rng.normal()).clamp(sonar.min_m, sonar.max_m));
        }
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
        let steps = (dt.as_secs_f64() / STEP).round().max(1.0) as u32;
        let noise = self.scenario.noise.clone();
        let per_tick = 1.0 / self.geometry.metres_per_tick();
        for _ in 0..steps {
            // Wheels follow the command within the acceleration limit.
            let dv = ACCEL * STEP;
            self.wheel.0 += (self.cmd.0 - self.wheel.0).clamp(-dv, dv);
            self.wheel.1 += (self.cmd.1 - self.wheel.1).clamp(-dv, dv);
            // The encoders count wheel rotation; the ground moves less when a wheel slips.
            let (wl, wr) = (self.wheel.0 * STEP, self.wheel.1 * STEP);
            self.ticks.0 += wl * per_tick * (1.0 + noise.encoder * self.rng.normal());
            self.ticks.1 += wr * per_tick * (1.0 + noise.encoder * self.rng.normal());
            let gl = wl * (1.0 - self.slip.0.abs() - noise.slip * 0.1 * self.rng.normal().abs());
            let gr = wr * (1.0 - self.slip.1.abs() - noise.slip * 0.1 * self.rng.normal().abs());
            let d = (gl + gr) / 2.0;
            let dth = (gr - gl) / self.geometry.wheel_base_m;
            let mid = self.theta + dth / 2.0;
            let (nx, ny) = (self.x + d * mid.cos(), self.y + d * mid.sin());
            let t = self.time + STEP;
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
            self.heading_bias += noise.heading_drift * STEP.sqrt() * self.rng.normal();
            self.time = t;
            if (self.time * 10.0).round() as i64 != ((self.time - STEP) * 10.0).round() as i64 {
                self.trail.push((self.time, self.x, self.y));
            }
        }
        self.step_arm(steps as f64 * STEP);
        self.sense();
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
        let mut shot = self.trays[t].tray.clone();
        shot.lighting.seed ^= self.captures.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        crate::vision::scene::render(&lib, &shot)
            .map(|(img, _, _)| img)
            .map_err(RobotError::Fault)
    }

    fn fault(&mut self) -> Option<RobotError> {
        self.fault.take()
    }

    fn capture_arm(&mut self) -> Result<image::GrayImage, RobotError> {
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
        let key = tray_key(&self.trays[t].tray);
        if self.arm_view.as_ref().is_none_or(|(k, _)| *k != key) {
            let mut clean = self.trays[t].tray.clone();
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
        Ok(image::GrayImage::from_raw(cam.width, cam.height, raw).expect("w*h pixels"))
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

/// Smudges codes at the scenario's rate (a separate draw per instrument, made only when the rate
/// is not zero, so trays without faults stay as they were).
fn smudge(placed: &mut [crate::vision::scene::Placed], rate: f64, rng: &mut Rng) {
    if rate <= 0.0 {
        return;
    }
    for p in placed {
        p.smudged = rng.uniform() < rate;
    }
}

/// A tray at `loc` holding `placed`, under random light.
fn lit_tray(
    loc: &crate::world::Location,
    placed: Vec<crate::vision::scene::Placed>,
    (width, height): (usize, usize),
    rng: &mut Rng,
) -> SimTray {
    let lighting = crate::vision::scene::Lighting::random(rng);
    SimTray {
        location: loc.name.clone(),
        pose: loc.pose,
        tray: crate::vision::scene::Tray {
            width,
            height,
            placed,
            lighting,
        },
    }
}

/// The trays of a dry run: the scenario's fixed trays where it gives them, and at every other
/// source location one of every instrument in the ward's library, piled at random (by `seed`
/// and the location's name) and lit at random. No trays when the ward has no library.
pub fn trays_for(
    ward: &crate::world::Ward,
    scenario: &Scenario,
    seed: u64,
) -> Result<Vec<SimTray>, Vec<crate::diag::Diagnostic>> {
    use crate::diag::{Diagnostic, did_you_mean};
    use crate::vision::scene;
    let Some(lib) = &ward.library else {
        return Ok(Vec::new());
    };
    let camera = Geometry::default()
        .camera
        .expect("the default robot has a camera");
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut d = Vec::new();
    let mut out = Vec::new();
    let name_seed = |name: &str| {
        name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
        })
    };
    for spec in &scenario.trays {
        let Some(loc) = ward.location(&spec.location) else {
            let mut diag = Diagnostic::at(
                "scenario::tray",
                &spec.file,
                spec.span,
                format!("a tray at `{}`, which is not a location", spec.location),
                "unknown location",
            );
            if let Some(s) = did_you_mean(&spec.location, ward.names()) {
                diag = diag.with_help(format!("did you mean `{s}`?"));
            }
            d.push(diag);
            continue;
        };
        let mut members = Vec::new();
        let mut rng = Rng::new(seed ^ name_seed(&spec.location));
        for item in &spec.items {
            let Some(inst) = lib.instrument(&item.id) else {
                let mut diag = Diagnostic::at(
                    "scenario::tray",
                    &spec.file,
                    item.span,
                    format!("unknown instrument `{}`", item.id),
                    "not in the template library",
                );
                if let Some(s) = lib.suggest(&item.id) {
                    diag = diag.with_help(format!("did you mean `{s}`?"));
                }
                d.push(diag);
                continue;
            };
            let side = match &item.side {
                Some(s) if inst.sides.iter().any(|x| &x.name == s) => s.clone(),
                Some(s) => {
                    let names: Vec<&str> = inst.sides.iter().map(|x| x.name.as_str()).collect();
                    d.push(
                        Diagnostic::at(
                            "scenario::tray",
                            &spec.file,
                            item.span,
                            format!("`{}` has no side `{s}`", item.id),
                            "unknown side",
                        )
                        .with_help(format!("its sides: {}", names.join(", "))),
                    );
                    continue;
                }
                None => inst.sides[(rng.next_u64() % inst.sides.len() as u64) as usize]
                    .name
                    .clone(),
            };
            members.push((inst.id.clone(), side));
        }
        if !d.is_empty() {
            continue;
        }
        let mut placed = scene::pile(lib, &members, w, h, false, &mut rng).map_err(|e| {
            vec![Diagnostic::at(
                "scenario::tray",
                &spec.file,
                spec.span,
                e,
                "this tray",
            )]
        })?;
        for (p, item) in placed.iter_mut().zip(&spec.items) {
            if let Some([x, y, a]) = item.at {
                p.pose = crate::vision::geometry::Pose4 {
                    x,
                    y,
                    angle: a,
                    scale: 1.0,
                };
            }
            if let Some(z) = item.z {
                p.z = z;
            }
        }
        smudge(&mut placed, scenario.faults.smudge, &mut rng);
        out.push(lit_tray(loc, placed, (w, h), &mut rng));
    }
    if !d.is_empty() {
        return Err(d);
    }
    for loc in &ward.locations {
        if loc.kind != crate::world::LocationKind::Source
            || out.iter().any(|t| t.location == loc.name)
        {
            continue;
        }
        let mut rng = Rng::new(seed ^ name_seed(&loc.name));
        let members: Vec<(String, String)> = lib
            .instruments
            .iter()
            .map(|i| {
                (
                    i.id.clone(),
                    i.sides[(rng.next_u64() % i.sides.len() as u64) as usize]
                        .name
                        .clone(),
                )
            })
            .collect();
        let mut placed = scene::pile(lib, &members, w, h, false, &mut rng)
            .map_err(|e| vec![Diagnostic::new("sim::tray", e)])?;
        smudge(&mut placed, scenario.faults.smudge, &mut rng);
        out.push(lit_tray(loc, placed, (w, h), &mut rng));
    }
    Ok(out)
}
