//! `reactive_sequence`: every tick, ticks its children from the first.
//!
//! Earlier children (typically conditions) are re-checked while a later one runs.
//! - A child returns Running: every other running child is halted; returns Running.
//! - A child fails: all children are reset (a running later child is halted); fails.
//! - A child succeeds or is skipped: the next child is ticked.
//! - All children done: resets them and succeeds (skipped if every child was skipped).

use super::super::executor::Executor;
use super::super::{NodeId, Status};

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    super::reactive(ex, id, Status::Failure)
}
