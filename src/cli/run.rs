//! `errand run`: a mission on the simulator (a dry run) or on a controller over its link.

use std::path::{Path, PathBuf};

use errand::diag::Diagnostic;
use errand::robot::remote::RemoteConfig;
use errand::session::{Progress, RobotError, RunConfig};
use errand::trace::Trace;

use super::{Failure, Outcome, status};

/// Run a mission.
#[derive(clap::Args)]
pub struct RunArgs {
    /// The mission file.
    mission: PathBuf,
    /// Set a parameter: --param item=scissors-mayo (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = super::parse_kv)]
    params: Vec<(String, String)>,
    /// Write the trace (JSON lines) to this file.
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
    /// Print the summary as one JSON document on stdout.
    #[arg(long)]
    json: bool,
    /// Tick at wall-clock pace instead of as fast as possible.
    #[arg(long)]
    realtime: bool,
    /// The robot: `sim` (the built-in simulator), `serial:PATH[@BAUD]` or `tcp:HOST:PORT`
    /// (a controller speaking docs/robot-protocol.md).
    #[arg(long, default_value = "sim", value_name = "ROBOT")]
    robot: String,
    #[command(flatten)]
    world: super::flags::SimWorld,
    #[command(flatten)]
    pace: super::flags::Pace,
    /// A fault profile (docs/files.md): the faults it draws for --seed, as run SEED of
    /// `errand sim --faults FILE` drew them.
    #[arg(long, value_name = "FILE")]
    faults: Option<PathBuf>,
    /// Draw the map, planned paths, true and dead-reckoned trajectories, obstacles met.
    #[arg(long, value_name = "FILE")]
    png: Option<PathBuf>,
    /// Watch the run in a full-screen terminal view: the tree, the blackboard, the map, the
    /// last identify result, the log. Keys: space pause, s step, +/- speed, q quit.
    #[arg(long, conflicts_with = "json")]
    live: bool,
    /// With --live, the dry run's starting speed, × real time, or `max` (changed with +/-).
    #[arg(long, default_value = "1", value_name = "X", requires = "live", value_parser = super::live::parse_speed)]
    speed: f64,
    /// Check and dry-run again every time the mission, a subtree it includes, the locations,
    /// the map, the templates, the scenario or the fault profile is saved (Ctrl-C stops).
    #[arg(long, conflicts_with = "live")]
    watch: bool,
}

impl RunArgs {
    /// The mission file.
    pub fn mission(&self) -> &std::path::Path {
        &self.mission
    }

    /// The files besides the ward's that a run reads: the scenario and the fault profile.
    pub fn inputs(&self) -> Vec<&Path> {
        self.world
            .scenario
            .iter()
            .chain(&self.faults)
            .map(PathBuf::as_path)
            .collect()
    }

    /// The files a run writes (a watch must not take them for edits).
    pub fn outputs(&self) -> Vec<&Path> {
        self.trace
            .iter()
            .chain(&self.png)
            .map(PathBuf::as_path)
            .collect()
    }

    /// Whether it runs on the simulator.
    pub fn simulated(&self) -> bool {
        self.robot == "sim"
    }
}

/// The summary on stdout (text, or `--json`), progress on stderr; exit 1 when the mission
/// failed.
pub fn run(locations: &Path, a: &RunArgs) -> Outcome {
    if a.watch {
        return super::watch::watch(locations, a);
    }
    run_once(locations, a, super::signal_number(), None)
}

