//! `errand import btcpp --map FILE`: what a tree's custom nodes are in errand.
//!
//! A map file (YAML) names, for each BehaviorTree.CPP node ID a tree uses that errand does not
//! have, the errand node it becomes (`as:`: an action, a built-in node, `pass` for a decorator
//! whose child stands in its place, `succeed` for a leaf with no errand meaning), which of its
//! ports become which arguments (`ports:`), which it drops (`ignore:`), which it writes
//! (`outputs:`, declared on the blackboard), fixed arguments (`args:`) and why (`why:`, written
//! into the mission beside the node; for `as: unsupported`, why the import refuses it). `enums:` gives the values of the scripting enums a
//! program registers (`RED: 1`). errand ships `nav2` and `btcpp-tutorials`.
//!
//! Invariant: a map that loads names only nodes and arguments errand has.

use std::sync::Arc;

use crate::bt::ActionSpec;
use crate::bt::vocabulary::{ArgSpec, Category, Children, builtin};
use crate::diag::{Diagnostic, SourceFile};
use crate::yaml::{Kind, Value, parse_yaml, unknown_keys};

/// The maps errand ships: (name, text).
pub const SHIPPED: &[(&str, &str)] = &[
    ("nav2", include_str!("../../../maps/nav2.yaml")),
    (
        "btcpp-tutorials",
        include_str!("../../../maps/btcpp-tutorials.yaml"),
    ),
];

/// How a port's value is converted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// As written.
    Same,
    /// A number of seconds: a duration.
    Seconds,
    /// A number of milliseconds: a duration.
    Millis,
    /// `x;y;theta` (BT.CPP's text form of a pose): `[x, y, theta]`.
    Pose,
}

/// One port of a mapped node.
#[derive(Debug, Clone)]
pub struct Port {
    /// The BT.CPP port.
    pub from: String,
    /// The errand argument.
    pub to: String,
    /// The conversion.
    pub unit: Unit,
    /// Added to a literal number (`number_of_retries` → attempts: `add: 1`).
    pub add: i64,
}

/// What one custom node becomes.
#[derive(Debug, Clone)]
pub struct Mapped {
    /// The errand node (`pass`, `succeed`, an action or a built-in).
    pub to: String,
    /// Its family: what children it takes.
    pub children: Children,
    /// Its ports.
    pub ports: Vec<Port>,
    /// Ports dropped.
    pub ignore: Vec<String>,
    /// Ports it writes: their variables are declared on the blackboard.
    pub outputs: Vec<String>,
    /// Fixed arguments: (name, YAML text).
    pub args: Vec<(String, String)>,
    /// Why, in a word (shown beside the node in the mission).
    pub why: Option<String>,
}

/// A map file, loaded and checked.
#[derive(Debug, Clone, Default)]
pub struct NodeMap {
    /// How it is named in notes (`nav2`, or the file).
    pub name: String,
    /// BT.CPP node ID → what it becomes.
    pub nodes: Vec<(String, Mapped)>,
    /// Scripting enums: (name, value as Rhai text).
    pub enums: Vec<(String, String)>,
}

impl NodeMap {
    /// What `id` becomes, if the map names it.
    pub fn get(&self, id: &str) -> Option<&Mapped> {
        self.nodes.iter().find(|(n, _)| n == id).map(|(_, m)| m)
    }
}

const TOP: &[&str] = &["map", "nodes", "enums"];
const ENTRY: &[&str] = &["as", "ports", "ignore", "outputs", "args", "why"];
const PORT: &[&str] = &["to", "unit", "add"];

