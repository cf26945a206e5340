//! What the magnet holds, seen with the gripper camera: the instrument hangs at the magnet's
//! face, a lens-length from the camera, in front of the tray far below. Each instrument it may
//! be (the one meant, and each one beside it that the magnet could have pulled over) is drawn
//! from its template as the camera would see it hanging there, over the tray as `identify`'s
//! picture shows it, and the camera's picture is compared with each (normalised correlation,
//! searched over the arm's last millimetre or so of error). A code that reads at the magnet's
//! distance settles it outright; otherwise the instrument meant must look like itself, and
//! more so than any other one could.
//!
//! The load cell weighs first (`grip`); this catches what it cannot: two instruments that
//! weigh alike (Mayo scissors 54 g, Metzenbaum 53 g).

use crate::robot::{ArmCamera, Camera};
use crate::vision::geometry::Affine;
use crate::vision::library::Library;

/// The least correlation at which the instrument meant is believed to be what hangs there.
pub(super) const MIN_MATCH: f64 = 0.5;
/// How much better than every other instrument it could be the one meant must look.
const MARGIN: f64 = 0.05;
/// How far from where it was aimed the magnet may have touched, metres (the arm's error that
/// is left after the look before the pick).
const SLACK_M: f64 = 0.0015;
/// Every how many camera pixels the pictures are compared.
const STRIDE: u32 = 4;

/// One instrument the magnet may hold, and where: magnet-relative metres (robot frame) to its
/// template's pixels.
#[derive(Debug, Clone)]
pub struct Hypothesis {
    /// Its name in identify's picture (`scissors-mayo#2`).
    pub instance: String,
    /// Library id.
    pub id: String,
    /// The side up.
    pub side: String,
    /// Magnet-relative robot-frame metres → template pixels.
    pub to_template: Affine,
}

/// What the look found.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The instrument meant, and how that was told.
    Same(String),
    /// Another instrument (its name), and how that was told.
    Other(String, String),
    /// Neither: why not.
    Unsure(String),
}

/// The hypothesis that `found` (template → tray picture) hangs under the magnet, touched at
/// robot-frame point `at`, its point `touch` (tray pixels) at the magnet.
pub(super) fn hypothesis(
    tray_cam: &Camera,
    at: [f64; 2],
    touch: [f64; 2],
    found: &crate::vision::identify::Found,
) -> Option<Hypothesis> {
    let d = 0.001;
    let (p0, px, py) = (
        tray_cam.to_pixel(at)?,
        tray_cam.to_pixel([at[0] + d, at[1]])?,
        tray_cam.to_pixel([at[0], at[1] + d])?,
    );
    // Tray pixels per metre of the magnet's offset, about the point.
    let j = [
        [(px[0] - p0[0]) / d, (py[0] - p0[0]) / d],
        [(px[1] - p0[1]) / d, (py[1] - p0[1]) / d],
    ];
    let [[a, b, c], [dd, e, f]] = found.affine.inverse()?.0;
    let [[j00, j01], [j10, j11]] = j;
    // template(off) = inv · (touch + J · off)
    let lin = [
        [a * j00 + b * j10, a * j01 + b * j11],
        [dd * j00 + e * j10, dd * j01 + e * j11],
    ];
    let shift = [
        a * touch[0] + b * touch[1] + c,
        dd * touch[0] + e * touch[1] + f,
    ];
    Some(Hypothesis {
        instance: found.id.clone(),
        id: found.instrument.clone(),
        side: found.side.clone(),
        to_template: Affine([
            [lin[0][0], lin[0][1], shift[0]],
            [lin[1][0], lin[1][1], shift[1]],
        ]),
    })
}

