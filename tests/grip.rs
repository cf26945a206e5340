//! Picking and delivering end to end in the simulator, and the simulated gripper's physics
//! through the `Robot` trait: contact, calibrated current, load cell, residual magnetism.

mod support;
use support::root;

use std::sync::Arc;
use std::time::Duration;

use errand::robot::Robot;
use errand::session::{RunConfig, Summary, dry_run};
use errand::sim::{Scenario, SimRobot, Station};
use errand::world::Ward;

fn ward() -> Arc<Ward> {
    Arc::new(Ward::load(&root().join("locations.yaml")).unwrap())
}

fn run(mission: &str, params: &[(&str, &str)], scenario: Scenario, seed: u64) -> Summary {
    let specs = errand::actions::declared::<()>().specs();
    let mut tree = errand::mission::load_in(&root().join(mission), &specs, &ward()).unwrap();
    let params: Vec<(String, String)> = params
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    errand::mission::apply_params(&mut tree, &params).unwrap();
    let cfg = RunConfig {
        seed,
        max_time: Duration::from_secs(4 * 3600),
        ..RunConfig::default()
    };
    dry_run(&tree, ward(), scenario, cfg, |_| {}).unwrap().0
}

fn kind_of(id: &str) -> String {
    let w = ward();
    w.library
        .as_ref()
        .unwrap()
        .instrument(id)
        .unwrap()
        .kind
        .clone()
}

#[test]
fn fetch_digs_the_mayo_scissors_out_and_delivers_them_to_or_3() {
    let s = run("missions/fetch.yaml", &[], Scenario::default(), 1);
    assert!(s.ok(), "{:?}", s.failure);
    let last = s.delivered.last().unwrap();
    assert_eq!(
        (last.id.as_str(), last.to.as_str(), last.bin.as_str()),
        ("scissors-mayo", "or_3", "scissors")
    );
    // It was buried: others were set aside first, at staging, and only there.
    assert!(s.delivered.len() > 1);
    assert!(
        s.delivered[..s.delivered.len() - 1]
            .iter()
            .all(|d| d.to == "staging" && d.bin.is_empty())
    );
    // The simulator agrees: what the robot says it put down is where it really landed.
    assert_eq!(s.true_drops.len(), s.delivered.len());
    for (said, truth) in s.delivered.iter().zip(&s.true_drops) {
        assert_eq!(
            (&said.id, &said.to, &said.bin),
            (&truth.id, &truth.location, &truth.bin)
        );
    }
    assert_eq!(s.magnet_a, 0.0);
}

#[test]
fn singulate_clears_the_tray_into_the_bins_for_each_kind() {
    let s = run("missions/singulate.yaml", &[], Scenario::default(), 3);
    assert!(s.ok(), "{:?}", s.failure);
    assert_eq!(
        s.true_drops.len(),
        16,
        "every instrument of the library left the tray"
    );
    for d in &s.true_drops {
        assert_eq!(d.location, "sorting");
        assert_eq!(d.bin, kind_of(&d.id), "{} in the wrong bin", d.id);
    }
    let tally: usize = s.bins().values().sum();
    assert_eq!(tally, 16);
    assert!(s.picks.iter().all(|p| p.attempts >= 1));
}

#[test]
fn a_dead_magnet_ends_the_mission_cleanly_with_the_cause() {
    let sc = Scenario::load(&root().join("scenarios/dead_magnet.yaml")).unwrap();
    let s = run("missions/fetch.yaml", &[("item", "forceps-adson")], sc, 1);
    assert!(!s.ok());
    // The first cause: the take branch's pick (the dig branch then finds nothing on it).
    let f = s.cause().unwrap().clone();
    assert!(f.path.ends_with("pick[1]"), "{}", f.path);
    assert!(
        f.reason.contains("load cell read 0 g")
            && f.reason.contains("after 2 attempts on forceps-adson"),
        "{}",
        f.reason
    );
    assert_eq!(s.magnet_a, 0.0, "the magnet was left on");
    assert!(s.true_drops.is_empty());
}

#[test]
fn restock_delivers_one_of_each_kind_to_every_operating_room() {
    let s = run("missions/restock.rhai", &[], Scenario::default(), 1);
    assert!(s.ok(), "{:?}", s.failure);
    let bins = s.bins();
    for or in ["or_1", "or_2", "or_3"] {
        for kind in ["scissors", "forceps", "clamp"] {
            assert_eq!(bins.get(&format!("{or}/{kind}")), Some(&1), "{bins:?}");
        }
    }
}

