//! A code read by its own timing patterns, for what the detector's straight grid cannot sample:
//! a symbol printed or photographed unevenly (modules of different widths across it), or one
//! with no quiet zone at all (the picture is the symbol).
//!
//! The finder's two solid sides give the orientation; along the other two sides the timing
//! pattern alternates one module a run, so the runs' centres are the columns' and the rows'
//! centres wherever they are, however uneven. Every module is then sampled at its column's and
//! row's centre and the grid handed to rxing's decoder (Reed–Solomon checked, so a wrong grid
//! does not read). This is the idea of zxing-cpp's edge tracer, for symbols square to the
//! picture (in any of the four turns, mirrored too); rxing's detector takes the turned and the
//! perspective-distorted ones. Not read yet: a symbol both slanted and uneven (zxing-cpp's
//! `issue794-12-1`, a code on a curved bottle).
#![allow(
    clippy::indexing_slicing,
    reason = "indices are bounded by the crop's own width and height and by the bounding box taken from it"
)]

use rxing::common::BitMatrix;
use rxing::datamatrix::decoder::Decoder;

/// The largest symbol side (144 modules) and the smallest (8).
const MODULES: std::ops::RangeInclusive<usize> = 8..=144;

/// The code in a grey crop read by its timing patterns, with its text and its corners (crop
/// pixels, in no particular order: the caller orders them).
pub(super) fn decode(crop: &[u8], w: usize, h: usize) -> Option<(String, [[f64; 2]; 4])> {
    if w < 8 || h < 8 || crop.len() < w * h {
        return None;
    }
    let t = otsu(crop)?;
    let dark: Vec<bool> = crop.iter().map(|&v| v < t).collect();
    let b = largest_component(&dark, w, h)?;
    let (bw, bh) = (b.2 - b.0 + 1, b.3 - b.1 + 1);
    if bw < 8 || bh < 8 {
        return None;
    }
    let boxed = Grid {
        w: bw,
        h: bh,
        grey: (0..bh)
            .flat_map(|y| (0..bw).map(move |x| (x, y)))
            .map(|(x, y)| crop[(b.1 + y) * w + b.0 + x])
            .collect(),
        t,
    };
    let text = read_grid(boxed)?;
    let (x0, y0, x1, y1) = (b.0 as f64, b.1 as f64, b.2 as f64 + 1.0, b.3 as f64 + 1.0);
    Some((text, [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
}

/// The text of a symbol that fills a thresholded grid (in any of the four turns).
fn read_grid(mut g: Grid) -> Option<String> {
    let mut turns = 0;
    while !(g.solid_left() && g.solid_bottom()) {
        turns += 1;
        if turns == 4 {
            return None;
        }
        g = g.turned();
    }
    let decoder = Decoder::new();
    // The scan lines just inside the timing sides: at the edge pixel, or one or two in (blur
    // and small modules move the best line).
    let usable = |v: &Vec<usize>| MODULES.contains(&v.len()) && v.len().is_multiple_of(2);
    for d in 0..3.min(g.h / 8) {
        let cols = runs((0..g.w).map(|x| g.at(x, d)));
        if !usable(&cols) {
            continue;
        }
        for e in 0..3.min(g.w / 8) {
            let rows = runs((0..g.h).map(|y| g.at(g.w - 1 - e, y)));
            if !usable(&rows) {
                continue;
            }
            let mut bits = BitMatrix::new(cols.len() as u32, rows.len() as u32).ok()?;
            for (r, &cy) in rows.iter().enumerate() {
                for (c, &cx) in cols.iter().enumerate() {
                    bits.set_bool(c as u32, r as u32, g.vote(cx, cy));
                }
            }
            if let Ok(res) = decoder.decode(&bits)
                && !res.getText().is_empty()
            {
                return Some(res.getText().to_string());
            }
        }
    }
    None
}

/// A grey box and its threshold: `grey[y * w + x]`, dark below `t`.
struct Grid {
    w: usize,
    h: usize,
    grey: Vec<u8>,
    t: u8,
}

impl Grid {
    fn at(&self, x: usize, y: usize) -> bool {
        self.grey[y * self.w + x] < self.t
    }

    /// A quarter turn clockwise: the left side becomes the top.
    fn turned(&self) -> Grid {
        let (w, h) = (self.h, self.w);
        let mut grey = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                // Clockwise: new (x, y) comes from old (y, old_h − 1 − x).
                grey[y * w + x] = self.grey[(self.h - 1 - x) * self.w + y];
            }
        }
        Grid {
            w,
            h,
            grey,
            t: self.t,
        }
    }

    /// Dark along nine tenths of a line along the left side, at the edge pixel or up to
    /// three in (a resampled edge is soft).
    fn solid_left(&self) -> bool {
        (0..4.min(self.w)).any(|x| solid((0..self.h).map(|y| self.at(x, y)), self.h))
    }

    fn solid_bottom(&self) -> bool {
        (0..4.min(self.h)).any(|d| {
            let y = self.h - 1 - d;
            solid((0..self.w).map(|x| self.at(x, y)), self.w)
        })
    }

    /// A module's darkness: the majority of the pixel at its centre and its four neighbours.
    fn vote(&self, x: usize, y: usize) -> bool {
        let mut n = 0;
        for (dx, dy) in [(0i64, 0i64), (-1, 0), (1, 0), (0, -1), (0, 1)] {
            let (px, py) = (x as i64 + dx, y as i64 + dy);
            if px >= 0
                && py >= 0
                && (px as usize) < self.w
                && (py as usize) < self.h
                && self.at(px as usize, py as usize)
            {
                n += 1;
            }
        }
        n >= 3
    }
}

/// Dark along nine tenths of a line of `n` pixels.
fn solid(line: impl Iterator<Item = bool>, n: usize) -> bool {
    line.filter(|&d| d).count() * 10 >= n * 9
}

/// The centres of the runs of one value along a line: one module each on a timing side.
fn runs(line: impl Iterator<Item = bool>) -> Vec<usize> {
    let mut centres = Vec::new();
    let (mut start, mut last) = (0usize, None);
    let mut n = 0usize;
    for (i, d) in line.enumerate() {
        if last != Some(d) {
            if last.is_some() {
                centres.push((start + i - 1) / 2);
            }
            start = i;
            last = Some(d);
        }
        n = i + 1;
    }
    if last.is_some() {
        centres.push((start + n - 1) / 2);
    }
    centres
}

/// Otsu's threshold of a grey crop; none when it holds one grey level only.
fn otsu(crop: &[u8]) -> Option<u8> {
    let mut hist = [0u64; 256];
    for &v in crop {
        hist[v as usize] += 1;
    }
    let total = crop.len() as f64;
    let sum: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &n)| i as f64 * n as f64)
        .sum();
    let (mut wb, mut sb, mut best, mut t) = (0.0, 0.0, -1.0, None);
    for (i, &n) in hist.iter().enumerate() {
        wb += n as f64;
        if wb == 0.0 {
            continue;
        }
        let wf = total - wb;
        if wf == 0.0 {
            break;
        }
        sb += i as f64 * n as f64;
        let (mb, mf) = (sb / wb, (sum - sb) / wf);
        let between = wb * wf * (mb - mf) * (mb - mf);
        if between > best {
            best = between;
            t = Some(i as u8 + 1);
        }
    }
    t
}

