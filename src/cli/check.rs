//! `errand check`: missions against the node vocabulary, the robot's actions and the ward.

use std::path::{Path, PathBuf};

use errand::diag::Diagnostic;
use errand::mission;
use errand::world::Ward;

use super::{Outcome, status};

/// Check missions against the node vocabulary and the robot's actions.
#[derive(clap::Args)]
pub struct CheckArgs {
    /// Mission files (.yaml or .rhai).
    #[arg(required = true)]
    missions: Vec<PathBuf>,
    /// One line per problem (`file:line:col: message`), for editors and scripts.
    #[arg(long)]
    brief: bool,
}

fn print_diags(diags: Vec<Diagnostic>, brief: bool) {
    if brief {
        for d in &diags {
            eprintln!("{}", d.one_line());
        }
    } else {
        super::report(diags);
    }
}

/// `ok`/`bad` a file on stdout, its problems on stderr; exit 1 when any file has problems.
pub fn check(locations: &Path, a: &CheckArgs) -> Outcome {
    let specs = errand::actions::declared::<()>().specs();
    let ward = match Ward::load(locations) {
        Ok(w) => w,
        Err(d) => {
            print_diags(d, a.brief);
            outln!("bad {}  the ward cannot be loaded", locations.display());
            return Ok(status(false));
        }
    };
    let mut bad = 0;
    if !ward.problems.is_empty() {
        bad += 1;
        print_diags(ward.problems.clone(), a.brief);
        outln!(
            "bad {}  {} unusable locations",
            locations.display(),
            ward.problems.len()
        );
    }
    for path in &a.missions {
        match mission::load_in(path, &specs, &ward).and_then(|t| {
            let d = mission::check_ward(&t, &ward);
            if d.is_empty() { Ok(t) } else { Err(d) }
        }) {
            Ok(t) => outln!(
                "ok  {}  mission `{}`: {} nodes, {} params",
                path.display(),
                t.name,
                t.len(),
                t.params.len()
            ),
            Err(diags) => {
                bad += 1;
                let n = diags.len();
                print_diags(diags, a.brief);
                outln!(
                    "bad {}  {n} problem{}",
                    path.display(),
                    if n == 1 { "" } else { "s" }
                );
            }
        }
    }
    if a.missions.len() > 1 {
        outln!(
            "checked {} missions: {} ok, {bad} with problems",
            a.missions.len(),
            a.missions.len() - bad
        );
    }
    Ok(status(bad == 0))
}
