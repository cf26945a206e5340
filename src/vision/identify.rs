//! The seed's single-view pipeline: which instruments in a pile lie on top, and where to grip
//! one.
//!
//! 1. every DataMatrix code with its corners ([`datamatrix::read`]);
//! 2. its template by barcode, an affine transform from the four corner pairs, the 4-DOF pose;
//! 3. a mask per instrument (where its template lies), and pairwise intersection masks;
//! 4. for each intersecting pair, both hypotheses rendered (A over B, B over A) and compared to
//!    the picture inside the dilated intersection mask with masked edge orientation histograms;
//! 5. the occlusion graph: instruments nothing lies on; cycles reported and broken;
//! 6. the pick point: argmax of R = A_t / A_o over a gripper-sized box, by integral images.
//!
//! Foreground that no detected instrument explains (an instrument whose code is hidden) counts
//! as "other instruments" for the pick point, and an instrument touching it is chosen last: it
//! may lie underneath.
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the picture's own width and height, and every table is sized from them; `fuzz/` drives arbitrary pictures through this code (the `barcodes` and `identify` targets)"
)]

use std::time::Instant;

use image::GrayImage;

use super::bitmask::Mask;
use super::datamatrix::{self, Code};
use super::eoh;
use super::geometry::{Affine, Pose4};
use super::library::Library;
use super::raster::{self, Integral, Plane};

/// The confidence below which an instrument identified by shape stays unknown, unless a
/// mission says otherwise.
pub const MIN_SHAPE_CONFIDENCE: f64 = 0.85;

/// Settings of the pipeline.
#[derive(Debug, Clone)]
pub struct Options {
    /// Side of the gripper's box, pixels.
    pub gripper_px: usize,
    /// Dilation of intersection masks, pixels (pose inaccuracy).
    pub dilate_px: usize,
    /// Intersections smaller than this many pixels are not reasoned about.
    pub min_overlap_px: usize,
    /// Foreground no instrument explains, in connected pieces of at least this many pixels,
    /// is an unknown instrument.
    pub min_unknown_px: usize,
    /// Whether foreground no code explains is matched against the library's templates by shape.
    pub by_shape: bool,
    /// An instrument identified by shape less surely than this stays unknown (0…1; see
    /// [`shape::confidence`](super::shape::confidence)).
    pub min_shape_confidence: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            gripper_px: 41,
            dilate_px: 4,
            min_overlap_px: 8,
            min_unknown_px: 1200,
            by_shape: true,
            min_shape_confidence: MIN_SHAPE_CONFIDENCE,
        }
    }
}

/// An instrument found in the picture.
#[derive(Debug, Clone)]
pub struct Found {
    /// Its id in this picture: the library id, with `#2`, `#3` … for further copies.
    pub id: String,
    /// Library id.
    pub instrument: String,
    /// Its kind.
    pub kind: String,
    /// The side facing up.
    pub side: String,
    /// Its code as read; none for an instrument identified by its shape.
    pub code: Option<Code>,
    /// How it was identified.
    pub by: By,
    /// How sure that is, 0…1: 1 for a code read; for a shape, see
    /// [`shape::confidence`](super::shape::confidence).
    pub confidence: f64,
    /// Template → image.
    pub affine: Affine,
    /// Its pose.
    pub pose: Pose4,
    /// Pixels it covers (by its template).
    pub area_px: usize,
    /// Whether foreground no detected instrument explains touches it.
    pub touches_unknown: bool,
    lib_index: (usize, usize),
    bbox: (usize, usize, usize, usize),
    inv: Affine,
    /// Its template's width and height, template pixels.
    template: (f64, f64),
}

impl Found {
    /// Its template's rectangle on the picture (four corners).
    pub fn outline(&self) -> [[f64; 2]; 4] {
        let (w, h) = self.template;
        [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]].map(|q| self.affine.apply(q))
    }
}

/// How an instrument was identified.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum By {
    /// Its DataMatrix code was read.
    Code,
    /// Its silhouette and grey levels matched a template.
    Shape,
}

impl By {
    /// `code` or `shape`, as missions and `--json` spell it.
    pub fn name(self) -> &'static str {
        match self {
            By::Code => "code",
            By::Shape => "shape",
        }
    }
}

/// One decided pair: `upper` lies on `lower`.
#[derive(Debug, Clone, PartialEq)]
pub struct Occlusion {
    /// Index of the instrument on top.
    pub upper: usize,
    /// Index of the one beneath.
    pub lower: usize,
    /// Their intersection, pixels.
    pub overlap_px: usize,
    /// meoh distance of the chosen hypothesis and of the other.
    pub distances: (f64, f64),
}

/// The chosen instrument and where to grip it.
#[derive(Debug, Clone, PartialEq)]
pub struct Pick {
    /// Index into [`Identification::instruments`].
    pub index: usize,
    /// The pick point, image pixels.
    pub point: [f64; 2],
    /// R = A_t / A_o at the point (A_o counted as at least one pixel).
    pub ratio: f64,
}

/// A part of the pile no code explains: an instrument (or several) whose code cannot be read,
/// to be picked and set aside for a person to look at.
#[derive(Debug, Clone, PartialEq)]
pub struct Unknown {
    /// Its pixels.
    pub area_px: usize,
    /// Where to grip it: its pixel farthest from its edge, so that a gripper a little off still
    /// lands on it.
    pub point: [f64; 2],
    /// How far that pixel is from the edge, pixels.
    pub clearance_px: f64,
    /// The instruments it touches (indices): it may lie on them.
    pub touches: Vec<usize>,
}

/// Everything the pipeline found.
#[derive(Debug, Clone)]
pub struct Identification {
    /// Picture size.
    pub size: (usize, usize),
    /// The instruments found, one per code read.
    pub instruments: Vec<Found>,
    /// Codes read that are in no template.
    pub unknown_codes: Vec<Code>,
    /// Who lies on whom.
    pub occlusions: Vec<Occlusion>,
    /// Groups of instruments lying on each other in a circle (indices).
    pub cycles: Vec<Vec<usize>>,
    /// The instrument to pick next, if any instrument was found.
    pub next: Option<Pick>,
    /// Foreground pixels no detected instrument explains.
    pub unexplained_px: usize,
    /// Seconds spent reading codes, and in the rest of the pipeline.
    pub timing: (f64, f64),
    occupancy: Occupancy,
    unknown: Mask,
    /// Each instrument's pick point once worked out, with the gripper size it is for.
    picks: Vec<std::sync::OnceLock<(usize, Pick)>>,
}

/// An occlusion decision whose hypotheses differ by less than this (relative) is not sure.
const SURE: f64 = 0.1;

/// How many instruments one picture can reason about (bits of the occupancy map).
pub const MAX_INSTRUMENTS: usize = 64;

/// Runs the whole pipeline on a grey picture.
pub fn identify(img: &GrayImage, lib: &Library, opt: &Options) -> Identification {
    let t0 = Instant::now();
    let codes = datamatrix::read(img);
    let t_codes = t0.elapsed().as_secs_f64();
    let mut id = from_codes(img, lib, codes, opt);
    id.timing = (t_codes, t0.elapsed().as_secs_f64() - t_codes);
    id
}

