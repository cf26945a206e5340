//! `errand import btcpp`: a BehaviorTree.CPP 4 tree as an errand mission (YAML text), or the
//! reason it cannot be one, at its line in the XML.
//!
//! Mapped: BT.CPP 4's controls, decorators and leaves that have an errand meaning (docs/import.md
//! lists them), its pre- and post-conditions as the nodes they mean, `Script`s as Rhai
//! ([`script`]), `SubTree`s inlined with their ports remapped (a subtree's own names prefixed
//! with its ID), errand's own nodes and actions as `tree --format btcpp` writes them, the main
//! tree's `<SubTree>` model as the mission's parameters (and what the tree reads but never
//! writes), and custom nodes through a map file ([`map`]). `<include path>` is followed as
//! BehaviorTree.CPP does (relative to the including file), staying inside the directory of the
//! file imported unless `--allow-outside`; `--include` adds files as a program would load them.
//! What cannot be mapped is refused by name, every node errand does not have listed at once.
//! The YAML is checked by the mission loader before it is given back.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use roxmltree::{Document, Node};

use crate::bt::ActionSpec;
use crate::bt::vocabulary::{Children, builtin};

pub mod map;
pub mod script;

use map::{Mapped, NodeMap, Unit};
use script::Resolved;

/// Why a tree cannot be imported: what, and the line of the XML it is on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refused {
    /// 1-based line in the XML (0 when the problem is the whole file).
    pub line: u32,
    /// What cannot be mapped, and why.
    pub why: String,
    /// The included file the line is in (`None`: the file imported).
    pub file: Option<String>,
}

fn refuse<T>(n: Node, why: String) -> Result<T, Refused> {
    let line = n.document().text_pos_at(n.range().start).row;
    Err(Refused {
        line,
        why,
        file: None,
    })
}

/// A YAML scalar: quoted unless it is plainly safe.
fn scalar(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '$'))
        && !matches!(s, "true" | "false" | "null" | "yes" | "no");
    if plain {
        s.to_string()
    } else {
        serde_json::Value::from(s).to_string()
    }
}

/// A node written as a list item at `col` (`- kind:`), written as a mapping value instead: the
/// dash becomes a space, so the node's own keys (`name:`, `when:`) stay aligned with its kind.
fn as_value(item: &str, col: usize) -> String {
    let pad = " ".repeat(col);
    item.replacen(&format!("{pad}- "), &format!("{pad}  "), 1)
}

/// Milliseconds as a duration errand reads, or a `{name_msec}` port back to `$name`.
fn millis(v: &str) -> Option<String> {
    if let Some(name) = v
        .strip_prefix('{')
        .and_then(|r| r.strip_suffix('}'))
        .and_then(|r| r.strip_suffix("_msec"))
    {
        return Some(format!("${name}"));
    }
    let ms: f64 = v.trim().parse().ok()?;
    Some(format!("{}ms", ms))
}

struct Importer<'a, 'd> {
    /// The file imported first, then every file it includes (and they include).
    docs: &'a [Document<'d>],
    /// Their names as shown (relative to the file imported).
    names: &'a [String],
    /// Nodes errand does not have: (file, line, name), all reported at once.
    unknown: Vec<(Option<String>, u32, String)>,
    actions: &'a [ActionSpec],
    /// What the tree's custom nodes are (`--map`), first map first.
    maps: &'a [NodeMap],
    /// Subtrees being inlined (a cycle is refused).
    stack: Vec<String>,
    /// How names resolve in each subtree being inlined (the main tree's first).
    scopes: Vec<Scope>,
    /// Names scripts assign and mapped nodes write: the mission's blackboard.
    assigned: Vec<String>,
    /// Names read (with the type of the argument that reads them, when known): those nothing
    /// assigns are the mission's parameters.
    read: Vec<(String, Option<&'static str>)>,
    /// Variables and their initial values, from errand's own `errand blackboard` Script.
    blackboard: Vec<(String, String)>,
    /// Outputs of errand's actions (`held`): written, declared by the action.
    written: Vec<String>,
    /// What a map approximated, for the mission's head: (line, text).
    notes: Vec<String>,
    /// How deep the node being imported is, inlined subtrees included.
    depth: usize,
    /// Nodes imported so far, inlined subtrees included.
    count: usize,
}

/// The most nodes a tree may have, its subtrees inlined.
const MAX_NODES: usize = 20_000;

/// The deepest a tree may nest: the mission loader's limit for YAML.
const MAX_DEPTH: usize = 100;

/// How a subtree's ports resolve: BT.CPP gives each `<SubTree>` its own blackboard, remapped to
/// its parent's by the `<SubTree>`'s attributes (or entirely, `_autoremap`); inlined, a port is
/// the parent's variable it is remapped to, the literal it is given, or (neither) a variable of
/// the subtree's own, prefixed with its ID.
#[derive(Debug, Clone, Default)]
struct Scope {
    /// Port → what it is in the parent.
    map: Vec<(String, Resolved)>,
    /// `_autoremap`: every other name is the parent's.
    auto: bool,
    /// The prefix of the subtree's own names (`""`: the main tree's).
    prefix: String,
}

/// The name to put a subtree's own variables under: its ID, as an identifier.
fn prefix_of(id: &str) -> String {
    let mut p: String = id
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { '_' })
        .collect();
    p.push('_');
    p
}

const SKIPPED_ATTRS: &[&str] = &["name", "_skipIf", "ID", "_description"];

/// BT.CPP 4's pre- and post-conditions errand writes as the nodes they mean, outermost first
/// (`_onHalted` has no errand form: halting is not a result).
const CONDITIONS: &[&str] = &[
    "_post",
    "_onFailure",
    "_onSuccess",
    "_while",
    "_failureIf",
    "_successIf",
];

/// BT.CPP's explicit node forms (`<Action ID="SaySomething"/>` is `<SaySomething/>`).
const EXPLICIT: &[&str] = &["Action", "Condition", "Control", "Decorator"];

/// The name `tree --format btcpp` gives the Script that starts the blackboard's variables.
const BLACKBOARD: &str = "errand blackboard";

/// BT.CPP 4 built-ins errand has no node for, and why.
const NO_EQUIVALENT: &[(&str, &str)] = &[
    ("LoopInt", "BT.CPP 4's loop over a queue"),
    ("LoopBool", "BT.CPP 4's loop over a queue"),
    ("LoopDouble", "BT.CPP 4's loop over a queue"),
    ("LoopString", "BT.CPP 4's loop over a queue"),
    (
        "ManualSelector",
        "a selector a person drives from a terminal",
    ),
    ("WasEntryUpdated", "BT.CPP 4's watch on a blackboard entry"),
    (
        "SkipUnlessUpdated",
        "BT.CPP 4's watch on a blackboard entry",
    ),
    ("WaitValueUpdate", "BT.CPP 4's watch on a blackboard entry"),
    ("EntryUpdated", "BT.CPP 4's watch on a blackboard entry"),
];

