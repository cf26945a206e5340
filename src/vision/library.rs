//! The instrument template library (`templates/library.yaml` and its images), indexed by
//! barcode text. Every problem in the file is a diagnostic pointing at its place.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use image::GrayImage;

use crate::diag::{Diagnostic, SourceFile, Span, did_you_mean};
use crate::yaml::format::{Field, Section, Shape};
use crate::yaml::{Kind, Value, parse_yaml};

/// One side of an instrument, as it lies in a tray.
#[derive(Debug, Clone)]
pub struct Side {
    /// `front` or `back`.
    pub name: String,
    /// The DataMatrix text printed on it, if it has a code (a template made from a photograph
    /// of an instrument without one has none; identify then knows it by its shape only).
    pub barcode: Option<String>,
    /// The template image's path.
    pub image_path: PathBuf,
    /// The code's own TL, TR, BR, BL corners, template pixels (with `barcode`).
    pub corners: Option<[[f64; 2]; 4]>,
    /// Default grip point, template pixels.
    pub grip: Option<[f64; 2]>,
    /// The template: the instrument on black (0 = background).
    pub image: GrayImage,
    /// `image` as grey levels in floats, made the first time the simulated camera draws it.
    plane: std::sync::OnceLock<crate::vision::raster::Plane>,
    /// Its shape model, made the first time identify matches by shape.
    model: std::sync::OnceLock<crate::vision::shape::Model>,
}

impl Side {
    /// The template as a [`Plane`](crate::vision::raster::Plane) of grey levels, made once (the
    /// simulated camera draws every side many times a picture, band by band).
    pub fn plane(&self) -> &crate::vision::raster::Plane {
        self.plane
            .get_or_init(|| crate::vision::raster::Plane::from_gray(&self.image))
    }

    /// Its shape model for identify by shape, made once.
    pub fn model(&self) -> &crate::vision::shape::Model {
        self.model
            .get_or_init(|| crate::vision::shape::Model::of(&self.image, self.corners.as_ref()))
    }

    /// The template's centre: what a pose's (x, y) locates.
    pub fn center(&self) -> [f64; 2] {
        [
            self.image.width() as f64 / 2.0,
            self.image.height() as f64 / 2.0,
        ]
    }
}

/// An instrument of the library.
#[derive(Debug, Clone)]
pub struct Instrument {
    /// Unique id: what missions and requests name.
    pub id: String,
    /// Display name.
    pub name: String,
    /// Sorting class (bins are per kind).
    pub kind: String,
    /// Weight, grams.
    pub weight_g: f64,
    /// Calibrated magnet current for picking it, amperes.
    pub magnet_current_a: f64,
    /// Its sides (usually front and back).
    pub sides: Vec<Side>,
}

/// The library.
#[derive(Debug, Clone)]
pub struct Library {
    /// `library.yaml` as read.
    pub file: Arc<SourceFile>,
    /// The instruments, in file order.
    pub instruments: Vec<Instrument>,
    /// Millimetres per template pixel, when the library says (`mm_per_px`); else its templates
    /// are at the tray camera's scale, or in the photographs' own pixels for a library made
    /// from photographs without a scale.
    pub mm_per_px: Option<f64>,
    by_code: HashMap<String, (usize, usize)>,
    /// Which instruments identify may name by shape (see [`Library::shape_distinct`]).
    distinct: std::sync::OnceLock<Vec<bool>>,
}

