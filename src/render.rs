//! Pictures: maps with what happened on them, as PNG files a technician opens, and the
//! runs' [`RunLog`]s (kept by the session, or read back from a trace).
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the canvas's own width and height, and each buffer is sized from them"
)]

use image::{Rgb, RgbImage};

pub use crate::font::{text, text_width};
use crate::plan::{Cell, Passable};
use crate::session::RunLog;
use crate::world::OccupancyGrid;

const FREE: Rgb<u8> = Rgb([250, 250, 250]);
const WALL: Rgb<u8> = Rgb([40, 40, 40]);
const UNKNOWN: Rgb<u8> = Rgb([150, 160, 170]);
const INFLATED: Rgb<u8> = Rgb([250, 205, 195]);
const PATH: Rgb<u8> = Rgb([220, 30, 40]);
const START: Rgb<u8> = Rgb([20, 160, 60]);
const GOAL: Rgb<u8> = Rgb([30, 80, 220]);

/// A whole-number scale that makes small maps at least ~1200 px across and keeps big ones 1:1.
pub fn scale_for(width: u32, height: u32) -> u32 {
    let longest = width.max(height).max(1);
    (1200 / longest).clamp(1, 16)
}

/// The map (walls, unknown, the inflation band the robot's centre must keep out of), a path, and
/// its two ends.
pub fn plan_picture(
    map: &OccupancyGrid,
    passable: &Passable,
    path: &[Cell],
    start: Cell,
    goal: Cell,
) -> RgbImage {
    let k = scale_for(map.width, map.height);
    let mut img = map_picture(map, passable);
    for &cell in path {
        fill(&mut img, cell.0, cell.1, k, PATH);
    }
    let mark = (k * 2).max(3);
    for (cell, colour) in [(start, START), (goal, GOAL)] {
        let (cx, cy) = (cell.0 * k + k / 2, cell.1 * k + k / 2);
        for y in cy.saturating_sub(mark)..=(cy + mark).min(img.height() - 1) {
            for x in cx.saturating_sub(mark)..=(cx + mark).min(img.width() - 1) {
                let (dx, dy) = (x as i64 - cx as i64, y as i64 - cy as i64);
                if dx * dx + dy * dy <= (mark * mark) as i64 {
                    img.put_pixel(x, y, colour);
                }
            }
        }
    }
    img
}

/// The map alone: free floor, walls, unknown space, and the inflation band.
pub fn map_picture(map: &OccupancyGrid, passable: &Passable) -> RgbImage {
    let k = scale_for(map.width, map.height);
    let mut img = RgbImage::new(map.width * k, map.height * k);
    for r in 0..map.height {
        for c in 0..map.width {
            let v = map.get((c, r));
            let colour = if v < 0 {
                UNKNOWN
            } else if v >= 50 {
                WALL
            } else if !passable.is_free((c, r)) {
                INFLATED
            } else {
                FREE
            };
            fill(&mut img, c, r, k, colour);
        }
    }
    img
}

