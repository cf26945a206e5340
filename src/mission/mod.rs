//! Missions: what a technician writes, turned into a checked [`Tree`].
//!
//! Two front ends — YAML (`yaml::parse_yaml`, serde-saphyr with spans) and Rhai (`rhai_front`,
//! builder functions) — produce the same spanned [`crate::yaml::Value`]; `build` turns it into a tree,
//! checking every node, argument, type, `$reference` and script against the node vocabulary and
//! the action registry, and reporting every problem with its place, not only the first.
//! `subtree:` includes are loaded here too; include cycles are found with petgraph.
//!
//! Architecture invariant: `mission` knows node vocabulary and action signatures, never robots.

mod build;
pub mod import;
pub mod library;
mod params;
mod rhai_front;
pub mod schema;
mod ward;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use petgraph::graph::{DiGraph, NodeIndex};

use crate::bt::{ActionSpec, Tree};
use crate::diag::{Diagnostic, Diagnostics, SourceFile, Span, did_you_mean};
use crate::script::ScriptEngine;

pub use crate::bt::duration::{format_seconds, parse_duration};
use crate::yaml::{Kind, Value};
pub use build::MISSION_KEYS;
pub use params::{apply_params, missing_params};
pub use ward::{check_in_ward, check_param_locations, check_ward, prepare};

/// Which front end a file is read with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Front {
    Yaml,
    Rhai,
}

/// One loaded mission file.
struct Doc {
    path: PathBuf,
    file: Arc<SourceFile>,
    front: Front,
    value: Option<Value>,
    /// `subtree:` references: the resolved path, and where the reference is written.
    includes: Vec<(PathBuf, Span)>,
}

/// Every file of one mission, the root first.
struct Docs {
    docs: Vec<Doc>,
    /// The ward's locations (name, kind), for Rhai missions that loop over them.
    catalog: Vec<(String, String)>,
}

impl Docs {
    fn index_of(&self, path: &Path) -> Option<usize> {
        self.docs.iter().position(|d| d.path == path)
    }
}

/// Loads and checks the mission at `path` against the given action signatures.
pub fn load(path: &Path, actions: &[ActionSpec]) -> Result<Tree, Vec<Diagnostic>> {
    load_with(path, actions, Vec::new())
}

/// [`load`] for a mission that runs in `ward`: Rhai missions can list its locations
/// (`locations("destination")`).
pub fn load_in(
    path: &Path,
    actions: &[ActionSpec],
    ward: &crate::world::Ward,
) -> Result<Tree, Vec<Diagnostic>> {
    let display = path.display().to_string();
    let file = read_file(path, &display).map_err(|d| vec![d])?;
    load_source_in(path, file, actions, ward)
}

/// What `check` warns about in a tree that builds: parts that cannot end as written
/// (`bt::lint`), each at the node's place. Warnings do not fail a check.
pub fn warnings(tree: &Tree) -> Vec<Diagnostic> {
    crate::bt::lint::lint(tree)
        .into_iter()
        .filter_map(|w| {
            let loc = tree.node(w.node).loc.as_ref()?;
            Some(
                Diagnostic::at(
                    "mission::cannot_end",
                    &loc.file,
                    loc.span,
                    w.message,
                    "here",
                )
                .with_help(w.help)
                .as_warning(),
            )
        })
        .collect()
}

/// Everything `errand check` says of a mission held in memory (an editor's unsaved buffer) at
/// `path` in `ward`: its problems and the ward's verdict on what it names. Subtrees are read
/// from disk, relative to `path`.
pub fn check_text_in(
    path: &Path,
    text: &str,
    actions: &[ActionSpec],
    ward: &crate::world::Ward,
) -> Vec<Diagnostic> {
    let file = SourceFile::new(path.display().to_string(), text.to_string());
    match load_source_in(path, file, actions, ward) {
        Ok(t) => {
            let mut d = check_ward(&t, ward);
            d.extend(warnings(&t));
            d
        }
        Err(d) => d,
    }
}

fn load_source_in(
    path: &Path,
    file: Arc<SourceFile>,
    actions: &[ActionSpec],
    ward: &crate::world::Ward,
) -> Result<Tree, Vec<Diagnostic>> {
    let catalog = ward
        .locations
        .iter()
        .map(|l| (l.name.clone(), l.kind.name().to_string()))
        .collect();
    let mut diags = Diagnostics::default();
    let engine = ScriptEngine::default();
    let mut docs = Docs {
        docs: Vec::new(),
        catalog,
    };
    load_doc(&mut docs, path.to_path_buf(), file, actions, &mut diags);
    // Every problem in one round: the names the tree uses are checked against the ward even
    // when some of its nodes are wrong (a node typo does not hide a location typo).
    let (built, mut d) = build_all(docs, actions, &engine, diags);
    let used = match built {
        Some(Ok(t)) if d.is_empty() => return Ok(t),
        Some(Ok(t)) => build::Used {
            locations: t.locations_used,
            items: t.items_used,
            poses: t.poses_used,
        },
        Some(Err(used)) => used,
        None => return Err(dedup(d)),
    };
    for w in ward::check_used(&used.locations, &used.items, &used.poses, ward) {
        d.push(w);
    }
    Err(dedup(d))
}

