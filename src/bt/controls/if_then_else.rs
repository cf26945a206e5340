//! `if_then_else`: two or three children; the first decides which of the others runs
//! (BehaviorTree.CPP 4's `IfThenElse`).
//!
//! - The first child runs (Running: Running) until it finishes.
//! - It succeeds: the second runs and its result is the node's.
//! - It fails: the third runs and its result is the node's; with no third, the node fails.
//! - It is skipped: the node is skipped.
//! - Not reactive: once a branch is chosen the first child is not ticked again in this run.
//! - Halted: the running child is halted; the next run asks again.

use super::super::executor::{Executor, Why};
use super::super::{NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeArgs, NodeType};

/// `if_then_else` in the node table; BehaviorTree.CPP's `IfThenElse`.
pub const NODE: NodeType = NodeType::plain(
    "if_then_else",
    Category::Control,
    Children::Many,
    "Two or three children: runs the first; if it succeeds runs the second, otherwise the third (or fails without one), returning that child's result.",
    |a| two_or_three(a, "if_then_else").then_some(NodeKind::IfThenElse),
    |_, _| BtCpp::Tag("IfThenElse"),
);

/// Whether the node has two or three children (reported at the node otherwise).
pub(in crate::bt) fn two_or_three(a: &mut dyn NodeArgs, name: &str) -> bool {
    let n = a.children();
    if (2..=3).contains(&n) {
        return true;
    }
    a.problem(
        None,
        "mission::children",
        format!("`{name}` takes two or three children (the condition, then, else), not {n}"),
        "this node",
        "give the condition first, then what runs when it succeeds, then (optionally) when it fails"
            .into(),
    );
    false
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    let tree = ex.tree;
    let children = &tree.nodes[id as usize].children;
    if ex.state[id as usize].cursor == 0 {
        match ex.tick_node(children[0]) {
            Status::Running => return Status::Running,
            Status::Success => ex.state[id as usize].cursor = 1,
            Status::Failure if children.len() == 3 => ex.state[id as usize].cursor = 2,
            Status::Failure => {
                ex.reset_children(id);
                ex.fail_why(id, Why::Static("its condition failed and there is no else"));
                return Status::Failure;
            }
            Status::Skipped | Status::Idle => {
                ex.reset_children(id);
                return Status::Skipped;
            }
        }
    }
    let branch = children[ex.state[id as usize].cursor as usize];
    let st = ex.tick_node(branch);
    if st.is_done() {
        ex.reset_children(id);
    }
    st
}
