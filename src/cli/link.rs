//! `errand robot-sim` (the simulated robot behind the robot link) and `errand serve` (requests
//! from the ward over a serial line).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use errand::diag::Diagnostic;
use errand::link::line::{Port, open_serial};
use errand::sim::serve::{LinkOptions, RobotServer};
use errand::world::Ward;

use crate::report;

/// `errand robot-sim`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("where").required(true).args(["port", "pty", "listen"])))]
pub struct RobotSimArgs {
    /// Serve on this serial device (e.g. one end of a null-modem cable).
    #[arg(long, value_name = "PATH")]
    port: Option<String>,
    /// Make a pseudo-terminal and serve on it; its path is printed on the first line.
    #[arg(long)]
    pty: bool,
    /// Serve on TCP: `HOST:PORT` (port 0: any; the address is printed on the first line).
    #[arg(long, value_name = "HOST:PORT")]
    listen: Option<String>,
    /// Baud rate of --port.
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
    /// Seed of the simulator's randomness (as `run --seed`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// What the simulated world does (as `run --scenario`).
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Garble this fraction of the lines the simulator sends (tests the host's retries).
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    line_noise: f64,
}

/// Loads the ward, reporting its problems.
pub fn load_ward(locations: &Path) -> Result<Arc<Ward>, ExitCode> {
    match Ward::load(locations) {
        Ok(w) if w.problems.is_empty() => Ok(Arc::new(w)),
        Ok(w) => {
            report(w.problems);
            Err(ExitCode::from(1))
        }
        Err(d) => {
            report(d);
            Err(ExitCode::from(1))
        }
    }
}

/// Loads `--scenario`, or the default one.
pub fn load_scenario(path: Option<&Path>) -> Result<errand::sim::Scenario, ExitCode> {
    match path {
        Some(p) => errand::sim::Scenario::load(p).map_err(|d| {
            report(d);
            ExitCode::from(1)
        }),
        None => Ok(errand::sim::Scenario::default()),
    }
}

/// A flag SIGINT and SIGTERM set.
pub fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(signal, stop.clone());
    }
    stop
}

fn announce(line: &str) {
    println!("{line}");
    let _ = std::io::stdout().flush();
}

