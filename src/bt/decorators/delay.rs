//! `delay`: waits `for` (Running meanwhile), then ticks the child and returns its result.
//! Halted while waiting or while the child runs: the child is halted, the wait starts over.

use super::super::executor::Executor;
use super::super::tree::seconds;
use super::super::{Arg, NodeId, Status};
use super::child;
use crate::bt::NodeKind;
use crate::bt::export::msec;
use crate::bt::vocabulary::{
    ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType, ValueType,
};

/// `delay` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "delay",
    category: Category::Decorator,
    args: &[ArgSpec::required(
        "for",
        ArgType::Value(ValueType::Duration),
        "how long to wait before starting the child",
    )],
    shorthand: None,
    children: Children::One,
    doc: "Waits, then runs the child and returns its result.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    Some(NodeKind::Delay { by: a.arg("for")? })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::Delay { by } = kind {
        attrs.push(("delay_msec".into(), msec(by)));
    }
    BtCpp::Tag("Delay")
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, by: &Arg) -> Status {
    let by = match ex.resolve_seconds(id, by) {
        Ok(s) => s,
        Err(e) => {
            ex.fail_with(id, format!("delay: `for` {e}"));
            return Status::Failure;
        }
    };
    let started = ex.state[id as usize].started;
    if ex.now.saturating_sub(started) < seconds(by) {
        return Status::Running;
    }
    let c = child(ex, id);
    let st = ex.tick_node(c);
    if st.is_done() {
        ex.reset_children(id);
    }
    st
}
