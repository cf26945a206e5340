//! `script`: runs Rhai statements on the blackboard, then succeeds.
//! An error, a runaway loop (operation or time limit), or a variable left holding a value of
//! another type than declared: fails with the reason. Never Running.

use rhai::AST;

use super::super::executor::Executor;
use super::super::{NodeId, Status};

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, ast: &AST) -> Status {
    let scope = ex.tree.nodes[id as usize].scope;
    let result = ex.scripts.run_script(ast, ex.blackboard.scope_mut(scope));
    ex.drain_prints(id);
    match result.map_err(|e| format!("script error: {e}")).and_then(|()| {
        ex.blackboard
            .check_types(scope)
            .map_err(|e| format!("script error: {e}"))
    }) {
        Ok(()) => Status::Success,
        Err(reason) => {
            ex.fail_with(id, reason);
            Status::Failure
        }
    }
}
