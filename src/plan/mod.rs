//! Path planning on occupancy grids: 8-connected moves, octile costs (1 straight, √2 diagonal),
//! no corner cutting — a diagonal step needs both orthogonal neighbours free (the Moving AI rule).
//!
//! Two searches give the same optimal lengths: Jump Point Search ([`Algorithm::Jps`], the
//! default, for uniform-cost grids) and plain A* ([`Algorithm::AStar`], the reference it is tested
//! against). Both run on a [`Passable`] bitmap with a blocked border, over flat arrays indexed by
//! cell, with no hashing on the hot path; a [`Planner`] keeps its buffers between queries and
//! resets them with a generation stamp, not by clearing.
//!
//! Architecture invariant: `plan` knows cells, not metres, maps or robots.

mod astar;
mod jps;

use std::collections::BinaryHeap;
use std::fmt;

/// A cell: (column, row), row 0 at the top (image order, as Moving AI and PNG files have it).
pub type Cell = (u32, u32);

/// √2, the cost of a diagonal step.
pub const SQRT2: f64 = std::f64::consts::SQRT_2;

/// Octile distance: the cost of the best path between two cells on an empty grid.
pub fn octile(a: Cell, b: Cell) -> f64 {
    let dx = (a.0 as i64 - b.0 as i64).unsigned_abs() as f64;
    let dy = (a.1 as i64 - b.1 as i64).unsigned_abs() as f64;
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo) + lo * SQRT2
}

/// Which cells may be entered, with a blocked one-cell border so searches need no bounds checks.
#[derive(Clone, PartialEq, Eq)]
pub struct Passable {
    width: u32,
    height: u32,
    /// (width + 2) × (height + 2), 1 = free.
    cells: Vec<u8>,
}

impl fmt::Debug for Passable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Passable({}×{}, {} free)",
            self.width,
            self.height,
            self.free_count()
        )
    }
}

impl Passable {
    /// A grid where `free(col, row)` says which cells may be entered.
    pub fn from_fn(width: u32, height: u32, mut free: impl FnMut(u32, u32) -> bool) -> Self {
        let pw = width as usize + 2;
        let mut cells = vec![0u8; pw * (height as usize + 2)];
        for r in 0..height {
            for c in 0..width {
                cells[(r as usize + 1) * pw + c as usize + 1] = u8::from(free(c, r));
            }
        }
        Passable {
            width,
            height,
            cells,
        }
    }

    /// Width in cells.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in cells.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Whether the cell is on the grid and free.
    pub fn is_free(&self, c: Cell) -> bool {
        c.0 < self.width && c.1 < self.height && self.cells[self.index(c)] != 0
    }

    /// How many cells are free.
    pub fn free_count(&self) -> usize {
        self.cells.iter().filter(|&&x| x != 0).count()
    }

    #[inline]
    fn stride(&self) -> usize {
        self.width as usize + 2
    }

    #[inline]
    fn index(&self, c: Cell) -> usize {
        (c.1 as usize + 1) * self.stride() + c.0 as usize + 1
    }

    #[inline]
    fn cell_of(&self, i: usize) -> Cell {
        let s = self.stride();
        ((i % s - 1) as u32, (i / s - 1) as u32)
    }

