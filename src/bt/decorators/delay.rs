//! `delay`: waits `for` (Running meanwhile), then ticks the child and returns its result.
//! Halted while waiting or while the child runs: the child is halted, the wait starts over.

use super::super::executor::Executor;
use super::super::tree::seconds;
use super::super::{Arg, NodeId, Status};
use super::child;

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, by: &Arg) -> Status {
    let by = match ex.resolve_seconds(id, by) {
        Ok(s) => s,
        Err(e) => {
            ex.fail_with(id, format!("delay: `for` {e}"));
            return Status::Failure;
        }
    };
    let started = ex.state[id as usize].started;
    if ex.now.saturating_sub(started) < seconds(by) {
        return Status::Running;
    }
    let c = child(ex, id);
    let st = ex.tick_node(c);
    if st.is_done() {
        ex.reset_children(id);
    }
    st
}
