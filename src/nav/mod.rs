//! Navigation: dead reckoning from wheel encoders and the heading sensor, A* (JPS) on the ward's
//! inflated map, pure-pursuit path following, and avoidance — slow down and stop before what the
//! ultrasonic sensors see, mark it on a local costmap, replan around it, go on; give up with a
//! reason after a timeout or when no path remains.
//!
//! Everything here reads the robot only through `robot::Robot`, so it runs unchanged on the
//! simulator and on the real robot.

use std::sync::Arc;

use crate::geom::wrap_angle;
use crate::plan::{Algorithm, Cell, Passable, Planner};
use crate::robot::Robot;
use crate::world::Ward;

/// Dead reckoning: distance from the mean of the wheel encoders, direction from the heading
/// sensor (offset so it reads the start pose's theta at the start).
#[derive(Debug, Clone)]
pub struct Odometry {
    pose: [f64; 3],
    ticks: (i64, i64),
    heading_offset: f64,
    metres_per_tick: f64,
}

impl Odometry {
    /// Dead reckoning that starts at `start`, from the robot's current readings.
    pub fn new(start: [f64; 3], robot: &dyn Robot) -> Self {
        Odometry {
            pose: start,
            ticks: robot.encoders(),
            heading_offset: robot.heading() - start[2],
            metres_per_tick: robot.geometry().metres_per_tick(),
        }
    }

    /// Integrates the readings since the last update.
    pub fn update(&mut self, robot: &dyn Robot) {
        let (l, r) = robot.encoders();
        let dl = (l - self.ticks.0) as f64 * self.metres_per_tick;
        let dr = (r - self.ticks.1) as f64 * self.metres_per_tick;
        self.ticks = (l, r);
        let theta = wrap_angle(robot.heading() - self.heading_offset);
        let mid = self.pose[2] + wrap_angle(theta - self.pose[2]) / 2.0;
        let d = (dl + dr) / 2.0;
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
    }
}

/// Tunables of path following and avoidance.
#[derive(Debug, Clone)]
pub struct NavConfig {
    /// Cruise speed, m/s.
    pub cruise_mps: f64,
    /// Pure-pursuit lookahead, metres.
    pub lookahead_m: f64,
    /// Arrival: distance to the goal (estimated), metres.
    pub goal_tolerance_m: f64,
    /// Arrival: heading error, radians.
    pub heading_tolerance: f64,
    /// Stop when something is this close ahead (from the robot's rim), metres.
    pub stop_m: f64,
    /// Slow down from this distance ahead, metres.
    pub slow_m: f64,
    /// Extra clearance planned around walls beyond the robot's radius, metres.
    pub margin_m: f64,
    /// Obstacles met are forgotten after this long (people and carts move), seconds.
    pub forget_s: f64,
    /// An echo this much nearer than the map explains is an obstacle the map does not have, m.
    pub unexplained_m: f64,
}

impl Default for NavConfig {
    fn default() -> Self {
        NavConfig {
            cruise_mps: 0.5,
            lookahead_m: 0.35,
            goal_tolerance_m: 0.08,
            heading_tolerance: 0.1,
            stop_m: 0.35,
            slow_m: 1.2,
            margin_m: 0.15,
            forget_s: 10.0,
            unexplained_m: 0.2,
        }
    }
}

/// What navigation did, for the run's summary and pictures.
#[derive(Debug, Clone, Default)]
pub struct NavLog {
    /// Every path planned (metres), in order.
    pub plans: Vec<Vec<(f64, f64)>>,
    /// Where the sonars saw obstacles that stopped the robot.
    pub hits: Vec<(f64, f64)>,
    /// Replans after meeting an obstacle.
    pub replans: u32,
    /// Times the robot had to stop for something in its way.
    pub obstacles_met: u32,
    /// The estimated trajectory, one point a tick: (t, x, y).
    pub estimate: Vec<(f64, f64, f64)>,
    /// Distance left along the current navigation's path, while one runs.
    pub distance_left: Option<f64>,
}

