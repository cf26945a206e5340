//! Dry-run studies: many seeded dry runs of one mission, each with the faults a profile draws
//! for its seed, on several threads; their statistics; shards of a study and their merge; the
//! report's pictures.
//!
//! A study is a list of run indices `0..runs`; run `k` uses seed `seed + k`, so any run can be
//! made again alone (`errand run --seed S --faults FILE`). A shard `i/n` takes the runs whose
//! index is `i − 1` modulo `n`. Everything in a [`Study`] but its `timing` depends on the
//! inputs alone: merged shards equal the whole study field by field.

pub mod profile;
pub mod report;
pub mod require;
pub(crate) mod stats;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::bt::Tree;
use crate::diag::Diagnostic;
use crate::session::RunConfig;
use crate::sim::Scenario;
use crate::world::Ward;

pub use profile::{Drawn, Profile};
pub use stats::{Failures, Metric, Stats, Summary as StatSummary, wilson};

/// What a study runs: the same for every shard of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// The mission's name.
    pub mission: String,
    /// The mission file, as given.
    pub mission_file: String,
    /// The parameters' values: `--param`s as given, and the defaults of the others.
    pub params: BTreeMap<String, String>,
    /// The scenario file, if one was given.
    pub scenario: Option<String>,
    /// The fault profile's file, if one was given.
    pub faults: Option<String>,
    /// The first run's seed; run `k` has seed `seed + k`.
    pub seed: u64,
    /// Runs in the whole study.
    pub runs: u64,
    /// Mission time after which a run is stopped and counted failed, seconds.
    pub max_time_s: f64,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// How the tray camera's pictures are made: `rendered` (each picture drawn from the tray's
    /// contents and run through the vision pipeline).
    pub camera: String,
}

/// Which runs of a study this process makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based.
    pub index: u64,
    /// How many shards.
    pub of: u64,
}

impl Shard {
    /// `i/n` with 1 ≤ i ≤ n.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("`{s}` is not a shard: write i/n with 1 ≤ i ≤ n, e.g. 2/8");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, of) = (
            i.trim().parse::<u64>().map_err(|_| bad())?,
            n.trim().parse::<u64>().map_err(|_| bad())?,
        );
        if index == 0 || of == 0 || index > of {
            return Err(bad());
        }
        Ok(Shard { index, of })
    }

    /// Whether run `k` is this shard's.
    pub fn has(&self, k: u64) -> bool {
        k % self.of == self.index - 1
    }

    /// Whether it is a shard at all (1 ≤ index ≤ of): one read from a file may not be.
    pub fn valid(&self) -> bool {
        self.index >= 1 && self.index <= self.of
    }

    /// How many of runs `0..runs` are this shard's.
    pub fn count(&self, runs: u64) -> u64 {
        let first = self.index - 1;
        if runs <= first {
            0
        } else {
            (runs - first - 1) / self.of + 1
        }
    }

    /// The `i`th run of this shard's (0-based), among `0..runs`.
    pub fn nth(&self, i: u64, runs: u64) -> Option<u64> {
        let k = i.checked_mul(self.of)?.checked_add(self.index - 1)?;
        (k < runs).then_some(k)
    }
}

/// The most runs one study makes: beyond it a study is split over machines with `--shard`
/// (each shard is its own study of up to this many).
pub const MAX_RUNS: u64 = 10_000_000;

/// One run's outcome, as small as the statistics need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Its index in the study.
    pub index: u64,
    /// Its seed.
    pub seed: u64,
    /// Whether the mission succeeded.
    pub ok: bool,
    /// Mission time, seconds.
    pub sim_time_s: f64,
    /// Metres truly driven.
    pub distance_m: f64,
    /// Times it touched something.
    pub collisions: u32,
    /// The node that failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failed_node: Option<String>,
    /// Why.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The node of its first cause, when that is not the node that failed last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cause_node: Option<String>,
    /// Its first cause, when that is not the failure that ended it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cause: Option<String>,
    /// Deliveries the simulator's truth contradicts (`session::Summary::wrong_deliveries`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub wrong_deliveries: Vec<String>,
    /// Instruments set aside in an exception bin, by the reason recorded.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set_aside: Vec<String>,
    /// How it came to fail, first cause to last (`session::because`), when there was a chain.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub because: Option<String>,
    /// Pick attempts by instrument.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub picks: BTreeMap<String, u32>,
    /// The faults it drew.
    pub faults: Drawn,
    /// The values the mission reports (`report:`) at its end.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub report: BTreeMap<String, serde_json::Value>,
}

/// Where runs drove: how many trail samples (one every 0.1 s of mission time) fell in each
/// cell of the ward's map.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Heat {
    /// Map width, cells.
    pub width: u32,
    /// Map height, cells.
    pub height: u32,
    /// `[cell index (row-major from the top), samples]`, cells with any, by index.
    pub cells: Vec<[u64; 2]>,
}

