//! Missions that say what they mean (#36): each defect a new user met, reproduced through the
//! command line as they met it, then held fixed.

mod support;
use support::{errand_in, root};

fn json(o: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {}\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    })
}

/// A mission file in a temp dir, run or checked against the demo ward.
fn mission(dir: &tempfile::TempDir, name: &str, text: &str) -> String {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

fn locations() -> String {
    root().join("locations.yaml").display().to_string()
}

/// `errand check` on the mission `text` (written as `name` in `dir`): it must fail; what it
/// said.
fn check_refuses(dir: &tempfile::TempDir, name: &str, text: &str) -> String {
    let m = mission(dir, name, text);
    let o = errand_in(dir.path(), &["check", "--locations", &locations(), &m]);
    assert_eq!(o.status.code(), Some(1), "{name} checks");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_patrol_whose_condition_cannot_run_fails_instead_of_succeeding_after_no_laps() {
    let dir = tempfile::tempdir().unwrap();
    // As the user wrote it: `now()` does not exist. It passed check, and the run "succeeded".
    let err = check_refuses(
        &dir,
        "laps.yaml",
        "mission: laps\nparams:\n  limit: { type: duration, default: 20min }\nblackboard:\n  laps: 0\ntree:\n  repeat:\n    until: failure\n    do:\n      sequence:\n        - condition: \"now() < limit\"\n        - navigate: { to: or_1 }\n        - script: \"laps += 1;\"\n",
    );
    assert!(err.contains("unknown function `now`"), "{err}");
    assert!(err.contains("laps.yaml:11:23"), "{err}");
    assert!(
        err.contains("mission_time()"),
        "the help names errand's clock: {err}"
    );
    // With the clock it means, it checks; an error only the run can meet ends the run there.
    let m = mission(
        &dir,
        "laps.yaml",
        "mission: laps\nparams:\n  limit: { type: duration, default: 20min }\nblackboard:\n  laps: 0\ntree:\n  repeat:\n    until: failure\n    do:\n      sequence:\n        - condition: \"mission_time() < limit && 60 / laps > 1\"\n        - navigate: { to: or_1 }\n        - script: \"laps += 1;\"\n",
    );
    let o = errand_in(
        dir.path(),
        &["run", "--locations", &locations(), &m, "--json"],
    );
    assert_eq!(o.status.code(), Some(1));
    let doc = json(&o);
    assert_eq!(doc["status"], "failure", "{doc}");
    assert!(
        doc["reason"].as_str().unwrap().contains("Division by zero"),
        "{doc}"
    );
    assert_eq!(
        doc["root_cause"]["node"], "repeat/sequence/condition[0]",
        "{doc}"
    );
    let o = errand_in(dir.path(), &["run", "--locations", &locations(), &m]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("laps.yaml:11:"),
        "the summary points at it: {out}"
    );
}

#[test]
fn assigning_a_parameter_is_a_check_error() {
    let dir = tempfile::tempdir().unwrap();
    let err = check_refuses(
        &dir,
        "n.yaml",
        "mission: n\nparams:\n  n: 3\ntree:\n  script: \"n += 1;\"\n",
    );
    assert!(err.contains("`n` is a parameter"), "{err}");
    assert!(err.contains("n.yaml:5:12"), "{err}");
}

#[test]
fn the_documented_rhai_parameter_form_loads() {
    let dir = tempfile::tempdir().unwrap();
    let m = mission(
        &dir,
        "p.rhai",
        "mission(\"p\", #{ item: #{ type: \"item\", default: \"scissors-mayo\", doc: \"what to fetch\" } },\n  sequence([log(\"fetching {item}\")]))\n",
    );
    let o = errand_in(dir.path(), &["check", "--locations", &locations(), &m]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = errand_in(
        dir.path(),
        &["run", "--locations", &locations(), &m, "--json"],
    );
    let doc = json(&o);
    assert_eq!(doc["params"]["item"], "scissors-mayo", "{doc}");
}

#[test]
fn held_is_cleared_on_delivery_seen_is_what_identify_says_and_defaults_are_shown() {
    let dir = tempfile::tempdir().unwrap();
    let m = mission(
        &dir,
        "held.yaml",
        "mission: held\nparams:\n  item: { type: item, default: forceps-adson }\nblackboard:\n  before: \"\"\ntree:\n  sequence:\n    - navigate: { to: central_supply }\n    - identify: { item: $item }\n    - pick: {}\n    - script: \"before = held;\"\n    - navigate: { to: or_3 }\n    - deliver: { at: or_3 }\n    - fail: \"held was {before}, now '{held}'; seen {seen}\"\n",
    );
    let trace = dir.path().join("t.jsonl");
    let o = errand_in(
        dir.path(),
        &[
            "run",
            "--locations",
            &locations(),
            &m,
            "--json",
            "--trace",
            trace.to_str().unwrap(),
        ],
    );
    let doc = json(&o);
    let reason = doc["reason"].as_str().unwrap().to_string();
    assert!(
        reason.starts_with("held was forceps-adson, now ''"),
        "held keeps the delivered instrument: {reason}"
    );
    // `seen` is the number identify's own note gives.
    let seen: usize = reason.rsplit(' ').next().unwrap().parse().unwrap();
    let text = std::fs::read_to_string(&trace).unwrap();
    let note = text
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|e| e["path"].as_str().is_some_and(|p| p.contains("identify")))
        .filter_map(|e| e["text"].as_str().map(str::to_string))
        .find(|t| t.contains("seen"))
        .expect("identify notes what it saw");
    assert!(
        note.starts_with(&format!("{seen} instruments seen")),
        "seen = {seen}, the note: {note}"
    );
    // The default the run used is in `params`, in `run --json` and in `sim`'s inputs.
    assert_eq!(doc["params"]["item"], "forceps-adson", "{doc}");
    let o = errand_in(
        dir.path(),
        &[
            "sim",
            "--locations",
            &locations(),
            &root().join("missions/patrol.yaml").display().to_string(),
            "--runs",
            "1",
            "--json",
        ],
    );
    let doc = json(&o);
    assert_eq!(doc["inputs"]["params"]["pause"], "10s", "{}", doc["inputs"]);
}

#[test]
fn a_parameter_with_no_bin_or_no_tray_is_refused_before_the_robot_moves() {
    let dir = tempfile::tempdir().unwrap();
    // Two instruments, each delivered where the mission says: the second one given on the
    // command line had no bin at or_2, passed check, and failed after 185 s still held.
    let m = mission(
        &dir,
        "two.yaml",
        "mission: two\nparams:\n  first: { type: item, default: forceps-adson }\n  second: { type: item, default: scissors-mayo }\ntree:\n  sequence:\n    - subtree: { file: \"errand:take\", params: { item: $first, from: central_supply } }\n    - navigate: { to: or_1 }\n    - deliver: { at: or_1 }\n    - subtree: { file: \"errand:take\", params: { item: $second, from: central_supply } }\n    - navigate: { to: or_2 }\n    - deliver: { at: or_2 }\n",
    );
    let l = locations();
    let o = errand_in(dir.path(), &["check", "--locations", &l, &m]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = errand_in(
        dir.path(),
        &[
            "check",
            "--locations",
            &l,
            &m,
            "--param",
            "second=scalpel-handle-3",
            "--brief",
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("two.yaml:12:7: or_2 has no bin for scalpel, the kind of scalpel-handle-3"),
        "{err}"
    );
    assert!(!err.contains("two.yaml:9:"), "the first one is fine: {err}");
    // `run` refuses it the same way, before anything moves.
    let o = errand_in(
        dir.path(),
        &[
            "run",
            "--locations",
            &l,
            &m,
            "--param",
            "second=scalpel-handle-3",
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    let all = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(all.contains("or_2 has no bin for scalpel"), "{all}");
    assert!(!all.contains("mission time"), "it did not run: {all}");
    // A tray where there is none: the source given is a destination.
    let o = errand_in(
        dir.path(),
        &[
            "check",
            "--locations",
            &l,
            &root().join("missions/fetch.yaml").display().to_string(),
            "--param",
            "from=or_2",
            "--brief",
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("fetch.yaml:13:7"),
        "at the line that names it: {err}"
    );
    assert!(err.contains("the tray at or_2, which has none"), "{err}");
    assert_eq!(err.matches("which has none").count(), 1, "said once: {err}");
}

/// The patrol the user wrote, counting its laps, with the laps reported.
const ROUNDS: &str = "mission: rounds\nparams:\n  limit: { type: duration, default: 3min }\nblackboard:\n  laps: 0\nreport: [laps, seen]\ntree:\n  sequence:\n    - repeat:\n        until: failure\n        do:\n          sequence:\n            - condition: \"mission_time() < limit\"\n            - navigate: { to: or_1 }\n            - navigate: { to: or_3 }\n            - script: \"laps += 1;\"\n    - navigate: { to: central_supply }\n    - identify: {}\n";

#[test]
fn a_mission_reports_its_values_and_a_study_adds_them_up_and_requires_them() {
    let dir = tempfile::tempdir().unwrap();
    let m = mission(&dir, "rounds.yaml", ROUNDS);
    let l = locations();
    let o = errand_in(dir.path(), &["run", "--locations", &l, &m, "--json"]);
    let doc = json(&o);
    let laps = doc["report"]["laps"].as_i64().expect("laps reported");
    assert!(laps >= 2, "{doc}");
    assert_eq!(doc["report"]["seen"], 11, "{doc}");
    let o = errand_in(dir.path(), &["run", "--locations", &l, &m, "-q"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains(&format!("report: laps {laps}, seen 11")),
        "{out}"
    );

    // A study: the values added up, the requirements met or not, the exit code says which.
    let report = dir.path().join("report");
    let o = errand_in(
        dir.path(),
        &[
            "sim",
            "--locations",
            &l,
            &m,
            "--runs",
            "12",
            "--faults",
            &root().join("faults/harsh.yaml").display().to_string(),
            "--json",
            "--report",
            report.to_str().unwrap(),
            "--require",
            "success >= 50%",
            "--require",
            "laps.median >= 2",
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let doc = json(&o);
    let metric = doc["stats"]["report"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == "laps")
        .expect("laps in the statistics")
        .clone();
    let runs_laps: Vec<i64> = doc["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|r| r["report"]["laps"].as_i64())
        .collect();
    assert_eq!(runs_laps.len() as u64, metric["runs"].as_u64().unwrap());
    let mut sorted = runs_laps.clone();
    sorted.sort_unstable();
    let median = (sorted[5] + sorted[6]) as f64 / 2.0;
    assert_eq!(
        metric["summary"]["median"].as_f64(),
        Some(median),
        "{metric}"
    );
    let counted: u64 = metric["distribution"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d[1].as_u64().unwrap())
        .sum();
    assert_eq!(counted, runs_laps.len() as u64);
    assert!(
        doc["requirements"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["met"] == true),
        "{}",
        doc["requirements"]
    );
    // The report draws the distribution: a picture of the right size, not blank.
    let img = image::open(report.join("report.png")).unwrap().to_rgb8();
    assert!(
        img.width() >= 600 && img.height() >= 150,
        "{}x{}",
        img.width(),
        img.height()
    );
    let blue = img.pixels().filter(|p| p.0 == [70, 110, 190]).count();
    assert!(blue > 500, "bars drawn: {blue} bar pixels");

    // Every run must do exactly `laps` laps: the runs that did not are named, exit 1.
    let want = sorted[0] + 1;
    let rule = format!("laps == {want}");
    let o = errand_in(
        dir.path(),
        &[
            "sim",
            "--locations",
            &l,
            &m,
            "--runs",
            "12",
            "--faults",
            &root().join("faults/harsh.yaml").display().to_string(),
            "--require",
            &rule,
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains(&format!("FAILED  {rule}:")), "{out}");
    assert!(out.contains(&format!("laps {} in", sorted[0])), "{out}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 requirement of 1 not met"));

    // A requirement that cannot be read, or names what no run reports: a usage error.
    let o = errand_in(
        dir.path(),
        &[
            "sim",
            "--locations",
            &l,
            &m,
            "--runs",
            "2",
            "--require",
            "laps = 3",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no comparison"));
    let o = errand_in(
        dir.path(),
        &[
            "sim",
            "--locations",
            &l,
            &m,
            "--runs",
            "2",
            "--require",
            "lapz >= 3",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("did you mean `laps`?"), "{err}");
}

#[test]
fn a_report_of_what_the_mission_does_not_have_is_a_check_error() {
    let dir = tempfile::tempdir().unwrap();
    let m = mission(
        &dir,
        "r.yaml",
        &ROUNDS.replace("report: [laps, seen]", "report: [lapz, target]"),
    );
    let o = errand_in(
        dir.path(),
        &["check", "--locations", &locations(), &m, "--brief"],
    );
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("r.yaml:6:10: `report:` names `lapz`"), "{err}");
    assert!(err.contains("r.yaml:6:16: `target` holds any"), "{err}");
}

/// A copy of the demo ward in a temp dir: locations, map, templates, the fetch mission.
fn ward_copy() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let copy = |rel: &str| {
        let to = dir.path().join(rel);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(root().join(rel), &to).unwrap();
    };
    for f in [
        "locations.yaml",
        "maps/ward.yaml",
        "maps/ward.pgm",
        "missions/fetch.yaml",
    ] {
        copy(f);
    }
    for e in std::fs::read_dir(root().join("templates")).unwrap() {
        let name = e.unwrap().file_name();
        copy(&format!("templates/{}", name.to_str().unwrap()));
    }
    dir
}

#[test]
fn serve_finds_its_mission_and_keeps_its_journal_beside_the_ward() {
    let ward = ward_copy();
    let elsewhere = tempfile::tempdir().unwrap();
    let l = ward.path().join("locations.yaml");
    // No such port: the server stops there, after it has found the mission and opened the
    // journal, both beside the ward, not in the directory it was started from.
    let o = errand_in(
        elsewhere.path(),
        &[
            "serve",
            "--locations",
            l.to_str().unwrap(),
            "--port",
            "/nonexistent/tty",
        ],
    );
    assert_ne!(o.status.code(), Some(0));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("fetch.yaml"), "the mission was found: {err}");
    assert!(
        ward.path().join("errand-journal.jsonl").exists(),
        "the journal is beside the ward: {err}"
    );
    assert!(
        std::fs::read_dir(elsewhere.path())
            .unwrap()
            .next()
            .is_none(),
        "nothing written where it was started"
    );
}

#[test]
fn a_closed_pipe_ends_quietly_and_help_fits_the_terminal() {
    use std::io::Read;
    // Both write more than a pipe holds (64 KiB), so the write after the close fails.
    for args in [&["completions", "bash"][..], &["completions", "zsh"][..]] {
        let mut child = std::process::Command::new(support::BIN)
            .args(args)
            .current_dir(root())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Read a little, then close the pipe, as `| head -1` does.
        let mut first = [0u8; 16];
        child
            .stdout
            .as_mut()
            .unwrap()
            .read_exact(&mut first)
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.is_empty(), "{args:?} said on a closed pipe: {err}");
    }
    let o = std::process::Command::new(support::BIN)
        .args(["run", "--help"])
        .env("COLUMNS", "60")
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    let widest = help.lines().map(|l| l.chars().count()).max().unwrap_or(0);
    assert!(widest <= 60, "a line of {widest} characters:\n{help}");
    assert!(help.contains("--locations"), "{help}");
}