/// Loads a map file, every problem at its place.
pub fn load(file: &Arc<SourceFile>, actions: &[ActionSpec]) -> Result<NodeMap, Vec<Diagnostic>> {
    let doc = parse_yaml(file).map_err(|d| vec![d])?;
    let mut d = Vec::new();
    let at = |v: &Value, msg: String, label: &str| {
        Diagnostic::at("import::map", file, v.span, msg, label.to_string())
    };
    let Some(top) = doc.as_map() else {
        return Err(vec![at(
            &doc,
            format!(
                "a node map is a mapping with `nodes:`, not {}",
                doc.describe()
            ),
            "here",
        )]);
    };
    unknown_keys("import::map", file, top, TOP, "a node map", &mut d);
    let mut out = NodeMap {
        name: doc
            .get("map")
            .and_then(Value::as_str)
            .unwrap_or(file.name())
            .to_string(),
        ..NodeMap::default()
    };
    if let Some(e) = doc.get("enums") {
        match e.as_map() {
            Some(m) => {
                for (k, v) in m {
                    match v.kind {
                        Kind::Int(_) | Kind::Float(_) => {
                            out.enums.push((k.name.clone(), v.to_string()));
                        }
                        _ => d.push(at(
                            v,
                            format!("enum `{}` must be a number, not {}", k.name, v.describe()),
                            "not a number",
                        )),
                    }
                }
            }
            None => d.push(at(e, "`enums:` is a mapping NAME: number".into(), "here")),
        }
    }
    let Some(nodes) = doc.get("nodes") else {
        d.push(at(&doc, "a node map needs `nodes:`".into(), "no `nodes:`"));
        return Err(d);
    };
    let Some(nodes) = nodes.as_map() else {
        d.push(at(
            nodes,
            "`nodes:` is a mapping BT.CPP ID: { as: ... }".into(),
            "here",
        ));
        return Err(d);
    };
    for (k, v) in nodes {
        match entry(file, v, actions, &mut d) {
            Some(m) => out.nodes.push((k.name.clone(), m)),
            None => continue,
        }
    }
    if d.is_empty() { Ok(out) } else { Err(d) }
}

/// Names in a list of strings.
fn names(v: Option<&Value>, file: &Arc<SourceFile>, d: &mut Vec<Diagnostic>) -> Vec<String> {
    let Some(v) = v else { return Vec::new() };
    match &v.kind {
        Kind::Seq(items) => items
            .iter()
            .filter_map(|i| match i.as_str() {
                Some(s) => Some(s.to_string()),
                None => {
                    d.push(Diagnostic::at(
                        "import::map",
                        file,
                        i.span,
                        format!("a port name, not {}", i.describe()),
                        "not a name",
                    ));
                    None
                }
            })
            .collect(),
        _ => {
            d.push(Diagnostic::at(
                "import::map",
                file,
                v.span,
                format!("a list of port names, not {}", v.describe()),
                "not a list",
            ));
            Vec::new()
        }
    }
}

