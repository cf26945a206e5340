//! Dry-run figures: real-time factor on the demo ward, dead-reckoning drift per 100 m at the
//! default noise, and the success rate of the avoidance scenarios over 100 seeds.
//! Run with `cargo bench --bench sim`.

#[path = "support/quick.rs"]
mod quick;

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use errand::bt::Status;
use errand::session::{RunConfig, dry_run};
use errand::sim::Scenario;
use errand::world::Ward;

fn cfg(seed: u64) -> RunConfig {
    RunConfig {
        seed,
        max_time: Duration::from_secs(3600),
        ..RunConfig::default()
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ward = Arc::new(Ward::load(&root.join("locations.yaml")).unwrap());
    let specs = errand::actions::declared::<()>().specs();
    let load = |yaml: &str| errand::mission::load_text("bench.yaml", yaml, &specs).unwrap();

    // Real-time factor: the shipped patrol, ten seeds.
    let patrol = errand::mission::load(&root.join("missions/patrol.yaml"), &specs).unwrap();
    let mut rtf = Vec::new();
    let mut sim_s = 0.0;
    for seed in 1..=quick::scale(10, 1) {
        let (s, _, _) = dry_run(
            &patrol,
            ward.clone(),
            Scenario::default(),
            cfg(seed),
            |_| {},
        )
        .unwrap();
        assert_eq!(s.status, Status::Success);
        rtf.push(s.sim_time_s / s.wall_s);
        sim_s = s.sim_time_s;
    }
    println!(
        "real-time factor, missions/patrol.yaml ({sim_s:.0} s of mission time): median {:.0}× over 10 seeds",
        median(rtf)
    );

    // Drift: three rounds of the ward (~190 m), fifty seeds.
    let round_seeds: u64 = quick::scale(50, 1);
    let rounds = load(
        "mission: rounds\ntree:\n  repeat:\n    times: 3\n    do:\n      sequence:\n        - navigate: or_1\n        - navigate: or_3\n        - navigate: sterile_store\n        - navigate: staging\n        - navigate: central_supply\n        - dock: {}\n",
    );
    let mut drift = Vec::new();
    let mut dist = Vec::new();
    let (mut ok, mut collisions, mut truth_ok) = (0, 0, 0);
    for seed in 1..=round_seeds {
        let (s, _, _) = dry_run(
            &rounds,
            ward.clone(),
            Scenario::default(),
            cfg(seed),
            |_| {},
        )
        .unwrap();
        collisions += s.collisions;
        if s.status == Status::Success {
            ok += 1;
            let g = ward.location("dock").unwrap().pose;
            if (s.true_pose[0] - g[0]).hypot(s.true_pose[1] - g[1]) < 0.25 {
                truth_ok += 1;
            }
        }
        drift.push(s.dr_error_m / s.distance_m * 100.0);
        dist.push(s.distance_m);
    }
    let worst = drift.iter().cloned().fold(0.0, f64::max);
    println!(
        "dead-reckoning drift at default noise: median {:.3} m per 100 m, worst {:.3} m per 100 m ({round_seeds} seeds, {:.0} m driven each; {ok}/{round_seeds} succeeded, {truth_ok} truly within 0.25 m of the dock, {collisions} collisions)",
        median(drift),
        worst,
        median(dist)
    );

    // Avoidance: each scenario, 100 seeds, dock → OR 3.
    let to_or3 = load("mission: to_or3\ntree:\n  navigate: or_3\n");
    for name in [
        "cart_in_corridor.yaml",
        "person_crossing.yaml",
        "blocked_door.yaml",
    ] {
        let sc = Scenario::load(&root.join("scenarios").join(name)).unwrap();
        let (mut ok, mut collisions, mut truth_ok) = (0, 0, 0);
        let mut times = Vec::new();
        for seed in 1..=quick::scale(100, 1) {
            let (s, _, _) = dry_run(&to_or3, ward.clone(), sc.clone(), cfg(seed), |_| {}).unwrap();
            collisions += s.collisions;
            if s.status == Status::Success {
                ok += 1;
                times.push(s.sim_time_s);
                let g = ward.location("or_3").unwrap().pose;
                if (s.true_pose[0] - g[0]).hypot(s.true_pose[1] - g[1]) < 0.25 {
                    truth_ok += 1;
                }
            }
        }
        println!(
            "{name}: {ok}/100 succeeded ({truth_ok} truly within 0.25 m of the goal), {collisions} collisions, median {:.0} s",
            if times.is_empty() { 0.0 } else { median(times) }
        );
    }
}
