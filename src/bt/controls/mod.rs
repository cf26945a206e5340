//! Control nodes: several children, ticked in an order.

pub(super) mod fallback;
pub(super) mod if_then_else;
pub(super) mod parallel;
pub(super) mod parallel_all;
pub(super) mod reactive_fallback;
pub(super) mod reactive_sequence;
pub(super) mod recovery;
pub(super) mod sequence;
pub(super) mod sequence_with_memory;
pub(super) mod while_do_else;

use super::executor::Executor;
use super::{NodeId, Status};

/// The result that is not `decisive`: what a sequence or fallback returns when every child ran.
fn other(decisive: Status) -> Status {
    if decisive == Status::Failure {
        Status::Success
    } else {
        Status::Failure
    }
}

/// Sequence and fallback: tick children in order from where the node stopped; a child returning
/// `decisive` ends the node with it, Running suspends it at that child, the other result (or a
/// skip) moves on within the tick.
fn in_order<W>(ex: &mut Executor<'_, W>, id: NodeId, decisive: Status) -> Status {
    let tree = ex.tree;
    let children = &tree.nodes[id as usize].children;
    let mut i = ex.state[id as usize].cursor as usize;
    while i < children.len() {
        match ex.tick_node(children[i]) {
            Status::Running => {
                ex.state[id as usize].cursor = i as u32;
                return Status::Running;
            }
            st if st == decisive => {
                ex.reset_children(id);
                return decisive;
            }
            Status::Skipped | Status::Idle => {}
            _ => ex.state[id as usize].ran = true,
        }
        i += 1;
    }
    ex.reset_children(id);
    if ex.state[id as usize].ran {
        other(decisive)
    } else {
        Status::Skipped
    }
}

/// The reactive forms: every tick from the first child; Running halts the other running
/// children, `decisive` resets all and ends the node with it.
fn reactive<W>(ex: &mut Executor<'_, W>, id: NodeId, decisive: Status) -> Status {
    let tree = ex.tree;
    let mut ran = false;
    for &c in &tree.nodes[id as usize].children {
        match ex.tick_node(c) {
            Status::Running => {
                ex.halt_others(id, c);
                return Status::Running;
            }
            st if st == decisive => {
                ex.reset_children(id);
                return decisive;
            }
            Status::Skipped | Status::Idle => {}
            _ => ran = true,
        }
    }
    ex.reset_children(id);
    if ran {
        other(decisive)
    } else {
        Status::Skipped
    }
}
