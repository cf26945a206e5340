//! Trays of instruments: piling them (random 4-DOF poses, random stacking, crossings, now and
//! then an occlusion cycle) and rendering the camera's view under varied lighting (gain, an
//! illumination gradient, drop shadows, highlights, blur, sensor noise), with the ground truth.
//! `errand scene generate` and the simulator's camera both use it.
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the picture's own width and height, and every table is sized from them; `fuzz/` drives arbitrary pictures through this code (the `barcodes` and `identify` targets)"
)]

use image::GrayImage;
use serde::{Deserialize, Serialize};

use super::geometry::{Affine, Pose4};
use super::library::Library;
use super::raster::{self, Plane};
use crate::rng::Rng;

/// Version of the scene generator: scenes made by another version differ for the same seed.
pub const GENERATOR: u32 = 3;

/// Camera image size of the demo tray camera.
pub const DEFAULT_SIZE: (usize, usize) = (1600, 1200);

/// One instrument lying in a tray.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Placed {
    /// Library id.
    pub id: String,
    /// The side facing up.
    pub side: String,
    /// Its pose in the image.
    pub pose: Pose4,
    /// Height in the pile at its centre (larger is higher).
    pub z: f64,
    /// How its height changes across the image (per pixel in x and y): an instrument propped on
    /// another at one end. Non-zero only for the members of an occlusion cycle.
    #[serde(default)]
    pub tilt: [f64; 2],
    /// Whether its code is smudged past reading (debris on the dirty side).
    #[serde(default)]
    pub smudged: bool,
}

impl Placed {
    fn height_at(&self, p: [f64; 2]) -> f64 {
        self.z + self.tilt[0] * (p[0] - self.pose.x) + self.tilt[1] * (p[1] - self.pose.y)
    }
}

/// How a picture is lit and taken.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lighting {
    /// Overall gain.
    pub gain: f64,
    /// Relative brightness change per 1000 pixels in x and y.
    pub gradient: [f64; 2],
    /// Drop shadow offset per unit of height, pixels.
    pub shadow: [f64; 2],
    /// How much a shadow darkens (0: none, 1: black).
    pub shadow_depth: f64,
    /// Specular highlights: about this many in every twelve instruments catch one.
    pub highlights: u32,
    /// Gaussian blur, pixels.
    pub blur: f64,
    /// Sensor noise, grey levels (standard deviation).
    pub noise: f64,
    /// Seed of the highlight places and the noise.
    pub seed: u64,
}

impl Lighting {
    /// Even, clean light.
    pub fn plain() -> Self {
        Lighting {
            gain: 1.0,
            gradient: [0.0, 0.0],
            shadow: [0.0, 0.0],
            shadow_depth: 0.0,
            highlights: 0,
            blur: 0.0,
            noise: 0.0,
            seed: 0,
        }
    }

    /// Random light within what a tray camera sees.
    pub fn random(rng: &mut Rng) -> Self {
        let dir = rng.uniform() * std::f64::consts::TAU;
        let len = 3.0 + 4.0 * rng.uniform();
        Lighting {
            gain: 0.75 + 0.5 * rng.uniform(),
            gradient: [0.3 * (rng.uniform() - 0.5), 0.3 * (rng.uniform() - 0.5)],
            shadow: [len * dir.cos(), len * dir.sin()],
            shadow_depth: 0.2 + 0.3 * rng.uniform(),
            highlights: (rng.uniform() * 6.0) as u32,
            blur: 1.2 * rng.uniform(),
            noise: 1.0 + 5.0 * rng.uniform(),
            seed: rng.next_u64(),
        }
    }
}

/// A tray: what lies in it, how it is lit, the picture's size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tray {
    /// Picture width, pixels.
    pub width: usize,
    /// Picture height, pixels.
    pub height: usize,
    /// The instruments, in no particular order.
    pub placed: Vec<Placed>,
    /// The light.
    pub lighting: Lighting,
}

/// What is true of a rendered tray.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Truth {
    /// Every instrument, in the tray's order.
    pub instruments: Vec<TruthInstrument>,
    /// `[a, b]`: instrument `a` lies on `b` where they overlap (indices into `instruments`).
    pub above: Vec<[usize; 2]>,
    /// Groups of instruments lying on each other in a circle.
    pub cycles: Vec<Vec<usize>>,
}

/// One instrument of the ground truth.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TruthInstrument {
    /// Library id.
    pub id: String,
    /// The side facing up.
    pub side: String,
    /// Its pose.
    pub pose: Pose4,
    /// Its code's corners in the image (TL, TR, BR, BL).
    pub code: [[f64; 2]; 4],
    /// Whether nothing covers its code (nor the code's quiet zone).
    pub code_visible: bool,
    /// Pixels of it that show.
    pub visible_px: usize,
}

/// Background grey of the tray's towel.
const TOWEL: f32 = 42.0;

struct Layer<'a> {
    index: usize,
    placed: &'a Placed,
    inv: Affine,
    template: &'a Plane,
    bbox: (usize, usize, usize, usize),
}