/// The pipeline from step 2 on, for codes already read.
pub fn from_codes(
    img: &GrayImage,
    lib: &Library,
    codes: Vec<Code>,
    opt: &Options,
) -> Identification {
    let (w, h) = (img.width() as usize, img.height() as usize);
    // 2. Templates and poses.
    let (mut instruments, unknown_codes) = found_by_codes(lib, codes, w, h);
    // 3. Occupancy: a mask per instrument (over its own rows), and where any and where
    // several lie.
    let mut occupancy = occupancy_of(lib, &mut instruments, w, h);
    // Foreground nothing found explains.
    let mut unknown = unexplained(img, &occupancy.any, opt);
    // 2b. What no code explains, by shape; then occupancy again with what it found.
    if opt.by_shape && !unknown.is_clear() && instruments.len() < MAX_INSTRUMENTS {
        let found = by_shape(img, lib, &instruments, &unknown, &occupancy.any, opt);
        if !found.is_empty() {
            instruments.extend(found);
            name_instances(&mut instruments);
            occupancy = occupancy_of(lib, &mut instruments, w, h);
            unknown = unexplained(img, &occupancy.any, opt);
        }
    }
    let unexplained_px = unknown.count();
    if !unknown.is_clear() {
        let near = unknown.dilated(6);
        for (f, m) in instruments.iter_mut().zip(&occupancy.each) {
            f.touches_unknown = m
                .stored_rows()
                .any(|y| m.row(y).iter().zip(near.row(y)).any(|(a, b)| a & b != 0));
        }
    }
    // 4. Occlusion hypotheses for every intersecting pair.
    let gains: Vec<f32> = super::threads::map(instruments.len(), |k| {
        gain_of(img, lib, &instruments[k], &occupancy, k)
    });
    let n = instruments.len();
    let pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
        .collect();
    // The pairs on the picture's threads, their decisions in pair order.
    let occlusions: Vec<Occlusion> = super::threads::map(pairs.len(), |i| {
        let (a, b) = pairs.get(i).copied()?;
        decide(img, lib, &instruments, &gains, &occupancy, a, b, opt)
    })
    .into_iter()
    .flatten()
    .collect();
    // 5. The occlusion graph.
    let edges: Vec<[usize; 2]> = occlusions.iter().map(|o| [o.upper, o.lower]).collect();
    let cycles = cycles_of(instruments.len(), &edges);
    let mut id = Identification {
        size: (w, h),
        instruments,
        unknown_codes,
        occlusions,
        cycles,
        next: None,
        unexplained_px,
        timing: (0.0, 0.0),
        occupancy,
        unknown,
        picks: Vec::new(),
    };
    id.picks = (0..id.instruments.len())
        .map(|_| std::sync::OnceLock::new())
        .collect();
    id.next = id.choose(|_| true, opt).ok();
    id
}

/// Each code the library knows as an instrument on the picture: its template's pose from the
/// code's corners (a scale from 0.2 to 5), in a stable order with instance names (`id#2`); the
/// codes no template has, apart.
fn found_by_codes(lib: &Library, codes: Vec<Code>, w: usize, h: usize) -> (Vec<Found>, Vec<Code>) {
    let mut instruments: Vec<Found> = Vec::new();
    let mut unknown_codes = Vec::new();
    for code in codes {
        let Some((inst, side)) = lib.by_barcode(&code.text) else {
            unknown_codes.push(code);
            continue;
        };
        let Some(corners) = &side.corners else {
            continue;
        };
        let Some(affine) = Affine::fit(corners, &code.corners) else {
            continue;
        };
        let Some(inv) = affine.inverse() else {
            continue;
        };
        let pose = affine.pose(side.center());
        if !(0.2..5.0).contains(&pose.scale) {
            continue;
        }
        let ii = lib
            .instruments
            .iter()
            .position(|i| i.id == inst.id)
            .unwrap_or(0);
        let si = inst
            .sides
            .iter()
            .position(|s| s.name == side.name)
            .unwrap_or(0);
        let (tw, th) = (side.image.width() as f64, side.image.height() as f64);
        let pts = [[0.0, 0.0], [tw, 0.0], [tw, th], [0.0, th]].map(|q| affine.apply(q));
        let bbox = raster::pixel_box(&pts, w, h);
        instruments.push(Found {
            id: inst.id.clone(),
            instrument: inst.id.clone(),
            kind: inst.kind.clone(),
            side: side.name.clone(),
            code: Some(code),
            by: By::Code,
            confidence: 1.0,
            affine,
            pose,
            area_px: 0,
            touches_unknown: false,
            lib_index: (ii, si),
            bbox,
            inv,
            template: (tw, th),
        });
    }
    instruments.truncate(MAX_INSTRUMENTS);
    name_instances(&mut instruments);
    (instruments, unknown_codes)
}

/// Stable order and instance names (`id#2`, …): by id, those read by code first, then
/// position.
fn name_instances(instruments: &mut [Found]) {
    instruments.sort_by(|a, b| {
        a.instrument
            .cmp(&b.instrument)
            .then((a.by == By::Shape).cmp(&(b.by == By::Shape)))
            .then(a.pose.y.total_cmp(&b.pose.y))
            .then(a.pose.x.total_cmp(&b.pose.x))
    });
    for f in instruments.iter_mut() {
        f.id = f.instrument.clone();
    }
    for k in 1..instruments.len() {
        let copies = instruments[..k]
            .iter()
            .filter(|f| f.instrument == instruments[k].instrument)
            .count();
        if copies > 0 {
            instruments[k].id = format!("{}#{}", instruments[k].instrument, copies + 1);
        }
    }
}

/// How far a shape's scale may stray from the codes' (the tray's instruments lie at slightly
/// different heights and the lens is not quite even).
const SHAPE_SCALE_TOLERANCE: f64 = 0.12;

