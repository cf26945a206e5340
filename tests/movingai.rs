//! Every scenario of every Moving AI benchmark under `../shared/data/movingai/` must come out at
//! its optimal length (relative tolerance 1e-5: some files give 6 significant digits), with JPS;
//! every 7th also with plain A*. The files' quirks (CRLF, the old `.scen` style with a path in
//! the map column and 5 decimals) are part of the test.

use std::path::{Path, PathBuf};

mod support;

use errand::plan::{Algorithm, NoPath, Planner};
use errand::world::movingai;

fn scenario_files() -> Vec<PathBuf> {
    let root = support::shared_data("movingai");
    let mut out = Vec::new();
    for dir in std::fs::read_dir(&root).unwrap() {
        for f in std::fs::read_dir(dir.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if p.to_string_lossy().ends_with(".scen") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// `X.map.scen` and `X.map.sample200.scen` belong to `X.map` in the same directory.
fn map_of(scen: &Path) -> PathBuf {
    let name = scen.file_name().unwrap().to_string_lossy();
    let map = &name[..name.find(".map").unwrap() + 4];
    scen.with_file_name(map)
}

#[test]
fn every_scenario_is_planned_at_its_optimal_length() {
    let files = scenario_files();
    assert!(files.len() >= 9, "{files:?}");
    let mut planner = Planner::new();
    let (mut checked, mut failures) = (0, Vec::new());
    for scen in &files {
        let grid = movingai::load(&map_of(scen)).unwrap();
        let passable = grid.passable(0.0);
        let text = std::fs::read_to_string(scen).unwrap();
        let scenarios = movingai::parse_scenarios(&text).unwrap();
        assert!(!scenarios.is_empty(), "{}", scen.display());
        for (k, s) in scenarios.iter().enumerate() {
            let algos: &[Algorithm] = if k % 7 == 0 {
                &[Algorithm::Jps, Algorithm::AStar]
            } else {
                &[Algorithm::Jps]
            };
            for &algo in algos {
                checked += 1;
                let got = planner.plan(&passable, s.start, s.goal, algo);
                let ok = match &got {
                    Ok(p) => (p.length - s.optimal).abs() <= 1e-5 * s.optimal.max(1.0),
                    Err(NoPath::Disconnected { .. }) => s.optimal == 0.0 && s.start != s.goal,
                    Err(_) => false,
                };
                if !ok {
                    failures.push(format!(
                        "{} #{k} {:?}: {:?}→{:?} optimal {} got {:?}",
                        scen.file_name().unwrap().to_string_lossy(),
                        algo,
                        s.start,
                        s.goal,
                        s.optimal,
                        got.map(|p| p.length)
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {checked} wrong:\n{}",
        failures.len(),
        failures[..failures.len().min(20)].join("\n")
    );
    eprintln!("{checked} plans matched their optimal lengths");
}

#[test]
fn moving_ai_files_with_problems_are_errors() {
    assert!(
        movingai::parse("type octile\nheight 2\nwidth 3\nmap\n...\n")
            .unwrap_err()
            .contains("rows")
    );
    assert!(
        movingai::parse("type octile\nheight 1\nwidth 3\nmap\n..\n")
            .unwrap_err()
            .contains("cells")
    );
    assert!(movingai::parse("nonsense\n").is_err());
    assert!(movingai::parse_scenarios("version 1\n0\tm.map\t1\t1\tx\t0\t0\t0\t0\n").is_err());
    let g = movingai::parse("type octile\r\nheight 1\r\nwidth 3\r\nmap\r\n.T@\r\n").unwrap();
    assert_eq!(g.ros_data(), vec![0, 100, 100]);
}