/// Renders a tray: the picture, the ground truth, and which instrument shows at each pixel
/// (`-1`: the towel).
pub fn render(lib: &Library, tray: &Tray) -> Result<(GrayImage, Truth, Vec<i16>), String> {
    let c = compose(lib, tray)?;
    let mut plane = c.plane;
    let mut rng = c.rng;
    let noise = tray.lighting.noise;
    if noise > 0.0 {
        for v in &mut plane.px {
            *v += (rng.normal() * noise) as f32;
        }
    }
    let img = plane.to_gray();
    let truth = truth_of(lib, tray, &c.layers, &c.coverage, &c.top_id)?;
    Ok((img, truth, c.top_id))
}

/// The tray as the camera sees it before sensor noise: every instrument, smudge, shadow,
/// highlight, the light and the blur, as grey levels (not yet rounded). What does not change
/// between two pictures of the same tray; [`with_noise`] makes each picture from it.
pub fn clean_plane(lib: &Library, tray: &Tray) -> Result<Plane, String> {
    draw_window(lib, tray, (0, 0, tray.width, tray.height))
}

/// The clean picture's pixels inside `r`, each as drawing the whole tray gives it: drawn with
/// a margin of [`REACH`] all round, in bands of rows on [`threads`](super::threads) (each
/// band with its own margin).
fn draw_window(lib: &Library, tray: &Tray, r: Window) -> Result<Plane, String> {
    let (w, h) = (tray.width, tray.height);
    let (x0, y0, x1, y1) = (r.0.min(w), r.1.min(h), r.2.min(w), r.3.min(h));
    let (rw, rows) = (x1.saturating_sub(x0), y1.saturating_sub(y0));
    // Bands of at least 128 rows: the margins are drawn twice.
    let parts = super::threads::get().min(rows / 128).max(1);
    let per = rows.div_ceil(parts).max(1);
    let bands = super::threads::map(parts, |b| {
        let (b0, b1) = ((y0 + b * per).min(y1), (y0 + (b + 1) * per).min(y1));
        let win = (
            x0.saturating_sub(REACH),
            b0.saturating_sub(REACH),
            (x1 + REACH).min(w),
            (b1 + REACH).min(h),
        );
        let part = compose_in(lib, tray, win, false)?.plane;
        let mut out = Vec::with_capacity(rw * (b1 - b0));
        for y in b0..b1 {
            let src = (y - win.1) * part.w + (x0 - win.0);
            out.extend_from_slice(part.px.get(src..src + rw).unwrap_or_default());
        }
        Ok::<_, String>(out)
    });
    let mut px = Vec::with_capacity(rw * rows);
    for band in bands {
        px.extend(band?);
    }
    Ok(Plane { w: rw, h: rows, px })
}

/// A picture of `plane` with fresh sensor noise of σ `sigma` grey levels from `seed`: normal
/// deviates from a table of 65,536 (drawn once), four pixels per draw of the generator, in
/// bands of rows on [`threads`](super::threads) — each band's generator skipped ahead to where
/// the one stream would be, so the picture is the same whatever the threads.
pub fn with_noise(plane: &Plane, sigma: f64, seed: u64) -> GrayImage {
    let table = noise_table();
    let rng = Rng::new(seed);
    let s = sigma as f32;
    // Bands of whole blocks: a block's first pixel is a multiple of four, one draw in.
    const BLOCK: usize = 4096;
    let n = plane.px.len();
    let parts = super::threads::get().min(n.div_ceil(BLOCK)).max(1);
    let per = n.div_ceil(BLOCK).div_ceil(parts) * BLOCK;
    let mut raw = vec![0u8; n];
    super::threads::for_chunks(&mut raw, per, |b, out| {
        let from = b * per;
        let mut rng = rng.skipped((from / 4) as u64);
        let px = plane.px.get(from..from + out.len()).unwrap_or_default();
        // In blocks: the table's values gathered first (four 16-bit indices from each draw),
        // then the arithmetic in one straight loop the compiler vectorises.
        let mut noise = [0f32; BLOCK];
        for (o, px) in out.chunks_mut(BLOCK).zip(px.chunks(BLOCK)) {
            for q in noise.chunks_exact_mut(4).take(px.len().div_ceil(4)) {
                // 16-bit indices: always inside the table.
                let bits = rng.next_u64();
                q[0] = table[(bits & 0xffff) as usize];
                q[1] = table[(bits >> 16 & 0xffff) as usize];
                q[2] = table[(bits >> 32 & 0xffff) as usize];
                q[3] = table[(bits >> 48) as usize];
            }
            for ((o, &v), &e) in o.iter_mut().zip(px).zip(noise.iter()) {
                *o = raster::round_u8(v + s * e);
            }
        }
    });
    #[allow(clippy::expect_used)] // `raw` has exactly one value per pixel.
    GrayImage::from_raw(plane.w as u32, plane.h as u32, raw).expect("w*h values")
}

/// 65,536 draws of the standard normal, made once: a picture's noise is looked up in it.
fn noise_table() -> &'static [f32; 65536] {
    static TABLE: std::sync::OnceLock<Box<[f32; 65536]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut rng = Rng::new(0x6e01_5e7a_b1e5);
        let mut t = Box::new([0f32; 65536]);
        for v in t.iter_mut() {
            *v = rng.normal() as f32;
        }
        t
    })
}

