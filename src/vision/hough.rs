//! Circles by Ballard's Hough transform for analytic curves, with gradient direction (the
//! seed's section V).
//!
//! A circle `(x − a)² + (y − b)² = r²` has three parameters; the edge's gradient direction φ
//! says the centre lies along the gradient line, so each edge pixel votes along one line (one
//! free parameter, r) instead of a cone. The accumulator is smoothed with a point spread function
//! h (`A_s = A * h`), which is what allowing for φ ± Δφ and r ± Δr(r) amounts to, and its local
//! maxima are circles.
//!
//! The (a, b, r) accumulator is taken in two steps so it never has to exist whole: the votes
//! for (a, b) summed over r, smoothed by a Gaussian h, give the centres; at each centre the edge
//! pixels whose gradient points at it vote for r, smoothed by a Gaussian of width Δr(r)
//! growing with r (uncertainty counted on a percentage basis), and the peak is its radius. A
//! circle's score is the fraction of its circumference found as edge.
//!
//! Pixel coordinates: pixel (0, 0) covers 0…1, its centre is (0.5, 0.5), as in the rest of
//! `vision`.

use image::GrayImage;

/// How to look.
#[derive(Debug, Clone, PartialEq)]
pub struct CircleOptions {
    /// Smallest radius, pixels.
    pub min_r: f64,
    /// Largest radius, pixels.
    pub max_r: f64,
    /// Gradient strength (Sobel of the blurred picture, |gx| + |gy|, grey levels × 8) below which
    /// a pixel is not an edge.
    pub edge_threshold: f32,
    /// Smallest fraction of the circumference that must be edge for a circle.
    pub min_score: f64,
    /// How far the gradient may point off the centre, radians (Δφ).
    pub angle_tolerance: f64,
    /// Two centres nearer than this are one circle (the stronger is kept), pixels.
    pub min_distance: f64,
    /// Look for ellipses too (tilted circles).
    pub ellipses: bool,
}

impl Default for CircleOptions {
    fn default() -> Self {
        CircleOptions {
            min_r: 8.0,
            max_r: 80.0,
            edge_threshold: 60.0,
            min_score: 0.5,
            angle_tolerance: 0.2,
            min_distance: 6.0,
            ellipses: false,
        }
    }
}

/// A circle found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Circle {
    /// Centre, pixels.
    pub x: f64,
    /// Centre, pixels.
    pub y: f64,
    /// Radius, pixels (the strongest boundary at this centre).
    pub r: f64,
    /// A second, concentric boundary (a ring's other edge), if there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inner_r: Option<f64>,
    /// Fraction of the circumference found as edge (0–1).
    pub score: f64,
    /// For an ellipse: semi-axes (a ≥ b) and the major axis's angle (radians, x right, y
    /// down); `r` is then their geometric mean.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ellipse: Option<[f64; 3]>,
}

/// Edge pixels: position and unit gradient.
struct Edges {
    w: usize,
    h: usize,
    /// Pixel index of each edge pixel, in row order.
    at: Vec<u32>,
    /// Unit gradient (x, y) of each.
    dir: Vec<(f32, f32)>,
    /// First edge of each row (`h + 1` entries).
    row_start: Vec<u32>,
}

/// `f(y0, y1)` for the bands of rows of a `w` × `h` picture, one a thread (the first on the
/// calling one), up to [`threads`] of them; one band when the picture is small (a gripper
/// camera's, a window around one circle: spawning would cost more than the work). The results
/// in band order.
fn by_bands<T: Send>(w: usize, h: usize, f: impl Fn(usize, usize) -> T + Sync) -> Vec<T> {
    let n = if w * h < 1 << 17 { 1 } else { threads() };
    let band = h.div_ceil(n).max(1);
    let bands = h.div_ceil(band);
    if bands <= 1 {
        return vec![f(0, h)];
    }
    std::thread::scope(|s| {
        let f = &f;
        let handles: Vec<_> = (1..bands)
            .map(|k| s.spawn(move || f(k * band, ((k + 1) * band).min(h))))
            .collect();
        let mut out = vec![f(0, band)];
        out.extend(
            handles
                .into_iter()
                .map(|t| t.join().unwrap_or_else(|p| std::panic::resume_unwind(p))),
        );
        out
    })
}

/// `f` of each item, in order; on up to [`threads`] threads (items dealt round-robin) when
/// `parallel` and there are enough of them to be worth a spawn.
fn par_map<T: Sync, R: Send>(items: &[T], parallel: bool, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let parts = if parallel && items.len() >= 8 {
        threads()
    } else {
        1
    };
    if parts <= 1 {
        return items.iter().map(&f).collect();
    }
    let mut out: Vec<Option<R>> = std::thread::scope(|s| {
        let f = &f;
        let work = move |part: usize| -> Vec<(usize, R)> {
            (part..items.len())
                .step_by(parts)
                .map(|i| (i, f(&items[i])))
                .collect()
        };
        let handles: Vec<_> = (1..parts).map(|k| s.spawn(move || work(k))).collect();
        let mut all = work(0);
        for t in handles {
            all.extend(t.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
        }
        let mut out: Vec<Option<R>> = (0..items.len()).map(|_| None).collect();
        for (i, r) in all {
            out[i] = Some(r);
        }
        out
    });
    out.iter_mut().filter_map(Option::take).collect()
}

/// The threads the pixel passes use.
fn threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(4))
}

/// `[1 4 6 4 1]` along a row: `out[x] = Σ taps · src[x + k − 2]`, the border replicated. The
/// values are at most 4095 (grey levels, or votes capped at [`VOTE_MAX`]), so 16 × that fits
/// `u16` and every step runs in eight lanes.
#[inline]
fn binomial_row<S: Copy + Into<u16>>(src: &[S], out: &mut [u16]) {
    let w = src.len();
    let v = |i: isize| src[i.clamp(0, w as isize - 1) as usize].into();
    let tap = |x: usize| {
        let x = x as isize;
        v(x - 2) + 4 * v(x - 1) + 6 * v(x) + 4 * v(x + 1) + v(x + 2)
    };
    if w < 5 {
        for (x, o) in out.iter_mut().enumerate() {
            *o = tap(x);
        }
        return;
    }
    // The inner part as five shifted slices: no bounds checks, vectorised.
    let (a, b, c, d, e) = (
        &src[..w - 4],
        &src[1..w - 3],
        &src[2..w - 2],
        &src[3..w - 1],
        &src[4..],
    );
    let o = &mut out[2..w - 2];
    for x in 0..w - 4 {
        o[x] = a[x].into() + 4 * b[x].into() + 6 * c[x].into() + 4 * d[x].into() + e[x].into();
    }
    for x in [0, 1, w - 2, w - 1] {
        out[x] = tap(x);
    }
}