/// Where instrument `found`'s outline comes nearest tray pixel `p`, within `reach` pixels.
pub(super) fn nearest_point(
    lib: &Library,
    found: &crate::vision::identify::Found,
    p: [f64; 2],
    reach: f64,
) -> Option<[f64; 2]> {
    let side = lib
        .instrument(&found.instrument)?
        .sides
        .iter()
        .find(|s| s.name == found.side)?;
    let mut best: Option<(f64, [f64; 2])> = None;
    let (w, h) = (side.image.width(), side.image.height());
    for y in (0..h).step_by(3) {
        for x in (0..w).step_by(3) {
            if side.image.get_pixel(x, y).0[0] == 0 {
                continue;
            }
            let q = found.affine.apply([x as f64 + 0.5, y as f64 + 0.5]);
            let dd = (q[0] - p[0]).hypot(q[1] - p[1]);
            if dd <= reach && best.is_none_or(|b| dd < b.0) {
                best = Some((dd, q));
            }
        }
    }
    best.map(|b| b.1)
}

/// The tray behind what hangs there, as identify's picture shows it.
pub(super) struct Behind<'a> {
    /// Identify's picture.
    pub picture: &'a image::GrayImage,
    /// The camera that took it.
    pub camera: &'a Camera,
}

/// Compares the gripper camera's picture `view`, taken with the magnet truly at `tip` (robot
/// frame) `height` metres over the tray, with each hypothesis; `meant` is the first, and it
/// must correlate at least `min_match` ([`MIN_MATCH`] unless a mission says otherwise). The
/// barcode of the instrument meant, when it has one, settles it if it reads.
#[allow(clippy::too_many_arguments)]
pub(super) fn judge(
    lib: &Library,
    cam: &ArmCamera,
    view: &image::GrayImage,
    tip: [f64; 2],
    height: f64,
    behind: Option<&Behind<'_>>,
    hyps: &[Hypothesis],
    min_match: f64,
) -> Verdict {
    let Some(meant) = hyps.first() else {
        return Verdict::Unsure("nothing to compare with".into());
    };
    if (view.width(), view.height()) != (cam.width, cam.height) {
        return Verdict::Unsure(format!(
            "cannot be compared: the gripper camera sent a {}×{} picture, its calibration says {}×{}",
            view.width(),
            view.height(),
            cam.width,
            cam.height
        ));
    }
    if let Some(v) = by_code(lib, cam, view, meant) {
        return v;
    }
    // The grid of pixels compared, and the tray behind each (the same for every hypothesis).
    let far_depth = (height + cam.lens_m).max(0.01);
    let mut grid: Vec<([f64; 2], f64, f64)> = Vec::new();
    for v in (STRIDE / 2..cam.height).step_by(STRIDE as usize) {
        for u in (STRIDE / 2..cam.width).step_by(STRIDE as usize) {
            let x = cam.normalised([u as f64 + 0.5, v as f64 + 0.5]);
            let off = cam.to_robot_offset(x, far_depth);
            let far = behind
                .and_then(|b| {
                    let q = b.camera.to_pixel([tip[0] + off[0], tip[1] + off[1]])?;
                    sample(b.picture, q)
                })
                .unwrap_or(40.0);
            let seen = f64::from(view.get_pixel(u, v).0[0]);
            grid.push((cam.to_robot_offset(x, cam.lens_m), far, seen));
        }
    }
    let score = |h: &Hypothesis| -> Option<f64> {
        let side = lib
            .instrument(&h.id)?
            .sides
            .iter()
            .find(|s| s.name == h.side)?;
        let at = |shift: [f64; 2]| {
            ncc(grid.iter().map(|&(off, far, seen)| {
                let t = h.to_template.apply([off[0] + shift[0], off[1] + shift[1]]);
                (template_grey(&side.image, t).unwrap_or(far), seen)
            }))
        };
        // Coarse over the slack, then finer about the best.
        let step = SLACK_M / 3.0;
        let mut best = (f64::NEG_INFINITY, [0.0, 0.0]);
        for i in -3..=3 {
            for k in -3..=3 {
                let s = [f64::from(i) * step, f64::from(k) * step];
                let c = at(s);
                if c > best.0 {
                    best = (c, s);
                }
            }
        }
        let c0 = best.1;
        for i in -1..=1 {
            for k in -1..=1 {
                let s = [
                    c0[0] + f64::from(i) * step / 3.0,
                    c0[1] + f64::from(k) * step / 3.0,
                ];
                let c = at(s);
                if c > best.0 {
                    best = (c, s);
                }
            }
        }
        Some(best.0)
    };
    let Some(t) = score(meant) else {
        return Verdict::Unsure(format!("the library has no template of {}", meant.id));
    };
    // The best of the others that are not the same instrument by id (two of one kind are the
    // same to a delivery).
    let other = hyps
        .iter()
        .skip(1)
        .filter(|h| h.id != meant.id)
        .filter_map(|h| score(h).map(|c| (c, h)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    match other {
        Some((o, h)) if o > t + MARGIN => Verdict::Other(
            h.instance.clone(),
            format!(
                "looks like {} (correlation {o:.2}) more than {} ({t:.2})",
                h.instance, meant.instance
            ),
        ),
        Some((o, h)) if t < o + MARGIN => Verdict::Unsure(format!(
            "cannot tell {} ({t:.2}) from {} ({o:.2})",
            meant.instance, h.instance
        )),
        _ if t < min_match => Verdict::Unsure(format!(
            "does not look like {} (correlation {t:.2}, {min_match} needed)",
            meant.instance
        )),
        _ => Verdict::Same(format!("looks like itself (correlation {t:.2})")),
    }
}

/// A code read at the magnet's distance (its side as long as the meant instrument's code would
/// be there, within a factor of two): the meant one's, or another's.
fn by_code(
    lib: &Library,
    cam: &ArmCamera,
    view: &image::GrayImage,
    meant: &Hypothesis,
) -> Option<Verdict> {
    let side = lib
        .instrument(&meant.id)?
        .sides
        .iter()
        .find(|s| s.name == meant.side)?;
    let (corners, want) = (side.corners?, side.barcode.as_deref()?);
    // The code's side in template pixels, in metres (the template's pixels per metre: the
    // square root of the map's determinant), in camera pixels at the lens's distance.
    let a = meant.to_template.0;
    let det = (a[0][0] * a[1][1] - a[0][1] * a[1][0]).abs();
    if det <= 0.0 {
        return None;
    }
    let side_tpl = (corners[1][0] - corners[0][0]).hypot(corners[1][1] - corners[0][1]);
    let side_px = side_tpl / det.sqrt() * cam.focal_px / cam.lens_m;
    let codes = crate::vision::datamatrix::read(view);
    let near = codes.iter().filter(|c| {
        let k = &c.corners;
        let s = (k[1][0] - k[0][0]).hypot(k[1][1] - k[0][1]);
        s >= 0.5 * side_px && s <= 2.0 * side_px
    });
    let mut other = None;
    for c in near {
        if c.text == want {
            return Some(Verdict::Same(format!(
                "its code {want} reads under the magnet"
            )));
        }
        other = Some(c.text.clone());
    }
    let text = other?;
    let who = lib
        .instruments
        .iter()
        .find(|i| {
            i.sides
                .iter()
                .any(|s| s.barcode.as_deref() == Some(text.as_str()))
        })
        .map_or_else(|| format!("code {text}"), |i| i.id.clone());
    Some(Verdict::Other(
        who.clone(),
        format!("the code under the magnet reads {text} ({who}), not {want}"),
    ))
}

/// A template's grey level at template pixel `t`, where the instrument is.
fn template_grey(img: &image::GrayImage, t: [f64; 2]) -> Option<f64> {
    if t[0] < 0.0 || t[1] < 0.0 || t[0] >= img.width() as f64 || t[1] >= img.height() as f64 {
        return None;
    }
    let g = img.get_pixel(t[0] as u32, t[1] as u32).0[0];
    (g > 0).then_some(f64::from(g))
}

/// A picture's grey level at pixel `q`, bilinear.
fn sample(img: &image::GrayImage, q: [f64; 2]) -> Option<f64> {
    let (w, h) = (img.width() as f64, img.height() as f64);
    let (x, y) = (q[0] - 0.5, q[1] - 0.5);
    if x < 0.0 || y < 0.0 || x >= w - 1.0 || y >= h - 1.0 {
        return None;
    }
    let (ix, iy) = (x as u32, y as u32);
    let (fx, fy) = (x - f64::from(ix), y - f64::from(iy));
    let p = |dx: u32, dy: u32| f64::from(img.get_pixel(ix + dx, iy + dy).0[0]);
    Some(
        (p(0, 0) * (1.0 - fx) + p(1, 0) * fx) * (1.0 - fy)
            + (p(0, 1) * (1.0 - fx) + p(1, 1) * fx) * fy,
    )
}

/// Normalised cross-correlation of pairs (expected, seen); 0 when either is flat.
fn ncc(pairs: impl Iterator<Item = (f64, f64)>) -> f64 {
    let (mut n, mut sa, mut sb, mut saa, mut sbb, mut sab) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (a, b) in pairs {
        n += 1.0;
        sa += a;
        sb += b;
        saa += a * a;
        sbb += b * b;
        sab += a * b;
    }
    if n < 2.0 {
        return 0.0;
    }
    let va = saa - sa * sa / n;
    let vb = sbb - sb * sb / n;
    if va <= 1e-9 || vb <= 1e-9 {
        return 0.0;
    }
    (sab - sa * sb / n) / (va * vb).sqrt()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, reason = "tests")]
    use super::*;

    #[test]
    fn correlation_is_one_for_the_same_minus_one_for_the_inverse_and_zero_when_flat() {
        let a = [10.0, 50.0, 200.0, 90.0];
        let same = ncc(a.iter().map(|&x| (x, 2.0 * x + 3.0)));
        let inverse = ncc(a.iter().map(|&x| (x, -x)));
        let flat = ncc(a.iter().map(|&x| (x, 7.0)));
        assert!((same - 1.0).abs() < 1e-9 && (inverse + 1.0).abs() < 1e-9 && flat == 0.0);
        assert_eq!(ncc(std::iter::empty()), 0.0);
    }

    #[test]
    fn a_picture_of_another_size_than_the_calibration_is_not_judged() {
        let lib =
            Library::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("templates"))
                .unwrap();
        let cam = ArmCamera {
            width: 320,
            height: 240,
            focal_px: 400.0,
            lens_m: 0.03,
        };
        let hyp = Hypothesis {
            instance: "scissors-mayo".into(),
            id: "scissors-mayo".into(),
            side: "front".into(),
            to_template: Affine::IDENTITY,
        };
        // A controller that sends a smaller picture than it declared: no panic, no verdict.
        let small = image::GrayImage::new(100, 50);
        let v = judge(
            &lib,
            &cam,
            &small,
            [0.4, 0.0],
            0.08,
            None,
            std::slice::from_ref(&hyp),
            MIN_MATCH,
        );
        assert!(
            matches!(&v, Verdict::Unsure(why) if why.contains("100×50")),
            "{v:?}"
        );
        // Nothing to compare with.
        let full = image::GrayImage::new(320, 240);
        assert!(matches!(
            judge(&lib, &cam, &full, [0.4, 0.0], 0.08, None, &[], MIN_MATCH),
            Verdict::Unsure(_)
        ));
        // A flat picture is not the instrument.
        assert!(matches!(
            judge(&lib, &cam, &full, [0.4, 0.0], 0.08, None, &[hyp], MIN_MATCH),
            Verdict::Unsure(_)
        ));
    }
}