/// A robot at the central supply with one instrument in its tray, straight under the camera.
fn robot_at_tray(id: &str, yaml_extra: &str) -> (SimRobot, Arc<Ward>) {
    let ward = ward();
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("s.yaml");
    std::fs::write(
        &p,
        format!("scenario: one\nstart: central_supply\n{yaml_extra}trays:\n  central_supply:\n    - {{ id: {id}, side: front, at: [800, 600, 0.0], z: 1 }}\n"),
    )
    .unwrap();
    let sc = Scenario::load(&p).unwrap();
    let trays = errand::sim::trays_for(&ward, &sc, 1).unwrap();
    let start = ward.location("central_supply").unwrap().pose;
    let stations = ward
        .locations
        .iter()
        .map(|l| Station {
            name: l.name.clone(),
            pose: l.pose,
            bins: l.bins.clone(),
        })
        .collect();
    let faults = sc.faults.grip.clone();
    let r = SimRobot::new(ward.map.clone(), start, sc, 1)
        .with_trays(ward.library.clone().unwrap(), trays)
        .with_stations(stations)
        .with_grip_faults(faults);
    (r, ward)
}

/// Moves the gripper to `to` (or until it stops), ticking the simulator.
fn arm_to(r: &mut SimRobot, to: [f64; 3]) {
    r.move_arm(to).unwrap();
    for _ in 0..200 {
        r.advance(Duration::from_millis(50));
    }
}

#[test]
fn the_gripper_needs_contact_and_current_and_releases_only_with_the_waveform() {
    // The scalpel handle's label pad is its template's grip point: where its pose puts it.
    let (mut r, ward) = robot_at_tray(
        "scalpel-handle-3",
        "faults: { slip: 0.0, stick_abrupt: 1.0 }\n",
    );
    let lib = ward.library.clone().unwrap();
    let inst = lib.instrument("scalpel-handle-3").unwrap();
    let side = &inst.sides[0];
    let pose = errand::vision::geometry::Pose4 {
        x: 800.0,
        y: 600.0,
        angle: 0.0,
        scale: 1.0,
    };
    let px =
        errand::vision::geometry::Affine::from_pose(&pose, side.center()).apply(side.grip.unwrap());
    let cam = r.geometry().camera.clone().unwrap();
    let [x, y] = cam.to_robot(px);
    // Down onto it: contact at one instrument's thickness.
    arm_to(&mut r, [x, y, 0.08]);
    arm_to(&mut r, [x, y, -0.01]);
    assert!(r.contact_force() > 2.0);
    let z = r.arm_position().unwrap()[2];
    assert!(
        (z - errand::sim::THICKNESS_M).abs() < 1e-9,
        "stopped at {z}"
    );
    // Too little current holds nothing.
    r.set_magnet(0.5 * inst.magnet_current_a);
    arm_to(&mut r, [x, y, 0.08]);
    assert_eq!(r.load_cell(), 0.0);
    r.set_magnet(0.0);
    for _ in 0..10 {
        r.advance(Duration::from_millis(50));
    }
    // The calibrated current lifts it: the load cell reads its weight.
    arm_to(&mut r, [x, y, -0.01]);
    r.set_magnet(inst.magnet_current_a);
    arm_to(&mut r, [x, y, 0.08]);
    assert_eq!(r.load_cell(), inst.weight_g);
    assert_eq!(r.holding(), vec!["scalpel-handle-3".to_string()]);
    // Cut abruptly, residual magnetism keeps it (this scenario: always).
    r.set_magnet(0.0);
    for _ in 0..10 {
        r.advance(Duration::from_millis(50));
    }
    assert_eq!(r.holding().len(), 1, "an abrupt cut released it");
    // The demagnetizing waveform lets it go, back into the tray under the gripper.
    let cfg = errand::grip::GripConfig::default();
    let rel = errand::grip::Release::new(inst.magnet_current_a, 0.0, &cfg);
    let mut t = 0.0;
    while !rel.step(&mut r, t) {
        r.advance(Duration::from_millis(50));
        t += 0.05;
    }
    for _ in 0..10 {
        r.advance(Duration::from_millis(50));
    }
    assert!(r.holding().is_empty(), "the waveform did not release it");
    assert_eq!(r.load_cell(), 0.0);
    assert_eq!(
        r.trays()[0].tray.placed.len(),
        1,
        "it went back into the tray"
    );
}