impl<'a, 'd> Importer<'a, 'd> {
    /// The tree `id`, from the file imported or one it includes.
    fn tree(&self, id: &str) -> Option<Node<'a, 'd>> {
        let docs: &'a [Document<'d>] = self.docs;
        docs.iter().find_map(|d| {
            d.root_element()
                .children()
                .find(|n| n.has_tag_name("BehaviorTree") && n.attribute("ID") == Some(id))
        })
    }

    /// The `<SubTree ID>` model in any file: its ports' defaults.
    fn model(&self, id: &str) -> Option<Node<'a, 'd>> {
        let docs: &'a [Document<'d>] = self.docs;
        docs.iter().find_map(|d| {
            d.root_element()
                .children()
                .filter(|n| n.has_tag_name("TreeNodesModel"))
                .flat_map(|m| m.children())
                .find(|n| n.has_tag_name("SubTree") && n.attribute("ID") == Some(id))
        })
    }

    /// The name of the included file `n` is in (`None`: the file imported).
    fn file_of(&self, n: Node<'a, 'd>) -> Option<String> {
        let k = self
            .docs
            .iter()
            .position(|d| std::ptr::eq(n.document(), d))?;
        (k > 0).then(|| self.names.get(k).cloned()).flatten()
    }

    fn elements<'n>(n: Node<'n, 'd>) -> Vec<Node<'n, 'd>> {
        n.children().filter(Node::is_element).collect()
    }

    fn line(n: Node) -> u32 {
        n.document().text_pos_at(n.range().start).row
    }

    /// What `name` (a port or script name) is where the tree is being inlined now; a name
    /// Rhai reserves (`shared`, `match`) gets a `_` after it.
    fn resolve(&self, name: &str) -> Resolved {
        match self.resolve_raw(name) {
            Resolved::Var(v) if script::reserved(&v) => Resolved::Var(format!("{v}_")),
            r => r,
        }
    }

    fn resolve_raw(&self, name: &str) -> Resolved {
        if let Some(global) = name.strip_prefix('@') {
            return Resolved::Var(global.to_string()); // BT.CPP's root blackboard
        }
        let mut depth = self.scopes.len();
        let name = name.to_string();
        while depth > 0 {
            let Some(s) = self.scopes.get(depth - 1) else {
                break;
            };
            if let Some((_, r)) = s.map.iter().find(|(p, _)| *p == name) {
                return r.clone();
            }
            if !s.auto || depth == 1 {
                return Resolved::Var(format!("{}{name}", s.prefix));
            }
            depth -= 1;
        }
        Resolved::Var(name)
    }

    fn note_read(&mut self, v: &str, ty: Option<&'static str>) {
        if !self.read.iter().any(|(r, _)| r == v) {
            self.read.push((v.to_string(), ty));
        }
    }

    /// A port value as errand writes it: `{name}` is the variable it resolves to (`$name`), a
    /// template keeps `{name}`; anything else is the literal.
    fn value(&mut self, v: &str, ty: Option<&'static str>, template: bool) -> String {
        let Some(name) = v.strip_prefix('{').and_then(|r| r.strip_suffix('}')) else {
            return v.to_string();
        };
        match self.resolve(name) {
            Resolved::Var(x) => {
                self.note_read(&x, ty);
                if template {
                    format!("{{{x}}}")
                } else {
                    format!("${x}")
                }
            }
            Resolved::Lit(t) => t,
        }
    }

    /// A script (or condition) as Rhai, its names resolved and declared.
    fn script(&mut self, n: Node, code: &str) -> Result<String, Refused> {
        let enums: Vec<(String, String)> = self
            .maps
            .iter()
            .flat_map(|m| m.enums.iter().cloned())
            .collect();
        let c = script::to_rhai(code, &mut |name: &str| self.resolve(name), &enums);
        let c = c.map_err(|why| self.at(n, format!("the script {code:?}: {why}")))?;
        for a in c.assigned {
            if !self.assigned.contains(&a) {
                self.assigned.push(a);
            }
        }
        for r in c.read {
            self.note_read(&r, None);
        }
        Ok(c.rhai)
    }

    fn at(&self, n: Node<'a, 'd>, why: String) -> Refused {
        Refused {
            line: Self::line(n),
            why,
            file: self.file_of(n),
        }
    }

    /// The node `n` as YAML lines at `indent` (a list item), inside the nodes its BT.CPP 4
    /// pre- and post-conditions mean.
    fn node(&mut self, n: Node<'a, 'd>, indent: usize, out: &mut String) -> Result<(), Refused> {
        let present: Vec<(&'static str, String)> = CONDITIONS
            .iter()
            .filter_map(|c| n.attribute(*c).map(|v| (*c, v.to_string())))
            .collect();
        // A hostile file nests without end: refused at the node past the limit, before the
        // import's recursion (or the mission loader's) could run out of stack.
        if self.depth >= MAX_DEPTH {
            return refuse(
                n,
                format!(
                    "the tree nests more than {MAX_DEPTH} nodes deep (subtrees inlined); errand imports trees up to that depth"
                ),
            );
        }
        // Subtrees used twice in subtrees used twice … double at each level once inlined.
        self.count += 1;
        if self.count > MAX_NODES {
            return refuse(
                n,
                format!(
                    "the tree is more than {MAX_NODES} nodes with its subtrees inlined; errand imports trees up to that size"
                ),
            );
        }
        self.depth += 1;
        let r = self.wrapped(n, &present, indent, out);
        self.depth -= 1;
        r
    }

    /// `n` inside the shape of its first condition, and so on inwards.
    fn wrapped(
        &mut self,
        n: Node<'a, 'd>,
        conds: &[(&'static str, String)],
        indent: usize,
        out: &mut String,
    ) -> Result<(), Refused> {
        let Some(((which, code), rest)) = conds.split_first() else {
            return self.bare(n, indent, out);
        };
        let pad = " ".repeat(indent);
        let code = self.script(n, code)?;
        let script = format!("script: {}", scalar(&code));
        let inner = indent + 4;
        let ipad = " ".repeat(inner);
        let again = "fail: \"{reason}\"";
        match *which {
            "_onSuccess" => {
                let _ = writeln!(out, "{pad}- sequence:");
                self.wrapped(n, rest, inner, out)?;
                let _ = writeln!(out, "{ipad}- {script}");
            }
            "_onFailure" => {
                let _ = writeln!(out, "{pad}- fallback:");
                self.wrapped(n, rest, inner, out)?;
                let _ = writeln!(
                    out,
                    "{ipad}- sequence:\n{ipad}    - {script}\n{ipad}    - {again}"
                );
            }
            "_post" => {
                let _ = writeln!(out, "{pad}- if_then_else:");
                self.wrapped(n, rest, inner, out)?;
                let _ = writeln!(out, "{ipad}- {script}");
                let _ = writeln!(
                    out,
                    "{ipad}- sequence:\n{ipad}    - {script}\n{ipad}    - {again}"
                );
            }
            "_successIf" => {
                let _ = writeln!(
                    out,
                    "{pad}- fallback:\n{ipad}- condition: {}",
                    scalar(&code)
                );
                self.wrapped(n, rest, inner, out)?;
            }
            "_failureIf" => {
                let _ = writeln!(
                    out,
                    "{pad}- sequence:\n{ipad}- condition: {}",
                    scalar(&format!("!({code})"))
                );
                self.wrapped(n, rest, inner, out)?;
            }
            _ => {
                // `_while`: skipped when false at the start, halted when it turns false.
                let _ = writeln!(
                    out,
                    "{pad}- reactive_sequence:\n{ipad}- condition: {}",
                    scalar(&code)
                );
                self.wrapped(n, rest, inner, out)?;
                let _ = writeln!(out, "{pad}  when: {}", scalar(&code));
            }
        }
        Ok(())
    }

    /// The node `n` itself as YAML lines at `indent`, a list item.
    fn bare(&mut self, n: Node<'a, 'd>, indent: usize, out: &mut String) -> Result<(), Refused> {
        let pad = " ".repeat(indent);
        let tag = match n.tag_name().name() {
            t if EXPLICIT.contains(&t) => n.attribute("ID").unwrap_or(t),
            t => t,
        };
        for a in n.attributes() {
            let ok = matches!(a.name(), "_skipIf" | "_description")
                || CONDITIONS.contains(&a.name())
                || (tag == "SubTree" && a.name() == "_autoremap");
            if a.name().starts_with('_') && !ok {
                return refuse(
                    n,
                    format!(
                        "`{tag}` has `{}`, which errand has no equivalent for",
                        a.name()
                    ),
                );
            }
        }
        let mut head = String::new();
        if let Some(name) = n.attribute("name") {
            let _ = writeln!(head, "{pad}  name: {}", scalar(name));
        }
        if let Some(g) = n.attribute("_skipIf") {
            let cond = match g.strip_prefix("!(").and_then(|r| r.strip_suffix(')')) {
                Some(inner) => inner.to_string(),
                None => format!("!({g})"),
            };
            let cond = self.script(n, &cond)?;
            let _ = writeln!(head, "{pad}  when: {}", scalar(&cond));
        }
        let kids = Self::elements(n);
        let control = |name: &str| -> Option<&'static str> {
            Some(match name {
                "Sequence" => "sequence",
                "Fallback" => "fallback",
                "ReactiveSequence" => "reactive_sequence",
                "ReactiveFallback" => "reactive_fallback",
                "SequenceWithMemory" => "sequence_with_memory",
                "IfThenElse" => "if_then_else",
                "WhileDoElse" => "while_do_else",
                _ => return None,
            })
        };
        let one_child = |this: &mut Self, out: &mut String, at: usize| -> Result<(), Refused> {
            match kids.as_slice() {
                [c] => this.node(*c, at, out),
                _ => refuse(
                    n,
                    format!("`{tag}` needs exactly one child, it has {}", kids.len()),
                ),
            }
        };
        if let Some(done) = self.errand_idiom(n, &kids, indent, out, &head) {
            return done;
        }
        if let Some(kind) = control(tag) {
            if matches!(tag, "IfThenElse" | "WhileDoElse") && !(2..=3).contains(&kids.len()) {
                return refuse(
                    n,
                    format!("`{tag}` needs two or three children, it has {}", kids.len()),
                );
            }
            if kids.is_empty() {
                return refuse(n, format!("`{tag}` needs children"));
            }
            let _ = writeln!(out, "{pad}- {kind}:");
            for c in kids {
                self.node(c, indent + 4, out)?;
            }
            out.push_str(&head);
            return Ok(());
        }
        let deco = |args: String| (args, true);
        let (line, children) = match tag {
            "Parallel" | "ParallelAll" => {
                let count = |v: &str| -> i64 {
                    let k: i64 = v.parse().unwrap_or(1);
                    if k < 0 { kids.len() as i64 + 1 + k } else { k }
                };
                if tag == "ParallelAll" {
                    let f = n.attribute("max_failures").unwrap_or("1");
                    let _ = writeln!(
                        out,
                        "{pad}- parallel_all:\n{pad}    failure: {}\n{pad}    do:",
                        count(f).max(1)
                    );
                } else {
                    let s = n
                        .attribute("success_count")
                        .or(n.attribute("success_threshold"))
                        .unwrap_or("-1");
                    let f = n
                        .attribute("failure_count")
                        .or(n.attribute("failure_threshold"))
                        .unwrap_or("1");
                    let _ = writeln!(
                        out,
                        "{pad}- parallel:\n{pad}    success: {}\n{pad}    failure: {}\n{pad}    do:",
                        count(s),
                        count(f)
                    );
                }
                for c in kids {
                    self.node(c, indent + 6, out)?;
                }
                out.push_str(&head);
                return Ok(());
            }
            "Recovery" => {
                let r = n.attribute("retries").unwrap_or("1");
                let r = self.value(r, Some("int"), false);
                let _ = writeln!(
                    out,
                    "{pad}- recovery:\n{pad}    retries: {}\n{pad}    do:",
                    scalar(&r)
                );
                for c in kids {
                    self.node(c, indent + 6, out)?;
                }
                out.push_str(&head);
                return Ok(());
            }
            "Precondition" => return self.precondition(n, &kids, indent, out, &head),
            t if t.starts_with("Switch") && t[6..].parse::<usize>().is_ok() => {
                return self.switch(n, &kids, indent, out, &head);
            }
            "SetBlackboard" => {
                let (Some(key), Some(v)) = (n.attribute("output_key"), n.attribute("value")) else {
                    return refuse(n, "`SetBlackboard` needs `output_key` and `value`".into());
                };
                let key = key.trim_start_matches('{').trim_end_matches('}');
                let Resolved::Var(key) = self.resolve(key) else {
                    return refuse(
                        n,
                        format!(
                            "`SetBlackboard` writes `{key}`, which its `<SubTree>` gives as a value"
                        ),
                    );
                };
                if !self.assigned.contains(&key) {
                    self.assigned.push(key.clone());
                }
                let rhs = match v.strip_prefix('{').and_then(|r| r.strip_suffix('}')) {
                    Some(_) => self
                        .value(v, None, false)
                        .trim_start_matches('$')
                        .to_string(),
                    None => script::rhai_literal(v),
                };
                (
                    format!("script: {}", scalar(&format!("{key} = {rhs}"))),
                    false,
                )
            }
            "UnsetBlackboard" => {
                let Some(key) = n.attribute("key") else {
                    return refuse(n, "`UnsetBlackboard` needs `key`".into());
                };
                let Resolved::Var(key) =
                    self.resolve(key.trim_start_matches('{').trim_end_matches('}'))
                else {
                    return refuse(n, "`UnsetBlackboard` names a value, not an entry".into());
                };
                if !self.assigned.contains(&key) {
                    self.assigned.push(key.clone());
                }
                (format!("script: {}", scalar(&format!("{key} = ()"))), false)
            }
            "RunOnce" => deco(format!(
                "run_once:\n{pad}    then_skip: {}",
                n.attribute("then_skip").unwrap_or("true")
            )),
            "Inverter" => deco("invert:".into()),
            "ForceSuccess" => deco("force_success:".into()),
            "ForceFailure" => deco("force_failure:".into()),
            "RetryUntilSuccessful" | "RetryUntilSuccesful" => {
                let v = self.value(
                    n.attribute("num_attempts").unwrap_or("1"),
                    Some("int"),
                    false,
                );
                deco(format!("retry:\n{pad}    times: {v}"))
            }
            "Repeat" => {
                let v = self.value(n.attribute("num_cycles").unwrap_or("1"), Some("int"), false);
                deco(format!("repeat:\n{pad}    times: {v}"))
            }
            "Timeout" => match n.attribute("msec").and_then(millis) {
                Some(t) => deco(format!("timeout:\n{pad}    after: {}", scalar(&t))),
                None => return refuse(n, "`Timeout` needs `msec`".into()),
            },
            "Delay" => match n.attribute("delay_msec").and_then(millis) {
                Some(t) => deco(format!("delay:\n{pad}    for: {}", scalar(&t))),
                None => return refuse(n, "`Delay` needs `delay_msec`".into()),
            },
            "KeepRunningUntilFailure" => {
                let _ = writeln!(
                    out,
                    "{pad}- force_failure:\n{pad}    repeat:\n{pad}      until: failure\n{pad}      do:"
                );
                let mut inner = String::new();
                one_child(self, &mut inner, indent + 8)?;
                out.push_str(&as_value(&inner, indent + 8));
                out.push_str(&head);
                return Ok(());
            }
            "Sleep" => match n.attribute("msec").and_then(millis) {
                Some(t) => (format!("wait: {}", scalar(&t)), false),
                None => return refuse(n, "`Sleep` needs `msec`".into()),
            },
            "AlwaysSuccess" => ("wait: 0s".into(), false),
            "AlwaysFailure" => ("fail: \"AlwaysFailure\"".into(), false),
            "Script" | "ScriptCondition" => {
                let code = n.attribute("code").unwrap_or("");
                let rhai = self.script(n, code)?;
                let kind = if tag == "Script" {
                    "script"
                } else {
                    "condition"
                };
                (format!("{kind}: {}", scalar(&rhai)), false)
            }
            "SubTree" => return self.subtree(n, indent, out),
            "Log" => {
                let msg = n.attribute("message").unwrap_or("");
                (format!("log: {}", scalar(msg)), false)
            }
            "Fail" => (
                format!(
                    "fail: {}",
                    scalar(n.attribute("reason").unwrap_or("failed"))
                ),
                false,
            ),
            other
                if self
                    .mapped(other)
                    .is_some_and(|(_, m)| m.to == "unsupported") =>
            {
                let file = self.file_of(n);
                self.unknown.push((file, Self::line(n), other.to_string()));
                return Ok(());
            }
            other if self.mapped(other).is_some() => {
                return self.mapped_node(n, other, &kids, indent, out, &head);
            }
            // (A name like one of errand's own nodes, Nav2's `Wait`, is a custom node too.)
            other if self.actions.iter().all(|a| a.name != other) => {
                // Listed with every other one at the end; the rest of the tree is still read.
                let file = self.file_of(n);
                self.unknown.push((file, Self::line(n), other.to_string()));
                // An unknown node with children (a custom control): its children are read too.
                for c in kids {
                    let mut ignored = String::new();
                    self.node(c, indent + 4, &mut ignored)?;
                }
                return Ok(());
            }
            other => (self.action_line(n, other)?, false),
        };
        let _ = writeln!(out, "{pad}- {line}");
        if children {
            let _ = writeln!(out, "{pad}    do:");
            let mut inner = String::new();
            one_child(self, &mut inner, indent + 6)?;
            // `do:` takes one node, not a list of one.
            out.push_str(&as_value(&inner, indent + 6));
        } else if !kids.is_empty() {
            return refuse(n, format!("`{tag}` takes no children"));
        }
        out.push_str(&head);
        Ok(())
    }

    /// What a map says `id` is, the first map that names it.
    fn mapped(&self, id: &str) -> Option<(&'a NodeMap, &'a Mapped)> {
        let maps: &'a [NodeMap] = self.maps;
        maps.iter().find_map(|m| m.get(id).map(|x| (m, x)))
    }

    /// A custom node the map names, as the errand node it becomes.
    fn mapped_node(
        &mut self,
        n: Node<'a, 'd>,
        tag: &str,
        kids: &[Node<'a, 'd>],
        indent: usize,
        out: &mut String,
        head: &str,
    ) -> Result<(), Refused> {
        let pad = " ".repeat(indent);
        let Some((map, m)) = self.mapped(tag) else {
            return refuse(n, format!("`{tag}` is not in the map"));
        };
        let (spec_args, is_action): (Vec<crate::bt::vocabulary::ArgSpec>, bool) =
            match (builtin(&m.to), self.actions.iter().find(|a| a.name == m.to)) {
                (Some(b), _) => (b.args.to_vec(), false),
                (_, Some(a)) => (a.args.to_vec(), true),
                _ => (Vec::new(), false),
            };
        let _ = is_action;
        match (m.children, kids.len()) {
            (Children::None, 0) | (Children::One, 1) => {}
            (Children::Many, k) if k > 0 => {}
            (want, k) => {
                let want = match want {
                    Children::None => "no children".to_string(),
                    Children::One => "one child".to_string(),
                    Children::Many => "children".to_string(),
                };
                return refuse(
                    n,
                    format!(
                        "`{tag}` has {k} {}, but {} maps it to `{}`, which takes {want}",
                        if k == 1 { "child" } else { "children" },
                        map.name,
                        m.to
                    ),
                );
            }
        }
        // Its attributes, as the errand node's arguments.
        let mut args: Vec<(String, String)> = Vec::new();
        for a in n.attributes() {
            let name = a.name();
            if SKIPPED_ATTRS.contains(&name) || name.starts_with('_') {
                continue;
            }
            if m.ignore.iter().any(|i| i == name) {
                continue;
            }
            if m.outputs.iter().any(|o| o == name) {
                let v = a.value().trim_start_matches('{').trim_end_matches('}');
                if let Resolved::Var(x) = self.resolve(v)
                    && !self.assigned.contains(&x)
                {
                    self.assigned.push(x);
                }
                continue;
            }
            let Some(p) = m.ports.iter().find(|p| p.from == name) else {
                return refuse(
                    n,
                    format!(
                        "`{tag}` has the port `{name}`, which {} does not map: list it under the node's `ports:` or `ignore:`",
                        map.name
                    ),
                );
            };
            let spec = spec_args.iter().find(|s| s.name == p.to);
            let ty = spec.and_then(|s| s.ty.value_type()).map(|t| t.name());
            let template = spec.is_some_and(|s| matches!(s.ty, crate::bt::ArgType::Template));
            let raw = a.value();
            let v = if raw.starts_with('{') {
                let v = self.value(raw, ty, template);
                scalar(&v)
            } else {
                match p.unit {
                    Unit::Same if p.add != 0 => match raw.trim().parse::<i64>() {
                        Ok(k) => (k + p.add).to_string(),
                        Err(_) => {
                            return refuse(
                                n,
                                format!("`{tag}`'s `{name}` {raw:?} is not a whole number"),
                            );
                        }
                    },
                    Unit::Same if template => scalar(raw),
                    Unit::Same => match spec.map(|s| s.ty) {
                        Some(crate::bt::ArgType::Value(crate::bt::ValueType::Bool))
                            if matches!(raw, "true" | "false") =>
                        {
                            raw.to_string()
                        }
                        _ => scalar(raw),
                    },
                    Unit::Seconds | Unit::Millis => match raw.trim().parse::<f64>() {
                        Ok(x) => scalar(&format!(
                            "{x}{}",
                            if p.unit == Unit::Seconds { "s" } else { "ms" }
                        )),
                        Err(_) => {
                            return refuse(
                                n,
                                format!("`{tag}`'s `{name}` {raw:?} is not a number"),
                            );
                        }
                    },
                    Unit::Pose => {
                        let parts: Vec<Result<f64, _>> =
                            raw.split(';').map(|x| x.trim().parse::<f64>()).collect();
                        match parts.as_slice() {
                            [Ok(x), Ok(y), Ok(t)] => format!("[{x}, {y}, {t}]"),
                            _ => {
                                return refuse(
                                    n,
                                    format!("`{tag}`'s `{name}` {raw:?} is not a pose `x;y;theta`"),
                                );
                            }
                        }
                    }
                }
            };
            args.retain(|(k, _)| *k != p.to);
            args.push((p.to.clone(), v));
        }
        for (k, v) in &m.args {
            if !args.iter().any(|(a, _)| a == k) {
                args.push((k.clone(), v.clone()));
            }
        }
        // The node's name says what it was and what the map made of it.
        let shown = n.attribute("name").unwrap_or(tag);
        let label = match &m.why {
            Some(why) => format!("{shown} ({}: {why})", map.name),
            None if shown != tag => format!("{shown} ({tag})"),
            None => tag.to_string(),
        };
        let mut own_head = format!("{pad}  name: {}\n", scalar(&label));
        // Only the `when:` of the original head: its name is in the label.
        for l in head.lines() {
            if l.trim_start().starts_with("when:") {
                own_head.push_str(l);
                own_head.push('\n');
            }
        }
        let line = Self::line(n);
        if let Some(why) = &m.why {
            self.notes.push(format!(
                "line {line}: `{tag}` {}: {why}",
                if m.to == "succeed" {
                    "succeeds".to_string()
                } else {
                    format!("→ `{}`", m.to)
                }
            ));
        }
        let body = |args: &[(String, String)]| -> String {
            args.iter()
                .map(|(k, v)| format!("{k}: {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        match m.to.as_str() {
            "pass" => {
                let [c] = kids else {
                    unreachable!("checked above")
                };
                // Its child in its place; a `_skipIf` on it stays, on a sequence of one.
                if head.contains("when:") {
                    let _ = writeln!(out, "{pad}- sequence:");
                    self.node(*c, indent + 4, out)?;
                    out.push_str(&own_head);
                    return Ok(());
                }
                return self.node(*c, indent, out);
            }
            "succeed" => {
                let _ = writeln!(out, "{pad}- wait: 0s");
            }
            to => match m.children {
                Children::None => {
                    let _ = writeln!(out, "{pad}- {to}: {{ {} }}", body(&args));
                }
                Children::One => {
                    let _ = writeln!(out, "{pad}- {to}:");
                    for (k, v) in &args {
                        let _ = writeln!(out, "{pad}    {k}: {v}");
                    }
                    let _ = writeln!(out, "{pad}    do:");
                    let mut inner = String::new();
                    if let Some(c) = kids.first() {
                        self.node(*c, indent + 6, &mut inner)?;
                    }
                    out.push_str(&as_value(&inner, indent + 6));
                }
                Children::Many => {
                    let _ = writeln!(out, "{pad}- {to}:");
                    let at = if args.is_empty() {
                        indent + 4
                    } else {
                        for (k, v) in &args {
                            let _ = writeln!(out, "{pad}    {k}: {v}");
                        }
                        let _ = writeln!(out, "{pad}    do:");
                        indent + 6
                    };
                    for c in kids {
                        self.node(*c, at, out)?;
                    }
                }
            },
        }
        out.push_str(&own_head);
        Ok(())
    }

    /// `<Precondition if else>`: the child, run when `if` holds; otherwise `else` (FAILURE,
    /// SUCCESS or SKIPPED).
    fn precondition(
        &mut self,
        n: Node<'a, 'd>,
        kids: &[Node<'a, 'd>],
        indent: usize,
        out: &mut String,
        head: &str,
    ) -> Result<(), Refused> {
        let pad = " ".repeat(indent);
        let [child] = kids else {
            return refuse(
                n,
                format!(
                    "`Precondition` needs exactly one child, it has {}",
                    kids.len()
                ),
            );
        };
        let Some(cond) = n.attribute("if") else {
            return refuse(n, "`Precondition` needs `if`".into());
        };
        let cond = self.script(n, cond)?;
        match n.attribute("else").unwrap_or("FAILURE") {
            "FAILURE" => {
                let _ = writeln!(
                    out,
                    "{pad}- sequence:\n{pad}    - condition: {}",
                    scalar(&cond)
                );
                self.node(*child, indent + 4, out)?;
            }
            "SUCCESS" => {
                let _ = writeln!(
                    out,
                    "{pad}- fallback:\n{pad}    - condition: {}",
                    scalar(&format!("!({cond})"))
                );
                self.node(*child, indent + 4, out)?;
            }
            "SKIPPED" => {
                let _ = writeln!(out, "{pad}- sequence:");
                self.node(*child, indent + 4, out)?;
                let _ = writeln!(out, "{pad}  when: {}", scalar(&cond));
                if head.contains("when:") {
                    return refuse(
                        n,
                        "`Precondition` with both `_skipIf` and `else=\"SKIPPED\"`".into(),
                    );
                }
            }
            other => {
                return refuse(
                    n,
                    format!(
                        "`Precondition else=\"{other}\"`: errand takes FAILURE, SUCCESS or SKIPPED"
                    ),
                );
            }
        }
        out.push_str(head);
        Ok(())
    }

    /// `<SwitchN variable case_1 … case_N>`: the first case equal to the variable, asked every
    /// tick (a changed variable halts the running case), else the last child: nested
    /// `while_do_else`s.
    fn switch(
        &mut self,
        n: Node<'a, 'd>,
        kids: &[Node<'a, 'd>],
        indent: usize,
        out: &mut String,
        head: &str,
    ) -> Result<(), Refused> {
        let tag = n.tag_name().name();
        let k: usize = tag[6..].parse().unwrap_or(0);
        if k == 0 || kids.len() != k + 1 {
            return refuse(
                n,
                format!(
                    "`{tag}` needs {} children ({k} cases and the default), it has {}",
                    k + 1,
                    kids.len()
                ),
            );
        }
        let Some(var) = n.attribute("variable") else {
            return refuse(n, format!("`{tag}` needs `variable`"));
        };
        let text = |this: &mut Self, v: &str| match v
            .strip_prefix('{')
            .and_then(|r| r.strip_suffix('}'))
        {
            Some(_) => format!(
                "{}.to_string()",
                this.value(v, None, false).trim_start_matches('$')
            ),
            None => serde_json::Value::from(v).to_string(),
        };
        let subject = text(self, var);
        let mut cases = Vec::new();
        for i in 1..=k {
            let Some(c) = n.attribute(format!("case_{i}").as_str()) else {
                return refuse(n, format!("`{tag}` needs `case_{i}`"));
            };
            cases.push(format!("{subject} == {}", text(self, c)));
        }
        self.switch_chain(&cases, kids, indent, out)?;
        out.push_str(head);
        Ok(())
    }

    /// One case of a switch and, as its else, the rest.
    fn switch_chain(
        &mut self,
        cases: &[String],
        kids: &[Node<'a, 'd>],
        at: usize,
        out: &mut String,
    ) -> Result<(), Refused> {
        let pad = " ".repeat(at);
        let (Some((case, later)), Some((kid, rest))) = (cases.split_first(), kids.split_first())
        else {
            return Ok(());
        };
        let _ = writeln!(
            out,
            "{pad}- while_do_else:\n{pad}    - condition: {}",
            scalar(case)
        );
        self.node(*kid, at + 4, out)?;
        match rest.first() {
            Some(default) if later.is_empty() => self.node(*default, at + 4, out),
            _ => self.switch_chain(later, rest, at + 4, out),
        }
    }

    /// What errand itself writes into BehaviorTree.CPP XML, read back as it was: the blackboard
    /// ahead of the root, `repeat: { until: failure }`, a `$duration` turned into milliseconds.
    /// `None`: `n` is none of them.
    fn errand_idiom(
        &mut self,
        n: Node<'a, 'd>,
        kids: &[Node<'a, 'd>],
        indent: usize,
        out: &mut String,
        head: &str,
    ) -> Option<Result<(), Refused>> {
        let tag = n.tag_name().name();
        let pad = " ".repeat(indent);
        // errand's blackboard ahead of the root: declarations, read back by `btcpp`.
        if tag == "Sequence"
            && let [script, inner] = kids
            && script.has_tag_name("Script")
            && script.attribute("name") == Some(BLACKBOARD)
        {
            for stmt in script.attribute("code").unwrap_or("").split(';') {
                if let Some((k, v)) = stmt.split_once(":=") {
                    self.blackboard
                        .push((k.trim().to_string(), v.trim().to_string()));
                }
            }
            return Some(self.node(*inner, indent, out));
        }
        // `repeat: { until: failure }`: succeeds when its child fails, as errand writes it.
        if tag == "ForceSuccess"
            && let [keep] = kids
            && keep.has_tag_name("KeepRunningUntilFailure")
            && keep.attributes().len() == 0
        {
            let inner_kids = Self::elements(*keep);
            let [child] = inner_kids.as_slice() else {
                return Some(refuse(
                    *keep,
                    "`KeepRunningUntilFailure` needs exactly one child".into(),
                ));
            };
            let _ = writeln!(out, "{pad}- repeat:\n{pad}    until: failure\n{pad}    do:");
            let mut inner = String::new();
            if let Err(e) = self.node(*child, indent + 6, &mut inner) {
                return Some(Err(e));
            }
            out.push_str(&as_value(&inner, indent + 6));
            out.push_str(head);
            return Some(Ok(()));
        }
        // errand's own conversion of a `$duration` to milliseconds, written back as it was.
        if tag == "Sequence"
            && let [script, inner] = kids
            && script.has_tag_name("Script")
            && script
                .attribute("code")
                .is_some_and(|c| c.split(';').all(|p| p.contains("_msec := ")))
        {
            return Some(self.node(*inner, indent, out));
        }
        None
    }

    /// `<SubTree ID>`: the tree it names, inlined; its ports remapped as its attributes say
    /// (`port="{parent_name}"`, `port="literal"`, `_autoremap`), its own names prefixed.
    fn subtree(&mut self, n: Node<'a, 'd>, indent: usize, out: &mut String) -> Result<(), Refused> {
        let id = n.attribute("ID").unwrap_or("");
        if self.stack.iter().any(|s| s == id) {
            return refuse(n, format!("`SubTree {id}` includes itself"));
        }
        let Some(t) = self.tree(id) else {
            return refuse(
                n,
                format!(
                    "there is no `<BehaviorTree ID=\"{id}\">` in this file or the files it includes"
                ),
            );
        };
        let roots = Self::elements(t);
        let [root] = roots.as_slice() else {
            return refuse(t, format!("`{id}` must have one root node"));
        };
        // Its ports, resolved where the `<SubTree>` is; then the model's defaults for the rest.
        let mut scope = Scope {
            auto: n.attribute("_autoremap") == Some("true"),
            prefix: format!(
                "{}{}",
                self.scopes.last().map_or("", |s| s.prefix.as_str()),
                prefix_of(id)
            ),
            map: Vec::new(),
        };
        let remap =
            |this: &Self, v: &str| match v.strip_prefix('{').and_then(|r| r.strip_suffix('}')) {
                Some("=") => None,
                Some(name) => Some(this.resolve(name)),
                None => Some(Resolved::Lit(v.to_string())),
            };
        for a in n.attributes() {
            if SKIPPED_ATTRS.contains(&a.name()) || a.name().starts_with('_') {
                continue;
            }
            // `port="{=}"`: the parent's entry of the same name.
            let r = remap(self, a.value()).unwrap_or_else(|| self.resolve(a.name()));
            if let Resolved::Var(v) = &r {
                self.note_read(v, None);
            }
            scope.map.push((a.name().to_string(), r));
        }
        if let Some(model) = self.model(id) {
            for p in model.children().filter(Node::is_element) {
                let (Some(name), Some(d)) = (p.attribute("name"), p.attribute("default")) else {
                    continue;
                };
                if scope.map.iter().any(|(k, _)| k == name) {
                    continue;
                }
                if let Some(r) = remap(self, d) {
                    scope.map.push((name.to_string(), r));
                }
            }
        }
        self.stack.push(id.to_string());
        self.scopes.push(scope);
        let file = self.file_of(t);
        let r = self.node(*root, indent, out).map_err(|mut e| {
            if e.file.is_none() {
                e.file.clone_from(&file);
            }
            e
        });
        self.scopes.pop();
        self.stack.pop();
        r
    }

    /// An errand action written as BehaviorTree.CPP writes it: `NAME: { arg: value, ... }`.
    fn action_line(&mut self, n: Node<'a, 'd>, other: &str) -> Result<String, Refused> {
        match self.actions.iter().find(|a| a.name == other) {
            Some(spec) => {
                let mut args = Vec::new();
                for a in n.attributes() {
                    if SKIPPED_ATTRS.contains(&a.name()) {
                        continue;
                    }
                    if spec.outputs.iter().any(|o| o.name == a.name()) {
                        // An output port: the blackboard entry of its name, which the action
                        // declares itself.
                        self.written.push(a.name().to_string());
                        continue;
                    }
                    let Some(arg) = spec.args.iter().find(|x| x.name == a.name()) else {
                        return refuse(n, format!("`{other}` has no argument `{}`", a.name()));
                    };
                    // A yes/no port is `true`/`false` in BT.CPP's text: a YAML bool here.
                    let yes_no = matches!(
                        arg.ty,
                        crate::bt::ArgType::Value(crate::bt::ValueType::Bool)
                    ) && matches!(a.value(), "true" | "false");
                    let ty = arg.ty.value_type().map(|t| t.name());
                    let v = if yes_no {
                        a.value().to_string()
                    } else {
                        let v = self.value(a.value(), ty, false);
                        scalar(&v)
                    };
                    args.push(format!("{}: {v}", a.name()));
                }
                Ok(format!("{other}: {{ {} }}", args.join(", ")))
            }
            None if builtin(&other.to_lowercase()).is_some() => refuse(
                n,
                format!(
                    "`{other}` is not written as BehaviorTree.CPP writes errand's `{}`",
                    other.to_lowercase()
                ),
            ),
            None => {
                let names: Vec<&str> = self.actions.iter().map(|a| a.name).collect();
                refuse(
                    n,
                    format!(
                        "`{other}` is not a node errand has (its actions: {})",
                        names.join(", ")
                    ),
                )
            }
        }
    }
}

/// How a tree is imported.
#[derive(Debug, Clone, Copy, Default)]
pub struct Options<'o> {
    /// The file the XML was read from: its `<include path>`s are relative to it.
    pub path: Option<&'o Path>,
    /// The tree to import (`--tree ID`), when the file holds several.
    pub tree: Option<&'o str>,
    /// What its custom nodes are (`--map`), first map first.
    pub maps: &'o [NodeMap],
    /// Files of more trees, read as if included (`--include`: what a program registers with
    /// `registerBehaviorTreeFromFile`).
    pub extra: &'o [PathBuf],
}

/// The XML as BehaviorTree.CPP's parser (tinyxml2) reads it: a `&` that starts no entity
/// (`a && b` in a script, as BT.CPP's own examples write it) is a `&`.
fn lenient(xml: &str) -> std::borrow::Cow<'_, str> {
    if !xml.contains('&') {
        return xml.into();
    }
    let mut out = String::with_capacity(xml.len() + 16);
    let mut rest = xml;
    while let Some(k) = rest.find('&') {
        out.push_str(&rest[..k]);
        let after = &rest[k + 1..];
        let entity = after.find(';').is_some_and(|e| {
            let name = &after[..e];
            matches!(name, "amp" | "lt" | "gt" | "quot" | "apos")
                || (name.starts_with('#')
                    && name.len() > 1
                    && name[1..]
                        .trim_start_matches('x')
                        .chars()
                        .all(|c| c.is_ascii_hexdigit()))
        });
        out.push_str(if entity { "&" } else { "&amp;" });
        rest = after;
    }
    out.push_str(rest);
    out.into()
}

/// The mission (YAML text) for the BehaviorTree.CPP XML `xml`, named after its main tree.
pub fn btcpp(xml: &str, actions: &[ActionSpec]) -> Result<String, Refused> {
    btcpp_with(xml, actions, Options::default())
}

/// How deep elements may nest in a file read: far past any tree a person writes, well inside
/// what the XML parser's recursion survives.
const MAX_XML_DEPTH: usize = 1000;

/// `text` as an XML document; a file nesting deeper than [`MAX_XML_DEPTH`] is refused at the
/// line where it does, before it is parsed.
fn parse(text: &str, file: Option<String>) -> Result<Document<'_>, Refused> {
    if let Some(line) = too_deep(text) {
        return Err(Refused {
            line,
            why: format!(
                "elements nest more than {MAX_XML_DEPTH} deep here; errand reads trees up to that depth"
            ),
            file,
        });
    }
    Document::parse(text).map_err(|e| not_xml(&e, file))
}

