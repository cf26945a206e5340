//! The command line, one file a command. Each command takes its own `#[derive(Args)]` struct and
//! returns an [`Outcome`]; `main` turns it into an exit code in one place ([`finish`]).
//!
//! Exit codes: 0 success, 1 a mission failed or an input is invalid (with a diagnostic), 2 a
//! usage error.

/// `println!` for what a command writes on stdout, without the panic when stdout is gone (a
/// pipe closed early: `errand run … | head -1`): the first failure is kept, and [`finish`]
/// reports it as the command's failure.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::write_out(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `print!` for stdout; see [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_out(format_args!($($arg)*))
    };
}

/// `eprintln!` for what a command tells on the side (progress, counts, a mission's log lines):
/// silent under `-q`. Errors and warnings use `eprintln!`: `-q` never hides a problem.
macro_rules! note {
    ($($arg:tt)*) => {
        if !$crate::cli::quiet() {
            eprintln!("{}", errand::diag::printable(&format!($($arg)*)));
        }
    };
}

/// `eprintln!` through [`errand::diag::printable`]: for errors and warnings that quote what a
/// file, a peer or a name said.
macro_rules! warnln {
    ($($arg:tt)*) => {
        eprintln!("{}", errand::diag::printable(&format!($($arg)*)))
    };
}

pub mod check;
pub mod completions;
pub mod flags;
pub mod import;
pub mod live;
pub mod lsp;
pub mod map;
pub mod nodes;
pub mod plan;
pub mod render;
pub mod robot_sim;
pub mod run;
pub mod schema;
pub mod serve;
pub mod sim;
pub mod templates;
pub mod trace;
pub mod tree;
pub mod vehicle;
pub mod vision;
pub mod watch;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};

use errand::diag::Diagnostic;
use errand::world::Ward;

/// Why a command did not do its job, as the user is told it.
#[derive(Debug)]
pub enum Failure {
    /// The arguments are wrong: `error: …`, exit 2.
    Usage(String),
    /// An input is wrong, each problem at its place: miette reports, exit 1.
    Diagnostics(Vec<Diagnostic>),
    /// Something could not be done (a file not written): `error: …`, exit 1.
    Error(String),
}

impl From<Vec<Diagnostic>> for Failure {
    fn from(d: Vec<Diagnostic>) -> Self {
        Failure::Diagnostics(d)
    }
}

impl From<Diagnostic> for Failure {
    fn from(d: Diagnostic) -> Self {
        Failure::Diagnostics(vec![d])
    }
}

/// What a command hands back: its exit code when it ran (a mission that failed ran, and exits
/// 1 after its summary), or why it could not.
pub type Outcome = Result<ExitCode, Failure>;

/// Why stdout could not be written, once it could not.
static STDOUT_FAILED: std::sync::Mutex<Option<std::io::Error>> = std::sync::Mutex::new(None);

/// Writes to stdout; after a failure (a closed pipe, a full disk) nothing more is tried.
/// Everything a command writes on stdout goes through [`errand::diag::printable`]: a name or a
/// text from a file, a trace or a peer cannot drive the terminal (JSON escapes its control
/// characters already, so `--json` is unchanged).
pub fn write_out(args: std::fmt::Arguments<'_>) {
    let text = args.to_string();
    write_raw(&errand::diag::printable(&text));
}

/// Writes `text` on stdout as it is: errand's own escapes (clearing the screen).
pub fn write_raw(text: &str) {
    let Ok(mut failed) = STDOUT_FAILED.lock() else {
        return;
    };
    if failed.is_some() {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        *failed = Some(e);
    }
}

