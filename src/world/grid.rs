//! The occupancy grid: what a map says about each cell, and the map's place in the world.

use crate::plan::{Cell, Passable};

/// Occupancy values as ROS has them.
pub const FREE: i8 = 0;
/// A cell certainly occupied.
pub const OCCUPIED: i8 = 100;
/// A cell nobody knows about.
pub const UNKNOWN: i8 = -1;

/// For each cell of a map, how many cells away (Chebyshev, centre to centre) the nearest cell
/// that is not free is, from [`OccupancyGrid::clearance`]; with the step a ray marches from a
/// cell of each clearance.
#[derive(Debug, Clone, PartialEq)]
pub struct Clearance {
    /// Per cell, in the grid's order.
    cells: Vec<u16>,
    /// The march's step from a cell of each clearance up to the largest, metres.
    steps: Vec<f64>,
    /// The resolution the steps are for.
    resolution: f64,
}

/// How far a ray marches from a cell of clearance `k`: the clearance less one and a half
/// cells, at least half a cell.
fn step(k: u16, res: f64) -> f64 {
    ((f64::from(k) - 1.5) * res).max(res * 0.5)
}

/// An occupancy grid in image order (row 0 is the top row of the map image), with the metric
/// frame of a ROS map: `origin` is the pose of the lower-left corner of the lower-left cell.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Metres per cell.
    pub resolution: f64,
    /// `[x, y, yaw]` of the lower-left corner, map metres and radians.
    pub origin: [f64; 3],
    /// -1 unknown, 0 free … 100 occupied; `width × height`, row 0 at the top.
    cells: Vec<i8>,
}

impl OccupancyGrid {
    /// A grid from cells in image order.
    pub fn new(width: u32, height: u32, resolution: f64, origin: [f64; 3], cells: Vec<i8>) -> Self {
        assert_eq!(
            cells.len(),
            width as usize * height as usize,
            "cells do not fit the size"
        );
        OccupancyGrid {
            width,
            height,
            resolution,
            origin,
            cells,
        }
    }

    /// A cell's clearance (see [`OccupancyGrid::clearance`]); 0 (not free) for a cell off the
    /// map or a table of another map.
    pub fn clearance_of(&self, clearance: &Clearance, c: Cell) -> u16 {
        if c.0 >= self.width || c.1 >= self.height {
            return 0;
        }
        let i = c.1 as usize * self.width as usize + c.0 as usize;
        clearance.cells.get(i).copied().unwrap_or(0)
    }

    /// The value of a cell (column, row from the top); a cell off the map is occupied.
    pub fn get(&self, c: Cell) -> i8 {
        if c.0 >= self.width || c.1 >= self.height {
            return OCCUPIED;
        }
        let i = c.1 as usize * self.width as usize + c.0 as usize;
        self.cells.get(i).copied().unwrap_or(OCCUPIED)
    }

    /// The cells in `nav_msgs/OccupancyGrid` order: the bottom row first.
    pub fn ros_data(&self) -> Vec<i8> {
        let w = self.width as usize;
        self.cells.rchunks(w).flatten().copied().collect()
    }

    /// Width and height in metres.
    pub fn size_m(&self) -> (f64, f64) {
        (
            self.width as f64 * self.resolution,
            self.height as f64 * self.resolution,
        )
    }

