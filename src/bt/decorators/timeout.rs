//! `timeout`: bounds how long its child may run.
//!
//! - Before each tick of the child: if `after` has passed since the timeout started, the child is
//!   halted and `timeout` fails with "timed out after …".
//! - Otherwise the child is ticked and its result returned (Running included).
//! - Halted: the child is halted.

use super::super::executor::Executor;
use super::super::tree::seconds;
use super::super::{Arg, NodeId, Status};
use super::child;
use crate::bt::NodeKind;
use crate::bt::export::msec;
use crate::bt::vocabulary::{
    ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType, ValueType,
};

/// `timeout` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "timeout",
    category: Category::Decorator,
    args: &[ArgSpec::required(
        "after",
        ArgType::Value(ValueType::Duration),
        "how long the child may run",
    )],
    shorthand: None,
    children: Children::One,
    doc: "Halts the child and fails when it has run longer than `after`.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    Some(NodeKind::Timeout {
        after: a.arg("after")?,
    })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::Timeout { after } = kind {
        attrs.push(("msec".into(), msec(after)));
    }
    BtCpp::Tag("Timeout")
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, after: &Arg) -> Status {
    let after = match ex.resolve_seconds(id, after) {
        Ok(s) => s,
        Err(e) => {
            ex.fail_with(id, format!("timeout: `after` {e}"));
            return Status::Failure;
        }
    };
    let c = child(ex, id);
    let started = ex.state[id as usize].started;
    if ex.now.saturating_sub(started) >= seconds(after)
        && ex.state[c as usize].status.0 == Status::Running
    {
        ex.reset_children(id);
        ex.fail_with(
            id,
            format!(
                "timed out after {}",
                crate::bt::duration::format_seconds(after)
            ),
        );
        return Status::Failure;
    }
    let st = ex.tick_node(c);
    if st.is_done() {
        ex.reset_children(id);
    }
    st
}
