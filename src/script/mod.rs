//! The sandboxed Rhai engine shared by `condition:`, `script:`, `when:` guards and Rhai missions.
//!
//! `rhai::Engine::new()` is not a sandbox. This one is built with no module system at all (the crate
//! is compiled with `no_module`, so `import` does not exist), `eval` disabled, strict variables (a
//! misspelled blackboard name is a load-time error), and limits on operations, call depth, string,
//! array and map sizes, plus a wall-clock budget, so a runaway `loop {}` fails its node with a clear
//! error instead of hanging the robot. `print` and `debug` are captured for the trace.
//!
//! Scripts are compiled once, at load time, against the names of the blackboard they will run on;
//! running a prepared condition with the blackboard's reused `Scope` costs a few hundred ns.

use std::cell::{Cell, RefCell};
use std::rc::Rc;
use std::time::{Duration, Instant};

use rhai::{AST, Dynamic, Engine, EvalAltResult, Position, Scope};

/// Limits on what one evaluation may do.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Operations per evaluation (Rhai counts expressions and statements).
    pub max_operations: u64,
    /// Nested function calls.
    pub max_call_levels: usize,
    /// Characters in one string.
    pub max_string_size: usize,
    /// Items in one array.
    pub max_array_size: usize,
    /// Entries in one object map.
    pub max_map_size: usize,
    /// Wall-clock time per evaluation.
    pub max_wall: Duration,
    /// Wall-clock time all evaluations of one control tick may take together (a `repeat`
    /// around a script runs it many times in one tick).
    pub max_wall_per_tick: Duration,
}

impl Default for Limits {
    /// Generous for conditions and bookkeeping scripts, tight enough that a runaway script is
    /// stopped within a few tens of milliseconds.
    fn default() -> Self {
        Limits {
            max_operations: 1_000_000,
            max_call_levels: 32,
            max_string_size: 64 * 1024,
            max_array_size: 100_000,
            max_map_size: 10_000,
            max_wall: Duration::from_millis(250),
            max_wall_per_tick: Duration::from_millis(250),
        }
    }
}

/// A script problem with its place inside the script text (1-based line and column).
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptError {
    /// What went wrong.
    pub message: String,
    /// Line within the script, if known.
    pub line: Option<usize>,
    /// Column within the script, if known.
    pub col: Option<usize>,
    /// True when a limit (operations, wall clock, sizes) stopped the script.
    pub runaway: bool,
}

impl ScriptError {
    fn from_eval(e: &EvalAltResult) -> Self {
        let pos = e.position();
        let runaway = matches!(
            e,
            EvalAltResult::ErrorTooManyOperations(_)
                | EvalAltResult::ErrorTerminated(..)
                | EvalAltResult::ErrorStackOverflow(_)
                | EvalAltResult::ErrorDataTooLarge(..)
        );
        let message = match e {
            EvalAltResult::ErrorTooManyOperations(_) => {
                "script ran too long (operation limit reached): is there an endless loop?"
                    .to_string()
            }
            EvalAltResult::ErrorTerminated(..) => {
                "script ran too long (time limit reached): is there an endless loop?".to_string()
            }
            EvalAltResult::ErrorStackOverflow(_) => {
                "script recursed too deeply (call depth limit reached)".to_string()
            }
            EvalAltResult::ErrorRuntime(v, _) => v.to_string(),
            EvalAltResult::ErrorAssignmentToConstant(name, _) => format!(
                "`{name}` is a parameter, and parameters are read-only: copy it into a blackboard variable to change it"
            ),
            other => strip_position(&other.to_string()),
        };
        ScriptError {
            message,
            line: pos.line(),
            col: pos.position(),
            runaway,
        }
    }

    fn from_parse(e: &rhai::ParseError) -> Self {
        let pos = e.position();
        ScriptError {
            message: strip_position(&e.err_type().to_string()),
            line: pos.line(),
            col: pos.position(),
            runaway: false,
        }
    }
}

fn strip_position(s: &str) -> String {
    match s.rfind(" (line ") {
        Some(i) if s.ends_with(')') => s[..i].to_string(),
        _ => s.to_string(),
    }
}

