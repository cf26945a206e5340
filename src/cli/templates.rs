//! `errand templates add PHOTO… --id ID` and `errand templates check`: a hospital's own template
//! library made from photographs of its instruments, and a look at how well its templates tell
//! the instruments apart.
#![allow(
    clippy::indexing_slicing,
    reason = "every index is of the library's own instruments and sides, enumerated from it just before; text offsets come from the parser's spans of that same text"
)]

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use errand::vision::library::Library;
use errand::vision::shape;
use errand::vision::{datamatrix, picture};

use super::{Failure, Outcome};

/// `errand templates add`'s arguments.
#[derive(clap::Args)]
pub struct AddArgs {
    /// Photographs of the instrument on a plain dark or light background (JPEG, PNG, …, any
    /// size), one instrument a photo: each is a view of it (its front, back, opened, …).
    #[arg(required = true, value_name = "PHOTO")]
    photos: Vec<PathBuf>,
    /// The instrument's id in the library: a new one, or one to add views to.
    #[arg(long)]
    id: String,
    /// The library (default: the ward's); created when missing.
    #[arg(long, value_name = "DIR")]
    templates: Option<PathBuf>,
    /// The side the (first) photo shows; further photos are `view-2`, `view-3`, ….
    #[arg(long, value_name = "SIDE")]
    side: Option<String>,
    /// Its name for people (a new instrument).
    #[arg(long)]
    name: Option<String>,
    /// Its sorting class, the bins it goes to (a new instrument; default: its id).
    #[arg(long)]
    kind: Option<String>,
    /// Its weight in grams, for the load cell's check (a new instrument).
    #[arg(long, value_name = "G")]
    weight_g: Option<f64>,
    /// Its calibrated magnet current in amperes (a new instrument).
    #[arg(long, value_name = "A")]
    current_a: Option<f64>,
    /// The photos' scale, millimetres per pixel. Without it (and without a scale in the
    /// library), the library works in the photos' own pixels: identify then expects tray
    /// pictures taken the same way.
    #[arg(long, value_name = "S")]
    mm_per_px: Option<f64>,
}

