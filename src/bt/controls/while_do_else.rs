//! `while_do_else`: two or three children; the first is asked again every tick and chooses
//! which of the others runs (BehaviorTree.CPP 4's `WhileDoElse`).
//!
//! - Every tick the first child runs (Running: Running).
//! - It succeeds: a running third child is halted and the second is ticked.
//! - It fails: a running second child is halted and the third is ticked; with no third, the
//!   node fails.
//! - It is skipped: the node is skipped.
//! - The branch ticked finishing ends the node with its result; all children are reset.

use super::super::executor::{Executor, Why};
use super::super::{NodeId, Status};
use super::if_then_else::two_or_three;
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeType};

/// `while_do_else` in the node table; BehaviorTree.CPP's `WhileDoElse`.
pub const NODE: NodeType = NodeType::plain(
    "while_do_else",
    Category::Control,
    Children::Many,
    "Two or three children: every tick runs the first; while it succeeds the second runs, while it fails the third (or it fails without one), halting the other; returns the result of the one that finishes.",
    |a| two_or_three(a, "while_do_else").then_some(NodeKind::WhileDoElse),
    |_, _| BtCpp::Tag("WhileDoElse"),
);

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    let tree = ex.tree;
    let children = &tree.nodes[id as usize].children;
    let cond = children[0];
    let st = ex.tick_node(cond);
    // The condition is asked afresh each tick: a finished condition is reset at once.
    if st.is_done() {
        ex.halt(cond);
    }
    let branch = match st {
        Status::Running => return Status::Running,
        Status::Success => 1,
        Status::Failure if children.len() == 3 => 2,
        Status::Failure => {
            ex.reset_children(id);
            ex.fail_why(id, Why::Static("its condition failed and there is no else"));
            return Status::Failure;
        }
        Status::Skipped | Status::Idle => {
            ex.reset_children(id);
            return Status::Skipped;
        }
    };
    ex.halt_others(id, children[branch]);
    let st = ex.tick_node(children[branch]);
    if st.is_done() {
        ex.reset_children(id);
    }
    st
}
