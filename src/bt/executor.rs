//! The executor: ticks a [`Tree`] at a fixed period on a deterministic clock.
//!
//! Time is a counter, not the wall: every tick advances `now` by the tick period, and every node
//! that measures time (timeout, delay, wait, actions) reads that one value, so a run is the same
//! on every machine and a dry run can go thousands of times faster than real time. Running in
//! real time (`--realtime`) is the caller sleeping between ticks.
//!
//! Per-node run state lives in flat arrays indexed by node id; the tick is a `match` on the node
//! kind that calls the node's own file (`controls/`, `decorators/`, `leaves/`). Invariant: when a
//! node is not running, all of its descendants are idle — parents reset their children when they
//! finish, and halting is recursive.

use std::time::Duration;

use rhai::Dynamic;

use super::action::{Action, ActionContext, Registry, Said};
use super::blackboard::Blackboard;
use super::tree::{Arg, LogPiece, NodeId, NodeKind, Tree};
use super::{Status, controls, decorators, leaves};
use crate::diag::Loc;
use crate::script::ScriptEngine;
use crate::trace::{Event, Trace};

/// Per-node run state.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct NodeState {
    pub status: StatusCell,
    /// Current child (controls), attempts or runs made (retry, repeat).
    pub cursor: u32,
    /// Whether a control node has seen a child that was not skipped in this run.
    pub ran: bool,
    /// When this run of the node started.
    pub started: Duration,
    /// What a node keeps across its runs (`sequence_with_memory`'s child, `run_once`'s result):
    /// never reset when the node starts.
    pub memory: u32,
}

/// [`Status`] with a `Default` (idle), for the state arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct StatusCell(pub Status);

impl Default for StatusCell {
    fn default() -> Self {
        StatusCell(Status::Idle)
    }
}

/// Why a run failed: the node that failed with a reason (the deepest, latest one).
#[derive(Debug, Clone)]
pub struct Failure {
    /// The failing node's path.
    pub path: String,
    /// Why.
    pub reason: String,
    /// Where the node is written.
    pub loc: Option<Loc>,
}

/// Why a node failed, in the form that is cheapest to record.
#[derive(Debug, Clone)]
pub(super) enum Why {
    /// A reason written out.
    Text(String),
    /// A fixed reason.
    Static(&'static str),
    /// An action failed without saying why.
    ActionFailed,
    /// A condition was false.
    ConditionFalse,
}

#[derive(Debug, Clone)]
struct Recorded {
    node: NodeId,
    why: Why,
    /// A more precise place than the node (a script error inside its text).
    loc: Option<Loc>,
}

/// How a run ended.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The root's final status (Running when the run was stopped by its time limit).
    pub status: Status,
    /// Time at the end.
    pub time: Duration,
    /// Ticks made.
    pub ticks: u64,
    /// The failure that decided the result, when it failed.
    pub failure: Option<Failure>,
    /// When it failed, the failures that led there and were never recovered from, the first
    /// cause first and `failure` last (a retry's earlier attempts, a fallback's children);
    /// see [`Executor::causes`].
    pub causes: Vec<Failure>,
}

/// The most failures a chain of causes keeps: the first, and the latest after it.
pub const CAUSES_KEPT: usize = 16;

/// Ticks one tree against one world.
pub struct Executor<'t, W> {
    pub(super) tree: &'t Tree,
    pub(super) state: Vec<NodeState>,
    actions: Vec<Option<Box<dyn Action<W>>>>,
    /// Resolved arguments of running actions, by node.
    action_args: Vec<Vec<Dynamic>>,
    specs: Vec<Option<super::ActionSpec>>,
    pub(super) blackboard: Blackboard,
    pub(super) scripts: &'t ScriptEngine,
    world: W,
    pub(super) now: Duration,
    period: Duration,
    ticks: u64,
    trace: Option<Trace>,
    /// The latest failure, kept cheap (no formatting, no allocation for the common reasons)
    /// because fallbacks over failing leaves record one on every tick.
    failure: Option<Recorded>,
    /// Failures in this run of the root that no ancestor has recovered from yet (a node that
    /// succeeds forgets its descendants'), oldest first, at most [`CAUSES_KEPT`].
    causes: Vec<(u64, Recorded)>,
    /// Failures remembered so far: the number of the next one.
    cause_seq: u64,
    /// For each node, the number of the first failure remembered in its current run.
    cause_start: Vec<u64>,
    /// The last node of each node's subtree (nodes are in depth-first order).
    subtree_end: Vec<NodeId>,
    /// Leaves that open a fallback's alternative: checks, not causes, when they fail.
    checks: Vec<bool>,
    notes: Vec<(Duration, String)>,
    /// Why the run must stop now (Ctrl-C, a cancelled request), if it must.
    stop: Option<String>,
    /// A script error (a mistake in the mission, not an answer of it): every node fails at
    /// once and the run ends with it.
    fatal: Option<Recorded>,
    /// Each node's parent (the root's is itself): `node_time()` is its parent's.
    parent: Vec<NodeId>,
    /// Failures recorded so far, and how many of them `reason()` has been told of.
    failures_seen: (u64, u64),
}

