//! `errand trace`: a recorded run replayed in the live view, summed up, or exported.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use errand::diag::{Diagnostic, SourceFile, Span};
use errand::trace::Event;
use errand::view::{Backdrop, Footer, View};

use super::live::{Key, SPEEDS, Screen};
use super::{Failure, Outcome};

/// What to do with a trace.
#[derive(clap::Subcommand)]
pub enum TraceCommand {
    /// Show a recorded run in the live view, with seeking: space pause, +/- speed, ←/→ 10 s,
    /// PgUp/PgDn 60 s, Home/End, s one event, q quit.
    Replay(ReplayArgs),
    /// How a recorded run ended (the failure's node and cause) and the time spent in each node.
    Summary(SummaryArgs),
    /// The run as MCAP with JSON-schema channels (poses, path, sonar, node status, log, the tray
    /// camera's pictures), to open in Foxglove.
    Export(ExportArgs),
}

/// `trace export`.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// The trace (JSON lines) written by `run --trace`.
    trace: PathBuf,
    /// The MCAP file to write.
    #[arg(long, value_name = "FILE")]
    mcap: PathBuf,
}

/// `trace replay`.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// The trace (JSON lines) written by `run --trace`.
    trace: PathBuf,
    /// Replay speed, × the run's own time, or `max`.
    #[arg(long, default_value = "1", value_name = "X", value_parser = super::live::parse_speed)]
    speed: f64,
}

/// `trace summary`.
#[derive(clap::Args)]
pub struct SummaryArgs {
    /// The trace (JSON lines) written by `run --trace`.
    trace: PathBuf,
    /// Print it as one JSON document.
    #[arg(long)]
    json: bool,
}

/// Runs a `trace` subcommand.
pub fn trace(locations: &Path, command: &TraceCommand) -> Outcome {
    match command {
        TraceCommand::Replay(a) => replay(locations, a),
        TraceCommand::Summary(a) => summary(a),
        TraceCommand::Export(a) => export(locations, a),
    }
}

fn export(locations: &Path, a: &ExportArgs) -> Outcome {
    let events = read(&a.trace, ["trace::read", "trace::line"])?;
    // The ward's map goes on `/map`, so Foxglove shows the walls; a trace from elsewhere is
    // still exported, without it, and says so.
    let map = match super::usable_ward(locations) {
        Ok(w) => Some(errand::trace::mcap::MapGrid {
            width: w.map.width,
            height: w.map.height,
            resolution: w.map.resolution,
            origin: w.map.origin,
            cells: w.map.ros_data(),
        }),
        Err(_) => {
            note!(
                "note: no usable ward at {}: the export has no /map",
                locations.display()
            );
            None
        }
    };
    super::output_file(
        &a.mcap,
        super::OutputKind::Mcap,
        &[a.trace.as_path()],
        &[],
        "--mcap",
    )?;
    let file = std::fs::File::create(&a.mcap).map_err(|e| {
        super::problem(
            "trace::mcap",
            format!("cannot write {}: {e}", a.mcap.display()),
        )
    })?;
    let counts = errand::trace::mcap::write(&events, map.as_ref(), std::io::BufWriter::new(file))
        .map_err(|e| {
        super::problem(
            "trace::mcap",
            format!("writing {} failed: {e}", a.mcap.display()),
        )
    })?;
    let total: u64 = counts.values().sum();
    note!(
        "{}: {} on {} (open it in Foxglove)",
        a.mcap.display(),
        errand::diag::count(total as usize, "message", "messages"),
        errand::diag::count(counts.len(), "channel", "channels")
    );
    Ok(ExitCode::SUCCESS)
}

