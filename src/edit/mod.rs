//! Editing support: what a language server (`errand lsp`) answers about a mission being typed —
//! its problems (the same as `errand check`), completions, hovers and definitions. Everything
//! here works on text that may be broken at any point: an unfinished line, a file that is not
//! YAML yet. Positions are LSP's: 0-based lines and UTF-16 columns. The answers are LSP JSON.

use crate::world::types;
use std::path::{Path, PathBuf};

use serde_json::{Value as Json, json};

use crate::bt::vocabulary::{BUILTINS, NODE_ATTRIBUTES};
use crate::bt::{ActionSpec, ArgSpec, ArgType, Children, ValueType};
use crate::diag::Diagnostic;
use crate::world::Ward;

pub mod context;
pub mod rpc;

use context::{Context, context_at, word_at};

/// A place in a text as LSP has it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Position {
    /// 0-based line.
    pub line: u32,
    /// 0-based column in UTF-16 code units.
    pub character: u32,
}

impl Position {
    /// The LSP JSON form.
    pub fn json(self) -> Json {
        json!({"line": self.line, "character": self.character})
    }
}

/// The byte offset of an LSP position (clamped to the line's end and the text's).
pub fn offset_at(text: &str, p: Position) -> usize {
    let mut start = 0;
    for _ in 0..p.line {
        match text.get(start..).and_then(|t| t.find('\n')) {
            Some(i) => start += i + 1,
            None => return text.len(),
        }
    }
    let line = text.get(start..).unwrap_or("");
    let line = line.split('\n').next().unwrap_or("");
    let mut units = 0u32;
    for (i, c) in line.char_indices() {
        if units >= p.character {
            return start + i;
        }
        units += c.len_utf16() as u32;
    }
    start + line.len()
}

/// The LSP position of a byte offset.
pub fn position_of(text: &str, offset: usize) -> Position {
    let mut off = offset.min(text.len());
    while !text.is_char_boundary(off) {
        off -= 1;
    }
    let before = text.get(..off).unwrap_or("");
    let line = before.bytes().filter(|&b| b == b'\n').count() as u32;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let character = before
        .get(start..)
        .unwrap_or("")
        .chars()
        .map(|c| c.len_utf16() as u32)
        .sum();
    Position { line, character }
}

/// A `file://` URI's path (percent-decoded); `None` for another scheme.
pub fn uri_to_path(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file://")?;
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while let Some(&b) = bytes.get(i) {
        if b == b'%'
            && let Some(h) = rest.get(i + 1..i + 3)
            && let Ok(v) = u8::from_str_radix(h, 16)
        {
            out.push(v);
            i += 3;
        } else {
            out.push(b);
            i += 1;
        }
    }
    String::from_utf8(out).ok().map(PathBuf::from)
}