/// What [`compose`] leaves: the clean picture, the generator as the noise would go on with it,
/// and what the ground truth is computed from.
struct Composed<'a> {
    plane: Plane,
    rng: Rng,
    layers: Vec<Layer<'a>>,
    coverage: Vec<Vec<f32>>,
    top_id: Vec<i16>,
}

/// A window `x0..x1 × y0..y1` of the picture.
type Window = (usize, usize, usize, usize);

/// Where an instrument's reach ends, pixels around its outline: the drop shadows it casts
/// (two steps of at most 7 px), their softening (3 px) and the lens blur (at most 4 px).
const REACH: usize = 32;

/// A generator for one instrument's own draws (its reflectivity, its highlight), from the light
/// and the instrument alone: taking another instrument out leaves its look as it was.
fn own_rng(seed: u64, p: &Placed) -> Rng {
    let mut h = seed ^ 0x005e_ed0f_1a7e;
    for b in p.id.bytes().chain(p.side.bytes()) {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    for v in [p.pose.x, p.pose.y, p.pose.angle, p.pose.scale, p.z] {
        h = (h ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
    }
    Rng::new(h)
}

fn compose<'a>(lib: &'a Library, tray: &'a Tray) -> Result<Composed<'a>, String> {
    compose_in(lib, tray, (0, 0, tray.width, tray.height), true)
}

/// The clean picture inside `win` (which every pixel's value is computed from: pixels within
/// [`REACH`] of its edges may differ from a whole picture's), with the ground truth's coverage
/// when `truth` is set.
fn compose_in<'a>(
    lib: &'a Library,
    tray: &'a Tray,
    win: Window,
    truth: bool,
) -> Result<Composed<'a>, String> {
    let (w, h) = (tray.width, tray.height);
    let (wx0, wy0, wx1, wy1) = (win.0.min(w), win.1.min(h), win.2.min(w), win.3.min(h));
    let (ww, wh) = (wx1.saturating_sub(wx0), wy1.saturating_sub(wy0));
    let mut layers = Vec::new();
    for (index, p) in tray.placed.iter().enumerate() {
        let (_, side) = lookup(lib, &p.id, &p.side)?;
        let plane = side.plane();
        let fwd = Affine::from_pose(&p.pose, side.center());
        let inv = fwd.inverse().ok_or("a pose with zero scale")?;
        let (tw, th) = (plane.w as f64, plane.h as f64);
        let pts = [[0.0, 0.0], [tw, 0.0], [tw, th], [0.0, th]].map(|q| fwd.apply(q));
        let (x0, y0, x1, y1) = raster::pixel_box(&pts, w, h);
        layers.push(Layer {
            index,
            placed: p,
            inv,
            template: plane,
            bbox: (x0, y0, x1, y1),
        });
    }
    layers.sort_by(|a, b| a.placed.z.total_cmp(&b.placed.z));
    let n = ww * wh;
    let mut value = vec![TOWEL; n];
    let mut top_z = vec![f32::NEG_INFINITY; n];
    let mut top_id = vec![-1i16; n];
    let mut top_cov = vec![0f32; n];
    let lt = &tray.lighting;
    // Per-instrument reflectivity: steel is not all alike.
    let gains: Vec<f32> = tray
        .placed
        .iter()
        .map(|p| (0.85 + 0.3 * own_rng(lt.seed, p).uniform()) as f32)
        .collect();
    let mut coverage = vec![Vec::new(); tray.placed.len()];
    for l in &layers {
        let (bx0, by0, bx1, by1) = l.bbox;
        let bw = bx1.saturating_sub(bx0);
        let mut cov = if truth {
            vec![0f32; bw * by1.saturating_sub(by0)]
        } else {
            Vec::new()
        };
        let t = &l.template;
        let (tw, th) = (t.w as f64, t.h as f64);
        for y in by0.max(wy0)..by1.min(wy1) {
            // Only where the row can meet the template.
            for x in l
                .inv
                .pixels_along_row(y, tw, th, bx0.max(wx0), bx1.min(wx1))
            {
                let q = l.inv.apply([x as f64 + 0.5, y as f64 + 0.5]);
                // The grey level and the coverage (from the template's own anti-aliased rim:
                // full inside) share their four texels.
                let Some((v, c)) = sample_and_cover(t, q) else {
                    continue;
                };
                if v <= 0.0 || c <= 0.02 {
                    continue;
                }
                if let Some(slot) = cov.get_mut((y - by0) * bw + (x - bx0)) {
                    *slot = c;
                }
                let i = (y - wy0) * ww + (x - wx0);
                let z = l.placed.height_at([x as f64, y as f64]) as f32;
                let intensity = (v / c.max(0.35)).min(255.0) * gains[l.index];
                if z > top_z[i] {
                    value[i] = c * intensity + (1.0 - c) * value[i];
                    if c >= 0.5 {
                        top_z[i] = z;
                        top_id[i] = l.index as i16;
                        top_cov[i] = c;
                    }
                } else {
                    let through = (1.0 - top_cov[i]).max(0.0) * c;
                    value[i] += through * (intensity - value[i]);
                }
            }
        }
        coverage[l.index] = cov;
    }
    smudge(lib, tray, win, &mut value, &top_id)?;
    if lt.shadow_depth > 0.0 {
        drop_shadows(lt, (wx0, wy0, wx1, wy1), &mut value, &top_z);
    }
    highlights(tray, win, &mut value, &top_id);
    // Gain and an illumination gradient: 1 + the column's part + the row's part, each worked
    // out once (the same sums in the same order as pixel by pixel).
    let across: Vec<f64> = (wx0..wx1)
        .map(|x| 1.0 + lt.gradient[0] * (x as f64 - w as f64 / 2.0) / 1000.0)
        .collect();
    for (y, row) in (wy0..wy1).zip(value.chunks_mut(ww.max(1))) {
        let down = lt.gradient[1] * (y as f64 - h as f64 / 2.0) / 1000.0;
        for (v, &a) in row.iter_mut().zip(&across) {
            *v *= (lt.gain * (a + down)) as f32;
        }
    }
    let mut plane = Plane {
        w: ww,
        h: wh,
        px: value,
    };
    if lt.blur > 0.05 {
        let size = (2.0 * (3.0 * lt.blur).ceil() + 1.0) as usize;
        plane = raster::blur(&plane, &raster::gaussian_kernel(size, lt.blur as f32));
    }
    Ok(Composed {
        plane,
        rng: Rng::new(lt.seed ^ 0x5eed),
        layers,
        coverage,
        top_id,
    })
}

