//! Avoidance: echoes the map does not explain, marked on the costmap; the footprint's sweep
//! checked against every echo in the robot's own frame, and against the walls on the estimate;
//! how far is clear straight ahead.

use super::Navigation;
use crate::robot::Robot;

/// A ray cast along a sonar's cone for the estimated pose, as far as `upto`: `range` is the
/// map's range along it when it met a wall before `upto` or `upto` is the sonar's reach (the
/// ray cast whole); otherwise (`range == upto`) the wall lies at `upto` or farther.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Cast {
    range: f64,
    upto: f64,
}

impl Cast {
    /// Whether `range` is the whole ray's range (`max`: the sonar's reach).
    fn exact(&self, max: f64) -> bool {
        self.range < self.upto || self.upto >= max
    }
}

impl Navigation {
    /// Each sonar's echo, when the map does not explain it (a person, a cart, a closed door):
    /// (sonar index, range). Walls the map has are the planner's business, not avoidance's.
    pub fn unexplained_echoes(&self) -> Vec<(usize, f64)> {
        self.echoes.clone()
    }

    pub(super) fn find_unexplained_echoes<R: Robot + ?Sized>(
        &mut self,
        robot: &R,
    ) -> Vec<(usize, f64)> {
        const RAYS: usize = 9;
        let p = self.odometry.pose();
        let g = robot.geometry();
        let mut out = Vec::new();
        // Rays cast for another pose are cast again.
        let key = p.map(f64::to_bits);
        if self.expected.0 != key || self.expected.1.len() != g.sonars.len() * RAYS {
            self.expected = (key, vec![None; g.sonars.len() * RAYS]);
        }
        let u = self.config.unexplained_m;
        self.explainer.resize(g.sonars.len(), 0);
        for (i, (s, range)) in g.sonars.iter().zip(robot.ultrasonic()).enumerate() {
            let Some(d) = range else { continue };
            let a = p[2] + s.angle;
            let (sx, sy) = (p[0] + g.radius_m * a.cos(), p[1] + g.radius_m * a.sin());
            // The nearest the map explains across the cone.
            // Sampled more finely than any sensor model would, so a door frame's corner at the
            // edge of the cone is explained too.
            // Explained as soon as one ray of the cone explains it (the nearest would too): most
            // echoes are the walls the first ray meets.
            // A ray explains the echo when the map's range along it is at most d + u: cast as
            // far as `reach` beyond that (never farther than the sonar sees), a ray that meets
            // nothing there says no as the whole ray would. `reach − u > d` is checked as
            // computed, so that answer is the one the whole ray's range gives.
            let reach = d + u + 0.01;
            let stop = if reach - u > d {
                reach.min(s.max_m)
            } else {
                s.max_m
            };
            // First the ray that explained this sonar's last echo (the estimate has moved a
            // few centimetres): whichever explains, the answer is the same.
            let first = self.explainer.get(i).copied().unwrap_or(0);
            let order = std::iter::once(first).chain((0..RAYS).filter(|&k| k != first));
            let mut explainer = None;
            let explained = order.into_iter().any(|k| {
                let f = k as f64 / (RAYS - 1) as f64 - 0.5;
                let slot = i * RAYS + k;
                let known = self.expected.1.get(slot).copied().flatten();
                let cast = match known {
                    Some(c) if c.exact(s.max_m) || c.upto >= stop => c,
                    _ => {
                        let c = Cast {
                            range: self
                                .ward
                                .map
                                .ray(&self.clearance, sx, sy, a + f * s.cone, stop),
                            upto: stop,
                        };
                        if let Some(e) = self.expected.1.get_mut(slot) {
                            *e = Some(c);
                        }
                        c
                    }
                };
                // Not exact: the range is at least `upto` ≥ `stop` — farther than explains.
                let explains = cast.exact(s.max_m) && d >= cast.range - u;
                if explains {
                    explainer = Some(k);
                }
                explains
            });
            if let Some((k, e)) = explainer.zip(self.explainer.get_mut(i)) {
                *e = k;
            }
            if explained {
                continue;
            }
            // An echo from right beside a wall is the wall, seen from a pose a little off the
            // estimate (door frames' corners are where that shows).
            let (hx, hy) = (
                p[0] + (g.radius_m + d) * a.cos(),
                p[1] + (g.radius_m + d) * a.sin(),
            );
            let near_wall = self.ward.map.cell_at(hx, hy).is_none_or(|c| {
                let k = self.ward.map.clearance_of(&self.clearance, c);
                (k as f64) * self.ward.map.resolution
                    <= self.config.unexplained_m + self.ward.map.resolution
            });
            if !near_wall {
                out.push((i, d));
            }
        }
        out
    }

