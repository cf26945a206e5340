//! The picture of what `identify` found, as the seed's figures show it: the occupancy map as a
//! tint per instrument, each transformed template's edges in its own colour, the codes read
//! (green), foreground nothing explains (hatched red), and the pick point with the gripper's
//! box.
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the picture's own width and height, and every table is sized from them; `fuzz/` drives arbitrary pictures through this code (the `barcodes` and `identify` targets)"
)]

use image::{GrayImage, Rgb, RgbImage};

use super::identify::Identification;

/// A colour per instrument, far apart in hue, the same every time.
pub fn colour(k: usize) -> Rgb<u8> {
    let hue = (k as f64 * 0.618_033_988_75).fract() * 6.0;
    let x = 1.0 - (hue % 2.0 - 1.0).abs();
    let (r, g, b) = match hue as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    Rgb([
        (60.0 + 195.0 * r) as u8,
        (60.0 + 195.0 * g) as u8,
        (60.0 + 195.0 * b) as u8,
    ])
}

/// Draws the overlay.
pub fn draw(img: &GrayImage, id: &Identification) -> RgbImage {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let mut out = RgbImage::new(w as u32, h as u32);
    for y in 0..h {
        for x in 0..w {
            let v = img.get_pixel(x as u32, y as u32).0[0] as f32 * 0.7;
            let bits = id.bits(x, y);
            let mut px = [v, v, v];
            if bits != 0 {
                // Tint by the highest set bit: instruments of lower bits show darker (Fig. 3).
                let k = 63 - bits.leading_zeros() as usize;
                let c = colour(k).0;
                for i in 0..3 {
                    px[i] = 0.75 * px[i] + 0.25 * c[i] as f32;
                }
            }
            if id.unexplained_at(x, y) && (x + y) % 6 < 2 {
                px = [230.0, 40.0, 40.0];
            }
            out.put_pixel(
                x as u32,
                y as u32,
                Rgb(px.map(|c| c.clamp(0.0, 255.0) as u8)),
            );
        }
    }
    // Template edges: where a pixel's bit differs from a neighbour's.
    for (k, _) in id.instruments.iter().enumerate() {
        let c = colour(k);
        for y in 1..h.saturating_sub(1) {
            for x in 1..w.saturating_sub(1) {
                if id.covers(k, x, y)
                    && (!id.covers(k, x + 1, y)
                        || !id.covers(k, x - 1, y)
                        || !id.covers(k, x, y + 1)
                        || !id.covers(k, x, y - 1))
                {
                    out.put_pixel(x as u32, y as u32, c);
                }
            }
        }
    }
    let green = Rgb([40, 230, 60]);
    for f in &id.instruments {
        quad(&mut out, &f.code.corners, green);
    }
    for c in &id.unknown_codes {
        quad(&mut out, &c.corners, Rgb([255, 200, 0]));
    }
    if let Some(p) = &id.next {
        let red = Rgb([255, 30, 30]);
        let (x, y) = (p.point[0], p.point[1]);
        let r = 20.0;
        quad(
            &mut out,
            &[
                [x - r, y - r],
                [x + r, y - r],
                [x + r, y + r],
                [x - r, y + r],
            ],
            red,
        );
        segment(&mut out, [x - 30.0, y], [x + 30.0, y], red);
        segment(&mut out, [x, y - 30.0], [x, y + 30.0], red);
    }
    out
}

fn quad(img: &mut RgbImage, q: &[[f64; 2]; 4], c: Rgb<u8>) {
    for i in 0..4 {
        segment(img, q[i], q[(i + 1) % 4], c);
    }
}

fn segment(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], c: Rgb<u8>) {
    let n = (b[0] - a[0]).hypot(b[1] - a[1]).ceil() as usize;
    for [x, y] in crate::geom::points_along(a, b, n) {
        for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
            let (px, py) = (x as i64 + dx, y as i64 + dy);
            if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                img.put_pixel(px as u32, py as u32, c);
            }
        }
    }
}

/// The picture with its circles drawn: each boundary in red (a ring's second edge in orange),
/// the centre as a cross.
pub fn circles(img: &GrayImage, circles: &[super::hough::Circle]) -> RgbImage {
    let mut out = image::RgbImage::from_fn(img.width(), img.height(), |x, y| {
        let v = img.get_pixel(x, y).0[0];
        image::Rgb([v, v, v])
    });
    let mut put = |x: f64, y: f64, c: [u8; 3]| {
        if x >= 0.0 && y >= 0.0 && (x as u32) < out.width() && (y as u32) < out.height() {
            out.put_pixel(x as u32, y as u32, image::Rgb(c));
        }
    };
    for c in circles {
        if let Some([a, b, t]) = c.ellipse {
            let (st, ct) = t.sin_cos();
            let n = (2.0 * std::f64::consts::PI * a * 1.5).ceil().max(16.0) as usize;
            for k in 0..n {
                let s = k as f64 / n as f64 * std::f64::consts::TAU;
                let (u, v) = (a * s.cos(), b * s.sin());
                put(c.x + u * ct - v * st, c.y + u * st + v * ct, [40, 200, 230]);
            }
        }
        for (r, colour) in [
            (Some(c.r).filter(|_| c.ellipse.is_none()), [230, 30, 30]),
            (c.inner_r, [255, 150, 0]),
        ] {
            let Some(r) = r else { continue };
            let n = (2.0 * std::f64::consts::PI * r * 1.5).ceil().max(16.0) as usize;
            for k in 0..n {
                let a = k as f64 / n as f64 * std::f64::consts::TAU;
                put(c.x + r * a.cos(), c.y + r * a.sin(), colour);
            }
        }
        for d in -3..=3 {
            put(c.x + d as f64, c.y, [40, 220, 40]);
            put(c.x, c.y + d as f64, [40, 220, 40]);
        }
    }
    out
}
