//! `errand run --watch`: check and dry-run a mission again every time one of its files is
//! saved, the new diagnostics or outcome shown in place of the old.
//!
//! What is watched: the mission's directory tree for mission files (`.yaml`, `.yml`, `.rhai`:
//! the mission and every subtree it can include, since includes stay inside it), the ward's
//! location library, its map's directory (the map YAML and its image), the template library,
//! the scenario and the fault profile. Directories are watched, not files, because editors save
//! by writing a new file and renaming it over the old. What the run itself writes (`--trace`,
//! `--png`) is never taken for an edit. A save while a dry run goes halts it at once (as a
//! cancelled request is halted) and starts the new one.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use notify::{RecursiveMode, Watcher};

use super::run::RunArgs;
use super::{Failure, Outcome};

/// What a save is noticed in: a directory, and which of its files count.
struct Watched {
    dir: PathBuf,
    recursive: bool,
    counts: Box<dyn Fn(&Path) -> bool + Send + Sync>,
}

fn ext_in(p: &Path, exts: &[&str]) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| exts.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

fn parent(p: &Path) -> PathBuf {
    absolute(p)
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// The directories to watch for this run, with what counts in each.
fn watch_list(locations: &Path, a: &RunArgs) -> Vec<Watched> {
    let mut list = Vec::new();
    list.push(Watched {
        dir: parent(a.mission()),
        recursive: true,
        counts: Box::new(|p| ext_in(p, &["yaml", "yml", "rhai"])),
    });
    let exact = |file: &Path| {
        let f = absolute(file);
        Watched {
            dir: parent(&f),
            recursive: false,
            counts: Box::new(move |p| p == f),
        }
    };
    list.push(exact(locations));
    for f in a.inputs() {
        list.push(exact(f));
    }
    // The ward's own files, as far as it loads; a ward that does not load is fixed in
    // `locations.yaml`, which is watched already.
    if let Ok(ward) = errand::world::Ward::load(locations) {
        list.push(Watched {
            dir: parent(&ward.map_path),
            recursive: false,
            counts: Box::new(|p| ext_in(p, &["yaml", "yml", "pgm", "png", "bmp", "ppm"])),
        });
        if let Some(t) = &ward.templates {
            list.push(Watched {
                dir: absolute(t),
                recursive: true,
                counts: Box::new(|_| true),
            });
        }
    }
    list
}

/// Runs, then waits for a save, and again, until Ctrl-C.
pub fn watch(locations: &Path, a: &RunArgs) -> Outcome {
    if !a.simulated() {
        return Err(Failure::Usage(
            "--watch dry-runs the mission again on every save; a real robot does not move for an edit: leave out --robot".into(),
        ));
    }
    let interrupt = super::signal_number();
    let outputs: Vec<PathBuf> = a.outputs().into_iter().map(absolute).collect();
    let terminal = std::io::IsTerminal::is_terminal(&std::io::stdout());
    let mut last = Ok(ExitCode::SUCCESS);
    let mut why = String::from("first run");
    loop {
        // Watch first, so a save during the run is not missed.
        let changed: Arc<Mutex<Option<(PathBuf, Instant)>>> = Arc::new(Mutex::new(None));
        let cancel = Arc::new(AtomicBool::new(false));
        let list = watch_list(locations, a);
        let watcher = {
            let (changed, cancel) = (changed.clone(), cancel.clone());
            let outputs = outputs.clone();
            let dirs = list;
            let watched: Vec<(PathBuf, bool)> =
                dirs.iter().map(|w| (w.dir.clone(), w.recursive)).collect();
            let handler = move |res: notify::Result<notify::Event>| {
                let Ok(event) = res else { return };
                if matches!(event.kind, notify::EventKind::Access(_)) {
                    return;
                }
                for p in &event.paths {
                    if outputs.iter().any(|o| o == p) {
                        continue;
                    }
                    let counts = dirs.iter().any(|w| {
                        let inside = if w.recursive {
                            p.starts_with(&w.dir)
                        } else {
                            p.parent() == Some(w.dir.as_path())
                        };
                        inside && (w.counts)(p)
                    });
                    if counts {
                        if let Ok(mut c) = changed.lock()
                            && c.is_none()
                        {
                            *c = Some((p.clone(), Instant::now()));
                        }
                        cancel.store(true, Ordering::Relaxed);
                    }
                }
            };
            let mut w = notify::recommended_watcher(handler).map_err(|e| {
                super::problem("run::watch", format!("cannot watch for saves: {e}"))
            })?;
            for (dir, recursive) in watched {
                let mode = if recursive {
                    RecursiveMode::Recursive
                } else {
                    RecursiveMode::NonRecursive
                };
                // A directory that is not there (a scenario not written yet) is left out.
                let _ = w.watch(&dir, mode);
            }
            w
        };
        if terminal {
            // In place: the new result replaces the old one on the screen.
            super::write_raw("\x1b[2J\x1b[H");
        }
        note!(
            "errand run --watch {}: {why}, at {}",
            a.mission().display(),
            clock()
        );
        let outcome = super::run::run_once(locations, a, interrupt.clone(), Some(cancel.clone()));
        if interrupt.load(Ordering::Relaxed) != 0 {
            return outcome;
        }
        if !cancel.load(Ordering::Relaxed) {
            // Shown as `errand run` shows it; the watch goes on.
            last = show(outcome);
            if let Err(Failure::Usage(_)) = last {
                return last;
            }
            note!("watching for saves (Ctrl-C stops)");
        }
        // Wait for a save (it may have come during the run), then let the editor finish
        // writing: 100 ms without another event.
        let saved = loop {
            if interrupt.load(Ordering::Relaxed) != 0 {
                return last;
            }
            if let Ok(c) = changed.lock()
                && let Some((p, _)) = &*c
            {
                break p.clone();
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        std::thread::sleep(Duration::from_millis(100));
        drop(watcher);
        why = format!("{} saved", saved.display());
    }
}

/// Prints what a failed run says and keeps going; the exit code the watch would end with.
fn show(outcome: Outcome) -> Outcome {
    match outcome {
        Ok(code) => Ok(code),
        Err(Failure::Usage(why)) => Err(Failure::Usage(why)),
        Err(Failure::Diagnostics(d)) => {
            super::report(d);
            Ok(ExitCode::from(1))
        }
        Err(Failure::Error(why)) => {
            warnln!("error: {why}");
            Ok(ExitCode::from(1))
        }
    }
}

/// The wall-clock time of day, UTC, for the header.
fn clock() -> String {
    let s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("{:02}:{:02}:{:02} UTC", s / 3600 % 24, s / 60 % 60, s % 60)
}