impl<'t, W> Executor<'t, W> {
    /// An executor for `tree`, with actions made by `registry`, acting on `world`.
    ///
    /// Fails with the names of actions the tree uses that have no implementation here.
    pub fn new(
        tree: &'t Tree,
        registry: &Registry<W>,
        scripts: &'t ScriptEngine,
        world: W,
    ) -> Result<Self, Vec<String>> {
        let missing: Vec<String> = tree
            .actions_used()
            .into_iter()
            .filter(|a| !registry.runnable(a))
            .map(str::to_string)
            .collect();
        if !missing.is_empty() {
            return Err(missing);
        }
        let n = tree.nodes.len();
        let mut actions = Vec::with_capacity(n);
        let mut specs = Vec::with_capacity(n);
        for node in &tree.nodes {
            match &node.kind {
                NodeKind::Action { action, .. } => {
                    actions.push(registry.make(action));
                    specs.push(registry.spec(action).copied());
                }
                _ => {
                    actions.push(None);
                    specs.push(None);
                }
            }
        }
        // A fallback's alternative but its last that fails before it has done anything (its
        // first leaf: "is it buried?", "is it here already?") says the alternative does not
        // apply: a check, not a cause.
        let mut checks = vec![false; n];
        for node in &tree.nodes {
            if !matches!(node.kind, NodeKind::Fallback | NodeKind::ReactiveFallback) {
                continue;
            }
            let alternatives = node.children.len().saturating_sub(1);
            for &first in node.children.iter().take(alternatives) {
                let mut at = first as usize;
                while let Some(here) = tree.nodes.get(at) {
                    let next = match here.kind {
                        NodeKind::Sequence
                        | NodeKind::ReactiveSequence
                        | NodeKind::ForceFailure
                        | NodeKind::ForceSuccess => here.children.first(),
                        _ => None,
                    };
                    match next {
                        Some(&c) => at = c as usize,
                        None => {
                            if here.children.is_empty() {
                                checks[at] = true;
                            }
                            break;
                        }
                    }
                }
            }
        }
        let mut parent: Vec<NodeId> = (0..n as NodeId).collect();
        for (i, node) in tree.nodes.iter().enumerate() {
            for &c in &node.children {
                if let Some(p) = parent.get_mut(c as usize) {
                    *p = i as NodeId;
                }
            }
        }
        let mut subtree_end: Vec<NodeId> = (0..n as NodeId).collect();
        for i in (0..n).rev() {
            for &c in &tree.nodes[i].children {
                let end = subtree_end.get(c as usize).copied().unwrap_or(c);
                if end > subtree_end[i] {
                    subtree_end[i] = end;
                }
            }
        }
        Ok(Executor {
            tree,
            state: vec![NodeState::default(); n],
            actions,
            action_args: vec![Vec::new(); n],
            specs,
            blackboard: Blackboard::new(tree),
            scripts,
            world,
            now: Duration::ZERO,
            period: Duration::from_millis(50),
            ticks: 0,
            trace: None,
            failure: None,
            causes: Vec::new(),
            cause_seq: 0,
            cause_start: vec![0; n],
            subtree_end,
            checks,
            fatal: None,
            parent,
            failures_seen: (0, 0),
            notes: Vec::new(),
            stop: None,
        })
    }

    /// Sets the tick period (default 50 ms: 20 Hz).
    pub fn with_period(mut self, period: Duration) -> Self {
        self.period = period.max(Duration::from_micros(1));
        self
    }