impl std::fmt::Display for ScriptError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.line, self.col) {
            (Some(l), Some(c)) => write!(f, "{} (line {l}, column {c})", self.message),
            _ => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for ScriptError {}

/// The sandboxed engine. One per mission run; not shared across threads.
pub struct ScriptEngine {
    engine: Engine,
    printed: Rc<RefCell<Vec<String>>>,
    deadline: Rc<Cell<Option<Instant>>>,
    /// Why the running evaluation was stopped, if it was.
    stopped: Rc<Cell<Option<Stop>>>,
    /// Polled while a script runs: true when the run must halt now (a signal, a cancel).
    halt: HaltCheck,
    /// Script time spent in the current control tick.
    tick_used: Cell<Duration>,
    limits: Limits,
}

/// What a running script polls to learn that the run is being halted.
type HaltCheck = Rc<RefCell<Option<Box<dyn Fn() -> bool>>>>;

/// Why an evaluation was stopped before it ended.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stop {
    /// It ran past its own time limit, or the tick's.
    Time,
    /// The run is being halted.
    Halt,
}

impl std::fmt::Debug for ScriptEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScriptEngine")
            .field("limits", &self.limits)
            .finish()
    }
}

impl Default for ScriptEngine {
    fn default() -> Self {
        ScriptEngine::new(Limits::default())
    }
}

impl ScriptEngine {
    /// A sandboxed engine with these limits.
    pub fn new(limits: Limits) -> Self {
        let mut engine = Engine::new();
        configure(&mut engine, &limits);
        let printed = Rc::new(RefCell::new(Vec::new()));
        let p = printed.clone();
        engine.on_print(move |s| p.borrow_mut().push(s.to_string()));
        let p = printed.clone();
        engine.on_debug(move |s, _, pos| {
            p.borrow_mut().push(match pos.line() {
                Some(l) => format!("[debug line {l}] {s}"),
                None => format!("[debug] {s}"),
            })
        });
        let deadline: Rc<Cell<Option<Instant>>> = Rc::new(Cell::new(None));
        let stopped: Rc<Cell<Option<Stop>>> = Rc::new(Cell::new(None));
        let halt: HaltCheck = Rc::new(RefCell::new(None));
        let (d, st, h) = (deadline.clone(), stopped.clone(), halt.clone());
        engine.on_progress(move |ops| {
            // Reading the clock costs ~20 ns: look at it every 1024 operations only.
            if ops % 1024 == 0 {
                if d.get().is_some_and(|t| Instant::now() > t) {
                    st.set(Some(Stop::Time));
                    return Some(Dynamic::from("time limit"));
                }
                if h.borrow().as_ref().is_some_and(|f| f()) {
                    st.set(Some(Stop::Halt));
                    return Some(Dynamic::from("halted"));
                }
            }
            None
        });
        ScriptEngine {
            engine,
            printed,
            deadline,
            stopped,
            halt,
            tick_used: Cell::new(Duration::ZERO),
            limits,
        }
    }

    /// The underlying engine, for front ends that register their own functions (Rhai missions).
    pub fn engine_mut(&mut self) -> &mut Engine {
        &mut self.engine
    }

    /// Compiles a condition: a single expression over the names in `scope`. Assignments and
    /// statements are rejected, so a condition can never change the blackboard.
    pub fn compile_condition(&self, src: &str, scope: &Scope) -> Result<AST, ScriptError> {
        if src.trim().is_empty() {
            return Err(ScriptError {
                message: "the condition is empty".into(),
                line: Some(1),
                col: Some(1),
                runaway: false,
            });
        }
        self.engine
            .compile_expression_with_scope(scope, src)
            .map_err(|e| ScriptError::from_parse(&e))
    }

    /// Compiles statements run on the blackboard in `scope`.
    pub fn compile_script(&self, src: &str, scope: &Scope) -> Result<AST, ScriptError> {
        self.engine
            .compile_with_scope(scope, src)
            .map_err(|e| ScriptError::from_parse(&e))
    }

