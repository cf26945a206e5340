//! The mission file's header and its declarations: `mission`, `doc`, `params`,
//! `blackboard`, and the actions a tree uses.

use super::*;
use crate::grip::OnHalt;
use crate::world::types;

impl<'a> Builder<'a> {
    /// Builds the mission of doc `i` in a new scope; returns its root node.
    pub(super) fn mission(&mut self, i: usize, parent_path: &str) -> Option<(NodeId, Header)> {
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
        let mut report_v = None;
        let mut on_halt = (OnHalt::Hold, None);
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
                "on_halt" => {
                    if let Some(policy) = self.on_halt(file_ctx, v) {
                        on_halt = (policy, Some(v.span));
                    }
                }
                "params" => params_v = Some(v),
                "blackboard" => vars_v = Some(v),
                "report" => report_v = Some(v),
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
        self.output_vars(file_ctx, value, tree_key, tree_v, &mut vars);
        let mission_name = name.clone().unwrap_or_else(|| "mission".into());
        let report = report_v
            .map(|v| self.report(file_ctx, v, &vars))
            .unwrap_or_default();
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
                on_halt,
                report,
            },
        ))
    }

    /// Adds the outputs of the actions `tree_v` uses to `vars`; a declared variable of another
    /// type by an output's name is reported.
    fn output_vars(
        &mut self,
        file_ctx: Ctx,
        value: &Value,
        tree_key: &Key,
        tree_v: &Value,
        vars: &mut Vec<Var>,
    ) {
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
    }

    /// Parses `report:`: the blackboard values a run reports (a name or a list of names), each
    /// a parameter, variable or action output of the mission holding a number, a flag or text.
    fn report(&mut self, ctx: Ctx, v: &Value, vars: &[Var]) -> Vec<String> {
        let items: Vec<&Value> = match &v.kind {
            Kind::Seq(items) => items.iter().collect(),
            Kind::Str(_) => vec![v],
            _ => {
                let msg = format!("`report:` lists blackboard names, found {}", v.describe());
                self.err(
                    ctx,
                    "mission::report",
                    v.span,
                    msg,
                    "expected a list of names",
                );
                self.help("e.g. `report: [laps, seen]`");
                return Vec::new();
            }
        };
        let mut out = Vec::new();
        for item in items {
            let Some(name) = item.as_str() else {
                let msg = format!(
                    "`report:` lists blackboard names, found {}",
                    item.describe()
                );
                self.err(ctx, "mission::report", item.span, msg, "expected a name");
                self.help("e.g. `report: [laps, seen]`");
                continue;
            };
            match vars.iter().find(|x| x.name == name) {
                Some(var) if reportable(&var.ty) => {
                    if !out.iter().any(|n: &String| n == name) {
                        out.push(name.to_string());
                    }
                }
                Some(var) => {
                    let msg = format!(
                        "`{name}` holds {}, which a study cannot add up",
                        var.ty.name()
                    );
                    self.err(
                        ctx,
                        "mission::report",
                        item.span,
                        msg,
                        "not a number, flag or text",
                    );
                    self.help("report a number (`int`, `float`, `duration`), a `bool` or a `string`: e.g. a count kept in a script");
                }
                None => {
                    let names: Vec<&str> = vars.iter().map(|x| x.name.as_str()).collect();
                    let msg = format!(
                        "`report:` names `{name}`, which is not a parameter, variable or action output"
                    );
                    self.err(ctx, "mission::report", item.span, msg, "unknown name");
                    match did_you_mean(name, names.iter().copied()) {
                        Some(s) => self.help(format!("did you mean `{s}`?")),
                        None => self.help(format!(
                            "declare it under `blackboard:` (e.g. `{name}: 0`); the mission has {}",
                            if names.is_empty() {
                                "none".into()
                            } else {
                                names.join(", ")
                            }
                        )),
                    }
                }
            }
        }
        out
    }

    /// Parses `on_halt:`: `hold`, `release`, or `{carry_to: LOCATION}`.
    fn on_halt(&mut self, ctx: Ctx, v: &Value) -> Option<OnHalt> {
        match (v.as_str(), v.as_map()) {
            (Some("hold"), _) => return Some(OnHalt::Hold),
            (Some("release"), _) => return Some(OnHalt::Release),
            (_, Some([(k, to)])) if k.name == "carry_to" => match to.as_str() {
                Some(name) if !name.trim().is_empty() => {
                    return Some(OnHalt::CarryTo(name.to_string()));
                }
                _ => {
                    self.err(
                        ctx,
                        "mission::on_halt",
                        to.span,
                        format!("`carry_to` needs a location name, found {}", to.describe()),
                        "expected a location from the location library",
                    );
                    self.help("e.g. `on_halt: { carry_to: staging }`");
                    return None;
                }
            },
            _ => {}
        }
        self.err(
            ctx,
            "mission::on_halt",
            v.span,
            format!(
                "`on_halt` is `hold`, `release` or `{{ carry_to: LOCATION }}`, not {}",
                v.describe()
            ),
            "what to do with a held instrument when the run halts",
        );
        self.help("`hold` (the default) keeps the magnet on and the robot stopped; `carry_to` drives it to a safe place and puts it down; `release` lets it go where the robot stands");
        None
    }

    /// Parses `params:` (constants) or `blackboard:` (variables) into variables of a scope.
    pub(super) fn decls(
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
                    let Some(decl) = self.typed_decl(ctx, k, val) else {
                        continue;
                    };
                    decl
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
            if let Some(decl) = self.declare(ctx, k, (ty, default, doc), constant, vars) {
                out.push(decl);
            }
        }
        out
    }

    /// Declares `k` with its type, default and doc in `vars` (a constant when `constant`): its
    /// default must fit its type; a location's or an instrument's default is checked against
    /// the ward like any name the mission uses.
    fn declare(
        &mut self,
        ctx: Ctx,
        k: &Key,
        (ty, default, doc): (ValueType, Option<&Value>, Option<String>),
        constant: bool,
        vars: &mut Vec<Var>,
    ) -> Option<ParamDecl> {
        let initial = match default {
            Some(dv) if !matches!(dv.kind, Kind::Null) => match literal(ArgType::Value(ty), dv) {
                Ok(d) => Some(d),
                Err(e) => {
                    let msg = format!(
                        "the default of `{}` does not fit its type {}: {e}",
                        k.name,
                        ty.name()
                    );
                    self.err(ctx, "mission::param_default", dv.span, msg, "wrong type");
                    return None;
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
        if ty == types::LOCATION
            && let (Some(l), Some(d)) = (&loc, initial.as_ref())
            && let Ok(name) = d.clone().into_string()
        {
            self.use_location(name, l.clone());
        }
        if ty == types::ITEM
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
        Some(ParamDecl {
            name: k.name.clone(),
            ty,
            default: initial,
            doc,
        })
    }

    /// A declaration written out, `{ type: T, default: V, doc: TEXT }`: its type, default and
    /// doc; `None` when its type is missing or unknown (reported).
    fn typed_decl<'v>(
        &mut self,
        ctx: Ctx,
        k: &Key,
        val: &'v Value,
    ) -> Option<(ValueType, Option<&'v Value>, Option<String>)> {
        let mut ty = None;
        let mut default = None;
        let mut doc = None;
        for (pk, pv) in val.as_map().unwrap_or_default() {
            match pk.name.as_str() {
                "type" => match pv
                    .as_str()
                    .map(|s| (s, ValueType::from_name(s, &types::TYPES)))
                {
                    Some((_, Some(t))) => ty = Some(t),
                    Some((s, None)) => {
                        self.err(
                            ctx,
                            "mission::param_type",
                            pv.span,
                            format!("unknown type `{s}`"),
                            "not a type",
                        );
                        let names = ValueType::all(&types::TYPES)
                            .into_iter()
                            .map(|t| t.name())
                            .collect::<Vec<_>>();
                        match did_you_mean(s, names.iter().copied()) {
                            Some(n) => self.help(format!("did you mean `{n}`?")),
                            None => {
                                let also: Vec<&str> =
                                    ValueType::ALIASES.iter().map(|(a, _)| *a).collect();
                                self.help(format!(
                                    "types: {} (also written: {}); docs/missions.md has them all",
                                    names.join(", "),
                                    also.join(", ")
                                ))
                            }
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
                    let msg = format!("unknown key `{other}` in the declaration of `{}`", k.name);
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
        Some((ty?, default, doc))
    }

    /// The action specs a tree value uses (by key), each once.
    pub(super) fn actions_in(&self, v: &Value, out: &mut Vec<&'a ActionSpec>) {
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
}

/// Whether a value of this type can be a mission's reported metric.
fn reportable(ty: &ValueType) -> bool {
    matches!(
        ty,
        ValueType::Int | ValueType::Float | ValueType::Duration | ValueType::Bool | ValueType::Text
    ) || *ty == crate::world::types::ITEM
        || *ty == crate::world::types::LOCATION
}
