//! Trees that cannot end as written: what `check` warns about (a warning, not an error — the
//! tree is legal, and a technician may mean it). The analysis is over the node kinds only;
//! actions, conditions and scripts are taken to be able to succeed, fail and end.
//!
//! - `repeat: { until: failure }` around a child that can never fail repeats for ever.
//! - In a `sequence` or `fallback` (reactive or not), a child that can never end keeps the
//!   children after it from ever running.

use super::tree::{NodeId, NodeKind, Tree};

/// A warning about one node of a tree.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// The node it is about.
    pub node: NodeId,
    /// What is wrong.
    pub message: String,
    /// What to do about it.
    pub help: String,
}

/// Whether the node can ever return failure.
fn can_fail(t: &Tree, id: NodeId) -> bool {
    let n = t.node(id);
    let kid = |i: usize| n.children.get(i).copied();
    match &n.kind {
        NodeKind::ForceSuccess | NodeKind::Log { .. } | NodeKind::Wait { .. } => false,
        NodeKind::Repeat { times: None } => false,
        NodeKind::Invert => kid(0).is_some_and(|c| can_succeed(t, c)),
        NodeKind::Sequence | NodeKind::ReactiveSequence | NodeKind::SequenceWithMemory => {
            n.children.iter().any(|&c| can_fail(t, c))
        }
        NodeKind::Fallback | NodeKind::ReactiveFallback => {
            n.children.iter().all(|&c| can_fail(t, c))
        }
        NodeKind::Retry { .. }
        | NodeKind::Repeat { times: Some(_) }
        | NodeKind::Delay { .. }
        | NodeKind::Subtree { .. } => kid(0).is_none_or(|c| can_fail(t, c)),
        _ => true,
    }
}

/// Whether the node can ever return success.
fn can_succeed(t: &Tree, id: NodeId) -> bool {
    let n = t.node(id);
    let kid = |i: usize| n.children.get(i).copied();
    match &n.kind {
        NodeKind::ForceFailure | NodeKind::Fail { .. } => false,
        NodeKind::Invert => kid(0).is_some_and(|c| can_fail(t, c)),
        NodeKind::Sequence | NodeKind::ReactiveSequence | NodeKind::SequenceWithMemory => {
            n.children.iter().all(|&c| can_succeed(t, c))
        }
        NodeKind::Fallback | NodeKind::ReactiveFallback => {
            n.children.iter().any(|&c| can_succeed(t, c))
        }
        NodeKind::Repeat { times: None } => kid(0).is_none_or(|c| can_fail(t, c)),
        NodeKind::Retry { .. }
        | NodeKind::Repeat { times: Some(_) }
        | NodeKind::Delay { .. }
        | NodeKind::Subtree { .. } => kid(0).is_none_or(|c| can_succeed(t, c)),
        _ => true,
    }
}

/// Whether the node can ever stop running (return success or failure).
fn can_end(t: &Tree, id: NodeId) -> bool {
    let n = t.node(id);
    let kid = |i: usize| n.children.get(i).copied();
    match &n.kind {
        // A timeout always ends.
        NodeKind::Timeout { .. } => true,
        NodeKind::Repeat { times: None } => kid(0).is_none_or(|c| can_fail(t, c) && can_end(t, c)),
        NodeKind::Sequence
        | NodeKind::ReactiveSequence
        | NodeKind::SequenceWithMemory
        | NodeKind::Fallback
        | NodeKind::ReactiveFallback
        | NodeKind::ParallelAll { .. } => n.children.iter().all(|&c| can_end(t, c)),
        NodeKind::Parallel { .. } => n.children.iter().any(|&c| can_end(t, c)),
        _ => kid(0).is_none_or(|c| can_end(t, c)),
    }
}

/// The warnings for a tree, in depth-first order.
pub fn lint(t: &Tree) -> Vec<Warning> {
    let mut out = Vec::new();
    for id in 0..t.len() as NodeId {
        let n = t.node(id);
        match &n.kind {
            NodeKind::Repeat { times: None } => {
                if let Some(&c) = n.children.first()
                    && !can_fail(t, c)
                {
                    out.push(Warning {
                        node: id,
                        message: "this `repeat` has no way out: its child can never fail, so it repeats for ever".into(),
                        help: "give it `times: N`, put it under a `timeout`, or let its child fail (a `condition`)".into(),
                    });
                }
            }
            NodeKind::Sequence
            | NodeKind::ReactiveSequence
            | NodeKind::SequenceWithMemory
            | NodeKind::Fallback
            | NodeKind::ReactiveFallback => {
                let last = n.children.len().saturating_sub(1);
                if let Some((i, &c)) = n
                    .children
                    .iter()
                    .enumerate()
                    .take(last)
                    .find(|&(_, &c)| !can_end(t, c))
                {
                    let later = last - i;
                    out.push(Warning {
                        node: c,
                        message: format!(
                            "this child of `{}` never stops running, so the {} after it never run{}",
                            n.type_name,
                            if later == 1 { "child" } else { "children" },
                            if later == 1 { "s" } else { "" }
                        ),
                        help: "bound it (`times: N`, a `timeout`), or move it last".into(),
                    });
                }
            }
            _ => {}
        }
    }
    out
}