/// Each part of the pile no code explains matched against every template side by shape: the
/// best fit, when sure enough, is an instrument; its pixels are taken from the part and the
/// rest is matched again (a part can be two instruments touching), up to three times.
fn by_shape(
    img: &GrayImage,
    lib: &Library,
    found: &[Found],
    unknown: &Mask,
    covered: &Mask,
    opt: &Options,
) -> Vec<Found> {
    use super::shape;
    let (w, h) = (img.width() as usize, img.height() as usize);
    // The scale: what the codes read say (templates → picture), else the library's own.
    let mut scales: Vec<f64> = found.iter().map(|f| f.pose.scale).collect();
    scales.sort_by(f64::total_cmp);
    let scale = scales.get(scales.len() / 2).copied().unwrap_or(1.0);
    let sides = lib.side_indices();
    let models: Vec<&shape::Model> = sides
        .iter()
        .map(|&(i, s)| lib.instruments[i].sides[s].model())
        .collect();
    let search = shape::Search {
        scale,
        scale_tolerance: SHAPE_SCALE_TOLERANCE,
        mirror: false,
    };
    let hidden = covered.dilated(3);
    // How far a template can reach beyond the part it explains: half its diagonal.
    let reach = lib
        .instruments
        .iter()
        .flat_map(|i| &i.sides)
        .map(|s| f64::from(s.image.width()).hypot(f64::from(s.image.height())))
        .fold(0.0, f64::max)
        * scale
        * (1.0 + SHAPE_SCALE_TOLERANCE)
        / 2.0;
    // A part is worth matching when one template could explain much of it: not a sliver
    // (too little to tell instruments apart), not a heap (several instruments run together,
    // which no single template fits well enough to be sure).
    let areas: Vec<f64> = models.iter().map(|m| m.area() * scale * scale).collect();
    let smallest = areas.iter().copied().fold(f64::INFINITY, f64::min);
    let largest = areas.iter().copied().fold(0.0, f64::max);
    let mut out = Vec::new();
    if !lib.shape_distinct().contains(&true) {
        // Nothing the library holds can be told apart by shape.
        return out;
    }
    for runs in unknown.pieces() {
        let area: usize = runs.iter().map(|&(_, a, b)| b - a).sum();
        if (area as f64) < 0.4 * smallest || area as f64 > 1.3 * largest {
            continue;
        }
        // The part's window on the picture, with the reach around it: the search works in it.
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
        for &(y, a, b) in &runs {
            x0 = x0.min(a);
            x1 = x1.max(b);
            y0 = y0.min(y);
            y1 = y1.max(y + 1);
        }
        let r = reach.ceil() as usize;
        let (wx0, wy0) = (x0.saturating_sub(r), y0.saturating_sub(r));
        let (wx1, wy1) = ((x1 + r).min(w), (y1 + r).min(h));
        let (ww, wh) = (wx1 - wx0, wy1 - wy0);
        let grey =
            image::imageops::crop_imm(img, wx0 as u32, wy0 as u32, ww as u32, wh as u32).to_image();
        let mut piece = Mask::new(ww, wh);
        for &(y, a, b) in &runs {
            for x in a..b {
                piece.set(x - wx0, y - wy0);
            }
        }
        let mut hidden_here = Mask::new(ww, wh);
        for y in wy0..wy1 {
            for x in wx0..wx1 {
                if hidden.get(x, y) {
                    hidden_here.set(x - wx0, y - wy0);
                }
            }
        }
        for _ in 0..3 {
            if piece.count() < opt.min_unknown_px || found.len() + out.len() >= MAX_INSTRUMENTS {
                break;
            }
            let region = shape::Region {
                grey: &grey,
                inside: &piece,
                hidden: Some(&hidden_here),
            };
            let distinct = lib.shape_distinct();
            // A fit below this cannot reach the confidence asked for (see shape::confidence).
            let floor = 0.75 * opt.min_shape_confidence;
            let ranked = shape::rank_if(
                &region,
                &models,
                &search,
                |m| distinct.get(sides[m].0).copied().unwrap_or(false),
                floor,
            );
            let Some(best) = ranked.first() else {
                break;
            };
            let (ii, si) = sides[best.model];
            let other = ranked
                .iter()
                .find(|c| sides[c.model].0 != ii)
                .map_or(0.0, |c| c.fit.score.total);
            let confidence = shape::confidence(best.fit.score.total, other);
            if confidence < opt.min_shape_confidence
                || !lib.shape_distinct().get(ii).copied().unwrap_or(false)
            {
                break;
            }
            let inst = &lib.instruments[ii];
            let side = &inst.sides[si];
            // Its pixels leave the part, and count as covered for what is left.
            let local = best.fit.placement.affine(&side.image);
            let Some(local_inv) = local.inverse() else {
                break;
            };
            let (tw, th) = (side.image.width() as f64, side.image.height() as f64);
            let corners = [[0.0, 0.0], [tw, 0.0], [tw, th], [0.0, th]];
            let (lx0, ly0, lx1, ly1) = raster::pixel_box(&corners.map(|q| local.apply(q)), ww, wh);
            let mut mine = Mask::new(ww, wh);
            for y in ly0..ly1 {
                let (sx0, sx1) = template_span(&local_inv, &side.image, y, lx0, lx1);
                for x in sx0..sx1 {
                    if template_at(&local_inv, &side.image, x, y).is_some_and(|v| v > 0) {
                        mine.set(x, y);
                    }
                }
            }
            let mine = mine.dilated(3);
            piece.clear_where(&mine);
            hidden_here.or_from(&mine);
            let placement = shape::Placement {
                x: best.fit.placement.x + wx0 as f64,
                y: best.fit.placement.y + wy0 as f64,
                ..best.fit.placement
            };
            let affine = placement.affine(&side.image);
            let Some(inv) = affine.inverse() else {
                break;
            };
            let bbox = raster::pixel_box(&corners.map(|q| affine.apply(q)), w, h);
            out.push(Found {
                id: inst.id.clone(),
                instrument: inst.id.clone(),
                kind: inst.kind.clone(),
                side: side.name.clone(),
                code: None,
                by: By::Shape,
                confidence,
                affine,
                pose: affine.pose(side.center()),
                area_px: 0,
                touches_unknown: false,
                lib_index: (ii, si),
                bbox,
                inv,
                template: (tw, th),
            });
        }
    }
    out
}

/// Each instrument's mask (over its own rows), on the picture's threads, its area counted.
fn occupancy_of(lib: &Library, instruments: &mut [Found], w: usize, h: usize) -> Occupancy {
    // Each instrument's on the picture's threads.
    let filled = super::threads::map(instruments.len(), |k| {
        let f = &instruments[k];
        let t = &lib.instruments[f.lib_index.0].sides[f.lib_index.1].image;
        let (x0, y0, x1, y1) = f.bbox;
        let mut m = Mask::new_rows(w, h, y0, y1);
        let mut n = 0;
        for y in y0..y1 {
            let (sx0, sx1) = template_span(&f.inv, t, y, x0, x1);
            for x in sx0..sx1 {
                if template_at(&f.inv, t, x, y).is_some_and(|v| v > 0) {
                    m.set(x, y);
                    n += 1;
                }
            }
        }
        (m, n)
    });
    let mut masks = Vec::with_capacity(instruments.len());
    for (f, (m, n)) in instruments.iter_mut().zip(filled) {
        f.area_px = n;
        masks.push(m);
    }
    Occupancy::of(masks, w, h)
}

/// Which instruments lie where: a mask each (stored over its own rows only), and where any
/// and where several lie.
#[derive(Debug, Clone)]
struct Occupancy {
    each: Vec<Mask>,
    any: Mask,
    several: Mask,
}

impl Occupancy {
    fn of(each: Vec<Mask>, w: usize, h: usize) -> Self {
        let mut any = Mask::new(w, h);
        let mut several = Mask::new(w, h);
        for m in &each {
            // Where this one lies and one before it did.
            let mut twice = m.clone();
            twice.keep_where(&any);
            several.or_from(&twice);
            any.or_from(m);
        }
        Occupancy { each, any, several }
    }

    /// Whether instrument `k` lies at (x, y), and no other.
    fn only(&self, k: usize, x: usize, y: usize) -> bool {
        self.each.get(k).is_some_and(|m| m.get(x, y)) && !self.several.get(x, y)
    }
}

