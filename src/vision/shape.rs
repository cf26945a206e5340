//! Instruments by their shape: an instrument cut out of a photograph on a plain background
//! ([`segment`], what `errand templates add` stores), and a part of a picture matched against
//! the library's templates by silhouette and grey level ([`Matcher`]), for an instrument whose
//! code cannot be read.
//!
//! A match places a template's foreground pixels (a grid of samples) on the picture by a pose
//! (angle, scale, translation, and a mirror for photographs whose side is not known) and scores
//! it by two things: how well the silhouettes agree — the intersection over union of the
//! template and the region, where template pixels on something known to lie on top (another
//! instrument) count neither way — and the grey levels' normalised correlation over the
//! samples on the region (the code's square left out: a smudge covers it). The search runs a
//! coarse grid of poses (angles around the region's long axis when it is elongated, all
//! angles when it is not, slid along the template's axis), then refines the best few.
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices are checked against the picture's width and height before every access; tables are sized from them"
)]

use image::{GrayImage, RgbImage};

use super::bitmask::Mask;
use super::geometry::{Affine, Pose4};

/// A region of a picture to identify: the pixels it holds, what is known to lie over the
/// instrument (those pixels are neither for nor against a template), and the grey picture.
pub struct Region<'a> {
    /// The grey picture.
    pub grey: &'a GrayImage,
    /// The region's pixels.
    pub inside: &'a Mask,
    /// Pixels where a template may lie unseen (under a known instrument).
    pub hidden: Option<&'a Mask>,
}

/// One template side prepared for matching: its foreground pixels as samples.
#[derive(Debug, Clone)]
pub struct Model {
    /// Every foreground pixel's centre, relative to the template's centre, with its grey level
    /// and whether it lies in the code's square.
    samples: Vec<Sample>,
    /// Every `coarse_step`-th sample on a grid, for the coarse search.
    coarse: Vec<Sample>,
    /// A finer grid (at most about 1500 samples) for refining.
    fine: Vec<Sample>,
    /// Foreground pixels.
    area: f64,
    /// Direction of the long axis (radians) and length along it, template pixels.
    axis: f64,
    length: f64,
    /// Offset of the silhouette's centroid from the template's centre.
    centroid: [f64; 2],
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    p: [f32; 2],
    grey: f32,
    code: bool,
    /// A background pixel in a band around the silhouette: the region should not be there
    /// (a template too short or too thin for it).
    ring: bool,
}

/// The band around a silhouette whose pixels are its ring samples: farther than the first
/// and at most the second distance (template pixels).
const RING: (usize, usize) = (5, 12);

impl Model {
    /// The model of a template on black (0 = background); `code` is the code's quadrilateral
    /// (template pixels) when it has one.
    pub fn of(image: &GrayImage, code: Option<&[[f64; 2]; 4]>) -> Model {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let c = [w as f64 / 2.0, h as f64 / 2.0];
        let raw = image.as_raw();
        // The canvas: the template with a margin for the ring around it.
        let m = RING.1;
        let (cw, ch) = (w + 2 * m, h + 2 * m);
        let mut fg = vec![false; cw * ch];
        for y in 0..h {
            for x in 0..w {
                fg[(y + m) * cw + x + m] = raw[y * w + x] > 0;
            }
        }
        let near = super::raster::dilate(&fg, cw, ch, RING.0);
        let far = super::raster::dilate(&fg, cw, ch, RING.1);
        let mut samples = Vec::new();
        let mut coarse = Vec::new();
        let mut fine = Vec::new();
        let area_px = raw.iter().filter(|&&v| v > 0).count().max(1);
        // A coarse grid of about 120 samples, a fine one of about 1500.
        let step = ((area_px as f64 / 120.0).sqrt().floor() as usize).max(1);
        let fine_step = ((area_px as f64 / 1500.0).sqrt().floor() as usize).max(1);
        for y in 0..ch {
            for x in 0..cw {
                let i = y * cw + x;
                let ring = far[i] && !near[i];
                if !fg[i] && !ring {
                    continue;
                }
                let q = [x as f64 - m as f64 + 0.5, y as f64 - m as f64 + 0.5];
                let s = Sample {
                    p: [(q[0] - c[0]) as f32, (q[1] - c[1]) as f32],
                    grey: if ring {
                        0.0
                    } else {
                        f32::from(raw[(y - m) * w + x - m])
                    },
                    code: !ring && code.is_some_and(|quad| super::datamatrix::inside_quad(quad, q)),
                    ring,
                };
                if !ring {
                    samples.push(s);
                }
                // (The ring on half the coarse grid: it only needs to say "too short".)
                let rs = if ring { 2 * step } else { step };
                if x % rs == 0 && y % rs == 0 {
                    coarse.push(s);
                }
                if x % fine_step == 0 && y % fine_step == 0 {
                    fine.push(s);
                }
            }
        }
        let (centroid, axis, length, _) = moments(
            samples
                .iter()
                .map(|s| [f64::from(s.p[0]), f64::from(s.p[1])]),
        );
        // The coarse samples in a scattered order, so that the first few are a fair sample of
        // all: a placement that fits badly is given up after them.
        coarse.sort_by_key(|s| {
            let (x, y) = ((s.p[0] + 4096.0) as u32, (s.p[1] + 4096.0) as u32);
            (x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663)).wrapping_mul(2_654_435_761)
        });
        Model {
            fine,
            samples,
            coarse,
            area: area_px as f64,
            axis,
            length,
            centroid,
        }
    }

    /// Foreground pixels.
    pub fn area(&self) -> f64 {
        self.area
    }
}