    /// The cell holding the point (x, y) in map metres, if it is on the map.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<Cell> {
        let (c, r) = self.cell_coords(x, y)?;
        // floor(c) < 0 exactly when c < 0, and floor(c) ≥ width when c ≥ width; in between the
        // cast truncates as `floor` would (and costs no call).
        if c < 0.0 || r < 0.0 || c >= self.width as f64 || r >= self.height as f64 {
            return None;
        }
        Some((c as u32, self.height - 1 - r as u32))
    }

    /// Fractional (column, row-from-the-bottom) of a point: the inverse of the origin's pose.
    fn cell_coords(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let (dx, dy) = (x - self.origin[0], y - self.origin[1]);
        if self.origin[2] == 0.0 {
            // What the rotation below gives for a zero yaw, without computing its sine.
            return Some((dx / self.resolution, dy / self.resolution));
        }
        let (s, c) = self.origin[2].sin_cos();
        let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
        Some((u / self.resolution, v / self.resolution))
    }

    /// The centre of a cell in map metres.
    pub fn centre(&self, cell: Cell) -> (f64, f64) {
        let u = (cell.0 as f64 + 0.5) * self.resolution;
        let v = ((self.height - 1 - cell.1) as f64 + 0.5) * self.resolution;
        let (s, c) = self.origin[2].sin_cos();
        (
            self.origin[0] + c * u - s * v,
            self.origin[1] + s * u + c * v,
        )
    }

    /// For each cell, how many cells away (Chebyshev, centre to centre) the nearest cell that is
    /// not free is — a lower bound of the Euclidean distance, so a ray may safely jump that far
    /// (less one cell) when casting sonar echoes. Off-map counts as not free.
    ///
    /// Two raster passes over the grid framed by a ring of off-map cells, each cell the least of
    /// itself and its neighbours already passed plus one: exact for the chessboard distance
    /// (Rosenfeld and Pfaltz).
    #[allow(
        clippy::indexing_slicing,
        reason = "`d` is (w + 2) × (h + 2) and every index is a row 1..=h and column 1..=w of it \
                  or their neighbours; `cells` is w × h (checked in `new`)"
    )]
    pub fn clearance(&self) -> Clearance {
        let (w, h) = (self.width as usize, self.height as usize);
        let pw = w + 2;
        let mut d = vec![0u16; pw * (h + 2)];
        for r in 0..h {
            for c in 0..w {
                if (0..50).contains(&self.cells[r * w + c]) {
                    d[(r + 1) * pw + c + 1] = u16::MAX;
                }
            }
        }
        let near = |a: u16, b: u16| a.min(b.saturating_add(1));
        for r in 1..=h {
            for c in 1..=w {
                let i = r * pw + c;
                let up = i - pw;
                let least = d[i - 1].min(d[up - 1]).min(d[up]).min(d[up + 1]);
                d[i] = near(d[i], least);
            }
        }
        for r in (1..=h).rev() {
            for c in (1..=w).rev() {
                let i = r * pw + c;
                let down = i + pw;
                let least = d[i + 1].min(d[down - 1]).min(d[down]).min(d[down + 1]);
                d[i] = near(d[i], least);
            }
        }
        let cells: Vec<u16> = (1..=h)
            .flat_map(|r| d[r * pw + 1..r * pw + 1 + w].iter().copied())
            .collect();
        let most = cells.iter().copied().max().unwrap_or(0);
        Clearance {
            steps: (0..=most).map(|k| step(k, self.resolution)).collect(),
            cells,
            resolution: self.resolution,
        }
    }

    /// Distance along a ray from (x, y) in direction `a` to the first cell that is not free, up
    /// to `max` metres, marching by `clearance` (from [`OccupancyGrid::clearance`]): from the
    /// start, a step of the clearance less one and a half cells (at least half a cell) at a
    /// time, until a sample falls on a cell that is not free or off the map.
    pub fn ray(&self, clearance: &Clearance, x: f64, y: f64, a: f64, max: f64) -> f64 {
        let (s, c) = a.sin_cos();
        let res = self.resolution;
        let (ox, oy) = (self.origin[0], self.origin[1]);
        let (w, h) = (self.width as usize, self.height as usize);
        let inv = 1.0 / res;
        // Below, a sample's cell is worked out in cell units, from the start's and the
        // direction's: that differs from the cell of the sample's own coordinates (`cell_at`)
        // by less than 1e-9 of a cell while every magnitude stays below a million cells (a few
        // units in the last place of each). Within 1e-8 of a cell's edge, where it could tell
        // another cell, the sample's own coordinates are used. Outside those bounds (and for a
        // turned map or a table of another map), the plain march.
        let magnitude = (x.abs() + y.abs() + ox.abs() + oy.abs() + max.abs()) * inv;
        let fast = self.origin[2] == 0.0
            && res.is_finite()
            && res > 0.0
            && magnitude < 1e6
            && c.is_finite()
            && s.is_finite()
            && clearance.resolution == res
            && clearance.cells.len() == w * h;
        let mut d = 0.0;
        if !fast {
            while d < max {
                let Some(cell) = self.cell_at(x + c * d, y + s * d) else {
                    return d;
                };
                let k = self.clearance_of(clearance, cell);
                if k == 0 {
                    return d;
                }
                d += step(k, res);
            }
            return max;
        }
        let (ax, bx) = ((x - ox) * inv, c * inv);
        let (ay, by) = ((y - oy) * inv, s * inv);
        // Whether `q` lies within 1e-8 of a whole number, `t` being it cut to one.
        let near_edge = |q: f64, t: i64| {
            let f = q - t as f64;
            f.abs() < 1e-8 || f.abs() > 1.0 - 1e-8
        };
        let (wf, hf) = (w as f64, h as f64);
        let top = h.saturating_sub(1);
        while d < max {
            let (mut u, mut v) = (ax + bx * d, ay + by * d);
            let (mut cu, mut cv) = (u as i64, v as i64);
            if near_edge(u, cu) || near_edge(v, cv) {
                // As `cell_at` has it.
                (u, v) = ((x + c * d - ox) / res, (y + s * d - oy) / res);
                (cu, cv) = (u as i64, v as i64);
            }
            // Off the map below zero or at the size and beyond; inside, `cu` and `cv` are
            // the column and the row from the bottom.
            if u < 0.0 || v < 0.0 || u >= wf || v >= hf {
                return d;
            }
            let cell = (top - cv as usize) * w + cu as usize;
            let k = clearance.cells.get(cell).copied().unwrap_or(0);
            if k == 0 {
                return d;
            }
            d += clearance
                .steps
                .get(usize::from(k))
                .copied()
                .unwrap_or_else(|| step(k, res));
        }
        max
    }

    /// The cells a robot of `radius_m` can stand on: free cells (unknown counts as blocked), then
    /// every cell within the radius of a blocked one blocked too.
    pub fn passable(&self, radius_m: f64) -> Passable {
        let free = Passable::from_fn(self.width, self.height, |c, r| {
            let v = self.get((c, r));
            (0..50).contains(&v)
        });
        free.inflate(radius_m / self.resolution)
    }
}
