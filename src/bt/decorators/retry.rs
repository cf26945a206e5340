//! `retry`: runs its child again after a failure, up to `times` attempts in all.
//!
//! - The child succeeds: succeeds. The child is skipped: skipped.
//! - The child fails with attempts left: the child is reset and ticked again at once (up to
//!   a thousand re-runs in one tick, then Running until the next).
//! - The child fails on the last attempt: fails (the child's reason stands).
//! - The child returns Running: Running. Halted: the child is halted, the count starts over.
//! - `times` not a positive integer at run time (a `$reference`): fails with the reason.

use super::super::executor::Executor;
use super::super::{Arg, NodeId, Status};
use super::{SAME_TICK_RERUNS, child};
use crate::bt::NodeKind;
use crate::bt::export::port;
use crate::bt::vocabulary::{ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType};

/// `retry` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
    name: "retry",
    category: Category::Decorator,
    args: &[ArgSpec::required(
        "times",
        ArgType::Count,
        "attempts in all, the first included",
    )],
    shorthand: None,
    children: Children::One,
    doc: "Runs the child again after a failure, up to `times` attempts; succeeds on the first success.",
    build,
    btcpp,
    btcpp_model: None,
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    Some(NodeKind::Retry {
        times: a.arg("times")?,
    })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::Retry { times } = kind {
        attrs.push(("num_attempts".into(), port(times)));
    }
    BtCpp::Tag("RetryUntilSuccessful")
}

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, times: &Arg) -> Status {
    let times = match ex.resolve_count(id, times) {
        Ok(t) => t,
        Err(e) => {
            ex.fail_with(id, format!("retry: `times` {e}"));
            return Status::Failure;
        }
    };
    let c = child(ex, id);
    for _ in 0..SAME_TICK_RERUNS {
        match ex.tick_node(c) {
            Status::Failure => {
                ex.reset_children(id);
                let st = &mut ex.state[id as usize];
                st.cursor += 1;
                if st.cursor >= times {
                    return Status::Failure;
                }
            }
            Status::Running => return Status::Running,
            done => {
                ex.reset_children(id);
                return done;
            }
        }
    }
    Status::Running
}
