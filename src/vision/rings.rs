//! Generated pictures with known circles, for the Hough detector's tests and benchmark: the
//! finger rings of instruments (annuli of brushed steel, a few solid discs: screw heads, pivot
//! bosses) among clutter (shafts, jaws, blobs), partly covered by what lies on them, under uneven
//! light, blurred, with sensor noise. Deterministic for a seed.
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the picture's own width and height, and every table is sized from them; `fuzz/` drives arbitrary pictures through this code (the `barcodes` and `identify` targets)"
)]

use image::GrayImage;
use serde::{Deserialize, Serialize};

use super::hough::Circle;
use crate::rng::Rng;

/// What to draw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RingScene {
    /// Picture width.
    pub width: u32,
    /// Picture height.
    pub height: u32,
    /// Seed.
    pub seed: u64,
    /// Rings (and discs) to place.
    pub rings: usize,
    /// Radii range (outer), pixels.
    pub min_r: f64,
    /// Radii range (outer), pixels.
    pub max_r: f64,
    /// Clutter pieces.
    pub clutter: usize,
    /// Fraction of rings partly covered by something on top.
    #[serde(default)]
    pub occluded: f64,
    /// Sensor noise, grey levels (σ).
    #[serde(default)]
    pub noise: f64,
    /// Blur, pixels (σ).
    #[serde(default)]
    pub blur: f64,
    /// Fraction of rings seen tilted (ellipses, minor/major 0.55–0.9).
    #[serde(default)]
    pub tilted: f64,
}

/// A ring drawn: centre, outer and inner radius (0: a solid disc), and how much of its outer
/// edge stays visible.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrueRing {
    /// Centre, pixels.
    pub x: f64,
    /// Centre, pixels.
    pub y: f64,
    /// Outer radius.
    pub r: f64,
    /// Inner radius (0 for a disc).
    pub inner_r: f64,
    /// Fraction of the outer edge left visible by occluders.
    pub visible: f64,
    /// A tilted ring: minor/major axis ratio and the major axis's angle (radians); `r` and
    /// `inner_r` are then semi-major axes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt: Option<[f64; 2]>,
}

enum Shape {
    Ring {
        x: f64,
        y: f64,
        r: f64,
        inner: f64,
        squash: f64,
        angle: f64,
    },
    Bar {
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
        half: f64,
    },
    Blob {
        x: f64,
        y: f64,
        rx: f64,
        ry: f64,
        a: f64,
    },
}

impl Shape {
    /// Coverage of pixel centre (px, py), anti-aliased over one pixel.
    fn cover(&self, px: f64, py: f64) -> f64 {
        let sd = match *self {
            Shape::Ring {
                x,
                y,
                r,
                inner,
                squash,
                angle,
            } => {
                // In the ellipse's frame, its minor axis stretched to a circle; distances come
                // back shrunk by the squash (exact across the minor axis, close elsewhere).
                let (s, c) = angle.sin_cos();
                let (u, v) = ((px - x) * c + (py - y) * s, -(px - x) * s + (py - y) * c);
                let d = u.hypot(v / squash);
                let sd = if inner > 0.0 {
                    (d - r).max(inner - d)
                } else {
                    d - r
                };
                sd * squash
            }
            Shape::Bar {
                x0,
                y0,
                x1,
                y1,
                half,
            } => {
                let (vx, vy) = (x1 - x0, y1 - y0);
                let t = (((px - x0) * vx + (py - y0) * vy) / (vx * vx + vy * vy)).clamp(0.0, 1.0);
                (px - x0 - t * vx).hypot(py - y0 - t * vy) - half
            }
            Shape::Blob { x, y, rx, ry, a } => {
                let (s, c) = a.sin_cos();
                let (u, v) = ((px - x) * c + (py - y) * s, -(px - x) * s + (py - y) * c);
                // An ellipse's distance, approximately (good enough for a clutter blob).
                let k = (u / rx).hypot(v / ry);
                (k - 1.0) * rx.min(ry)
            }
        };
        (0.5 - sd).clamp(0.0, 1.0)
    }

