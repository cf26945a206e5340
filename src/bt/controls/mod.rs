//! Control nodes: several children, ticked in an order.

pub(super) mod fallback;
pub(super) mod parallel;
pub(super) mod reactive_fallback;
pub(super) mod reactive_sequence;
pub(super) mod sequence;