/// A dry run: the map, every planned path (thin, grey-blue), the dead-reckoned trajectory
/// (orange), the true trajectory (blue), the scenario's obstacles (brown) and the sonar hits that
/// stopped the robot (magenta).
pub fn run_picture(map: &OccupancyGrid, passable: &Passable, log: &RunLog) -> RgbImage {
    let mut img = map_picture(map, passable);
    let k = scale_for(map.width, map.height);
    let to_px = |x: f64, y: f64| -> Option<(u32, u32)> {
        let c = map.cell_at(x, y)?;
        Some((c.0 * k + k / 2, c.1 * k + k / 2))
    };
    let dot = |img: &mut RgbImage, x: f64, y: f64, r: i64, colour: Rgb<u8>| {
        if let Some((px, py)) = to_px(x, y) {
            for dy in -r..=r {
                for dx in -r..=r {
                    let (qx, qy) = (px as i64 + dx, py as i64 + dy);
                    if dx * dx + dy * dy <= r * r
                        && qx >= 0
                        && qy >= 0
                        && (qx as u32) < img.width()
                        && (qy as u32) < img.height()
                    {
                        img.put_pixel(qx as u32, qy as u32, colour);
                    }
                }
            }
        }
    };
    for o in &log.obstacles {
        // Sample the shape's cells.
        for r in 0..map.height {
            for c in 0..map.width {
                let (x, y) = map.centre((c, r));
                if o.distance(x, y) <= 0.0 {
                    fill(&mut img, c, r, k, Rgb([150, 100, 50]));
                }
            }
        }
    }
    for plan in &log.plans {
        for w in plan.windows(2) {
            line(&mut img, map, k, w[0], w[1], Rgb([120, 140, 200]));
        }
    }
    for w in log.estimate.windows(2) {
        line(&mut img, map, k, w[0], w[1], Rgb([240, 150, 20]));
    }
    for w in log.truth.windows(2) {
        line(&mut img, map, k, w[0], w[1], Rgb([30, 80, 220]));
    }
    for &(x, y) in &log.hits {
        dot(&mut img, x, y, 2, Rgb([220, 0, 200]));
    }
    if let (Some(a), Some(b)) = (log.truth.first(), log.truth.last()) {
        dot(&mut img, a.0, a.1, (k * 2).max(3) as i64, START);
        dot(&mut img, b.0, b.1, (k * 2).max(3) as i64, GOAL);
    }
    img
}

fn line(
    img: &mut RgbImage,
    map: &OccupancyGrid,
    k: u32,
    a: (f64, f64),
    b: (f64, f64),
    colour: Rgb<u8>,
) {
    let n = ((b.0 - a.0).hypot(b.1 - a.1) / (map.resolution / 2.0)).ceil() as usize;
    for [x, y] in crate::geom::points_along([a.0, a.1], [b.0, b.1], n) {
        if let Some(c) = map.cell_at(x, y) {
            let (px, py) = (c.0 * k + k / 2, c.1 * k + k / 2);
            if px < img.width() && py < img.height() {
                img.put_pixel(px, py, colour);
            }
        }
    }
}

fn fill(img: &mut RgbImage, c: u32, r: u32, k: u32, colour: Rgb<u8>) {
    for y in r * k..(r + 1) * k {
        for x in c * k..(c + 1) * k {
            img.put_pixel(x, y, colour);
        }
    }
}

/// What makes a map picture explain itself: a title, a legend, the locations by name, where a
/// run failed and why.
#[derive(Debug, Clone, Default)]
pub struct Caption {
    /// The first line on top (mission, seed, outcome; or from, to, length).
    pub title: String,
    /// More lines under the title.
    pub lines: Vec<String>,
    /// Each colour drawn and what it means.
    pub legend: Vec<(Rgb<u8>, String)>,
    /// Names and where they are (metres).
    pub locations: Vec<(String, f64, f64)>,
    /// Where the run failed (metres) and why.
    pub failure: Option<((f64, f64), String)>,
}

impl Caption {
    /// A caption titled `title`, naming the ward's locations.
    pub fn new(title: impl Into<String>, ward: &crate::world::Ward) -> Self {
        Caption {
            title: title.into(),
            locations: ward
                .locations
                .iter()
                .map(|l| (l.name.clone(), l.pose[0], l.pose[1]))
                .collect(),
            ..Caption::default()
        }
    }
}

const PAPER: Rgb<u8> = Rgb([255, 255, 255]);
const INK: Rgb<u8> = Rgb([20, 20, 20]);
const FAILED: Rgb<u8> = Rgb([230, 0, 0]);
const LABEL: Rgb<u8> = Rgb([30, 80, 220]);

/// The label of where a run failed: the failing node's own name (the last step of its path,
/// `identify` for `sequence/retry[1]/sequence/identify[0]`) and the reason, which is what a
/// person reads; the whole path belongs in the caption's lines.
pub fn failure_label(path: &str, reason: &str) -> String {
    let leaf = path.rsplit('/').next().unwrap_or(path);
    let leaf = leaf.split('[').next().unwrap_or(leaf);
    format!("{leaf}: {reason}")
}