    fn bounds(&self) -> (f64, f64, f64, f64) {
        match *self {
            Shape::Ring { x, y, r, .. } => (x - r - 1.0, y - r - 1.0, x + r + 1.0, y + r + 1.0),
            Shape::Bar {
                x0,
                y0,
                x1,
                y1,
                half,
            } => (
                x0.min(x1) - half - 1.0,
                y0.min(y1) - half - 1.0,
                x0.max(x1) + half + 1.0,
                y0.max(y1) + half + 1.0,
            ),
            Shape::Blob { x, y, rx, ry, .. } => {
                let m = rx.max(ry) + 1.0;
                (x - m, y - m, x + m, y + m)
            }
        }
    }
}

/// Draws the scene: the picture and the rings in it.
pub fn render(s: &RingScene) -> (GrayImage, Vec<TrueRing>) {
    let mut rng = Rng::new(s.seed ^ 0x00c1_c1e5);
    let (w, h) = (s.width.max(16) as f64, s.height.max(16) as f64);
    let u = |rng: &mut Rng, a: f64, b: f64| a + (b - a) * rng.uniform();
    // Painter's order: clutter, rings, occluders; each shape with its grey.
    let mut shapes = clutter(s, &mut rng, w, h);
    let mut truth = rings(s, &mut rng, w, h, &mut shapes);
    let occluders = occluders(s, &mut rng, &truth);
    shapes.extend(occluders);
    // Cloth, light falling off across the tray.
    let (g0, gx, gy) = (
        u(&mut rng, 170.0, 200.0),
        u(&mut rng, -30.0, 30.0),
        u(&mut rng, -30.0, 30.0),
    );
    let mut px: Vec<f64> = (0..(w as usize * h as usize))
        .map(|i| {
            let (x, y) = ((i % w as usize) as f64 / w, (i / w as usize) as f64 / h);
            g0 + gx * (x - 0.5) + gy * (y - 0.5)
        })
        .collect();
    let wi = w as usize;
    for (shape, tone) in &shapes {
        let (x0, y0, x1, y1) = shape.bounds();
        let (x0, y0) = (x0.max(0.0) as usize, y0.max(0.0) as usize);
        let (x1, y1) = (
            (x1.ceil().max(0.0) as usize).min(wi),
            (y1.ceil().max(0.0) as usize).min(h as usize),
        );
        for y in y0..y1 {
            for x in x0..x1 {
                let c = shape.cover(x as f64 + 0.5, y as f64 + 0.5);
                if c > 0.0 {
                    let p = &mut px[y * wi + x];
                    *p = *p * (1.0 - c) + tone * c;
                }
            }
        }
    }
    see_edges(&mut truth, &shapes, &px, wi, h as usize);
    // Optics: blur, then sensor noise.
    if s.blur > 0.0 {
        px = blur(&px, wi, h as usize, s.blur);
    }
    let mut nrng = Rng::new(s.seed ^ 0x4015e);
    let raw: Vec<u8> = px
        .iter()
        .map(|v| (v + s.noise * nrng.normal()).round().clamp(0.0, 255.0) as u8)
        .collect();
    (
        #[allow(clippy::expect_used)] // `raw` has exactly one value per pixel.
        GrayImage::from_raw(w as u32, h as u32, raw).expect("w*h pixels"),
        truth,
    )
}

/// Clutter first in the painter's order: bars and elongated blobs (jaws, blades), each with
/// its grey.
fn clutter(s: &RingScene, rng: &mut Rng, w: f64, h: f64) -> Vec<(Shape, f64)> {
    let u = |rng: &mut Rng, a: f64, b: f64| a + (b - a) * rng.uniform();
    let mut shapes: Vec<(Shape, f64)> = Vec::new();
    for _ in 0..s.clutter {
        let tone = if rng.uniform() < 0.7 {
            u(rng, 40.0, 110.0)
        } else {
            u(rng, 215.0, 250.0)
        };
        if rng.uniform() < 0.6 {
            let (x, y) = (u(rng, 0.0, w), u(rng, 0.0, h));
            let (len, a) = (
                u(rng, 40.0, w.min(h) * 0.4),
                u(rng, 0.0, std::f64::consts::PI),
            );
            shapes.push((
                Shape::Bar {
                    x0: x,
                    y0: y,
                    x1: x + len * a.cos(),
                    y1: y + len * a.sin(),
                    half: u(rng, 2.0, 7.0),
                },
                tone,
            ));
        } else {
            // Jaws and blades: elongated (at most half as wide as long), so no blob is a
            // circle the truth does not know of.
            let rx = u(rng, 6.0, s.max_r * 1.5);
            shapes.push((
                Shape::Blob {
                    x: u(rng, 0.0, w),
                    y: u(rng, 0.0, h),
                    rx,
                    ry: rx * u(rng, 0.15, 0.5),
                    a: u(rng, 0.0, std::f64::consts::PI),
                },
                tone,
            ));
        }
    }
    shapes
}

