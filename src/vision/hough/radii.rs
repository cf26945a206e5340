//! Radii: at each centre, the edge pixels whose gradient points at it vote for their distance,
//! smoothed by a Gaussian of width growing with r; the peak is the radius, the fraction of the
//! circumference found as edge its score.

use super::*;

/// Radius votes at a centre: edge pixels within the radius range whose gradient points at (or
/// away from) it, by distance in quarter pixels.
pub(super) struct RadiusVotes {
    pub(super) bins: Vec<f32>,
    /// The bins smoothed by [`RadiusKernel`], each divided by its circumference.
    pub(super) smooth: Vec<f64>,
    /// Sums for the refined centre: for each bin, Σx, Σy of the voting pixels' centre estimates.
    pub(super) points: Vec<(f64, f64, f64)>,
}

pub(super) const RBIN: f64 = 0.25;

/// Visits the edge pixels between distances `lo` and `hi` of (cx, cy) whose gradient points at
/// (or away from) it within `cos_tol` (|cos| of the angle): `f(k, dx, dy, d, cos)` with `k` the
/// edge's index.
pub(super) fn in_band(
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
pub(super) struct RadiusKernel {
    pub(super) taps: Vec<(usize, Vec<f64>)>,
}

impl RadiusKernel {
    pub(super) fn new(o: &CircleOptions) -> Self {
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

pub(super) fn radius_votes(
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
pub(super) fn best_radius(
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
pub(super) fn coverage(e: &Edges, o: &CircleOptions, cx: f64, cy: f64, r: f64) -> f64 {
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
