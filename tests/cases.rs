//! Broken missions as data: every file in `tests/cases/` (`.yaml` or `.rhai`) with a `.expect`
//! beside it is checked, and must produce exactly the diagnostics listed there.
//!
//! Missions are checked against the demo ward (`locations.yaml`), so location names count too.
//!
//! `.expect` format: one expected problem a line, `[FILE:]LINE:COL text`, where the message must
//! contain `text` and FILE (relative to `tests/cases/`) defaults to the case itself. A first line
//! `run` means the mission must check, then fail when run with the test actions: the failure's
//! node must be at LINE:COL and its reason contain `text`. Lines starting with `#` are comments.
//!
//! One case by name: `ERRAND_CASE=include_cycle cargo test --test cases` (any part of the
//! name). A changed message is one command: `ERRAND_BLESS=1 cargo test --test cases` rewrites
//! every `.expect` (comments kept) with what the cases now produce; review it with `git diff`.

mod support;

use std::path::{Path, PathBuf};
use std::time::Duration;

use errand::bt::{Executor, Status};
use errand::script::ScriptEngine;

struct Expected {
    file: Option<String>,
    line: usize,
    col: usize,
    text: String,
}

fn parse_expect(path: &Path) -> (bool, Vec<Expected>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut run = false;
    let mut out = Vec::new();
    for l in text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
    {
        if l == "run" {
            run = true;
            continue;
        }
        let (place, msg) = l
            .split_once(' ')
            .unwrap_or_else(|| panic!("{}: bad line {l:?}", path.display()));
        let parts: Vec<&str> = place.split(':').collect();
        let (file, line, col) = match parts.as_slice() {
            [l, c] => (None, l, c),
            [f, l, c] => (Some(f.to_string()), l, c),
            _ => panic!("{}: bad place {place:?}", path.display()),
        };
        out.push(Expected {
            file,
            line: line.parse().unwrap(),
            col: col.parse().unwrap(),
            text: msg.trim().to_string(),
        });
    }
    (run, out)
}

fn cases() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cases");
    let only = std::env::var("ERRAND_CASE").ok();
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "expect"))
        .filter(|p| {
            only.as_deref().is_none_or(|o| {
                p.file_stem()
                    .is_some_and(|s| s.to_string_lossy().contains(o))
            })
        })
        .collect();
    v.sort();
    v
}

fn mission_for(expect: &Path) -> PathBuf {
    for ext in ["yaml", "rhai"] {
        let p = expect.with_extension(ext);
        if p.exists() {
            return p;
        }
    }
    panic!("{}: no mission beside it", expect.display());
}

