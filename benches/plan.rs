//! Planner benchmark on the Moving AI maps, side by side with the `pathfinding` crate's `astar`
//! on the same maps, scenarios and costs (8-connected, no corner cutting, octile costs; integer
//! for `pathfinding`: 100,000 straight, 141,421 diagonal). Run with `cargo bench --bench plan`.
//!
//! Per map: total time over all its scenarios for errand's JPS, errand's A* and `pathfinding`,
//! the ratio, cells expanded per second, and the peak bytes per map cell allocated while planning.

#[path = "support/quick.rs"]
mod quick;

use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use errand::plan::{Algorithm, Cell, Passable, Planner};
use errand::world::movingai;

/// Counts live and peak heap bytes, for the memory figure.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = LIVE.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        LIVE.fetch_sub(l.size(), Ordering::Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            if new > l.size() {
                let now = LIVE.fetch_add(new - l.size(), Ordering::Relaxed) + new - l.size();
                PEAK.fetch_max(now, Ordering::Relaxed);
            } else {
                LIVE.fetch_sub(l.size() - new, Ordering::Relaxed);
            }
        }
        q
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

const STRAIGHT: u64 = 100_000;
const DIAGONAL: u64 = 141_421;

fn successors(g: &Passable, c: Cell) -> Vec<(Cell, u64)> {
    let mut out = Vec::with_capacity(8);
    let (x, y) = (c.0 as i64, c.1 as i64);
    let free = |x: i64, y: i64| x >= 0 && y >= 0 && g.is_free((x as u32, y as u32));
    for (dx, dy) in [
        (1, 0),
        (-1, 0),
        (0, 1),
        (0, -1),
        (1, 1),
        (1, -1),
        (-1, 1),
        (-1, -1),
    ] {
        let (nx, ny) = (x + dx, y + dy);
        if !free(nx, ny) {
            continue;
        }
        if dx != 0 && dy != 0 {
            if !free(x + dx, y) || !free(x, y + dy) {
                continue;
            }
            out.push(((nx as u32, ny as u32), DIAGONAL));
        } else {
            out.push(((nx as u32, ny as u32), STRAIGHT));
        }
    }
    out
}

fn heuristic(a: Cell, b: Cell) -> u64 {
    let dx = (a.0 as i64 - b.0 as i64).unsigned_abs();
    let dy = (a.1 as i64 - b.1 as i64).unsigned_abs();
    let (lo, hi) = (dx.min(dy), dx.max(dy));
    (hi - lo) * STRAIGHT + lo * DIAGONAL
}