/// The bounding box (x0, y0, x1, y1, inclusive) of the 8-connected dark component with the
/// largest box.
fn largest_component(dark: &[bool], w: usize, h: usize) -> Option<(usize, usize, usize, usize)> {
    let mut seen = vec![false; w * h];
    let mut best: Option<(usize, usize, usize, usize)> = None;
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !dark[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                for nx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                    let j = ny * w + nx;
                    if dark[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        let area = (x1 - x0 + 1) * (y1 - y0 + 1);
        if best.is_none_or(|b| (b.2 - b.0 + 1) * (b.3 - b.1 + 1) < area) {
            best = Some((x0, y0, x1, y1));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::datamatrix::{draw, encode};

    /// A symbol drawn with modules of uneven widths (3 px on the left, 2 on the right) and no
    /// quiet zone, as zxing-cpp's `distorted.png` and `#378.png` are.
    fn uneven(text: &str, quiet: usize) -> (Vec<u8>, usize, usize) {
        let sym = encode(text).unwrap();
        let img = draw(&sym, 1, 0, 0, 255);
        let (cols, rows) = (img.width() as usize, img.height() as usize);
        let widths: Vec<usize> = (0..cols)
            .map(|c| if c < cols / 2 { 3 } else { 2 })
            .collect();
        let w = widths.iter().sum::<usize>() + 2 * quiet;
        let h = rows * 3 + 2 * quiet;
        let mut out = vec![255u8; w * h];
        for y in 0..rows * 3 {
            let mut x = quiet;
            for (c, &cw) in widths.iter().enumerate() {
                let v = img.get_pixel(c as u32, (y / 3) as u32)[0];
                for k in 0..cw {
                    out[(y + quiet) * w + x + k] = v;
                }
                x += cw;
            }
        }
        (out, w, h)
    }

    #[test]
    fn uneven_modules_and_no_quiet_zone_read_by_the_timing_patterns() {
        for quiet in [0, 5] {
            let (img, w, h) = uneven("X12X12X12X12", quiet);
            let (text, corners) = decode(&img, w, h).expect("read by its timing");
            assert_eq!(text, "X12X12X12X12");
            assert_eq!(corners[0], [quiet as f64, quiet as f64]);
            // Turned a quarter: the same.
            let mut t = vec![0u8; w * h];
            for y in 0..h {
                for x in 0..w {
                    t[x * h + (h - 1 - y)] = img[y * w + x];
                }
            }
            assert_eq!(
                decode(&t, h, w).map(|r| r.0).as_deref(),
                Some("X12X12X12X12")
            );
        }
    }

    #[test]
    fn a_picture_that_is_no_code_reads_nothing() {
        // Stripes: solid sides and alternating ones, but no code's Reed–Solomon check passes.
        let (w, h) = (64, 64);
        let img: Vec<u8> = (0..w * h)
            .map(|i| {
                if (i % w / 4 + i / w / 4) % 2 == 0 {
                    0
                } else {
                    255
                }
            })
            .collect();
        assert!(decode(&img, w, h).is_none());
        assert!(decode(&[0u8; 100], 10, 10).is_none());
        assert!(decode(&[], 0, 0).is_none());
    }
}
