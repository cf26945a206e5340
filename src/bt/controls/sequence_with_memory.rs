//! `sequence_with_memory`: a sequence that, run again after a failure, resumes at the child that
//! failed instead of starting over (BehaviorTree.CPP 4's `SequenceWithMemory`).
//!
//! - A child returns Running: Running; next tick resumes at that child.
//! - A child fails: the children are reset and it fails, remembering that child: the next run
//!   of the node (a `retry` around it, a `repeat`) starts there, not at the first.
//! - A child succeeds or is skipped: the next child is ticked in the same tick.
//! - All children done: it forgets, resets them and succeeds (skipped if every child was skipped).
//! - Halted: the running child is halted; the memory stays (as BT.CPP does).

use super::super::executor::Executor;
use super::super::{NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{BtCpp, Category, Children, NodeType};

/// `sequence_with_memory` in the node table; BehaviorTree.CPP's `SequenceWithMemory`.
pub const NODE: NodeType = NodeType::plain(
    "sequence_with_memory",
    Category::Control,
    Children::Many,
    "Like sequence, but run again after a failure it resumes at the child that failed (done steps are not redone); forgets once all have succeeded.",
    |_| Some(NodeKind::SequenceWithMemory),
    |_, _| BtCpp::Tag("SequenceWithMemory"),
);

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    let tree = ex.tree;
    let children = &tree.nodes[id as usize].children;
    let mut i = ex.state[id as usize].memory as usize;
    while i < children.len() {
        match ex.tick_node(children[i]) {
            Status::Running => {
                ex.state[id as usize].memory = i as u32;
                return Status::Running;
            }
            Status::Failure => {
                ex.state[id as usize].memory = i as u32;
                ex.reset_children(id);
                return Status::Failure;
            }
            Status::Skipped | Status::Idle => {}
            Status::Success => ex.state[id as usize].ran = true,
        }
        i += 1;
    }
    ex.state[id as usize].memory = 0;
    ex.reset_children(id);
    if ex.state[id as usize].ran {
        Status::Success
    } else {
        Status::Skipped
    }
}
