//! Small image operations on float planes: what the vision pipeline needs and nothing more
//! (Gaussian blur, Sobel gradients, bilinear sampling, box and disc dilation, integral images).
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the picture's own width and height, and every table is sized from them; `fuzz/` drives arbitrary pictures through this code (the `barcodes` and `identify` targets)"
)]

use image::GrayImage;

/// A single-channel float image, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Plane {
    /// Width in pixels.
    pub w: usize,
    /// Height in pixels.
    pub h: usize,
    /// `w * h` values, row by row.
    pub px: Vec<f32>,
}

impl Plane {
    /// A plane of `w × h` zeros.
    pub fn new(w: usize, h: usize) -> Self {
        Plane {
            w,
            h,
            px: vec![0.0; w * h],
        }
    }

    /// A grey image as floats (0–255).
    pub fn from_gray(img: &GrayImage) -> Self {
        Plane {
            w: img.width() as usize,
            h: img.height() as usize,
            px: img.as_raw().iter().map(|&v| v as f32).collect(),
        }
    }

    /// The plane as a grey image, rounded and clamped to 0–255.
    pub fn to_gray(&self) -> GrayImage {
        let raw = self.px.iter().map(|&v| round_u8(v)).collect();
        #[allow(clippy::expect_used)] // `raw` has exactly one value per pixel.
        GrayImage::from_raw(self.w as u32, self.h as u32, raw).expect("w*h values")
    }

    /// The value at (x, y).
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.px[y * self.w + x]
    }

    /// Bilinear sample at (x, y) in pixel-centre coordinates (pixel (0, 0) covers 0…1, centre
    /// 0.5); `None` outside the plane.
    #[inline]
    pub fn sample(&self, x: f64, y: f64) -> Option<f32> {
        sample(&self.px, self.w, self.h, x, y)
    }
}

/// Bilinear sample of a row-major `w × h` buffer at (x, y), pixel-centre coordinates; `None`
/// outside it.
#[inline]
pub fn sample(px: &[f32], w: usize, h: usize, x: f64, y: f64) -> Option<f32> {
    let fx = x - 0.5;
    let fy = y - 0.5;
    if fx < -0.5 || fy < -0.5 || fx > w as f64 - 0.5 || fy > h as f64 - 0.5 {
        return None;
    }
    // `fx ≥ −0.5`: the cast truncates toward zero, which is `floor(fx).max(0)` without its
    // call (through i64: fewer instructions than the unsigned conversion, the same values).
    let x0 = fx as i64 as usize;
    let y0 = fy as i64 as usize;
    let x1 = (x0 + 1).min(w - 1);
    let y1 = (y0 + 1).min(h - 1);
    let ax = (fx - x0 as f64).clamp(0.0, 1.0) as f32;
    let ay = (fy - y0 as f64).clamp(0.0, 1.0) as f32;
    let top = px[y0 * w + x0] * (1.0 - ax) + px[y0 * w + x1] * ax;
    let bottom = px[y1 * w + x0] * (1.0 - ax) + px[y1 * w + x1] * ax;
    Some(top * (1.0 - ay) + bottom * ay)
}

/// `v.round().clamp(0.0, 255.0) as u8`, exactly (rounding half away from zero), without the
/// call to `round` nor a branch: adding 2²³ to a value in 0…255 leaves it rounded to the
/// nearest integer (ties to even) in the low bits of the sum, and a tie that went down is put
/// up. Loops of it vectorise.
#[inline]
pub fn round_u8(v: f32) -> u8 {
    const MAGIC: f32 = 8_388_608.0;
    // Not a number is 0, as the plain rounding's cast makes it.
    let c = if v.is_nan() { 0.0 } else { v.clamp(0.0, 255.0) };
    let sum = c + MAGIC;
    let nearest = sum.to_bits() & 0x1ff;
    let tie_down = u32::from(c - (sum - MAGIC) == 0.5);
    (nearest + tie_down) as u8
}

