//! Leaves: nodes without children that act on the blackboard, the clock, or another mission.
//! Actions (robot behaviour) are ticked by the executor itself, through the registry.

pub(super) mod condition;
pub(super) mod fail;
pub(super) mod log;
pub(super) mod script;
pub(super) mod subtree;
pub(super) mod wait;