/// The one place an outcome becomes an exit code.
pub fn finish(outcome: Outcome) -> ExitCode {
    let stdout_failed = STDOUT_FAILED.lock().ok().and_then(|mut f| f.take());
    match (&stdout_failed, &outcome) {
        // The reader went away (`errand … | head`): that is the reader's choice, and the
        // command ends quietly, as grep does.
        (Some(e), _) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        (Some(why), Ok(_)) => {
            warnln!("error: cannot write the output: {why}");
            return ExitCode::from(1);
        }
        _ => {}
    }
    match outcome {
        Ok(code) => code,
        Err(Failure::Usage(why)) => {
            warnln!("error: {why}");
            ExitCode::from(2)
        }
        Err(Failure::Diagnostics(d)) => {
            report(d);
            ExitCode::from(1)
        }
        Err(Failure::Error(why)) => {
            warnln!("error: {why}");
            ExitCode::from(1)
        }
    }
}

/// Exit 0 when `ok`, else 1.
pub fn status(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// Diagnostics as miette renders them, on stderr.
pub fn report(diags: Vec<Diagnostic>) {
    let mut err = std::io::stderr().lock();
    for mut d in diags {
        d.message = errand::diag::printable(&d.message).into_owned();
        d.help = d.help.map(|h| errand::diag::printable(&h).into_owned());
        let _ = writeln!(err, "{:?}", miette::Report::new(explained(d)));
    }
}

/// A diagnostic without a place in a file.
pub fn problem(code: &'static str, message: String) -> Failure {
    Failure::Diagnostics(vec![Diagnostic::new(code, message)])
}

/// How much a command tells: -1 under `-q`, 0 by default, 1 and more with each `-v`.
static VERBOSITY: std::sync::atomic::AtomicI8 = std::sync::atomic::AtomicI8::new(0);

/// Sets how much commands tell (`-q`, `-v`), and the library's log level with it: warnings and
/// errors always, information by default, debug with `-v`, everything with `-vv`.
pub fn set_verbosity(quiet: bool, verbose: u8) {
    let v: i8 = if quiet { -1 } else { verbose.min(2) as i8 };
    VERBOSITY.store(v, std::sync::atomic::Ordering::Relaxed);
}

/// Whether `-q` was given.
pub fn quiet() -> bool {
    VERBOSITY.load(std::sync::atomic::Ordering::Relaxed) < 0
}

fn log_level() -> log::LevelFilter {
    match VERBOSITY.load(std::sync::atomic::Ordering::Relaxed) {
        i8::MIN..=-1 => log::LevelFilter::Warn,
        0 => log::LevelFilter::Info,
        1 => log::LevelFilter::Debug,
        _ => log::LevelFilter::Trace,
    }
}

/// The file a ward is named by.
const WARD_FILE: &str = "locations.yaml";

/// Where the ward is, as cargo finds `Cargo.toml`: `--locations` when given; else
/// `locations.yaml` in the current directory or the nearest parent that has one; else beside the
/// first mission (or in the nearest parent of its directory) that has one. When none has one,
/// `locations.yaml`, whose absence the loader then reports with this search in its help.
pub fn find_ward(given: Option<&Path>, missions: &[&Path]) -> PathBuf {
    if let Some(p) = given {
        return p.to_path_buf();
    }
    if let Ok(cwd) = std::env::current_dir() {
        for (up, dir) in cwd.ancestors().enumerate() {
            if dir.join(WARD_FILE).is_file() {
                // Relative, as the user would write it: `locations.yaml`, `../locations.yaml`.
                return PathBuf::from("../".repeat(up)).join(WARD_FILE);
            }
        }
    }
    for m in missions {
        let Ok(abs) = std::path::absolute(m) else {
            continue;
        };
        if let Some(found) = abs
            .parent()
            .into_iter()
            .flat_map(Path::ancestors)
            .map(|d| d.join(WARD_FILE))
            .find(|f| f.is_file())
        {
            return found;
        }
    }
    WARD_NOT_FOUND.store(true, std::sync::atomic::Ordering::Relaxed);
    PathBuf::from(WARD_FILE)
}

/// Set when no `locations.yaml` was found and none was given: the ward's read error then says
/// where errand looked.
static WARD_NOT_FOUND: AtomicBool = AtomicBool::new(false);

/// A diagnostic with what the command line knows added: where the ward was looked for.
pub fn explained(d: Diagnostic) -> Diagnostic {
    if d.code == "ward::read" && WARD_NOT_FOUND.load(std::sync::atomic::Ordering::Relaxed) {
        d.with_help(
            "no locations.yaml in this directory or its parents, nor beside the mission: run \
             errand inside a ward's directory, or give the ward with --locations FILE",
        )
    } else {
        d
    }
}

/// The ward, refused when any of its locations cannot be used.
pub fn usable_ward(locations: &Path) -> Result<Arc<Ward>, Failure> {
    let w = Ward::load(locations)?;
    if w.problems.is_empty() {
        Ok(Arc::new(w))
    } else {
        Err(w.problems.into())
    }
}

/// `--scenario`, or the default one (a well-kept robot, no obstacles, starting at the dock).
pub fn scenario(path: Option<&Path>) -> Result<errand::sim::Scenario, Failure> {
    Ok(match path {
        Some(p) => errand::sim::Scenario::load(p)?,
        None => errand::sim::Scenario::default(),
    })
}

/// `--robot`: `None` for the simulator, else the controller's link.
pub fn robot_link(spec: &str) -> Result<Option<errand::robot::remote::Link>, Failure> {
    if spec == "sim" {
        return Ok(None);
    }
    errand::robot::remote::parse_spec(spec)
        .map(Some)
        .map_err(|e| Failure::Usage(format!("--robot: {e}")))
}

/// `--rate`: a control rate errand can keep.
pub fn check_rate(rate: f64) -> Result<(), Failure> {
    if (RATE_MIN_HZ..=RATE_MAX_HZ).contains(&rate) {
        Ok(())
    } else {
        Err(Failure::Usage(format!(
            "--rate must be from {RATE_MIN_HZ} to {RATE_MAX_HZ} Hz, not {rate}"
        )))
    }
}

/// The slowest control rate, Hz: a robot ticked less than once a second cannot avoid anything.
pub const RATE_MIN_HZ: f64 = 1.0;
/// The fastest control rate, Hz.
pub const RATE_MAX_HZ: f64 = 10_000.0;

/// A flag SIGINT and SIGTERM set, so a server stops.
pub fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Without the handler Ctrl-C still ends the process; the server is then just not
        // stopped in order.
        let _ = signal_hook::flag::register(signal, stop.clone());
    }
    stop
}

