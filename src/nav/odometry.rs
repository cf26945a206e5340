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
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0);
        for ([nx, ny], across) in self.walls_seen(p, &g, &robot.ultrasonic(), 0.2) {
            // Measured nearer than predicted: the robot is nearer that wall than it believes.
            sx -= across * nx;
            sy -= across * ny;
            n += 1;
        }
        if n > 0 {
            self.odometry
                .shift(WALL_GAIN * sx / n as f64, WALL_GAIN * sy / n as f64);
        }
    }

    /// At a goal, stopped: the estimate against every wall the sonars see, up to 0.6 m out of
    /// place (the running correction trusts only 0.2 m, so a drift past that is never caught
    /// by it). The shift that best explains every wall's offset along its normal (least
    /// squares), when at least two readings agree with it within 4 cm; `None` when they
    /// disagree (a person in front, a cart) or see too little.
    pub(super) fn station_fix<R: Robot + ?Sized>(&self, robot: &R) -> Option<[f64; 2]> {
        let p = self.odometry.pose();
        let g = robot.geometry().clone();
        // The robot is `across` nearer each wall than believed: against its normal.
        let seen: Vec<([f64; 2], f64)> = self
            .walls_seen(p, &g, &robot.ultrasonic(), 0.6)
            .into_iter()
            .map(|(n, across)| (n, -across))
            .collect();
        if seen.len() < 2 {
            return None;
        }
        // Least squares for s in n·s = b, a little regularised where walls are all parallel.
        let (mut a00, mut a01, mut a11, mut r0, mut r1) = (1e-3, 0.0, 1e-3, 0.0, 0.0);
        for (n, b) in &seen {
            a00 += n[0] * n[0];
            a01 += n[0] * n[1];
            a11 += n[1] * n[1];
            r0 += n[0] * b;
            r1 += n[1] * b;
        }
        let det = a00 * a11 - a01 * a01;
        if det.abs() < 1e-9 {
            return None;
        }
        // Walls across two directions fix two unknowns: two readings always fit exactly, so it
        // takes three to tell a true wall from another one the offset lines up with.
        let spread = (a00 - 1e-3) * (a11 - 1e-3) - a01 * a01;
        if spread > 0.05 * seen.len() as f64 && seen.len() < 3 {
            return None;
        }
        let shift = [(a11 * r0 - a01 * r1) / det, (a00 * r1 - a01 * r0) / det];
        let agree = seen
            .iter()
            .filter(|(n, b)| (n[0] * shift[0] + n[1] * shift[1] - b).abs() < 0.04)
            .count();
        (agree == seen.len()).then_some(shift)
    }

    /// Each sonar reading (within 1.5 m) that sees a mapped wall no more than `max_off` from
    /// where the estimate `p` predicts it: the wall's normal (the clearance field's gradient
    /// just in front of it) and how much nearer than predicted it is, across the wall. A
    /// controller's readings beyond its declared sonars have no geometry: they are left out.
    fn walls_seen(
        &self,
        p: [f64; 3],
        g: &crate::robot::Geometry,
        readings: &[Option<f64>],
        max_off: f64,
    ) -> Vec<([f64; 2], f64)> {
        let res = self.ward.map.resolution;
        let mut out = Vec::new();
        for (s, r) in g.sonars.iter().zip(readings) {
            let Some(d) = r.filter(|d| *d < 1.5) else {
                continue;
            };
            let a = p[2] + s.angle;
            let (ox, oy) = (p[0] + g.radius_m * a.cos(), p[1] + g.radius_m * a.sin());
            let e = self.ward.map.ray(&self.clearance, ox, oy, a, s.max_m);
            if (e - d).abs() > max_off || e >= s.max_m {
                continue;
            }
            let (fx, fy) = (ox + (e - 0.06) * a.cos(), oy + (e - 0.06) * a.sin());
            let gx = self.clearance_at(fx + res, fy) - self.clearance_at(fx - res, fy);
            let gy = self.clearance_at(fx, fy + res) - self.clearance_at(fx, fy - res);
            let len = gx.hypot(gy);
            if len == 0.0 {
                continue;
            }
            let n = [gx / len, gy / len];
            let cos = -(a.cos() * n[0] + a.sin() * n[1]);
            if cos < 0.6 {
                continue;
            }
            out.push((n, (e - d) * cos));
        }
        out
    }
}
