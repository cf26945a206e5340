//! `errand render`: a run drawn again from its trace.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use errand::diag::Diagnostic;
use errand::render::RunLog;
use errand::world::Ward;

use super::Outcome;

/// Draw a run from its trace: map, planned paths, true and dead-reckoned trajectories.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// The trace (JSON lines) written by `run --trace`.
    trace: PathBuf,
    /// The picture to write.
    #[arg(long, value_name = "FILE")]
    png: PathBuf,
}

/// The picture written to `--png`.
pub fn render(locations: &Path, a: &RenderArgs) -> Outcome {
    let events = super::trace::read(&a.trace, ["render::read", "render::trace"])?;
    let ward = Ward::load(locations)?;
    let log = RunLog::from_trace(&events);
    if log.truth.is_empty() {
        return Err(Diagnostic::new(
            "render::empty",
            format!("{} has no robot poses to draw", a.trace.display()),
        )
        .with_help("only runs that drive the robot record poses")
        .into());
    }
    let img = errand::render::run_picture(&ward.map, &ward.passable, &log);
    let inputs = [a.trace.as_path(), locations, &ward.map_path];
    super::output_file(&a.png, super::OutputKind::Png, &inputs, &[], "--png")?;
    super::save_png(&img, &a.png, "render::png")?;
    Ok(ExitCode::SUCCESS)
}