    /// Starts the clock at `now` (a tree run after another on the same world keeps its time).
    pub fn with_clock(mut self, now: Duration) -> Self {
        self.now = now;
        self
    }

    /// Records every status change and event into `trace`.
    pub fn with_trace(mut self, trace: Trace) -> Self {
        self.trace = Some(trace);
        self
    }

    /// The time now.
    pub fn now(&self) -> Duration {
        self.now
    }

    /// The tick period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// The world.
    pub fn world(&self) -> &W {
        &self.world
    }

    /// The world, to change it between ticks (scenario events, tests).
    pub fn world_mut(&mut self) -> &mut W {
        &mut self.world
    }

    /// The blackboard.
    pub fn blackboard(&self) -> &Blackboard {
        &self.blackboard
    }

    /// The trace, if one is recorded.
    pub fn trace_mut(&mut self) -> Option<&mut Trace> {
        self.trace.as_mut()
    }

    /// Takes the trace out, to finish or inspect it.
    pub fn take_trace(&mut self) -> Option<Trace> {
        self.trace.take()
    }

    /// Gives the world back.
    pub fn into_world(self) -> W {
        self.world
    }

    /// The path of the deepest node running now (what the robot is doing), if any.
    pub fn running_path(&self) -> Option<&str> {
        // Nodes are in depth-first order: the last running one is the deepest on its branch.
        self.state
            .iter()
            .rposition(|s| s.status.0 == Status::Running)
            .map(|i| self.tree.nodes[i].path.as_str())
    }

    /// The status the node last returned (idle when reset).
    pub fn status(&self, id: NodeId) -> Status {
        self.state[id as usize].status.0
    }

    /// Ticks the root once, then advances the clock by one period.
    pub fn tick(&mut self) -> Status {
        let root = self.tree.root;
        if self.state[root as usize].status.0 != Status::Running {
            // A fresh run of the root: nothing has failed in it yet.
            self.failure = None;
            self.causes.clear();
            self.failures_seen.0 += 1;
        }
        self.ticks += 1;
        self.scripts.begin_tick();
        let status = self.tick_node(root);
        self.now += self.period;
        status
    }

    /// Ticks until the root finishes or `limit` of time has passed (the root is halted then).
    pub fn run(&mut self, limit: Duration) -> Outcome {
        self.run_with(limit, |_| {})
    }

    /// Like [`Executor::run`], calling `between` after every tick (progress display, pacing).
    pub fn run_with(&mut self, limit: Duration, mut between: impl FnMut(&mut Self)) -> Outcome {
        let start = self.now;
        loop {
            let status = self.tick();
            between(self);
            if let Some(r) = self.fatal.take() {
                // A script error: the mission is wrong, and no branch of it may treat that as
                // an answer (a condition that cannot be evaluated is not false).
                self.halt_tree();
                let failure = self.describe(&r);
                return self.ended(Status::Failure, failure);
            }
            if let Some(reason) = self.stop.take() {
                let tree = self.tree;
                let at = self
                    .state
                    .iter()
                    .rposition(|s| s.status.0 == Status::Running)
                    .map_or(tree.root, |i| i as NodeId);
                self.halt_tree();
                let node = tree.node(at);
                let failure = Failure {
                    path: node.path.clone(),
                    reason,
                    loc: node.loc.clone(),
                };
                return self.ended(Status::Failure, failure);
            }
            if status != Status::Running {
                let failure = if status == Status::Failure {
                    self.failure()
                } else {
                    None
                };
                let causes = failure
                    .as_ref()
                    .map_or_else(Vec::new, |f| self.causes_ending(f));
                self.reset_root();
                return Outcome {
                    status,
                    time: self.now,
                    ticks: self.ticks,
                    failure,
                    causes,
                };
            }
            if self.now - start >= limit {
                self.halt_tree();
                let failure = Failure {
                    path: self.tree.node(self.tree.root).path.clone(),
                    reason: format!(
                        "stopped after {:.1} s: the mission did not finish in time",
                        limit.as_secs_f64()
                    ),
                    loc: self.tree.node(self.tree.root).loc.clone(),
                };
                return self.ended(Status::Running, failure);
            }
        }
    }

