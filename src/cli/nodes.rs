//! `errand nodes`: the reference of every node and action a mission can use.

use std::process::ExitCode;

use super::Outcome;

/// The reference on stdout, from the node table and the action registry.
pub fn nodes() -> Outcome {
    out!(
        "{}",
        errand::bt::export::reference(errand::actions::ROBOT_ACTIONS)
    );
    Ok(ExitCode::SUCCESS)
}
