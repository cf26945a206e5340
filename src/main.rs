//! The `errand` command line: parses arguments, calls the library, prints, exits.
//! Exit codes: 0 success, 1 mission failed or input invalid (with a diagnostic), 2 usage error.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

mod cli;

use clap::{Parser, Subcommand, ValueEnum};
use errand::bt::{self, Registry};
use errand::diag::Diagnostic;
use errand::mission;
use errand::plan::{Algorithm, Cell, NoPath, Passable, Planner};
use errand::trace::Trace;
use errand::world::{OccupancyGrid, Ward};

#[derive(Parser)]
#[command(
    name = "errand",
    version,
    about = "Check, dry-run and run hospital robot missions"
)]
struct Cli {
    /// The ward: its location library (map, templates, names).
    #[arg(
        long,
        global = true,
        value_name = "FILE",
        default_value = "locations.yaml"
    )]
    locations: PathBuf,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check missions against the node vocabulary and the robot's actions.
    Check {
        /// Mission files (.yaml or .rhai).
        #[arg(required = true)]
        missions: Vec<PathBuf>,
        /// One line per problem (`file:line:col: message`), for editors and scripts.
        #[arg(long)]
        brief: bool,
    },
    /// Print a mission's tree.
    Tree {
        /// The mission file.
        mission: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = TreeFormat::Text)]
        format: TreeFormat,
    },
    /// Run a mission.
    Run {
        /// The mission file.
        mission: PathBuf,
        /// Set a parameter: --param item=scissors-mayo (repeatable).
        #[arg(long = "param", value_name = "NAME=VALUE", value_parser = parse_kv)]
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
        /// Control rate in Hz.
        #[arg(long, default_value_t = 20.0, value_name = "HZ")]
        rate: f64,
        /// Stop (and fail) a run that has not finished after this much mission time.
        #[arg(long, default_value = "2h", value_name = "DURATION", value_parser = parse_duration_arg)]
        max_time: f64,
        /// The robot: `sim` (the built-in simulator), `serial:PATH[@BAUD]` or `tcp:HOST:PORT`
        /// (a controller speaking docs/robot-protocol.md).
        #[arg(long, default_value = "sim", value_name = "ROBOT")]
        robot: String,
        /// Seed of the simulator's randomness.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// What the world does in the dry run (obstacles, noise, start).
        #[arg(long, value_name = "FILE")]
        scenario: Option<PathBuf>,
        /// Draw the map, planned paths, true and dead-reckoned trajectories, obstacles met.
        #[arg(long, value_name = "FILE")]
        png: Option<PathBuf>,
    },
    /// Plan a path on a map: between two locations of the ward, or two points.
    Plan {
        /// The map (map_server YAML or Moving AI .map); default: the ward's.
        #[arg(long, value_name = "MAP")]
        map: Option<PathBuf>,
        /// Where from: a location name, or `x,y` (metres; cells with --cells).
        #[arg(long, value_name = "A", allow_hyphen_values = true)]
        from: String,
        /// Where to: a location name, or `x,y`.
        #[arg(long, value_name = "B", allow_hyphen_values = true)]
        to: String,
        /// `x,y` are grid cells (column, row from the top) and the robot is a point.
        #[arg(long)]
        cells: bool,
        /// The robot's radius in metres (default: the ward's, or 0.25).
        #[arg(long, value_name = "M")]
        radius: Option<f64>,
        /// Which search.
        #[arg(long, value_enum, default_value_t = Search::Jps)]
        algorithm: Search,
        /// Draw the map, the inflated obstacles, the path and both ends.
        #[arg(long, value_name = "FILE")]
        png: Option<PathBuf>,
        /// Print one JSON document on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Maps: make a map_server map from a text drawing.
    Map {
        #[command(subcommand)]
        command: MapCommand,
    },
    /// Draw a run from its trace: map, planned paths, true and dead-reckoned trajectories.
    Render {
        /// The trace (JSON lines) written by `run --trace`.
        trace: PathBuf,
        /// The picture to write.
        #[arg(long, value_name = "FILE")]
        png: PathBuf,
    },
    /// List every node and action a mission can use, with their arguments.
    Nodes,
    /// Every DataMatrix code in a picture, with its text and four corners.
    Barcodes {
        /// The picture (PNG, PGM, BMP).
        image: PathBuf,
        /// Print one JSON document.
        #[arg(long)]
        json: bool,
    },
    /// Which instruments in a tray lie on top, and where to grip the next one.
    Identify {
        /// The tray picture.
        #[arg(required_unless_present = "eval")]
        image: Option<PathBuf>,
        /// Measure the pipeline over the scenes (`scene generate`) in this directory instead.
        #[arg(long, value_name = "DIR", conflicts_with = "image")]
        eval: Option<PathBuf>,
        /// The template library (default: the ward's, else ./templates).
        #[arg(long, value_name = "DIR")]
        templates: Option<PathBuf>,
        /// Print one JSON document.
        #[arg(long)]
        json: bool,
        /// Draw codes, template edges, the occupancy map and the pick point.
        #[arg(long, value_name = "FILE")]
        overlay: Option<PathBuf>,
    },
    /// Circles in a picture (finger rings, bosses): Ballard's Hough transform with gradient
    /// direction; centre, radius and score of each.
    Circles {
        /// The picture (PNG, PGM, BMP).
        image: PathBuf,
        /// Smallest radius, pixels.
        #[arg(long, default_value_t = 8.0, value_name = "R")]
        min_r: f64,
        /// Largest radius, pixels.
        #[arg(long, default_value_t = 80.0, value_name = "R")]
        max_r: f64,
        /// Look for ellipses too (tilted circles): centres the circle test cannot explain,
        /// fitted as conics.
        #[arg(long)]
        ellipses: bool,
        /// Print one JSON document.
        #[arg(long)]
        json: bool,
        /// Draw the circles found on the picture.
        #[arg(long, value_name = "FILE")]
        overlay: Option<PathBuf>,
    },
    /// The simulated robot behind the robot link (docs/robot-protocol.md): hardware-in-the-loop
    /// testing without hardware. `run --robot serial:PATH` against it, in lockstep, gives the
    /// same outcome and trace as `run --robot sim` with the same seed.
    RobotSim(cli::link::RobotSimArgs),
    /// Take the ward's requests over a serial line (`FETCH <item> [FROM <loc>] [TO <loc>]`,
    /// STATUS, CANCEL, HELP; docs/serial-requests.md), journal them and run each as a mission.
    Serve(cli::link::ServeArgs),
    /// Generated trays of instruments, with ground truth.
    Scene {
        #[command(subcommand)]
        command: SceneCommand,
    },
    /// The instrument template library.
    Templates {
        #[command(subcommand)]
        command: TemplatesCommand,
    },
}

