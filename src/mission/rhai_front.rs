//! The Rhai front end: a script that builds a mission with functions, for missions that loop over
//! locations or compute their parameters.
//!
//! ```rhai
//! let stops = ["or_1", "or_2", "or_3"];
//! let visits = [];
//! for s in stops { visits.push(navigate(s)); visits.push(wait("5s")); }
//! mission("rounds", #{ speed: 0.5 }, sequence(visits))
//! ```
//!
//! Every builder function returns the node in the very shape the YAML front end reads
//! (`#{ sequence: [...] }`), marked with the place of its call, so the shared checks in `build`
//! point into the `.rhai` file. The script runs in the same sandbox as conditions (no imports, no
//! eval, operation and time limits).

use std::sync::Arc;

use rhai::{Array, Dynamic, Map, NativeCallContext, Scope};

use crate::bt::ActionSpec;
use crate::bt::vocabulary::{BUILTINS, Category, Children};
use crate::diag::{Diagnostic, SourceFile, Span};
use crate::script::{Limits, ScriptEngine};
use crate::yaml::{Key, Kind, Value};

/// The hidden key that carries a node's place in the script.
const AT: &str = "__at";

fn at(ctx: &NativeCallContext) -> Dynamic {
    let p = ctx.call_position();
    let line = p.line().unwrap_or(0) as i64;
    let col = p.position().unwrap_or(0) as i64;
    Dynamic::from(vec![Dynamic::from(line), Dynamic::from(col)])
}

/// The hidden key that carries how deep a node's subtree is, to bound nesting while building.
const DEPTH: &str = "__depth";

/// Deeper trees than this are refused: no technician writes one, and a loop that nests nodes by
/// mistake must end in a diagnostic, not in a stack overflow.
pub(super) const MAX_DEPTH: i64 = 128;

/// How deep the nodes under `d` go (a bounded look: nodes carry their own depth).
fn depth_of(d: &Dynamic, look: u32) -> i64 {
    if look == 0 {
        return MAX_DEPTH + 1;
    }
    if let Some(a) = d.read_lock::<Array>() {
        a.iter().map(|x| depth_of(x, look - 1)).max().unwrap_or(0)
    } else if let Some(m) = d.read_lock::<Map>() {
        match m.get(DEPTH).and_then(|x| x.as_int().ok()) {
            Some(own) => own,
            None => m.values().map(|v| depth_of(v, look - 1)).max().unwrap_or(0),
        }
    } else {
        0
    }
}

type Built = Result<Map, Box<rhai::EvalAltResult>>;

fn node(ctx: &NativeCallContext, kind: &str, body: Dynamic) -> Built {
    let depth = 1 + depth_of(&body, 8);
    if depth > MAX_DEPTH {
        return Err(format!("the tree is nested more than {MAX_DEPTH} nodes deep").into());
    }
    let mut m = Map::new();
    m.insert(kind.into(), body);
    m.insert(AT.into(), at(ctx));
    m.insert(DEPTH.into(), Dynamic::from(depth));
    Ok(m)
}

fn with_do(ctx: &NativeCallContext, mut args: Map, child: Dynamic) -> Dynamic {
    args.insert("do".into(), child);
    args.insert(AT.into(), at(ctx));
    Dynamic::from(args)
}

