//! `repeat`: runs its child several times.
//!
//! With `times: N`:
//! - each success (or skip) counts a run; the child is reset and ticked again at once (up to a
//!   thousand re-runs in one tick, then Running until the next); after N runs: succeeds;
//! - the child fails: fails.
//!
//! With `until: failure` (no `times`):
//! - each success starts the child again on the next tick (Running in between, so an instant
//!   child cannot hold the executor);
//! - the child fails: the loop is over, and `repeat` succeeds.
//!
//! Running: Running. Halted: the child is halted, the count starts over.

use super::super::executor::Executor;
use super::super::{Arg, NodeId, Status};
use super::{SAME_TICK_RERUNS, child};
use crate::bt::NodeKind;
use crate::bt::export::port;
use crate::bt::vocabulary::{ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType};

/// `repeat` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "repeat",
    category: Category::Decorator,
    args: &[
        ArgSpec::maybe("times", ArgType::Count, "successful runs to make"),
        ArgSpec::maybe(
            "until",
            ArgType::Choice(&["failure"]),
            "`failure`: repeat until the child fails, then succeed",
        ),
    ],
    shorthand: None,
    children: Children::One,
    doc: "Runs the child `times` times (fails if it fails), or until it fails (`until: failure`, then succeeds).",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    const HOW: &str = "`times: N` repeats N times; `until: failure` repeats until the child fails";
    match (a.given("times"), a.given("until")) {
        (true, true) => {
            let msg = "`repeat` takes `times` or `until`, not both".to_string();
            a.problem(
                Some("until"),
                "mission::repeat",
                msg,
                "one too many",
                HOW.into(),
            );
            None
        }
        (false, false) => {
            let msg = "`repeat` needs `times: N` or `until: failure`".to_string();
            a.problem(None, "mission::repeat", msg, "how often?", HOW.into());
            None
        }
        (true, false) => Some(NodeKind::Repeat {
            times: Some(a.arg("times")?),
        }),
        (false, true) => {
            a.arg("until")?;
            Some(NodeKind::Repeat { times: None })
        }
    }
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    match kind {
        NodeKind::Repeat { times: Some(t) } => {
            attrs.push(("num_cycles".into(), port(t)));
            BtCpp::Tag("Repeat")
        }
        // errand's `until: failure` succeeds when the loop ends; BT.CPP's loop fails then.
        _ => BtCpp::Wrapped {
            outer: "ForceSuccess",
            inner: "KeepRunningUntilFailure",
        },
    }
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, times: Option<&Arg>) -> Status {
    let times = match times.map(|t| ex.resolve_count(id, t)).transpose() {
        Ok(t) => t,
        Err(e) => {
            ex.fail_with(id, format!("repeat: `times` {e}"));
            return Status::Failure;
        }
    };
    let c = child(ex, id);
    for _ in 0..SAME_TICK_RERUNS {
        match ex.tick_node(c) {
            Status::Running => return Status::Running,
            Status::Failure => {
                ex.reset_children(id);
                return if times.is_none() {
                    Status::Success
                } else {
                    Status::Failure
                };
            }
            Status::Success | Status::Skipped | Status::Idle => {
                ex.reset_children(id);
                let st = &mut ex.state[id as usize];
                st.cursor += 1;
                match times {
                    Some(n) if st.cursor >= n => return Status::Success,
                    Some(_) => {}
                    None => return Status::Running,
                }
            }
        }
    }
    Status::Running
}