fn load_with(
    path: &Path,
    actions: &[ActionSpec],
    catalog: Vec<(String, String)>,
) -> Result<Tree, Vec<Diagnostic>> {
    let mut diags = Diagnostics::default();
    let engine = ScriptEngine::default();
    let mut docs = Docs {
        docs: Vec::new(),
        catalog,
    };
    let display = path.display().to_string();
    match read_file(path, &display) {
        Ok(file) => load_doc(&mut docs, path.to_path_buf(), file, actions, &mut diags),
        Err(d) => return Err(vec![d]),
    }
    finish(docs, actions, &engine, diags)
}

/// Loads and checks a mission given as text (tests, serial requests, editors). `name` is shown
/// in diagnostics and decides the front end (`.rhai` or YAML); subtrees resolve relative to it.
pub fn load_text(name: &str, text: &str, actions: &[ActionSpec]) -> Result<Tree, Vec<Diagnostic>> {
    let mut diags = Diagnostics::default();
    let engine = ScriptEngine::default();
    let mut docs = Docs {
        docs: Vec::new(),
        catalog: Vec::new(),
    };
    let file = SourceFile::new(name, text);
    load_doc(&mut docs, PathBuf::from(name), file, actions, &mut diags);
    finish(docs, actions, &engine, diags)
}

fn finish(
    docs: Docs,
    actions: &[ActionSpec],
    engine: &ScriptEngine,
    diags: Diagnostics,
) -> Result<Tree, Vec<Diagnostic>> {
    match build_all(docs, actions, engine, diags) {
        (Some(Ok(t)), d) if d.is_empty() => Ok(t),
        (_, d) => Err(dedup(d)),
    }
}

/// The tree, or what it uses as far as it could be built (`None` when it could not be started:
/// an include cycle), with every problem found on the way.
fn build_all(
    docs: Docs,
    actions: &[ActionSpec],
    engine: &ScriptEngine,
    mut diags: Diagnostics,
) -> (Option<Result<Tree, build::Used>>, Diagnostics) {
    find_cycles(&docs, &mut diags);
    if !diags.is_empty() {
        return (None, diags);
    }
    let tree = build::build(&docs, actions, engine, &mut diags);
    (Some(tree), diags)
}

fn dedup(diags: Diagnostics) -> Vec<Diagnostic> {
    let mut out: Vec<Diagnostic> = Vec::new();
    for d in diags.sorted() {
        let same = |o: &Diagnostic| {
            o.message == d.message
                && o.file.as_ref().map(|f| f.name()) == d.file.as_ref().map(|f| f.name())
                && o.labels.first().map(|l| l.0) == d.labels.first().map(|l| l.0)
        };
        if !out.iter().any(same) {
            out.push(d);
        }
    }
    out
}

/// Reads a file as UTF-8 text, with a diagnostic for a missing, unreadable, empty or non-UTF-8
/// file.
fn read_file(path: &Path, display: &str) -> Result<Arc<SourceFile>, Diagnostic> {
    crate::diag::read_text(path, display, "mission::read", "the mission")
}