/// Runs a Rhai mission and returns its document.
pub(super) fn parse_rhai(
    file: &Arc<SourceFile>,
    actions: &[ActionSpec],
    catalog: &[(String, String)],
) -> Result<Value, Diagnostic> {
    let mut se = ScriptEngine::new(Limits::default());
    register(se.engine_mut(), actions);
    register_ward(se.engine_mut(), catalog);
    let mut scope = Scope::new();
    let result = se.eval_script(file.text(), &mut scope).map_err(|mut e| {
        if let Some(rest) = e
            .message
            .strip_prefix("Function not found: ")
            .or_else(|| e.message.strip_prefix("unknown function `"))
        {
            let name = rest.split([' ', '(', '`']).next().unwrap_or(rest).to_string();
            let known: Vec<&str> = BUILTINS.iter().map(|t| t.name).chain(actions.iter().map(|a| a.name)).collect();
            e.message = match crate::diag::did_you_mean(&name, known.iter().copied()) {
                Some(s) => format!("unknown function `{name}` (did you mean `{s}`?)"),
                None => format!("unknown function `{name}`, or wrong arguments for it"),
            };
        }
        let off = match (e.line, e.col) {
            (Some(l), Some(c)) => file.offset_of(l, c),
            _ => 0,
        };
        let help = if e.runaway {
            "the script must finish quickly: look for a loop that never ends"
        } else if e.message.contains("unknown function") {
            "builder functions: mission, sequence, fallback, parallel, retry, repeat, timeout, condition, script, wait, log, fail, subtree, when, named, and one per action"
        } else {
            "a Rhai mission ends with `mission(\"name\", tree)` or `mission(\"name\", #{ params }, tree)`"
        };
        Diagnostic::at(
            "mission::rhai",
            file,
            Span::new(off, 1),
            format!("Rhai mission: {}", e.message),
            "here",
        )
        .with_help(help)
    })?;
    let end = file.text().trim_end().len();
    if !result.is_map() || !result.clone().cast::<Map>().contains_key("mission") {
        return Err(Diagnostic::at(
            "mission::rhai",
            file,
            Span::new(end.saturating_sub(1), 1),
            format!(
                "the script must end with `mission(...)`, but it gave {}",
                result.type_name()
            ),
            "the script's last value",
        )
        .with_help("end the script with `mission(\"name\", tree)` (no semicolon after it)"));
    }
    Ok(to_value(
        &result,
        file,
        Span::new(0, 0),
        4 * MAX_DEPTH as u32,
    ))
}

fn to_value(d: &Dynamic, file: &SourceFile, inherited: Span, depth: u32) -> Value {
    if depth == 0 {
        return Value {
            kind: Kind::Null,
            span: inherited,
        };
    }
    let span_of = |m: &Map| -> Span {
        m.get(AT)
            .and_then(|a| a.clone().try_cast::<Array>())
            .and_then(|a| {
                let l = a.first()?.as_int().ok()? as usize;
                let c = a.get(1)?.as_int().ok()? as usize;
                (l > 0).then(|| Span::new(file.offset_of(l, c), 1))
            })
            .unwrap_or(inherited)
    };
    let kind = if d.is_unit() {
        Kind::Null
    } else if let Ok(b) = d.as_bool() {
        Kind::Bool(b)
    } else if let Ok(i) = d.as_int() {
        Kind::Int(i)
    } else if let Ok(x) = d.as_float() {
        Kind::Float(x)
    } else if d.is_string() {
        Kind::Str(d.clone().into_string().unwrap_or_default())
    } else if d.is_array() {
        let a = d.clone().cast::<Array>();
        Kind::Seq(
            a.iter()
                .map(|x| to_value(x, file, inherited, depth - 1))
                .collect(),
        )
    } else if d.is_map() {
        let m = d.clone().cast::<Map>();
        let span = span_of(&m);
        let entries = m
            .iter()
            .filter(|(k, _)| k.as_str() != AT && k.as_str() != DEPTH)
            .map(|(k, v)| {
                (
                    Key {
                        name: k.to_string(),
                        span,
                    },
                    to_value(v, file, span, depth - 1),
                )
            })
            .collect();
        return Value {
            kind: Kind::Map(entries),
            span,
        };
    } else {
        Kind::Str(d.to_string())
    };
    Value {
        kind,
        span: inherited,
    }
}

/// `locations()` and `locations(kind)`: the names of the ward's locations (of a kind), in the
/// library's order — for missions that loop over the destinations.
fn register_ward(engine: &mut rhai::Engine, catalog: &[(String, String)]) {
    let all: Vec<(String, String)> = catalog.to_vec();
    let names = move |kind: Option<&str>| -> Result<Array, Box<rhai::EvalAltResult>> {
        if all.is_empty() {
            return Err("locations(...) needs the ward: errand reads ./locations.yaml, or the file given with --locations".into());
        }
        Ok(all
            .iter()
            .filter(|(_, k)| kind.is_none_or(|want| k == want))
            .map(|(n, _)| Dynamic::from(n.clone()))
            .collect())
    };
    let by_kind = names.clone();
    engine.register_fn("locations", move || names(None));
    engine.register_fn("locations", move |kind: &str| by_kind(Some(kind)));
}

