//! Where a close-up view truly lies in a wide picture: the gripper camera's picture registered
//! on the tray camera's, so that a pick learns how far the arm is out of calibration before it
//! descends (a hand–eye check). Knows nothing of robots: the caller says, for each sample of the
//! close-up, which pixel of the wide picture it would show if nothing were wrong, and how a shift
//! (in the caller's own frame and unit) moves that pixel.
//!
//! The search is normalised cross-correlation (a lamp's gain or offset does not matter), first
//! over the whole reach on both pictures box-blurred to the coarse step, then around the best
//! coarse shift at a fifth of the step on the sharp pictures.

use image::GrayImage;

/// One sample of the close-up.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// Its grey level, sharp.
    pub grey: f32,
    /// Its grey level, box-blurred to about the coarse step.
    pub blurred: f32,
    /// The wide picture's pixel it shows when the shift is zero.
    pub at: [f64; 2],
}

/// The shift found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Found {
    /// The shift, in the caller's frame: the close-up shows the wide picture at `at + J·shift`.
    pub shift: [f64; 2],
    /// Normalised cross-correlation at the shift, −1 to 1.
    pub score: f64,
    /// The best score at least `reach / 4` away from `shift`: a repeating pattern or a blank view
    /// scores nearly as well there.
    pub runner_up: f64,
}

/// A grey picture as floats, blurred or not.
struct Floats {
    w: usize,
    h: usize,
    px: Vec<f32>,
}

impl Floats {
    fn of(img: &GrayImage) -> Floats {
        Floats {
            w: img.width() as usize,
            h: img.height() as usize,
            px: img.as_raw().iter().map(|&g| f32::from(g)).collect(),
        }
    }

    /// The mean of each (2r+1)² box, clamped at the borders.
    fn box_blur(&self, r: usize) -> Floats {
        let (w, h) = (self.w, self.h);
        let mut sums = vec![0f64; (w + 1) * (h + 1)];
        for y in 0..h {
            let mut row = 0f64;
            for x in 0..w {
                row += f64::from(self.px.get(y * w + x).copied().unwrap_or(0.0));
                let above = sums.get(y * (w + 1) + x + 1).copied().unwrap_or(0.0);
                if let Some(s) = sums.get_mut((y + 1) * (w + 1) + x + 1) {
                    *s = above + row;
                }
            }
        }
        let at = |x: usize, y: usize| sums.get(y * (w + 1) + x).copied().unwrap_or(0.0);
        let mut px = Vec::with_capacity(w * h);
        for y in 0..h {
            let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
            for x in 0..w {
                let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
                let n = ((x1 - x0) * (y1 - y0)).max(1) as f64;
                let s = at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0);
                px.push((s / n) as f32);
            }
        }
        Floats { w, h, px }
    }

    fn sample(&self, x: f64, y: f64) -> Option<f32> {
        super::raster::sample(&self.px, self.w, self.h, x, y)
    }
}

/// The close-up's samples: every `stride`-th pixel of `view` with `at(u, v)`, the wide pixel
/// it shows at zero shift (`None` drops the sample). `blur_px` is the coarse step in the
/// close-up's pixels.
pub fn samples(
    view: &GrayImage,
    stride: usize,
    blur_px: usize,
    at: impl Fn([f64; 2]) -> Option<[f64; 2]>,
) -> Vec<Sample> {
    let sharp = Floats::of(view);
    let blurred = sharp.box_blur(blur_px / 2);
    let mut out = Vec::new();
    for v in (stride / 2..sharp.h).step_by(stride.max(1)) {
        for u in (stride / 2..sharp.w).step_by(stride.max(1)) {
            let i = v * sharp.w + u;
            let (Some(&g), Some(&b)) = (sharp.px.get(i), blurred.px.get(i)) else {
                continue;
            };
            if let Some(p) = at([u as f64 + 0.5, v as f64 + 0.5]) {
                out.push(Sample {
                    grey: g,
                    blurred: b,
                    at: p,
                });
            }
        }
    }
    out
}

