//! The command line end to end: exit codes, output shapes, and what a technician sees.

mod support;
use support::errand;

use std::path::Path;
use std::process::{Command, Output};

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The shipped missions, errand's library (`missions/lib/`) included.
fn shipped_missions() -> Vec<String> {
    let mut v = Vec::new();
    for dir in ["missions", "missions/lib"] {
        for e in std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir)).unwrap() {
            let e = e.unwrap();
            if e.path().is_file() {
                v.push(format!("{dir}/{}", e.file_name().to_string_lossy()));
            }
        }
    }
    v.sort();
    v
}

#[test]
fn every_shipped_mission_checks() {
    let missions = shipped_missions();
    assert!(missions.len() >= 4);
    let mut args = vec!["check"];
    args.extend(missions.iter().map(String::as_str));
    let o = errand(&args);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("0 with problems"));
}

#[test]
fn a_broken_mission_exits_1_with_the_place_and_a_help_line() {
    let o = errand(&["check", "tests/cases/unknown_node.yaml"]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("tests/cases/unknown_node.yaml:4:7"), "{err}");
    assert!(err.contains("unknown node `navgate`"), "{err}");
    assert!(err.contains("did you mean `navigate`?"), "{err}");
}

#[test]
fn every_problem_in_a_file_is_reported_and_good_files_still_pass() {
    let o = errand(&[
        "check",
        "--brief",
        "tests/cases/misspelled_argument.yaml",
        "missions/fetch.yaml",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("misspelled_argument.yaml:4:19: `navigate` has no argument `too`"),
        "{err}"
    );
    assert!(
        err.contains("misspelled_argument.yaml:4:7: `navigate` needs the argument `to`"),
        "{err}"
    );
    assert!(stdout(&o).contains("ok  missions/fetch.yaml"));
}

#[test]
fn a_missing_file_is_a_diagnostic_not_a_crash() {
    let o = errand(&["check", "missions/nope.yaml"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("cannot read the mission missions/nope.yaml"));
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(errand(&["frobnicate"]).status.code(), Some(2));
    assert_eq!(errand(&["check"]).status.code(), Some(2));
    assert_eq!(
        errand(&["tree", "missions/fetch.yaml", "--format", "png"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(
        errand(&["run", "missions/fetch.yaml", "--param", "noequals"])
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn tree_prints_text_dot_and_btcpp() {
    let text = stdout(&errand(&["tree", "missions/fetch.yaml"]));
    assert!(
        text.contains("├── subtree take (errand:take)") && text.contains("└── retry times=30"),
        "{text}"
    );
    let dot = stdout(&errand(&["tree", "missions/fetch.yaml", "--format", "dot"]));
    assert!(dot.starts_with("digraph mission {") && dot.trim_end().ends_with('}'));
    assert_eq!(dot.matches(" -> ").count(), 16, "{dot}");
}

#[test]
fn btcpp_export_is_behaviortree_cpp_4_xml_with_a_nodes_model() {
    for m in shipped_missions() {
        let o = errand(&["tree", &m, "--format", "btcpp"]);
        assert!(o.status.success(), "{m}");
        let xml = stdout(&o);
        let doc = roxmltree::Document::parse(&xml).unwrap_or_else(|e| panic!("{m}: {e}\n{xml}"));
        let root = doc.root_element();
        assert_eq!(root.tag_name().name(), "root");
        assert_eq!(root.attribute("BTCPP_format"), Some("4"));
        let trees: Vec<_> = root
            .children()
            .filter(|n| n.has_tag_name("BehaviorTree"))
            .collect();
        assert_eq!(trees.len(), 1, "{m}");
        let model = root
            .children()
            .find(|n| n.has_tag_name("TreeNodesModel"))
            .expect("a model");
        let declared: Vec<&str> = model.children().filter_map(|n| n.attribute("ID")).collect();
        // Every element that is not a BT.CPP built-in is declared in the model.
        const BUILTIN: &[&str] = &[
            "Sequence",
            "Fallback",
            "ReactiveSequence",
            "ReactiveFallback",
            "Parallel",
            "RetryUntilSuccessful",
            "Repeat",
            "KeepRunningUntilFailure",
            "Timeout",
            "Inverter",
            "ForceSuccess",
            "ForceFailure",
            "Delay",
            "ScriptCondition",
            "Script",
            "Sleep",
        ];
        for n in trees[0].descendants().skip(1).filter(|n| n.is_element()) {
            let tag = n.tag_name().name();
            assert!(
                BUILTIN.contains(&tag) || declared.contains(&tag),
                "{m}: <{tag}> is not declared"
            );
        }
    }
    let xml = stdout(&errand(&[
        "tree",
        "missions/fetch.yaml",
        "--format",
        "btcpp",
    ]));
    assert!(xml.contains(r#"<navigate to="{from}"/>"#), "{xml}");
    assert!(
        xml.contains(r#"<input_port name="to" type="std::string">"#),
        "{xml}"
    );
}

#[test]
fn run_writes_the_same_trace_every_time() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let mission = dir.join("count.yaml");
    std::fs::write(
        &mission,
        "mission: count\nparams: { rounds: 3 }\nblackboard: { n: 0 }\ntree:\n  sequence:\n    - repeat:\n        times: $rounds\n        do:\n          sequence:\n            - script: \"n += 1; print(`n=${n}`)\"\n            - wait: 250ms\n    - log: \"counted {n}\"\n",
    )
    .unwrap();
    let trace = |name: &str| {
        let t = dir.join(name);
        let o = errand(&[
            "run",
            mission.to_str().unwrap(),
            "--trace",
            t.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("counted 3"));
        std::fs::read_to_string(t).unwrap()
    };
    let a = trace("a.jsonl");
    assert_eq!(a, trace("b.jsonl"));
    let events = errand::trace::read(&a).unwrap();
    assert!(
        events
            .iter()
            .any(|e| e.event == "print" && e.text.as_deref() == Some("n=2"))
    );
    // Every event but the run's first and last (the tree, how it ended) names its node.
    assert!(
        events
            .iter()
            .all(|e| !e.path.is_empty() || e.event == "start" || e.event == "end")
    );
    assert_eq!(events.first().map(|e| e.event.as_str()), Some("start"));
    assert_eq!(events.last().map(|e| e.event.as_str()), Some("end"));
    // --json: one document on stdout and nothing else; parameters override defaults.
    let o = errand(&[
        "run",
        mission.to_str().unwrap(),
        "--json",
        "--param",
        "rounds=5",
    ]);
    let doc: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(doc["status"], "success");
    assert!(doc["sim_time_s"].as_f64().unwrap() >= 1.25);
    assert!(stderr(&o).contains("counted 5"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_failed_run_exits_1_and_names_the_node_and_the_reason() {
    let o = errand(&["run", "tests/cases/rhai_runtime_error.yaml", "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(doc["status"], "failure");
    assert_eq!(doc["failed_node"], "sequence/script[1]");
    assert!(doc["reason"].as_str().unwrap().contains("Division by zero"));
    let o = errand(&["run", "tests/cases/rhai_runtime_error.yaml"]);
    assert!(
        stdout(&o).contains("rhai_runtime_error.yaml:6:27"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn bad_params_are_diagnostics() {
    let o = errand(&["run", "missions/patrol.yaml", "--param", "pase=5s"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("did you mean `pause`?"),
        "{}",
        stderr(&o)
    );
    let o = errand(&["run", "missions/patrol.yaml", "--param", "pause=soon"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("not a duration"), "{}", stderr(&o));
}

#[test]
fn every_robot_action_the_reference_lists_is_implemented() {
    // Nothing declared may be a stub: a mission that checks must be able to run.
    let registry = errand::actions::for_robot::<errand::sim::SimRobot>();
    for spec in errand::actions::ROBOT_ACTIONS {
        assert!(
            registry.runnable(spec.name),
            "`{}` is declared but has no implementation",
            spec.name
        );
    }
}

#[test]
fn the_reference_lists_every_node_and_action() {
    let o = errand(&["nodes"]);
    let out = stdout(&o);
    for n in errand::bt::vocabulary::BUILTINS {
        assert!(out.contains(&format!("  {}: ", n.name)), "{}", n.name);
    }
    for a in errand::actions::ROBOT_ACTIONS {
        assert!(out.contains(&format!("  {}: ", a.name)), "{}", a.name);
    }
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_str(stdout(o).trim())
        .unwrap_or_else(|e| panic!("{e}: {}{}", stdout(o), stderr(o)))
}

#[test]
fn plan_between_two_locations_of_the_ward() {
    let o = errand(&["plan", "--from", "dock", "--to", "or_3", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc = json(&o);
    assert_eq!(doc["found"], true);
    let length = doc["length_m"].as_f64().unwrap();
    let path = doc["path"].as_array().unwrap();
    let first = path[0].as_array().unwrap();
    let last = path.last().unwrap().as_array().unwrap();
    // The dock is at (1.75, 2.75) and or_3 at (15.25, 9.75): the path ends in their cells.
    assert!(
        (first[0].as_f64().unwrap() - 1.75).abs() < 0.05
            && (first[1].as_f64().unwrap() - 2.75).abs() < 0.05
    );
    assert!(
        (last[0].as_f64().unwrap() - 15.25).abs() < 0.05
            && (last[1].as_f64().unwrap() - 9.75).abs() < 0.05
    );
    let straight = ((15.25f64 - 1.75).powi(2) + (9.75f64 - 2.75).powi(2)).sqrt();
    assert!(length > straight && length < 2.0 * straight, "{length}");
    assert!(doc["expanded"].as_u64().unwrap() > 0);
    assert!((doc["length_cells"].as_f64().unwrap() * 0.05 - length).abs() < 1e-9);
    let text = stdout(&errand(&["plan", "--from", "dock", "--to", "or_3"]));
    assert!(
        text.starts_with("path: ") && text.contains(" m (") && text.contains("expanded"),
        "{text}"
    );
}

#[test]
fn plan_in_cells_on_a_moving_ai_map() {
    let map = "../shared/data/movingai/street/Berlin_0_256.map";
    support::shared_data("movingai/street/Berlin_0_256.map");
    // Scenario 3 of Berlin_0_256.map.scen: (38, 240) → (40, 241), optimal 2.41421356.
    let o = errand(&[
        "plan", "--map", map, "--cells", "--from", "38,240", "--to", "40,241", "--json",
    ]);
    let doc = json(&o);
    assert!((doc["length_cells"].as_f64().unwrap() - 2.41421356).abs() < 1e-6);
    assert_eq!(doc["path"][0], serde_json::json!([38, 240]));
    assert_eq!(
        doc["path"].as_array().unwrap().last().unwrap(),
        &serde_json::json!([40, 241])
    );
}

#[test]
fn no_path_is_an_answer_with_its_reason() {
    // (0.1, 0.1) is inside the ward's outer wall.
    let o = errand(&["plan", "--from", "0.1,0.1", "--to", "dock", "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let doc = json(&o);
    assert_eq!(doc["found"], false);
    assert!(doc["reason"].as_str().unwrap().contains("start is blocked"));
    let o = errand(&["plan", "--from", "dock", "--to", "0.1,0.1", "--json"]);
    assert!(
        json(&o)["reason"]
            .as_str()
            .unwrap()
            .contains("goal is blocked")
    );
    let o = errand(&[
        "plan",
        "--map",
        "tests/ward_cases/closed_map.yaml",
        "--radius",
        "0.2",
        "--from",
        "1.0,1.25",
        "--to",
        "3.0,1.25",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let doc = json(&o);
    assert!(
        doc["reason"].as_str().unwrap().contains("disconnected"),
        "{doc}"
    );
    assert!(doc["expanded"].as_u64().unwrap() > 0);
    let o = errand(&["plan", "--from", "dock", "--to", "or_3", "--radius", "3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stdout(&o).contains("no path: the start is blocked"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn plan_points_off_the_map_and_unknown_names_are_diagnostics() {
    let o = errand(&["plan", "--from", "100,100", "--to", "dock"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("is off the map"), "{}", stderr(&o));
    let o = errand(&["plan", "--from", "dock", "--to", "or3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("did you mean `or_3`?"),
        "{}",
        stderr(&o)
    );
    let o = errand(&[
        "plan",
        "--map",
        "missions/nope.yaml",
        "--from",
        "1,1",
        "--to",
        "2,2",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("cannot read the map"), "{}", stderr(&o));
}

#[test]
fn plan_draws_the_map_and_the_path() {
    let png_tmp = tempfile::tempdir().unwrap();
    let png = png_tmp.path().join("file.png");
    let o = errand(&[
        "plan",
        "--from",
        "dock",
        "--to",
        "or_3",
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&png).unwrap().to_rgb8();
    // The 480×240 ward drawn at 2 px per cell, a title above it, a legend, scale bar and axes
    // below.
    assert_eq!(img.width(), 960);
    assert!(img.height() > 480 + 100, "{}", img.height());
    let ink = img.pixels().filter(|p| p.0 == [20, 20, 20]).count();
    assert!(ink > 2000, "title, legend and scale written: {ink} pixels");
    let red = img.pixels().filter(|p| p.0 == [220, 30, 40]).count();
    assert!(red > 300 * 4, "{red} path pixels");
    std::fs::remove_file(&png).ok();
}

#[test]
fn check_points_at_the_mission_line_naming_an_unusable_location() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let m = dir.join("to_or1.yaml");
    std::fs::write(&m, "mission: to_or1\ntree:\n  navigate: { to: or_1 }\n").unwrap();
    // The case shares the demo ward's map, outside its directory.
    let o = errand(&[
        "--allow-outside",
        "check",
        "--brief",
        "--locations",
        "tests/ward_cases/pose_in_wall.yaml",
        m.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("to_or1.yaml:3:19: location `or_1` cannot be used"),
        "{err}"
    );
    assert!(
        err.contains("pose_in_wall.yaml:5:17: location `or_1`"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn run_dry_runs_a_mission_in_the_simulator() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("t.jsonl");
    let png = dir.join("run.png");
    let o = errand(&[
        "run",
        "missions/patrol.yaml",
        "--seed",
        "3",
        "--param",
        "pause=2s",
        "--json",
        "--trace",
        trace.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc = json(&o);
    assert_eq!(doc["status"], "success");
    assert!(doc["distance_m"].as_f64().unwrap() > 30.0);
    assert!(doc["sim_time_s"].as_f64().unwrap() > 60.0);
    assert_eq!(doc["replans"], 0);
    assert_eq!(doc["collisions"], 0);
    assert!(doc["dr_error_m"].as_f64().unwrap() < 0.25);
    assert_eq!(image::open(&png).unwrap().width(), 960);
    // The trace draws the same run again.
    let again = dir.join("again.png");
    let o = errand(&[
        "render",
        trace.to_str().unwrap(),
        "--png",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(again.exists());
    // Same seed, same trace; the summary's numbers too.
    let trace2 = dir.join("t2.jsonl");
    let o2 = errand(&[
        "run",
        "missions/patrol.yaml",
        "--seed",
        "3",
        "--param",
        "pause=2s",
        "--json",
        "--trace",
        trace2.to_str().unwrap(),
    ]);
    assert_eq!(json(&o2)["distance_m"], doc["distance_m"]);
    assert_eq!(
        std::fs::read(&trace).unwrap(),
        std::fs::read(&trace2).unwrap()
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_blocked_mission_fails_with_the_node_and_the_reason() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let m = dir.join("to_or1.yaml");
    std::fs::write(
        &m,
        "mission: to_or1\ntree:\n  sequence:\n    - navigate: or_1\n    - dock: {}\n",
    )
    .unwrap();
    let o = errand(&[
        "run",
        m.to_str().unwrap(),
        "--scenario",
        "scenarios/or1_sealed.yaml",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let doc = json(&o);
    assert_eq!(doc["status"], "failure");
    assert_eq!(doc["failed_node"], "sequence/navigate[0]");
    assert!(
        doc["reason"]
            .as_str()
            .unwrap()
            .contains("no way through to or_1"),
        "{doc}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn run_input_mistakes_are_diagnostics() {
    let o = errand(&[
        "run",
        "missions/patrol.yaml",
        "--scenario",
        "missions/nope.yaml",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("cannot read the scenario"),
        "{}",
        stderr(&o)
    );
    let o = errand(&[
        "run",
        "missions/singulate.yaml",
        "--param",
        "tray=central_suply",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("did you mean `central_supply`?"),
        "{}",
        stderr(&o)
    );
    // Not a serial device: a diagnostic, exit 1; not a robot at all: a usage error.
    let o = errand(&["run", "missions/patrol.yaml", "--robot", "serial:/dev/null"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("cannot open /dev/null"),
        "{}",
        stderr(&o)
    );
    let o = errand(&["run", "missions/patrol.yaml", "--robot", "bluetooth"]);
    assert_eq!(o.status.code(), Some(2));
    let o = errand(&["render", "missions/patrol.yaml", "--png", "/tmp/x.png"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("is not a trace event"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn ctrl_c_halts_the_run_and_reports_where_it_was() {
    let child = Command::new(env!("CARGO_BIN_EXE_errand"))
        .args(["run", "missions/patrol.yaml", "--realtime", "--json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let doc = json(&o);
    assert_eq!(doc["status"], "failure");
    assert!(
        doc["reason"].as_str().unwrap().contains("interrupted"),
        "{doc}"
    );
    assert_eq!(doc["failed_node"], "sequence/navigate[1]");
    assert!(doc["sim_time_s"].as_f64().unwrap() < 5.0);
}

fn vision_tmp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("errand-cli-{name}-"))
        .tempdir()
        .unwrap()
}

#[test]
fn barcodes_prints_text_and_four_corners() {
    let o = errand(&["barcodes", "templates/scissors-mayo.front.png", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let codes = v["codes"].as_array().unwrap();
    assert_eq!(codes.len(), 1);
    assert_eq!(codes[0]["text"], "SCM01F");
    assert_eq!(codes[0]["corners"].as_array().unwrap().len(), 4);
    let o = errand(&["barcodes", "no/such.png"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("cannot read the image"),
        "{}",
        stderr(&o)
    );
}

/// `scene generate` of `count` scenes from `seed` into `out`.
fn scene_generate(count: u32, seed: u64, out: &str) -> Output {
    errand(&[
        "scene",
        "generate",
        "--templates",
        "templates",
        "--count",
        &count.to_string(),
        "--seed",
        &seed.to_string(),
        "--out",
        out,
    ])
}

/// `barcodes --json` on `path`: the texts read.
fn texts_read(path: &std::path::Path) -> Result<Vec<String>, String> {
    let o = errand(&["barcodes", path.to_str().unwrap(), "--json"]);
    if !o.status.success() {
        return Err(stderr(&o));
    }
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    Ok(v["codes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["text"].as_str().unwrap().to_string())
        .collect())
}

#[test]
fn pictures_are_read_as_png_jpeg_pnm_bmp_and_16_bit_and_other_formats_are_refused_by_name() {
    let tmp = vision_tmp("formats");
    let d = tmp.path();
    let grey = image::open(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("templates/scissors-mayo.front.png"),
    )
    .unwrap()
    .to_luma8();
    let (w, h) = grey.dimensions();
    // JPEG as a camera writes it, grey and colour.
    for (name, q) in [("q90.jpg", 90u8), ("q70.jpeg", 70)] {
        let mut f = std::fs::File::create(d.join(name)).unwrap();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut f, q)
            .encode_image(&grey)
            .unwrap();
    }
    image::DynamicImage::ImageLuma8(grey.clone())
        .to_rgb8()
        .save(d.join("colour.jpg"))
        .unwrap();
    // 16 bits a sample: PNG, and PGM written by hand (big-endian, maxval 65535).
    let deep = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
        image::Luma([u16::from(grey.get_pixel(x, y)[0]) * 257])
    });
    deep.save(d.join("deep.png")).unwrap();
    let mut pgm16 = format!("P5\n{w} {h}\n65535\n").into_bytes();
    for p in deep.pixels() {
        pgm16.extend_from_slice(&p[0].to_be_bytes());
    }
    std::fs::write(d.join("deep.pgm"), pgm16).unwrap();
    grey.save(d.join("plain.pgm")).unwrap();
    image::DynamicImage::ImageLuma8(grey.clone())
        .to_rgb8()
        .save(d.join("colour.ppm"))
        .unwrap();
    grey.save(d.join("plain.bmp")).unwrap();
    grey.save(d.join("plain.png")).unwrap();
    for name in [
        "plain.png",
        "q90.jpg",
        "q70.jpeg",
        "colour.jpg",
        "deep.png",
        "deep.pgm",
        "plain.pgm",
        "colour.ppm",
        "plain.bmp",
    ] {
        assert_eq!(
            texts_read(&d.join(name)),
            Ok(vec!["SCM01F".to_string()]),
            "{name}"
        );
    }
    // A format errand does not read is named, with what it reads; exit 1.
    let mut gif = b"GIF89a".to_vec();
    gif.extend_from_slice(&[1, 0, 1, 0, 0, 0, 0, b';']);
    std::fs::write(d.join("photo.gif"), gif).unwrap();
    let e = texts_read(&d.join("photo.gif")).unwrap_err();
    assert!(
        e.contains("it is a GIF picture; errand reads PNG, JPEG, WebP, PGM/PPM or BMP"),
        "{e}"
    );
    std::fs::write(d.join("notes.jpg"), "a shopping list, not a picture\n").unwrap();
    let e = texts_read(&d.join("notes.jpg")).unwrap_err();
    assert!(e.contains("notes.jpg") && e.contains("PNG, JPEG"), "{e}");
    // A JPEG cut short in copying.
    let whole = std::fs::read(d.join("q90.jpg")).unwrap();
    std::fs::write(d.join("cut.jpg"), &whole[..whole.len() / 3]).unwrap();
    let e = texts_read(&d.join("cut.jpg")).unwrap_err();
    assert!(e.contains("cut.jpg"), "{e}");
}

#[test]
fn identify_eval_measures_photographs_against_a_hand_written_truth() {
    let tmp = vision_tmp("photos");
    let d = tmp.path();
    let o = scene_generate(2, 11, d.to_str().unwrap());
    assert!(o.status.success(), "{}", stderr(&o));
    // The photos as a camera would deliver them (JPEG), and what a person saw in each: the
    // instruments whose labels show, what lies on what among them, the free ones.
    let mut yaml = String::from("photos:\n");
    let mut labelled = 0;
    for i in 0..2 {
        let doc: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(d.join(format!("scene_{i:04}.json"))).unwrap(),
        )
        .unwrap();
        let img = image::open(d.join(format!("scene_{i:04}.png")))
            .unwrap()
            .to_luma8();
        let mut f = std::fs::File::create(d.join(format!("tray-{i}.jpg"))).unwrap();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut f, 90)
            .encode_image(&img)
            .unwrap();
        let t = &doc["truth"];
        let ins = t["instruments"].as_array().unwrap();
        // A person sees every instrument, labelled or not.
        let shown: Vec<usize> = (0..ins.len()).collect();
        labelled += ins
            .iter()
            .filter(|i| i["code_visible"].as_bool().unwrap())
            .count();
        let name = |k: usize| ins[k]["id"].as_str().unwrap().to_string();
        let above: Vec<(usize, usize)> = t["above"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                (
                    p[0].as_u64().unwrap() as usize,
                    p[1].as_u64().unwrap() as usize,
                )
            })
            .collect();
        let on: Vec<String> = above
            .iter()
            .filter(|(a, b)| shown.contains(a) && shown.contains(b))
            .map(|&(a, b)| format!("\"{} on {}\"", name(a), name(b)))
            .collect();
        let free: Vec<String> = shown
            .iter()
            .filter(|&&k| !above.iter().any(|&(_, b)| b == k))
            .map(|&k| name(k))
            .collect();
        yaml.push_str(&format!(
            "  - image: tray-{i}.jpg\n    instruments: [{}]\n    on: [{}]\n    next: [{}]\n",
            shown
                .iter()
                .map(|&k| name(k))
                .collect::<Vec<_>>()
                .join(", "),
            on.join(", "),
            free.join(", ")
        ));
        if i == 0 {
            // The same photo again, with a truth that allows no pick at all.
            yaml.push_str("  - image: tray-0.jpg\n    next: []\n");
        }
    }
    std::fs::write(d.join("truth.yaml"), &yaml).unwrap();
    let o = errand(&["identify", "--eval", d.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}\n{yaml}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["photos"], 3);
    // Every instrument whose label shows is found (some others too, by a corner of theirs),
    // and nothing that is not there.
    assert!(r["found"].as_u64().unwrap() >= labelled as u64 + 2, "{r}");
    assert_eq!(r["extra"], 0, "{r}");
    // What lies on what: never judged the other way round (a pair whose lower one is a second
    // copy errand did not find may go unjudged).
    assert!(r["pairs_right"].as_u64().unwrap() >= 2, "{r}");
    for e in r["each"].as_array().unwrap() {
        assert_eq!(e["pairs_reversed"].as_array().unwrap().len(), 0, "{r}");
    }
    assert_eq!(r["picks"], 3);
    assert_eq!(
        r["picks_right"], 2,
        "a pick where none may be is wrong: {r}"
    );
    assert_eq!(r["each"][1]["pick_right"], false, "{r}");
    let o = errand(&["identify", "--eval", d.to_str().unwrap()]);
    let text = stdout(&o);
    assert!(
        text.contains("next pick right        66.7% (2 of 3 photos)"),
        "{text}"
    );
    assert!(
        text.contains("tray-0.jpg: picks ") && text.contains("(WRONG)"),
        "{text}"
    );

    // Mistakes in the truth, each at its line and column.
    std::fs::write(
        d.join("truth.yaml"),
        "photos:\n  - image: tray-0.jpg\n    next: [forceps-adsn]\n    on: [\"scissors-iris over clamp-kelly\"]\n  - image: tray-9.jpg\n    instrumens: []\n",
    )
    .unwrap();
    let o = errand(&["identify", "--eval", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    for want in [
        "`forceps-adsn` is no instrument of the template library",
        "did you mean `forceps-adson`?",
        "truth.yaml:3:",
        "`scissors-iris over clamp-kelly` does not say what lies on what",
        "truth.yaml:4:",
        "there is no picture",
        "unknown key `instrumens` in photo 2",
        "did you mean `instruments`?",
    ] {
        assert!(e.contains(want), "{want:?} in:\n{e}");
    }
}

#[test]
fn scene_generate_then_identify_json_overlay_and_eval() {
    let dir_tmp = vision_tmp("scenes");
    let dir = dir_tmp.path().to_path_buf();
    let d = dir.to_str().unwrap();
    let o = scene_generate(2, 3, d);
    assert!(o.status.success(), "{}", stderr(&o));
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("scene_0000.json")).unwrap())
            .unwrap();
    assert!(truth["truth"]["instruments"].as_array().unwrap().len() >= 8);
    let img = dir.join("scene_0000.png");
    let overlay = dir.join("overlay.png");
    let o = errand(&[
        "identify",
        img.to_str().unwrap(),
        "--json",
        "--overlay",
        overlay.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let list = v["instruments"].as_array().unwrap();
    assert!(list.len() >= 5, "{v}");
    for i in list {
        for k in ["x", "y", "angle", "scale"] {
            assert!(i["pose"][k].is_f64(), "{i}");
        }
        assert!(i["id"].is_string() && i["side"].is_string());
        assert!(i["occludes"].is_array() && i["occluded_by"].is_array());
    }
    let next = &v["next"];
    assert!(
        next["id"].is_string() && next["pick_point"].as_array().unwrap().len() == 2,
        "{v}"
    );
    // The chosen one has nothing on it.
    let chosen = list.iter().find(|i| i["id"] == next["id"]).unwrap();
    assert!(chosen["occluded_by"].as_array().unwrap().is_empty());
    assert!(v["cycles"].is_array());
    assert!(image::open(&overlay).is_ok(), "no overlay written");
    let o = errand(&["identify", "--eval", d, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["scenes"], 2);
    assert!(r["barcode_recall"].as_f64().unwrap() > 0.8, "{r}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn identify_mistakes_exit_1_or_2() {
    let o = errand(&["identify"]);
    assert_eq!(o.status.code(), Some(2));
    let o = errand(&["identify", "missing.png"]);
    assert_eq!(o.status.code(), Some(1));
    let o = errand(&[
        "identify",
        "templates/scissors-mayo.front.png",
        "--templates",
        "maps",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("cannot read the template library"),
        "{}",
        stderr(&o)
    );
    let dir_tmp = vision_tmp("noscenes");
    let dir = dir_tmp.path().to_path_buf();
    let o = errand(&["identify", "--eval", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no scenes"), "{}", stderr(&o));
}

#[test]
fn inspect_dry_run_identifies_on_the_tray_and_a_buried_item_names_its_occluder() {
    let o = errand(&["run", "missions/inspect.yaml", "--json"]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    let o = errand(&[
        "run",
        "missions/inspect.yaml",
        "--scenario",
        "scenarios/buried_scissors.yaml",
        "--param",
        "item=scissors-mayo",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let reason = v["reason"].as_str().unwrap();
    assert!(
        reason.contains("scissors-mayo occluded by forceps-debakey"),
        "{reason}"
    );
    let o = errand(&[
        "run",
        "missions/fetch.yaml",
        "--param",
        "item=scissors-mayoo",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("did you mean `scissors-mayo`"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_scenario_tray_with_a_typo_points_at_it() {
    let dir_tmp = vision_tmp("tray");
    let dir = dir_tmp.path().to_path_buf();
    let bad = dir.join("tray.yaml");
    std::fs::write(
        &bad,
        "scenario: t\ntrays:\n  central_supply:\n    - scissors-mayo\n    - forceps-adsn:back\n    - { id: clamp-kelly, side: top }\n",
    )
    .unwrap();
    let o = errand(&[
        "run",
        "missions/inspect.yaml",
        "--scenario",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("unknown instrument `forceps-adsn`") && e.contains("tray.yaml:5:7"),
        "{e}"
    );
    assert!(
        e.contains("`clamp-kelly` has no side `top`") && e.contains("tray.yaml:6:7"),
        "{e}"
    );
}

#[test]
fn a_rhai_mission_lists_the_wards_locations_and_needs_the_ward_to() {
    let o = errand(&["tree", "missions/restock.rhai"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for or in ["or_1", "or_2", "or_3"] {
        assert!(text.contains(&format!("scissors to {or}")), "{text}");
    }
    let o = errand(&[
        "--locations",
        "no/such/locations.yaml",
        "tree",
        "missions/restock.rhai",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("locations(...) needs the ward"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn long_scripts_cannot_stall_the_control_loop_nor_a_signal() {
    let dir = vision_tmp("scripts");
    // One tick of a `repeat` around a legal script: bounded, and said so.
    let long = dir.path().join("long.yaml");
    std::fs::write(
        &long,
        "mission: long\nblackboard:\n  s: { type: int, default: 0 }\ntree:\n  repeat:\n    times: 1000000\n    do:\n      script: \"for i in 0..200000 { s += i; }\"\n",
    )
    .unwrap();
    let t0 = std::time::Instant::now();
    let o = errand(&["run", long.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        t0.elapsed() < std::time::Duration::from_secs(5),
        "{:?}",
        t0.elapsed()
    );
    let doc = json(&o);
    assert!(
        doc["reason"]
            .as_str()
            .unwrap()
            .contains("in one control tick"),
        "{doc}"
    );
    // A script busy in every tick: SIGTERM halts the run at once, and says it was SIGTERM.
    let slow = dir.path().join("slow.yaml");
    std::fs::write(
        &slow,
        "mission: slow\nblackboard:\n  s: { type: int, default: 0 }\ntree:\n  repeat:\n    until: failure\n    do:\n      sequence:\n        - script: \"for i in 0..40000 { s += i; }\"\n        - wait: 10ms\n",
    )
    .unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_errand"))
        .args(["run", slow.to_str().unwrap(), "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1000));
    let sent = std::time::Instant::now();
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    assert!(
        sent.elapsed() < std::time::Duration::from_millis(1000),
        "{:?}",
        sent.elapsed()
    );
    assert_eq!(o.status.code(), Some(1));
    let doc = json(&o);
    assert!(doc["reason"].as_str().unwrap().contains("SIGTERM"), "{doc}");
}

/// #34 (4): a `place` where the instrument was picked puts it back on the same pile (a new
/// user's mission re-picked one needle holder 15 times): `check` refuses it at its line, with
/// help saying where to put it; `onto_pile: true` says it is meant.
#[test]
fn check_refuses_a_place_back_onto_the_pile_unless_it_is_meant() {
    let dir = tempfile::tempdir().unwrap();
    let mission = |place: &str| {
        format!(
            "mission: back\ntree:\n  sequence:\n    - navigate: {{ to: central_supply }}\n    - retry:\n        times: 15\n        do:\n          sequence:\n            - identify: {{ item: needle-holder-crile-wood }}\n            - pick: {{}}\n            - {place}\n"
        )
    };
    let path = dir.path().join("back.yaml");
    std::fs::write(&path, mission("place: {}")).unwrap();
    let o = errand(&["check", path.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("mission::back_to_pile"), "{err}");
    assert!(err.contains("back.yaml:11:15"), "{err}");
    assert!(err.contains("onto_pile: true"), "{err}");
    std::fs::write(&path, mission("place: { onto_pile: true }")).unwrap();
    assert_eq!(
        errand(&["check", path.to_str().unwrap()]).status.code(),
        Some(0)
    );
    // Driven elsewhere first: fine.
    std::fs::write(
        &path,
        mission("sequence: [navigate: { to: staging }, place: {}]"),
    )
    .unwrap();
    let o = errand(&["check", path.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
