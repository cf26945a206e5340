//! A tree in other forms: indented text for the terminal, Graphviz dot, and BehaviorTree.CPP 4
//! XML that Groot2 opens (one `<BehaviorTree>`, subtrees inlined, and a `<TreeNodesModel>`
//! declaring every action used with its ports, from the registry's declarations).

use std::fmt::Write;

use super::action::ActionSpec;
use super::tree::{Arg, LogPiece, NodeId, NodeKind, Tree};
use super::vocabulary::{BtCpp, builtin};

/// The tree as indented text, one node a line, with its arguments and guard.
pub fn text(tree: &Tree) -> String {
    let mut out = format!("{} ({})\n", tree.name, tree.file);
    if !tree.params.is_empty() {
        let ps: Vec<String> = tree
            .params
            .iter()
            .map(|p| match &p.default {
                Some(d) => format!("{}: {} = {}", p.name, p.ty.name(), shown(d)),
                None => format!("{}: {} (required)", p.name, p.ty.name()),
            })
            .collect();
        let _ = writeln!(out, "params: {}", ps.join(", "));
    }
    text_node(tree, tree.root, "", "", &mut out);
    out
}

fn shown(d: &rhai::Dynamic) -> String {
    Arg::Lit(d.clone()).display()
}

fn label(tree: &Tree, id: NodeId) -> String {
    let n = tree.node(id);
    let mut s = n.type_name.clone();
    if let Some(name) = &n.name {
        let _ = write!(s, " \"{name}\"");
    }
    match &n.kind {
        NodeKind::Condition { source, .. } | NodeKind::Script { source, .. } => {
            let _ = write!(s, " `{}`", one_line(source));
        }
        NodeKind::Subtree { file, mission, .. } => {
            let _ = write!(s, " {mission} ({file})");
        }
        _ => {}
    }
    for (k, v) in &n.shown_args {
        if matches!(n.kind, NodeKind::Condition { .. } | NodeKind::Script { .. }) {
            continue;
        }
        let _ = write!(s, " {k}={v}");
    }
    if let NodeKind::Subtree { bindings, .. } = &n.kind {
        for (k, v) in bindings {
            let _ = write!(s, " {k}={}", v.display());
        }
    }
    if let Some((g, _)) = &n.guard {
        let _ = write!(s, " when `{}`", one_line(g));
    }
    s
}

/// The tree as one JSON document (`tree --json`): the mission, its parameters, and each node
/// with its type, name, path, arguments as written, guard, place in the file and children.
pub fn json(tree: &Tree) -> serde_json::Value {
    fn node(tree: &Tree, id: NodeId) -> serde_json::Value {
        let n = tree.node(id);
        let args: serde_json::Map<String, serde_json::Value> = n
            .shown_args
            .iter()
            .map(|(k, v)| (k.clone(), v.clone().into()))
            .collect();
        let at = n.loc.as_ref().map(|l| {
            let (line, column) = l.file.line_col(l.span.start);
            serde_json::json!({"file": l.file.name(), "line": line, "column": column})
        });
        serde_json::json!({
            "type": n.type_name,
            "name": n.name,
            "path": n.path,
            "args": args,
            "when": n.guard.as_ref().map(|(g, _)| one_line(g)),
            "at": at,
            "children": n.children.iter().map(|&c| node(tree, c)).collect::<Vec<_>>(),
        })
    }
    let params: Vec<serde_json::Value> = tree
        .params
        .iter()
        .map(|p| {
            serde_json::json!({
                "name": p.name,
                "type": p.ty.name(),
                "default": p.default.as_ref().map(shown),
            })
        })
        .collect();
    serde_json::json!({
        "mission": tree.name,
        "file": tree.file,
        "nodes": tree.len(),
        "params": params,
        "root": node(tree, tree.root),
    })
}

pub(crate) fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn text_node(tree: &Tree, id: NodeId, first: &str, rest: &str, out: &mut String) {
    let _ = writeln!(out, "{first}{}", label(tree, id));
    let children = &tree.node(id).children;
    for (i, &c) in children.iter().enumerate() {
        let last = i + 1 == children.len();
        let (f, r) = if last {
            ("└── ", "    ")
        } else {
            ("├── ", "│   ")
        };
        text_node(tree, c, &format!("{rest}{f}"), &format!("{rest}{r}"), out);
    }
}