    /// Evaluates a prepared condition; anything but a boolean result is an error.
    pub fn eval_condition(&self, ast: &AST, scope: &mut Scope) -> Result<bool, ScriptError> {
        let started = self.arm()?;
        let r = self.engine.eval_ast_with_scope::<Dynamic>(scope, ast);
        let v = r.map_err(|e| self.error(&e, started))?;
        self.disarm(started);
        v.as_bool().map_err(|t| ScriptError {
            message: format!("the condition gave {t}, not true or false"),
            line: Some(1),
            col: Some(1),
            runaway: false,
        })
    }

    /// Runs prepared statements; `let` variables do not outlive the script.
    pub fn run_script(&self, ast: &AST, scope: &mut Scope) -> Result<(), ScriptError> {
        let len = scope.len();
        let started = self.arm()?;
        let r = self.engine.run_ast_with_scope(scope, ast);
        scope.rewind(len);
        r.map_err(|e| self.error(&e, started))?;
        self.disarm(started);
        Ok(())
    }

    /// Evaluates a whole script and returns its value (Rhai missions).
    pub fn eval_script(&self, src: &str, scope: &mut Scope) -> Result<Dynamic, ScriptError> {
        let ast = self.compile_script(src, scope)?;
        // A whole script (loading a Rhai mission) is not part of a control tick.
        self.begin_tick();
        let started = self.arm()?;
        let r = self.engine.eval_ast_with_scope::<Dynamic>(scope, &ast);
        let v = r.map_err(|e| self.error(&e, started))?;
        self.disarm(started);
        Ok(v)
    }

    /// A new control tick: its scripts share [`Limits::max_wall_per_tick`] afresh.
    pub fn begin_tick(&self) {
        self.tick_used.set(Duration::ZERO);
    }

    /// Polls `halt` while scripts run (every thousand operations or so): when it says true the
    /// script stops at once, so a signal halts the run within a control period.
    pub fn halt_when(&self, halt: impl Fn() -> bool + 'static) {
        *self.halt.borrow_mut() = Some(Box::new(halt));
    }

    /// What `print` and `debug` wrote since the last call.
    pub fn take_printed(&self) -> Vec<String> {
        std::mem::take(&mut self.printed.borrow_mut())
    }

    /// Sets the deadline of the evaluation starting now: its own limit, or what is left of the
    /// tick's; refuses to start when the tick has none left.
    fn arm(&self) -> Result<Instant, ScriptError> {
        let left = self
            .limits
            .max_wall_per_tick
            .saturating_sub(self.tick_used.get());
        if left.is_zero() {
            return Err(self.tick_spent());
        }
        let now = Instant::now();
        self.stopped.set(None);
        self.deadline
            .set(Some(now + self.limits.max_wall.min(left)));
        Ok(now)
    }

    fn disarm(&self, started: Instant) {
        self.deadline.set(None);
        self.tick_used.set(self.tick_used.get() + started.elapsed());
    }

    fn tick_spent(&self) -> ScriptError {
        ScriptError {
            message: format!(
                "scripts ran more than {} ms in one control tick (a `repeat` around a long script?): make the script shorter, or let the loop run over several ticks",
                self.limits.max_wall_per_tick.as_millis()
            ),
            line: None,
            col: None,
            runaway: true,
        }
    }

    /// An evaluation's error, told by why it was stopped.
    fn error(&self, e: &EvalAltResult, started: Instant) -> ScriptError {
        self.disarm(started);
        let mut err = ScriptError::from_eval(e);
        match self.stopped.take() {
            Some(Stop::Halt) => {
                err.message = "stopped: the run is being halted".into();
            }
            Some(Stop::Time) if self.tick_used.get() >= self.limits.max_wall_per_tick => {
                err.message = self.tick_spent().message;
            }
            _ => {}
        }
        err
    }
}

fn configure(engine: &mut Engine, limits: &Limits) {
    engine
        .set_strict_variables(true)
        .set_fail_on_invalid_map_property(true)
        .set_max_operations(limits.max_operations)
        .set_max_call_levels(limits.max_call_levels)
        .set_max_expr_depths(64, 32)
        .set_max_string_size(limits.max_string_size)
        .set_max_array_size(limits.max_array_size)
        .set_max_map_size(limits.max_map_size);
    engine.disable_symbol("eval");
}

