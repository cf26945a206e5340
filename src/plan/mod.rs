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
#![allow(
    clippy::indexing_slicing,
    reason = "a cell index is row × width + column of a cell checked to be inside the grid, and every table (costs, parents, open states) is sized to the grid it plans on"
)]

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
    /// The same as bits, row by row, for word-at-a-time scans along rows.
    rows: Lines,
    /// The same as bits, column by column, for scans along columns.
    cols: Lines,
}

/// A bitmap stored line by line (rows, or columns), 64 cells a word; bit set = free.
#[derive(Clone, PartialEq, Eq, Default)]
pub(crate) struct Lines {
    words: usize,
    bits: Vec<u64>,
}

impl Lines {
    fn new(lines: usize, len: usize, free: impl Fn(usize, usize) -> bool) -> Self {
        // One spare word per line, so scans can read the next word without a check.
        let words = len.div_ceil(64) + 1;
        let mut bits = vec![0u64; lines * words];
        for l in 0..lines {
            for p in 0..len {
                if free(l, p) {
                    bits[l * words + p / 64] |= 1 << (p % 64);
                }
            }
        }
        Lines { words, bits }
    }

    #[inline(always)]
    pub(crate) fn word(&self, line: usize, w: usize) -> u64 {
        self.bits[line * self.words + w]
    }

    #[inline(always)]
    pub(crate) fn word_or_zero(&self, line: usize, w: isize) -> u64 {
        if w < 0 || w as usize >= self.words {
            0
        } else {
            self.bits[line * self.words + w as usize]
        }
    }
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

/// The largest robot radius, in cells, a map is inflated by (the kernel grows with its square).
pub const MAX_INFLATE_CELLS: f64 = 100.0;

/// A robot radius in cells of `resolution` metres, or why it cannot be used.
pub fn inflation_cells(radius_m: f64, resolution: f64) -> Result<f64, String> {
    let cells = radius_m / resolution;
    if cells.is_finite() && cells <= MAX_INFLATE_CELLS {
        Ok(cells)
    } else {
        Err(format!(
            "a robot radius of {radius_m} m is {cells:.0} cells on a map of {resolution} m cells; errand plans with at most {MAX_INFLATE_CELLS} (use a map with coarser cells)"
        ))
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
        Passable::with_cells(width, height, cells)
    }

    fn with_cells(width: u32, height: u32, cells: Vec<u8>) -> Self {
        let (pw, ph) = (width as usize + 2, height as usize + 2);
        let rows = Lines::new(ph, pw, |l, p| cells[l * pw + p] != 0);
        let cols = Lines::new(pw, ph, |l, p| cells[p * pw + l] != 0);
        Passable {
            width,
            height,
            cells,
            rows,
            cols,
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
        // Callers check `inflation_cells` first and say why; this only keeps a caller that did
        // not from allocating without bound.
        let radius = radius.min(MAX_INFLATE_CELLS);
        let r = radius.ceil() as i64;
        let r2 = radius * radius + 1e-9;
        let offsets: Vec<(i64, i64)> = (-r..=r)
            .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
            .filter(|&(dx, dy)| ((dx * dx + dy * dy) as f64) <= r2)
            .collect();
        let mut out = self.cells.clone();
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
                        out[self.index((c as u32, r as u32))] = 0;
                    }
                }
            }
        }
        Passable::with_cells(self.width, self.height, out)
    }

    /// This grid with discs of `radius` cells around `centres` blocked too: obstacles the robot
    /// has met, marked on its costmap.
    pub fn with_blocked(&self, centres: &[Cell], radius: f64) -> Passable {
        let mut out = self.cells.clone();
        let r = radius.max(0.0).ceil() as i64;
        let r2 = radius * radius + 1e-9;
        for &(cx, cy) in centres {
            for dy in -r..=r {
                for dx in -r..=r {
                    let (c, rr) = (cx as i64 + dx, cy as i64 + dy);
                    if ((dx * dx + dy * dy) as f64) <= r2
                        && (0..self.width as i64).contains(&c)
                        && (0..self.height as i64).contains(&rr)
                    {
                        out[self.index((c as u32, rr as u32))] = 0;
                    }
                }
            }
        }
        Passable::with_cells(self.width, self.height, out)
    }

    /// The free cell nearest to `c` within `max` cells (Chebyshev rings), if any.
    pub fn nearest_free(&self, c: Cell, max: u32) -> Option<Cell> {
        if self.is_free(c) {
            return Some(c);
        }
        let (x, y) = (c.0 as i64, c.1 as i64);
        for ring in 1..=max as i64 {
            let mut best: Option<(i64, Cell)> = None;
            for dy in -ring..=ring {
                for dx in -ring..=ring {
                    if dx.abs() != ring && dy.abs() != ring {
                        continue;
                    }
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && ny >= 0 && self.is_free((nx as u32, ny as u32)) {
                        let d = dx * dx + dy * dy;
                        if best.is_none_or(|(bd, _)| d < bd) {
                            best = Some((d, (nx as u32, ny as u32)));
                        }
                    }
                }
            }
            if let Some((_, b)) = best {
                return Some(b);
            }
        }
        None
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

/// What a search knows of one cell; one array of these keeps a cell's state in one cache line.
#[derive(Debug, Clone, Copy, Default)]
struct CellState {
    g: f64,
    parent: u32,
    /// `2 × search` when reached in this search, `2 × search + 1` when also closed; older values
    /// mean "not yet seen", so nothing is cleared between searches.
    mark: u32,
}

/// Search state kept between queries.
#[derive(Debug, Default)]
pub struct Planner {
    state: Vec<CellState>,
    generation: u32,
    open: BinaryHeap<Open>,
}

/// An open-list entry: lowest f first, then lowest h (the deeper of equal-f cells, toward the
/// goal). Keys are the bits of non-negative floats, which order as the floats do, so the heap
/// compares integers; 16 bytes an entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Open {
    f: u64,
    h: u32,
    i: u32,
}