/// The `file://` URI of a path (bytes outside the unreserved set percent-encoded).
pub fn path_to_uri(path: &Path) -> String {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut out = String::from("file://");
    for b in abs.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// A diagnostic as LSP publishes it: the primary label's range, `errand::` code, the help
/// after the message, the other labels as related information.
pub fn lsp_diagnostic(d: &Diagnostic, severity: u8) -> Json {
    let (range, related) = match &d.file {
        Some(f) => {
            let text = f.text();
            let range_of = |s: &crate::diag::Span| {
                json!({
                    "start": position_of(text, s.start).json(),
                    "end": position_of(text, s.start + s.len).json(),
                })
            };
            let range = d
                .labels
                .first()
                .map(|(s, _)| range_of(s))
                .unwrap_or_else(|| json!({"start": {"line": 0, "character": 0}, "end": {"line": 0, "character": 0}}));
            let uri = path_to_uri(Path::new(f.name()));
            let related: Vec<Json> = d
                .labels
                .iter()
                .skip(1)
                .map(|(s, l)| json!({"location": {"uri": uri, "range": range_of(s)}, "message": l}))
                .collect();
            (range, related)
        }
        None => (
            json!({"start": {"line": 0, "character": 0}, "end": {"line": 0, "character": 0}}),
            Vec::new(),
        ),
    };
    let message = match &d.help {
        Some(h) => format!("{}\nhelp: {h}", d.message),
        None => d.message.clone(),
    };
    let mut j = json!({
        "range": range,
        "severity": severity,
        "code": format!("errand::{}", d.code),
        "source": "errand",
        "message": message,
    });
    if !related.is_empty()
        && let Some(m) = j.as_object_mut()
    {
        m.insert("relatedInformation".into(), related.into());
    }
    j
}

/// Whether a document is a mission errand checks: a `.rhai` script, or YAML with `mission:`.
pub fn is_mission(path: &Path, text: &str) -> bool {
    match path.extension().and_then(|e| e.to_str()) {
        Some("rhai") => true,
        Some("yaml" | "yml") => text.lines().any(|l| l.starts_with("mission:")),
        _ => false,
    }
}

/// Every problem `errand check` finds in the mission `text` at `path`, grouped by the file each
/// is in (a subtree's problems are in the subtree), as `(path, LSP diagnostics)`. The document's
/// own entry is always there, empty when it is clean.
pub fn diagnostics(
    path: &Path,
    text: &str,
    actions: &[ActionSpec],
    ward: Option<&Ward>,
) -> Vec<(PathBuf, Vec<Json>)> {
    let found = match ward {
        Some(w) => crate::mission::check_text_in(path, text, actions, w),
        None => match crate::mission::load_text(&path.display().to_string(), text, actions) {
            Ok(t) => crate::mission::warnings(&t),
            Err(d) => d,
        },
    };
    let mut out: Vec<(PathBuf, Vec<Json>)> = vec![(path.to_path_buf(), Vec::new())];
    for d in &found {
        let file = d
            .file
            .as_ref()
            .map_or_else(|| path.to_path_buf(), |f| PathBuf::from(f.name()));
        let j = lsp_diagnostic(d, if d.warning { 2 } else { 1 });
        match out.iter_mut().find(|(p, _)| *p == file) {
            Some((_, list)) => list.push(j),
            None => out.push((file, vec![j])),
        }
    }
    out
}

/// The markdown a hover shows for a node or an action.
fn node_doc(name: &str, doc: &str, args: &[ArgSpec], outputs: &[(&str, &str)]) -> String {
    let mut s = format!("**{name}**: {doc}\n");
    if !args.is_empty() {
        s.push('\n');
        for a in args {
            let need = match (a.required, a.default) {
                (true, _) => "required".to_string(),
                (false, Some(d)) => format!("default `{d}`"),
                (false, None) => "optional".to_string(),
            };
            s.push_str(&format!(
                "- `{}` ({}, {need}): {}\n",
                a.name,
                a.ty.describe(),
                a.doc
            ));
        }
    }
    for (o, d) in outputs {
        s.push_str(&format!("- writes `{o}`: {d}\n"));
    }
    s
}

/// A node or action of the vocabulary: its arguments, children and docs.
struct Kind<'a> {
    name: &'a str,
    doc: &'a str,
    args: &'a [ArgSpec],
    shorthand: Option<&'a str>,
    children: Children,
    outputs: Vec<(&'a str, &'a str)>,
}

fn kind_named<'a>(name: &str, actions: &'a [ActionSpec]) -> Option<Kind<'a>> {
    if let Some(t) = BUILTINS.iter().find(|t| t.name == name) {
        return Some(Kind {
            name: t.name,
            doc: t.doc,
            args: t.args,
            shorthand: t.shorthand,
            children: t.children,
            outputs: Vec::new(),
        });
    }
    actions.iter().find(|a| a.name == name).map(|a| Kind {
        name: a.name,
        doc: a.doc,
        args: a.args,
        shorthand: a.shorthand,
        children: Children::None,
        outputs: a.outputs.iter().map(|o| (o.name, o.doc)).collect(),
    })
}

/// The parameters, variables and action outputs a mission text declares: `(name, what)`.
fn names_in_scope(text: &str, actions: &[ActionSpec]) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut section: Option<&str> = None;
    let mut child_indent: Option<usize> = None;
    for line in text.lines() {
        let indent = line.len() - line.trim_start().len();
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        if indent == 0 {
            section = ["params", "blackboard"]
                .into_iter()
                .find(|s| t.strip_prefix(s).is_some_and(|r| r.starts_with(':')));
            child_indent = None;
            continue;
        }
        let Some(sec) = section else {
            continue;
        };
        let ci = *child_indent.get_or_insert(indent);
        if indent == ci
            && let Some((k, v)) = t.split_once(':')
        {
            let what = if sec == "params" {
                "parameter"
            } else {
                "variable"
            };
            out.push((k.trim().to_string(), format!("{what}: {}", v.trim())));
        }
    }
    for a in actions {
        if text.contains(&format!("{}:", a.name)) {
            for o in a.outputs {
                out.push((
                    o.name.to_string(),
                    format!("output of `{}`: {}", a.name, o.doc),
                ));
            }
        }
    }
    out
}

fn item(label: &str, kind: u8, detail: &str, doc: Option<String>) -> Json {
    let mut j = json!({"label": label, "kind": kind, "detail": detail});
    if let (Some(d), Some(m)) = (doc, j.as_object_mut()) {
        m.insert(
            "documentation".into(),
            json!({"kind": "markdown", "value": d}),
        );
    }
    j
}

