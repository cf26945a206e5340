//! `errand sim`: dry-run studies end to end — a failed run made again alone by `errand run`,
//! shards merged into exactly the whole study, fault profiles' mistakes at their place, the
//! report's pictures opened and looked at, and the progress bar on a real terminal (tmux).

mod support;
use support::root;

use std::path::Path;
use std::process::{Command, Output};

/// A scratch directory with a short mission (drive to the supply room, look for the scissors)
/// and a profile that smudges codes at a rate each run draws from 0 to 1: some runs fail, for
/// reasons a technician would recognise, in a second of wall time each.
fn scratch() -> tempfile::TempDir {
    let dir = tempfile::Builder::new()
        .prefix("errand-study-")
        .tempdir()
        .unwrap();
    std::fs::write(
        dir.path().join("look.yaml"),
        "mission: look\ntree:\n  sequence:\n    - navigate: { to: central_supply }\n    - identify: { item: scissors-mayo }\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("smudgy.yaml"),
        "faults: smudgy\nsmudge: [0, 1]\nlighting_gain: [0.8, 1.2]\nsonar_dropout: [0, 0.05]\n",
    )
    .unwrap();
    dir
}

fn errand(dir: &Path, args: &[&str]) -> Output {
    let locations = root().join("locations.yaml");
    Command::new(env!("CARGO_BIN_EXE_errand"))
        .current_dir(dir)
        .arg("--locations")
        .arg(&locations)
        .args(args)
        .output()
        .expect("errand runs")
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

#[test]
fn a_failed_run_of_a_study_is_made_again_exactly_by_errand_run() {
    let dir = scratch();
    let out = errand(
        dir.path(),
        &[
            "sim",
            "look.yaml",
            "--runs",
            "8",
            "--faults",
            "smudgy.yaml",
            "--json",
        ],
    );
    let study = json(&out);
    let runs = study.pointer("/runs").and_then(|r| r.as_array()).unwrap();
    assert_eq!(runs.len(), 8);
    let failed = runs
        .iter()
        .find(|r| r.get("ok") == Some(&serde_json::Value::Bool(false)))
        .expect("a smudged tray fails some runs");
    let seed = failed.get("seed").and_then(|s| s.as_u64()).unwrap();
    let again = errand(
        dir.path(),
        &[
            "run",
            "look.yaml",
            "--seed",
            &seed.to_string(),
            "--faults",
            "smudgy.yaml",
            "--json",
        ],
    );
    assert_eq!(again.status.code(), Some(1), "the run fails again");
    let run = json(&again);
    for (in_study, in_run) in [
        ("sim_time_s", "sim_time_s"),
        ("distance_m", "distance_m"),
        ("failed_node", "failed_node"),
        ("reason", "reason"),
    ] {
        assert_eq!(
            failed.get(in_study),
            run.get(in_run),
            "seed {seed}: `{in_study}` differs"
        );
    }
    // The run names its inputs, faults and all.
    assert_eq!(run.get("seed").and_then(|s| s.as_u64()), Some(seed));
    assert_eq!(
        run.pointer("/faults/profile").and_then(|p| p.as_str()),
        Some("smudgy.yaml")
    );
    assert_eq!(
        run.pointer("/faults/magnitude"),
        failed.pointer("/faults/magnitude")
    );
    assert_eq!(
        run.get("mission_file").and_then(|p| p.as_str()),
        Some("look.yaml")
    );
    assert_eq!(run.get("scenario"), Some(&serde_json::Value::Null));
    // The table points at a failure to make again, with the command that does it.
    let table = errand(
        dir.path(),
        &["sim", "look.yaml", "--runs", "8", "--faults", "smudgy.yaml"],
    );
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("success   "), "{text}");
    assert!(text.contains("95 % Wilson"), "{text}");
    assert!(
        text.contains("reproduce: errand run look.yaml --seed ")
            && text.contains(" --faults smudgy.yaml"),
        "{text}"
    );
    assert_eq!(
        table.status.code(),
        Some(0),
        "a study that ran is a success"
    );
}