fn register(engine: &mut rhai::Engine, actions: &[ActionSpec]) {
    engine.register_fn(
        "mission",
        |ctx: NativeCallContext, name: &str, tree: Map| {
            let mut m = Map::new();
            m.insert("mission".into(), Dynamic::from(name.to_string()));
            m.insert("tree".into(), Dynamic::from(tree));
            m.insert(AT.into(), at(&ctx));
            m
        },
    );
    engine.register_fn(
        "mission",
        |ctx: NativeCallContext, name: &str, params: Map, tree: Map| {
            let mut m = Map::new();
            m.insert("mission".into(), Dynamic::from(name.to_string()));
            m.insert("params".into(), Dynamic::from(params));
            m.insert("tree".into(), Dynamic::from(tree));
            m.insert(AT.into(), at(&ctx));
            m
        },
    );
    // `report(mission(...), ["laps"])`: the values a run reports, as YAML's `report:`.
    engine.register_fn("report", |mut m: Map, names: Array| {
        m.insert("report".into(), Dynamic::from(names));
        m
    });
    for t in BUILTINS {
        let name = t.name;
        match (t.category, t.children) {
            (Category::Control, Children::Many) => {
                engine.register_fn(name, move |ctx: NativeCallContext, children: Array| {
                    node(&ctx, name, Dynamic::from(children))
                });
                engine.register_fn(
                    name,
                    move |ctx: NativeCallContext, args: Map, children: Array| {
                        node(&ctx, name, with_do(&ctx, args, Dynamic::from(children)))
                    },
                );
            }
            (Category::Decorator, Children::One) => {
                let Some(first) = t.args.first().map(|a| a.name) else {
                    engine.register_fn(name, move |ctx: NativeCallContext, child: Map| {
                        node(&ctx, name, Dynamic::from(child))
                    });
                    continue;
                };
                engine.register_fn(
                    name,
                    move |ctx: NativeCallContext, value: Dynamic, child: Map| {
                        let args = if value.is_map() {
                            value.cast::<Map>()
                        } else {
                            let mut m = Map::new();
                            m.insert(first.into(), value);
                            m
                        };
                        node(&ctx, name, with_do(&ctx, args, Dynamic::from(child)))
                    },
                );
            }
            _ => {
                engine.register_fn(name, move |ctx: NativeCallContext, value: Dynamic| {
                    node(&ctx, name, value)
                });
            }
        }
    }
    engine.register_fn(
        "repeat_until_failure",
        |ctx: NativeCallContext, child: Map| {
            let mut args = Map::new();
            args.insert("until".into(), Dynamic::from("failure"));
            node(&ctx, "repeat", with_do(&ctx, args, Dynamic::from(child)))
        },
    );
    engine.register_fn(
        "subtree",
        |ctx: NativeCallContext, file: &str, params: Map| {
            let mut args = Map::new();
            args.insert("file".into(), Dynamic::from(file.to_string()));
            args.insert("params".into(), Dynamic::from(params));
            node(&ctx, "subtree", Dynamic::from(args))
        },
    );
    for a in actions {
        let name = a.name;
        engine.register_fn(name, move |ctx: NativeCallContext, value: Dynamic| {
            node(&ctx, name, value)
        });
        engine.register_fn(name, move |ctx: NativeCallContext| {
            node(&ctx, name, Dynamic::UNIT)
        });
    }
    engine.register_fn(
        "node",
        |ctx: NativeCallContext, kind: &str, value: Dynamic| node(&ctx, kind, value),
    );
    engine.register_fn("when", |mut n: Map, cond: &str| -> Map {
        n.insert("when".into(), Dynamic::from(cond.to_string()));
        n
    });
    engine.register_fn("named", |mut n: Map, name: &str| -> Map {
        n.insert("name".into(), Dynamic::from(name.to_string()));
        n
    });
}