    /// A run that ended early (a script error, a stop, the time limit) with `failure`.
    fn ended(&self, status: Status, failure: Failure) -> Outcome {
        Outcome {
            status,
            time: self.now,
            ticks: self.ticks,
            causes: self.causes_ending(&failure),
            failure: Some(failure),
        }
    }

    /// Asks [`Executor::run_with`] to halt the tree and end the run after this tick, failing
    /// with `reason` (Ctrl-C, a cancelled request).
    pub fn stop(&mut self, reason: impl Into<String>) {
        self.stop = Some(reason.into());
    }

    /// Halts everything that runs (Ctrl-C, a cancelled request): actions leave the world safe.
    pub fn halt_tree(&mut self) {
        let root = self.tree.root;
        self.halt(root);
    }

    fn reset_root(&mut self) {
        let root = self.tree.root;
        self.state[root as usize].status = StatusCell(Status::Idle);
    }

    /// The failure remembered from the current run, if any.
    pub fn failure(&self) -> Option<Failure> {
        self.failure.as_ref().map(|r| self.describe(r))
    }

    /// The failures of this run of the root that nothing has recovered from, the first cause
    /// first: a retry's failed attempts, a fallback's failed children, the failure that ended
    /// a sequence. A node that succeeds forgets its descendants' failures (they were
    /// recovered from); a `force_failure` is the mission's own choice, never a cause, and nor
    /// is the first leaf of a fallback's alternative (but the last) failing: it was a check.
    pub fn causes(&self) -> Vec<Failure> {
        self.causes.iter().map(|(_, r)| self.describe(r)).collect()
    }

    /// [`Executor::causes`] ending in `last`: `last` is appended unless it is the latest cause.
    fn causes_ending(&self, last: &Failure) -> Vec<Failure> {
        let mut c = self.causes();
        if c.last()
            .is_none_or(|f| f.path != last.path || f.reason != last.reason)
        {
            c.push(last.clone());
        }
        c
    }

    fn describe(&self, r: &Recorded) -> Failure {
        let node = self.tree.node(r.node);
        let reason = match &r.why {
            Why::Text(t) => t.clone(),
            Why::Static(t) => (*t).to_string(),
            Why::ActionFailed => format!("{} failed", node.type_name),
            Why::ConditionFalse => match &node.kind {
                NodeKind::Condition { source, .. } => format!("condition `{source}` is false"),
                _ => "condition is false".to_string(),
            },
        };
        Failure {
            path: node.path.clone(),
            reason,
            loc: r.loc.clone().or_else(|| node.loc.clone()),
        }
    }

    /// Keeps `r` among the causes: replacing the latest when it is the same node's (a leaf
    /// failing tick after tick under a reactive node), and past [`CAUSES_KEPT`] dropping the
    /// oldest but the first.
    fn remember_cause(&mut self, r: &Recorded) {
        let forced = matches!(self.tree.node(r.node).kind, NodeKind::ForceFailure);
        if forced || self.checks[r.node as usize] {
            return;
        }
        let seq = self.cause_seq;
        self.cause_seq += 1;
        if let Some(last) = self.causes.last_mut()
            && last.1.node == r.node
            && last.0 >= self.cause_start[r.node as usize]
        {
            // The same run of the same node failing again (a reactive parent re-ticks it).
            *last = (seq, r.clone());
            return;
        }
        if self.causes.len() >= CAUSES_KEPT {
            self.causes.remove(1);
        }
        self.causes.push((seq, r.clone()));
    }

    // ---- the tick ------------------------------------------------------------------------------

