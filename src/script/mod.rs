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
    /// True when the script raised it itself (`throw "…"`): the mission's own failure, not a
    /// mistake in it.
    pub thrown: bool,
    /// True when the run's halt stopped it (a signal, a cancel): not the script's doing.
    pub halted: bool,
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
            thrown: matches!(e, EvalAltResult::ErrorRuntime(..)),
            halted: false,
        }
    }

    fn at(message: String, pos: Position) -> Self {
        ScriptError {
            message,
            line: pos.line(),
            col: pos.position(),
            runaway: false,
            thrown: false,
            halted: false,
        }
    }

    fn from_parse(e: &rhai::ParseError) -> Self {
        let pos = e.position();
        ScriptError {
            message: strip_position(&e.err_type().to_string()),
            line: pos.line(),
            col: pos.position(),
            runaway: false,
            thrown: false,
            halted: false,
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
    /// What `mission_time()` and `node_time()` give, seconds (set by the executor).
    clock: Rc<Cell<(f64, f64)>>,
    /// What `reason()` gives: why the latest node failed (set by the executor).
    reason: Rc<RefCell<String>>,
    /// Every function a script may call, by name, with the argument counts it takes; made the
    /// first time a script is compiled (after the front ends have registered theirs).
    known: RefCell<Option<Rc<Known>>>,
}

/// Functions by name, with the numbers of arguments they take.
type Known = std::collections::HashMap<String, Vec<usize>>;

/// The functions errand adds to Rhai's for conditions and scripts: name, arguments, what it
/// gives (`docs/missions.md`, `errand nodes`).
pub const FUNCTIONS: &[(&str, &str, &str)] = &[
    (
        "mission_time",
        "()",
        "seconds of mission time since the run started (a float)",
    ),
    (
        "node_time",
        "()",
        "seconds since the node running this condition or script (the sequence, fallback, repeat… it is a child of; for a `when:` guard, the guarded node's parent) started its current run",
    ),
    (
        "reason",
        "()",
        "why the latest node that failed failed (text; empty when nothing has failed in this run): a fallback's next child reads why the one before it failed",
    ),
];

/// Rhai's own functions that are keywords, not registered functions.
const KEYWORD_FUNCTIONS: &[&str] = &[
    "print",
    "debug",
    "type_of",
    "Fn",
    "call",
    "curry",
    "is_def_var",
    "is_def_fn",
    "is_shared",
];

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
        let clock = Rc::new(Cell::new((0.0, 0.0)));
        let reason = Rc::new(RefCell::new(String::new()));
        let c = clock.clone();
        engine.register_fn("mission_time", move || c.get().0);
        let c = clock.clone();
        engine.register_fn("node_time", move || c.get().1);
        let r = reason.clone();
        engine.register_fn("reason", move || r.borrow().clone());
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
            clock,
            reason,
            known: RefCell::new(None),
        }
    }

    /// The underlying engine, for front ends that register their own functions (Rhai missions).
    pub fn engine_mut(&mut self) -> &mut Engine {
        self.known.replace(None);
        &mut self.engine
    }

    /// Sets what `mission_time()` and `node_time()` give the next evaluations, seconds.
    pub fn set_clock(&self, mission_s: f64, node_s: f64) {
        self.clock.set((mission_s, node_s));
    }

    /// Sets what `reason()` gives the next evaluations.
    pub fn set_reason(&self, reason: &str) {
        let mut r = self.reason.borrow_mut();
        r.clear();
        r.push_str(reason);
    }

    fn known(&self) -> Rc<Known> {
        if let Some(k) = self.known.borrow().as_ref() {
            return k.clone();
        }
        let mut k = Known::new();
        for (name, n) in self.engine.collect_fn_metadata(
            None,
            |f| Some((f.metadata.name.to_string(), f.metadata.num_params)),
            true,
        ) {
            k.entry(name).or_default().push(n);
        }
        let k = Rc::new(k);
        self.known.replace(Some(k.clone()));
        k
    }

    /// Checks what compiling cannot: every function the script calls exists with that many
    /// arguments (Rhai resolves calls only when they run), and nothing assigns a parameter
    /// (a constant of `scope`).
    fn check_ast(&self, ast: &AST, scope: &Scope) -> Result<(), ScriptError> {
        self.check_ast_with(ast, scope, &[])
    }

    fn check_ast_with(
        &self,
        ast: &AST,
        scope: &Scope,
        read_only: &[String],
    ) -> Result<(), ScriptError> {
        use rhai::{ASTNode, Expr, Stmt};
        let known = self.known();
        let mine: Vec<(String, usize)> = ast
            .iter_functions()
            .map(|f| (f.name.to_string(), f.params.len()))
            .collect();
        let constants: Vec<String> = scope
            .iter()
            .filter(|(_, constant, _)| *constant)
            .map(|(n, ..)| n.to_string())
            .chain(read_only.iter().cloned())
            .collect();
        let mut declared: Vec<String> = Vec::new();
        let mut problem: Option<ScriptError> = None;
        ast.walk(&mut |path: &[ASTNode]| {
            let Some(node) = path.last() else {
                return true;
            };
            match node {
                ASTNode::Stmt(Stmt::Var(x, _, _)) => declared.push(x.0.name.to_string()),
                ASTNode::Stmt(Stmt::Assignment(x)) => {
                    let mut lhs = &x.1.lhs;
                    while let Expr::Dot(b, ..) | Expr::Index(b, ..) = lhs {
                        lhs = &b.lhs;
                    }
                    if let Expr::Variable(v, _, pos) = lhs {
                        let name = v.1.as_str();
                        if constants.iter().any(|c| c == name)
                            && !declared.iter().any(|d| d == name)
                        {
                            problem = Some(ScriptError::at(
                                format!(
                                    "`{name}` is a parameter, and parameters are read-only: copy it into a blackboard variable to change it"
                                ),
                                *pos,
                            ));
                            return false;
                        }
                    }
                }
                ASTNode::Expr(Expr::FnCall(f, pos)) | ASTNode::Stmt(Stmt::FnCall(f, pos))
                    if f.op_token.is_none() =>
                {
                    if let Some(e) = call_problem(&known, &mine, scope, &declared, &f.name, f.args.len(), false, *pos) {
                        problem = Some(e);
                        return false;
                    }
                }
                ASTNode::Expr(Expr::MethodCall(f, pos)) => {
                    if let Some(e) = call_problem(&known, &mine, scope, &declared, &f.name, f.args.len() + 1, true, *pos) {
                        problem = Some(e);
                        return false;
                    }
                }
                _ => {}
            }
            true
        });
        problem.map_or(Ok(()), Err)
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
                thrown: false,
                halted: false,
            });
        }
        let ast = self
            .engine
            .compile_expression_with_scope(scope, src)
            .map_err(|e| ScriptError::from_parse(&e))?;
        self.check_ast(&ast, scope)?;
        Ok(ast)
    }

    /// Compiles statements run on the blackboard in `scope`; its constants are read-only.
    pub fn compile_script(&self, src: &str, scope: &Scope) -> Result<AST, ScriptError> {
        self.compile_script_with(src, scope, &[])
    }

    /// [`ScriptEngine::compile_script`], with `read_only` names besides the scope's constants
    /// (parameters compiled as variables, so that their values are not folded into the script).
    pub fn compile_script_with(
        &self,
        src: &str,
        scope: &Scope,
        read_only: &[String],
    ) -> Result<AST, ScriptError> {
        let ast = self
            .engine
            .compile_with_scope(scope, src)
            .map_err(|e| ScriptError::from_parse(&e))?;
        self.check_ast_with(&ast, scope, read_only)?;
        Ok(ast)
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
            thrown: false,
            halted: false,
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
            thrown: false,
            halted: false,
        }
    }

    /// An evaluation's error, told by why it was stopped.
    fn error(&self, e: &EvalAltResult, started: Instant) -> ScriptError {
        self.disarm(started);
        let mut err = ScriptError::from_eval(e);
        match self.stopped.take() {
            Some(Stop::Halt) => {
                err.message = "stopped: the run is being halted".into();
                err.halted = true;
            }
            Some(Stop::Time) if self.tick_used.get() >= self.limits.max_wall_per_tick => {
                err.message = self.tick_spent().message;
            }
            _ => {}
        }
        err
    }
}