/// Smudged codes: a dark smear over most of each smudged instrument's code where it shows.
fn smudge(
    lib: &Library,
    tray: &Tray,
    win: Window,
    value: &mut [f32],
    top_id: &[i16],
) -> Result<(), String> {
    let (w, h) = (tray.width, tray.height);
    let (wx0, wy0, wx1, wy1) = (win.0.min(w), win.1.min(h), win.2.min(w), win.3.min(h));
    let ww = wx1.saturating_sub(wx0);
    for (k, p) in tray.placed.iter().enumerate() {
        if !p.smudged {
            continue;
        }
        let (_, side) = lookup(lib, &p.id, &p.side)?;
        let Some(corners) = side.corners else {
            continue;
        };
        let fwd = Affine::from_pose(&p.pose, side.center());
        let code = corners.map(|c| fwd.apply(c));
        let (x0, y0, x1, y1) = raster::pixel_box(&code, w, h);
        let c = centre(&code);
        let r = 0.45 * (code[0][0] - code[2][0]).hypot(code[0][1] - code[2][1]);
        for y in y0.max(wy0)..y1.min(wy1) {
            for x in x0.max(wx0)..x1.min(wx1) {
                let d = ((x as f64 - c[0]) / r).powi(2) + ((y as f64 - c[1]) / (0.6 * r)).powi(2);
                let i = (y - wy0) * ww + (x - wx0);
                if d <= 1.0 && top_id[i] == k as i16 {
                    value[i] = 0.1 * value[i] + 80.0;
                }
            }
        }
    }
    Ok(())
}

/// Drop shadows: darker where something higher is offset towards the light.
/// `win` is the window already clamped to the tray.
fn drop_shadows(lt: &Lighting, win: Window, value: &mut [f32], top_z: &[f32]) {
    let (wx0, wy0, wx1, wy1) = (win.0, win.1, win.2, win.3);
    let (ww, wh) = (wx1.saturating_sub(wx0), wy1.saturating_sub(wy0));
    let n = ww * wh;
    let mut shade = vec![0f32; n];
    // Where each step's offset lands, column by column and row by row (the same sums as
    // pixel by pixel), `None` off the window.
    let land = |v: usize, off: f64, lo: usize, hi: usize| {
        let s = v as f64 - off;
        (s >= lo as f64 && s < hi as f64).then(|| s as usize - lo)
    };
    let steps = [1.0f64, 2.0];
    let cols: Vec<[Option<usize>; 2]> = (wx0..wx1)
        .map(|x| steps.map(|step| land(x, lt.shadow[0] * step, wx0, wx1)))
        .collect();
    for y in wy0..wy1 {
        let here_row = &top_z[(y - wy0) * ww..(y - wy0 + 1) * ww];
        let out = &mut shade[(y - wy0) * ww..(y - wy0 + 1) * ww];
        // Height differences are stacking steps; the offset grows with the step. Shaded
        // where either step's offset lands higher (the shade starts clear).
        for (k, &step) in steps.iter().enumerate() {
            let Some(sy) = land(y, lt.shadow[1] * step, wy0, wy1) else {
                continue;
            };
            let there_row = &top_z[sy * ww..(sy + 1) * ww];
            let rise = 0.5 * step as f32;
            for ((o, &here), col) in out.iter_mut().zip(here_row).zip(&cols) {
                let Some(&there) = col[k].and_then(|sx| there_row.get(sx)) else {
                    continue;
                };
                if there > here + rise || (here == f32::NEG_INFINITY && there > f32::NEG_INFINITY) {
                    *o = 1.0;
                }
            }
        }
    }
    let soft = raster::blur(
        &Plane {
            w: ww,
            h: wh,
            px: shade,
        },
        &raster::gaussian_kernel(7, 2.0),
    );
    for (v, s) in value.iter_mut().zip(&soft.px) {
        *v *= 1.0 - lt.shadow_depth as f32 * s;
    }
}