#[test]
fn too_much_current_drags_the_instrument_beneath_along() {
    let ward = ward();
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("s.yaml");
    // Two scalpel handles crossed at their label pads, the no. 4 on top.
    std::fs::write(
        &p,
        "scenario: two\nstart: central_supply\nfaults: { slip: 0.0 }\ntrays:\n  central_supply:\n    - { id: scalpel-handle-3, side: front, at: [800, 600, 0.0], z: 1 }\n    - { id: scalpel-handle-4, side: front, at: [800, 600, 1.5708], z: 2 }\n",
    )
    .unwrap();
    let sc = Scenario::load(&p).unwrap();
    let trays = errand::sim::trays_for(&ward, &sc, 1).unwrap();
    let start = ward.location("central_supply").unwrap().pose;
    let mut r = SimRobot::new(ward.map.clone(), start, sc, 1)
        .with_trays(ward.library.clone().unwrap(), trays);
    let lib = ward.library.clone().unwrap();
    let top = lib.instrument("scalpel-handle-4").unwrap();
    let under = lib.instrument("scalpel-handle-3").unwrap();
    let cam = r.geometry().camera.clone().unwrap();
    let [x, y] = cam.to_robot([800.0, 600.0]);
    arm_to(&mut r, [x, y, 0.08]);
    arm_to(&mut r, [x, y, -0.01]);
    // Two instruments thick where they cross.
    assert!((r.arm_position().unwrap()[2] - 2.0 * errand::sim::THICKNESS_M).abs() < 1e-9);
    r.set_magnet((2.0 * top.magnet_current_a).min(2.0));
    arm_to(&mut r, [x, y, 0.08]);
    assert_eq!(
        r.load_cell(),
        top.weight_g + under.weight_g,
        "{:?}",
        r.holding()
    );
}

/// A scenario from YAML text.
fn scenario(text: &str) -> Scenario {
    let p_tmp = tempfile::tempdir().unwrap();
    let p = p_tmp.path().join("file.yaml");
    std::fs::write(&p, text).unwrap();
    let s = Scenario::load(&p).unwrap();
    let _ = std::fs::remove_file(&p);
    s
}

/// A shipped mission with `from` replaced by `to` in its text, loaded against the demo ward.
fn edited(mission: &str, from: &str, to: &str) -> errand::bt::Tree {
    let specs = errand::actions::declared::<()>().specs();
    let text = std::fs::read_to_string(root().join(mission)).unwrap();
    assert!(text.contains(from), "{mission} has no `{from}`");
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("edited.yaml");
    std::fs::write(&path, text.replace(from, to)).unwrap();
    errand::mission::load_in(&path, &specs, &ward()).unwrap()
}

#[test]
fn a_pick_looks_with_the_gripper_camera_and_aims_where_the_arm_truly_goes() {
    let offset = scenario("scenario: arm_offset\narm_offset: [0.012, -0.008]\n");
    let cfg = || RunConfig {
        max_time: Duration::from_secs(3600),
        trace: Some(errand::trace::Trace::memory()),
        ..RunConfig::default()
    };
    // Without the look (in either branch), picks at the tray camera's coordinates land 14 mm
    // off: the forceps are never held.
    let mut blind = edited(
        "missions/lib/take.yaml",
        "- pick: { attempts: 2 }",
        "- pick: { attempts: 2, look: false }",
    );
    errand::mission::apply_params(
        &mut blind,
        &[
            ("item".into(), "forceps-adson".into()),
            ("from".into(), "central_supply".into()),
        ],
    )
    .unwrap();
    let (plain, _, _) = dry_run(&blind, ward(), offset.clone(), cfg(), |_| {}).unwrap();
    assert!(!plain.ok());
    assert!(
        plain
            .picks
            .iter()
            .filter(|p| p.id == "forceps-adson")
            .all(|p| !p.ok),
        "{:?}",
        plain.picks
    );
    // With it (the default), the first pick measures the arm's error and aims there: held at
    // the first attempt, delivered, truly in the forceps bin.
    let specs = errand::actions::declared::<()>().specs();
    let mut looking =
        errand::mission::load_in(&root().join("missions/fetch.yaml"), &specs, &ward()).unwrap();
    errand::mission::apply_params(&mut looking, &[("item".into(), "forceps-adson".into())])
        .unwrap();
    let (s, _, trace) = dry_run(&looking, ward(), offset.clone(), cfg(), |_| {}).unwrap();
    assert!(s.ok(), "{:?}", s.failure);
    assert_eq!(s.picks.len(), 1, "{:?}", s.picks);
    assert_eq!(s.picks[0].attempts, 1);
    assert_eq!(
        s.true_drops
            .iter()
            .map(|d| (d.id.as_str(), d.location.as_str(), d.bin.as_str()))
            .collect::<Vec<_>>(),
        [("forceps-adson", "or_3", "forceps")]
    );
    let note = trace
        .unwrap()
        .events()
        .iter()
        .find_map(|e| {
            e.text
                .clone()
                .filter(|t| t.starts_with("the gripper camera sees"))
        })
        .expect("the look notes what it measured");
    // "the arm 12.0 mm ahead, 8.0 mm right of where it reports": within half a millimetre.
    let mm: Vec<f64> = note
        .split(" mm ")
        .filter_map(|part| part.rsplit(' ').next()?.parse().ok())
        .collect();
    assert!(
        note.contains("ahead") && note.contains("right") && mm.len() >= 2,
        "{note}"
    );
    assert!(
        (mm[0] - 12.0).abs() < 0.5 && (mm[1] - 8.0).abs() < 0.5,
        "{note}"
    );
}

