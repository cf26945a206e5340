//! Dry runs in the simulator: the safety invariants over many seeds, avoidance scenarios, a
//! door blocked for good, determinism.

mod support;
use support::root;

use std::sync::Arc;
use std::time::Duration;

use errand::bt::Status;
use errand::session::{RunConfig, Summary, dry_run};
use errand::sim::Scenario;
use errand::trace::Trace;
use errand::world::Ward;

fn ward() -> Arc<Ward> {
    Arc::new(Ward::load(&root().join("locations.yaml")).unwrap())
}

fn scenario(name: &str) -> Scenario {
    Scenario::load(&root().join("scenarios").join(name)).unwrap()
}

fn mission(yaml: &str) -> errand::bt::Tree {
    let specs = errand::actions::declared::<()>().specs();
    errand::mission::load_text("m.yaml", yaml, &specs).unwrap()
}

fn run(
    tree: &errand::bt::Tree,
    ward: &Arc<Ward>,
    sc: Scenario,
    seed: u64,
) -> (Summary, errand::session::RunLog) {
    let cfg = RunConfig {
        seed,
        max_time: Duration::from_secs(1800),
        ..RunConfig::default()
    };
    let (s, log, _) = dry_run(tree, ward.clone(), sc, cfg, |_| {}).unwrap();
    (s, log)
}

/// The true trajectory never enters an occupied or unknown map cell.
fn stays_on_free_floor(ward: &Ward, log: &errand::session::RunLog) {
    for &(x, y) in &log.truth {
        let c = ward.map.cell_at(x, y).expect("on the map");
        assert!(
            (0..50).contains(&ward.map.get(c)),
            "the robot's centre entered an occupied cell at ({x:.2}, {y:.2})"
        );
    }
}

fn ends_at(ward: &Ward, s: &Summary, location: &str) {
    let goal = ward.location(location).unwrap().pose;
    let err = (s.true_pose[0] - goal[0]).hypot(s.true_pose[1] - goal[1]);
    assert!(
        err < 0.25,
        "reported success, but the robot really ended {err:.3} m from {location}"
    );
}

#[test]
fn patrol_is_safe_and_ends_at_the_dock_over_many_seeds() {
    let ward = ward();
    let specs = errand::actions::declared::<()>().specs();
    let tree = errand::mission::load(&root().join("missions/patrol.yaml"), &specs).unwrap();
    for seed in 1..=8 {
        let (s, log) = run(&tree, &ward, Scenario::default(), seed);
        assert_eq!(s.status, Status::Success, "seed {seed}: {:?}", s.failure);
        assert_eq!(s.collisions, 0, "seed {seed}");
        stays_on_free_floor(&ward, &log);
        ends_at(&ward, &s, "dock");
        assert!(s.distance_m > 30.0, "seed {seed}: {}", s.distance_m);
    }
}

#[test]
fn avoidance_scenarios_succeed_without_touching_anything() {
    let ward = ward();
    let tree = mission("mission: m\ntree:\n  navigate: or_3\n");
    for sc in [
        "cart_in_corridor.yaml",
        "person_crossing.yaml",
        "blocked_door.yaml",
    ] {
        for seed in 1..=4 {
            let (s, log) = run(&tree, &ward, scenario(sc), seed);
            assert_eq!(
                s.status,
                Status::Success,
                "{sc} seed {seed}: {:?}",
                s.failure
            );
            assert_eq!(s.collisions, 0, "{sc} seed {seed}");
            stays_on_free_floor(&ward, &log);
            ends_at(&ward, &s, "or_3");
            assert!(
                s.obstacles_met >= 1,
                "{sc} seed {seed}: the obstacle was never met"
            );
        }
    }
}

#[test]
fn a_door_blocked_for_good_fails_with_the_reason_and_does_not_spin() {
    let ward = ward();
    let tree = mission("mission: m\ntree:\n  navigate: or_1\n");
    for seed in 1..=3 {
        let (s, _) = run(&tree, &ward, scenario("or1_sealed.yaml"), seed);
        assert_eq!(s.status, Status::Failure);
        let f = s.failure.unwrap();
        assert!(f.reason.contains("no way through to or_1"), "{}", f.reason);
        // It waits its `wait:` (5 min) for the door to clear, then gives up.
        assert!(
            s.sim_time_s < 420.0,
            "gave up only after {} s",
            s.sim_time_s
        );
        assert_eq!(s.collisions, 0);
    }
}

#[test]
fn a_door_blocked_for_a_while_is_waited_out() {
    // The dock room's only door is blocked by a cleaning cart for the first 200 s.
    let ward = ward();
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("cart.yaml");
    std::fs::write(
        &path,
        "scenario: cart_at_the_door\nstart: dock\nobstacles:\n  - { name: cleaning cart, rect: [1.3, 4.95, 3.7, 5.5], until_s: 200 }\n",
    )
    .unwrap();
    let sc = Scenario::load(&path).unwrap();
    // Waiting (the default 5 min): through once the cart has gone.
    let (s, log) = run(
        &mission("mission: m\ntree:\n  navigate: or_1\n"),
        &ward,
        sc.clone(),
        1,
    );
    assert_eq!(s.status, Status::Success, "{:?}", s.failure);
    assert!(s.sim_time_s > 200.0, "{} s", s.sim_time_s);
    assert_eq!(s.collisions, 0);
    stays_on_free_floor(&ward, &log);
    // Told to wait 30 s only: it gives up, saying where it was stuck.
    let (s, _) = run(
        &mission("mission: m\ntree:\n  navigate: { to: or_1, wait: 30s }\n"),
        &ward,
        sc,
        1,
    );
    assert_eq!(s.status, Status::Failure);
    let f = s.failure.unwrap();
    assert!(
        f.reason.contains("no way through to or_1") && f.reason.contains("stuck"),
        "{}",
        f.reason
    );
    assert!(s.sim_time_s < 200.0, "{} s", s.sim_time_s);
}

