//! `errand vehicle` and `errand fleet-sim`: errand robots as VDA 5050 vehicles on an MQTT
//! broker, for a master control to dispatch (docs/vda5050.md).

use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use errand::diag::Diagnostic;
use errand::vda::mqtt::{Broker, Mqtt};
use errand::vda::msg::Identity;
use errand::vda::vehicle::VehicleConfig;
use errand::world::Ward;

use super::{Failure, Outcome, problem};

/// What a vehicle and a fleet have in common.
#[derive(clap::Args, Clone)]
pub struct Common {
    /// The MQTT broker: `mqtt://HOST:PORT` (1883 when no port is given).
    #[arg(long, value_name = "URL")]
    broker: String,
    /// The topics' first level (`<interface>/v2/<manufacturer>/<serial>/...`).
    #[arg(long, default_value = "uagv")]
    interface: String,
    /// The VDA 5050 version spoken: `2.0` or `2.1` (what every header says; messages of
    /// either are read).
    #[arg(long, default_value = "2.1", value_name = "VERSION")]
    vda_version: errand::vda::msg::Protocol,
    #[command(flatten)]
    world: super::flags::SimWorld,
    /// Pace a simulated robot at this many times real time.
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR")]
    speed: f64,
    /// Control rate in Hz.
    #[arg(long, default_value_t = errand::session::DEFAULT_RATE_HZ, value_name = "HZ")]
    rate: f64,
    /// A step of an order (an edge driven, a node's action) still running after this much
    /// mission time fails.
    #[arg(long, default_value = "1h", value_name = "DURATION", value_parser = super::parse_duration_arg)]
    step_limit: f64,
    /// `visualization` messages a second.
    #[arg(long, default_value_t = 2.0, value_name = "HZ")]
    visualization_hz: f64,
}

/// One robot as a VDA 5050 2.0 or 2.1 vehicle on an MQTT broker.
#[derive(clap::Args)]
pub struct VehicleArgs {
    #[command(flatten)]
    common: Common,
    /// The vehicle's manufacturer, as master control knows it.
    #[arg(long)]
    manufacturer: String,
    /// Its serial number.
    #[arg(long)]
    serial: String,
    /// The robot: `sim`, `serial:PATH[@BAUD]` or `tcp:HOST:PORT` (a real robot starts
    /// standing at its dock; `initPosition` sets where it is).
    #[arg(long, default_value = "sim", value_name = "ROBOT")]
    robot: String,
}

/// Several simulated vehicles in one process, each with its own seed and dock, for
/// dry-running a master control.
#[derive(clap::Args)]
pub struct FleetArgs {
    #[command(flatten)]
    common: Common,
    /// How many vehicles.
    #[arg(long, value_name = "N")]
    robots: usize,
    /// Their manufacturer.
    #[arg(long, default_value = "errand")]
    manufacturer: String,
    /// Their serial numbers: this and 1, 2, ... N.
    #[arg(long, default_value = "sim", value_name = "PREFIX")]
    serial_prefix: String,
}

/// §6.1.2: topic levels and ids in A–Z a–z 0–9 _ - . :
fn topic_level(what: &str, s: &str) -> Result<(), Failure> {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | ':'))
    {
        Ok(())
    } else {
        Err(Failure::Usage(format!(
            "--{what} `{s}`: VDA 5050 allows only A-Z a-z 0-9 _ - . : in topic levels"
        )))
    }
}

impl Common {
    fn check(&self) -> Result<Broker, Failure> {
        super::check_rate(self.rate)?;
        if !(super::live::SPEED_MIN..=super::live::SPEED_MAX).contains(&self.speed) {
            return Err(Failure::Usage(format!(
                "--speed must be a factor from {} to {} (1 is real time)",
                super::live::SPEED_MIN,
                super::live::SPEED_MAX
            )));
        }
        if !(self.visualization_hz.is_finite() && self.visualization_hz > 0.0) {
            return Err(Failure::Usage("--visualization-hz must be above 0".into()));
        }
        topic_level("interface", &self.interface)?;
        self.broker
            .parse::<Broker>()
            .map_err(|e| Failure::Usage(format!("--broker {e}")))
    }

    fn config(
        &self,
        ward: &Arc<Ward>,
        locations: &Path,
        me: Identity,
        quit: &Arc<AtomicUsize>,
        speed: f64,
    ) -> VehicleConfig {
        VehicleConfig {
            me,
            ward: ward.clone(),
            period: errand::bt::seconds(1.0 / self.rate),
            speed,
            step_limit: errand::bt::seconds(self.step_limit),
            visualization_hz: self.visualization_hz,
            quit: quit.clone(),
            ward_dir: ward_dir(locations),
            missions: errand::vda::vehicle::steps::offered(&ward_dir(locations)),
            accel_mps2: errand::sim::WHEEL_ACCEL_MPS2,
        }
    }
}