    /// The grid with every cell within `radius` cells (centre to centre) of a blocked cell blocked
    /// too: the robot's footprint as a disc. Cells off the grid count as blocked.
    pub fn inflate(&self, radius: f64) -> Passable {
        if radius <= 0.0 {
            return self.clone();
        }
        let r = radius.ceil() as i64;
        let r2 = radius * radius + 1e-9;
        let offsets: Vec<(i64, i64)> = (-r..=r)
            .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
            .filter(|&(dx, dy)| ((dx * dx + dy * dy) as f64) <= r2)
            .collect();
        let mut out = self.clone();
        let (w, h) = (self.width as i64, self.height as i64);
        // Only blocked cells that touch a free one (and the border) can block anything new.
        for row in -1..=h {
            for col in -1..=w {
                let blocked = !(0..w).contains(&col)
                    || !(0..h).contains(&row)
                    || !self.is_free((col as u32, row as u32));
                if !blocked {
                    continue;
                }
                let touches_free = [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().any(|(dx, dy)| {
                    let (c, r) = (col + dx, row + dy);
                    (0..w).contains(&c) && (0..h).contains(&r) && self.is_free((c as u32, r as u32))
                });
                if !touches_free {
                    continue;
                }
                for &(dx, dy) in &offsets {
                    let (c, r) = (col + dx, row + dy);
                    if (0..w).contains(&c) && (0..h).contains(&r) {
                        let i = out.index((c as u32, r as u32));
                        out.cells[i] = 0;
                    }
                }
            }
        }
        out
    }

    /// Every cell reachable from `from` (8-connected, no corner cutting), as a bitmap in the same
    /// layout: what `check` uses to prove locations reachable from the dock with one flood fill.
    pub fn reachable_from(&self, from: Cell) -> Reachable {
        let mut seen = vec![false; self.cells.len()];
        if self.is_free(from) {
            let s = self.stride() as isize;
            let mut stack = vec![self.index(from)];
            seen[self.index(from)] = true;
            while let Some(i) = stack.pop() {
                for (d, diag) in neighbour_steps(s) {
                    let j = (i as isize + d) as usize;
                    if self.cells[j] == 0 || seen[j] {
                        continue;
                    }
                    if let Some((a, b)) = diag
                        && (self.cells[(i as isize + a) as usize] == 0
                            || self.cells[(i as isize + b) as usize] == 0)
                    {
                        continue;
                    }
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        Reachable {
            stride: self.stride(),
            width: self.width,
            height: self.height,
            seen,
        }
    }
}

/// The eight steps from a cell as index offsets; diagonals carry the two orthogonal steps that
/// must be free for the move (no corner cutting).
fn neighbour_steps(s: isize) -> [(isize, Option<(isize, isize)>); 8] {
    [
        (1, None),
        (-1, None),
        (s, None),
        (-s, None),
        (s + 1, Some((s, 1))),
        (s - 1, Some((s, -1))),
        (-s + 1, Some((-s, 1))),
        (-s - 1, Some((-s, -1))),
    ]
}

/// The result of a flood fill.
pub struct Reachable {
    stride: usize,
    width: u32,
    height: u32,
    seen: Vec<bool>,
}

impl Reachable {
    /// Whether `c` was reached.
    pub fn contains(&self, c: Cell) -> bool {
        c.0 < self.width
            && c.1 < self.height
            && self.seen[(c.1 as usize + 1) * self.stride + c.0 as usize + 1]
    }
}

/// Which search to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Algorithm {
    /// Jump Point Search (no corner cutting): the default on uniform-cost grids.
    #[default]
    Jps,
    /// Plain A*.
    AStar,
}

/// A path found.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// Every cell from start to goal, both included, each a step (straight or diagonal) from the
    /// last.
    pub cells: Vec<Cell>,
    /// Its cost in cells (1 per straight step, √2 per diagonal one).
    pub length: f64,
    /// Cells taken off the open list.
    pub expanded: u64,
}

/// Why no path was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoPath {
    /// The start is off the grid.
    StartOffGrid,
    /// The goal is off the grid.
    GoalOffGrid,
    /// The start cell is blocked (or inside an inflated obstacle).
    StartBlocked,
    /// The goal cell is blocked (or inside an inflated obstacle).
    GoalBlocked,
    /// Both are free, but no path joins them.
    Disconnected {
        /// Cells expanded before the search ran out.
        expanded: u64,
    },
}

impl fmt::Display for NoPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NoPath::StartOffGrid => f.write_str("the start is off the map"),
            NoPath::GoalOffGrid => f.write_str("the goal is off the map"),
            NoPath::StartBlocked => {
                f.write_str("the start is blocked (in an obstacle or too close to one)")
            }
            NoPath::GoalBlocked => {
                f.write_str("the goal is blocked (in an obstacle or too close to one)")
            }
            NoPath::Disconnected { .. } => {
                f.write_str("no path joins start and goal (they are disconnected)")
            }
        }
    }
}

