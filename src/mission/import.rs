//! `errand import btcpp`: a BehaviorTree.CPP 4 tree as an errand mission (YAML text), or the
//! reason it cannot be one, at its line in the XML.
//!
//! Mapped: the controls (`Sequence`, `Fallback`, their reactive forms, `Parallel`), the
//! decorators (`Inverter`, `ForceSuccess`, `ForceFailure`, `RetryUntilSuccessful`, `Repeat`,
//! `Timeout`, `Delay`, `KeepRunningUntilFailure`), `Sleep`, `AlwaysSuccess`, `AlwaysFailure`,
//! `Script`, `ScriptCondition`, `SubTree` (inlined, without port remapping), `_skipIf`, errand's
//! own nodes and actions as `tree --format btcpp` writes them (with their `{port}` values), and
//! the main tree's `<SubTree>` model as the mission's parameters. `<include path>` is followed
//! as BehaviorTree.CPP does (relative to the including file), staying inside the directory of
//! the file imported unless `--allow-outside`; a file of several trees takes `--tree ID`.
//! Everything else — a custom action errand does not have, `_successIf`, remapped subtree
//! ports — is refused by name, every node errand does not have listed at once.
//! The YAML is checked by the mission loader before it is given back.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use roxmltree::{Document, Node};

use crate::bt::ActionSpec;
use crate::bt::vocabulary::builtin;

/// Why a tree cannot be imported: what, and the line of the XML it is on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refused {
    /// 1-based line in the XML (0 when the problem is the whole file).
    pub line: u32,
    /// What cannot be mapped, and why.
    pub why: String,
    /// The included file the line is in (`None`: the file imported).
    pub file: Option<String>,
}

fn refuse<T>(n: Node, why: String) -> Result<T, Refused> {
    let line = n.document().text_pos_at(n.range().start).row;
    Err(Refused {
        line,
        why,
        file: None,
    })
}

/// A YAML scalar: quoted unless it is plainly safe.
fn scalar(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '$'))
        && !matches!(s, "true" | "false" | "null" | "yes" | "no");
    if plain {
        s.to_string()
    } else {
        serde_json::Value::from(s).to_string()
    }
}

/// A node written as a list item at `col` (`- kind:`), written as a mapping value instead: the
/// dash becomes a space, so the node's own keys (`name:`, `when:`) stay aligned with its kind.
fn as_value(item: &str, col: usize) -> String {
    let pad = " ".repeat(col);
    item.replacen(&format!("{pad}- "), &format!("{pad}  "), 1)
}

/// A port value: `{name}` is a blackboard entry, `$name` in errand.
fn port(v: &str) -> String {
    match v.strip_prefix('{').and_then(|r| r.strip_suffix('}')) {
        Some(name) => format!("${name}"),
        None => v.to_string(),
    }
}

/// Milliseconds as a duration errand reads, or a `{name_msec}` port back to `$name`.
fn millis(v: &str) -> Option<String> {
    if let Some(name) = v
        .strip_prefix('{')
        .and_then(|r| r.strip_suffix('}'))
        .and_then(|r| r.strip_suffix("_msec"))
    {
        return Some(format!("${name}"));
    }
    let ms: f64 = v.trim().parse().ok()?;
    Some(format!("{}ms", ms))
}

struct Importer<'a, 'd> {
    /// The file imported first, then every file it includes (and they include).
    docs: &'a [Document<'d>],
    /// Their names as shown (relative to the file imported).
    names: &'a [String],
    /// Nodes errand does not have: (file, line, name), all reported at once.
    unknown: Vec<(Option<String>, u32, String)>,
    actions: &'a [ActionSpec],
    /// Subtrees being inlined (a cycle is refused).
    stack: Vec<String>,
    /// Names scripts assign: the mission's blackboard.
    assigned: Vec<String>,
    /// Variables and their initial values, from errand's own `errand blackboard` Script.
    blackboard: Vec<(String, String)>,
}

