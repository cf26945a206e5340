//! `errand templates`, `scene`, `barcodes`, `identify` and `circles`: the vision pipeline on
//! pictures, and the generated pictures it is measured on.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use errand::diag::Diagnostic;

use errand::vision::identify;
use errand::vision::library::Library;
use errand::vision::synth;

use super::{Failure, Outcome};

/// Generated trays of instruments, with ground truth.
#[derive(clap::Subcommand)]
pub enum SceneCommand {
    /// Pile instruments into trays under varied lighting: a PNG and a ground-truth JSON each.
    Generate {
        /// The template library.
        #[arg(long, default_value = "templates", value_name = "DIR")]
        templates: PathBuf,
        /// How many scenes.
        #[arg(long, default_value_t = 10)]
        count: usize,
        /// Seed of the series: the same seed makes the same scenes.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Where to write them.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Picture width, pixels.
        #[arg(long, default_value_t = 1600)]
        width: usize,
        /// Picture height, pixels.
        #[arg(long, default_value_t = 1200)]
        height: usize,
        /// Chance that an instrument's code is smudged past reading (0 to 1): scenes for
        /// identify by shape.
        #[arg(long, default_value_t = 0.0, value_name = "CHANCE")]
        smudge: f64,
    },
}

/// The instrument template library.
#[derive(clap::Subcommand)]
pub enum TemplatesCommand {
    /// Draw the demo library (synthetic instruments with real DataMatrix codes), reproducibly.
    Generate {
        /// Where to write library.yaml and the images.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Replace a library already there.
        #[arg(long)]
        force: bool,
    },
    /// Add an instrument (or views of one) from photographs on a plain background: each is
    /// cut out, its code read when visible, and stored as a template (docs/files.md).
    Add(super::templates::AddArgs),
    /// Check a library: every code reads back, and which sides look alike by shape.
    Check(super::templates::CheckArgs),
}

