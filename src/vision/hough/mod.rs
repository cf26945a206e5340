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
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the picture's own width and height, and every table is sized from them; `fuzz/` drives arbitrary pictures through this code (the `barcodes` and `identify` targets)"
)]

mod centres;
mod edges;
mod ellipses;
mod radii;

use image::GrayImage;

use centres::*;
use edges::*;
use ellipses::*;
use radii::*;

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

/// `f(y0, y1)` for the bands of rows of a `w` × `h` picture, one a thread (the first on the
/// calling one), up to [`threads`] of them; one band when the picture is small (a gripper
/// camera's, a window around one circle: spawning would cost more than the work). The results
/// in band order.
pub(super) fn by_bands<T: Send>(
    w: usize,
    h: usize,
    f: impl Fn(usize, usize) -> T + Sync,
) -> Vec<T> {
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
pub(super) fn par_map<T: Sync, R: Send>(
    items: &[T],
    parallel: bool,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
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
pub(super) fn threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(4))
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
