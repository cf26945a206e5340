//! `errand templates add` on real photographs (the shared Surgical Tools Dataset, CC BY 4.0)
//! and on a picture with a DataMatrix code; `templates check`; identify by shape on a tray
//! whose code is smudged.

mod support;
use support::{errand, root, shared_data};

use std::path::{Path, PathBuf};

use errand::vision::{identify, library::Library, scene};

fn temp() -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix("errand-templates-")
        .tempdir()
        .expect("a temp dir")
}

fn photos(class_prefix: &str) -> Vec<PathBuf> {
    let dir = shared_data("instruments/surgical-tools/train/images");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("the photos")
        .map(|e| e.expect("an entry").path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(class_prefix))
        })
        .collect();
    v.sort();
    v
}

fn add(lib: &Path, photo: &Path, id: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "templates",
        "add",
        photo.to_str().expect("a path"),
        "--id",
        id,
        "--templates",
        lib.to_str().expect("a path"),
    ];
    args.extend_from_slice(extra);
    errand(&args)
}

fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn a_library_made_from_photographs_loads_checks_and_refuses_what_it_cannot_use() {
    let dir = temp();
    let lib = dir.path().join("lib");
    let new = ["--weight-g", "40", "--current-a", "0.7"];
    // Photographs of Mayo needle holders: each accepted one is a view, each cut-off one is
    // refused and says so, and nothing of a refused one is written.
    let (mut views, mut cut_off) = (0, 0);
    for p in photos("6_Mayo_Needle_Holder").iter().take(8) {
        let o = add(&lib, p, "mayo-needle-holder", &new);
        let t = text(&o);
        if o.status.success() {
            views += 1;
            assert!(t.contains("no code visible"), "{t}");
        } else {
            assert!(t.contains("cut off at the"), "{t}");
            cut_off += 1;
        }
    }
    assert!(views >= 3, "{views} views of 8 photos accepted");
    assert!(cut_off >= 1, "the first 8 photos hold cut-off ones");
    let l = Library::load(&lib).expect("the library made loads");
    let inst = l.instrument("mayo-needle-holder").expect("its instrument");
    assert_eq!(inst.sides.len(), views);
    assert_eq!(
        inst.sides
            .iter()
            .map(|s| s.name.as_str())
            .take(3)
            .collect::<Vec<_>>(),
        ["front", "back", "view-2"]
    );
    assert!(inst.sides.iter().all(|s| s.barcode.is_none()));
    // Each stored template is the instrument on black: a few thousand pixels, no more than
    // half its rectangle.
    for s in &inst.sides {
        let on = s.image.as_raw().iter().filter(|&&v| v > 0).count();
        let all = s.image.as_raw().len();
        assert!(
            on > 2000 && on * 2 < all,
            "{}: {on} of {all} pixels",
            s.name
        );
    }
    // A photo of two instruments and a blank one are refused with their reason.
    let several = shared_data("instruments/surgical-tools/several/images");
    let mut two: Vec<PathBuf> = std::fs::read_dir(&several)
        .expect("the photos")
        .map(|e| e.expect("an entry").path())
        .collect();
    two.sort();
    let o = add(&lib, &two[0], "two", &new);
    assert!(!o.status.success());
    assert!(text(&o).contains("separate objects"), "{}", text(&o));
    let blank = dir.path().join("blank.png");
    image::GrayImage::from_pixel(300, 200, image::Luma([130]))
        .save(&blank)
        .expect("written");
    let o = add(&lib, &blank, "nothing", &new);
    assert!(
        text(&o).contains("no instrument stands out"),
        "{}",
        text(&o)
    );
    // A new instrument needs its weight and current.
    let o = add(&lib, &photos("8_Mayo_Needle_Holder")[0], "other", &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--weight-g"), "{}", text(&o));
    // check: every side stands by itself (the one instrument matches itself).
    let o = errand(&[
        "templates",
        "check",
        "--templates",
        lib.to_str().expect("a path"),
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(doc["sides"].as_array().map(Vec::len), Some(views));
    assert_eq!(doc["problems"], 0, "{doc}");
}

#[test]
fn a_code_in_the_photo_is_read_stored_and_held_to_its_instrument() {
    let dir = temp();
    let lib = dir.path().join("lib");
    // The demo library's Mayo scissors, laid on a dark table, photographed from above.
    let photo_of = |side: &str| {
        let t = image::open(root().join(format!("templates/scissors-mayo.{side}.png")))
            .expect("the demo template")
            .to_luma8();
        let mut photo = image::RgbImage::from_pixel(640, 360, image::Rgb([70, 74, 72]));
        for (x, y, p) in t.enumerate_pixels() {
            if p[0] > 0 {
                photo.put_pixel(x + 120, y + 120, image::Rgb([p[0], p[0], p[0]]));
            }
        }
        let path = dir.path().join(format!("mayo-{side}.png"));
        photo.save(&path).expect("written");
        path
    };
    let path = photo_of("front");
    let o = add(
        &lib,
        &path,
        "mayo",
        &[
            "--weight-g",
            "54",
            "--current-a",
            "0.95",
            "--mm-per-px",
            "0.3",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("code \"SCM01F\""), "{}", text(&o));
    let l = Library::load(&lib).expect("loads");
    assert_eq!(l.mm_per_px, Some(0.3));
    let s = &l.instrument("mayo").expect("there").sides[0];
    assert_eq!(s.barcode.as_deref(), Some("SCM01F"));
    // The corners stored are where the code lies in the stored template.
    let read = errand::vision::datamatrix::read(&s.image);
    let corners = s.corners.expect("its corners");
    for (a, b) in read[0].corners.iter().zip(&corners) {
        assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 1.5, "{a:?} vs {b:?}");
    }
    // The same code under another id is refused; at a scale far from the library's too.
    let o = add(
        &lib,
        &path,
        "not-mayo",
        &["--weight-g", "5", "--current-a", "0.5"],
    );
    assert!(!o.status.success());
    assert!(
        text(&o).contains("is mayo's in the library"),
        "{}",
        text(&o)
    );
    let o = add(&lib, &path, "mayo", &["--mm-per-px", "0.9"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("times coarser or finer"), "{}", text(&o));
    // The same side again is refused (one code, one side), and leaves nothing behind.
    let o = add(
        &lib,
        &path,
        "mayo",
        &["--side", "again", "--mm-per-px", "0.3"],
    );
    assert!(!o.status.success());
    assert!(text(&o).contains("printed on two sides"), "{}", text(&o));
    assert!(!lib.join("mayo.again.png").exists());
    // Its back goes into its `sides:`, and the file still loads.
    let o = add(
        &lib,
        &photo_of("back"),
        "mayo",
        &["--side", "back", "--mm-per-px", "0.3"],
    );
    assert!(o.status.success(), "{}", text(&o));
    let l = Library::load(&lib).expect("loads");
    assert_eq!(l.instrument("mayo").expect("there").sides.len(), 2);
}

/// A tray holding `id` (front up) alone, its code smudged: the first of a series where the
/// smudge leaves the code unreadable (a smudge over part of a code can leave it readable).
fn smudged_alone(lib: &Library, id: &str) -> (scene::Tray, image::GrayImage) {
    let code_only = identify::Options {
        by_shape: false,
        ..identify::Options::default()
    };
    let members = vec![(id.to_string(), "front".to_string())];
    (1..40)
        .find_map(|seed| {
            let mut rng = errand::rng::Rng::new(seed);
            let mut placed = scene::pile(lib, &members, 900, 700, false, &mut rng).ok()?;
            placed[0].smudged = true;
            let tray = scene::Tray {
                width: 900,
                height: 700,
                placed,
                lighting: scene::Lighting::plain(),
            };
            let (img, _, _) = scene::render(lib, &tray).ok()?;
            identify::identify(&img, lib, &code_only)
                .instruments
                .is_empty()
                .then_some((tray, img))
        })
        .expect("a tray whose smudged code does not read")
}

#[test]
fn identify_names_an_instrument_with_a_smudged_code_by_its_shape() {
    let lib = Library::load(&root().join("templates")).expect("the demo library");
    // (One that `templates check` finds unlike every other instrument by shape.)
    let (tray, img) = smudged_alone(&lib, "scissors-mayo");
    let id = identify::identify(&img, &lib, &identify::Options::default());
    assert_eq!(id.instruments.len(), 1, "{:?}", id.instruments);
    let f = &id.instruments[0];
    assert_eq!(
        (f.instrument.as_str(), f.by),
        ("scissors-mayo", identify::By::Shape)
    );
    assert!(f.code.is_none());
    assert!(f.confidence >= 0.85, "{}", f.confidence);
    let p = &tray.placed[0].pose;
    assert!(
        (f.pose.x - p.x).hypot(f.pose.y - p.y) < 6.0,
        "{:?} vs {p:?}",
        f.pose
    );
    assert!(id.next.is_some(), "it can be picked");
    // A mission that wants codes only leaves it unknown.
    let strict = identify::identify(
        &img,
        &lib,
        &identify::Options {
            min_shape_confidence: 1.0,
            ..identify::Options::default()
        },
    );
    assert!(strict.instruments.is_empty());
}

#[test]
fn an_instrument_that_looks_like_another_is_never_named_by_shape() {
    let lib = Library::load(&root().join("templates")).expect("the demo library");
    let distinct = lib.shape_distinct();
    let named: Vec<&str> = lib
        .instruments
        .iter()
        .zip(distinct)
        .filter(|(_, d)| **d)
        .map(|(i, _)| i.id.as_str())
        .collect();
    // Iris scissors and a mosquito clamp (ring handles, the same length) are told apart by
    // their codes only; a shape identification of either once put one in the other's bin.
    for id in ["scissors-iris", "clamp-mosquito"] {
        assert!(!named.contains(&id), "{id} is named by shape: {named:?}");
    }
    assert!(named.contains(&"scalpel-handle-3"), "{named:?}");
    // In a tray, a smudged mosquito clamp stays unknown, to be set aside.
    let (_, img) = smudged_alone(&lib, "clamp-mosquito");
    let id = identify::identify(&img, &lib, &identify::Options::default());
    assert!(id.instruments.is_empty(), "{:?}", id.instruments);
    assert!(
        !id.unknowns().is_empty(),
        "it is a part of the pile no code explains"
    );
}
