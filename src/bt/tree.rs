//! The tree a mission becomes: nodes in an arena, in depth-first order, each with its place in
//! the mission file. Built by `mission`, ticked by the [`super::Executor`], printed by
//! [`super::export`].
//!
//! Invariants: `nodes[root]` is the root; a node's children come after it; every `Arg::Ref` names
//! a variable declared in the node's scope; every compiled script was compiled against the names of
//! its node's scope.

use std::time::Duration;

use rhai::{AST, Dynamic};

use super::vocabulary::ValueType;
use crate::diag::Loc;

/// Index of a node in [`Tree::nodes`].
pub type NodeId = u32;

/// An argument value: fixed in the file, or read from the blackboard when the node starts.
#[derive(Debug, Clone)]
pub enum Arg {
    /// A literal, already converted to its runtime form.
    Lit(Dynamic),
    /// `$name`: the blackboard variable `name` of the node's scope.
    Ref(String),
}

impl Arg {
    /// The argument as the technician wrote it.
    pub fn display(&self) -> String {
        match self {
            Arg::Lit(d) if d.is_string() => d.clone().into_string().unwrap_or_default(),
            Arg::Lit(d) if d.is_unit() => "~".into(),
            Arg::Lit(d) => d.to_string(),
            Arg::Ref(name) => format!("${name}"),
        }
    }
}

/// One argument of an action node.
#[derive(Debug, Clone)]
pub struct ActionArg {
    /// The declared name.
    pub name: &'static str,
    /// The value (the declared default, or unit, when not given).
    pub value: Arg,
    /// Whether the mission gave it.
    pub given: bool,
}

/// A piece of a `log` / `fail` message.
#[derive(Debug, Clone, PartialEq)]
pub enum LogPiece {
    /// Text as written.
    Text(String),
    /// `{name}`: the value of a blackboard variable.
    Var(String),
    /// `{reason}` (when no variable has that name): why the latest node that failed failed.
    Reason,
    /// `{mission_time}` (when no variable has that name): mission time, e.g. `83.5 s`.
    MissionTime,
}

/// What a node is, with what it needs to run.
#[derive(Debug, Clone)]
pub enum NodeKind {
    /// See `controls/sequence.rs`.
    Sequence,
    /// See `controls/fallback.rs`.
    Fallback,
    /// See `controls/reactive_sequence.rs`.
    ReactiveSequence,
    /// See `controls/reactive_fallback.rs`.
    ReactiveFallback,
    /// See `controls/sequence_with_memory.rs`.
    SequenceWithMemory,
    /// See `controls/if_then_else.rs`.
    IfThenElse,
    /// See `controls/while_do_else.rs`.
    WhileDoElse,
    /// See `controls/parallel_all.rs`.
    ParallelAll {
        /// Failures (once all have finished) that fail it.
        failure: usize,
    },
    /// See `controls/recovery.rs`.
    Recovery {
        /// Recoveries allowed.
        retries: Arg,
    },
    /// See `decorators/run_once.rs`.
    RunOnce {
        /// Skipped after the first run (else the first result again).
        then_skip: bool,
    },
    /// See `controls/parallel.rs`.
    Parallel {
        /// Successes needed (`None`: all children).
        success: Option<usize>,
        /// Failures that fail it.
        failure: usize,
    },
    /// See `decorators/retry.rs`.
    Retry {
        /// Attempts in all.
        times: Arg,
    },
    /// See `decorators/repeat.rs`.
    Repeat {
        /// Successful runs to make; `None` means until the child fails.
        times: Option<Arg>,
    },
    /// See `decorators/timeout.rs`.
    Timeout {
        /// How long the child may run (seconds).
        after: Arg,
    },
    /// See `decorators/invert.rs`.
    Invert,
    /// See `decorators/force.rs`.
    ForceSuccess,
    /// See `decorators/force.rs`.
    ForceFailure,
    /// See `decorators/delay.rs`.
    Delay {
        /// How long to wait (seconds).
        by: Arg,
    },
    /// See `leaves/condition.rs`.
    Condition {
        /// The expression as written.
        source: String,
        /// Compiled against the node's scope.
        ast: Box<AST>,
        /// Where the expression is written, for runtime errors (YAML scalars only).
        origin: Option<Loc>,
    },
    /// See `leaves/script.rs`.
    Script {
        /// The statements as written.
        source: String,
        /// Compiled against the node's scope.
        ast: Box<AST>,
        /// Where the statements are written, for runtime errors (YAML scalars only).
        origin: Option<Loc>,
    },
    /// See `leaves/wait.rs`.
    Wait {
        /// How long (seconds).
        duration: Arg,
    },
    /// See `leaves/log.rs`.
    Log {
        /// The message.
        message: Vec<LogPiece>,
        /// `info`, `warn` or `error`.
        level: String,
    },
    /// See `leaves/fail.rs`.
    Fail {
        /// The reason.
        reason: Vec<LogPiece>,
    },
    /// See `leaves/subtree.rs`. Its one child is the included mission's root.
    Subtree {
        /// The included file, as written.
        file: String,
        /// The included mission's name.
        mission: String,
        /// Values for the included mission's parameters, evaluated in this node's scope.
        bindings: Vec<(String, Arg)>,
        /// The scope the included tree runs in.
        inner_scope: usize,
    },
    /// See `leaves/action.rs`.
    Action {
        /// The registered action.
        action: String,
        /// Arguments in the order of the action's declaration.
        args: Vec<ActionArg>,
    },
}

