//! The code map holds: every `crate::` (and `super::`) path in `src/` is allowed by the layer
//! table in `ARCHITECTURE.md`, and library code never prints.
//!
//! In the spirit of rust-analyzer's `xtask/src/tidy.rs`: the source is read as text, so the test
//! needs nothing but the tree. The table is read from `ARCHITECTURE.md` itself (the section
//! `## Layers`), so the document and the check cannot drift apart: to allow an arrow, change the
//! document.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The modules each module may use, from `ARCHITECTURE.md`'s `## Layers` table: rows of
/// `` | `module` | `a`, `b`, ... | why | `` (`—` for none). A row may name a submodule
/// (`robot::wire`); the most specific row applies to a file.
fn layers(doc: &str) -> BTreeMap<String, BTreeSet<String>> {
    let section = doc
        .split("\n## ")
        .find(|s| s.starts_with("Layers"))
        .expect("ARCHITECTURE.md has no `## Layers` section");
    let mut rows = BTreeMap::new();
    for line in section.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let module = cells[1].trim_matches('`').to_string();
        let uses = cells[2]
            .split(',')
            .map(|c| c.trim().trim_matches('`').to_string())
            .filter(|c| !c.is_empty() && c != "—")
            .collect();
        rows.insert(module, uses);
    }
    assert!(!rows.is_empty(), "the `## Layers` table has no rows");
    rows
}

/// The module path of a source file: `src/bt/controls/fallback.rs` → `bt::controls::fallback`.
fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap_or_default();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" {
        parts.push(stem.to_string());
    }
    parts
}

/// One path into another part of the crate.
#[derive(Debug, PartialEq)]
struct Use {
    line: usize,
    /// The absolute module path it names, first segment first.
    target: Vec<String>,
    text: String,
}