/// The events of the trace at `path`; a line that is no event is a diagnostic at that line.
/// `codes`: the diagnostics' codes for an unreadable file and for a bad line.
pub fn read(path: &Path, codes: [&'static str; 2]) -> Result<Vec<Event>, Failure> {
    let [read_code, line_code] = codes;
    let text = errand::diag::read_text(path, &path.display().to_string(), read_code, "the trace")?
        .text()
        .to_string();
    let events = errand::trace::read(&text).map_err(|(line, why)| {
        let file = SourceFile::new(path.display().to_string(), text.clone());
        let at = file.offset_of(line, 1);
        let len = text
            .get(at..)
            .and_then(|rest| rest.find('\n'))
            .unwrap_or(text.len().saturating_sub(at));
        Diagnostic::at(
            line_code,
            &file,
            Span::new(at, len),
            format!("line {line} is not a trace event: {why}"),
            "this line",
        )
        .with_help("a trace is what `errand run --trace FILE` writes: one JSON event a line")
    })?;
    Ok(events)
}

fn summary(a: &SummaryArgs) -> Outcome {
    let events = read(&a.trace, ["trace::read", "trace::line"])?;
    let d = errand::trace::digest(&events);
    if a.json {
        outln!("{}", serde_json::json!(d));
    } else {
        let name = if d.mission.is_empty() {
            a.trace.display().to_string()
        } else {
            format!("mission `{}`", d.mission)
        };
        match (&d.failed_node, &d.reason) {
            (Some(node), Some(why)) => outln!("{name}: {}: {node}: {why}", d.status),
            _ => outln!("{name}: {}", d.status),
        }
        if let Some(chain) = &d.because {
            outln!("  failed because: {chain}");
        }
        outln!(
            "  {:.1} s mission time, {}",
            d.sim_time_s,
            errand::diag::count(d.events, "event", "events")
        );
        if !d.nodes.is_empty() {
            outln!("time per node (running, all runs together), most first:");
            // A path longer than a terminal line is cut (and a width past 65,535 would panic).
            let path = |p: &str| errand::diag::cut(p, PATH_SHOWN);
            let width = d
                .nodes
                .iter()
                .map(|n| n.path.chars().count().min(PATH_SHOWN))
                .max()
                .unwrap_or(0);
            for n in &d.nodes {
                let failed = if n.failures > 0 {
                    format!(", failed {}×", n.failures)
                } else {
                    String::new()
                };
                outln!(
                    "  {:<width$}  {:>8.1} s  {:>3}× run{failed}",
                    path(&n.path),
                    n.running_s,
                    n.runs
                );
            }
        }
    }
    Ok(if d.status == "success" {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn replay(locations: &Path, a: &ReplayArgs) -> Outcome {
    let events = read(&a.trace, ["trace::read", "trace::line"])?;
    if events.is_empty() {
        return Err(Diagnostic::new(
            "trace::empty",
            format!("{} holds no events", a.trace.display()),
        )
        .into());
    }
    if !super::live::available() {
        return Err(Diagnostic::new(
            "trace::no_terminal",
            "a replay is shown on a terminal, and stdin or stderr is not one",
        )
        .with_help("`errand trace summary TRACE` prints how the run went; `errand render TRACE --png FILE` draws it")
        .into());
    }
    // The map comes from the ward; a trace from elsewhere still replays, without it.
    let backdrop = super::usable_ward(locations)
        .map(|w| Backdrop::of(&w))
        .unwrap_or_default();
    let end = events.iter().map(|e| e.t).fold(0.0, f64::max);
    let mut screen = Screen::open()
        .map_err(|e| super::problem("trace::replay", format!("cannot take the terminal: {e}")))?;
    let mut player = Player {
        events: &events,
        view: View::new(),
        next: 0,
        at: 0.0,
    };
    let mut speed = super::live::speed_index(a.speed);
    let mut paused = false;
    let mut clock = Instant::now();
    loop {
        let now = Instant::now();
        if !paused {
            let s = SPEEDS.get(speed).copied().unwrap_or(1.0);
            let dt = now.duration_since(clock).as_secs_f64() * s;
            player.seek((player.at + if dt.is_finite() { dt } else { end }).min(end));
            if player.at >= end {
                paused = true;
            }
        }
        clock = now;
        let footer = Footer {
            mode: "replay".into(),
            keys: "space pause · +/- speed · ←/→ 10 s · PgUp/PgDn 60 s · Home/End · s one event · q quit".into(),
            pace: super::live::pace_text(paused, SPEEDS.get(speed).copied().unwrap_or(1.0)),
            position: Some((player.at, end)),
        };
        screen.draw(&player.view, &backdrop, &footer);
        let Some(k) = super::live::key(Duration::from_millis(50)) else {
            continue;
        };
        match k {
            Key::Quit => break,
            Key::Pause if player.at >= end => {
                // At the end, play again from the start.
                player.seek(0.0);
                paused = false;
            }
            Key::Pause => paused = !paused,
            Key::Faster => speed = (speed + 1).min(SPEEDS.len() - 1),
            Key::Slower => speed = speed.saturating_sub(1),
            Key::Seek(s) => player.seek((player.at + s).clamp(0.0, end)),
            Key::Start => player.seek(0.0),
            Key::End => player.seek(end),
            Key::Step => {
                paused = true;
                player.step();
            }
        }
        clock = Instant::now();
    }
    drop(screen);
    Ok(ExitCode::SUCCESS)
}

/// A trace played up to a mission time: forwards by applying the next events, backwards by
/// folding again from the start (a fetch run's trace takes milliseconds).
struct Player<'a> {
    events: &'a [Event],
    view: View,
    next: usize,
    at: f64,
}

impl Player<'_> {
    fn seek(&mut self, t: f64) {
        if t < self.at {
            self.view = View::new();
            self.next = 0;
        }
        while let Some(e) = self.events.get(self.next).filter(|e| e.t <= t) {
            self.view.apply(e);
            self.next += 1;
        }
        self.at = t;
        self.view.t = t;
    }

    fn step(&mut self) {
        if let Some(e) = self.events.get(self.next) {
            self.view.apply(e);
            self.next += 1;
            self.at = e.t;
        }
    }
}

/// The longest node path `trace summary` shows, characters; a longer one ends in `…`.
const PATH_SHOWN: usize = 120;