/// `library.yaml`, declared: what the loader accepts, `errand schema library` and
/// `docs/files.md` describe.
pub const FORMAT: &Section = &Section {
    name: "library.yaml",
    doc: "The template library: one entry per instrument, with a picture of each side and where its DataMatrix code lies in it.",
    fields: &[
        Field::required("instruments", Shape::ListOf(INSTRUMENT), "the instruments"),
        Field::optional(
            "mm_per_px",
            Shape::Positive,
            "millimetres per template pixel; absent: the templates are at the tray camera's scale (or, made from photographs with no scale given, in the photographs' own pixels)",
        )
        .above(0.0, Some((100.0, true)))
        .unit("mm"),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};
const INSTRUMENT: &Section = &Section {
    name: "instrument",
    doc: "An instrument of the library.",
    fields: &[
        Field::required(
            "id",
            Shape::Text,
            "its unique id: what missions and requests name",
        ),
        Field::optional("name", Shape::Text, "its name for people"),
        Field::required("kind", Shape::Text, "its sorting class (bins are per kind)"),
        Field::required(
            "weight_g",
            Shape::Positive,
            "grams: the load cell's check after a pick",
        ),
        Field::required(
            "magnet_current_a",
            Shape::Positive,
            "amperes: the calibrated pick current",
        )
        .above(0.0, Some((5.0, true)))
        .unit("A"),
        Field::required(
            "sides",
            Shape::NamedMaps(SIDE),
            "its sides (front, back), at least one",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};
const SIDE: &Section = &Section {
    name: "side",
    doc: "One side of an instrument as the camera sees it.",
    fields: &[
        Field::optional(
            "barcode",
            Shape::Code,
            "the DataMatrix text printed on this side, unique in the library; absent for an instrument without a code (identify knows it by shape)",
        ),
        Field::required(
            "image",
            Shape::Text,
            "the side on black (0 is background), relative to library.yaml",
        ),
        Field::optional(
            "barcode_corners",
            Shape::Points(4),
            "the code's own corners TL, TR, BR, BL, template pixels (with `barcode`)",
        ),
        Field::optional(
            "grip",
            Shape::Numbers(2),
            "the default grip point, template pixels",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};

impl Library {
    /// Reads `DIR/library.yaml` (or the file itself when `path` is one) and its images.
    pub fn load(path: &Path) -> Result<Library, Vec<Diagnostic>> {
        let file_path = if path.is_dir() {
            path.join("library.yaml")
        } else {
            path.to_path_buf()
        };
        let name = file_path.display().to_string();
        let text =
            crate::diag::read_text(&file_path, &name, "templates::read", "the template library")
                .map_err(|d| vec![d])?
                .text()
                .to_string();
        let file = SourceFile::new(name, text);
        let doc = parse_yaml(&file).map_err(|d| vec![d])?;
        let dir = file_path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        Self::from_doc(&file, &doc, &dir)
    }

    /// The library in `doc`: [`FORMAT`] checks every key and value; what is left here is what
    /// spans several (unique ids and codes) or lies outside the file (the images).
    fn from_doc(
        file: &Arc<SourceFile>,
        doc: &Value,
        dir: &Path,
    ) -> Result<Library, Vec<Diagnostic>> {
        let mut d = FORMAT.check("templates::invalid", file, doc, "the template library");
        let at = |span: Span, msg: String, label: &str| {
            Diagnostic::at("templates::invalid", file, span, msg, label.to_string())
        };
        let Some(Kind::Seq(items)) = doc.get("instruments").map(|l| &l.kind) else {
            return Err(d);
        };
        let mut instruments: Vec<Instrument> = Vec::new();
        let mut by_code: HashMap<String, (usize, usize)> = HashMap::new();
        let mut code_spans: HashMap<String, Span> = HashMap::new();
        let mut id_spans: HashMap<String, Span> = HashMap::new();
        for item in items.iter().filter(|i| i.as_map().is_some()) {
            let name_of = |key: &str, d: &mut Vec<Diagnostic>| -> Option<String> {
                let v = item.get(key)?;
                match v.as_str() {
                    Some(s) if !s.trim().is_empty() => Some(s.to_string()),
                    Some(_) => {
                        d.push(at(v.span, format!("`{key}` is empty"), "expected a name"));
                        None
                    }
                    None => None,
                }
            };
            let id = name_of("id", &mut d);
            let kind = name_of("kind", &mut d);
            let name = item.get("name").and_then(Value::as_str).map(str::to_string);
            let number = |key: &str| item.get(key).and_then(Value::number).unwrap_or(0.0);
            let (weight_g, magnet_current_a) = (number("weight_g"), number("magnet_current_a"));
            let mut sides = Vec::new();
            if let Some(sv) = item.get("sides") {
                match sv.as_map() {
                    Some(side_entries) if !side_entries.is_empty() => {
                        for (k, v) in side_entries {
                            let Some(side) = parse_side(file, &k.name, v, dir, &mut d) else {
                                continue;
                            };
                            let span = v.get("barcode").map_or(v.span, |b| b.span);
                            if let Some(code) = &side.barcode {
                                if let Some(prev) = code_spans.get(code) {
                                    let (l, _) = file.line_col(prev.start);
                                    d.push(
                                        at(span, format!("barcode {code} is printed on two sides (first at line {l})"), "used twice")
                                            .with_help("each side's code must find one template"),
                                    );
                                } else {
                                    code_spans.insert(code.clone(), span);
                                }
                            }
                            sides.push(side);
                        }
                    }
                    Some(_) => d.push(at(
                        sv.span,
                        "`sides` is empty: an instrument has at least one side".into(),
                        "expected `front: {…}`",
                    )),
                    None => {}
                }
            }
            let (Some(id), Some(kind)) = (id, kind) else {
                continue;
            };
            let id_span = item.get("id").map_or(item.span, |v| v.span);
            if let Some(prev) = id_spans.get(&id) {
                let (l, _) = file.line_col(prev.start);
                d.push(at(
                    id_span,
                    format!("instrument `{id}` is defined twice (first at line {l})"),
                    "duplicate id",
                ));
                continue;
            }
            id_spans.insert(id.clone(), id_span);
            let index = instruments.len();
            for (s, side) in sides.iter().enumerate() {
                if let Some(code) = &side.barcode {
                    by_code.entry(code.clone()).or_insert((index, s));
                }
            }
            instruments.push(Instrument {
                name: name.unwrap_or_else(|| id.clone()),
                id,
                kind,
                weight_g,
                magnet_current_a,
                sides,
            });
        }
        if !d.is_empty() {
            return Err(d);
        }
        Ok(Library {
            file: file.clone(),
            instruments,
            mm_per_px: doc.get("mm_per_px").and_then(Value::number),
            by_code,
            distinct: std::sync::OnceLock::new(),
        })
    }

    /// The instrument and side a barcode text belongs to.
    pub fn by_barcode(&self, text: &str) -> Option<(&Instrument, &Side)> {
        let &(i, s) = self.by_code.get(text)?;
        let inst = self.instruments.get(i)?;
        Some((inst, inst.sides.get(s)?))
    }

    /// For each instrument, whether identify may name it by its shape: each of its sides,
    /// alone on black, is matched against every side of the library, and an instrument is
    /// distinct when its own sides win surely (at identify's default confidence) and no other instrument's
    /// side is won by it or comes near it. Two instruments that look alike (iris scissors and a
    /// mosquito clamp) are then never told apart by shape, however well one fits in a tray:
    /// only their codes tell them apart. Worked out once, the first time it is asked.
    pub fn shape_distinct(&self) -> &[bool] {
        self.distinct.get_or_init(|| {
            crate::vision::shape::distinct(self, crate::vision::identify::MIN_SHAPE_CONFIDENCE)
        })
    }

    /// Every side of every instrument, as (instrument, side) indices, in file order.
    pub fn side_indices(&self) -> Vec<(usize, usize)> {
        self.instruments
            .iter()
            .enumerate()
            .flat_map(|(i, inst)| (0..inst.sides.len()).map(move |s| (i, s)))
            .collect()
    }

    /// The instrument called `id`.
    pub fn instrument(&self, id: &str) -> Option<&Instrument> {
        self.instruments.iter().find(|i| i.id == id)
    }

    /// The closest id to a mistyped one.
    pub fn suggest(&self, id: &str) -> Option<&str> {
        did_you_mean(id, self.instruments.iter().map(|i| i.id.as_str()))
    }

    /// The kinds of instrument in the library, each once, in file order.
    pub fn kinds(&self) -> Vec<&str> {
        let mut k: Vec<&str> = Vec::new();
        for i in &self.instruments {
            if !k.contains(&i.kind.as_str()) {
                k.push(&i.kind);
            }
        }
        k
    }
}

/// A side whose keys and values [`FORMAT`] has checked: its image is read here, and its
/// points checked against it.
fn parse_side(
    file: &Arc<SourceFile>,
    name: &str,
    v: &Value,
    dir: &Path,
    d: &mut Vec<Diagnostic>,
) -> Option<Side> {
    let at = |span: Span, msg: String, label: &str| {
        Diagnostic::at("templates::invalid", file, span, msg, label.to_string())
    };
    v.as_map()?;
    let barcode = match v.get("barcode").map(|b| &b.kind) {
        None => None,
        Some(Kind::Str(s)) if !s.is_empty() => Some(s.clone()),
        Some(Kind::Int(i)) => Some(i.to_string()),
        // FORMAT has said what is wrong with it.
        Some(_) => return None,
    };
    match (v.get("barcode"), v.get("barcode_corners")) {
        (Some(b), None) => {
            d.push(
                at(
                    b.span,
                    "a side with a `barcode` needs its `barcode_corners`".into(),
                    "where does it lie?",
                )
                .with_help("the code's corners TL, TR, BR, BL in template pixels"),
            );
            return None;
        }
        (None, Some(c)) => {
            d.push(at(
                c.span,
                "`barcode_corners` without a `barcode`".into(),
                "whose corners?",
            ));
            return None;
        }
        _ => {}
    }
    let iv = v.get("image")?;
    let rel = iv.as_str()?;
    let path = dir.join(rel);
    let opened = crate::diag::inside(&path, dir)
        .map_err(|e| e.to_string())
        .and_then(|()| {
            super::picture::open(&path, "the template image", super::picture::max_pixels())
        });
    let image = match opened {
        Ok(img) => {
            let g = img.to_luma8();
            if g.width() > 4096 || g.height() > 4096 {
                d.push(at(
                    iv.span,
                    format!(
                        "{rel} is {}×{} pixels; a template is at most 4096 on a side",
                        g.width(),
                        g.height()
                    ),
                    "too large for a template",
                ));
                None
            } else if g.width() < 8 || g.height() < 8 {
                d.push(at(
                    iv.span,
                    format!("{rel} is only {}×{} pixels", g.width(), g.height()),
                    "too small for a template",
                ));
                None
            } else {
                Some((path, g, iv.span))
            }
        }
        Err(e) => {
            d.push(at(iv.span, e, "unreadable image"));
            None
        }
    };
    let corners = match v.get("barcode_corners") {
        Some(c) => Some((points::<4>(c)?, c.span)),
        None => None,
    };
    let grip = match v.get("grip") {
        Some(g) => Some((point(g)?, g.span)),
        None => None,
    };
    let (image_path, image, _) = image?;
    let (w, h) = (image.width() as f64, image.height() as f64);
    let off = |p: &[f64; 2]| p[0] < 0.0 || p[1] < 0.0 || p[0] > w || p[1] > h;
    if let Some((corners, cspan)) = corners {
        check_corners(file, &corners, cspan, w, h, d)?;
    }
    let corners = corners.map(|c| c.0);
    if let Some((g, gspan)) = grip
        && off(&g)
    {
        d.push(at(
            gspan,
            format!("the grip point lies outside the {w}×{h} template"),
            "off the image",
        ));
        return None;
    }
    Some(Side {
        name: name.to_string(),
        barcode,
        image_path,
        corners,
        grip: grip.map(|g| g.0),
        image,
        plane: std::sync::OnceLock::new(),
        model: std::sync::OnceLock::new(),
    })
}

/// The code's corners lie on the template and enclose an area.
fn check_corners(
    file: &Arc<SourceFile>,
    corners: &[[f64; 2]; 4],
    cspan: Span,
    w: f64,
    h: f64,
    d: &mut Vec<Diagnostic>,
) -> Option<()> {
    let at = |span: Span, msg: String, label: &str| {
        Diagnostic::at("templates::invalid", file, span, msg, label.to_string())
    };
    let off = |p: &[f64; 2]| p[0] < 0.0 || p[1] < 0.0 || p[0] > w || p[1] > h;
    if corners.iter().any(off) {
        d.push(at(
            cspan,
            format!("a barcode corner lies outside the {w}×{h} template"),
            "off the image",
        ));
        return None;
    }
    let area = polygon_area(corners);
    if area.abs() < 16.0 {
        d.push(at(
            cspan,
            "the barcode corners enclose no area".into(),
            "degenerate code",
        ));
        return None;
    }
    Some(())
}

fn polygon_area(p: &[[f64; 2]; 4]) -> f64 {
    let next = p.iter().cycle().skip(1);
    p.iter()
        .zip(next)
        .map(|(a, b)| a[0] * b[1] - b[0] * a[1])
        .sum::<f64>()
        / 2.0
}

/// `v` as an `[x, y]` point.
fn point(v: &Value) -> Option<[f64; 2]> {
    match &v.kind {
        Kind::Seq(xy) => match xy.as_slice() {
            [x, y] => Some([x.number()?, y.number()?]),
            _ => None,
        },
        _ => None,
    }
}

/// `v` as exactly `N` `[x, y]` points.
fn points<const N: usize>(v: &Value) -> Option<[[f64; 2]; N]> {
    let Kind::Seq(items) = &v.kind else {
        return None;
    };
    let found: Option<Vec<[f64; 2]>> = items.iter().map(point).collect();
    found?.try_into().ok()
}
