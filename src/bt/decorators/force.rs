//! `force_success` / `force_failure`: when the child finishes (success or failure), returns the
//! forced result. Running and skipped pass through.

use super::super::executor::{Executor, Why};
use super::super::{NodeId, Status};
use super::child;
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeType};

/// `force_success` in the node table; BehaviorTree.CPP's `ForceSuccess`.
pub const SUCCESS_NODE: NodeType = NodeType::plain(
    "force_success",
    Category::Decorator,
    Children::One,
    "Succeeds when the child finishes, whatever its result.",
    |_| Some(NodeKind::ForceSuccess),
    |_, _| BtCpp::Tag("ForceSuccess"),
);

/// `force_failure` in the node table; BehaviorTree.CPP's `ForceFailure`.
pub const FAILURE_NODE: NodeType = NodeType::plain(
    "force_failure",
    Category::Decorator,
    Children::One,
    "Fails when the child finishes, whatever its result.",
    |_| Some(NodeKind::ForceFailure),
    |_, _| BtCpp::Tag("ForceFailure"),
);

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