/// `x.floor() as i64` without the call to `floor` (the cast truncates towards zero).
#[inline]
pub fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x { t - 1 } else { t }
}

/// A normalised 1-D Gaussian kernel of `size` taps (odd) for `sigma`.
pub fn gaussian_kernel(size: usize, sigma: f32) -> Vec<f32> {
    let r = (size / 2) as i32;
    let k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f32 = k.iter().sum();
    k.into_iter().map(|v| v / s).collect()
}

/// Separable convolution with `kernel` along both axes, borders clamped.
///
/// Each output is 0 + the first tap's product + the next tap's … in kernel order, as one pixel at
/// a time would sum it; the planes are written as they are summed (none is zeroed first).
pub fn blur(p: &Plane, kernel: &[f32]) -> Plane {
    let r = kernel.len() / 2;
    let (w, h) = (p.w, p.h);
    let Some((&first, rest)) = kernel.split_first() else {
        return Plane::new(w, h);
    };
    if w == 0 || h == 0 {
        return p.clone();
    }
    // A border pixel's sum, its taps clamped to the row.
    let clamped = |row: &[f32], x: usize| {
        let mut s = 0.0;
        for (k, &kv) in kernel.iter().enumerate() {
            let xx = (x + k).saturating_sub(r).min(w - 1);
            s += row[xx] * kv;
        }
        s
    };
    let mut tmp = Vec::with_capacity(w * h);
    for row in p.px.chunks_exact(w).take(h) {
        // Where the kernel lies wholly inside the row, tap by tap over the whole span (the same
        // sums in the same order as one pixel at a time, and vectorised); the borders clamped.
        if w <= 2 * r {
            tmp.extend((0..w).map(|x| clamped(row, x)));
            continue;
        }
        tmp.extend((0..r).map(|x| clamped(row, x)));
        let start = tmp.len();
        let n = w - 2 * r;
        tmp.extend(row[..n].iter().map(|&v| 0.0 + v * first));
        for (k, &kv) in rest.iter().enumerate() {
            let src = &row[k + 1..k + 1 + n];
            for (o, &v) in tmp[start..].iter_mut().zip(src) {
                *o += v * kv;
            }
        }
        tmp.extend((w - r..w).map(|x| clamped(row, x)));
    }
    let mut px = Vec::with_capacity(w * h);
    for y in 0..h {
        let tap = |k: usize| {
            let yy = (y + k).saturating_sub(r).min(h - 1);
            &tmp[yy * w..(yy + 1) * w]
        };
        let start = px.len();
        px.extend(tap(0).iter().map(|&s| 0.0 + s * first));
        for (k, &kv) in rest.iter().enumerate() {
            for (d, &s) in px[start..].iter_mut().zip(tap(k + 1)) {
                *d += s * kv;
            }
        }
    }
    Plane { w, h, px }
}

/// The seed's 7×7 Gaussian blur (σ = 1.5), applied before edge orientation histograms.
pub fn blur7(p: &Plane) -> Plane {
    blur(p, &gaussian_kernel(7, 1.5))
}

/// Sobel gradients (gx, gy) at an interior pixel.
#[inline]
pub fn sobel(p: &Plane, x: usize, y: usize) -> (f32, f32) {
    let w = p.w;
    let i = y * w + x;
    let a = &p.px;
    let gx = (a[i - w + 1] + 2.0 * a[i + 1] + a[i + w + 1])
        - (a[i - w - 1] + 2.0 * a[i - 1] + a[i + w - 1]);
    let gy = (a[i + w - 1] + 2.0 * a[i + w] + a[i + w + 1])
        - (a[i - w - 1] + 2.0 * a[i - w] + a[i - w + 1]);
    (gx, gy)
}