/// The line where elements first nest past [`MAX_XML_DEPTH`]: a scan of tags (quotes,
/// comments, CDATA and processing instructions skipped), not a parse.
fn too_deep(text: &str) -> Option<u32> {
    let b = text.as_bytes();
    let (mut i, mut depth, mut line) = (0usize, 0usize, 1u32);
    let skip_to = |from: usize, end: &[u8]| -> usize {
        b.get(from..)
            .and_then(|rest| rest.windows(end.len()).position(|w| w == end))
            .map_or(b.len(), |k| from + k + end.len())
    };
    while let Some(&c) = b.get(i) {
        match c {
            b'\n' => {
                line += 1;
                i += 1;
            }
            b'<' if b.get(i + 1..i + 4) == Some(b"!--") => i = skip_to(i + 4, b"-->"),
            b'<' if b.get(i + 1..i + 9) == Some(b"![CDATA[") => i = skip_to(i + 9, b"]]>"),
            b'<' if matches!(b.get(i + 1), Some(b'?' | b'!')) => i = skip_to(i + 2, b">"),
            b'<' if b.get(i + 1) == Some(&b'/') => {
                depth = depth.saturating_sub(1);
                i = skip_to(i + 2, b">");
            }
            b'<' => {
                // An opening tag: to its `>`, past quoted attribute values.
                let mut k = i + 1;
                let mut quote = None;
                while let Some(&d) = b.get(k) {
                    match (quote, d) {
                        (None, b'"' | b'\'') => quote = Some(d),
                        (Some(q), _) if d == q => quote = None,
                        (None, b'>') => break,
                        (_, b'\n') => line += 1,
                        _ => {}
                    }
                    k += 1;
                }
                if b.get(k.wrapping_sub(1)) != Some(&b'/') {
                    depth += 1;
                    if depth > MAX_XML_DEPTH {
                        return Some(line);
                    }
                }
                i = k + 1;
            }
            _ => i += 1,
        }
    }
    None
}

