//! Pictures: maps with what happened on them, as PNG files a technician opens, and the
//! [`RunLog`] of what a run leaves to draw (kept by the session, or read back from a trace).
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the canvas's own width and height, and each buffer is sized from them"
)]

use image::{Rgb, RgbImage};

use crate::plan::{Cell, Passable};
use crate::robot::truth::Shape;
use crate::trace::Event;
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

/// What a run leaves for pictures.
#[derive(Debug, Clone, Default)]
pub struct RunLog {
    /// Planned paths.
    pub plans: Vec<Vec<(f64, f64)>>,
    /// The true trajectory.
    pub truth: Vec<(f64, f64)>,
    /// The dead-reckoned trajectory.
    pub estimate: Vec<(f64, f64)>,
    /// Where sonars saw what stopped the robot.
    pub hits: Vec<(f64, f64)>,
    /// Obstacles of the scenario that appeared.
    pub obstacles: Vec<Shape>,
}

impl RunLog {
    /// The run as a trace recorded it (`plan`, `pose`, `hit` and `obstacle` events), to draw it
    /// again later (`errand render`).
    pub fn from_trace(events: &[Event]) -> RunLog {
        let pt = |v: &serde_json::Value| -> Option<(f64, f64)> {
            Some((v.get(0)?.as_f64()?, v.get(1)?.as_f64()?))
        };
        let nums = |v: &serde_json::Value| -> Option<Vec<f64>> {
            v.as_array()?.iter().map(|x| x.as_f64()).collect()
        };
        let mut log = RunLog::default();
        for e in events {
            let Some(d) = &e.data else { continue };
            match e.event.as_str() {
                "plan" => {
                    if let Some(a) = d.as_array() {
                        log.plans.push(a.iter().filter_map(pt).collect());
                    }
                }
                "pose" => {
                    if let Some(p) = d.get("true").and_then(pt) {
                        log.truth.push(p);
                    }
                    if let Some(p) = d.get("estimate").and_then(pt) {
                        log.estimate.push(p);
                    }
                }
                "hit" => log.hits.extend(pt(d)),
                "obstacle" => {
                    if let Some(c) = d.get("circle").and_then(nums).filter(|c| c.len() == 3) {
                        log.obstacles.push(Shape::Circle {
                            x: c[0],
                            y: c[1],
                            r: c[2],
                        });
                    } else if let Some(r) = d.get("rect").and_then(nums).filter(|r| r.len() == 4) {
                        log.obstacles.push(Shape::Rect {
                            x0: r[0],
                            y0: r[1],
                            x1: r[2],
                            y1: r[3],
                        });
                    }
                }
                _ => {}
            }
        }
        log
    }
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

/// Writes `s` at pixel (x, y) (its top-left corner) in the 8×8 basic Latin font, each font
/// pixel `scale` pixels wide; what falls outside the picture is cut off, characters outside
/// ASCII are drawn as `?`. Returns the x after the last character.
pub fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, colour: Rgb<u8>, scale: u32) -> i64 {
    let k = i64::from(scale.max(1));
    let mut cx = x;
    for ch in s.chars() {
        let code = if ch.is_ascii() && !ch.is_ascii_control() {
            ch as usize
        } else {
            b'?' as usize
        };
        let glyph = font8x8::legacy::BASIC_LEGACY
            .get(code)
            .copied()
            .unwrap_or([0; 8]);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 0 {
                    continue;
                }
                for dy in 0..k {
                    for dx in 0..k {
                        let (px, py) = (cx + col * k + dx, y + row as i64 * k + dy);
                        if px >= 0
                            && py >= 0
                            && (px as u32) < img.width()
                            && (py as u32) < img.height()
                        {
                            img.put_pixel(px as u32, py as u32, colour);
                        }
                    }
                }
            }
        }
        cx += 8 * k;
    }
    cx
}

/// How wide `s` is in [`text`] at `scale`, pixels.
pub fn text_width(s: &str, scale: u32) -> i64 {
    s.chars().count() as i64 * 8 * i64::from(scale.max(1))
}