/// One flag a pixel for the pixels `x0..x0 + out.len()` of a row of mask words (0 past them).
fn spread(words: &[u64], x0: usize, out: &mut [u32]) {
    // A word at a time: the flags of pixels x, x + 1, … are its bits from x % 64 up.
    let mut x = x0;
    let mut rest = out;
    while !rest.is_empty() {
        let (word, bit) = (words.get(x / 64).copied().unwrap_or(0), x % 64);
        let (here, next) = rest.split_at_mut((64 - bit).min(rest.len()));
        let bits = word >> bit;
        for (j, o) in here.iter_mut().enumerate() {
            *o = (bits >> j & 1) as u32;
        }
        x += here.len();
        rest = next;
    }
}

/// Why nothing could be chosen.
#[derive(Debug, Clone, PartialEq)]
pub enum NoPick {
    /// No instrument (of those asked for) was seen.
    NotSeen,
    /// The wanted instruments are all beneath others (their ids).
    Occluded(Vec<String>),
}

impl Identification {
    /// Turns round the least sure occlusion decisions that put instrument `k` on a heavier
    /// one, `gave_up(k)` of them for each `k`: a pick that found its instrument held down is
    /// evidence against the vision, for only a heavier instrument holds a magnet pick down.
    /// The cycles are found again when anything turned. Whether anything did.
    pub fn doubt_after_failed_picks(
        &mut self,
        gave_up: impl Fn(&Found) -> usize,
        weight_g: impl Fn(&Found) -> f64,
    ) -> bool {
        let mut flipped = false;
        for k in 0..self.instruments.len() {
            let times = gave_up(&self.instruments[k]);
            if times == 0 {
                continue;
            }
            let weight = |j: usize| self.instruments.get(j).map_or(0.0, &weight_g);
            let mut above: Vec<usize> = (0..self.occlusions.len())
                .filter(|&i| {
                    self.occlusions[i].upper == k && weight(self.occlusions[i].lower) > weight(k)
                })
                .collect();
            let sure = |o: &Occlusion| {
                (o.distances.1 - o.distances.0) / (o.distances.1 + o.distances.0).max(1e-9)
            };
            above.sort_by(|&a, &b| sure(&self.occlusions[a]).total_cmp(&sure(&self.occlusions[b])));
            for &i in above.iter().take(times) {
                let o = &mut self.occlusions[i];
                std::mem::swap(&mut o.upper, &mut o.lower);
                flipped = true;
            }
        }
        if flipped {
            let edges: Vec<[usize; 2]> =
                self.occlusions.iter().map(|o| [o.upper, o.lower]).collect();
            self.cycles = cycles_of(self.instruments.len(), &edges);
        }
        flipped
    }

    /// Where to look for the next pick, in order, when digging for instrument `on` (or for
    /// every instrument of kind `on_kind`): whatever lies on them (and on those, and so on: the
    /// free one on top of the heap comes first); when none of them is seen (codes hidden), the
    /// instruments lying on or beside parts of the pile no code explains, then any. Neither
    /// given: every instrument.
    pub fn dig_pools(
        &self,
        on: Option<&str>,
        on_kind: Option<&str>,
    ) -> Result<Vec<Vec<usize>>, String> {
        let n = self.instruments.len();
        let roots: Option<(String, Vec<usize>)> = match (on, on_kind) {
            (Some(o), _) => Some((
                o.to_string(),
                (0..n)
                    .filter(|&k| self.instruments[k].instrument == o)
                    .collect(),
            )),
            (None, Some(kd)) => Some((
                format!("every {kd}"),
                (0..n).filter(|&k| self.instruments[k].kind == kd).collect(),
            )),
            (None, None) => None,
        };
        match roots {
            None => Ok(vec![(0..n).collect()]),
            Some((what, roots)) if !roots.is_empty() => {
                let mut heap: Vec<usize> = Vec::new();
                let mut todo: Vec<usize> = roots.iter().flat_map(|&k| self.occluders(k)).collect();
                while let Some(j) = todo.pop() {
                    if !roots.contains(&j) && !heap.contains(&j) {
                        heap.push(j);
                        todo.extend(self.occluders(j));
                    }
                }
                if heap.is_empty() {
                    return Err(format!("{what}: not buried, nothing lies on it"));
                }
                Ok(vec![heap])
            }
            Some(_) => Ok(vec![
                (0..n)
                    .filter(|&k| self.instruments[k].touches_unknown)
                    .collect(),
                (0..n).collect(),
            ]),
        }
    }

    /// The pick among `pools`, each in turn: first skipping what `skip` says (instruments a
    /// pick gave up on), then with them (a slip is not forever). The refusal reported is the
    /// first pool's with every instrument counted: the pass that skips some would call a
    /// skipped one "not seen".
    pub fn choose_in(
        &self,
        pools: &[Vec<usize>],
        wanted: impl Fn(&Found) -> bool,
        skip: impl Fn(&Found) -> bool,
        opt: &Options,
    ) -> Result<Pick, NoPick> {
        let index_of = |f: &Found| self.instruments.iter().position(|g| std::ptr::eq(g, f));
        let mut first_err = None;
        for skip_failed in [true, false] {
            for (i, pool) in pools.iter().enumerate() {
                let ok = |f: &Found| {
                    wanted(f)
                        && index_of(f).is_some_and(|k| pool.contains(&k))
                        && !(skip_failed && skip(f))
                };
                match self.choose(ok, opt) {
                    Ok(p) => return Ok(p),
                    Err(e) if i == 0 && !skip_failed => first_err = Some(e),
                    Err(_) => {}
                }
            }
        }
        Err(first_err.unwrap_or(NoPick::NotSeen))
    }

    /// Why `wanted` (`scalpel-handle-3 not seen`) has no pick: what the tray holds, and where
    /// codes could not be read.
    pub fn not_seen(&self, wanted: &str) -> String {
        let seen: Vec<&str> = self.instruments.iter().map(|f| f.id.as_str()).collect();
        let hidden: Vec<&str> = self
            .instruments
            .iter()
            .filter(|f| f.touches_unknown)
            .map(|f| f.id.as_str())
            .collect();
        let unexplained = if self.unexplained_px == 0 {
            String::new()
        } else if hidden.is_empty() {
            "; part of the pile carries no readable code".to_string()
        } else {
            format!(
                "; instruments with hidden codes lie under or beside {}",
                hidden.join(", ")
            )
        };
        if seen.is_empty() && self.unexplained_px == 0 {
            format!("{wanted}: nothing in the tray")
        } else if seen.is_empty() {
            format!("{wanted} in the tray (no code read){unexplained}")
        } else {
            format!(
                "{wanted} in the tray (seen: {}){unexplained}",
                seen.join(", ")
            )
        }
    }

    /// The occlusion cycles, each as `a > b > c`.
    pub fn cycle_names(&self) -> Vec<String> {
        self.cycles
            .iter()
            .map(|c| {
                c.iter()
                    .filter_map(|&k| self.instruments.get(k).map(|f| f.id.as_str()))
                    .collect::<Vec<_>>()
                    .join(" > ")
            })
            .collect()
    }