/// Edge pixels of rows `y0..y1` (one band, one thread), worked in strips of [`STRIP`] rows so
/// the intermediate rows stay in cache: blur (binomial 5 taps, both ways), Sobel, thin to local
/// maxima across the edge, threshold `t` (|gx| + |gy| of the blurred grey's Sobel, × 16).
/// Returns the band's edges and the index of each row's first.
fn edge_band(
    img: &GrayImage,
    t: u16,
    y0: usize,
    y1: usize,
) -> (Vec<u32>, Vec<(f32, f32)>, Vec<u32>) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let src = img.as_raw();
    let mut at = Vec::new();
    let mut dir = Vec::new();
    let mut starts = Vec::with_capacity(y1 - y0);
    // Row buffers for a strip: the row pass (rows s0 − 4 … s1 + 4), the column pass
    // (s0 − 2 … s1 + 2), the Sobel (s0 − 1 … s1 + 1).
    let mut hb = vec![0u16; (STRIP + 8) * w];
    let mut bl = vec![0u16; (STRIP + 4) * w];
    let mut mag = vec![0u16; (STRIP + 2) * w];
    let clamp = |y: isize| y.clamp(0, h as isize - 1) as usize;
    let mut s0 = y0;
    while s0 < y1 {
        let s1 = (s0 + STRIP).min(y1);
        let rows = s1 - s0;
        // Grey × 16 after the row pass; row k of `hb` is picture row clamp(s0 − 4 + k).
        for k in 0..rows + 8 {
            let y = clamp(s0 as isize - 4 + k as isize);
            binomial_row(&src[y * w..(y + 1) * w], &mut hb[k * w..(k + 1) * w]);
        }
        // × 16 still after the column pass (which divides by 16); row k of `bl` is picture
        // row s0 − 2 + k, its taps rows k … k + 4 of `hb` (the border replicated by the clamp).
        for k in 0..rows + 4 {
            let taps = |j: usize| &hb[(k + j) * w..(k + j + 1) * w];
            binomial_column5(
                [taps(0), taps(1), taps(2), taps(3), taps(4)],
                &mut bl[k * w..(k + 1) * w],
            );
        }
        // Sobel: row k of `mag` is picture row s0 − 1 + k (0 at the picture's border rows),
        // its rows k … k + 2 of `bl`.
        for k in 0..rows + 2 {
            let y = s0 as isize - 1 + k as isize;
            let om = &mut mag[k * w..(k + 1) * w];
            if y < 1 || y as usize + 1 >= h || w < 3 {
                om.fill(0);
                continue;
            }
            sobel_row(
                &bl[k * w..(k + 1) * w],
                &bl[(k + 1) * w..(k + 2) * w],
                &bl[(k + 2) * w..(k + 3) * w],
                om,
            );
            om[0] = 0;
            om[w - 1] = 0;
        }
        // Thinning: row y = s0 + k is row k + 1 of `mag`, row k + 2 of `bl`.
        for k in 0..rows {
            let y = s0 + k;
            starts.push(at.len() as u32);
            if y == 0 || y + 1 >= h || w < 3 {
                continue;
            }
            let r = (k + 1) * w;
            let row = &mag[r..r + w];
            let (b0, b2) = (&bl[(k + 1) * w..(k + 2) * w], &bl[(k + 3) * w..(k + 4) * w]);
            let b1 = &bl[(k + 2) * w..(k + 3) * w];
            // Most of a picture is below the threshold: skip it sixteen pixels at a time.
            for (c, chunk) in row.chunks(16).enumerate() {
                // `m − (t − 1)`, saturating: non-zero where m ≥ t (SSE2 has no unsigned max).
                if chunk.iter().fold(0, |a, &m| a | m.saturating_sub(t - 1)) == 0 {
                    continue;
                }
                for (o, &m) in chunk.iter().enumerate() {
                    let x = c * 16 + o;
                    if m < t || x == 0 || x + 1 >= w {
                        continue;
                    }
                    let i = r + x;
                    // The gradient again, for the few pixels above the threshold.
                    let p = |row: &[u16], dx: usize| row[x + dx - 1] as i32;
                    let gx = p(b0, 2) - p(b0, 0) + 2 * (p(b1, 2) - p(b1, 0)) + p(b2, 2) - p(b2, 0);
                    let gy =
                        p(b2, 0) + 2 * p(b2, 1) + p(b2, 2) - p(b0, 0) - 2 * p(b0, 1) - p(b0, 2);
                    let (ax, ay) = (gx.abs(), gy.abs());
                    // tan(22.5°) ≈ 106/256
                    let (j, k) = if ay * 256 <= ax * 106 {
                        (i - 1, i + 1)
                    } else if ax * 256 <= ay * 106 {
                        (i - w, i + w)
                    } else if (gx > 0) == (gy > 0) {
                        (i - w - 1, i + w + 1)
                    } else {
                        (i - w + 1, i + w - 1)
                    };
                    if m < mag[j] || m <= mag[k] {
                        continue;
                    }
                    let (fx, fy) = (gx as f32, gy as f32);
                    let norm = (fx * fx + fy * fy).sqrt();
                    at.push((y * w + x) as u32);
                    dir.push((fx / norm, fy / norm));
                }
            }
        }
        s0 = s1;
    }
    (at, dir, starts)
}

/// Rows a strip of [`edge_band`] works at once.
const STRIP: usize = 64;

/// `[1 4 6 4 1]` across five rows, divided by 16 (so any `u16` rows give a `u16`).
#[inline]
fn binomial_column5(rows: [&[u16]; 5], out: &mut [u16]) {
    let [a, b, c, d, e] = rows;
    let n = out
        .len()
        .min(a.len())
        .min(b.len())
        .min(c.len())
        .min(d.len())
        .min(e.len());
    let (a, b, c, d, e, o) = (&a[..n], &b[..n], &c[..n], &d[..n], &e[..n], &mut out[..n]);
    for x in 0..n {
        let s = a[x] as u32 + 4 * b[x] as u32 + 6 * c[x] as u32 + 4 * d[x] as u32 + e[x] as u32;
        o[x] = (s >> 4) as u16;
    }
}

/// Sobel of the middle of three rows (grey × 16: |gx|, |gy| ≤ 4 × 4080, their sum fits 15
/// bits, so `i16` holds every step): `om` = |gx| + |gy|, pixels 1 … w − 2.
#[inline]
fn sobel_row(r0: &[u16], r1: &[u16], r2: &[u16], om: &mut [u16]) {
    let w = r0.len();
    let m = w - 2;
    // Equal-length slices, one index: no bounds checks, vectorised (eight lanes of i16).
    let (a0, a1, a2) = (&r0[..m], &r1[..m], &r2[..m]);
    let (b0, b2) = (&r0[1..m + 1], &r2[1..m + 1]);
    let (c0, c1, c2) = (&r0[2..m + 2], &r1[2..m + 2], &r2[2..m + 2]);
    let om = &mut om[1..m + 1];
    for x in 0..m {
        let sx = (c0[x] as i16 - a0[x] as i16)
            + 2 * (c1[x] as i16 - a1[x] as i16)
            + (c2[x] as i16 - a2[x] as i16);
        let sy = (a2[x] as i16 + 2 * b2[x] as i16 + c2[x] as i16)
            - (a0[x] as i16 + 2 * b0[x] as i16 + c0[x] as i16);
        om[x] = (sx.abs() + sy.abs()) as u16;
    }
}

/// Edge pixels of a grey picture and the centre votes they cast (see [`vote`]): each of up
/// to [`threads`] threads finds the edges of its band of rows ([`edge_band`]) and votes them
/// into its own accumulator; the accumulators' sum is the picture's.
fn edges_and_votes(img: &GrayImage, o: &CircleOptions) -> (Edges, Vec<Vec<u16>>) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let t = ((o.edge_threshold.max(0.0) * 16.0).min(u16::MAX as f32) as u16).max(1);
    let parts = by_bands(w, h, |y0, y1| {
        let (at, dir, starts) = edge_band(img, t, y0, y1);
        let mut acc = vec![0u16; w * h];
        vote(&mut acc, w, h, &at, &dir, o);
        (at, dir, starts, acc)
    });
    let total: usize = parts.iter().map(|p| p.0.len()).sum();
    let mut at = Vec::with_capacity(total);
    let mut dir = Vec::with_capacity(total);
    let mut row_start = Vec::with_capacity(h + 1);
    let mut accs = Vec::with_capacity(parts.len());
    for (a, d, st, acc) in parts {
        let base = at.len() as u32;
        row_start.extend(st.iter().map(|s| s + base));
        at.extend(a);
        dir.extend(d);
        accs.push(acc);
    }
    row_start.push(at.len() as u32);
    let e = Edges {
        w,
        h,
        at,
        dir,
        row_start,
    };
    (e, accs)
}