/// The tree as a Graphviz digraph (`errand tree M --format dot | dot -Tpng`).
pub fn dot(tree: &Tree) -> String {
    let mut out = String::from("digraph mission {\n  node [fontname=\"Helvetica\"];\n");
    let _ = writeln!(out, "  label=\"{}\";", esc_dot(&tree.name));
    for (i, n) in tree.nodes.iter().enumerate() {
        if n.type_name.is_empty() {
            continue;
        }
        let shape = match n.kind {
            NodeKind::Sequence
            | NodeKind::Fallback
            | NodeKind::ReactiveSequence
            | NodeKind::ReactiveFallback
            | NodeKind::SequenceWithMemory
            | NodeKind::IfThenElse
            | NodeKind::WhileDoElse
            | NodeKind::ParallelAll { .. }
            | NodeKind::Parallel { .. } => "box, style=rounded",
            NodeKind::Condition { .. } => "ellipse",
            NodeKind::Action { .. } => "box, style=filled, fillcolor=\"#e8f0fe\"",
            NodeKind::Subtree { .. } => "box3d",
            _ => "box",
        };
        let _ = writeln!(
            out,
            "  n{i} [label=\"{}\", shape={shape}];",
            esc_dot(&label(tree, i as NodeId))
        );
        for (j, c) in n.children.iter().enumerate() {
            let _ = writeln!(out, "  n{i} -> n{c} [label=\"{j}\"];");
        }
    }
    out.push_str("}\n");
    out
}

fn esc_dot(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

fn esc_xml(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\n' => o.push_str("&#10;"),
            c => o.push(c),
        }
    }
    o
}

/// A value as a BehaviorTree.CPP port: `{name}` for a blackboard reference.
/// A port's text with an inlined subtree's parameter replaced (`{tray}` → `{from}`, `{kind}` →
/// its default).
fn substituted(v: &str, subst: &Subst) -> String {
    v.strip_prefix('{')
        .and_then(|r| r.strip_suffix('}'))
        .and_then(|name| subst.iter().find(|(n, _)| n == name))
        .map_or_else(|| v.to_string(), |(_, t)| t.clone())
}

pub(crate) fn port(a: &Arg) -> String {
    match a {
        Arg::Ref(n) => format!("{{{n}}}"),
        lit => lit.display(),
    }
}

pub(crate) fn msec(a: &Arg) -> String {
    match a {
        Arg::Ref(n) => format!("{{{n}}}"),
        Arg::Lit(d) => {
            let s = d
                .as_float()
                .ok()
                .or_else(|| d.as_int().ok().map(|i| i as f64))
                .unwrap_or(0.0);
            format!("{}", (s * 1000.0).round() as i64)
        }
    }
}

pub(crate) fn pieces(p: &[LogPiece]) -> String {
    p.iter()
        .map(|x| match x {
            LogPiece::Text(t) => t.clone(),
            LogPiece::Var(v) => format!("{{{v}}}"),
            LogPiece::Reason => "{reason}".into(),
            LogPiece::MissionTime => "{mission_time}".into(),
        })
        .collect()
}