/// Highlights: elongated specular streaks, on about `highlights` of every twelve instruments
/// (shiny steel catches the light here and there, not all on one instrument).
fn highlights(tray: &Tray, win: Window, value: &mut [f32], top_id: &[i16]) {
    let lt = &tray.lighting;
    let (w, h) = (tray.width, tray.height);
    let (wx0, wy0, wx1, wy1) = (win.0.min(w), win.1.min(h), win.2.min(w), win.3.min(h));
    let ww = wx1.saturating_sub(wx0);
    for (k, p) in tray.placed.iter().enumerate() {
        let mut rng = own_rng(lt.seed, p);
        let _gain = rng.uniform();
        if rng.uniform() >= lt.highlights as f64 / 12.0 {
            continue;
        }
        let along = (rng.uniform() - 0.5) * 250.0 * p.pose.scale;
        let (s, c) = p.pose.angle.sin_cos();
        let (cx, cy) = (p.pose.x + c * along, p.pose.y + s * along);
        let (la, lb) = (40.0 + 60.0 * rng.uniform(), 4.0 + 6.0 * rng.uniform());
        let amp = (50.0 + 90.0 * rng.uniform()) as f32;
        let r = (la * 3.0) as i64;
        let (ys, xs) = (
            (cy as i64 - r).max(wy0 as i64)..(cy as i64 + r).min(wy1 as i64),
            (cx as i64 - r).max(wx0 as i64)..(cx as i64 + r).min(wx1 as i64),
        );
        for y in ys {
            for x in xs.clone() {
                let i = (y as usize - wy0) * ww + (x as usize - wx0);
                if top_id[i] != k as i16 {
                    continue;
                }
                let (dx, dy) = (x as f64 - cx, y as f64 - cy);
                let u = dx * c + dy * s;
                let v = -dx * s + dy * c;
                let g = (-(u * u) / (2.0 * la * la) - (v * v) / (2.0 * lb * lb)).exp() as f32;
                value[i] += amp * g;
            }
        }
    }
}

/// Where `p` can change the clean picture of a `w × h` tray: its outline grown by [`REACH`].
fn reach_of(lib: &Library, p: &Placed, w: usize, h: usize) -> Result<Window, String> {
    let (_, side) = lookup(lib, &p.id, &p.side)?;
    let fwd = Affine::from_pose(&p.pose, side.center());
    let (tw, th) = (side.image.width() as f64, side.image.height() as f64);
    let pts = [[0.0, 0.0], [tw, 0.0], [tw, th], [0.0, th]].map(|q| fwd.apply(q));
    let (x0, y0, x1, y1) = raster::pixel_box(&pts, w, h);
    Ok((
        x0.saturating_sub(REACH),
        y0.saturating_sub(REACH),
        (x1 + REACH).min(w),
        (y1 + REACH).min(h),
    ))
}

/// Makes `plane`, the clean picture of `before`, that of `now`, drawing again only around the
/// instruments that came, went or moved: the same picture, value for value, as
/// [`clean_plane`] of `now`. `false` (and `plane` as it was) when the light or the size
/// changed, or so much moved that drawing it all is as cheap.
pub fn update_plane(
    lib: &Library,
    before: &Tray,
    plane: &mut Plane,
    now: &Tray,
) -> Result<bool, String> {
    let same_light =
        serde_json::to_value(&before.lighting).ok() == serde_json::to_value(&now.lighting).ok();
    if !same_light
        || (before.width, before.height) != (now.width, now.height)
        || (plane.w, plane.h) != (now.width, now.height)
    {
        return Ok(false);
    }
    let same = |a: &Placed, b: &Placed| {
        a.id == b.id
            && a.side == b.side
            && a.pose == b.pose
            && a.z == b.z
            && a.tilt == b.tilt
            && a.smudged == b.smudged
    };
    let mut changed = Vec::new();
    for p in &before.placed {
        if !now.placed.iter().any(|q| same(p, q)) {
            changed.push(reach_of(lib, p, now.width, now.height)?);
        }
    }
    for q in &now.placed {
        if !before.placed.iter().any(|p| same(p, q)) {
            changed.push(reach_of(lib, q, now.width, now.height)?);
        }
    }
    let area: usize = changed.iter().map(|r| (r.2 - r.0) * (r.3 - r.1)).sum();
    if area * 2 > now.width * now.height {
        return Ok(false);
    }
    // Drawn first, then copied in: an error leaves `plane` as it was.
    let parts = changed
        .into_iter()
        .map(|r| draw_window(lib, now, r).map(|p| (r, p)))
        .collect::<Result<Vec<_>, String>>()?;
    for (r, part) in parts {
        for y in r.1..r.3 {
            let src = (y - r.1) * part.w;
            let dst = y * plane.w + r.0;
            plane.px[dst..dst + part.w].copy_from_slice(&part.px[src..src + part.w]);
        }
    }
    Ok(true)
}

