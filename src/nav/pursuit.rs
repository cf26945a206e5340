//! One `navigate`: a plan to the goal, followed by pure pursuit, slowing and stopping for what the
//! sonars see, replanning around it, giving up with a reason.

use super::*;
use crate::geom::wrap_angle;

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

/// The most times a `navigate` corrects its estimate against the walls at its goal.
const MAX_FIXES: u32 = 3;
/// A correction at the goal smaller than this is left to the running wall matching, metres.
const FIX_M: f64 = 0.08;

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
    /// How long it waits, getting no nearer, for a blocked way to clear.
    wait_s: f64,
    cruise: f64,
    stopped_for_obstacle: bool,
    /// Seconds spent with no path, over all the times it happened.
    blocked_s: f64,
    /// The nearest the robot has come to the goal, and when.
    best: (f64, f64),
    /// The least distance left along a plan, and when the robot last got below it.
    best_left: (f64, f64),
    /// How many times the estimate was corrected against the walls at the goal.
    fixes: u32,
}

/// How a `navigate` may drive: its bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Give up after this long, seconds.
    pub timeout_s: f64,
    /// How long to wait, getting no nearer, for a blocked way to clear (replanning around it
    /// once a second meanwhile), seconds.
    pub wait_s: f64,
    /// Cruise speed, m/s.
    pub speed: f64,
}