#[test]
fn align_corrects_an_arm_out_of_calibration() {
    let offset = scenario("scenario: arm_offset\narm_offset: [0.012, -0.008]\n");
    // Servoing onto the forceps' code first, by either law: picked, delivered, truly in the
    // forceps bin.
    let specs = errand::actions::declared::<()>().specs();
    let text = std::fs::read_to_string(root().join("missions/fetch_aligned.yaml")).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    for mode in ["ibvs", "set"] {
        let path = tmp.path().join(format!("fetch_aligned_{mode}.yaml"));
        std::fs::write(
            &path,
            text.replace("- align: {}", &format!("- align: {{ mode: {mode} }}")),
        )
        .unwrap();
        let tree = errand::mission::load_in(&path, &specs, &ward());
        let _ = std::fs::remove_file(&path);
        let tree = tree.unwrap();
        let cfg = RunConfig {
            max_time: Duration::from_secs(3600),
            trace: Some(errand::trace::Trace::memory()),
            ..RunConfig::default()
        };
        let (s, _, trace) = dry_run(&tree, ward(), offset.clone(), cfg, |_| {}).unwrap();
        assert!(s.ok(), "{mode}: {:?}", s.failure);
        assert_eq!(s.true_drops.len(), 1);
        assert_eq!(
            (
                s.true_drops[0].id.as_str(),
                s.true_drops[0].location.as_str(),
                s.true_drops[0].bin.as_str()
            ),
            ("forceps-adson", "or_3", "forceps")
        );
        // The correction the servo found is the arm's error, turned round, within 1.5 mm.
        let note = trace
            .unwrap()
            .events()
            .iter()
            .find_map(|e| e.text.clone().filter(|t| t.starts_with("aligned on")))
            .expect("align notes its correction");
        let moved: Vec<f64> = note
            .split("moved by (")
            .nth(1)
            .and_then(|r| r.split(") mm").next())
            .unwrap()
            .split(", ")
            .map(|v| v.parse().unwrap())
            .collect();
        assert!(
            (moved[0] + 12.0).abs() < 1.5 && (moved[1] - 8.0).abs() < 1.5,
            "{mode}: {note}"
        );
    }
}

#[test]
fn detect_circles_finds_the_finger_rings_of_scissors() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let mission = dir.join("rings.yaml");
    std::fs::write(
        &mission,
        "mission: rings\ntree:\n  sequence:\n    - navigate: { to: central_supply }\n    - identify: { item: scissors-iris }\n    - detect_circles: { within: 0.09, min_r: 8, max_r: 40, expect: 2 }\n    - condition: \"circles.len() >= 2 && circles[0].r_m > 0.003 && circles[0].r_m < 0.008\"\n",
    )
    .unwrap();
    let specs = errand::actions::declared::<()>().specs();
    let tree = errand::mission::load_in(&mission, &specs, &ward()).unwrap();
    let cfg = RunConfig {
        max_time: Duration::from_secs(600),
        ..RunConfig::default()
    };
    let (s, _, _) = dry_run(&tree, ward(), Scenario::default(), cfg, |_| {}).unwrap();
    assert!(s.ok(), "{:?}", s.failure);
}

