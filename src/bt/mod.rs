//! The behavior-tree runtime: the tree a mission becomes, its blackboard, and the executor that
//! ticks it.
//!
//! Architecture invariant: `bt` knows nothing of robots, maps or images. Robot behaviour reaches it
//! only through [`Action`]s registered by name, generic over the world `W` they act on.
//!
//! The node taxonomy is the file tree: `controls/` (sequence, fallback, parallel and their reactive
//! forms), `decorators/` (retry, repeat, timeout, invert, force_*, delay), `leaves/` (condition,
//! script, wait, log, fail, subtree, action). Each file starts with its node's semantics.
#![allow(
    clippy::indexing_slicing,
    reason = "node ids and scope ids index the tree's own arenas: `mission::build` issues each one as it pushes the node or scope, and the executor sizes its state to the arena when it is made"
)]

mod action;
mod blackboard;
mod controls;
mod decorators;
pub mod duration;
mod executor;
pub mod export;
mod leaves;
pub mod lint;
pub mod reference;
mod tree;
pub mod vocabulary;

pub use action::{Action, ActionContext, ActionSpec, Factory, OutputSpec, Registry};
pub use blackboard::Blackboard;
pub use executor::{Executor, Failure, Outcome};
pub use tree::{
    ActionArg, Arg, Extensions, LogPiece, Node, NodeId, NodeKind, ParamDecl, ScopeDecl, Tree, Var,
    seconds,
};
pub use vocabulary::{ArgSpec, ArgType, Category, Children, DomainType, Held, NodeType, ValueType};

/// What a node answers when ticked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// Not started, or reset by its parent after finishing.
    Idle,
    /// Started and not finished: tick it again.
    Running,
    /// Finished and did what it is for.
    Success,
    /// Finished and did not.
    Failure,
    /// Its `when:` guard was false: it did not run. Sequences and fallbacks pass over it.
    Skipped,
}

impl Status {
    /// Lower-case name, as in traces and `--json`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Status::Idle => "idle",
            Status::Running => "running",
            Status::Success => "success",
            Status::Failure => "failure",
            Status::Skipped => "skipped",
        }
    }

    /// Success, failure or skipped.
    pub const fn is_done(self) -> bool {
        matches!(self, Status::Success | Status::Failure | Status::Skipped)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
