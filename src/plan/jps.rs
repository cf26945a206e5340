//! Jump Point Search for 8-connected grids without corner cutting.
//!
//! With diagonal moves allowed only when both orthogonal neighbours are free, a straight scan
//! stops at a cell beside which a side cell is free while the side cell behind it is blocked
//! (that side cell can only be reached optimally through here), and a diagonal scan stops where
//! either of its straight sub-scans finds a jump point. Successors are pruned by the direction
//! the search arrived from (straight: ahead, and on a side whose cell behind is blocked, that side
//! and the diagonal ahead on it; diagonal: its two straight components and itself). Between consecutive jump
//! points a path is one straight or one diagonal run, so its cost is their octile distance.
//!
//! Straight scans read 64 cells a word from bitsets of the grid's rows and columns (the idea of
//! Harabor & Grastien's block-based JPS): a scan stops at the first cell that is blocked, is the
//! goal, or has a forced neighbour, found with a few shifts and a count of trailing zeros.

use super::astar::{DIRS, octile_d};
use super::{Cell, Lines, Passable, Planner, octile};

type Xy = (usize, usize);

/// Runs JPS; Ok(expanded) when the goal was reached (parents are set), Err(expanded) otherwise.
pub(super) fn search(
    p: &mut Planner,
    grid: &Passable,
    start: Cell,
    goal: Cell,
) -> Result<u64, u64> {
    let s = grid.stride();
    let gi = grid.index(goal);
    let goal_xy = (goal.0 as usize + 1, goal.1 as usize + 1);
    p.push_start(grid.index(start), octile(start, goal));
    let mut expanded = 0u64;
    let mut dirs: Vec<(isize, isize)> = Vec::with_capacity(8);
    while let Some((i, g)) = p.pop() {
        expanded += 1;
        if i == gi {
            return Ok(expanded);
        }
        let here = (i % s, i / s);
        let parent = p.state[i].parent as usize;
        dirs.clear();
        successors(grid, here, (parent % s, parent / s), parent == i, &mut dirs);
        for &(dx, dy) in &dirs {
            if dx != 0
                && dy != 0
                && (!free(grid, step(here, dx, 0)) || !free(grid, step(here, 0, dy)))
            {
                continue;
            }
            let Some(there) = jump(grid, step(here, dx, dy), dx, dy, goal_xy) else {
                continue;
            };
            let j = there.1 * s + there.0;
            if p.closed(j) {
                continue;
            }
            let ng = g + octile_d(
                there.0 as isize - here.0 as isize,
                there.1 as isize - here.1 as isize,
            );
            let h = octile_d(
                there.0 as isize - goal_xy.0 as isize,
                there.1 as isize - goal_xy.1 as isize,
            );
            p.relax(i, j, ng, h);
        }
    }
    Err(expanded)
}

#[inline(always)]
fn step(c: Xy, dx: isize, dy: isize) -> Xy {
    ((c.0 as isize + dx) as usize, (c.1 as isize + dy) as usize)
}

#[inline(always)]
fn free(g: &Passable, c: Xy) -> bool {
    g.cells[c.1 * g.stride() + c.0] != 0
}