/// `fetch.yaml` with `on_halt:` set, stopped by `--max-time` a minute in: the robot has picked
/// the first instrument lying on the scissors and is carrying it to staging.
fn fetch_halted_while_carrying(on_halt: Option<&str>) -> Summary {
    let text = std::fs::read_to_string(root().join("missions/fetch.yaml")).unwrap();
    let text = match on_halt {
        Some(p) => text.replacen("tree:", &format!("on_halt: {p}\ntree:"), 1),
        None => text,
    };
    let specs = errand::actions::declared::<()>().specs();
    let name = root().join("missions/fetch_on_halt.yaml");
    let template = errand::mission::load_text(&name.to_string_lossy(), &text, &specs).unwrap();
    let tree = errand::mission::prepare(&template, &ward(), &[]).unwrap();
    let cfg = RunConfig {
        max_time: Duration::from_secs(60),
        ..RunConfig::default()
    };
    dry_run(&tree, ward(), Scenario::default(), cfg, |_| {})
        .unwrap()
        .0
}

#[test]
fn a_halted_run_holds_what_it_carries_by_default_and_says_so() {
    let s = fetch_halted_while_carrying(None);
    assert!(!s.ok());
    let held = s.held.as_ref().expect("still held");
    assert_eq!(held.from, "central_supply");
    // Nothing fell: the magnet is on, the simulator's truth agrees.
    assert!(s.true_drops.is_empty(), "{:?}", s.true_drops);
    assert!(s.magnet_a > 0.5, "{}", s.magnet_a);
    let text = s.to_string();
    assert!(
        text.contains(&format!("HOLDING {}", held.instance)),
        "{text}"
    );
    assert!(text.contains("on_halt: hold"), "{text}");
    let doc = s.json();
    assert_eq!(doc["held"]["id"], held.id.as_str());
    assert_eq!(doc["true_drops"], serde_json::json!([]));
    // The same with the policy written out.
    let s2 = fetch_halted_while_carrying(Some("hold"));
    assert_eq!(s2.held, s.held);
}

#[test]
fn carry_to_takes_a_held_instrument_to_the_safe_place_and_puts_it_down() {
    let s = fetch_halted_while_carrying(Some("{ carry_to: staging }"));
    assert!(!s.ok());
    assert!(s.held.is_none());
    let last = s.delivered.last().unwrap();
    assert_eq!((last.to.as_str(), last.on_halt), ("staging", true));
    // It truly landed there, and the magnet is off.
    assert!(
        s.true_drops
            .iter()
            .any(|l| l.id == last.id && l.location == "staging"),
        "{:?}",
        s.true_drops
    );
    assert_eq!(s.magnet_a, 0.0);
    assert!(s.to_string().contains("on_halt: carried"), "{s}");
    assert!(s.sim_time_s > 60.0, "carrying took time: {}", s.sim_time_s);
}

#[test]
fn release_lets_go_where_the_robot_is_and_the_summary_says_where() {
    let s = fetch_halted_while_carrying(Some("release"));
    assert!(s.held.is_none());
    let last = s.delivered.last().unwrap();
    assert_eq!((last.to.as_str(), last.on_halt), ("", true));
    assert!(
        s.true_drops
            .iter()
            .any(|l| l.id == last.id && l.location.is_empty()),
        "{:?}",
        s.true_drops
    );
    assert!(s.to_string().contains("between locations"), "{s}");
    assert_eq!(s.json()["true_drops"][0]["location"], "");
}

#[test]
fn on_halt_is_checked_where_it_is_written() {
    let specs = errand::actions::declared::<()>().specs();
    for (policy, says) in [
        ("drop", "`on_halt` is `hold`, `release` or"),
        ("{ carry_to: 3 }", "`carry_to` needs a location name"),
    ] {
        let text = format!("mission: m\non_halt: {policy}\ntree:\n  wait: 1s\n");
        let e = errand::mission::load_text("m.yaml", &text, &specs).unwrap_err();
        assert!(e[0].message.contains(says), "{}", e[0].message);
        assert_eq!(e[0].line_col().unwrap().0, 2);
    }
    // A safe place the ward does not have is refused by the ward check.
    let text = "mission: m\non_halt: { carry_to: roof }\ntree:\n  wait: 1s\n";
    let t = errand::mission::load_text("m.yaml", text, &specs).unwrap();
    let e = errand::mission::prepare(&t, &ward(), &[]).unwrap_err();
    assert!(e[0].message.contains("roof"), "{}", e[0].message);
}

