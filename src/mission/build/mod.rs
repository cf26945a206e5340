//! From a spanned document to a checked [`Tree`]: every node, argument, type, `$reference`,
//! script and template is checked here, against the node vocabulary and the action signatures.
//! Problems are collected, never thrown: a technician sees all of them in one `check`.
#![allow(
    clippy::indexing_slicing,
    reason = "document, scope and node ids index the builder's own vectors, issued by the builder as it pushes each entry"
)]

mod args;
mod decls;
mod nodes;
mod scripts;
mod subtree;

use args::{default_of, infer_type, literal};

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

/// The top-level keys of a mission file: what `docs/missions.md` must describe.
pub const MISSION_KEYS: &[&str] = &[
    "mission",
    "doc",
    "on_halt",
    "params",
    "blackboard",
    "report",
    "tree",
];

pub(super) fn build(
    docs: &Docs,
    actions: &[ActionSpec],
    engine: &ScriptEngine,
    diags: &mut Diagnostics,
) -> Result<Tree, Used> {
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
    let Some((root, header)) = b.mission(0, "") else {
        return Err(Used {
            locations: b.locations_used,
            items: b.items_used,
            poses: b.poses_used,
        });
    };
    let doc = &docs.docs[0];
    let (on_halt, on_halt_span) = header.on_halt;
    let mut recovery = None;
    if let (crate::grip::OnHalt::CarryTo(to), Some(span)) = (&on_halt, on_halt_span) {
        let loc = Loc {
            file: doc.file.clone(),
            span,
        };
        b.locations_used.push((to.clone(), loc));
        match carry_tree(to, actions) {
            Ok(t) => recovery = Some(Box::new(t)),
            Err(why) => {
                let ctx = Ctx { doc: 0, scope: 0 };
                b.err(
                    ctx,
                    "mission::on_halt",
                    span,
                    format!("cannot carry a held instrument: {why}"),
                    "here",
                );
            }
        }
    }
    Ok(Tree {
        name: header.name,
        file: doc.file.name().to_string(),
        params: header.params,
        report: header.report,
        nodes: b.nodes,
        root,
        scopes: b.scopes,
        locations_used: b.locations_used,
        items_used: b.items_used,
        poses_used: b.poses_used,
        recovery,
        extensions: {
            let mut e = crate::bt::Extensions::default();
            e.insert(on_halt);
            e
        },
    })
}

/// The names and poses a mission uses, as far as its tree could be built: what the ward check
/// still looks at when some nodes are wrong.
pub(super) struct Used {
    pub locations: Vec<(String, Loc)>,
    pub items: Vec<(String, Loc)>,
    pub poses: Vec<([f64; 3], Loc)>,
}

/// The tree `on_halt: { carry_to: TO }` runs: navigate there, put the instrument down.
fn carry_tree(to: &str, actions: &[ActionSpec]) -> Result<Tree, String> {
    let text = format!(
        "mission: on_halt\ntree:\n  sequence:\n    - navigate: {}\n    - place: {{}}\n",
        serde_json::Value::from(to)
    );
    super::load_text("on_halt", &text, actions).map_err(|d| {
        d.first().map_or_else(
            || "the carrying tree did not build".into(),
            |d| d.message.clone(),
        )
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
    /// `on_halt:`, and where it is written.
    on_halt: (crate::grip::OnHalt, Option<Span>),
    /// `report:`: the blackboard values a run reports.
    report: Vec<String>,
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
    pub(super) fn file(&self, ctx: Ctx) -> &'a Arc<SourceFile> {
        &self.docs.docs[ctx.doc].file
    }

    pub(super) fn err(
        &mut self,
        ctx: Ctx,
        code: &'static str,
        span: Span,
        msg: String,
        label: &str,
    ) -> &mut Diagnostic {
        let d = Diagnostic::at(code, self.file(ctx), span, msg, label);
        self.diags.push(d);
        #[allow(clippy::expect_used)] // Pushed on the line above: the list is not empty.
        self.diags.0.last_mut().expect("just pushed")
    }

    pub(super) fn help(&mut self, help: impl Into<String>) {
        if let Some(d) = self.diags.0.last_mut() {
            d.help = Some(help.into());
        }
    }
}

/// Where to point for a node's body: its own text, or its key when the body has none (a block
/// collection or nothing at all).
pub(super) fn shown_span(body: &Value, key: &Key) -> Span {
    if body.span.len > 0 {
        body.span
    } else {
        key.span
    }
}

pub(super) fn placeholder() -> Node {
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

pub(super) fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}

/// `$name` → `name`, for names that are identifiers.
pub(super) fn reference(s: &str) -> Option<&str> {
    s.strip_prefix('$').filter(|n| is_identifier(n))
}

pub(super) fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
}

/// The argument called `name` among a node's checked arguments, with its value.
pub(super) fn arg_named<'v>(
    args: &[(&'static ArgSpec, &'v Value)],
    name: &str,
) -> Option<(&'static ArgSpec, &'v Value)> {
    args.iter()
        .find(|(a, _)| a.name == name)
        .map(|(a, v)| (*a, *v))
}