/// Centroid, long axis direction, length along it, and the ratio of the short to the long
/// axis's spread (0 a line, 1 a disc) of a set of points.
fn moments(points: impl Iterator<Item = [f64; 2]> + Clone) -> ([f64; 2], f64, f64, f64) {
    let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for p in points.clone() {
        n += 1.0;
        sx += p[0];
        sy += p[1];
    }
    if n == 0.0 {
        return ([0.0, 0.0], 0.0, 0.0, 1.0);
    }
    let (cx, cy) = (sx / n, sy / n);
    let (mut xx, mut yy, mut xy) = (0.0, 0.0, 0.0);
    for p in points.clone() {
        let (dx, dy) = (p[0] - cx, p[1] - cy);
        xx += dx * dx;
        yy += dy * dy;
        xy += dx * dy;
    }
    let axis = 0.5 * (2.0 * xy).atan2(xx - yy);
    let (c, s) = (axis.cos(), axis.sin());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in points {
        let u = (p[0] - cx) * c + (p[1] - cy) * s;
        lo = lo.min(u);
        hi = hi.max(u);
    }
    let tr = xx + yy;
    let det = xx * yy - xy * xy;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(0.0));
    let ratio = if l1 > 0.0 { (l2 / l1).sqrt() } else { 1.0 };
    ([cx, cy], axis, hi - lo, ratio)
}

/// A pose of a model on the picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Where the template's centre lands, picture pixels.
    pub x: f64,
    /// See `x`.
    pub y: f64,
    /// Rotation, radians.
    pub angle: f64,
    /// Picture pixels per template pixel.
    pub scale: f64,
    /// Whether the template is mirrored (left–right) before it is turned.
    pub mirror: bool,
}

impl Placement {
    /// Template pixels → picture pixels.
    pub fn affine(&self, template: &GrayImage) -> Affine {
        let c = [
            template.width() as f64 / 2.0,
            template.height() as f64 / 2.0,
        ];
        let a = Affine::from_pose(
            &Pose4 {
                x: self.x,
                y: self.y,
                angle: self.angle,
                scale: self.scale,
            },
            c,
        );
        if !self.mirror {
            return a;
        }
        // Mirror about the template's vertical centre line first: x → 2c − x.
        let m = a.0;
        Affine([
            [-m[0][0], m[0][1], m[0][2] + 2.0 * c[0] * m[0][0]],
            [-m[1][0], m[1][1], m[1][2] + 2.0 * c[0] * m[1][0]],
        ])
    }
}

/// How well a placement explains a region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// The silhouettes' intersection over union (hidden pixels left out).
    pub overlap: f64,
    /// Normalised correlation of grey levels where the template lies on the region, −1…1.
    pub grey: f64,
    /// The two together, 0…1: what the search maximises.
    pub total: f64,
}

struct RegionStats {
    area: f64,
    /// The region dilated by a few pixels: what the coarse search scores against, so that a
    /// pose a grid step off still counts.
    near: Mask,
    centroid: [f64; 2],
    axis: f64,
    length: f64,
    roundness: f64,
}

/// How far (pixels) the coarse search's region reaches beyond the region.
const COARSE_SLACK: usize = 4;

fn stats_of(inside: &Mask) -> RegionStats {
    let mut pts = Vec::new();
    for y in inside.stored_rows() {
        for (a, b) in inside.runs(y) {
            for x in a..b {
                pts.push([x as f64 + 0.5, y as f64 + 0.5]);
            }
        }
    }
    let (centroid, axis, length, roundness) = moments(pts.iter().copied());
    let near = inside.dilated(COARSE_SLACK);
    RegionStats {
        near,
        area: pts.len() as f64,
        centroid,
        axis,
        length,
        roundness,
    }
}

