//! Each range a file format's JSON Schema publishes is the range its loader enforces: for every
//! number the schema bounds, a shipped-like file with the value at the edge (inside) loads
//! without a word about that key, and the same file with the value just past the edge is
//! refused by the loader with a problem that names the key. The schemas come from the same
//! declarations as the loaders' checks (`yaml::format`), so a range changed in one place only
//! fails here.

mod support;

use std::path::Path;

use serde_json::{Value as Json, json};
use support::root;

/// A file of one format: its schema, a valid document, where in it each bounded key lies, the
/// files beside it, and its loader (the problems' messages, empty when it loads).
struct Format {
    schema: &'static str,
    base: Json,
    setup: fn(&Path),
    load: fn(&Path) -> Vec<String>,
    file: &'static str,
}

fn messages(r: Result<(), Vec<errand::diag::Diagnostic>>) -> Vec<String> {
    r.err()
        .unwrap_or_default()
        .into_iter()
        .map(|d| d.message)
        .collect()
}

fn copy_ward_map(dir: &Path) {
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    for f in ["ward.yaml", "ward.pgm"] {
        std::fs::copy(root().join("maps").join(f), dir.join("maps").join(f)).unwrap();
    }
    // A 1600×1200 calibration, as ROS's camera_calibration writes it.
    std::fs::write(
        dir.join("tray_camera.yaml"),
        "image_width: 1600\nimage_height: 1200\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [1333, 0, 800, 0, 1333, 600, 0, 0, 1]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0, 0, 0, 0, 0]\n",
    )
    .unwrap();
}

fn formats() -> Vec<Format> {
    vec![
        Format {
            schema: "library",
            base: {
                let mut lib = serde_saphyr::from_str::<Json>(
                    &std::fs::read_to_string(root().join("templates/library.yaml")).unwrap(),
                )
                .unwrap();
                // (The demo library states no scale; a library made from photographs does.)
                lib["mm_per_px"] = json!(0.3);
                lib
            },
            setup: |dir| {
                for e in std::fs::read_dir(root().join("templates")).unwrap() {
                    let e = e.unwrap();
                    if e.file_name() != "library.yaml" {
                        std::fs::copy(e.path(), dir.join(e.file_name())).unwrap();
                    }
                }
            },
            load: |p| messages(errand::vision::library::Library::load(p).map(|_| ())),
            file: "library.yaml",
        },
        Format {
            schema: "scenario",
            base: json!({
                "scenario": "edges",
                "noise": {"encoder": 0.001, "slip": 0.002, "heading_drift": 0.0002, "sonar_m": 0.01},
                "obstacles": [{"name": "cart", "circle": [8.0, 6.5, 0.35], "from_s": 1, "until_s": 20,
                               "move_to": [9.0, 6.5], "speed": 0.5}],
                "faults": {"slip": 0.1, "stick": 0.1, "stick_abrupt": 0.1, "neighbour": 0.1,
                           "smudge": 0.1, "sonar_dropout": 0.1, "sonar_ghost": 0.1},
                "lighting_gain": 1.0,
                "arm_offset": [0.01, 0.01],
            }),
            setup: |_| {},
            load: |p| messages(errand::sim::Scenario::load(p).map(|_| ())),
            file: "scenario.yaml",
        },
        Format {
            schema: "locations",
            base: json!({
                "map": "maps/ward.yaml",
                "robot": {"radius_m": 0.25, "dock": "dock",
                          "tray_camera": {"calibration": "tray_camera.yaml", "height_m": 0.4, "tilt_deg": 0}},
                "locations": {"dock": {"pose": [1.75, 2.75, 1.5], "kind": "dock"}},
            }),
            setup: copy_ward_map,
            load: |p| messages(errand::world::Ward::load(p).map(|_| ())),
            file: "locations.yaml",
        },
        Format {
            schema: "faults",
            base: json!({
                "faults": "edges",
                "slip": [0, 0.25], "stick": [0, 0.05], "neighbour": [0, 0.1], "smudge": [0, 0.1],
                "lighting_gain": [0.7, 1.3],
                "sonar_dropout": [0, 0.05], "sonar_ghost": [0, 0.01], "wheel_slip": [0.001, 0.01],
                "heading_drift": [0.0001, 0.001], "arm_offset_m": [0, 0.008],
                "blocked_corridor": {"chance": 0.2, "from_s": [0, 300], "for_s": [30, 240]},
                "person_crossing": {"chance": 0.5, "from_s": [0, 200], "speed": [0.4, 1.4]},
            }),
            setup: |_| {},
            load: |p| messages(errand::study::Profile::load(p).map(|_| ())),
            file: "faults.yaml",
        },
    ]
}

/// A schema's (least, most): each with whether it is allowed itself.
type Edges = (Option<(f64, bool)>, Option<(f64, bool)>);

