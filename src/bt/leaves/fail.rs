//! `fail`: fails, with its reason (with `{name}` filled from the blackboard) as the failure
//! reason.

use super::super::executor::Executor;
use super::super::{LogPiece, NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType};

use crate::bt::export::pieces;

/// `fail` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "fail",
    category: Category::Leaf,
    args: &[ArgSpec::optional(
        "reason",
        ArgType::Template,
        "failed on purpose",
        "why; becomes the mission's failure reason (`{reason}` inserts why the latest node failed: the child before it in a fallback)",
    )],
    shorthand: Some("reason"),
    children: Children::None,
    doc: "Fails with the reason.",
    build,
    btcpp,
    btcpp_model: Some(
        "    <Action ID=\"Fail\">\n      <input_port name=\"reason\" type=\"std::string\">why</input_port>\n    </Action>\n",
    ),
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let reason = if a.given("reason") {
        a.template("reason")?
    } else {
        vec![LogPiece::Text("failed on purpose".into())]
    };
    Some(NodeKind::Fail { reason })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::Fail { reason } = kind {
        attrs.push(("reason".into(), pieces(reason)));
    }
    BtCpp::Tag("Fail")
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, reason: &[LogPiece]) -> Status {
    let text = ex.render(id, reason);
    ex.fail_with(id, text);
    Status::Failure
}
