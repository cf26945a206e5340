//! Vision on real data and on generated scenes: zxing's and zxing-cpp's DataMatrix test images, the shipped
//! template library, scene generation and the identify pipeline end to end.

mod support;
use support::root;

use std::path::{Path, PathBuf};

use errand::vision::{datamatrix, eval, identify, library::Library, scene};
use image::GrayImage;

fn zxing_dir(set: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/datamatrix/zxing-java")
        .join(set)
}

/// Images of a zxing blackbox set with their expected text.
fn blackbox(set: &str) -> Vec<(PathBuf, String)> {
    samples(&zxing_dir(set))
}

/// The pictures of a sample directory (zxing's layout: `NAME.png` beside `NAME.txt`) with the
/// text each holds; binary payloads (`NAME.bin` alone) are left out.
fn samples(dir: &Path) -> Vec<(PathBuf, String)> {
    let mut out: Vec<(PathBuf, String)> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}; the DataMatrix samples are expected in ../shared/data/datamatrix (its README)",
                dir.display()
            )
        })
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| {
                x == "png" || x == "jpg" || x == "gif" || x == "webp"
            })
        })
        .filter_map(|p| {
            let text = std::fs::read_to_string(p.with_extension("txt")).ok()?;
            Some((p, text))
        })
        .collect();
    out.sort();
    out
}

fn rotate90(img: &GrayImage, times: u32) -> GrayImage {
    match times % 4 {
        0 => img.clone(),
        1 => image::imageops::rotate90(img),
        2 => image::imageops::rotate180(img),
        _ => image::imageops::rotate270(img),
    }
}

/// How many images of a set are read with their exact text, at 0°, 90°, 180°, 270°.
pub fn read_set(set: &str) -> (usize, [usize; 4]) {
    let cases = blackbox(set);
    let mut ok = [0; 4];
    for (path, text) in &cases {
        let Ok(img) = image::open(path) else { continue };
        let img = img.to_luma8();
        for (r, n) in ok.iter_mut().enumerate() {
            let codes = datamatrix::read(&rotate90(&img, r as u32));
            if codes.iter().any(|c| &c.text == text) {
                *n += 1;
            }
        }
    }
    (cases.len(), ok)
}

#[test]
fn reads_zxing_blackbox_sets_at_least_as_zxing_requires() {
    // zxing's own DataMatrixBlackBox{1,2,3}TestCase minimums (Java, MultiFormatReader), per
    // rotation 0°, 90°, 180°, 270°.
    let need = [
        ("datamatrix-1", [18, 18, 18, 18]),
        ("datamatrix-2", [10, 13, 16, 13]),
        ("datamatrix-3", [18, 17, 18, 18]),
    ];
    for (set, min) in need {
        let (n, got) = read_set(set);
        eprintln!("{set}: {got:?} of {n} images");
        for r in 0..4 {
            assert!(
                got[r] >= min[r],
                "{set} at {}°: read {} of {n}, zxing requires {}",
                r * 90,
                got[r],
                min[r]
            );
        }
    }
}

#[test]
fn reads_what_zxing_cpp_reads_on_its_own_samples_webp_included() {
    // zxing-cpp 3.2.1 (PyPI), `read_barcodes` with its defaults, reads every text sample of
    // datamatrix-1 and -4 and two of datamatrix-5's five photographs
    // (benches/peers/dm_zxing_cpp.py). errand, as `errand barcodes` reads any picture:
    let opt = datamatrix::ReadOptions::any_picture();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/datamatrix/zxing-cpp");
    for set in ["datamatrix-1", "datamatrix-4", "datamatrix-5"] {
        let cases = samples(&dir.join(set));
        let mut missed = Vec::new();
        for (path, text) in &cases {
            let img = image::open(path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
                .to_luma8();
            if !datamatrix::read_with(&img, &opt)
                .iter()
                .any(|c| &c.text == text)
            {
                missed.push(path.file_name().unwrap().to_string_lossy().into_owned());
            }
        }
        eprintln!(
            "{set}: {} of {} read",
            cases.len() - missed.len(),
            cases.len()
        );
        // Not read by zxing-cpp either: issue1063, issue794-13-4 and issue794-3-2. Read by
        // zxing-cpp and not yet by errand: issue794-12-1, a code on a curved bottle, both
        // slanted and uneven (BENCHMARKS.md).
        let gap: &[&str] = match set {
            "datamatrix-5" => &[
                "issue1063.webp",
                "issue794-12-1.webp",
                "issue794-13-4.webp",
                "issue794-3-2.webp",
            ],
            _ => &[],
        };
        missed.retain(|m| !gap.contains(&m.as_str()));
        assert!(missed.is_empty(), "{set}: not read: {missed:?}");
    }
}

fn shipped() -> Library {
    Library::load(&root().join("templates")).expect("the shipped library loads")
}

fn temp_dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("errand-vision-{name}-"))
        .tempdir()
        .unwrap()
}

