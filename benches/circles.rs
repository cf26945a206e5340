//! Hough circles on generated trays with known rings (`vision::rings`): recall, precision,
//! centre error and time, at 2048×1536 and 1024×768 with the radius range bounded; then tilted
//! rings as ellipses (`ellipses: true`, at most 12 pictures). The pictures
//! and their truth are written to `target/circles-bench/` for `benches/peers/circles_peers.py`
//! (OpenCV's HoughCircles on the same files).
//!
//! Run with `cargo bench --bench circles` (`--count N`, default 40 per size; `--seed S`;
//! `--repeat K`, default 5: a picture's time is the best of K runs).

#[path = "support/quick.rs"]
mod quick;

use std::path::Path;
use std::time::Instant;

use errand::vision::hough::{CircleOptions, detect_circles};
use errand::vision::rings::{RingScene, Score, render, score};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str, default: u64| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let count = arg("--count", quick::scale(40, 1));
    let seed = arg("--seed", 2026);
    // Each picture's time is the best of this many runs: this VM's neighbours come and go.
    let repeat = arg("--repeat", quick::scale(5, 1)).max(1);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/circles-bench");
    // The two sizes OpenCV is compared on (their pictures written for the peer), then tilted
    // rings found as ellipses (no peer: OpenCV has no Hough ellipse), as in the tests' last case.
    for (name, w, h, min_r, max_r, tilted) in [
        ("2048x1536", 2048, 1536, 14.0, 60.0, false),
        ("1024x768", 1024, 768, 8.0, 30.0, false),
        ("1024x768 tilted, --ellipses", 1024, 768, 10.0, 30.0, true),
    ] {
        let dir = root.join(name);
        if !tilted {
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
        }
        let opts = CircleOptions {
            min_r,
            max_r,
            ellipses: tilted,
            ..CircleOptions::default()
        };
        let count = if tilted { count.min(12) } else { count };
        let mut total = Score::default();
        let mut times = Vec::new();
        for i in 0..count {
            let scene = if tilted {
                RingScene {
                    width: w,
                    height: h,
                    seed: seed * 1000 + 500 + i,
                    rings: 10,
                    min_r,
                    max_r,
                    clutter: 20,
                    occluded: 0.0,
                    noise: 4.0,
                    blur: 1.0,
                    tilted: 1.0,
                }
            } else {
                RingScene {
                    width: w,
                    height: h,
                    seed: seed * 1000 + i,
                    rings: 10 + (i % 7) as usize,
                    min_r,
                    max_r,
                    clutter: 60,
                    occluded: 0.3,
                    noise: 6.0,
                    blur: 1.0,
                    tilted: 0.0,
                }
            };
            let (img, truth) = render(&scene);
            if !tilted {
                let stem = format!("{i:03}");
                img.save(dir.join(format!("{stem}.png"))).unwrap();
                std::fs::write(
                    dir.join(format!("{stem}.json")),
                    serde_json::to_string(&serde_json::json!({"scene": scene, "rings": truth}))
                        .unwrap(),
                )
                .unwrap();
            }
            let mut best = f64::INFINITY;
            let mut found = Vec::new();
            for _ in 0..repeat {
                let t0 = Instant::now();
                found = detect_circles(&img, &opts);
                best = best.min(t0.elapsed().as_secs_f64() * 1e3);
            }
            times.push(best);
            total.add(&score(&found, &truth, 1.5, 0.6));
        }
        times.sort_by(f64::total_cmp);
        let mut errs = total.centre_errors.clone();
        errs.sort_by(f64::total_cmp);
        println!(
            "errand {name} (r {min_r}–{max_r}, {count} pictures, {} rings): recall {:.1} % ({}/{}), precision {:.1} % ({}/{}), centre error median {:.2} px p95 {:.2} px, time (best of {repeat}) median {:.1} ms p90 {:.1} ms",
            total.rings,
            total.recall() * 100.0,
            total.found,
            total.rings,
            total.precision() * 100.0,
            total.correct,
            total.detections,
            errs.get(errs.len() / 2).copied().unwrap_or(f64::NAN),
            errs.get(errs.len() * 95 / 100).copied().unwrap_or(f64::NAN),
            times[times.len() / 2],
            times[times.len() * 9 / 10],
        );
    }
}
