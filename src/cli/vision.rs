//! `errand templates`, `scene`, `barcodes` and `identify`.

use std::path::Path;
use std::process::ExitCode;

use errand::vision::identify;
use errand::vision::library::Library;
use errand::vision::synth;

/// `errand templates generate --out DIR`.
pub fn templates_generate(out: &Path) -> ExitCode {
    match synth::generate(out) {
        Ok(n) => {
            eprintln!(
                "wrote {n} instruments (two sides each) and library.yaml to {}",
                out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `errand scene generate --templates DIR --count N --seed S --out DIR`.
pub fn scene_generate(
    templates: &Path,
    count: usize,
    seed: u64,
    out: &Path,
    size: (usize, usize),
) -> ExitCode {
    let lib = match Library::load(templates) {
        Ok(l) => l,
        Err(d) => {
            crate::report(d);
            return ExitCode::FAILURE;
        }
    };
    if let Err(e) = std::fs::create_dir_all(out) {
        eprintln!("error: cannot create {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    for i in 0..count {
        let scene = match errand::vision::scene::generate_one(&lib, seed, i, size) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: scene {i}: {e}");
                return ExitCode::FAILURE;
            }
        };
        let stem = out.join(format!("scene_{i:04}"));
        let png = stem.with_extension("png");
        if let Err(e) = scene.image.save(&png) {
            eprintln!("error: cannot write {}: {e}", png.display());
            return ExitCode::FAILURE;
        }
        let json = stem.with_extension("json");
        let doc = serde_json::json!({ "image": png.file_name().map(|f| f.to_string_lossy().to_string()), "truth": scene.truth, "tray": scene.tray });
        if let Err(e) = std::fs::write(
            &json,
            serde_json::to_string_pretty(&doc).unwrap_or_default(),
        ) {
            eprintln!("error: cannot write {}: {e}", json.display());
            return ExitCode::FAILURE;
        }
    }
    eprintln!("wrote {count} scenes to {}", out.display());
    ExitCode::SUCCESS
}

fn load_gray(path: &Path) -> Result<image::GrayImage, ExitCode> {
    match image::open(path) {
        Ok(i) if i.width() as u64 * i.height() as u64 > 64_000_000 => {
            let d = errand::diag::Diagnostic::new(
                "vision::image",
                format!(
                    "{} is {}×{} pixels: more than the 64 megapixels errand looks at",
                    path.display(),
                    i.width(),
                    i.height()
                ),
            );
            crate::report(vec![d]);
            Err(ExitCode::FAILURE)
        }
        Ok(i) => Ok(i.to_luma8()),
        Err(e) => {
            let d = errand::diag::Diagnostic::new(
                "vision::image",
                format!("cannot read the image {}: {e}", path.display()),
            )
            .with_help("errand reads PNG, PGM/PPM and BMP pictures");
            crate::report(vec![d]);
            Err(ExitCode::FAILURE)
        }
    }
}

fn load_library(templates: &Path) -> Result<Library, ExitCode> {
    Library::load(templates).map_err(|d| {
        crate::report(d);
        ExitCode::FAILURE
    })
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
pub fn barcodes(image: &Path, json: bool) -> ExitCode {
    let img = match load_gray(image) {
        Ok(i) => i,
        Err(c) => return c,
    };
    let t0 = std::time::Instant::now();
    let mut codes = errand::vision::datamatrix::read(&img);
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
        println!("{}", serde_json::json!({ "codes": list }));
    } else {
        for c in &codes {
            let k = &c.corners;
            println!(
                "{}\t({:.1}, {:.1}) ({:.1}, {:.1}) ({:.1}, {:.1}) ({:.1}, {:.1})",
                c.text, k[0][0], k[0][1], k[1][0], k[1][1], k[2][0], k[2][1], k[3][0], k[3][1]
            );
        }
        eprintln!("{} codes in {ms:.1} ms", codes.len());
    }
    ExitCode::SUCCESS
}

/// `errand identify IMAGE [--json] [--overlay FILE]` and `errand identify --eval DIR`.
pub fn identify(
    image: Option<&Path>,
    eval: Option<&Path>,
    templates: &Path,
    json: bool,
    overlay: Option<&Path>,
) -> ExitCode {
    let lib = match load_library(templates) {
        Ok(l) => l,
        Err(c) => return c,
    };
    let opt = identify::Options::default();
    if let Some(dir) = eval {
        let cases = match errand::vision::eval::cases(dir) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        };
        return match errand::vision::eval::evaluate(&lib, &cases, &opt) {
            Ok(r) => {
                if json {
                    println!("{}", serde_json::to_string(&r).unwrap_or_default());
                } else {
                    print!("{}", r.table());
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        };
    }
    let Some(image) = image else {
        eprintln!("error: name an IMAGE, or --eval DIR");
        return ExitCode::from(2);
    };
    let img = match load_gray(image) {
        Ok(i) => i,
        Err(c) => return c,
    };
    let id = identify::identify(&img, &lib, &opt);
    if let Some(path) = overlay {
        let pic = errand::vision::overlay::draw(&img, &id);
        if let Err(e) = pic.save(path) {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
    }
    let names = |v: Vec<usize>| -> Vec<String> {
        v.into_iter()
            .map(|k| id.instruments[k].id.clone())
            .collect()
    };
    if json {
        let instruments: Vec<_> = id
            .instruments
            .iter()
            .enumerate()
            .map(|(k, f)| {
                serde_json::json!({
                    "id": f.id,
                    "side": f.side,
                    "pose": { "x": round2(f.pose.x), "y": round2(f.pose.y), "angle": (f.pose.angle * 1e4).round() / 1e4, "scale": (f.pose.scale * 1e4).round() / 1e4 },
                    "occludes": names(id.occluded(k)),
                    "occluded_by": names(id.occluders(k)),
                })
            })
            .collect();
        let next = id.next.as_ref().map(|p| {
            serde_json::json!({ "id": id.instruments[p.index].id, "pick_point": [round2(p.point[0]), round2(p.point[1])] })
        });
        let cycles: Vec<_> = id.cycles.iter().map(|c| names(c.clone())).collect();
        println!(
            "{}",
            serde_json::json!({ "instruments": instruments, "next": next, "cycles": cycles })
        );
    } else {
        for (k, f) in id.instruments.iter().enumerate() {
            let on = names(id.occluders(k));
            println!(
                "{:<28} {:<5} x {:7.1} y {:7.1} angle {:7.1}° scale {:.3}{}",
                f.id,
                f.side,
                f.pose.x,
                f.pose.y,
                f.pose.angle.to_degrees(),
                f.pose.scale,
                if on.is_empty() {
                    String::new()
                } else {
                    format!("  under {}", on.join(", "))
                }
            );
        }
        for c in &id.cycles {
            println!("occlusion cycle: {}", names(c.clone()).join(" > "));
        }
        for c in &id.unknown_codes {
            println!(
                "unknown code {:?} at ({:.0}, {:.0})",
                c.text,
                c.center()[0],
                c.center()[1]
            );
        }
        match &id.next {
            Some(p) => println!(
                "next: {} at ({:.1}, {:.1})",
                id.instruments[p.index].id, p.point[0], p.point[1]
            ),
            None => println!("next: nothing to pick"),
        }
        eprintln!(
            "{} instruments in {:.1} ms (codes {:.1} ms)",
            id.instruments.len(),
            (id.timing.0 + id.timing.1) * 1000.0,
            id.timing.0 * 1000.0
        );
    }
    ExitCode::SUCCESS
}

/// The ward's template directory when its location library names one, else `./templates`.
pub fn ward_templates(locations: &Path) -> std::path::PathBuf {
    errand::world::templates_dir(locations).unwrap_or_else(|| "templates".into())
}

/// `errand circles IMAGE [--min-r R] [--max-r R] [--ellipses] [--json] [--overlay FILE]`.
pub fn circles(
    image: &Path,
    min_r: f64,
    max_r: f64,
    ellipses: bool,
    json: bool,
    overlay: Option<&Path>,
) -> ExitCode {
    if !(min_r.is_finite()
        && max_r.is_finite()
        && min_r >= 1.0
        && max_r >= min_r
        && max_r <= 4096.0)
    {
        eprintln!("error: the radius range must satisfy 1 ≤ --min-r ≤ --max-r ≤ 4096 (pixels)");
        return ExitCode::from(2);
    }
    let img = match load_gray(image) {
        Ok(i) => i,
        Err(c) => return c,
    };
    let opts = errand::vision::hough::CircleOptions {
        min_r,
        max_r,
        ellipses,
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let found = errand::vision::hough::detect_circles(&img, &opts);
    let ms = t0.elapsed().as_secs_f64() * 1000.0;
    if let Some(path) = overlay {
        let pic = errand::vision::hough::overlay(&img, &found);
        if let Err(e) = pic.save(path) {
            crate::report(vec![errand::diag::Diagnostic::new(
                "circles::overlay",
                format!("cannot write {}: {e}", path.display()),
            )]);
            return ExitCode::from(1);
        }
    }
    if json {
        println!("{}", serde_json::json!({ "circles": found }));
    } else {
        for c in &found {
            if let Some([a, b, t]) = c.ellipse {
                println!(
                    "({:.1}, {:.1})\tellipse {a:.1} × {b:.1} at {:.0}°\tscore {:.2}",
                    c.x,
                    c.y,
                    t.to_degrees(),
                    c.score
                );
                continue;
            }
            match c.inner_r {
                Some(i) => println!(
                    "({:.1}, {:.1})\tr {:.1} (and {:.1})\tscore {:.2}",
                    c.x, c.y, c.r, i, c.score
                ),
                None => println!(
                    "({:.1}, {:.1})\tr {:.1}\tscore {:.2}",
                    c.x, c.y, c.r, c.score
                ),
            }
        }
        eprintln!("{} circles in {ms:.1} ms", found.len());
    }
    ExitCode::SUCCESS
}