#[derive(Subcommand)]
enum SceneCommand {
    /// Pile instruments into trays under varied lighting: a PNG and a ground-truth JSON each.
    Generate {
        /// The template library.
        #[arg(long, default_value = "templates", value_name = "DIR")]
        templates: PathBuf,
        /// How many scenes.
        #[arg(long, default_value_t = 10)]
        count: usize,
        /// Seed of the series: the same seed makes the same scenes.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Where to write them.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Picture width, pixels.
        #[arg(long, default_value_t = 1600)]
        width: usize,
        /// Picture height, pixels.
        #[arg(long, default_value_t = 1200)]
        height: usize,
    },
}

#[derive(Subcommand)]
enum TemplatesCommand {
    /// Draw the demo library (synthetic instruments with real DataMatrix codes), reproducibly.
    Generate {
        /// Where to write library.yaml and the images.
        #[arg(long, default_value = "templates", value_name = "DIR")]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum MapCommand {
    /// Draw `#` walls, `.` floor and spaces (unknown) from a text file as a PGM + YAML map.
    FromText {
        /// The drawing.
        text: PathBuf,
        /// The map YAML to write (the PGM goes beside it).
        #[arg(long, value_name = "YAML")]
        out: PathBuf,
        /// Metres each character stands for.
        #[arg(long, default_value_t = 0.5, value_name = "M")]
        cell: f64,
        /// Metres per pixel of the image.
        #[arg(long, default_value_t = 0.05, value_name = "M")]
        resolution: f64,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Search {
    Jps,
    Astar,
}

#[derive(Clone, Copy, ValueEnum)]
enum TreeFormat {
    Text,
    Dot,
    Btcpp,
}

fn parse_kv(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.to_string())),
        _ => Err(format!("`{s}` is not NAME=VALUE")),
    }
}