impl Heat {
    fn add(&mut self, counts: &BTreeMap<u64, u64>) {
        let mut all: BTreeMap<u64, u64> = self.cells.iter().map(|c| (c[0], c[1])).collect();
        for (k, n) in counts {
            *all.entry(*k).or_default() += n;
        }
        self.cells = all.into_iter().map(|(k, n)| [k, n]).collect();
    }
}

/// How long the study took: the one part that differs between machines and shardings.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Worker threads.
    pub jobs: usize,
    /// Runs per wall-clock second.
    pub runs_per_s: f64,
    /// Mission seconds simulated per wall-clock second.
    pub real_time_factor: f64,
}

/// A study's result: what `--json` prints, `--report` writes and `sim merge` reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Study {
    /// What was run.
    pub inputs: Inputs,
    /// The shard this result holds, if it is one.
    #[serde(default)]
    pub shard: Option<Shard>,
    /// The statistics of `runs`.
    pub stats: Stats,
    /// Every run made, by index.
    pub runs: Vec<RunRecord>,
    /// Where they drove.
    pub heat: Heat,
    /// How long it took (merged results add the shards' times).
    pub timing: Timing,
}

/// How a study is run.
pub struct Plan<'a> {
    /// The study.
    pub inputs: Inputs,
    /// The slice to run, if not all.
    pub shard: Option<Shard>,
    /// Worker threads.
    pub jobs: usize,
    /// The ward.
    pub ward: Arc<Ward>,
    /// The scenario every run starts from.
    pub scenario: Scenario,
    /// The profile runs draw faults from.
    pub profile: Option<Profile>,
    /// Makes the prepared mission tree (each thread builds its own).
    pub tree: &'a (dyn Fn() -> Result<Tree, Vec<Diagnostic>> + Sync),
    /// A signal's number once one came (Ctrl-C): runs under way are halted, left out, and the
    /// study ends with the runs finished.
    pub interrupt: Option<Arc<AtomicUsize>>,
}

impl Plan<'_> {
    /// Whether a signal came.
    pub fn interrupted(&self) -> bool {
        self.interrupt
            .as_ref()
            .is_some_and(|n| n.load(Ordering::Relaxed) != 0)
    }
}

/// The scenario of run `seed`: `base` with the faults `profile` draws for it.
pub fn scenario_for(
    base: &Scenario,
    profile: Option<&Profile>,
    ward: &Ward,
    seed: u64,
) -> (Scenario, Option<Drawn>) {
    let mut s = base.clone();
    let drawn = profile.map(|p| p.draw(ward, seed));
    if let Some(d) = &drawn {
        d.apply(&mut s);
    }
    (s, drawn)
}

/// The dry-run configuration of every run of a study (and of `errand run` with the same
/// options): what makes a study's run and its reproduction the same run.
pub fn run_config(inputs: &Inputs, seed: u64) -> RunConfig {
    RunConfig {
        seed,
        period: crate::bt::seconds(1.0 / inputs.rate_hz),
        max_time: crate::bt::seconds(inputs.max_time_s),
        ..RunConfig::default()
    }
}

/// Runs the plan's runs on `jobs` threads; `progress(done, total)` after each. Every run's
/// problem that is not the mission's own failure (a scenario that does not fit the ward) ends
/// the study with its diagnostics.
pub fn run(plan: &Plan, mut progress: impl FnMut(u64, u64)) -> Result<Study, Vec<Diagnostic>> {
    let started = Instant::now();
    // The runs to make, by their place in this shard: never listed, so a large study costs no
    // memory before its first run.
    let runs = plan.inputs.runs;
    let total = plan.shard.map_or(runs, |s| s.count(runs));
    let nth = |i: u64| match plan.shard {
        Some(s) => s.nth(i, runs),
        None => (i < runs).then_some(i),
    };
    let next = AtomicU64::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Result<(RunRecord, BTreeMap<u64, u64>), Vec<Diagnostic>>>();
    let mut records = Vec::with_capacity(total.min(1 << 16) as usize);
    let mut heat = Heat {
        width: plan.ward.map.width,
        height: plan.ward.map.height,
        cells: Vec::new(),
    };
    let mut counts: BTreeMap<u64, u64> = BTreeMap::new();
    let mut problem = None;
    std::thread::scope(|scope| {
        for _ in 0..plan.jobs.max(1) {
            let tx = tx.clone();
            let (nth, next, stop) = (&nth, &next, &stop);
            scope.spawn(move || {
                let tree = match (plan.tree)() {
                    Ok(t) => t,
                    Err(d) => {
                        let _ = tx.send(Err(d));
                        return;
                    }
                };
                loop {
                    if stop.load(Ordering::Relaxed) || plan.interrupted() {
                        return;
                    }
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(k) = nth(i) else { return };
                    let out = one(plan, &tree, k);
                    // A run cut short by the cancel is no outcome of the mission's.
                    if plan.interrupted() || tx.send(out).is_err() {
                        return;
                    }
                }
            });
        }
        drop(tx);
        for msg in rx {
            match msg {
                Ok((rec, cells)) => {
                    for (c, n) in cells {
                        *counts.entry(c).or_default() += n;
                    }
                    records.push(rec);
                    progress(records.len() as u64, total);
                }
                Err(d) => {
                    stop.store(true, Ordering::Relaxed);
                    problem.get_or_insert(d);
                }
            }
        }
    });
    if let Some(d) = problem {
        return Err(d);
    }
    records.sort_by_key(|r| r.index);
    heat.add(&counts);
    let wall_s = started.elapsed().as_secs_f64();
    let sim: f64 = records.iter().map(|r| r.sim_time_s).sum();
    Ok(Study {
        stats: Stats::of(&records),
        inputs: plan.inputs.clone(),
        shard: plan.shard,
        timing: Timing {
            wall_s,
            jobs: plan.jobs.max(1),
            runs_per_s: records.len() as f64 / wall_s.max(1e-9),
            real_time_factor: sim / wall_s.max(1e-9),
        },
        runs: records,
        heat,
    })
}