/// Scores `model` placed by `pl` on `region`, with `samples` (each standing for `weight`
/// template pixels).
fn score(
    region: &Region,
    rs: &RegionStats,
    samples: &[Sample],
    pl: &Placement,
    coarse: bool,
) -> Score {
    let inside = if coarse { &rs.near } else { region.inside };
    let w = region.grey.width() as usize;
    let (wf, hf) = (region.grey.width() as f32, region.grey.height() as f32);
    let (c, s) = (pl.angle.cos() as f32, pl.angle.sin() as f32);
    let k = pl.scale as f32;
    let (tx, ty) = (pl.x as f32, pl.y as f32);
    let mx = if pl.mirror { -1.0f32 } else { 1.0 };
    let raw = region.grey.as_raw();
    let (mut n_in, mut n_out, mut n_ring) = (0usize, 0usize, 0usize);
    let (mut sa, mut sb, mut saa, mut sbb, mut sab, mut ng) = (0f64, 0f64, 0f64, 0f64, 0f64, 0f64);
    for smp in samples {
        let px = smp.p[0] * mx;
        let py = smp.p[1];
        let x = tx + k * (c * px - s * py);
        let y = ty + k * (s * px + c * py);
        // (Off the picture to the left or above, or not a number: outside. Else truncation is
        // the floor, without a call to floorf.)
        if !(x >= 0.0 && y >= 0.0) || x >= wf || y >= hf {
            n_out += usize::from(!smp.ring);
            continue;
        }
        let (xu, yu) = (x as usize, y as usize);
        if smp.ring {
            if inside.get(xu, yu) {
                n_ring += 1;
            }
            continue;
        }
        if inside.get(xu, yu) {
            n_in += 1;
            if !smp.code && !coarse {
                let a = f64::from(smp.grey);
                let b = f64::from(raw[yu * w + xu]);
                sa += a;
                sb += b;
                saa += a * a;
                sbb += b * b;
                sab += a * b;
                ng += 1.0;
            }
        } else if region.hidden.is_some_and(|m| m.get(xu, yu)) {
            // Under something on top: neither for nor against.
        } else {
            n_out += 1;
        }
    }
    // The silhouettes' intersection over their union near the template: the template's
    // pixels on the region, over those plus its pixels off the region plus the region's
    // pixels in the band around it.
    let overlap = n_in as f64 / (n_in + n_out + n_ring).max(1) as f64;
    let grey = if ng > 8.0 {
        let va = saa - sa * sa / ng;
        let vb = sbb - sb * sb / ng;
        if va > 1e-6 && vb > 1e-6 {
            (sab - sa * sb / ng) / (va * vb).sqrt()
        } else {
            0.0
        }
    } else {
        0.0
    };
    Score {
        overlap,
        grey,
        total: overlap * (0.6 + 0.4 * grey.max(0.0)),
    }
}

/// [`score`] of the coarse search, `None` when the first samples already say it falls below
/// `bar`.
fn coarse_score(
    region: &Region,
    rs: &RegionStats,
    samples: &[Sample],
    pl: &Placement,
    bar: f64,
) -> Option<Score> {
    const FIRST: usize = 40;
    if bar > 0.0 && samples.len() > 2 * FIRST {
        let (head, _) = samples.split_at(FIRST);
        if score(region, rs, head, pl, true).overlap < bar {
            return None;
        }
    }
    Some(score(region, rs, samples, pl, true))
}

/// What a search tries: scales (relative to the expected one) and whether mirrored
/// templates are allowed.
#[derive(Debug, Clone)]
pub struct Search {
    /// The expected scale: picture pixels per template pixel.
    pub scale: f64,
    /// How far the scale may stray from it (relative), e.g. 0.12.
    pub scale_tolerance: f64,
    /// Whether a template may lie mirrored (a photograph's side is not known).
    pub mirror: bool,
}

/// The best placement of one model on a region.
#[derive(Debug, Clone, Copy)]
pub struct Fit {
    /// The placement.
    pub placement: Placement,
    /// Its score.
    pub score: Score,
}

/// The best placement of `model` on `region`.
pub fn fit(region: &Region, model: &Model, search: &Search) -> Option<Fit> {
    let rs = stats_of(region.inside);
    fit_with(region, &rs, model, search)
}

fn fit_with(region: &Region, rs: &RegionStats, model: &Model, search: &Search) -> Option<Fit> {
    refine(region, rs, model, search, coarse(region, rs, model, search))
}

/// The coarse search's best few placements of `model`.
fn coarse(region: &Region, rs: &RegionStats, model: &Model, search: &Search) -> Vec<Fit> {
    if rs.area < 1.0 || model.samples.is_empty() {
        return Vec::new();
    }
    // Angles: around the region's long axis (either way round) when it is elongated, else all.
    // (A turn by `a` takes the template's own axis to the region's.)
    let elongated = rs.roundness < 0.3;
    let angles_for = |mirror: bool| -> Vec<f64> {
        let mut angles = Vec::new();
        if elongated {
            let turn = rs.axis - mirror_angle(model.axis, mirror);
            for base in [turn, turn + std::f64::consts::PI] {
                for d in -4..=4 {
                    angles.push(base + f64::from(d) * 3f64.to_radians());
                }
            }
        } else {
            for d in 0..48 {
                angles.push(f64::from(d) * 7.5f64.to_radians());
            }
        }
        angles
    };
    let mirrors: &[bool] = if search.mirror {
        &[false, true]
    } else {
        &[false]
    };
    let k = search.scale;
    let mut best: Vec<Fit> = Vec::new();
    let keep = 2;
    for &mirror in mirrors {
        let mxs = if mirror { -1.0 } else { 1.0 };
        for a in angles_for(mirror) {
            // The template's axis direction in the picture when turned by `a`.
            let ta = mirror_angle(model.axis, mirror) + a;
            let (ca, sa) = (ta.cos(), ta.sin());
            // Centre so that the silhouette's centroid lands on the region's, then slid along
            // the axis (an occluded instrument shows only part of itself) and across it.
            let cen = [model.centroid[0] * mxs, model.centroid[1]];
            let (c, s) = (a.cos(), a.sin());
            let off = [k * (c * cen[0] - s * cen[1]), k * (s * cen[0] + c * cen[1])];
            let base = [rs.centroid[0] - off[0], rs.centroid[1] - off[1]];
            let slide = (0.5 * (model.length * k - rs.length)).max(0.0) + 4.0;
            let step = (model.length * k / 30.0).max(4.0);
            let n_along = ((slide / step).ceil() as i64).min(15);
            for i in -n_along..=n_along {
                let u = i as f64 * step;
                let pl = Placement {
                    x: base[0] + u * ca,
                    y: base[1] + u * sa,
                    angle: a,
                    scale: k,
                    mirror,
                };
                // Given up early when far below the placements kept so far.
                let bar = if best.len() >= keep {
                    best.last().map_or(0.0, |f| f.score.total) - 0.15
                } else {
                    0.0
                };
                if let Some(sc) = coarse_score(region, rs, &model.coarse, &pl, bar) {
                    push_best(
                        &mut best,
                        Fit {
                            placement: pl,
                            score: sc,
                        },
                        keep,
                    );
                }
            }
        }
    }
    best
}