/// The centre votes of edge pixels `at` (directions `dir`) into `acc` (`w` × `h`): each votes
/// along its gradient line, both ways (a ring is dark on light or light on dark), from `min_r`
/// to `max_r`, each cell counting up to [`VOTE_MAX`].
fn vote(acc: &mut [u16], w: usize, h: usize, at: &[u32], dir: &[(f32, f32)], o: &CircleOptions) {
    let (r0, r1) = (o.min_r.max(1.0) as f32, o.max_r as f32);
    let steps = (r1 - r0).ceil().max(1.0) as usize + 1;
    // Positions in 16.16 fixed point: one add a step, no float-to-int conversion.
    const ONE: f32 = 65536.0;
    let fixed = w < 1 << 14 && h < 1 << 14;
    let mut y = 0;
    for (&i, &(dx, dy)) in at.iter().zip(dir) {
        let i = i as usize;
        // The edges are in row order: the row by counting, not dividing.
        while (y + 1) * w <= i {
            y += 1;
        }
        let (px, py) = ((i - y * w) as f32 + 0.5, y as f32 + 0.5);
        for s in [1.0f32, -1.0] {
            let (sx, sy) = (s * dx, s * dy);
            // The steps that stay inside: 0 ≤ p + (r0 + k)·d < size along both axes.
            let inside = |p: f32, d: f32, size: f32| -> f32 {
                if d > 1e-6 {
                    (size - p) / d - r0
                } else if d < -1e-6 {
                    -p / d - r0
                } else {
                    f32::INFINITY
                }
            };
            let limit = inside(px, sx, w as f32).min(inside(py, sy, h as f32));
            if limit <= 0.0 {
                continue;
            }
            // Up to the limit, a step to spare against rounding: every vote is checked below.
            let n = (limit.ceil() as usize + 1).min(steps);
            let (cx, cy) = (px + sx * r0, py + sy * r0);
            if fixed {
                let (mut fx, mut fy) = ((cx * ONE) as i32, (cy * ONE) as i32);
                let (dfx, dfy) = ((sx * ONE) as i32, (sy * ONE) as i32);
                for _ in 0..n {
                    // A negative coordinate becomes a huge u32: rejected too.
                    let (x, y) = ((fx >> 16) as u32, (fy >> 16) as u32);
                    if x < w as u32 && y < h as u32 {
                        let a = &mut acc[y as usize * w + x as usize];
                        *a = (*a + 1).min(VOTE_MAX);
                    }
                    fx += dfx;
                    fy += dfy;
                }
            } else {
                let (mut x, mut y) = (cx, cy);
                for _ in 0..n {
                    if x >= 0.0 && y >= 0.0 && x < w as f32 && y < h as f32 {
                        let j = y as usize * w + x as usize;
                        acc[j] = (acc[j] + 1).min(VOTE_MAX);
                    }
                    x += sx;
                    y += sy;
                }
            }
        }
    }
}

/// The most votes a cell of the centre accumulator counts (a circle of radius 4096 would give
/// its centre some 25,000; the ones sought give a few hundred). 16 × this fits `u16`, so the
/// smoothing's row pass runs in eight lanes.
const VOTE_MAX: u16 = 4095;

/// A peak of the smoothed centre accumulator.
#[derive(Debug, Clone, Copy)]
struct Peak {
    x: usize,
    y: usize,
    /// Smoothed votes × 16.
    v: u16,
    /// How far it stands above the mean of the sixteen cells 4 away ([`RING4`]), votes.
    contrast: f32,
}

/// The peaks of the smoothed centre accumulator (`A_s = A * h`, h a Gaussian of σ = 1:
/// binomial `[1 4 6 4 1] / 16` both ways) of the sum of the accumulators `accs`: its local
/// maxima at or above `floor` (votes × 16; each the greatest within 2 cells, a tie going to
/// the first in raster order), strongest first. Bands of rows on up to [`threads`] threads,
/// strips of [`STRIP`] rows in each; the smoothed accumulator itself is never kept whole.
fn smooth_and_peaks(accs: &[Vec<u16>], w: usize, h: usize, floor: u16) -> Vec<Peak> {
    if w < 3 || h < 3 {
        return Vec::new();
    }
    let mut found: Vec<Peak> =
        by_bands(w, h, |y0, y1| smooth_band(accs, w, h, floor.max(1), y0, y1))
            .into_iter()
            .flatten()
            .collect();
    found.sort_by_key(|p| std::cmp::Reverse(p.v));
    found
}

/// [`smooth_and_peaks`] for rows `y0..y1`.
fn smooth_band(
    accs: &[Vec<u16>],
    w: usize,
    h: usize,
    floor: u16,
    y0: usize,
    y1: usize,
) -> Vec<Peak> {
    const R: usize = 2;
    // Rows of smoothed accumulator kept around a strip: the contrast looks 4 away.
    const HALO: usize = 4;
    let clamp = |y: isize| y.clamp(0, h as isize - 1) as usize;
    let mut sum = vec![0u16; w];
    let mut hb = vec![0u16; (STRIP + 2 * HALO + 4) * w];
    let mut sm = vec![0u16; (STRIP + 2 * HALO) * w];
    let mut found = Vec::new();
    let mut s0 = y0;
    while s0 < y1 {
        let s1 = (s0 + STRIP).min(y1);
        let rows = s1 - s0;
        // Row pass: row k of `hb` is accumulator row clamp(s0 − HALO − 2 + k).
        for k in 0..rows + 2 * HALO + 4 {
            let y = clamp(s0 as isize - HALO as isize - 2 + k as isize);
            let rows = y * w..(y + 1) * w;
            let src = match accs {
                [one] => &one[rows],
                [first, more @ ..] => {
                    sum.copy_from_slice(&first[rows.clone()]);
                    for a in more {
                        for (s, &v) in sum.iter_mut().zip(&a[rows.clone()]) {
                            *s = (*s + v).min(VOTE_MAX);
                        }
                    }
                    &sum
                }
                [] => &sum,
            };
            binomial_row(src, &mut hb[k * w..(k + 1) * w]);
        }
        // Column pass: row k of `sm` is row s0 − HALO + k (rows outside the picture are never
        // looked at: the windows are clipped below).
        for k in 0..rows + 2 * HALO {
            let taps = |j: usize| &hb[(k + j) * w..(k + j + 1) * w];
            binomial_column5(
                [taps(0), taps(1), taps(2), taps(3), taps(4)],
                &mut sm[k * w..(k + 1) * w],
            );
        }
        let k = |yy: usize| yy + HALO - s0;
        let at = |xx: usize, yy: usize| sm[k(yy) * w + xx];
        for y in s0..s1 {
            if y == 0 || y + 1 >= h {
                continue;
            }
            let (lo, hi) = (y.saturating_sub(R), (y + R + 1).min(h));
            let row = &sm[k(y) * w..(k(y) + 1) * w];
            // Few cells reach the floor and beat both neighbours in the row: sixteen at a time
            // first (`b.saturating_sub(a) == 0` is a ≥ b, in SSE2's instructions).
            let (left, mid, right) = (&row[..w - 2], &row[1..w - 1], &row[2..]);
            let lim = floor - 1;
            for (c, ((l, m), r)) in left
                .chunks(16)
                .zip(mid.chunks(16))
                .zip(right.chunks(16))
                .enumerate()
            {
                let any = l.iter().zip(m).zip(r).fold(0u16, |a, ((&l, &v), &r)| {
                    let hit = (v.saturating_sub(lim) != 0)
                        & (l.saturating_sub(v) == 0)
                        & (r.saturating_sub(v) == 0);
                    a | hit as u16
                });
                if any == 0 {
                    continue;
                }
                for x in c * 16 + 1..c * 16 + 1 + m.len() {
                    let v = row[x];
                    if v < floor || row[x - 1] > v || row[x + 1] > v {
                        continue;
                    }
                    // The greatest of its window; a tie goes to the first in raster order.
                    let (x0, x1) = (x.saturating_sub(R), (x + R + 1).min(w));
                    let beaten = (lo..hi).any(|yy| {
                        (x0..x1).any(|xx| {
                            let u = at(xx, yy);
                            u > v || (u == v && (yy, xx) < (y, x))
                        })
                    });
                    if beaten {
                        continue;
                    }
                    let (mut s, mut n) = (0.0, 0);
                    for (dx, dy) in RING4 {
                        let (xx, yy) = (x as isize + dx, y as isize + dy);
                        if xx >= 0 && yy >= 0 && (xx as usize) < w && (yy as usize) < h {
                            s += at(xx as usize, yy as usize) as f32;
                            n += 1;
                        }
                    }
                    let contrast = (v as f32 - s / n.max(1) as f32) / 16.0;
                    found.push(Peak { x, y, v, contrast });
                }
            }
        }
        s0 = s1;
    }
    found
}

