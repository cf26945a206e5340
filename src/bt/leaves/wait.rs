//! `wait`: Running until `for` has passed since it started, then succeeds. A zero wait succeeds
//! at once. Halted: the wait starts over next time.

use super::super::executor::Executor;
use super::super::tree::seconds;
use super::super::{Arg, NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::export::msec;
use crate::bt::vocabulary::{
    ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType, ValueType,
};

/// `wait` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "wait",
    category: Category::Leaf,
    args: &[ArgSpec::required(
        "for",
        ArgType::Value(ValueType::Duration),
        "how long",
    )],
    shorthand: Some("for"),
    children: Children::None,
    doc: "Runs for the given time, then succeeds.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    Some(NodeKind::Wait {
        duration: a.arg("for")?,
    })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::Wait { duration } = kind {
        attrs.push(("msec".into(), msec(duration)));
    }
    BtCpp::Tag("Sleep")
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, duration: &Arg) -> Status {
    match ex.resolve_seconds(id, duration) {
        Ok(s) => {
            let started = ex.state[id as usize].started;
            if ex.now.saturating_sub(started) >= seconds(s) {
                Status::Success
            } else {
                Status::Running
            }
        }
        Err(e) => {
            ex.fail_with(id, format!("wait: `for` {e}"));
            Status::Failure
        }
    }
}
