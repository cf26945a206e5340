//! `errand sim`: a dry-run study — many seeded runs of one mission with drawn faults, on
//! several threads, their statistics as a table (or `--json`), `--report DIR` with pictures;
//! `--shard i/n` for one slice of it, `errand sim merge` to put slices together.

use std::path::{Path, PathBuf};

use errand::study::require::{Requirement, Verdict};
use errand::study::{self, Inputs, Plan, Shard, Study};

use super::{Failure, Outcome, status};

/// Dry-run a mission many times, with faults drawn for each run, and say how it fails.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SimArgs {
    #[command(subcommand)]
    command: Option<SimCommand>,
    /// The mission file.
    #[arg(required = true)]
    mission: Option<PathBuf>,
    /// How many runs: seeds SEED … SEED + RUNS − 1.
    #[arg(long, default_value_t = 100)]
    runs: u64,
    #[command(flatten)]
    world: super::flags::SimWorld,
    /// A fault profile (docs/files.md): each run draws its faults from its rates and ranges.
    #[arg(long, value_name = "FILE")]
    faults: Option<PathBuf>,
    /// Worker threads (default: the cores).
    #[arg(long, short = 'j', value_name = "J")]
    jobs: Option<usize>,
    /// Run only this slice of the runs: those whose index is i − 1 modulo n.
    #[arg(long, value_name = "i/n", value_parser = Shard::parse)]
    shard: Option<Shard>,
    /// Print the whole result (inputs, statistics, every run) as one JSON document.
    #[arg(long)]
    json: bool,
    /// Write study.json and the pictures (heat map, mission time, failures, faults) here.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    /// Set a parameter: --param item=scissors-mayo (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = super::parse_kv)]
    params: Vec<(String, String)>,
    /// What the study must show, e.g. "success >= 97%", "laps == 3" (every run), "mission_time.p95
    /// <= 600" (repeatable): exit 1 when one fails (docs/studies.md).
    #[arg(long = "require", value_name = "REQUIREMENT", value_parser = parse_requirement)]
    require: Vec<Requirement>,
    #[command(flatten)]
    pace: super::flags::Pace,
}

fn parse_requirement(s: &str) -> Result<Requirement, String> {
    Requirement::parse(s)
}

/// `errand sim merge`.
#[derive(clap::Subcommand)]
pub enum SimCommand {
    /// Put the results of a study's shards together (`sim --shard i/n --json` each), into the
    /// statistics one process running them all gives.
    Merge {
        /// The shards' results.
        #[arg(required = true)]
        results: Vec<PathBuf>,
        /// Print the merged result as JSON.
        #[arg(long)]
        json: bool,
        /// Write study.json and the pictures here.
        #[arg(long, value_name = "DIR")]
        report: Option<PathBuf>,
        /// What the merged study must show, as `sim --require` (repeatable).
        #[arg(long = "require", value_name = "REQUIREMENT", value_parser = parse_requirement)]
        require: Vec<Requirement>,
    },
}

impl SimArgs {
    /// The mission file, when this is a study (not a merge).
    pub fn mission(&self) -> Option<&Path> {
        match self.command {
            None => self.mission.as_deref(),
            Some(_) => None,
        }
    }
}

/// Runs the study or the merge.
pub fn sim(locations: &Path, a: &SimArgs) -> Outcome {
    match &a.command {
        Some(SimCommand::Merge {
            results,
            json,
            report,
            require,
        }) => merge(locations, results, *json, report.as_deref(), require),
        None => study(locations, a),
    }
}