/// The text with comments, string and char literals blanked (line breaks kept), so that paths
/// in docs and messages are not taken for code.
fn code_only(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    let blank = |out: &mut String, c: u8| out.push(if c == b'\n' { '\n' } else { ' ' });
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                out.push(' ');
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            let mut depth = 0;
            while i < b.len() {
                if b[i..].starts_with(b"/*") {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if b[i..].starts_with(b"*/") {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, b[i]);
                    i += 1;
                }
            }
        } else if b[i] == b'r' && (b[i..].starts_with(b"r\"") || b[i..].starts_with(b"r#")) {
            let hashes = b[i + 1..].iter().take_while(|&&c| c == b'#').count();
            if b.get(i + 1 + hashes) != Some(&b'"') {
                out.push('r');
                i += 1;
                continue;
            }
            let end: Vec<u8> = std::iter::once(b'"')
                .chain(std::iter::repeat_n(b'#', hashes))
                .collect();
            let start = i;
            i += 2 + hashes;
            while i < b.len() && !b[i..].starts_with(&end) {
                i += 1;
            }
            i = (i + end.len()).min(b.len());
            for &c in &b[start..i] {
                blank(&mut out, c);
            }
        } else if b[i] == b'"' {
            blank(&mut out, b[i]);
            i += 1;
            while i < b.len() && b[i] != b'"' {
                if b[i] == b'\\' && i + 1 < b.len() {
                    blank(&mut out, b[i]);
                    i += 1;
                }
                blank(&mut out, b[i]);
                i += 1;
            }
            if i < b.len() {
                out.push(' ');
                i += 1;
            }
        } else if b[i] == b'\'' {
            // A char literal ('a', '\n', '\u{1F}'), not a lifetime ('a).
            let close = if b.get(i + 1) == Some(&b'\\') {
                b[i + 2..]
                    .iter()
                    .position(|&c| c == b'\'')
                    .map(|p| i + 2 + p)
            } else if b.get(i + 2) == Some(&b'\'') {
                Some(i + 2)
            } else {
                std::str::from_utf8(&b[i + 1..])
                    .ok()
                    .and_then(|s| s.chars().next())
                    .filter(|c| !c.is_ascii())
                    .map(|c| i + 1 + c.len_utf8())
                    .filter(|&j| b.get(j) == Some(&b'\''))
            };
            match close {
                Some(j) => {
                    for &c in &b[i..=j] {
                        blank(&mut out, c);
                    }
                    i = j + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            let c = src[i..].chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

fn ident_at(code: &str, at: usize) -> Option<(String, usize)> {
    let rest = &code[at..];
    let n = rest
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    (n > 0).then(|| (rest[..n].to_string(), at + n))
}

/// The first module a `{ ... }` group names, for each of its items: `{a::B, c, d::{E}}`.
fn group_items(code: &str, open: usize) -> Vec<(usize, String)> {
    let mut items = Vec::new();
    let mut depth = 0;
    let mut expect_item = true;
    let mut i = open;
    for (k, ch) in code[open..].char_indices() {
        let at = open + k;
        if at < i {
            continue;
        }
        match ch {
            '{' => {
                depth += 1;
                expect_item = depth == 1;
            }
            '}' => {
                depth -= 1;
                if depth == 0 {
                    break;
                }
            }
            ',' if depth == 1 => expect_item = true,
            c if expect_item && depth == 1 && (c.is_alphabetic() || c == '_') => {
                if let Some((id, end)) = ident_at(code, at) {
                    items.push((at, id));
                    i = end;
                }
                expect_item = false;
            }
            _ => {}
        }
    }
    items
}

/// The inline `mod name { ... }` blocks of a file: (start, end, name), outermost first.
fn inline_mods(code: &str) -> Vec<(usize, usize, String)> {
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    for (at, _) in code.match_indices("mod ") {
        if at > 0 && (bytes[at - 1].is_ascii_alphanumeric() || bytes[at - 1] == b'_') {
            continue;
        }
        let Some((name, end)) = ident_at(code, at + 4) else {
            continue;
        };
        let rest = &code[end..];
        let Some(open) = rest.find(|c: char| !c.is_whitespace()) else {
            continue;
        };
        if !rest[open..].starts_with('{') {
            continue;
        }
        let start = end + open;
        let mut depth = 0;
        for (k, ch) in code[start..].char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        out.push((start, start + k, name));
                        break;
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// Every path out of this file's own module into another part of the crate.
fn uses_in(module: &[String], src: &str) -> Vec<Use> {
    let code = code_only(src);
    let mods = inline_mods(&code);
    let line_of = |at: usize| code[..at].matches('\n').count() + 1;
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    let mut i = 0;
    while i < code.len() {
        let boundary = i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_');
        let (base, after): (Vec<String>, usize) = if boundary && code[i..].starts_with("crate::") {
            (Vec::new(), i + "crate::".len())
        } else if boundary && code[i..].starts_with("super::") {
            // `super` is relative to the module the path stands in: the file's, or an inline
            // `mod tests { ... }` inside it.
            let mut base = module.to_vec();
            base.extend(
                mods.iter()
                    .filter(|m| m.0 < i && i < m.1)
                    .map(|m| m.2.clone()),
            );
            let mut j = i;
            while code[j..].starts_with("super::") {
                base.pop();
                j += "super::".len();
            }
            (base, j)
        } else {
            i += code[i..].chars().next().map_or(1, char::len_utf8);
            continue;
        };
        let heads: Vec<(usize, String)> = if code[after..].starts_with('{') {
            group_items(&code, after)
        } else {
            ident_at(&code, after)
                .into_iter()
                .map(|(id, _)| (after, id))
                .collect()
        };
        for (at, head) in heads {
            if head == "self" || head == "super" {
                continue;
            }
            let mut target = base.clone();
            target.push(head);
            let path = code[at..]
                .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .next()
                .unwrap_or("")
                .trim_end_matches(':');
            out.push(Use {
                line: line_of(at),
                target,
                text: format!("{}{path}", &code[i..after]),
            });
        }
        i = after;
    }
    out
}

/// The rule for a module path: the most specific row of the table.
fn rule_for<'a>(
    table: &'a BTreeMap<String, BTreeSet<String>>,
    module: &[String],
) -> Option<(&'a str, &'a BTreeSet<String>)> {
    (1..=module.len()).rev().find_map(|n| {
        let key = module[..n].join("::");
        table.get_key_value(&key).map(|(k, v)| (k.as_str(), v))
    })
}

/// Every forbidden arrow in `files` (path relative to `src/`, text), as `file:line: why`.
fn violations(
    table: &BTreeMap<String, BTreeSet<String>>,
    files: &[(PathBuf, String)],
) -> Vec<String> {
    let mut bad = Vec::new();
    for (rel, src) in files {
        let module = module_of(rel);
        let Some(top) = module.first() else { continue };
        let Some((row, allowed)) = rule_for(table, &module) else {
            bad.push(format!(
                "src/{}: module `{}` has no row in ARCHITECTURE.md's layer table",
                rel.display(),
                module.join("::")
            ));
            continue;
        };
        for u in uses_in(&module, src) {
            let Some(to) = u.target.first() else { continue };
            // Within its own top-level module a file may use anything; a submodule's row
            // limits what it takes from outside.
            if to == top || allowed.contains(to) {
                continue;
            }
            bad.push(format!(
                "src/{}:{}: `{}` uses `{}` ({}), which ARCHITECTURE.md's layer table does not allow (`{row}` may use: {})",
                rel.display(),
                u.line,
                module.join("::"),
                u.target.join("::"),
                u.text,
                if allowed.is_empty() {
                    "nothing else in errand".to_string()
                } else {
                    allowed.iter().map(|a| format!("`{a}`")).collect::<Vec<_>>().join(", ")
                }
            ));
        }
    }
    bad
}

/// Library code never prints: it returns values (or logs), and the command line decides.
fn prints(files: &[(PathBuf, String)]) -> Vec<String> {
    let mut bad = Vec::new();
    for (rel, src) in files {
        let code = code_only(src);
        for (n, line) in code.lines().enumerate() {
            for mac in ["println!", "eprintln!", "print!", "eprint!", "dbg!"] {
                let hit = line.match_indices(mac).any(|(at, _)| {
                    at == 0
                        || !line.as_bytes()[at - 1].is_ascii_alphanumeric()
                            && line.as_bytes()[at - 1] != b'_'
                });
                if hit {
                    bad.push(format!(
                        "src/{}:{}: library code calls `{mac}`: return the text, or use the `log` facade",
                        rel.display(),
                        n + 1
                    ));
                }
            }
        }
    }
    bad
}

/// The library's sources (the binary, `main.rs` and `cli/`, is the command line and may use
/// everything), relative to `src/`.
fn library_sources() -> Vec<(PathBuf, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut out = Vec::new();
    let mut stack = vec![src.clone()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(&src).unwrap().to_path_buf();
            if rel == Path::new("main.rs") || rel == Path::new("lib.rs") || rel.starts_with("cli") {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push((rel, std::fs::read_to_string(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

fn architecture_md() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("ARCHITECTURE.md");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn every_import_is_allowed_by_the_layer_table() {
    let table = layers(&architecture_md());
    let files = library_sources();
    assert!(
        files.len() > 50,
        "src/ should hold the library ({} files found)",
        files.len()
    );
    let bad = violations(&table, &files);
    assert!(
        bad.is_empty(),
        "{} forbidden imports:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

#[test]
fn every_row_of_the_layer_table_names_a_module_and_allows_only_modules() {
    let table = layers(&architecture_md());
    let files = library_sources();
    let modules: BTreeSet<String> = files
        .iter()
        .flat_map(|(rel, _)| {
            let m = module_of(rel);
            (1..=m.len()).map(move |n| m[..n].join("::"))
        })
        .collect();
    let tops: BTreeSet<String> = files
        .iter()
        .filter_map(|(rel, _)| module_of(rel).first().cloned())
        .collect();
    for (row, allowed) in &table {
        assert!(
            modules.contains(row),
            "the layer table has a row for `{row}`, which is not a module"
        );
        for a in allowed {
            assert!(
                tops.contains(a),
                "`{row}` may use `{a}`, which is not a top-level module"
            );
        }
    }
    for t in &tops {
        assert!(
            table.contains_key(t),
            "the top-level module `{t}` has no row in the layer table"
        );
    }
}

/// The table is true the other way too: every arrow it allows is one the code takes, so a
/// reader can trust it to say what depends on what.
#[test]
fn every_allowed_arrow_is_used() {
    let table = layers(&architecture_md());
    let files = library_sources();
    let mut used: BTreeSet<(String, String)> = BTreeSet::new();
    for (rel, src) in &files {
        let module = module_of(rel);
        let Some((row, _)) = rule_for(&table, &module) else {
            continue;
        };
        for u in uses_in(&module, src) {
            if let Some(to) = u.target.first() {
                used.insert((row.to_string(), to.clone()));
            }
        }
    }
    let unused: Vec<String> = table
        .iter()
        .flat_map(|(row, allowed)| allowed.iter().map(move |a| (row.clone(), a.clone())))
        .filter(|arrow| !used.contains(arrow))
        .map(|(row, a)| format!("`{row}` → `{a}`"))
        .collect();
    assert!(
        unused.is_empty(),
        "ARCHITECTURE.md's layer table allows arrows the code does not take (remove them): {}",
        unused.join(", ")
    );
}

#[test]
fn library_code_never_prints() {
    let bad = prints(&library_sources());
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The checker itself: it must see what it is for, or the tests above pass on nothing.
#[test]
fn the_checker_finds_a_forbidden_import_and_names_its_place() {
    let table = layers(
        "# x\n## Layers\n| module | may use | why |\n|---|---|---|\n\
         | `robot` | `line` | low level |\n| `robot::wire` | — | the protocol |\n\
         | `sim` | `robot` | |\n| `line` | — | |\n| `bt` | — | |\n",
    );
    let files = vec![
        (
            PathBuf::from("robot/mod.rs"),
            "//! crate::sim in a doc is not code\nuse crate::line::Port;\nfn f() -> Vec<(String, crate::sim::Shape)> {\n    let _ = \"crate::sim\";\n    todo!()\n}\n".to_string(),
        ),
        (
            PathBuf::from("robot/wire.rs"),
            "use crate::{\n    robot::Camera,\n    line::printable,\n};\n".to_string(),
        ),
        (
            PathBuf::from("bt/controls/fallback.rs"),
            "use super::super::executor::Executor;\nuse super::super::super::sim::X;\n#[cfg(test)]\nmod tests {\n    use super::super::super::Status;\n}\n".to_string(),
        ),
        (PathBuf::from("sim/mod.rs"), "use crate::robot::Robot;\n".to_string()),
    ];
    let bad = violations(&table, &files);
    assert_eq!(bad.len(), 3, "{bad:#?}");
    assert!(
        bad[0].starts_with("src/robot/mod.rs:3: `robot` uses `sim` (crate::sim::Shape)"),
        "{}",
        bad[0]
    );
    assert!(
        bad[1]
            .starts_with("src/robot/wire.rs:3: `robot::wire` uses `line` (crate::line::printable)"),
        "{}",
        bad[1]
    );
    assert!(bad[2].starts_with("src/bt/controls/fallback.rs:2: `bt::controls::fallback` uses `sim` (super::super::super::sim::X)"), "{}", bad[2]);
    let printing = vec![(
        PathBuf::from("a.rs"),
        "fn f() {\n    // println!(\"doc\")\n    eprintln!(\"x\");\n}\n".to_string(),
    )];
    assert_eq!(prints(&printing).len(), 1);
}
