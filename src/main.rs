//! The `errand` command line: parses arguments, calls the library, prints, exits.
//! Exit codes: 0 success, 1 mission failed or input invalid (with a diagnostic), 2 usage error.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand, ValueEnum};
use errand::bt::{self, Executor, Registry, Status};
use errand::diag::Diagnostic;
use errand::mission;
use errand::script::ScriptEngine;
use errand::trace::Trace;

#[derive(Parser)]
#[command(
    name = "errand",
    version,
    about = "Check, dry-run and run hospital robot missions"
)]
struct Cli {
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
    },
    /// List every node and action a mission can use, with their arguments.
    Nodes,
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

fn parse_duration_arg(s: &str) -> Result<f64, String> {
    mission::parse_duration(s)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check { missions, brief } => check(&missions, brief),
        Command::Tree { mission, format } => tree(&mission, format),
        Command::Run {
            mission,
            params,
            trace,
            json,
            realtime,
            rate,
            max_time,
        } => run(&RunOptions {
            mission,
            params,
            trace,
            json,
            realtime,
            rate,
            max_time,
        }),
        Command::Nodes => {
            print!(
                "{}",
                errand::bt::export::reference(errand::actions::ROBOT_ACTIONS)
            );
            ExitCode::SUCCESS
        }
    }
}

fn report(diags: Vec<Diagnostic>) {
    let mut err = std::io::stderr().lock();
    for d in diags {
        let _ = writeln!(err, "{:?}", miette::Report::new(d));
    }
}

fn registry() -> Registry<()> {
    errand::actions::declared()
}

fn check(missions: &[PathBuf], brief: bool) -> ExitCode {
    let specs = registry().specs();
    let mut bad = 0;
    for path in missions {
        match mission::load(path, &specs) {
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
                if brief {
                    for d in &diags {
                        eprintln!("{}", d.one_line());
                    }
                } else {
                    report(diags);
                }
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

fn tree(path: &std::path::Path, format: TreeFormat) -> ExitCode {
    let specs = registry().specs();
    match mission::load(path, &specs) {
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
    mission: PathBuf,
    params: Vec<(String, String)>,
    trace: Option<PathBuf>,
    json: bool,
    realtime: bool,
    rate: f64,
    max_time: f64,
}

fn run(o: &RunOptions) -> ExitCode {
    let reg = registry();
    let specs = reg.specs();
    let mut tree = match mission::load(&o.mission, &specs) {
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
    let missing = mission::missing_params(&tree);
    if !missing.is_empty() {
        report(missing);
        return ExitCode::from(1);
    }
    if !(o.rate.is_finite() && o.rate > 0.0 && o.rate <= 10_000.0) {
        eprintln!("error: --rate must be between 0 and 10000 Hz");
        return ExitCode::from(2);
    }
    let engine = ScriptEngine::default();
    let period = Duration::from_secs_f64(1.0 / o.rate);
    let mut ex = match Executor::new(&tree, &reg, &engine, ()) {
        Ok(ex) => ex.with_period(period),
        Err(missing) => {
            report(vec![
                Diagnostic::new(
                    "run::no_implementation",
                    format!(
                        "this build of errand cannot run the action{} {}",
                        if missing.len() == 1 { "" } else { "s" },
                        missing
                            .iter()
                            .map(|m| format!("`{m}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
                .with_help(
                    "they are declared (so the mission checks) but have no robot backend here yet",
                ),
            ]);
            return ExitCode::from(1);
        }
    };
    if let Some(path) = &o.trace {
        match std::fs::File::create(path) {
            Ok(f) => ex = ex.with_trace(Trace::writer(Box::new(f))),
            Err(e) => {
                report(vec![Diagnostic::new(
                    "run::trace",
                    format!("cannot write the trace to {}: {e}", path.display()),
                )]);
                return ExitCode::from(1);
            }
        }
    }
    let wall = Instant::now();
    let json = o.json;
    let realtime = o.realtime;
    let outcome = ex.run_with(Duration::from_secs_f64(o.max_time), |ex| {
        for (t, line) in ex.take_notes() {
            eprintln!("[{:>8.2} s] {line}", t.as_secs_f64());
        }
        if realtime {
            let due = wall + ex.now();
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
    });
    if let Some(t) = ex.trace_mut()
        && let Err(e) = t.finish()
    {
        eprintln!("error: writing the trace failed: {e}");
    }
    let ok = outcome.status == Status::Success || outcome.status == Status::Skipped;
    if json {
        let mut doc = serde_json::json!({
            "mission": tree.name,
            "status": if ok { "success" } else { "failure" },
            "sim_time_s": outcome.time.as_secs_f64(),
            "ticks": outcome.ticks,
        });
        if let Some(f) = &outcome.failure {
            doc["failed_node"] = f.path.clone().into();
            doc["reason"] = f.reason.clone().into();
        }
        println!("{doc}");
    } else if ok {
        println!(
            "success: mission `{}` in {:.2} s mission time ({} ticks, {:.3} s wall)",
            tree.name,
            outcome.time.as_secs_f64(),
            outcome.ticks,
            wall.elapsed().as_secs_f64()
        );
    } else {
        let f = outcome.failure.as_ref();
        println!(
            "failure: mission `{}` after {:.2} s: {}{}",
            tree.name,
            outcome.time.as_secs_f64(),
            f.map_or("failed".into(), |f| format!("{}: {}", f.path, f.reason)),
            f.and_then(|f| f.loc.as_ref())
                .map(|l| format!(" ({})", l.display()))
                .unwrap_or_default()
        );
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