/// Search state kept between queries.
#[derive(Debug, Default)]
pub struct Planner {
    g: Vec<f64>,
    parent: Vec<u32>,
    /// `stamp[i] == generation`: cell i was reached in this search; `closed_gen`: and closed.
    stamp: Vec<u32>,
    closed: Vec<u32>,
    generation: u32,
    open: BinaryHeap<Open>,
}

/// An open-list entry: lowest f first, then highest g (deeper first breaks ties toward the goal).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    i: u32,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.f.total_cmp(&self.f)
            .then(self.g.total_cmp(&o.g))
            .then(o.i.cmp(&self.i))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

impl Planner {
    /// A planner with no buffers yet (they grow to the first grid's size).
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes of search state per grid cell, for the memory figure.
    pub const STATE_BYTES_PER_CELL: usize = 8 + 4 + 4 + 4;

    fn begin(&mut self, grid: &Passable) {
        let n = grid.cells.len();
        if self.g.len() < n {
            self.g.resize(n, 0.0);
            self.parent.resize(n, u32::MAX);
            self.stamp.resize(n, 0);
            self.closed.resize(n, 0);
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.closed.iter_mut().for_each(|s| *s = 0);
            self.generation = 1;
        }
        self.open.clear();
    }

    /// The shortest path from `start` to `goal`.
    pub fn plan(
        &mut self,
        grid: &Passable,
        start: Cell,
        goal: Cell,
        algorithm: Algorithm,
    ) -> Result<Path, NoPath> {
        let on = |c: Cell| c.0 < grid.width && c.1 < grid.height;
        if !on(start) {
            return Err(NoPath::StartOffGrid);
        }
        if !on(goal) {
            return Err(NoPath::GoalOffGrid);
        }
        if !grid.is_free(start) {
            return Err(NoPath::StartBlocked);
        }
        if !grid.is_free(goal) {
            return Err(NoPath::GoalBlocked);
        }
        self.begin(grid);
        let result = match algorithm {
            Algorithm::AStar => astar::search(self, grid, start, goal),
            Algorithm::Jps => jps::search(self, grid, start, goal),
        };
        let expanded = result.map_err(|expanded| NoPath::Disconnected { expanded })?;
        let (cells, length) = self.path(grid, start, goal);
        Ok(Path {
            cells,
            length,
            expanded,
        })
    }