/// A binary mask dilated by a square of half-size `r` (separable max), row-major `w × h`:
/// along the rows each run of set pixels grown by `r` on both sides, then running counts of
/// the set pixels in each column's window, a whole row at a time (so the second pass walks
/// memory in order too), and only over the box the set pixels span, grown by `r` (all else
/// stays clear).
pub fn dilate(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    if r == 0 || w == 0 || h == 0 || mask.len() < w * h {
        return mask.to_vec();
    }
    let mut out = vec![false; w * h];
    // The box of the set pixels.
    let (mut bx0, mut by0, mut bx1, mut by1) = (w, h, 0, 0);
    for (y, row) in mask.chunks_exact(w).enumerate().take(h) {
        if let Some(first) = row.iter().position(|&b| b) {
            let last = row.iter().rposition(|&b| b).unwrap_or(first);
            (bx0, bx1) = (bx0.min(first), bx1.max(last + 1));
            (by0, by1) = (by0.min(y), y + 1);
        }
    }
    if bx1 <= bx0 {
        return out;
    }
    let (x0, y0, x1, y1) = (
        bx0.saturating_sub(r),
        by0.saturating_sub(r),
        (bx1 + r).min(w),
        (by1 + r).min(h),
    );
    let (ww, wh) = (x1 - x0, y1 - y0);
    // Along the rows: each run of set pixels marks itself grown by r on both sides.
    let mut tmp = vec![0u8; ww * wh];
    for (y, out_row) in (y0..y1).zip(tmp.chunks_exact_mut(ww)) {
        let row = &mask[y * w + x0..y * w + x1];
        let mut x = 0;
        while let Some(a) = row[x..].iter().position(|&b| b).map(|a| x + a) {
            let b = row[a..].iter().position(|&b| !b).map_or(ww, |b| a + b);
            out_row[a.saturating_sub(r)..(b + r).min(ww)].fill(1);
            x = b;
        }
    }
    // The set pixels of each column in rows y − r ..= y + r.
    let mut count = vec![0u32; ww];
    let add = |count: &mut [u32], row: &[u8]| {
        for (c, &b) in count.iter_mut().zip(row) {
            *c += u32::from(b);
        }
    };
    for row in tmp.chunks_exact(ww).take(r) {
        add(&mut count, row);
    }
    for y in 0..wh {
        if let Some(row) = tmp.get((y + r) * ww..(y + r + 1) * ww) {
            add(&mut count, row);
        }
        if y > r {
            let row = &tmp[(y - r - 1) * ww..(y - r) * ww];
            for (c, &b) in count.iter_mut().zip(row) {
                *c -= u32::from(b);
            }
        }
        let dst = (y0 + y) * w + x0;
        for (o, &c) in out[dst..dst + ww].iter_mut().zip(&count) {
            *o = c > 0;
        }
    }
    out
}

