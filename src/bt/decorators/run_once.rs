//! `run_once`: runs its child the first time only (BehaviorTree.CPP 4's `RunOnce`).
//!
//! - The first run: the child runs, and its result is the node's (Running: Running).
//! - Every later run of the node in the mission: skipped (`then_skip: true`, the default), or
//!   the result the child gave the first time (`then_skip: false`), without running it.
//! - Halted before the child finished: it has not run once yet.

use super::super::executor::{Executor, Why};
use super::super::{NodeId, Status};
use super::child;
use crate::bt::NodeKind;
use crate::bt::vocabulary::{
    ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType, ValueType,
};

/// `run_once` in the node table; BehaviorTree.CPP's `RunOnce`.
pub const NODE: NodeType = NodeType {
    name: "run_once",
    category: Category::Decorator,
    args: &[ArgSpec::optional(
        "then_skip",
        ArgType::Value(ValueType::Bool),
        "true",
        "after the first run: skipped (true), or the first run's result again (false)",
    )],
    shorthand: None,
    children: Children::One,
    doc: "Runs the child the first time only; later it is skipped (or, `then_skip: false`, returns the first result again).",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let then_skip = match a.literal("then_skip") {
        Ok(d) => d.and_then(|d| d.as_bool().ok()).unwrap_or(true),
        Err(_) => return None,
    };
    Some(NodeKind::RunOnce { then_skip })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::RunOnce { then_skip } = kind {
        attrs.push(("then_skip".into(), then_skip.to_string()));
    }
    BtCpp::Tag("RunOnce")
}

/// The node's memory: not run yet, or the child's first result.
const NOT_YET: u32 = 0;
const SUCCEEDED: u32 = 1;
const FAILED: u32 = 2;
const SKIPPED: u32 = 3;

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, then_skip: bool) -> Status {
    let first = match ex.state[id as usize].memory {
        NOT_YET => None,
        SUCCEEDED => Some(Status::Success),
        FAILED => Some(Status::Failure),
        _ => Some(Status::Skipped),
    };
    if let Some(first) = first {
        if then_skip {
            return Status::Skipped;
        }
        if first == Status::Failure {
            ex.fail_why(id, Why::Static("run once: its child failed the first time"));
        }
        return first;
    }
    let c = child(ex, id);
    let st = ex.tick_node(c);
    ex.state[id as usize].memory = match st {
        Status::Success => SUCCEEDED,
        Status::Failure => FAILED,
        Status::Skipped => SKIPPED,
        Status::Running | Status::Idle => NOT_YET,
    };
    if st.is_done() {
        ex.reset_children(id);
    }
    st
}