impl Open {
    #[inline(always)]
    fn new(f: f64, h: f64, i: usize) -> Self {
        Open {
            f: f.to_bits(),
            h: (h as f32).to_bits(),
            i: i as u32,
        }
    }
}

impl Ord for Open {
    #[inline(always)]
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (o.f, o.h, o.i).cmp(&(self.f, self.h, self.i))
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

    fn begin(&mut self, grid: &Passable) {
        let n = grid.cells.len();
        if self.state.len() < n {
            self.state.resize(n, CellState::default());
        }
        self.generation += 1;
        if self.generation >= u32::MAX / 2 {
            self.state.iter_mut().for_each(|s| s.mark = 0);
            self.generation = 1;
        }
        self.open.clear();
    }

    /// The next cell to expand, with its cost so far; `None` when the open list is empty.
    /// Entries of cells closed since they were queued are dropped here: with a consistent
    /// heuristic a cell's first expansion is at its best cost.
    #[inline(always)]
    fn pop(&mut self) -> Option<(usize, f64)> {
        while let Some(Open { i, .. }) = self.open.pop() {
            let i = i as usize;
            if !self.closed(i) {
                self.close(i);
                return Some((i, self.state[i].g));
            }
        }
        None
    }

    #[inline(always)]
    fn closed(&self, i: usize) -> bool {
        self.state[i].mark == 2 * self.generation + 1
    }

    #[inline(always)]
    fn close(&mut self, i: usize) {
        self.state[i].mark = 2 * self.generation + 1;
    }

    /// Records a better way to `j` (from `i`, at cost `g`) and queues it with its estimate.
    #[inline(always)]
    fn relax(&mut self, i: usize, j: usize, g: f64, h: f64) {
        debug_assert!(g >= 0.0 && h >= 0.0);
        let st = &mut self.state[j];
        if st.mark < 2 * self.generation || g < st.g {
            *st = CellState {
                g,
                parent: i as u32,
                mark: 2 * self.generation,
            };
            self.open.push(Open::new(g + h, h, j));
        }
    }

    fn push_start(&mut self, i: usize, h: f64) {
        self.state[i] = CellState {
            g: 0.0,
            parent: i as u32,
            mark: 2 * self.generation,
        };
        self.open.push(Open::new(h, h, i));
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
            i = self.state[i].parent as usize;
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
        let mut rng = crate::rng::Rng::new(0xfeed_beef);
        let mut p = Planner::new();
        for round in 0..300 {
            // Some grids wider and taller than a 64-cell word, to cross word boundaries.
            let max = if round % 3 == 0 { 200 } else { 40 };
            let (w, h) = (
                3 + (rng.next_u64() % max) as u32,
                3 + (rng.next_u64() % max) as u32,
            );
            let density = rng.next_u64() % 45;
            let g = Passable::from_fn(w, h, |_, _| rng.next_u64() % 100 >= density);
            for _ in 0..10 {
                let s = (
                    (rng.next_u64() % w as u64) as u32,
                    (rng.next_u64() % h as u64) as u32,
                );
                let t = (
                    (rng.next_u64() % w as u64) as u32,
                    (rng.next_u64() % h as u64) as u32,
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
