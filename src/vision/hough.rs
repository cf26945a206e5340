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

/// Rows `0..h` split into `parts` bands, run by that many threads, each writing its own rows of
/// `out` (`w` values a row).
fn by_rows<T: Send>(out: &mut [T], w: usize, parts: usize, f: impl Fn(usize, &mut [T]) + Sync) {
    let h = out.len() / w.max(1);
    let band = h.div_ceil(parts.max(1)).max(1);
    std::thread::scope(|s| {
        for (k, chunk) in out.chunks_mut(band * w).enumerate() {
            let f = &f;
            s.spawn(move || f(k * band, chunk));
        }
    });
}

/// The threads the pixel passes use.
fn threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(4))
}

/// `[1 4 6 4 1]` along a row of `src` into `out`, the border replicated.
#[inline]
fn binomial_row(src: &[u16], out: &mut [u16]) {
    let w = src.len();
    let at = |i: isize| src[i.clamp(0, w as isize - 1) as usize] as u32;
    for x in 0..w.min(2) {
        let x = x as isize;
        out[x as usize] =
            ((at(x - 2) + 4 * at(x - 1) + 6 * at(x) + 4 * at(x + 1) + at(x + 2)) >> 4) as u16;
    }
    for x in 2..w.saturating_sub(2) {
        let v = src[x - 2] as u32
            + 4 * src[x - 1] as u32
            + 6 * src[x] as u32
            + 4 * src[x + 1] as u32
            + src[x + 2] as u32;
        out[x] = (v >> 4) as u16;
    }
    for x in w.saturating_sub(2).max(2)..w {
        let x = x as isize;
        out[x as usize] =
            ((at(x - 2) + 4 * at(x - 1) + 6 * at(x) + 4 * at(x + 1) + at(x + 2)) >> 4) as u16;
    }
}

/// `[1 4 6 4 1]` down the column at row `y` of `src` (`w` wide, `h` high; border rows
/// replicated): `put(x, sum)` for each x.
#[inline]
fn binomial_column(src: &[u16], w: usize, h: usize, y: usize, mut put: impl FnMut(usize, u32)) {
    let r = |dy: isize| {
        let yy = (y as isize + dy).clamp(0, h as isize - 1) as usize;
        &src[yy * w..(yy + 1) * w]
    };
    let (a, b, c, d, e) = (r(-2), r(-1), r(0), r(1), r(2));
    for x in 0..w {
        put(
            x,
            a[x] as u32 + 4 * b[x] as u32 + 6 * c[x] as u32 + 4 * d[x] as u32 + e[x] as u32,
        );
    }
}

/// Blur (binomial 5 taps, both ways), Sobel, thin to local maxima across the edge, threshold.
fn edges(img: &GrayImage, threshold: f32) -> Edges {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let n = threads();
    // Grey × 16, so the blur keeps its fractions.
    let src: Vec<u16> = img.as_raw().iter().map(|&v| (v as u16) << 4).collect();
    let mut tmp = vec![0u16; w * h];
    by_rows(&mut tmp, w, n, |y0, rows| {
        for (k, out) in rows.chunks_mut(w).enumerate() {
            let y = y0 + k;
            binomial_row(&src[y * w..(y + 1) * w], out);
        }
    });
    let mut blur = vec![0u16; w * h];
    by_rows(&mut blur, w, n, |y0, rows| {
        for (k, out) in rows.chunks_mut(w).enumerate() {
            binomial_column(&tmp, w, h, y0 + k, |x, v| out[x] = (v >> 4) as u16);
        }
    });
    // Sobel: gradients in grey levels × 16 × 8.
    let mut gxy = vec![(0i16, 0i16); w * h];
    by_rows(&mut gxy, w, n, |y0, rows| {
        for (k, out) in rows.chunks_mut(w).enumerate() {
            let y = y0 + k;
            if y == 0 || y + 1 >= h {
                continue;
            }
            let (r0, r1, r2) = (
                &blur[(y - 1) * w..y * w],
                &blur[y * w..(y + 1) * w],
                &blur[(y + 1) * w..(y + 2) * w],
            );
            for x in 1..w - 1 {
                let sx = (r0[x + 1] as i32 - r0[x - 1] as i32)
                    + 2 * (r1[x + 1] as i32 - r1[x - 1] as i32)
                    + (r2[x + 1] as i32 - r2[x - 1] as i32);
                let sy = (r2[x - 1] as i32 + 2 * r2[x] as i32 + r2[x + 1] as i32)
                    - (r0[x - 1] as i32 + 2 * r0[x] as i32 + r0[x + 1] as i32);
                out[x] = ((sx >> 1) as i16, (sy >> 1) as i16);
            }
        }
    });
    // |gx| + |gy| in the threshold's units (grey levels × 8): the stored values are × 8.
    let t = (threshold * 8.0) as i32;
    let mag = |i: usize| {
        let (a, b) = gxy[i];
        (a as i32).abs() + (b as i32).abs()
    };
    // Non-maximum suppression across the edge (4 directions), then the threshold.
    let mut at = Vec::new();
    let mut dir = Vec::new();
    let mut row_start = Vec::with_capacity(h + 1);
    for y in 0..h {
        row_start.push(at.len() as u32);
        if y == 0 || y + 1 >= h {
            continue;
        }
        for x in 1..w - 1 {
            let i = y * w + x;
            let m = mag(i);
            if m < t {
                continue;
            }
            let (gx, gy) = (gxy[i].0 as i32, gxy[i].1 as i32);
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
            if m < mag(j) || m <= mag(k) {
                continue;
            }
            let (fx, fy) = (gx as f32, gy as f32);
            let norm = (fx * fx + fy * fy).sqrt();
            at.push(i as u32);
            dir.push((fx / norm, fy / norm));
        }
    }
    row_start.push(at.len() as u32);
    Edges {
        w,
        h,
        at,
        dir,
        row_start,
    }
}