/// The robot in the ward as navigation sees it: the robot, the ward, the dead-reckoned pose and
/// the costmap state that avoidance keeps between ticks.
pub struct Navigation<R: Robot> {
    /// The robot (simulated or real).
    pub robot: R,
    /// The ward it is in.
    pub ward: Arc<Ward>,
    /// Dead reckoning.
    pub odometry: Odometry,
    /// Tunables.
    pub config: NavConfig,
    /// What navigation did.
    pub log: NavLog,
    /// Obstacles met and when: marked on the costmap until forgotten.
    marks: Vec<(Cell, f64)>,
    /// The ward's map inflated by radius + margin: where paths go.
    roomy: Passable,
    /// The ward's map inflated by radius + 8 cm: where the robot may ever be; the
    /// last check before each motion command.
    safe: Passable,
    planner: Planner,
    /// This tick's echoes the map does not explain.
    echoes: Vec<(usize, f64)>,
    /// The map's clearance field, for casting the echoes the map explains.
    clearance: Vec<u16>,
    ticks: u64,
}

impl<R: Robot> Navigation<R> {
    /// The location the robot believes it stands at (within 0.5 m of its pose), if any.
    pub fn location_here(&self) -> Option<&crate::world::Location> {
        let p = self.odometry.pose();
        self.ward
            .locations
            .iter()
            .map(|l| ((l.pose[0] - p[0]).hypot(l.pose[1] - p[1]), l))
            .filter(|(d, _)| *d <= 0.5)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, l)| l)
    }

    /// The robot in the ward, its dead reckoning starting at `start`.
    pub fn new(robot: R, ward: Arc<Ward>, start: [f64; 3]) -> Self {
        let config = NavConfig::default();
        let roomy = ward.map.passable(ward.radius_m + config.margin_m);
        let safe = ward.map.passable(ward.radius_m + 0.08);
        let odometry = Odometry::new(start, &robot);
        let clearance = ward.map.clearance();
        Navigation {
            robot,
            ward,
            odometry,
            config,
            log: NavLog::default(),
            marks: Vec::new(),
            roomy,
            safe,
            planner: Planner::new(),
            echoes: Vec::new(),
            clearance,
            ticks: 0,
        }
    }

    fn clearance_at(&self, x: f64, y: f64) -> f64 {
        self.ward.map.cell_at(x, y).map_or(0.0, |c| {
            self.clearance[c.1 as usize * self.ward.map.width as usize + c.0 as usize] as f64
        })
    }

    /// Dead reckoning drifts; walls do not. A sonar that sees a wall where the map has one, a
    /// little nearer or farther than the estimate predicts, says how far the robot really is
    /// from that wall — across it, not along it. Part of that offset, along the wall's normal
    /// only, corrects the estimate; along corridors, where walls say nothing, nothing moves.
    fn correct_from_walls(&mut self) {
        let p = self.odometry.pose();
        let g = self.robot.geometry().clone();
        let res = self.ward.map.resolution;
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0);
        for (i, r) in self.robot.ultrasonic().into_iter().enumerate() {
            let Some(d) = r.filter(|d| *d < 1.5) else {
                continue;
            };
            let s = &g.sonars[i];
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

    /// Reads the sensors once per tick (the control loop calls it).
    pub fn sense(&mut self, now: f64) {
        self.odometry.update(&self.robot);
        self.ticks += 1;
        if self.ticks.is_multiple_of(MATCH_EVERY) {
            self.correct_from_walls();
        }
        let p = self.odometry.pose();
        self.log.estimate.push((now, p[0], p[1]));
        self.echoes = self.find_unexplained_echoes();
    }

    /// A path from the estimated pose to `goal` on the costmap (ward + obstacles met), with the
    /// margin when there is room for it.
    fn plan_to(&mut self, goal: (f64, f64), now: f64) -> Result<Vec<(f64, f64)>, String> {
        let map = &self.ward.map;
        self.marks.retain(|(_, t)| now - t < self.config.forget_s);
        let cells: Vec<Cell> = self.marks.iter().map(|(c, _)| *c).collect();
        let r_cells = self.ward.radius_m / map.resolution;
        let p = self.odometry.pose();
        let from = map
            .cell_at(p[0], p[1])
            .ok_or("the robot believes it is off the map")?;
        let to = map
            .cell_at(goal.0, goal.1)
            .ok_or("the goal is off the map")?;
        let mut last = String::new();
        for base in [&self.roomy, &self.ward.passable] {
            let grid = base.with_blocked(&cells, r_cells + 1.0);
            let Some(start) = grid.nearest_free(from, 12) else {
                last = "the robot is boxed in".into();
                continue;
            };
            match self.planner.plan(&grid, start, to, Algorithm::Jps) {
                Ok(path) => {
                    let mut pts: Vec<(f64, f64)> = path
                        .cells
                        .iter()
                        .step_by(4)
                        .map(|&c| map.centre(c))
                        .collect();
                    pts.push(goal);
                    self.log.plans.push(pts.clone());
                    return Ok(pts);
                }
                Err(e) => last = e.to_string(),
            }
        }
        Err(last)
    }

    /// Each sonar's echo, when the map does not explain it (a person, a cart, a closed door):
    /// (sonar index, range). Walls the map has are the planner's business, not avoidance's.
    pub fn unexplained_echoes(&self) -> Vec<(usize, f64)> {
        self.echoes.clone()
    }

    fn find_unexplained_echoes(&self) -> Vec<(usize, f64)> {
        let p = self.odometry.pose();
        let g = self.robot.geometry();
        let mut out = Vec::new();
        for (i, (s, range)) in g.sonars.iter().zip(self.robot.ultrasonic()).enumerate() {
            let Some(d) = range else { continue };
            let a = p[2] + s.angle;
            let (sx, sy) = (p[0] + g.radius_m * a.cos(), p[1] + g.radius_m * a.sin());
            // The nearest the map explains across the cone.
            // Sampled more finely than any sensor model would, so a door frame's corner at the
            // edge of the cone is explained too.
            let expected = (0..9)
                .map(|k| k as f64 / 8.0 - 0.5)
                .map(|f| {
                    self.ward
                        .map
                        .ray(&self.clearance, sx, sy, a + f * s.cone, s.max_m)
                })
                .fold(f64::INFINITY, f64::min);
            if d >= expected - self.config.unexplained_m {
                continue;
            }
            // An echo from right beside a wall is the wall, seen from a pose a little off the
            // estimate (door frames' corners are where that shows).
            let (hx, hy) = (
                p[0] + (g.radius_m + d) * a.cos(),
                p[1] + (g.radius_m + d) * a.sin(),
            );
            let near_wall = self.ward.map.cell_at(hx, hy).is_none_or(|c| {
                let k = self.clearance[c.1 as usize * self.ward.map.width as usize + c.0 as usize];
                (k as f64) * self.ward.map.resolution
                    <= self.config.unexplained_m + self.ward.map.resolution
            });
            if !near_wall {
                out.push((i, d));
            }
        }
        out
    }

    fn mark_hits(&mut self, now: f64) -> usize {
        let p = self.odometry.pose();
        let g = self.robot.geometry().clone();
        let mut added = 0;
        for (i, d) in self.unexplained_echoes() {
            if d >= 1.5 {
                continue;
            }
            let a = p[2] + g.sonars[i].angle;
            // Obstacles have depth: mark the echo and a little behind it, across the cone.
            for (depth, spread) in [(0.0, 0.0), (0.15, 0.0), (0.3, 0.0), (0.0, -0.5), (0.0, 0.5)] {
                let aa = a + spread * g.sonars[i].cone;
                let dist = g.radius_m + d + depth;
                let (hx, hy) = (p[0] + dist * aa.cos(), p[1] + dist * aa.sin());
                if let Some(c) = self.ward.map.cell_at(hx, hy) {
                    if !self
                        .marks
                        .iter()
                        .any(|(m, _)| m.0.abs_diff(c.0) <= 1 && m.1.abs_diff(c.1) <= 1)
                    {
                        added += 1;
                    }
                    self.marks.push((c, now));
                    if depth == 0.0 && spread == 0.0 {
                        self.log.hits.push((hx, hy));
                    }
                }
            }
        }
        added
    }

    /// Whether driving at (v, ω) for `dt` keeps the robot's footprint off every echo, walls
    /// included, in the robot's own frame: a check that does not depend on the estimate, so
    /// drift cannot fool it. Each echo may lie anywhere across its cone: the cone's edges and
    /// axis are all tested.
    fn sweep_clear(&self, v: f64, omega: f64, dt: f64) -> bool {
        let g = self.robot.geometry();
        let r = g.radius_m + 0.01;
        let ranges = self.robot.ultrasonic();
        let mut points = Vec::with_capacity(15);
        for (s, range) in g.sonars.iter().zip(&ranges) {
            let Some(d) = range else { continue };
            for f in [-0.5, 0.0, 0.5] {
                let a = s.angle + f * s.cone;
                let dist = g.radius_m + d;
                points.push((dist * a.cos(), dist * a.sin()));
            }
        }
        (1..=3).all(|k| {
            let t = dt * k as f64 / 3.0;
            let th = omega * t / 2.0;
            let (cx, cy) = (v * t * th.cos(), v * t * th.sin());
            points.iter().all(|&(px, py)| {
                // Only points the robot moves toward count: it is already clear of the rest.
                let now = px.hypot(py);
                let then = (px - cx).hypot(py - cy);
                then >= r || then >= now
            })
        })
    }

    /// Whether driving at (v, ω) for `dt` keeps the robot's estimated footprint off the walls.
    fn safe_after(&self, v: f64, omega: f64, dt: f64) -> bool {
        let p = self.odometry.pose();
        (1..=3).all(|k| {
            let t = dt * k as f64 / 3.0;
            let th = p[2] + omega * t / 2.0;
            let (x, y) = (p[0] + v * t * th.cos(), p[1] + v * t * th.sin());
            self.ward
                .map
                .cell_at(x, y)
                .is_some_and(|c| self.safe.is_free(c))
        })
    }

    /// How far the robot can drive straight ahead before an obstacle the map does not have:
    /// echoes whose point lies in the band the robot sweeps (its width plus a little), measured
    /// from the robot's front. Infinity when nothing is in the way.
    fn clear_ahead(&self) -> f64 {
        self.clear_ahead_of(&self.echoes, 0.05)
    }

    /// Like [`Navigation::clear_ahead`] over every echo, walls included: the bumper of last
    /// resort when dead reckoning has drifted and the map no longer lines up.
    fn clear_ahead_raw(&self) -> f64 {
        let all: Vec<(usize, f64)> = self
            .robot
            .ultrasonic()
            .into_iter()
            .enumerate()
            .filter_map(|(i, r)| r.map(|d| (i, d)))
            .collect();
        self.clear_ahead_of(&all, 0.02)
    }

    fn clear_ahead_of(&self, echoes: &[(usize, f64)], extra: f64) -> f64 {
        let g = self.robot.geometry();
        let band = g.radius_m + extra;
        let mut clear = f64::INFINITY;
        for &(i, d) in echoes {
            let s = &g.sonars[i];
            // The echo's point on the cone's axis, in the robot's frame.
            let dist = g.radius_m + d;
            let (fx, fy) = (dist * s.angle.cos(), dist * s.angle.sin());
            if fx > 0.0 && fy.abs() < band {
                let ahead = fx - (band * band - fy * fy).max(0.0).sqrt().min(g.radius_m);
                clear = clear.min(ahead.max(0.0));
            }
        }
        clear
    }
}

