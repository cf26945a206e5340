//! `errand robot-sim`: the simulated robot behind the robot link (docs/robot-protocol.md), on a
//! serial device, a pseudo-terminal or TCP: hardware-in-the-loop testing without hardware.

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use errand::line::{Port, open_serial};
use errand::sim::serve::{LinkOptions, RobotServer};

use super::{Failure, Outcome, problem};

/// The simulated robot behind the robot link (docs/robot-protocol.md): hardware-in-the-loop
/// testing without hardware. `run --robot serial:PATH` against it, in lockstep, gives the
/// same outcome and trace as `run --robot sim` with the same seed.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("where").required(true).args(["port", "pty", "listen"])))]
pub struct RobotSimArgs {
    /// Serve on this serial device (e.g. one end of a null-modem cable).
    #[arg(long, value_name = "PATH")]
    port: Option<String>,
    /// Make a pseudo-terminal and serve on it; its path is printed on the first line.
    #[arg(long)]
    pty: bool,
    /// Serve on TCP: `PORT` on loopback (127.0.0.1), or `HOST:PORT` (port 0: any; the address
    /// is printed on the first line). The link has no authentication: anyone who can reach the
    /// port drives the robot, so keep it on loopback or a closed network.
    #[arg(long, value_name = "[HOST:]PORT")]
    listen: Option<String>,
    /// Close a TCP connection that has sent nothing for this long, so the next host can connect.
    #[arg(long, default_value = "10s", value_name = "DURATION", value_parser = super::parse_duration_arg)]
    idle_timeout: f64,
    /// Baud rate of --port.
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
    #[command(flatten)]
    world: super::flags::SimWorld,
    /// Garble this fraction of the lines the simulator sends (tests the host's retries).
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    line_noise: f64,
    /// How pictures travel: `png` (lossless) or `jpeg:Q` (quality 1–100; a fraction of the
    /// bytes, so of the time on a slow line: BENCHMARKS.md measures what each costs identify).
    #[arg(long, default_value = "jpeg:70", value_name = "png|jpeg:Q", value_parser = parse_picture)]
    picture: Picture,
}

/// How pictures travel: JPEG at this quality, or PNG (`None`).
#[derive(Debug, Clone, Copy)]
struct Picture(Option<u8>);

/// `--picture`: `png`, or `jpeg:Q`.
fn parse_picture(s: &str) -> Result<Picture, String> {
    if s.eq_ignore_ascii_case("png") {
        return Ok(Picture(None));
    }
    let q = s
        .strip_prefix("jpeg:")
        .or_else(|| s.strip_prefix("JPEG:"))
        .ok_or_else(|| format!("`{s}` is not `png` or `jpeg:Q`"))?;
    match q.parse::<u8>() {
        Ok(q) if (1..=100).contains(&q) => Ok(Picture(Some(q))),
        _ => Err(format!("`{q}` is not a JPEG quality: give 1 to 100")),
    }
}

fn announce(line: &str) {
    outln!("{line}");
    let _ = std::io::stdout().flush();
}

/// `errand robot-sim`: serves until interrupted; the simulated robot keeps its state from one
/// connection to the next, as a real robot does.
pub fn robot_sim(locations: &Path, a: &RobotSimArgs) -> Outcome {
    if !(0.0..=0.5).contains(&a.line_noise) {
        return Err(Failure::Usage(
            "--line-noise must be between 0 and 0.5".into(),
        ));
    }
    let ward = super::usable_ward(locations)?;
    let scenario = super::scenario(a.world.scenario.as_deref())?;
    let (sim, _) = errand::session::sim_robot(&ward, scenario, a.world.seed)?;
    let mut server = RobotServer::new(
        sim,
        LinkOptions {
            line_noise: a.line_noise,
            seed: a.world.seed,
            jpeg_quality: a.picture.0,
        },
    );
    let stop = super::stop_flag();
    let fail = |msg: String| -> Outcome { Err(problem("robot_sim::port", msg)) };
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
                Err(e) if first => return fail(e.to_string()),
                // The cable was pulled: wait for the port to come back.
                Err(_) => std::thread::sleep(Duration::from_millis(200)),
            }
        }
    } else if let Some(addr) = &a.listen {
        let addr = if addr.parse::<u16>().is_ok() {
            format!("127.0.0.1:{addr}")
        } else {
            addr.clone()
        };
        if !(a.idle_timeout.is_finite() && a.idle_timeout > 0.0) {
            return Err(Failure::Usage(
                "--idle-timeout must be a positive duration".into(),
            ));
        }
        let idle = errand::bt::seconds(a.idle_timeout);
        let listener = match std::net::TcpListener::bind(&addr) {
            Ok(l) => l,
            Err(e) => return fail(format!("cannot listen on {addr}: {e}")),
        };
        let _ = listener.set_nonblocking(true);
        let shown = listener
            .local_addr()
            .map_or(addr.clone(), |a| a.to_string());
        if listener.local_addr().is_ok_and(|a| !a.ip().is_loopback()) {
            eprintln!(
                "robot-sim: warning: listening on {shown}, beyond this machine; the robot link has no authentication (anyone who reaches the port drives the robot)"
            );
        }
        announce(&format!(
            "robot-sim: serving the simulated robot on tcp:{shown}"
        ));
        while !stop.load(Ordering::Relaxed) {
            match listener.accept() {
                Ok((stream, peer)) => {
                    let _ = stream.set_nonblocking(false);
                    let _ = stream.set_nodelay(true);
                    if let Some(why) = server.serve_for(stream, &stop, Some(idle)) {
                        warnln!("robot-sim: {peer}: {why}");
                    }
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    }
    note!(
        "robot-sim: {} commands, {} answered again, {} lines refused, {} garbled on purpose",
        server.stats.commands,
        server.stats.repeated,
        server.stats.refused,
        server.stats.garbled
    );
    Ok(ExitCode::SUCCESS)
}

fn serve_until<P: Port>(server: &mut RobotServer, port: P, stop: &AtomicBool, what: &str) {
    if let Some(why) = server.serve(port, stop) {
        warnln!("robot-sim: {what}: {why}");
    }
}
