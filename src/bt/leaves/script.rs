//! `script`: runs Rhai statements on the blackboard, then succeeds.
//! An error or a runaway loop (operation or time limit): fails with the reason, at its place in
//! the file. A variable left holding a value of another type than declared: fails. Never Running.

use rhai::AST;

use super::super::executor::Executor;
use super::super::{NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::export::one_line;
use crate::bt::vocabulary::{ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType};
use crate::diag::Loc;

/// `script` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "script",
    category: Category::Leaf,
    args: &[ArgSpec::required(
        "do",
        ArgType::Script,
        "Rhai statements; they may change blackboard variables",
    )],
    shorthand: Some("do"),
    children: Children::None,
    doc: "Runs the statements and succeeds; fails if they raise an error or run away.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let (source, ast, origin) = a.script("do", false)?;
    Some(NodeKind::Script {
        source,
        ast,
        origin,
    })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::Script { source, .. } = kind {
        attrs.push(("code".into(), one_line(source)));
    }
    BtCpp::Tag("Script")
}

pub(in crate::bt) fn tick<W>(
    ex: &mut Executor<'_, W>,
    id: NodeId,
    ast: &AST,
    origin: Option<&Loc>,
) -> Status {
    let scope = ex.tree.nodes[id as usize].scope;
    ex.script_context(id);
    let result = ex.scripts.run_script(ast, ex.blackboard.scope_mut(scope));
    ex.drain_prints(id);
    if let Err(e) = result {
        ex.fail_script(id, "script", &e, origin);
        return Status::Failure;
    }
    match ex.blackboard.check_types(scope) {
        Ok(()) => Status::Success,
        Err(reason) => {
            ex.fail_fatal(id, format!("script error: {reason}"));
            Status::Failure
        }
    }
}
