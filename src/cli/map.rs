//! `errand map`: maps for the ward.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::{Outcome, problem};

/// Maps: make a map_server map from a text drawing.
#[derive(clap::Subcommand)]
pub enum MapCommand {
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

/// Runs a `map` subcommand.
pub fn map(c: &MapCommand) -> Outcome {
    match c {
        MapCommand::FromText {
            text,
            out,
            cell,
            resolution,
        } => from_text(text, out, *cell, *resolution),
    }
}

fn from_text(text: &Path, out: &Path, cell: f64, resolution: f64) -> Outcome {
    let drawing = errand::diag::read_text(
        text,
        &text.display().to_string(),
        "map::read",
        "the drawing",
    )?;
    let grid = errand::world::textmap::parse(drawing.text(), cell, resolution)
        .map_err(|e| problem("map::text", format!("{}: {e}", text.display())))?;
    errand::world::textmap::write_ros(&grid, out)
        .map_err(|e| problem("map::write", format!("cannot write {}: {e}", out.display())))?;
    outln!(
        "wrote {} ({}×{} px, {} m/px)",
        out.display(),
        grid.width,
        grid.height,
        grid.resolution
    );
    Ok(ExitCode::SUCCESS)
}
