//! `errand serve`: the ward's requests over a serial line (`FETCH <item> [FROM <loc>] [TO
//! <loc>]`, STATUS, CANCEL, HELP; docs/serial-requests.md), journaled and run as missions.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use errand::diag::Diagnostic;
use errand::link::server::{RobotChoice, ServeConfig};

use super::{Failure, Outcome, problem};

/// Take the ward's requests over a serial line (`FETCH <item> [FROM <loc>] [TO <loc>]`,
/// STATUS, CANCEL, HELP; docs/serial-requests.md), journal them and run each as a mission.
#[derive(clap::Args)]
pub struct ServeArgs {
    /// The serial device the ward's requests arrive on.
    #[arg(long, value_name = "PATH")]
    port: String,
    /// Its baud rate.
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
    /// The mission each request runs: its `item`, `from` and `to` parameters come from
    /// `FETCH <item> [FROM <location>] [TO <location>]`.
    #[arg(long, default_value = "missions/fetch.yaml", value_name = "FILE")]
    mission: PathBuf,
    /// Where accepted requests are kept (JSON lines, fsync'd before each OK).
    #[arg(long, default_value = "errand-journal.jsonl", value_name = "FILE")]
    journal: PathBuf,
    /// The robot: `sim`, `serial:PATH[@BAUD]` or `tcp:HOST:PORT`.
    #[arg(long, default_value = "sim", value_name = "ROBOT")]
    robot: String,
    /// Seed of the simulator's randomness.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// What the simulated world does.
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Control rate in Hz.
    #[arg(long, default_value_t = 20.0, value_name = "HZ")]
    rate: f64,
    /// A mission still running after this much mission time fails.
    #[arg(long, default_value = "2h", value_name = "DURATION", value_parser = super::parse_duration_arg)]
    max_time: f64,
    /// Pace simulated missions to the wall clock (as --speed 1).
    #[arg(long)]
    realtime: bool,
    /// Pace simulated missions at this many times real time.
    #[arg(long, value_name = "FACTOR", conflicts_with = "realtime")]
    speed: Option<f64>,
    /// The most requests that may wait; more are answered `ERR` until some have run.
    #[arg(long, default_value_t = 1000, value_name = "N")]
    max_queue: usize,
}

impl ServeArgs {
    /// The mission file.
    pub fn mission(&self) -> &std::path::Path {
        &self.mission
    }
}

/// Takes requests until SIGINT / SIGTERM.
pub fn serve(locations: &Path, a: &ServeArgs) -> Outcome {
    super::check_rate(a.rate)?;
    if a.speed.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
        return Err(Failure::Usage("--speed must be a positive factor".into()));
    }
    let robot = super::robot_link(&a.robot)?;
    let ward = super::usable_ward(locations)?;
    let scenario = super::scenario(a.scenario.as_deref())?;
    let specs = errand::actions::declared::<()>().specs();
    let mission = errand::mission::load_in(&a.mission, &specs, &ward)?;
    if !mission.params.iter().any(|p| p.name == "item") {
        return Err(Diagnostic::new(
            "serve::mission",
            format!(
                "{} has no `item` parameter for FETCH <item> to set",
                a.mission.display()
            ),
        )
        .with_help(
            "serve runs a mission like missions/fetch.yaml, with `item`, `from` and `to` parameters",
        )
        .into());
    }
    let problems = errand::mission::check_in_ward(&mission, &ward);
    if !problems.is_empty() {
        return Err(problems.into());
    }
    let (journal, replay) = errand::link::journal::Journal::open(&a.journal)?;
    if replay.torn {
        eprintln!(
            "serve: dropped a torn last line from {} (written when a crash interrupted it; never acknowledged)",
            a.journal.display()
        );
    }
    let cfg = ServeConfig {
        port: a.port.clone(),
        baud: a.baud,
        mission: a.mission.clone(),
        ward,
        robot: match robot {
            Some(l) => RobotChoice::Link(l),
            None => RobotChoice::Sim(Box::new(scenario), a.seed),
        },
        period: Duration::from_secs_f64(1.0 / a.rate),
        max_time: Duration::from_secs_f64(a.max_time),
        speed: if a.realtime { Some(1.0) } else { a.speed },
        max_queue: a.max_queue,
    };
    let stop = super::stop_flag();
    super::log_to_stderr("serve");
    note!(
        "serve: taking requests on {} ({} baud), journal {}",
        a.port,
        a.baud,
        a.journal.display()
    );
    errand::link::server::serve(cfg, journal, replay, stop).map_err(|e| match e {
        errand::link::server::ServeError::Stopped(_) => problem("serve::stopped", e.to_string()),
        _ => problem("serve::port", e.to_string()),
    })?;
    Ok(ExitCode::SUCCESS)
}
