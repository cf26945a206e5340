//! `invert`: success becomes failure, failure becomes success; Running and skipped pass through.

use super::super::executor::{Executor, Why};
use super::super::{NodeId, Status};
use super::child;
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeType};

/// `invert` in the node table; BehaviorTree.CPP's `Inverter`.
pub const NODE: NodeType = NodeType::plain(
    "invert",
    Category::Decorator,
    Children::One,
    "Success becomes failure and failure success.",
    |_| Some(NodeKind::Invert),
    |_, _| BtCpp::Tag("Inverter"),
);

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    let c = child(ex, id);
    let st = ex.tick_node(c);
    if st.is_done() {
        ex.reset_children(id);
    }
    match st {
        Status::Success => {
            ex.fail_why(id, Why::Static("inverted: the child succeeded"));
            Status::Failure
        }
        Status::Failure => Status::Success,
        other => other,
    }
}