/// `errand templates check`'s arguments.
#[derive(clap::Args)]
pub struct CheckArgs {
    /// The library (default: the ward's).
    #[arg(long, value_name = "DIR")]
    templates: Option<PathBuf>,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

impl AddArgs {
    /// `--templates`, when given.
    pub fn templates_dir(&self) -> Option<PathBuf> {
        self.templates.clone()
    }
}

impl CheckArgs {
    /// `--templates`, when given.
    pub fn templates_dir(&self) -> Option<PathBuf> {
        self.templates.clone()
    }
}

/// How far a photo's scale may be from the library's before it is refused rather than resized.
const SCALE_RANGE: (f64, f64) = (0.5, 2.0);

/// `errand templates add`.
pub fn add(templates: &Path, a: &AddArgs) -> Outcome {
    let id = a.id.trim();
    if id.is_empty() || id.contains(char::is_whitespace) || id.contains(['/', '\\', ':']) {
        return Err(Failure::Usage(format!(
            "--id {:?}: an id is one word (letters, digits, `-`, `_`, `.`)",
            a.id
        )));
    }
    for (flag, v, hi) in [
        ("--weight-g", a.weight_g, 10_000.0),
        ("--current-a", a.current_a, 5.0),
        ("--mm-per-px", a.mm_per_px, 100.0),
    ] {
        if let Some(v) = v
            && !(v > 0.0 && v <= hi)
        {
            return Err(Failure::Usage(format!(
                "{flag} {v}: a value above 0 and at most {hi}"
            )));
        }
    }
    let file = templates.join("library.yaml");
    let existing = if file.exists() {
        Some(Library::load(templates)?)
    } else {
        None
    };
    let known = existing.as_ref().and_then(|l| l.instrument(id));
    if known.is_none() && (a.weight_g.is_none() || a.current_a.is_none()) {
        return Err(Failure::Usage(format!(
            "`{id}` is a new instrument: give its --weight-g (the load cell checks it after a pick) and --current-a (the magnet's calibrated current)"
        )));
    }
    // The scale: the library's, or the photos' if the library is new.
    let lib_scale = existing.as_ref().and_then(|l| l.mm_per_px);
    let has_templates = existing.as_ref().is_some_and(|l| !l.instruments.is_empty());
    let resize = match (a.mm_per_px, lib_scale) {
        (Some(s), Some(l)) => {
            let r = s / l;
            if !(SCALE_RANGE.0..=SCALE_RANGE.1).contains(&r) {
                return Err(Failure::Usage(format!(
                    "--mm-per-px {s}: the library's templates are at {l} mm a pixel; photos {r:.2} times coarser or finer would lose too much or gain nothing: photograph it at about the library's scale"
                )));
            }
            r
        }
        (Some(s), None) if has_templates => {
            return Err(Failure::Usage(format!(
                "--mm-per-px {s}: {} states no scale (its templates are at the tray camera's pixels, or in photographs' own): add `mm_per_px:` to it first, or leave out --mm-per-px",
                file.display()
            )));
        }
        _ => 1.0,
    };
    // Each photo: cut out, its code read, checked.
    let mut views = Vec::new();
    let mut refused = Vec::new();
    for p in &a.photos {
        let img = picture::open(p, "the photo", picture::max_pixels())
            .map_err(Failure::Error)?
            .to_rgb8();
        match shape::segment(&img) {
            Ok(cut) => {
                let cut = if (resize - 1.0).abs() > 1e-9 {
                    resized(cut, resize)
                } else {
                    cut
                };
                let codes = datamatrix::read(&cut.template);
                if codes.len() > 1 {
                    refused.push(format!(
                        "{}: {} codes on one instrument",
                        p.display(),
                        codes.len()
                    ));
                    continue;
                }
                let code = codes.into_iter().next();
                if let Some(c) = &code
                    && let Some(lib) = &existing
                    && let Some((other, _)) = lib.by_barcode(&c.text)
                    && other.id != id
                {
                    refused.push(format!(
                        "{}: its code {:?} is {}'s in the library, not {id}'s",
                        p.display(),
                        c.text,
                        other.id
                    ));
                    continue;
                }
                views.push((p.clone(), cut, code));
            }
            Err(why) => refused.push(format!("{}: {why}", p.display())),
        }
    }
    if !refused.is_empty() {
        return Err(Failure::Error(format!(
            "{} refused, nothing added:\n  {}",
            errand::diag::count(refused.len(), "photo", "photos"),
            refused.join("\n  ")
        )));
    }
    // Side names: the one given (or front, back) for the first, then view-2, ….
    let taken: Vec<String> = known
        .map(|i| i.sides.iter().map(|s| s.name.clone()).collect())
        .unwrap_or_default();
    let mut names: Vec<String> = Vec::new();
    for k in 0..views.len() {
        let wanted = match (k, &a.side) {
            (0, Some(s)) => s.clone(),
            _ => ["front", "back"]
                .iter()
                .map(|s| s.to_string())
                .chain((2..).map(|n| format!("view-{n}")))
                .find(|n| !taken.contains(n) && !names.contains(n))
                .unwrap_or_default(),
        };
        if taken.contains(&wanted) || names.contains(&wanted) {
            return Err(Failure::Usage(format!(
                "`{id}` already has a side `{wanted}`: give another --side"
            )));
        }
        names.push(wanted);
    }
    std::fs::create_dir_all(templates)
        .map_err(|e| Failure::Error(format!("cannot create {}: {e}", templates.display())))?;
    // The images, then the text.
    let mut sides_text = String::new();
    let mut written: Vec<PathBuf> = Vec::new();
    let indent = "      ";
    for ((_, cut, code), side) in views.iter().zip(&names) {
        let image = format!("{id}.{side}.png");
        let path = templates.join(&image);
        if path.exists() {
            return Err(Failure::Error(format!(
                "{} is there already: errand does not write over it",
                path.display()
            )));
        }
        if let Err(e) = cut.template.save(&path) {
            for p in &written {
                let _ = std::fs::remove_file(p);
            }
            return Err(Failure::Error(format!(
                "cannot write {}: {e}",
                path.display()
            )));
        }
        written.push(path);
        sides_text.push_str(&format!("{indent}{side}:\n{indent}  image: {image}\n"));
        if let Some(c) = code {
            let k = c.corners.map(|p| format!("[{:.0}, {:.0}]", p[0], p[1]));
            sides_text.push_str(&format!(
                "{indent}  barcode: {}\n{indent}  barcode_corners: [{}]\n",
                yaml_text(&c.text),
                k.join(", ")
            ));
        }
    }
    let old = std::fs::read_to_string(&file).unwrap_or_default();
    let new = match known {
        Some(_) => match insert_sides(&old, id, &sides_text) {
            Ok(t) => t,
            Err(e) => {
                for p in &written {
                    let _ = std::fs::remove_file(p);
                }
                return Err(e);
            }
        },
        None => {
            let mut t = if old.trim().is_empty() {
                header(a.mm_per_px.or(lib_scale))
            } else {
                old.clone()
            };
            if !t.ends_with('\n') {
                t.push('\n');
            }
            t.push_str(&format!(
                "  - id: {}\n    name: {}\n    kind: {}\n    weight_g: {}\n    magnet_current_a: {}\n    sides:\n{sides_text}",
                yaml_text(id),
                yaml_text(a.name.as_deref().unwrap_or(id)),
                yaml_text(a.kind.as_deref().unwrap_or(id)),
                a.weight_g.unwrap_or_default(),
                a.current_a.unwrap_or_default(),
            ));
            t
        }
    };
    // What was written must load; if not, the old text is put back and the images removed.
    let undo = |written: &[PathBuf]| {
        for p in written {
            let _ = std::fs::remove_file(p);
        }
    };
    if let Err(e) = std::fs::write(&file, &new) {
        undo(&written);
        return Err(Failure::Error(format!(
            "cannot write {}: {e}",
            file.display()
        )));
    }
    if let Err(d) = Library::load(templates) {
        if old.is_empty() {
            let _ = std::fs::remove_file(&file);
        } else {
            let _ = std::fs::write(&file, &old);
        }
        undo(&written);
        return Err(Failure::Diagnostics(d));
    }
    for ((p, cut, code), side) in views.iter().zip(&names) {
        note!(
            "{id} {side}: from {} ({}×{} pixels, {} px of instrument){}",
            p.display(),
            cut.template.width(),
            cut.template.height(),
            cut.area_px,
            match code {
                Some(c) => format!(", code {:?}", c.text),
                None => ", no code visible: identify will know it by its shape".into(),
            }
        );
    }
    if a.mm_per_px.is_none() && lib_scale.is_none() {
        note!(
            "no scale given: the library works in the photos' own pixels, and identify expects tray pictures taken the same way (give --mm-per-px to state it)"
        );
    }
    note!("wrote {}", file.display());
    Ok(ExitCode::SUCCESS)
}

/// A new library's first lines.
fn header(mm_per_px: Option<f64>) -> String {
    let mut t = String::from(
        "# Made by `errand templates add` from photographs: each side on black, its code's corners\n# when one was visible (an instrument without one is identified by its shape).\n",
    );
    if let Some(s) = mm_per_px {
        t.push_str(&format!("mm_per_px: {s}\n"));
    }
    t.push_str("instruments:\n");
    t
}

/// A text for YAML: plain when that reads back the same, else quoted.
fn yaml_text(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | '.' | ' ' | '(' | ')' | ','))
        && !s.starts_with([' ', '-'])
        && !s.ends_with(' ')
        && s.parse::<f64>().is_err()
        && !matches!(
            s.to_ascii_lowercase().as_str(),
            "true" | "false" | "yes" | "no" | "null" | "on" | "off" | "~"
        );
    if plain {
        s.to_string()
    } else {
        serde_json::to_string(s).unwrap_or_default()
    }
}