/// The best of `starts` refined on the fine samples: hill climbing over angle, position and
/// scale.
fn refine(
    region: &Region,
    rs: &RegionStats,
    model: &Model,
    search: &Search,
    starts: Vec<Fit>,
) -> Option<Fit> {
    let samples = &model.fine;
    let k = search.scale;
    let lo = k * (1.0 - search.scale_tolerance);
    let hi = k * (1.0 + search.scale_tolerance);
    let mut out: Option<Fit> = None;
    for f in starts {
        let mut cur = Fit {
            placement: f.placement,
            score: score(region, rs, samples, &f.placement, false),
        };
        for (da, dt, ds) in [(2.0f64, 3.0, 0.04), (1.0, 1.5, 0.02), (0.5, 0.75, 0.01)] {
            loop {
                let mut moved = false;
                let p = cur.placement;
                let tries = [
                    Placement {
                        angle: p.angle + da.to_radians(),
                        ..p
                    },
                    Placement {
                        angle: p.angle - da.to_radians(),
                        ..p
                    },
                    Placement { x: p.x + dt, ..p },
                    Placement { x: p.x - dt, ..p },
                    Placement { y: p.y + dt, ..p },
                    Placement { y: p.y - dt, ..p },
                    Placement {
                        scale: (p.scale * (1.0 + ds)).min(hi),
                        ..p
                    },
                    Placement {
                        scale: (p.scale * (1.0 - ds)).max(lo),
                        ..p
                    },
                ];
                for t in tries {
                    let sc = score(region, rs, samples, &t, false);
                    if sc.total > cur.score.total + 1e-9 {
                        cur = Fit {
                            placement: t,
                            score: sc,
                        };
                        moved = true;
                    }
                }
                if !moved {
                    break;
                }
            }
        }
        if out.is_none_or(|o| cur.score.total > o.score.total) {
            out = Some(cur);
        }
    }
    out
}

fn mirror_angle(a: f64, mirror: bool) -> f64 {
    if mirror { std::f64::consts::PI - a } else { a }
}

fn push_best(best: &mut Vec<Fit>, f: Fit, keep: usize) {
    // Keep distinct poses: a near duplicate of a kept one replaces it only when better.
    for b in best.iter_mut() {
        let close = (b.placement.x - f.placement.x).hypot(b.placement.y - f.placement.y) < 6.0
            && angle_gap(b.placement.angle, f.placement.angle) < 8f64.to_radians()
            && b.placement.mirror == f.placement.mirror;
        if close {
            if f.score.total > b.score.total {
                *b = f;
            }
            return;
        }
    }
    best.push(f);
    best.sort_by(|a, b| b.score.total.total_cmp(&a.score.total));
    best.truncate(keep);
}

fn angle_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

/// One candidate for a region: which model, where, how well.
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    /// Index of the model in the list given.
    pub model: usize,
    /// Its best fit.
    pub fit: Fit,
}

/// How many models the coarse search passes on to be refined.
const REFINED: usize = 6;

/// The best fits on `region`, best first (on the picture's threads): every model coarsely,
/// the best [`REFINED`] of them refined.
pub fn rank(region: &Region, models: &[&Model], search: &Search) -> Vec<Candidate> {
    rank_if(region, models, search, |_| true, 0.0)
}

