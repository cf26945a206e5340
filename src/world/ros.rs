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
use crate::diag::{Diagnostic, SourceFile, Span, did_you_mean};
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
            .unit("m"),
        Field::required(
            "origin",
            Shape::Pose,
            "[x, y, yaw] of the lower-left corner",
        ),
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

fn parse_params(
    file: &Arc<SourceFile>,
    doc: &Value,
    dir: &Path,
) -> Result<(Arc<SourceFile>, MapParams, Span), Vec<Diagnostic>> {
    let mut diags = Vec::new();
    let Some(entries) = doc.as_map() else {
        return Err(vec![Diagnostic::at(
            "map::shape",
            file,
            doc.span,
            format!("a map file is a mapping, found {}", doc.describe()),
            "expected `image:`, `resolution:`, ...",
        )]);
    };
    // map_server ignores keys it does not know, so errand refuses only what looks like a typo
    // of one it does (`resolutoin:`), not every extra key as `yaml::unknown_keys` does.
    for (k, _) in entries {
        if !FORMAT.keys().contains(&k.name.as_str())
            && let Some(s) = did_you_mean(&k.name, FORMAT.keys())
        {
            diags.push(
                Diagnostic::at(
                    "map::key",
                    file,
                    k.span,
                    format!("unknown map key `{}`", k.name),
                    "unknown key",
                )
                .with_help(format!("did you mean `{s}`?")),
            );
        }
    }
    let missing = |key: &str, what: &str| {
        Diagnostic::at(
            "map::missing",
            file,
            Span::new(0, 0),
            format!("the map has no `{key}`"),
            "expected here",
        )
        .with_help(format!("map_server needs `{key}:` ({what})"))
    };
    let number = |v: &Value| match v.kind {
        Kind::Int(i) => Some(i as f64),
        Kind::Float(x) if x.is_finite() => Some(x),
        _ => None,
    };
    let mut image = None;
    let mut image_span = Span::default();
    match doc.get("image") {
        Some(v) => match v.as_str() {
            Some(s) if !s.trim().is_empty() => match crate::diag::inside(&dir.join(s), dir) {
                Ok(()) => {
                    image = Some(dir.join(s));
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
            },
            _ => diags.push(Diagnostic::at(
                "map::image",
                file,
                v.span,
                format!("`image` is the image's file name, found {}", v.describe()),
                "expected a file name",
            )),
        },
        None => diags.push(missing("image", "the image file")),
    }
    let mut resolution = 0.0;
    match doc.get("resolution") {
        Some(v) => match number(v) {
            Some(r) if (0.001..=100.0).contains(&r) => resolution = r,
            _ => diags.push(
                Diagnostic::at(
                    "map::resolution",
                    file,
                    v.span,
                    format!(
                        "`resolution` must be metres per pixel between 0.001 and 100, found {v}"
                    ),
                    "not a resolution",
                )
                .with_help("hospital maps are usually 0.05 (5 cm a pixel)"),
            ),
        },
        None => diags.push(missing("resolution", "metres per pixel")),
    }
    let mut origin = [0.0; 3];
    match doc.get("origin") {
        Some(v) => match &v.kind {
            Kind::Seq(items) if items.len() == 3 && items.iter().all(|i| number(i).is_some()) => {
                for (o, i) in origin.iter_mut().zip(items) {
                    *o = number(i).unwrap_or(0.0);
                }
            }
            _ => diags.push(
                Diagnostic::at(
                    "map::origin",
                    file,
                    v.span,
                    format!("`origin` must be [x, y, yaw], found {v}"),
                    "not [x, y, yaw]",
                )
                .with_help("three numbers: the lower-left pixel's corner in metres, and the yaw in radians"),
            ),
        },
        None => diags.push(missing("origin", "[x, y, yaw] of the lower-left corner")),
    }
    let mut negate = false;
    match doc.get("negate") {
        Some(v) => match v.kind {
            Kind::Int(0) | Kind::Bool(false) => negate = false,
            Kind::Int(1) | Kind::Bool(true) => negate = true,
            _ => diags.push(Diagnostic::at(
                "map::negate",
                file,
                v.span,
                format!("`negate` must be 0 or 1, found {v}"),
                "not 0 or 1",
            )),
        },
        None => diags.push(missing("negate", "0, or 1 when white means occupied")),
    }
    let thresh = |key: &str, diags: &mut Vec<Diagnostic>| -> f64 {
        match doc.get(key) {
            Some(v) => match number(v) {
                Some(t) if (0.0..=1.0).contains(&t) => t,
                _ => {
                    diags.push(Diagnostic::at(
                        "map::threshold",
                        file,
                        v.span,
                        format!("`{key}` must be a number from 0 to 1, found {v}"),
                        "not a threshold",
                    ));
                    0.0
                }
            },
            None => {
                diags.push(missing(key, "a threshold from 0 to 1"));
                0.0
            }
        }
    };
    let occupied_thresh = thresh("occupied_thresh", &mut diags);
    let free_thresh = thresh("free_thresh", &mut diags);
    let mode = match doc.get("mode") {
        None => MapMode::Trinary,
        Some(v) => match v.as_str() {
            Some("trinary") => MapMode::Trinary,
            Some("scale") => MapMode::Scale,
            Some("raw") => MapMode::Raw,
            _ => {
                diags.push(
                    Diagnostic::at(
                        "map::mode",
                        file,
                        v.span,
                        format!("unknown map mode {v}"),
                        "not a mode",
                    )
                    .with_help("`mode` is trinary, scale or raw"),
                );
                MapMode::Trinary
            }
        },
    };
    if !diags.is_empty() {
        return Err(diags);
    }
    Ok((
        file.clone(),
        MapParams {
            image: image.unwrap_or_default(),
            resolution,
            origin,
            negate,
            occupied_thresh,
            free_thresh,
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
