//! `fallback`: ticks its children in order until one succeeds.
//!
//! - A child returns Running: the fallback returns Running; next tick resumes at that child.
//! - A child succeeds: the fallback resets all children and succeeds.
//! - A child fails or is skipped: the next child is ticked in the same tick.
//! - All children done without a success: the fallback resets them and fails (skipped if every
//!   child was skipped).
//! - Halted: the running child is halted; the fallback starts over next time.

use super::super::executor::Executor;
use super::super::{NodeId, Status};

pub(in crate::bt) fn tick<W>(ex: &mut Executor<'_, W>, id: NodeId) -> Status {
    super::in_order(ex, id, Status::Success)
}