/// `text` with `sides` (already indented for a side) inserted after the last line of
/// instrument `id`'s `sides:` block.
fn insert_sides(text: &str, id: &str, sides: &str) -> Result<String, Failure> {
    let f = errand::diag::SourceFile::new("library.yaml", text);
    let doc = errand::yaml::parse_yaml(&f).map_err(|d| Failure::Diagnostics(vec![d]))?;
    let item = doc
        .get("instruments")
        .and_then(|l| match &l.kind {
            errand::yaml::Kind::Seq(items) => items
                .iter()
                .find(|i| i.get("id").and_then(|v| v.as_str()) == Some(id)),
            _ => None,
        })
        .ok_or_else(|| Failure::Error(format!("`{id}` is not in library.yaml")))?;
    let block = item
        .get("sides")
        .ok_or_else(|| Failure::Error(format!("`{id}` has no `sides:`")))?;
    // The end of the block: the end of the line of its last scalar.
    let end = last_offset(block);
    let line_end = text[end..].find('\n').map_or(text.len(), |n| end + n + 1);
    // The block's own indentation: that of its first key's line.
    let first = block
        .as_map()
        .and_then(|m| m.first())
        .map(|(k, _)| k.span.start)
        .unwrap_or(block.span.start);
    let line_start = text[..first].rfind('\n').map_or(0, |n| n + 1);
    let own = &text[line_start..first];
    let sides = sides
        .lines()
        .map(|l| format!("{own}{}\n", l.trim_start_matches("      ")))
        .collect::<String>();
    let mut out = String::with_capacity(text.len() + sides.len());
    out.push_str(&text[..line_end]);
    if !out.ends_with('\n') {
        out.push('\n');
    }
    out.push_str(&sides);
    out.push_str(&text[line_end..]);
    Ok(out)
}

