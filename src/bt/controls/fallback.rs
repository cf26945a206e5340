//! `fallback`: ticks its children in order until one succeeds.
//!
//! - A child returns Running: the fallback returns Running; next tick resumes at that child.
//! - A child succeeds: the fallback resets all children and succeeds.
//! - A child fails or is skipped: the next child is ticked in the same tick.
//! - All children done without a success: the fallback resets them and fails (skipped if every
//!   child was skipped).
//! - Halted: the running child is halted; the fallback starts over next time.

use super::super::executor::Executor;
use super::super::{NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeType};

/// `fallback` in the node table; BehaviorTree.CPP's `Fallback`.
pub const NODE: NodeType = NodeType::plain(
    "fallback",
    Category::Control,
    Children::Many,
    "Ticks children in order; succeeds as soon as one succeeds, fails when all have failed.",
    |_| Some(NodeKind::Fallback),
    |_, _| BtCpp::Tag("Fallback"),
);

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    super::in_order(ex, id, Status::Success)
}
