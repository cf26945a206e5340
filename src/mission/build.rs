//! From a spanned document to a checked [`Tree`]: every node, argument, type, `$reference`,
//! script and template is checked here, against the node vocabulary and the action signatures.
//! Problems are collected, never thrown: a technician sees all of them in one `check`.

use std::sync::Arc;

use rhai::{Array, Dynamic, Scope};

use super::{Docs, Front};
use crate::bt::duration::parse_duration;
use crate::bt::vocabulary::{BUILTINS, NODE_ATTRIBUTES, NodeArgs, Reported, builtin};
use crate::bt::{
    ActionArg, ActionSpec, Arg, ArgSpec, ArgType, Children, LogPiece, Node, NodeId, NodeKind,
    NodeType, ParamDecl, ScopeDecl, Tree, ValueType, Var,
};
use crate::diag::{Diagnostic, Diagnostics, Loc, SourceFile, Span, did_you_mean};
use crate::script::{ScriptEngine, ScriptError};
use crate::yaml::{Key, Kind, Value};

/// Top-level keys of a mission file.
const MISSION_KEYS: &[&str] = &["mission", "doc", "params", "blackboard", "tree"];

pub(super) fn build(
    docs: &Docs,
    actions: &[ActionSpec],
    engine: &ScriptEngine,
    diags: &mut Diagnostics,
) -> Option<Tree> {
    let mut b = Builder {
        docs,
        actions,
        engine,
        diags,
        nodes: Vec::new(),
        scopes: Vec::new(),
        compile_scopes: Vec::new(),
        locations_used: Vec::new(),
        items_used: Vec::new(),
        poses_used: Vec::new(),
    };
    let (root, header) = b.mission(0, "")?;
    let doc = &docs.docs[0];
    Some(Tree {
        name: header.name,
        file: doc.file.name().to_string(),
        params: header.params,
        nodes: b.nodes,
        root,
        scopes: b.scopes,
        locations_used: b.locations_used,
        items_used: b.items_used,
        poses_used: b.poses_used,
    })
}

/// A node type: built in, or a registered action.
#[derive(Clone, Copy)]
enum Spec<'a> {
    Builtin(&'static NodeType),
    Action(&'a ActionSpec),
}

impl Spec<'_> {
    fn name(&self) -> &'static str {
        match self {
            Spec::Builtin(t) => t.name,
            Spec::Action(a) => a.name,
        }
    }
    fn args(&self) -> &'static [ArgSpec] {
        match self {
            Spec::Builtin(t) => t.args,
            Spec::Action(a) => a.args,
        }
    }
    fn shorthand(&self) -> Option<&'static str> {
        match self {
            Spec::Builtin(t) => t.shorthand,
            Spec::Action(a) => a.shorthand,
        }
    }
    fn children(&self) -> Children {
        match self {
            Spec::Builtin(t) => t.children,
            Spec::Action(_) => Children::None,
        }
    }
}

struct Header {
    name: String,
    params: Vec<ParamDecl>,
}

/// Where a node is being built: which file, which scope.
#[derive(Clone, Copy)]
struct Ctx {
    doc: usize,
    scope: usize,
}

struct Builder<'a> {
    docs: &'a Docs,
    actions: &'a [ActionSpec],
    engine: &'a ScriptEngine,
    diags: &'a mut Diagnostics,
    nodes: Vec<Node>,
    scopes: Vec<ScopeDecl>,
    compile_scopes: Vec<Scope<'static>>,
    locations_used: Vec<(String, Loc)>,
    items_used: Vec<(String, Loc)>,
    poses_used: Vec<([f64; 3], Loc)>,
}