/// The centre accumulator: every edge pixel votes along its gradient line, both ways (a ring is
/// dark on light or light on dark), from `min_r` to `max_r`; then smoothed by h.
fn centre_votes(e: &Edges, o: &CircleOptions) -> Vec<f32> {
    let (w, h) = (e.w, e.h);
    let mut acc = vec![0u16; w * h];
    let (r0, r1) = (o.min_r.max(1.0) as f32, o.max_r as f32);
    let steps = (r1 - r0).ceil().max(1.0) as usize + 1;
    for (k, &i) in e.at.iter().enumerate() {
        let (px, py) = ((i as usize % w) as f32 + 0.5, (i as usize / w) as f32 + 0.5);
        let (dx, dy) = e.dir[k];
        for s in [1.0f32, -1.0] {
            let (sx, sy) = (s * dx, s * dy);
            let mut cx = px + sx * r0;
            let mut cy = py + sy * r0;
            for _ in 0..steps {
                if cx < 0.0 || cy < 0.0 || cx >= w as f32 || cy >= h as f32 {
                    break;
                }
                let j = cy as usize * w + cx as usize;
                acc[j] = acc[j].saturating_add(1);
                cx += sx;
                cy += sy;
            }
        }
    }
    // A_s = A * h: h a Gaussian of σ = 1 (binomial [1 4 6 4 1] / 16 both ways).
    let n = threads();
    let mut tmp = vec![0u16; w * h];
    by_rows(&mut tmp, w, n, |y0, rows| {
        for (k, out) in rows.chunks_mut(w).enumerate() {
            let y = y0 + k;
            // × 16 kept: the row pass does not divide.
            let src = &acc[y * w..(y + 1) * w];
            let at = |i: isize| src[i.clamp(0, w as isize - 1) as usize] as u32;
            let edge = |x: usize| {
                let x = x as isize;
                (at(x - 2) + 4 * at(x - 1) + 6 * at(x) + 4 * at(x + 1) + at(x + 2))
                    .min(u16::MAX as u32) as u16
            };
            for x in (0..w.min(2)).chain(w.saturating_sub(2).max(2)..w) {
                out[x] = edge(x);
            }
            for x in 2..w.saturating_sub(2) {
                let v = src[x - 2] as u32
                    + 4 * src[x - 1] as u32
                    + 6 * src[x] as u32
                    + 4 * src[x + 1] as u32
                    + src[x + 2] as u32;
                out[x] = v.min(u16::MAX as u32) as u16;
            }
        }
    });
    let mut out = vec![0f32; w * h];
    by_rows(&mut out, w, n, |y0, rows| {
        for (k, o) in rows.chunks_mut(w).enumerate() {
            binomial_column(&tmp, w, h, y0 + k, |x, v| o[x] = v as f32 / 256.0);
        }
    });
    out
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

/// Local maxima of the smoothed accumulator above `floor`, strongest first.
fn peaks(acc: &[f32], w: usize, h: usize, floor: f32, radius: usize) -> Vec<(usize, usize, f32)> {
    let mut out = Vec::new();
    let r = radius as isize;
    for y in 1..h.saturating_sub(1) {
        for x in 1..w - 1 {
            let i = y * w + x;
            let v = acc[i];
            if v < floor
                || acc[i - 1] > v
                || acc[i + 1] > v
                || acc[i - w] > v
                || acc[i + w] > v
                || acc[i - w - 1] > v
                || acc[i - w + 1] > v
                || acc[i + w - 1] > v
                || acc[i + w + 1] > v
            {
                continue;
            }
            let mut best = true;
            'n: for dy in -r..=r {
                let yy = y as isize + dy;
                if yy < 0 || yy >= h as isize {
                    continue;
                }
                for dx in -r..=r {
                    let xx = x as isize + dx;
                    if xx < 0 || xx >= w as isize || (dx == 0 && dy == 0) {
                        continue;
                    }
                    let u = acc[yy as usize * w + xx as usize];
                    // Ties go to the first in raster order.
                    if u > v || (u == v && (dy < 0 || (dy == 0 && dx < 0))) {
                        best = false;
                        break 'n;
                    }
                }
            }
            if best {
                out.push((x, y, v));
            }
        }
    }
    out.sort_by(|a, b| b.2.total_cmp(&a.2));
    out
}