    pub(super) fn mark_hits<R: Robot + ?Sized>(&mut self, robot: &R, now: f64) -> usize {
        let p = self.odometry.pose();
        let g = robot.geometry().clone();
        let mut added = 0;
        for (i, d) in self.unexplained_echoes() {
            if d >= 1.5 {
                continue;
            }
            let Some(sonar) = g.sonars.get(i) else {
                continue;
            };
            let a = p[2] + sonar.angle;
            // Obstacles have depth: mark the echo and a little behind it, across the cone.
            for (depth, spread) in [(0.0, 0.0), (0.15, 0.0), (0.3, 0.0), (0.0, -0.5), (0.0, 0.5)] {
                let aa = a + spread * sonar.cone;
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
    pub(super) fn sweep_clear<R: Robot + ?Sized>(
        &mut self,
        robot: &R,
        v: f64,
        omega: f64,
        dt: f64,
    ) -> bool {
        const SPREAD: [f64; 3] = [-0.5, 0.0, 0.5];
        let g = robot.geometry();
        let r = g.radius_m + 0.01;
        // The points' directions depend on the sonars alone: worked out again only when they
        // are other sonars.
        let key = g
            .sonars
            .iter()
            .flat_map(|s| [s.angle.to_bits(), s.cone.to_bits()]);
        if !self.sweep_dirs.0.iter().copied().eq(key.clone()) {
            let key = key.collect();
            let dirs = g
                .sonars
                .iter()
                .flat_map(|s| SPREAD.map(|f| s.angle + f * s.cone))
                .map(|a| (a.cos(), a.sin()))
                .collect();
            self.sweep_dirs = (key, dirs);
        }
        let ranges = robot.ultrasonic();
        // Each echo's points with their distance from the robot's centre.
        let mut points = Vec::with_capacity(15);
        for (range, dirs) in ranges
            .iter()
            .zip(self.sweep_dirs.1.chunks_exact(SPREAD.len()))
        {
            let Some(d) = range else { continue };
            let dist = g.radius_m + d;
            for &(c, s) in dirs {
                let (px, py) = (dist * c, dist * s);
                points.push((px, py, px.hypot(py)));
            }
        }
        (1..=3).all(|k| {
            let t = dt * k as f64 / 3.0;
            let th = omega * t / 2.0;
            let (cx, cy) = (v * t * th.cos(), v * t * th.sin());
            points.iter().all(|&(px, py, now)| {
                // Only points the robot moves toward count: it is already clear of the rest.
                let then = (px - cx).hypot(py - cy);
                then >= r || then >= now
            })
        })
    }

    /// Whether driving at (v, ω) for `dt` keeps the robot's estimated footprint off the walls.
    pub(super) fn safe_after(&self, v: f64, omega: f64, dt: f64) -> bool {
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
    pub(super) fn clear_ahead<R: Robot + ?Sized>(&self, robot: &R) -> f64 {
        self.clear_ahead_of(robot, &self.echoes, 0.05)
    }

    /// Like [`Navigation::clear_ahead`] over every echo, walls included: the bumper of last
    /// resort when dead reckoning has drifted and the map no longer lines up.
    pub(super) fn clear_ahead_raw<R: Robot + ?Sized>(&self, robot: &R) -> f64 {
        let all: Vec<(usize, f64)> = robot
            .ultrasonic()
            .into_iter()
            .enumerate()
            .filter_map(|(i, r)| r.map(|d| (i, d)))
            .collect();
        self.clear_ahead_of(robot, &all, 0.02)
    }

    pub(super) fn clear_ahead_of<R: Robot + ?Sized>(
        &self,
        robot: &R,
        echoes: &[(usize, f64)],
        extra: f64,
    ) -> f64 {
        let g = robot.geometry();
        let band = g.radius_m + extra;
        let mut clear = f64::INFINITY;
        for &(i, d) in echoes {
            let Some(s) = g.sonars.get(i) else {
                continue;
            };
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