/// The position of a Rhai error as a 1-based (line, column) pair, if known.
pub fn position(pos: Position) -> Option<(usize, usize)> {
    Some((pos.line()?, pos.position().unwrap_or(1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scope() -> Scope<'static> {
        let mut s = Scope::new();
        s.push("battery", 0.5_f64);
        s.push("retries", 1_i64);
        s
    }

    #[test]
    fn conditions_evaluate_on_the_scope() {
        let e = ScriptEngine::default();
        let mut s = scope();
        let ast = e
            .compile_condition("battery > 0.2 && retries < 2", &s)
            .unwrap();
        assert!(e.eval_condition(&ast, &mut s).unwrap());
        s.set_value("retries", 3_i64);
        assert!(!e.eval_condition(&ast, &mut s).unwrap());
    }

    #[test]
    fn unknown_names_fail_at_compile_time_with_a_position() {
        let e = ScriptEngine::default();
        let err = e.compile_condition("batery > 0.2", &scope()).unwrap_err();
        assert_eq!((err.line, err.col), (Some(1), Some(1)));
        assert!(err.message.contains("batery"), "{}", err.message);
    }

    #[test]
    fn conditions_cannot_assign() {
        let e = ScriptEngine::default();
        assert!(e.compile_condition("retries = 5", &scope()).is_err());
    }

    #[test]
    fn the_sandbox_has_no_eval_and_no_import() {
        let e = ScriptEngine::default();
        assert!(e.compile_script(r#"eval("1")"#, &scope()).is_err());
        assert!(e.compile_script(r#"import "x" as y;"#, &scope()).is_err());
    }

    #[test]
    fn runaway_scripts_are_stopped() {
        let e = ScriptEngine::default();
        let mut s = scope();
        let ast = e.compile_script("loop { retries += 1; }", &s).unwrap();
        let err = e.run_script(&ast, &mut s).unwrap_err();
        assert!(err.runaway, "{err:?}");
    }

    #[test]
    fn scripts_share_a_time_budget_per_tick() {
        let e = ScriptEngine::new(Limits {
            max_wall_per_tick: Duration::from_millis(40),
            ..Limits::default()
        });
        let mut s = scope();
        // Legal, and a few milliseconds each: many in one tick would overrun it.
        let ast = e
            .compile_script("let t = 0; for i in 0..20000 { t += i; }", &s)
            .unwrap();
        let t0 = Instant::now();
        // However fast this machine runs them, the tick's 40 ms run out long before 2,000.
        let mut failed = None;
        for n in 0..2000 {
            if let Err(err) = e.run_script(&ast, &mut s) {
                failed = Some((n, err));
                break;
            }
        }
        let (n, err) = failed.expect("the tick's budget stops them");
        assert!(err.runaway, "{n} {err:?}");
        assert!(
            err.message.contains("in one control tick"),
            "{}",
            err.message
        );
        assert!(t0.elapsed() < Duration::from_secs(1), "{:?}", t0.elapsed());
        // The next tick has its budget again.
        e.begin_tick();
        e.run_script(&ast, &mut s).unwrap();
    }

    #[test]
    fn a_halt_stops_a_running_script_at_once() {
        let e = ScriptEngine::default();
        let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
        let f = flag.clone();
        e.halt_when(move || f.load(std::sync::atomic::Ordering::Relaxed));
        let mut s = scope();
        let ast = e.compile_script("loop { retries += 1; }", &s).unwrap();
        let t0 = Instant::now();
        let err = e.run_script(&ast, &mut s).unwrap_err();
        assert!(
            t0.elapsed() < Duration::from_millis(20),
            "{:?}",
            t0.elapsed()
        );
        assert!(err.message.contains("halted"), "{}", err.message);
    }

    #[test]
    fn scripts_change_the_blackboard_but_lets_do_not_leak() {
        let e = ScriptEngine::default();
        let mut s = scope();
        let ast = e
            .compile_script("let x = 2; retries += x; print(`r=${retries}`);", &s)
            .unwrap();
        e.run_script(&ast, &mut s).unwrap();
        assert_eq!(s.get_value::<i64>("retries"), Some(3));
        assert!(!s.contains("x"));
        assert_eq!(e.take_printed(), vec!["r=3".to_string()]);
    }
}
