//! `reactive_fallback`: every tick, ticks its children from the first until one succeeds.
//!
//! Earlier children are re-tried while a later one runs.
//! - A child returns Running: every other running child is halted; returns Running.
//! - A child succeeds: all children are reset (a running later child is halted); succeeds.
//! - A child fails or is skipped: the next child is ticked.
//! - All children done without a success: resets them and fails (skipped if all were skipped).

use super::super::executor::Executor;
use super::super::{NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeType};

/// `reactive_fallback` in the node table; BehaviorTree.CPP's `ReactiveFallback`.
pub const NODE: NodeType = NodeType::plain(
    "reactive_fallback",
    Category::Control,
    Children::Many,
    "Like fallback, but re-tries earlier children every tick and halts a running one when an earlier child succeeds.",
    |_| Some(NodeKind::ReactiveFallback),
    |_, _| BtCpp::Tag("ReactiveFallback"),
);

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    super::reactive(ex, id, Status::Success)
}