fn entry(
    file: &Arc<SourceFile>,
    v: &Value,
    actions: &[ActionSpec],
    d: &mut Vec<Diagnostic>,
) -> Option<Mapped> {
    let problem = |d: &mut Vec<Diagnostic>, at: &Value, msg: String, label: &str, help: String| {
        d.push(
            Diagnostic::at("import::map", file, at.span, msg, label.to_string()).with_help(help),
        );
    };
    let Some(m) = v.as_map() else {
        problem(
            d,
            v,
            format!(
                "a mapped node is `{{ as: NODE, ... }}`, not {}",
                v.describe()
            ),
            "here",
            "e.g. `SaySomething: { as: log, ports: { message: message } }`".into(),
        );
        return None;
    };
    unknown_keys("import::map", file, m, ENTRY, "a mapped node", d);
    let Some(to_v) = v.get("as") else {
        problem(
            d,
            v,
            "a mapped node needs `as:`: the errand node it becomes".into(),
            "no `as:`",
            "an action (navigate, dock, ...), a built-in node (log, wait, retry, ...), `pass` (a decorator's child in its place) or `succeed`".into(),
        );
        return None;
    };
    let to = to_v.as_str().unwrap_or_default().to_string();
    // The arguments the errand node has, and the children it takes.
    let (args, children): (Vec<ArgSpec>, Children) = match to.as_str() {
        "pass" => (Vec::new(), Children::One),
        "unsupported" => (Vec::new(), Children::Many),
        "succeed" => (Vec::new(), Children::None),
        other => match (builtin(other), actions.iter().find(|a| a.name == other)) {
            (Some(b), _) if b.name != "subtree" => (
                b.args.to_vec(),
                match b.category {
                    Category::Control => Children::Many,
                    Category::Decorator => Children::One,
                    _ => Children::None,
                },
            ),
            (_, Some(a)) => (a.args.to_vec(), Children::None),
            _ => {
                let mut known: Vec<&str> = vec!["pass", "succeed", "unsupported"];
                known.extend(
                    crate::bt::vocabulary::BUILTINS
                        .iter()
                        .map(|b| b.name)
                        .filter(|n| *n != "subtree"),
                );
                known.extend(actions.iter().map(|a| a.name));
                let help = match crate::diag::did_you_mean(other, known.iter().copied()) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("errand has: {}", known.join(", ")),
                };
                problem(
                    d,
                    to_v,
                    format!("`as: {other}`: errand has no such node"),
                    "no such node",
                    help,
                );
                return None;
            }
        },
    };
    let arg_known = |name: &str| args.iter().any(|a| a.name == name);
    let arg_names = || args.iter().map(|a| a.name).collect::<Vec<_>>().join(", ");
    let mut ports = Vec::new();
    if let Some(p) = v.get("ports") {
        match p.as_map() {
            Some(entries) => {
                for (k, pv) in entries {
                    let (target, unit, add) = match &pv.kind {
                        Kind::Str(s) => (Some((s.clone(), pv)), Unit::Same, 0),
                        Kind::Map(pm) => {
                            unknown_keys("import::map", file, pm, PORT, "a port", d);
                            let target = pv
                                .get("to")
                                .and_then(|t| t.as_str().map(|s| (s.to_string(), t)));
                            let unit = match pv.get("unit").map(|u| (u, u.as_str())) {
                                None => Unit::Same,
                                Some((_, Some("s"))) => Unit::Seconds,
                                Some((_, Some("ms"))) => Unit::Millis,
                                Some((_, Some("pose"))) => Unit::Pose,
                                Some((u, _)) => {
                                    problem(
                                        d,
                                        u,
                                        format!("`unit: {u}`: not a unit errand converts"),
                                        "unknown unit",
                                        "s (seconds), ms (milliseconds) or pose (x;y;theta)".into(),
                                    );
                                    Unit::Same
                                }
                            };
                            let add = match pv.get("add") {
                                None => 0,
                                Some(a) => match a.kind {
                                    Kind::Int(i) => i,
                                    _ => {
                                        problem(
                                            d,
                                            a,
                                            format!(
                                                "`add:` is a whole number, not {}",
                                                a.describe()
                                            ),
                                            "not a whole number",
                                            "e.g. `add: 1`".into(),
                                        );
                                        0
                                    }
                                },
                            };
                            if target.is_none() {
                                problem(
                                    d,
                                    pv,
                                    format!("port `{}` needs `to:`: the errand argument", k.name),
                                    "no `to:`",
                                    format!("`{to}` has: {}", arg_names()),
                                );
                            }
                            (target, unit, add)
                        }
                        _ => {
                            problem(
                                d,
                                pv,
                                format!(
                                    "port `{}` maps to an argument name or `{{ to: NAME, unit: s }}`, not {}",
                                    k.name,
                                    pv.describe()
                                ),
                                "here",
                                format!("`{to}` has: {}", arg_names()),
                            );
                            (None, Unit::Same, 0)
                        }
                    };
                    if let Some((t, tv)) = target {
                        if !arg_known(&t) {
                            let help =
                                match crate::diag::did_you_mean(&t, args.iter().map(|a| a.name)) {
                                    Some(s) => format!("did you mean `{s}`?"),
                                    None if args.is_empty() => format!("`{to}` takes no arguments"),
                                    None => format!("`{to}` has: {}", arg_names()),
                                };
                            problem(
                                d,
                                tv,
                                format!("`{to}` has no argument `{t}`"),
                                "no such argument",
                                help,
                            );
                            continue;
                        }
                        ports.push(Port {
                            from: k.name.clone(),
                            to: t,
                            unit,
                            add,
                        });
                    }
                }
            }
            None => problem(
                d,
                p,
                format!(
                    "`ports:` is a mapping BT.CPP port: errand argument, not {}",
                    p.describe()
                ),
                "here",
                format!("`{to}` has: {}", arg_names()),
            ),
        }
    }
    let mut fixed = Vec::new();
    if let Some(a) = v.get("args") {
        match a.as_map() {
            Some(entries) => {
                for (k, av) in entries {
                    if !arg_known(&k.name) {
                        problem(
                            d,
                            av,
                            format!("`{to}` has no argument `{}`", k.name),
                            "no such argument",
                            format!("`{to}` has: {}", arg_names()),
                        );
                        continue;
                    }
                    let text = match &av.kind {
                        Kind::Str(s) => serde_json::Value::from(s.as_str()).to_string(),
                        _ => av.to_string(),
                    };
                    fixed.push((k.name.clone(), text));
                }
            }
            None => problem(
                d,
                a,
                "`args:` is a mapping argument: value".into(),
                "here",
                format!("`{to}` has: {}", arg_names()),
            ),
        }
    }
    let why = match v.get("why") {
        Some(w) => match w.as_str() {
            Some(s) => Some(s.to_string()),
            None => {
                problem(
                    d,
                    w,
                    "`why:` is text".into(),
                    "not text",
                    "say it in words".into(),
                );
                None
            }
        },
        None => None,
    };
    Some(Mapped {
        to,
        children,
        ports,
        ignore: names(v.get("ignore"), file, d),
        outputs: names(v.get("outputs"), file, d),
        args: fixed,
        why,
    })
}
