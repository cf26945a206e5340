//! `reactive_fallback`: every tick, ticks its children from the first until one succeeds.
//!
//! Earlier children are re-tried while a later one runs.
//! - A child returns Running: every other running child is halted; returns Running.
//! - A child succeeds: all children are reset (a running later child is halted); succeeds.
//! - A child fails or is skipped: the next child is ticked.
//! - All children done without a success: resets them and fails (skipped if all were skipped).

use super::super::executor::Executor;
use super::super::{NodeId, Status};

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    super::reactive(ex, id, Status::Success)
}