/// The legend of [`run_picture`].
pub fn run_legend() -> Vec<(Rgb<u8>, String)> {
    vec![
        (Rgb([30, 80, 220]), "true trajectory".into()),
        (Rgb([240, 150, 20]), "dead-reckoned".into()),
        (Rgb([120, 140, 200]), "planned paths".into()),
        (Rgb([220, 0, 200]), "sonar hits that stopped it".into()),
        (Rgb([150, 100, 50]), "scenario obstacles".into()),
        (START, "start".into()),
        (GOAL, "end".into()),
        (WALL, "wall".into()),
        (INFLATED, "too near a wall for the centre".into()),
        (UNKNOWN, "unknown".into()),
    ]
}

/// The legend of [`plan_picture`].
pub fn plan_legend() -> Vec<(Rgb<u8>, String)> {
    vec![
        (PATH, "path".into()),
        (START, "from".into()),
        (GOAL, "to".into()),
        (WALL, "wall".into()),
        (INFLATED, "too near a wall for the centre".into()),
        (UNKNOWN, "unknown".into()),
    ]
}

/// A number of metres that reads well on a scale bar: 1, 2 or 5 times a power of ten.
pub fn nice_metres(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .take_while(|&m| m <= raw)
        .last()
        .unwrap_or(p)
}

