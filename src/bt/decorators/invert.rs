//! `invert`: success becomes failure, failure becomes success; Running and skipped pass through.

use super::super::executor::Executor;
use super::super::{NodeId, Status};
use super::child;

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    let c = child(ex, id);
    let st = ex.tick_node(c);
    if st.is_done() {
        ex.reset_children(id);
    }
    match st {
        Status::Success => {
            ex.fail_with(id, "inverted: the child succeeded".into());
            Status::Failure
        }
        Status::Failure => Status::Success,
        other => other,
    }
}
