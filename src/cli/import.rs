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
        /// What the tree's custom nodes are in errand: a map file, or a map errand ships
        /// (`nav2`: Nav2's navigator nodes; `btcpp-tutorials`: the BT.CPP tutorials' nodes).
        /// Repeatable; the first map that names a node decides. See docs/import.md.
        #[arg(long = "map", value_name = "NAME|FILE.yaml")]
        maps: Vec<PathBuf>,
        /// Another file of trees, read as if the file included it (what a program loads with
        /// `registerBehaviorTreeFromFile`). Repeatable.
        #[arg(long = "include", value_name = "FILE.xml")]
        include: Vec<PathBuf>,
        /// Write the mission here instead of stdout (never over an existing file).
        #[arg(long, value_name = "FILE.yaml")]
        out: Option<PathBuf>,
    },
}

/// Runs `import btcpp`: the mission on stdout (or `--out`), checked as `errand check` would
/// check it without a ward.
pub fn import(c: &ImportCommand) -> Outcome {
    let ImportCommand::Btcpp {
        file,
        out,
        tree,
        maps,
        include,
    } = c;
    let name = file.display().to_string();
    let xml = errand::diag::read_text(file, &name, "import::read", "the tree")?;
    let actions = errand::actions::declared::<()>().specs();
    let maps = maps
        .iter()
        .map(|m| load_map(m, &actions))
        .collect::<Result<Vec<_>, _>>()?;
    let opts = errand::mission::import::Options {
        path: Some(file),
        tree: tree.as_deref(),
        maps: &maps,
        extra: include,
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

/// `--map`: a file, or the name of a map errand ships.
fn load_map(
    m: &std::path::Path,
    actions: &[errand::bt::ActionSpec],
) -> Result<errand::mission::import::map::NodeMap, Failure> {
    use errand::mission::import::map::{SHIPPED, load};
    let shown = m.display().to_string();
    let file = if m.exists() {
        errand::diag::read_text(m, &shown, "import::read", "the node map")?
    } else {
        match SHIPPED.iter().find(|(n, _)| m.as_os_str() == *n) {
            Some((n, text)) => errand::diag::SourceFile::new(format!("{n} (built in)"), *text),
            None => {
                let names: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
                return Err(Failure::Error(format!(
                    "--map {shown}: no such file, and errand ships no map of that name (it ships {})",
                    names.join(", ")
                )));
            }
        }
    };
    load(&file, actions).map_err(Failure::Diagnostics)
}
