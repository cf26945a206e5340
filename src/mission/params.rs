//! Typed values as technicians write them: durations, poses, `--param k=v` overrides.

use crate::world::types;
use rhai::{Array, Dynamic};

use crate::bt::duration::parse_duration;
use crate::bt::{Tree, ValueType};
use crate::diag::{Diagnostic, did_you_mean};

/// Parses a value of type `ty` from command-line text (`--param`, serial requests).
pub fn parse_typed(ty: ValueType, s: &str) -> Result<Dynamic, String> {
    let t = s.trim();
    match ty {
        ValueType::Bool => match t {
            "true" | "yes" | "on" | "1" => Ok(Dynamic::from(true)),
            "false" | "no" | "off" | "0" => Ok(Dynamic::from(false)),
            _ => Err(format!("`{s}` is not true or false")),
        },
        ValueType::Int => t
            .parse::<i64>()
            .map(Dynamic::from)
            .map_err(|_| format!("`{s}` is not an integer")),
        ValueType::Float => t
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .map(Dynamic::from)
            .ok_or_else(|| format!("`{s}` is not a number")),
        ValueType::Duration => parse_duration(t).map(Dynamic::from),
        types::PLACE => match parse_typed(types::POSE, t) {
            Ok(pose) => Ok(pose),
            Err(_) if t.contains(',') => Err(format!("`{s}` is not a pose: write x,y,theta")),
            Err(_) => parse_typed(types::LOCATION, t),
        },
        types::POSE => {
            let parts: Vec<&str> = t
                .trim_start_matches('[')
                .trim_end_matches(']')
                .split(',')
                .collect();
            let nums: Option<Vec<f64>> = parts
                .iter()
                .map(|p| p.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
                .collect();
            match nums {
                Some(n) if n.len() == 3 => Ok(Dynamic::from(
                    n.into_iter().map(Dynamic::from).collect::<Array>(),
                )),
                _ => Err(format!("`{s}` is not a pose: write x,y,theta")),
            }
        }
        // `any`: as the same text would read as a YAML value in the file (`42` a number).
        ValueType::Any if !t.is_empty() => Ok(if let Ok(i) = t.parse::<i64>() {
            Dynamic::from(i)
        } else if let Some(x) = t.parse::<f64>().ok().filter(|x| x.is_finite()) {
            Dynamic::from(x)
        } else if let Ok(b) = t.parse::<bool>() {
            Dynamic::from(b)
        } else {
            Dynamic::from(t.to_string())
        }),
        ValueType::Text | types::LOCATION | types::ITEM | ValueType::Any | ValueType::Domain(_) => {
            if t.is_empty() {
                Err("the value is empty".into())
            } else {
                Ok(Dynamic::from(t.to_string()))
            }
        }
    }
}

/// Applies `--param name=value` overrides to the root mission's parameters.
pub fn apply_params(
    tree: &mut Tree,
    overrides: &[(String, String)],
) -> Result<(), Vec<Diagnostic>> {
    let mut problems = Vec::new();
    for (name, text) in overrides {
        let Some(p) = tree.params.iter_mut().find(|p| &p.name == name) else {
            let mut d = Diagnostic::new(
                "param::unknown",
                format!("mission `{}` has no parameter `{name}`", tree.name),
            );
            let names: Vec<&str> = tree.params.iter().map(|p| p.name.as_str()).collect();
            d = match did_you_mean(name, names.iter().copied()) {
                Some(s) => d.with_help(format!("did you mean `{s}`?")),
                None if names.is_empty() => d.with_help("this mission takes no parameters"),
                None => d.with_help(format!("its parameters: {}", names.join(", "))),
            };
            problems.push(d);
            continue;
        };
        match parse_typed(p.ty, text) {
            Ok(v) => {
                p.default = Some(v.clone());
                let root = tree.scopes.first_mut().map(|s| s.vars.iter_mut());
                if let Some(var) = root.into_iter().flatten().find(|v| &v.name == name) {
                    var.initial = v;
                }
            }
            Err(e) => problems.push(
                Diagnostic::new("param::type", format!("--param {name}={text}: {e}"))
                    .with_help(format!("`{name}` is a {} parameter", p.ty.name())),
            ),
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems)
    }
}

/// Parameters without a default that were not given: a run cannot start without them.
pub fn missing_params(tree: &Tree) -> Vec<Diagnostic> {
    tree.params
        .iter()
        .filter(|p| p.default.is_none())
        .map(|p| {
            Diagnostic::new(
                "param::missing",
                format!("mission `{}` needs the parameter `{}`", tree.name, p.name),
            )
            .with_help(format!("give it with --param {}=<{}>", p.name, p.ty.name()))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typed_values_from_text() {
        assert_eq!(parse_typed(ValueType::Int, "3").unwrap().as_int(), Ok(3));
        assert!(parse_typed(ValueType::Int, "three").is_err());
        assert!(parse_typed(types::POSE, "1,2,0.5").unwrap().is_array());
        assert!(parse_typed(types::POSE, "1,2").is_err());
    }
}