fn scen_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/movingai");
    let mut out = Vec::new();
    for dir in std::fs::read_dir(&root).expect("../shared/data/movingai") {
        for f in std::fs::read_dir(dir.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if p.to_string_lossy().ends_with(".scen") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = quick::quick();
    // `--only NAME` runs the maps whose file name contains NAME.
    let only = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
        .cloned();
    println!(
        "{:<34} {:>9} {:>6} {:>10} {:>10} {:>12} {:>8} {:>9} {:>12} {:>8}",
        "map",
        "size",
        "scens",
        "jps ms",
        "a* ms",
        "pathfind ms",
        "pf/jps",
        "pf/a*",
        "a* cells/s",
        "B/cell"
    );
    let verbose = args.iter().any(|a| a == "--verbose");
    for scen in scen_files() {
        let name = scen.file_name().unwrap().to_string_lossy().to_string();
        if only.as_ref().is_some_and(|o| !name.contains(o.as_str())) {
            continue;
        }
        let map_name = &name[..name.find(".map").unwrap() + 4];
        let grid = movingai::load(&scen.with_file_name(map_name)).unwrap();
        let passable = grid.passable(0.0);
        let mut scenarios =
            movingai::parse_scenarios(&std::fs::read_to_string(&scen).unwrap()).unwrap();
        if quick {
            scenarios.truncate(40);
        }
        let cells = grid.width as usize * grid.height as usize;

        // Memory: peak heap growth while a fresh planner answers the longest scenario.
        let longest = scenarios
            .iter()
            .max_by(|a, b| a.optimal.total_cmp(&b.optimal))
            .unwrap();
        let base = LIVE.load(Ordering::Relaxed);
        PEAK.store(base, Ordering::Relaxed);
        {
            let mut fresh = Planner::new();
            black_box(
                fresh
                    .plan(&passable, longest.start, longest.goal, Algorithm::Jps)
                    .ok(),
            );
        }
        let bytes_per_cell = (PEAK.load(Ordering::Relaxed) - base) as f64 / cells as f64;

        let mut planner = Planner::new();
        let mut run = |algo: Algorithm| {
            let t = Instant::now();
            let mut expanded = 0u64;
            let mut lengths = Vec::with_capacity(scenarios.len());
            for s in &scenarios {
                let r = planner.plan(&passable, s.start, s.goal, algo);
                if let Ok(p) = &r {
                    expanded += p.expanded;
                }
                lengths.push(r.map(|p| p.length).unwrap_or(0.0));
            }
            (t.elapsed().as_secs_f64(), expanded, lengths)
        };
        let (jps_s, jps_expanded, jps_len) = run(Algorithm::Jps);
        if args.iter().any(|a| a == "--jps-only") {
            println!("{name}: jps {:.1} ms, {jps_expanded} expanded", jps_s * 1e3);
            continue;
        }
        let (astar_s, astar_expanded, astar_len) = run(Algorithm::AStar);
        let t = Instant::now();
        let mut pf_len = Vec::with_capacity(scenarios.len());
        for s in &scenarios {
            let goal = s.goal;
            let r = pathfinding::prelude::astar(
                &s.start,
                |&c| successors(&passable, c),
                |&c| heuristic(c, goal),
                |&c| c == goal,
            );
            pf_len.push(
                r.map(|(_, cost)| cost as f64 / STRAIGHT as f64)
                    .unwrap_or(0.0),
            );
        }
        let pf_s = t.elapsed().as_secs_f64();
        for (i, s) in scenarios.iter().enumerate() {
            let tol = 1e-5 * s.optimal.max(1.0);
            assert!(
                (jps_len[i] - s.optimal).abs() <= tol,
                "{name} #{i}: jps {} optimal {}",
                jps_len[i],
                s.optimal
            );
            assert!(
                (astar_len[i] - s.optimal).abs() <= tol,
                "{name} #{i}: a* {}",
                astar_len[i]
            );
            // Integer costs round √2 to 1.41421: lengths agree to ~1e-5 relative.
            assert!(
                (pf_len[i] - s.optimal).abs() <= 1e-4 * s.optimal.max(1.0),
                "{name} #{i}: pathfinding {}",
                pf_len[i]
            );
        }
        println!(
            "{:<34} {:>9} {:>6} {:>10.1} {:>10.1} {:>12.1} {:>7.1}× {:>8.1}× {:>12.3e} {:>8.1}",
            name,
            format!("{}×{}", grid.width, grid.height),
            scenarios.len(),
            jps_s * 1e3,
            astar_s * 1e3,
            pf_s * 1e3,
            pf_s / jps_s,
            pf_s / astar_s,
            astar_expanded as f64 / astar_s,
            bytes_per_cell
        );
        let n = scenarios.len() as f64;
        let mean_len = scenarios.iter().map(|s| s.optimal).sum::<f64>() / n;
        println!(
            "    per query: jps {:.1} µs, a* {:.1} µs, pathfinding {:.1} µs; mean optimal length {:.1} cells",
            jps_s * 1e6 / n,
            astar_s * 1e6 / n,
            pf_s * 1e6 / n,
            mean_len
        );
        if verbose {
            println!("    jps expanded {jps_expanded}, a* expanded {astar_expanded}");
        }
    }
}