pub(crate) fn parse_duration_arg(s: &str) -> Result<f64, String> {
    mission::parse_duration(s)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check { missions, brief } => check(&cli.locations, &missions, brief),
        Command::Plan {
            map,
            from,
            to,
            cells,
            radius,
            algorithm,
            png,
            json,
        } => plan(&PlanOptions {
            locations: cli.locations.clone(),
            map,
            from,
            to,
            cells,
            radius,
            algorithm: match algorithm {
                Search::Jps => Algorithm::Jps,
                Search::Astar => Algorithm::AStar,
            },
            png,
            json,
        }),
        Command::Map {
            command:
                MapCommand::FromText {
                    text,
                    out,
                    cell,
                    resolution,
                },
        } => map_from_text(&text, &out, cell, resolution),
        Command::Tree { mission, format } => tree(&cli.locations, &mission, format),
        Command::Run {
            mission,
            params,
            trace,
            json,
            realtime,
            rate,
            max_time,
            robot,
            seed,
            scenario,
            png,
        } => run(&RunOptions {
            locations: cli.locations.clone(),
            mission,
            params,
            trace,
            json,
            realtime,
            rate,
            max_time,
            robot,
            seed,
            scenario,
            png,
        }),
        Command::Render { trace, png } => render(&cli.locations, &trace, &png),
        Command::Circles {
            image,
            min_r,
            max_r,
            ellipses,
            json,
            overlay,
        } => cli::vision::circles(&image, min_r, max_r, ellipses, json, overlay.as_deref()),
        Command::RobotSim(a) => cli::link::robot_sim(&cli.locations, &a),
        Command::Serve(a) => cli::link::serve(&cli.locations, &a),
        Command::Barcodes { image, json } => cli::vision::barcodes(&image, json),
        Command::Identify {
            image,
            eval,
            templates,
            json,
            overlay,
        } => {
            let templates =
                templates.unwrap_or_else(|| cli::vision::ward_templates(&cli.locations));
            cli::vision::identify(
                image.as_deref(),
                eval.as_deref(),
                &templates,
                json,
                overlay.as_deref(),
            )
        }
        Command::Scene {
            command:
                SceneCommand::Generate {
                    templates,
                    count,
                    seed,
                    out,
                    width,
                    height,
                },
        } => cli::vision::scene_generate(&templates, count, seed, &out, (width, height)),
        Command::Templates {
            command: TemplatesCommand::Generate { out },
        } => cli::vision::templates_generate(&out),
        Command::Nodes => {
            print!(
                "{}",
                errand::bt::export::reference(errand::actions::ROBOT_ACTIONS)
            );
            ExitCode::SUCCESS
        }
    }
}

pub(crate) fn report(diags: Vec<Diagnostic>) {
    let mut err = std::io::stderr().lock();
    for d in diags {
        let _ = writeln!(err, "{:?}", miette::Report::new(d));
    }
}

fn registry() -> Registry<()> {
    errand::actions::declared()
}

fn print_diags(diags: Vec<Diagnostic>, brief: bool) {
    if brief {
        for d in &diags {
            eprintln!("{}", d.one_line());
        }
    } else {
        report(diags);
    }
}

