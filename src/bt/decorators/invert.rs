//! `invert`: success becomes failure, failure becomes success; Running and skipped pass through.

use super::super::executor::{Executor, Why};
use super::super::{NodeId, Status};
use super::child;
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeArgs, NodeType};

/// `invert` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "invert",
    category: Category::Decorator,
    args: &[],
    shorthand: None,
    children: Children::One,
    doc: "Success becomes failure and failure success.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let _ = a;
    Some(NodeKind::Invert)
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    let _ = (kind, attrs);
    BtCpp::Tag("Inverter")
}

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
