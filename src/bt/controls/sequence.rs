//! `sequence`: ticks its children in order, remembering where it is.
//!
//! - A child returns Running: the sequence returns Running; next tick resumes at that child.
//! - A child fails: the sequence resets all children and fails.
//! - A child succeeds or is skipped: the next child is ticked in the same tick.
//! - All children done: the sequence resets them and succeeds (skipped if every child was skipped).
//! - Halted: the running child is halted; the sequence starts over next time.

use super::super::executor::Executor;
use super::super::{NodeId, Status};

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    let tree = ex.tree;
    let children = &tree.nodes[id as usize].children;
    let mut i = ex.state[id as usize].cursor as usize;
    while i < children.len() {
        match ex.tick_node(children[i]) {
            Status::Running => {
                ex.state[id as usize].cursor = i as u32;
                return Status::Running;
            }
            Status::Failure => {
                ex.reset_children(id);
                return Status::Failure;
            }
            Status::Success => ex.state[id as usize].ran = true,
            Status::Skipped | Status::Idle => {}
        }
        i += 1;
    }
    ex.reset_children(id);
    if ex.state[id as usize].ran {
        Status::Success
    } else {
        Status::Skipped
    }
}
