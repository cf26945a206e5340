//! Real photographs of surgical instruments (`../shared/data/instruments/surgical-tools`, the
//! Surgical Tools Dataset, Roboflow Universe, CC BY 4.0): what `errand templates add` makes of
//! them, and how well identify by shape names them.
//!
//! 1. Every photo of `train/` and `several/` is cut out ([`shape::segment`]): the cut-out's box
//!    against the labelled box (IoU), the share refused and why (`several/` holds two or more
//!    instruments a photo: each must be refused).
//! 2. A library of at most 5 photos a kind (the first 5 accepted, in a seeded shuffle) in the
//!    photos' own pixels; every other accepted photo of `train/` identified by shape among all
//!    18 kinds: top-1 accuracy, and at each confidence threshold the share named (known) and
//!    the share named wrongly; per kind, with the most frequent confusions.
//!
//! Run with `cargo bench --bench photos` (options `--per-kind N`, default 5; `--seed S`).

#[path = "support/quick.rs"]
mod quick;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use errand::rng::Rng;
use errand::vision::shape::{self, Model, Region, Search};

fn arg(name: &str, default: u64) -> u64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

struct Photo {
    path: PathBuf,
    class: usize,
    boxes: Vec<[f64; 4]>,
}

fn photos(dir: &Path) -> Vec<Photo> {
    let mut out = Vec::new();
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir.join("images"))
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (the shared data is expected at ../shared/data, see its README)",
                dir.display()
            )
        })
        .map(|e| e.expect("a directory entry").path())
        .collect();
    names.sort();
    for p in names {
        let label = dir.join("labels").join(format!(
            "{}.txt",
            p.file_stem().expect("a file name").to_string_lossy()
        ));
        let text = std::fs::read_to_string(&label).expect("its label file");
        let mut boxes = Vec::new();
        let mut class = usize::MAX;
        for line in text.lines() {
            let v: Vec<f64> = line
                .split_whitespace()
                .filter_map(|t| t.parse().ok())
                .collect();
            if v.len() == 5 {
                class = v[0] as usize;
                boxes.push([
                    v[1] - v[3] / 2.0,
                    v[2] - v[4] / 2.0,
                    v[1] + v[3] / 2.0,
                    v[2] + v[4] / 2.0,
                ]);
            }
        }
        out.push(Photo {
            path: p,
            class,
            boxes,
        });
    }
    out
}

fn iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let ix = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let iy = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let i = ix * iy;
    let u = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - i;
    if u > 0.0 { i / u } else { 0.0 }
}

fn names(root: &Path) -> Vec<String> {
    let text =
        std::fs::read_to_string(root.join("upstream-data.yaml")).expect("upstream-data.yaml");
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("names:"))
        .expect("a names: line");
    let inner = line
        .split_once('[')
        .and_then(|(_, r)| r.rsplit_once(']'))
        .map(|(l, _)| l)
        .unwrap_or("");
    inner
        .split(',')
        .map(|s| s.trim().trim_matches('\'').trim_matches('"').to_string())
        .collect()
}

