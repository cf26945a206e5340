//! `retry`: runs its child again after a failure, up to `times` attempts in all.
//!
//! - The child succeeds: succeeds. The child is skipped: skipped.
//! - The child fails with attempts left: the child is reset and ticked again at once (up to
//!   a thousand re-runs in one tick, then Running until the next).
//! - The child fails on the last attempt: fails (the child's reason stands).
//! - The child returns Running: Running. Halted: the child is halted, the count starts over.
//! - `times` not a positive integer at run time (a `$reference`): fails with the reason.

use super::super::executor::Executor;
use super::super::{Arg, NodeId, Status};
use super::{SAME_TICK_RERUNS, child};

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, times: &Arg) -> Status {
    let times = match ex.resolve_count(id, times) {
        Ok(t) => t,
        Err(e) => {
            ex.fail_with(id, format!("retry: `times` {e}"));
            return Status::Failure;
        }
    };
    let c = child(ex, id);
    for _ in 0..SAME_TICK_RERUNS {
        match ex.tick_node(c) {
            Status::Failure => {
                ex.reset_children(id);
                let st = &mut ex.state[id as usize];
                st.cursor += 1;
                if st.cursor >= times {
                    return Status::Failure;
                }
            }
            Status::Running => return Status::Running,
            done => {
                ex.reset_children(id);
                return done;
            }
        }
    }
    Status::Running
}
