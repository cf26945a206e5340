//! The JSON Schemas editors validate with: the checked-in ones are what errand generates, every
//! shipped YAML file names its schema and passes it under a real validator (the `jsonschema`
//! crate), and the broken cases of `tests/cases/` that a schema can see are refused by it.

mod support;
use support::root;

use std::path::{Path, PathBuf};
use std::process::Command;

const KINDS: [&str; 5] = ["mission", "locations", "library", "scenario", "faults"];

fn generated(kind: &str) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_errand"))
        .args(["schema", kind])
        .output()
        .expect("errand runs");
    assert!(out.status.success(), "errand schema {kind} failed");
    String::from_utf8(out.stdout).expect("UTF-8")
}

fn validator(kind: &str) -> jsonschema::Validator {
    let schema: serde_json::Value =
        serde_json::from_str(&generated(kind)).expect("the schema is JSON");
    jsonschema::draft202012::new(&schema)
        .unwrap_or_else(|e| panic!("the {kind} schema is not a valid draft 2020-12 schema: {e}"))
}

/// A YAML file as the JSON document a YAML language server validates.
fn as_json(path: &Path) -> Result<serde_json::Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    serde_saphyr::from_str::<serde_json::Value>(&text).map_err(|e| e.to_string())
}

fn errors(v: &jsonschema::Validator, doc: &serde_json::Value) -> Vec<String> {
    v.iter_errors(doc)
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect()
}

#[test]
fn the_checked_in_schemas_are_what_errand_generates() {
    for kind in KINDS {
        let file = root().join(format!("schemas/{kind}.schema.json"));
        let written = std::fs::read_to_string(&file)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", file.display()));
        assert!(
            written == generated(kind),
            "schemas/{kind}.schema.json is not what `errand schema {kind}` prints: regenerate it \
             with `cargo run -q -- schema {kind} > schemas/{kind}.schema.json`"
        );
    }
}

/// Every shipped YAML file of each kind.
fn shipped() -> Vec<(PathBuf, &'static str)> {
    let mut out = vec![
        (root().join("locations.yaml"), "locations"),
        (root().join("templates/library.yaml"), "library"),
    ];
    for (dir, kind) in [
        ("missions", "mission"),
        ("scenarios", "scenario"),
        ("faults", "faults"),
    ] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .expect("the directory")
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
            .collect();
        files.sort();
        out.extend(files.into_iter().map(|f| (f, kind)));
    }
    out
}

#[test]
fn every_shipped_yaml_file_names_its_schema_and_passes_it() {
    let validators: Vec<(&str, jsonschema::Validator)> =
        KINDS.iter().map(|k| (*k, validator(k))).collect();
    let files = shipped();
    assert!(
        files.len() >= 15,
        "only {} shipped files found",
        files.len()
    );
    for (file, kind) in files {
        let text = std::fs::read_to_string(&file).expect("read");
        let first = text.lines().next().unwrap_or("");
        let target = first
            .strip_prefix("# yaml-language-server: $schema=")
            .unwrap_or_else(|| {
                panic!(
                    "{} does not start with `# yaml-language-server: $schema=...`",
                    file.display()
                )
            });
        let named = file.parent().expect("a directory").join(target);
        assert_eq!(
            named.canonicalize().ok(),
            root()
                .join(format!("schemas/{kind}.schema.json"))
                .canonicalize()
                .ok(),
            "{} names {target}, not the {kind} schema",
            file.display()
        );
        let doc = as_json(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let v = &validators
            .iter()
            .find(|(k, _)| *k == kind)
            .expect("a validator")
            .1;
        let errs = errors(v, &doc);
        assert!(
            errs.is_empty(),
            "{} fails the {kind} schema:\n{}",
            file.display(),
            errs.join("\n")
        );
    }
}

/// The broken missions of `tests/cases/` whose fault is in the file's shape (what a schema can
/// see); the rest need the ward, the scripts or the references' scopes, which only `check` has.
const SCHEMA_LEVEL: &[&str] = &[
    "argument_at_node_level",
    "bad_duration",
    "decorator_given_a_list",
    "empty_sequence",
    "missing_argument",
    "misspelled_argument",
    "no_mission_name",
    "no_tree",
    "node_is_a_number",
    "node_without_arguments",
    "not_a_mapping",
    "retry_fraction",
    "retry_zero",
    "timeout_without_do",
    "two_nodes_one_item",
    "unknown_mission_key",
    "unknown_node",
    "unknown_param_type",
    "wrong_type",
];

#[test]
fn the_schema_refuses_the_broken_cases_it_can_see() {
    let v = validator("mission");
    let mut cases: Vec<PathBuf> = std::fs::read_dir(root().join("tests/cases"))
        .expect("tests/cases")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .collect();
    cases.sort();
    let mut caught = Vec::new();
    let mut unparsable = 0;
    for case in &cases {
        let name = case
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("")
            .to_string();
        match as_json(case) {
            Ok(doc) if !errors(&v, &doc).is_empty() => caught.push(name),
            Ok(_) => {}
            Err(_) => unparsable += 1,
        }
    }
    let missed: Vec<&&str> = SCHEMA_LEVEL
        .iter()
        .filter(|c| !caught.iter().any(|n| n == **c))
        .collect();
    assert!(
        missed.is_empty(),
        "the schema accepts these broken cases: {missed:?}"
    );
    // The figure for the closing note: how many of the broken cases the schema alone refuses.
    println!(
        "the mission schema refuses {} of {} broken YAML cases ({} more are not YAML a schema can read)",
        caught.len(),
        cases.len() - unparsable,
        unparsable
    );
}

#[test]
fn the_mission_schema_knows_every_mission_key() {
    let schema: serde_json::Value = serde_json::from_str(&generated("mission")).expect("JSON");
    let mut keys: Vec<&str> = schema["properties"]
        .as_object()
        .expect("properties")
        .keys()
        .map(String::as_str)
        .collect();
    keys.sort();
    let mut want = errand::mission::MISSION_KEYS.to_vec();
    want.sort();
    assert_eq!(keys, want);
}