impl<'a> Builder<'a> {
    fn file(&self, ctx: Ctx) -> &'a Arc<SourceFile> {
        &self.docs.docs[ctx.doc].file
    }

    fn err(
        &mut self,
        ctx: Ctx,
        code: &'static str,
        span: Span,
        msg: String,
        label: &str,
    ) -> &mut Diagnostic {
        let d = Diagnostic::at(code, self.file(ctx), span, msg, label);
        self.diags.push(d);
        self.diags.0.last_mut().expect("just pushed")
    }

    fn help(&mut self, help: impl Into<String>) {
        if let Some(d) = self.diags.0.last_mut() {
            d.help = Some(help.into());
        }
    }

    // ---- the mission file ------------------------------------------------------------------

    /// Builds the mission of doc `i` in a new scope; returns its root node.
    fn mission(&mut self, i: usize, parent_path: &str) -> Option<(NodeId, Header)> {
        let doc = &self.docs.docs[i];
        let value = doc.value.as_ref()?;
        let file_ctx = Ctx {
            doc: i,
            scope: self.scopes.len(),
        };
        let Some(entries) = value.as_map() else {
            self.err(
                file_ctx,
                "mission::shape",
                value.span,
                format!(
                    "a mission file is a mapping, but this is {}",
                    value.describe()
                ),
                "expected `mission:`, `params:` and `tree:` here",
            );
            self.help("start the file with `mission: NAME`, then `tree:` and the mission's nodes");
            return None;
        };
        let mut name: Option<String> = None;
        let mut params_v = None;
        let mut vars_v = None;
        let mut tree_v = None;
        for (k, v) in entries {
            match k.name.as_str() {
                "mission" => match v.as_str() {
                    Some(s) if !s.trim().is_empty() => name = Some(s.to_string()),
                    _ => {
                        self.err(
                            file_ctx,
                            "mission::name",
                            v.span,
                            format!("the mission name must be text, found {}", v.describe()),
                            "expected a name",
                        );
                        self.help("e.g. `mission: fetch`");
                    }
                },
                "doc" => {}
                "params" => params_v = Some(v),
                "blackboard" => vars_v = Some(v),
                "tree" => tree_v = Some((k, v)),
                other => {
                    let msg = format!("unknown mission key `{other}`");
                    self.err(
                        file_ctx,
                        "mission::unknown_key",
                        k.span,
                        msg,
                        "not a mission key",
                    );
                    match did_you_mean(other, MISSION_KEYS.iter().copied()) {
                        Some(s) => self.help(format!("did you mean `{s}`?")),
                        None => self.help(format!(
                            "a mission file has the keys {}; is this line indented too little?",
                            MISSION_KEYS.join(", ")
                        )),
                    }
                }
            }
        }
        let file = self.file(file_ctx).clone();
        if name.is_none() && value.get("mission").is_none() {
            self.err(
                file_ctx,
                "mission::name",
                Span::new(0, 0),
                format!("{} has no `mission:` name", file.name()),
                "expected `mission: NAME`",
            );
            self.help(
                "add a first line `mission: NAME`; it names the mission in logs and requests",
            );
        }
        let mut vars = Vec::new();
        let params = match params_v {
            Some(p) => self.decls(file_ctx, p, true, &mut vars),
            None => Vec::new(),
        };
        if let Some(v) = vars_v {
            self.decls(file_ctx, v, false, &mut vars);
        }
        let Some((tree_key, tree_v)) = tree_v else {
            self.err(
                file_ctx,
                "mission::no_tree",
                Span::new(0, 0),
                format!("{} has no `tree:`", file.name()),
                "expected `tree:`",
            );
            self.help("add `tree:` with the mission's root node, e.g. `tree: { sequence: [...] }`");
            return None;
        };
        // Action outputs are blackboard variables of the scope that uses the action.
        let mut used = Vec::new();
        self.actions_in(tree_v, &mut used);
        for spec in used {
            for out in spec.outputs {
                match vars.iter().find(|v: &&Var| v.name == out.name) {
                    Some(v) if v.ty == out.ty || v.ty == ValueType::Any => {}
                    Some(_) => {
                        let span = value
                            .get("params")
                            .and_then(|p| p.as_map())
                            .into_iter()
                            .chain(value.get("blackboard").and_then(|p| p.as_map()))
                            .flatten()
                            .find(|(k, _)| k.name == out.name)
                            .map_or(tree_key.span, |(k, _)| k.span);
                        self.err(
                            file_ctx,
                            "mission::shadowed_output",
                            span,
                            format!("`{}` is also the output of `{}`", out.name, spec.name),
                            "declared here",
                        );
                        self.help(format!(
                            "`{}` writes `{}` ({}); rename this variable",
                            spec.name,
                            out.name,
                            out.ty.name()
                        ));
                    }
                    None => vars.push(Var {
                        name: out.name.to_string(),
                        ty: out.ty,
                        initial: Dynamic::UNIT,
                        constant: false,
                        loc: None,
                    }),
                }
            }
        }
        let mission_name = name.clone().unwrap_or_else(|| "mission".into());
        let mut compile = Scope::new();
        for v in &vars {
            compile.push_dynamic(v.name.clone(), v.initial.clone());
        }
        self.scopes.push(ScopeDecl {
            mission: mission_name.clone(),
            vars,
        });
        self.compile_scopes.push(compile);
        let root = self.node(file_ctx, tree_v, parent_path, None)?;
        Some((
            root,
            Header {
                name: mission_name,
                params,
            },
        ))
    }

    /// Parses `params:` (constants) or `blackboard:` (variables) into variables of a scope.
    fn decls(
        &mut self,
        ctx: Ctx,
        v: &Value,
        constant: bool,
        vars: &mut Vec<Var>,
    ) -> Vec<ParamDecl> {
        let what = if constant { "params" } else { "blackboard" };
        let Some(entries) = v.as_map() else {
            self.err(
                ctx,
                "mission::params",
                v.span,
                format!(
                    "`{what}` is a mapping of names to values, found {}",
                    v.describe()
                ),
                "expected `name: value` entries",
            );
            self.help(format!(
                "e.g. `{what}: {{ item: scissors-mayo, attempts: 2 }}`"
            ));
            return Vec::new();
        };
        let mut out = Vec::new();
        for (k, val) in entries {
            if !is_identifier(&k.name) {
                self.err(
                    ctx,
                    "mission::param_name",
                    k.span,
                    format!(
                        "`{}` cannot be a {} name",
                        k.name,
                        if constant { "parameter" } else { "variable" }
                    ),
                    "not a name",
                );
                self.help("names start with a letter or `_` and hold letters, digits and `_` (scripts read them as variables)");
                continue;
            }
            if vars.iter().any(|x| x.name == k.name) {
                self.err(
                    ctx,
                    "mission::param_duplicate",
                    k.span,
                    format!("`{}` is declared twice", k.name),
                    "again here",
                );
                self.help("parameters and blackboard variables share one namespace");
                continue;
            }
            let (ty, default, doc) = match &val.kind {
                Kind::Map(_) if val.get("type").is_some() => {
                    let mut ty = None;
                    let mut default = None;
                    let mut doc = None;
                    for (pk, pv) in val.as_map().unwrap_or_default() {
                        match pk.name.as_str() {
                            "type" => match pv.as_str().map(|s| (s, ValueType::from_name(s))) {
                                Some((_, Some(t))) => ty = Some(t),
                                Some((s, None)) => {
                                    self.err(
                                        ctx,
                                        "mission::param_type",
                                        pv.span,
                                        format!("unknown type `{s}`"),
                                        "not a type",
                                    );
                                    let names = ValueType::ALL.map(|t| t.name());
                                    match did_you_mean(s, names) {
                                        Some(n) => self.help(format!("did you mean `{n}`?")),
                                        None => self.help(format!("types: {}", names.join(", "))),
                                    }
                                }
                                None => {
                                    self.err(
                                        ctx,
                                        "mission::param_type",
                                        pv.span,
                                        format!("`type` is a type name, found {}", pv.describe()),
                                        "expected a type name",
                                    );
                                }
                            },
                            "default" => default = Some(pv),
                            "doc" => doc = pv.as_str().map(str::to_string),
                            other => {
                                let msg = format!(
                                    "unknown key `{other}` in the declaration of `{}`",
                                    k.name
                                );
                                self.err(
                                    ctx,
                                    "mission::param_key",
                                    pk.span,
                                    msg,
                                    "not type, default or doc",
                                );
                                if let Some(s) = did_you_mean(other, ["type", "default", "doc"]) {
                                    self.help(format!("did you mean `{s}`?"));
                                }
                            }
                        }
                    }
                    let Some(ty) = ty else { continue };
                    (ty, default, doc)
                }
                Kind::Map(_) => {
                    self.err(
                        ctx,
                        "mission::param_shape",
                        val.span,
                        format!("`{}` is a mapping without `type:`", k.name),
                        "expected a value, or `{ type: ..., default: ... }`",
                    );
                    self.help("write a default value (`attempts: 2`), or declare the type: `item: { type: item, default: scissors-mayo }`");
                    continue;
                }
                Kind::Null if constant => {
                    self.err(
                        ctx,
                        "mission::param_shape",
                        k.span,
                        format!("parameter `{}` has neither a default nor a type", k.name),
                        "give it a value",
                    );
                    self.help(format!(
                        "e.g. `{}: {{ type: item }}` for a parameter the request must give",
                        k.name
                    ));
                    continue;
                }
                _ => (infer_type(val), Some(val), None),
            };
            let initial = match default {
                Some(dv) if !matches!(dv.kind, Kind::Null) => match literal(ArgType::Value(ty), dv)
                {
                    Ok(d) => Some(d),
                    Err(e) => {
                        let msg = format!(
                            "the default of `{}` does not fit its type {}: {e}",
                            k.name,
                            ty.name()
                        );
                        self.err(ctx, "mission::param_default", dv.span, msg, "wrong type");
                        continue;
                    }
                },
                _ if !constant => Some(Dynamic::UNIT),
                _ => None,
            };
            let loc = default
                .filter(|dv| !matches!(dv.kind, Kind::Null))
                .map(|dv| Loc {
                    file: self.file(ctx).clone(),
                    span: dv.span,
                });
            if ty == ValueType::Location
                && let (Some(l), Some(d)) = (&loc, initial.as_ref())
                && let Ok(name) = d.clone().into_string()
            {
                self.use_location(name, l.clone());
            }
            if ty == ValueType::Item
                && let (Some(l), Some(d)) = (&loc, initial.as_ref())
                && let Ok(name) = d.clone().into_string()
            {
                self.use_item(name, l.clone());
            }
            vars.push(Var {
                name: k.name.clone(),
                ty,
                initial: initial.clone().unwrap_or(Dynamic::UNIT),
                constant,
                loc,
            });
            out.push(ParamDecl {
                name: k.name.clone(),
                ty,
                default: initial,
                doc,
            });
        }
        out
    }

    /// The action specs a tree value uses (by key), each once.
    fn actions_in(&self, v: &Value, out: &mut Vec<&'a ActionSpec>) {
        match &v.kind {
            Kind::Map(entries) => {
                for (k, val) in entries {
                    if let Some(a) = self.actions.iter().find(|a| a.name == k.name)
                        && builtin(&k.name).is_none()
                        && !out.iter().any(|o| o.name == a.name)
                    {
                        out.push(a);
                    }
                    if k.name != "subtree" {
                        self.actions_in(val, out);
                    }
                }
            }
            Kind::Seq(items) => items.iter().for_each(|i| self.actions_in(i, out)),
            _ => {}
        }
    }

    // ---- nodes -----------------------------------------------------------------------------

    fn lookup(&self, name: &str) -> Option<Spec<'a>> {
        if let Some(t) = builtin(name) {
            return Some(Spec::Builtin(t));
        }
        self.actions
            .iter()
            .find(|a| a.name == name)
            .map(Spec::Action)
    }

    fn all_node_names(&self) -> Vec<&'a str> {
        BUILTINS
            .iter()
            .map(|t| t.name)
            .chain(self.actions.iter().map(|a| a.name))
            .collect()
    }

    fn unknown_node(&mut self, ctx: Ctx, name: &str, span: Span) {
        self.err(
            ctx,
            "mission::unknown_node",
            span,
            format!("unknown node `{name}`"),
            "not a node or action",
        );
        let names = self.all_node_names();
        match did_you_mean(name, names.iter().copied()) {
            Some(s) => self.help(format!("did you mean `{s}`?")),
            None => self.help(format!("nodes: {}", names.join(", "))),
        }
    }

    /// Builds one node (and its children). `index` is its place among its parent's children.
    fn node(&mut self, ctx: Ctx, v: &Value, parent: &str, index: Option<usize>) -> Option<NodeId> {
        let entries = match &v.kind {
            Kind::Map(e) => e,
            Kind::Str(s) => {
                let s = s.trim();
                if self.lookup(s).is_some() {
                    let msg = format!("`{s}` needs its arguments: write `{s}: ...`");
                    self.err(
                        ctx,
                        "mission::node_shape",
                        v.span,
                        msg,
                        "a node is `kind: arguments`",
                    );
                    self.help(format!("e.g. `- {s}: {{}}` when it takes none"));
                } else if s.contains(" - ") || s.contains(": ") {
                    let msg =
                        "this is text, not a node: the lines after it seem to be indented wrongly"
                            .to_string();
                    self.err(
                        ctx,
                        "mission::indentation",
                        v.span,
                        msg,
                        "several lines folded into one",
                    );
                    self.help("items of a list start with `- ` at the same indentation; a node's arguments are indented under it");
                } else {
                    self.unknown_node(ctx, s, v.span);
                }
                return None;
            }
            Kind::Null => {
                self.err(
                    ctx,
                    "mission::node_shape",
                    v.span,
                    "a node is missing here".into(),
                    "expected a node",
                );
                self.help("write a node, e.g. `sequence: [...]` or `navigate: { to: dock }`");
                return None;
            }
            _ => {
                let msg = format!("expected a node, found {}", v.describe());
                self.err(ctx, "mission::node_shape", v.span, msg, "not a node");
                self.help("a node is a mapping with one key, its kind: `navigate: { to: or_3 }`");
                return None;
            }
        };
        let mut kind: Option<(&Key, &Value)> = None;
        let mut name_v = None;
        let mut when_v = None;
        for (k, val) in entries {
            match k.name.as_str() {
                "name" => name_v = Some(val),
                "when" => when_v = Some((k, val)),
                _ if kind.is_none() => kind = Some((k, val)),
                other => {
                    let first = kind.map(|(k, _)| k.name.clone()).unwrap_or_default();
                    let is_arg_of_first = self
                        .lookup(&first)
                        .is_some_and(|s| s.args().iter().any(|a| a.name == other) || other == "do");
                    if is_arg_of_first {
                        let msg = format!(
                            "`{other}` is not a node; it looks like an argument of `{first}`"
                        );
                        self.err(
                            ctx,
                            "mission::indentation",
                            k.span,
                            msg,
                            "at the indentation of a node",
                        );
                        self.help(format!(
                            "indent `{other}` under `{first}:` to make it an argument"
                        ));
                    } else {
                        let msg = format!("one node per list item: found `{first}` and `{other}`");
                        self.err(ctx, "mission::two_nodes", k.span, msg, "a second node here");
                        self.help("start each node with its own `- ` in the parent's list");
                    }
                }
            }
        }
        let Some((key, body)) = kind else {
            let span = entries.first().map_or(v.span, |(k, _)| k.span);
            self.err(
                ctx,
                "mission::node_shape",
                span,
                "this node has `name`/`when` but no kind".into(),
                "which node?",
            );
            self.help("add the node itself, e.g. `navigate: { to: or_3 }`");
            return None;
        };
        let Some(spec) = self.lookup(&key.name) else {
            self.unknown_node(ctx, &key.name, key.span);
            return None;
        };
        let name = match name_v {
            Some(n) => match n.as_str() {
                Some(s) if !s.trim().is_empty() && !s.contains('/') => Some(s.trim().to_string()),
                _ => {
                    let msg = format!(
                        "a node's `name` is text without `/`, found {}",
                        n.describe()
                    );
                    self.err(ctx, "mission::node_name", n.span, msg, "not a name");
                    None
                }
            },
            None => None,
        };
        let seg = name.clone().unwrap_or_else(|| spec.name().to_string());
        let path = match (parent.is_empty(), index) {
            (true, _) => seg,
            (false, Some(i)) => format!("{parent}/{seg}[{i}]"),
            (false, None) => format!("{parent}/{seg}"),
        };
        let guard = when_v.and_then(|(_, w)| self.guard(ctx, w));
        let id = self.nodes.len() as NodeId;
        self.nodes.push(placeholder());
        let (args, children) = self.split(ctx, spec, key, body)?;
        let mut child_ids = Vec::new();
        let many = spec.children() == Children::Many;
        for (i, c) in children.iter().enumerate() {
            if let Some(cid) = self.node(ctx, c, &path, many.then_some(i)) {
                child_ids.push(cid);
            }
        }
        let mut shown = Vec::new();
        for (a, val) in &args {
            if a.ty != ArgType::Params {
                shown.push((a.name.to_string(), val.to_string()));
            }
        }
        if child_ids.len() != children.len() {
            return None;
        }
        let kind = self.kind(ctx, spec, key, &args, &mut child_ids, children.len(), &path)?;
        self.nodes[id as usize] = Node {
            kind,
            type_name: spec.name().to_string(),
            name,
            path,
            children: child_ids,
            guard,
            loc: Some(Loc {
                file: self.file(ctx).clone(),
                span: key.span,
            }),
            scope: ctx.scope,
            shown_args: shown,
        };
        Some(id)
    }

    /// Splits a node's body into its arguments and its children, by the node's shape.
    #[allow(clippy::type_complexity)]
    fn split<'v>(
        &mut self,
        ctx: Ctx,
        spec: Spec<'a>,
        key: &Key,
        body: &'v Value,
    ) -> Option<(Vec<(&'static ArgSpec, &'v Value)>, Vec<&'v Value>)> {
        let n = spec.name();
        let mut args: Vec<(&'static ArgSpec, &'v Value)> = Vec::new();
        let mut children: Vec<&'v Value> = Vec::new();
        let mut ok = true;
        let arg_entries: &'v [(Key, Value)] = match (spec.children(), &body.kind) {
            (Children::Many, Kind::Seq(items)) => {
                children.extend(items.iter());
                &[]
            }
            (Children::Many, Kind::Map(entries)) => {
                match body.get("do") {
                    Some(Value {
                        kind: Kind::Seq(items),
                        ..
                    }) => children.extend(items.iter()),
                    Some(other) => {
                        let msg = format!(
                            "`{n}` takes a list of children under `do:`, found {}",
                            other.describe()
                        );
                        self.err(ctx, "mission::children", other.span, msg, "expected a list");
                        self.help(
                            "write each child as a list item: `do:` then lines starting with `- `",
                        );
                        ok = false;
                    }
                    None => {
                        let msg = format!("`{n}` has no children");
                        self.err(
                            ctx,
                            "mission::children",
                            key.span,
                            msg,
                            "expected `do:` with a list",
                        );
                        self.help(format!("write `{n}: [child, ...]`, or `{n}: {{ ..., do: [child, ...] }}` with arguments"));
                        ok = false;
                    }
                }
                entries
            }
            (Children::Many, _) => {
                let msg = format!("`{n}` takes a list of children, found {}", body.describe());
                self.err(
                    ctx,
                    "mission::children",
                    shown_span(body, key),
                    msg,
                    "expected a list",
                );
                self.help(format!(
                    "write `{n}:` and then its children, each on a line starting with `- `"
                ));
                return None;
            }
            (Children::One, Kind::Map(entries)) => {
                match body.get("do") {
                    Some(Value {
                        kind: Kind::Seq(items),
                        span,
                    }) => {
                        let msg = format!(
                            "`{n}` takes one node under `do:`, found a list of {}",
                            items.len()
                        );
                        self.err(ctx, "mission::children", *span, msg, "a list, not one node");
                        self.help("wrap the nodes in a `sequence:` (or another control node)");
                        ok = false;
                    }
                    Some(child) => children.push(child),
                    None if spec.args().is_empty() => {
                        children.push(body);
                        return Some((args, children));
                    }
                    None => {
                        let msg = format!("`{n}` has no `do:` node");
                        self.err(ctx, "mission::children", key.span, msg, "expected `do:`");
                        self.help(format!(
                            "write the node to {n} under `do:`, beside the arguments"
                        ));
                        ok = false;
                    }
                }
                entries
            }
            (Children::One, _) => {
                let msg = format!("`{n}` takes one node, found {}", body.describe());
                self.err(
                    ctx,
                    "mission::children",
                    shown_span(body, key),
                    msg,
                    "expected a node",
                );
                self.help(if spec.args().is_empty() {
                    format!("write the node under `{n}:`, indented")
                } else {
                    format!("write `{n}: {{ {}: ..., do: NODE }}`", spec.args()[0].name)
                });
                return None;
            }
            (Children::None, Kind::Map(entries)) => entries,
            (Children::None, Kind::Null) => &[],
            (Children::None, _) => match spec.shorthand() {
                Some(s) => {
                    let a = spec
                        .args()
                        .iter()
                        .find(|a| a.name == s)
                        .expect("shorthand names an argument");
                    args.push((a, body));
                    &[]
                }
                None => {
                    let msg = format!("`{n}` takes named arguments, found {}", body.describe());
                    self.err(ctx, "mission::args", body.span, msg, "expected a mapping");
                    let names: Vec<&str> = spec.args().iter().map(|a| a.name).collect();
                    self.help(if names.is_empty() {
                        format!("`{n}` takes no arguments: write `{n}: {{}}`")
                    } else {
                        format!("write `{n}: {{ {}: ... }}`", names.join(": ..., "))
                    });
                    return None;
                }
            },
        };
        for (k, val) in arg_entries {
            if k.name == "do" && spec.children() != Children::None {
                continue;
            }
            match spec.args().iter().find(|a| a.name == k.name) {
                Some(a) => args.push((a, val)),
                None => {
                    ok = false;
                    let msg = format!("`{n}` has no argument `{}`", k.name);
                    self.err(ctx, "mission::unknown_arg", k.span, msg, "unknown argument");
                    let names: Vec<&str> = spec.args().iter().map(|a| a.name).collect();
                    if let Some(s) = did_you_mean(&k.name, names.iter().copied()) {
                        self.help(format!("did you mean `{s}`?"));
                    } else if NODE_ATTRIBUTES.contains(&k.name.as_str()) {
                        self.help(format!("`{}` belongs beside `{n}:`, not under it", k.name));
                    } else if self.lookup(&k.name).is_some() {
                        self.help(format!("`{}` is a node: is it indented too far?", k.name));
                    } else if names.is_empty() {
                        self.help(format!("`{n}` takes no arguments"));
                    } else {
                        self.help(format!("`{n}` takes: {}", names.join(", ")));
                    }
                }
            }
        }
        for a in spec.args() {
            if a.required && !args.iter().any(|(x, _)| x.name == a.name) {
                ok = false;
                let msg = format!(
                    "`{n}` needs the argument `{}` ({})",
                    a.name,
                    a.ty.describe()
                );
                self.err(
                    ctx,
                    "mission::missing_arg",
                    key.span,
                    msg,
                    "missing argument",
                );
                self.help(format!("`{}`: {}", a.name, a.doc));
            }
        }
        if spec.children() == Children::Many && children.is_empty() && ok {
            let msg = format!("`{n}` has no children");
            let span = shown_span(body, key);
            self.err(ctx, "mission::empty", span, msg, "empty");
            self.help(format!("give `{n}` at least one child node, or remove it"));
            ok = false;
        }
        ok.then_some((args, children))
    }

    /// Makes the node kind from checked arguments.
    #[allow(clippy::too_many_arguments)]
    fn kind(
        &mut self,
        ctx: Ctx,
        spec: Spec<'a>,
        key: &Key,
        args: &[(&'static ArgSpec, &Value)],
        children: &mut Vec<NodeId>,
        n_children: usize,
        path: &str,
    ) -> Option<NodeKind> {
        let get = |name: &str| {
            args.iter()
                .find(|(a, _)| a.name == name)
                .map(|(a, v)| (*a, *v))
        };
        let spec = match spec {
            Spec::Action(a) => {
                let mut out = Vec::with_capacity(a.args.len());
                let mut ok = true;
                for arg in a.args {
                    match get(arg.name) {
                        Some((_, v)) => match self.arg(ctx, arg, v, a.name) {
                            Some(x) => out.push(ActionArg {
                                name: arg.name,
                                value: x,
                                given: true,
                            }),
                            None => ok = false,
                        },
                        None => out.push(ActionArg {
                            name: arg.name,
                            value: Arg::Lit(default_of(arg)),
                            given: false,
                        }),
                    }
                }
                return ok.then(|| NodeKind::Action {
                    action: a.name.to_string(),
                    args: out,
                });
            }
            Spec::Builtin(t) => t,
        };
        let mut args = BuiltinArgs {
            b: self,
            ctx,
            node: spec.name,
            key,
            args,
            children,
            n_children,
            path,
        };
        (spec.build)(&mut args)
    }

    fn subtree(
        &mut self,
        ctx: Ctx,
        key: &Key,
        args: &[(&'static ArgSpec, &Value)],
        children: &mut Vec<NodeId>,
        path: &str,
    ) -> Option<NodeKind> {
        let get = |name: &str| {
            args.iter()
                .find(|(a, _)| a.name == name)
                .map(|(a, v)| (*a, *v))
        };
        let (_, file_v) = get("file")?;
        let Some(rel) = file_v.as_str() else {
            let msg = format!("`file` is a path, found {}", file_v.describe());
            self.err(
                ctx,
                "mission::subtree_file",
                file_v.span,
                msg,
                "expected a path",
            );
            return None;
        };
        let dir = self.docs.docs[ctx.doc]
            .path
            .parent()
            .map(std::path::Path::to_path_buf)
            .unwrap_or_default();
        let target = super::normalize(&dir.join(rel));
        let Some(sub) = self.docs.index_of(&target) else {
            return None; // reported while loading
        };
        let inner_scope = self.scopes.len();
        // The included mission's parameters, to check the bindings against.
        let (root, header) = self.mission(sub, path)?;
        children.push(root);
        let mut bindings = Vec::new();
        let mut ok = true;
        if let Some((_, pv)) = get("params") {
            match pv.as_map() {
                Some(entries) => {
                    for (k, v) in entries {
                        match header.params.iter().find(|p| p.name == k.name) {
                            Some(p) => {
                                let spec = ArgSpec::required("param", ArgType::Value(p.ty), "");
                                match self.arg_in(ctx, &spec, v, "subtree", &k.name) {
                                    Some(a) => bindings.push((k.name.clone(), a)),
                                    None => ok = false,
                                }
                            }
                            None => {
                                ok = false;
                                let sub_name = header.name.clone();
                                let msg =
                                    format!("mission `{sub_name}` has no parameter `{}`", k.name);
                                self.err(
                                    ctx,
                                    "mission::subtree_param",
                                    k.span,
                                    msg,
                                    "unknown parameter",
                                );
                                let names: Vec<&str> =
                                    header.params.iter().map(|p| p.name.as_str()).collect();
                                match did_you_mean(&k.name, names.iter().copied()) {
                                    Some(s) => self.help(format!("did you mean `{s}`?")),
                                    None if names.is_empty() => {
                                        self.help(format!("`{sub_name}` takes no parameters"))
                                    }
                                    None => {
                                        self.help(format!("its parameters: {}", names.join(", ")))
                                    }
                                }
                            }
                        }
                    }
                }
                None => {
                    let msg = format!(
                        "`params` maps the subtree's parameters to values, found {}",
                        pv.describe()
                    );
                    self.err(
                        ctx,
                        "mission::subtree_param",
                        pv.span,
                        msg,
                        "expected a mapping",
                    );
                    ok = false;
                }
            }
        }
        for p in &header.params {
            if p.default.is_none() && !bindings.iter().any(|(n, _)| *n == p.name) {
                ok = false;
                let msg = format!("subtree `{}` needs its parameter `{}`", header.name, p.name);
                self.err(
                    ctx,
                    "mission::subtree_param",
                    key.span,
                    msg,
                    "parameter not given",
                );
                self.help(format!("add `params: {{ {}: ... }}`", p.name));
            }
        }
        ok.then(|| NodeKind::Subtree {
            file: rel.to_string(),
            mission: header.name,
            bindings,
            inner_scope,
        })
    }

    // ---- arguments -------------------------------------------------------------------------

    fn bad_arg(&mut self, ctx: Ctx, node: &str, a: &ArgSpec, v: &Value, e: &str) {
        let msg = format!("`{node}` argument `{}`: {e}", a.name);
        let label = format!("expected {}", a.ty.describe());
        self.err(ctx, "mission::arg_type", v.span, msg, &label);
        self.help(format!("`{}`: {}", a.name, a.doc));
    }

    fn arg(&mut self, ctx: Ctx, a: &ArgSpec, v: &Value, node: &str) -> Option<Arg> {
        self.arg_in(ctx, a, v, node, a.name)
    }

    /// Checks one argument: a `$reference` of a fitting type, or a literal of the right type.
    fn arg_in(&mut self, ctx: Ctx, a: &ArgSpec, v: &Value, node: &str, shown: &str) -> Option<Arg> {
        if let Some(name) = v.as_str().and_then(reference) {
            let want = a.ty.value_type();
            let scope = &self.scopes[ctx.scope];
            let found = scope.vars.iter().find(|x| x.name == name).map(|x| x.ty);
            return match (found, want) {
                (Some(ty), Some(w)) if ty.fits(w) => {
                    // A text parameter passed as a location or an instrument: its default
                    // must be one.
                    let text_default = (ty == ValueType::Text)
                        .then(|| scope.vars.iter().find(|x| x.name == name))
                        .flatten()
                        .and_then(|x| {
                            Some((x.initial.clone().into_string().ok()?, x.loc.clone()?))
                        });
                    if let Some((s, l)) = text_default {
                        if matches!(w, ValueType::Location | ValueType::Place) {
                            self.use_location(s, l);
                        } else if w == ValueType::Item {
                            self.use_item(s, l);
                        }
                    }
                    Some(Arg::Ref(name.to_string()))
                }
                (Some(ty), Some(w)) => {
                    let need = a.ty.describe();
                    let msg = format!(
                        "`${name}` is {} {}, but `{shown}` of `{node}` needs {} {need}",
                        article(ty.name()),
                        ty.name(),
                        article(&need)
                    );
                    let _ = w;
                    self.err(ctx, "mission::ref_type", v.span, msg, "wrong type");
                    None
                }
                (Some(_), None) => {
                    let msg = format!("`{shown}` of `{node}` cannot be a $reference");
                    self.err(ctx, "mission::ref_here", v.span, msg, "not allowed here");
                    self.help(format!("write the {} itself", a.ty.describe()));
                    None
                }
                (None, _) => {
                    let names: Vec<String> = scope.vars.iter().map(|x| x.name.clone()).collect();
                    let mission = scope.mission.clone();
                    let msg = format!("unknown parameter `${name}`");
                    self.err(
                        ctx,
                        "mission::unknown_ref",
                        v.span,
                        msg,
                        "not a parameter or variable",
                    );
                    match did_you_mean(name, names.iter().map(String::as_str)) {
                        Some(s) => self.help(format!("did you mean `${s}`?")),
                        None if names.is_empty() => self.help(format!(
                            "mission `{mission}` declares no parameters: add `params:`"
                        )),
                        None => self.help(format!(
                            "`{mission}` has: {}",
                            names
                                .iter()
                                .map(|n| format!("${n}"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        )),
                    }
                    None
                }
            };
        }
        match literal(a.ty, v) {
            Ok(d) => {
                let l = Loc {
                    file: self.file(ctx).clone(),
                    span: v.span,
                };
                if matches!(a.ty, ArgType::Value(ValueType::Location | ValueType::Place))
                    && let Ok(name) = d.clone().into_string()
                {
                    self.use_location(name, l);
                } else if a.ty == ArgType::Value(ValueType::Item)
                    && let Ok(name) = d.clone().into_string()
                {
                    self.use_item(name, l);
                } else if a.ty == ArgType::Value(ValueType::Place)
                    && let Some(pose) = crate::bt::vocabulary::pose_value(&d)
                {
                    self.poses_used.push((pose, l));
                }
                Some(Arg::Lit(d))
            }
            Err(e) => {
                self.bad_arg(ctx, node, a, v, &e);
                None
            }
        }
    }

    fn use_location(&mut self, name: String, loc: Loc) {
        let same = |(n, l): &(String, Loc)| {
            *n == name && l.span == loc.span && l.file.name() == loc.file.name()
        };
        if !self.locations_used.iter().any(same) {
            self.locations_used.push((name, loc));
        }
    }

    fn use_item(&mut self, name: String, loc: Loc) {
        if name.trim().is_empty() {
            return; // "any instrument"
        }
        let same = |(n, l): &(String, Loc)| {
            *n == name && l.span == loc.span && l.file.name() == loc.file.name()
        };
        if !self.items_used.iter().any(same) {
            self.items_used.push((name, loc));
        }
    }

    fn guard(&mut self, ctx: Ctx, w: &Value) -> Option<(String, Box<rhai::AST>)> {
        let (src, ast) = self.script(ctx, w, true)?;
        Some((src, Box::new(ast)))
    }

    /// Compiles a condition or a script written in the file, mapping errors to their place.
    fn script(&mut self, ctx: Ctx, v: &Value, condition: bool) -> Option<(String, rhai::AST)> {
        let src = match &v.kind {
            Kind::Str(s) => s.clone(),
            Kind::Bool(b) if condition => b.to_string(),
            _ => {
                let what = if condition { "a condition" } else { "a script" };
                let msg = format!("expected {what} (Rhai text), found {}", v.describe());
                self.err(ctx, "mission::script_type", v.span, msg, "not text");
                self.help("quote it if YAML reads it as something else: `\"battery > 0.2\"`");
                return None;
            }
        };
        let scope = &self.compile_scopes[ctx.scope];
        let r = if condition {
            self.engine.compile_condition(&src, scope)
        } else {
            self.engine.compile_script(&src, scope)
        };
        match r {
            Ok(ast) => Some((src, ast)),
            Err(e) => {
                let span = self.script_span(ctx, v, &e);
                let what = if condition { "condition" } else { "script" };
                let mut msg = format!("Rhai {what}: {}", e.message);
                let help = if e.message.contains("Variable not found")
                    || e.message.contains("Undefined variable")
                {
                    let names: Vec<String> = self.scopes[ctx.scope]
                        .vars
                        .iter()
                        .map(|x| x.name.clone())
                        .collect();
                    let bad = e
                        .message
                        .split(':')
                        .next_back()
                        .unwrap_or("")
                        .trim()
                        .to_string();
                    msg = format!("Rhai {what}: unknown variable `{bad}`");
                    match did_you_mean(&bad, names.iter().map(String::as_str)) {
                        Some(s) => format!("did you mean `{s}`?"),
                        None => format!(
                            "scripts see the mission's parameters and blackboard: {}",
                            if names.is_empty() {
                                "(none declared)".into()
                            } else {
                                names.join(", ")
                            }
                        ),
                    }
                } else if condition && (e.message.contains("assignment") || e.message.contains("="))
                {
                    "a condition only tests; change the blackboard in a `script:` node".into()
                } else {
                    "see the Rhai book (rhai.rs/book) for the syntax".into()
                };
                self.err(ctx, "mission::rhai_syntax", span, msg, "here");
                self.help(help);
                None
            }
        }
    }

    /// The place in the file of a position inside a script held in a YAML scalar.
    fn script_span(&self, ctx: Ctx, v: &Value, e: &ScriptError) -> Span {
        match (self.script_origin(ctx, v), e.line, e.col) {
            (Some(o), Some(line), Some(col)) => {
                crate::diag::script_place(o.file.text(), o.span, line, col)
            }
            _ => v.span,
        }
    }

    /// Where a script scalar is, when positions inside it can be mapped to the file (YAML).
    fn script_origin(&self, ctx: Ctx, v: &Value) -> Option<Loc> {
        let doc = &self.docs.docs[ctx.doc];
        (doc.front == Front::Yaml && v.span.len > 0).then(|| Loc {
            file: doc.file.clone(),
            span: v.span,
        })
    }

    /// `log`/`fail` text with `{name}` placeholders, each checked against the scope.
    fn template(&mut self, ctx: Ctx, v: &Value) -> Option<Vec<LogPiece>> {
        let text = match &v.kind {
            Kind::Str(s) => s.clone(),
            Kind::Int(_) | Kind::Float(_) | Kind::Bool(_) => v.to_string(),
            _ => {
                let msg = format!("expected text, found {}", v.describe());
                self.err(ctx, "mission::arg_type", v.span, msg, "not text");
                return None;
            }
        };
        let mut pieces = Vec::new();
        let mut lit = String::new();
        let mut chars = text.char_indices().peekable();
        let mut ok = true;
        while let Some((i, c)) = chars.next() {
            match c {
                '{' if chars.peek().is_some_and(|(_, n)| *n == '{') => {
                    chars.next();
                    lit.push('{');
                }
                '}' if chars.peek().is_some_and(|(_, n)| *n == '}') => {
                    chars.next();
                    lit.push('}');
                }
                '{' => {
                    let rest = &text[i + 1..];
                    let Some(end) = rest.find('}') else {
                        let msg = "unclosed `{` in the message".to_string();
                        self.err(ctx, "mission::template", v.span, msg, "here");
                        self.help("write `{name}` to insert a value, `{{` for a brace");
                        return None;
                    };
                    let name = rest[..end].trim();
                    for _ in 0..rest[..end].chars().count() + 1 {
                        chars.next();
                    }
                    let vars = &self.scopes[ctx.scope].vars;
                    if vars.iter().any(|x| x.name == name) {
                        if !lit.is_empty() {
                            pieces.push(LogPiece::Text(std::mem::take(&mut lit)));
                        }
                        pieces.push(LogPiece::Var(name.to_string()));
                    } else {
                        let names: Vec<String> = vars.iter().map(|x| x.name.clone()).collect();
                        let msg = format!(
                            "the message names `{{{name}}}`, which is not a parameter or variable"
                        );
                        self.err(ctx, "mission::template", v.span, msg, "unknown name");
                        match did_you_mean(name, names.iter().map(String::as_str)) {
                            Some(s) => self.help(format!("did you mean `{{{s}}}`?")),
                            None => self.help("`{name}` inserts a parameter or blackboard variable; `{{` writes a brace"),
                        }
                        ok = false;
                    }
                }
                c => lit.push(c),
            }
        }
        if !lit.is_empty() {
            pieces.push(LogPiece::Text(lit));
        }
        ok.then_some(pieces)
    }
}

/// What a built-in node's builder (in its own file under `bt/`) sees of the loader: its
/// arguments, checked here, and problems reported at their place.
struct BuiltinArgs<'b, 'a, 'v> {
    b: &'b mut Builder<'a>,
    ctx: Ctx,
    node: &'static str,
    key: &'v Key,
    args: &'v [(&'static ArgSpec, &'v Value)],
    children: &'v mut Vec<NodeId>,
    n_children: usize,
    path: &'v str,
}

impl<'v> BuiltinArgs<'_, '_, 'v> {
    fn get(&self, name: &str) -> Option<(&'static ArgSpec, &'v Value)> {
        let args: &'v [(&'static ArgSpec, &'v Value)] = self.args;
        args.iter()
            .find(|(a, _)| a.name == name)
            .map(|(a, v)| (*a, *v))
    }
}

impl NodeArgs for BuiltinArgs<'_, '_, '_> {
    fn given(&self, name: &str) -> bool {
        self.get(name).is_some()
    }

    fn arg(&mut self, name: &str) -> Option<Arg> {
        let (a, v) = self.get(name)?;
        self.b.arg(self.ctx, a, v, self.node)
    }

    fn literal(&mut self, name: &str) -> Result<Option<Dynamic>, Reported> {
        let Some((a, v)) = self.get(name) else {
            return Ok(None);
        };
        literal(a.ty, v).map(Some).map_err(|e| {
            self.b.bad_arg(self.ctx, self.node, a, v, &e);
            Reported
        })
    }

    fn script(
        &mut self,
        name: &str,
        condition: bool,
    ) -> Option<(String, Box<rhai::AST>, Option<Loc>)> {
        let (_, v) = self.get(name)?;
        let (source, ast) = self.b.script(self.ctx, v, condition)?;
        Some((source, Box::new(ast), self.b.script_origin(self.ctx, v)))
    }

    fn template(&mut self, name: &str) -> Option<Vec<LogPiece>> {
        let (_, v) = self.get(name)?;
        self.b.template(self.ctx, v)
    }

    fn children(&self) -> usize {
        self.n_children
    }

    fn problem(
        &mut self,
        at: Option<&str>,
        code: &'static str,
        message: String,
        label: &'static str,
        help: String,
    ) {
        let span = match at.and_then(|n| self.get(n)) {
            Some((_, v)) => v.span,
            None => self.key.span,
        };
        self.b.err(self.ctx, code, span, message, label);
        self.b.help(help);
    }

    fn subtree(&mut self) -> Option<NodeKind> {
        self.b
            .subtree(self.ctx, self.key, self.args, self.children, self.path)
    }
}

/// Where to point for a node's body: its own text, or its key when the body has none (a block
/// collection or nothing at all).
fn shown_span(body: &Value, key: &Key) -> Span {
    if body.span.len > 0 {
        body.span
    } else {
        key.span
    }
}

fn placeholder() -> Node {
    Node {
        kind: NodeKind::Sequence,
        type_name: String::new(),
        name: None,
        path: String::new(),
        children: Vec::new(),
        guard: None,
        loc: None,
        scope: 0,
        shown_args: Vec::new(),
    }
}

fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}

/// `$name` → `name`, for names that are identifiers.
fn reference(s: &str) -> Option<&str> {
    s.strip_prefix('$').filter(|n| is_identifier(n))
}

fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
}

fn infer_type(v: &Value) -> ValueType {
    match v.kind {
        Kind::Bool(_) => ValueType::Bool,
        Kind::Int(_) => ValueType::Int,
        Kind::Float(_) => ValueType::Float,
        Kind::Str(_) => ValueType::Text,
        Kind::Seq(_) | Kind::Map(_) | Kind::Null => ValueType::Any,
    }
}

/// The runtime value of an argument's declared default (unit when it has none).
fn default_of(a: &ArgSpec) -> Dynamic {
    match (a.default, a.ty.value_type()) {
        (Some(d), Some(t)) => super::params::parse_typed(t, d).unwrap_or(Dynamic::UNIT),
        (Some(d), None) => Dynamic::from(d.to_string()),
        _ => Dynamic::UNIT,
    }
}

/// Converts a literal written in the file to its runtime form, or says what is wrong with it.
pub(super) fn literal(ty: ArgType, v: &Value) -> Result<Dynamic, String> {
    let found = || format!("found {} ({v})", v.describe());
    match ty {
        ArgType::Count => match v.kind {
            Kind::Int(i) if i >= 1 => Ok(Dynamic::from(i)),
            Kind::Int(i) => Err(format!("must be a positive integer, found {i}")),
            _ => Err(format!("must be a positive integer, {}", found())),
        },
        ArgType::Choice(words) => match v.as_str() {
            Some(s) if words.contains(&s) => Ok(Dynamic::from(s.to_string())),
            _ => Err(format!("must be one of {}, {}", words.join(", "), found())),
        },
        ArgType::Value(t) => value_literal(t, v).map_err(|e| {
            e.unwrap_or_else(|| format!("must be {} {}, {}", article(t.name()), t.name(), found()))
        }),
        ArgType::File | ArgType::Template | ArgType::Expr | ArgType::Script => match v.as_str() {
            Some(s) => Ok(Dynamic::from(s.to_string())),
            None => Err(format!("must be text, {}", found())),
        },
        ArgType::Params => Ok(Dynamic::UNIT),
    }
}

fn value_literal(t: ValueType, v: &Value) -> Result<Dynamic, Option<String>> {
    match (t, &v.kind) {
        (ValueType::Bool, Kind::Bool(b)) => Ok(Dynamic::from(*b)),
        (ValueType::Int, Kind::Int(i)) => Ok(Dynamic::from(*i)),
        (ValueType::Float, Kind::Int(i)) => Ok(Dynamic::from(*i as f64)),
        (ValueType::Float, Kind::Float(x)) => Ok(Dynamic::from(*x)),
        (ValueType::Duration, Kind::Int(i)) if *i >= 0 => Ok(Dynamic::from(*i as f64)),
        (ValueType::Duration, Kind::Float(x)) if *x >= 0.0 => Ok(Dynamic::from(*x)),
        (ValueType::Duration, Kind::Str(s)) => parse_duration(s).map(Dynamic::from).map_err(Some),
        (ValueType::Text, Kind::Str(s)) => Ok(Dynamic::from(s.clone())),
        (ValueType::Text, Kind::Int(_) | Kind::Float(_) | Kind::Bool(_)) => {
            Ok(Dynamic::from(v.to_string()))
        }
        (ValueType::Location | ValueType::Item, Kind::Str(s)) if !s.trim().is_empty() => {
            Ok(Dynamic::from(s.trim().to_string()))
        }
        (ValueType::Place, Kind::Str(s)) if !s.trim().is_empty() => {
            Ok(Dynamic::from(s.trim().to_string()))
        }
        (ValueType::Pose | ValueType::Place, Kind::Seq(items)) if items.len() == 3 => {
            let nums: Option<Array> = items
                .iter()
                .map(|i| match i.kind {
                    Kind::Int(n) => Some(Dynamic::from(n as f64)),
                    Kind::Float(x) => Some(Dynamic::from(x)),
                    _ => None,
                })
                .collect();
            nums.map(Dynamic::from)
                .ok_or_else(|| Some("must be [x, y, theta] in numbers".into()))
        }
        (ValueType::Any, _) => Ok(to_dynamic(v)),
        _ => Err(None),
    }
}

fn to_dynamic(v: &Value) -> Dynamic {
    match &v.kind {
        Kind::Null => Dynamic::UNIT,
        Kind::Bool(b) => Dynamic::from(*b),
        Kind::Int(i) => Dynamic::from(*i),
        Kind::Float(x) => Dynamic::from(*x),
        Kind::Str(s) => Dynamic::from(s.clone()),
        Kind::Seq(items) => Dynamic::from(items.iter().map(to_dynamic).collect::<Array>()),
        Kind::Map(entries) => {
            let mut m = rhai::Map::new();
            for (k, v) in entries {
                m.insert(k.name.as_str().into(), to_dynamic(v));
            }
            Dynamic::from(m)
        }
    }
}
