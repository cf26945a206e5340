//! Dead reckoning: distance from the wheel encoders, direction from the heading sensor, and the
//! estimate corrected across walls the sonars see where the map has them.

use super::Navigation;
use crate::geom::wrap_angle;
use crate::robot::Robot;

/// Dead reckoning: distance from the mean of the wheel encoders, direction from the heading
/// sensor (offset so it reads the start pose's theta at the start).
#[derive(Debug, Clone)]
pub struct Odometry {
    pose: [f64; 3],
    ticks: (i64, i64),
    heading_offset: f64,
    metres_per_tick: f64,
    /// Metres driven since the estimate was last corrected against walls.
    pub since_fix_m: f64,
}

impl Odometry {
    /// Dead reckoning that starts at `start`, from the robot's current readings.
    pub fn new<R: Robot + ?Sized>(start: [f64; 3], robot: &R) -> Self {
        Odometry {
            pose: start,
            ticks: robot.encoders(),
            heading_offset: robot.heading() - start[2],
            metres_per_tick: robot.geometry().metres_per_tick(),
            since_fix_m: 0.0,
        }
    }

    /// Integrates the readings since the last update.
    pub fn update<R: Robot + ?Sized>(&mut self, robot: &R) {
        let (l, r) = robot.encoders();
        let dl = (l - self.ticks.0) as f64 * self.metres_per_tick;
        let dr = (r - self.ticks.1) as f64 * self.metres_per_tick;
        self.ticks = (l, r);
        let theta = wrap_angle(robot.heading() - self.heading_offset);
        let mid = self.pose[2] + wrap_angle(theta - self.pose[2]) / 2.0;
        let d = (dl + dr) / 2.0;
        self.since_fix_m += d.abs();
        self.pose[0] += d * mid.cos();
        self.pose[1] += d * mid.sin();
        self.pose[2] = theta;
    }

    /// The estimated pose.
    pub fn pose(&self) -> [f64; 3] {
        self.pose
    }

    /// Moves the estimated position by a correction measured against the map.
    pub fn shift(&mut self, dx: f64, dy: f64) {
        self.pose[0] += dx;
        self.pose[1] += dy;
        self.since_fix_m = 0.0;
    }
}

/// Ticks between corrections of the estimate against walls.
pub(super) const MATCH_EVERY: u64 = 5;

/// The share of a wall's measured offset applied at each correction.
const WALL_GAIN: f64 = 0.3;

impl Navigation {
    pub(super) fn clearance_at(&self, x: f64, y: f64) -> f64 {
        self.ward.map.cell_at(x, y).map_or(0.0, |c| {
            self.ward.map.clearance_of(&self.clearance, c) as f64
        })
    }

    /// Dead reckoning drifts; walls do not. A sonar that sees a wall where the map has one, a
    /// little nearer or farther than the estimate predicts, says how far the robot really is
    /// from that wall — across it, not along it. Part of that offset, along the wall's normal
    /// only, corrects the estimate; along corridors, where walls say nothing, nothing moves.
    pub(super) fn correct_from_walls<R: Robot + ?Sized>(&mut self, robot: &R) {
        let p = self.odometry.pose();
        let g = robot.geometry().clone();
        let res = self.ward.map.resolution;
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0);
        // A controller's readings beyond its declared sonars have no geometry: they are left out.
        for (s, r) in g.sonars.iter().zip(robot.ultrasonic()) {
            let Some(d) = r.filter(|d| *d < 1.5) else {
                continue;
            };
            let a = p[2] + s.angle;
            let (ox, oy) = (p[0] + g.radius_m * a.cos(), p[1] + g.radius_m * a.sin());
            let e = self.ward.map.ray(&self.clearance, ox, oy, a, s.max_m);
            if (e - d).abs() > 0.2 {
                continue;
            }
            // The wall's normal: the clearance field's gradient just in front of the wall.
            let (fx, fy) = (ox + (e - 0.06) * a.cos(), oy + (e - 0.06) * a.sin());
            let gx = self.clearance_at(fx + res, fy) - self.clearance_at(fx - res, fy);
            let gy = self.clearance_at(fx, fy + res) - self.clearance_at(fx, fy - res);
            let len = gx.hypot(gy);
            if len == 0.0 {
                continue;
            }
            let (nx, ny) = (gx / len, gy / len);
            let cos = -(a.cos() * nx + a.sin() * ny);
            if cos < 0.6 {
                continue;
            }
            // Measured nearer than predicted: the robot is nearer that wall than it believes.
            let across = (e - d) * cos;
            sx -= across * nx;
            sy -= across * ny;
            n += 1;
        }
        if n > 0 {
            self.odometry
                .shift(WALL_GAIN * sx / n as f64, WALL_GAIN * sy / n as f64);
        }
    }
}