#[test]
fn merged_shards_equal_the_whole_study_field_by_field() {
    let dir = scratch();
    // The same study each time: six runs from seed 40 under the smudging profile.
    let study = |more: &[&str]| {
        let args = [
            "sim",
            "look.yaml",
            "--runs",
            "6",
            "--seed",
            "40",
            "--faults",
            "smudgy.yaml",
        ];
        errand(dir.path(), &[&args[..], more].concat())
    };
    let whole = study(&["--jobs", "2", "--json"]);
    let whole = json(&whole);
    let mut files = Vec::new();
    for i in 1..=3 {
        let out = study(&["--jobs", "1", "--shard", &format!("{i}/3"), "--json"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let shard = json(&out);
        assert_eq!(
            shard
                .pointer("/runs")
                .and_then(|r| r.as_array())
                .map(Vec::len),
            Some(2)
        );
        let f = dir.path().join(format!("shard{i}.json"));
        std::fs::write(&f, &out.stdout).unwrap();
        files.push(f);
    }
    // Given in another order than made.
    let out = errand(
        dir.path(),
        &[
            "sim",
            "merge",
            "shard3.json",
            "shard1.json",
            "shard2.json",
            "--json",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let merged = json(&out);
    let (w, m) = (whole.as_object().unwrap(), merged.as_object().unwrap());
    assert_eq!(w.keys().collect::<Vec<_>>(), m.keys().collect::<Vec<_>>());
    for (key, value) in w {
        if key == "timing" {
            continue; // wall time differs from run to run
        }
        match (value.as_object(), m.get(key).and_then(|v| v.as_object())) {
            (Some(a), Some(b)) => {
                for (k, v) in a {
                    assert_eq!(Some(v), b.get(k), "`{key}.{k}` differs");
                }
                assert_eq!(a.len(), b.len(), "`{key}` has other fields");
            }
            _ => assert_eq!(Some(value), m.get(key), "`{key}` differs"),
        }
    }
    // A shard merged twice is refused, naming the run and both files.
    let out = errand(
        dir.path(),
        &["sim", "merge", "shard1.json", "shard2.json", "shard1.json"],
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("is in both shard1.json and shard1.json"),
        "{err}"
    );
    // So is a result of another study.
    let other = errand(
        dir.path(),
        &[
            "sim",
            "look.yaml",
            "--runs",
            "6",
            "--seed",
            "41",
            "--shard",
            "2/3",
            "--json",
        ],
    );
    std::fs::write(dir.path().join("other.json"), &other.stdout).unwrap();
    let out = errand(dir.path(), &["sim", "merge", "shard1.json", "other.json"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("other.json is a result of another study"),
        "{err}"
    );
}

#[test]
fn fault_profile_mistakes_are_reported_at_their_line_and_column() {
    let dir = scratch();
    std::fs::write(
        dir.path().join("bad.yaml"),
        "faults: bad\nslipp: 0.2\nsmudge: [0.5, 0.1]\nlighting_gain: 9\nblocked_corridor: { from_s: [0, 10] }\n",
    )
    .unwrap();
    for cmd in [
        vec!["sim", "look.yaml", "--runs", "2", "--faults", "bad.yaml"],
        vec!["run", "look.yaml", "--faults", "bad.yaml"],
    ] {
        let out = errand(dir.path(), &cmd);
        assert_eq!(out.status.code(), Some(1), "{cmd:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        for want in [
            "bad.yaml:2:1",
            "did you mean `slip`",
            "bad.yaml:3:9",
            "low ≤ high",
            "bad.yaml:4:16",
            "bad.yaml:5:19",
            "has no `chance`",
        ] {
            assert!(err.contains(want), "{cmd:?}: `{want}` missing from:\n{err}");
        }
    }
    let out = errand(
        dir.path(),
        &["sim", "look.yaml", "--runs", "2", "--shard", "4/3"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("1 ≤ i ≤ n"));
}

/// The pixels of `img` near `colour`.
fn count_near(img: &image::RgbImage, colour: [u8; 3], tol: i32) -> usize {
    img.pixels()
        .filter(|p| {
            p.0.iter()
                .zip(colour)
                .all(|(a, b)| (i32::from(*a) - i32::from(b)).abs() <= tol)
        })
        .count()
}

#[test]
fn the_report_is_json_and_pictures_a_person_can_read() {
    let dir = scratch();
    let out = errand(
        dir.path(),
        &[
            "sim",
            "look.yaml",
            "--runs",
            "6",
            "--faults",
            "smudgy.yaml",
            "--report",
            "report",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = dir.path().join("report");
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("study.json")).unwrap()).unwrap();
    assert_eq!(
        study.pointer("/stats/runs").and_then(|r| r.as_u64()),
        Some(6)
    );
    let open = |name: &str| {
        image::open(report.join(name))
            .unwrap_or_else(|e| panic!("{name}: {e}"))
            .to_rgb8()
    };
    // The heat map: the ward drawn, the route to the supply room in heat colours, the
    // locations marked in blue and named in dark text.
    let heat = open("heat.png");
    assert!(heat.width() >= 900, "{}", heat.width());
    let hot = heat
        .pixels()
        .filter(|p| p.0[0] > 130 && p.0[2] < 160 && p.0[0] as i32 - p.0[2] as i32 > 60)
        .count();
    assert!(hot > 500, "only {hot} heat pixels");
    assert!(
        count_near(&heat, [30, 80, 220], 0) > 20 * 12,
        "the locations are marked"
    );
    assert!(
        count_near(&heat, [20, 20, 20], 0) > 2000,
        "the title, legend and scale bar are written"
    );
    // The time histogram has bars (green successes, red failures) and labels.
    let time = open("time.png");
    assert!(count_near(&time, [40, 150, 80], 0) + count_near(&time, [200, 60, 50], 0) > 200);
    assert!(count_near(&time, [30, 30, 30], 0) > 1000);
    // The failure bars are red, one a cause.
    let failures = open("failures.png");
    let failed = study
        .pointer("/stats/failures")
        .and_then(|f| f.as_array())
        .unwrap();
    if !failed.is_empty() {
        assert!(count_near(&failures, [200, 60, 50], 0) > 16 * 2 * failed.len().min(12));
    }
    // One panel a drawn fault, with blue bars where runs succeeded.
    let faults = open("faults.png");
    let panels = study
        .pointer("/stats/by_fault")
        .and_then(|f| f.as_array())
        .unwrap();
    assert_eq!(panels.len(), 3, "smudge, lighting_gain, sonar_dropout");
    assert!(faults.height() >= 60 + 230);
    // A report over a file is refused before anything runs.
    std::fs::write(dir.path().join("taken"), "x").unwrap();
    let out = errand(
        dir.path(),
        &["sim", "look.yaml", "--runs", "1", "--report", "taken"],
    );
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn piped_output_is_the_result_alone_and_a_terminal_shows_a_progress_bar() {
    let dir = scratch();
    let out = errand(dir.path(), &["sim", "look.yaml", "--runs", "2"]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains('\r') && !err.contains("runs,"), "{err:?}");
    // On a terminal: tmux, as a person would see it.
    let have = Command::new("tmux").arg("-V").output();
    assert!(
        have.is_ok_and(|o| o.status.success()),
        "this test needs tmux (apt-get install tmux; .ci/run installs it)"
    );
    let session = format!("errand-study-{}", std::process::id());
    let sock = dir.path().join("tmux.sock");
    let tmux = |args: &[&str]| {
        Command::new("tmux")
            .arg("-S")
            .arg(&sock)
            .args(args)
            .output()
            .expect("tmux runs")
    };
    let cmd = format!(
        "{} --locations {} sim look.yaml --runs 12 --jobs 1 --faults smudgy.yaml; sleep 30",
        env!("CARGO_BIN_EXE_errand"),
        root().join("locations.yaml").display()
    );
    let started = tmux(&[
        "new-session",
        "-d",
        "-s",
        &session,
        "-x",
        "120",
        "-y",
        "40",
        "-c",
        dir.path().to_str().unwrap(),
        &cmd,
    ]);
    assert!(
        started.status.success(),
        "{}",
        String::from_utf8_lossy(&started.stderr)
    );
    let mut saw_bar = false;
    let mut screen = String::new();
    for _ in 0..600 {
        std::thread::sleep(std::time::Duration::from_millis(100));
        let cap = tmux(&["capture-pane", "-p", "-t", &session]);
        screen = String::from_utf8_lossy(&cap.stdout).into_owned();
        if screen.contains("look on 1 job [") && screen.contains("/12 runs") {
            saw_bar = true;
        }
        if screen.contains("success   ") {
            break;
        }
    }
    tmux(&["kill-server"]);
    assert!(saw_bar, "no progress bar seen; the screen:\n{screen}");
    assert!(
        screen.contains("success   "),
        "no table; the screen:\n{screen}"
    );
    assert!(
        !screen.contains("/12 runs"),
        "the bar is cleared at the end:\n{screen}"
    );
}

/// #34 (1): a run that fails at `identify` because an earlier `place` left the instrument stuck
/// to the magnet (and the retry then looked for a tray at the staging table) is grouped under
/// the stuck instrument, its first cause; the node that failed last stays in the run's record,
/// and `run`, `--json` and `trace summary` say the chain.
#[test]
fn a_study_groups_a_stuck_then_retry_failure_under_its_root_cause() {
    let dir = scratch();
    std::fs::write(
        dir.path().join("stuck.yaml"),
        "faults: stuck\nstick: [1, 1]\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("sortone.yaml"),
        "mission: sortone
tree:
  sequence:
    - navigate: { to: central_supply }
    - retry:
        times: 2
        do:
          sequence:
            - identify: { item: scissors-mayo }
            - pick: { attempts: 2 }
            - navigate: { to: staging }
            - place: {}
            - navigate: { to: central_supply }
",
    )
    .unwrap();
    let args = [
        "sim",
        "sortone.yaml",
        "--faults",
        "stuck.yaml",
        "--runs",
        "12",
        "--json",
    ];
    let out = errand(dir.path(), &args);
    let study = json(&out);
    let stuck: Vec<&serde_json::Value> = study["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| {
            r["cause"]
                .as_str()
                .is_some_and(|c| c.contains("stuck to the magnet"))
        })
        .collect();
    assert!(
        !stuck.is_empty(),
        "no run failed first at a stuck instrument: {study}"
    );
    for r in &stuck {
        assert!(
            r["cause_node"].as_str().unwrap().ends_with("place[3]"),
            "{r}"
        );
        assert!(
            r["failed_node"].as_str().unwrap().ends_with("identify[0]"),
            "{r}"
        );
        assert!(
            r["reason"].as_str().unwrap().contains("no tray in view"),
            "{r}"
        );
    }
    let group = study["stats"]["failures"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| {
            g["reason"]
                .as_str()
                .is_some_and(|x| x.contains("stuck to the magnet"))
        })
        .unwrap_or_else(|| panic!("no group for the stuck instrument: {}", study["stats"]));
    assert!(
        group["node"].as_str().unwrap().ends_with("place[3]"),
        "{group}"
    );
    assert_eq!(
        group["count"].as_u64().unwrap() as usize,
        stuck.len(),
        "{group}"
    );
    assert!(
        group["because"]
            .as_str()
            .unwrap()
            .starts_with("place: the instrument stuck to the magnet → identify: cannot see a tray"),
        "{group}"
    );

    // The same run alone: the summary, --json and the trace say the chain.
    let seed = stuck[0]["seed"].to_string();
    let run = [
        "run",
        "sortone.yaml",
        "--faults",
        "stuck.yaml",
        "--seed",
        &seed,
    ];
    let out = errand(dir.path(), &[&run[..], &["--trace", "t.jsonl"]].concat());
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(
        text.contains("failed because: place: the instrument stuck to the magnet → identify"),
        "{text}"
    );
    let out = errand(dir.path(), &[&run[..], &["--json"]].concat());
    let doc = json(&out);
    assert!(
        doc["root_cause"]["node"]
            .as_str()
            .unwrap()
            .ends_with("place[3]"),
        "{doc}"
    );
    assert!(
        doc["failed_node"]
            .as_str()
            .unwrap()
            .ends_with("identify[0]"),
        "{doc}"
    );
    assert!(doc["causes"].as_array().unwrap().len() >= 2, "{doc}");
    let out = errand(dir.path(), &["trace", "summary", "t.jsonl"]);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        text.contains("failed because: place: the instrument stuck"),
        "{text}"
    );
}

/// #34 (7): run 1191 of the default fetch study collided in a blocked corridor on the way to
/// set an instrument aside; the dig branch's `force_failure` swallowed it, and the take branch
/// then looked for the tray from the corridor ("no tray in view", 15 times). Every look now
/// starts at the tray, and the run delivers.
#[test]
fn fetch_survives_a_failed_drive_in_its_dig_branch() {
    let doc = default_fetch_run(1191);
    assert_eq!(doc["status"], "success", "{doc}");
    assert_eq!(
        doc["delivered"].as_array().unwrap().last().unwrap()["to"],
        "or_3",
        "{doc}"
    );
}

/// #34 (8): run 176 of the default fetch study set aside needle-holder-mayo-hegar believing it
/// clamp-kelly: the magnet took the instrument beside the target, and its weight passed the
/// load cell's tolerance (30 % then). The check now also refuses a reading nearer the weight of
/// another instrument seen in the tray, and the run delivers with no wrong delivery.
#[test]
fn a_pick_that_took_the_instrument_beside_its_target_is_put_back() {
    let doc = default_fetch_run(176);
    assert_eq!(doc["wrong_deliveries"], serde_json::json!([]), "{doc}");
    assert_eq!(doc["status"], "success", "{doc}");
}

/// #34 (8), under our harsher profile: run 143 delivered needle-holder-mayo-hegar (58 g, its code
/// unreadable, so identify never saw it) as scissors-mayo (54 g): the magnet took the
/// neighbour and 58 g passed the 30 % tolerance. The tolerance is now 5 % (at least 3 g).
#[test]
fn a_neighbour_identify_could_not_see_is_told_by_its_weight() {
    let doc = fetch_run(143, "faults/harsh.yaml");
    assert_eq!(doc["wrong_deliveries"], serde_json::json!([]), "{doc}");
}

#[test]
fn a_robot_whose_heading_drifted_corrects_itself_at_the_bins_before_it_lets_go() {
    // Singulate, seed 56 of the default study: the heading sensor drifted, the estimate ended
    // 0.3 m from the truth across the corridor (past what the running wall matching trusts),
    // and clamp-kelly fell on the floor beside the sorting bins. At each goal the sonars are
    // now held to the map first.
    let doc = mission_run("missions/singulate.yaml", 56, "faults/default.yaml");
    assert_eq!(doc["status"], "success", "{doc}");
    assert_eq!(doc["wrong_deliveries"], serde_json::json!([]), "{doc}");
    // Seed 106: at the exception bin two sonars saw walls other than the ones the estimate
    // predicted, and two readings fit any shift exactly; the correction sent the robot 0.48 m
    // off and an instrument fell on the floor. Walls in two directions now take three.
    let doc = mission_run("missions/singulate.yaml", 106, "faults/default.yaml");
    assert_eq!(doc["wrong_deliveries"], serde_json::json!([]), "{doc}");
}

/// `errand run MISSION --seed S --faults PROFILE --json`, its JSON summary.
fn mission_run(mission: &str, seed: u64, profile: &str) -> serde_json::Value {
    let dir = scratch();
    let m = root().join(mission);
    let faults = root().join(profile);
    let seed = seed.to_string();
    let args = [
        "run",
        m.to_str().unwrap(),
        "--seed",
        &seed,
        "--faults",
        faults.to_str().unwrap(),
        "--json",
    ];
    json(&errand(dir.path(), &args))
}

/// Run `seed` of the default fetch study (`errand run missions/fetch.yaml --seed S --faults
/// faults/default.yaml --json`), its JSON summary.
fn default_fetch_run(seed: u64) -> serde_json::Value {
    fetch_run(seed, "faults/default.yaml")
}

/// Run `seed` of a fetch study under the fault profile `profile`, its JSON summary.
fn fetch_run(seed: u64, profile: &str) -> serde_json::Value {
    mission_run("missions/fetch.yaml", seed, profile)
}
