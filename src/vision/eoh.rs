//! Masked edge orientation histograms (the seed's *meoh*): inside a mask, the Sobel gradient
//! orientations (unsigned, 9 bins, magnitude-weighted, split linearly between neighbouring
//! bins) of 2 × 2 overlapping blocks of the mask's bounding box — 36 values, L2-normalised, so
//! contrast does not matter, only where edges run and which way.
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the picture's own width and height, and every table is sized from them; `fuzz/` drives arbitrary pictures through this code (the `barcodes` and `identify` targets)"
)]

use super::raster::{self, Plane};

/// Orientation bins per block.
pub const BINS: usize = 9;
/// Length of a descriptor: 2 × 2 blocks × 9 bins.
pub const LEN: usize = 4 * BINS;

/// The masked EOH of an (already blurred) plane; `mask` is row-major like the plane.
pub fn meoh(p: &Plane, mask: &[bool]) -> [f64; LEN] {
    let mut d = [0.0f64; LEN];
    let (w, h) = (p.w, p.h);
    if w < 3 || h < 3 {
        return d;
    }
    // The mask's bounding box, split in thirds: block (i, j) covers thirds i..i+2, j..j+2.
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            if mask[y * w + x] {
                x0 = x0.min(x);
                y0 = y0.min(y);
                x1 = x1.max(x + 1);
                y1 = y1.max(y + 1);
            }
        }
    }
    if x1 <= x0 || y1 <= y0 {
        return d;
    }
    let third_w = ((x1 - x0) as f64 / 3.0).max(1e-9);
    let third_h = ((y1 - y0) as f64 / 3.0).max(1e-9);
    for y in y0..y1 {
        for x in x0..x1 {
            if !mask[y * w + x] {
                continue;
            }
            let (gx, gy) = raster::sobel(p, x, y);
            let mag = (gx * gx + gy * gy).sqrt() as f64;
            if mag < 1e-6 {
                continue;
            }
            let theta = (gy as f64)
                .atan2(gx as f64)
                .rem_euclid(std::f64::consts::PI);
            let pos = theta / std::f64::consts::PI * BINS as f64 - 0.5;
            let lo = pos.floor();
            let frac = pos - lo;
            let b0 = (lo as i64).rem_euclid(BINS as i64) as usize;
            let b1 = (b0 + 1) % BINS;
            let tx = (((x - x0) as f64 / third_w) as usize).min(2);
            let ty = (((y - y0) as f64 / third_h) as usize).min(2);
            for by in 0..2 {
                if ty < by || ty > by + 1 {
                    continue;
                }
                for bx in 0..2 {
                    if tx < bx || tx > bx + 1 {
                        continue;
                    }
                    let base = (by * 2 + bx) * BINS;
                    d[base + b0] += mag * (1.0 - frac);
                    d[base + b1] += mag * frac;
                }
            }
        }
    }
    let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm > 0.0 {
        d.iter_mut().for_each(|v| *v /= norm);
    }
    d
}

/// Euclidean distance between two descriptors.
pub fn distance(a: &[f64; LEN], b: &[f64; LEN]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stripes(w: usize, h: usize, vertical: bool, contrast: f32) -> Plane {
        let mut p = Plane::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let on = if vertical {
                    (x / 6) % 2 == 0
                } else {
                    (y / 6) % 2 == 0
                };
                p.px[y * w + x] = if on { 100.0 + contrast } else { 100.0 };
            }
        }
        raster::blur7(&p)
    }

    #[test]
    fn orientation_not_contrast_decides() {
        let mask = vec![true; 40 * 40];
        let v1 = meoh(&stripes(40, 40, true, 80.0), &mask);
        let v2 = meoh(&stripes(40, 40, true, 20.0), &mask);
        let hz = meoh(&stripes(40, 40, false, 80.0), &mask);
        assert!(distance(&v1, &v2) < 1e-6, "contrast changed the descriptor");
        assert!(distance(&v1, &hz) > 1.0, "orientation did not");
        assert!((v1.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn empty_mask_gives_zeros() {
        let m = vec![false; 100];
        assert!(meoh(&Plane::new(10, 10), &m).iter().all(|&v| v == 0.0));
    }
}