fn check(locations: &Path, missions: &[PathBuf], brief: bool) -> ExitCode {
    let specs = registry().specs();
    let ward = match Ward::load(locations) {
        Ok(w) => w,
        Err(d) => {
            print_diags(d, brief);
            println!("bad {}  the ward cannot be loaded", locations.display());
            return ExitCode::from(1);
        }
    };
    let mut bad = 0;
    if !ward.problems.is_empty() {
        bad += 1;
        print_diags(ward.problems.clone(), brief);
        println!(
            "bad {}  {} unusable locations",
            locations.display(),
            ward.problems.len()
        );
    }
    for path in missions {
        match mission::load_in(path, &specs, &ward).and_then(|t| {
            let d = mission::check_ward(&t, &ward);
            if d.is_empty() { Ok(t) } else { Err(d) }
        }) {
            Ok(t) => println!(
                "ok  {}  mission `{}`: {} nodes, {} params",
                path.display(),
                t.name,
                t.len(),
                t.params.len()
            ),
            Err(diags) => {
                bad += 1;
                let n = diags.len();
                print_diags(diags, brief);
                println!(
                    "bad {}  {n} problem{}",
                    path.display(),
                    if n == 1 { "" } else { "s" }
                );
            }
        }
    }
    if missions.len() > 1 {
        println!(
            "checked {} missions: {} ok, {bad} with problems",
            missions.len(),
            missions.len() - bad
        );
    }
    if bad == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn tree(locations: &Path, path: &std::path::Path, format: TreeFormat) -> ExitCode {
    let specs = registry().specs();
    // The ward when there is one: Rhai missions may loop over its locations.
    let loaded = match Ward::load(locations) {
        Ok(w) => mission::load_in(path, &specs, &w),
        Err(_) => mission::load(path, &specs),
    };
    match loaded {
        Ok(t) => {
            let out = match format {
                TreeFormat::Text => bt::export::text(&t),
                TreeFormat::Dot => bt::export::dot(&t),
                TreeFormat::Btcpp => bt::export::btcpp(&t, &specs),
            };
            print!("{out}");
            ExitCode::SUCCESS
        }
        Err(diags) => {
            report(diags);
            ExitCode::from(1)
        }
    }
}

struct RunOptions {
    locations: PathBuf,
    mission: PathBuf,
    params: Vec<(String, String)>,
    trace: Option<PathBuf>,
    json: bool,
    realtime: bool,
    rate: f64,
    max_time: f64,
    robot: String,
    seed: u64,
    scenario: Option<PathBuf>,
    png: Option<PathBuf>,
}

fn run(o: &RunOptions) -> ExitCode {
    let link = if o.robot == "sim" {
        None
    } else {
        match errand::robot::remote::parse_spec(&o.robot) {
            Ok(l) => Some(l),
            Err(e) => {
                eprintln!("error: --robot: {e}");
                return ExitCode::from(2);
            }
        }
    };
    if !(o.rate.is_finite() && o.rate > 0.0 && o.rate <= 10_000.0) {
        eprintln!("error: --rate must be between 0 and 10000 Hz");
        return ExitCode::from(2);
    }
    let ward = match Ward::load(&o.locations) {
        Ok(w) if w.problems.is_empty() => std::sync::Arc::new(w),
        Ok(w) => {
            report(w.problems);
            return ExitCode::from(1);
        }
        Err(d) => {
            report(d);
            return ExitCode::from(1);
        }
    };
    let specs = registry().specs();
    let mut tree = match mission::load_in(&o.mission, &specs, &ward) {
        Ok(t) => t,
        Err(d) => {
            report(d);
            return ExitCode::from(1);
        }
    };
    if let Err(d) = mission::apply_params(&mut tree, &o.params) {
        report(d);
        return ExitCode::from(1);
    }
    let mut problems = mission::missing_params(&tree);
    problems.extend(mission::check_ward(&tree, &ward));
    problems.extend(mission::check_param_locations(&tree, &ward));
    if !problems.is_empty() {
        report(problems);
        return ExitCode::from(1);
    }
    let scenario = match &o.scenario {
        Some(p) => match errand::sim::Scenario::load(p) {
            Ok(s) => s,
            Err(d) => {
                report(d);
                return ExitCode::from(1);
            }
        },
        None => errand::sim::Scenario::default(),
    };
    let trace = match &o.trace {
        Some(path) => match std::fs::File::create(path) {
            Ok(f) => Some(Trace::writer(Box::new(f))),
            Err(e) => {
                report(vec![Diagnostic::new(
                    "run::trace",
                    format!("cannot write the trace to {}: {e}", path.display()),
                )]);
                return ExitCode::from(1);
            }
        },
        None => None,
    };
    let interrupt = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Without the handler Ctrl-C still ends the process; the run is then just not halted.
        let _ = signal_hook::flag::register(signal, interrupt.clone());
    }
    let cfg = errand::session::RunConfig {
        seed: o.seed,
        period: Duration::from_secs_f64(1.0 / o.rate),
        max_time: Duration::from_secs_f64(o.max_time),
        realtime: o.realtime,
        trace,
        interrupt: Some(interrupt),
        cancel: None,
    };
    let live = std::io::IsTerminal::is_terminal(&std::io::stderr()) && !o.json;
    let mut last_shown = -1.0;
    let show = |p: &errand::session::Progress| {
        for (t, line) in &p.notes {
            if live {
                eprint!("\r\x1b[K");
            }
            eprintln!("[{:>8.2} s] {line}", t.as_secs_f64());
        }
        if live && p.t - last_shown >= 0.5 {
            last_shown = p.t;
            let left = p
                .distance_left
                .map(|d| format!(", {d:.1} m to go"))
                .unwrap_or_default();
            eprint!(
                "\r\x1b[K[{:>8.2} s] {} at ({:.2}, {:.2}){left}",
                p.t, p.node, p.pose[0], p.pose[1]
            );
        }
    };
    let result = match link {
        None => errand::session::dry_run(&tree, ward.clone(), scenario, cfg, show),
        Some(link) => {
            use errand::robot::remote::{Remote, RemoteConfig};
            let start = match errand::session::start_pose(&ward, &scenario) {
                Ok(s) => s,
                Err(d) => {
                    report(vec![d]);
                    return ExitCode::from(1);
                }
            };
            let remote = match Remote::connect(&link, RemoteConfig::default()) {
                Ok(r) => r,
                Err(e) => {
                    report(vec![
                        Diagnostic::new("run::robot_link", e)
                            .with_help("is the controller on and connected? `errand robot-sim --pty` serves the simulator on a pseudo-terminal"),
                    ]);
                    return ExitCode::from(1);
                }
            };
            errand::session::run_robot(&tree, ward.clone(), remote, start, cfg, show)
                .map(|end| (end.summary, end.log, end.trace))
        }
    };
    if live {
        eprint!("\r\x1b[K");
    }
    let (summary, log, trace) = match result {
        Ok(r) => r,
        Err(d) => {
            report(d);
            return ExitCode::from(1);
        }
    };
    if let Some(mut t) = trace
        && let Err(e) = t.finish()
    {
        eprintln!("error: writing the trace failed: {e}");
    }
    if let Some(png) = &o.png {
        let img = errand::render::run_picture(&ward.map, &ward.passable, &log);
        if let Err(e) = img.save(png) {
            report(vec![Diagnostic::new(
                "run::png",
                format!("cannot write {}: {e}", png.display()),
            )]);
            return ExitCode::from(1);
        }
    }
    if o.json {
        println!("{}", summary.json());
    } else {
        let result = if summary.ok() {
            "success".to_string()
        } else {
            let f = summary.failure.as_ref();
            format!(
                "failure: {}{}",
                f.map_or("failed".into(), |f| format!("{}: {}", f.path, f.reason)),
                f.and_then(|f| f.loc.as_ref())
                    .map(|l| format!(" ({})", l.display()))
                    .unwrap_or_default()
            )
        };
        println!("mission `{}`: {result}", summary.mission);
        println!(
            "  {:.1} s mission time ({:.0}× real time), {:.2} m driven, {} replans, {} obstacles met, {}{}",
            summary.sim_time_s,
            summary.sim_time_s / summary.wall_s.max(1e-6),
            summary.distance_m,
            summary.replans,
            summary.obstacles_met,
            if summary.truth_known {
                format!("dead-reckoning error {:.3} m", summary.dr_error_m)
            } else {
                "no ground truth (a real robot)".to_string()
            },
            if summary.collisions > 0 {
                format!(", {} COLLISIONS", summary.collisions)
            } else {
                String::new()
            }
        );
        for d in &summary.delivered {
            if d.bin.is_empty() {
                println!("  set down {} at {}", d.id, d.to);
            } else {
                println!("  delivered {} to {}, {} bin", d.id, d.to, d.bin);
            }
        }
        for p in &summary.picks {
            match (&p.reason, p.ok) {
                (_, true) if p.attempts > 1 => {
                    println!("  picked {} at {} in {} attempts", p.id, p.at, p.attempts)
                }
                (Some(why), false) => println!(
                    "  gave up picking {} at {} after {} attempts: {why}",
                    p.id, p.at, p.attempts
                ),
                _ => {}
            }
        }
        let picked = summary.picks.iter().filter(|p| p.ok).count();
        if !summary.picks.is_empty() {
            let attempts: u32 = summary.picks.iter().map(|p| p.attempts).sum();
            println!("  {picked} instruments picked in {attempts} attempts");
        }
        let bins = summary.bins();
        if !bins.is_empty() {
            let tally: Vec<String> = bins.iter().map(|(k, n)| format!("{k} {n}")).collect();
            println!("  bins: {}", tally.join(", "));
        }
    }
    if summary.ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

struct PlanOptions {
    locations: PathBuf,
    map: Option<PathBuf>,
    from: String,
    to: String,
    cells: bool,
    radius: Option<f64>,
    algorithm: Algorithm,
    png: Option<PathBuf>,
    json: bool,
}

/// `x,y` as two numbers.
fn coords(s: &str) -> Option<(f64, f64)> {
    let (a, b) = s.split_once(',')?;
    let (x, y) = (a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?);
    (x.is_finite() && y.is_finite()).then_some((x, y))
}

fn plan(o: &PlanOptions) -> ExitCode {
    let needs_ward = o.map.is_none() || coords(&o.from).is_none() || coords(&o.to).is_none();
    let ward = if needs_ward {
        match Ward::load(&o.locations) {
            Ok(w) => Some(w),
            Err(d) => {
                report(d);
                return ExitCode::from(1);
            }
        }
    } else {
        None
    };
    let map: OccupancyGrid = match (&o.map, &ward) {
        (Some(path), _) => match errand::world::load_map(path) {
            Ok(m) => m,
            Err(d) => {
                report(d);
                return ExitCode::from(1);
            }
        },
        (None, Some(w)) => w.map.clone(),
        (None, None) => unreachable!("a ward is loaded when there is no --map"),
    };
    let radius = if o.cells {
        0.0
    } else {
        o.radius
            .or(ward.as_ref().map(|w| w.radius_m))
            .unwrap_or(errand::world::DEFAULT_RADIUS_M)
    };
    if !(radius.is_finite() && radius >= 0.0) {
        eprintln!("error: --radius must be zero or more metres");
        return ExitCode::from(2);
    }
    let passable: Passable = map.passable(radius);
    let resolve = |s: &str, which: &str| -> Result<Cell, Diagnostic> {
        if let Some((x, y)) = coords(s) {
            if o.cells {
                if x < 0.0 || y < 0.0 || x.fract() != 0.0 || y.fract() != 0.0 {
                    return Err(Diagnostic::new(
                        "plan::point",
                        format!("--{which} {s}: cells are whole numbers from 0"),
                    ));
                }
                return Ok((x.min(u32::MAX as f64) as u32, y.min(u32::MAX as f64) as u32));
            }
            return map.cell_at(x, y).ok_or_else(|| {
                let (w, h) = map.size_m();
                Diagnostic::new("plan::point", format!("--{which} {s} is off the map")).with_help(
                    format!(
                        "the map covers x {:.2}…{:.2} m, y {:.2}…{:.2} m",
                        map.origin[0],
                        map.origin[0] + w,
                        map.origin[1],
                        map.origin[1] + h
                    ),
                )
            });
        }
        let w = ward.as_ref().expect("names need the ward");
        if o.map.is_some() {
            return Err(Diagnostic::new(
                "plan::point",
                format!("--{which} {s}: location names are places on the ward's map, not on --map"),
            )
            .with_help("give x,y on that map, or leave out --map"));
        }
        match w.location(s) {
            Some(l) => Ok(l.cell),
            None => {
                let d = Diagnostic::new(
                    "plan::unknown_location",
                    format!("--{which}: unknown location `{s}`"),
                );
                Err(match errand::diag::did_you_mean(s, w.names()) {
                    Some(n) => d.with_help(format!("did you mean `{n}`?")),
                    None => d.with_help(format!(
                        "{} has: {}",
                        w.file.name(),
                        w.names().collect::<Vec<_>>().join(", ")
                    )),
                })
            }
        }
    };
    let (start, goal) = match (resolve(&o.from, "from"), resolve(&o.to, "to")) {
        (Ok(a), Ok(b)) => (a, b),
        (a, b) => {
            report(a.err().into_iter().chain(b.err()).collect());
            return ExitCode::from(1);
        }
    };
    let mut planner = Planner::new();
    let t = Instant::now();
    let result = planner.plan(&passable, start, goal, o.algorithm);
    let elapsed = t.elapsed();
    let res = map.resolution;
    let point = |c: Cell| -> serde_json::Value {
        if o.cells {
            serde_json::json!([c.0, c.1])
        } else {
            let (x, y) = map.centre(c);
            serde_json::json!([(x * 1000.0).round() / 1000.0, (y * 1000.0).round() / 1000.0])
        }
    };
    if let Some(png) = &o.png {
        let cells = result.as_ref().map(|p| p.cells.as_slice()).unwrap_or(&[]);
        let img = errand::render::plan_picture(&map, &passable, cells, start, goal);
        if let Err(e) = img.save(png) {
            report(vec![Diagnostic::new(
                "plan::png",
                format!("cannot write {}: {e}", png.display()),
            )]);
            return ExitCode::from(1);
        }
    }
    match result {
        Ok(p) => {
            if o.json {
                let doc = serde_json::json!({
                    "found": true,
                    "length_m": p.length * res,
                    "length_cells": p.length,
                    "expanded": p.expanded,
                    "time_ms": elapsed.as_secs_f64() * 1e3,
                    "path": p.cells.iter().map(|&c| point(c)).collect::<Vec<_>>(),
                });
                println!("{doc}");
            } else {
                println!(
                    "path: {:.3} m ({:.3} cells, {} steps), {} cells expanded, {:.3} ms",
                    p.length * res,
                    p.length,
                    p.cells.len().saturating_sub(1),
                    p.expanded,
                    elapsed.as_secs_f64() * 1e3
                );
            }
            ExitCode::SUCCESS
        }
        Err(why) => {
            let expanded = match why {
                NoPath::Disconnected { expanded } => expanded,
                _ => 0,
            };
            if o.json {
                let doc = serde_json::json!({
                    "found": false,
                    "length_m": 0.0,
                    "length_cells": 0.0,
                    "expanded": expanded,
                    "path": [],
                    "reason": why.to_string(),
                });
                println!("{doc}");
            } else {
                println!("no path: {why} ({expanded} cells expanded)");
            }
            ExitCode::from(1)
        }
    }
}

fn map_from_text(text: &Path, out: &Path, cell: f64, resolution: f64) -> ExitCode {
    let drawing = match std::fs::read_to_string(text) {
        Ok(t) => t,
        Err(e) => {
            report(vec![Diagnostic::new(
                "map::read",
                format!("cannot read {}: {e}", text.display()),
            )]);
            return ExitCode::from(1);
        }
    };
    let grid = match errand::world::textmap::parse(&drawing, cell, resolution) {
        Ok(g) => g,
        Err(e) => {
            report(vec![Diagnostic::new(
                "map::text",
                format!("{}: {e}", text.display()),
            )]);
            return ExitCode::from(1);
        }
    };
    match errand::world::textmap::write_ros(&grid, out) {
        Ok(()) => {
            println!(
                "wrote {} ({}×{} px, {} m/px)",
                out.display(),
                grid.width,
                grid.height,
                grid.resolution
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            report(vec![Diagnostic::new(
                "map::write",
                format!("cannot write {}: {e}", out.display()),
            )]);
            ExitCode::from(1)
        }
    }
}

fn render(locations: &Path, trace: &Path, png: &Path) -> ExitCode {
    let text = match std::fs::read_to_string(trace) {
        Ok(t) => t,
        Err(e) => {
            report(vec![Diagnostic::new(
                "render::read",
                format!("cannot read the trace {}: {e}", trace.display()),
            )]);
            return ExitCode::from(1);
        }
    };
    let events = match errand::trace::read(&text) {
        Ok(ev) => ev,
        Err((line, why)) => {
            let file = errand::diag::SourceFile::new(trace.display().to_string(), text.clone());
            let at = file.offset_of(line, 1);
            let len = text[at..].find('\n').unwrap_or(text.len() - at);
            report(vec![
                Diagnostic::at(
                    "render::trace",
                    &file,
                    errand::diag::Span::new(at, len),
                    format!("line {line} is not a trace event: {why}"),
                    "this line",
                )
                .with_help(
                    "a trace is what `errand run --trace FILE` writes: one JSON event a line",
                ),
            ]);
            return ExitCode::from(1);
        }
    };
    let ward = match Ward::load(locations) {
        Ok(w) => w,
        Err(d) => {
            report(d);
            return ExitCode::from(1);
        }
    };
    let log = errand::session::RunLog::from_trace(&events);
    if log.truth.is_empty() {
        report(vec![
            Diagnostic::new(
                "render::empty",
                format!("{} has no robot poses to draw", trace.display()),
            )
            .with_help("only runs that drive the robot record poses"),
        ]);
        return ExitCode::from(1);
    }
    let img = errand::render::run_picture(&ward.map, &ward.passable, &log);
    match img.save(png) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            report(vec![Diagnostic::new(
                "render::png",
                format!("cannot write {}: {e}", png.display()),
            )]);
            ExitCode::from(1)
        }
    }
}