/// One run: `interrupt` is the signal flag, `cancel` (a watched file saved) halts it as a
/// cancelled request is halted.
pub fn run_once(
    locations: &Path,
    a: &RunArgs,
    interrupt: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
) -> Outcome {
    let link = super::robot_link(&a.robot)?;
    super::check_rate(a.pace.rate)?;
    if link.is_some() && a.world.scenario.is_some() {
        return Err(Failure::Usage(
            "--scenario describes the simulator's world; a real robot starts where it stands, at the ward's dock".into(),
        ));
    }
    if link.is_some() && a.faults.is_some() {
        return Err(Failure::Usage(
            "--faults draws the simulator's faults; a real robot brings its own".into(),
        ));
    }
    let ward = super::usable_ward(locations)?;
    let specs = errand::actions::declared::<()>().specs();
    let template = errand::mission::load_in(&a.mission, &specs, &ward)?;
    let tree = errand::mission::prepare(&template, &ward, &a.params)?;
    let base = super::scenario(a.world.scenario.as_deref())?;
    let profile = match &a.faults {
        Some(p) => Some(errand::study::Profile::load(p)?),
        None => None,
    };
    // The same scenario as run SEED of `errand sim` with these files.
    let (scenario, drawn) =
        errand::study::scenario_for(&base, profile.as_ref(), &ward, a.world.seed);
    // Outputs never destroy inputs.
    let mut inputs: Vec<&Path> = vec![&a.mission, locations, &ward.map_path];
    inputs.extend(a.world.scenario.as_deref());
    inputs.extend(a.faults.as_deref());
    let dirs: Vec<&Path> = ward.templates.as_deref().into_iter().collect();
    if let Some(t) = &a.trace {
        super::output_file(t, super::OutputKind::Trace, &inputs, &dirs, "--trace")?;
    }
    if let Some(p) = &a.png {
        super::output_file(p, super::OutputKind::Png, &inputs, &dirs, "--png")?;
    }
    let (trace, mut watching) = trace_and_view(a, &ward, &interrupt, link.is_some())?;
    let cfg = RunConfig {
        seed: a.world.seed,
        period: errand::bt::seconds(1.0 / a.pace.rate),
        max_time: errand::bt::seconds(a.pace.max_time.0),
        // The live view paces a dry run itself, at the speed a person chooses.
        realtime: a.realtime && watching.is_none(),
        trace,
        interrupt: Some(interrupt),
        cancel,
        ..RunConfig::default()
    };
    let live = std::io::IsTerminal::is_terminal(&std::io::stderr()) && !a.json;
    let mut line = progress_line(live && watching.is_none());
    let show = |p: &Progress| match &mut watching {
        Some(w) => w.tick(p),
        None => line(p),
    };
    let (summary, log, trace) = match link {
        None => errand::session::dry_run(&tree, ward.clone(), scenario, cfg, show),
        Some(link) => {
            let start = ward.start_pose(&errand::world::Start::Dock)?;
            let remote = errand::session::remote_robot(&ward, &link, RemoteConfig::default())
                .map_err(|e| match e {
                    RobotError::Camera(d) => d,
                    RobotError::Connect(e) => Diagnostic::new("run::robot_link", e.to_string()).with_help(
                        "is the controller on and connected? `errand robot-sim --pty` serves the simulator on a pseudo-terminal",
                    ),
                })?;
            errand::session::run_robot(&tree, ward.clone(), remote, start, cfg, show)
                .map(|end| (end.summary, end.log, end.trace))
        }
    }
    .inspect_err(|_| clear_line(live))?;
    if let Some(mut w) = watching.take() {
        w.finish(errand::view::Outcome {
            status: if summary.ok() { "success" } else { "failure" }.into(),
            failure: summary
                .failure
                .as_ref()
                .map(|f| (f.path.clone(), f.reason.clone())),
            because: summary.because(),
        });
    }
    clear_line(live);
    let mut trace_failed = false;
    if let Some(mut t) = trace
        && let Err(e) = t.finish()
    {
        warnln!("error: writing the trace failed: {e}");
        trace_failed = true;
    }
    if let Some(png) = &a.png {
        draw_run(a, png, &ward, &summary, &log)?;
    }
    if a.json {
        outln!("{}", run_json(a, &tree, &summary, drawn.as_ref()));
    } else {
        out!("{summary}");
    }
    Ok(status(summary.ok() && !trace_failed))
}

fn clear_line(live: bool) {
    if live {
        eprint!("\r\x1b[K");
    }
}

/// What the run shows while it goes: each logged line, and on a terminal one line that keeps
/// being rewritten with the running node and the pose.
fn progress_line(live: bool) -> impl FnMut(&Progress) {
    let mut last_shown = -1.0;
    move |p: &Progress| {
        for (t, line) in &p.notes {
            clear_line(live);
            note!("[{:>8.2} s] {line}", t.as_secs_f64());
        }
        if live && !super::quiet() && p.t - last_shown >= 0.5 {
            last_shown = p.t;
            let left = p
                .distance_left
                .map(|d| format!(", {d:.1} m to go"))
                .unwrap_or_default();
            eprint!(
                "\r\x1b[K[{:>8.2} s] {} at ({:.2}, {:.2}){left}",
                p.t,
                errand::diag::printable(&p.node),
                p.pose[0],
                p.pose[1]
            );
        }
    }
}

