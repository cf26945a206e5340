//! What the simulated robot touches and what its ultrasonic sensors hear: collisions with the
//! map and the scenario's obstacles, and each sonar's cone ray-cast against both.

use super::SimRobot;

impl SimRobot {
    /// Whether a disc of the robot's radius at (x, y) touches a wall or an obstacle; its name.
    pub(super) fn touches(&self, x: f64, y: f64, t: f64) -> Option<String> {
        let r = self.geometry.radius_m;
        let res = self.map.resolution;
        let steps = (r / res).ceil() as i64 + 1;
        if let Some(c) = self.map.cell_at(x, y) {
            // The nearest cell that is not free lies `k` cells away (counting diagonals as
            // one): no square of it comes nearer than k − 1 cells' width.
            let k = self.map.clearance_of(&self.clearance, c);
            let clear = (f64::from(k) - 1.0) * res > r + 1e-9;
            for dy in (-steps..=steps).filter(|_| !clear) {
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

    /// Range along a ray from (x, y) in direction a to the first wall or obstacle, if within
    /// max; `wall` is the map's own range along it.
    fn cast(&self, x: f64, y: f64, a: f64, max: f64, wall: f64) -> Option<f64> {
        let mut best: Option<f64> = None;
        // The ray's direction, worked out only when there is an obstacle to cast it at.
        let (s, c) = if self.scenario.obstacles.is_empty() {
            (0.0, 0.0)
        } else {
            a.sin_cos()
        };
        for o in &self.scenario.obstacles {
            if let Some(shape) = o.at(self.time)
                && let Some(hit) = shape.ray(x, y, c, s)
                && hit <= max
            {
                best = Some(best.map_or(hit, |b: f64| b.min(hit)));
            }
        }
        match best {
            Some(b) if b < wall => Some(b),
            _ if wall < max => Some(wall),
            _ => best,
        }
    }

    pub(super) fn sense(&mut self) {
        const N_RAYS: usize = 5;
        let noise = self.scenario.noise.sonar_m;
        let sonars = std::mem::take(&mut self.geometry.sonars);
        // The walls' ranges along every ray: the same while the robot stands still (the map
        // does not move), so worked out again only when it has moved.
        // Only the nearest wall of a cone counts (below, with the obstacles, an echo is the
        // nearest of all), so a ray is cast no farther than the nearest wall found so far in
        // its cone: one that reaches that far gives that range, which changes no echo. First
        // the ray that was the nearest last time (the robot has moved a few centimetres), then
        // the middle one and outwards.
        const ORDER: [usize; N_RAYS] = [2, 1, 3, 0, 4];
        let pose = [self.x, self.y, self.theta].map(f64::to_bits);
        if self.walls_seen.0 != pose || self.walls_seen.1.len() != sonars.len() * N_RAYS {
            let mut walls = vec![0.0; sonars.len() * N_RAYS];
            let mut firsts = std::mem::take(&mut self.nearest_ray);
            firsts.resize(sonars.len(), ORDER[0]);
            for ((sonar, cone), first) in sonars
                .iter()
                .zip(walls.chunks_exact_mut(N_RAYS))
                .zip(firsts.iter_mut())
            {
                let (sx, sy, a) = self.sonar_origin(sonar);
                let mut nearest = sonar.max_m;
                let mut nearest_k = *first;
                let order =
                    std::iter::once(*first).chain(ORDER.into_iter().filter(|&k| k != *first));
                for k in order {
                    let off = sonar.cone * (k as f64 / (N_RAYS - 1) as f64 - 0.5);
                    let wall = self.map.ray(&self.clearance, sx, sy, a + off, nearest);
                    if wall < nearest {
                        nearest = wall;
                        nearest_k = k;
                    }
                    if let Some(w) = cone.get_mut(k) {
                        *w = wall;
                    }
                }
                *first = nearest_k;
            }
            self.nearest_ray = firsts;
            self.walls_seen = (pose, walls);
        }
        let mut readings = Vec::with_capacity(sonars.len());
        for (i, sonar) in sonars.iter().enumerate() {
            let (sx, sy, a) = self.sonar_origin(sonar);
            // The sensor sits on the robot's rim; the echo is the nearest in its cone.
            let mut nearest: Option<f64> = None;
            for k in 0..N_RAYS {
                let off = sonar.cone * (k as f64 / (N_RAYS - 1) as f64 - 0.5);
                let wall = self.walls_seen.1.get(i * N_RAYS + k).copied();
                let wall = wall.unwrap_or(sonar.max_m);
                if let Some(d) = self.cast(sx, sy, a + off, sonar.max_m, wall) {
                    nearest = Some(nearest.map_or(d, |n: f64| n.min(d)));
                }
            }
            let mut reading =
                nearest.map(|d| (d + noise * self.rng.normal()).clamp(sonar.min_m, sonar.max_m));
            // Faults draw only when they are set, so runs without them stay as they were.
            let f = &self.scenario.faults;
            if f.sonar_dropout > 0.0 && self.rng.uniform() < f.sonar_dropout {
                reading = None;
            }
            if f.sonar_ghost > 0.0 && self.rng.uniform() < f.sonar_ghost {
                reading = Some(sonar.min_m + (sonar.max_m - sonar.min_m) * self.rng.uniform());
            }
            readings.push(reading);
        }
        self.geometry.sonars = sonars;
        self.sonar = readings;
    }

    /// Where a sonar sits (on the robot's rim) and which way it looks.
    fn sonar_origin(&self, sonar: &crate::robot::Sonar) -> (f64, f64, f64) {
        let a = self.theta + sonar.angle;
        (
            self.x + self.geometry.radius_m * a.cos(),
            self.y + self.geometry.radius_m * a.sin(),
            a,
        )
    }
}