/// How far a centre's peak must stand above its surroundings 4 px away, in floors (2 keeps
/// every ring the benchmark's pictures hold that 1 keeps, with a fifteenth of the candidates).
const CONTRAST: f32 = 2.0;

/// Sixteen points 4 px around a centre.
const RING4: [(isize, isize); 16] = [
    (4, 0),
    (4, 2),
    (3, 3),
    (2, 4),
    (0, 4),
    (-2, 4),
    (-3, 3),
    (-4, 2),
    (-4, 0),
    (-4, -2),
    (-3, -3),
    (-2, -4),
    (0, -4),
    (2, -4),
    (3, -3),
    (4, -2),
];

/// Radius votes at a centre: edge pixels within the radius range whose gradient points at (or
/// away from) it, by distance in quarter pixels.
struct RadiusVotes {
    bins: Vec<f32>,
    /// The bins smoothed by [`RadiusKernel`], each divided by its circumference.
    smooth: Vec<f64>,
    /// Sums for the refined centre: for each bin, Σx, Σy of the voting pixels' centre estimates.
    points: Vec<(f64, f64, f64)>,
}

const RBIN: f64 = 0.25;

/// Visits the edge pixels between distances `lo` and `hi` of (cx, cy) whose gradient points at
/// (or away from) it within `cos_tol` (|cos| of the angle): `f(k, dx, dy, d, cos)` with `k` the
/// edge's index.
fn in_band(
    e: &Edges,
    cx: f64,
    cy: f64,
    lo: f64,
    hi: f64,
    cos_tol: f32,
    mut f: impl FnMut(usize, f64, f64, f64, f32),
) {
    let (lo2, hi2) = (lo.max(0.0).powi(2), hi.powi(2));
    let y0 = ((cy - hi - 1.0).floor().max(0.0)) as usize;
    let y1 = ((cy + hi + 1.0).ceil().max(0.0) as usize).min(e.h);
    for y in y0..y1 {
        let dyc = y as f64 + 0.5 - cy;
        if dyc * dyc > hi2 {
            continue;
        }
        let (a, b) = (e.row_start[y] as usize, e.row_start[y + 1] as usize);
        // Edge pixels of the row are in x order: narrow to the span of the circle.
        let half = (hi2 - dyc * dyc).sqrt();
        let xa = (cx - half).floor().max(0.0) as u32 + (y * e.w) as u32;
        let xb = (cx + half).ceil().max(0.0) as u32 + (y * e.w) as u32;
        let start = a + e.at[a..b].partition_point(|&i| i < xa);
        let row0 = (y * e.w) as u32;
        let ct2 = cos_tol * cos_tol;
        for k in start..b {
            let i = e.at[k];
            if i > xb {
                break;
            }
            let dxc = (i - row0) as f64 + 0.5 - cx;
            let d2 = dxc * dxc + dyc * dyc;
            if d2 < lo2 || d2 > hi2 || d2 < 1.0 {
                continue;
            }
            // The direction test squared first: most pixels fail it, and need no root.
            let (gx, gy) = e.dir[k];
            let dot = gx * dxc as f32 + gy * dyc as f32;
            if dot * dot < ct2 * d2 as f32 {
                continue;
            }
            let d = d2.sqrt();
            let c = dot / d as f32;
            if c.abs() >= cos_tol {
                f(k, dxc, dyc, d, c);
            }
        }
    }
}

/// The Gaussian of width Δr(r) = max(0.75, 2 % of r) the radius votes are smoothed with, for
/// each bin: its first bin and weights (out to ±2Δr).
struct RadiusKernel {
    taps: Vec<(usize, Vec<f64>)>,
}

impl RadiusKernel {
    fn new(o: &CircleOptions) -> Self {
        let n = (o.max_r / RBIN).ceil() as usize + 2;
        let taps = (0..n)
            .map(|b| {
                let r = (b as f64 + 0.5) * RBIN;
                let dr = (0.02 * r).max(0.75);
                let span = (2.0 * dr / RBIN).ceil() as usize;
                let lo = b.saturating_sub(span);
                let hi = (b + span).min(n - 1);
                let wts = (lo..=hi)
                    .map(|k| {
                        let rr = (k as f64 + 0.5) * RBIN;
                        (-(rr - r).powi(2) / (2.0 * dr * dr)).exp()
                    })
                    .collect();
                (lo, wts)
            })
            .collect();
        RadiusKernel { taps }
    }
}

fn radius_votes(
    e: &Edges,
    o: &CircleOptions,
    kernel: &RadiusKernel,
    cx: f64,
    cy: f64,
) -> RadiusVotes {
    let n = kernel.taps.len();
    let mut bins = vec![0f32; n];
    let mut points = vec![(0.0, 0.0, 0.0); n];
    let cos_tol = o.angle_tolerance.cos() as f32;
    in_band(
        e,
        cx,
        cy,
        o.min_r - 1.0,
        o.max_r + 1.0,
        cos_tol,
        |k, dx, dy, d, c| {
            let bin = (d / RBIN) as usize;
            if bin < n {
                bins[bin] += 1.0;
                // Where this pixel puts the centre: d along its own gradient line.
                let s = if c > 0.0 { -1.0 } else { 1.0 };
                let (gx, gy) = e.dir[k];
                let p = &mut points[bin];
                p.0 += cx + dx + s * gx as f64 * d;
                p.1 += cy + dy + s * gy as f64 * d;
                p.2 += 1.0;
            }
        },
    );
    // Smoothed and normalised by the circumference: a fraction, comparable across radii.
    let lo = (o.min_r / RBIN) as usize;
    let hi = ((o.max_r / RBIN) as usize).min(n - 1);
    let mut smooth = vec![0.0; n];
    for (b, (k0, wts)) in kernel.taps.iter().enumerate().take(hi + 1).skip(lo) {
        let s: f64 = wts
            .iter()
            .zip(&bins[*k0..])
            .map(|(w, &v)| w * v as f64)
            .sum();
        smooth[b] = s / (2.0 * std::f64::consts::PI * (b as f64 + 0.5) * RBIN);
    }
    RadiusVotes {
        bins,
        points,
        smooth,
    }
}

