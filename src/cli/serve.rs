//! `errand serve`: the ward's requests over a serial line (`FETCH <item> [FROM <loc>] [TO
//! <loc>]`, STATUS, CANCEL, HELP; docs/serial-requests.md), journaled and run as missions.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use errand::diag::Diagnostic;
use errand::link::server::{Pace, RobotFactory, ServeConfig};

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
    /// `FETCH <item> [FROM <location>] [TO <location>]` [default: missions/fetch.yaml beside
    /// the ward's locations.yaml].
    #[arg(long, value_name = "FILE")]
    mission: Option<PathBuf>,
    /// Where accepted requests are kept (JSON lines, fsync'd before each OK) [default:
    /// errand-journal.jsonl beside the ward's locations.yaml].
    #[arg(long, value_name = "FILE")]
    journal: Option<PathBuf>,
    /// The robot: `sim`, `serial:PATH[@BAUD]` or `tcp:HOST:PORT`.
    #[arg(long, default_value = "sim", value_name = "ROBOT")]
    robot: String,
    #[command(flatten)]
    world: super::flags::SimWorld,
    #[command(flatten)]
    pace: super::flags::Pace,
    /// Pace simulated missions to the wall clock (as --speed 1).
    #[arg(long)]
    realtime: bool,
    /// Pace simulated missions at this many times real time.
    #[arg(long, value_name = "FACTOR", conflicts_with = "realtime")]
    speed: Option<f64>,
    /// The most requests that may wait; more are answered `ERR` until some have run.
    #[arg(long, default_value_t = 1000, value_name = "N")]
    max_queue: usize,
    /// Show the server on a full-screen terminal view: the running mission (tree, blackboard,
    /// map, identify, log), the lines heard and said on the request port, the queue. Space
    /// pauses a simulated mission, `s` steps one tick, +/- change its speed (from --speed, else
    /// real time), q stops the server.
    #[arg(long)]
    live: bool,
}

impl ServeArgs {
    /// The mission file, when one is given.
    pub fn mission(&self) -> Option<&std::path::Path> {
        self.mission.as_deref()
    }

    /// The mission file and the journal: as given, else beside the ward's `locations.yaml`
    /// (wherever the server is started from).
    fn paths(&self, locations: &Path) -> (PathBuf, PathBuf) {
        let ward = locations.parent().unwrap_or(Path::new("."));
        (
            self.mission
                .clone()
                .unwrap_or_else(|| ward.join("missions/fetch.yaml")),
            self.journal
                .clone()
                .unwrap_or_else(|| ward.join("errand-journal.jsonl")),
        )
    }
}

