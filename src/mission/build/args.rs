//! Arguments and literals: a `$reference` of a fitting type, or a literal of the right type,
//! and the locations and instruments a tree names.

use super::*;
use crate::world::types;

impl<'a> Builder<'a> {
    pub(super) fn bad_arg(&mut self, ctx: Ctx, node: &str, a: &ArgSpec, v: &Value, e: &str) {
        let msg = format!("`{node}` argument `{}`: {e}", a.name);
        let label = format!("expected {}", a.ty.describe());
        self.err(ctx, "mission::arg_type", v.span, msg, &label);
        self.help(format!("`{}`: {}", a.name, a.doc));
    }

    pub(super) fn arg(&mut self, ctx: Ctx, a: &ArgSpec, v: &Value, node: &str) -> Option<Arg> {
        self.arg_in(ctx, a, v, node, a.name)
    }

    /// Checks one argument: a `$reference` of a fitting type, or a literal of the right type.
    pub(super) fn arg_in(
        &mut self,
        ctx: Ctx,
        a: &ArgSpec,
        v: &Value,
        node: &str,
        shown: &str,
    ) -> Option<Arg> {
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
                        if matches!(w, types::LOCATION | types::PLACE) {
                            self.use_location(s, l);
                        } else if w == types::ITEM {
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
                if matches!(a.ty, ArgType::Value(types::LOCATION | types::PLACE))
                    && let Ok(name) = d.clone().into_string()
                {
                    self.use_location(name, l);
                } else if a.ty == ArgType::Value(types::ITEM)
                    && let Ok(name) = d.clone().into_string()
                {
                    self.use_item(name, l);
                } else if a.ty == ArgType::Value(types::PLACE)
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

    pub(super) fn use_location(&mut self, name: String, loc: Loc) {
        let same = |(n, l): &(String, Loc)| {
            *n == name && l.span == loc.span && l.file.name() == loc.file.name()
        };
        if !self.locations_used.iter().any(same) {
            self.locations_used.push((name, loc));
        }
    }

    pub(super) fn use_item(&mut self, name: String, loc: Loc) {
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
}

pub(super) fn infer_type(v: &Value) -> ValueType {
    match v.kind {
        Kind::Bool(_) => ValueType::Bool,
        Kind::Int(_) => ValueType::Int,
        Kind::Float(_) => ValueType::Float,
        Kind::Str(_) => ValueType::Text,
        Kind::Seq(_) | Kind::Map(_) | Kind::Null => ValueType::Any,
    }
}

/// The runtime value of an argument's declared default (unit when it has none).
pub(super) fn default_of(a: &ArgSpec) -> Dynamic {
    match (a.default, a.ty.value_type()) {
        (Some(d), Some(t)) => super::super::params::parse_typed(t, d).unwrap_or(Dynamic::UNIT),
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

pub(super) fn value_literal(t: ValueType, v: &Value) -> Result<Dynamic, Option<String>> {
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
        (types::LOCATION | types::ITEM, Kind::Str(s)) if !s.trim().is_empty() => {
            Ok(Dynamic::from(s.trim().to_string()))
        }
        (types::PLACE, Kind::Str(s)) if !s.trim().is_empty() => {
            Ok(Dynamic::from(s.trim().to_string()))
        }
        (types::POSE | types::PLACE, Kind::Seq(items)) if items.len() == 3 => {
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

pub(super) fn to_dynamic(v: &Value) -> Dynamic {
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