    /// Ticks one node: its guard when it starts, then its own semantics.
    pub(super) fn tick_node(&mut self, id: NodeId) -> Status {
        let tree = self.tree;
        let node = &tree.nodes[id as usize];
        let prev = self.state[id as usize].status.0;
        if self.fatal.is_some() {
            // A script error ends the run: nothing else runs in this tick.
            return Status::Failure;
        }
        if prev != Status::Running {
            if let Some((_, guard)) = &node.guard {
                self.script_context(id);
                let scope = self.blackboard.scope_mut(node.scope);
                match self.scripts.eval_condition(guard, scope) {
                    Ok(true) => {}
                    Ok(false) => return self.finish(id, prev, Status::Skipped),
                    Err(e) => {
                        let origin = node.loc.clone();
                        self.fail_script(id, "`when:` guard", &e, None);
                        if origin.is_some()
                            && let Some(f) = &mut self.fatal
                        {
                            f.loc = f.loc.take().or(origin);
                        }
                        return self.finish(id, prev, Status::Failure);
                    }
                }
            }
            let st = &mut self.state[id as usize];
            st.cursor = 0;
            st.ran = false;
            st.started = self.now;
            self.cause_start[id as usize] = self.cause_seq;
        }
        let status = match &node.kind {
            NodeKind::Sequence => controls::sequence::tick(self, id),
            NodeKind::Fallback => controls::fallback::tick(self, id),
            NodeKind::ReactiveSequence => controls::reactive_sequence::tick(self, id),
            NodeKind::ReactiveFallback => controls::reactive_fallback::tick(self, id),
            NodeKind::SequenceWithMemory => controls::sequence_with_memory::tick(self, id),
            NodeKind::IfThenElse => controls::if_then_else::tick(self, id),
            NodeKind::WhileDoElse => controls::while_do_else::tick(self, id),
            NodeKind::ParallelAll { failure } => controls::parallel_all::tick(self, id, *failure),
            NodeKind::Recovery { retries } => controls::recovery::tick(self, id, retries),
            NodeKind::RunOnce { then_skip } => decorators::run_once::tick(self, id, *then_skip),
            NodeKind::Parallel { success, failure } => {
                controls::parallel::tick(self, id, *success, *failure)
            }
            NodeKind::Retry { times } => decorators::retry::tick(self, id, times),
            NodeKind::Repeat { times } => decorators::repeat::tick(self, id, times.as_ref()),
            NodeKind::Timeout { after } => decorators::timeout::tick(self, id, after),
            NodeKind::Invert => decorators::invert::tick(self, id),
            NodeKind::ForceSuccess => decorators::force::tick(self, id, Status::Success),
            NodeKind::ForceFailure => decorators::force::tick(self, id, Status::Failure),
            NodeKind::Delay { by } => decorators::delay::tick(self, id, by),
            NodeKind::Condition { ast, origin, .. } => {
                leaves::condition::tick(self, id, ast, origin.as_ref())
            }
            NodeKind::Script { ast, origin, .. } => {
                leaves::script::tick(self, id, ast, origin.as_ref())
            }
            NodeKind::Wait { duration } => leaves::wait::tick(self, id, duration),
            NodeKind::Log { message, level } => leaves::log::tick(self, id, message, level),
            NodeKind::Fail { reason } => leaves::fail::tick(self, id, reason),
            NodeKind::Subtree {
                bindings,
                inner_scope,
                ..
            } => leaves::subtree::tick(self, id, bindings, *inner_scope),
            NodeKind::Action { .. } => self.tick_action(id, prev != Status::Running),
        };
        self.finish(id, prev, status)
    }

    fn finish(&mut self, id: NodeId, prev: Status, status: Status) -> Status {
        self.state[id as usize].status = StatusCell(status);
        if status == Status::Success && !self.causes.is_empty() {
            // Recovered from: whatever failed below this node in this run of it did not
            // decide the run (what failed in an earlier run of it, a retry's, still counts).
            let (end, since) = (self.subtree_end[id as usize], self.cause_start[id as usize]);
            self.causes
                .retain(|(seq, c)| *seq < since || c.node < id || c.node > end);
        }
        if status != prev && self.trace.is_some() {
            let reason = if status == Status::Failure
                && self.failure.as_ref().is_some_and(|f| f.node == id)
            {
                self.failure().map(|f| f.reason)
            } else {
                None
            };
            let event = Event::status(
                self.now,
                &self.tree.node(id).path,
                prev.as_str(),
                status.as_str(),
                reason,
            );
            if let Some(trace) = &mut self.trace {
                trace.record(event);
            }
        }
        status
    }

    /// Halts a running node and its running descendants; leaves it idle either way.
    pub(super) fn halt(&mut self, id: NodeId) {
        let idx = id as usize;
        let prev = self.state[idx].status.0;
        if prev == Status::Running {
            let tree = self.tree;
            for &c in &tree.nodes[idx].children {
                self.halt(c);
            }
            if self.actions[idx].is_some() {
                self.with_action(id, |a, cx| {
                    a.halt(cx);
                    Status::Idle
                });
            }
            if let Some(trace) = &mut self.trace {
                trace.record(Event::halted(self.now, &tree.nodes[idx].path));
            }
        }
        self.state[idx].status = StatusCell(Status::Idle);
    }

