//! `wait`: Running until `for` has passed since it started, then succeeds. A zero wait succeeds
//! at once. Halted: the wait starts over next time.

use super::super::executor::Executor;
use super::super::tree::seconds;
use super::super::{Arg, NodeId, Status};

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, duration: &Arg) -> Status {
    match ex.resolve_seconds(id, duration) {
        Ok(s) => {
            let started = ex.state[id as usize].started;
            if ex.now.saturating_sub(started) >= seconds(s) {
                Status::Success
            } else {
                Status::Running
            }
        }
        Err(e) => {
            ex.fail_with(id, format!("wait: `for` {e}"));
            Status::Failure
        }
    }
}