/// The rings, none touching another, painted over the clutter: the truth.
fn rings(
    s: &RingScene,
    rng: &mut Rng,
    w: f64,
    h: f64,
    shapes: &mut Vec<(Shape, f64)>,
) -> Vec<TrueRing> {
    let u = |rng: &mut Rng, a: f64, b: f64| a + (b - a) * rng.uniform();
    let mut truth: Vec<TrueRing> = Vec::new();
    let mut tries = 0;
    while truth.len() < s.rings && tries < s.rings * 200 {
        tries += 1;
        let r = u(rng, s.min_r, s.max_r);
        let (x, y) = (u(rng, r + 2.0, w - r - 2.0), u(rng, r + 2.0, h - r - 2.0));
        if truth
            .iter()
            .any(|t| (t.x - x).hypot(t.y - y) < t.r + r + 6.0)
        {
            continue;
        }
        let inner = if rng.uniform() < 0.8 {
            r - u(rng, 3.0, (0.35 * r).max(3.5))
        } else {
            0.0
        };
        let tone = if rng.uniform() < 0.85 {
            u(rng, 35.0, 100.0)
        } else {
            u(rng, 225.0, 250.0)
        };
        let tilt = (s.tilted > 0.0 && rng.uniform() < s.tilted)
            .then(|| [u(rng, 0.55, 0.9), u(rng, 0.0, std::f64::consts::PI)]);
        let [squash, angle] = tilt.unwrap_or([1.0, 0.0]);
        shapes.push((
            Shape::Ring {
                x,
                y,
                r,
                inner: inner.max(0.0),
                squash,
                angle,
            },
            tone,
        ));
        truth.push(TrueRing {
            x,
            y,
            r,
            inner_r: inner.max(0.0),
            visible: 1.0,
            tilt,
        });
    }
    truth
}

/// Shafts across some rings' rims, painted last.
fn occluders(s: &RingScene, rng: &mut Rng, truth: &[TrueRing]) -> Vec<(Shape, f64)> {
    let u = |rng: &mut Rng, a: f64, b: f64| a + (b - a) * rng.uniform();
    let mut occluders = Vec::new();
    for t in truth {
        if rng.uniform() >= s.occluded {
            continue;
        }
        // A shaft across the ring's rim: covers part of its edge.
        let a = u(rng, 0.0, std::f64::consts::TAU);
        let (ex, ey) = (t.x + t.r * a.cos(), t.y + t.r * a.sin());
        let b = a + std::f64::consts::FRAC_PI_2 + u(rng, -0.5, 0.5);
        let len = u(rng, 0.3, 0.9) * t.r;
        occluders.push((
            Shape::Bar {
                x0: ex - len * b.cos(),
                y0: ey - len * b.sin(),
                x1: ex + len * b.cos(),
                y1: ey + len * b.sin(),
                half: u(rng, 2.5, 6.0),
            },
            u(rng, 60.0, 120.0),
        ));
    }
    occluders
}

/// How much of each ring's outer edge can be seen in the painted picture `px`.
fn see_edges(truth: &mut [TrueRing], shapes: &[(Shape, f64)], px: &[f64], wi: usize, h: usize) {
    // How much of each ring's outer edge can be seen: not painted over by a shape drawn after
    // it, and standing out from what lies beneath it (a dark ring on a dark shaft has no edge
    // there).
    let value = |x: f64, y: f64| {
        let (xi, yi) = (x.floor().max(0.0) as usize, y.floor().max(0.0) as usize);
        px[yi.min(h - 1) * wi + xi.min(wi - 1)]
    };
    for t in truth.iter_mut() {
        let ring_at = shapes
            .iter()
            .position(|(sh, _)| matches!(sh, Shape::Ring { x, y, .. } if *x == t.x && *y == t.y))
            .unwrap_or(0);
        let n = 360;
        let seen = (0..n)
            .filter(|i| {
                let a = *i as f64 / n as f64 * std::f64::consts::TAU;
                let [squash, tilt] = t.tilt.unwrap_or([1.0, 0.0]);
                let (st, ct) = tilt.sin_cos();
                let at = |r: f64| {
                    let (u, v) = (r * a.cos(), r * squash * a.sin());
                    (t.x + u * ct - v * st, t.y + u * st + v * ct)
                };
                let (ex, ey) = at(t.r);
                let covered = shapes[ring_at + 1..]
                    .iter()
                    .any(|(sh, _)| sh.cover(ex, ey) > 0.5);
                let (ix, iy) = at(t.r - 1.5 / squash);
                let (ox, oy) = at(t.r + 2.0 / squash);
                let inside = value(ix, iy);
                let outside = value(ox, oy);
                !covered && (inside - outside).abs() >= 20.0
            })
            .count();
        t.visible = seen as f64 / n as f64;
    }
}

