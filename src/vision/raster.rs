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
        let raw = self
            .px
            .iter()
            .map(|&v| v.round().clamp(0.0, 255.0) as u8)
            .collect();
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
    let x0 = fx.floor().max(0.0) as usize;
    let y0 = fy.floor().max(0.0) as usize;
    let x1 = (x0 + 1).min(w - 1);
    let y1 = (y0 + 1).min(h - 1);
    let ax = (fx - x0 as f64).clamp(0.0, 1.0) as f32;
    let ay = (fy - y0 as f64).clamp(0.0, 1.0) as f32;
    let top = px[y0 * w + x0] * (1.0 - ax) + px[y0 * w + x1] * ax;
    let bottom = px[y1 * w + x0] * (1.0 - ax) + px[y1 * w + x1] * ax;
    Some(top * (1.0 - ay) + bottom * ay)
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
pub fn blur(p: &Plane, kernel: &[f32]) -> Plane {
    let r = kernel.len() / 2;
    let (w, h) = (p.w, p.h);
    if w == 0 || h == 0 {
        return p.clone();
    }
    let mut tmp = Plane::new(w, h);
    for y in 0..h {
        let row = &p.px[y * w..(y + 1) * w];
        let out = &mut tmp.px[y * w..(y + 1) * w];
        for (x, o) in out.iter_mut().enumerate() {
            let mut s = 0.0;
            for (k, &kv) in kernel.iter().enumerate() {
                let xx = (x + k).saturating_sub(r).min(w - 1);
                s += row[xx] * kv;
            }
            *o = s;
        }
    }
    let mut out = Plane::new(w, h);
    for y in 0..h {
        for (k, &kv) in kernel.iter().enumerate() {
            let yy = (y + k).saturating_sub(r).min(h - 1);
            let src = &tmp.px[yy * w..(yy + 1) * w];
            let dst = &mut out.px[y * w..(y + 1) * w];
            for (d, &s) in dst.iter_mut().zip(src) {
                *d += s * kv;
            }
        }
    }
    out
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

/// A binary mask dilated by a square of half-size `r` (separable max), row-major `w × h`.
pub fn dilate(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    if r == 0 {
        return mask.to_vec();
    }
    let mut tmp = vec![false; w * h];
    for y in 0..h {
        // Distance to the last set pixel, forward and backward.
        let row = &mask[y * w..(y + 1) * w];
        let out = &mut tmp[y * w..(y + 1) * w];
        let mut last: Option<usize> = None;
        for x in 0..w {
            if row[x] {
                last = Some(x);
            }
            if last.is_some_and(|l| x - l <= r) {
                out[x] = true;
            }
        }
        let mut next: Option<usize> = None;
        for x in (0..w).rev() {
            if row[x] {
                next = Some(x);
            }
            if next.is_some_and(|n| n - x <= r) {
                out[x] = true;
            }
        }
    }
    let mut out = vec![false; w * h];
    for x in 0..w {
        let mut last: Option<usize> = None;
        for y in 0..h {
            if tmp[y * w + x] {
                last = Some(y);
            }
            if last.is_some_and(|l| y - l <= r) {
                out[y * w + x] = true;
            }
        }
        let mut next: Option<usize> = None;
        for y in (0..h).rev() {
            if tmp[y * w + x] {
                next = Some(y);
            }
            if next.is_some_and(|n| n - y <= r) {
                out[y * w + x] = true;
            }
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
        let sw = w + 1;
        let mut s = vec![0u32; sw * (h + 1)];
        for y in 0..h {
            let mut row = 0u32;
            for x in 0..w {
                row += value(y * w + x);
                s[(y + 1) * sw + x + 1] = s[y * sw + x + 1] + row;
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
