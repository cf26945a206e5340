//! Actions: leaves that act on the world, registered by name with a declared signature.
//!
//! The registry is the one place action names meet code. Each action declares its arguments
//! (names, types, defaults) and the blackboard variables it writes; `check` validates missions
//! against these declarations, and `tree --format btcpp` turns them into a `<TreeNodesModel>`.
//! An action may be declared without an implementation (a signature only): missions using it pass
//! `check` but cannot run in that build.

use std::time::Duration;

use rhai::{Dynamic, Scope};

use super::Status;
use super::vocabulary::{ArgSpec, ValueType};

/// A blackboard variable an action writes.
#[derive(Debug, Clone, Copy)]
pub struct OutputSpec {
    /// Its name.
    pub name: &'static str,
    /// Its type.
    pub ty: ValueType,
    /// What it holds.
    pub doc: &'static str,
}

/// An action's declaration.
#[derive(Debug, Clone, Copy)]
pub struct ActionSpec {
    /// Its key in the mission file.
    pub name: &'static str,
    /// What it does, what it succeeds and fails on.
    pub doc: &'static str,
    /// Its arguments.
    pub args: &'static [ArgSpec],
    /// The blackboard variables it writes.
    pub outputs: &'static [OutputSpec],
    /// The argument a plain scalar stands for (`navigate: or_3`).
    pub shorthand: Option<&'static str>,
}

/// What an action sees while it runs.
pub struct ActionContext<'x, W> {
    /// The world it acts on (the robot, for robot actions).
    pub world: &'x mut W,
    /// The time now: simulated or wall, as the executor runs.
    pub now: Duration,
    /// When this run of the node started.
    pub started: Duration,
    /// Whether a trace is recorded (worth spending time on what only a trace shows).
    pub tracing: bool,
    pub(super) spec: &'x ActionSpec,
    pub(super) args: &'x [Dynamic],
    pub(super) scope: &'x mut Scope<'static>,
    pub(super) reason: &'x mut Option<String>,
    pub(super) events: &'x mut Vec<Said>,
}

/// What an action said while it ran, for the trace.
pub(super) enum Said {
    /// A line of text (an `action` event).
    Note(String),
    /// A measurement or result (an event of its own kind, with the node's path).
    Data(&'static str, serde_json::Value),
}

impl<W> ActionContext<'_, W> {
    /// The argument `name`, resolved (unit when optional and not given).
    pub fn arg(&self, name: &str) -> Dynamic {
        self.spec
            .args
            .iter()
            .position(|a| a.name == name)
            .and_then(|i| self.args.get(i))
            .cloned()
            .unwrap_or(Dynamic::UNIT)
    }

    /// The argument `name` as a number (integers widen), if it is one.
    pub fn float(&self, name: &str) -> Option<f64> {
        let v = self.arg(name);
        v.as_float()
            .ok()
            .or_else(|| v.as_int().ok().map(|i| i as f64))
    }

    /// A number the action needs: an argument with a declared default (the mission builder
    /// fills it) or a required one. A missing or mistyped value is an error naming it, never
    /// a default of the action's own.
    pub fn number(&self, name: &str) -> Result<f64, String> {
        let v = self.arg(name);
        self.float(name).ok_or_else(|| {
            format!(
                "{}'s `{name}` is {} ({v}), not a number",
                self.spec.name,
                v.type_name()
            )
        })
    }

    /// A positive count the action needs, as [`ActionContext::number`] reads a number.
    pub fn count(&self, name: &str) -> Result<u32, String> {
        let v = self.arg(name);
        match v.as_int() {
            Ok(i) if i >= 1 => Ok(i.min(i64::from(u32::MAX)) as u32),
            _ => Err(format!(
                "{}'s `{name}` is {} ({v}), not a positive count",
                self.spec.name,
                v.type_name()
            )),
        }
    }

    /// A yes/no the action needs, as [`ActionContext::number`] reads a number.
    pub fn flag(&self, name: &str) -> Result<bool, String> {
        let v = self.arg(name);
        v.as_bool().map_err(|_| {
            format!(
                "{}'s `{name}` is {} ({v}), not true or false",
                self.spec.name,
                v.type_name()
            )
        })
    }

    /// The argument `name` as an integer, if it is one.
    pub fn int(&self, name: &str) -> Option<i64> {
        self.arg(name).as_int().ok()
    }

