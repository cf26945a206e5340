//! Plain A* over the eight neighbours, octile heuristic (consistent, so no cell is reopened).
//! The reference search: JPS is tested against it, and it stays for grids where jumping does not
//! apply.

use super::{Cell, Open, Passable, Planner, SQRT2, neighbour_steps, octile};

/// Runs A*; Ok(expanded) when the goal was reached (parents are set), Err(expanded) otherwise.
pub(super) fn search(
    p: &mut Planner,
    grid: &Passable,
    start: Cell,
    goal: Cell,
) -> Result<u64, u64> {
    let s = grid.stride() as isize;
    let steps = neighbour_steps(s);
    let cells = &grid.cells;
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
        for (d, diag) in steps {
            let j = (i as isize + d) as usize;
            if cells[j] == 0 || p.closed[j] == generation {
                continue;
            }
            let cost = match diag {
                Some((a, b)) => {
                    if cells[(i as isize + a) as usize] == 0
                        || cells[(i as isize + b) as usize] == 0
                    {
                        continue;
                    }
                    SQRT2
                }
                None => 1.0,
            };
            let ng = g + cost;
            if p.stamp[j] != generation || ng < p.g[j] {
                p.stamp[j] = generation;
                p.g[j] = ng;
                p.parent[j] = i as u32;
                p.open.push(Open {
                    f: ng + octile(grid.cell_of(j), goal),
                    g: ng,
                    i: j as u32,
                });
            }
        }
    }
    Err(expanded)
}
