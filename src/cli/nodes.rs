//! `errand nodes`: the reference of every value type, node and action a mission can use.

use std::process::ExitCode;

use super::Outcome;

/// How `errand nodes` prints the reference.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Format {
    /// Plain text for the terminal.
    Text,
    /// Markdown: the generated reference of `docs/missions.md`.
    Markdown,
    /// One JSON document.
    Json,
}

/// List every node and action a mission can use, with their arguments.
#[derive(clap::Args)]
pub struct NodesArgs {
    /// How to print the reference.
    #[arg(long, value_enum, default_value = "text")]
    format: Format,
    /// The reference as one JSON document (the same as `--format json`).
    #[arg(long)]
    json: bool,
}

/// The reference on stdout, from the node table and the action registry.
pub fn nodes(a: &NodesArgs) -> Outcome {
    let actions = errand::actions::ROBOT_ACTIONS;
    match (a.json, a.format) {
        (true, _) | (false, Format::Json) => {
            outln!(
                "{}",
                errand::bt::reference::json(actions, &errand::world::types::TYPES)
            )
        }
        (false, Format::Text) => out!("{}", errand::bt::reference::text(actions)),
        (false, Format::Markdown) => out!(
            "{}",
            errand::bt::reference::markdown(actions, &errand::world::types::TYPES)
        ),
    }
    Ok(ExitCode::SUCCESS)
}