/// The strongest radius among `votes` (smoothed by a Gaussian of width Δr(r) = max(0.75,
/// 2 % of r)), skipping bins in `skip`; (radius, raw votes within ±Δr).
fn best_radius(
    v: &RadiusVotes,
    o: &CircleOptions,
    skip: Option<(f64, f64)>,
) -> Option<(f64, f64, usize)> {
    let n = v.bins.len();
    let mut best: Option<(f64, f64, usize)> = None;
    let lo = (o.min_r / RBIN) as usize;
    let hi = ((o.max_r / RBIN) as usize).min(n - 1);
    for b in lo..=hi {
        let r = (b as f64 + 0.5) * RBIN;
        if skip.is_some_and(|(a, z)| r > a && r < z) {
            continue;
        }
        let score = v.smooth[b];
        if best.is_none_or(|(_, bs, _)| score > bs) {
            best = Some((r, score, b));
        }
    }
    let (_, _, b) = best?;
    // Refine: the weighted mean distance of the votes around the peak.
    let dr = (0.02 * ((b as f64 + 0.5) * RBIN)).max(0.75);
    let span = (1.5 * dr / RBIN).ceil() as usize;
    let (mut sw, mut sr, mut raw) = (0.0, 0.0, 0.0);
    for k in b.saturating_sub(span)..=(b + span).min(n - 1) {
        let rr = (k as f64 + 0.5) * RBIN;
        sw += v.bins[k] as f64;
        sr += v.bins[k] as f64 * rr;
        raw += v.bins[k] as f64;
    }
    let r = if sw > 0.0 {
        sr / sw
    } else {
        (b as f64 + 0.5) * RBIN
    };
    // Edge pixels of a thin digital circle number ≈ 2√2·(2r)·… : about 0.9 per unit of arc.
    let score = (raw / (0.9 * 2.0 * std::f64::consts::PI * r)).min(1.0);
    Some((r, score, b))
}

/// The fraction of the circle (cx, cy, r) whose circumference has edge on it: 64 sectors, each
/// counted when an edge pixel within ±Δr of the radius lies in it with its gradient pointing at
/// the centre (within Δφ).
fn coverage(e: &Edges, o: &CircleOptions, cx: f64, cy: f64, r: f64) -> f64 {
    const SECTORS: usize = 64;
    let dr = (0.03 * r).max(1.0);
    let mut hit = [false; SECTORS];
    let cos_tol = o.angle_tolerance.cos() as f32;
    in_band(e, cx, cy, r - dr, r + dr, cos_tol, |_, dx, dy, _, _| {
        let a = dy.atan2(dx) + std::f64::consts::PI;
        hit[((a / std::f64::consts::TAU * SECTORS as f64) as usize).min(SECTORS - 1)] = true;
    });
    hit.iter().filter(|&&h| h).count() as f64 / SECTORS as f64
}

/// Finds circles in a grey picture.
///
/// When the smallest radius sought is 12 px or more, the centres are looked for in a copy at
/// half the resolution (a quarter of the pixels: a 2 × 2 mean, which also halves the noise) and
/// each circle found is measured again at full resolution in a window around it.
pub fn detect_circles(img: &GrayImage, o: &CircleOptions) -> Vec<Circle> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w < 8 || h < 8 || !(o.min_r > 0.0 && o.max_r >= o.min_r) || o.max_r > 4096.0 {
        return Vec::new();
    }
    if o.min_r < 12.0 || w < 64 || h < 64 {
        return detect_full(img, o);
    }
    let (hw, hh) = (w / 2, h / 2);
    let src = img.as_raw();
    let mut px = Vec::with_capacity(hw * hh);
    for y in 0..hh {
        let (a, b) = (
            &src[2 * y * w..(2 * y + 1) * w],
            &src[(2 * y + 1) * w..(2 * y + 2) * w],
        );
        px.extend(
            a.chunks_exact(2)
                .zip(b.chunks_exact(2))
                .take(hw)
                .map(|(p, q)| {
                    ((p[0] as u16 + p[1] as u16 + q[0] as u16 + q[1] as u16 + 2) / 4) as u8
                }),
        );
    }
    let Some(half) = GrayImage::from_raw(hw as u32, hh as u32, px) else {
        return detect_full(img, o);
    };
    let coarse = detect_full(
        &half,
        &CircleOptions {
            min_r: o.min_r / 2.0,
            max_r: o.max_r / 2.0,
            min_distance: o.min_distance / 2.0,
            // The half picture's edges are as strong (a mean keeps steps) but its circles
            // are drawn with half the pixels: a little more lenient, then judged at full size.
            min_score: o.min_score * 0.9,
            ..o.clone()
        },
    );
    let mut found: Vec<Circle> = Vec::new();
    for c in coarse {
        let (cx, cy, r) = (c.x * 2.0, c.y * 2.0, c.r * 2.0);
        let reach = c.inner_r.map_or(r, |i| (i * 2.0).max(r));
        let margin = (0.15 * reach).max(4.0) + 4.0;
        let x0 = (cx - reach - margin).floor().max(0.0) as u32;
        let y0 = (cy - reach - margin).floor().max(0.0) as u32;
        let x1 = ((cx + reach + margin).ceil() as u32).min(img.width());
        let y1 = ((cy + reach + margin).ceil() as u32).min(img.height());
        if x1 <= x0 + 8 || y1 <= y0 + 8 {
            continue;
        }
        let window = image::imageops::crop_imm(img, x0, y0, x1 - x0, y1 - y0).to_image();
        let local = CircleOptions {
            min_r: o.min_r.max(0.8 * r.min(reach) - 2.0),
            max_r: o.max_r.min(1.2 * reach + 2.0),
            ..o.clone()
        };
        let best = detect_full(&window, &local)
            .into_iter()
            .map(|mut f| {
                f.x += x0 as f64;
                f.y += y0 as f64;
                f
            })
            .filter(|f| (f.x - cx).hypot(f.y - cy) < 3.0)
            .min_by(|a, b| {
                (a.x - cx)
                    .hypot(a.y - cy)
                    .total_cmp(&(b.x - cx).hypot(b.y - cy))
            });
        if let Some(f) = best
            && !near(&found, f.x, f.y, o.min_distance)
        {
            found.push(f);
        }
    }
    found.sort_by(|a, b| b.score.total_cmp(&a.score));
    found
}

/// Whether a circle of `found` has its centre within `d` of (x, y).
fn near(found: &[Circle], x: f64, y: f64, d: f64) -> bool {
    found.iter().any(|c| (c.x - x).hypot(c.y - y) < d)
}

/// The circle at a candidate centre (cx, cy): the radius at the peak of its radius votes, the
/// centre refined once by the votes of that radius, a ring's second edge; `None` when the
/// circumference found falls short of `min_score`.
fn measure(
    e: &Edges,
    o: &CircleOptions,
    kernel: &RadiusKernel,
    cx: f64,
    cy: f64,
) -> Option<Circle> {
    let (mut cx, mut cy) = (cx, cy);
    let mut votes = radius_votes(e, o, kernel, cx, cy);
    let (_, _, b) = best_radius(&votes, o, None)?;
    let span = 4;
    let (mut sx, mut sy, mut sn) = (0.0, 0.0, 0.0);
    for k in b.saturating_sub(span)..=(b + span).min(votes.points.len() - 1) {
        let p = votes.points[k];
        sx += p.0;
        sy += p.1;
        sn += p.2;
    }
    if sn > 0.0 {
        let (nx, ny) = (sx / sn, sy / sn);
        if (nx - cx).hypot(ny - cy) < 2.0 {
            cx = nx;
            cy = ny;
            votes = radius_votes(e, o, kernel, cx, cy);
        }
    }
    let (r, density, _) = best_radius(&votes, o, None)?;
    if density < o.min_score {
        return None;
    }
    let score = coverage(e, o, cx, cy, r);
    if score < o.min_score {
        return None;
    }
    // A ring has a second edge at the same centre.
    let gap = (0.15 * r).max(2.0);
    let inner_r = best_radius(&votes, o, Some((r - gap, r + gap)))
        .filter(|&(r2, s, _)| s >= o.min_score && coverage(e, o, cx, cy, r2) >= o.min_score)
        .map(|(r2, _, _)| r2);
    Some(Circle {
        x: cx,
        y: cy,
        r,
        inner_r,
        score,
        ellipse: None,
    })
}