/// The bounds the schema gives a property: on the property itself or on each of its items (a
/// list of numbers, `[low, high]`).
fn schema_bounds(p: &Json) -> Edges {
    let one = |p: &Json| {
        let edge = |inclusive: &str, exclusive: &str| {
            let at = |k: &str| p.get(k).and_then(Json::as_f64);
            at(inclusive)
                .map(|x| (x, true))
                .or_else(|| at(exclusive).map(|x| (x, false)))
        };
        (
            edge("minimum", "exclusiveMinimum"),
            edge("maximum", "exclusiveMaximum"),
        )
    };
    let direct = one(p);
    if direct != (None, None) {
        return direct;
    }
    if let Some(items) = p.get("items") {
        return one(items);
    }
    for alt in p
        .get("anyOf")
        .and_then(Json::as_array)
        .into_iter()
        .flatten()
    {
        let b = schema_bounds(alt);
        if b != (None, None) {
            return b;
        }
    }
    (None, None)
}

/// Every bounded property of a schema: (`$defs` name or "", key, bounds).
type Bounded = Vec<(String, String, Edges)>;

fn bounded(schema: &Json) -> Bounded {
    let mut out = Vec::new();
    let mut sections = vec![(String::new(), schema)];
    for (name, def) in schema["$defs"].as_object().into_iter().flatten() {
        sections.push((name.clone(), def));
    }
    for (name, s) in sections {
        for (key, p) in s["properties"].as_object().into_iter().flatten() {
            let b = schema_bounds(p);
            if b != (None, None) {
                out.push((name.clone(), key.clone(), b));
            }
        }
    }
    out
}

/// Where in `doc` the key `key` of a `def` mapping is: at the top for "", else under a key
/// named after the section (`noise`, `tray_camera`; `obstacles` and `instruments` for one of
/// their items).
fn place(doc: &Json, def: &str, key: &str) -> Option<String> {
    fn walk(v: &Json, at: String, out: &mut Vec<String>) {
        match v {
            Json::Object(m) => {
                for (k, x) in m {
                    out.push(format!("{at}/{k}"));
                    walk(x, format!("{at}/{k}"), out);
                }
            }
            Json::Array(items) => {
                for (i, x) in items.iter().enumerate() {
                    walk(x, format!("{at}/{i}"), out);
                }
            }
            _ => {}
        }
    }
    let mut all = Vec::new();
    walk(doc, String::new(), &mut all);
    all.into_iter().find(|p| {
        let Some(parent) = p.strip_suffix(&format!("/{key}")) else {
            return false;
        };
        let named: Vec<&str> = parent
            .split('/')
            .filter(|s| !s.is_empty() && s.parse::<usize>().is_err())
            .collect();
        match named.last() {
            None => def.is_empty(),
            Some(last) => *last == def || *last == format!("{def}s"),
        }
    })
}

/// `base` with the number(s) at `pointer` set to `x` (each of a list's).
fn with_value(base: &Json, pointer: &str, x: f64) -> Json {
    let mut doc = base.clone();
    let v = doc
        .pointer_mut(pointer)
        .expect("the place is in the base document");
    *v = match v {
        Json::Array(items) => Json::Array(items.iter().map(|_| json!(x)).collect()),
        _ => json!(x),
    };
    doc
}

#[test]
fn every_range_a_schema_publishes_is_the_one_its_loader_enforces() {
    let mut failures = Vec::new();
    let mut tried = 0;
    for f in formats() {
        let text =
            std::fs::read_to_string(root().join(format!("schemas/{}.schema.json", f.schema)))
                .expect("the checked-in schema");
        let schema: Json = serde_json::from_str(&text).unwrap();
        let dir = tempfile::Builder::new()
            .prefix("errand-formats-")
            .tempdir()
            .unwrap();
        (f.setup)(dir.path());
        let path = dir.path().join(f.file);
        let load = |doc: &Json| {
            std::fs::write(&path, serde_json::to_string_pretty(doc).unwrap()).unwrap();
            (f.load)(&path)
        };
        let base = load(&f.base);
        assert!(
            base.is_empty(),
            "{}: the base document is refused: {base:?}",
            f.schema
        );
        for (def, key, (min, max)) in bounded(&schema) {
            let Some(pointer) = place(&f.base, &def, &key) else {
                failures.push(format!(
                    "{}: `{key}` in `{def}` is bounded in the schema but not tried here: add its place",
                    f.schema
                ));
                continue;
            };
            let names = |ms: &[String]| ms.iter().any(|m| m.contains(&format!("`{key}`")));
            for (edge, is_min) in [(min, true), (max, false)] {
                let Some((x, inclusive)) = edge else { continue };
                let tiny = x.abs().max(1.0) * 1e-6;
                let (inside, past) = match (is_min, inclusive) {
                    (true, true) => (x, x - tiny),
                    (true, false) => (x + tiny, x),
                    (false, true) => (x, x + tiny),
                    (false, false) => (x - tiny, x),
                };
                tried += 1;
                let ok = load(&with_value(&f.base, &pointer, inside));
                if names(&ok) {
                    failures.push(format!(
                        "{}: `{key}` = {inside} is inside the schema's range but refused: {ok:?}",
                        f.schema
                    ));
                }
                let bad = load(&with_value(&f.base, &pointer, past));
                if !names(&bad) {
                    failures.push(format!(
                        "{}: `{key}` = {past} is outside the schema's range but the loader says {bad:?}",
                        f.schema
                    ));
                }
            }
        }
    }
    assert!(tried > 30, "only {tried} edges tried");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
