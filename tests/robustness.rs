//! Nothing panics on any input: every mission we have, cut short at many places and with bytes
//! changed at random (a fixed seed, so a failure reproduces), goes through the loader and, when it
//! loads, through a bounded run. Each must end in a tree or in diagnostics, never in a panic.

mod support;

use std::path::Path;
use std::time::Duration;

use errand::bt::Executor;
use errand::rng::Rng;
use errand::script::ScriptEngine;

fn inputs() -> Vec<(String, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    for dir in ["missions", "tests/cases"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "yaml" || x == "rhai") {
                out.push((
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

fn try_one(name: &str, bytes: &[u8]) {
    let registry = support::registry();
    let specs = registry.specs();
    let text = String::from_utf8_lossy(bytes);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        if let Ok(tree) = errand::mission::load_text(name, &text, &specs) {
            let engine = ScriptEngine::default();
            if let Ok(mut ex) =
                Executor::new(&tree, &registry, &engine, support::TestWorld::default())
            {
                ex.run(Duration::from_secs(5));
            }
            let _ = errand::bt::export::btcpp(&tree, &specs);
            let _ = errand::bt::export::text(&tree);
        } else if let Err(diags) = errand::mission::load_text(name, &text, &specs) {
            for d in diags {
                let _ = format!("{:?}", miette::Report::new(d));
            }
        }
    }));
    assert!(result.is_ok(), "{name} panicked on:\n{text}");
}

#[test]
fn truncated_missions_never_panic() {
    for (name, bytes) in inputs() {
        let step = (bytes.len() / 40).max(1);
        for cut in (0..bytes.len()).step_by(step) {
            try_one(&name, &bytes[..cut]);
        }
    }
}

#[test]
fn mutated_missions_never_panic() {
    const NOISE: &[u8] = b" \t\n:-[]{}#$\"'|>&*!%@`0123456789.,=()+\\\xff\xc3";
    let mut rng = Rng::new(0x5eed_e77a_d000_0001);
    for (name, bytes) in inputs() {
        for _ in 0..40 {
            let mut b = bytes.clone();
            for _ in 0..1 + rng.below(4) {
                if b.is_empty() {
                    break;
                }
                let i = rng.below(b.len());
                match rng.below(3) {
                    0 => b[i] = NOISE[rng.below(NOISE.len())],
                    1 => {
                        b.remove(i);
                    }
                    _ => b.insert(i, NOISE[rng.below(NOISE.len())]),
                }
            }
            try_one(&name, &b);
        }
    }
}

fn mutate(rng: &mut Rng, bytes: &[u8]) -> Vec<u8> {
    const NOISE: &[u8] = b" \t\n:-[]{}#.,0123456789e\xff@";
    let mut b = bytes.to_vec();
    for _ in 0..1 + rng.below(4) {
        if b.is_empty() {
            break;
        }
        let i = rng.below(b.len());
        match rng.below(4) {
            0 => b[i] = NOISE[rng.below(NOISE.len())],
            1 => {
                b.remove(i);
            }
            2 => b.insert(i, NOISE[rng.below(NOISE.len())]),
            _ => b.truncate(i),
        }
    }
    b
}

#[test]
fn mutated_wards_maps_and_images_never_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let map_yaml = root.join("maps/ward.yaml");
    let locations = std::fs::read_to_string(root.join("locations.yaml"))
        .unwrap()
        .replace("maps/ward.yaml", map_yaml.to_str().unwrap());
    let map_text = std::fs::read_to_string(&map_yaml)
        .unwrap()
        .replace("ward.pgm", dir.join("ward.pgm").to_str().unwrap());
    let pgm = std::fs::read(root.join("maps/ward.pgm")).unwrap();
    let mut rng = Rng::new(0x0dd_ba11);
    for round in 0..150 {
        let lib = dir.join("locations.yaml");
        std::fs::write(&lib, mutate(&mut rng, locations.as_bytes())).unwrap();
        let m = dir.join("map.yaml");
        std::fs::write(&m, mutate(&mut rng, map_text.as_bytes())).unwrap();
        // The image: intact most of the time, its header or body damaged otherwise.
        let img = if round % 3 == 0 {
            mutate(&mut rng, &pgm[..64.min(pgm.len())])
        } else {
            pgm.clone()
        };
        std::fs::write(dir.join("ward.pgm"), img).unwrap();
        let r = std::panic::catch_unwind(|| {
            let _ = errand::world::Ward::load(&lib);
            let _ = errand::world::load_map(&m);
        });
        assert!(r.is_ok(), "round {round} panicked");
    }
    for scen in ["street/Berlin_0_256.map", "dao/arena.map"] {
        let p = support::shared_data(&format!("movingai/{scen}"));
        let text = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        for _ in 0..30 {
            let t = String::from_utf8_lossy(&mutate(&mut rng, &text)).into_owned();
            let r = std::panic::catch_unwind(|| {
                if let Ok(g) = errand::world::movingai::parse(&t) {
                    let p = g.passable(0.0);
                    let mut planner = errand::plan::Planner::new();
                    let _ = planner.plan(
                        &p,
                        (1, 1),
                        (g.width.saturating_sub(2), g.height.saturating_sub(2)),
                        errand::plan::Algorithm::Jps,
                    );
                }
                let _ = errand::world::movingai::parse_scenarios(&t);
            });
            assert!(r.is_ok(), "{scen} mutated panicked");
        }
    }
    // An image that claims to be enormous is refused, not allocated.
    std::fs::write(dir.join("ward.pgm"), b"P5\n200000 200000\n255\n\x00\x00").unwrap();
    std::fs::write(dir.join("map.yaml"), map_text.as_bytes()).unwrap();
    assert!(errand::world::load_map(&dir.join("map.yaml")).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn mutated_scenarios_never_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = Rng::new(0x5ca1_ab1e);
    for e in std::fs::read_dir(root.join("scenarios")).unwrap() {
        let text = std::fs::read(e.unwrap().path()).unwrap();
        for round in 0..40 {
            let p = dir.join("s.yaml");
            std::fs::write(&p, mutate(&mut rng, &text)).unwrap();
            let r = std::panic::catch_unwind(|| {
                let _ = errand::sim::Scenario::load(&p);
            });
            assert!(r.is_ok(), "round {round} panicked");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn mutated_template_libraries_scenes_and_trays_never_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    for e in std::fs::read_dir(root.join("templates")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    let yaml = std::fs::read(root.join("templates/library.yaml")).unwrap();
    let png = std::fs::read(root.join("templates/forceps-adson.front.png")).unwrap();
    let mut rng = Rng::new(0x7e57_ab1e);
    for round in 0..60 {
        std::fs::write(dir.join("library.yaml"), mutate(&mut rng, &yaml)).unwrap();
        // Damage one template now and then.
        let img = if round % 4 == 0 {
            mutate(&mut rng, &png[..png.len().min(200)])
        } else {
            png.clone()
        };
        std::fs::write(dir.join("forceps-adson.front.png"), img).unwrap();
        let r = std::panic::catch_unwind(|| {
            let _ = errand::vision::library::Library::load(&dir);
        });
        assert!(r.is_ok(), "library round {round} panicked");
    }
    // Damaged pictures through the whole pipeline.
    let lib = errand::vision::library::Library::load(&root.join("templates")).unwrap();
    let scene = errand::vision::scene::generate_one(&lib, 11, 0, (640, 480)).unwrap();
    let mut bytes = Vec::new();
    scene
        .image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    for round in 0..20 {
        let cut = rng.below(bytes.len());
        let damaged = if round % 2 == 0 {
            bytes[..cut].to_vec()
        } else {
            mutate(&mut rng, &bytes)
        };
        let r = std::panic::catch_unwind(|| {
            if let Ok(img) = image::load_from_memory(&damaged) {
                let img = img.to_luma8();
                let id = errand::vision::identify::identify(&img, &lib, &Default::default());
                let _ = errand::vision::overlay::draw(&img, &id);
            }
        });
        assert!(r.is_ok(), "picture round {round} panicked");
    }
    // Scenario trays against the demo ward.
    let ward = errand::world::Ward::load(&root.join("locations.yaml")).unwrap();
    let text = std::fs::read(root.join("scenarios/buried_scissors.yaml")).unwrap();
    for round in 0..40 {
        let p = dir.join("s.yaml");
        std::fs::write(&p, mutate(&mut rng, &text)).unwrap();
        let r = std::panic::catch_unwind(|| {
            if let Ok(s) = errand::sim::Scenario::load(&p) {
                let _ = errand::sim::trays_for(&ward, &s, 1);
            }
        });
        assert!(r.is_ok(), "tray round {round} panicked");
    }
    std::fs::remove_dir_all(&dir).ok();
}
