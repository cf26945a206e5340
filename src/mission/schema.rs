//! The JSON Schema (draft 2020-12) of a YAML mission, generated from the declarations `check`
//! uses: the mission keys, the value types, every built-in node and action with its arguments,
//! their types, enums and descriptions. Editors (yaml-language-server) complete and validate
//! with it; `check` remains the judge of what the schema cannot say (names in the ward, `$`
//! references in scope, scripts).

use crate::world::types;
use serde_json::{Value as Json, json};

use crate::bt::vocabulary::{BUILTINS, NODE_ATTRIBUTES};
use crate::bt::{ActionSpec, ArgSpec, ArgType, Category, Children, ValueType};

/// `$name`: a parameter, a blackboard variable or an action's output.
const REFERENCE: &str = "^\\$[A-Za-z_][A-Za-z0-9_]*$";

/// A duration as `parse_duration` reads it: a number and an optional unit.
const DURATION: &str = "^\\s*[+]?[0-9]*\\.?[0-9]+\\s*(ms|msec|millis|s|sec|secs|second|seconds|min|mins|minute|minutes|h|hr|hour|hours)?\\s*$";

fn reference() -> Json {
    json!({"type": "string", "pattern": REFERENCE})
}

fn pose() -> Json {
    json!({"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3})
}

/// The schema of a value of a type, literal or `$reference`.
fn value(t: ValueType) -> Json {
    match t {
        ValueType::Bool => json!({"anyOf": [{"type": "boolean"}, reference()]}),
        ValueType::Int => json!({"anyOf": [{"type": "integer"}, reference()]}),
        ValueType::Float => json!({"anyOf": [{"type": "number"}, reference()]}),
        ValueType::Duration => {
            json!({"title": "duration (2s, 250ms, 1.5min, or seconds)", "anyOf": [
                {"type": "number", "minimum": 0},
                {"type": "string", "pattern": DURATION},
                reference(),
            ]})
        }
        types::POSE => json!({"anyOf": [pose(), reference()]}),
        types::PLACE => json!({"anyOf": [{"type": "string"}, pose()]}),
        ValueType::Text | ValueType::Domain(_) => json!({"type": "string"}),
        ValueType::Any => json!({}),
    }
}

fn arg_schema(a: &ArgSpec) -> Json {
    let mut s = match a.ty {
        ArgType::Value(t) => value(t),
        ArgType::Count => json!({"anyOf": [{"type": "integer", "minimum": 1}, reference()]}),
        ArgType::Expr | ArgType::Script | ArgType::Template | ArgType::File => {
            json!({"type": "string"})
        }
        ArgType::Choice(words) => json!({"enum": words}),
        ArgType::Params => json!({"type": "object"}),
    };
    let need = match (a.required, a.default) {
        (true, _) => "required".to_string(),
        (false, Some(d)) => format!("default {d}"),
        (false, None) => "optional".to_string(),
    };
    if let Some(m) = s.as_object_mut() {
        m.insert(
            "description".into(),
            format!("{} ({}, {need})", a.doc, a.ty.describe()).into(),
        );
    }
    s
}

/// The mapping of a node's arguments, plus `do:` when it takes children that way.
fn args_object(args: &[ArgSpec], children: Option<Json>) -> Json {
    let mut props = serde_json::Map::new();
    for a in args {
        props.insert(a.name.into(), arg_schema(a));
    }
    let mut required: Vec<&str> = args.iter().filter(|a| a.required).map(|a| a.name).collect();
    if let Some(c) = children {
        props.insert("do".into(), c);
        required.push("do");
    }
    json!({
        "type": "object",
        "properties": props,
        "required": required,
        "additionalProperties": false,
    })
}

fn node_ref() -> Json {
    json!({"$ref": "#/$defs/node"})
}

fn node_list() -> Json {
    json!({"type": "array", "items": node_ref(), "minItems": 1})
}

/// What may follow a node's key: its arguments, its children, its plain form.
fn kind_schema(
    category: Category,
    children: Children,
    args: &[ArgSpec],
    shorthand: Option<&str>,
    doc: &str,
) -> Json {
    let mut forms: Vec<Json> = match (category, children) {
        (_, Children::Many) => vec![node_list(), args_object(args, Some(node_list()))],
        (_, Children::One) if args.is_empty() => {
            vec![node_ref(), args_object(args, Some(node_ref()))]
        }
        (_, Children::One) => vec![args_object(args, Some(node_ref()))],
        (_, Children::None) => vec![args_object(args, None)],
    };
    if let Some(s) = shorthand.and_then(|s| args.iter().find(|a| a.name == s)) {
        forms.push(arg_schema(s));
    }
    json!({"description": doc, "anyOf": forms})
}

/// The schema of a YAML mission with these actions.
pub fn schema(actions: &[ActionSpec]) -> Json {
    let mut kinds = serde_json::Map::new();
    let mut one_of = Vec::new();
    for t in BUILTINS {
        kinds.insert(
            t.name.into(),
            kind_schema(t.category, t.children, t.args, t.shorthand, t.doc),
        );
        one_of.push(json!({"required": [t.name]}));
    }
    for a in actions {
        kinds.insert(
            a.name.into(),
            kind_schema(Category::Action, Children::None, a.args, a.shorthand, a.doc),
        );
        one_of.push(json!({"required": [a.name]}));
    }
    for attr in NODE_ATTRIBUTES {
        let doc = match *attr {
            "name" => "names the node in traces, messages and `errand tree`",
            "when" => "a guard (a Rhai condition): the node is skipped when it is false",
            _ => "",
        };
        kinds.insert(
            (*attr).into(),
            json!({"type": "string", "description": doc}),
        );
    }
    let type_names: Vec<&str> = ValueType::all(&types::TYPES)
        .iter()
        .map(|t| t.name())
        .chain(ValueType::ALIASES.iter().map(|(a, _)| *a))
        .collect();
    let declarations = json!({
        "type": "object",
        "propertyNames": {"pattern": "^[A-Za-z_][A-Za-z0-9_]*$"},
        "additionalProperties": {"anyOf": [
            {
                "type": "object",
                "required": ["type"],
                "properties": {
                    "type": {"enum": type_names, "description": "the value's type"},
                    "default": {"description": "the value when nobody gives one"},
                    "doc": {"type": "string", "description": "one line of what it is"},
                },
                "additionalProperties": false,
            },
            {"not": {"type": "object"}},
        ]},
    });
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "urn:errand:schema:mission",
        "title": "errand mission",
        "description": "A mission: a behavior tree of control nodes, decorators, leaves and robot actions (docs/missions.md).",
        "type": "object",
        "required": ["mission", "tree"],
        "additionalProperties": false,
        "properties": {
            "mission": {"type": "string", "description": "the mission's name"},
            "doc": {"type": "string", "description": "one line of what the mission does"},
            "on_halt": {
                "description": "what a halted run does with a held instrument (docs/safety.md)",
                "anyOf": [
                    {"enum": ["hold", "release"]},
                    {
                        "type": "object",
                        "required": ["carry_to"],
                        "properties": {"carry_to": {"type": "string", "description": "a location: drive there and put it down"}},
                        "additionalProperties": false,
                    },
                ],
            },
            "params": {"$ref": "#/$defs/declarations", "description": "parameters: constants a run, a request or a subtree may set"},
            "blackboard": {"$ref": "#/$defs/declarations", "description": "variables the tree reads and writes while it runs"},
            "report": {
                "description": "blackboard values a run reports at its end (run --json, the summary) and a study adds up (errand sim, --require)",
                "anyOf": [
                    {"type": "string"},
                    {"type": "array", "items": {"type": "string"}},
                ],
            },
            "tree": {"$ref": "#/$defs/node", "description": "the root node"},
        },
        "$defs": {
            "declarations": declarations,
            "node": {
                "title": "node",
                "type": "object",
                "description": "a node: its kind as the key, its arguments or children as the value, and maybe `name:` and `when:`",
                "properties": kinds,
                "additionalProperties": false,
                "oneOf": one_of,
            },
        },
    })
}
