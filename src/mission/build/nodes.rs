//! Nodes: a mapping key looked up in the node table or the action registry, its body split
//! into arguments and children, and the node built from them (a built-in by its own builder,
//! through [`NodeArgs`]).

use super::*;

impl<'a> Builder<'a> {
    pub(super) fn lookup(&self, name: &str) -> Option<Spec<'a>> {
        if let Some(t) = builtin(name) {
            return Some(Spec::Builtin(t));
        }
        self.actions
            .iter()
            .find(|a| a.name == name)
            .map(Spec::Action)
    }

    pub(super) fn all_node_names(&self) -> Vec<&'a str> {
        BUILTINS
            .iter()
            .map(|t| t.name)
            .chain(self.actions.iter().map(|a| a.name))
            .collect()
    }

    pub(super) fn unknown_node(&mut self, ctx: Ctx, name: &str, span: Span) {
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
    pub(super) fn node(
        &mut self,
        ctx: Ctx,
        v: &Value,
        parent: &str,
        index: Option<usize>,
    ) -> Option<NodeId> {
        let Kind::Map(entries) = &v.kind else {
            self.not_a_node(ctx, v);
            return None;
        };
        let (kind, name_v, when_v) = self.node_keys(ctx, entries);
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

    /// Why `v`, which is not a mapping, is no node.
    fn not_a_node(&mut self, ctx: Ctx, v: &Value) {
        match &v.kind {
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
            }
            _ => {
                let msg = format!("expected a node, found {}", v.describe());
                self.err(ctx, "mission::node_shape", v.span, msg, "not a node");
                self.help("a node is a mapping with one key, its kind: `navigate: { to: or_3 }`");
            }
        }
    }

    /// A node's keys: its kind (the first other key, with its body), `name:` and `when:`;
    /// a second kind is reported.
    #[allow(clippy::type_complexity)]
    fn node_keys<'v>(
        &mut self,
        ctx: Ctx,
        entries: &'v [(Key, Value)],
    ) -> (
        Option<(&'v Key, &'v Value)>,
        Option<&'v Value>,
        Option<(&'v Key, &'v Value)>,
    ) {
        let mut kind: Option<(&'v Key, &'v Value)> = None;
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
        (kind, name_v, when_v)
    }

    /// Splits a node's body into its arguments and its children, by the node's shape.
    #[allow(clippy::type_complexity)]
    pub(super) fn split<'v>(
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
                ok &= self.many_under_do(ctx, n, key, body, &mut children);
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
                self.help(match spec.args().first() {
                    None => format!("write the node under `{n}:`, indented"),
                    Some(first) => format!("write `{n}: {{ {}: ..., do: NODE }}`", first.name),
                });
                return None;
            }
            (Children::None, Kind::Map(entries)) => entries,
            (Children::None, Kind::Null) => &[],
            (Children::None, _) => match spec.shorthand() {
                Some(s) => {
                    // A shorthand names one of the node's arguments (vocabulary tests hold it).
                    if let Some(a) = spec.args().iter().find(|a| a.name == s) {
                        args.push((a, body));
                    }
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
        ok &= self.named_args(ctx, spec, key, arg_entries, &mut args);
        if spec.children() == Children::Many && children.is_empty() && ok {
            let msg = format!("`{n}` has no children");
            let span = shown_span(body, key);
            self.err(ctx, "mission::empty", span, msg, "empty");
            self.help(format!("give `{n}` at least one child node, or remove it"));
            ok = false;
        }
        ok.then_some((args, children))
    }

    /// The children of a node that takes many, given under `do:` beside its arguments; false
    /// when they are not there.
    fn many_under_do<'v>(
        &mut self,
        ctx: Ctx,
        n: &str,
        key: &Key,
        body: &'v Value,
        children: &mut Vec<&'v Value>,
    ) -> bool {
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
                self.help("write each child as a list item: `do:` then lines starting with `- `");
                return false;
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
                return false;
            }
        }
        true
    }

    /// The arguments written under a node, each one it declares; every required one given.
    /// False when one is unknown or missing.
    fn named_args<'v>(
        &mut self,
        ctx: Ctx,
        spec: Spec<'a>,
        key: &Key,
        arg_entries: &'v [(Key, Value)],
        args: &mut Vec<(&'static ArgSpec, &'v Value)>,
    ) -> bool {
        let n = spec.name();
        let mut ok = true;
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
        ok
    }

    /// Makes the node kind from checked arguments.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn kind(
        &mut self,
        ctx: Ctx,
        spec: Spec<'a>,
        key: &Key,
        args: &[(&'static ArgSpec, &Value)],
        children: &mut Vec<NodeId>,
        n_children: usize,
        path: &str,
    ) -> Option<NodeKind> {
        let get = |name: &str| arg_named(args, name);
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
        arg_named(self.args, name)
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