/// The bilinear grey level at `q` and its coverage, `None` outside the template: what
/// `Plane::sample` and [`mask_cover`] give, read from the four texels once where all four lie
/// inside.
#[inline]
fn sample_and_cover(t: &Plane, q: [f64; 2]) -> Option<(f32, f32)> {
    let (fx, fy) = (q[0] - 0.5, q[1] - 0.5);
    if fx < 0.0 || fy < 0.0 || fx >= (t.w as f64 - 1.0) || fy >= (t.h as f64 - 1.0) {
        let v = t.sample(q[0], q[1])?;
        return Some((v, if v > 0.0 { mask_cover(t, q) } else { 0.0 }));
    }
    // Not negative: truncated as `floor` would (through i64, cheaper than the unsigned cast).
    let (x0, y0) = (fx as i64 as usize, fy as i64 as usize);
    let (ax, ay) = ((fx - x0 as f64) as f32, (fy - y0 as f64) as f32);
    let i = y0 * t.w + x0;
    let (a, b, c, d) = (t.px[i], t.px[i + 1], t.px[i + t.w], t.px[i + t.w + 1]);
    let v = (a * (1.0 - ax) + b * ax) * (1.0 - ay) + (c * (1.0 - ax) + d * ax) * ay;
    if v <= 0.0 {
        return Some((v, 0.0));
    }
    let on = |p: f32| (p > 0.0) as u8 as f32;
    let top = on(a) * (1.0 - ax) + on(b) * ax;
    let bottom = on(c) * (1.0 - ax) + on(d) * ax;
    Some((v, top * (1.0 - ay) + bottom * ay))
}

/// Coverage of a template pixel position: 1 well inside the instrument, falling to 0 across its
/// anti-aliased rim (the template's 0 is the background).
fn mask_cover(t: &Plane, q: [f64; 2]) -> f32 {
    let x = q[0] - 0.5;
    let y = q[1] - 0.5;
    let x0 = x.floor() as i64;
    let y0 = y.floor() as i64;
    let ax = (x - x0 as f64) as f32;
    let ay = (y - y0 as f64) as f32;
    let on = |xx: i64, yy: i64| -> f32 {
        if xx < 0 || yy < 0 || xx >= t.w as i64 || yy >= t.h as i64 {
            0.0
        } else {
            (t.at(xx as usize, yy as usize) > 0.0) as u8 as f32
        }
    };
    let top = on(x0, y0) * (1.0 - ax) + on(x0 + 1, y0) * ax;
    let bottom = on(x0, y0 + 1) * (1.0 - ax) + on(x0 + 1, y0 + 1) * ax;
    top * (1.0 - ay) + bottom * ay
}

fn lookup<'a>(
    lib: &'a Library,
    id: &str,
    side: &str,
) -> Result<(&'a super::library::Instrument, &'a super::library::Side), String> {
    let inst = lib
        .instrument(id)
        .ok_or_else(|| format!("no instrument `{id}` in the template library"))?;
    let s = inst
        .sides
        .iter()
        .find(|s| s.name == side)
        .ok_or_else(|| format!("`{id}` has no side `{side}`"))?;
    Ok((inst, s))
}

fn truth_of(
    lib: &Library,
    tray: &Tray,
    layers: &[Layer],
    coverage: &[Vec<f32>],
    top_id: &[i16],
) -> Result<Truth, String> {
    let w = tray.width;
    let mut bbox = vec![(0, 0, 0, 0); tray.placed.len()];
    for l in layers {
        bbox[l.index] = l.bbox;
    }
    let mut instruments = Vec::new();
    for (k, p) in tray.placed.iter().enumerate() {
        let (_, side) = lookup(lib, &p.id, &p.side)?;
        let fwd = Affine::from_pose(&p.pose, side.center());
        // A side without a code: a point at its centre, never visible.
        let has_code = side.corners.is_some();
        let corners = side.corners.unwrap_or([side.center(); 4]);
        let code = corners.map(|c| fwd.apply(c));
        // The code and one module of quiet zone around it.
        let c = centre(&code);
        let grown = code.map(|q| [c[0] + (q[0] - c[0]) * 1.18, c[1] + (q[1] - c[1]) * 1.18]);
        let (x0, y0, x1, y1) = raster::pixel_box(&grown, tray.width, tray.height);
        let mut visible = has_code && x1 > x0 && y1 > y0;
        let inside_image = grown.iter().all(|q| {
            q[0] >= 0.0 && q[1] >= 0.0 && q[0] < tray.width as f64 && q[1] < tray.height as f64
        });
        visible &= inside_image;
        'scan: for y in y0..y1 {
            for x in x0..x1 {
                if super::datamatrix::inside_quad(&grown, [x as f64 + 0.5, y as f64 + 0.5])
                    && top_id[y * w + x] != k as i16
                {
                    visible = false;
                    break 'scan;
                }
            }
        }
        let visible_px = top_id.iter().filter(|&&t| t == k as i16).count();
        instruments.push(TruthInstrument {
            id: p.id.clone(),
            side: p.side.clone(),
            pose: p.pose,
            code,
            code_visible: visible,
            visible_px,
        });
    }
    // Who lies on whom: where both cover a pixel, the higher one.
    let mut above = Vec::new();
    let n = tray.placed.len();
    for a in 0..n {
        for b in a + 1..n {
            let (ax0, ay0, ax1, ay1) = bbox[a];
            let (bx0, by0, bx1, by1) = bbox[b];
            let (x0, y0, x1, y1) = (ax0.max(bx0), ay0.max(by0), ax1.min(bx1), ay1.min(by1));
            if x1 <= x0 || y1 <= y0 {
                continue;
            }
            let (mut a_up, mut b_up) = (0usize, 0usize);
            for y in y0..y1 {
                for x in x0..x1 {
                    let ca = coverage[a][(y - ay0) * (ax1 - ax0) + (x - ax0)];
                    let cb = coverage[b][(y - by0) * (bx1 - bx0) + (x - bx0)];
                    if ca >= 0.5 && cb >= 0.5 {
                        let p = [x as f64, y as f64];
                        if tray.placed[a].height_at(p) > tray.placed[b].height_at(p) {
                            a_up += 1;
                        } else {
                            b_up += 1;
                        }
                    }
                }
            }
            if a_up + b_up >= 20 {
                above.push(if a_up >= b_up { [a, b] } else { [b, a] });
            }
        }
    }
    let cycles = super::identify::cycles_of(n, &above);
    Ok(Truth {
        instruments,
        above,
        cycles,
    })
}