fn not_xml(e: &roxmltree::Error, file: Option<String>) -> Refused {
    Refused {
        line: e.pos().row,
        why: format!("not XML: {e}"),
        file,
    }
}

/// Every file `text` (at `path`) includes, and they include, each once, in the order met:
/// (path, name as shown, text).
fn includes(
    text: &str,
    path: &Path,
    base: &Path,
    out: &mut Vec<(PathBuf, String, String)>,
) -> Result<(), Refused> {
    let here = (out.len() > 1)
        .then(|| out.last().map(|o| o.1.clone()))
        .flatten();
    let doc = parse(text, here.clone())?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let found: Vec<(u32, Option<String>, Option<String>)> = doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("include"))
        .map(|n| {
            (
                doc.text_pos_at(n.range().start).row,
                n.attribute("path").map(str::to_string),
                n.attribute("ros_pkg").map(str::to_string),
            )
        })
        .collect();
    for (line, inc, pkg) in found {
        let at = |why: String| Refused {
            line,
            why,
            file: here.clone(),
        };
        if let Some(pkg) = pkg {
            return Err(at(format!(
                "`<include ros_pkg=\"{pkg}\">` needs a ROS installation to find the package; write the file's path instead"
            )));
        }
        let Some(inc) = inc else {
            return Err(at("`<include>` needs `path`".into()));
        };
        let p = dir.join(&inc);
        if let Err(o) = crate::diag::inside(&p, base) {
            return Err(at(format!(
                "`<include path=\"{inc}\">`: {o} (--allow-outside follows it)"
            )));
        }
        let real = std::fs::canonicalize(&p).map_err(|e| {
            at(format!(
                "`<include path=\"{inc}\">`: cannot read {}: {e}",
                p.display()
            ))
        })?;
        if out.iter().any(|(q, ..)| *q == real) {
            continue; // included already (a file that includes its includer, too)
        }
        let name = real
            .strip_prefix(base)
            .map_or_else(|_| real.display().to_string(), |r| r.display().to_string());
        let file = crate::diag::read_text(&p, &name, "import::read", "an included tree")
            .map_err(|d| at(d.message.clone()))?;
        let t = lenient(file.text()).into_owned();
        out.push((real.clone(), name, t.clone()));
        includes(&t, &real, base, out)?;
    }
    Ok(())
}