fn study(locations: &Path, a: &SimArgs) -> Outcome {
    let Some(mission) = a.mission.as_deref() else {
        return Err(Failure::Usage(
            "which mission? `errand sim MISSION --runs N`".into(),
        ));
    };
    super::check_rate(a.pace.rate)?;
    if a.runs == 0 || a.runs > errand::study::MAX_RUNS {
        return Err(Failure::Usage(format!(
            "--runs must be from 1 to {} (split a larger study with --shard)",
            errand::study::MAX_RUNS
        )));
    }
    let ward = super::usable_ward(locations)?;
    let specs = errand::actions::declared::<()>().specs();
    let template = errand::mission::load_in(mission, &specs, &ward)?;
    // Checked once here, where its problems are reported; each thread builds its own copy.
    let tree = errand::mission::prepare(&template, &ward, &a.params)?;
    let scenario = super::scenario(a.world.scenario.as_deref())?;
    let profile = match &a.faults {
        Some(p) => Some(errand::study::Profile::load(p)?),
        None => None,
    };
    if let Some(dir) = &a.report {
        report_dir(dir)?;
    }
    let make = || {
        let t = errand::mission::load_in(mission, &specs, &ward)?;
        errand::mission::prepare(&t, &ward, &a.params)
    };
    let inputs = Inputs {
        mission: tree.name.clone(),
        mission_file: mission.display().to_string(),
        // Every parameter the runs use: given, or its default.
        params: super::run::param_values(&tree),
        scenario: a.world.scenario.as_ref().map(|p| p.display().to_string()),
        faults: a.faults.as_ref().map(|p| p.display().to_string()),
        seed: a.world.seed,
        runs: a.runs,
        max_time_s: a.pace.max_time.0,
        rate_hz: a.pace.rate,
        camera: "rendered".into(),
    };
    let jobs = a.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    if jobs == 0 {
        return Err(Failure::Usage("--jobs must be at least 1".into()));
    }
    // A study runs one mission a job: each picture is read on its own job's thread, so
    // `--jobs` alone decides how many cores it takes.
    errand::vision::threads::set(1);
    let interrupt = super::signal_number();
    let plan = Plan {
        inputs,
        shard: a.shard,
        jobs,
        ward: ward.clone(),
        scenario,
        profile,
        tree: &make,
        interrupt: Some(interrupt.clone()),
    };
    let bar = progress_bar(&plan);
    let result = study::run(&plan, |done, _| {
        if let Some(b) = &bar {
            b.set_position(done);
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let s = result?;
    let cut = interrupt.load(std::sync::atomic::Ordering::Relaxed);
    if cut != 0 {
        eprintln!(
            "error: {}; the study stopped after {}",
            errand::session::signal_reason(cut),
            errand::diag::count(s.runs.len(), "run", "runs")
        );
    }
    let met = finish(Some(&*ward), &s, a.json, a.report.as_deref(), &a.require)?;
    Ok(status(cut == 0 && met))
}

fn progress_bar(plan: &Plan) -> Option<indicatif::ProgressBar> {
    if super::quiet() || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        return None;
    }
    let n = plan
        .shard
        .map_or(plan.inputs.runs, |s| s.count(plan.inputs.runs));
    let bar = indicatif::ProgressBar::new(n);
    let style = indicatif::ProgressStyle::with_template(
        "{prefix} [{bar:40}] {pos}/{len} runs, {per_sec}, {eta} left",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
    .progress_chars("=> ");
    bar.set_style(style);
    bar.set_prefix(format!(
        "{} on {}",
        errand::diag::printable(&plan.inputs.mission),
        errand::diag::count(plan.jobs, "job", "jobs")
    ));
    Some(bar)
}

/// `--report DIR`: a directory (made when missing), never a file.
fn report_dir(dir: &Path) -> Result<(), Failure> {
    if dir.exists() && !dir.is_dir() {
        return Err(Failure::Usage(format!(
            "--report {} is a file; it takes a directory to write study.json and the pictures into",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| super::problem("sim::report", format!("cannot make {}: {e}", dir.display())))
}

/// The table (or JSON), the report, and whether every requirement held.
fn finish(
    ward: Option<&errand::world::Ward>,
    s: &Study,
    json: bool,
    report: Option<&Path>,
    require: &[Requirement],
) -> Result<bool, Failure> {
    // A requirement the study cannot answer (a name no run reported) is a usage error.
    let verdicts = require
        .iter()
        .map(|r| r.check(s))
        .collect::<Result<Vec<Verdict>, String>>()
        .map_err(Failure::Usage)?;
    if let (Some(dir), Some(ward)) = (report, ward) {
        report_dir(dir)?;
        let doc = serde_json::to_string_pretty(s).unwrap_or_default();
        let path = dir.join("study.json");
        std::fs::write(&path, doc + "\n").map_err(|e| {
            super::problem(
                "sim::report",
                format!("cannot write {}: {e}", path.display()),
            )
        })?;
        let pictures = [
            ("heat.png", study::report::heat_map(ward, s)),
            ("time.png", study::report::time_histogram(s)),
            ("failures.png", study::report::failure_bars(s)),
            ("faults.png", study::report::fault_effects(s)),
        ];
        for (name, img) in pictures {
            super::save_png(&img, &dir.join(name), "sim::report")?;
        }
        if let Some(img) = study::report::reported(s) {
            super::save_png(&img, &dir.join("report.png"), "sim::report")?;
        }
        note!("report: {}", dir.display());
    }
    if json {
        let mut doc = serde_json::to_value(s).unwrap_or_default();
        if let Some(o) = doc.as_object_mut()
            && !verdicts.is_empty()
        {
            o.insert("requirements".into(), serde_json::json!(verdicts));
        }
        outln!("{doc}");
    } else {
        out!("{}", table(s));
        if !verdicts.is_empty() {
            outln!("requirements:");
            for v in &verdicts {
                outln!(
                    "  {}  {}: {}",
                    if v.met { "met   " } else { "FAILED" },
                    errand::diag::printable(&v.require),
                    v.shown
                );
            }
        }
    }
    let failed = verdicts.iter().filter(|v| !v.met).count();
    if failed > 0 {
        warnln!(
            "error: {} of {} not met",
            errand::diag::count(failed, "requirement", "requirements"),
            verdicts.len()
        );
    }
    Ok(failed == 0)
}

/// A number as short as it reads: `3`, `2.5`, `0.333`.
fn short(v: f64) -> String {
    let r = (v * 1000.0).round() / 1000.0;
    format!("{r}")
}

/// The statistics as a technician reads them.
pub fn table(s: &Study) -> String {
    use std::fmt::Write;
    let st = &s.stats;
    let i = &s.inputs;
    let mut o = String::new();
    let seeds = match s.runs.first().zip(s.runs.last()) {
        Some((a, b)) if s.shard.is_none() => format!("seeds {}–{}", a.seed, b.seed),
        Some(_) => format!(
            "{} of seeds {}–{}",
            s.runs.len(),
            i.seed,
            i.seed.wrapping_add(i.runs.saturating_sub(1))
        ),
        None => "no runs".into(),
    };
    let shard = s
        .shard
        .map(|sh| format!(", shard {}/{}", sh.index, sh.of))
        .unwrap_or_default();
    let _ = writeln!(
        o,
        "{}: {} ({seeds}{shard}), faults {}, scenario {}",
        i.mission,
        errand::diag::count(st.runs as usize, "run", "runs"),
        i.faults.as_deref().unwrap_or("none"),
        i.scenario.as_deref().unwrap_or("default"),
    );
    let _ = writeln!(
        o,
        "  {:.1} s on {} jobs: {:.2} runs/s, {:.0}× real time, camera {}",
        s.timing.wall_s, s.timing.jobs, s.timing.runs_per_s, s.timing.real_time_factor, i.camera
    );
    let _ = writeln!(
        o,
        "success   {}/{}  {:.1} %  (95 % Wilson {:.1}–{:.1} %)",
        st.successes,
        st.runs,
        100.0 * st.success_rate,
        100.0 * st.wilson95[0],
        100.0 * st.wilson95[1]
    );
    let _ = writeln!(
        o,
        "time      median {:.0} s   p95 {:.0} s   (min {:.0}, max {:.0})",
        st.mission_time_s.median,
        st.mission_time_s.p95,
        st.mission_time_s.min,
        st.mission_time_s.max
    );
    let _ = writeln!(
        o,
        "distance  median {:.1} m   p95 {:.1} m",
        st.distance_m.median, st.distance_m.p95
    );
    if st.runs_with_collisions > 0 {
        let _ = writeln!(
            o,
            "collisions in {}",
            errand::diag::count(st.runs_with_collisions as usize, "run", "runs")
        );
    }
    // Always said, even when zero: a wrong delivery is the one failure a hospital cannot take.
    let _ = writeln!(
        o,
        "wrong deliveries  {} (by the simulator's truth){}",
        st.wrong_deliveries,
        if st.wrong_deliveries > 0 {
            format!(
                " in {}, e.g. seed {}: {}",
                errand::diag::count(st.runs_with_wrong_deliveries as usize, "run", "runs"),
                s.runs
                    .iter()
                    .find(|r| !r.wrong_deliveries.is_empty())
                    .map_or(0, |r| r.seed),
                s.runs
                    .iter()
                    .find_map(|r| r.wrong_deliveries.first())
                    .map_or("", String::as_str)
            )
        } else {
            String::new()
        }
    );
    if !st.set_aside.is_empty() {
        let n: u64 = st.set_aside.iter().map(|(_, n)| n).sum();
        let _ = writeln!(o, "set aside {n} instruments in exception bins:");
        for (why, k) in &st.set_aside {
            let _ = writeln!(o, "  {k:>5}  {why}");
        }
    }
    for m in &st.report {
        // A mission's own values (`report:`): their spread, and how many runs gave each.
        let spread = m.summary.as_ref().map_or(String::new(), |x| {
            format!(
                "median {}   p5 {}   p95 {}   ",
                short(x.median),
                short(x.p5),
                short(x.p95)
            )
        });
        // The six most frequent values, in the distribution's order.
        let mut by_count: Vec<&(String, u64)> = m.distribution.iter().collect();
        by_count.sort_by_key(|d| std::cmp::Reverse(d.1));
        let kept: Vec<&(String, u64)> = by_count.into_iter().take(6).collect();
        let dist: Vec<String> = m
            .distribution
            .iter()
            .filter(|d| kept.iter().any(|k| std::ptr::eq(*k, *d)))
            .map(|(v, n)| format!("{}: {n}", errand::diag::printable(v)))
            .collect();
        let _ = writeln!(
            o,
            "{:<9} {spread}({}{})",
            errand::diag::printable(&m.name),
            dist.join(", "),
            if m.distribution.len() > 6 {
                ", …"
            } else {
                ""
            }
        );
    }
    if !st.picks.is_empty() {
        let _ = writeln!(o, "picks     attempts per run that tried it:");
        for p in st.picks.iter().take(8) {
            let _ = writeln!(o, "  {:<28} {:>5.2}  ({} runs)", p.id, p.per_run, p.runs);
        }
        if st.picks.len() > 8 {
            let _ = writeln!(
                o,
                "  … and {} more instruments (--json)",
                st.picks.len() - 8
            );
        }
    }
    if st.failures.is_empty() {
        let _ = writeln!(o, "failures  none");
    } else {
        let _ = writeln!(
            o,
            "failures  by first cause (node and reason), most frequent first:"
        );
        for f in st.failures.iter().take(10) {
            let seeds: Vec<String> = f.seeds.iter().take(6).map(u64::to_string).collect();
            let more = if f.seeds.len() > 6 {
                format!(" (+{})", f.seeds.len() - 6)
            } else {
                String::new()
            };
            let _ = writeln!(o, "  {:>4}  {}", f.count, f.node);
            let _ = writeln!(o, "        {}", f.reason);
            if let Some(chain) = &f.because {
                let _ = writeln!(o, "        because: {chain}");
            }
            let _ = writeln!(o, "        seeds {}{more}", seeds.join(", "));
        }
        if st.failures.len() > 10 {
            let _ = writeln!(o, "  … and {} more causes (--json)", st.failures.len() - 10);
        }
        if let Some(seed) = st.failures.first().and_then(|f| f.seeds.first()) {
            let _ = writeln!(o, "reproduce: {}", reproduce(i, *seed));
        }
    }
    o
}

/// The `errand run` line that makes run `seed` of the study again.
pub fn reproduce(i: &Inputs, seed: u64) -> String {
    let mut cmd = format!("errand run {} --seed {seed}", i.mission_file);
    if let Some(s) = &i.scenario {
        cmd.push_str(&format!(" --scenario {s}"));
    }
    if let Some(f) = &i.faults {
        cmd.push_str(&format!(" --faults {f}"));
    }
    for (k, v) in &i.params {
        cmd.push_str(&format!(" --param {k}={v}"));
    }
    if i.max_time_s != errand::session::DEFAULT_MAX_TIME_S {
        cmd.push_str(&format!(" --max-time {}s", i.max_time_s));
    }
    if i.rate_hz != errand::session::DEFAULT_RATE_HZ {
        cmd.push_str(&format!(" --rate {}", i.rate_hz));
    }
    cmd
}

fn merge(
    locations: &Path,
    files: &[PathBuf],
    json: bool,
    report: Option<&Path>,
    require: &[Requirement],
) -> Outcome {
    let mut parts = Vec::new();
    for f in files {
        let name = f.display().to_string();
        let text = errand::diag::read_text(f, &name, "sim::merge", "a study result")?;
        let s: Study = serde_json::from_str(text.text()).map_err(|e| {
            super::problem(
                "sim::merge",
                format!(
                    "{name}:{}:{}: not a study result (`errand sim … --json`): {e}",
                    e.line(),
                    e.column()
                ),
            )
        })?;
        parts.push((name, s));
    }
    let merged = study::merge(&parts).map_err(|e| super::problem("sim::merge", e.to_string()))?;
    // The ward is needed only to draw the heat map.
    let ward = match report {
        Some(_) => Some(super::usable_ward(locations)?),
        None => None,
    };
    let met = finish(ward.as_deref(), &merged, json, report, require)?;
    let n = merged.runs.len() as u64;
    if n != merged.inputs.runs {
        note!(
            "note: {} of the study's {} are here; merge every shard for the whole study",
            errand::diag::count(n as usize, "run", "runs"),
            merged.inputs.runs
        );
    }
    Ok(status(met))
}