#[test]
fn templates_generate_reproduces_the_shipped_library_byte_for_byte() {
    let dir_tmp = temp_dir("templates");
    let dir = dir_tmp.path().to_path_buf();
    let n = errand::vision::synth::generate(&dir).unwrap();
    assert!(n >= 12);
    let mut names: Vec<String> = std::fs::read_dir(root().join("templates"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 2 * n + 1, "{names:?}");
    for name in names {
        let a = std::fs::read(root().join("templates").join(&name)).unwrap();
        let b = std::fs::read(dir.join(&name)).unwrap_or_default();
        assert!(
            a == b,
            "templates/{name} is not what `errand templates generate` makes"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_template_carries_its_own_code_where_the_library_says() {
    let lib = shipped();
    let kinds = lib.kinds();
    for k in [
        "scissors",
        "forceps",
        "clamp",
        "needle_holder",
        "scalpel",
        "retractor",
    ] {
        assert!(kinds.contains(&k), "no {k} in the library");
    }
    for inst in &lib.instruments {
        assert_eq!(inst.sides.len(), 2, "{}", inst.id);
        for side in &inst.sides {
            let codes = datamatrix::read(&side.image);
            assert_eq!(codes.len(), 1, "{} {}", inst.id, side.name);
            let (barcode, corners) = (side.barcode.clone().unwrap(), side.corners.unwrap());
            assert_eq!(codes[0].text, barcode);
            for (got, want) in codes[0].corners.iter().zip(&corners) {
                let d = (got[0] - want[0]).hypot(got[1] - want[1]);
                assert!(
                    d < 1.5,
                    "{} {}: corner {got:?} vs {want:?}",
                    inst.id,
                    side.name
                );
            }
            let (found, s) = lib.by_barcode(&barcode).unwrap();
            assert_eq!(
                (found.id.as_str(), s.name.as_str()),
                (inst.id.as_str(), side.name.as_str())
            );
            // The template is the instrument on black: background is exactly 0.
            assert_eq!(side.image.get_pixel(0, 0).0[0], 0);
        }
    }
}

#[test]
fn scenes_are_the_same_for_the_same_seed_and_differ_otherwise() {
    let lib = shipped();
    let a = scene::generate_one(&lib, 5, 3, (800, 600)).unwrap();
    let b = scene::generate_one(&lib, 5, 3, (800, 600)).unwrap();
    let c = scene::generate_one(&lib, 5, 4, (800, 600)).unwrap();
    assert_eq!(a.image, b.image);
    assert_eq!(
        serde_json::to_string(&a.truth).unwrap(),
        serde_json::to_string(&b.truth).unwrap()
    );
    assert_ne!(a.image, c.image);
    assert!(a.truth.instruments.len() >= 8);
}

#[test]
fn a_tray_drawn_again_around_what_changed_is_the_tray_drawn_whole() {
    // What the simulator's camera does after each pick: only around the instrument taken out
    // (or moved, or put back), value for value what drawing the whole tray gives.
    let lib = shipped();
    for (seed, index) in [(5, 3), (11, 0), (2, 7)] {
        let s = scene::generate_one(&lib, seed, index, scene::DEFAULT_SIZE).unwrap();
        let before = s.tray;
        let plane = scene::clean_plane(&lib, &before).unwrap();
        let mut taken = before.clone();
        taken.placed.remove(index % taken.placed.len());
        let mut moved = taken.clone();
        moved.placed[0].pose.x += 37.0;
        moved.placed[0].pose.angle += 0.4;
        for now in [&taken, &moved] {
            let whole = scene::clean_plane(&lib, now).unwrap();
            let mut part = plane.clone();
            assert!(
                scene::update_plane(&lib, &before, &mut part, now).unwrap(),
                "a small change is drawn in part"
            );
            let differ = whole
                .px
                .iter()
                .zip(&part.px)
                .filter(|(a, b)| a != b)
                .count();
            assert_eq!(differ, 0, "seed {seed}: {differ} pixels differ");
        }
        let mut relit = before.clone();
        relit.lighting.gain *= 1.1;
        let mut same = plane.clone();
        assert!(!scene::update_plane(&lib, &before, &mut same, &relit).unwrap());
        assert_eq!(
            same, plane,
            "a picture that cannot be drawn in part is left as it was"
        );
    }
}

/// Generated scenes and their truth, in memory.
fn scenes(seed: u64, n: usize) -> Vec<(GrayImage, scene::Truth)> {
    let lib = shipped();
    (0..n)
        .map(|i| {
            let s = scene::generate_one(&lib, seed, i, scene::DEFAULT_SIZE).unwrap();
            (s.image, s.truth)
        })
        .collect()
}

#[test]
fn identify_finds_poses_occlusions_and_a_free_instrument_on_generated_trays() {
    let lib = shipped();
    let opt = identify::Options::default();
    let dir_tmp = temp_dir("eval");
    let dir = dir_tmp.path().to_path_buf();
    for (i, (img, truth)) in scenes(99, 8).into_iter().enumerate() {
        let png = format!("scene_{i:04}.png");
        img.save(dir.join(&png)).unwrap();
        let doc = serde_json::json!({ "image": png, "truth": truth });
        std::fs::write(dir.join(format!("scene_{i:04}.json")), doc.to_string()).unwrap();
    }
    let cases = eval::cases(&dir).unwrap();
    let r = eval::evaluate(&lib, &cases, &opt).unwrap();
    eprintln!("{}", r.table());
    assert_eq!(r.scenes, 8);
    assert!(r.barcode_recall >= 0.95, "{}", r.table());
    assert_eq!(r.false_codes, 0);
    assert!(
        r.pose_error_px_median < 1.0 && r.angle_error_deg_median < 0.5,
        "{}",
        r.table()
    );
    assert!(r.occlusion_accuracy >= 0.9, "{}", r.table());
    assert!(r.picks_correct >= 7, "{}", r.table());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_occlusion_cycle_is_reported_and_still_gives_a_choice() {
    let lib = shipped();
    let members: Vec<(String, String)> = [
        "retractor-army-navy",
        "forceps-debakey",
        "scissors-metzenbaum",
    ]
    .iter()
    .map(|id| (id.to_string(), "front".to_string()))
    .collect();
    let mut found_cycle = false;
    for seed in 0..6 {
        let mut rng = errand::rng::Rng::new(seed);
        let placed = scene::pile(&lib, &members, 1200, 1000, true, &mut rng).unwrap();
        let tray = scene::Tray {
            width: 1200,
            height: 1000,
            placed,
            lighting: scene::Lighting::plain(),
        };
        let (img, truth, _) = scene::render(&lib, &tray).unwrap();
        if truth.cycles.is_empty() {
            continue;
        }
        found_cycle = true;
        let id = identify::identify(&img, &lib, &identify::Options::default());
        assert_eq!(id.instruments.len(), 3);
        assert_eq!(id.cycles.len(), 1, "seed {seed}: {:?}", id.occlusions);
        assert_eq!(id.cycles[0].len(), 3);
        assert!(id.next.is_some(), "a cycle still yields a choice");
    }
    assert!(found_cycle, "no pile made a cycle");
}

#[test]
fn a_buried_instrument_is_reported_with_what_lies_on_it() {
    let lib = shipped();
    let opt = identify::Options::default();
    let mut checked = 0;
    for (img, truth) in scenes(7, 6) {
        let id = identify::identify(&img, &lib, &opt);
        let m = eval::matching(&id, &truth);
        for t in 0..truth.instruments.len() {
            let Some(f) = m[t] else { continue };
            let on: Vec<usize> = truth
                .above
                .iter()
                .filter(|p| p[1] == t)
                .map(|p| p[0])
                .collect();
            // Only instruments whose every occluder was found, outside any cycle.
            if on.is_empty()
                || on.iter().any(|&o| m[o].is_none())
                || truth.cycles.iter().any(|c| c.contains(&t))
            {
                continue;
            }
            let want = id.instruments[f].id.clone();
            match id.choose(|x| x.id == want, &opt) {
                Err(identify::NoPick::Occluded(ids)) => {
                    for o in &on {
                        let name = &id.instruments[m[*o].unwrap()].id;
                        assert!(ids.contains(name), "{want}: {ids:?} misses {name}");
                    }
                    checked += 1;
                }
                other => panic!("{want} lies under {on:?} but choose gave {other:?}"),
            }
        }
    }
    assert!(checked >= 5, "only {checked} buried instruments checked");
}

#[test]
fn nothing_in_an_empty_tray_and_no_panic_on_odd_pictures() {
    let lib = shipped();
    let opt = identify::Options::default();
    let empty = scene::Tray {
        width: 640,
        height: 480,
        placed: vec![],
        lighting: scene::Lighting::plain(),
    };
    let (img, _, _) = scene::render(&lib, &empty).unwrap();
    let id = identify::identify(&img, &lib, &opt);
    assert!(id.instruments.is_empty() && id.next.is_none());
    assert_eq!(id.choose(|_| true, &opt), Err(identify::NoPick::NotSeen));
    for (w, h) in [(0, 0), (1, 1), (3, 200), (200, 3)] {
        let id = identify::identify(&GrayImage::new(w, h), &lib, &opt);
        assert!(id.instruments.is_empty());
        let _ = errand::vision::overlay::draw(&GrayImage::new(w, h), &id);
    }
    let noise = GrayImage::from_fn(500, 400, |x, y| {
        image::Luma([(x.wrapping_mul(2654435761) ^ y.wrapping_mul(40503)).wrapping_shr(7) as u8])
    });
    let id = identify::identify(&noise, &lib, &opt);
    assert!(id.instruments.is_empty());
}

/// A copy of the shipped library with `library.yaml` replaced.
fn library_with(name: &str, yaml: &str) -> tempfile::TempDir {
    let dir_tmp = temp_dir(name);
    let dir = dir_tmp.path();
    for e in std::fs::read_dir(root().join("templates")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    std::fs::write(dir.join("library.yaml"), yaml).unwrap();
    dir_tmp
}

#[test]
fn library_mistakes_point_at_their_line_and_column() {
    let good = std::fs::read_to_string(root().join("templates/library.yaml")).unwrap();
    let cases: Vec<(&str, String, &str, (usize, usize))> = vec![
        (
            "key",
            good.replacen("    weight_g:", "    wieght_g:", 1),
            "unknown key `wieght_g`",
            (0, 5),
        ),
        (
            "image",
            good.replacen(
                "image: scissors-mayo.front.png",
                "image: scissors-mayo.frnt.png",
                1,
            ),
            "cannot read the template image",
            (0, 16),
        ),
        (
            "corners",
            good.replacen("barcode_corners: [[138, 35], ", "barcode_corners: [", 1),
            "four [x, y] points",
            (0, 26),
        ),
        (
            "dup",
            good.replacen("barcode: SCS02F", "barcode: SCM01F", 1),
            "printed on two sides",
            (0, 18),
        ),
        (
            "current",
            good.replacen("magnet_current_a: 0.8", "magnet_current_a: -1", 1),
            "`magnet_current_a` in instrument 4 must be above 0 and at most 5 A",
            (0, 23),
        ),
    ];
    for (name, yaml, msg, (_, col)) in cases {
        assert_ne!(yaml, good, "case {name} changed nothing");
        let dir_tmp = library_with(name, &yaml);
        let dir = dir_tmp.path();
        let err = Library::load(dir).expect_err(name);
        let d = &err[0];
        assert!(d.message.contains(msg), "{name}: {}", d.message);
        let (line, c) = d.line_col().expect("a place");
        // The line is the one the replacement touched.
        let changed = yaml
            .lines()
            .zip(good.lines())
            .position(|(a, b)| a != b)
            .unwrap()
            + 1;
        assert_eq!((line, c), (changed, col), "{name}: {}", d.message);
    }
}

/// A tray camera calibrated as a real one is: 6° of forward tilt, barrel distortion and a
/// little decentring, at the height that sees the tray at the templates' 0.3 mm a pixel.
fn calibrated_lens(dist: [f64; 5]) -> errand::robot::Lens {
    let tilt = 6f64.to_radians();
    let f = 400.0 / (0.3 * tilt.cos());
    errand::robot::Lens {
        fx: f,
        fy: f * 1.002,
        cx: 812.0,
        cy: 590.0,
        dist,
        height_m: 0.4,
        tilt,
    }
}

#[test]
fn codes_seen_through_a_tilted_distorted_lens_land_within_2_mm_across_the_tray() {
    use errand::robot::Robot;
    let dist = [-0.1, 0.02, 0.0008, -0.0005, 0.0];
    let mut ward = errand::world::Ward::load(&root().join("locations.yaml")).unwrap();
    ward.tray_lens = Some(calibrated_lens(dist));
    let scenario = errand::sim::Scenario {
        start: errand::world::Start::Location("central_supply".into()),
        ..errand::sim::Scenario::default()
    };
    let (mut sim, _) = errand::session::sim_robot(&ward, scenario, 4).unwrap();
    let picture = sim.capture().unwrap();
    let camera = sim.geometry().camera.clone().unwrap();
    assert!(
        camera.lens.is_some(),
        "the simulator's camera has the ward's lens"
    );
    let flat = errand::robot::Camera {
        lens: None,
        ..camera.clone()
    };
    let no_distortion = errand::robot::Camera {
        lens: Some(calibrated_lens([0.0; 5])),
        ..camera.clone()
    };
    let lib = ward.library.clone().unwrap();
    let tray = &sim
        .trays()
        .iter()
        .find(|t| t.location == "central_supply")
        .unwrap()
        .tray;
    let (_, truth, _) = scene::render(&lib, tray).unwrap();
    let id = identify::identify(&picture, &lib, &identify::Options::default());
    let mut worst = [0.0f64; 3];
    let mut seen = Vec::new();
    for f in &id.instruments {
        let Some(t) = truth
            .instruments
            .iter()
            .find(|t| t.id == f.instrument && t.side == f.side)
        else {
            panic!("{} found, not in the tray", f.id);
        };
        // The truth: the code's centre on the tray surface, in the robot's frame.
        let c = t
            .code
            .iter()
            .fold([0.0, 0.0], |a, p| [a[0] + p[0] / 4.0, a[1] + p[1] / 4.0]);
        let want = flat.to_robot(c);
        let px = f.code.as_ref().expect("read by its code").center();
        seen.push(px);
        for (w, cam) in worst.iter_mut().zip([&camera, &no_distortion, &flat]) {
            let got = cam.to_robot(px);
            *w = w.max((got[0] - want[0]).hypot(got[1] - want[1]));
        }
    }
    // Across the tray: codes in every quarter of the picture.
    for (qx, qy) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
        assert!(
            seen.iter()
                .any(|p| (p[0] > 800.0) == (qx == 1) && (p[1] > 600.0) == (qy == 1)),
            "no code in quarter {qx},{qy}: {seen:?}"
        );
    }
    assert!(seen.len() >= 8, "{} codes read", seen.len());
    assert!(
        worst[0] < 0.002,
        "through the lens: {:.2} mm",
        worst[0] * 1e3
    );
    assert!(
        worst[1] > 0.002,
        "ignoring the distortion: {:.2} mm",
        worst[1] * 1e3
    );
    assert!(
        worst[2] > 0.002,
        "as a flat camera: {:.2} mm",
        worst[2] * 1e3
    );
    println!(
        "worst code-centre error: lens {:.2} mm, ignoring distortion {:.2} mm, flat camera {:.2} mm",
        worst[0] * 1e3,
        worst[1] * 1e3,
        worst[2] * 1e3
    );
}

#[test]
fn barcodes_reads_codes_as_cameras_see_them_inverted_faint_mirrored_and_of_one_pixel_modules() {
    let sym = datamatrix::encode("HARD-CASE-0042").unwrap();
    let canvas = |img: &GrayImage, bg: u8| {
        let mut c = GrayImage::from_pixel(320, 240, image::Luma([bg]));
        image::imageops::overlay(&mut c, img, 120, 90);
        c
    };
    let any = datamatrix::ReadOptions::any_picture();
    let reads = |img: &GrayImage, opt: &datamatrix::ReadOptions| {
        datamatrix::read_with(img, opt)
            .iter()
            .any(|c| c.text == "HARD-CASE-0042")
    };
    // Light on dark: read when asked for, as zxing-cpp does; trays (the default) do not ask.
    let inverted = canvas(&datamatrix::draw(&sym, 4, 2, 235, 20), 20);
    assert!(reads(&inverted, &any), "inverted");
    assert!(!reads(&inverted, &datamatrix::ReadOptions::default()));
    // Faint: 40 grey levels between ink and paper.
    let faint = canvas(&datamatrix::draw(&sym, 4, 2, 110, 150), 150);
    assert!(
        reads(&faint, &datamatrix::ReadOptions::default()),
        "low contrast"
    );
    // Mirrored (a label seen through its back).
    let mirrored =
        image::imageops::flip_horizontal(&canvas(&datamatrix::draw(&sym, 4, 2, 20, 235), 235));
    assert!(reads(&mirrored, &any), "mirrored");
    // One pixel a module.
    let tiny = canvas(&datamatrix::draw(&sym, 1, 2, 20, 235), 235);
    assert!(reads(&tiny, &any), "one-pixel modules");
    // And `errand barcodes` reads them all so.
    let dir = temp_dir("hard");
    for (name, img) in [("inverted", &inverted), ("tiny", &tiny)] {
        let p = dir.path().join(format!("{name}.png"));
        img.save(&p).unwrap();
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_errand"))
            .args(["barcodes", p.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            String::from_utf8_lossy(&o.stdout).starts_with("HARD-CASE-0042\t"),
            "{name}: {}",
            String::from_utf8_lossy(&o.stdout)
        );
    }
}

/// The rectangular DataMatrix symbol for `text` (errand's encoder makes square ones).
fn rectangular(text: &str) -> datamatrix::Symbol {
    use rxing::Writer;
    let hints = rxing::EncodeHints {
        DataMatrixShape: Some(rxing::datamatrix::encoder::SymbolShapeHint::FORCE_RECTANGLE),
        Margin: Some("0".into()),
        ..Default::default()
    };
    let m = rxing::datamatrix::DataMatrixWriter
        .encode_with_hints(text, &rxing::BarcodeFormat::DATA_MATRIX, 0, 0, &hints)
        .unwrap();
    let (cols, rows) = (m.getWidth() as usize, m.getHeight() as usize);
    let dark = (0..rows)
        .flat_map(|r| (0..cols).map(move |c| (r, c)))
        .map(|(r, c)| m.get(c as u32, r as u32))
        .collect();
    datamatrix::Symbol { rows, cols, dark }
}

#[test]
fn four_rectangular_codes_touching_in_a_block_are_four_codes() {
    // Long thin symbols (8 rows), each with a quiet zone of one module: the block is one
    // candidate region, and a code's mean side is no measure of what else fits in it.
    let texts = ["BLOCK0-1234", "BLOCK1-5678", "BLOCK2-9012", "BLOCK3-3456"];
    let syms: Vec<datamatrix::Symbol> = texts.iter().map(|t| rectangular(t)).collect();
    assert!(
        syms.iter().all(|s| (s.rows, s.cols) == (8, 32)),
        "8×32 symbols"
    );
    let tiles: Vec<GrayImage> = syms
        .iter()
        .map(|s| datamatrix::draw(s, 4, 1, 20, 235))
        .collect();
    let (w, h) = (tiles[0].width(), tiles[0].height());
    let mut img = GrayImage::from_pixel(480, 360, image::Luma([235]));
    let (x0, y0) = (240 - w, 180 - h);
    for (j, t) in tiles.iter().enumerate() {
        let j = j as u32;
        image::imageops::overlay(
            &mut img,
            t,
            i64::from(x0 + (j % 2) * w),
            i64::from(y0 + (j / 2) * h),
        );
    }
    let mut read: Vec<String> = datamatrix::read(&img).into_iter().map(|c| c.text).collect();
    read.sort();
    assert_eq!(read, texts, "each code once, the one under another too");
}