/// [`detect_circles`] at the picture's own resolution.
fn detect_full(img: &GrayImage, o: &CircleOptions) -> Vec<Circle> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w < 8 || h < 8 {
        return Vec::new();
    }
    // No edge pixel is farther than the diagonal from a centre in the picture: a larger
    // max_r finds nothing more, and would only widen the radius tables.
    let diagonal = (w as f64).hypot(h as f64);
    if o.min_r > diagonal {
        return Vec::new();
    }
    let clipped = CircleOptions {
        max_r: o.max_r.min(diagonal),
        ..o.clone()
    };
    let o = &clipped;
    let (e, votes) = edges_and_votes(img, o);
    // A circle of radius r whose edge is found over a fraction `min_score` gives ≈ 0.9·2πr·s
    // votes near its centre; h (σ = 1) spreads them over ≈ 2πσ² cells, and the directions
    // scatter: half of that is the floor.
    let floor = ((0.9 * o.min_r * o.min_score * 0.5) as f32).max(1.0);
    let need = if o.ellipses { 0.5 * CONTRAST } else { CONTRAST };
    // A centre stands `need` floors above its surroundings, so at least that high itself.
    let mut cands = smooth_and_peaks(&votes, w, h, (floor * need.max(1.0) * 16.0) as u16);
    drop(votes);
    // Votes converging on a point, not a plateau: straight edges (shafts, crossing bars) spread
    // their votes in bands; only a peak standing above its surroundings 4 px away is a centre.
    // An ellipse's normals do not all meet at its centre: its peak stands out less, so the
    // ellipse search takes candidates half as prominent.
    cands.retain(|c| c.contrast >= floor * need);

    let kernel = RadiusKernel::new(o);
    cands.truncate(4000);
    // Each centre prominent enough is measured on its own (in parallel on a large picture: they
    // are independent); then taken in order of strength, a circle near one already found
    // giving way to it.
    let strong: Vec<usize> = (0..cands.len())
        .filter(|&i| cands[i].contrast >= floor * CONTRAST)
        .collect();
    let big = w * h >= 1 << 17;
    let mut measured: Vec<Option<Circle>> = vec![None; cands.len()];
    let results = par_map(&strong, big, |&i| {
        let c = &cands[i];
        measure(&e, o, &kernel, c.x as f64 + 0.5, c.y as f64 + 0.5)
    });
    for (&i, c) in strong.iter().zip(results) {
        measured[i] = c;
    }
    let mut found: Vec<Circle> = Vec::new();
    let mut unexplained = Vec::new();
    for (cand, circle) in cands.iter().zip(measured) {
        let (cx, cy) = (cand.x as f64 + 0.5, cand.y as f64 + 0.5);
        if cand.contrast < floor * CONTRAST {
            if !near(&found, cx, cy, o.min_distance) {
                unexplained.push((cx, cy));
            }
            continue;
        }
        if near(&found, cx, cy, o.min_distance) {
            continue;
        }
        match circle {
            Some(c) if !near(&found, c.x, c.y, o.min_distance) => found.push(c),
            _ if o.ellipses => unexplained.push((cx, cy)),
            _ => {}
        }
    }
    // Tilted circles: a circle found may be an ellipse seen nearly round — the better fit wins;
    // then centres the circle test could not explain, fitted as ellipses.
    if o.ellipses {
        let fits = par_map(&found, big, |c| fit_ellipse(&e, o, c.x, c.y));
        for (c, fit) in found.iter_mut().zip(fits) {
            if let Some(el) = fit
                && let Some([a, b, _]) = el.ellipse
                && a > 1.08 * b
                && el.score >= c.score
            {
                *c = el;
            }
        }
        // Two circles that fitted to one ellipse are one.
        let mut kept: Vec<Circle> = Vec::new();
        for c in std::mem::take(&mut found) {
            if !near(&kept, c.x, c.y, o.min_distance) {
                kept.push(c);
            }
        }
        found = kept;
    }
    // The fits at the centres still unexplained by the circles (in parallel: each is on its
    // own), then taken in order, an ellipse near one already taken giving way.
    let explained = |found: &[Circle], cx: f64, cy: f64| {
        found
            .iter()
            .any(|c| (c.x - cx).hypot(c.y - cy) < o.min_distance.max(0.5 * c.r))
    };
    unexplained.truncate(60);
    unexplained.retain(|&(cx, cy)| !explained(&found, cx, cy));
    let fits = par_map(&unexplained, big, |&(cx, cy)| fit_ellipse(&e, o, cx, cy));
    for (&(cx, cy), fit) in unexplained.iter().zip(fits) {
        if explained(&found, cx, cy) {
            continue;
        }
        if let Some(el) = fit
            && !near(&found, el.x, el.y, o.min_distance)
        {
            found.push(el);
        }
    }
    found.sort_by(|a, b| b.score.total_cmp(&a.score));
    found
}

/// A conic `A x² + B xy + C y² + D x + E y + F = 0` through points (least squares, algebraic:
/// the smallest right singular vector of the design matrix), coordinates relative to `o` and
/// divided by `k` for conditioning.
fn conic(pts: &[(f64, f64)], o: (f64, f64), k: f64) -> Option<[f64; 6]> {
    let n = pts.len().max(6);
    let mut m = nalgebra::DMatrix::<f64>::zeros(n, 6);
    for (i, &(x, y)) in pts.iter().enumerate() {
        let (u, v) = ((x - o.0) / k, (y - o.1) / k);
        for (j, t) in [u * u, u * v, v * v, u, v, 1.0].into_iter().enumerate() {
            m[(i, j)] = t;
        }
    }
    let svd = m.svd(false, true);
    let vt = svd.v_t?;
    let (mut best, mut sv) = (0, f64::INFINITY);
    for (i, &s) in svd.singular_values.iter().enumerate() {
        if s < sv {
            sv = s;
            best = i;
        }
    }
    // A thin SVD of fewer than 6 rows lacks the null vector: padded to 6 rows above, so the
    // smallest singular value's row is it.
    let r = vt.row(best);
    Some([r[0], r[1], r[2], r[3], r[4], r[5]])
}

/// Centre, semi-axes (a ≥ b) and the major axis's angle of an ellipse conic (in the scaled,
/// shifted frame of [`conic`]); `None` if it is not a real ellipse.
fn ellipse_of(c: [f64; 6]) -> Option<(f64, f64, f64, f64, f64)> {
    let [a, b, cc, d, e, f] = c;
    let det = 4.0 * a * cc - b * b;
    if det <= 1e-12 {
        return None;
    }
    let x0 = (b * e - 2.0 * cc * d) / det;
    let y0 = (b * d - 2.0 * a * e) / det;
    let f0 = a * x0 * x0 + b * x0 * y0 + cc * y0 * y0 + d * x0 + e * y0 + f;
    // Eigenvalues of [[a, b/2], [b/2, c]].
    let (m, q) = ((a + cc) / 2.0, ((a - cc) / 2.0).hypot(b / 2.0));
    let (l1, l2) = (m - q, m + q);
    let (s1, s2) = (-f0 / l1, -f0 / l2);
    if !(s1 > 0.0 && s2 > 0.0) {
        return None;
    }
    // θ: the direction of the eigenvector of l2 (the larger eigenvalue); its semi-axis is
    // √s2, the one across it (θ + π/2, l1's) √s1.
    let theta = 0.5 * b.atan2(a - cc);
    let (major, minor, angle) = if s1 >= s2 {
        (s1.sqrt(), s2.sqrt(), theta + std::f64::consts::FRAC_PI_2)
    } else {
        (s2.sqrt(), s1.sqrt(), theta)
    };
    Some((x0, y0, major, minor, angle.rem_euclid(std::f64::consts::PI)))
}

