//! `parallel`: ticks every unfinished child every tick.
//!
//! With n children of which k were skipped, `success` S (default: all of the n − k) and
//! `failure` F (default 1):
//! - as soon as S children have succeeded: running children are halted, all reset; succeeds;
//! - as soon as F children have failed, or too few remain to reach S: the same; fails;
//! - otherwise Running. Finished children are not ticked again in the same run.
//! - All children skipped: skipped.

use super::super::executor::Executor;
use super::super::{NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{
    ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType, Reported,
};

/// `parallel` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "parallel",
    category: Category::Control,
    args: &[
        ArgSpec::maybe(
            "success",
            ArgType::Count,
            "children that must succeed (default: all)",
        ),
        ArgSpec::optional(
            "failure",
            ArgType::Count,
            "1",
            "children whose failure fails the parallel",
        ),
    ],
    shorthand: None,
    children: Children::Many,
    doc: "Ticks all children every tick; succeeds when `success` of them have, fails when `failure` of them have (or success is out of reach), halting the rest.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let n = a.children();
    let count = |a: &mut dyn NodeArgs, arg: &str| -> Result<Option<usize>, Reported> {
        let Some(d) = a.literal(arg)? else {
            return Ok(None);
        };
        let k = d.as_int().unwrap_or(1) as usize;
        if k > n {
            a.problem(
                Some(arg),
                "mission::parallel",
                format!("`parallel` has {n} children, so `{arg}: {k}` can never be reached"),
                "more than the children",
                format!("use at most {n}"),
            );
            return Err(Reported);
        }
        Ok(Some(k))
    };
    let success = count(a, "success");
    let failure = count(a, "failure");
    Some(NodeKind::Parallel {
        success: success.ok()?,
        failure: failure.ok()?.unwrap_or(1),
    })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::Parallel { success, failure } = kind {
        attrs.push((
            "success_count".into(),
            success.map_or("-1".into(), |s| s.to_string()),
        ));
        attrs.push(("failure_count".into(), failure.to_string()));
    }
    BtCpp::Tag("Parallel")
}

pub(in crate::bt) fn tick<W>(
    ex: &mut Executor<'_, W>,
    id: NodeId,
    success: Option<usize>,
    failure: usize,
) -> Status {
    let tree = ex.tree;
    let children = &tree.nodes[id as usize].children;
    let n = children.len();
    let (mut succeeded, mut failed, mut skipped) = (0usize, 0usize, 0usize);
    let mut decided = None;
    for &c in children {
        let st = match ex.state[c as usize].status.0 {
            done @ (Status::Success | Status::Failure | Status::Skipped) => done,
            _ => ex.tick_node(c),
        };
        match st {
            Status::Success => succeeded += 1,
            Status::Failure => failed += 1,
            Status::Skipped => skipped += 1,
            Status::Running | Status::Idle => {}
        }
        let live = n - skipped;
        let need = success.unwrap_or(live).min(live);
        if live > 0 && need > 0 && succeeded >= need {
            decided = Some(Status::Success);
            break;
        }
        if failed >= failure || (live > 0 && live - failed < need) {
            decided = Some(Status::Failure);
            break;
        }
    }
    match decided {
        Some(st) => {
            ex.reset_children(id);
            st
        }
        None if skipped == n => {
            ex.reset_children(id);
            Status::Skipped
        }
        None => {
            if succeeded + failed + skipped == n {
                // Everything finished without reaching a threshold: the success count decides.
                ex.reset_children(id);
                if succeeded > 0 {
                    Status::Success
                } else {
                    Status::Failure
                }
            } else {
                Status::Running
            }
        }
    }
}
