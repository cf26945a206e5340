//! The command-line habits people bring from cargo and ripgrep: the ward found from where errand
//! runs, whole directories checked, every problem in one round, JSON lines, counts in the right
//! number.

mod support;
use support::{errand_in, root};

use std::process::Command;

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn the_ward_is_found_from_a_subdirectory_and_from_beside_the_mission() {
    // `cd missions && errand check patrol.yaml`: the ward is in the parent.
    let o = errand_in(&root().join("missions"), &["check", "patrol.yaml"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).starts_with("ok  patrol.yaml"),
        "{}",
        text(&o.stdout)
    );

    // From a directory with no ward anywhere above it: the one beside the mission.
    let away = tempfile::tempdir().expect("a temp dir");
    let mission = root().join("missions/patrol.yaml");
    let o = errand_in(away.path(), &["check", mission.to_str().expect("UTF-8")]);
    assert!(o.status.success(), "{}", text(&o.stderr));

    // Nowhere: the error says where errand looked and what to do.
    std::fs::write(
        away.path().join("m.yaml"),
        "mission: m\ntree:\n  wait: 1s\n",
    )
    .expect("write");
    let o = errand_in(away.path(), &["check", "m.yaml"]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(
        err.contains("no locations.yaml in this directory or its parents"),
        "{err}"
    );
    assert!(err.contains("--locations"), "{err}");

    // --locations still wins.
    let ward = root().join("locations.yaml");
    let o = errand_in(
        away.path(),
        &[
            "--locations",
            ward.to_str().expect("UTF-8"),
            "check",
            "m.yaml",
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
}

#[test]
fn check_dir_checks_every_mission_under_it_and_nothing_else() {
    let o = errand_in(root(), &["check", "missions"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    let shipped = std::fs::read_dir(root().join("missions"))
        .expect("missions/")
        .filter_map(Result::ok)
        .flat_map(|e| {
            // errand's library, `missions/lib/`, is missions too.
            if e.path().is_dir() {
                std::fs::read_dir(e.path())
                    .unwrap()
                    .filter_map(Result::ok)
                    .map(|e| e.path())
                    .collect()
            } else {
                vec![e.path()]
            }
        })
        .filter(|p| p.extension().is_some_and(|x| x == "yaml" || x == "rhai"))
        .count();
    assert!(
        out.contains(&format!("checked {shipped} missions: {shipped} ok")),
        "{out}"
    );

    // The ward's own directory: its scenarios, maps and library are not missions.
    let o = errand_in(root(), &["check", "scenarios"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("holds no mission"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn a_node_typo_does_not_hide_the_location_and_item_typos() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let m = dir.path().join("three.yaml");
    std::fs::write(
        &m,
        "mission: three\ntree:\n  sequence:\n    - navigat: or_1\n    - navigate: or9\n    - identify: { item: scisors-mayo }\n",
    )
    .expect("write");
    let ward = root().join("locations.yaml");
    let o = errand_in(
        dir.path(),
        &[
            "--locations",
            ward.to_str().expect("UTF-8"),
            "check",
            "--brief",
            "three.yaml",
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    for (line, what) in [
        ("three.yaml:4:7:", "unknown node `navigat`"),
        ("three.yaml:5:17:", "unknown location `or9`"),
        ("three.yaml:6:25:", "unknown instrument `scisors-mayo`"),
    ] {
        assert!(
            err.lines().any(|l| l.starts_with(line) && l.contains(what)),
            "{what} at {line} is not reported:\n{err}"
        );
    }
    assert!(
        text(&o.stdout).contains("3 problems"),
        "{}",
        text(&o.stdout)
    );
}

#[test]
fn check_json_is_one_object_a_line_with_places() {
    let dir = tempfile::tempdir().expect("a temp dir");
    std::fs::write(
        dir.path().join("bad.yaml"),
        "mission: bad\ntree:\n  sequence:\n    - navigate: or3\n",
    )
    .expect("write");
    std::fs::write(
        dir.path().join("good.yaml"),
        "mission: good\ntree:\n  wait: 1s\n",
    )
    .expect("write");
    let ward = root().join("locations.yaml");
    let o = errand_in(
        dir.path(),
        &[
            "--locations",
            ward.to_str().expect("UTF-8"),
            "check",
            "--json",
            "bad.yaml",
            "good.yaml",
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    let lines: Vec<serde_json::Value> = text(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect();
    let reasons: Vec<&str> = lines
        .iter()
        .map(|l| l["reason"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(reasons, ["diagnostic", "checked", "checked", "finished"]);
    let d = &lines[0];
    assert_eq!(d["code"], "errand::mission::unknown_location");
    assert_eq!(d["severity"], "error");
    assert_eq!(d["file"], "bad.yaml");
    assert_eq!(
        (d["line"].as_u64(), d["column"].as_u64()),
        (Some(4), Some(17))
    );
    assert_eq!(
        (d["end_line"].as_u64(), d["end_column"].as_u64()),
        (Some(4), Some(20))
    );
    assert_eq!(d["help"], "did you mean `or_3`?");
    assert_eq!(lines[1]["ok"], false);
    assert_eq!(lines[2]["ok"], true);
    assert_eq!(lines[2]["nodes"], 1);
    assert_eq!(lines[3]["bad"], 1);
    assert!(o.stderr.is_empty(), "stderr: {}", text(&o.stderr));
}

#[test]
fn counts_are_in_the_right_number() {
    let o = errand_in(root(), &["check", "missions/patrol.yaml"]);
    let out = text(&o.stdout);
    assert!(out.contains("10 nodes, 1 param\n"), "{out}");
    // One instrument alone in the tray, a gripper that never slips: one pick, one attempt.
    let dir = tempfile::tempdir().expect("a temp dir");
    let scenario = dir.path().join("one.yaml");
    std::fs::write(
        &scenario,
        "scenario: one\ntrays:\n  central_supply:\n    - { id: scissors-mayo, side: front, at: [800, 600, 0.0], z: 1 }\nfaults: { slip: 0.0 }\n",
    )
    .expect("write");
    let o = errand_in(
        root(),
        &[
            "run",
            "missions/fetch.yaml",
            "--scenario",
            scenario.to_str().expect("UTF-8"),
        ],
    );
    let out = text(&o.stdout);
    assert!(o.status.success(), "{out}{}", text(&o.stderr));
    assert!(
        out.contains("  1 instrument picked in 1 attempt\n"),
        "{out}"
    );
}

#[test]
fn nodes_json_lists_every_node_and_action_with_typed_arguments() {
    let o = errand_in(root(), &["nodes", "--json"]);
    assert!(o.status.success());
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON document");
    let names = |k: &str| -> Vec<String> {
        doc[k]
            .as_array()
            .expect("a list")
            .iter()
            .map(|n| n["name"].as_str().unwrap_or("").to_string())
            .collect()
    };
    assert!(names("nodes").contains(&"retry".to_string()));
    assert!(names("actions").contains(&"navigate".to_string()));
    assert!(names("types").contains(&"duration".to_string()));
    let navigate = doc["actions"]
        .as_array()
        .and_then(|a| a.iter().find(|n| n["name"] == "navigate"))
        .expect("navigate");
    let to = navigate["args"]
        .as_array()
        .and_then(|a| a.iter().find(|x| x["name"] == "to"))
        .expect("navigate's `to`");
    assert_eq!(to["required"], true);
    assert_eq!(to["value_type"], "place");
}

#[test]
fn bash_completes_commands_and_options_from_the_generated_script() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let o = errand_in(root(), &["completions", "bash"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let script = dir.path().join("errand.bash");
    std::fs::write(&script, &o.stdout).expect("write the script");
    // Bash itself runs the completion function, as it would at a prompt after TAB.
    let complete = |words: &str| -> String {
        let w: Vec<&str> = words.split_whitespace().collect();
        let n = w.len() - 1;
        // Bash calls the function with the command, the word being completed and the one before.
        let prog = format!(
            "source {}; COMP_WORDS=({words}); COMP_CWORD={n}; _errand errand {} {}; echo \"${{COMPREPLY[@]}}\"",
            script.display(),
            w[n],
            w[n - 1]
        );
        let out = Command::new("bash")
            .args(["-c", &prog])
            .output()
            .expect("bash runs (install bash)");
        text(&out.stdout)
    };
    assert_eq!(complete("errand ch").trim(), "check");
    let run = complete("errand run --sc");
    assert!(run.split_whitespace().any(|w| w == "--scenario"), "{run}");
}

#[test]
fn the_manual_page_renders_with_man() {
    let o = errand_in(root(), &["man"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).starts_with(".ie"),
        "not roff: {}",
        text(&o.stdout)
    );
    let dir = tempfile::tempdir().expect("a temp dir");
    let page = dir.path().join("errand.1");
    std::fs::write(&page, &o.stdout).expect("write the page");
    let shown = Command::new("man")
        .args(["-l", page.to_str().expect("UTF-8")])
        .env("MANPAGER", "cat")
        .env("MANWIDTH", "100")
        .output()
        .expect("man runs (install man-db)");
    let shown = text(&shown.stdout);
    assert!(
        shown.contains("errand - Check, dry-run and run hospital robot missions"),
        "{shown}"
    );
    assert!(shown.contains("--locations"), "{shown}");

    // One page a command.
    let out = dir.path().join("pages");
    let o = errand_in(root(), &["man", "--out", out.to_str().expect("UTF-8")]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for page in ["errand.1", "errand-run.1", "errand-check.1"] {
        assert!(out.join(page).is_file(), "no {page}");
    }
}

#[test]
fn quiet_leaves_only_results_and_problems() {
    let o = errand_in(root(), &["-q", "run", "missions/patrol.yaml"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("mission `patrol`: success"));
    assert!(o.stderr.is_empty(), "stderr under -q: {}", text(&o.stderr));
    let o = errand_in(root(), &["run", "missions/patrol.yaml"]);
    assert!(
        text(&o.stderr).contains("patrol starts"),
        "{}",
        text(&o.stderr)
    );

    let o = errand_in(root(), &["check", "-q", "missions"]);
    assert!(o.status.success());
    assert!(o.stdout.is_empty(), "{}", text(&o.stdout));
}

#[test]
fn a_slipped_pick_is_not_reported_as_not_seen_when_it_is_seen() {
    // The slipped forceps fell under a needle holder: identify must say so, not "not seen
    // (seen: ..., forceps-adson, ...)".
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.jsonl");
    let o = errand_in(
        root(),
        &[
            "run",
            "missions/fetch_aligned.yaml",
            "--seed",
            "8",
            "--scenario",
            "scenarios/slippery_gripper.yaml",
            "--trace",
            trace.to_str().unwrap(),
        ],
    );
    // The reasons identify gave, as the trace has them (the mission digs the forceps out and
    // delivers them, so the summary alone does not show them).
    let out = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .filter_map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).ok()?;
            Some(v["reason"].as_str()?.to_string())
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(o.status.success(), "{}", text(&o.stdout));
    for line in out.lines() {
        if let Some((what, seen)) = line.split_once(" not seen in the tray (seen: ") {
            let item = what.rsplit(' ').next().unwrap_or("");
            let seen = seen.split(')').next().unwrap_or("");
            assert!(
                !seen.split(", ").any(|s| s == item),
                "contradiction: {line}"
            );
        }
    }
    assert!(out.contains("forceps-adson occluded by"), "{out}");
}

#[test]
fn trees_that_cannot_end_are_warned_about_not_refused() {
    let dir = tempfile::tempdir().expect("a temp dir");
    std::fs::write(
        dir.path().join("forever.yaml"),
        "mission: forever\ntree:\n  reactive_sequence:\n    - repeat:\n        until: failure\n        do:\n          log: tick\n    - navigate: or_3\n",
    )
    .expect("write");
    std::fs::write(
        dir.path().join("bounded.yaml"),
        "mission: bounded\ntree:\n  reactive_sequence:\n    - repeat:\n        until: failure\n        do:\n          condition: \"true\"\n    - navigate: or_3\n",
    )
    .expect("write");
    let ward = root().join("locations.yaml");
    let ward = ward.to_str().expect("UTF-8");
    let o = errand_in(
        dir.path(),
        &["--locations", ward, "check", "--brief", "forever.yaml"],
    );
    // A warning, not an error: the check passes.
    assert!(o.status.success(), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains("forever.yaml:4:7: this `repeat` has no way out"),
        "{err}"
    );
    assert!(
        err.contains("forever.yaml:4:7: this child of `reactive_sequence` never stops running, so the child after it never runs"),
        "{err}"
    );
    assert!(
        text(&o.stdout).contains("(2 warnings)"),
        "{}",
        text(&o.stdout)
    );

    let o = errand_in(
        dir.path(),
        &["--locations", ward, "check", "--json", "forever.yaml"],
    );
    let first: serde_json::Value =
        serde_json::from_str(text(&o.stdout).lines().next().unwrap_or("")).expect("JSON");
    assert_eq!(first["severity"], "warning");
    assert_eq!(first["code"], "errand::mission::cannot_end");

    // A child that can fail gives the loop its way out: nothing to say.
    let o = errand_in(
        dir.path(),
        &["--locations", ward, "check", "--brief", "bounded.yaml"],
    );
    assert!(o.status.success());
    assert!(o.stderr.is_empty(), "{}", text(&o.stderr));
    // The shipped missions are clean.
    let o = errand_in(root(), &["check", "--brief", "missions"]);
    assert!(o.stderr.is_empty(), "{}", text(&o.stderr));
}

#[test]
fn tree_json_is_the_tree_with_arguments_and_places() {
    let o = errand_in(root(), &["tree", "--json", "missions/patrol.yaml"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let t: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON document");
    assert_eq!(t["mission"], "patrol");
    assert_eq!(t["nodes"], 10);
    assert_eq!(t["on_halt"], "hold");
    assert_eq!(t["params"][0]["name"], "pause");
    assert_eq!(t["params"][0]["type"], "duration");
    let root_node = &t["root"];
    assert_eq!(root_node["type"], "sequence");
    let kids = root_node["children"].as_array().expect("children");
    assert_eq!(kids.len(), 9);
    assert_eq!(kids[1]["type"], "navigate");
    assert_eq!(kids[1]["args"]["to"], "or_1");
    assert_eq!(kids[1]["at"]["file"], "missions/patrol.yaml");
    assert!(kids[1]["at"]["line"].as_u64().is_some_and(|l| l > 5));
}

#[test]
fn btcpp_export_declares_the_parameters_and_converts_seconds_to_milliseconds() {
    let o = errand_in(
        root(),
        &["tree", "--format", "btcpp", "missions/patrol.yaml"],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let xml = text(&o.stdout);
    let doc = roxmltree::Document::parse(&xml).expect("well-formed XML");
    // The mission's parameter, as a port of its tree, with its type and default (seconds).
    let model = doc
        .descendants()
        .find(|n| n.has_tag_name("SubTree") && n.attribute("ID") == Some("patrol"))
        .expect("<SubTree ID=\"patrol\"> in <TreeNodesModel>");
    let port = model
        .children()
        .find(|n| n.has_tag_name("input_port"))
        .expect("a port");
    assert_eq!(port.attribute("name"), Some("pause"));
    assert_eq!(port.attribute("type"), Some("double"));
    assert_eq!(
        port.attribute("default")
            .and_then(|d| d.parse::<f64>().ok()),
        Some(10.0)
    );
    // `wait: $pause` (seconds) sleeps `pause * 1000` milliseconds, not `pause` of them.
    let sleeps: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Sleep"))
        .collect();
    assert_eq!(sleeps.len(), 3);
    for s in &sleeps {
        assert_eq!(s.attribute("msec"), Some("{pause_msec}"), "{xml}");
        let script = s
            .prev_sibling_element()
            .expect("the conversion just before the Sleep");
        assert_eq!(script.attribute("code"), Some("pause_msec := pause * 1000"));
        assert!(
            s.parent_element()
                .is_some_and(|p| p.has_tag_name("Sequence"))
        );
    }
}
