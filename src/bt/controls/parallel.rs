//! `parallel`: ticks every unfinished child every tick.
//!
//! With n children of which k were skipped, `success` S (default: all of the n − k) and
//! `failure` F (default 1):
//! - as soon as S children have succeeded: running children are halted, all reset; succeeds;
//! - as soon as F children have failed, or too few remain to reach S: the same; fails;
//! - otherwise Running. Finished children are not ticked again in the same run.
//! - All children skipped: skipped.

use super::super::executor::Executor;
use super::super::{NodeId, Status};

pub(in crate::bt) fn tick<W>(
    ex: &mut Executor<'_, W>,
    id: NodeId,
    success: Option<usize>,
    failure: usize,
) -> Status {
    let tree = ex.tree;
    let children = &tree.nodes[id as usize].children;
    let n = children.len();
    let (mut succeeded, mut failed, mut skipped) = (0usize, 0usize, 0usize);
    let mut decided = None;
    for &c in children {
        let st = match ex.state[c as usize].status.0 {
            done @ (Status::Success | Status::Failure | Status::Skipped) => done,
            _ => ex.tick_node(c),
        };
        match st {
            Status::Success => succeeded += 1,
            Status::Failure => failed += 1,
            Status::Skipped => skipped += 1,
            Status::Running | Status::Idle => {}
        }
        let live = n - skipped;
        let need = success.unwrap_or(live).min(live);
        if live > 0 && need > 0 && succeeded >= need {
            decided = Some(Status::Success);
            break;
        }
        if failed >= failure || (live > 0 && live - failed < need) {
            decided = Some(Status::Failure);
            break;
        }
    }
    match decided {
        Some(st) => {
            ex.reset_children(id);
            st
        }
        None if skipped == n => {
            ex.reset_children(id);
            Status::Skipped
        }
        None => {
            if succeeded + failed + skipped == n {
                // Everything finished without reaching a threshold: the success count decides.
                ex.reset_children(id);
                if succeeded > 0 {
                    Status::Success
                } else {
                    Status::Failure
                }
            } else {
                Status::Running
            }
        }
    }
}