impl Navigator {
    /// Plans to `goal` (named `name` in reasons) and starts following.
    pub fn start<R: Robot + ?Sized>(
        robot: &R,
        w: &mut Navigation,
        goal: [f64; 3],
        name: &str,
        limits: Limits,
        now: f64,
    ) -> Result<Navigator, String> {
        let Limits {
            timeout_s,
            wait_s,
            speed,
        } = limits;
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
            wait_s: wait_s.max(1.0),
            cruise: speed.clamp(0.05, robot.geometry().max_speed_mps),
            stopped_for_obstacle: false,
            blocked_s: 0.0,
            best: (f64::INFINITY, now),
            best_left: (f64::INFINITY, now),
            fixes: 0,
        })
    }

    /// Distance left along the path, metres (from the estimate).
    pub fn distance_left(&self, w: &Navigation) -> f64 {
        let p = w.odometry.pose();
        let mut d = 0.0;
        let mut prev = (p[0], p[1]);
        for &q in self.path.iter().skip(self.next) {
            d += (q.0 - prev.0).hypot(q.1 - prev.1);
            prev = q;
        }
        d
    }

    /// One control step: read, decide, command the wheels.
    pub fn step<R: Robot + ?Sized>(
        &mut self,
        robot: &mut R,
        w: &mut Navigation,
        now: f64,
    ) -> NavStep {
        let (p, to_goal) = match self.watchdog(robot, w, now) {
            Ok(at) => at,
            Err(end) => return end,
        };
        let geometry = robot.geometry().clone();
        let front = w.clear_ahead(robot);
        let cfg = w.config.clone();
        match self.phase.clone() {
            Phase::Blocked { since, last_try } => {
                robot.stop();
                return self.retry_blocked(w, now, since, last_try);
            }
            Phase::Turning => {
                let e = wrap_angle(self.goal[2] - p[2]);
                if e.abs() < cfg.heading_tolerance {
                    robot.stop();
                    // Arrived by the estimate: check it against the walls before saying so
                    // (an instrument is put down where the robot believes it stands).
                    if self.fixes < MAX_FIXES
                        && let Some(s) = w.station_fix(robot)
                        && s[0].hypot(s[1]) > FIX_M
                    {
                        self.fixes += 1;
                        w.odometry.shift(s[0], s[1]);
                        w.log.fixes.push((now, s));
                        if let Ok(path) = w.plan_to((self.goal[0], self.goal[1]), now) {
                            self.path = path;
                            self.next = 0;
                            self.phase = Phase::Following;
                            self.best_left.0 = f64::INFINITY;
                            return NavStep::Running;
                        }
                    }
                    return NavStep::Arrived;
                }
                let omega = (2.0 * e).clamp(-1.0, 1.0);
                let half = omega * geometry.wheel_base_m / 2.0;
                robot.set_wheels(-half, half);
                return NavStep::Running;
            }
            Phase::Following => {}
        }
        if to_goal < cfg.goal_tolerance_m {
            self.phase = Phase::Turning;
            robot.stop();
            return NavStep::Running;
        }
        // Something ahead: stop, mark it, plan around it.
        if front < cfg.stop_m {
            robot.stop();
            let added = w.mark_hits(robot, now);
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
        let (v, omega) = self.pursue(robot, w, p, to_goal, front, &cfg);
        let half = omega * geometry.wheel_base_m / 2.0;
        robot.set_wheels(v - half, v + half);
        NavStep::Running
    }

    /// Gives up, with the reason, on a robot fault, no progress, or the timeout; otherwise the
    /// estimated pose and the distance to the goal.
    fn watchdog<R: Robot + ?Sized>(
        &mut self,
        robot: &mut R,
        w: &mut Navigation,
        now: f64,
    ) -> Result<([f64; 3], f64), NavStep> {
        if let Some(fault) = robot.fault() {
            robot.stop();
            return Err(NavStep::Failed(format!(
                "{fault} on the way to {}",
                self.name
            )));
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
        // A blocked way is waited for, as long as `wait_s` says.
        let stalled = now - self.best_left.1 > self.wait_s;
        let wandering = now - self.best.1 > self.wait_s.max(3.0 * NO_PROGRESS_S);
        if (stalled || wandering) && !matches!(self.phase, Phase::Turning) {
            robot.stop();
            return Err(NavStep::Failed(format!(
                "no way through to {}: no progress for {:.0} s (waiting for it to clear, replanning around it), stuck {to_goal:.2} m away at ({:.2}, {:.2}) behind obstacles the map does not have",
                self.name,
                if stalled {
                    now - self.best_left.1
                } else {
                    now - self.best.1
                },
                p[0],
                p[1]
            )));
        }
        if now - self.started > self.timeout_s {
            robot.stop();
            return Err(NavStep::Failed(format!(
                "timed out after {:.0} s, {to_goal:.2} m from {}",
                self.timeout_s, self.name
            )));
        }
        Ok((p, to_goal))
    }

    /// Blocked: a new plan once a second, giving up when none has come for twice the time
    /// obstacles are remembered.
    fn retry_blocked(
        &mut self,
        w: &mut Navigation,
        now: f64,
        since: f64,
        last_try: f64,
    ) -> NavStep {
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
                    if now - since > 2.0 * w.config.forget_s {
                        return NavStep::Failed(format!(
                            "no path left to {} ({e}); blocked for {:.0} s",
                            self.name,
                            now - since
                        ));
                    }
                }
            }
        }
        NavStep::Running
    }

    /// Pure pursuit of the point `lookahead` ahead along the path, slowed for what is ahead,
    /// steered off walls drift has brought too near, and stopped when the command would not
    /// leave the robot on safe floor: (v, ω).
    fn pursue<R: Robot + ?Sized>(
        &mut self,
        robot: &R,
        w: &mut Navigation,
        p: [f64; 3],
        to_goal: f64,
        front: f64,
        cfg: &super::NavConfig,
    ) -> (f64, f64) {
        while self.next + 1 < self.path.len() {
            let Some(q) = self.path.get(self.next) else {
                break;
            };
            if (q.0 - p[0]).hypot(q.1 - p[1]) < cfg.lookahead_m {
                self.next += 1;
            } else {
                break;
            }
        }
        // A path always has its goal; without one there is nowhere to pursue but the goal.
        let target = self
            .path
            .get(self.next)
            .or(self.path.last())
            .copied()
            .unwrap_or((self.goal[0], self.goal[1]));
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
        for (s, r) in robot.geometry().sonars.iter().zip(robot.ultrasonic()) {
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
                || w.clear_ahead_raw(robot) < BUMPER_M
                || !w.sweep_clear(robot, v, omega, 0.3))
        {
            0.0
        } else {
            v
        };
        (v, omega)
    }
}