/// Run `k` of the study.
fn one(
    plan: &Plan,
    tree: &Tree,
    k: u64,
) -> Result<(RunRecord, BTreeMap<u64, u64>), Vec<Diagnostic>> {
    let seed = plan.inputs.seed.wrapping_add(k);
    let (scenario, drawn) = scenario_for(&plan.scenario, plan.profile.as_ref(), &plan.ward, seed);
    let mut cfg = run_config(&plan.inputs, seed);
    cfg.interrupt = plan.interrupt.clone();
    let (summary, log, _) =
        crate::session::dry_run(tree, plan.ward.clone(), scenario, cfg, |_| {})?;
    let mut picks = BTreeMap::new();
    for p in &summary.picks {
        *picks.entry(p.id.clone()).or_default() += p.attempts;
    }
    let map = &plan.ward.map;
    let mut cells = BTreeMap::new();
    for &(x, y) in &log.truth {
        if let Some((c, r)) = map.cell_at(x, y) {
            *cells
                .entry(u64::from(r) * u64::from(map.width) + u64::from(c))
                .or_default() += 1;
        }
    }
    let failure = summary.failure.as_ref();
    let cause = summary
        .cause()
        .filter(|c| failure.is_some_and(|f| f.path != c.path || f.reason != c.reason));
    Ok((
        RunRecord {
            index: k,
            seed,
            ok: summary.ok(),
            sim_time_s: summary.sim_time_s,
            distance_m: summary.distance_m,
            collisions: summary.collisions,
            failed_node: failure.map(|f| f.path.clone()),
            reason: failure.map(|f| f.reason.clone()),
            cause_node: cause.map(|c| c.path.clone()),
            cause: cause.map(|c| c.reason.clone()),
            because: summary.because(),
            wrong_deliveries: summary.wrong_deliveries(),
            set_aside: summary
                .delivered
                .iter()
                .filter_map(|d| d.set_aside.clone())
                .collect(),
            picks,
            faults: drawn.unwrap_or_default(),
            report: summary.report.iter().cloned().collect(),
        },
        cells,
    ))
}

/// Why results cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// Results of different studies.
    #[error(
        "{file} is a result of another study: its {what} differs ({this} here, {first} in {first_file})"
    )]
    Different {
        /// The file.
        file: String,
        /// The first file.
        first_file: String,
        /// Which input.
        what: String,
        /// Its value here.
        this: String,
        /// Its value in the first file.
        first: String,
    },
    /// A run that does not belong where the file says it is.
    #[error("{file}: {why}")]
    Foreign {
        /// The file.
        file: String,
        /// What does not add up.
        why: String,
    },
    /// A run in two files.
    #[error("run {index} (seed {seed}) is in both {a} and {b}: merge each shard once")]
    Twice {
        /// The run's index.
        index: u64,
        /// Its seed.
        seed: u64,
        /// One file.
        a: String,
        /// The other.
        b: String,
    },
}