/// Every DataMatrix code in a picture, with its text and four corners.
#[derive(clap::Args)]
pub struct BarcodesArgs {
    /// The picture (PNG, JPEG, WebP, PGM, BMP).
    image: PathBuf,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

/// Which instruments in a tray lie on top, and where to grip the next one.
#[derive(clap::Args)]
pub struct IdentifyArgs {
    /// The tray picture.
    #[arg(required_unless_present = "eval")]
    image: Option<PathBuf>,
    /// Measure the pipeline over this directory instead: photographs with a `truth.yaml`
    /// written by hand (docs/files.md), or scenes made by `scene generate`.
    #[arg(long, value_name = "DIR", conflicts_with = "image")]
    eval: Option<PathBuf>,
    /// The template library (default: the ward's, else ./templates).
    #[arg(long, value_name = "DIR")]
    templates: Option<PathBuf>,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
    /// Draw codes, template edges, the occupancy map and the pick point.
    #[arg(long, value_name = "FILE")]
    overlay: Option<PathBuf>,
    /// Identify by code only: what no code explains stays unknown (no matching by shape).
    #[arg(long)]
    no_shape: bool,
    /// An instrument identified by shape less surely than this stays unknown (0 to 1).
    #[arg(long, value_name = "C", default_value_t = identify::Options::default().min_shape_confidence)]
    min_confidence: f64,
}

/// Circles in a picture (finger rings, bosses): Ballard's Hough transform with gradient
/// direction; centre, radius and score of each.
#[derive(clap::Args)]
pub struct CirclesArgs {
    /// The picture (PNG, JPEG, WebP, PGM, BMP).
    image: PathBuf,
    /// Smallest radius, pixels.
    #[arg(long, default_value_t = 8.0, value_name = "R")]
    min_r: f64,
    /// Largest radius, pixels.
    #[arg(long, default_value_t = 80.0, value_name = "R")]
    max_r: f64,
    /// Look for ellipses too (tilted circles): centres the circle test cannot explain,
    /// fitted as conics.
    #[arg(long)]
    ellipses: bool,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
    /// Draw the circles found on the picture.
    #[arg(long, value_name = "FILE")]
    overlay: Option<PathBuf>,
}

/// `errand templates generate --out DIR`.
pub fn templates(locations: &Path, c: &TemplatesCommand) -> Outcome {
    let (out, force) = match c {
        TemplatesCommand::Generate { out, force } => (out, force),
        TemplatesCommand::Add(a) => {
            let dir = a
                .templates_dir()
                .unwrap_or_else(|| ward_templates(locations));
            return super::templates::add(&dir, a);
        }
        TemplatesCommand::Check(a) => {
            let dir = a
                .templates_dir()
                .unwrap_or_else(|| ward_templates(locations));
            return super::templates::check(&dir, a);
        }
    };
    if !force && out.join("library.yaml").exists() {
        return Err(Failure::Usage(format!(
            "{} already holds a template library: errand does not write over it (give another --out, or --force to replace it)",
            out.display()
        )));
    }
    let n = synth::generate(out).map_err(|e| Failure::Error(e.to_string()))?;
    note!(
        "wrote {n} instruments (two sides each) and library.yaml to {}",
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `errand scene generate --templates DIR --count N --seed S --out DIR`.
pub fn scene(c: &SceneCommand) -> Outcome {
    let SceneCommand::Generate {
        templates,
        count,
        seed,
        out,
        width,
        height,
        smudge,
    } = c;
    let (count, seed, size) = (*count, *seed, (*width, *height));
    if !(0.0..=1.0).contains(smudge) {
        return Err(Failure::Usage(format!(
            "--smudge {smudge}: a chance, from 0 to 1"
        )));
    }
    if !(64..=8000).contains(width) || !(64..=8000).contains(height) {
        return Err(Failure::Usage(format!(
            "--width {width} --height {height}: a scene is 64 to 8000 pixels on a side"
        )));
    }
    if count > 100_000 {
        return Err(Failure::Usage(format!(
            "--count {count}: at most 100000 scenes a run"
        )));
    }
    let lib = Library::load(templates)?;
    std::fs::create_dir_all(out)
        .map_err(|e| Failure::Error(format!("cannot create {}: {e}", out.display())))?;
    for i in 0..count {
        let scene = errand::vision::scene::generate_smudged(&lib, seed, i, size, *smudge)
            .map_err(|e| Failure::Error(format!("scene {i}: {e}")))?;
        let stem = out.join(format!("scene_{i:04}"));
        let png = stem.with_extension("png");
        scene
            .image
            .save(&png)
            .map_err(|e| Failure::Error(format!("cannot write {}: {e}", png.display())))?;
        let json = stem.with_extension("json");
        let doc = serde_json::json!({ "image": png.file_name().map(|f| f.to_string_lossy().to_string()), "truth": scene.truth, "tray": scene.tray });
        std::fs::write(
            &json,
            serde_json::to_string_pretty(&doc).unwrap_or_default(),
        )
        .map_err(|e| Failure::Error(format!("cannot write {}: {e}", json.display())))?;
    }
    note!(
        "wrote {} to {}",
        errand::diag::count(count, "scene", "scenes"),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn load_gray(path: &Path) -> Result<image::GrayImage, Failure> {
    match errand::vision::picture::open(path, "the image", errand::vision::picture::max_pixels()) {
        Ok(i) => Ok(i.to_luma8()),
        Err(e) => Err(Diagnostic::new("vision::image", e)
            .with_help(format!(
                "errand reads {} pictures (8 or 16 bits a sample)",
                errand::vision::picture::READ
            ))
            .into()),
    }
}

fn corners_json(c: &[[f64; 2]; 4]) -> serde_json::Value {
    serde_json::json!(
        c.iter()
            .map(|p| [round2(p[0]), round2(p[1])])
            .collect::<Vec<_>>()
    )
}

fn round2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

/// `errand barcodes IMAGE [--json]`.
pub fn barcodes(a: &BarcodesArgs) -> Outcome {
    let json = a.json;
    let img = load_gray(&a.image)?;
    let t0 = std::time::Instant::now();
    // Any picture, not only a tray's: light codes on dark too, as zxing-cpp reads them.
    let opt = errand::vision::datamatrix::ReadOptions::any_picture();
    let mut codes = errand::vision::datamatrix::read_with(&img, &opt);
    let ms = t0.elapsed().as_secs_f64() * 1000.0;
    codes.sort_by(|a, b| {
        a.center()[1]
            .total_cmp(&b.center()[1])
            .then(a.center()[0].total_cmp(&b.center()[0]))
    });
    if json {
        let list: Vec<_> = codes
            .iter()
            .map(|c| serde_json::json!({ "text": c.text, "corners": corners_json(&c.corners) }))
            .collect();
        outln!("{}", serde_json::json!({ "codes": list }));
    } else {
        for c in &codes {
            let k = &c.corners;
            outln!(
                "{}\t({:.1}, {:.1}) ({:.1}, {:.1}) ({:.1}, {:.1}) ({:.1}, {:.1})",
                c.text,
                k[0][0],
                k[0][1],
                k[1][0],
                k[1][1],
                k[2][0],
                k[2][1],
                k[3][0],
                k[3][1]
            );
        }
        note!(
            "{} in {ms:.1} ms",
            errand::diag::count(codes.len(), "code", "codes")
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `errand identify IMAGE [--json] [--overlay FILE]` and `errand identify --eval DIR`.
pub fn identify(locations: &Path, a: &IdentifyArgs) -> Outcome {
    let templates = a
        .templates
        .clone()
        .unwrap_or_else(|| ward_templates(locations));
    let json = a.json;
    let lib = Library::load(&templates)?;
    if !(0.0..=1.0).contains(&a.min_confidence) {
        return Err(Failure::Usage(format!(
            "--min-confidence {}: a confidence is from 0 to 1",
            a.min_confidence
        )));
    }
    let opt = identify::Options {
        by_shape: !a.no_shape,
        min_shape_confidence: a.min_confidence,
        ..identify::Options::default()
    };
    if let Some(dir) = &a.eval
        && dir.join(errand::vision::photos::TRUTH_FILE).exists()
    {
        // Photographs with a ground truth written by hand.
        let photos = errand::vision::photos::load(dir, &lib)?;
        let r = errand::vision::photos::evaluate(&lib, &photos, &opt)
            .map_err(|e| Failure::Error(e.to_string()))?;
        if json {
            outln!("{}", serde_json::to_string(&r).unwrap_or_default());
        } else {
            out!("{}", r.text());
        }
        return Ok(ExitCode::SUCCESS);
    }
    if let Some(dir) = &a.eval {
        let cases = errand::vision::eval::cases(dir).map_err(|e| Failure::Error(e.to_string()))?;
        let r = errand::vision::eval::evaluate(&lib, &cases, &opt)
            .map_err(|e| Failure::Error(e.to_string()))?;
        if json {
            outln!("{}", serde_json::to_string(&r).unwrap_or_default());
        } else {
            out!("{}", r.table());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let Some(image) = &a.image else {
        return Err(Failure::Usage("name an IMAGE, or --eval DIR".into()));
    };
    let img = load_gray(image)?;
    let id = identify::identify(&img, &lib, &opt);
    if let Some(path) = &a.overlay {
        let pic = errand::vision::overlay::draw(&img, &id);
        pic.save(path)
            .map_err(|e| Failure::Error(format!("cannot write {}: {e}", path.display())))?;
    }
    // The identification's own indices; a `?` would mean identify broke its invariant.
    let name_of = |k: usize| id.instruments.get(k).map_or("?", |i| i.id.as_str());
    let names =
        |v: Vec<usize>| -> Vec<String> { v.into_iter().map(|k| name_of(k).to_string()).collect() };
    if json {
        let instruments: Vec<_> = id
            .instruments
            .iter()
            .enumerate()
            .map(|(k, f)| {
                serde_json::json!({
                    "id": f.id,
                    "side": f.side,
                    "by": f.by.name(),
                    "confidence": (f.confidence * 1000.0).round() / 1000.0,
                    "pose": { "x": round2(f.pose.x), "y": round2(f.pose.y), "angle": (f.pose.angle * 1e4).round() / 1e4, "scale": (f.pose.scale * 1e4).round() / 1e4 },
                    "occludes": names(id.occluded(k)),
                    "occluded_by": names(id.occluders(k)),
                })
            })
            .collect();
        let next = id.next.as_ref().map(|p| {
            serde_json::json!({ "id": name_of(p.index), "pick_point": [round2(p.point[0]), round2(p.point[1])] })
        });
        let cycles: Vec<_> = id.cycles.iter().map(|c| names(c.clone())).collect();
        outln!(
            "{}",
            serde_json::json!({ "instruments": instruments, "next": next, "cycles": cycles })
        );
    } else {
        for (k, f) in id.instruments.iter().enumerate() {
            let on = names(id.occluders(k));
            outln!(
                "{:<28} {:<5} x {:7.1} y {:7.1} angle {:7.1}° scale {:.3}{}{}",
                f.id,
                f.side,
                f.pose.x,
                f.pose.y,
                f.pose.angle.to_degrees(),
                f.pose.scale,
                match f.by {
                    identify::By::Code => String::new(),
                    identify::By::Shape =>
                        format!("  by shape ({:.0} % sure)", f.confidence * 100.0),
                },
                if on.is_empty() {
                    String::new()
                } else {
                    format!("  under {}", on.join(", "))
                }
            );
        }
        for c in &id.cycles {
            outln!("occlusion cycle: {}", names(c.clone()).join(" > "));
        }
        for c in &id.unknown_codes {
            outln!(
                "unknown code {:?} at ({:.0}, {:.0})",
                c.text,
                c.center()[0],
                c.center()[1]
            );
        }
        match &id.next {
            Some(p) => outln!(
                "next: {} at ({:.1}, {:.1})",
                name_of(p.index),
                p.point[0],
                p.point[1]
            ),
            None => outln!("next: nothing to pick"),
        }
        note!(
            "{} instruments in {:.1} ms (codes {:.1} ms)",
            id.instruments.len(),
            (id.timing.0 + id.timing.1) * 1000.0,
            id.timing.0 * 1000.0
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The ward's template directory when its location library names one, else `./templates`.
fn ward_templates(locations: &Path) -> PathBuf {
    errand::world::templates_dir(locations).unwrap_or_else(|| "templates".into())
}

/// `errand circles IMAGE [--min-r R] [--max-r R] [--ellipses] [--json] [--overlay FILE]`.
pub fn circles(a: &CirclesArgs) -> Outcome {
    let (min_r, max_r, ellipses, json) = (a.min_r, a.max_r, a.ellipses, a.json);
    if !(min_r.is_finite()
        && max_r.is_finite()
        && min_r >= 1.0
        && max_r >= min_r
        && max_r <= 4096.0)
    {
        return Err(Failure::Usage(
            "the radius range must satisfy 1 ≤ --min-r ≤ --max-r ≤ 4096 (pixels)".into(),
        ));
    }
    let img = load_gray(&a.image)?;
    // The accumulator's work grows with the pixels times the radii searched.
    let work = f64::from(img.width()) * f64::from(img.height()) * (max_r - min_r + 1.0);
    if work > 4e9 {
        return Err(Failure::Usage(format!(
            "searching {}×{} pixels for radii {min_r}…{max_r} is {:.1e} pixel-radii, more than the 4e9 errand searches in one go: narrow --min-r/--max-r, or crop the picture",
            img.width(),
            img.height(),
            work
        )));
    }
    let opts = errand::vision::hough::CircleOptions {
        min_r,
        max_r,
        ellipses,
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let found = errand::vision::hough::detect_circles(&img, &opts);
    let ms = t0.elapsed().as_secs_f64() * 1000.0;
    if let Some(path) = &a.overlay {
        let pic = errand::vision::overlay::circles(&img, &found);
        super::save_png(&pic, path, "circles::overlay")?;
    }
    if json {
        outln!("{}", serde_json::json!({ "circles": found }));
    } else {
        for c in &found {
            if let Some([a, b, t]) = c.ellipse {
                outln!(
                    "({:.1}, {:.1})\tellipse {a:.1} × {b:.1} at {:.0}°\tscore {:.2}",
                    c.x,
                    c.y,
                    t.to_degrees(),
                    c.score
                );
                continue;
            }
            match c.inner_r {
                Some(i) => outln!(
                    "({:.1}, {:.1})\tr {:.1} (and {:.1})\tscore {:.2}",
                    c.x,
                    c.y,
                    c.r,
                    i,
                    c.score
                ),
                None => outln!(
                    "({:.1}, {:.1})\tr {:.1}\tscore {:.2}",
                    c.x,
                    c.y,
                    c.r,
                    c.score
                ),
            }
        }
        note!(
            "{} in {ms:.1} ms",
            errand::diag::count(found.len(), "circle", "circles")
        );
    }
    Ok(ExitCode::SUCCESS)
}
