//! `errand render`: a run drawn again from its trace.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use errand::diag::Diagnostic;
use errand::session::RunLog;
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
    let digest = errand::trace::digest(&events);
    let seed = events
        .iter()
        .find(|e| e.event == "start")
        .and_then(|e| e.data.as_ref()?.get("seed")?.as_u64());
    let name = if digest.mission.is_empty() {
        a.trace.display().to_string()
    } else {
        digest.mission.clone()
    };
    let mut caption = errand::render::Caption::new(
        format!(
            "{name}{} - {}",
            seed.map(|s| format!(" - seed {s}")).unwrap_or_default(),
            if digest.status == "success" {
                "success".to_string()
            } else {
                digest.status.to_uppercase()
            }
        ),
        &ward,
    );
    caption.lines.push(format!(
        "{:.1} s mission time, drawn from {}",
        digest.sim_time_s,
        a.trace.display()
    ));
    caption.legend = errand::render::run_legend();
    if let (Some(node), Some(why)) = (&digest.failed_node, &digest.reason) {
        caption.failure = log
            .truth
            .last()
            .or(log.estimate.last())
            .map(|&p| (p, errand::render::failure_label(node, why)));
        caption.lines.push(format!("failed at {node}"));
    }
    let img = errand::render::explain(&img, &ward.map, &caption);
    let inputs = [a.trace.as_path(), locations, &ward.map_path];
    super::output_file(&a.png, super::OutputKind::Png, &inputs, &[], "--png")?;
    super::save_png(&img, &a.png, "render::png")?;
    Ok(ExitCode::SUCCESS)
}