    /// Halts running children and sets every child idle: a node finishing or restarting a child.
    pub(super) fn reset_children(&mut self, id: NodeId) {
        let tree = self.tree;
        for &c in &tree.nodes[id as usize].children {
            self.halt(c);
        }
    }

    /// Halts every running child but `keep`.
    pub(super) fn halt_others(&mut self, id: NodeId, keep: NodeId) {
        let tree = self.tree;
        for &c in &tree.nodes[id as usize].children {
            if c != keep && self.state[c as usize].status.0 == Status::Running {
                self.halt(c);
            }
        }
    }

    /// Records the reason a node fails (the latest failure explains the result).
    pub(super) fn fail_with(&mut self, id: NodeId, reason: String) {
        self.fail_why(id, Why::Text(reason));
    }

    /// Records why a node fails, in its cheapest form.
    pub(super) fn fail_why(&mut self, id: NodeId, why: Why) {
        let r = Recorded {
            node: id,
            why,
            loc: None,
        };
        self.remember_cause(&r);
        self.failure = Some(r);
        self.failures_seen.0 += 1;
    }

    /// Records a script error: its place is mapped into the file when the script's origin is known.
    pub(super) fn fail_script(
        &mut self,
        id: NodeId,
        what: &str,
        e: &crate::script::ScriptError,
        origin: Option<&Loc>,
    ) {
        let mapped = match (origin, e.line, e.col) {
            (Some(o), Some(l), Some(c)) => Some(Loc {
                file: o.file.clone(),
                span: crate::diag::script_place(o.file.text(), o.span, l, c),
            }),
            _ => None,
        };
        let reason = match &mapped {
            Some(_) => format!("{what} error: {}", e.message),
            None => format!("{what} error: {e}"),
        };
        let r = Recorded {
            node: id,
            why: Why::Text(reason),
            loc: mapped,
        };
        self.remember_cause(&r);
        if !e.thrown && !e.halted {
            self.fatal = Some(r.clone());
        }
        self.failure = Some(r);
        self.failures_seen.0 += 1;
    }

    /// A mistake in the mission found while it runs (a variable left holding a value of another
    /// type): the node fails and the run ends with it, as for a script error.
    pub(super) fn fail_fatal(&mut self, id: NodeId, reason: String) {
        self.fail_why(id, Why::Text(reason));
        self.fatal = self.failure.clone();
    }

    /// Tells the script engine what `mission_time()`, `node_time()` and `reason()` give the
    /// evaluation node `id` is about to make.
    pub(super) fn script_context(&mut self, id: NodeId) {
        let parent = self.parent.get(id as usize).copied().unwrap_or(id);
        let started = self.state[parent as usize].started;
        self.scripts.set_clock(
            self.now.as_secs_f64(),
            self.now.saturating_sub(started).as_secs_f64(),
        );
        if self.failures_seen.1 != self.failures_seen.0 {
            self.failures_seen.1 = self.failures_seen.0;
            let reason = self.failure().map(|f| f.reason).unwrap_or_default();
            self.scripts.set_reason(&reason);
        }
    }

    /// Why the latest node that failed failed (empty when none has in this run).
    pub(super) fn latest_reason(&self) -> String {
        self.failure().map(|f| f.reason).unwrap_or_default()
    }

    /// Reads an argument in the node's scope.
    pub(super) fn resolve(&self, id: NodeId, arg: &Arg) -> Dynamic {
        match arg {
            Arg::Lit(d) => d.clone(),
            Arg::Ref(name) => self
                .blackboard
                .get(self.tree.node(id).scope, name)
                .cloned()
                .unwrap_or(Dynamic::UNIT),
        }
    }

    /// Reads a duration argument, in seconds.
    pub(super) fn resolve_seconds(&self, id: NodeId, arg: &Arg) -> Result<f64, String> {
        let v = self.resolve(id, arg);
        let s = v
            .as_float()
            .ok()
            .or_else(|| v.as_int().ok().map(|i| i as f64))
            .ok_or_else(|| format!("expected a duration, found {} ({v})", v.type_name()))?;
        if s.is_finite() && s >= 0.0 {
            Ok(s)
        } else {
            Err(format!("expected a duration of zero or more, found {s}"))
        }
    }

