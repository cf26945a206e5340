//! `subtree`: runs another mission's tree in a scope of its own.
//!
//! When it starts, the included mission's scope is reset: its parameters take the bound values
//! (evaluated in this node's scope) or their defaults, its variables their initial values. Then
//! the included root is ticked and its result returned. Halted: the included tree is halted.

use super::super::executor::Executor;
use super::super::{Arg, NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType};

/// `subtree` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "subtree",
    category: Category::Leaf,
    args: &[
        ArgSpec::required(
            "file",
            ArgType::File,
            "the mission file to run, relative to this one",
        ),
        ArgSpec::maybe(
            "params",
            ArgType::Params,
            "its parameters: literal values or $references",
        ),
    ],
    shorthand: Some("file"),
    children: Children::None,
    doc: "Runs another mission's tree with its own blackboard; returns its result.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    a.subtree()
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    // One <BehaviorTree> only: the included tree is written in place.
    let _ = (kind, attrs);
    BtCpp::Inline
}

pub(in crate::bt) fn tick<W>(
    ex: &mut Executor<'_, W>,
    id: NodeId,
    bindings: &[(String, Arg)],
    inner_scope: usize,
) -> Status {
    let tree = ex.tree;
    let node = &tree.nodes[id as usize];
    if ex.state[node.children[0] as usize].status.0 != Status::Running {
        let values = bindings
            .iter()
            .map(|(name, arg)| (name.clone(), ex.resolve(id, arg)))
            .collect();
        ex.blackboard.restart(inner_scope, values);
    }
    let st = ex.tick_node(node.children[0]);
    if st.is_done() {
        ex.reset_children(id);
    }
    st
}