/// The name `tree --format btcpp` gives the Script that starts the blackboard's variables.
const BLACKBOARD: &str = "errand blackboard";

const SKIPPED_ATTRS: &[&str] = &["name", "_skipIf", "ID", "_description"];

impl<'a, 'd> Importer<'a, 'd> {
    /// The tree `id`, from the file imported or one it includes.
    fn tree(&self, id: &str) -> Option<Node<'a, 'd>> {
        let docs: &'a [Document<'d>] = self.docs;
        docs.iter().find_map(|d| {
            d.root_element()
                .children()
                .find(|n| n.has_tag_name("BehaviorTree") && n.attribute("ID") == Some(id))
        })
    }

    /// The name of the included file `n` is in (`None`: the file imported).
    fn file_of(&self, n: Node<'a, 'd>) -> Option<String> {
        let k = self
            .docs
            .iter()
            .position(|d| std::ptr::eq(n.document(), d))?;
        (k > 0).then(|| self.names.get(k).cloned()).flatten()
    }

    fn elements<'n>(n: Node<'n, 'd>) -> Vec<Node<'n, 'd>> {
        n.children().filter(Node::is_element).collect()
    }

    /// The node `n` as YAML lines at `indent`, as a list item when `item`.
    fn node(&mut self, n: Node<'a, 'd>, indent: usize, out: &mut String) -> Result<(), Refused> {
        let pad = " ".repeat(indent);
        let tag = n.tag_name().name();
        for a in n.attributes() {
            if a.name().starts_with('_') && a.name() != "_skipIf" && a.name() != "_description" {
                return refuse(
                    n,
                    format!(
                        "`{tag}` has `{}`, which errand has no equivalent for",
                        a.name()
                    ),
                );
            }
        }
        let mut head = String::new();
        if let Some(name) = n.attribute("name") {
            let _ = writeln!(head, "{pad}  name: {}", scalar(name));
        }
        if let Some(g) = n.attribute("_skipIf") {
            let cond = match g.strip_prefix("!(").and_then(|r| r.strip_suffix(')')) {
                Some(inner) => inner.to_string(),
                None => format!("!({g})"),
            };
            let _ = writeln!(head, "{pad}  when: {}", scalar(&cond));
        }
        let kids = Self::elements(n);
        let control = |name: &str| -> Option<&'static str> {
            Some(match name {
                "Sequence" => "sequence",
                "Fallback" => "fallback",
                "ReactiveSequence" => "reactive_sequence",
                "ReactiveFallback" => "reactive_fallback",
                _ => return None,
            })
        };
        let one_child = |this: &mut Self, out: &mut String, at: usize| -> Result<(), Refused> {
            match kids.as_slice() {
                [c] => this.node(*c, at, out),
                _ => refuse(
                    n,
                    format!("`{tag}` needs exactly one child, it has {}", kids.len()),
                ),
            }
        };
        if let Some(done) = self.errand_idiom(n, &kids, indent, out, &head) {
            return done;
        }
        if let Some(kind) = control(tag) {
            let _ = writeln!(out, "{pad}- {kind}:");
            for c in kids {
                self.node(c, indent + 4, out)?;
            }
            out.push_str(&head);
            return Ok(());
        }
        let deco = |args: String| (args, true);
        let (line, children) = match tag {
            "Parallel" => {
                let s = n
                    .attribute("success_count")
                    .or(n.attribute("success_threshold"))
                    .unwrap_or("-1");
                let f = n
                    .attribute("failure_count")
                    .or(n.attribute("failure_threshold"))
                    .unwrap_or("1");
                let count = |v: &str| -> i64 {
                    let k: i64 = v.parse().unwrap_or(1);
                    if k < 0 { kids.len() as i64 + 1 + k } else { k }
                };
                let _ = writeln!(
                    out,
                    "{pad}- parallel:\n{pad}    success: {}\n{pad}    failure: {}\n{pad}    do:",
                    count(s),
                    count(f)
                );
                for c in kids {
                    self.node(c, indent + 6, out)?;
                }
                out.push_str(&head);
                return Ok(());
            }
            "Inverter" => deco("invert:".into()),
            "ForceSuccess" => deco("force_success:".into()),
            "ForceFailure" => deco("force_failure:".into()),
            "RetryUntilSuccessful" | "RetryUntilSuccesful" => deco(format!(
                "retry:\n{pad}    times: {}",
                port(n.attribute("num_attempts").unwrap_or("1"))
            )),
            "Repeat" => deco(format!(
                "repeat:\n{pad}    times: {}",
                port(n.attribute("num_cycles").unwrap_or("1"))
            )),
            "Timeout" => match n.attribute("msec").and_then(millis) {
                Some(t) => deco(format!("timeout:\n{pad}    after: {}", scalar(&t))),
                None => return refuse(n, "`Timeout` needs `msec`".into()),
            },
            "Delay" => match n.attribute("delay_msec").and_then(millis) {
                Some(t) => deco(format!("delay:\n{pad}    for: {}", scalar(&t))),
                None => return refuse(n, "`Delay` needs `delay_msec`".into()),
            },
            "KeepRunningUntilFailure" => {
                let _ = writeln!(
                    out,
                    "{pad}- force_failure:\n{pad}    repeat:\n{pad}      until: failure\n{pad}      do:"
                );
                let mut inner = String::new();
                one_child(self, &mut inner, indent + 8)?;
                out.push_str(&as_value(&inner, indent + 8));
                out.push_str(&head);
                return Ok(());
            }
            "Sleep" => match n.attribute("msec").and_then(millis) {
                Some(t) => (format!("wait: {}", scalar(&t)), false),
                None => return refuse(n, "`Sleep` needs `msec`".into()),
            },
            "AlwaysSuccess" => ("wait: 0s".into(), false),
            "AlwaysFailure" => ("fail: \"AlwaysFailure\"".into(), false),
            "Script" | "ScriptCondition" => {
                let code = n.attribute("code").unwrap_or("");
                let rhai = code.replace(":=", "=");
                for stmt in code.split(';') {
                    if let Some((lhs, _)) = stmt.split_once(":=") {
                        let v = lhs.trim().to_string();
                        if !self.assigned.contains(&v) {
                            self.assigned.push(v);
                        }
                    }
                }
                let kind = if tag == "Script" {
                    "script"
                } else {
                    "condition"
                };
                (format!("{kind}: {}", scalar(&rhai)), false)
            }
            "SubTree" => return self.subtree(n, indent, out),
            "Log" => {
                let msg = n.attribute("message").unwrap_or("");
                (format!("log: {}", scalar(msg)), false)
            }
            "Fail" => (
                format!(
                    "fail: {}",
                    scalar(n.attribute("reason").unwrap_or("failed"))
                ),
                false,
            ),
            // (A name like one of errand's own nodes, Nav2's `Wait`, is a custom node too.)
            other if self.actions.iter().all(|a| a.name != other) => {
                // Listed with every other one at the end; the rest of the tree is still read.
                let line = n.document().text_pos_at(n.range().start).row;
                let file = self.file_of(n);
                self.unknown.push((file, line, other.to_string()));
                ("wait: 0s".into(), false)
            }
            other => (self.action_line(n, other)?, false),
        };
        let _ = writeln!(out, "{pad}- {line}");
        if children {
            let _ = writeln!(out, "{pad}    do:");
            let mut inner = String::new();
            one_child(self, &mut inner, indent + 6)?;
            // `do:` takes one node, not a list of one.
            out.push_str(&as_value(&inner, indent + 6));
        } else if !kids.is_empty() {
            if self.unknown.last().is_some_and(|(_, l, t)| {
                t == tag && *l == n.document().text_pos_at(n.range().start).row
            }) {
                // An unknown node with children (a custom control): its children are read too.
                for c in kids {
                    let mut ignored = String::new();
                    self.node(c, indent + 4, &mut ignored)?;
                }
                return Ok(());
            }
            return refuse(n, format!("`{tag}` takes no children"));
        }
        out.push_str(&head);
        Ok(())
    }

    /// What errand itself writes into BehaviorTree.CPP XML, read back as it was: the blackboard
    /// ahead of the root, `repeat: { until: failure }`, a `$duration` turned into milliseconds.
    /// `None`: `n` is none of them.
    fn errand_idiom(
        &mut self,
        n: Node<'a, 'd>,
        kids: &[Node<'a, 'd>],
        indent: usize,
        out: &mut String,
        head: &str,
    ) -> Option<Result<(), Refused>> {
        let tag = n.tag_name().name();
        let pad = " ".repeat(indent);
        // errand's blackboard ahead of the root: declarations, read back by `btcpp`.
        if tag == "Sequence"
            && let [script, inner] = kids
            && script.has_tag_name("Script")
            && script.attribute("name") == Some(BLACKBOARD)
        {
            for stmt in script.attribute("code").unwrap_or("").split(';') {
                if let Some((k, v)) = stmt.split_once(":=") {
                    self.blackboard
                        .push((k.trim().to_string(), v.trim().to_string()));
                }
            }
            return Some(self.node(*inner, indent, out));
        }
        // `repeat: { until: failure }`: succeeds when its child fails, as errand writes it.
        if tag == "ForceSuccess"
            && let [keep] = kids
            && keep.has_tag_name("KeepRunningUntilFailure")
            && keep.attributes().len() == 0
        {
            let inner_kids = Self::elements(*keep);
            let [child] = inner_kids.as_slice() else {
                return Some(refuse(
                    *keep,
                    "`KeepRunningUntilFailure` needs exactly one child".into(),
                ));
            };
            let _ = writeln!(out, "{pad}- repeat:\n{pad}    until: failure\n{pad}    do:");
            let mut inner = String::new();
            if let Err(e) = self.node(*child, indent + 6, &mut inner) {
                return Some(Err(e));
            }
            out.push_str(&as_value(&inner, indent + 6));
            out.push_str(head);
            return Some(Ok(()));
        }
        // errand's own conversion of a `$duration` to milliseconds, written back as it was.
        if tag == "Sequence"
            && let [script, inner] = kids
            && script.has_tag_name("Script")
            && script
                .attribute("code")
                .is_some_and(|c| c.split(';').all(|p| p.contains("_msec := ")))
        {
            return Some(self.node(*inner, indent, out));
        }
        None
    }

    /// `<SubTree ID>`: the tree it names, inlined (errand has no port remapping).
    fn subtree(&mut self, n: Node<'a, 'd>, indent: usize, out: &mut String) -> Result<(), Refused> {
        let id = n.attribute("ID").unwrap_or("");
        if let Some(a) = n
            .attributes()
            .find(|a| !SKIPPED_ATTRS.contains(&a.name()) && a.name() != "_autoremap")
        {
            return refuse(
                n,
                format!(
                    "`SubTree {id}` remaps the port `{}`: errand inlines subtrees without remapping",
                    a.name()
                ),
            );
        }
        if self.stack.iter().any(|s| s == id) {
            return refuse(n, format!("`SubTree {id}` includes itself"));
        }
        let Some(t) = self.tree(id) else {
            return refuse(
                n,
                format!(
                    "there is no `<BehaviorTree ID=\"{id}\">` in this file or the files it includes"
                ),
            );
        };
        let roots = Self::elements(t);
        let [root] = roots.as_slice() else {
            return refuse(t, format!("`{id}` must have one root node"));
        };
        self.stack.push(id.to_string());
        let file = self.file_of(t);
        let r = self.node(*root, indent, out).map_err(|mut e| {
            if e.file.is_none() {
                e.file.clone_from(&file);
            }
            e
        });
        self.stack.pop();
        r
    }

    /// An errand action written as BehaviorTree.CPP writes it: `NAME: { arg: value, ... }`.
    fn action_line(&self, n: Node<'a, 'd>, other: &str) -> Result<String, Refused> {
        match self.actions.iter().find(|a| a.name == other) {
            Some(spec) => {
                let mut args = Vec::new();
                for a in n.attributes() {
                    if SKIPPED_ATTRS.contains(&a.name()) {
                        continue;
                    }
                    if spec.outputs.iter().any(|o| o.name == a.name()) {
                        continue; // an output port: the blackboard entry of its name
                    }
                    let Some(arg) = spec.args.iter().find(|x| x.name == a.name()) else {
                        return refuse(n, format!("`{other}` has no argument `{}`", a.name()));
                    };
                    // A yes/no port is `true`/`false` in BT.CPP's text: a YAML bool here.
                    let yes_no = matches!(
                        arg.ty,
                        crate::bt::ArgType::Value(crate::bt::ValueType::Bool)
                    ) && matches!(a.value(), "true" | "false");
                    let v = if yes_no {
                        a.value().to_string()
                    } else {
                        scalar(&port(a.value()))
                    };
                    args.push(format!("{}: {v}", a.name()));
                }
                Ok(format!("{other}: {{ {} }}", args.join(", ")))
            }
            None if builtin(&other.to_lowercase()).is_some() => refuse(
                n,
                format!(
                    "`{other}` is not written as BehaviorTree.CPP writes errand's `{}`",
                    other.to_lowercase()
                ),
            ),
            None => {
                let names: Vec<&str> = self.actions.iter().map(|a| a.name).collect();
                refuse(
                    n,
                    format!(
                        "`{other}` is not a node errand has (its actions: {})",
                        names.join(", ")
                    ),
                )
            }
        }
    }
}

