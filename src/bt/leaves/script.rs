//! `script`: runs Rhai statements on the blackboard, then succeeds.
//! An error or a runaway loop (operation or time limit): fails with the reason, at its place in
//! the file. A variable left holding a value of another type than declared: fails. Never Running.

use rhai::AST;

use super::super::executor::Executor;
use super::super::{NodeId, Status};
use crate::diag::Loc;

pub(in crate::bt) fn tick<W>(
    ex: &mut Executor<'_, W>,
    id: NodeId,
    ast: &AST,
    origin: Option<&Loc>,
) -> Status {
    let scope = ex.tree.nodes[id as usize].scope;
    let result = ex.scripts.run_script(ast, ex.blackboard.scope_mut(scope));
    ex.drain_prints(id);
    if let Err(e) = result {
        ex.fail_script(id, "script", &e, origin);
        return Status::Failure;
    }
    match ex.blackboard.check_types(scope) {
        Ok(()) => Status::Success,
        Err(reason) => {
            ex.fail_with(id, format!("script error: {reason}"));
            Status::Failure
        }
    }
}
