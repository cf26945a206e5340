//! `errand completions SHELL` and `errand man`: what a shell and `man` need, generated from the
//! same command-line declarations clap parses with (`clap_complete`, `clap_mangen`).

use std::path::PathBuf;
use std::process::ExitCode;

use super::{Failure, Outcome};

/// Shell completions for errand.
#[derive(clap::Args)]
pub struct CompletionsArgs {
    /// The shell.
    shell: clap_complete::Shell,
}

/// The manual page.
#[derive(clap::Args)]
pub struct ManArgs {
    /// Write `errand.1` and one page a command (`errand-run.1`, ...) into this directory instead
    /// of printing `errand.1`.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// The completion script on stdout.
pub fn completions<C: clap::CommandFactory>(a: &CompletionsArgs) -> Outcome {
    let mut cmd = C::command();
    let mut buf = Vec::new();
    clap_complete::generate(a.shell, &mut cmd, "errand", &mut buf);
    out!("{}", String::from_utf8_lossy(&buf));
    Ok(ExitCode::SUCCESS)
}

/// `errand.1` on stdout, or every page into `--out`.
pub fn man<C: clap::CommandFactory>(a: &ManArgs) -> Outcome {
    let cmd = C::command();
    match &a.out {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| {
                Failure::Error(format!("cannot make the directory {}: {e}", dir.display()))
            })?;
            clap_mangen::generate_to(cmd, dir).map_err(|e| {
                Failure::Error(format!(
                    "cannot write the pages into {}: {e}",
                    dir.display()
                ))
            })?;
            note!("wrote the manual pages into {}", dir.display());
        }
        None => {
            let mut buf = Vec::new();
            clap_mangen::Man::new(cmd)
                .render(&mut buf)
                .map_err(|e| Failure::Error(format!("cannot render the manual page: {e}")))?;
            out!("{}", String::from_utf8_lossy(&buf));
        }
    }
    Ok(ExitCode::SUCCESS)
}