/// Radius votes at a centre: edge pixels within the radius range whose gradient points at (or
/// away from) it, by distance in quarter pixels.
struct RadiusVotes {
    bins: Vec<f32>,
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
        for k in start..b {
            let i = e.at[k];
            if i > xb {
                break;
            }
            let dxc = (i as usize % e.w) as f64 + 0.5 - cx;
            let d2 = dxc * dxc + dyc * dyc;
            if d2 < lo2 || d2 > hi2 || d2 < 1.0 {
                continue;
            }
            let d = d2.sqrt();
            let (gx, gy) = e.dir[k];
            let c = (gx * dxc as f32 + gy * dyc as f32) / d as f32;
            if c.abs() >= cos_tol {
                f(k, dxc, dyc, d, c);
            }
        }
    }
}

fn radius_votes(e: &Edges, o: &CircleOptions, cx: f64, cy: f64) -> RadiusVotes {
    let n = (o.max_r / RBIN).ceil() as usize + 2;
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
    RadiusVotes { bins, points }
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
        let dr = (0.02 * r).max(0.75);
        let span = (2.0 * dr / RBIN).ceil() as usize;
        let mut s = 0.0;
        for k in b.saturating_sub(span)..=(b + span).min(n - 1) {
            let rr = (k as f64 + 0.5) * RBIN;
            s += v.bins[k] as f64 * (-(rr - r).powi(2) / (2.0 * dr * dr)).exp();
        }
        // Normalised by the circumference: a fraction, comparable across radii.
        let score = s / (2.0 * std::f64::consts::PI * r);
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
    let half = GrayImage::from_fn(img.width() / 2, img.height() / 2, |x, y| {
        let p = |dx: u32, dy: u32| img.get_pixel(2 * x + dx, 2 * y + dy).0[0] as u16;
        image::Luma([((p(0, 0) + p(1, 0) + p(0, 1) + p(1, 1) + 2) / 4) as u8])
    });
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
            && !found
                .iter()
                .any(|g| (g.x - f.x).hypot(g.y - f.y) < o.min_distance)
        {
            found.push(f);
        }
    }
    found.sort_by(|a, b| b.score.total_cmp(&a.score));
    found
}

