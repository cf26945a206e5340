//! `log`: writes its message (with `{name}` filled from the blackboard) to the trace and the
//! terminal, then succeeds.

use super::super::executor::Executor;
use super::super::{LogPiece, NodeId, Status};

pub(in crate::bt) fn tick<W>(
    ex: &mut Executor<'_, W>,
    id: NodeId,
    message: &[LogPiece],
    level: &str,
) -> Status {
    let text = ex.render(id, message);
    let text = if level == "info" {
        text
    } else {
        format!("{level}: {text}")
    };
    ex.note(id, "log", text);
    Status::Success
}
