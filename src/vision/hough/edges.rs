//! Edges: each band of rows blurred (binomial, 5 taps both ways), differentiated (Sobel) and
//! thinned to local maxima along the gradient, in strips of rows kept in cache.

use super::*;

/// Edge pixels: position and unit gradient.
pub(super) struct Edges {
    pub(super) w: usize,
    pub(super) h: usize,
    /// Pixel index of each edge pixel, in row order.
    pub(super) at: Vec<u32>,
    /// Unit gradient (x, y) of each.
    pub(super) dir: Vec<(f32, f32)>,
    /// First edge of each row (`h + 1` entries).
    pub(super) row_start: Vec<u32>,
}

/// `[1 4 6 4 1]` along a row: `out[x] = Σ taps · src[x + k − 2]`, the border replicated. The
/// values are at most 4095 (grey levels, or votes capped at [`VOTE_MAX`]), so 16 × that fits
/// `u16` and every step runs in eight lanes.
#[inline]
pub(super) fn binomial_row<S: Copy + Into<u16>>(src: &[S], out: &mut [u16]) {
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
pub(super) fn edge_band(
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
pub(super) const STRIP: usize = 64;

/// `[1 4 6 4 1]` across five rows, divided by 16 (so any `u16` rows give a `u16`).
#[inline]
pub(super) fn binomial_column5(rows: [&[u16]; 5], out: &mut [u16]) {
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
pub(super) fn sobel_row(r0: &[u16], r1: &[u16], r2: &[u16], om: &mut [u16]) {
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
pub(super) fn edges_and_votes(img: &GrayImage, o: &CircleOptions) -> (Edges, Vec<Vec<u16>>) {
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