/// A Gaussian blur (σ in pixels, taps to 3σ) through `raster`'s separable convolution.
fn blur(px: &[f64], w: usize, h: usize, sigma: f64) -> Vec<f64> {
    use super::raster::{Plane, blur, gaussian_kernel};
    let r = (3.0 * sigma).ceil() as usize;
    let plane = Plane {
        w,
        h,
        px: px.iter().map(|&v| v as f32).collect(),
    };
    blur(&plane, &gaussian_kernel(2 * r + 1, sigma as f32))
        .px
        .into_iter()
        .map(f64::from)
        .collect()
}

/// How detections compare with the truth.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Score {
    /// Rings in the pictures that should be found.
    pub rings: usize,
    /// Of them found.
    pub found: usize,
    /// Detections.
    pub detections: usize,
    /// Detections that are a ring.
    pub correct: usize,
    /// Centre errors of the matches, pixels.
    pub centre_errors: Vec<f64>,
}

impl Score {
    /// Found / rings.
    pub fn recall(&self) -> f64 {
        self.found as f64 / self.rings.max(1) as f64
    }
    /// Correct / detections.
    pub fn precision(&self) -> f64 {
        if self.detections == 0 {
            1.0
        } else {
            self.correct as f64 / self.detections as f64
        }
    }
    /// Adds another picture's score.
    pub fn add(&mut self, o: &Score) {
        self.rings += o.rings;
        self.found += o.found;
        self.detections += o.detections;
        self.correct += o.correct;
        self.centre_errors.extend_from_slice(&o.centre_errors);
    }
}

/// Matches detections to rings: a detection is a ring's when its centre lies within
/// `max_centre_error` and its radius within max(2 px, 8 %) of the ring's outer or inner radius;
/// each ring counts once. Rings with less than `min_visible` of their edge in view are not
/// required (a detection of one is still correct).
pub fn score(
    found: &[Circle],
    truth: &[TrueRing],
    max_centre_error: f64,
    min_visible: f64,
) -> Score {
    let mut used = vec![false; truth.len()];
    let mut sc = Score {
        rings: truth.iter().filter(|t| t.visible >= min_visible).count(),
        detections: found.len(),
        ..Score::default()
    };
    let fits = |r: f64, t: f64| t > 0.0 && (r - t).abs() <= (0.08 * t).max(2.0);
    // A circle found matches an upright ring's radius; an ellipse found matches a tilted ring's
    // axes (or an upright ring's radius with both).
    let shape_fits = |c: &Circle, t: &TrueRing| {
        let sq = t.tilt.map_or(1.0, |k| k[0]);
        let (a, b) = c.ellipse.map_or((c.r, c.r), |e| (e[0], e[1]));
        if t.tilt.is_some() && c.ellipse.is_none() {
            return false;
        }
        [t.r, t.inner_r]
            .iter()
            .any(|&r| fits(a, r) && fits(b, r * sq))
    };
    for c in found {
        let best = truth
            .iter()
            .enumerate()
            .filter(|(i, t)| {
                !used[*i] && (c.x - t.x).hypot(c.y - t.y) <= max_centre_error && shape_fits(c, t)
            })
            .min_by(|a, b| {
                let da = (c.x - a.1.x).hypot(c.y - a.1.y);
                let db = (c.x - b.1.x).hypot(c.y - b.1.y);
                da.total_cmp(&db)
            });
        if let Some((i, t)) = best {
            used[i] = true;
            sc.correct += 1;
            if t.visible >= min_visible {
                sc.found += 1;
            }
            sc.centre_errors.push((c.x - t.x).hypot(c.y - t.y));
        }
    }
    sc
}
