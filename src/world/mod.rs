//! The world model: occupancy grids and their loaders (ROS map_server, Moving AI, text
//! drawings), and the ward — the location library with its map and robot footprint.
//!
//! Architecture invariant: `world` is data and checks on it; it plans only through `plan` and
//! knows nothing of missions' trees or robots' motion.

pub mod camera_info;
mod grid;
pub mod movingai;
pub mod ros;
pub mod textmap;
pub mod types;
mod ward;

pub use ward::FORMAT as LOCATIONS_FORMAT;

use std::path::Path;

pub use grid::{Clearance, FREE, OCCUPIED, OccupancyGrid, UNKNOWN};
pub use ward::{DEFAULT_RADIUS_M, Location, LocationKind, Start, Ward, templates_dir};

use crate::diag::Diagnostic;

/// Reads a map: a Moving AI `.map` file, or a map_server YAML file with its image.
pub fn load_map(path: &Path) -> Result<OccupancyGrid, Vec<Diagnostic>> {
    if path.extension().is_some_and(|e| e == "map") {
        movingai::load(path).map_err(|e| {
            vec![Diagnostic::new("map::movingai", e).with_help(
                "a Moving AI map starts with `type octile`, `height H`, `width W`, `map`",
            )]
        })
    } else {
        ros::load(path)
    }
}
