//! The `errand` command line: parses arguments, hands each command its own arguments, and turns
//! what it returns into an exit code in one place (`cli::finish`). Every command lives in
//! `src/cli/`, one file each; all behaviour lives in the library.

// No panics on any input: unwrap, expect, panic and unchecked indexing are refused outside
// tests; each exception carries an `allow` with the reason it cannot fail.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

#[derive(Parser)]
#[command(
    name = "errand",
    version,
    about = "Check, dry-run and run hospital robot missions"
)]
struct Cli {
    /// The ward: its location library (map, templates, names). Without it, errand looks for
    /// `locations.yaml` in the current directory and its parents, then beside the mission file
    /// and in its parents, as cargo finds `Cargo.toml`.
    #[arg(long, global = true, value_name = "FILE")]
    locations: Option<PathBuf>,
    /// Follow paths in data files (`map:`, `templates:`, `image:`, `subtree:`) outside the
    /// directory of the file that names them. Off: such a path is refused, nothing of it read.
    #[arg(long, global = true)]
    allow_outside: bool,
    /// Only results and problems: no progress, counts or a mission's log lines on stderr.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Tell more: the library's debug lines (-vv: everything).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check missions against the node vocabulary and the robot's actions.
    Check(cli::check::CheckArgs),
    /// Print a mission's tree.
    Tree(cli::tree::TreeArgs),
    /// Run a mission.
    Run(cli::run::RunArgs),
    /// Dry-run a mission many times with faults drawn for each run: success rate, times,
    /// failures by cause, pictures (docs/studies.md); `sim merge` puts shards together.
    Sim(cli::sim::SimArgs),
    /// Plan a path on a map: between two locations of the ward, or two points.
    Plan(cli::plan::PlanArgs),
    /// Maps: make a map_server map from a text drawing.
    Map {
        #[command(subcommand)]
        command: cli::map::MapCommand,
    },
    /// Draw a run from its trace: map, planned paths, true and dead-reckoned trajectories.
    Render(cli::render::RenderArgs),
    /// A recorded run: replayed in the live view, summed up, exported.
    Trace {
        #[command(subcommand)]
        command: cli::trace::TraceCommand,
    },
    /// List every node and action a mission can use, with their arguments.
    Nodes(cli::nodes::NodesArgs),
    /// Every DataMatrix code in a picture, with its text and four corners.
    Barcodes(cli::vision::BarcodesArgs),
    /// Which instruments in a tray lie on top, and where to grip the next one.
    Identify(cli::vision::IdentifyArgs),
    /// Circles in a picture (finger rings, bosses): Ballard's Hough transform with gradient
    /// direction; centre, radius and score of each.
    Circles(cli::vision::CirclesArgs),
    /// The simulated robot behind the robot link (docs/robot-protocol.md): hardware-in-the-loop
    /// testing without hardware. `run --robot serial:PATH` against it, in lockstep, gives the
    /// same outcome and trace as `run --robot sim` with the same seed.
    RobotSim(cli::robot_sim::RobotSimArgs),
    /// Take the ward's requests over a serial line (`FETCH <item> [FROM <loc>] [TO <loc>]`,
    /// STATUS, CANCEL, HELP; docs/serial-requests.md), journal them and run each as a mission.
    Serve(cli::serve::ServeArgs),
    /// One robot as a VDA 5050 2.1 vehicle on an MQTT broker, for a fleet manager (master
    /// control) to dispatch: orders, instant actions, state (docs/vda5050.md).
    Vehicle(cli::vehicle::VehicleArgs),
    /// Several simulated VDA 5050 vehicles in one process, each with its own seed and dock, for
    /// dry-running a master control (docs/vda5050.md).
    FleetSim(cli::vehicle::FleetArgs),
    /// Generated trays of instruments, with ground truth.
    Scene {
        #[command(subcommand)]
        command: cli::vision::SceneCommand,
    },
    /// The instrument template library.
    Templates {
        #[command(subcommand)]
        command: cli::vision::TemplatesCommand,
    },
    /// The language server for editors (over stdio): check's diagnostics as you type,
    /// completion, hover, go to definition (docs/editors.md).
    Lsp(cli::lsp::LspArgs),
    /// Missions from other tools' trees: `errand import btcpp FILE.xml`.
    Import {
        #[command(subcommand)]
        command: cli::import::ImportCommand,
    },
    /// The JSON Schema of a file kind (mission, locations, library, scenario), for editors.
    Schema(cli::schema::SchemaArgs),
    /// Shell completions: `errand completions bash > /etc/bash_completion.d/errand`.
    Completions(cli::completions::CompletionsArgs),
    /// The manual page (roff): `errand man | man -l -`, or `--out DIR` for one page a command.
    Man(cli::completions::ManArgs),
}

/// A dry run allocates and frees picture-sized blocks (a 1600×1200 tray picture is 2–15 MB a
/// plane) for every picture its camera takes. glibc hands blocks that big back to the kernel at
/// once, so every new one costs a page fault per 4 KiB touched: a tenth of a `fetch` dry run.
/// Kept in the heap (up to glibc's ceiling of 32 MiB a block), they are reused.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_large_blocks() {
    // SAFETY: mallopt only sets the allocator's parameters; it runs first thing in main, before
    // any other thread exists, and a refused value leaves glibc's default in place.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_large_blocks() {}

fn main() -> ExitCode {
    keep_large_blocks();
    let cli = Cli::parse();
    cli::set_verbosity(cli.quiet, cli.verbose);
    errand::diag::allow_paths_outside(cli.allow_outside);
    let missions: Vec<&std::path::Path> = match &cli.command {
        Command::Check(a) => a.missions(),
        Command::Tree(a) => vec![a.mission()],
        Command::Run(a) => vec![a.mission()],
        Command::Serve(a) => a.mission().into_iter().collect(),
        Command::Sim(a) => a.mission().into_iter().collect(),
        _ => Vec::new(),
    };
    let ward = &cli::find_ward(cli.locations.as_deref(), &missions);
    cli::finish(match &cli.command {
        Command::Check(a) => cli::check::check(ward, a),
        Command::Tree(a) => cli::tree::tree(ward, a),
        Command::Run(a) => cli::run::run(ward, a),
        Command::Sim(a) => cli::sim::sim(ward, a),
        Command::Plan(a) => cli::plan::plan(ward, a),
        Command::Map { command } => cli::map::map(command),
        Command::Render(a) => cli::render::render(ward, a),
        Command::Trace { command } => cli::trace::trace(ward, command),
        Command::Nodes(a) => cli::nodes::nodes(a),
        Command::Barcodes(a) => cli::vision::barcodes(a),
        Command::Identify(a) => cli::vision::identify(ward, a),
        Command::Circles(a) => cli::vision::circles(a),
        Command::RobotSim(a) => cli::robot_sim::robot_sim(ward, a),
        Command::Serve(a) => cli::serve::serve(ward, a),
        Command::Vehicle(a) => cli::vehicle::vehicle(ward, a),
        Command::FleetSim(a) => cli::vehicle::fleet(ward, a),
        Command::Scene { command } => cli::vision::scene(command),
        Command::Templates { command } => cli::vision::templates(ward, command),
        Command::Schema(a) => cli::schema::schema(a),
        Command::Import { command } => cli::import::import(command),
        Command::Lsp(a) => cli::lsp::lsp(cli.locations.as_deref(), a),
        Command::Completions(a) => cli::completions::completions::<Cli>(a),
        Command::Man(a) => cli::completions::man::<Cli>(a),
    })
}
