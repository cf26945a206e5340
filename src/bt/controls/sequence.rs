//! `sequence`: ticks its children in order, remembering where it is.
//!
//! - A child returns Running: the sequence returns Running; next tick resumes at that child.
//! - A child fails: the sequence resets all children and fails.
//! - A child succeeds or is skipped: the next child is ticked in the same tick.
//! - All children done: the sequence resets them and succeeds (skipped if every child was skipped).
//! - Halted: the running child is halted; the sequence starts over next time.

use super::super::executor::Executor;
use super::super::{NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeType};

/// `sequence` in the node table; BehaviorTree.CPP's `Sequence`.
pub const NODE: NodeType = NodeType::plain(
    "sequence",
    Category::Control,
    Children::Many,
    "Ticks children in order; fails as soon as one fails, succeeds when all have succeeded.",
    |_| Some(NodeKind::Sequence),
    |_, _| BtCpp::Tag("Sequence"),
);

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    super::in_order(ex, id, Status::Failure)
}