fn last_offset(v: &errand::yaml::Value) -> usize {
    match &v.kind {
        errand::yaml::Kind::Seq(items) => {
            items.iter().map(last_offset).max().unwrap_or(v.span.start)
        }
        errand::yaml::Kind::Map(m) => m
            .iter()
            .map(|(k, v)| last_offset(v).max(k.span.start + k.span.len))
            .max()
            .unwrap_or(v.span.start),
        _ => v.span.start + v.span.len,
    }
}

/// A cut-out scaled by `r` (the photo's mm a pixel over the library's).
fn resized(cut: shape::Cutout, r: f64) -> shape::Cutout {
    let (w, h) = (cut.template.width(), cut.template.height());
    let (nw, nh) = (
        ((f64::from(w) * r).round() as u32).max(1),
        ((f64::from(h) * r).round() as u32).max(1),
    );
    let t = image::imageops::resize(&cut.template, nw, nh, image::imageops::FilterType::Triangle);
    let area_px = t.as_raw().iter().filter(|&&v| v > 0).count();
    shape::Cutout {
        template: t,
        bbox: cut.bbox,
        area_px,
    }
}

/// `errand templates check`: every side's code reads back where the library says, and every
/// side is matched by shape against all the others, as identify would match it in a tray:
/// the sides that look too much like another instrument's are named.
pub fn check(templates: &Path, a: &CheckArgs) -> Outcome {
    let lib = Library::load(templates)?;
    let distinct = lib.shape_distinct();
    let mut rows = Vec::new();
    let mut problems = 0;
    for m in shape::self_matches(&lib) {
        let (i, s) = m.side;
        let inst = &lib.instruments[i];
        let side = &inst.sides[s];
        let code_ok = match (&side.barcode, &side.corners) {
            (Some(text), Some(_)) => datamatrix::read(&side.image)
                .iter()
                .any(|c| &c.text == text),
            _ => true,
        };
        let by_shape = distinct.get(i).copied().unwrap_or(false);
        if !by_shape || !code_ok {
            problems += 1;
        }
        rows.push(serde_json::json!({
            "id": inst.id,
            "side": side.name,
            "code": side.barcode,
            "code_reads": code_ok,
            "shape_confidence": (m.confidence * 1000.0).round() / 1000.0,
            "by_shape": by_shape,
            "looks_like": m.other.filter(|_| !by_shape).map(|(oi, os)| format!("{} {}", lib.instruments[oi].id, lib.instruments[oi].sides[os].name)),
        }));
    }
    if a.json {
        outln!(
            "{}",
            serde_json::json!({ "library": templates.join("library.yaml"), "sides": rows, "problems": problems })
        );
    } else {
        for r in &rows {
            let code = match (r["code"].as_str(), r["code_reads"].as_bool()) {
                (Some(t), Some(true)) => format!("code {t} reads"),
                (Some(t), _) => format!("code {t} DOES NOT READ"),
                (None, _) => "no code".into(),
            };
            let sure = 100.0 * r["shape_confidence"].as_f64().unwrap_or(0.0);
            let shape = match (r["by_shape"].as_bool(), r["looks_like"].as_str()) {
                (Some(true), _) => format!("by shape {sure:.0} % sure: identify names it by shape"),
                (_, Some(o)) => format!(
                    "by shape {sure:.0} % sure, near {o}: identify leaves it unknown without its code"
                ),
                _ => format!(
                    "by shape {sure:.0} % sure: identify leaves it unknown without its code"
                ),
            };
            outln!(
                "{:<28} {:<8} {code}; {shape}",
                r["id"].as_str().unwrap_or(""),
                r["side"].as_str().unwrap_or("")
            );
        }
        note!(
            "{} in {}: {}",
            errand::diag::count(rows.len(), "side", "sides"),
            templates.join("library.yaml").display(),
            if problems == 0 {
                "each code reads and each instrument stands apart by shape".to_string()
            } else {
                format!(
                    "{} to look at (a code that does not read fails the check; a side identify will not name by shape only means it needs its code)",
                    problems
                )
            }
        );
    }
    let unreadable = rows.iter().any(|r| r["code_reads"] == false);
    Ok(if unreadable {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
