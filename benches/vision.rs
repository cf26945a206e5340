//! The vision pipeline on 200 generated scenes (1600×1200, 8–14 instruments, seed 2026):
//! barcode recall, pose error, pairwise occlusion accuracy, top-pick correctness, time per
//! image; DataMatrix reading alone (recall and time) for the side-by-side with zxing-cpp; and
//! zxing's blackbox sets at four rotations.
//!
//! Run with `cargo bench --bench vision`; the scenes stay in `target/vision-bench/scenes`, where
//! `benches/peers/dm_peers.py` reads the same images with zxing-cpp:
//!     python3 -m venv /tmp/peers && /tmp/peers/bin/pip install zxing-cpp pillow
//!     /tmp/peers/bin/python benches/peers/dm_peers.py target/vision-bench/scenes
//! Options: `--count N` (default 200), `--seed S` (default 2026).

#[path = "support/quick.rs"]
mod quick;

use std::path::Path;
use std::time::Instant;

use errand::vision::{datamatrix, eval, identify, library::Library, scene};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { 0.0 } else { v[v.len() / 2] }
}

fn arg(name: &str, default: u64) -> u64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let count = arg("--count", quick::scale(200, 2)) as usize;
    let seed = arg("--seed", 2026);
    let lib = Library::load(&root.join("templates")).expect("the shipped library");
    let dir = root.join(quick::scale(
        "target/vision-bench/scenes",
        "target/vision-bench-quick/scenes",
    ));
    std::fs::create_dir_all(&dir).unwrap();
    // The scenes, made once per (count, seed).
    let stamp = dir.join("STAMP");
    let want = format!("{count} {seed} v{}", scene::GENERATOR);
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(want.as_str()) {
        for e in std::fs::read_dir(&dir).unwrap() {
            let _ = std::fs::remove_file(e.unwrap().path());
        }
        let t0 = Instant::now();
        for i in 0..count {
            let s = scene::generate_one(&lib, seed, i, scene::DEFAULT_SIZE).unwrap();
            let png = format!("scene_{i:04}.png");
            s.image.save(dir.join(&png)).unwrap();
            let doc = serde_json::json!({ "image": png, "truth": s.truth, "tray": s.tray });
            std::fs::write(dir.join(format!("scene_{i:04}.json")), doc.to_string()).unwrap();
        }
        std::fs::write(&stamp, &want).unwrap();
        eprintln!(
            "generated {count} scenes in {:.1} s",
            t0.elapsed().as_secs_f64()
        );
    }
    let cases = eval::cases(&dir).unwrap();
    let opt = identify::Options::default();
    let r = eval::evaluate(&lib, &cases, &opt).unwrap();
    println!(
        "identify over {} scenes (seed {seed}, {}×{}):",
        r.scenes,
        scene::DEFAULT_SIZE.0,
        scene::DEFAULT_SIZE.1
    );
    print!("{}", r.table());
    if !r.wrong_picks.is_empty() {
        println!("wrong picks: {}", r.wrong_picks.join(", "));
    }

    // DataMatrix reading alone, the same images, for the side-by-side with zxing-cpp.
    let mut times = Vec::new();
    let (mut visible, mut read_visible, mut all_read) = (0, 0, 0);
    for case in &cases {
        let img = image::open(&case.image).unwrap().to_luma8();
        let t0 = Instant::now();
        let codes = datamatrix::read(&img);
        times.push(t0.elapsed().as_secs_f64() * 1000.0);
        all_read += codes.len();
        for ti in &case.truth.instruments {
            if !ti.code_visible {
                continue;
            }
            visible += 1;
            let c = [
                ti.code.iter().map(|p| p[0]).sum::<f64>() / 4.0,
                ti.code.iter().map(|p| p[1]).sum::<f64>() / 4.0,
            ];
            if codes.iter().any(|k| {
                let kc = k.center();
                (kc[0] - c[0]).hypot(kc[1] - c[1]) < 20.0
            }) {
                read_visible += 1;
            }
        }
    }
    println!(
        "\nDataMatrix reading alone (errand, rxing + candidate regions): recall {:.2}% ({read_visible} of {visible} visible codes), {all_read} codes in all, median {:.1} ms per image",
        100.0 * read_visible as f64 / visible.max(1) as f64,
        median(times)
    );

    // The same scenes as the robot link would carry them as JPEG (`robot-sim --picture
    // jpeg:Q`): what each quality costs identify, and what it saves on a 115,200 baud line.
    println!("\nthe same scenes sent as JPEG (decoded, then identified):");
    println!(
        "  {:<8} {:>10} {:>14} {:>9} {:>10} {:>9} {:>9}",
        "picture", "bytes", "at 115200 Bd", "recall", "occlusion", "top pick", "pose p90"
    );
    let line_time = |bytes: usize| {
        // Base64 (4 characters per 3 bytes) in DATA lines of CHUNK_BYTES bytes, each with its
        // `seq DATA i ` prefix and `*HH\n`; 10 bits a character on the wire.
        let chunks = bytes.div_ceil(errand::robot::wire::CHUNK_BYTES);
        let chars = bytes.div_ceil(3) * 4 + chunks * 16;
        chars as f64 * 10.0 / 115_200.0
    };
    for q in [
        None,
        Some(95u8),
        Some(90),
        Some(85),
        Some(75),
        Some(70),
        Some(50),
        Some(30),
    ] {
        let sizes = std::cell::RefCell::new(Vec::new());
        let load = |case: &eval::Case| -> Result<image::GrayImage, String> {
            let img = image::open(&case.image)
                .map_err(|e| e.to_string())?
                .to_luma8();
            let (_, bytes) =
                errand::sim::serve::encode_picture(&img, q).map_err(|e| e.to_string())?;
            sizes.borrow_mut().push(bytes.len() as f64);
            Ok(image::load_from_memory(&bytes)
                .map_err(|e| e.to_string())?
                .to_luma8())
        };
        let r = eval::evaluate_with(&lib, &cases, &opt, &load).unwrap();
        let bytes = median(sizes.into_inner());
        println!(
            "  {:<8} {:>10.0} {:>12.1} s {:>8.2}% {:>9.2}% {:>8.2}% {:>6.2} px",
            q.map_or("PNG".to_string(), |q| format!("JPEG {q}")),
            bytes,
            line_time(bytes as usize),
            100.0 * r.barcode_recall,
            100.0 * r.occlusion_accuracy,
            100.0 * r.top_pick_correctness,
            r.pose_error_px_p90
        );
    }

    // zxing's blackbox sets, four rotations.
    println!("\nzxing blackbox sets (images read with the expected text, at 0°/90°/180°/270°):");
    for set in ["datamatrix-1", "datamatrix-2", "datamatrix-3"] {
        let d = root.join("../shared/data/datamatrix/zxing-java").join(set);
        let Ok(entries) = std::fs::read_dir(&d) else {
            println!("  {set}: not found at {}", d.display());
            continue;
        };
        let mut imgs: Vec<_> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .is_some_and(|x| x == "png" || x == "jpg" || x == "gif")
                    && p.with_extension("txt").exists()
            })
            .collect();
        imgs.sort();
        let mut ok = [0; 4];
        let t0 = Instant::now();
        for p in &imgs {
            let text = std::fs::read_to_string(p.with_extension("txt")).unwrap();
            let Ok(img) = image::open(p) else { continue };
            let mut img = img.to_luma8();
            for n in ok.iter_mut() {
                if datamatrix::read(&img).iter().any(|c| c.text == text) {
                    *n += 1;
                }
                img = image::imageops::rotate90(&img);
            }
        }
        println!(
            "  {set}: {:?} of {} ({:.1} ms per image and rotation)",
            ok,
            imgs.len(),
            t0.elapsed().as_secs_f64() * 1000.0 / (4 * imgs.len().max(1)) as f64
        );
    }
}