/// An ellipse (a tilted circle) around a centre the circle test could not explain: edge pixels
/// whose gradient points roughly at it, a conic through random fives of them (RANSAC), the one
/// most of them lie on refitted to those; kept when its edge covers `min_score` of it.
fn fit_ellipse(e: &Edges, o: &CircleOptions, cx: f64, cy: f64) -> Option<Circle> {
    let mut pts: Vec<(f64, f64, f32, f32)> = Vec::new();
    in_band(
        e,
        cx,
        cy,
        0.5 * o.min_r,
        o.max_r + 1.0,
        0.7f32.cos(),
        |k, dx, dy, _, _| {
            let (gx, gy) = e.dir[k];
            pts.push((cx + dx, cy + dy, gx, gy));
        },
    );
    if pts.len() < 24 {
        return None;
    }
    let k = o.max_r.max(1.0);
    let inliers_of = |c: [f64; 6], tol: f64| -> Vec<usize> {
        let [a, b, cc, d, ee, _] = c;
        (0..pts.len())
            .filter(|&i| {
                let (x, y, gx, gy) = pts[i];
                let (u, v) = ((x - cx) / k, (y - cy) / k);
                let q = a * u * u + b * u * v + cc * v * v + d * u + ee * v + c[5];
                let (qx, qy) = (2.0 * a * u + b * v + d, b * u + 2.0 * cc * v + ee);
                let g = qx.hypot(qy);
                if g < 1e-12 {
                    return false;
                }
                // Sampson distance in pixels; the edge's gradient along the conic's normal.
                let dist = (q / g).abs() * k;
                let along = ((qx * gx as f64 + qy * gy as f64) / g).abs();
                dist <= tol && along >= 0.94
            })
            .collect()
    };
    let plausible = |c: [f64; 6]| -> bool {
        ellipse_of(c).is_some_and(|(x0, y0, a, b, _)| {
            let (a, b) = (a * k, b * k);
            (x0 * k).hypot(y0 * k) < 0.35 * a + 3.0
                && a <= o.max_r * 1.05
                && b >= 0.5 * o.min_r
                && b / a >= 0.3
        })
    };
    let mut seed = (cx.to_bits() ^ cy.to_bits().rotate_left(17)) | 1;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let mut best: Vec<usize> = Vec::new();
    for _ in 0..500 {
        let mut pick = [0usize; 5];
        for p in pick.iter_mut() {
            *p = (next() % pts.len() as u64) as usize;
        }
        let five: Vec<(f64, f64)> = pick.iter().map(|&i| (pts[i].0, pts[i].1)).collect();
        let Some(c) = conic(&five, (cx, cy), k) else {
            continue;
        };
        if !plausible(c) {
            continue;
        }
        let inl = inliers_of(c, 1.0);
        if inl.len() > best.len() {
            best = inl;
        }
    }
    if best.len() < 12 {
        return None;
    }
    let mut c = conic(
        &best
            .iter()
            .map(|&i| (pts[i].0, pts[i].1))
            .collect::<Vec<_>>(),
        (cx, cy),
        k,
    )?;
    for _ in 0..2 {
        let inl = inliers_of(c, 1.0);
        if inl.len() < 12 {
            return None;
        }
        c = conic(
            &inl.iter()
                .map(|&i| (pts[i].0, pts[i].1))
                .collect::<Vec<_>>(),
            (cx, cy),
            k,
        )?;
    }
    if !plausible(c) {
        return None;
    }
    let (x0, y0, a, b, angle) = ellipse_of(c)?;
    let (ex, ey, a, b) = (cx + x0 * k, cy + y0 * k, a * k, b * k);
    // Coverage: 64 sectors of the ellipse's own angle.
    let mut hit = [false; 64];
    let (sa, ca) = angle.sin_cos();
    for i in inliers_of(c, 1.0) {
        let (dx, dy) = (pts[i].0 - ex, pts[i].1 - ey);
        let (u, v) = (dx * ca + dy * sa, -dx * sa + dy * ca);
        let t = (v / b).atan2(u / a) + std::f64::consts::PI;
        hit[((t / std::f64::consts::TAU * 64.0) as usize).min(63)] = true;
    }
    let score = hit.iter().filter(|&&h| h).count() as f64 / 64.0;
    (score >= o.min_score).then(|| Circle {
        x: ex,
        y: ey,
        r: (a * b).sqrt(),
        inner_r: None,
        score,
        ellipse: Some([a, b, angle]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(w: u32, h: u32, c: (f64, f64), r_out: f64, r_in: f64) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            let d = (x as f64 + 0.5 - c.0).hypot(y as f64 + 0.5 - c.1);
            // Anti-aliased annulus: dark steel on a light cloth.
            let cover = ((r_out - d + 0.5).clamp(0.0, 1.0)) * ((d - r_in + 0.5).clamp(0.0, 1.0));
            image::Luma([(200.0 - 120.0 * cover) as u8])
        })
    }

    #[test]
    fn a_ring_is_found_at_its_centre() {
        let img = ring(200, 160, (90.3, 70.8), 30.0, 24.0);
        let c = detect_circles(&img, &CircleOptions::default());
        assert_eq!(c.len(), 1, "{c:?}");
        assert!(
            (c[0].x - 90.3).abs() < 0.5 && (c[0].y - 70.8).abs() < 0.5,
            "{c:?}"
        );
        let (a, b) = (
            c[0].r.max(c[0].inner_r.unwrap()),
            c[0].r.min(c[0].inner_r.unwrap()),
        );
        assert!((a - 30.0).abs() < 0.8 && (b - 24.0).abs() < 0.8, "{c:?}");
        assert!(c[0].score > 0.8);
    }

    /// A reproducible noise source for the reference tests.
    fn noise(seed: u64) -> impl FnMut() -> u64 {
        let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        }
    }

    /// `[1 4 6 4 1]` at (x, y) of `v` (`w` wide) along one axis, the border replicated.
    fn tap(v: &[u32], w: usize, h: usize, x: usize, y: usize, across: bool) -> u32 {
        let k = [1, 4, 6, 4, 1];
        (0..5)
            .map(|j| {
                let d = j as isize - 2;
                let (xx, yy) = if across {
                    ((x as isize + d).clamp(0, w as isize - 1) as usize, y)
                } else {
                    (x, (y as isize + d).clamp(0, h as isize - 1) as usize)
                };
                k[j] * v[yy * w + xx]
            })
            .sum()
    }

    /// The edges, written the plain way: whole-picture passes, no strips, no bands.
    fn plain_edges(img: &GrayImage, threshold: f32) -> Vec<u32> {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let g: Vec<u32> = img.as_raw().iter().map(|&p| p as u32).collect();
        let rows: Vec<u32> = (0..w * h)
            .map(|i| tap(&g, w, h, i % w, i / w, true))
            .collect();
        let blur: Vec<i32> = (0..w * h)
            .map(|i| (tap(&rows, w, h, i % w, i / w, false) >> 4) as i32)
            .collect();
        let mut gx = vec![0i32; w * h];
        let mut gy = vec![0i32; w * h];
        let mut mag = vec![0i32; w * h];
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                let b = |dx: isize, dy: isize| {
                    blur[(y as isize + dy) as usize * w + (x as isize + dx) as usize]
                };
                let sx = b(1, -1) - b(-1, -1) + 2 * (b(1, 0) - b(-1, 0)) + b(1, 1) - b(-1, 1);
                let sy = b(-1, 1) + 2 * b(0, 1) + b(1, 1) - b(-1, -1) - 2 * b(0, -1) - b(1, -1);
                let i = y * w + x;
                (gx[i], gy[i], mag[i]) = (sx, sy, sx.abs() + sy.abs());
            }
        }
        let t = (threshold * 16.0) as i32;
        let mut out = Vec::new();
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                let i = y * w + x;
                let (ax, ay) = (gx[i].abs(), gy[i].abs());
                let (j, k) = if ay * 256 <= ax * 106 {
                    (i - 1, i + 1)
                } else if ax * 256 <= ay * 106 {
                    (i - w, i + w)
                } else if (gx[i] > 0) == (gy[i] > 0) {
                    (i - w - 1, i + w + 1)
                } else {
                    (i - w + 1, i + w - 1)
                };
                if mag[i] >= t && mag[i] >= mag[j] && mag[i] > mag[k] {
                    out.push(i as u32);
                }
            }
        }
        out
    }

    #[test]
    fn the_banded_passes_agree_with_plain_ones() {
        // Sizes with one strip, many strips, a last strip of one row, and two bands.
        for (w, h, seed) in [(37, 20, 1), (53, 300, 2), (29, 129, 3), (700, 400, 4)] {
            let mut rnd = noise(seed);
            // Blobs and noise: edges of every direction.
            let img = GrayImage::from_fn(w, h, |x, y| {
                let v = ((x as f64 / 7.0).sin() * (y as f64 / 5.0).cos() * 90.0 + 128.0) as i64;
                image::Luma([(v + (rnd() % 40) as i64 - 20).clamp(0, 255) as u8])
            });
            let o = CircleOptions::default();
            let (e, accs) = edges_and_votes(&img, &o);
            assert_eq!(e.at, plain_edges(&img, o.edge_threshold), "{w}×{h}");
            let (w, h) = (w as usize, h as usize);
            for y in 0..h {
                let row = &e.at[e.row_start[y] as usize..e.row_start[y + 1] as usize];
                assert!(row.iter().all(|&i| i as usize / w == y));
            }
            // The votes: each edge's rays, stepped plainly.
            let mut plain = vec![0u32; w * h];
            let (r0, r1) = (o.min_r as f32, o.max_r as f32);
            for (&i, &(dx, dy)) in e.at.iter().zip(&e.dir) {
                let (px, py) = ((i as usize % w) as f32 + 0.5, (i as usize / w) as f32 + 0.5);
                for s in [1.0f32, -1.0] {
                    for k in 0..=(r1 - r0).ceil() as usize {
                        let t = r0 + k as f32;
                        let (x, y) = (px + s * dx * t, py + s * dy * t);
                        if x < 0.0 || y < 0.0 || x >= w as f32 || y >= h as f32 {
                            break;
                        }
                        plain[y as usize * w + x as usize] += 1;
                    }
                }
            }
            let total: Vec<u32> = (0..w * h)
                .map(|i| accs.iter().map(|a| a[i] as u32).sum())
                .collect();
            // Fixed-point stepping (3·10⁻⁴ px off after 22 steps at most) may land a vote in
            // the next cell where a ray grazes a border between cells (for every pixel of a
            // straight edge alike): the totals agree, and most cells.
            let differ = total.iter().zip(&plain).filter(|(a, b)| a != b).count();
            assert!(differ * 20 < w * h, "{w}×{h}: {differ} cells differ");
            let (st, sp): (u32, u32) = (total.iter().sum(), plain.iter().sum());
            assert!(st.abs_diff(sp) * 1000 <= sp, "{st} votes, plainly {sp}");

            // The peaks, against the plain smoothing and window search on the same votes.
            let acc: Vec<u32> = total.clone();
            let rows: Vec<u32> = (0..w * h)
                .map(|i| tap(&acc, w, h, i % w, i / w, true))
                .collect();
            let sm: Vec<u32> = (0..w * h)
                .map(|i| tap(&rows, w, h, i % w, i / w, false) >> 4)
                .collect();
            let floor = 40;
            let mut want = Vec::new();
            for y in 1..h - 1 {
                for x in 1..w - 1 {
                    let v = sm[y * w + x];
                    if v < floor {
                        continue;
                    }
                    let beaten = (y.saturating_sub(2)..(y + 3).min(h)).any(|yy| {
                        (x.saturating_sub(2)..(x + 3).min(w)).any(|xx| {
                            let u = sm[yy * w + xx];
                            u > v || (u == v && (yy, xx) < (y, x))
                        })
                    });
                    if !beaten {
                        want.push((x, y, v as u16));
                    }
                }
            }
            let merged = vec![
                total
                    .iter()
                    .map(|&v| v.min(VOTE_MAX as u32) as u16)
                    .collect(),
            ];
            let mut got: Vec<(usize, usize, u16)> = smooth_and_peaks(&merged, w, h, floor as u16)
                .into_iter()
                .map(|p| (p.x, p.y, p.v))
                .collect();
            got.sort();
            want.sort();
            assert_eq!(got, want, "{w}×{h}");
            // And with the accumulators as the threads left them, unsummed.
            let mut split: Vec<(usize, usize, u16)> = smooth_and_peaks(&accs, w, h, floor as u16)
                .into_iter()
                .map(|p| (p.x, p.y, p.v))
                .collect();
            split.sort();
            assert_eq!(split, got, "{w}×{h}");
        }
    }

    #[test]
    fn hostile_pictures_and_options_do_not_panic() {
        // Overflow checks are on in tests: the fixed-size arithmetic of the passes must hold
        // on the harshest pictures (a pixel checkerboard of 0 and 255: the largest gradients
        // everywhere; noise; one-pixel-wide and tiny pictures), with every radius range.
        let mut rnd = noise(9);
        let pictures = [
            GrayImage::from_fn(64, 48, |x, y| {
                image::Luma([if (x + y) % 2 == 0 { 0 } else { 255 }])
            }),
            GrayImage::from_fn(97, 33, |_, _| image::Luma([(rnd() % 2 * 255) as u8])),
            GrayImage::from_fn(8, 8, |x, _| image::Luma([(x * 30) as u8])),
            GrayImage::from_fn(9, 300, |_, y| image::Luma([(y % 7 * 36) as u8])),
            GrayImage::from_fn(300, 9, |x, _| {
                image::Luma([if x % 3 == 0 { 255 } else { 0 }])
            }),
            GrayImage::from_fn(420, 340, |x, y| {
                let d = (x as f64 - 210.0).hypot(y as f64 - 170.0);
                image::Luma([if (d as u32 / 3).is_multiple_of(2) {
                    0
                } else {
                    255
                }])
            }),
        ];
        for img in &pictures {
            for (min_r, max_r) in [(1.0, 4.0), (0.5, 4096.0), (8.0, 80.0), (12.0, 200.0)] {
                for ellipses in [false, true] {
                    let o = CircleOptions {
                        min_r,
                        max_r,
                        ellipses,
                        edge_threshold: 1.0,
                        ..CircleOptions::default()
                    };
                    for c in detect_circles(img, &o) {
                        assert!(c.x.is_finite() && c.y.is_finite() && c.r.is_finite());
                    }
                }
            }
        }
    }

    #[test]
    fn nothing_in_a_flat_picture_and_no_panic_on_odd_ones() {
        let o = CircleOptions::default();
        assert!(detect_circles(&GrayImage::new(100, 100), &o).is_empty());
        assert!(detect_circles(&GrayImage::new(1, 1), &o).is_empty());
        let bad = CircleOptions {
            min_r: 10.0,
            max_r: 5.0,
            ..o.clone()
        };
        assert!(detect_circles(&ring(60, 60, (30.0, 30.0), 10.0, 6.0), &bad).is_empty());
    }
}