fn centre(q: &[[f64; 2]; 4]) -> [f64; 2] {
    [
        q.iter().map(|p| p[0]).sum::<f64>() / 4.0,
        q.iter().map(|p| p[1]).sum::<f64>() / 4.0,
    ]
}

/// Piles `members` (library id, side) into a `w × h` tray: random poses drawn towards the
/// middle so that instruments cross, a random stacking order, and — when `cycle` is set and
/// there are at least three — three of them propped on each other in a circle.
pub fn pile(
    lib: &Library,
    members: &[(String, String)],
    w: usize,
    h: usize,
    cycle: bool,
    rng: &mut Rng,
) -> Result<Vec<Placed>, String> {
    let mut placed = Vec::new();
    let n = members.len();
    let mut order: Vec<usize> = (0..n).collect();
    shuffle(&mut order, rng);
    let cycle = cycle && n >= 3;
    for (k, (id, side)) in members.iter().enumerate() {
        let (_, s) = lookup(lib, id, side)?;
        let (tw, th) = (s.image.width() as f64, s.image.height() as f64);
        let mut pose = Pose4 {
            x: w as f64 / 2.0,
            y: h as f64 / 2.0,
            angle: 0.0,
            scale: 1.0,
        };
        for _attempt in 0..200 {
            pose = Pose4 {
                x: w as f64 / 2.0 + rng.normal() * w as f64 * 0.2,
                y: h as f64 / 2.0 + rng.normal() * h as f64 * 0.2,
                angle: rng.uniform() * std::f64::consts::TAU,
                scale: 0.9 + 0.2 * rng.uniform(),
            };
            if fits(&pose, tw, th, w, h) {
                break;
            }
        }
        if !fits(&pose, tw, th, w, h) {
            // Small trays: shrink into the middle.
            pose = Pose4 {
                x: w as f64 / 2.0,
                y: h as f64 / 2.0,
                angle: 0.0,
                scale: (w as f64 / (tw + 20.0)).min(1.0),
            };
        }
        placed.push(Placed {
            id: id.clone(),
            side: side.clone(),
            pose,
            z: order[k] as f64 + 1.0,
            tilt: [0.0, 0.0],
            smudged: false,
        });
    }
    if cycle {
        // Three instruments as the sides of a triangle around a random point, each propped up
        // at its head end, which lies on the next one's tail.
        let cx = w as f64 / 2.0 + rng.normal() * w as f64 * 0.1;
        let cy = h as f64 / 2.0 + rng.normal() * h as f64 * 0.1;
        let turn = rng.uniform() * std::f64::consts::TAU;
        let top = n as f64 + 2.0;
        for j in 0..3 {
            let (id, side) = &members[j];
            let (_, s) = lookup(lib, id, side)?;
            let len = s.image.width() as f64;
            let theta = turn + j as f64 * std::f64::consts::TAU / 3.0;
            // Each side's direction; the triangle's side length is ~70% of the instrument.
            let r = len * 0.7 / (2.0 * 3f64.sqrt()) * 1.0;
            let nx = cx + r * (theta + std::f64::consts::FRAC_PI_2).cos();
            let ny = cy + r * (theta + std::f64::consts::FRAC_PI_2).sin();
            let dir = theta;
            let pose = Pose4 {
                x: nx,
                y: ny,
                angle: dir,
                scale: 0.95,
            };
            // Height rises along the instrument's +x axis: 3 units over its length.
            let slope = 3.0 / (len * 0.5);
            let p = &mut placed[j];
            p.pose = pose;
            p.z = top;
            p.tilt = [slope * dir.cos(), slope * dir.sin()];
        }
    }
    Ok(placed)
}

fn fits(p: &Pose4, tw: f64, th: f64, w: usize, h: usize) -> bool {
    let t = Affine::from_pose(p, [tw / 2.0, th / 2.0]);
    [[0.0, 0.0], [tw, 0.0], [tw, th], [0.0, th]]
        .iter()
        .all(|&q| {
            let r = t.apply(q);
            r[0] >= 8.0 && r[1] >= 8.0 && r[0] <= w as f64 - 8.0 && r[1] <= h as f64 - 8.0
        })
}

