//! `errand identify --eval DIR` on a hospital's own photographs: a `truth.yaml` written by hand
//! says, for each photo, what lies in it, what lies on what, and which instruments may rightly be
//! picked next; the pipeline is measured against that.
//!
//! ```yaml
//! photos:
//!   - image: tray-01.jpg
//!     instruments: [scissors-mayo, forceps-adson, scalpel-handle-3]
//!     on: ["scissors-mayo on forceps-adson"]
//!     next: [scissors-mayo, scalpel-handle-3]
//! ```

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

use super::identify::{self, Options};
use super::library::Library;
use crate::diag::{Diagnostic, SourceFile};
use crate::yaml::format::{Field, Section, Shape};
use crate::yaml::{Value, parse_yaml};

/// The ground truth's file in an `--eval` directory of photographs.
pub const TRUTH_FILE: &str = "truth.yaml";

/// `truth.yaml`'s keys.
pub const FORMAT: &Section = &Section {
    name: "the ground truth",
    doc: "what a person saw in each photograph of a tray, for `errand identify --eval DIR`",
    fields: &[Field::required(
        "photos",
        Shape::ListOf(PHOTO),
        "each photograph, with what lies in it",
    )],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};

const PHOTO: &Section = &Section {
    name: "photo",
    doc: "one photograph of a tray",
    fields: &[
        Field::required(
            "image",
            Shape::Text,
            "the picture's file (PNG, JPEG, WebP, PGM/PPM, BMP), relative to truth.yaml",
        ),
        Field::optional(
            "instruments",
            Shape::Words,
            "every instrument in the photo by its library id, as often as it lies there",
        ),
        Field::optional(
            "on",
            Shape::Words,
            "what lies on what, each as `UPPER on LOWER`",
        ),
        Field::optional(
            "next",
            Shape::Words,
            "the instruments any of which may rightly be picked next (nothing lies on them); `[]`: none may",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};

/// One photograph and what a person saw in it.
#[derive(Debug, Clone)]
pub struct Photo {
    /// The picture's path.
    pub image: PathBuf,
    /// As written in `truth.yaml`.
    pub name: String,
    /// Every instrument in it, when said.
    pub instruments: Option<Vec<String>>,
    /// (upper, lower) pairs.
    pub on: Vec<(String, String)>,
    /// The right next picks, when said.
    pub next: Option<Vec<String>>,
}

/// Reads `dir/truth.yaml`: every mistake at its line and column, instrument names checked
/// against the library, every picture there.
pub fn load(dir: &Path, lib: &Library) -> Result<Vec<Photo>, Vec<Diagnostic>> {
    let path = dir.join(TRUTH_FILE);
    let name = path.display().to_string();
    let file = crate::diag::read_text(&path, &name, "eval::read", "the ground truth")
        .map_err(|d| vec![d])?;
    let doc = parse_yaml(&file).map_err(|d| vec![d])?;
    from_doc(&file, &doc, dir, lib)
}

fn err(file: &Arc<SourceFile>, v: &Value, msg: String, label: &str) -> Diagnostic {
    Diagnostic::at("eval::truth", file, v.span, msg, label.to_string())
}

/// The words of a list [`FORMAT`] has checked, each with its value (for its place).
fn words(v: &Value) -> Vec<(String, Value)> {
    let crate::yaml::Kind::Seq(items) = &v.kind else {
        return Vec::new();
    };
    items
        .iter()
        .filter_map(|item| Some((item.as_str()?.trim().to_string(), item.clone())))
        .collect()
}

/// The photos in `doc`: [`FORMAT`] checks every key and value; what is left here is what
/// lies outside the file (the pictures, the library's names) and `UPPER on LOWER`.
fn from_doc(
    file: &Arc<SourceFile>,
    doc: &Value,
    dir: &Path,
    lib: &Library,
) -> Result<Vec<Photo>, Vec<Diagnostic>> {
    let mut d = FORMAT.check("eval::truth", file, doc, "the ground truth");
    let Some(list) = doc.get("photos") else {
        return Err(d);
    };
    let crate::yaml::Kind::Seq(items) = &list.kind else {
        return Err(d);
    };
    // A name must be an instrument of the library.
    let check = |name: &str, v: &Value, d: &mut Vec<Diagnostic>| {
        if lib.instrument(name).is_none() {
            let e = err(
                file,
                v,
                format!("`{name}` is no instrument of the template library"),
                "not in library.yaml",
            );
            d.push(match lib.suggest(name) {
                Some(n) => e.with_help(format!("did you mean `{n}`?")),
                None => e.with_help("name instruments by their id in the template library"),
            });
        }
    };
    let mut photos = Vec::new();
    for item in items {
        let Some(image) = item.get("image").and_then(|v| v.as_str().map(|s| (s, v))) else {
            continue;
        };
        let path = dir.join(image.0);
        if !path.is_file() {
            d.push(err(
                file,
                image.1,
                format!("there is no picture {}", path.display()),
                "no such file",
            ));
        }
        let instruments = item.get("instruments").map(|v| {
            let w = words(v);
            for (n, at) in &w {
                check(n, at, &mut d);
            }
            w.into_iter().map(|(n, _)| n).collect::<Vec<_>>()
        });
        let mut on = Vec::new();
        if let Some(v) = item.get("on") {
            for (text, at) in words(v) {
                let parts: Vec<&str> = text.split_whitespace().collect();
                match parts.as_slice() {
                    [upper, "on", lower] if upper != lower => {
                        check(upper, &at, &mut d);
                        check(lower, &at, &mut d);
                        on.push(((*upper).to_string(), (*lower).to_string()));
                    }
                    _ => d.push(err(
                        file,
                        &at,
                        format!("`{text}` does not say what lies on what"),
                        "expected `UPPER on LOWER`",
                    )),
                }
            }
        }
        let next = item.get("next").map(|v| {
            let w = words(v);
            for (n, at) in &w {
                check(n, at, &mut d);
            }
            w.into_iter().map(|(n, _)| n).collect::<Vec<_>>()
        });
        photos.push(Photo {
            image: path,
            name: image.0.to_string(),
            instruments,
            on,
            next,
        });
    }
    if photos.is_empty() && d.is_empty() {
        d.push(err(file, list, "`photos` lists no photo".into(), "empty"));
    }
    if d.is_empty() { Ok(photos) } else { Err(d) }
}

/// One photo's result.
#[derive(Debug, Clone, Serialize)]
pub struct PhotoResult {
    /// As named in `truth.yaml`.
    pub image: String,
    /// What was found (library ids, a copy each).
    pub found: Vec<String>,
    /// Listed instruments not found.
    pub missed: Vec<String>,
    /// Found instruments not listed.
    pub extra: Vec<String>,
    /// `UPPER on LOWER` pairs judged right.
    pub pairs_right: usize,
    /// Pairs judged the other way round.
    pub pairs_reversed: Vec<String>,
    /// Pairs with both found but no decision between them.
    pub pairs_unseen: Vec<String>,
    /// The pick errand chose.
    pub pick: Option<String>,
    /// Whether that pick is one the truth allows (`None`: the truth says nothing of it).
    pub pick_right: Option<bool>,
}

/// The figures over a directory of photographs.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PhotoReport {
    /// Photos evaluated.
    pub photos: usize,
    /// Instruments listed, and found of those.
    pub listed: usize,
    /// Listed and found.
    pub found: usize,
    /// Found and not listed.
    pub extra: usize,
    /// Pairs whose both instruments were found.
    pub pairs: usize,
    /// Of those, judged right.
    pub pairs_right: usize,
    /// Photos whose truth names the right next picks.
    pub picks: usize,
    /// Of those, where errand's pick is one of them.
    pub picks_right: usize,
    /// Each photo.
    pub each: Vec<PhotoResult>,
}

impl PhotoReport {
    /// The report as a person reads it.
    pub fn text(&self) -> String {
        let pct = |a: usize, b: usize| {
            if b == 0 {
                "—".to_string()
            } else {
                format!("{:.1}%", 100.0 * a as f64 / b as f64)
            }
        };
        let mut s = format!(
            "photos                 {}\ninstruments found      {} ({} of {} listed; {} found not listed)\n\
             on top, judged right   {} ({} of {} pairs both found)\nnext pick right        {} ({} of {} photos)\n",
            self.photos,
            pct(self.found, self.listed),
            self.found,
            self.listed,
            self.extra,
            pct(self.pairs_right, self.pairs),
            self.pairs_right,
            self.pairs,
            pct(self.picks_right, self.picks),
            self.picks_right,
            self.picks,
        );
        for r in &self.each {
            let mut notes = Vec::new();
            if !r.missed.is_empty() {
                notes.push(format!("missed {}", r.missed.join(", ")));
            }
            if !r.extra.is_empty() {
                notes.push(format!("not listed {}", r.extra.join(", ")));
            }
            if !r.pairs_reversed.is_empty() {
                notes.push(format!(
                    "judged the other way {}",
                    r.pairs_reversed.join(", ")
                ));
            }
            if !r.pairs_unseen.is_empty() {
                notes.push(format!("not judged {}", r.pairs_unseen.join(", ")));
            }
            let pick = r.pick.as_deref().unwrap_or("nothing");
            let mark = match r.pick_right {
                Some(true) => "right",
                Some(false) => "WRONG",
                None => "not said",
            };
            s.push_str(&format!(
                "  {}: picks {pick} ({mark}){}\n",
                r.image,
                if notes.is_empty() {
                    String::new()
                } else {
                    format!("; {}", notes.join("; "))
                }
            ));
        }
        s
    }
}

/// Runs the pipeline on each photo and measures it against what a person saw.
pub fn evaluate(lib: &Library, photos: &[Photo], opt: &Options) -> Result<PhotoReport, String> {
    let mut r = PhotoReport::default();
    for p in photos {
        let img =
            super::picture::open(&p.image, "the photo", super::picture::max_pixels())?.to_luma8();
        let id = identify::identify(&img, lib, opt);
        // Compared by library id: a person cannot know which copy errand calls `#2`.
        let kinds: Vec<&str> = id
            .instruments
            .iter()
            .map(|f| f.instrument.as_str())
            .collect();
        let mut res = PhotoResult {
            image: p.name.clone(),
            found: kinds.iter().map(|k| (*k).to_string()).collect(),
            missed: Vec::new(),
            extra: Vec::new(),
            pairs_right: 0,
            pairs_reversed: Vec::new(),
            pairs_unseen: Vec::new(),
            pick: id
                .next
                .as_ref()
                .and_then(|k| kinds.get(k.index).map(|s| (*s).to_string())),
            pick_right: None,
        };
        if let Some(listed) = &p.instruments {
            r.listed += listed.len();
            // Each found instrument matches one listed of its id, at most.
            let mut unmatched: Vec<&str> = kinds.clone();
            for n in listed {
                match unmatched.iter().position(|k| k == n) {
                    Some(i) => {
                        unmatched.swap_remove(i);
                        r.found += 1;
                    }
                    None => res.missed.push(n.clone()),
                }
            }
            res.extra = unmatched.iter().map(|k| (*k).to_string()).collect();
            res.extra.sort();
            r.extra += res.extra.len();
        }
        let all = |name: &str| -> Vec<usize> {
            (0..kinds.len())
                .filter(|&i| kinds.get(i) == Some(&name))
                .collect()
        };
        for (upper, lower) in &p.on {
            let (us, ls) = (all(upper), all(lower));
            if us.is_empty() || ls.is_empty() {
                continue;
            }
            r.pairs += 1;
            let said = format!("{upper} on {lower}");
            let judged = |a: &[usize], b: &[usize]| {
                id.occlusions
                    .iter()
                    .any(|o| a.contains(&o.upper) && b.contains(&o.lower))
            };
            if judged(&us, &ls) {
                res.pairs_right += 1;
                r.pairs_right += 1;
            } else if judged(&ls, &us) {
                res.pairs_reversed.push(said);
            } else {
                res.pairs_unseen.push(said);
            }
        }
        if let Some(next) = &p.next {
            r.picks += 1;
            let right = match &res.pick {
                Some(pick) => next.contains(pick),
                None => next.is_empty(),
            };
            if right {
                r.picks_right += 1;
            }
            res.pick_right = Some(right);
        }
        r.photos += 1;
        r.each.push(res);
    }
    Ok(r)
}
