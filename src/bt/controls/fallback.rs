//! `fallback`: ticks its children in order until one succeeds.
//!
//! - A child returns Running: the fallback returns Running; next tick resumes at that child.
//! - A child succeeds: the fallback resets all children and succeeds.
//! - A child fails or is skipped: the next child is ticked in the same tick.
//! - All children done without a success: the fallback resets them and fails (skipped if every
//!   child was skipped).
//! - Halted: the running child is halted; the fallback starts over next time.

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
            Status::Success => {
                ex.reset_children(id);
                return Status::Success;
            }
            Status::Failure => ex.state[id as usize].ran = true,
            Status::Skipped | Status::Idle => {}
        }
        i += 1;
    }
    ex.reset_children(id);
    if ex.state[id as usize].ran {
        Status::Failure
    } else {
        Status::Skipped
    }
}