/// A number SIGINT, SIGTERM and SIGHUP set to theirs, so a run halts its tree, stops the
/// robot and says which signal it was.
pub fn signal_number() -> Arc<AtomicUsize> {
    let stop = Arc::new(AtomicUsize::new(0));
    for signal in [
        signal_hook::consts::SIGINT,
        signal_hook::consts::SIGTERM,
        signal_hook::consts::SIGHUP,
    ] {
        // Without the handler Ctrl-C still ends the process; the run is then just not halted.
        let _ = signal_hook::flag::register_usize(signal, stop.clone(), signal as usize);
    }
    stop
}

/// What an output file holds, to tell it from a file errand must not write over.
#[derive(Clone, Copy)]
pub enum OutputKind {
    /// A trace: JSON lines of events.
    Trace,
    /// A PNG picture.
    Png,
    /// An MCAP recording.
    Mcap,
}

/// Refuses to write `path` when that would destroy an input: a file this command reads (the
/// mission, the ward, its map, a scenario, anything in the template library), or an existing
/// file that is not already what is being written (a trace over `locations.yaml`, a picture over
/// a map). Devices and pipes (`/dev/stdout`) are fine.
pub fn output_file(
    path: &Path,
    kind: OutputKind,
    inputs: &[&Path],
    input_dirs: &[&Path],
    flag: &str,
) -> Result<(), Failure> {
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(()); // Not there yet.
    };
    if !meta.is_file() {
        return if meta.is_dir() {
            Err(Failure::Usage(format!(
                "{flag} {}: is a directory, not a file",
                path.display()
            )))
        } else {
            Ok(())
        };
    }
    let canon = std::fs::canonicalize(path).ok();
    let same = |p: &Path| canon.is_some() && std::fs::canonicalize(p).ok() == canon;
    if let Some(i) = inputs.iter().find(|p| same(p)) {
        return Err(Failure::Usage(format!(
            "{flag} {}: that is {}, which this command reads; write the output elsewhere",
            path.display(),
            i.display()
        )));
    }
    if let Some(d) = input_dirs.iter().find(|d| {
        let d = std::fs::canonicalize(d).ok();
        canon
            .as_ref()
            .zip(d.as_ref())
            .is_some_and(|(c, d)| c.starts_with(d))
    }) {
        return Err(Failure::Usage(format!(
            "{flag} {}: that is inside {}, which this command reads; write the output elsewhere",
            path.display(),
            d.display()
        )));
    }
    let mut head = [0u8; 8];
    let n = std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
        .unwrap_or(0);
    let looks_right = n == 0
        || match kind {
            OutputKind::Trace => head.get(..n).is_some_and(|h| h.starts_with(b"{\"t\":")),
            OutputKind::Png => head.get(..n).is_some_and(|h| h.starts_with(b"\x89PNG")),
            OutputKind::Mcap => head.get(..n).is_some_and(|h| h.starts_with(b"\x89MCAP")),
        };
    if looks_right {
        Ok(())
    } else {
        Err(Failure::Usage(format!(
            "{flag} {}: the file exists and is not {}; errand does not write over it (remove it first, or choose another file)",
            path.display(),
            match kind {
                OutputKind::Trace => "a trace",
                OutputKind::Png => "a PNG picture",
                OutputKind::Mcap => "an MCAP file",
            }
        )))
    }
}