/// [`rank`], given up (nothing) when no `wanted` model's coarse fit reaches `floor`, or when the
/// coarse search's best model is not `wanted`: a caller that could only use some models' fits,
/// and only good ones, saves the rest of the search. (The coarse score counts a few pixels of
/// slack as on the region, so it is no lower than the refined one of the same pose.)
pub fn rank_if(
    region: &Region,
    models: &[&Model],
    search: &Search,
    wanted: impl Fn(usize) -> bool + Sync,
    floor: f64,
) -> Vec<Candidate> {
    let rs = stats_of(region.inside);
    // The wanted models first: if none comes near, the others need not be tried.
    let mine: Vec<usize> = (0..models.len()).filter(|&i| wanted(i)).collect();
    let first = super::threads::map(mine.len(), |j| coarse(region, &rs, models[mine[j]], search));
    let best_wanted = first
        .iter()
        .flat_map(|s| s.iter().map(|f| f.score.overlap))
        .fold(0.0, f64::max);
    // (A total is at most its overlap, and the coarse overlap is no lower than the refined.)
    if best_wanted < floor {
        return Vec::new();
    }
    let rest = super::threads::map(models.len(), |i| {
        if wanted(i) {
            Vec::new()
        } else {
            coarse(region, &rs, models[i], search)
        }
    });
    let mut starts = rest;
    for (j, s) in mine.iter().zip(first) {
        starts[*j] = s;
    }
    let mut order: Vec<(usize, f64)> = starts
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.first().map(|f| (i, f.score.total)))
        .collect();
    order.sort_by(|a, b| b.1.total_cmp(&a.1));
    if order.first().is_none_or(|&(i, _)| !wanted(i)) {
        return Vec::new();
    }
    order.truncate(REFINED);
    let fits = super::threads::map(order.len(), |j| {
        let i = order[j].0;
        let first = starts[i].iter().take(1).copied().collect();
        refine(region, &rs, models[i], search, first).map(|fit| Candidate { model: i, fit })
    });
    let mut out: Vec<Candidate> = fits.into_iter().flatten().collect();
    out.sort_by(|a, b| b.fit.score.total.total_cmp(&a.fit.score.total));
    out
}

/// Each side of `lib` alone on black, matched against every side: per side, the instrument
/// that fit it best, its own side's confidence, and the best other instrument with its score.
pub fn self_matches(lib: &super::library::Library) -> Vec<SelfMatch> {
    let sides = lib.side_indices();
    let models: Vec<&Model> = sides
        .iter()
        .map(|&(i, s)| lib.instruments[i].sides[s].model())
        .collect();
    let search = Search {
        scale: 1.0,
        scale_tolerance: 0.12,
        mirror: false,
    };
    let mut out = Vec::new();
    for (k, &(i, s)) in sides.iter().enumerate() {
        let side = &lib.instruments[i].sides[s];
        let m = 24;
        let (w, h) = (
            side.image.width() as usize + 2 * m,
            side.image.height() as usize + 2 * m,
        );
        let mut grey = GrayImage::new(w as u32, h as u32);
        image::imageops::overlay(&mut grey, &side.image, m as i64, m as i64);
        let inside = mask_of(&side.image, m, m, w, h);
        let region = Region {
            grey: &grey,
            inside: &inside,
            hidden: None,
        };
        let ranked = rank(&region, &models, &search);
        let own = ranked
            .iter()
            .find(|c| c.model == k)
            .map_or(0.0, |c| c.fit.score.total);
        let other = ranked
            .iter()
            .find(|c| sides[c.model].0 != i)
            .map(|c| (sides[c.model], c.fit.score.total));
        out.push(SelfMatch {
            side: (i, s),
            winner: ranked.first().map(|c| sides[c.model].0),
            confidence: confidence(own, other.map_or(0.0, |o| o.1)),
            other: other.map(|o| o.0),
        });
    }
    out
}

/// One side of a library matched against all (see [`self_matches`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SelfMatch {
    /// Instrument and side index.
    pub side: (usize, usize),
    /// The instrument whose side fit it best.
    pub winner: Option<usize>,
    /// How sure its own side was against the best other instrument.
    pub confidence: f64,
    /// The best other instrument and its side.
    pub other: Option<(usize, usize)>,
}

/// Which instruments of `lib` are told apart by shape (see
/// [`Library::shape_distinct`](super::library::Library::shape_distinct)).
pub fn distinct(lib: &super::library::Library, min_confidence: f64) -> Vec<bool> {
    let mut ok = vec![true; lib.instruments.len()];
    for m in self_matches(lib) {
        let (i, _) = m.side;
        if m.winner != Some(i) || m.confidence < min_confidence {
            // This side is not surely its own: neither it nor what it looks like may be named
            // by shape.
            ok[i] = false;
            if let Some(w) = m.winner {
                ok[w] = false;
            }
            if let Some((o, _)) = m.other {
                ok[o] = false;
            }
        }
    }
    ok
}

/// How sure a best candidate is, 0…1, from its own score and the best score of a candidate
/// that would mean something else (another instrument): a good fit that nothing else comes
/// near is sure; two instruments that fit alike are not, however well.
pub fn confidence(best: f64, other: f64) -> f64 {
    if best <= 0.0 {
        return 0.0;
    }
    let fit = (best / 0.75).min(1.0);
    let lead = ((best - other.max(0.0)) / best / 0.15).clamp(0.0, 1.0);
    fit * lead
}

/// An instrument cut out of a photograph.
#[derive(Debug, Clone)]
pub struct Cutout {
    /// The instrument on black (0 = background), cropped to it with a small margin.
    pub template: GrayImage,
    /// Its box in the photograph: x0, y0, x1, y1 (pixels, end exclusive).
    pub bbox: (usize, usize, usize, usize),
    /// Its pixels.
    pub area_px: usize,
}