    /// Indices of the instruments lying on instrument `k`.
    pub fn occluders(&self, k: usize) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .occlusions
            .iter()
            .filter(|o| o.lower == k)
            .map(|o| o.upper)
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Indices of the instruments instrument `k` lies on.
    pub fn occluded(&self, k: usize) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .occlusions
            .iter()
            .filter(|o| o.upper == k)
            .map(|o| o.lower)
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Chooses an instrument among those `wanted` accepts: one nothing lies on (those touching
    /// unexplained foreground last; then the best pick ratio, then the largest); if all lie in
    /// occlusion cycles, the least occluded member of a cycle; if the wanted ones are beneath
    /// others outside any cycle, [`NoPick::Occluded`] with the ones on top.
    pub fn choose(&self, wanted: impl Fn(&Found) -> bool, opt: &Options) -> Result<Pick, NoPick> {
        let cands: Vec<usize> = (0..self.instruments.len())
            .filter(|&k| wanted(&self.instruments[k]))
            .collect();
        if cands.is_empty() {
            return Err(NoPick::NotSeen);
        }
        let free: Vec<usize> = cands
            .iter()
            .copied()
            .filter(|&k| self.occluders(k).is_empty())
            .collect();
        let pool = if !free.is_empty() {
            free
        } else {
            // Only members of cycles can be chosen while occluded: nothing else frees them.
            let in_cycle: Vec<usize> = cands
                .iter()
                .copied()
                .filter(|k| self.cycles.iter().any(|c| c.contains(k)))
                .collect();
            if in_cycle.is_empty() {
                let mut on: Vec<String> = cands
                    .iter()
                    .flat_map(|&k| self.occluders(k))
                    .map(|k| self.instruments[k].id.clone())
                    .collect();
                on.sort();
                on.dedup();
                return Err(NoPick::Occluded(on));
            }
            let least = in_cycle
                .iter()
                .map(|&k| {
                    let below: usize = self
                        .occlusions
                        .iter()
                        .filter(|o| o.lower == k)
                        .map(|o| o.overlap_px)
                        .sum();
                    (self.occluders(k).len(), below, k)
                })
                .min()
                .map(|t| t.2)
                .unwrap_or(in_cycle[0]);
            vec![least]
        };
        // Preferred: nothing unexplained touches it, then every decision that puts it on top is
        // sure (the closer hypothesis clearly closer), then the best pick ratio, then the largest.
        let mut best: Option<((bool, bool, f64, usize), Pick)> = None;
        // Worked out on the picture's threads (those not yet), then compared in order.
        let picks = super::threads::map(pool.len(), |i| {
            pool.get(i).map(|&k| self.pick_point(k, opt))
        });
        for (k, pick) in pool.iter().copied().zip(picks.into_iter().flatten()) {
            let key = (
                !self.instruments[k].touches_unknown,
                self.on_top_sureness(k) >= SURE,
                pick.ratio,
                self.instruments[k].area_px,
            );
            if best.as_ref().is_none_or(|(b, _)| key > *b) {
                best = Some((key, pick));
            }
        }
        best.map(|b| b.1).ok_or(NoPick::NotSeen)
    }

    /// How sure the decisions are that put instrument `k` on others: the smallest relative
    /// margin between the two hypotheses' distances (1 when it lies on nothing).
    pub fn on_top_sureness(&self, k: usize) -> f64 {
        self.occlusions
            .iter()
            .filter(|o| o.upper == k)
            .map(|o| (o.distances.1 - o.distances.0) / (o.distances.1 + o.distances.0).max(1e-9))
            .fold(1.0, f64::min)
    }

    /// Step 6, the point of instrument `k` where a gripper-sized box holds the most of it and the
    /// least of anything else: argmax R = A_t / A_o, by integral images of the occupancy map.
    /// Worked out once an instrument (choosing again, with other wishes, asks again).
    pub fn pick_point(&self, k: usize, opt: &Options) -> Pick {
        let slot = self.picks.get(k);
        if let Some((g, p)) = slot.and_then(|s| s.get())
            && *g == opt.gripper_px
        {
            return p.clone();
        }
        let p = self.work_out_pick_point(k, opt);
        if let Some(s) = slot {
            // Set once: a second gripper size is worked out each time.
            let _ = s.set((opt.gripper_px, p.clone()));
        }
        p
    }

    fn work_out_pick_point(&self, k: usize, opt: &Options) -> Pick {
        let (w, h) = self.size;
        let f = &self.instruments[k];
        let half = (opt.gripper_px / 2) as i64;
        let (x0, y0, x1, y1) = f.bbox;
        let ex0 = (x0 as i64 - half).max(0) as usize;
        let ey0 = (y0 as i64 - half).max(0) as usize;
        let ex1 = ((x1 as i64 + half) as usize).min(w);
        let ey1 = ((y1 as i64 + half) as usize).min(h);
        let (bw, bh) = (ex1 - ex0, ey1 - ey0);
        let occ = &self.occupancy;
        let Some(mine) = occ.each.get(k) else {
            return Pick {
                index: k,
                point: [f.pose.x, f.pose.y],
                ratio: 0.0,
            };
        };
        // Row by row: the instrument, and anything else (another instrument, also where both
        // lie, or unexplained foreground).
        let it = Integral::of_rows(bw, bh, |y, out| {
            spread(mine.row(ey0 + y), ex0, out);
        });
        let mut others = vec![0u64; w.div_ceil(64)];
        let io = Integral::of_rows(bw, bh, |y, out| {
            let y = ey0 + y;
            let (any, several, me, unk) = (
                occ.any.row(y),
                occ.several.row(y),
                mine.row(y),
                self.unknown.row(y),
            );
            for (i, o) in others.iter_mut().enumerate() {
                let word = |r: &[u64]| r.get(i).copied().unwrap_or(0);
                let alone = word(me) & !word(several);
                *o = (word(any) & !alone) | word(unk);
            }
            spread(&others, ex0, out);
        });
        let mut best = Pick {
            index: k,
            point: [f.pose.x, f.pose.y],
            ratio: 0.0,
        };
        // Ties (a box wholly on the instrument fits in many places) go to the most contact,
        // then to the point deepest inside the instrument (the most of it in a quarter box).
        let inner = (half / 2).max(1);
        let mut best_key = (0, 0);
        for y in (y0..y1).step_by(2) {
            for x in (x0..x1).step_by(2) {
                if !mine.get(x, y) {
                    continue;
                }
                let (lx, ly) = ((x - ex0) as i64, (y - ey0) as i64);
                let a_t = it.sum(lx - half, ly - half, lx + half + 1, ly + half + 1);
                let a_o = io.sum(lx - half, ly - half, lx + half + 1, ly + half + 1);
                let r = a_t as f64 / a_o.max(1) as f64;
                if r < best.ratio || (r == best.ratio && a_t < best_key.0) {
                    continue;
                }
                let deep = it.sum(lx - inner, ly - inner, lx + inner + 1, ly + inner + 1);
                if r > best.ratio || a_t > best_key.0 || deep > best_key.1 {
                    best = Pick {
                        index: k,
                        point: [x as f64 + 0.5, y as f64 + 0.5],
                        ratio: r,
                    };
                    best_key = (a_t, deep);
                }
            }
        }
        best
    }

    /// Whether instrument `k` covers pixel (x, y) by its template.
    pub fn covers(&self, k: usize, x: usize, y: usize) -> bool {
        self.occupancy.each.get(k).is_some_and(|m| m.get(x, y))
    }

    /// The occupancy map's bits at (x, y): bit `k` when instrument `k` covers it.
    pub fn bits(&self, x: usize, y: usize) -> u64 {
        self.occupancy
            .each
            .iter()
            .enumerate()
            .filter(|(_, m)| m.get(x, y))
            .fold(0, |b, (k, _)| b | 1 << k)
    }

    /// Whether (x, y) is foreground no detected instrument explains.
    pub fn unexplained_at(&self, x: usize, y: usize) -> bool {
        self.unknown.get(x, y)
    }

    /// The parts of the pile no code explains, largest first.
    pub fn unknowns(&self) -> Vec<Unknown> {
        let (w, h) = self.size;
        let mut out: Vec<Unknown> = self
            .unknown
            .pieces()
            .into_iter()
            .filter_map(|runs| {
                let area_px: usize = runs.iter().map(|&(_, a, b)| b - a).sum();
                let (point, clearance_px) = deepest(&runs)?;
                // What it touches: instruments within a few pixels of it (the unexplained mask
                // keeps 3 px clear of every template).
                let mut near = Mask::new(w, h);
                for &(y, a, b) in &runs {
                    for x in a..b {
                        near.set(x, y);
                    }
                }
                let near = near.dilated(6);
                let touches = self
                    .occupancy
                    .each
                    .iter()
                    .enumerate()
                    .filter(|(_, m)| m.meets(&near))
                    .map(|(k, _)| k)
                    .collect();
                Some(Unknown {
                    area_px,
                    point,
                    clearance_px,
                    touches,
                })
            })
            .collect();
        out.sort_by_key(|u| std::cmp::Reverse(u.area_px));
        out
    }
}

/// The pixel of a piece (its runs) farthest from its edge, with that distance (chamfer 3-4,
/// in pixels).
fn deepest(runs: &[(usize, usize, usize)]) -> Option<([f64; 2], f64)> {
    let y0 = runs.iter().map(|r| r.0).min()?;
    let y1 = runs.iter().map(|r| r.0).max()? + 1;
    let x0 = runs.iter().map(|r| r.1).min()?;
    let x1 = runs.iter().map(|r| r.2).max()?;
    // One pixel of border that is not the piece.
    let (bw, bh) = (x1 - x0 + 2, y1 - y0 + 2);
    let mut d = vec![0u32; bw * bh];
    for &(y, a, b) in runs {
        for x in a..b {
            if let Some(v) = d.get_mut((y - y0 + 1) * bw + (x - x0 + 1)) {
                *v = u32::MAX / 2;
            }
        }
    }
    let at = |d: &[u32], x: usize, y: usize| d.get(y * bw + x).copied().unwrap_or(0);
    for y in 1..bh {
        for x in 1..bw {
            let v = at(&d, x, y);
            if v == 0 {
                continue;
            }
            let mut m = v.min(at(&d, x - 1, y) + 3).min(at(&d, x, y - 1) + 3);
            m = m.min(at(&d, x - 1, y - 1) + 4);
            if x + 1 < bw {
                m = m.min(at(&d, x + 1, y - 1) + 4);
            }
            if let Some(c) = d.get_mut(y * bw + x) {
                *c = m;
            }
        }
    }
    let mut best = (0u32, 0usize, 0usize);
    for y in (0..bh.saturating_sub(1)).rev() {
        for x in (0..bw.saturating_sub(1)).rev() {
            let v = at(&d, x, y);
            if v == 0 {
                continue;
            }
            let mut m = v.min(at(&d, x + 1, y) + 3).min(at(&d, x, y + 1) + 3);
            m = m.min(at(&d, x + 1, y + 1) + 4);
            if x > 0 {
                m = m.min(at(&d, x - 1, y + 1) + 4);
            }
            if let Some(c) = d.get_mut(y * bw + x) {
                *c = m;
            }
            if m >= best.0 {
                best = (m, x, y);
            }
        }
    }
    let (m, x, y) = best;
    (m > 0).then(|| {
        (
            [(x + x0) as f64 - 0.5, (y + y0) as f64 - 0.5],
            f64::from(m) / 3.0,
        )
    })
}

/// Foreground (brighter than the tray by Otsu's threshold) that no instrument's template
/// covers (nor comes within 3 px of), in pieces of at least `min_unknown_px`.
fn unexplained(img: &GrayImage, covered: &Mask, opt: &Options) -> Mask {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let raw = img.as_raw();
    // Otsu splits instruments from the tray; on a nearly empty tray it would split the tray's
    // own texture, so the threshold stays well above the tray's level (the median grey).
    let hist = histogram(raw);
    let median = {
        let mut acc = 0;
        (0..256)
            .find(|&i| {
                acc += hist[i] as usize;
                acc * 2 >= raw.len()
            })
            .unwrap_or(0) as u8
    };
    let t = otsu_of(&hist).max(median.saturating_add(40));
    let mut cand = Mask::above(raw, w, h, t);
    cand.clear_where(&covered.dilated(3));
    // Keep only large connected pieces.
    cand.pieces_at_least(opt.min_unknown_px)
}

/// The pixels `x0..x1` of row `y` that can land inside template `t` through `inv` (image →
/// template): where the row's pixel centres map into the template's rectangle, with two
/// pixels to spare either side for rounding; `x0..x0` when none.
fn template_span(inv: &Affine, t: &GrayImage, y: usize, x0: usize, x1: usize) -> (usize, usize) {
    let r = inv.pixels_along_row(y, t.width() as f64, t.height() as f64, x0, x1);
    (r.start, r.end)
}

/// The template's grey level under image pixel (x, y) (nearest texel), `None` outside it.
#[inline]
fn template_at(inv: &Affine, t: &GrayImage, x: usize, y: usize) -> Option<u8> {
    let q = inv.apply([x as f64 + 0.5, y as f64 + 0.5]);
    // Negative (or not a number) lies outside; else the cast truncates as floor would.
    if !(q[0] >= 0.0 && q[1] >= 0.0) {
        return None;
    }
    // (Through i64: the same whole numbers for values this side of 2⁶³, which is far off the
    // template anyway, in fewer instructions than the unsigned conversion.)
    let (qx, qy) = (q[0] as i64 as u64, q[1] as i64 as u64);
    let (tw, th) = (u64::from(t.width()), u64::from(t.height()));
    if qx >= tw || qy >= th {
        return None;
    }
    t.as_raw().get((qy * tw + qx) as usize).copied()
}

/// Otsu's threshold of a grey histogram.
pub fn otsu(raw: &[u8]) -> u8 {
    otsu_of(&histogram(raw))
}

/// How many pixels have each grey level (counted in four interleaved tables, so consecutive
/// equal pixels do not wait on each other's increments).
fn histogram(raw: &[u8]) -> [u64; 256] {
    // In pieces on the picture's threads, the counts summed.
    const PIECE: usize = 1 << 18;
    let pieces = super::threads::map(raw.len().div_ceil(PIECE), |i| {
        histogram_of(
            raw.get(i * PIECE..((i + 1) * PIECE).min(raw.len()))
                .unwrap_or_default(),
        )
    });
    let mut hist = [0u64; 256];
    for piece in pieces {
        for (h, n) in hist.iter_mut().zip(piece) {
            *h += n;
        }
    }
    hist
}

/// [`histogram`] on the calling thread.
fn histogram_of(raw: &[u8]) -> [u64; 256] {
    let mut parts = [[0u32; 256]; 4];
    let mut chunks = raw.chunks_exact(4);
    for c in &mut chunks {
        parts[0][c[0] as usize] += 1;
        parts[1][c[1] as usize] += 1;
        parts[2][c[2] as usize] += 1;
        parts[3][c[3] as usize] += 1;
    }
    let mut hist = [0u64; 256];
    for &v in chunks.remainder() {
        hist[v as usize] += 1;
    }
    for part in &parts {
        for (h, &n) in hist.iter_mut().zip(part) {
            *h += u64::from(n);
        }
    }
    hist
}

/// Otsu's threshold of a histogram.
fn otsu_of(hist: &[u64; 256]) -> u8 {
    let total = hist.iter().sum::<u64>() as f64;
    let sum: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &n)| i as f64 * n as f64)
        .sum();
    let (mut wb, mut sb, mut best, mut t) = (0.0, 0.0, 0.0, 0u8);
    for (i, &n) in hist.iter().enumerate() {
        wb += n as f64;
        if wb == 0.0 {
            continue;
        }
        let wf = total - wb;
        if wf == 0.0 {
            break;
        }
        sb += i as f64 * n as f64;
        let (mb, mf) = (sb / wb, (sum - sb) / wf);
        let between = wb * wf * (mb - mf) * (mb - mf);
        if between > best {
            best = between;
            t = i as u8;
        }
    }
    t
}

