//! `force_success` / `force_failure`: when the child finishes (success or failure), returns the
//! forced result. Running and skipped pass through.

use super::super::executor::{Executor, Why};
use super::super::{NodeId, Status};
use super::child;

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, forced: Status) -> Status {
    let c = child(ex, id);
    let st = ex.tick_node(c);
    match st {
        Status::Success | Status::Failure => {
            ex.reset_children(id);
            if forced == Status::Failure && st == Status::Success {
                ex.fail_why(id, Why::Static("forced failure"));
            }
            forced
        }
        other => other,
    }
}