/// Why a photograph gives no template.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    /// Nothing stands out from the background.
    Nothing,
    /// More than one instrument (or a large second object).
    Several(usize),
    /// The instrument reaches the picture's edge.
    CutOff(&'static str),
    /// Too much of the picture differs from the background to tell the instrument from it.
    Background(f64),
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::Nothing => write!(
                f,
                "no instrument stands out from the background (is it in the picture, on a plain background?)"
            ),
            Refusal::Several(n) => write!(
                f,
                "it shows {n} separate objects: photograph one instrument at a time"
            ),
            Refusal::CutOff(edge) => write!(
                f,
                "the instrument is cut off at the {edge} edge: photograph all of it, with background around it"
            ),
            Refusal::Background(share) => write!(
                f,
                "{:.0} % of the picture differs from the background: use a plain background, evenly lit",
                share * 100.0
            ),
        }
    }
}

/// Cuts the one instrument out of a photograph on a plain (dark or light) background.
///
/// The background is what a median over a wide window sees (it follows slow changes of light);
/// the instrument is what departs from it in brightness, colour or edges by much more than the
/// background's own scatter; the largest connected piece, closed over small gaps, is it.
pub fn segment(photo: &RgbImage) -> Result<Cutout, Refusal> {
    let (w, h) = (photo.width() as usize, photo.height() as usize);
    if w < 16 || h < 16 {
        return Err(Refusal::Nothing);
    }
    let px = photo.as_raw();
    let grey: Vec<f32> = (0..w * h)
        .map(|i| {
            let p = &px[i * 3..i * 3 + 3];
            0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])
        })
        .collect();
    let sat: Vec<f32> = (0..w * h)
        .map(|i| {
            let p = &px[i * 3..i * 3 + 3];
            f32::from(*p.iter().max().unwrap_or(&0)) - f32::from(*p.iter().min().unwrap_or(&0))
        })
        .collect();
    // Work on pictures of about 400 pixels across: larger photos are reduced first.
    let f = (w.max(h) / 420).max(1);
    let (sw, sh) = (w / f, h / f);
    let reduce = |v: &[f32]| -> Vec<f32> {
        let mut out = vec![0f32; sw * sh];
        for y in 0..sh {
            for x in 0..sw {
                let mut s = 0.0;
                for dy in 0..f {
                    for dx in 0..f {
                        s += v[(y * f + dy) * w + x * f + dx];
                    }
                }
                out[y * sw + x] = s / (f * f) as f32;
            }
        }
        out
    };
    let (g, sa) = (reduce(&grey), reduce(&sat));
    let bg = background(&g, sw, sh);
    let sbg = background(&sa, sw, sh);
    let dev: Vec<f32> = g.iter().zip(&bg).map(|(a, b)| a - b).collect();
    let mad = median(&mut dev.iter().map(|d| d.abs()).collect::<Vec<_>>()).max(0.5);
    let grad: Vec<f32> = (0..sw * sh)
        .map(|i| {
            let (x, y) = (i % sw, i / sw);
            if x == 0 || y == 0 || x + 1 >= sw || y + 1 >= sh {
                return 0.0;
            }
            let at = |dx: isize, dy: isize| {
                g[(y as isize + dy) as usize * sw + (x as isize + dx) as usize]
            };
            let gx =
                at(1, -1) + 2.0 * at(1, 0) + at(1, 1) - at(-1, -1) - 2.0 * at(-1, 0) - at(-1, 1);
            let gy =
                at(-1, 1) + 2.0 * at(0, 1) + at(1, 1) - at(-1, -1) - 2.0 * at(0, -1) - at(1, -1);
            gx.hypot(gy)
        })
        .collect();
    let gmed = median(&mut grad.clone()).max(0.5);
    let mut fg: Vec<bool> = (0..sw * sh)
        .map(|i| dev[i].abs() > 6.0 * mad || grad[i] > 6.0 * gmed || sa[i] - sbg[i] > 25.0)
        .collect();
    fg = dilate(&erode(&fg, sw, sh, 1), sw, sh, 1);
    fg = erode(&dilate(&fg, sw, sh, 3), sw, sh, 3);
    let share = fg.iter().filter(|&&b| b).count() as f64 / (sw * sh) as f64;
    if share > 0.35 {
        return Err(Refusal::Background(share));
    }
    // Pieces a few pixels apart are one object (a thin instrument's parts can come apart at
    // low contrast): grouped on a dilated copy, each group's own pixels counted.
    let reach = (sw.max(sh) / 60).max(2);
    let groups = components(&dilate(&fg, sw, sh, reach), sw, sh);
    let comps: Vec<Vec<usize>> = groups
        .into_iter()
        .map(|g| g.into_iter().filter(|&i| fg[i]).collect())
        .collect();
    let min_area = ((sw * sh) as f64 * 0.002).max(20.0) as usize;
    // An object has edges: a band of light or shade on the table departs from the median
    // as much, but softly.
    let edged = |c: &Vec<usize>| {
        let n = c.iter().filter(|&&i| grad[i] > 6.0 * gmed).count();
        n * 8 >= c.len()
    };
    let mut big: Vec<&Vec<usize>> = comps
        .iter()
        .filter(|c| c.len() >= min_area && edged(c))
        .collect();
    big.sort_by_key(|c| std::cmp::Reverse(c.len()));
    let Some(main) = big.first() else {
        return Err(Refusal::Nothing);
    };
    // A second object counts when it is a good part of the first's size and shaped like an
    // instrument (long and thin); a blob of shadow or a stain is not one.
    let n = big
        .iter()
        .filter(|c| {
            let (.., roundness) = moments(c.iter().map(|&i| [(i % sw) as f64, (i / sw) as f64]));
            c.len() * 10 >= main.len() * 3 && (roundness < 0.45 || c.len() >= main.len() / 2)
        })
        .count();
    if n > 1 {
        return Err(Refusal::Several(n));
    }
    let (mut x0, mut y0, mut x1, mut y1) = (sw, sh, 0, 0);
    for &i in main.iter() {
        let (x, y) = (i % sw, i / sw);
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x + 1);
        y1 = y1.max(y + 1);
    }
    let edge = if x0 == 0 {
        Some("left")
    } else if y0 == 0 {
        Some("top")
    } else if x1 >= sw {
        Some("right")
    } else if y1 >= sh {
        Some("bottom")
    } else {
        None
    };
    if let Some(e) = edge {
        return Err(Refusal::CutOff(e));
    }
    // Back to the photograph's own pixels, with a margin of 4.
    let mut mask = vec![false; sw * sh];
    for &i in main.iter() {
        mask[i] = true;
    }
    let (bx0, by0) = ((x0 * f).saturating_sub(4), (y0 * f).saturating_sub(4));
    let (bx1, by1) = ((x1 * f + 4).min(w), (y1 * f + 4).min(h));
    let (tw, th) = (bx1 - bx0, by1 - by0);
    let mut t = GrayImage::new(tw as u32, th as u32);
    let mut area = 0;
    for y in by0..by1 {
        for x in bx0..bx1 {
            let (rx, ry) = ((x / f).min(sw - 1), (y / f).min(sh - 1));
            if mask[ry * sw + rx] {
                let v = grey[y * w + x].round().clamp(1.0, 255.0) as u8;
                t.put_pixel((x - bx0) as u32, (y - by0) as u32, image::Luma([v]));
                area += 1;
            }
        }
    }
    Ok(Cutout {
        template: t,
        bbox: (bx0, by0, bx1, by1),
        area_px: area,
    })
}