fn shuffle<T>(v: &mut [T], rng: &mut Rng) {
    for i in (1..v.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        v.swap(i, j);
    }
}

/// A random tray for scene generation: 8–14 distinct instruments (now and then a second copy
/// of one), random sides, an occlusion cycle in about one scene in eight.
pub fn random_tray(lib: &Library, w: usize, h: usize, rng: &mut Rng) -> Result<Tray, String> {
    let mut ids: Vec<usize> = (0..lib.instruments.len()).collect();
    shuffle(&mut ids, rng);
    let count = (8 + (rng.next_u64() % 7) as usize).min(ids.len().max(1));
    let mut members: Vec<(String, String)> = ids[..count.min(ids.len())]
        .iter()
        .map(|&i| {
            let inst = &lib.instruments[i];
            let s = &inst.sides[(rng.next_u64() % inst.sides.len() as u64) as usize];
            (inst.id.clone(), s.name.clone())
        })
        .collect();
    if !members.is_empty() && rng.uniform() < 0.15 {
        let dup = members[(rng.next_u64() % members.len() as u64) as usize].clone();
        members.push(dup);
    }
    let cycle = rng.uniform() < 0.125;
    let placed = pile(lib, &members, w, h, cycle, rng)?;
    Ok(Tray {
        width: w,
        height: h,
        placed,
        lighting: Lighting::random(rng),
    })
}

/// A generated scene.
pub struct Scene {
    /// The tray as piled and lit.
    pub tray: Tray,
    /// The picture.
    pub image: GrayImage,
    /// What is true of it.
    pub truth: Truth,
}

/// Scene number `index` of the series `seed`: the same scene every time.
pub fn generate_one(
    lib: &Library,
    seed: u64,
    index: usize,
    size: (usize, usize),
) -> Result<Scene, String> {
    generate_smudged(lib, seed, index, size, 0.0)
}

/// Scene number `index` of the series `seed` with each code smudged past reading at chance
/// `smudge` (drawn apart, so the pile is the one [`generate_one`] makes).
pub fn generate_smudged(
    lib: &Library,
    seed: u64,
    index: usize,
    size: (usize, usize),
    smudge: f64,
) -> Result<Scene, String> {
    let mut rng = Rng::new(
        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
    );
    let mut tray = random_tray(lib, size.0, size.1, &mut rng)?;
    if smudge > 0.0 {
        let mut dirt = rng.skipped(1 << 20);
        for p in &mut tray.placed {
            p.smudged = dirt.uniform() < smudge;
        }
    }
    let (image, truth, _) = render(lib, &tray)?;
    Ok(Scene { tray, image, truth })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::indexing_slicing, reason = "tests")]
    use super::*;

    /// The noise as it was added pixel by pixel before it was done in blocks.
    fn with_noise_per_pixel(plane: &Plane, sigma: f64, seed: u64) -> Vec<u8> {
        let table = noise_table();
        let mut rng = Rng::new(seed);
        let s = sigma as f32;
        let mut raw = vec![0u8; plane.px.len()];
        for (out, px) in raw.chunks_mut(4).zip(plane.px.chunks(4)) {
            let mut bits = rng.next_u64();
            for (o, &v) in out.iter_mut().zip(px) {
                let n = table[(bits & 0xffff) as usize];
                bits >>= 16;
                *o = raster::round_u8(v + s * n);
            }
        }
        raw
    }

    #[test]
    fn a_tray_drawn_in_bands_is_the_tray_drawn_in_one() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("templates");
        let lib = Library::load(&dir).expect("the shipped library loads");
        for (seed, index) in [(5, 3), (2, 7)] {
            let s = generate_one(&lib, seed, index, (700, 650)).unwrap();
            let whole = compose(&lib, &s.tray).unwrap().plane;
            for threads in [1, 2, 3] {
                super::super::threads::set(threads);
                let banded = clean_plane(&lib, &s.tray).unwrap();
                let differ = whole.px.iter().zip(&banded.px).filter(|(a, b)| a != b);
                assert_eq!(differ.count(), 0, "seed {seed}, {threads} threads");
            }
            super::super::threads::set(0);
        }
    }

    #[test]
    fn noise_in_blocks_is_the_noise_pixel_by_pixel() {
        let mut rng = Rng::new(3);
        // Several blocks too, so that the bands of several threads meet.
        let sizes = [
            (1, 1),
            (3, 5),
            (64, 64),
            (1601, 7),
            (4096, 1),
            (4095, 3),
            (1600, 41),
            (333, 99),
        ];
        for (w, h) in sizes {
            let plane = Plane {
                w,
                h,
                px: (0..w * h)
                    .map(|_| (rng.uniform() * 300.0 - 20.0) as f32)
                    .collect(),
            };
            for sigma in [0.5, 3.0, 12.0] {
                let seed = rng.next_u64();
                assert_eq!(
                    with_noise(&plane, sigma, seed).into_raw(),
                    with_noise_per_pixel(&plane, sigma, seed),
                    "{w}x{h} sigma {sigma}"
                );
            }
        }
    }
}
