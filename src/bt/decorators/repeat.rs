//! `repeat`: runs its child several times.
//!
//! With `times: N`:
//! - each success (or skip) counts a run; the child is reset and ticked again at once (up to a
//!   thousand re-runs in one tick, then Running until the next); after N runs: succeeds;
//! - the child fails: fails.
//!
//! With `until: failure` (no `times`):
//! - each success starts the child again on the next tick (Running in between, so an instant
//!   child cannot hold the executor);
//! - the child fails: the loop is over, and `repeat` succeeds.
//!
//! Running: Running. Halted: the child is halted, the count starts over.

use super::super::executor::Executor;
use super::super::{Arg, NodeId, Status};
use super::{SAME_TICK_RERUNS, child};

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, times: Option<&Arg>) -> Status {
    let times = match times.map(|t| ex.resolve_count(id, t)).transpose() {
        Ok(t) => t,
        Err(e) => {
            ex.fail_with(id, format!("repeat: `times` {e}"));
            return Status::Failure;
        }
    };
    let c = child(ex, id);
    for _ in 0..SAME_TICK_RERUNS {
        match ex.tick_node(c) {
            Status::Running => return Status::Running,
            Status::Failure => {
                ex.reset_children(id);
                return if times.is_none() {
                    Status::Success
                } else {
                    Status::Failure
                };
            }
            Status::Success | Status::Skipped | Status::Idle => {
                ex.reset_children(id);
                let st = &mut ex.state[id as usize];
                st.cursor += 1;
                match times {
                    Some(n) if st.cursor >= n => return Status::Success,
                    Some(_) => {}
                    None => return Status::Running,
                }
            }
        }
    }
    Status::Running
}
