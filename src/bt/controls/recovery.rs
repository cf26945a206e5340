//! `recovery`: two children, the work and what recovers from its failure (Nav2's
//! `RecoveryNode`).
//!
//! - The first child runs; it succeeds: succeeds.
//! - It fails with recoveries left (`retries`, default 1): the second child runs; when that
//!   succeeds the first runs again (a recovery spent), when it fails the node fails.
//! - It fails with none left: fails (the first child's reason stands).
//! - Running: Running. Halted: the running child is halted; the count starts over.

use super::super::executor::Executor;
use super::super::{Arg, NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::vocabulary::{ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType};

/// `recovery` in the node table.
pub const NODE: NodeType = NodeType {
    name: "recovery",
    category: Category::Control,
    args: &[ArgSpec::optional(
        "retries",
        ArgType::Count,
        "1",
        "how many times the recovery may run before the node gives up",
    )],
    shorthand: None,
    children: Children::Many,
    doc: "Two children: runs the first; when it fails runs the second (the recovery) and, if that succeeds, the first again, up to `retries` times; fails when the recovery fails or none are left.",
    build,
    btcpp,
    btcpp_model: Some(
        "    <Control ID=\"Recovery\">\n      <input_port name=\"retries\" type=\"unsigned\" default=\"1\">how many times the recovery may run</input_port>\n    </Control>\n",
    ),
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let n = a.children();
    if n != 2 {
        a.problem(
            None,
            "mission::children",
            format!("`recovery` takes two children (the work, then what recovers it), not {n}"),
            "this node",
            "give what to do first, then what to do when it fails before trying again".into(),
        );
        return None;
    }
    Some(NodeKind::Recovery {
        retries: a.arg("retries")?,
    })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::Recovery { retries } = kind {
        attrs.push(("retries".into(), crate::bt::export::port(retries)));
    }
    BtCpp::Tag("Recovery")
}

/// The node's cursor: recoveries spent ×2, +1 while the recovery runs.
pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId, retries: &Arg) -> Status {
    let retries = match ex.resolve_count(id, retries) {
        Ok(t) => t,
        Err(e) => {
            ex.fail_with(id, format!("recovery: `retries` {e}"));
            return Status::Failure;
        }
    };
    let tree = ex.tree;
    let (work, recover) = {
        let c = &tree.nodes[id as usize].children;
        (c[0], c[1])
    };
    for _ in 0..super::super::decorators::SAME_TICK_RERUNS {
        let cursor = ex.state[id as usize].cursor;
        let (spent, recovering) = (cursor / 2, cursor % 2 == 1);
        if recovering {
            match ex.tick_node(recover) {
                Status::Running => return Status::Running,
                Status::Failure => {
                    ex.reset_children(id);
                    return Status::Failure;
                }
                _ => {
                    ex.halt(recover);
                    ex.state[id as usize].cursor = (spent + 1) * 2;
                }
            }
        } else {
            match ex.tick_node(work) {
                Status::Failure if spent < retries => {
                    ex.halt(work);
                    ex.state[id as usize].cursor = spent * 2 + 1;
                }
                Status::Running => return Status::Running,
                done => {
                    ex.reset_children(id);
                    return done;
                }
            }
        }
    }
    Status::Running
}
