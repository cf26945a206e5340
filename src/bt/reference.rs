//! The technician's reference: every value type, built-in node and action, with arguments, types,
//! defaults, outputs and the Rhai builder function that makes each, from the same tables `check`
//! validates against. `errand nodes` prints it as text, Markdown (the tables of
//! `docs/missions.md`, which a test keeps equal to this output) or JSON.

use std::fmt::Write;

use super::action::ActionSpec;
use super::vocabulary::{ArgSpec, BUILTINS, Category, Children, NODE_ATTRIBUTES, ValueType};

/// The node families in the order the reference lists them, with their titles.
const FAMILIES: [(Category, &str); 3] = [
    (Category::Control, "Control nodes"),
    (Category::Decorator, "Decorators"),
    (Category::Leaf, "Leaves"),
];

fn need(a: &ArgSpec) -> String {
    match (a.required, a.default) {
        (true, _) => "required".to_string(),
        (false, Some(d)) => format!("default {d}"),
        (false, None) => "optional".to_string(),
    }
}

/// The reference as plain text for the terminal.
pub fn text(actions: &[ActionSpec]) -> String {
    let mut out = String::new();
    let arg_lines = |out: &mut String, args: &[ArgSpec]| {
        for a in args {
            let _ = writeln!(
                out,
                "      {:<10} {} ({}): {}",
                a.name,
                a.ty.describe(),
                need(a),
                a.doc
            );
        }
    };
    for (cat, title) in FAMILIES {
        let _ = writeln!(out, "{title}:");
        for t in BUILTINS.iter().filter(|t| t.category == cat) {
            let _ = writeln!(out, "  {}: {}", t.name, t.doc);
            arg_lines(&mut out, t.args);
        }
        out.push('\n');
    }
    let _ = writeln!(out, "Robot actions:");
    for a in actions {
        let _ = writeln!(out, "  {}: {}", a.name, a.doc);
        arg_lines(&mut out, a.args);
        for o in a.outputs {
            let _ = writeln!(out, "      -> {:<7} {}: {}", o.name, o.ty.name(), o.doc);
        }
    }
    let _ = writeln!(
        out,
        "\nEvery node may also carry `name: TEXT` and `when: CONDITION` (skipped when false)."
    );
    out
}

