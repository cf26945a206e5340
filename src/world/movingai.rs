//! Moving AI grid maps (`.map`): `type octile`, `height H`, `width W`, `map`, then H rows of W
//! characters. `.`, `G` and `S` are passable; everything else (`@`, `O`, `T`, `W`, ...) is not.
//! (x, y) = (column, row), row 0 at the top. Some files have CRLF line ends. And `.map.scen`
//! scenario files (benchmark rows of start, goal and optimal length).

use std::path::Path;

use super::grid::{FREE, OCCUPIED, OccupancyGrid};
use crate::plan::Cell;

/// Parses a `.map` file's text. Cells are 1 × 1 "metres" with the origin at 0.
pub fn parse(text: &str) -> Result<OccupancyGrid, String> {
    let mut lines = text.lines().map(|l| l.trim_end_matches('\r'));
    let mut width = None;
    let mut height = None;
    for line in lines.by_ref() {
        let line = line.trim();
        if line == "map" {
            break;
        }
        let mut parts = line.split_whitespace();
        match (parts.next(), parts.next()) {
            (Some("type"), _) => {}
            (Some("height"), Some(h)) => height = h.parse::<u32>().ok(),
            (Some("width"), Some(w)) => width = w.parse::<u32>().ok(),
            (None, _) => {}
            _ => return Err(format!("unexpected header line `{line}`")),
        }
    }
    let (Some(w), Some(h)) = (width, height) else {
        return Err("the header needs `height H` and `width W` before `map`".into());
    };
    if w == 0 || h == 0 || w as u64 * h as u64 > 100_000_000 {
        return Err(format!("a {w}×{h} map is not supported"));
    }
    let mut cells = Vec::with_capacity(w as usize * h as usize);
    for r in 0..h {
        let row = lines
            .next()
            .ok_or_else(|| format!("the map has {r} rows; its header says {h}"))?;
        if row.len() < w as usize {
            return Err(format!(
                "row {r} has {} cells; the header says {w}",
                row.len()
            ));
        }
        cells.extend(row.bytes().take(w as usize).map(|b| match b {
            b'.' | b'G' | b'S' => FREE,
            _ => OCCUPIED,
        }));
    }
    Ok(OccupancyGrid::new(w, h, 1.0, [0.0, 0.0, 0.0], cells))
}

/// Reads a `.map` file.
pub fn load(path: &Path) -> Result<OccupancyGrid, String> {
    let name = path.display().to_string();
    let file = crate::diag::read_text(path, &name, "map::read", "the map")
        .map_err(|d| d.message.clone())?;
    parse(file.text()).map_err(|e| format!("{}: {e}", path.display()))
}

/// One benchmark problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Difficulty bucket.
    pub bucket: u32,
    /// Start cell.
    pub start: Cell,
    /// Goal cell.
    pub goal: Cell,
    /// The optimal length (0 with start ≠ goal: no path).
    pub optimal: f64,
}

/// Parses a `.map.scen` file (version 1, and the old style with a path in the map column).
pub fn parse_scenarios(text: &str) -> Result<Vec<Scenario>, String> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with("version") {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() < 9 {
            return Err(format!(
                "line {}: expected 9 fields, found {}",
                n + 1,
                f.len()
            ));
        }
        let field = |i: usize| f.get(i).copied().unwrap_or("");
        let num = |i: usize| -> Result<u32, String> {
            field(i)
                .parse::<u32>()
                .map_err(|_| format!("line {}: `{}` is not a cell coordinate", n + 1, field(i)))
        };
        out.push(Scenario {
            bucket: num(0)?,
            start: (num(4)?, num(5)?),
            goal: (num(6)?, num(7)?),
            optimal: field(8)
                .parse::<f64>()
                .map_err(|_| format!("line {}: `{}` is not a length", n + 1, field(8)))?,
        });
    }
    Ok(out)
}
