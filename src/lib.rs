//! errand: a declarative mission-scripting engine for an autonomous hospital robot.
//!
//! A technician writes a mission (YAML or Rhai) out of behavior-tree nodes and robot actions;
//! [`mission::load`] checks it against the node vocabulary and the action registry and builds a
//! [`bt::Tree`]; [`bt::Executor`] ticks it on a deterministic clock and records a [`trace`].
//! `ARCHITECTURE.md` is the code map.

// No panics on any input: unwrap, expect, panic and unchecked indexing are refused outside
// tests; each exception carries an `allow` with the reason it cannot fail.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]

pub mod actions;
pub mod bt;
pub mod diag;
pub mod edit;
pub mod font;
pub mod geom;
pub mod grip;
pub mod line;
pub mod link;
pub mod mission;
pub mod nav;
pub mod plan;
pub mod render;
pub mod rng;
pub mod robot;
pub mod script;
pub mod servo;
pub mod session;
pub mod sim;
pub mod study;
pub mod trace;
pub mod vda;
pub mod view;
pub mod vision;
pub mod world;
pub mod yaml;