#[test]
fn the_same_seed_and_scenario_give_the_same_trace_byte_for_byte() {
    let ward = ward();
    let tree = mission(
        "mission: m\ntree:\n  sequence:\n    - navigate: central_supply\n    - identify: {}\n    - navigate: or_2\n    - dock: {}\n",
    );
    let trace = |seed: u64| {
        let buf = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
        struct Shared(std::rc::Rc<std::cell::RefCell<Vec<u8>>>);
        impl std::io::Write for Shared {
            fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
                self.0.borrow_mut().extend_from_slice(b);
                Ok(b.len())
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let cfg = RunConfig {
            seed,
            max_time: Duration::from_secs(1800),
            trace: Some(Trace::writer(Box::new(Shared(buf.clone())))),
            ..RunConfig::default()
        };
        let (_, _, t) = dry_run(
            &tree,
            ward.clone(),
            scenario("cart_in_corridor.yaml"),
            cfg,
            |_| {},
        )
        .unwrap();
        t.unwrap().finish().unwrap();
        buf.take()
    };
    let a = trace(7);
    assert!(a.len() > 10_000);
    assert!(
        String::from_utf8_lossy(&a).contains("instruments seen"),
        "identify ran"
    );
    assert_eq!(a, trace(7));
    assert_ne!(a, trace(8));
}

#[test]
fn scenario_files_with_mistakes_are_diagnostics() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.yaml");
    std::fs::write(
        &p,
        "scenario: bad\nnoise: { encodr: 0.1 }\nobstacles:\n  - { name: cart, circle: [1, 2] }\n  - { name: both, circle: [1, 2, 3], rect: [0, 0, 1, 1] }\n",
    )
    .unwrap();
    let d = Scenario::load(&p).unwrap_err();
    let lines: Vec<String> = d.iter().map(|x| x.one_line()).collect();
    assert_eq!(d.len(), 3, "{lines:?}");
    assert!(
        lines[0].contains(":2:10: unknown key `encodr`"),
        "{lines:?}"
    );
    assert_eq!(d[0].help.as_deref(), Some("did you mean `encoder`?"));
    assert!(
        lines[1].contains(":4:27: `circle` in obstacle 1 is [x, y, radius], found [1, 2]"),
        "{lines:?}"
    );
    assert!(
        lines[2].contains("exactly one of `circle` or `rect`"),
        "{lines:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn long_runs_stay_safe_and_navigate_goes_to_poses_too() {
    let ward = ward();
    // Three rounds of the ward, ~190 m: dead reckoning alone drifts enough here to touch a wall;
    // the estimate is held against the walls the sonars see.
    let rounds = mission(
        "mission: rounds\ntree:\n  repeat:\n    times: 3\n    do:\n      sequence:\n        - navigate: or_1\n        - navigate: or_3\n        - navigate: sterile_store\n        - navigate: staging\n        - navigate: central_supply\n        - dock: {}\n",
    );
    for seed in [1, 8] {
        let (s, log) = run(&rounds, &ward, Scenario::default(), seed);
        assert_eq!(s.status, Status::Success, "seed {seed}: {:?}", s.failure);
        assert_eq!(s.collisions, 0, "seed {seed}");
        assert!(s.distance_m > 180.0);
        stays_on_free_floor(&ward, &log);
        ends_at(&ward, &s, "dock");
    }
    let to_pose = mission("mission: m\ntree:\n  navigate: { to: [12.0, 6.5, 0.0] }\n");
    let (s, _) = run(&to_pose, &ward, Scenario::default(), 2);
    assert_eq!(s.status, Status::Success);
    assert!(
        (s.true_pose[0] - 12.0).hypot(s.true_pose[1] - 6.5) < 0.25,
        "{:?}",
        s.true_pose
    );
}

#[test]
fn the_physics_follows_any_control_rate() {
    // Above 100 Hz a tick is shorter than the physics step: it used to be stretched to a whole
    // step, so the robot drove twice as far as time allowed.
    let tree = errand::mission::load(
        &root().join("missions/patrol.yaml"),
        &errand::actions::declared::<()>().specs(),
    )
    .unwrap();
    let ward = ward();
    let at = |hz: f64| {
        let cfg = RunConfig {
            period: Duration::from_secs_f64(1.0 / hz),
            max_time: Duration::from_secs(1800),
            ..RunConfig::default()
        };
        dry_run(&tree, ward.clone(), Scenario::default(), cfg, |_| {})
            .unwrap()
            .0
    };
    let base = at(20.0);
    assert!(base.ok());
    for hz in [30.0, 250.0] {
        let s = at(hz);
        assert!(s.ok(), "{hz} Hz: {:?}", s.failure);
        let close = |a: f64, b: f64| (a - b).abs() / b < 0.03;
        assert!(
            close(s.sim_time_s, base.sim_time_s) && close(s.distance_m, base.distance_m),
            "{hz} Hz: {:.1} s, {:.2} m; 20 Hz: {:.1} s, {:.2} m",
            s.sim_time_s,
            s.distance_m,
            base.sim_time_s,
            base.distance_m
        );
    }
}
