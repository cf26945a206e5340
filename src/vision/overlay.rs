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

/// Draws the overlay, explained: a title (what was seen, what comes next), each instrument
/// named in its colour, an arrow from each instrument to the one it lies on, the pick point
/// labelled, and a legend.
pub fn draw(img: &GrayImage, id: &Identification) -> RgbImage {
    let mut body = draw_bare(img, id);
    let name = |k: usize| id.instruments.get(k).map_or("?", |f| f.id.as_str());
    // Which lies on which: an arrow from the upper instrument's centre to the lower's.
    let arrow = Rgb([255, 230, 0]);
    for o in &id.occlusions {
        let (Some(a), Some(b)) = (id.instruments.get(o.upper), id.instruments.get(o.lower)) else {
            continue;
        };
        let (from, to) = ([a.pose.x, a.pose.y], [b.pose.x, b.pose.y]);
        let len = (to[0] - from[0]).hypot(to[1] - from[1]);
        if len < 1.0 {
            continue;
        }
        // Stop short of the lower centre, where its name is written.
        let end = [
            to[0] - (to[0] - from[0]) / len * 24.0,
            to[1] - (to[1] - from[1]) / len * 24.0,
        ];
        segment(&mut body, from, end, arrow);
        let (ux, uy) = ((to[0] - from[0]) / len, (to[1] - from[1]) / len);
        for side in [-1.0, 1.0] {
            let tip = [
                end[0] - 14.0 * ux + side * 7.0 * uy,
                end[1] - 14.0 * uy - side * 7.0 * ux,
            ];
            segment(&mut body, end, tip, arrow);
        }
    }
    let scale = if img.width() >= 1200 { 2 } else { 1 };
    for (k, f) in id.instruments.iter().enumerate() {
        let w = crate::font::text_width(&f.id, scale);
        let (x, y) = (
            f.pose.x as i64 - w / 2,
            f.pose.y as i64 - 4 * i64::from(scale),
        );
        rect(
            &mut body,
            x - 2,
            y - 2,
            w + 4,
            8 * i64::from(scale) + 4,
            Rgb([0, 0, 0]),
        );
        crate::font::text(&mut body, x, y, &f.id, colour(k), scale);
    }
    if let Some(p) = &id.next {
        let label = format!("pick {} here", name(p.index));
        let w = crate::font::text_width(&label, scale);
        // Right of the gripper's box, or left of it where the picture ends.
        let x = if p.point[0] as i64 + 34 + w < i64::from(body.width()) {
            p.point[0] as i64 + 34
        } else {
            p.point[0] as i64 - 34 - w
        };
        let y = p.point[1] as i64 - 4 * i64::from(scale);
        rect(
            &mut body,
            x - 2,
            y - 2,
            w + 4,
            8 * i64::from(scale) + 4,
            Rgb([255, 255, 255]),
        );
        crate::font::text(&mut body, x, y, &label, Rgb([220, 0, 0]), scale);
    }
    let top = 12 + 10 * i64::from(scale) + 8;
    let bottom = 24i64;
    let (w, h) = (body.width(), body.height());
    let mut out = RgbImage::from_pixel(w.max(480), h + (top + bottom) as u32, Rgb([255, 255, 255]));
    for (x, y, p) in body.enumerate_pixels() {
        out.put_pixel(x, y + top as u32, *p);
    }
    let ink = Rgb([20, 20, 20]);
    let title = format!(
        "identify: {} seen{}{}",
        id.instruments.len(),
        match &id.next {
            Some(p) => format!(", next: {}", name(p.index)),
            None => ", nothing can be picked".to_string(),
        },
        if id.cycles.is_empty() {
            String::new()
        } else {
            format!(", {} occlusion cycle(s)", id.cycles.len())
        }
    );
    crate::font::text(&mut out, 8, 8, &title, ink, scale);
    let mut x = 8i64;
    let y = i64::from(out.height()) - 18;
    for (c, label) in [
        (Rgb([40, 230, 60]), "code read"),
        (Rgb([255, 200, 0]), "code not in the library"),
        (Rgb([40, 200, 255]), "outline: known by shape"),
        (arrow, "arrow: lies on"),
        (Rgb([230, 40, 40]), "hatched: no code explains it"),
        (Rgb([255, 30, 30]), "pick point and gripper"),
    ] {
        rect(&mut out, x, y, 16, 10, c);
        x = crate::font::text(&mut out, x + 22, y + 1, label, ink, 1) + 16;
    }
    out
}

fn rect(img: &mut RgbImage, x: i64, y: i64, w: i64, h: i64, c: Rgb<u8>) {
    for yy in y.max(0)..(y + h).min(i64::from(img.height())) {
        for xx in x.max(0)..(x + w).min(i64::from(img.width())) {
            img.put_pixel(xx as u32, yy as u32, c);
        }
    }
}

/// The overlay without its words: tints, edges, codes, the pick.
fn draw_bare(img: &GrayImage, id: &Identification) -> RgbImage {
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
    // Read by code: the code's square in green; by shape: the template's outline in cyan.
    let cyan = Rgb([40, 200, 255]);
    for f in &id.instruments {
        match &f.code {
            Some(code) => quad(&mut out, &code.corners, green),
            None => quad(&mut out, &f.outline(), cyan),
        }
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