fn main() {
    let root =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/instruments/surgical-tools");
    let per_kind = arg("--per-kind", 5) as usize;
    let seed = arg("--seed", 1);
    let names = names(&root);
    let t0 = Instant::now();

    // 1. Cut-outs.
    let mut cut: Vec<(Photo, Result<shape::Cutout, shape::Refusal>)> = Vec::new();
    for set in ["train", "several"] {
        let mut ps = photos(&root.join(set));
        if quick::quick() {
            ps.truncate(if set == "train" { 40 } else { 4 });
        }
        for p in ps {
            let img = image::open(&p.path).expect("a JPEG").to_rgb8();
            let r = shape::segment(&img);
            cut.push((p, r));
        }
    }
    let t_seg = t0.elapsed().as_secs_f64();
    let (mut ious, mut refused, mut several_accepted, mut several) =
        (Vec::new(), BTreeMap::new(), 0, 0);
    let mut n_train = 0;
    for (p, r) in &cut {
        let is_several = p.path.to_string_lossy().contains("/several/");
        if is_several {
            several += 1;
        } else {
            n_train += 1;
        }
        match r {
            Ok(c) => {
                if is_several {
                    several_accepted += 1;
                    continue;
                }
                let img = image::image_dimensions(&p.path).expect("its size");
                let (w, h) = (f64::from(img.0), f64::from(img.1));
                let b = [
                    c.bbox.0 as f64 / w,
                    c.bbox.1 as f64 / h,
                    c.bbox.2 as f64 / w,
                    c.bbox.3 as f64 / h,
                ];
                ious.push(iou(b, p.boxes[0]));
            }
            Err(e) if !is_several => {
                let key = match e {
                    shape::Refusal::Nothing => "nothing found",
                    shape::Refusal::Several(_) => "several objects",
                    shape::Refusal::CutOff(_) => "cut off at an edge",
                    shape::Refusal::Background(_) => "background",
                };
                *refused.entry(key).or_insert(0) += 1;
            }
            Err(_) => {}
        }
    }
    ious.sort_by(f64::total_cmp);
    let q = |f: f64| {
        ious.get(((ious.len() as f64 - 1.0) * f) as usize)
            .copied()
            .unwrap_or(0.0)
    };
    println!(
        "templates add on {} single-instrument photos ({:.1} s):",
        n_train, t_seg
    );
    println!(
        "  accepted {} ({:.1} %); box IoU against the label: median {:.3}, p10 {:.3}; ≥ 0.5: {:.1} %, ≥ 0.7: {:.1} %",
        ious.len(),
        100.0 * ious.len() as f64 / n_train.max(1) as f64,
        q(0.5),
        q(0.1),
        100.0 * ious.iter().filter(|&&v| v >= 0.5).count() as f64 / ious.len().max(1) as f64,
        100.0 * ious.iter().filter(|&&v| v >= 0.7).count() as f64 / ious.len().max(1) as f64
    );
    for (k, n) in &refused {
        println!(
            "  refused, {k}: {n} ({:.1} %)",
            100.0 * *n as f64 / n_train.max(1) as f64
        );
    }
    println!(
        "  photos with several instruments accepted (should be refused): {several_accepted} of {several}"
    );

    // 2. Library and identification.
    let mut by_class: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for (i, (p, r)) in cut.iter().enumerate() {
        if r.is_ok() && !p.path.to_string_lossy().contains("/several/") {
            by_class.entry(p.class).or_default().push(i);
        }
    }
    let mut rng = Rng::new(seed);
    let (mut lib, mut test): (Vec<usize>, Vec<usize>) = (Vec::new(), Vec::new());
    for v in by_class.values_mut() {
        for i in (1..v.len()).rev() {
            let j = rng.below(i + 1);
            v.swap(i, j);
        }
        lib.extend(v.iter().take(per_kind));
        test.extend(v.iter().skip(per_kind));
    }
    let models: Vec<Model> = lib
        .iter()
        .map(|&i| Model::of(&cut[i].1.as_ref().expect("accepted").template, None))
        .collect();
    let refs: Vec<&Model> = models.iter().collect();
    let search = Search {
        scale: 1.0,
        scale_tolerance: 0.15,
        mirror: true,
    };
    let t1 = Instant::now();
    // (truth, named, confidence)
    let mut res: Vec<(usize, usize, f64)> = Vec::new();
    for &i in &test {
        let c = cut[i].1.as_ref().expect("accepted");
        let (w, h) = (c.template.width() as usize, c.template.height() as usize);
        let (pw, ph) = (w + 2 * 60, h + 2 * 60);
        let mut grey = image::GrayImage::new(pw as u32, ph as u32);
        image::imageops::overlay(&mut grey, &c.template, 60, 60);
        let inside = shape::mask_of(&c.template, 60, 60, pw, ph);
        let region = Region {
            grey: &grey,
            inside: &inside,
            hidden: None,
        };
        let ranked = shape::rank(&region, &refs, &search);
        let Some(best) = ranked.first() else { continue };
        let class = cut[lib[best.model]].0.class;
        let other = ranked
            .iter()
            .find(|c| cut[lib[c.model]].0.class != class)
            .map(|c| c.fit.score.total)
            .unwrap_or(0.0);
        res.push((
            cut[i].0.class,
            class,
            shape::confidence(best.fit.score.total, other),
        ));
    }
    let t_id = t1.elapsed().as_secs_f64();
    let n = res.len().max(1) as f64;
    println!(
        "\nidentify by shape: library of {} photos ({} a kind), {} photos identified ({:.1} ms each)",
        lib.len(),
        per_kind,
        res.len(),
        1000.0 * t_id / n
    );
    println!(
        "  top-1: {:.1} %",
        100.0 * res.iter().filter(|r| r.0 == r.1).count() as f64 / n
    );
    println!("  | min confidence | known | wrong |");
    println!("  |---|---|---|");
    for th in [0.0, 0.2, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9] {
        let known = res.iter().filter(|r| r.2 >= th).count() as f64 / n;
        let wrong = res.iter().filter(|r| r.2 >= th && r.0 != r.1).count() as f64 / n;
        println!(
            "  | {th:.1} | {:.1} % | {:.1} % |",
            100.0 * known,
            100.0 * wrong
        );
    }
    println!("\n  per kind (top-1, no threshold), with its most frequent confusion:");
    for &c in by_class.keys() {
        let mine: Vec<&(usize, usize, f64)> = res.iter().filter(|r| r.0 == c).collect();
        let right = mine.iter().filter(|r| r.1 == c).count();
        let mut conf: BTreeMap<usize, usize> = BTreeMap::new();
        for r in mine.iter().filter(|r| r.1 != c) {
            *conf.entry(r.1).or_insert(0) += 1;
        }
        let worst = conf.iter().max_by_key(|(_, n)| **n);
        println!(
            "  | {} | {}/{} | {} |",
            names.get(c).map(String::as_str).unwrap_or("?"),
            right,
            mine.len(),
            worst
                .map(|(k, n)| format!(
                    "{} × {}",
                    n,
                    names.get(*k).map(String::as_str).unwrap_or("?")
                ))
                .unwrap_or_default()
        );
    }
}
