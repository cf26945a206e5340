//! `reactive_sequence`: every tick, ticks its children from the first.
//!
//! Earlier children (typically conditions) are re-checked while a later one runs.
//! - A child returns Running: every other running child is halted; returns Running.
//! - A child fails: all children are reset (a running later child is halted); fails.
//! - A child succeeds or is skipped: the next child is ticked.
//! - All children done: resets them and succeeds (skipped if every child was skipped).

use super::super::executor::Executor;
use super::super::{NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeType};

/// `reactive_sequence` in the node table; BehaviorTree.CPP's `ReactiveSequence`.
pub const NODE: NodeType = NodeType::plain(
    "reactive_sequence",
    Category::Control,
    Children::Many,
    "Like sequence, but re-checks earlier children every tick and halts a running one when an earlier child fails.",
    |_| Some(NodeKind::ReactiveSequence),
    |_, _| BtCpp::Tag("ReactiveSequence"),
);

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    super::reactive(ex, id, Status::Failure)
}