/// The ward's directory: where `locations.yaml` is.
fn ward_dir(locations: &Path) -> std::path::PathBuf {
    locations
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// Runs one vehicle until SIGINT / SIGTERM.
pub fn vehicle(locations: &Path, a: &VehicleArgs) -> Outcome {
    let broker = a.common.check()?;
    topic_level("manufacturer", &a.manufacturer)?;
    topic_level("serial", &a.serial)?;
    let link = super::robot_link(&a.robot)?;
    let ward = super::usable_ward(locations)?;
    let scenario = super::scenario(a.common.world.scenario.as_deref())?;
    let me = Identity {
        interface: a.common.interface.clone(),
        manufacturer: a.manufacturer.clone(),
        serial: a.serial.clone(),
        protocol: a.common.vda_version,
    };
    let quit = super::signal_number();
    super::log_to_stderr("vehicle");
    let (tx, rx) = errand::vda::vehicle::inbox();
    let mqtt = Mqtt::connect(&broker, &me, tx).map_err(|e| problem("vehicle::mqtt", e))?;
    note!(
        "vehicle: {} on {}:{} ({}), VDA 5050 {}",
        me.topic(""),
        broker.host,
        broker.port,
        if link.is_some() {
            "robot over its link"
        } else {
            "simulated robot"
        },
        me.protocol.version()
    );
    match link {
        None => {
            let (sim, start) = errand::session::sim_robot(&ward, scenario, a.common.world.seed)?;
            let cfg = a.common.config(&ward, locations, me, &quit, a.common.speed);
            errand::vda::vehicle::run(&cfg, sim, start, &rx, &mqtt);
        }
        Some(link) => {
            let rc = errand::robot::remote::RemoteConfig::default();
            let remote = errand::session::remote_robot(&ward, &link, rc).map_err(|e| match e {
                errand::session::RobotError::Camera(d) => d,
                errand::session::RobotError::Connect(e) => Diagnostic::new("vehicle::robot_link", e.to_string()).with_help(
                    "is the controller on and connected? `errand robot-sim --pty` serves the simulator on a pseudo-terminal",
                ),
            })?;
            let start = ward.location(&ward.dock).map(|l| l.pose).ok_or_else(|| {
                problem(
                    "vehicle::dock",
                    format!("the ward has no dock `{}`", ward.dock),
                )
            })?;
            // A real robot keeps real time.
            let cfg = a.common.config(&ward, locations, me, &quit, 1.0);
            errand::vda::vehicle::run(&cfg, remote, start, &rx, &mqtt);
        }
    }
    let said = mqtt.close(Duration::from_secs(2));
    let why = errand::session::signal_reason(quit.load(Ordering::Relaxed));
    note!(
        "vehicle: {}; the robot is stopped{}",
        why.split(':').next().unwrap_or("stopped"),
        if said {
            ", OFFLINE published"
        } else {
            " (the broker was not reachable: OFFLINE could not be published)"
        }
    );
    Ok(ExitCode::SUCCESS)
}

/// Runs `--robots N` simulated vehicles until SIGINT / SIGTERM.
pub fn fleet(locations: &Path, a: &FleetArgs) -> Outcome {
    let broker = a.common.check()?;
    topic_level("manufacturer", &a.manufacturer)?;
    topic_level("serial-prefix", &a.serial_prefix)?;
    if a.robots == 0 || a.robots > 1000 {
        return Err(Failure::Usage("--robots must be from 1 to 1000".into()));
    }
    let ward = super::usable_ward(locations)?;
    let scenario = super::scenario(a.common.world.scenario.as_deref())?;
    let docks =
        errand::vda::fleet::docks(&ward, a.robots).map_err(|e| problem("fleet::docks", e))?;
    let quit = super::signal_number();
    super::log_to_stderr("fleet-sim");
    let mut threads = Vec::new();
    for (i, dock) in docks.into_iter().enumerate() {
        let me = Identity {
            interface: a.common.interface.clone(),
            manufacturer: a.manufacturer.clone(),
            serial: format!("{}{}", a.serial_prefix, i + 1),
            protocol: a.common.vda_version,
        };
        let cfg = a
            .common
            .config(&ward, locations, me.clone(), &quit, a.common.speed);
        let mut scenario = scenario.clone();
        scenario.start = errand::world::Start::Pose(dock);
        let seed = a.common.world.seed.wrapping_add(i as u64);
        let (ward, broker) = (ward.clone(), broker.clone());
        let t = std::thread::Builder::new()
            .name(format!("vehicle-{}", me.serial))
            .spawn(move || -> Result<(), String> {
                let (sim, start) =
                    errand::session::sim_robot(&ward, scenario, seed).map_err(|d| {
                        d.iter()
                            .map(|d| d.message.clone())
                            .collect::<Vec<_>>()
                            .join("; ")
                    })?;
                let (tx, rx) = errand::vda::vehicle::inbox();
                let mqtt = Mqtt::connect(&broker, &me, tx)?;
                errand::vda::vehicle::run(&cfg, sim, start, &rx, &mqtt);
                let _ = mqtt.close(Duration::from_secs(2));
                Ok(())
            })
            .map_err(|e| {
                problem(
                    "fleet::thread",
                    format!("cannot start vehicle {}: {e}", i + 1),
                )
            })?;
        threads.push(t);
    }
    note!(
        "fleet-sim: {} vehicles {}/v{}/{}/{}1…{} on {}:{}, VDA 5050 {}",
        a.robots,
        a.common.interface,
        a.common.vda_version.major(),
        a.manufacturer,
        a.serial_prefix,
        a.robots,
        broker.host,
        broker.port,
        a.common.vda_version.version()
    );
    let mut failed = Vec::new();
    for t in threads {
        match t.join() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => failed.push(e),
            Err(_) => failed.push("a vehicle's thread panicked".into()),
        }
    }
    if let Some(e) = failed.first() {
        return Err(problem("fleet::vehicle", e.clone()));
    }
    note!("fleet-sim: stopped, every vehicle OFFLINE");
    Ok(ExitCode::SUCCESS)
}