/// The directions to search from `here`, pruned by the direction it was reached from.
fn successors(g: &Passable, here: Xy, parent: Xy, is_start: bool, out: &mut Vec<(isize, isize)>) {
    if is_start {
        out.extend_from_slice(&DIRS);
        return;
    }
    let dx = (here.0 as isize - parent.0 as isize).signum();
    let dy = (here.1 as isize - parent.1 as isize).signum();
    let f = |ox: isize, oy: isize| free(g, step(here, ox, oy));
    if dx != 0 && dy != 0 {
        let (v, h) = (f(0, dy), f(dx, 0));
        if v {
            out.push((0, dy));
        }
        if h {
            out.push((dx, 0));
        }
        if v && h {
            out.push((dx, dy));
        }
    } else if dx != 0 {
        // Ahead is natural. A side cell is forced when it is free and the side cell behind is
        // blocked (the diagonal from the parent that would reach it cuts that corner); then the
        // diagonal ahead on that side is forced too.
        let ahead = f(dx, 0);
        if ahead {
            out.push((dx, 0));
        }
        for side in [1, -1] {
            if f(0, side) && !f(-dx, side) {
                out.push((0, side));
                if ahead {
                    out.push((dx, side));
                }
            }
        }
    } else {
        let ahead = f(0, dy);
        if ahead {
            out.push((0, dy));
        }
        for side in [1, -1] {
            if f(side, 0) && !f(side, -dy) {
                out.push((side, 0));
                if ahead {
                    out.push((side, dy));
                }
            }
        }
    }
}

/// Scans from `c` in direction (dx, dy) for the next jump point.
fn jump(g: &Passable, mut c: Xy, dx: isize, dy: isize, goal: Xy) -> Option<Xy> {
    if dx != 0 && dy != 0 {
        loop {
            if !free(g, c) {
                return None;
            }
            if c == goal
                || along_row(g, c.1, step(c, dx, 0).0, dx, goal).is_some()
                || along_col(g, c.0, step(c, 0, dy).1, dy, goal).is_some()
            {
                return Some(c);
            }
            if !free(g, step(c, dx, 0)) || !free(g, step(c, 0, dy)) {
                return None;
            }
            c = step(c, dx, dy);
        }
    }
    if dx != 0 {
        along_row(g, c.1, c.0, dx, goal).map(|x| (x, c.1))
    } else {
        along_col(g, c.0, c.1, dy, goal).map(|y| (c.0, y))
    }
}

fn along_row(g: &Passable, y: usize, x: usize, dx: isize, goal: Xy) -> Option<usize> {
    scan(&g.rows, y, x, dx > 0, (goal.1 == y).then_some(goal.0))
}

fn along_col(g: &Passable, x: usize, y: usize, dy: isize, goal: Xy) -> Option<usize> {
    scan(&g.cols, x, y, dy > 0, (goal.0 == x).then_some(goal.1))
}

/// Scans line `line` from position `start` (included) forward or backward. Stops at the first
/// position that is blocked (None), is `goal`, or has a forced neighbour: a cell of a neighbouring
/// line that is free here but blocked one step back.
fn scan(
    lines: &Lines,
    line: usize,
    start: usize,
    forward: bool,
    goal: Option<usize>,
) -> Option<usize> {
    let mut w = start / 64;
    let mut mask = if forward {
        !0u64 << (start % 64)
    } else {
        !0u64 >> (63 - start % 64)
    };
    loop {
        let c = lines.word(line, w);
        let a = lines.word(line - 1, w);
        let b = lines.word(line + 1, w);
        let (a_back, b_back) = if forward {
            (
                (a << 1) | (lines.word_or_zero(line - 1, w as isize - 1) >> 63),
                (b << 1) | (lines.word_or_zero(line + 1, w as isize - 1) >> 63),
            )
        } else {
            (
                (a >> 1) | (lines.word_or_zero(line - 1, w as isize + 1) << 63),
                (b >> 1) | (lines.word_or_zero(line + 1, w as isize + 1) << 63),
            )
        };
        let mut stop = !c | (a & !a_back) | (b & !b_back);
        if let Some(gp) = goal
            && gp / 64 == w
        {
            stop |= 1 << (gp % 64);
        }
        stop &= mask;
        if stop != 0 {
            let bit = if forward {
                stop.trailing_zeros()
            } else {
                63 - stop.leading_zeros()
            } as usize;
            return ((c >> bit) & 1 == 1).then_some(w * 64 + bit);
        }
        mask = !0;
        if forward {
            w += 1;
        } else {
            // The border is blocked: a backward scan stops at position 0 at the latest.
            w -= 1;
        }
    }
}