/// The tree as BehaviorTree.CPP 4 XML. Nodes BT.CPP has are written as its built-ins
/// (`RetryUntilSuccessful`, `ScriptCondition`, `Sleep`, ...); errand's own leaves (`Log`, `Fail`)
/// and every action are declared in the `<TreeNodesModel>` with their ports.
pub fn btcpp(tree: &Tree, actions: &[ActionSpec]) -> String {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<root BTCPP_format=\"4\" main_tree_to_execute=\"{}\">",
        esc_xml(&tree.name)
    );
    let _ = writeln!(out, "  <BehaviorTree ID=\"{}\">", esc_xml(&tree.name));
    // The blackboard's variables start at their values: a Script named `errand blackboard`
    // ahead of the root (BT.CPP has no declarations; `import btcpp` reads it back as them).
    // An inlined subtree's own variables are declared with the mission's (one blackboard).
    let mut vars: Vec<String> = Vec::new();
    for v in tree
        .scopes
        .iter()
        .flat_map(|s| &s.vars)
        .filter(|v| !v.constant && v.loc.is_some())
    {
        let decl = format!("{} := {}", v.name, shown(&v.initial));
        if !vars
            .iter()
            .any(|d| d.split(" := ").next() == Some(v.name.as_str()))
        {
            vars.push(decl);
        }
    }
    if vars.is_empty() {
        xml_node(tree, actions, tree.root, 2, &mut out, &Vec::new());
    } else {
        out.push_str("    <Sequence>\n");
        let _ = writeln!(
            out,
            "      <Script name=\"errand blackboard\" code=\"{}\"/>",
            esc_xml(&vars.join("; "))
        );
        xml_node(tree, actions, tree.root, 3, &mut out, &Vec::new());
        out.push_str("    </Sequence>\n");
    }
    out.push_str("  </BehaviorTree>\n  <TreeNodesModel>\n");
    // The mission's parameters, as the ports of its tree (what a host sets, or a SubTree
    // remaps), with their types and defaults (durations in seconds).
    if !tree.params.is_empty() {
        let _ = writeln!(out, "    <SubTree ID=\"{}\">", esc_xml(&tree.name));
        for p in &tree.params {
            let default = p
                .default
                .as_ref()
                .map(|d| format!(" default=\"{}\"", esc_xml(&shown(d))))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "      <input_port name=\"{}\" type=\"{}\"{default}>{}</input_port>",
                esc_xml(&p.name),
                p.ty.cpp_type(),
                esc_xml(p.doc.as_deref().unwrap_or(""))
            );
        }
        out.push_str("    </SubTree>\n");
    }
    // errand's own leaves, declared once each, in the order of the node table.
    for t in super::vocabulary::BUILTINS {
        if let Some(model) = t.btcpp_model
            && tree.nodes.iter().any(|n| n.type_name == t.name)
        {
            out.push_str(model);
        }
    }
    for name in tree.actions_used() {
        let Some(spec) = actions.iter().find(|a| a.name == name) else {
            continue;
        };
        let _ = writeln!(out, "    <Action ID=\"{}\">", esc_xml(spec.name));
        for a in spec.args {
            let ty = a.ty.value_type().map_or("std::string", |t| t.cpp_type());
            // BT.CPP reads a double port's default as a number: durations become seconds.
            let default = a
                .default
                .map(|d| match a.ty.value_type() {
                    Some(super::ValueType::Duration) => super::duration::parse_duration(d)
                        .map_or_else(|_| d.to_string(), |s| s.to_string()),
                    _ => d.to_string(),
                })
                .map(|d| format!(" default=\"{}\"", esc_xml(&d)))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "      <input_port name=\"{}\" type=\"{ty}\"{default}>{}</input_port>",
                esc_xml(a.name),
                esc_xml(a.doc)
            );
        }
        for o in spec.outputs {
            let _ = writeln!(
                out,
                "      <output_port name=\"{}\" type=\"{}\">{}</output_port>",
                esc_xml(o.name),
                o.ty.cpp_type(),
                esc_xml(o.doc)
            );
        }
        out.push_str("    </Action>\n");
    }
    out.push_str("  </TreeNodesModel>\n</root>\n");
    out
}

/// A subtree's parameters as its inlined nodes must write them: the port text of each (its
/// binding, itself written in the including tree's terms, or its default).
type Subst = Vec<(String, String)>;

