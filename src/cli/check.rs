//! `errand check`: missions against the node vocabulary, the robot's actions and the ward.

use std::path::{Path, PathBuf};

use errand::diag::{Diagnostic, count};
use errand::mission;
use errand::world::Ward;

use super::{Outcome, status};

/// Check missions against the node vocabulary and the robot's actions.
#[derive(clap::Args)]
pub struct CheckArgs {
    /// Mission files (.yaml or .rhai), or directories: every mission in them and below.
    #[arg(required = true)]
    missions: Vec<PathBuf>,
    /// One line per problem (`file:line:col: message`), for editors and scripts.
    #[arg(long)]
    brief: bool,
    /// JSON lines on stdout, like cargo's `--message-format=json`: one object per problem
    /// (`"reason": "diagnostic"`), one per file (`"checked"`) and a last one (`"finished"`).
    #[arg(long, conflicts_with = "brief")]
    json: bool,
    /// Check with this parameter value, as `run --param` gives it (repeatable): every
    /// parameter's value, given or defaulted, is checked against the ward as a run checks it.
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = super::parse_kv)]
    params: Vec<(String, String)>,
}

impl CheckArgs {
    /// The paths given, as written (directories included).
    pub fn missions(&self) -> Vec<&Path> {
        self.missions.iter().map(PathBuf::as_path).collect()
    }
}

/// How the problems are told.
#[derive(Clone, Copy)]
enum Style {
    Report,
    Brief,
    Json,
}

fn print_diags(diags: Vec<Diagnostic>, style: Style) {
    let diags: Vec<Diagnostic> = diags.into_iter().map(super::explained).collect();
    match style {
        Style::Brief => {
            for d in &diags {
                warnln!("{}", d.one_line());
            }
        }
        Style::Json => {
            for d in &diags {
                let mut j = d.json();
                if let Some(m) = j.as_object_mut() {
                    m.insert("reason".into(), "diagnostic".into());
                }
                outln!("{j}");
            }
        }
        Style::Report => super::report(diags),
    }
}

/// Whether a YAML file is a mission (it has a top-level `mission:` key), as a directory is
/// searched: the ward's other files (locations, maps, scenarios, the library) are not.
fn looks_like_mission(path: &Path) -> bool {
    match path.extension().and_then(|e| e.to_str()) {
        Some("rhai") => true,
        // Through the input guard: a pipe or a device named like a mission is not read.
        Some("yaml" | "yml") => {
            errand::diag::read_text(path, &path.display().to_string(), "check::read", "a file")
                .is_ok_and(|t| {
                    t.text()
                        .lines()
                        .any(|l| l.strip_prefix("mission:").is_some())
                })
        }
        _ => false,
    }
}

/// The mission files of a directory and its subdirectories, in name order.
fn missions_in(dir: &Path, out: &mut Vec<PathBuf>, depth: usize) -> std::io::Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with('.') || name == "target" {
            continue;
        }
        if p.is_dir() {
            // A link loop or a deep tree ends here, not in a stack overflow.
            if depth < 16 {
                missions_in(&p, out, depth + 1)?;
            }
        } else if looks_like_mission(&p) {
            out.push(p);
        }
    }
    Ok(())
}

/// `ok`/`bad` a file on stdout, its problems on stderr; exit 1 when any file has problems.
pub fn check(locations: &Path, a: &CheckArgs) -> Outcome {
    let style = match (a.json, a.brief) {
        (true, _) => Style::Json,
        (false, true) => Style::Brief,
        (false, false) => Style::Report,
    };
    let json = a.json;
    let checked = |file: &Path, ok: bool, extra: serde_json::Value| {
        let mut j =
            serde_json::json!({"reason": "checked", "file": file.display().to_string(), "ok": ok});
        if let (Some(m), serde_json::Value::Object(e)) = (j.as_object_mut(), extra) {
            m.extend(e);
        }
        outln!("{j}");
    };
    let files = mission_files(&a.missions)?;
    let specs = errand::actions::declared::<()>().specs();
    let ward = match Ward::load(locations) {
        Ok(w) => w,
        Err(d) => {
            print_diags(d, style);
            if json {
                checked(locations, false, serde_json::json!({"what": "ward"}));
            } else {
                outln!("bad {}  the ward cannot be loaded", locations.display());
            }
            return Ok(status(false));
        }
    };
    let mut bad = 0;
    if !ward.problems.is_empty() {
        bad += 1;
        let n = ward.problems.len();
        print_diags(ward.problems.clone(), style);
        if json {
            checked(
                locations,
                false,
                serde_json::json!({"what": "ward", "problems": n}),
            );
        } else {
            outln!(
                "bad {}  {}",
                locations.display(),
                count(n, "unusable location", "unusable locations")
            );
        }
    }
    for path in &files {
        match mission::load_in(path, &specs, &ward).and_then(|mut t| {
            // The parameters' values too (given here, or defaults), as a run checks them;
            // one left without a value is the run's to give.
            mission::apply_params(&mut t, &a.params)?;
            let d = mission::check_in_ward(&t, &ward);
            if d.is_empty() { Ok(t) } else { Err(d) }
        }) {
            Ok(t) => {
                let warned = mission::warnings(&t);
                let n = warned.len();
                print_diags(warned, style);
                if json {
                    // `checked` below, with the warnings counted.
                } else if !super::quiet() {
                    outln!(
                        "ok  {}  mission `{}`: {}, {}{}",
                        path.display(),
                        t.name,
                        count(t.len(), "node", "nodes"),
                        count(t.params.len(), "param", "params"),
                        if n == 0 {
                            String::new()
                        } else {
                            format!(" ({})", count(n, "warning", "warnings"))
                        }
                    );
                }
                if json {
                    checked(
                        path,
                        true,
                        serde_json::json!({
                            "what": "mission", "mission": t.name, "nodes": t.len(),
                            "params": t.params.len(), "warnings": n,
                        }),
                    );
                }
            }
            Err(diags) => {
                bad += 1;
                let n = diags.len();
                print_diags(diags, style);
                if json {
                    checked(
                        path,
                        false,
                        serde_json::json!({"what": "mission", "problems": n}),
                    );
                } else {
                    outln!(
                        "bad {}  {}",
                        path.display(),
                        count(n, "problem", "problems")
                    );
                }
            }
        }
    }
    if json {
        outln!(
            "{}",
            serde_json::json!({"reason": "finished", "ok": bad == 0, "files": files.len(), "bad": bad})
        );
    } else if files.len() > 1 && !super::quiet() {
        outln!(
            "checked {}: {} ok, {bad} with problems",
            count(files.len(), "mission", "missions"),
            files.len() - bad.min(files.len())
        );
    }
    Ok(status(bad == 0))
}

/// The mission files `given` names: files as given, directories searched for missions.
fn mission_files(given: &[PathBuf]) -> Result<Vec<PathBuf>, super::Failure> {
    let mut files = Vec::new();
    for p in given {
        if p.is_dir() {
            let before = files.len();
            missions_in(p, &mut files, 0).map_err(|e| {
                super::problem(
                    "check::dir",
                    format!("cannot read the directory {}: {e}", p.display()),
                )
            })?;
            if files.len() == before {
                return Err(super::problem(
                    "check::dir",
                    format!(
                        "{} holds no mission (a .rhai file, or a .yaml file with `mission:`)",
                        p.display()
                    ),
                ));
            }
        } else {
            files.push(p.clone());
        }
    }
    Ok(files)
}