/// A picture written, or the diagnostic `code` saying why not.
pub fn save_png(img: &image::RgbImage, path: &Path, code: &'static str) -> Result<(), Failure> {
    output_file(path, OutputKind::Png, &[], &[], "the picture")?;
    img.save(path)
        .map_err(|e| problem(code, format!("cannot write {}: {e}", path.display())))
}

/// `NAME=VALUE` for `--param`.
pub fn parse_kv(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.to_string())),
        _ => Err(format!("`{s}` is not NAME=VALUE")),
    }
}

/// A duration as technicians write it (`2h`, `90 s`), in seconds.
pub fn parse_duration_arg(s: &str) -> Result<f64, String> {
    let d = errand::bt::duration::parse_duration(s)?;
    if d > 0.0 && d <= DURATION_MAX_S {
        Ok(d)
    } else {
        Err(format!(
            "`{s}` is out of range: give a duration above 0 and at most 30 days (720h)"
        ))
    }
}

/// The longest duration a flag takes (`--max-time`, `--step-limit`, `--idle-timeout`): 30 days.
pub const DURATION_MAX_S: f64 = 30.0 * 86_400.0;

/// Where the library's log lines (`log` facade) go: stderr, each behind the command's name.
struct StderrLog(&'static str);

impl log::Log for StderrLog {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log_level()
    }

    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            warnln!("{}: {}", self.0, r.args());
        }
    }

    fn flush(&self) {}
}

/// Where the library's log lines go while a live view holds the terminal: into its log.
struct ViewLog(std::sync::Mutex<std::sync::mpsc::Sender<errand::trace::Event>>);

impl log::Log for ViewLog {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log_level()
    }

    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata())
            && let Ok(tx) = self.0.lock()
        {
            let _ = tx.send(errand::trace::Event::note(
                std::time::Duration::ZERO,
                "",
                "log",
                format!("{}: {}", r.level().as_str().to_lowercase(), r.args()),
            ));
        }
    }

    fn flush(&self) {}
}

/// Sends the library's log lines into a live view's log.
pub fn log_to_view(tx: std::sync::mpsc::Sender<errand::trace::Event>) {
    if log::set_logger(Box::leak(Box::new(ViewLog(std::sync::Mutex::new(tx))))).is_ok() {
        log::set_max_level(log_level());
    }
}

/// Sends the library's log lines to stderr as `prefix: …`.
pub fn log_to_stderr(prefix: &'static str) {
    if log::set_logger(Box::leak(Box::new(StderrLog(prefix)))).is_ok() {
        log::set_max_level(log_level());
    }
}