/// Ticks between corrections of the estimate against walls.
const MATCH_EVERY: u64 = 5;

/// The share of a wall's measured offset applied at each correction.
const WALL_GAIN: f64 = 0.3;

/// A side echo nearer than this pushes the robot away from it, metres.
const SIDE_M: f64 = 0.1;

/// Anything — a wall included — this close ahead stops forward motion, metres.
const BUMPER_M: f64 = 0.06;

/// Seconds without getting nearer the goal after which `navigate` gives up.
const NO_PROGRESS_S: f64 = 60.0;

/// What a navigation step says.
#[derive(Debug, Clone, PartialEq)]
pub enum NavStep {
    /// Still going.
    Running,
    /// At the goal, within tolerance.
    Arrived,
    /// Given up, with the reason.
    Failed(String),
}

#[derive(Debug, Clone, PartialEq)]
enum Phase {
    Following,
    Turning,
    Blocked { since: f64, last_try: f64 },
}

/// One `navigate`: from the estimated pose to a goal.
#[derive(Debug, Clone)]
pub struct Navigator {
    goal: [f64; 3],
    name: String,
    path: Vec<(f64, f64)>,
    next: usize,
    phase: Phase,
    started: f64,
    timeout_s: f64,
    cruise: f64,
    stopped_for_obstacle: bool,
    /// Seconds spent with no path, over all the times it happened.
    blocked_s: f64,
    /// The nearest the robot has come to the goal, and when.
    best: (f64, f64),
    /// The least distance left along a plan, and when the robot last got below it.
    best_left: (f64, f64),
}