/// The shift within `reach` (a square, in the caller's unit) that best explains `samples` in
/// `wide`, where `jac` is how a unit shift moves a wide pixel (`[[du/dx, du/dy], [dv/dx, dv/dy]]`).
/// `None` when too few samples fall inside the wide picture or the view is blank.
pub fn register(
    wide: &GrayImage,
    samples: &[Sample],
    jac: [[f64; 2]; 2],
    reach: f64,
) -> Option<Found> {
    const COARSE: i32 = 12;
    const FINE: i32 = 5;
    if samples.len() < 64 || reach.is_nan() || reach <= 0.0 {
        return None;
    }
    let step = reach / f64::from(COARSE);
    // The wide picture's pixels per coarse step, for the blur.
    let px_per_step = (jac[0][0].hypot(jac[1][0]) * step).max(1.0);
    // Only the window the search can reach.
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for s in samples {
        lo = [lo[0].min(s.at[0]), lo[1].min(s.at[1])];
        hi = [hi[0].max(s.at[0]), hi[1].max(s.at[1])];
    }
    let margin = (jac[0][0].abs() + jac[0][1].abs() + jac[1][0].abs() + jac[1][1].abs()) * reach
        + px_per_step
        + 2.0;
    let x0 = (lo[0] - margin).floor().max(0.0) as u32;
    let y0 = (lo[1] - margin).floor().max(0.0) as u32;
    let x1 = ((hi[0] + margin).ceil().max(0.0) as u32).min(wide.width());
    let y1 = ((hi[1] + margin).ceil().max(0.0) as u32).min(wide.height());
    if x1 <= x0 + 2 || y1 <= y0 + 2 {
        return None;
    }
    let crop = image::imageops::crop_imm(wide, x0, y0, x1 - x0, y1 - y0).to_image();
    let sharp = Floats::of(&crop);
    let blurred = sharp.box_blur((px_per_step / 2.0).round() as usize);
    let origin = [f64::from(x0), f64::from(y0)];
    let score = |d: [f64; 2], pic: &Floats, coarse: bool| -> Option<f64> {
        let du = jac[0][0] * d[0] + jac[0][1] * d[1] - origin[0];
        let dv = jac[1][0] * d[0] + jac[1][1] * d[1] - origin[1];
        let (mut n, mut sa, mut sb, mut saa, mut sbb, mut sab) =
            (0f64, 0f64, 0f64, 0f64, 0f64, 0f64);
        let every = if coarse { 3 } else { 1 };
        for s in samples.iter().step_by(every) {
            let Some(b) = pic.sample(s.at[0] + du - 0.5, s.at[1] + dv - 0.5) else {
                continue;
            };
            let a = f64::from(if coarse { s.blurred } else { s.grey });
            let b = f64::from(b);
            n += 1.0;
            sa += a;
            sb += b;
            saa += a * a;
            sbb += b * b;
            sab += a * b;
        }
        if n < 32.0 {
            return None;
        }
        let va = saa - sa * sa / n;
        let vb = sbb - sb * sb / n;
        if va < n || vb < n {
            return None; // a blank view or a blank patch: nothing to register on
        }
        Some((sab - sa * sb / n) / (va * vb).sqrt())
    };
    let mut coarse = Vec::new();
    for j in -COARSE..=COARSE {
        for i in -COARSE..=COARSE {
            let d = [f64::from(i) * step, f64::from(j) * step];
            if let Some(s) = score(d, &blurred, true) {
                coarse.push((d, s));
            }
        }
    }
    let &(best, _) = coarse.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
    let runner_up = coarse
        .iter()
        .filter(|(d, _)| (d[0] - best[0]).hypot(d[1] - best[1]) >= reach / 4.0)
        .map(|&(_, s)| s)
        .fold(-1.0, f64::max);
    let fine = step / f64::from(FINE);
    let mut found: Option<Found> = None;
    // A step and a half either way: the coarse best may sit a step off on a blurred edge.
    let span = FINE + FINE / 2;
    for j in -span..=span {
        for i in -span..=span {
            let d = [best[0] + f64::from(i) * fine, best[1] + f64::from(j) * fine];
            if let Some(s) = score(d, &sharp, false)
                && found.is_none_or(|f| s > f.score)
            {
                found = Some(Found {
                    shift: d,
                    score: s,
                    runner_up,
                });
            }
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tray: thin bright bars (instruments) of every heading on a dark ground.
    fn wide() -> GrayImage {
        let mut rng = crate::rng::Rng::new(5);
        let bars: Vec<[f64; 5]> = (0..40)
            .map(|_| {
                [
                    rng.uniform() * 400.0,
                    rng.uniform() * 300.0,
                    rng.uniform() * std::f64::consts::PI,
                    20.0 + rng.uniform() * 60.0,
                    2.0 + rng.uniform() * 6.0,
                ]
            })
            .collect();
        GrayImage::from_fn(400, 300, |x, y| {
            let (fx, fy) = (f64::from(x), f64::from(y));
            let on = bars.iter().any(|&[bx, by, a, len, wid]| {
                let (dx, dy) = (fx - bx, fy - by);
                let along = dx * a.cos() + dy * a.sin();
                let across = -dx * a.sin() + dy * a.cos();
                along.abs() < len && across.abs() < wid
            });
            image::Luma([if on { 190 } else { 35 }])
        })
    }

    /// The close-up: the wide picture around (200, 150) seen at 1.1× and shifted by `shift`
    /// wide pixels, with a lamp twice as bright.
    fn view(wide: &GrayImage, shift: [f64; 2]) -> GrayImage {
        let f = Floats::of(wide);
        GrayImage::from_fn(160, 120, |u, v| {
            let x = 200.0 + (f64::from(u) + 0.5 - 80.0) / 1.1 + shift[0];
            let y = 150.0 + (f64::from(v) + 0.5 - 60.0) / 1.1 + shift[1];
            let g = f.sample(x - 0.5, y - 0.5).unwrap_or(0.0);
            image::Luma([(g * 1.3 + 10.0).clamp(0.0, 255.0) as u8])
        })
    }

    fn at(p: [f64; 2]) -> Option<[f64; 2]> {
        Some([200.0 + (p[0] - 80.0) / 1.1, 150.0 + (p[1] - 60.0) / 1.1])
    }

    #[test]
    fn a_shifted_view_is_found_where_it_lies() {
        let w = wide();
        for shift in [[0.0, 0.0], [13.4, -7.2], [-24.0, 19.5], [5.0, 28.0]] {
            let s = samples(&view(&w, shift), 3, 4, at);
            // Shifts in wide pixels: J is the identity.
            let f = register(&w, &s, [[1.0, 0.0], [0.0, 1.0]], 36.0).unwrap();
            assert!(
                (f.shift[0] - shift[0]).abs() < 0.8 && (f.shift[1] - shift[1]).abs() < 0.8,
                "{shift:?}: found {f:?}"
            );
            assert!(f.score > 0.9, "{f:?}");
        }
    }

    #[test]
    fn a_blank_view_finds_nothing() {
        let w = wide();
        let blank = GrayImage::from_pixel(160, 120, image::Luma([90]));
        assert_eq!(
            register(
                &w,
                &samples(&blank, 3, 4, at),
                [[1.0, 0.0], [0.0, 1.0]],
                36.0
            ),
            None
        );
    }
}