fn load_doc(
    docs: &mut Docs,
    path: PathBuf,
    file: Arc<SourceFile>,
    actions: &[ActionSpec],
    diags: &mut Diagnostics,
) {
    let front = if path.extension().is_some_and(|e| e == "rhai") {
        Front::Rhai
    } else {
        Front::Yaml
    };
    let value = if file.text().trim().is_empty() {
        diags.push(
            Diagnostic::at(
                "mission::empty",
                &file,
                Span::new(0, 0),
                format!("{} is empty", file.name()),
                "nothing here",
            )
            .with_help(match front {
                Front::Yaml => "a mission needs at least `mission: NAME` and `tree:`",
                Front::Rhai => "a Rhai mission ends with `mission(\"name\", tree)`",
            }),
        );
        None
    } else {
        let parsed = match front {
            Front::Yaml => crate::yaml::parse_yaml(&file),
            Front::Rhai => rhai_front::parse_rhai(&file, actions, &docs.catalog),
        };
        match parsed {
            Ok(v) => Some(v),
            Err(d) => {
                diags.push(d);
                None
            }
        }
    };
    let mut refs = Vec::new();
    if let Some(v) = value.as_ref().and_then(|v| v.get("tree")) {
        collect_subtree_refs(v, &mut refs);
    }
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    // Includes stay inside the root mission's directory tree.
    let root = docs
        .docs
        .first()
        .map_or(path.as_path(), |d| d.path.as_path())
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let mut includes = Vec::new();
    let mut to_load = Vec::new();
    for (rel, span) in refs {
        let target = library::target(&dir, &rel);
        includes.push((target.clone(), span));
        to_load.push((target, rel, span));
    }
    docs.docs.push(Doc {
        path: path.clone(),
        file: file.clone(),
        front,
        value,
        includes,
    });
    for (target, rel, span) in to_load {
        if docs.index_of(&target).is_some() {
            continue;
        }
        let display = target.display().to_string();
        let read = match library::reference(&rel) {
            // errand's own library: inside the binary, not on the disk.
            Some(name) => library::named(name)
                .map(|lib| SourceFile::new(display.clone(), lib.text))
                .ok_or_else(|| {
                    let names = library::SUBTREES.iter().map(|s| s.name);
                    let d = Diagnostic::new(
                        "mission::library",
                        format!("errand's library has no subtree `{name}`"),
                    );
                    match did_you_mean(name, names.clone()) {
                        Some(n) => d.with_help(format!("did you mean `errand:{n}`?")),
                        None => d.with_help(format!(
                            "its subtrees: {}",
                            names
                                .map(|n| format!("errand:{n}"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        )),
                    }
                }),
            None => crate::diag::inside(&target, &root)
                .map_err(|why| {
                    Diagnostic::new("mission::outside", why.to_string())
                        .with_help(crate::diag::OUTSIDE_HELP)
                })
                .and_then(|()| read_file(&target, &display)),
        };
        match read {
            Ok(sub) => load_doc(docs, target, sub, actions, diags),
            Err(mut d) => {
                // The problem is reported where the file is named.
                let reason = d.message.clone();
                d = Diagnostic::at(
                    "mission::subtree_file",
                    &file,
                    span,
                    format!("subtree file `{rel}` cannot be loaded: {reason}"),
                    "named here",
                )
                .with_help(match d.help.as_deref() {
                    Some(h) if h == crate::diag::OUTSIDE_HELP => h.to_string(),
                    Some(h) if library::reference(&rel).is_some() => h.to_string(),
                    _ => "the path is relative to the file that includes it".to_string(),
                });
                diags.push(d);
            }
        }
    }
}

/// `a/./b/../c` → `a/c`, without touching the disk (so a missing file still has a name).
fn normalize(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other),
        }
    }
    out
}

/// Finds every `subtree:` reference in a tree value (file and its span), for loading includes.
fn collect_subtree_refs(v: &Value, out: &mut Vec<(String, Span)>) {
    match &v.kind {
        Kind::Map(entries) => {
            for (k, val) in entries {
                if k.name == "subtree" {
                    match &val.kind {
                        Kind::Str(s) => out.push((s.clone(), val.span)),
                        Kind::Map(_) => {
                            if let Some(f) = val.get("file")
                                && let Kind::Str(s) = &f.kind
                            {
                                out.push((s.clone(), f.span));
                            }
                        }
                        _ => {}
                    }
                } else {
                    collect_subtree_refs(val, out);
                }
            }
        }
        Kind::Seq(items) => items.iter().for_each(|i| collect_subtree_refs(i, out)),
        _ => {}
    }
}

/// Include cycles (a mission that includes itself, directly or not) are errors, reported where
/// each file of the cycle names the next.
fn find_cycles(docs: &Docs, diags: &mut Diagnostics) {
    let mut g: DiGraph<usize, Span> = DiGraph::new();
    let idx: Vec<NodeIndex> = (0..docs.docs.len()).map(|i| g.add_node(i)).collect();
    for (from, d) in idx.iter().zip(&docs.docs) {
        for (target, span) in &d.includes {
            if let Some(to) = docs.index_of(target).and_then(|j| idx.get(j)) {
                g.add_edge(*from, *to, *span);
            }
        }
    }
    for scc in petgraph::algo::tarjan_scc(&g) {
        let cyclic = match scc.as_slice() {
            [one] => g.contains_edge(*one, *one),
            more => more.len() > 1,
        };
        if !cyclic {
            continue;
        }
        let members: Vec<usize> = scc.iter().map(|n| g[*n]).collect();
        // Order the cycle by following edges from the lowest-numbered file.
        let Some(&start) = members.iter().min() else {
            continue; // petgraph never returns an empty component.
        };
        let mut order = vec![start];
        let mut cur = start;
        loop {
            let next = docs
                .docs
                .get(cur)
                .into_iter()
                .flat_map(|d| &d.includes)
                .filter_map(|(t, _)| docs.index_of(t))
                .find(|j| members.contains(j) && (*j == start || !order.contains(j)));
            match next {
                Some(j) if j == start => break,
                Some(j) => {
                    order.push(j);
                    cur = j;
                }
                None => break,
            }
        }
        let names: Vec<String> = order
            .iter()
            .chain(std::iter::once(&start))
            .filter_map(|&i| docs.docs.get(i))
            .map(|d| d.file.name().to_string())
            .collect();
        let chain = names.join(" → ");
        for d in order.iter().filter_map(|&i| docs.docs.get(i)) {
            for (target, span) in &d.includes {
                if docs.index_of(target).is_some_and(|j| members.contains(&j)) {
                    diags.push(
                        Diagnostic::at(
                            "mission::include_cycle",
                            &d.file,
                            *span,
                            format!("include cycle: {chain}"),
                            "this subtree leads back here",
                        )
                        .with_help("a mission cannot include itself, directly or through others"),
                    );
                }
            }
        }
    }
}