// LSP CompletionItemKind values.
const KIND_FUNCTION: u8 = 3;
const KIND_FIELD: u8 = 5;
const KIND_VARIABLE: u8 = 6;
const KIND_VALUE: u8 = 12;
const KIND_ENUM_MEMBER: u8 = 20;
const KIND_KEYWORD: u8 = 14;

fn node_items(actions: &[ActionSpec]) -> Vec<Json> {
    let mut out: Vec<Json> = BUILTINS
        .iter()
        .map(|t| {
            item(
                t.name,
                KIND_FUNCTION,
                "node",
                Some(node_doc(t.name, t.doc, t.args, &[])),
            )
        })
        .collect();
    for a in actions {
        let outs: Vec<(&str, &str)> = a.outputs.iter().map(|o| (o.name, o.doc)).collect();
        out.push(item(
            a.name,
            KIND_FUNCTION,
            "robot action",
            Some(node_doc(a.name, a.doc, a.args, &outs)),
        ));
    }
    out
}

fn value_items(ty: ArgType, ward: Option<&Ward>) -> Vec<Json> {
    match ty {
        // errand's library of subtrees (files on the disk are the editor's own to complete).
        ArgType::File => crate::mission::library::SUBTREES
            .iter()
            .map(|s| {
                let doc = s
                    .text
                    .lines()
                    .find_map(|l| l.strip_prefix("doc: "))
                    .map(str::to_string);
                item(
                    &format!("{}{}", crate::mission::library::PREFIX, s.name),
                    KIND_VALUE,
                    "errand's library",
                    doc,
                )
            })
            .collect(),
        ArgType::Value(types::LOCATION | types::PLACE) => ward
            .map(|w| {
                w.locations
                    .iter()
                    .map(|l| {
                        item(
                            &l.name,
                            KIND_VALUE,
                            l.kind.name(),
                            Some(format!(
                                "pose [{:.2}, {:.2}, {:.4}]",
                                l.pose[0], l.pose[1], l.pose[2]
                            )),
                        )
                    })
                    .collect()
            })
            .unwrap_or_default(),
        ArgType::Value(types::ITEM) => ward
            .and_then(|w| w.library.as_ref())
            .map(|lib| {
                lib.instruments
                    .iter()
                    .map(|i| item(&i.id, KIND_VALUE, &i.kind, Some(i.name.clone())))
                    .collect()
            })
            .unwrap_or_default(),
        ArgType::Choice(words) => words
            .iter()
            .map(|w| item(w, KIND_ENUM_MEMBER, "", None))
            .collect(),
        ArgType::Value(ValueType::Bool) => ["true", "false"]
            .iter()
            .map(|w| item(w, KIND_KEYWORD, "bool", None))
            .collect(),
        _ => Vec::new(),
    }
}

/// The completions at `pos` in the mission `text`.
pub fn completion(
    text: &str,
    pos: Position,
    actions: &[ActionSpec],
    ward: Option<&Ward>,
) -> Vec<Json> {
    let off = offset_at(text, pos);
    let is_kind = |k: &str| kind_named(k, actions).is_some();
    match context_at(text, off, &is_kind) {
        Context::MissionKey => crate::mission::MISSION_KEYS
            .iter()
            .map(|k| item(k, KIND_FIELD, "mission key", None))
            .collect(),
        Context::Node => {
            let mut v = node_items(actions);
            v.extend(
                NODE_ATTRIBUTES
                    .iter()
                    .map(|a| item(a, KIND_FIELD, "any node", None)),
            );
            v
        }
        Context::ArgOf(kind) => match kind_named(&kind, actions) {
            // A decorator without arguments takes its child directly.
            Some(k) if k.args.is_empty() && k.children == Children::One => node_items(actions),
            Some(k) => {
                let mut v: Vec<Json> = k
                    .args
                    .iter()
                    .map(|a| {
                        item(
                            a.name,
                            KIND_FIELD,
                            &a.ty.describe(),
                            Some(a.doc.to_string()),
                        )
                    })
                    .collect();
                if k.children != Children::None {
                    v.push(item("do", KIND_FIELD, "children", None));
                }
                v
            }
            None => Vec::new(),
        },
        Context::Declaration => ["type", "default", "doc"]
            .iter()
            .map(|k| item(k, KIND_FIELD, "declaration", None))
            .collect(),
        Context::Reference => names_in_scope(text, actions)
            .into_iter()
            .map(|(n, what)| item(&format!("${n}"), KIND_VARIABLE, &what, None))
            .collect(),
        Context::TypeName => ValueType::all(&types::TYPES)
            .iter()
            .map(|t| {
                item(
                    t.name(),
                    KIND_ENUM_MEMBER,
                    "type",
                    Some(t.doc().to_string()),
                )
            })
            .collect(),
        Context::OnHalt => ["hold", "release"]
            .iter()
            .map(|w| item(w, KIND_ENUM_MEMBER, "on_halt", None))
            .collect(),
        Context::ValueOf { kind, arg } => {
            let Some(k) = kind_named(&kind, actions) else {
                return Vec::new();
            };
            let name = arg.as_deref().or(k.shorthand);
            match name.and_then(|n| k.args.iter().find(|a| a.name == n)) {
                Some(a) => value_items(a.ty, ward),
                None => Vec::new(),
            }
        }
        Context::Nothing => Vec::new(),
    }
}

