//! `condition`: evaluates a Rhai expression on the blackboard.
//! True: succeeds. False: fails ("condition `…` is false"). An error (a type mismatch, a runaway
//! expression): fails with the error, at its place in the file. Never Running.

use rhai::AST;

use super::super::executor::Executor;
use super::super::executor::Why;
use super::super::{NodeId, Status};
use crate::diag::Loc;

pub(in crate::bt) fn tick<W>(
    ex: &mut Executor<'_, W>,
    id: NodeId,
    ast: &AST,
    origin: Option<&Loc>,
) -> Status {
    let tree = ex.tree;
    let node = &tree.nodes[id as usize];
    let result = ex
        .scripts
        .eval_condition(ast, ex.blackboard.scope_mut(node.scope));
    ex.drain_prints(id);
    match result {
        Ok(true) => Status::Success,
        Ok(false) => {
            ex.fail_why(id, Why::ConditionFalse);
            Status::Failure
        }
        Err(e) => {
            ex.fail_script(id, "condition", &e, origin);
            Status::Failure
        }
    }
}
