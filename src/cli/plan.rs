//! `errand plan`: a path on a map, between two locations of the ward or two points.

use std::path::{Path, PathBuf};
use std::time::Instant;

use errand::diag::Diagnostic;
use errand::plan::{Algorithm, Cell, NoPath, Planner};
use errand::world::{OccupancyGrid, Ward};

use super::{Failure, Outcome, status};

/// Plan a path on a map: between two locations of the ward, or two points.
#[derive(clap::Args)]
pub struct PlanArgs {
    /// The map (map_server YAML or Moving AI .map); default: the ward's.
    #[arg(long, value_name = "MAP")]
    map: Option<PathBuf>,
    /// Where from: a location name, or `x,y` (metres; cells with --cells).
    #[arg(long, value_name = "A", allow_hyphen_values = true)]
    from: String,
    /// Where to: a location name, or `x,y`.
    #[arg(long, value_name = "B", allow_hyphen_values = true)]
    to: String,
    /// `x,y` are grid cells (column, row from the top) and the robot is a point.
    #[arg(long)]
    cells: bool,
    /// The robot's radius in metres (default: the ward's, or 0.25).
    #[arg(long, value_name = "M")]
    radius: Option<f64>,
    /// Which search.
    #[arg(long, value_enum, default_value_t = Search::Jps)]
    algorithm: Search,
    /// Draw the map, the inflated obstacles, the path and both ends.
    #[arg(long, value_name = "FILE")]
    png: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Search {
    Jps,
    Astar,
}

/// `x,y` as two numbers.
fn coords(s: &str) -> Option<(f64, f64)> {
    let (a, b) = s.split_once(',')?;
    let (x, y) = (a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?);
    (x.is_finite() && y.is_finite()).then_some((x, y))
}

/// An end of the path: `x,y` on the map (metres, or cells with `--cells`), or a location of
/// the ward.
fn resolve(
    a: &PlanArgs,
    map: &OccupancyGrid,
    ward: Option<&Ward>,
    s: &str,
    which: &str,
) -> Result<Cell, Diagnostic> {
    if let Some((x, y)) = coords(s) {
        if a.cells {
            if x < 0.0 || y < 0.0 || x.fract() != 0.0 || y.fract() != 0.0 {
                return Err(Diagnostic::new(
                    "plan::point",
                    format!("--{which} {s}: cells are whole numbers from 0"),
                ));
            }
            return Ok((x.min(u32::MAX as f64) as u32, y.min(u32::MAX as f64) as u32));
        }
        return map.cell_at(x, y).ok_or_else(|| {
            let (w, h) = map.size_m();
            Diagnostic::new("plan::point", format!("--{which} {s} is off the map")).with_help(
                format!(
                    "the map covers x {:.2}…{:.2} m, y {:.2}…{:.2} m",
                    map.origin[0],
                    map.origin[0] + w,
                    map.origin[1],
                    map.origin[1] + h
                ),
            )
        });
    }
    let Some(w) = ward.filter(|_| a.map.is_none()) else {
        return Err(Diagnostic::new(
            "plan::point",
            format!("--{which} {s}: location names are places on the ward's map, not on --map"),
        )
        .with_help("give x,y on that map, or leave out --map"));
    };
    match w.location(s) {
        Some(l) => Ok(l.cell),
        None => {
            let d = Diagnostic::new(
                "plan::unknown_location",
                format!("--{which}: unknown location `{s}`"),
            );
            Err(match errand::diag::did_you_mean(s, w.names()) {
                Some(n) => d.with_help(format!("did you mean `{n}`?")),
                None => d.with_help(format!(
                    "{} has: {}",
                    w.file.name(),
                    w.names().collect::<Vec<_>>().join(", ")
                )),
            })
        }
    }
}

/// The path's length, steps and search effort on stdout (or `--json`); exit 1 when there is
/// no path.
pub fn plan(locations: &Path, a: &PlanArgs) -> Outcome {
    let needs_ward = a.map.is_none() || coords(&a.from).is_none() || coords(&a.to).is_none();
    let ward = if needs_ward {
        Some(Ward::load(locations)?)
    } else {
        None
    };
    let map: OccupancyGrid = match (&a.map, &ward) {
        (Some(path), _) => errand::world::load_map(path)?,
        (None, Some(w)) => w.map.clone(),
        (None, None) => unreachable!("a ward is loaded when there is no --map"),
    };
    let radius = if a.cells {
        0.0
    } else {
        a.radius
            .or(ward.as_ref().map(|w| w.radius_m))
            .unwrap_or(errand::world::DEFAULT_RADIUS_M)
    };
    if let Err(why) = errand::plan::inflation_cells(radius, map.resolution) {
        return Err(Failure::Usage(format!("--radius: {why}")));
    }
    if !(radius.is_finite() && radius >= 0.0) {
        return Err(Failure::Usage(
            "--radius must be zero or more metres".into(),
        ));
    }
    let passable = map.passable(radius);
    let (start, goal) = match (
        resolve(a, &map, ward.as_ref(), &a.from, "from"),
        resolve(a, &map, ward.as_ref(), &a.to, "to"),
    ) {
        (Ok(s), Ok(g)) => (s, g),
        (s, g) => {
            return Err(s
                .err()
                .into_iter()
                .chain(g.err())
                .collect::<Vec<_>>()
                .into());
        }
    };
    let algorithm = match a.algorithm {
        Search::Jps => Algorithm::Jps,
        Search::Astar => Algorithm::AStar,
    };
    let mut planner = Planner::new();
    let t = Instant::now();
    let result = planner.plan(&passable, start, goal, algorithm);
    let elapsed = t.elapsed();
    let res = map.resolution;
    let point = |c: Cell| -> serde_json::Value {
        if a.cells {
            serde_json::json!([c.0, c.1])
        } else {
            let (x, y) = map.centre(c);
            serde_json::json!([(x * 1000.0).round() / 1000.0, (y * 1000.0).round() / 1000.0])
        }
    };
    if let Some(png) = &a.png {
        draw_plan(
            a,
            png,
            &map,
            &passable,
            ward.as_ref(),
            &result,
            (start, goal),
            radius,
        )?;
    }
    match result {
        Ok(p) => {
            if a.json {
                let doc = serde_json::json!({
                    "found": true,
                    "length_m": p.length * res,
                    "length_cells": p.length,
                    "expanded": p.expanded,
                    "time_ms": elapsed.as_secs_f64() * 1e3,
                    "path": p.cells.iter().map(|&c| point(c)).collect::<Vec<_>>(),
                });
                outln!("{doc}");
            } else {
                outln!(
                    "path: {:.3} m ({:.3} cells, {} steps), {} cells expanded, {:.3} ms",
                    p.length * res,
                    p.length,
                    p.cells.len().saturating_sub(1),
                    p.expanded,
                    elapsed.as_secs_f64() * 1e3
                );
            }
            Ok(status(true))
        }
        Err(why) => {
            let expanded = match why {
                NoPath::Disconnected { expanded } => expanded,
                _ => 0,
            };
            if a.json {
                let doc = serde_json::json!({
                    "found": false,
                    "length_m": 0.0,
                    "length_cells": 0.0,
                    "expanded": expanded,
                    "path": [],
                    "reason": why.to_string(),
                });
                outln!("{doc}");
            } else {
                outln!("no path: {why} ({expanded} cells expanded)");
            }
            Ok(status(false))
        }
    }
}

/// The plan's picture, captioned, written to `png`.
#[allow(clippy::too_many_arguments)]
fn draw_plan(
    a: &PlanArgs,
    png: &Path,
    map: &OccupancyGrid,
    passable: &errand::plan::Passable,
    ward: Option<&Ward>,
    result: &Result<errand::plan::Path, NoPath>,
    (start, goal): (Cell, Cell),
    radius: f64,
) -> Result<(), Failure> {
    let cells = result.as_ref().map(|p| p.cells.as_slice()).unwrap_or(&[]);
    let img = errand::render::plan_picture(map, passable, cells, start, goal);
    let title = match &result {
        Ok(p) => format!(
            "plan {} -> {}: {:.2} m ({} cells, {})",
            a.from,
            a.to,
            p.length * map.resolution,
            p.cells.len(),
            match a.algorithm {
                Search::Jps => "JPS",
                Search::Astar => "A*",
            }
        ),
        Err(e) => format!("plan {} -> {}: no path ({e})", a.from, a.to),
    };
    let mut caption = match (&a.map, ward) {
        (None, Some(w)) => errand::render::Caption::new(title, w),
        _ => errand::render::Caption {
            title,
            ..Default::default()
        },
    };
    caption.lines.push(format!(
        "robot radius {radius} m: its centre keeps out of the pink band"
    ));
    caption.legend = errand::render::plan_legend();
    let img = errand::render::explain(&img, map, &caption);
    let mut inputs: Vec<&Path> = a.map.iter().map(|p| p.as_path()).collect();
    if let Some(w) = ward {
        inputs.push(&w.map_path);
    }
    super::output_file(png, super::OutputKind::Png, &inputs, &[], "--png")?;
    super::save_png(&img, png, "plan::png")?;
    Ok(())
}