impl Navigator {
    /// Plans to `goal` (named `name` in reasons) and starts following.
    pub fn start<R: Robot>(
        w: &mut Navigation<R>,
        goal: [f64; 3],
        name: &str,
        timeout_s: f64,
        speed: f64,
        now: f64,
    ) -> Result<Navigator, String> {
        let path = w
            .plan_to((goal[0], goal[1]), now)
            .map_err(|e| format!("no path to {name}: {e}"))?;
        Ok(Navigator {
            goal,
            name: name.to_string(),
            path,
            next: 0,
            phase: Phase::Following,
            started: now,
            timeout_s,
            cruise: speed.clamp(0.05, w.robot.geometry().max_speed_mps),
            stopped_for_obstacle: false,
            blocked_s: 0.0,
            best: (f64::INFINITY, now),
            best_left: (f64::INFINITY, now),
        })
    }

    /// Distance left along the path, metres (from the estimate).
    pub fn distance_left<R: Robot>(&self, w: &Navigation<R>) -> f64 {
        let p = w.odometry.pose();
        let mut d = 0.0;
        let mut prev = (p[0], p[1]);
        for &q in &self.path[self.next.min(self.path.len())..] {
            d += (q.0 - prev.0).hypot(q.1 - prev.1);
            prev = q;
        }
        d
    }

