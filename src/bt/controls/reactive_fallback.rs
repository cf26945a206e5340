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
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeArgs, NodeType};

/// `reactive_fallback` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "reactive_fallback",
    category: Category::Control,
    args: &[],
    shorthand: None,
    children: Children::Many,
    doc: "Like fallback, but re-tries earlier children every tick and halts a running one when an earlier child succeeds.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let _ = a;
    Some(NodeKind::ReactiveFallback)
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    let _ = (kind, attrs);
    BtCpp::Tag("ReactiveFallback")
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    super::reactive(ex, id, Status::Success)
}
