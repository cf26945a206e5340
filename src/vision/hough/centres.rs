//! Centres: every edge pixel votes along its gradient line into its band's accumulator; the
//! accumulators are summed and smoothed by the point spread function row by row, and the peaks
//! found with their contrast, in strips.

use super::*;

/// The centre votes of edge pixels `at` (directions `dir`) into `acc` (`w` × `h`): each votes
/// along its gradient line, both ways (a ring is dark on light or light on dark), from `min_r`
/// to `max_r`, each cell counting up to [`VOTE_MAX`].
pub(super) fn vote(
    acc: &mut [u16],
    w: usize,
    h: usize,
    at: &[u32],
    dir: &[(f32, f32)],
    o: &CircleOptions,
) {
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
pub(super) const VOTE_MAX: u16 = 4095;

/// A peak of the smoothed centre accumulator.
#[derive(Debug, Clone, Copy)]
pub(super) struct Peak {
    pub(super) x: usize,
    pub(super) y: usize,
    /// Smoothed votes × 16.
    pub(super) v: u16,
    /// How far it stands above the mean of the sixteen cells 4 away ([`RING4`]), votes.
    pub(super) contrast: f32,
}

/// The peaks of the smoothed centre accumulator (`A_s = A * h`, h a Gaussian of σ = 1:
/// binomial `[1 4 6 4 1] / 16` both ways) of the sum of the accumulators `accs`: its local
/// maxima at or above `floor` (votes × 16; each the greatest within 2 cells, a tie going to
/// the first in raster order), strongest first. Bands of rows on up to [`threads`] threads,
/// strips of [`STRIP`] rows in each; the smoothed accumulator itself is never kept whole.
pub(super) fn smooth_and_peaks(accs: &[Vec<u16>], w: usize, h: usize, floor: u16) -> Vec<Peak> {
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
pub(super) fn smooth_band(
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
pub(super) const CONTRAST: f32 = 2.0;

/// Sixteen points 4 px around a centre.
pub(super) const RING4: [(isize, isize); 16] = [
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