/// #34 (3): an instrument that stays stuck after the waveform is released again, stronger and
/// with a small shake, up to `releases` times; the trace says which release freed it, and one
/// still stuck after them all fails the delivery with the count. With `stick` 0.5 (and a repeat
/// freeing it only half the time, sim::gripper::REPEAT_STICK) some runs need a repeat and about
/// one in eight fails.
#[test]
fn a_stuck_instrument_is_released_again_stronger_before_the_delivery_fails() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.yaml");
    std::fs::write(
        &p,
        "scenario: sticky\nstart: central_supply\nfaults: { slip: 0.0, stick: 0.5 }\ntrays:\n  central_supply:\n    - { id: forceps-adson, side: front, at: [800, 600, 0.0], z: 1 }\n",
    )
    .unwrap();
    let m = dir.path().join("m.yaml");
    std::fs::write(
        &m,
        "mission: one\ntree:\n  sequence:\n    - identify: { item: forceps-adson }\n    - pick: {}\n    - navigate: { to: or_3 }\n    - deliver: { at: or_3 }\n",
    )
    .unwrap();
    let specs = errand::actions::declared::<()>().specs();
    let tree = errand::mission::load_in(&m, &specs, &ward()).unwrap();
    let (mut freed_again, mut failed, mut first_time) = (0, 0, 0);
    for seed in 1..=24 {
        let cfg = RunConfig {
            seed,
            trace: Some(errand::trace::Trace::memory()),
            ..RunConfig::default()
        };
        let sc = Scenario::load(&p).unwrap();
        let end = errand::session::dry_run(&tree, ward(), sc, cfg, |_| {}).unwrap();
        let (s, trace) = (end.0, end.2.unwrap());
        let again = trace.events().iter().any(|e| {
            e.text
                .as_deref()
                .is_some_and(|t| t.contains("freed by release"))
        });
        if s.ok() {
            if again {
                freed_again += 1;
            } else {
                first_time += 1;
            }
            assert_eq!(s.true_drops.len(), 1, "seed {seed}");
            assert_eq!(s.true_drops[0].location, "or_3", "seed {seed}");
        } else {
            let f = s.failure.unwrap();
            assert!(
                f.reason.contains("stuck to the magnet") && f.reason.contains("after 3 releases"),
                "seed {seed}: {f:?}"
            );
            failed += 1;
        }
    }
    assert!(
        first_time > 0 && freed_again > 0,
        "{first_time} freed at once, {freed_again} by a repeat, {failed} failed"
    );
    assert!(
        failed <= 8,
        "{failed} of 24 failed: more than a repeat should leave"
    );
}

/// #34 (8): deliveries are checked against the simulator's truth: none is wrong in a good run,
/// and each kind of contradiction is named (another bin, another instrument, a fall where
/// nothing was put down, one counted that never left the gripper).
#[test]
fn a_delivery_the_truth_contradicts_is_named() {
    let s = run("missions/fetch.yaml", &[], Scenario::default(), 1);
    assert!(s.ok(), "{:?}", s.failure);
    assert!(
        s.wrong_deliveries().is_empty(),
        "{:?}",
        s.wrong_deliveries()
    );
    let last = s.true_drops.len() - 1;

    let mut bin = s.clone();
    bin.true_drops[last].bin = "clamp".into();
    let w = bin.wrong_deliveries();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains(
            "scissors-mayo was to go to or_3, scissors bin but landed at or_3, clamp bin"
        ),
        "{w:?}"
    );

    let mut other = s.clone();
    other.true_drops[last].id = "clamp-kelly".into();
    let w = other.wrong_deliveries();
    assert!(
        w.iter()
            .any(|x| x.contains("where errand put down scissors-mayo")),
        "{w:?}"
    );

    let mut fell = s.clone();
    fell.true_drops.push(errand::robot::truth::Landing {
        id: "forceps-adson".into(),
        location: String::new(),
        bin: String::new(),
    });
    let w = fell.wrong_deliveries();
    assert_eq!(
        w,
        vec!["forceps-adson fell on the floor, where errand put nothing down".to_string()]
    );

    let mut kept = s.clone();
    kept.true_drops.pop();
    let w = kept.wrong_deliveries();
    assert!(
        w[0].contains(
            "scissors-mayo was counted as put down at or_3, scissors bin but never left the gripper"
        ),
        "{w:?}"
    );
}

