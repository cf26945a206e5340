//! `errand tree`: a mission's tree as text, Graphviz dot or BehaviorTree.CPP 4 XML.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use errand::bt;
use errand::mission;
use errand::world::Ward;

use super::Outcome;

/// Print a mission's tree.
#[derive(clap::Args)]
pub struct TreeArgs {
    /// The mission file.
    mission: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = TreeFormat::Text)]
    format: TreeFormat,
    /// The tree as one JSON document (nodes with their arguments, guards and places).
    #[arg(long, conflicts_with = "format")]
    json: bool,
}

impl TreeArgs {
    /// The mission file.
    pub fn mission(&self) -> &std::path::Path {
        &self.mission
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum TreeFormat {
    Text,
    Dot,
    Btcpp,
}

/// The tree on stdout.
pub fn tree(locations: &Path, a: &TreeArgs) -> Outcome {
    let specs = errand::actions::declared::<()>().specs();
    // The ward when there is one: Rhai missions may loop over its locations.
    let t = match Ward::load(locations) {
        Ok(w) => mission::load_in(&a.mission, &specs, &w),
        Err(_) => mission::load(&a.mission, &specs),
    }?;
    if a.json {
        let mut doc = bt::export::json(&t);
        if let Some(o) = doc.as_object_mut() {
            let policy = t
                .extensions
                .get::<errand::grip::OnHalt>()
                .cloned()
                .unwrap_or_default();
            o.insert("on_halt".into(), policy.json());
        }
        outln!("{}", doc);
        return Ok(ExitCode::SUCCESS);
    }
    let out = match a.format {
        TreeFormat::Text => bt::export::text(&t),
        TreeFormat::Dot => bt::export::dot(&t),
        TreeFormat::Btcpp => bt::export::btcpp(&t, &specs),
    };
    out!("{out}");
    Ok(ExitCode::SUCCESS)
}