/// The background under a picture: medians over 15×15 blocks of a quarter-size copy, spread
/// back smoothly.
fn background(v: &[f32], w: usize, h: usize) -> Vec<f32> {
    let q = 4;
    let (qw, qh) = (w.div_ceil(q), h.div_ceil(q));
    let mut small = vec![0f32; qw * qh];
    for y in 0..qh {
        for x in 0..qw {
            let (mut s, mut n) = (0.0, 0.0);
            for yy in y * q..((y + 1) * q).min(h) {
                for xx in x * q..((x + 1) * q).min(w) {
                    s += v[yy * w + xx];
                    n += 1.0;
                }
            }
            small[y * qw + x] = s / n;
        }
    }
    let r = 7isize;
    let mut med = vec![0f32; qw * qh];
    let mut buf = Vec::with_capacity(225);
    for y in 0..qh as isize {
        for x in 0..qw as isize {
            buf.clear();
            for yy in (y - r).max(0)..=(y + r).min(qh as isize - 1) {
                for xx in (x - r).max(0)..=(x + r).min(qw as isize - 1) {
                    buf.push(small[yy as usize * qw + xx as usize]);
                }
            }
            med[y as usize * qw + x as usize] = median(&mut buf);
        }
    }
    // Bilinear back to full size.
    let mut out = vec![0f32; w * h];
    for y in 0..h {
        let fy = ((y as f32 + 0.5) / q as f32 - 0.5).clamp(0.0, (qh - 1) as f32);
        let (y0, ty) = (fy.floor() as usize, fy - fy.floor());
        let y1 = (y0 + 1).min(qh - 1);
        for x in 0..w {
            let fx = ((x as f32 + 0.5) / q as f32 - 0.5).clamp(0.0, (qw - 1) as f32);
            let (x0, tx) = (fx.floor() as usize, fx - fx.floor());
            let x1 = (x0 + 1).min(qw - 1);
            let a = med[y0 * qw + x0] * (1.0 - tx) + med[y0 * qw + x1] * tx;
            let b = med[y1 * qw + x0] * (1.0 - tx) + med[y1 * qw + x1] * tx;
            out[y * w + x] = a * (1.0 - ty) + b * ty;
        }
    }
    out
}

fn median(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
    *m
}

fn dilate(m: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    super::raster::dilate(m, w, h, r)
}

fn erode(m: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    if r == 0 {
        return m.to_vec();
    }
    let inv: Vec<bool> = m.iter().map(|b| !b).collect();
    dilate(&inv, w, h, r).iter().map(|b| !b).collect()
}