fn xml_node(
    tree: &Tree,
    actions: &[ActionSpec],
    id: NodeId,
    depth: usize,
    out: &mut String,
    subst: &Subst,
) {
    let n = tree.node(id);
    let pad = "  ".repeat(depth);
    let mut attrs: Vec<(String, String)> = Vec::new();
    if let Some(name) = &n.name {
        attrs.push(("name".into(), name.clone()));
    }
    if let Some((g, _)) = &n.guard {
        attrs.push(("_skipIf".into(), format!("!({})", one_line(g))));
    }
    let tag: String = match &n.kind {
        NodeKind::Action { action, args } => {
            for a in args.iter().filter(|a| a.given) {
                attrs.push((a.name.to_string(), port(&a.value)));
            }
            // Outputs go to the blackboard entry of the same name.
            if let Some(spec) = actions.iter().find(|s| s.name == action) {
                for o in spec.outputs {
                    attrs.push((o.name.to_string(), format!("{{{}}}", o.name)));
                }
            }
            action.clone()
        }
        kind => match builtin(&n.type_name).map(|t| (t.btcpp)(kind, &mut attrs)) {
            Some(BtCpp::Tag(tag)) => tag.to_string(),
            Some(BtCpp::Wrapped { outer, inner }) => {
                let _ = writeln!(out, "{pad}<{outer}>");
                let indent = format!("{pad}  ");
                let _ = writeln!(out, "{indent}<{inner}{}>", attr_text(&attrs));
                for &c in &n.children {
                    xml_node(tree, actions, c, depth + 2, out, subst);
                }
                let _ = writeln!(out, "{indent}</{inner}>\n{pad}</{outer}>");
                return;
            }
            Some(BtCpp::Inline) => {
                // The included tree, written in place: its parameters become what they are
                // bound to (or their defaults), as BT.CPP has one blackboard here.
                let inner = match &n.kind {
                    NodeKind::Subtree {
                        bindings,
                        inner_scope,
                        ..
                    } => tree
                        .scopes
                        .get(*inner_scope)
                        .map(|sc| {
                            sc.vars
                                .iter()
                                .filter(|v| v.constant)
                                .map(|v| {
                                    let text = match bindings.iter().find(|(b, _)| *b == v.name) {
                                        Some((_, a)) => substituted(&port(a), subst),
                                        None => shown(&v.initial),
                                    };
                                    (v.name.clone(), text)
                                })
                                .collect()
                        })
                        .unwrap_or_default(),
                    _ => subst.clone(),
                };
                for &c in &n.children {
                    xml_node(tree, actions, c, depth, out, &inner);
                }
                return;
            }
            // Every node is a built-in or an action: the loader makes no other.
            None => n.type_name.clone(),
        },
    };
    for (_, v) in attrs.iter_mut() {
        *v = substituted(v, subst);
    }
    // BT.CPP's time ports are milliseconds; errand's durations are seconds. A literal is
    // converted here (`msec`); a `$reference` is converted by a Script just before the node,
    // into `{NAME_msec}`, the two in a Sequence (the Script always succeeds, so the Sequence's
    // result is the node's).
    let conversions: Vec<String> = attrs
        .iter_mut()
        .filter(|(k, _)| k.ends_with("msec"))
        .filter_map(|(_, v)| {
            let name = v.strip_prefix('{')?.strip_suffix('}')?.to_string();
            *v = format!("{{{name}_msec}}");
            Some(format!("{name}_msec := {name} * 1000"))
        })
        .collect();
    let (pad, depth) = if conversions.is_empty() {
        (pad, depth)
    } else {
        let _ = writeln!(out, "{pad}<Sequence>");
        let _ = writeln!(
            out,
            "{pad}  <Script code=\"{}\"/>",
            esc_xml(&conversions.join("; "))
        );
        (format!("{pad}  "), depth + 1)
    };
    if n.children.is_empty() {
        let _ = writeln!(out, "{pad}<{tag}{}/>", attr_text(&attrs));
    } else {
        let _ = writeln!(out, "{pad}<{tag}{}>", attr_text(&attrs));
        for &c in &n.children {
            xml_node(tree, actions, c, depth + 1, out, subst);
        }
        let _ = writeln!(out, "{pad}</{tag}>");
    }
    if !conversions.is_empty() {
        let _ = writeln!(out, "{}</Sequence>", "  ".repeat(depth - 1));
    }
}

fn attr_text(attrs: &[(String, String)]) -> String {
    attrs
        .iter()
        .map(|(k, v)| format!(" {k}=\"{}\"", esc_xml(v)))
        .collect()
}
