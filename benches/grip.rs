//! Dry runs of `missions/singulate.yaml` on generated trays: 8–14 instruments drawn from the
//! library at random for each seed (random sides, random pile and light), default fault rates
//! (3 % slips). Figures: trays fully cleared, wrong instruments delivered (by the simulator's
//! truth: the bin an instrument really landed in against its kind), picks per instrument, sim
//! time per tray.
//!
//! Run with `cargo bench --bench grip` (`--count N`, default 200).

#[path = "support/quick.rs"]
mod quick;

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use errand::rng::Rng;
use errand::session::{RunConfig, dry_run};
use errand::sim::Scenario;
use errand::world::Ward;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let count: u64 = args
        .iter()
        .position(|a| a == "--count")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(quick::scale(200, 2));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ward = Arc::new(Ward::load(&root.join("locations.yaml")).unwrap());
    let lib = ward.library.clone().unwrap();
    let specs = errand::actions::declared::<()>().specs();
    let tree = errand::mission::load(&root.join("missions/singulate.yaml"), &specs).unwrap();
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let (mut cleared, mut wrong, mut instruments, mut delivered, mut attempts) =
        (0, 0, 0usize, 0usize, 0u32);
    let mut sim_times = Vec::new();
    let mut failures: Vec<String> = Vec::new();
    let wall = Instant::now();
    for seed in 1..=count {
        let mut rng = Rng::new(seed * 7919);
        let mut ids: Vec<&str> = lib.instruments.iter().map(|i| i.id.as_str()).collect();
        for i in (1..ids.len()).rev() {
            ids.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
        }
        let n = 8 + (rng.next_u64() % 7) as usize;
        let items: Vec<String> = ids[..n].iter().map(|id| format!("    - {id}\n")).collect();
        let p = dir.join("tray.yaml");
        std::fs::write(
            &p,
            format!(
                "scenario: bench\ntrays:\n  central_supply:\n{}",
                items.concat()
            ),
        )
        .unwrap();
        let sc = Scenario::load(&p).unwrap();
        let cfg = RunConfig {
            seed,
            max_time: Duration::from_secs(4 * 3600),
            ..RunConfig::default()
        };
        let (s, _, _) = dry_run(&tree, ward.clone(), sc, cfg, |_| {}).unwrap();
        instruments += n;
        delivered += s.true_drops.len();
        attempts += s.picks.iter().map(|p| p.attempts).sum::<u32>();
        for d in &s.true_drops {
            let kind = lib.instrument(&d.id).map(|i| i.kind.as_str()).unwrap_or("");
            if d.location != "sorting" || d.bin != kind {
                wrong += 1;
            }
        }
        if s.ok() && s.true_drops.len() == n {
            cleared += 1;
            sim_times.push(s.sim_time_s);
        } else {
            failures.push(format!(
                "seed {seed}: {}",
                s.failure.map(|f| f.reason).unwrap_or_default()
            ));
        }
    }
    sim_times.sort_by(f64::total_cmp);
    let median = sim_times.get(sim_times.len() / 2).copied().unwrap_or(0.0);
    println!(
        "singulate over {count} seeded trays of 8–14 instruments ({instruments} in all), default faults:"
    );
    println!(
        "trays fully cleared          {cleared} of {count} ({:.1} %)",
        100.0 * cleared as f64 / count as f64
    );
    println!("wrong instrument delivered   {wrong} (of {delivered} sorted)");
    println!(
        "picks per instrument         {:.3} attempts (mean)",
        attempts as f64 / delivered.max(1) as f64
    );
    println!("sim time per cleared tray    median {median:.0} s");
    println!(
        "wall time                    {:.0} s",
        wall.elapsed().as_secs_f64()
    );
    for f in failures.iter().take(10) {
        println!("  not cleared: {f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
