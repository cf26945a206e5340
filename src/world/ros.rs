//! ROS map_server maps: a YAML file and an image, read exactly as nav2's map_server reads them.
//!
//! nav2 (`nav2_map_server/src/map_io.cpp`): the shade of a pixel is the mean of its R, G, B
//! channels (and, in trinary mode, its alpha) scaled to [0, 1]; `occ = 1 − shade` (or `shade`
//! when `negate`); trinary: `occupied_thresh < occ` → 100, `occ < free_thresh` → 0, else −1;
//! scale: a pixel not fully opaque → −1, else as trinary but values between the thresholds are
//! scaled to 1…99 by `rint`; raw: `round(shade × 255)`, kept when in 0…100, else −1.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::grid::{FREE, OCCUPIED, OccupancyGrid, UNKNOWN};
use crate::diag::{Diagnostic, SourceFile, Span};
use crate::yaml::format::{Field, Section, Shape};
use crate::yaml::{Kind, Value, parse_yaml};

/// How pixel shades become occupancy values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapMode {
    /// Occupied, free or unknown.
    Trinary,
    /// Occupied, free, unknown, or a value in between scaled to 1…99.
    Scale,
    /// The pixel value itself, 0…100, else unknown.
    Raw,
}

/// The map YAML's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct MapParams {
    /// The image file, resolved against the YAML's directory.
    pub image: PathBuf,
    /// Metres per pixel.
    pub resolution: f64,
    /// `[x, y, yaw]` of the lower-left pixel's corner.
    pub origin: [f64; 3],
    /// Whether white means occupied.
    pub negate: bool,
    /// Above this, occupied.
    pub occupied_thresh: f64,
    /// Below this, free.
    pub free_thresh: f64,
    /// How shades become values.
    pub mode: MapMode,
}