/// Text safe inside a Markdown table cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// How the Rhai front end makes a node: the builder functions registered for it.
fn rhai_forms(
    name: &str,
    category: Category,
    children: Children,
    args: &[ArgSpec],
    shorthand: Option<&str>,
) -> String {
    let forms: Vec<String> = match (category, children) {
        (Category::Control, Children::Many) if args.is_empty() => {
            vec![format!("{name}([child, ...])")]
        }
        (Category::Control, Children::Many) => vec![
            format!("{name}([child, ...])"),
            format!("{name}(#{{ args }}, [child, ...])"),
        ],
        (Category::Decorator, Children::One) => match args.first() {
            None => vec![format!("{name}(child)")],
            Some(first) => vec![
                format!("{name}({}, child)", first.name),
                format!("{name}(#{{ args }}, child)"),
            ],
        },
        _ if args.is_empty() => vec![format!("{name}(#{{}})")],
        _ => {
            let mut v = vec![format!("{name}(#{{ args }})")];
            v.extend(shorthand.map(|s| format!("{name}({s})")));
            v
        }
    };
    forms
        .iter()
        .map(|f| format!("`{f}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn md_args(out: &mut String, args: &[ArgSpec], shorthand: Option<&str>) {
    if args.is_empty() {
        let _ = writeln!(out, "No arguments.\n");
        return;
    }
    let _ = writeln!(out, "| argument | type | required / default | meaning |");
    let _ = writeln!(out, "|---|---|---|---|");
    for a in args {
        let _ = writeln!(
            out,
            "| `{}` | {} | {} | {} |",
            a.name,
            cell(&a.ty.describe()),
            cell(&need(a)),
            cell(a.doc)
        );
    }
    out.push('\n');
    if let Some(s) = shorthand {
        let _ = writeln!(
            out,
            "A plain value stands for `{s}:` (`NODE: VALUE` is `NODE: {{ {s}: VALUE }}`).\n"
        );
    }
}

/// The reference as Markdown: the generated part of `docs/missions.md`.
pub fn markdown(actions: &[ActionSpec], types: &[ValueType]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "### Value types\n");
    let _ = writeln!(out, "| type | also written | what it is |");
    let _ = writeln!(out, "|---|---|---|");
    for t in ValueType::all(types) {
        let also: Vec<String> = ValueType::ALIASES
            .iter()
            .filter(|(_, a)| *a == t)
            .map(|(n, _)| format!("`{n}`"))
            .collect();
        let _ = writeln!(
            out,
            "| `{}` | {} | {} |",
            t.name(),
            if also.is_empty() {
                "".to_string()
            } else {
                also.join(", ")
            },
            cell(t.doc())
        );
    }
    out.push('\n');
    for (cat, title) in FAMILIES {
        let _ = writeln!(out, "### {title}\n");
        for t in BUILTINS.iter().filter(|t| t.category == cat) {
            let _ = writeln!(out, "#### `{}`\n", t.name);
            let _ = writeln!(out, "{}\n", t.doc);
            let kids = match t.children {
                Children::None => "none",
                Children::One => "exactly one, under `do:` (or directly when it has no arguments)",
                Children::Many => "a list of one or more, directly or under `do:`",
            };
            let _ = writeln!(out, "Children: {kids}.\n");
            md_args(&mut out, t.args, t.shorthand);
            let _ = writeln!(
                out,
                "Rhai: {}.\n",
                rhai_forms(t.name, t.category, t.children, t.args, t.shorthand)
            );
        }
    }
    let _ = writeln!(out, "### Robot actions\n");
    for a in actions {
        let _ = writeln!(out, "#### `{}`\n", a.name);
        let _ = writeln!(out, "{}\n", a.doc);
        md_args(&mut out, a.args, a.shorthand);
        if !a.outputs.is_empty() {
            let _ = writeln!(out, "Writes to the blackboard:\n");
            let _ = writeln!(out, "| output | type | what it holds |");
            let _ = writeln!(out, "|---|---|---|");
            for o in a.outputs {
                let _ = writeln!(
                    out,
                    "| `{}` | `{}` | {} |",
                    o.name,
                    o.ty.name(),
                    cell(o.doc)
                );
            }
            out.push('\n');
        }
        let mut forms = vec![format!("`{}(#{{ args }})`", a.name)];
        if let Some(s) = a.shorthand {
            forms.push(format!("`{}({s})`", a.name));
        }
        if a.args.iter().all(|x| !x.required) {
            forms.push(format!("`{}()`", a.name));
        }
        let _ = writeln!(out, "Rhai: {}.\n", forms.join(", "));
    }
    let attrs: Vec<String> = NODE_ATTRIBUTES.iter().map(|a| format!("`{a}:`")).collect();
    let _ = writeln!(
        out,
        "### Any node\n\nEvery node may also carry {}: `name: TEXT` names it in traces and messages; \
         `when: CONDITION` (a Rhai condition) skips it when false. In Rhai: `named(node, \"TEXT\")`, \
         `when(node, \"CONDITION\")`.",
        attrs.join(" and ")
    );
    out
}

fn json_args(args: &[ArgSpec]) -> serde_json::Value {
    args.iter()
        .map(|a| {
            serde_json::json!({
                "name": a.name,
                "type": a.ty.describe(),
                "value_type": a.ty.value_type().map(ValueType::name),
                "required": a.required,
                "default": a.default,
                "doc": a.doc,
            })
        })
        .collect()
}

/// The reference as one JSON document (`errand nodes --json`).
pub fn json(actions: &[ActionSpec], types: &[ValueType]) -> serde_json::Value {
    let family = |c: Category| match c {
        Category::Control => "control",
        Category::Decorator => "decorator",
        Category::Leaf => "leaf",
        Category::Action => "action",
    };
    let nodes: Vec<serde_json::Value> = BUILTINS
        .iter()
        .map(|t| {
            serde_json::json!({
                "name": t.name,
                "family": family(t.category),
                "children": match t.children {
                    Children::None => "none",
                    Children::One => "one",
                    Children::Many => "many",
                },
                "shorthand": t.shorthand,
                "args": json_args(t.args),
                "doc": t.doc,
            })
        })
        .collect();
    let acts: Vec<serde_json::Value> = actions
        .iter()
        .map(|a| {
            serde_json::json!({
                "name": a.name,
                "family": "action",
                "shorthand": a.shorthand,
                "args": json_args(a.args),
                "outputs": a.outputs.iter().map(|o| serde_json::json!({
                    "name": o.name, "type": o.ty.name(), "doc": o.doc,
                })).collect::<Vec<_>>(),
                "doc": a.doc,
            })
        })
        .collect();
    let types: Vec<serde_json::Value> = ValueType::all(types)
        .iter()
        .map(|t| {
            serde_json::json!({
                "name": t.name(),
                "aliases": ValueType::ALIASES.iter().filter(|(_, a)| a == t).map(|(n, _)| *n).collect::<Vec<_>>(),
                "doc": t.doc(),
            })
        })
        .collect();
    serde_json::json!({
        "types": types,
        "nodes": nodes,
        "actions": acts,
        "attributes": NODE_ATTRIBUTES,
    })
}