/// How much brighter instrument `k` looks than its template: the median ratio over pixels only
/// it covers.
fn gain_of(img: &GrayImage, lib: &Library, f: &Found, occupancy: &Occupancy, k: usize) -> f32 {
    let t = &lib.instruments[f.lib_index.0].sides[f.lib_index.1].image;
    let w = img.width() as usize;
    let raw = img.as_raw();
    let (x0, y0, x1, y1) = f.bbox;
    let mut ratios = Vec::new();
    for y in (y0..y1).step_by(3) {
        for x in (x0..x1).step_by(3) {
            if !occupancy.only(k, x, y) {
                continue;
            }
            let Some(tv) = template_at(&f.inv, t, x, y).map(f32::from) else {
                continue;
            };
            if tv > 60.0 {
                ratios.push(f32::from(raw[y * w + x]) / tv);
            }
        }
    }
    if ratios.is_empty() {
        return 1.0;
    }
    let mid = ratios.len() / 2;
    *ratios.select_nth_unstable_by(mid, f32::total_cmp).1
}

/// 4. Decides which of `a` and `b` lies on the other, if they intersect enough.
#[allow(clippy::too_many_arguments)]
fn decide(
    img: &GrayImage,
    lib: &Library,
    found: &[Found],
    gains: &[f32],
    occupancy: &Occupancy,
    a: usize,
    b: usize,
    opt: &Options,
) -> Option<Occlusion> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let raw = img.as_raw();
    let (fa, fb) = (&found[a], &found[b]);
    let x0 = fa.bbox.0.max(fb.bbox.0);
    let y0 = fa.bbox.1.max(fb.bbox.1);
    let x1 = fa.bbox.2.min(fb.bbox.2);
    let y1 = fa.bbox.3.min(fb.bbox.3);
    if x1 <= x0 || y1 <= y0 {
        return None;
    }
    let (Some(ma), Some(mb)) = (occupancy.each.get(a), occupancy.each.get(b)) else {
        return None;
    };
    // Where both lie, a word at a time (each mask is clear outside its own box).
    let mut n = 0;
    let (mut ix0, mut iy0, mut ix1, mut iy1) = (usize::MAX, usize::MAX, 0, 0);
    for y in y0..y1 {
        for (i, (&p, &q)) in ma.row(y).iter().zip(mb.row(y)).enumerate() {
            let both = p & q;
            if both != 0 {
                n += both.count_ones() as usize;
                ix0 = ix0.min(i * 64 + both.trailing_zeros() as usize);
                ix1 = ix1.max(i * 64 + 64 - both.leading_zeros() as usize);
                iy0 = iy0.min(y);
                iy1 = iy1.max(y + 1);
            }
        }
    }
    if n < opt.min_overlap_px {
        return None;
    }
    // The region: the dilated intersection, with room for the blur and the gradients.
    let grow = opt.dilate_px + 5;
    let rx0 = ix0.saturating_sub(grow);
    let ry0 = iy0.saturating_sub(grow);
    let rx1 = (ix1 + grow).min(w);
    let ry1 = (iy1 + grow).min(h);
    let (rw, rh) = (rx1 - rx0, ry1 - ry0);
    let inter: Vec<bool> = (0..rw * rh)
        .map(|i| {
            let (x, y) = (rx0 + i % rw, ry0 + i / rw);
            ma.get(x, y) && mb.get(x, y)
        })
        .collect();
    let mask = raster::dilate(&inter, rw, rh, opt.dilate_px);
    let sample = |f: &Found, k: usize, x: usize, y: usize| -> Option<f32> {
        let t = &lib.instruments[f.lib_index.0].sides[f.lib_index.1].image;
        let v = template_at(&f.inv, t, x, y)?;
        (v > 0).then(|| v as f32 * gains[k])
    };
    let mut input = Plane::new(rw, rh);
    let mut h1 = Plane::new(rw, rh);
    let mut h2 = Plane::new(rw, rh);
    for y in 0..rh {
        for x in 0..rw {
            let (gx, gy) = (rx0 + x, ry0 + y);
            let i = y * rw + x;
            let here = f32::from(raw[gy * w + gx]);
            input.px[i] = here;
            let va = sample(fa, a, gx, gy);
            let vb = sample(fb, b, gx, gy);
            h1.px[i] = va.or(vb).unwrap_or(here);
            h2.px[i] = vb.or(va).unwrap_or(here);
        }
    }
    let di = eoh::meoh(&raster::blur7(&input), &mask);
    let d1 = eoh::distance(&di, &eoh::meoh(&raster::blur7(&h1), &mask));
    let d2 = eoh::distance(&di, &eoh::meoh(&raster::blur7(&h2), &mask));
    Some(if d1 <= d2 {
        Occlusion {
            upper: a,
            lower: b,
            overlap_px: n,
            distances: (d1, d2),
        }
    } else {
        Occlusion {
            upper: b,
            lower: a,
            overlap_px: n,
            distances: (d2, d1),
        }
    })
}

