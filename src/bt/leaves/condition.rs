//! `condition`: evaluates a Rhai expression on the blackboard.
//! True: succeeds. False: fails ("condition `…` is false"). An error (a type mismatch, a runaway
//! expression): fails with the error, at its place in the file. Never Running.

use rhai::AST;

use super::super::executor::Executor;
use super::super::executor::Why;
use super::super::{NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::export::one_line;
use crate::bt::vocabulary::{ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType};
use crate::diag::Loc;

/// `condition` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "condition",
    category: Category::Leaf,
    args: &[ArgSpec::required(
        "if",
        ArgType::Expr,
        "a Rhai expression over the blackboard",
    )],
    shorthand: Some("if"),
    children: Children::None,
    doc: "Succeeds when the expression is true, fails when it is false.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let (source, ast, origin) = a.script("if", true)?;
    Some(NodeKind::Condition {
        source,
        ast,
        origin,
    })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::Condition { source, .. } = kind {
        attrs.push(("code".into(), one_line(source)));
    }
    BtCpp::Tag("ScriptCondition")
}

pub(in crate::bt) fn tick<W>(
    ex: &mut Executor<'_, W>,
    id: NodeId,
    ast: &AST,
    origin: Option<&Loc>,
) -> Status {
    let tree = ex.tree;
    let node = &tree.nodes[id as usize];
    ex.script_context(id);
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