/// The completions at `pos` in a Rhai mission: the builder functions, and inside a string the
/// ward's locations and instruments.
pub fn completion_rhai(
    text: &str,
    pos: Position,
    actions: &[ActionSpec],
    ward: Option<&Ward>,
) -> Vec<Json> {
    let off = offset_at(text, pos);
    let line_start = text
        .get(..off)
        .and_then(|t| t.rfind('\n'))
        .map_or(0, |i| i + 1);
    let before = text.get(line_start..off).unwrap_or("");
    let in_string = before.matches('"').count() % 2 == 1;
    if in_string {
        let mut v = value_items(ArgType::Value(types::LOCATION), ward);
        v.extend(value_items(ArgType::Value(types::ITEM), ward));
        return v;
    }
    let mut v = node_items(actions);
    for (f, d) in [
        ("mission", "mission(name, #{ params }, tree): the mission"),
        (
            "locations",
            "locations() or locations(kind): the ward's location names",
        ),
        ("named", "named(node, \"text\"): a node with `name:`"),
        ("when", "when(node, \"condition\"): a node with a guard"),
        ("node", "node(kind, value): any node from its YAML form"),
        ("repeat_until_failure", "repeat_until_failure(child)"),
    ] {
        v.push(item(f, KIND_FUNCTION, d, None));
    }
    v
}

/// What a hover at `pos` shows (markdown), if the word there means something.
pub fn hover(
    text: &str,
    pos: Position,
    actions: &[ActionSpec],
    ward: Option<&Ward>,
) -> Option<String> {
    let off = offset_at(text, pos);
    let (word, _) = word_at(text, off)?;
    if let Some(name) = word.strip_prefix('$') {
        return names_in_scope(text, actions)
            .into_iter()
            .find(|(n, _)| n == name)
            .map(|(n, what)| format!("`${n}`: {what}"));
    }
    if let Some(k) = kind_named(word, actions) {
        return Some(node_doc(k.name, k.doc, k.args, &k.outputs));
    }
    let w = ward?;
    if let Some(l) = w.location(word) {
        let mut s = format!(
            "**{}**: {} at [{:.2}, {:.2}, {:.4}]",
            l.name,
            l.kind.name(),
            l.pose[0],
            l.pose[1],
            l.pose[2]
        );
        if !l.bins.is_empty() {
            s.push_str(&format!("; bins: {}", l.bins.join(", ")));
        }
        return Some(s);
    }
    let lib = w.library.as_ref()?;
    let i = lib.instrument(word)?;
    let sides: Vec<&str> = i.sides.iter().map(|s| s.name.as_str()).collect();
    Some(format!(
        "**{}**: {} ({}), {} g, {} A; sides: {}",
        i.id,
        i.name,
        i.kind,
        i.weight_g,
        i.magnet_current_a,
        sides.join(", ")
    ))
}

/// Where what is at `pos` is defined: a subtree's file, a `$parameter`'s declaration, a
/// location's line in `locations.yaml`. `(file, position)`.
pub fn definition(
    path: &Path,
    text: &str,
    pos: Position,
    ward: Option<&Ward>,
) -> Option<(PathBuf, Position)> {
    let off = offset_at(text, pos);
    let line_start = text
        .get(..off)
        .and_then(|t| t.rfind('\n'))
        .map_or(0, |i| i + 1);
    let line = text
        .get(line_start..)
        .and_then(|t| t.split('\n').next())
        .unwrap_or("");
    if line.contains("subtree") || line.trim_start().starts_with("file:") {
        let (file, _) = context::file_word_at(text, off)?;
        if file.ends_with(".yaml") || file.ends_with(".yml") || file.ends_with(".rhai") {
            let target = path.parent().unwrap_or(Path::new(".")).join(file);
            return target.is_file().then_some((
                target,
                Position {
                    line: 0,
                    character: 0,
                },
            ));
        }
    }
    let (word, _) = word_at(text, off)?;
    if let Some(name) = word.strip_prefix('$') {
        let at = context::declaration_of(text, name)?;
        return Some((path.to_path_buf(), position_of(text, at)));
    }
    let w = ward?;
    let l = w.location(word)?;
    Some((
        PathBuf::from(w.file.name()),
        position_of(w.file.text(), l.span.start),
    ))
}
