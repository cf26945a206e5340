//! `force_success` / `force_failure`: when the child finishes (success or failure), returns the
//! forced result. Running and skipped pass through.

use super::super::executor::{Executor, Why};
use super::super::{NodeId, Status};
use super::child;
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeArgs, NodeType};

/// `force_success` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const SUCCESS_NODE: NodeType = NodeType {
    name: "force_success",
    category: Category::Decorator,
    args: &[],
    shorthand: None,
    children: Children::One,
    doc: "Succeeds when the child finishes, whatever its result.",
    build: build_success,
    btcpp: btcpp_success,
    btcpp_model: None,
};

fn build_success(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let _ = a;
    Some(NodeKind::ForceSuccess)
}

fn btcpp_success(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    let _ = (kind, attrs);
    BtCpp::Tag("ForceSuccess")
}

/// `force_failure` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const FAILURE_NODE: NodeType = NodeType {
    name: "force_failure",
    category: Category::Decorator,
    args: &[],
    shorthand: None,
    children: Children::One,
    doc: "Fails when the child finishes, whatever its result.",
    build: build_failure,
    btcpp: btcpp_failure,
    btcpp_model: None,
};

fn build_failure(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let _ = a;
    Some(NodeKind::ForceFailure)
}

fn btcpp_failure(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    let _ = (kind, attrs);
    BtCpp::Tag("ForceFailure")
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, forced: Status) -> Status {
    let c = child(ex, id);
    let st = ex.tick_node(c);
    match st {
        Status::Success | Status::Failure => {
            ex.reset_children(id);
            if forced == Status::Failure && st == Status::Success {
                ex.fail_why(id, Why::Static("forced failure"));
            }
            forced
        }
        other => other,
    }
}