/// A map_server map YAML, declared: the keys the loader accepts, which `docs/files.md`
/// describes.
pub const FORMAT: &Section = &Section {
    name: "map",
    doc: "A ROS map_server map: the image and how its shades become occupancy.",
    fields: &[
        Field::required(
            "image",
            Shape::Text,
            "the picture (PGM, PNG or BMP), relative to this file",
        ),
        Field::required("resolution", Shape::Positive, "metres per pixel")
            .within(0.001, 100.0)
            .unit("m")
            .help("hospital maps are usually 0.05 (5 cm a pixel)"),
        Field::required(
            "origin",
            Shape::Pose,
            "[x, y, yaw] of the lower-left corner",
        )
        .help("three numbers: the lower-left pixel's corner in metres, and the yaw in radians"),
        Field::required("negate", Shape::ZeroOrOne, "1 when white means occupied"),
        Field::required(
            "occupied_thresh",
            Shape::Fraction,
            "above this occupancy a cell is occupied",
        ),
        Field::required("free_thresh", Shape::Fraction, "below this it is free"),
        Field::optional(
            "mode",
            Shape::Choice(&["trinary", "scale", "raw"]),
            "how shades become values (default trinary)",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: true,
};

/// Reads a map YAML and its image.
pub fn load(path: &Path) -> Result<OccupancyGrid, Vec<Diagnostic>> {
    let (file, params, image_span) = load_params(path)?;
    load_image(&params).map_err(|e| {
        vec![
            Diagnostic::at("map::image", &file, image_span, e, "this image").with_help(
                "the image path is relative to the map's YAML file; PGM, PNG and BMP are read",
            ),
        ]
    })
}

/// Reads only the YAML part, checking every field; returns the file, the parameters and where
/// `image:` is written.
pub fn load_params(path: &Path) -> Result<(Arc<SourceFile>, MapParams, Span), Vec<Diagnostic>> {
    let name = path.display().to_string();
    let file = crate::diag::read_text(path, &name, "map::read", "the map").map_err(|d| vec![d])?;
    let doc = parse_yaml(&file).map_err(|d| vec![d])?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_params(&file, &doc, &dir)
}

/// The parameters in `doc`: [`FORMAT`] checks every key and value (map_server's own way with
/// keys: it ignores those it does not know, so only a typo of one it does is refused); what is
/// left here is where the image is.
fn parse_params(
    file: &Arc<SourceFile>,
    doc: &Value,
    dir: &Path,
) -> Result<(Arc<SourceFile>, MapParams, Span), Vec<Diagnostic>> {
    let mut diags = FORMAT.check("map::field", file, doc, "the map");
    let number = |key: &str| doc.get(key).and_then(Value::number).unwrap_or(0.0);
    let mut image = None;
    let mut image_span = Span::default();
    if let Some(v) = doc.get("image")
        && let Some(rel) = v.as_str()
    {
        if rel.trim().is_empty() {
            diags.push(Diagnostic::at(
                "map::image",
                file,
                v.span,
                "`image` is empty",
                "expected a file name",
            ));
        } else {
            match crate::diag::inside(&dir.join(rel), dir) {
                Ok(()) => {
                    image = Some(dir.join(rel));
                    image_span = v.span;
                }
                Err(why) => diags.push(
                    Diagnostic::at(
                        "map::outside",
                        file,
                        v.span,
                        format!("the map image {why}"),
                        "this image",
                    )
                    .with_help(crate::diag::OUTSIDE_HELP),
                ),
            }
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    let origin = doc
        .get("origin")
        .and_then(|v| match &v.kind {
            Kind::Seq(items) => items
                .iter()
                .map(Value::number)
                .collect::<Option<Vec<f64>>>()?
                .try_into()
                .ok(),
            _ => None,
        })
        .unwrap_or([0.0; 3]);
    let negate = doc
        .get("negate")
        .is_some_and(|v| matches!(v.kind, Kind::Int(1) | Kind::Bool(true)));
    let mode = match doc.get("mode").and_then(Value::as_str) {
        Some("scale") => MapMode::Scale,
        Some("raw") => MapMode::Raw,
        _ => MapMode::Trinary,
    };
    Ok((
        file.clone(),
        MapParams {
            image: image.unwrap_or_default(),
            resolution: number("resolution"),
            origin,
            negate,
            occupied_thresh: number("occupied_thresh"),
            free_thresh: number("free_thresh"),
            mode,
        },
        image_span,
    ))
}

/// The most cells a map may have: 25 million (a 250 m square floor at 5 cm), or
/// `ERRAND_MAX_MAP_CELLS`.
pub fn max_map_cells() -> u64 {
    crate::diag::env_limit("ERRAND_MAX_MAP_CELLS", 25_000_000)
}

/// Reads the image with the map's parameters, as map_server does.
pub fn load_image(p: &MapParams) -> Result<OccupancyGrid, String> {
    let shown = p.image.display();
    let img = crate::vision::picture::open(&p.image, "the map image", max_map_cells())?;
    let has_alpha = img.color().has_alpha();
    let rgba = img.to_rgba16();
    let (w, h) = rgba.dimensions();
    if w == 0 || h == 0 {
        return Err(format!("the map image {shown} is empty"));
    }
    const MAX: f64 = 65535.0;
    let mut cells = Vec::with_capacity(w as usize * h as usize);
    for px in rgba.pixels() {
        let [r, g, b, a] = px.0.map(f64::from);
        let (sum, n) = if p.mode == MapMode::Trinary && has_alpha {
            (r + g + b + a, 4.0)
        } else {
            (r + g + b, 3.0)
        };
        let shade = sum / n / MAX;
        let occ = if p.negate { shade } else { 1.0 - shade };
        let v = match p.mode {
            MapMode::Trinary => trinary(occ, p),
            MapMode::Scale if has_alpha && a < MAX => UNKNOWN,
            MapMode::Scale => {
                if p.occupied_thresh < occ {
                    OCCUPIED
                } else if occ < p.free_thresh {
                    FREE
                } else {
                    ((occ - p.free_thresh) / (p.occupied_thresh - p.free_thresh) * 100.0)
                        .round_ties_even() as i8
                }
            }
            MapMode::Raw => {
                let pct = (shade * 255.0).round();
                if (0.0..=100.0).contains(&pct) {
                    pct as i8
                } else {
                    UNKNOWN
                }
            }
        };
        cells.push(v);
    }
    Ok(OccupancyGrid::new(w, h, p.resolution, p.origin, cells))
}

fn trinary(occ: f64, p: &MapParams) -> i8 {
    if p.occupied_thresh < occ {
        OCCUPIED
    } else if occ < p.free_thresh {
        FREE
    } else {
        UNKNOWN
    }
}