/// 4-connected pieces, each as its pixel indices.
fn components(m: &[bool], w: usize, h: usize) -> Vec<Vec<usize>> {
    let mut seen = vec![false; w * h];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !m[start] || seen[start] {
            continue;
        }
        let mut piece = Vec::new();
        seen[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            piece.push(i);
            let (x, y) = (i % w, i / w);
            let mut visit = |j: usize| {
                if m[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if y + 1 < h {
                visit(i + w);
            }
        }
        out.push(piece);
    }
    out
}

/// The mask of a cut-out (its non-zero pixels) placed at `(x0, y0)` in a `w × h` picture.
pub fn mask_of(t: &GrayImage, x0: usize, y0: usize, w: usize, h: usize) -> Mask {
    let mut m = Mask::new(w, h);
    for y in 0..t.height() as usize {
        for x in 0..t.width() as usize {
            if t.as_raw()[y * t.width() as usize + x] > 0 && x0 + x < w && y0 + y < h {
                m.set(x0 + x, y0 + y);
            }
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bar(w: u32, h: u32, len: u32, thick: u32, ring: bool) -> GrayImage {
        let mut t = GrayImage::new(w, h);
        let (cx, cy) = (w / 2, h / 2);
        for y in 0..h {
            for x in 0..w {
                let on_bar = x + len / 2 >= cx
                    && x < cx + len / 2
                    && y + thick / 2 >= cy
                    && y < cy + thick / 2;
                let dx = x as f64 - (cx - len / 2) as f64;
                let dy = y as f64 - cy as f64;
                let on_ring = ring && (dx.hypot(dy) - 12.0).abs() < 3.0;
                if on_bar || on_ring {
                    t.put_pixel(x, y, image::Luma([120 + (x % 7) as u8 * 10]));
                }
            }
        }
        t
    }

    #[test]
    fn a_turned_template_is_found_where_it_was_drawn() {
        let t = bar(200, 60, 150, 8, true);
        let model = Model::of(&t, None);
        let pl = Placement {
            x: 210.0,
            y: 160.0,
            angle: 0.6,
            scale: 1.05,
            mirror: false,
        };
        let a = pl.affine(&t);
        let inv = a.inverse().unwrap();
        let (w, h) = (400, 320);
        let mut pic = GrayImage::new(w, h);
        let mut inside = Mask::new(w as usize, h as usize);
        for y in 0..h {
            for x in 0..w {
                let q = inv.apply([x as f64 + 0.5, y as f64 + 0.5]);
                if q[0] >= 0.0 && q[1] >= 0.0 && q[0] < 200.0 && q[1] < 60.0 {
                    let v = t.get_pixel(q[0] as u32, q[1] as u32)[0];
                    if v > 0 {
                        pic.put_pixel(x, y, image::Luma([v]));
                        inside.set(x as usize, y as usize);
                    }
                }
            }
        }
        let region = Region {
            grey: &pic,
            inside: &inside,
            hidden: None,
        };
        let f = fit(
            &region,
            &model,
            &Search {
                scale: 1.0,
                scale_tolerance: 0.12,
                mirror: false,
            },
        )
        .unwrap();
        assert!(f.score.overlap > 0.85, "{f:?}");
        assert!(
            (f.placement.x - 210.0).abs() < 3.0 && (f.placement.y - 160.0).abs() < 3.0,
            "{f:?}"
        );
        assert!(angle_gap(f.placement.angle, 0.6) < 0.05, "{f:?}");
        // Another shape (no ring, shorter) fits less well.
        let other = Model::of(&bar(200, 60, 110, 8, false), None);
        let g = fit(
            &region,
            &other,
            &Search {
                scale: 1.0,
                scale_tolerance: 0.12,
                mirror: false,
            },
        )
        .unwrap();
        assert!(g.score.total < f.score.total - 0.1, "{g:?} vs {f:?}");
    }

    #[test]
    fn a_mirrored_placement_mirrors_about_the_centre() {
        let t = GrayImage::new(100, 40);
        let pl = Placement {
            x: 50.0,
            y: 20.0,
            angle: 0.0,
            scale: 1.0,
            mirror: true,
        };
        let a = pl.affine(&t);
        let p = a.apply([10.0, 5.0]);
        assert!(
            (p[0] - 90.0).abs() < 1e-9 && (p[1] - 5.0).abs() < 1e-9,
            "{p:?}"
        );
    }

    #[test]
    fn segmenting_refuses_two_instruments_and_a_cut_off_one() {
        let mut photo = RgbImage::from_pixel(300, 300, image::Rgb([128, 128, 128]));
        let draw = |p: &mut RgbImage, x0: u32, y0: u32, x1: u32, y1: u32| {
            for y in y0..y1 {
                for x in x0..x1 {
                    p.put_pixel(x, y, image::Rgb([40, 40, 40]));
                }
            }
        };
        draw(&mut photo, 50, 100, 250, 112);
        let c = segment(&photo).unwrap();
        assert!(
            c.bbox.0 <= 50 && c.bbox.2 >= 250 && c.bbox.1 <= 100 && c.bbox.3 >= 112,
            "{:?}",
            c.bbox
        );
        let mut two = photo.clone();
        draw(&mut two, 50, 200, 250, 212);
        assert_eq!(segment(&two).unwrap_err(), Refusal::Several(2));
        let mut cut = RgbImage::from_pixel(300, 300, image::Rgb([128, 128, 128]));
        draw(&mut cut, 0, 100, 200, 112);
        assert_eq!(segment(&cut).unwrap_err(), Refusal::CutOff("left"));
        let blank = RgbImage::from_pixel(300, 300, image::Rgb([128, 128, 128]));
        assert_eq!(segment(&blank).unwrap_err(), Refusal::Nothing);
    }
}