/// [`btcpp`], with the file's includes followed and the tree chosen.
pub fn btcpp_with(xml: &str, actions: &[ActionSpec], opts: Options<'_>) -> Result<String, Refused> {
    let xml = lenient(xml);
    let xml: &str = &xml;
    let doc = parse(xml, None)?;
    // The files it includes, read first: every tree in them may be a `SubTree`.
    let mut sources: Vec<(PathBuf, String, String)> = Vec::new();
    let has_includes = doc
        .root_element()
        .children()
        .any(|n| n.has_tag_name("include"));
    if has_includes || !opts.extra.is_empty() {
        let Some(path) = opts.path else {
            return refuse(
                doc.root_element(),
                "`<include>` needs the file's path: import the file itself".into(),
            );
        };
        let real = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        let base = real.parent().unwrap_or(Path::new(".")).to_path_buf();
        sources.push((real.clone(), String::new(), xml.to_string()));
        includes(xml, &real, &base, &mut sources)?;
        for extra in opts.extra {
            let real = std::fs::canonicalize(extra).map_err(|e| Refused {
                line: 0,
                why: format!("--include {}: {e}", extra.display()),
                file: None,
            })?;
            if sources.iter().any(|(q, ..)| *q == real) {
                continue;
            }
            let name = extra.display().to_string();
            let file =
                crate::diag::read_text(extra, &name, "import::read", "a tree").map_err(|d| {
                    Refused {
                        line: 0,
                        why: d.message.clone(),
                        file: None,
                    }
                })?;
            let t = lenient(file.text()).into_owned();
            sources.push((real.clone(), name, t.clone()));
            let dir = real.parent().unwrap_or(Path::new(".")).to_path_buf();
            includes(&t, &real, &dir, &mut sources)?;
        }
    }
    let mut docs = vec![doc];
    for (_, name, text) in sources.iter().skip(1) {
        docs.push(parse(text, Some(name.clone()))?);
    }
    let mut names = vec![String::new()];
    names.extend(sources.iter().skip(1).map(|s| s.1.clone()));
    let Some(doc) = docs.first() else {
        return Err(Refused {
            line: 0,
            why: "nothing to import".into(),
            file: None,
        });
    };
    let root = doc.root_element();
    if !root.has_tag_name("root") {
        return refuse(
            root,
            "a BehaviorTree.CPP file has `<root>` at the top".into(),
        );
    }
    if let Some(f) = root.attribute("BTCPP_format")
        && f != "4"
    {
        return refuse(root, format!("BTCPP_format {f}: errand reads format 4"));
    }
    let trees: Vec<Node> = root
        .children()
        .filter(|n| n.has_tag_name("BehaviorTree"))
        .collect();
    let all: Vec<Node> = docs
        .iter()
        .flat_map(|d| d.root_element().children())
        .filter(|n| n.has_tag_name("BehaviorTree"))
        .collect();
    let ids = |ts: &[Node]| -> String {
        ts.iter()
            .filter_map(|t| t.attribute("ID"))
            .map(|i| format!("`{i}`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let by_id = |id: &str| all.iter().find(|t| t.attribute("ID") == Some(id)).copied();
    let main = match (opts.tree, root.attribute("main_tree_to_execute")) {
        (Some(id), _) => match by_id(id) {
            Some(t) => Some(t),
            None => {
                return refuse(
                    root,
                    format!("--tree {id}: no such tree; there are {}", ids(&all)),
                );
            }
        },
        (None, Some(id)) => by_id(id),
        (None, None) if trees.len() == 1 => trees.first().copied(),
        (None, None) => {
            // The one tree no tree uses as a `SubTree` (BT.CPP asks for `main_tree_to_execute`
            // here; errand takes the tree that can only be the main one), or `MainTree`.
            let used = |id: &str| {
                all.iter().any(|t| {
                    t.descendants()
                        .any(|d| d.has_tag_name("SubTree") && d.attribute("ID") == Some(id))
                })
            };
            let tops: Vec<Node> = trees
                .iter()
                .filter(|t| !t.attribute("ID").is_some_and(used))
                .copied()
                .collect();
            match tops.as_slice() {
                [only] => Some(*only),
                _ => trees
                    .iter()
                    .find(|t| t.attribute("ID") == Some("MainTree"))
                    .copied(),
            }
        }
    };
    let Some(main) = main else {
        return refuse(
            root,
            format!(
                "which tree is the mission? this file has {} and no `main_tree_to_execute`: `--tree ID` chooses",
                ids(&trees)
            ),
        );
    };
    let id = main.attribute("ID").unwrap_or("imported").to_string();
    let tops = Importer::elements(main);
    let [top] = tops.as_slice() else {
        return refuse(main, format!("`{id}` must have one root node"));
    };
    let mut im = Importer {
        docs: &docs,
        names: &names,
        unknown: Vec::new(),
        actions,
        maps: opts.maps,
        stack: vec![id.clone()],
        scopes: vec![Scope::default()],
        assigned: Vec::new(),
        read: Vec::new(),
        blackboard: Vec::new(),
        written: Vec::new(),
        notes: Vec::new(),
        depth: 0,
        count: 0,
    };
    let mut body = String::new();
    im.node(*top, 2, &mut body)?;
    if let Some((file, line, _)) = im.unknown.first().cloned() {
        let mut names: Vec<&str> = im.unknown.iter().map(|(_, _, n)| n.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        let places: Vec<String> = im
            .unknown
            .iter()
            .map(|(f, l, n)| {
                let why = NO_EQUIVALENT
                    .iter()
                    .find(|(b, _)| b == n)
                    .map(|(_, w)| format!(": {w}, which errand has no node for"))
                    .or_else(|| {
                        opts.maps.iter().find_map(|m| {
                            m.get(n).filter(|x| x.to == "unsupported").map(|x| {
                                format!(": {}", x.why.as_deref().unwrap_or("no errand node"))
                            })
                        })
                    })
                    .unwrap_or_default();
                match f {
                    Some(f) => format!("`{n}` ({f}:{l}{why})"),
                    None => format!("`{n}` (line {l}{why})"),
                }
            })
            .collect();
        let theirs: Vec<&str> = actions.iter().map(|a| a.name).collect();
        return Err(Refused {
            line,
            why: format!(
                "{} errand does not have: {} (errand's actions: {})",
                if names.len() == 1 {
                    "a node".to_string()
                } else {
                    format!("{} nodes", names.len())
                },
                places.join(", "),
                theirs.join(", ")
            ),
            file,
        });
    }
    // The root is one node under `tree:`, not a list item.
    let body = as_value(&body, 2);
    let body: String = body
        .lines()
        .map(|l| l.strip_prefix("  ").unwrap_or(l))
        .map(|l| format!("  {l}\n"))
        .collect();
    let mut out = String::new();
    if !im.notes.is_empty() {
        let maps: Vec<&str> = opts.maps.iter().map(|m| m.name.as_str()).collect();
        let _ = writeln!(
            out,
            "# Imported with the map{} {}; what it approximated:",
            if maps.len() == 1 { "" } else { "s" },
            maps.join(", ")
        );
        for n in &im.notes {
            let _ = writeln!(out, "#   {n}");
        }
    }
    let _ = writeln!(out, "mission: {}", scalar(&id));
    // The main tree's model: the mission's parameters.
    let model = root
        .children()
        .filter(|n| n.has_tag_name("TreeNodesModel"))
        .flat_map(|m| m.children())
        .find(|n| n.has_tag_name("SubTree") && n.attribute("ID") == Some(id.as_str()));
    let mut declared: Vec<String> = Vec::new();
    let mut params: Vec<String> = Vec::new();
    if let Some(m) = model {
        let ports: Vec<Node> = m
            .children()
            .filter(|p| p.has_tag_name("input_port"))
            .collect();
        for p in ports {
            let name = p.attribute("name").unwrap_or("");
            let ty = match p.attribute("type").unwrap_or("") {
                "bool" => "bool",
                "int" | "unsigned" | "long" => "int",
                "double" | "float" => "float",
                "std::vector<double>" => "pose",
                "std::string" => "string",
                _ => "any",
            };
            let mut decl = format!("type: {ty}");
            if let Some(d) = p.attribute("default") {
                let _ = write!(decl, ", default: {}", scalar(d));
            }
            if let Some(doc) = p.text().map(str::trim).filter(|t| !t.is_empty()) {
                let _ = write!(decl, ", doc: {}", scalar(doc));
            }
            params.push(format!("  {name}: {{ {decl} }}"));
            declared.push(name.to_string());
        }
    }
    // What the tree reads and nothing in it writes comes from outside: a parameter (Nav2's
    // `{goal}`, a port the program sets).
    for (v, ty) in &im.read {
        if declared.contains(v)
            || im.assigned.contains(v)
            || im.written.contains(v)
            || im.blackboard.iter().any(|(b, _)| b == v)
        {
            continue;
        }
        params.push(format!(
            "  {v}: {{ type: {}, doc: \"read by the tree, written by nothing in it\" }}",
            ty.unwrap_or("any")
        ));
        declared.push(v.clone());
    }
    if !params.is_empty() {
        out.push_str("params:\n");
        for p in &params {
            let _ = writeln!(out, "{p}");
        }
    }
    let vars: Vec<&String> = im
        .assigned
        .iter()
        .filter(|v| !declared.contains(v) && !im.blackboard.iter().any(|(b, _)| b == *v))
        .collect();
    if !vars.is_empty() || !im.blackboard.is_empty() {
        out.push_str("blackboard:\n");
        for (k, v) in &im.blackboard {
            let _ = writeln!(out, "  {k}: {v}");
        }
        for v in vars {
            let _ = writeln!(out, "  {v}: {{ type: any }}");
        }
    }
    out.push_str("tree:\n");
    out.push_str(&body);
    Ok(out)
}