/// Takes requests until SIGINT / SIGTERM.
pub fn serve(locations: &Path, a: &ServeArgs) -> Outcome {
    super::check_rate(a.pace.rate)?;
    if a.speed.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
        return Err(Failure::Usage("--speed must be a positive factor".into()));
    }
    let robot = super::robot_link(&a.robot)?;
    let ward = super::usable_ward(locations)?;
    let scenario = super::scenario(a.world.scenario.as_deref())?;
    let specs = errand::actions::declared::<()>().specs();
    let (mission_path, journal_path) = a.paths(locations);
    let mission = errand::mission::load_in(&mission_path, &specs, &ward)?;
    if !mission.params.iter().any(|p| p.name == "item") {
        return Err(Diagnostic::new(
            "serve::mission",
            format!(
                "{} has no `item` parameter for FETCH <item> to set",
                mission_path.display()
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
    let (journal, replay) = errand::link::journal::Journal::open(&journal_path)?;
    if replay.torn {
        warnln!(
            "serve: dropped a torn last line from {} (written when a crash interrupted it; never acknowledged)",
            journal.path().display()
        );
    }
    let live = a.live && super::live::available();
    if a.live && !live {
        note!("--live needs a terminal (stdin and stderr); serving with the usual lines instead");
    }
    let speed = match (a.realtime, a.speed) {
        (true, _) => 1.0,
        (false, Some(s)) => s,
        // A person watching starts in real time; otherwise as fast as it goes.
        (false, None) if live => 1.0,
        (false, None) => f64::INFINITY,
    };
    let real_robot = robot.is_some();
    let backdrop = live.then(|| errand::view::Backdrop::of(&ward));
    let cfg = ServeConfig {
        port: a.port.clone(),
        baud: a.baud,
        mission: mission_path.clone(),
        ward,
        seed: if robot.is_some() { 0 } else { a.world.seed },
        period: errand::bt::seconds(1.0 / a.pace.rate),
        max_time: errand::bt::seconds(a.pace.max_time.0),
        pace: Arc::new(Pace::new(speed)),
        watch: None,
        max_queue: a.max_queue,
    };
    let stop = super::stop_flag();
    // The robot factory: the worker builds a robot whenever it has none.
    let ward = cfg.ward.clone();
    let setup = Setup {
        a,
        cfg,
        journal: (journal, replay),
        stop,
        backdrop,
        real_robot,
    };
    let served = match robot {
        Some(link) => serve_on(setup, errand::link::server::link_factory(ward, link))?,
        None => serve_on(
            setup,
            errand::link::server::sim_factory(ward, scenario, a.world.seed),
        )?,
    };
    served.map_err(|e| match e {
        errand::link::server::ServeError::Stopped(_) => problem("serve::stopped", e.to_string()),
        _ => problem("serve::port", e.to_string()),
    })?;
    Ok(ExitCode::SUCCESS)
}

/// `serve --live`: the server on its own thread, the view on this one; what the view last
/// showed is said when it goes.
#[allow(clippy::too_many_arguments)]
fn serve_live<R: errand::robot::Robot + 'static>(
    a: &ServeArgs,
    mut cfg: ServeConfig,
    journal: errand::link::journal::Journal,
    replay: errand::link::journal::Replay,
    stop: &Arc<std::sync::atomic::AtomicBool>,
    backdrop: errand::view::Backdrop,
    real_robot: bool,
    robots: impl RobotFactory<R>,
) -> Result<Result<(), errand::link::server::ServeError>, Failure> {
    // The terminal closing stops the server too.
    let _ = signal_hook::flag::register(signal_hook::consts::SIGHUP, stop.clone());
    let journal_shown = journal.path().to_path_buf();
    let (tx, rx) = std::sync::mpsc::channel();
    super::log_to_view(tx.clone());
    let quit = Arc::new(std::sync::atomic::AtomicBool::new(false));
    cfg.watch = Some(errand::link::server::Watch::new(tx, quit.clone()));
    let pace = cfg.pace.clone();
    let screen = super::live::Screen::open()
        .map_err(|e| problem("serve::live", format!("cannot take the terminal: {e}")))?;
    let server = {
        let stop = stop.clone();
        std::thread::Builder::new()
            .name("errand-serve".into())
            .spawn(move || errand::link::server::serve(cfg, journal, replay, stop, robots))
            .map_err(|e| problem("serve::live", format!("cannot start the server: {e}")))?
    };
    let seen = super::live::serve(
        screen,
        backdrop,
        super::live::Served {
            events: &rx,
            pace: &pace,
            stop,
            quit: &quit,
            real_robot,
            mode: format!("serve {}", a.port),
        },
        || server.is_finished(),
    );
    let served = server
        .join()
        .unwrap_or(Err(errand::link::server::ServeError::Poisoned));
    // The view is gone: what it last showed, in one line.
    if let Some(s) = seen {
        note!(
            "serve: stopped{}: {} done, {} failed, {} waiting (kept in {}){}",
            if quit.load(std::sync::atomic::Ordering::Relaxed) {
                " from the live view"
            } else {
                ""
            },
            s.done,
            s.failed,
            s.waiting,
            journal_shown.display(),
            s.lines
                .back()
                .map(|(_, _, l)| format!("; last said: {l}"))
                .unwrap_or_default()
        );
    }
    Ok(served)
}

/// What `serve` has ready before it has a robot.
struct Setup<'a> {
    a: &'a ServeArgs,
    cfg: ServeConfig,
    journal: (
        errand::link::journal::Journal,
        errand::link::journal::Replay,
    ),
    stop: Arc<std::sync::atomic::AtomicBool>,
    backdrop: Option<errand::view::Backdrop>,
    real_robot: bool,
}

/// Serves with the robots `robots` makes: with the live view, or with lines.
fn serve_on<R: errand::robot::Robot + 'static>(
    setup: Setup<'_>,
    robots: impl RobotFactory<R>,
) -> Result<Result<(), errand::link::server::ServeError>, Failure> {
    let Setup {
        a,
        cfg,
        journal: (journal, replay),
        stop,
        backdrop,
        real_robot,
    } = setup;
    Ok(match backdrop {
        Some(backdrop) => serve_live(a, cfg, journal, replay, &stop, backdrop, real_robot, robots)?,
        None => {
            super::log_to_stderr("serve");
            note!(
                "serve: taking requests on {} ({} baud), journal {}",
                a.port,
                a.baud,
                journal.path().display()
            );
            errand::link::server::serve(cfg, journal, replay, stop, robots)
        }
    })
}
