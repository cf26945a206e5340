//! Jump Point Search for 8-connected grids without corner cutting.
//!
//! With diagonal moves allowed only when both orthogonal neighbours are free, a straight scan
//! stops at a cell beside which a side cell is free while the side cell behind it is blocked
//! (that side cell can only be reached optimally through here), and a diagonal scan stops where
//! either of its straight sub-scans finds a jump point. Successors are pruned by the direction
//! the search arrived from (straight: ahead, the two diagonals ahead when their corners are free,
//! and the two sides; diagonal: its two straight components and itself). Between consecutive jump
//! points a path is one straight or one diagonal run, so its cost is their octile distance.
//!
//! Scans run over the padded bitmap by index, so no bounds are checked: the border is blocked.

use super::{Cell, Open, Passable, Planner, octile};

/// Runs JPS; Ok(expanded) when the goal was reached (parents are set), Err(expanded) otherwise.
pub(super) fn search(
    p: &mut Planner,
    grid: &Passable,
    start: Cell,
    goal: Cell,
) -> Result<u64, u64> {
    let s = grid.stride() as isize;
    let cells = &grid.cells[..];
    let generation = p.generation;
    let si = grid.index(start);
    let gi = grid.index(goal);
    p.g[si] = 0.0;
    p.stamp[si] = generation;
    p.parent[si] = si as u32;
    p.open.push(Open {
        f: octile(start, goal),
        g: 0.0,
        i: si as u32,
    });
    let mut expanded = 0u64;
    let mut dirs: Vec<(isize, isize)> = Vec::with_capacity(8);
    while let Some(Open { g, i, .. }) = p.open.pop() {
        let i = i as usize;
        if p.closed[i] == generation || g > p.g[i] {
            continue;
        }
        p.closed[i] = generation;
        expanded += 1;
        if i == gi {
            return Ok(expanded);
        }
        dirs.clear();
        successors(cells, s, i, p.parent[i] as usize, &mut dirs);
        let here = grid.cell_of(i);
        for &(dx, dy) in &dirs {
            if dx != 0
                && dy != 0
                && (!free(cells, i as isize + dx) || !free(cells, i as isize + dy * s))
            {
                continue;
            }
            let Some(j) = jump(cells, s, i as isize + dx + dy * s, dx, dy, gi as isize) else {
                continue;
            };
            if p.closed[j] == generation {
                continue;
            }
            let there = grid.cell_of(j);
            let ng = g + octile(here, there);
            if p.stamp[j] != generation || ng < p.g[j] {
                p.stamp[j] = generation;
                p.g[j] = ng;
                p.parent[j] = i as u32;
                p.open.push(Open {
                    f: ng + octile(there, goal),
                    g: ng,
                    i: j as u32,
                });
            }
        }
    }
    Err(expanded)
}

#[inline(always)]
fn free(cells: &[u8], i: isize) -> bool {
    cells[i as usize] != 0
}

/// The directions to search from `i`, pruned by the direction it was reached from.
fn successors(cells: &[u8], s: isize, i: usize, parent: usize, out: &mut Vec<(isize, isize)>) {
    if parent == i {
        out.extend_from_slice(&[
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ]);
        return;
    }
    let (i, parent) = (i as isize, parent as isize);
    let (px, py) = (parent % s, parent / s);
    let (x, y) = (i % s, i / s);
    let (dx, dy) = ((x - px).signum(), (y - py).signum());
    let f = |di: isize| free(cells, i + di);
    if dx != 0 && dy != 0 {
        let (v, h) = (f(dy * s), f(dx));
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
        let (ahead, down, up) = (f(dx), f(s), f(-s));
        if ahead {
            out.push((dx, 0));
            if down {
                out.push((dx, 1));
            }
            if up {
                out.push((dx, -1));
            }
        }
        if down {
            out.push((0, 1));
        }
        if up {
            out.push((0, -1));
        }
    } else {
        let (ahead, right, left) = (f(dy * s), f(1), f(-1));
        if ahead {
            out.push((0, dy));
            if right {
                out.push((1, dy));
            }
            if left {
                out.push((-1, dy));
            }
        }
        if right {
            out.push((1, 0));
        }
        if left {
            out.push((-1, 0));
        }
    }
}

/// Scans from `i` in direction (dx, dy) for the next jump point.
fn jump(cells: &[u8], s: isize, mut i: isize, dx: isize, dy: isize, goal: isize) -> Option<usize> {
    if dx != 0 && dy != 0 {
        loop {
            if !free(cells, i) {
                return None;
            }
            if i == goal
                || straight(cells, s, i + dx, dx, 0, goal)
                || straight(cells, s, i + dy * s, 0, dy, goal)
            {
                return Some(i as usize);
            }
            if !free(cells, i + dx) || !free(cells, i + dy * s) {
                return None;
            }
            i += dx + dy * s;
        }
    }
    straight(cells, s, i, dx, dy, goal).then_some(())?;
    Some(straight_at(cells, s, i, dx, dy, goal))
}

/// Whether a straight scan from `i` finds a jump point (or the goal).
#[inline]
fn straight(cells: &[u8], s: isize, i: isize, dx: isize, dy: isize, goal: isize) -> bool {
    scan(cells, s, i, dx, dy, goal).is_some()
}

/// The jump point a straight scan from `i` finds (it is known to find one).
fn straight_at(cells: &[u8], s: isize, i: isize, dx: isize, dy: isize, goal: isize) -> usize {
    scan(cells, s, i, dx, dy, goal).expect("checked by straight()") as usize
}

fn scan(cells: &[u8], s: isize, mut i: isize, dx: isize, dy: isize, goal: isize) -> Option<isize> {
    if dx != 0 {
        loop {
            if !free(cells, i) {
                return None;
            }
            if i == goal
                || (free(cells, i + s) && !free(cells, i - dx + s))
                || (free(cells, i - s) && !free(cells, i - dx - s))
            {
                return Some(i);
            }
            i += dx;
        }
    } else {
        let step = dy * s;
        loop {
            if !free(cells, i) {
                return None;
            }
            if i == goal
                || (free(cells, i + 1) && !free(cells, i + 1 - step))
                || (free(cells, i - 1) && !free(cells, i - 1 - step))
            {
                return Some(i);
            }
            i += step;
        }
    }
}
