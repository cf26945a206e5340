//! Plain A* over the eight neighbours, octile heuristic (consistent, so no cell is reopened).
//! The reference search: JPS is tested against it, and it stays for grids where jumping does not
//! apply.

use super::{Cell, Passable, Planner, SQRT2, octile};

/// The eight moves, straight ones first.
pub(super) const DIRS: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// Octile distance of a difference in cells.
#[inline(always)]
pub(super) fn octile_d(dx: isize, dy: isize) -> f64 {
    let (a, b) = (dx.unsigned_abs() as f64, dy.unsigned_abs() as f64);
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    hi - lo + lo * SQRT2
}

/// Runs A*; Ok(expanded) when the goal was reached (parents are set), Err(expanded) otherwise.
pub(super) fn search(
    p: &mut Planner,
    grid: &Passable,
    start: Cell,
    goal: Cell,
) -> Result<u64, u64> {
    let s = grid.stride() as isize;
    let cells = &grid.cells[..];
    let (gx, gy) = (goal.0 as isize + 1, goal.1 as isize + 1);
    let gi = grid.index(goal);
    p.push_start(grid.index(start), octile(start, goal));
    let mut expanded = 0u64;
    while let Some((i, g)) = p.pop() {
        expanded += 1;
        if i == gi {
            return Ok(expanded);
        }
        let (x, y) = ((i as isize) % s, (i as isize) / s);
        for (dx, dy) in DIRS {
            let j = (i as isize + dx + dy * s) as usize;
            if cells[j] == 0 || p.closed(j) {
                continue;
            }
            let cost = if dx != 0 && dy != 0 {
                if cells[(i as isize + dx) as usize] == 0
                    || cells[(i as isize + dy * s) as usize] == 0
                {
                    continue;
                }
                SQRT2
            } else {
                1.0
            };
            p.relax(i, j, g + cost, octile_d(x + dx - gx, y + dy - gy));
        }
    }
    Err(expanded)
}