/// [`detect_circles`] at the picture's own resolution.
fn detect_full(img: &GrayImage, o: &CircleOptions) -> Vec<Circle> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w < 8 || h < 8 {
        return Vec::new();
    }
    let e = edges(img, o.edge_threshold);
    let acc = centre_votes(&e, o);
    // A circle of radius r whose edge is found over a fraction `min_score` gives ≈ 0.9·2πr·s
    // votes near its centre; h (σ = 1) spreads them over ≈ 2πσ² cells, and the directions
    // scatter: half of that is the floor.
    let floor = (0.9 * o.min_r * o.min_score * 0.5) as f32;
    let mut cands = peaks(&acc, w, h, floor.max(1.0), 2);
    // Votes converging on a point, not a plateau: straight edges (shafts, crossing bars) spread
    // their votes in bands; only a peak standing above its surroundings 4 px away is a centre.
    // An ellipse's normals do not all meet at its centre: its peak stands out less, so the
    // ellipse search takes candidates half as prominent.
    let contrast = |&(x, y, v): &(usize, usize, f32)| {
        let mut s = 0.0;
        let mut n = 0;
        for (dx, dy) in RING4 {
            let (xx, yy) = (x as isize + dx, y as isize + dy);
            if xx >= 0 && yy >= 0 && (xx as usize) < w && (yy as usize) < h {
                s += acc[yy as usize * w + xx as usize];
                n += 1;
            }
        }
        v - s / n.max(1) as f32
    };
    let need = if o.ellipses { 0.5 * CONTRAST } else { CONTRAST };
    cands.retain(|c| contrast(c) >= floor * need);

    let mut found: Vec<Circle> = Vec::new();
    let mut unexplained = Vec::new();
    for cand in cands.into_iter().take(4000) {
        let (x, y, _) = cand;
        let (mut cx, mut cy) = (x as f64 + 0.5, y as f64 + 0.5);
        if contrast(&cand) < floor * CONTRAST {
            if !found
                .iter()
                .any(|c| (c.x - cx).hypot(c.y - cy) < o.min_distance)
            {
                unexplained.push((cx, cy));
            }
            continue;
        }
        if found
            .iter()
            .any(|c| (c.x - cx).hypot(c.y - cy) < o.min_distance)
        {
            continue;
        }
        if o.ellipses {
            unexplained.push((cx, cy));
        }
        // Radius at the peak; the centre refined by the votes of that radius, once.
        let mut votes = radius_votes(&e, o, cx, cy);
        let Some((_, _, b)) = best_radius(&votes, o, None) else {
            continue;
        };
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
                votes = radius_votes(&e, o, cx, cy);
            }
        }
        let Some((r, density, _)) = best_radius(&votes, o, None) else {
            continue;
        };
        if density < o.min_score {
            continue;
        }
        let score = coverage(&e, o, cx, cy, r);
        if score < o.min_score {
            continue;
        }
        // A ring has a second edge at the same centre.
        let gap = (0.15 * r).max(2.0);
        let inner_r = best_radius(&votes, o, Some((r - gap, r + gap)))
            .filter(|&(r2, s, _)| s >= o.min_score && coverage(&e, o, cx, cy, r2) >= o.min_score)
            .map(|(r2, _, _)| r2);
        if found
            .iter()
            .any(|c| (c.x - cx).hypot(c.y - cy) < o.min_distance)
        {
            continue;
        }
        found.push(Circle {
            x: cx,
            y: cy,
            r,
            inner_r,
            score,
            ellipse: None,
        });
        if o.ellipses {
            unexplained.pop();
        }
    }
    // Tilted circles: a circle found may be an ellipse seen nearly round — the better fit wins;
    // then centres the circle test could not explain, fitted as ellipses.
    if o.ellipses {
        for c in found.iter_mut() {
            if let Some(el) = fit_ellipse(&e, o, c.x, c.y)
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
            if !kept
                .iter()
                .any(|k| (k.x - c.x).hypot(k.y - c.y) < o.min_distance)
            {
                kept.push(c);
            }
        }
        found = kept;
    }
    for (cx, cy) in unexplained.into_iter().take(60) {
        if found
            .iter()
            .any(|c| (c.x - cx).hypot(c.y - cy) < o.min_distance.max(0.5 * c.r))
        {
            continue;
        }
        if let Some(el) = fit_ellipse(&e, o, cx, cy)
            && !found
                .iter()
                .any(|c| (c.x - el.x).hypot(c.y - el.y) < o.min_distance)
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

/// The picture with its circles drawn: each boundary in red (a ring's second edge in orange),
/// the centre as a cross.
pub fn overlay(img: &GrayImage, circles: &[Circle]) -> image::RgbImage {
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
