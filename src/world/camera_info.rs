//! A calibrated camera as ROS's `camera_calibration` and OpenCV write it: the `camera_info`
//! YAML (`image_width`, `image_height`, `camera_matrix`, `distortion_model: plumb_bob` with
//! k1 k2 p1 p2 k3), read exactly, every mistake at its line and column.
//!
//! ```yaml
//! image_width: 1600
//! image_height: 1200
//! camera_name: tray
//! camera_matrix: { rows: 3, cols: 3, data: [1500, 0, 800, 0, 1500, 600, 0, 0, 1] }
//! distortion_model: plumb_bob
//! distortion_coefficients: { rows: 1, cols: 5, data: [-0.08, 0.02, 0.0005, -0.0003, 0] }
//! rectification_matrix: { rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1] }
//! projection_matrix: { rows: 3, cols: 4, data: [1500, 0, 800, 0, 0, 1500, 600, 0, 0, 0, 1, 0] }
//! ```

use std::path::Path;
use std::sync::Arc;

use crate::diag::{Diagnostic, SourceFile};
use crate::yaml::format::{Field, Section, Shape};
use crate::yaml::{Kind, Value, parse_yaml};

/// The `camera_info` file's keys.
pub const FORMAT: &Section = &Section {
    name: "camera_info",
    doc: "a calibrated camera, as ROS camera_calibration and OpenCV write it",
    fields: &[
        Field::required(
            "image_width",
            Shape::Int,
            "the calibrated image's width, pixels",
        )
        .within(1.0, 20_000.0)
        .unit("px"),
        Field::required("image_height", Shape::Int, "its height, pixels")
            .within(1.0, 20_000.0)
            .unit("px"),
        Field::optional("camera_name", Shape::Text, "the camera's name (not used)"),
        Field::required(
            "camera_matrix",
            Shape::Map(MATRIX),
            "K: fx 0 cx / 0 fy cy / 0 0 1, pixels",
        ),
        Field::required(
            "distortion_model",
            Shape::Choice(&["plumb_bob"]),
            "the lens model: plumb_bob (k1 k2 p1 p2 k3)",
        )
        .help("calibrate with the default model (ROS camera_calibration, OpenCV calibrateCamera with 5 coefficients)"),
        Field::required(
            "distortion_coefficients",
            Shape::Map(MATRIX),
            "k1 k2 p1 p2 k3",
        ),
        Field::optional(
            "rectification_matrix",
            Shape::Map(MATRIX),
            "R (a stereo pair's; not used by a single camera)",
        ),
        Field::optional(
            "projection_matrix",
            Shape::Map(MATRIX),
            "P (the rectified image's; not used: errand undistorts points with K and D)",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};

const MATRIX: &Section = &Section {
    name: "matrix",
    doc: "a matrix, row by row",
    fields: &[
        Field::required("rows", Shape::Int, "how many rows"),
        Field::required("cols", Shape::Int, "how many columns"),
        Field::required(
            "data",
            Shape::NumberList,
            "its rows×cols numbers, row by row",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};

/// What the calibration says.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfo {
    /// The image size it was calibrated at.
    pub size: (u32, u32),
    /// fx, fy, cx, cy, pixels.
    pub k: [f64; 4],
    /// k1, k2, p1, p2, k3.
    pub dist: [f64; 5],
}

/// Reads a `camera_info` file.
pub fn load(path: &Path) -> Result<CameraInfo, Vec<Diagnostic>> {
    let name = path.display().to_string();
    let file = crate::diag::read_text(path, &name, "camera::read", "the camera calibration")
        .map_err(|d| vec![d])?;
    let doc = parse_yaml(&file).map_err(|d| vec![d])?;
    from_doc(&file, &doc)
}

fn at(file: &Arc<SourceFile>, v: &Value, msg: String, label: &str) -> Diagnostic {
    Diagnostic::at("camera::field", file, v.span, msg, label.to_string())
}

/// A matrix's numbers, checked to be `rows × cols` of them with that shape.
fn matrix(
    file: &Arc<SourceFile>,
    doc: &Value,
    key: &str,
    shape: (i64, i64),
    d: &mut Vec<Diagnostic>,
) -> Option<Vec<f64>> {
    let v = doc.get(key)?;
    v.as_map()?;
    let int = |k: &str| match v.get(k).map(|x| &x.kind) {
        Some(Kind::Int(i)) => Some(*i),
        _ => None,
    };
    if (int("rows"), int("cols")) != (Some(shape.0), Some(shape.1)) {
        d.push(at(
            file,
            v,
            format!("`{key}` must be {}×{}", shape.0, shape.1),
            &format!("expected rows: {}, cols: {}", shape.0, shape.1),
        ));
        return None;
    }
    let data = v.get("data")?;
    let Kind::Seq(items) = &data.kind else {
        return None;
    };
    let n = (shape.0 * shape.1) as usize;
    if items.len() != n {
        d.push(at(
            file,
            data,
            format!(
                "`{key}.data` holds {} numbers, not the {n} of a {}×{} matrix",
                items.len(),
                shape.0,
                shape.1
            ),
            "wrong count",
        ));
        return None;
    }
    let mut out = Vec::with_capacity(n);
    for item in items {
        match item.number() {
            Some(x) => out.push(x),
            None => {
                d.push(at(
                    file,
                    item,
                    format!("`{key}.data` holds numbers, found {}", item.describe()),
                    "not a number",
                ));
                return None;
            }
        }
    }
    Some(out)
}

fn from_doc(file: &Arc<SourceFile>, doc: &Value) -> Result<CameraInfo, Vec<Diagnostic>> {
    // Every key and value against the declaration; what follows spans several values (a
    // matrix's size and numbers, the lens they make).
    let mut d = FORMAT.check("camera::field", file, doc, "the camera calibration");
    let size = |k: &str| match doc.get(k)?.kind {
        Kind::Int(i) => u32::try_from(i).ok(),
        _ => None,
    };
    let (w, h) = (size("image_width"), size("image_height"));
    let k = matrix(file, doc, "camera_matrix", (3, 3), &mut d);
    let dist = matrix(file, doc, "distortion_coefficients", (1, 5), &mut d);
    for (key, shape) in [
        ("rectification_matrix", (3, 3)),
        ("projection_matrix", (3, 4)),
    ] {
        let _ = matrix(file, doc, key, shape, &mut d);
    }
    let mut out = None;
    if let (Some(w), Some(h), Some(k), Some(dist)) = (w, h, k, dist) {
        let (fx, fy, cx, cy) = (
            k.first().copied().unwrap_or(0.0),
            k.get(4).copied().unwrap_or(0.0),
            k.get(2).copied().unwrap_or(0.0),
            k.get(5).copied().unwrap_or(0.0),
        );
        let rest = [k.get(1), k.get(3), k.get(6), k.get(7), k.get(8)];
        let pinhole = rest
            .iter()
            .zip([0.0, 0.0, 0.0, 0.0, 1.0])
            .all(|(v, want)| v.is_some_and(|v| (v - want).abs() < 1e-9));
        let place = doc.get("camera_matrix").unwrap_or(doc);
        if !(fx > 0.0 && fy > 0.0 && pinhole) {
            d.push(at(
                file,
                place,
                "`camera_matrix` is not a camera's: fx and fy above 0, skew 0, last row 0 0 1"
                    .into(),
                "not a camera matrix",
            ));
        } else if !(0.0..=f64::from(w)).contains(&cx) || !(0.0..=f64::from(h)).contains(&cy) {
            d.push(at(
                file,
                place,
                format!("the principal point ({cx}, {cy}) lies outside the {w}×{h} image"),
                "not in the image",
            ));
        } else if let Some(why) = focal_problem(fx, fy, w, h) {
            d.push(at(file, place, why, "no such lens"));
        } else if dist.iter().any(|c| c.abs() > 10.0) {
            d.push(at(
                file,
                doc.get("distortion_coefficients").unwrap_or(doc),
                "a distortion coefficient above 10 is no lens a calibration accepts".into(),
                "out of range",
            ));
        } else if let Some(why) = fold_problem(&dist, [fx, fy, cx, cy], w, h) {
            d.push(
                at(
                    file,
                    doc.get("distortion_coefficients").unwrap_or(doc),
                    why,
                    "cannot be undone",
                )
                .with_help(
                    "calibrate again: a lens's distortion grows steadily to the picture's corners",
                ),
            );
        } else {
            out = Some(CameraInfo {
                size: (w, h),
                k: [fx, fy, cx, cy],
                dist: [
                    dist.first().copied().unwrap_or(0.0),
                    dist.get(1).copied().unwrap_or(0.0),
                    dist.get(2).copied().unwrap_or(0.0),
                    dist.get(3).copied().unwrap_or(0.0),
                    dist.get(4).copied().unwrap_or(0.0),
                ],
            });
        }
    }
    match out {
        Some(c) if d.is_empty() => Ok(c),
        _ => Err(d),
    }
}

/// Why focal lengths are no camera's, if they are not: each between 1/25 of the image's larger
/// side (a field of view of 171°) and 100 times it, and pixels no more than twice as tall as
/// wide or the other way.
fn focal_problem(fx: f64, fy: f64, w: u32, h: u32) -> Option<String> {
    let side = f64::from(w.max(h));
    let (lo, hi) = (side / 25.0, side * 100.0);
    for (name, f) in [("fx", fx), ("fy", fy)] {
        if !(lo..=hi).contains(&f) {
            return Some(format!(
                "`camera_matrix`'s {name} {f} px is no lens of a {w}×{h} camera: focal lengths run from {lo:.0} to {hi:.0} px"
            ));
        }
    }
    let aspect = fy / fx;
    if !(0.5..=2.0).contains(&aspect) {
        return Some(format!(
            "`camera_matrix`'s fx {fx} and fy {fy} px make pixels {aspect:.2} times as tall as wide; a camera's are within 2 of square"
        ));
    }
    None
}

/// Why the radial distortion cannot be undone across the picture, if it cannot: its radius
/// r·(1 + k1 r² + k2 r⁴ + k3 r⁶) must grow all the way from the centre until it reaches the
/// farthest corner (else two points of the tray land on one pixel, and no undistortion exists).
fn fold_problem(dist: &[f64], k: [f64; 4], w: u32, h: u32) -> Option<String> {
    let [fx, fy, cx, cy] = k;
    let c = |i: usize| dist.get(i).copied().unwrap_or(0.0);
    let (k1, k2, k3) = (c(0), c(1), c(4));
    let corner = [
        (0.0, 0.0),
        (f64::from(w), 0.0),
        (0.0, f64::from(h)),
        (f64::from(w), f64::from(h)),
    ]
    .iter()
    .map(|(x, y)| ((x - cx) / fx).hypot((y - cy) / fy))
    .fold(0.0, f64::max);
    let radius = |r: f64| {
        let r2 = r * r;
        r * (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3)))
    };
    let growth = |r: f64| {
        let r2 = r * r;
        1.0 + r2 * (3.0 * k1 + r2 * (5.0 * k2 + r2 * 7.0 * k3))
    };
    const STEPS: usize = 4000;
    let top = 4.0 * corner.max(1e-6);
    for i in 1..=STEPS {
        let r = top * i as f64 / STEPS as f64;
        if growth(r) <= 0.0 {
            return Some(format!(
                "the distortion folds back at {:.0} % of the way to the picture's corner: it cannot be undone there",
                100.0 * r / corner.max(1e-9)
            ));
        }
        if radius(r) >= corner {
            return None;
        }
    }
    Some("the distortion squeezes the picture's corners towards its centre without end: it cannot be undone there".into())
}