/// The run's picture, captioned, written to `png`.
fn draw_run(
    a: &RunArgs,
    png: &Path,
    ward: &errand::world::Ward,
    summary: &errand::session::Summary,
    log: &errand::session::RunLog,
) -> Result<(), Failure> {
    let img = errand::render::run_picture(&ward.map, &ward.passable, log);
    let robot = if a.robot == "sim" {
        format!("seed {}", a.world.seed)
    } else {
        a.robot.clone()
    };
    let outcome = if summary.ok() { "success" } else { "FAILED" };
    let mut caption =
        errand::render::Caption::new(format!("{} - {robot} - {outcome}", summary.mission), ward);
    caption.lines.push(format!(
        "{:.1} s mission time, {:.1} m driven, {} replans, {} collisions",
        summary.sim_time_s, summary.distance_m, summary.replans, summary.collisions
    ));
    caption.legend = errand::render::run_legend();
    if let Some(f) = &summary.failure {
        caption.failure = log
            .truth
            .last()
            .or(log.estimate.last())
            .map(|&p| (p, errand::render::failure_label(&f.path, &f.reason)));
        caption.lines.push(format!("failed at {}", f.path));
    }
    let img = errand::render::explain(&img, &ward.map, &caption);
    super::save_png(&img, png, "run::png")?;
    Ok(())
}

/// The run's `--json` document: the summary, and every input it came from.
/// The parameters' values a run uses (given with `--param`, or defaults), as text.
pub(super) fn param_values(tree: &errand::bt::Tree) -> std::collections::BTreeMap<String, String> {
    tree.params
        .iter()
        .filter_map(|p| {
            let v = p.default.as_ref()?;
            let text = if v.is_string() {
                v.clone().into_string().unwrap_or_default()
            } else if let (errand::bt::ValueType::Duration, Ok(s)) = (&p.ty, v.as_float()) {
                // As `--param` takes it.
                format!("{s}s")
            } else {
                v.to_string()
            };
            Some((p.name.clone(), text))
        })
        .collect()
}

fn run_json(
    a: &RunArgs,
    tree: &errand::bt::Tree,
    summary: &errand::session::Summary,
    drawn: Option<&errand::study::Drawn>,
) -> serde_json::Value {
    let mut doc = summary.json();
    if let Some(o) = doc.as_object_mut() {
        let sim = a.robot == "sim";
        // Every result names its inputs.
        o.insert(
            "mission_file".into(),
            a.mission.display().to_string().into(),
        );
        // Every parameter the run used: given, or its default.
        o.insert("params".into(), serde_json::json!(param_values(tree)));
        o.insert("robot".into(), a.robot.clone().into());
        o.insert(
            "seed".into(),
            if sim {
                a.world.seed.into()
            } else {
                serde_json::Value::Null
            },
        );
        o.insert(
            "scenario".into(),
            serde_json::json!(a.world.scenario.as_ref().map(|p| p.display().to_string())),
        );
        let faults = match (&a.faults, drawn) {
            (Some(p), Some(d)) => {
                let mut f = serde_json::json!(d);
                if let Some(m) = f.as_object_mut() {
                    m.insert("profile".into(), p.display().to_string().into());
                }
                f
            }
            _ => serde_json::Value::Null,
        };
        o.insert("faults".into(), faults);
    }
    doc
}

/// The run's trace (`--trace`) and live view (`--live`): the view taps the trace.
fn trace_and_view(
    a: &RunArgs,
    ward: &errand::world::Ward,
    interrupt: &std::sync::Arc<std::sync::atomic::AtomicUsize>,
    real_robot: bool,
) -> Result<(Option<Trace>, Option<super::live::Live>), Failure> {
    let trace = match &a.trace {
        Some(path) => Some(Trace::writer(Box::new(
            std::fs::File::create(path).map_err(|e| {
                super::problem(
                    "run::trace",
                    format!("cannot write the trace to {}: {e}", path.display()),
                )
            })?,
        ))),
        None => None,
    };
    let mut watching = None;
    let trace = if a.live && super::live::available() {
        let (tx, rx) = std::sync::mpsc::channel();
        let screen = super::live::Screen::open()
            .map_err(|e| super::problem("run::live", format!("cannot take the terminal: {e}")))?;
        watching = Some(super::live::Live::new(
            screen,
            errand::view::Backdrop::of(ward),
            rx,
            a.speed,
            interrupt.clone(),
            real_robot,
        ));
        Some(match trace {
            Some(t) => t.with_tap(tx),
            None => Trace::tapped(tx),
        })
    } else {
        if a.live {
            note!("--live needs a terminal (stdin and stderr); showing the run as lines instead");
        }
        trace
    };
    Ok((trace, watching))
}