/// The pixels `x0..x1 × y0..y1` a set of points spans, clamped to a `w × h` image (empty, with
/// `x1 == x0` or `y1 == y0`, when the points lie outside it).
pub fn pixel_box(pts: &[[f64; 2]], w: usize, h: usize) -> (usize, usize, usize, usize) {
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in pts {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let clamp = |v: f64, n: usize| {
        if v.is_nan() {
            0
        } else {
            v.clamp(0.0, n as f64) as usize
        }
    };
    let (x0, y0) = (clamp(lo[0].floor(), w), clamp(lo[1].floor(), h));
    let (x1, y1) = (clamp(hi[0].ceil(), w), clamp(hi[1].ceil(), h));
    (x0, y0, x1.max(x0), y1.max(y0))
}

/// A summed-area table: `sum(x0, y0, x1, y1)` counts a rectangle in O(1).
#[derive(Debug, Clone)]
pub struct Integral {
    w: usize,
    h: usize,
    s: Vec<u32>,
}

impl Integral {
    /// The table of a `w × h` row-major buffer of counts.
    pub fn new(w: usize, h: usize, value: impl Fn(usize) -> u32) -> Self {
        Integral::of(w, h, |x, y| value(y * w + x))
    }

    /// The table of the counts `value(x, y)` over `w × h` (no index to split back into x and y:
    /// a division a pixel saved).
    pub fn of(w: usize, h: usize, value: impl Fn(usize, usize) -> u32) -> Self {
        let sw = w + 1;
        let mut s = vec![0u32; sw * (h + 1)];
        for y in 0..h {
            let mut row = 0u32;
            let (above, here) = s.split_at_mut((y + 1) * sw);
            let above = &above[y * sw..];
            for x in 0..w {
                row += value(x, y);
                here[x + 1] = above[x + 1] + row;
            }
        }
        Integral { w, h, s }
    }

    /// The table of the counts over `w × h` that `fill(y, row)` writes a row at a time.
    pub fn of_rows(w: usize, h: usize, mut fill: impl FnMut(usize, &mut [u32])) -> Self {
        let sw = w + 1;
        let mut s = vec![0u32; sw * (h + 1)];
        let mut values = vec![0u32; w];
        for y in 0..h {
            fill(y, &mut values);
            let (above, here) = s.split_at_mut((y + 1) * sw);
            let mut row = 0u32;
            for ((o, &a), &v) in here[1..sw]
                .iter_mut()
                .zip(&above[y * sw + 1..])
                .zip(&values)
            {
                row += v;
                *o = a + row;
            }
        }
        Integral { w, h, s }
    }

    /// The sum over the pixels `x0..x1 × y0..y1` (clamped to the image).
    pub fn sum(&self, x0: i64, y0: i64, x1: i64, y1: i64) -> u32 {
        let cx = |v: i64| v.clamp(0, self.w as i64) as usize;
        let cy = |v: i64| v.clamp(0, self.h as i64) as usize;
        let (x0, x1, y0, y1) = (cx(x0), cx(x1), cy(y0), cy(y1));
        if x1 <= x0 || y1 <= y0 {
            return 0;
        }
        let sw = self.w + 1;
        self.s[y1 * sw + x1] + self.s[y0 * sw + x0] - self.s[y0 * sw + x1] - self.s[y1 * sw + x0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `round_u8` is the plain rounding at every value near a half or a whole grey level, and
    /// at random values, negative, past 255 and not a number.
    #[test]
    fn round_u8_is_round_then_clamp() {
        let plain = |v: f32| v.round().clamp(0.0, 255.0) as u8;
        let mut vals = vec![
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            1e30,
            -1e30,
        ];
        for k in -8..(300 * 8) {
            let x = k as f32 / 8.0;
            let (up, down) = (
                f32::from_bits(x.to_bits().wrapping_add(1)),
                f32::from_bits(x.to_bits().wrapping_sub(1)),
            );
            vals.extend([x, up, down]);
        }
        let mut rng = crate::rng::Rng::new(4);
        vals.extend((0..100_000).map(|_| (rng.uniform() * 400.0 - 50.0) as f32));
        for v in vals {
            assert_eq!(round_u8(v), plain(v), "{v} ({:#x})", v.to_bits());
        }
    }

    #[test]
    fn the_fast_roundings_are_the_library_s() {
        let mut rng = crate::rng::Rng::new(3);
        let mut vals: Vec<f32> = (0..100_000)
            .map(|_| (rng.uniform() * 300.0 - 20.0) as f32)
            .collect();
        vals.extend([
            0.5,
            1.5,
            254.5,
            255.5,
            -0.5,
            0.49999997,
            f32::NAN,
            1e9,
            -1e9,
        ]);
        vals.extend((0..600).map(|i| i as f32 / 2.0 - 10.0));
        for v in vals {
            assert_eq!(round_u8(v), v.round().clamp(0.0, 255.0) as u8, "{v}");
            let x = f64::from(v) * 1.37;
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
        }
    }

    #[test]
    fn integral_counts_rectangles() {
        let w = 7;
        let h = 5;
        let ii = Integral::new(w, h, |i| (i % 3 == 0) as u32);
        for (x0, y0, x1, y1) in [(0, 0, 7, 5), (1, 2, 4, 5), (3, 3, 3, 4), (-2, -2, 2, 2)] {
            let mut n = 0;
            for y in y0.max(0)..y1.min(h as i64) {
                for x in x0.max(0)..x1.min(w as i64) {
                    n += (y as usize * w + x as usize).is_multiple_of(3) as u32;
                }
            }
            assert_eq!(ii.sum(x0, y0, x1, y1), n, "{x0},{y0}..{x1},{y1}");
        }
    }

    #[test]
    fn dilation_grows_a_point_to_a_square() {
        let (w, h) = (9, 9);
        let mut m = vec![false; w * h];
        m[4 * w + 4] = true;
        let d = dilate(&m, w, h, 2);
        let n = d.iter().filter(|&&b| b).count();
        assert_eq!(n, 25);
        assert!(d[2 * w + 2] && d[6 * w + 6] && !d[w + 4]);
    }

    #[test]
    fn dilation_and_blur_equal_their_plain_definitions() {
        let mut rng = crate::rng::Rng::new(7);
        for (w, h, r, p) in [
            (1, 1, 1, 0.05),
            (5, 3, 4, 0.05),
            (17, 9, 2, 0.05),
            (40, 31, 6, 0.05),
            (3, 50, 1, 0.05),
            (40, 31, 3, 0.5),
            (64, 20, 2, 0.9),
        ] {
            let m: Vec<bool> = (0..w * h).map(|_| rng.uniform() < p).collect();
            let d = dilate(&m, w, h, r);
            for y in 0..h {
                for x in 0..w {
                    let any = (y.saturating_sub(r)..(y + r + 1).min(h)).any(|yy| {
                        (x.saturating_sub(r)..(x + r + 1).min(w)).any(|xx| m[yy * w + xx])
                    });
                    assert_eq!(d[y * w + x], any, "{w}×{h} r {r} at ({x}, {y})");
                }
            }
            let p = Plane {
                w,
                h,
                px: (0..w * h).map(|_| (rng.uniform() * 255.0) as f32).collect(),
            };
            let k = gaussian_kernel(2 * r + 1, 1.3);
            let b = blur(&p, &k);
            // The horizontal pass alone, one pixel at a time, then the same vertical pass.
            let mut tmp = Plane::new(w, h);
            for y in 0..h {
                for x in 0..w {
                    let mut s = 0.0;
                    for (j, &kv) in k.iter().enumerate() {
                        s += p.px[y * w + (x + j).saturating_sub(r).min(w - 1)] * kv;
                    }
                    tmp.px[y * w + x] = s;
                }
            }
            let mut want = Plane::new(w, h);
            for y in 0..h {
                for (j, &kv) in k.iter().enumerate() {
                    let yy = (y + j).saturating_sub(r).min(h - 1);
                    for x in 0..w {
                        want.px[y * w + x] += tmp.px[yy * w + x] * kv;
                    }
                }
            }
            assert_eq!(b.px, want.px, "{w}×{h} r {r}");
        }
    }

    #[test]
    fn blur_keeps_a_constant_and_the_mean() {
        let mut p = Plane::new(20, 10);
        p.px.iter_mut().for_each(|v| *v = 100.0);
        let b = blur7(&p);
        assert!(b.px.iter().all(|v| (v - 100.0).abs() < 1e-3));
        let k = gaussian_kernel(7, 1.5);
        assert!((k.iter().sum::<f32>() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn bilinear_sample_interpolates_between_centres() {
        let p = Plane {
            w: 2,
            h: 1,
            px: vec![0.0, 10.0],
        };
        assert_eq!(p.sample(0.5, 0.5), Some(0.0));
        assert_eq!(p.sample(1.0, 0.5), Some(5.0));
        assert_eq!(p.sample(1.5, 0.5), Some(10.0));
        assert_eq!(p.sample(3.0, 0.5), None);
    }
}