/// Strongly connected groups (more than one member) of an "a lies on b" relation.
pub fn cycles_of(n: usize, above: &[[usize; 2]]) -> Vec<Vec<usize>> {
    let mut g = petgraph::graph::DiGraph::<(), ()>::new();
    let nodes: Vec<_> = (0..n).map(|_| g.add_node(())).collect();
    for &[a, b] in above {
        g.add_edge(nodes[a], nodes[b], ());
    }
    let mut out: Vec<Vec<usize>> = petgraph::algo::tarjan_scc(&g)
        .into_iter()
        .filter(|c| c.len() > 1)
        .map(|c| {
            let mut v: Vec<usize> = c.iter().map(|n| n.index()).collect();
            v.sort_unstable();
            v
        })
        .collect();
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_gives_each_pixel_its_bit_from_any_start_and_zero_past_the_words() {
        let words = [
            0x8000_0000_0000_0001u64,
            0xdead_beef_0123_4567,
            0xffff_0000_ffff_0000,
        ];
        let bit = |x: usize| words.get(x / 64).map_or(0, |w| (w >> (x % 64) & 1) as u32);
        for x0 in [0, 1, 5, 63, 64, 65, 100, 127, 128, 190, 191, 192, 250] {
            for len in [0, 1, 2, 63, 64, 65, 129, 200] {
                let mut out = vec![7u32; len];
                spread(&words, x0, &mut out);
                let want: Vec<u32> = (x0..x0 + len).map(bit).collect();
                assert_eq!(out, want, "from {x0}, {len} pixels");
            }
        }
    }

    fn found(id: &str, bbox: (usize, usize, usize, usize)) -> Found {
        Found {
            id: id.into(),
            instrument: id.into(),
            kind: "test".into(),
            side: "front".into(),
            code: Some(Code {
                text: id.into(),
                corners: [[0.0; 2]; 4],
            }),
            by: By::Code,
            confidence: 1.0,
            affine: Affine::IDENTITY,
            pose: Pose4 {
                x: 0.0,
                y: 0.0,
                angle: 0.0,
                scale: 1.0,
            },
            area_px: 0,
            touches_unknown: false,
            lib_index: (0, 0),
            bbox,
            inv: Affine::IDENTITY,
            template: (1.0, 1.0),
        }
    }

    /// Two bars: a long horizontal one (bit 0) crossed near its left end by a vertical one
    /// (bit 1), which lies on it.
    fn crossing() -> Identification {
        let (w, h) = (200, 120);
        let (mut bar, mut cross) = (Mask::new_rows(w, h, 50, 70), Mask::new_rows(w, h, 20, 100));
        for y in 50..70 {
            for x in 50..150 {
                bar.set(x, y);
            }
        }
        for y in 20..100 {
            for x in 60..80 {
                cross.set(x, y);
            }
        }
        let occupancy = Occupancy::of(vec![bar, cross], w, h);
        assert_eq!(occupancy.several.count(), 20 * 20);
        assert_eq!(occupancy.any.count(), 100 * 20 + 20 * 80 - 20 * 20);
        Identification {
            size: (w, h),
            instruments: vec![
                found("bar", (50, 50, 150, 70)),
                found("cross", (60, 20, 80, 100)),
            ],
            unknown_codes: vec![],
            occlusions: vec![Occlusion {
                upper: 1,
                lower: 0,
                overlap_px: 400,
                distances: (0.1, 0.5),
            }],
            cycles: vec![],
            next: None,
            unexplained_px: 0,
            timing: (0.0, 0.0),
            occupancy,
            unknown: Mask::new(w, h),
            picks: Vec::new(),
        }
    }

    #[test]
    fn the_pick_point_keeps_the_gripper_clear_of_other_instruments() {
        let id = crossing();
        let opt = Options::default();
        // The bar: the box (41 px) must clear the cross (x < 80) and stay on the bar (x < 150).
        let p = id.pick_point(0, &opt);
        assert!((100.0..=130.0).contains(&p.point[0]), "{p:?}");
        // … and in the middle of the bar's width.
        assert!((58.0..=62.0).contains(&p.point[1]), "{p:?}");
        assert_eq!(
            p.ratio,
            (41 * 20) as f64,
            "the whole bar width under the box, nothing else"
        );
        // The cross: at its ends, away from the bar.
        let q = id.pick_point(1, &opt);
        assert!(q.point[1] < 30.0 || q.point[1] > 90.0, "{q:?}");
    }

    #[test]
    fn choose_takes_what_nothing_lies_on_and_names_what_buries_the_rest() {
        let id = crossing();
        let opt = Options::default();
        assert_eq!(id.occluders(0), vec![1]);
        assert_eq!(id.occluded(1), vec![0]);
        assert_eq!(id.choose(|_| true, &opt).unwrap().index, 1);
        assert_eq!(
            id.choose(|f| f.id == "bar", &opt),
            Err(NoPick::Occluded(vec!["cross".into()]))
        );
        assert_eq!(id.choose(|f| f.id == "none", &opt), Err(NoPick::NotSeen));
    }

    #[test]
    fn a_cycle_still_yields_its_least_occluded_member() {
        let mut id = crossing();
        // Make it a cycle: the bar also lies on the cross.
        id.occlusions.push(Occlusion {
            upper: 0,
            lower: 1,
            overlap_px: 10,
            distances: (0.1, 0.5),
        });
        id.cycles = cycles_of(2, &[[1, 0], [0, 1]]);
        assert_eq!(id.cycles, vec![vec![0, 1]]);
        let p = id.choose(|_| true, &Options::default()).unwrap();
        // Both are occluded once; the cross lies under 10 px only, the bar under 400.
        assert_eq!(p.index, 1);
    }

    #[test]
    fn the_rows_template_span_holds_every_pixel_the_template_covers() {
        let mut rng = crate::rng::Rng::new(9);
        for _ in 0..300 {
            let (tw, th) = (1 + rng.below(120) as u32, 1 + rng.below(60) as u32);
            let t = GrayImage::from_fn(tw, th, |_, _| image::Luma([1 + rng.below(250) as u8]));
            let pose = Pose4 {
                x: rng.uniform() * 300.0 - 50.0,
                y: rng.uniform() * 200.0 - 50.0,
                // Axis-aligned turns too: a row then runs along an edge of the template.
                angle: match rng.below(3) {
                    0 => rng.below(4) as f64 * std::f64::consts::FRAC_PI_2,
                    _ => rng.uniform() * std::f64::consts::TAU,
                },
                scale: 0.3 + 2.0 * rng.uniform(),
            };
            let fwd = Affine::from_pose(&pose, [tw as f64 / 2.0, th as f64 / 2.0]);
            let inv = fwd.inverse().unwrap();
            let (w, h) = (260, 180);
            for y in 0..h {
                // A window the row misses (an empty or turned-round one) has no stretch.
                assert!(inv.pixels_along_row(y, 1.0, 1.0, 90, 40).is_empty());
                let (a, b) = template_span(&inv, &t, y, 0, w);
                for x in 0..w {
                    // The plain definition: the floor of the mapped centre inside the template.
                    let q = inv.apply([x as f64 + 0.5, y as f64 + 0.5]);
                    let inside = q[0].floor() >= 0.0
                        && q[1].floor() >= 0.0
                        && q[0].floor() < tw as f64
                        && q[1].floor() < th as f64;
                    assert_eq!(
                        template_at(&inv, &t, x, y).is_some(),
                        inside,
                        "{pose:?} {x},{y}"
                    );
                    assert!(
                        !inside || (a..b).contains(&x),
                        "{pose:?} {x},{y} outside {a}..{b}"
                    );
                }
            }
        }
    }

    #[test]
    fn otsu_splits_two_levels() {
        let mut v = vec![40u8; 1000];
        v.extend(vec![180u8; 300]);
        let t = otsu(&v);
        assert!((40..180).contains(&t), "{t}");
    }
}
