//! From a spanned document to a checked [`Tree`]: every node, argument, type, `$reference`,
//! script and template is checked here, against the node vocabulary and the action signatures.
//! Problems are collected, never thrown: a technician sees all of them in one `check`.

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