    /// One control step: read, decide, command the wheels.
    pub fn step<R: Robot>(&mut self, w: &mut Navigation<R>, now: f64) -> NavStep {
        if let Some(fault) = w.robot.fault() {
            w.robot.stop();
            return NavStep::Failed(format!("{fault} on the way to {}", self.name));
        }
        let p = w.odometry.pose();
        let to_goal = (self.goal[0] - p[0]).hypot(self.goal[1] - p[1]);
        if to_goal < self.best.0 - 0.3 {
            self.best = (to_goal, now);
        }
        let left = self.distance_left(w);
        w.log.distance_left = Some(left);
        if left < self.best_left.0 - 0.3 {
            self.best_left = (left, now);
        }
        // A way that keeps opening and closing (an obstacle seen, forgotten, seen again) is no
        // way: give up when the robot stops getting along its plans, or nearer the goal at all.
        let stalled = now - self.best_left.1 > NO_PROGRESS_S;
        let wandering = now - self.best.1 > 3.0 * NO_PROGRESS_S;
        if (stalled || wandering) && !matches!(self.phase, Phase::Turning) {
            w.robot.stop();
            return NavStep::Failed(format!(
                "no way through to {}: no progress for {:.0} s, stuck {to_goal:.2} m away at ({:.2}, {:.2}) behind obstacles the map does not have",
                self.name,
                if stalled {
                    now - self.best_left.1
                } else {
                    now - self.best.1
                },
                p[0],
                p[1]
            ));
        }
        if now - self.started > self.timeout_s {
            w.robot.stop();
            return NavStep::Failed(format!(
                "timed out after {:.0} s, {to_goal:.2} m from {}",
                self.timeout_s, self.name
            ));
        }
        let geometry = w.robot.geometry().clone();
        let front = w.clear_ahead();
        let cfg = w.config.clone();
        match self.phase.clone() {
            Phase::Blocked { since, last_try } => {
                w.robot.stop();
                if now - last_try >= 1.0 {
                    self.blocked_s += now - last_try;
                    match w.plan_to((self.goal[0], self.goal[1]), now) {
                        Ok(path) => {
                            self.path = path;
                            self.next = 0;
                            self.phase = Phase::Following;
                            self.best_left.0 = f64::INFINITY;
                        }
                        Err(e) => {
                            self.phase = Phase::Blocked {
                                since,
                                last_try: now,
                            };
                            if now - since > 2.0 * cfg.forget_s {
                                return NavStep::Failed(format!(
                                    "no path left to {} ({e}); blocked for {:.0} s",
                                    self.name,
                                    now - since
                                ));
                            }
                        }
                    }
                }
                return NavStep::Running;
            }
            Phase::Turning => {
                let e = wrap_angle(self.goal[2] - p[2]);
                if e.abs() < cfg.heading_tolerance {
                    w.robot.stop();
                    return NavStep::Arrived;
                }
                let omega = (2.0 * e).clamp(-1.0, 1.0);
                let half = omega * geometry.wheel_base_m / 2.0;
                w.robot.set_wheels(-half, half);
                return NavStep::Running;
            }
            Phase::Following => {}
        }
        if to_goal < cfg.goal_tolerance_m {
            self.phase = Phase::Turning;
            w.robot.stop();
            return NavStep::Running;
        }
        // Something ahead: stop, mark it, plan around it.
        if front < cfg.stop_m {
            w.robot.stop();
            let added = w.mark_hits(now);
            if !self.stopped_for_obstacle {
                w.log.obstacles_met += 1;
                self.stopped_for_obstacle = true;
            }
            if added > 0 {
                w.log.replans += 1;
                match w.plan_to((self.goal[0], self.goal[1]), now) {
                    Ok(path) => {
                        self.path = path;
                        self.next = 0;
                        self.best_left.0 = f64::INFINITY;
                    }
                    Err(_) => {
                        self.phase = Phase::Blocked {
                            since: now,
                            last_try: now,
                        };
                        return NavStep::Running;
                    }
                }
            }
        } else {
            self.stopped_for_obstacle = false;
        }
        // Pure pursuit: the point `lookahead` ahead along the path.
        while self.next + 1 < self.path.len() {
            let q = self.path[self.next];
            if (q.0 - p[0]).hypot(q.1 - p[1]) < cfg.lookahead_m {
                self.next += 1;
            } else {
                break;
            }
        }
        let target = self.path[self.next.min(self.path.len() - 1)];
        let alpha = wrap_angle((target.1 - p[1]).atan2(target.0 - p[0]) - p[2]);
        let (v, omega) = if alpha.abs() > 0.5 {
            (0.0, 1.2 * alpha.signum())
        } else {
            let mut v = self.cruise * (1.0 - alpha.abs() / 1.2);
            v = v.min((to_goal * 0.8).max(0.08));
            if front < cfg.slow_m {
                v *= ((front - cfg.stop_m) / (cfg.slow_m - cfg.stop_m)).clamp(0.0, 1.0);
            }
            let l = (target.0 - p[0]).hypot(target.1 - p[1]).max(0.05);
            (v, 2.0 * v * alpha.sin() / l + 0.8 * alpha)
        };
        // Drift brings walls nearer than the map says: steer away from a side echo that is
        // almost touching, slowly, and never drive on into one.
        let (mut v, mut omega) = (v, omega);
        for (s, r) in geometry.sonars.iter().zip(w.robot.ultrasonic()) {
            let Some(d) = r else { continue };
            if s.angle.abs() > 0.3 && s.angle.abs() < 1.6 && d < SIDE_M {
                omega -= 0.8 * s.angle.signum() * (SIDE_M - d) / SIDE_M;
                v = v.min(0.15);
            }
            if s.angle.abs() < 1.2 && d < 0.02 {
                v = 0.0;
            }
        }
        // The last check: where this command takes the robot in 0.3 s must be safe floor.
        let v = if v > 0.0
            && (!w.safe_after(v, omega, 0.3)
                || w.clear_ahead_raw() < BUMPER_M
                || !w.sweep_clear(v, omega, 0.3))
        {
            0.0
        } else {
            v
        };
        let half = omega * geometry.wheel_base_m / 2.0;
        w.robot.set_wheels(v - half, v + half);
        NavStep::Running
    }
}
