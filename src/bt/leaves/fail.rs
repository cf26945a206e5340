//! `fail`: fails, with its reason (with `{name}` filled from the blackboard) as the failure
//! reason.

use super::super::executor::Executor;
use super::super::{LogPiece, NodeId, Status};

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, reason: &[LogPiece]) -> Status {
    let text = ex.render(id, reason);
    ex.fail_with(id, text);
    Status::Failure
}
