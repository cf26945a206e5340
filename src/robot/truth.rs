//! What only a simulator knows: where the robot truly is, the obstacles truly there, where each
//! instrument truly landed. The [`Robot`](super::Robot) trait carries these so summaries and
//! traces can put the truth beside errand's own account; errand's logic never reads them.

/// An obstacle's outline, in the map frame (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Centre and radius.
    Circle {
        /// Centre x.
        x: f64,
        /// Centre y.
        y: f64,
        /// Radius.
        r: f64,
    },
    /// Two opposite corners.
    Rect {
        /// Lowest x.
        x0: f64,
        /// Lowest y.
        y0: f64,
        /// Highest x.
        x1: f64,
        /// Highest y.
        y1: f64,
    },
}

impl Shape {
    /// Distance from a point to the shape (0 inside).
    pub fn distance(&self, px: f64, py: f64) -> f64 {
        match *self {
            Shape::Circle { x, y, r } => ((px - x).hypot(py - y) - r).max(0.0),
            Shape::Rect { x0, y0, x1, y1 } => {
                let dx = (x0 - px).max(px - x1).max(0.0);
                let dy = (y0 - py).max(py - y1).max(0.0);
                dx.hypot(dy)
            }
        }
    }

    /// Distance along the ray from (px, py) with unit direction (c, s) to the shape, if it hits.
    pub fn ray(&self, px: f64, py: f64, c: f64, s: f64) -> Option<f64> {
        match *self {
            Shape::Circle { x, y, r } => {
                let (ox, oy) = (px - x, py - y);
                let b = ox * c + oy * s;
                let q = ox * ox + oy * oy - r * r;
                let disc = b * b - q;
                if disc < 0.0 {
                    return None;
                }
                let t = -b - disc.sqrt();
                if t >= 0.0 {
                    Some(t)
                } else if q <= 0.0 {
                    Some(0.0)
                } else {
                    None
                }
            }
            Shape::Rect { x0, y0, x1, y1 } => {
                // Slab method.
                let (mut tmin, mut tmax) = (0.0f64, f64::INFINITY);
                for (p, d, lo, hi) in [(px, c, x0, x1), (py, s, y0, y1)] {
                    if d.abs() < 1e-12 {
                        if p < lo || p > hi {
                            return None;
                        }
                    } else {
                        let (a, b) = ((lo - p) / d, (hi - p) / d);
                        tmin = tmin.max(a.min(b));
                        tmax = tmax.min(a.max(b));
                    }
                }
                (tmin <= tmax).then_some(tmin)
            }
        }
    }

    /// The same outline moved by (dx, dy).
    pub fn moved(&self, dx: f64, dy: f64) -> Shape {
        match *self {
            Shape::Circle { x, y, r } => Shape::Circle {
                x: x + dx,
                y: y + dy,
                r,
            },
            Shape::Rect { x0, y0, x1, y1 } => Shape::Rect {
                x0: x0 + dx,
                y0: y0 + dy,
                x1: x1 + dx,
                y1: y1 + dy,
            },
        }
    }
}

/// Where an instrument that left the gripper truly landed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Landing {
    /// Library id.
    pub id: String,
    /// The location (empty: the floor between locations).
    pub location: String,
    /// The bin there (empty: no bin: the table, the tray, the floor).
    pub bin: String,
}

/// A simulator's account of a run: what truly happened, beside what errand believed.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TruthSummary {
    /// Metres truly driven.
    pub distance_m: f64,
    /// Times the robot touched something.
    pub collisions: u32,
    /// The magnet's current, amperes.
    pub magnet_a: f64,
    /// Where every instrument that left the gripper truly landed.
    pub drops: Vec<Landing>,
}
