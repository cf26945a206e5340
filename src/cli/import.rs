//! `errand import btcpp FILE.xml`: a BehaviorTree.CPP 4 tree as an errand mission.

use std::path::PathBuf;
use std::process::ExitCode;

use errand::diag::Diagnostic;

use super::{Failure, Outcome};

/// What to import from.
#[derive(clap::Subcommand)]
pub enum ImportCommand {
    /// A BehaviorTree.CPP 4 XML tree (controls, decorators, subtrees inlined, `<include>`s
    /// followed, `_skipIf`, errand's own actions); what cannot be mapped is refused by name and
    /// line, every node errand does not have at once.
    Btcpp {
        /// The XML file.
        file: PathBuf,
        /// The tree to import, when the file (with what it includes) holds several and names
        /// no `main_tree_to_execute`.
        #[arg(long, value_name = "ID")]
        tree: Option<String>,
        /// Write the mission here instead of stdout (never over an existing file).
        #[arg(long, value_name = "FILE.yaml")]
        out: Option<PathBuf>,
    },
}

/// Runs `import btcpp`: the mission on stdout (or `--out`), checked as `errand check` would
/// check it without a ward.
pub fn import(c: &ImportCommand) -> Outcome {
    let ImportCommand::Btcpp { file, out, tree } = c;
    let name = file.display().to_string();
    let xml = errand::diag::read_text(file, &name, "import::read", "the tree")?;
    let actions = errand::actions::declared::<()>().specs();
    let opts = errand::mission::import::Options {
        path: Some(file),
        tree: tree.as_deref(),
    };
    let yaml = errand::mission::import::btcpp_with(xml.text(), &actions, opts).map_err(|r| {
        // A problem in an included file is shown at its place there.
        let at = match &r.file {
            Some(f) => {
                let dir = file
                    .parent()
                    .map(|d| d.display().to_string())
                    .unwrap_or_default();
                if dir.is_empty() {
                    f.clone()
                } else {
                    format!("{dir}/{f}")
                }
            }
            None => name.clone(),
        };
        Failure::Diagnostics(vec![Diagnostic::new(
            "import::btcpp",
            if r.line == 0 {
                format!("{at}: {}", r.why)
            } else {
                format!("{at}:{}: {}", r.line, r.why)
            },
        )])
    })?;
    let shown = out
        .as_ref()
        .map_or_else(|| "imported.yaml".to_string(), |p| p.display().to_string());
    // What the importer wrote must be a mission errand accepts.
    errand::mission::load_text(&shown, &yaml, &actions)?;
    match out {
        Some(p) => {
            if p.exists() {
                return Err(Failure::Error(format!(
                    "{} exists; errand import does not write over a file",
                    p.display()
                )));
            }
            std::fs::write(p, &yaml)
                .map_err(|e| Failure::Error(format!("cannot write {}: {e}", p.display())))?;
        }
        None => out!("{yaml}"),
    }
    Ok(ExitCode::SUCCESS)
}