/// One node.
#[derive(Debug, Clone)]
pub struct Node {
    /// What it is.
    pub kind: NodeKind,
    /// Its type name as written (`sequence`, `navigate`, ...).
    pub type_name: String,
    /// The technician's name for it (`name:`), if any.
    pub name: Option<String>,
    /// Its path from the root, e.g. `sequence/retry[1]/sequence/identify[0]`.
    pub path: String,
    /// Its children, in order.
    pub children: Vec<NodeId>,
    /// Its `when:` guard: source and compiled form.
    pub guard: Option<(String, Box<AST>)>,
    /// Where it is written.
    pub loc: Option<Loc>,
    /// Its blackboard scope (index into [`Tree::scopes`]).
    pub scope: usize,
    /// The arguments as written, for printing the tree.
    pub shown_args: Vec<(String, String)>,
}

/// A blackboard variable.
#[derive(Debug, Clone)]
pub struct Var {
    /// Its name.
    pub name: String,
    /// Its type; writes of another type are errors.
    pub ty: ValueType,
    /// Its value when the scope starts.
    pub initial: Dynamic,
    /// Parameters are read-only for scripts.
    pub constant: bool,
    /// Where its initial value is written, if it is.
    pub loc: Option<Loc>,
}

/// A mission parameter.
#[derive(Debug, Clone)]
pub struct ParamDecl {
    /// Its name.
    pub name: String,
    /// Its type.
    pub ty: ValueType,
    /// Its default, if it has one.
    pub default: Option<Dynamic>,
    /// What it is for.
    pub doc: Option<String>,
}

/// A blackboard scope: the root mission's, or a subtree's.
#[derive(Debug, Clone)]
pub struct ScopeDecl {
    /// The mission this scope belongs to.
    pub mission: String,
    /// Its variables: parameters first, then declared variables and action outputs.
    pub vars: Vec<Var>,
}

/// What a layer above `bt` attaches to a tree (the robot layer's `on_halt:` policy): one value
/// of each type, carried with the tree and never read by `bt`.
#[derive(Clone, Default)]
pub struct Extensions(Vec<std::sync::Arc<dyn std::any::Any + Send + Sync>>);

impl Extensions {
    /// Attaches `value`, replacing one of the same type.
    pub fn insert<T: std::any::Any + Send + Sync>(&mut self, value: T) {
        self.0.retain(|v| !v.is::<T>());
        self.0.push(std::sync::Arc::new(value));
    }

    /// The value of type `T`, if one is attached.
    pub fn get<T: std::any::Any>(&self) -> Option<&T> {
        self.0.iter().find_map(|v| v.downcast_ref::<T>())
    }
}

impl std::fmt::Debug for Extensions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Extensions({})", self.0.len())
    }
}

/// A loaded, checked mission.
#[derive(Debug, Clone)]
pub struct Tree {
    /// The mission's name (`mission:`).
    pub name: String,
    /// The file it came from.
    pub file: String,
    /// The root mission's parameters.
    pub params: Vec<ParamDecl>,
    /// The root scope's values a run reports at its end (`report:`), in the mission's order.
    pub report: Vec<String>,
    /// All nodes, depth first.
    pub nodes: Vec<Node>,
    /// The root node.
    pub root: NodeId,
    /// Scope 0 is the root mission's.
    pub scopes: Vec<ScopeDecl>,
    /// Every location name the mission may use, with where it is written: literal arguments,
    /// and the defaults of parameters passed where a location is expected.
    pub locations_used: Vec<(String, Loc)>,
    /// Every instrument id the mission names (literal arguments, parameter defaults), with
    /// where: checked against the ward's template library.
    pub items_used: Vec<(String, Loc)>,
    /// Every pose literal given where a place is expected, with where it is written.
    pub poses_used: Vec<([f64; 3], Loc)>,
    /// The clean-up tree a run that ends halted may run (the layer above says when: the
    /// robot layer's `on_halt: { carry_to }` carries a held instrument away with it).
    pub recovery: Option<Box<Tree>>,
    /// What the layers above attach (the `on_halt:` policy).
    pub extensions: Extensions,
}

impl Tree {
    /// The node with this id.
    pub fn node(&self, id: NodeId) -> &Node {
        &self.nodes[id as usize]
    }

    /// How many nodes of each kind there are, for summaries.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True for a tree with no nodes (never produced by the loader).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node with the given path, if any.
    pub fn find(&self, path: &str) -> Option<NodeId> {
        self.nodes
            .iter()
            .position(|n| n.path == path)
            .map(|i| i as NodeId)
    }

    /// The actions the tree uses, each once, in order of first use.
    pub fn actions_used(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for n in &self.nodes {
            if let NodeKind::Action { action, .. } = &n.kind
                && !out.contains(&action.as_str())
            {
                out.push(action);
            }
        }
        out
    }
}

/// Seconds as a [`Duration`], clamped to what a mission can mean (no negatives, no NaN).
pub fn seconds(s: f64) -> Duration {
    if s.is_finite() && s > 0.0 {
        Duration::from_secs_f64(s.min(1.0e9))
    } else {
        Duration::ZERO
    }
}
