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
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeArgs, NodeType};

/// `sequence` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "sequence",
    category: Category::Control,
    args: &[],
    shorthand: None,
    children: Children::Many,
    doc: "Ticks children in order; fails as soon as one fails, succeeds when all have succeeded.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let _ = a;
    Some(NodeKind::Sequence)
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    let _ = (kind, attrs);
    BtCpp::Tag("Sequence")
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    super::in_order(ex, id, Status::Failure)
}