/// `picture` (a map drawn at [`scale_for`]) with its caption: the title above; the location
/// names and the failure mark on it; below it the legend, a scale bar in metres and the axes
/// (north is the map's +y, up the picture).
pub fn explain(picture: &RgbImage, map: &OccupancyGrid, caption: &Caption) -> RgbImage {
    let k = scale_for(map.width, map.height);
    let w = picture.width().max(560);
    let big = if w >= 900 { 2 } else { 1 };
    let line_h = 10 * big as i64;
    let top = 12 + 2 * line_h + caption.lines.len() as i64 * (line_h + 2);
    // The legend: swatch and label, as many a row as fit.
    let mut rows: Vec<Vec<&(Rgb<u8>, String)>> = vec![Vec::new()];
    let mut x = 8i64;
    for item in &caption.legend {
        let width = 22 + text_width(&item.1, 1) + 16;
        if x + width > i64::from(w) - 8
            && let Some(last) = rows.last()
            && !last.is_empty()
        {
            rows.push(Vec::new());
            x = 8;
        }
        if let Some(last) = rows.last_mut() {
            last.push(item);
        }
        x += width;
    }
    let bottom = 16 + rows.len() as i64 * 16 + 40;
    let h = picture.height() as i64 + top + bottom;
    let mut img = RgbImage::from_pixel(w, h as u32, PAPER);
    for (px, py, p) in picture.enumerate_pixels() {
        img.put_pixel(px, py + top as u32, *p);
    }
    text(&mut img, 8, 8, &caption.title, INK, big);
    for (i, l) in caption.lines.iter().enumerate() {
        text(
            &mut img,
            8,
            10 + line_h + 4 + i as i64 * (line_h + 2),
            l,
            INK,
            1,
        );
    }
    let to_px = |x: f64, y: f64| -> Option<(i64, i64)> {
        let c = map.cell_at(x, y)?;
        Some((i64::from(c.0 * k + k / 2), i64::from(c.1 * k + k / 2) + top))
    };
    let s = if k >= 3 { 2 } else { 1 };
    for (name, x, y) in &caption.locations {
        let Some((px, py)) = to_px(*x, *y) else {
            continue;
        };
        disc(&mut img, px, py, 4, LABEL);
        let tw = text_width(name, s);
        let tx = if px + 7 + tw > i64::from(w) {
            px - 7 - tw
        } else {
            px + 7
        };
        let ty = py - 4 * i64::from(s);
        rect(
            &mut img,
            tx - 1,
            ty - 1,
            tw + 2,
            8 * i64::from(s) + 2,
            PAPER,
        );
        text(&mut img, tx, ty, name, LABEL, s);
    }
    if let Some(((x, y), why)) = &caption.failure
        && let Some((px, py)) = to_px(*x, *y)
    {
        for d in -10i64..=10 {
            for t in -1i64..=1 {
                put(&mut img, px + d, py + d + t, FAILED);
                put(&mut img, px + d, py - d + t, FAILED);
            }
        }
        let label = format!("failed here: {}", clip(why, 90));
        let tw = text_width(&label, 1);
        let tx = (px + 14).min(i64::from(w) - tw - 4).max(4);
        rect(&mut img, tx - 2, py - 18, tw + 4, 12, PAPER);
        text(&mut img, tx, py - 16, &label, FAILED, 1);
    }
    // Legend rows.
    let mut y = picture.height() as i64 + top + 10;
    for row in &rows {
        let mut x = 8i64;
        for (colour, label) in row {
            rect(&mut img, x, y, 16, 10, *colour);
            rect_outline(&mut img, x, y, 16, 10, INK);
            x = text(&mut img, x + 22, y + 1, label, INK, 1) + 16;
        }
        y += 16;
    }
    // Scale bar: about a fifth of the map's width.
    let metres_per_px = map.resolution / f64::from(k);
    let metres = nice_metres(f64::from(picture.width()) * metres_per_px / 5.0);
    let bar = (metres / metres_per_px).round() as i64;
    let by = h - 24;
    rect(&mut img, 8, by, bar, 6, INK);
    for tick in [8, 8 + bar / 2, 8 + bar] {
        rect(&mut img, tick - 1, by - 4, 2, 10, INK);
    }
    let label = if metres >= 1.0 {
        format!("{metres} m")
    } else {
        format!("{} cm", (metres * 100.0).round())
    };
    text(&mut img, 16 + bar, by - 1, &label, INK, 1);
    // Axes: +y (north) up, +x right.
    let (ax, ay) = (i64::from(w) - 60, h - 14);
    for d in 0..30 {
        rect(&mut img, ax, ay - d, 2, 1, INK);
        rect(&mut img, ax + d, ay, 1, 2, INK);
    }
    for d in 0..5 {
        rect(&mut img, ax - d, ay - 29 + d, 2 * d + 2, 1, INK);
        rect(&mut img, ax + 29 - d, ay - d, 1, 2 * d + 2, INK);
    }
    text(&mut img, ax - 4, ay - 40, "N", INK, 1);
    text(&mut img, ax + 10, ay - 22, "+y", INK, 1);
    text(&mut img, ax + 36, ay - 4, "+x", INK, 1);
    img
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn rect(img: &mut RgbImage, x: i64, y: i64, w: i64, h: i64, c: Rgb<u8>) {
    for yy in y..y + h {
        for xx in x..x + w {
            put(img, xx, yy, c);
        }
    }
}

fn rect_outline(img: &mut RgbImage, x: i64, y: i64, w: i64, h: i64, c: Rgb<u8>) {
    for xx in x..x + w {
        put(img, xx, y, c);
        put(img, xx, y + h - 1, c);
    }
    for yy in y..y + h {
        put(img, x, yy, c);
        put(img, x + w - 1, yy, c);
    }
}

fn disc(img: &mut RgbImage, x: i64, y: i64, r: i64, c: Rgb<u8>) {
    for dy in -r..=r {
        for dx in -r..=r {
            if dx * dx + dy * dy <= r * r {
                put(img, x + dx, y + dy, c);
            }
        }
    }
}

/// `s` cut to `n` characters, with an ellipsis when cut.
pub fn clip(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        let mut out: String = s.chars().take(n.saturating_sub(3)).collect();
        out.push_str("...");
        out
    }
}

#[cfg(test)]
mod failure_label_tests {
    #[test]
    fn the_label_is_the_nodes_name_and_the_reason_not_its_path() {
        assert_eq!(
            super::failure_label(
                "sequence/retry[1]/sequence/fallback[0]/sequence/identify[0]",
                "scissors-mayo not seen in the tray"
            ),
            "identify: scissors-mayo not seen in the tray"
        );
        assert_eq!(super::failure_label("pick", "slipped"), "pick: slipped");
    }
}
