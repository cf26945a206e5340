//! Pictures: maps with what happened on them, as PNG files a technician opens.

use image::{Rgb, RgbImage};

use crate::plan::{Cell, Passable};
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

fn fill(img: &mut RgbImage, c: u32, r: u32, k: u32, colour: Rgb<u8>) {
    for y in r * k..(r + 1) * k {
        for x in c * k..(c + 1) * k {
            img.put_pixel(x, y, colour);
        }
    }
}