    /// The argument `name` as text, if it is text.
    pub fn text(&self, name: &str) -> Option<String> {
        self.arg(name).into_string().ok()
    }

    /// The argument `name` as a duration, if it is one.
    pub fn duration(&self, name: &str) -> Option<Duration> {
        self.float(name).map(super::tree::seconds)
    }

    /// Reads a blackboard variable.
    pub fn get(&self, name: &str) -> Option<Dynamic> {
        self.scope.get(name).cloned()
    }

    /// Writes one of the action's declared outputs.
    pub fn set(&mut self, name: &str, value: Dynamic) -> Result<(), String> {
        let out = self
            .spec
            .outputs
            .iter()
            .find(|o| o.name == name)
            .ok_or_else(|| format!("{} does not declare the output `{name}`", self.spec.name))?;
        if !out.ty.holds(&value) {
            return Err(format!(
                "{} wrote a {} to `{name}`, declared {}",
                self.spec.name,
                value.type_name(),
                out.ty.name()
            ));
        }
        self.scope.set_or_push(name, value);
        Ok(())
    }

    /// Records why the action fails, and returns [`Status::Failure`].
    pub fn fail(&mut self, reason: impl Into<String>) -> Status {
        *self.reason = Some(reason.into());
        Status::Failure
    }

    /// Writes a line into the trace (what the action is doing, measured values, ...).
    pub fn note(&mut self, text: impl Into<String>) {
        self.events.push(Said::Note(text.into()));
    }

    /// Writes a result into the trace as an event of its own `kind` (what `identify` saw), for
    /// the live view, replays and exports to read.
    pub fn record(&mut self, kind: &'static str, data: serde_json::Value) {
        self.events.push(Said::Data(kind, data));
    }
}

/// A running action. The executor calls `start` when the node starts, `running` on later ticks
/// while it returns [`Status::Running`], and `halt` when a parent interrupts it.
pub trait Action<W> {
    /// Starts the action: Running, Success or Failure.
    fn start(&mut self, cx: &mut ActionContext<'_, W>) -> Status;

    /// Goes on with it: Running, Success or Failure.
    fn running(&mut self, cx: &mut ActionContext<'_, W>) -> Status {
        let _ = cx;
        Status::Running
    }

    /// Stops it and leaves the world safe (wheels stopped, magnet released).
    fn halt(&mut self, cx: &mut ActionContext<'_, W>) {
        let _ = cx;
    }
}

/// Makes a fresh action object for one node of a tree.
pub type Factory<W> = Box<dyn Fn() -> Box<dyn Action<W>>>;

/// Actions by name.
pub struct Registry<W> {
    entries: Vec<(ActionSpec, Option<Factory<W>>)>,
}

impl<W> Default for Registry<W> {
    fn default() -> Self {
        Registry {
            entries: Vec::new(),
        }
    }
}

impl<W> Registry<W> {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    /// Declares an action with its implementation; replaces an earlier entry of the same name.
    pub fn register(&mut self, spec: ActionSpec, factory: Factory<W>) -> &mut Self {
        self.insert(spec, Some(factory));
        self
    }

    /// Declares an action's signature only: missions using it check, but cannot run here.
    pub fn declare(&mut self, spec: ActionSpec) -> &mut Self {
        self.insert(spec, None);
        self
    }

    fn insert(&mut self, spec: ActionSpec, factory: Option<Factory<W>>) {
        self.entries.retain(|(s, _)| s.name != spec.name);
        self.entries.push((spec, factory));
    }

    /// The declaration of `name`.
    pub fn spec(&self, name: &str) -> Option<&ActionSpec> {
        self.entries
            .iter()
            .find(|(s, _)| s.name == name)
            .map(|(s, _)| s)
    }

    /// All declarations, in registration order.
    pub fn specs(&self) -> Vec<ActionSpec> {
        self.entries.iter().map(|(s, _)| *s).collect()
    }

    /// A new action object for `name`, if it has an implementation.
    pub fn make(&self, name: &str) -> Option<Box<dyn Action<W>>> {
        self.entries
            .iter()
            .find(|(s, _)| s.name == name)
            .and_then(|(_, f)| f.as_ref())
            .map(|f| f())
    }

    /// Whether `name` has an implementation.
    pub fn runnable(&self, name: &str) -> bool {
        self.entries
            .iter()
            .any(|(s, f)| s.name == name && f.is_some())
    }
}