/// How a tree is imported.
#[derive(Debug, Clone, Copy, Default)]
pub struct Options<'o> {
    /// The file the XML was read from: its `<include path>`s are relative to it.
    pub path: Option<&'o Path>,
    /// The tree to import (`--tree ID`), when the file holds several.
    pub tree: Option<&'o str>,
}

/// The mission (YAML text) for the BehaviorTree.CPP XML `xml`, named after its main tree.
pub fn btcpp(xml: &str, actions: &[ActionSpec]) -> Result<String, Refused> {
    btcpp_with(xml, actions, Options::default())
}

fn not_xml(e: &roxmltree::Error, file: Option<String>) -> Refused {
    Refused {
        line: e.pos().row,
        why: format!("not XML: {e}"),
        file,
    }
}

/// Every file `text` (at `path`) includes, and they include, each once, in the order met:
/// (path, name as shown, text).
fn includes(
    text: &str,
    path: &Path,
    base: &Path,
    out: &mut Vec<(PathBuf, String, String)>,
) -> Result<(), Refused> {
    let here = (out.len() > 1)
        .then(|| out.last().map(|o| o.1.clone()))
        .flatten();
    let doc = Document::parse(text).map_err(|e| not_xml(&e, here.clone()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let found: Vec<(u32, Option<String>, Option<String>)> = doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("include"))
        .map(|n| {
            (
                doc.text_pos_at(n.range().start).row,
                n.attribute("path").map(str::to_string),
                n.attribute("ros_pkg").map(str::to_string),
            )
        })
        .collect();
    for (line, inc, pkg) in found {
        let at = |why: String| Refused {
            line,
            why,
            file: here.clone(),
        };
        if let Some(pkg) = pkg {
            return Err(at(format!(
                "`<include ros_pkg=\"{pkg}\">` needs a ROS installation to find the package; write the file's path instead"
            )));
        }
        let Some(inc) = inc else {
            return Err(at("`<include>` needs `path`".into()));
        };
        let p = dir.join(&inc);
        if let Err(o) = crate::diag::inside(&p, base) {
            return Err(at(format!(
                "`<include path=\"{inc}\">`: {o} (--allow-outside follows it)"
            )));
        }
        let real = std::fs::canonicalize(&p).map_err(|e| {
            at(format!(
                "`<include path=\"{inc}\">`: cannot read {}: {e}",
                p.display()
            ))
        })?;
        if out.iter().any(|(q, ..)| *q == real) {
            continue; // included already (a file that includes its includer, too)
        }
        let name = real
            .strip_prefix(base)
            .map_or_else(|_| real.display().to_string(), |r| r.display().to_string());
        let file = crate::diag::read_text(&p, &name, "import::read", "an included tree")
            .map_err(|d| at(d.message.clone()))?;
        let t = file.text().to_string();
        out.push((real.clone(), name, t.clone()));
        includes(&t, &real, base, out)?;
    }
    Ok(())
}

/// [`btcpp`], with the file's includes followed and the tree chosen.
pub fn btcpp_with(xml: &str, actions: &[ActionSpec], opts: Options<'_>) -> Result<String, Refused> {
    let doc = Document::parse(xml).map_err(|e| not_xml(&e, None))?;
    // The files it includes, read first: every tree in them may be a `SubTree`.
    let mut sources: Vec<(PathBuf, String, String)> = Vec::new();
    let has_includes = doc
        .root_element()
        .children()
        .any(|n| n.has_tag_name("include"));
    if has_includes {
        let Some(path) = opts.path else {
            return refuse(
                doc.root_element(),
                "`<include>` needs the file's path: import the file itself".into(),
            );
        };
        let real = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        let base = real.parent().unwrap_or(Path::new(".")).to_path_buf();
        sources.push((real.clone(), String::new(), xml.to_string()));
        includes(xml, &real, &base, &mut sources)?;
    }
    let mut docs = vec![doc];
    for (_, name, text) in sources.iter().skip(1) {
        docs.push(Document::parse(text).map_err(|e| not_xml(&e, Some(name.clone())))?);
    }
    let mut names = vec![String::new()];
    names.extend(sources.iter().skip(1).map(|s| s.1.clone()));
    let Some(doc) = docs.first() else {
        return Err(Refused {
            line: 0,
            why: "nothing to import".into(),
            file: None,
        });
    };
    let root = doc.root_element();
    if !root.has_tag_name("root") {
        return refuse(
            root,
            "a BehaviorTree.CPP file has `<root>` at the top".into(),
        );
    }
    if let Some(f) = root.attribute("BTCPP_format")
        && f != "4"
    {
        return refuse(root, format!("BTCPP_format {f}: errand reads format 4"));
    }
    let trees: Vec<Node> = root
        .children()
        .filter(|n| n.has_tag_name("BehaviorTree"))
        .collect();
    let all: Vec<Node> = docs
        .iter()
        .flat_map(|d| d.root_element().children())
        .filter(|n| n.has_tag_name("BehaviorTree"))
        .collect();
    let ids = |ts: &[Node]| -> String {
        ts.iter()
            .filter_map(|t| t.attribute("ID"))
            .map(|i| format!("`{i}`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let by_id = |id: &str| all.iter().find(|t| t.attribute("ID") == Some(id)).copied();
    let main = match (opts.tree, root.attribute("main_tree_to_execute")) {
        (Some(id), _) => match by_id(id) {
            Some(t) => Some(t),
            None => {
                return refuse(
                    root,
                    format!("--tree {id}: no such tree; there are {}", ids(&all)),
                );
            }
        },
        (None, Some(id)) => by_id(id),
        (None, None) if trees.len() == 1 => trees.first().copied(),
        (None, None) => trees
            .iter()
            .find(|t| t.attribute("ID") == Some("MainTree"))
            .copied(),
    };
    let Some(main) = main else {
        return refuse(
            root,
            format!(
                "which tree is the mission? this file has {} and no `main_tree_to_execute`: `--tree ID` chooses",
                ids(&trees)
            ),
        );
    };
    let id = main.attribute("ID").unwrap_or("imported").to_string();
    let tops = Importer::elements(main);
    let [top] = tops.as_slice() else {
        return refuse(main, format!("`{id}` must have one root node"));
    };
    let mut im = Importer {
        docs: &docs,
        names: &names,
        unknown: Vec::new(),
        actions,
        stack: vec![id.clone()],
        assigned: Vec::new(),
        blackboard: Vec::new(),
    };
    let mut body = String::new();
    im.node(*top, 2, &mut body)?;
    if let Some((file, line, _)) = im.unknown.first().cloned() {
        let mut names: Vec<&str> = im.unknown.iter().map(|(_, _, n)| n.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        let places: Vec<String> = im
            .unknown
            .iter()
            .map(|(f, l, n)| match f {
                Some(f) => format!("`{n}` ({f}:{l})"),
                None => format!("`{n}` (line {l})"),
            })
            .collect();
        let theirs: Vec<&str> = actions.iter().map(|a| a.name).collect();
        return Err(Refused {
            line,
            why: format!(
                "{} errand does not have: {} (errand's actions: {})",
                if names.len() == 1 {
                    "a node".to_string()
                } else {
                    format!("{} nodes", names.len())
                },
                places.join(", "),
                theirs.join(", ")
            ),
            file,
        });
    }
    // The root is one node under `tree:`, not a list item.
    let body = as_value(&body, 2);
    let body: String = body
        .lines()
        .map(|l| l.strip_prefix("  ").unwrap_or(l))
        .map(|l| format!("  {l}\n"))
        .collect();
    let mut out = format!("mission: {}\n", scalar(&id));
    // The main tree's model: the mission's parameters.
    let model = root
        .children()
        .filter(|n| n.has_tag_name("TreeNodesModel"))
        .flat_map(|m| m.children())
        .find(|n| n.has_tag_name("SubTree") && n.attribute("ID") == Some(id.as_str()));
    let mut declared: Vec<String> = Vec::new();
    if let Some(m) = model {
        let ports: Vec<Node> = m
            .children()
            .filter(|p| p.has_tag_name("input_port"))
            .collect();
        if !ports.is_empty() {
            out.push_str("params:\n");
        }
        for p in ports {
            let name = p.attribute("name").unwrap_or("");
            let ty = match p.attribute("type").unwrap_or("") {
                "bool" => "bool",
                "int" | "unsigned" | "long" => "int",
                "double" | "float" => "float",
                "std::vector<double>" => "pose",
                "std::string" => "string",
                _ => "any",
            };
            let mut decl = format!("type: {ty}");
            if let Some(d) = p.attribute("default") {
                let _ = write!(decl, ", default: {}", scalar(d));
            }
            if let Some(doc) = p.text().map(str::trim).filter(|t| !t.is_empty()) {
                let _ = write!(decl, ", doc: {}", scalar(doc));
            }
            let _ = writeln!(out, "  {name}: {{ {decl} }}");
            declared.push(name.to_string());
        }
    }
    let vars: Vec<&String> = im
        .assigned
        .iter()
        .filter(|v| !declared.contains(v) && !im.blackboard.iter().any(|(b, _)| b == *v))
        .collect();
    if !vars.is_empty() || !im.blackboard.is_empty() {
        out.push_str("blackboard:\n");
        for (k, v) in &im.blackboard {
            let _ = writeln!(out, "  {k}: {v}");
        }
        for v in vars {
            let _ = writeln!(out, "  {v}: {{ type: any }}");
        }
    }
    out.push_str("tree:\n");
    out.push_str(&body);
    Ok(out)
}