/// `errand robot-sim`: serves until interrupted; the simulated robot keeps its state from one
/// connection to the next, as a real robot does.
pub fn robot_sim(locations: &Path, a: &RobotSimArgs) -> ExitCode {
    if !(0.0..=0.5).contains(&a.line_noise) {
        eprintln!("error: --line-noise must be between 0 and 0.5");
        return ExitCode::from(2);
    }
    let (ward, scenario) = match load_ward(locations)
        .and_then(|w| load_scenario(a.scenario.as_deref()).map(|s| (w, s)))
    {
        Ok(ws) => ws,
        Err(c) => return c,
    };
    let (sim, _) = match errand::session::sim_robot(&ward, scenario, a.seed) {
        Ok(s) => s,
        Err(d) => {
            report(d);
            return ExitCode::from(1);
        }
    };
    let mut server = RobotServer::new(
        sim,
        LinkOptions {
            line_noise: a.line_noise,
            seed: a.seed,
        },
    );
    let stop = stop_flag();
    let fail = |msg: String| {
        report(vec![Diagnostic::new("robot_sim::port", msg)]);
        ExitCode::from(1)
    };
    if a.pty {
        let (master, slave) = match serialport::TTYPort::pair() {
            Ok(p) => p,
            Err(e) => return fail(format!("cannot make a pseudo-terminal: {e}")),
        };
        let name = serialport::SerialPort::name(&slave).unwrap_or_default();
        announce(&format!("robot-sim: serving the simulated robot on {name}"));
        // The slave stays open here too, so the pseudo-terminal outlives each host's connection.
        let _keep = slave;
        serve_until(&mut server, master, &stop, "the pseudo-terminal");
    } else if let Some(path) = &a.port {
        let mut first = true;
        while !stop.load(Ordering::Relaxed) {
            match open_serial(path, a.baud) {
                Ok(port) => {
                    if first {
                        announce(&format!("robot-sim: serving the simulated robot on {path}"));
                        first = false;
                    }
                    serve_until(&mut server, port, &stop, path);
                }
                Err(e) if first => return fail(e),
                // The cable was pulled: wait for the port to come back.
                Err(_) => std::thread::sleep(Duration::from_millis(200)),
            }
        }
    } else if let Some(addr) = &a.listen {
        let listener = match std::net::TcpListener::bind(addr) {
            Ok(l) => l,
            Err(e) => return fail(format!("cannot listen on {addr}: {e}")),
        };
        let _ = listener.set_nonblocking(true);
        let shown = listener
            .local_addr()
            .map_or(addr.clone(), |a| a.to_string());
        announce(&format!(
            "robot-sim: serving the simulated robot on tcp:{shown}"
        ));
        while !stop.load(Ordering::Relaxed) {
            match listener.accept() {
                Ok((stream, peer)) => {
                    let _ = stream.set_nonblocking(false);
                    let _ = stream.set_nodelay(true);
                    serve_until(&mut server, stream, &stop, &peer.to_string());
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    }
    eprintln!(
        "robot-sim: {} commands, {} answered again, {} lines refused, {} garbled on purpose",
        server.stats.commands, server.stats.repeated, server.stats.refused, server.stats.garbled
    );
    ExitCode::SUCCESS
}

fn serve_until<P: Port>(server: &mut RobotServer, port: P, stop: &AtomicBool, what: &str) {
    if let Some(why) = server.serve(port, stop) {
        eprintln!("robot-sim: {what}: {why}");
    }
}

/// `errand serve`.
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
    #[arg(long, default_value = "2h", value_name = "DURATION", value_parser = crate::parse_duration_arg)]
    max_time: f64,
    /// Pace simulated missions to the wall clock (as --speed 1).
    #[arg(long)]
    realtime: bool,
    /// Pace simulated missions at this many times real time.
    #[arg(long, value_name = "FACTOR", conflicts_with = "realtime")]
    speed: Option<f64>,
}

/// `errand serve`: takes requests until SIGINT / SIGTERM.
pub fn serve(locations: &Path, a: &ServeArgs) -> ExitCode {
    use errand::link::server::{RobotChoice, ServeConfig};
    if !(a.rate.is_finite() && a.rate > 0.0 && a.rate <= 10_000.0) {
        eprintln!("error: --rate must be between 0 and 10000 Hz");
        return ExitCode::from(2);
    }
    if a.speed.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
        eprintln!("error: --speed must be a positive factor");
        return ExitCode::from(2);
    }
    let robot = if a.robot == "sim" {
        None
    } else {
        match errand::robot::remote::parse_spec(&a.robot) {
            Ok(l) => Some(l),
            Err(e) => {
                eprintln!("error: --robot: {e}");
                return ExitCode::from(2);
            }
        }
    };
    let (ward, scenario) = match load_ward(locations)
        .and_then(|w| load_scenario(a.scenario.as_deref()).map(|s| (w, s)))
    {
        Ok(ws) => ws,
        Err(c) => return c,
    };
    let specs = errand::actions::declared::<()>().specs();
    let mission = match errand::mission::load_in(&a.mission, &specs, &ward) {
        Ok(t) => t,
        Err(d) => {
            report(d);
            return ExitCode::from(1);
        }
    };
    if !mission.params.iter().any(|p| p.name == "item") {
        report(vec![
            Diagnostic::new(
                "serve::mission",
                format!(
                    "{} has no `item` parameter for FETCH <item> to set",
                    a.mission.display()
                ),
            )
            .with_help("serve runs a mission like missions/fetch.yaml, with `item`, `from` and `to` parameters"),
        ]);
        return ExitCode::from(1);
    }
    let mut problems = errand::mission::check_ward(&mission, &ward);
    problems.extend(errand::mission::check_param_locations(&mission, &ward));
    drop(mission);
    if !problems.is_empty() {
        report(problems);
        return ExitCode::from(1);
    }
    let (journal, replay) = match errand::link::journal::Journal::open(&a.journal) {
        Ok(j) => j,
        Err(d) => {
            report(d);
            return ExitCode::from(1);
        }
    };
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
    };
    let stop = stop_flag();
    eprintln!(
        "serve: taking requests on {} ({} baud), journal {}",
        a.port,
        a.baud,
        a.journal.display()
    );
    match errand::link::server::serve(cfg, journal, replay, stop) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            report(vec![Diagnostic::new("serve::port", e)]);
            ExitCode::from(1)
        }
    }
}
