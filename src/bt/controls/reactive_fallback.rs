//! `reactive_fallback`: every tick, ticks its children from the first until one succeeds.
//!
//! Earlier children are re-tried while a later one runs.
//! - A child returns Running: every other running child is halted; returns Running.
//! - A child succeeds: all children are reset (a running later child is halted); succeeds.
//! - A child fails or is skipped: the next child is ticked.
//! - All children done without a success: resets them and fails (skipped if all were skipped).

use super::super::executor::Executor;
use super::super::{NodeId, Status};

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    let tree = ex.tree;
    let mut ran = false;
    for &c in &tree.nodes[id as usize].children {
        match ex.tick_node(c) {
            Status::Running => {
                ex.halt_others(id, c);
                return Status::Running;
            }
            Status::Success => {
                ex.reset_children(id);
                return Status::Success;
            }
            Status::Failure => ran = true,
            Status::Skipped | Status::Idle => {}
        }
    }
    ex.reset_children(id);
    if ran {
        Status::Failure
    } else {
        Status::Skipped
    }
}