#[test]
fn every_broken_mission_gives_its_diagnostics() {
    let cases = cases();
    match std::env::var("ERRAND_CASE") {
        Ok(only) => assert!(
            !cases.is_empty(),
            "no case in tests/cases/ is named like `{only}`"
        ),
        Err(_) => assert!(cases.len() >= 25, "only {} cases", cases.len()),
    }
    let bless = std::env::var_os("ERRAND_BLESS").is_some_and(|v| v != "0");
    let registry = support::registry();
    let specs = registry.specs();
    let ward =
        errand::world::Ward::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("locations.yaml"))
            .unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cases");
    // Files in diagnostics are named as loaded; the cases name them relative to their directory.
    let relative = |f: &str| -> String {
        Path::new(f)
            .strip_prefix(&root)
            .map_or(f.to_string(), |p| p.to_string_lossy().into_owned())
    };
    let mut failures = Vec::new();
    for expect in &cases {
        let mission = mission_for(expect);
        let name = mission.file_name().unwrap().to_str().unwrap().to_string();
        let (run, expected) = parse_expect(expect);
        let result = errand::mission::load(&mission, &specs).and_then(|t| {
            let d = errand::mission::check_ward(&t, &ward);
            if d.is_empty() { Ok(t) } else { Err(d) }
        });
        if run {
            let tree = match result {
                Ok(t) => t,
                Err(d) => {
                    failures.push(format!(
                        "{name}: expected to load, got {:?}",
                        d.iter().map(|x| x.one_line()).collect::<Vec<_>>()
                    ));
                    continue;
                }
            };
            let engine = ScriptEngine::default();
            let mut ex =
                Executor::new(&tree, &registry, &engine, support::TestWorld::default()).unwrap();
            let out = ex.run(Duration::from_secs(3600));
            let Some(f) = out.failure.filter(|_| out.status == Status::Failure) else {
                failures.push(format!(
                    "{name}: expected the run to fail, it ended {:?}",
                    out.status
                ));
                continue;
            };
            let (l, c) = f
                .loc
                .as_ref()
                .map(|l| l.file.line_col(l.span.start))
                .unwrap_or((0, 0));
            if bless {
                write_expect(
                    expect,
                    &["run".to_string(), format!("{l}:{c} {}", f.reason)],
                );
                continue;
            }
            let Some(e) = expected.first() else {
                failures.push(format!("{name}: `run` names no LINE:COL of the failure"));
                continue;
            };
            if (l, c) != (e.line, e.col) || !f.reason.contains(&e.text) {
                failures.push(format!(
                    "{name}: expected {}:{} {:?}, got {l}:{c} {:?}",
                    e.line, e.col, e.text, f.reason
                ));
            }
            continue;
        }
        let diags = match result {
            Ok(_) => {
                failures.push(format!("{name}: expected problems, but it checks"));
                continue;
            }
            Err(d) => d,
        };
        let got: Vec<(String, usize, usize, String)> = diags
            .iter()
            .map(|d| {
                let file = d
                    .file
                    .as_ref()
                    .map(|f| relative(f.name()))
                    .unwrap_or_default();
                let (l, c) = d.line_col().unwrap_or((0, 0));
                let message = d.message.replace(&format!("{}/", root.display()), "");
                (file, l, c, message)
            })
            .collect();
        if bless {
            let lines: Vec<String> = got
                .iter()
                .map(|(file, l, c, m)| {
                    let m = m.replace('\n', " ");
                    if *file == name {
                        format!("{l}:{c} {m}")
                    } else {
                        format!("{file}:{l}:{c} {m}")
                    }
                })
                .collect();
            write_expect(expect, &lines);
            continue;
        }
        let mut unmatched: Vec<bool> = vec![true; got.len()];
        for e in &expected {
            let file = e.file.clone().unwrap_or_else(|| name.clone());
            let hit = got.iter().enumerate().position(|(i, g)| {
                unmatched[i]
                    && g.0 == file
                    && g.1 == e.line
                    && g.2 == e.col
                    && g.3.contains(&e.text)
            });
            match hit {
                Some(i) => unmatched[i] = false,
                None => failures.push(format!(
                    "{name}: missing {file}:{}:{} {:?}; got {got:?}",
                    e.line, e.col, e.text
                )),
            }
        }
        for (i, g) in got.iter().enumerate() {
            if unmatched[i] {
                failures.push(format!(
                    "{name}: unexpected {}:{}:{} {:?}",
                    g.0, g.1, g.2, g.3
                ));
            }
        }
        // Every diagnostic must be renderable by miette without panicking, with its place.
        for d in diags {
            let rendered = format!("{:?}", miette::Report::new(d));
            assert!(!rendered.is_empty());
        }
    }
    assert!(
        failures.is_empty(),
        "{} problems:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// `ERRAND_BLESS=1`: the `.expect` file rewritten with what the case produces now, its comment
/// lines kept at the top.
fn write_expect(path: &Path, lines: &[String]) {
    let old = std::fs::read_to_string(path).unwrap_or_default();
    let mut text: String = old
        .lines()
        .filter(|l| l.trim_start().starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    for l in lines {
        text.push_str(l);
        text.push('\n');
    }
    if text != old {
        std::fs::write(path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        eprintln!("blessed {}", path.display());
    }
}