/// Merges shards (`(file name, result)`) into one result with the same statistics as one
/// process running them all; a merge of every shard equals the whole study (but `timing`).
pub fn merge(parts: &[(String, Study)]) -> Result<Study, MergeError> {
    let Some((first_file, first)) = parts.first() else {
        return Err(MergeError::Different {
            file: "(nothing)".into(),
            first_file: String::new(),
            what: "count".into(),
            this: "0".into(),
            first: "1".into(),
        });
    };
    let mut seen: BTreeMap<u64, &str> = BTreeMap::new();
    let mut runs = Vec::new();
    let mut heat = Heat {
        width: first.heat.width,
        height: first.heat.height,
        cells: Vec::new(),
    };
    let mut counts: BTreeMap<u64, u64> = BTreeMap::new();
    let mut timing = Timing::default();
    for (file, s) in parts {
        belongs(s).map_err(|why| MergeError::Foreign {
            file: file.clone(),
            why,
        })?;
        if let (Some(a), Some(b)) = (s.shard, first.shard)
            && a.of != b.of
        {
            return Err(MergeError::Different {
                file: file.clone(),
                first_file: first_file.clone(),
                what: "shard count".into(),
                this: a.of.to_string(),
                first: b.of.to_string(),
            });
        }
        if let Some((what, this, was)) = differs(&s.inputs, &first.inputs) {
            return Err(MergeError::Different {
                file: file.clone(),
                first_file: first_file.clone(),
                what,
                this,
                first: was,
            });
        }
        if (s.heat.width, s.heat.height) != (heat.width, heat.height) {
            return Err(MergeError::Different {
                file: file.clone(),
                first_file: first_file.clone(),
                what: "map".into(),
                this: format!("{}×{}", s.heat.width, s.heat.height),
                first: format!("{}×{}", heat.width, heat.height),
            });
        }
        for r in &s.runs {
            if let Some(other) = seen.insert(r.index, file) {
                return Err(MergeError::Twice {
                    index: r.index,
                    seed: r.seed,
                    a: other.to_string(),
                    b: file.clone(),
                });
            }
            runs.push(r.clone());
        }
        for c in &s.heat.cells {
            *counts.entry(c[0]).or_default() += c[1];
        }
        timing.wall_s += s.timing.wall_s;
        timing.jobs = timing.jobs.max(s.timing.jobs);
    }
    runs.sort_by_key(|r| r.index);
    heat.add(&counts);
    let sim: f64 = runs.iter().map(|r| r.sim_time_s).sum();
    timing.runs_per_s = runs.len() as f64 / timing.wall_s.max(1e-9);
    timing.real_time_factor = sim / timing.wall_s.max(1e-9);
    Ok(Study {
        stats: Stats::of(&runs),
        inputs: first.inputs.clone(),
        shard: None,
        runs,
        heat,
        timing,
    })
}

/// Whether a result's runs are the study's: a shard i/n with 1 ≤ i ≤ n, each run's index
/// within the study (and the shard's), its seed the study's seed + its index, no more runs
/// than the study (or shard) has.
fn belongs(s: &Study) -> Result<(), String> {
    let runs = s.inputs.runs;
    if runs == 0 || runs > MAX_RUNS {
        return Err(format!(
            "its study has {runs} runs; a study has 1 to {MAX_RUNS}"
        ));
    }
    if let Some(sh) = s.shard
        && !sh.valid()
    {
        return Err(format!(
            "its shard {}/{} is not one: a shard is i/n with 1 ≤ i ≤ n",
            sh.index, sh.of
        ));
    }
    for r in &s.runs {
        if r.index >= runs {
            return Err(format!(
                "run {} is not in its study of {runs} runs (indices 0 to {})",
                r.index,
                runs - 1
            ));
        }
        if let Some(sh) = s.shard
            && !sh.has(r.index)
        {
            return Err(format!(
                "run {} is not one of shard {}/{}'s",
                r.index, sh.index, sh.of
            ));
        }
        let want = s.inputs.seed.wrapping_add(r.index);
        if r.seed != want {
            return Err(format!(
                "run {} has seed {}; in a study from seed {} it has seed {want}",
                r.index, r.seed, s.inputs.seed
            ));
        }
    }
    let most = s.shard.map_or(runs, |sh| sh.count(runs));
    if s.runs.len() as u64 > most {
        return Err(format!(
            "it holds {} runs; its study{} has {most}",
            s.runs.len(),
            s.shard
                .map(|sh| format!("'s shard {}/{}", sh.index, sh.of))
                .unwrap_or_default()
        ));
    }
    Ok(())
}

/// The first input two studies disagree on: (name, here, there).
fn differs(a: &Inputs, b: &Inputs) -> Option<(String, String, String)> {
    let (ja, jb) = (serde_json::json!(a), serde_json::json!(b));
    let (oa, ob) = (ja.as_object()?, jb.as_object()?);
    oa.iter().find_map(|(k, v)| {
        let w = ob.get(k).cloned().unwrap_or_default();
        (v != &w).then(|| (k.clone(), v.to_string(), w.to_string()))
    })
}