    /// Reads a count argument (a positive integer).
    pub(super) fn resolve_count(&self, id: NodeId, arg: &Arg) -> Result<u32, String> {
        let v = self.resolve(id, arg);
        match v.as_int() {
            Ok(i) if i >= 1 => Ok(i.min(u32::MAX as i64) as u32),
            _ => Err(format!("expected a positive integer, found {v}")),
        }
    }

    /// Fills a message's `{name}` pieces from the blackboard.
    pub(super) fn render(&self, id: NodeId, pieces: &[LogPiece]) -> String {
        let scope = self.tree.node(id).scope;
        let mut out = String::new();
        for p in pieces {
            match p {
                LogPiece::Text(t) => out.push_str(t),
                LogPiece::Reason => out.push_str(&self.latest_reason()),
                LogPiece::MissionTime => {
                    out.push_str(&format!("{:.1} s", self.now.as_secs_f64()));
                }
                LogPiece::Var(v) => match self.blackboard.get(scope, v) {
                    Some(d) if d.is_string() => {
                        out.push_str(&d.clone().into_string().unwrap_or_default())
                    }
                    Some(d) => out.push_str(&d.to_string()),
                    None => out.push('?'),
                },
            }
        }
        out
    }

    /// Records a trace event for a node (log lines, prints, action notes).
    pub(super) fn note(&mut self, id: NodeId, kind: &'static str, text: String) {
        if kind == "log" || kind == "print" {
            self.notes.push((self.now, text.clone()));
        }
        if let Some(trace) = &mut self.trace {
            trace.record(Event::note(self.now, &self.tree.node(id).path, kind, text));
        }
    }

    /// Log lines and prints since the last call, with their times, for the terminal.
    pub fn take_notes(&mut self) -> Vec<(Duration, String)> {
        std::mem::take(&mut self.notes)
    }

    /// Moves what scripts printed into the trace.
    pub(super) fn drain_prints(&mut self, id: NodeId) {
        for line in self.scripts.take_printed() {
            self.note(id, "print", line);
        }
    }

    fn tick_action(&mut self, id: NodeId, starting: bool) -> Status {
        if starting {
            let NodeKind::Action { args, .. } = &self.tree.node(id).kind else {
                unreachable!("tick_action on a non-action node")
            };
            // Reuse the node's buffer: starting an action allocates nothing after its first run.
            let mut buf = std::mem::take(&mut self.action_args[id as usize]);
            buf.clear();
            buf.extend(args.iter().map(|a| self.resolve(id, &a.value)));
            self.action_args[id as usize] = buf;
            self.with_action(id, |a, cx| a.start(cx))
        } else {
            self.with_action(id, |a, cx| a.running(cx))
        }
    }

    fn with_action(
        &mut self,
        id: NodeId,
        f: impl FnOnce(&mut dyn Action<W>, &mut ActionContext<'_, W>) -> Status,
    ) -> Status {
        let idx = id as usize;
        let Some(mut action) = self.actions[idx].take() else {
            return Status::Failure;
        };
        let Some(spec) = self.specs[idx] else {
            return Status::Failure;
        };
        let scope_i = self.tree.node(id).scope;
        let mut reason = None;
        let mut events = Vec::new();
        let status = {
            let mut cx = ActionContext {
                world: &mut self.world,
                now: self.now,
                started: self.state[idx].started,
                tracing: self.trace.is_some(),
                spec: &spec,
                args: &self.action_args[idx],
                scope: self.blackboard.scope_mut(scope_i),
                reason: &mut reason,
                events: &mut events,
            };
            f(action.as_mut(), &mut cx)
        };
        self.actions[idx] = Some(action);
        for e in events {
            match e {
                Said::Note(text) => self.note(id, "action", text),
                Said::Data(kind, data) => {
                    if let Some(trace) = &mut self.trace {
                        let mut event = Event::data(self.now, kind, data);
                        event.path.clone_from(&self.tree.node(id).path);
                        trace.record(event);
                    }
                }
            }
        }
        if status == Status::Failure {
            self.fail_why(id, reason.map_or(Why::ActionFailed, Why::Text));
        }
        status
    }
}
