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
pub const GENERATOR: u32 = 2;

/// Camera image size of the demo tray camera.
pub const DEFAULT_SIZE: (usize, usize) = (1600, 1200);

/// One instrument lying in a tray.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Serialize, Deserialize)]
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
    let (w, h) = (tray.width, tray.height);
    let mut planes = Vec::new();
    for p in &tray.placed {
        let (inst, side) = lookup(lib, &p.id, &p.side)?;
        let _ = inst;
        planes.push((Plane::from_gray(&side.image), side));
    }
    let mut layers = Vec::new();
    for (index, (p, (plane, side))) in tray.placed.iter().zip(&planes).enumerate() {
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
    let mut value = vec![TOWEL; w * h];
    let mut top_z = vec![f32::NEG_INFINITY; w * h];
    let mut top_id = vec![-1i16; w * h];
    let mut top_cov = vec![0f32; w * h];
    let mut rng = Rng::new(tray.lighting.seed ^ 0x5eed);
    let mut coverage: Vec<Vec<f32>> = Vec::with_capacity(layers.len());
    // Per-instrument reflectivity: steel is not all alike.
    let gains: Vec<f32> = tray
        .placed
        .iter()
        .map(|_| (0.85 + 0.3 * rng.uniform()) as f32)
        .collect();
    let mut cov_of = vec![Vec::new(); tray.placed.len()];
    for l in &layers {
        let (x0, y0, x1, y1) = l.bbox;
        let bw = x1.saturating_sub(x0);
        let mut cov = vec![0f32; bw * y1.saturating_sub(y0)];
        let t = l.template;
        for y in y0..y1 {
            for x in x0..x1 {
                let q = l.inv.apply([x as f64 + 0.5, y as f64 + 0.5]);
                let Some(v) = t.sample(q[0], q[1]) else {
                    continue;
                };
                if v <= 0.0 {
                    continue;
                }
                // Coverage from the template's own anti-aliased rim: full inside.
                let c = mask_cover(t, q);
                if c <= 0.02 {
                    continue;
                }
                cov[(y - y0) * bw + (x - x0)] = c;
                let i = y * w + x;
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
        cov_of[l.index] = cov;
    }
    coverage.extend(cov_of);
    // Smudged codes: a dark smear over most of the code where it shows.
    for (k, p) in tray.placed.iter().enumerate() {
        if !p.smudged {
            continue;
        }
        let (_, side) = lookup(lib, &p.id, &p.side)?;
        let fwd = Affine::from_pose(&p.pose, side.center());
        let code = side.corners.map(|c| fwd.apply(c));
        let (x0, y0, x1, y1) = raster::pixel_box(&code, w, h);
        let c = centre(&code);
        let r = 0.45 * (code[0][0] - code[2][0]).hypot(code[0][1] - code[2][1]);
        for y in y0..y1 {
            for x in x0..x1 {
                let d = ((x as f64 - c[0]) / r).powi(2) + ((y as f64 - c[1]) / (0.6 * r)).powi(2);
                if d <= 1.0 && top_id[y * w + x] == k as i16 {
                    value[y * w + x] = 0.1 * value[y * w + x] + 80.0;
                }
            }
        }
    }
    let lt = &tray.lighting;
    // Drop shadows: darker where something higher is offset towards the light.
    if lt.shadow_depth > 0.0 {
        let mut shade = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let here = top_z[y * w + x];
                // Height differences are stacking steps; the offset grows with the step.
                let mut s = 0.0f32;
                for step in [1.0f64, 2.0] {
                    let sx = x as f64 - lt.shadow[0] * step;
                    let sy = y as f64 - lt.shadow[1] * step;
                    if sx < 0.0 || sy < 0.0 || sx >= w as f64 || sy >= h as f64 {
                        continue;
                    }
                    let there = top_z[sy as usize * w + sx as usize];
                    if there > here + 0.5 * step as f32
                        || (here == f32::NEG_INFINITY && there > f32::NEG_INFINITY)
                    {
                        s = 1.0;
                    }
                }
                shade[y * w + x] = s;
            }
        }
        let soft = raster::blur(&Plane { w, h, px: shade }, &raster::gaussian_kernel(7, 2.0));
        for (v, s) in value.iter_mut().zip(&soft.px) {
            *v *= 1.0 - lt.shadow_depth as f32 * s;
        }
    }
    // Highlights: elongated specular streaks, on about `highlights` of every twelve instruments
    // (shiny steel catches the light here and there, not all on one instrument).
    for (k, p) in tray.placed.iter().enumerate() {
        if rng.uniform() >= lt.highlights as f64 / 12.0 {
            continue;
        }
        let along = (rng.uniform() - 0.5) * 250.0 * p.pose.scale;
        let (s, c) = p.pose.angle.sin_cos();
        let (cx, cy) = (p.pose.x + c * along, p.pose.y + s * along);
        let (la, lb) = (40.0 + 60.0 * rng.uniform(), 4.0 + 6.0 * rng.uniform());
        let amp = (50.0 + 90.0 * rng.uniform()) as f32;
        let r = (la * 3.0) as i64;
        for y in (cy as i64 - r).max(0)..(cy as i64 + r).min(h as i64) {
            for x in (cx as i64 - r).max(0)..(cx as i64 + r).min(w as i64) {
                let i = y as usize * w + x as usize;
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
    // Gain and an illumination gradient.
    for y in 0..h {
        for x in 0..w {
            let f = lt.gain
                * (1.0
                    + lt.gradient[0] * (x as f64 - w as f64 / 2.0) / 1000.0
                    + lt.gradient[1] * (y as f64 - h as f64 / 2.0) / 1000.0);
            value[y * w + x] *= f as f32;
        }
    }
    let mut plane = Plane { w, h, px: value };
    if lt.blur > 0.05 {
        let size = (2.0 * (3.0 * lt.blur).ceil() + 1.0) as usize;
        plane = raster::blur(&plane, &raster::gaussian_kernel(size, lt.blur as f32));
    }
    if lt.noise > 0.0 {
        for v in &mut plane.px {
            *v += (rng.normal() * lt.noise) as f32;
        }
    }
    let img = plane.to_gray();
    let truth = truth_of(lib, tray, &layers, &coverage, &top_id)?;
    Ok((img, truth, top_id))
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
        let code = side.corners.map(|c| fwd.apply(c));
        // The code and one module of quiet zone around it.
        let c = centre(&code);
        let grown = code.map(|q| [c[0] + (q[0] - c[0]) * 1.18, c[1] + (q[1] - c[1]) * 1.18]);
        let (x0, y0, x1, y1) = raster::pixel_box(&grown, tray.width, tray.height);
        let mut visible = x1 > x0 && y1 > y0;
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
    let mut rng = Rng::new(
        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
    );
    let tray = random_tray(lib, size.0, size.1, &mut rng)?;
    let (image, truth, _) = render(lib, &tray)?;
    Ok(Scene { tray, image, truth })
}