#[test]
fn singulate_sets_aside_what_it_cannot_read_and_clears_the_tray() {
    // Three codes in ten smudged past reading: before the exception bin, `singulate` stopped
    // with them in the tray.
    let s = run("missions/singulate.yaml", &[], smudged(), 1);
    assert!(s.ok(), "{:?}", s.failure);
    assert!(
        s.wrong_deliveries().is_empty(),
        "{:?}",
        s.wrong_deliveries()
    );
    let aside: Vec<_> = s
        .delivered
        .iter()
        .filter(|d| d.set_aside.is_some())
        .collect();
    assert!(!aside.is_empty(), "{:?}", s.delivered);
    for d in &aside {
        assert_eq!(
            (d.id.as_str(), d.to.as_str(), d.set_aside.as_deref()),
            ("unknown", "exceptions", Some("no readable code"))
        );
    }
    // By the simulator's truth, the tray is empty: every instrument in the bin of its kind at
    // sorting or in the exception bin, as many in it as errand set aside.
    let trays = errand::sim::trays_for(&ward(), &smudged(), 1).unwrap();
    let in_tray = trays
        .iter()
        .find(|t| t.location == "central_supply")
        .map(|t| t.tray.placed.len())
        .unwrap();
    assert_eq!(s.true_drops.len(), in_tray);
    let mut at_exceptions = 0;
    for d in &s.true_drops {
        if d.location == "exceptions" {
            at_exceptions += 1;
        } else {
            assert_eq!(
                (d.location.as_str(), d.bin.clone()),
                ("sorting", kind_of(&d.id))
            );
        }
    }
    assert_eq!(at_exceptions, aside.len());
    let text = s.to_string();
    assert!(
        text.contains("set aside an unidentified instrument at exceptions: no readable code"),
        "{text}"
    );
}

/// Three codes in ten smudged past reading, and no slips.
fn smudged() -> Scenario {
    scenario("scenario: smudged\nfaults: { smudge: 0.3, slip: 0.0 }\n")
}

/// The mission `text`, written to `path`, dry-run in the demo ward with no faults.
fn run_text(path: &std::path::Path, text: &str) -> Summary {
    let specs = errand::actions::declared::<()>().specs();
    std::fs::write(path, text).unwrap();
    let tree = errand::mission::load_in(path, &specs, &ward()).unwrap();
    let cfg = RunConfig {
        max_time: Duration::from_secs(3600),
        ..RunConfig::default()
    };
    dry_run(&tree, ward(), Scenario::default(), cfg, |_| {})
        .unwrap()
        .0
}

#[test]
fn set_aside_is_refused_anywhere_but_an_exception_bin() {
    let tmp = tempfile::tempdir().unwrap();
    let s = run_text(
        &tmp.path().join("aside.yaml"),
        "mission: aside\ntree:\n  sequence:\n    - navigate: { to: central_supply }\n    - identify: {}\n    - pick: {}\n    - navigate: { to: staging }\n    - set_aside: { reason: looks damaged }\n",
    );
    let f = s.failure.expect("set_aside at staging fails");
    assert!(
        f.reason
            .contains("staging is a staging location, not an exception bin"),
        "{}",
        f.reason
    );
    // Still holding it: nothing was put down.
    assert!(s.held.is_some());
    assert!(s.true_drops.is_empty(), "{:?}", s.true_drops);
}

#[test]
fn errands_library_fetches_from_a_mission_anywhere_in_one_line() {
    let specs = errand::actions::declared::<()>().specs();
    let tmp = tempfile::tempdir().unwrap();
    // A technician's own mission, in a directory of its own, outside the ward.
    let path = tmp.path().join("mine.yaml");
    let s = run_text(
        &path,
        "mission: mine\ntree:\n  sequence:\n    - subtree: { file: \"errand:take\", params: { item: forceps-adson, from: sterile_store } }\n    - navigate: or_2\n    - deliver: { at: or_2 }\n",
    );
    assert!(s.ok(), "{:?}", s.failure);
    assert_eq!(
        s.true_drops
            .iter()
            .map(|d| (d.id.as_str(), d.location.as_str(), d.bin.as_str()))
            .collect::<Vec<_>>(),
        [("forceps-adson", "or_2", "forceps")]
    );
    // A name the library does not have: where it is named, with the name it has.
    std::fs::write(
        &path,
        "mission: mine\ntree:\n  subtree: { file: \"errand:takee\", params: { item: forceps-adson, from: sterile_store } }\n",
    )
    .unwrap();
    let Err(diags) = errand::mission::load_in(&path, &specs, &ward()) else {
        panic!("errand:takee loaded");
    };
    let text = format!("{diags:?}");
    assert!(
        text.contains("errand's library has no subtree `takee`")
            && text.contains("did you mean `errand:take`?"),
        "{text}"
    );
}

