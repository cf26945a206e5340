//! Decorators: one child, whose result they change or whose run they bound.

pub(super) mod delay;
pub(super) mod force;
pub(super) mod invert;
pub(super) mod repeat;
pub(super) mod retry;
pub(super) mod run_once;
pub(super) mod timeout;

use super::NodeId;
use super::executor::Executor;

/// The one child of a decorator.
fn child<W>(ex: &Executor<'_, W>, id: NodeId) -> NodeId {
    ex.tree.nodes[id as usize].children[0]
}

/// How many times a decorator re-runs a child that finished at once, within one tick, before it
/// lets the tick end (returning Running). Keeps `repeat`/`retry` over instant children from
/// holding the executor for long, whatever count was written.
pub(super) const SAME_TICK_RERUNS: u32 = 1000;
