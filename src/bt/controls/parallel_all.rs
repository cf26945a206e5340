//! `parallel_all`: ticks every unfinished child every tick until all have finished
//! (BehaviorTree.CPP 4's `ParallelAll`); unlike `parallel`, none is halted on the way.
//!
//! - All children finished: fails when `failure` (default 1) or more of them failed, succeeds
//!   otherwise (skipped if every child was skipped).
//! - Otherwise Running. Finished children are not ticked again in the same run.
//! - Halted: the running children are halted.

use super::super::executor::Executor;
use super::super::{NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType};

/// `parallel_all` in the node table; BehaviorTree.CPP's `ParallelAll`.
pub const NODE: NodeType = NodeType {
    name: "parallel_all",
    category: Category::Control,
    args: &[ArgSpec::optional(
        "failure",
        ArgType::Count,
        "1",
        "failed children (once all have finished) that fail it",
    )],
    shorthand: None,
    children: Children::Many,
    doc: "Ticks all children every tick until every one has finished, halting none; then fails if `failure` of them failed, succeeds otherwise.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let n = a.children();
    let k = match a.literal("failure") {
        Ok(Some(d)) => d.as_int().unwrap_or(1) as usize,
        Ok(None) => 1,
        Err(_) => return None,
    };
    if k > n {
        a.problem(
            Some("failure"),
            "mission::parallel",
            format!("`parallel_all` has {n} children, so `failure: {k}` can never be reached"),
            "more than the children",
            format!("use at most {n}"),
        );
        return None;
    }
    Some(NodeKind::ParallelAll { failure: k })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::ParallelAll { failure } = kind {
        attrs.push(("max_failures".into(), failure.to_string()));
    }
    BtCpp::Tag("ParallelAll")
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, failure: usize) -> Status {
    let tree = ex.tree;
    let children = &tree.nodes[id as usize].children;
    let (mut failed, mut skipped, mut running) = (0usize, 0usize, false);
    for &c in children {
        let st = match ex.state[c as usize].status.0 {
            done @ (Status::Success | Status::Failure | Status::Skipped) => done,
            _ => ex.tick_node(c),
        };
        match st {
            Status::Failure => failed += 1,
            Status::Skipped => skipped += 1,
            Status::Running | Status::Idle => running = true,
            Status::Success => {}
        }
    }
    if running {
        return Status::Running;
    }
    ex.reset_children(id);
    if skipped == children.len() {
        Status::Skipped
    } else if failed >= failure {
        ex.fail_with(
            id,
            format!("{failed} of its {} children failed", children.len()),
        );
        Status::Failure
    } else {
        Status::Success
    }
}