/// A mission text run on a scenario text, in a temp dir.
fn run_on(mission: &str, scenario_text: &str, seed: u64) -> Summary {
    let specs = errand::actions::declared::<()>().specs();
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("m.yaml");
    std::fs::write(&path, mission).unwrap();
    let tree = errand::mission::load_in(&path, &specs, &ward()).unwrap();
    let cfg = RunConfig {
        seed,
        max_time: Duration::from_secs(3600),
        ..RunConfig::default()
    };
    dry_run(&tree, ward(), scenario(scenario_text), cfg, |_| {})
        .unwrap()
        .0
}

#[test]
fn the_gripper_camera_catches_a_magnet_that_took_the_neighbour_the_load_cell_cannot_tell() {
    // Mayo scissors (54 g) with Metzenbaum scissors (53 g) lying beside them; the magnet always
    // takes the neighbour. The load cell passes both: only the picture tells them apart.
    let sc = "scenario: neighbour\nstart: central_supply\nfaults: { neighbour: 1 }\ntrays:\n  central_supply:\n    - { id: scissors-mayo, side: front, at: [800, 600, 0.0], z: 1 }\n    - { id: scissors-metzenbaum, side: front, at: [800, 655, 3.1416], z: 1 }\n";
    let mission = |verify: &str| {
        format!(
            "mission: take_mayo\ntree:\n  sequence:\n    - identify: {{ item: scissors-mayo }}\n    - pick: {{ attempts: 1, verify: {verify} }}\n    - navigate: {{ to: or_3 }}\n    - deliver: {{ at: or_3 }}\n"
        )
    };
    // Unchecked, the wrong instrument goes to the theatre as the Mayo scissors.
    let blind = run_on(&mission("false"), sc, 1);
    assert!(
        !blind.wrong_deliveries().is_empty(),
        "without the camera's check the neighbour is delivered: {:?} {:?}",
        blind.delivered,
        blind.failure
    );
    // Checked: put back, the pick fails with what the camera saw, nothing delivered. (A second
    // attempt would take the Mayo scissors: the Metzenbaum, put back, lands on them.)
    let seen = run_on(&mission("true"), sc, 1);
    assert!(seen.wrong_deliveries().is_empty(), "{:?}", seen.delivered);
    assert!(seen.delivered.is_empty(), "{:?}", seen.delivered);
    let f = seen.failure.expect("the pick fails");
    assert!(
        f.reason.contains("the gripper camera") && f.reason.contains("scissors-metzenbaum"),
        "{}",
        f.reason
    );
    // Without the fault the same pick passes the check and delivers.
    let ok = run_on(
        &mission("true"),
        &sc.replace("faults: { neighbour: 1 }\n", ""),
        1,
    );
    assert!(ok.ok(), "{:?}", ok.failure);
    assert_eq!(ok.delivered.len(), 1);
    assert!(ok.wrong_deliveries().is_empty());
}

#[test]
fn verify_checks_what_the_magnet_holds_after_the_pick() {
    let sc = "scenario: held\nstart: central_supply\ntrays:\n  central_supply:\n    - { id: scissors-mayo, side: front, at: [800, 600, 0.0], z: 1 }\n";
    // Verified at the tray and again at the theatre, before it is delivered.
    let s = run_on(
        "mission: verified\ntree:\n  sequence:\n    - identify: { item: scissors-mayo }\n    - pick: {}\n    - verify: {}\n    - navigate: { to: or_3 }\n    - verify: {}\n    - deliver: { at: or_3 }\n",
        sc,
        1,
    );
    assert!(s.ok(), "{:?}", s.failure);
    // Nothing held: a clear failure.
    let s = run_on(
        "mission: nothing\ntree:\n  sequence:\n    - verify: {}\n",
        sc,
        1,
    );
    let f = s.failure.expect("nothing to verify");
    assert!(f.reason.contains("holds nothing"), "{}", f.reason);
    // Picked without the camera's look: nothing to compare with, said so.
    let s = run_on(
        "mission: unseen\ntree:\n  sequence:\n    - identify: { item: scissors-mayo }\n    - pick: { verify: false }\n    - verify: {}\n",
        sc,
        1,
    );
    let f = s.failure.expect("nothing to compare with");
    assert!(f.reason.contains("nothing to compare with"), "{}", f.reason);
}
