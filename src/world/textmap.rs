//! Maps drawn as text: `#` a wall, `.` floor, ` ` unknown. Each character stands for a square of
//! `cell_m` metres; the map image is drawn at `resolution` metres per pixel (a ROS map, PGM +
//! YAML, that map_server and errand read alike). The demo ward in `maps/` is made this way from
//! `maps/ward.txt`.

use std::path::Path;

use super::grid::{FREE, OCCUPIED, OccupancyGrid, UNKNOWN};

/// Draws a text map as an occupancy grid.
pub fn parse(text: &str, cell_m: f64, resolution: f64) -> Result<OccupancyGrid, String> {
    let rows: Vec<&str> = text
        .lines()
        .map(|l| l.trim_end_matches('\r'))
        .filter(|l| !l.is_empty())
        .collect();
    let w = rows.iter().map(|r| r.chars().count()).max().unwrap_or(0);
    if w == 0 {
        return Err("the drawing is empty".into());
    }
    if !(cell_m.is_finite() && resolution.is_finite() && cell_m > 0.0 && resolution >= 0.001) {
        return Err(format!(
            "--cell {cell_m} and --resolution {resolution} must be finite, positive metres, the resolution at least 0.001 m"
        ));
    }
    let scale = cell_m / resolution;
    if !(scale >= 1.0 && (scale - scale.round()).abs() < 1e-9) {
        return Err(format!(
            "{cell_m} m characters are not a whole number of {resolution} m pixels"
        ));
    }
    let k = scale.round() as usize;
    let (pw, ph) = (w.saturating_mul(k), rows.len().saturating_mul(k));
    let cells_n = (pw as u64).saturating_mul(ph as u64);
    let max = super::ros::max_map_cells();
    if cells_n > max {
        return Err(format!(
            "the map would be {pw}×{ph} cells ({:.0} million), more than the {} million a map may have (ERRAND_MAX_MAP_CELLS raises it): a coarser --resolution or a smaller --cell",
            cells_n as f64 / 1e6,
            max / 1_000_000
        ));
    }
    let mut cells = vec![UNKNOWN; pw * ph];
    for (r, row) in rows.iter().enumerate() {
        for (c, ch) in row.chars().enumerate() {
            let v = match ch {
                '#' => OCCUPIED,
                '.' => FREE,
                ' ' => UNKNOWN,
                other => {
                    return Err(format!(
                        "row {}, column {}: `{other}` is not #, . or space",
                        r + 1,
                        c + 1
                    ));
                }
            };
            for y in 0..k {
                let start = (r * k + y) * pw + c * k;
                if let Some(run) = cells.get_mut(start..start + k) {
                    run.fill(v);
                }
            }
        }
    }
    Ok(OccupancyGrid::new(
        pw as u32,
        ph as u32,
        resolution,
        [0.0, 0.0, 0.0],
        cells,
    ))
}

/// The grid as a map_server map: `NAME.pgm` (free 254, occupied 0, unknown 205, as map_saver
/// writes them) and `NAME.yaml` beside it.
pub fn write_ros(grid: &OccupancyGrid, yaml_path: &Path) -> std::io::Result<()> {
    let pgm_path = yaml_path.with_extension("pgm");
    let mut pgm = format!("P5\n{} {}\n255\n", grid.width, grid.height).into_bytes();
    for r in 0..grid.height {
        for c in 0..grid.width {
            pgm.push(match grid.get((c, r)) {
                FREE => 254,
                UNKNOWN => 205,
                _ => 0,
            });
        }
    }
    std::fs::write(&pgm_path, pgm)?;
    let image = pgm_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let yaml = format!(
        "image: {image}\nmode: trinary\nresolution: {}\norigin: [{}, {}, {}]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
        grid.resolution, grid.origin[0], grid.origin[1], grid.origin[2]
    );
    std::fs::write(yaml_path, yaml)
}