    /// Follows parents from the goal, filling straight and diagonal runs between jump points.
    fn path(&self, grid: &Passable, start: Cell, goal: Cell) -> (Vec<Cell>, f64) {
        let mut points = vec![goal];
        let mut i = grid.index(goal);
        let s = grid.index(start);
        while i != s {
            i = self.parent[i] as usize;
            points.push(grid.cell_of(i));
        }
        points.reverse();
        let mut cells = vec![start];
        let mut length = 0.0;
        for w in points.windows(2) {
            let (a, b) = (w[0], w[1]);
            length += octile(a, b);
            let (mut x, mut y) = (a.0 as i64, a.1 as i64);
            let (dx, dy) = ((b.0 as i64 - x).signum(), (b.1 as i64 - y).signum());
            while (x, y) != (b.0 as i64, b.1 as i64) {
                // Runs between jump points are straight or diagonal, never a mix.
                if x != b.0 as i64 {
                    x += dx;
                }
                if y != b.1 as i64 {
                    y += dy;
                }
                cells.push((x as u32, y as u32));
            }
        }
        (cells, length)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str]) -> Passable {
        let h = rows.len() as u32;
        let w = rows[0].len() as u32;
        Passable::from_fn(w, h, |c, r| rows[r as usize].as_bytes()[c as usize] == b'.')
    }

    /// A deterministic generator for random grids.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
    }

    #[test]
    fn corners_are_not_cut() {
        let g = grid(&["..", "#."]);
        let mut p = Planner::new();
        for algo in [Algorithm::AStar, Algorithm::Jps] {
            // (0,0) → (1,1) diagonally would cut the blocked (0,1): it goes round.
            let path = p.plan(&g, (0, 0), (1, 1), algo).unwrap();
            assert_eq!(path.length, 2.0, "{algo:?}");
            assert_eq!(path.cells, vec![(0, 0), (1, 0), (1, 1)]);
        }
    }

    #[test]
    fn no_path_says_why() {
        let g = grid(&[".#.", ".#.", ".#."]);
        let mut p = Planner::new();
        assert!(matches!(
            p.plan(&g, (0, 0), (2, 2), Algorithm::Jps),
            Err(NoPath::Disconnected { .. })
        ));
        assert_eq!(
            p.plan(&g, (1, 0), (2, 2), Algorithm::Jps),
            Err(NoPath::StartBlocked)
        );
        assert_eq!(
            p.plan(&g, (0, 0), (1, 1), Algorithm::AStar),
            Err(NoPath::GoalBlocked)
        );
        assert_eq!(
            p.plan(&g, (0, 9), (1, 1), Algorithm::AStar),
            Err(NoPath::StartOffGrid)
        );
    }

    #[test]
    fn jps_matches_astar_on_random_grids() {
        let mut rng = Rng(0xfeed_beef);
        let mut p = Planner::new();
        for round in 0..300 {
            let (w, h) = (3 + (rng.next() % 40) as u32, 3 + (rng.next() % 40) as u32);
            let density = rng.next() % 45;
            let g = Passable::from_fn(w, h, |_, _| rng.next() % 100 >= density);
            for _ in 0..10 {
                let s = (
                    (rng.next() % w as u64) as u32,
                    (rng.next() % h as u64) as u32,
                );
                let t = (
                    (rng.next() % w as u64) as u32,
                    (rng.next() % h as u64) as u32,
                );
                let a = p.plan(&g, s, t, Algorithm::AStar);
                let j = p.plan(&g, s, t, Algorithm::Jps);
                match (&a, &j) {
                    (Ok(a), Ok(j)) => {
                        assert!(
                            (a.length - j.length).abs() < 1e-9,
                            "round {round}: {s:?}→{t:?} A* {} JPS {}",
                            a.length,
                            j.length
                        );
                        // The JPS path is a real path: every step legal, length as claimed.
                        let mut len = 0.0;
                        for w2 in j.cells.windows(2) {
                            let (dx, dy) = (
                                w2[1].0 as i64 - w2[0].0 as i64,
                                w2[1].1 as i64 - w2[0].1 as i64,
                            );
                            assert!(dx.abs() <= 1 && dy.abs() <= 1 && (dx, dy) != (0, 0));
                            assert!(g.is_free(w2[1]));
                            if dx != 0 && dy != 0 {
                                assert!(g.is_free(((w2[0].0 as i64 + dx) as u32, w2[0].1)));
                                assert!(g.is_free((w2[0].0, (w2[0].1 as i64 + dy) as u32)));
                                len += SQRT2;
                            } else {
                                len += 1.0;
                            }
                        }
                        assert!((len - j.length).abs() < 1e-9);
                    }
                    (Err(NoPath::Disconnected { .. }), Err(NoPath::Disconnected { .. })) => {}
                    _ => assert_eq!(
                        a.is_ok(),
                        j.is_ok(),
                        "round {round}: {s:?}→{t:?} {a:?} {j:?}"
                    ),
                }
            }
        }
    }

    #[test]
    fn inflation_blocks_a_disc_around_obstacles_and_the_border() {
        let g = grid(&[".......", ".......", "...#...", ".......", "......."]);
        let i = g.inflate(1.5);
        let free: Vec<Cell> = (0..5)
            .flat_map(|r| (0..7).map(move |c| (c, r)))
            .filter(|&c| i.is_free(c))
            .collect();
        assert_eq!(free, vec![(1, 1), (5, 1), (1, 2), (5, 2), (1, 3), (5, 3)]);
        assert_eq!(g.inflate(0.0), g);
    }

    #[test]
    fn reachability_follows_the_no_corner_cutting_rule() {
        let g = grid(&[".#", "#."]);
        let r = g.reachable_from((0, 0));
        assert!(r.contains((0, 0)));
        assert!(!r.contains((1, 1)));
    }
}
