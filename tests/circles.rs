//! Hough circles on generated pictures with known rings, as data (`tests/circles/cases.yaml`).

use errand::vision::hough::{CircleOptions, detect_circles};
use errand::vision::rings::{RingScene, Score, render, score};

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    width: u32,
    height: u32,
    seeds: Vec<u64>,
    rings: usize,
    min_r: f64,
    max_r: f64,
    clutter: usize,
    occluded: f64,
    noise: f64,
    blur: f64,
    min_recall: f64,
    min_precision: f64,
    #[serde(default)]
    tilted: f64,
    #[serde(default)]
    ellipses: bool,
}

#[test]
fn circles_are_found_where_they_are() {
    let text = std::fs::read_to_string("tests/circles/cases.yaml").unwrap();
    let cases: Vec<Case> = serde_saphyr::from_str(&text).unwrap();
    assert!(cases.len() >= 5);
    for c in &cases {
        let mut total = Score::default();
        for &seed in &c.seeds {
            let (img, truth) = render(&RingScene {
                width: c.width,
                height: c.height,
                seed,
                rings: c.rings,
                min_r: c.min_r,
                max_r: c.max_r,
                clutter: c.clutter,
                occluded: c.occluded,
                noise: c.noise,
                blur: c.blur,
                tilted: c.tilted,
            });
            let opts = CircleOptions {
                min_r: c.min_r,
                max_r: c.max_r,
                ellipses: c.ellipses,
                ..CircleOptions::default()
            };
            let found = detect_circles(&img, &opts);
            total.add(&score(&found, &truth, 1.5, 0.6));
        }
        assert!(
            total.recall() >= c.min_recall && total.precision() >= c.min_precision,
            "{}: recall {:.3} ({}/{}), precision {:.3} ({}/{})",
            c.name,
            total.recall(),
            total.found,
            total.rings,
            total.precision(),
            total.correct,
            total.detections
        );
        assert!(total.centre_errors.iter().all(|&e| e <= 1.5));
    }
}

#[test]
fn ring_scenes_are_deterministic_and_occlusion_is_measured() {
    let s = RingScene {
        width: 400,
        height: 300,
        seed: 5,
        rings: 6,
        min_r: 10.0,
        max_r: 30.0,
        clutter: 10,
        occluded: 1.0,
        noise: 3.0,
        blur: 1.0,
        tilted: 0.0,
    };
    let (a, ta) = render(&s);
    let (b, tb) = render(&s);
    assert_eq!(a, b);
    assert_eq!(ta, tb);
    assert!(!ta.is_empty());
    // Every ring has a shaft across its rim: part of its edge is hidden, never all of it.
    assert!(
        ta.iter().all(|t| t.visible < 1.0 && t.visible > 0.3),
        "{ta:?}"
    );
}

#[test]
fn errand_circles_on_the_command_line() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let (img, truth) = render(&RingScene {
        width: 640,
        height: 480,
        seed: 21,
        rings: 8,
        min_r: 10.0,
        max_r: 30.0,
        clutter: 20,
        occluded: 0.0,
        noise: 3.0,
        blur: 1.0,
        tilted: 0.0,
    });
    let png = dir.join("rings.png");
    img.save(&png).unwrap();
    let bin = env!("CARGO_BIN_EXE_errand");
    let overlay = dir.join("overlay.png");
    let o = std::process::Command::new(bin)
        .args([
            "circles",
            png.to_str().unwrap(),
            "--min-r",
            "10",
            "--max-r",
            "30",
            "--json",
            "--overlay",
        ])
        .arg(&overlay)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let found = doc["circles"].as_array().unwrap();
    assert_eq!(found.len(), truth.len(), "{doc}");
    for t in &truth {
        assert!(found.iter().any(|c| {
            (c["x"].as_f64().unwrap() - t.x).hypot(c["y"].as_f64().unwrap() - t.y) < 1.5
        }));
    }
    assert_eq!(image::open(&overlay).unwrap().width(), 640);
    // Mistakes: a radius range upside down is a usage error; a picture that is not one, a
    // diagnostic.
    let o = std::process::Command::new(bin)
        .args([
            "circles",
            png.to_str().unwrap(),
            "--min-r",
            "30",
            "--max-r",
            "10",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let bad = dir.join("bad.png");
    std::fs::write(&bad, b"not a png").unwrap();
    let o = std::process::Command::new(bin)
        .args(["circles", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
}