/// Why a call of `name` with `args` arguments (a method's object counted) cannot run, if it
/// cannot: no such function (with the nearest names), or none taking that many arguments.
#[allow(
    clippy::too_many_arguments,
    reason = "one check's inputs, called from two places of one walk"
)]
fn call_problem(
    known: &Known,
    mine: &[(String, usize)],
    scope: &Scope,
    declared: &[String],
    name: &str,
    args: usize,
    method: bool,
    pos: Position,
) -> Option<ScriptError> {
    if !rhai::is_valid_identifier(name) || KEYWORD_FUNCTIONS.contains(&name) {
        return None;
    }
    // A variable holding a function pointer may be called by its name.
    if scope.contains(name) || declared.iter().any(|d| d == name) {
        return None;
    }
    let counts: Vec<usize> = known
        .get(name)
        .into_iter()
        .flatten()
        .copied()
        .chain(mine.iter().filter(|(n, _)| n == name).map(|&(_, n)| n))
        .collect();
    if counts.contains(&args) {
        return None;
    }
    let shown = if method {
        format!("`.{name}(…)`")
    } else {
        format!("`{name}(…)`")
    };
    let message = if counts.is_empty() {
        let names = known
            .keys()
            .map(String::as_str)
            .chain(mine.iter().map(|(n, _)| n.as_str()))
            .filter(|n| rhai::is_valid_identifier(n));
        match crate::diag::did_you_mean(name, names) {
            Some(s) => format!("unknown function `{name}` (did you mean `{s}`?)"),
            None => format!("unknown function `{name}`"),
        }
    } else {
        let mut c = counts;
        c.sort_unstable();
        c.dedup();
        let given = if method { args - 1 } else { args };
        let takes: Vec<String> = c
            .iter()
            .map(|&n| (if method { n.saturating_sub(1) } else { n }).to_string())
            .collect();
        format!(
            "{shown} takes {} argument(s), not {given}",
            takes.join(" or ")
        )
    };
    Some(ScriptError::at(message, pos))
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
    // `default` is reserved in Rhai but is a parameter's key in a mission
    // (`#{ type: "item", default: "…" }`): read it as a name.
    #[allow(
        deprecated,
        reason = "rhai marks the token hook volatile, not deprecated"
    )]
    engine.on_parse_token(|token, _, _| match token {
        rhai::Token::Reserved(s) if s.as_str() == "default" => {
            rhai::Token::Identifier(Box::new("default".into()))
        }
        t => t,
    });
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
    fn every_call_is_resolved_when_compiled() {
        let e = ScriptEngine::default();
        let s = scope();
        let err = e.compile_condition("now() < 3.0", &s).unwrap_err();
        assert_eq!(err.message, "unknown function `now`");
        assert_eq!((err.line, err.col), (Some(1), Some(1)));
        let err = e
            .compile_script("let t = battery.to_strin();", &s)
            .unwrap_err();
        assert!(
            err.message.contains("did you mean `to_string`"),
            "{}",
            err.message
        );
        let err = e
            .compile_condition("mission_time(1) > 0.0", &s)
            .unwrap_err();
        assert!(err.message.contains("takes 0 argument"), "{}", err.message);
        // Rhai's own, errand's, methods, a script's own functions: all fine.
        e.compile_condition(
            "mission_time() > node_time() && reason().len() == 0 && abs(battery) > 0.1",
            &s,
        )
        .unwrap();
        e.compile_script(
            "fn twice(x) { x * 2 } retries = twice(retries); print(`${battery.to_string()}`);",
            &s,
        )
        .unwrap();
        // Assigning a constant is refused when compiled, unless the script declared its own.
        let mut c = scope();
        c.push_constant("limit", 3_i64);
        let err = e
            .compile_script("retries = 1; limit += 1;", &c)
            .unwrap_err();
        assert!(
            err.message.contains("`limit` is a parameter"),
            "{}",
            err.message
        );
        assert_eq!(err.col, Some(14));
        e.compile_script("let limit = 2; limit += 1;", &c).unwrap();
        let err = e
            .compile_script_with("retries += 1;", &scope(), &["retries".to_string()])
            .unwrap_err();
        assert!(err.message.contains("`retries` is a parameter"));
    }

    #[test]
    fn the_clock_and_the_reason_are_what_the_executor_set() {
        let e = ScriptEngine::default();
        let mut s = scope();
        e.set_clock(12.5, 2.0);
        e.set_reason("stuck");
        let ast = e
            .compile_condition(
                "mission_time() == 12.5 && node_time() == 2.0 && reason() == \"stuck\"",
                &s,
            )
            .unwrap();
        assert!(e.eval_condition(&ast, &mut s).unwrap());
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
