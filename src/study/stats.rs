//! A study's statistics, computed from its runs alone (so shards merge exactly): the success
//! rate with its Wilson interval, mission time and distance, picks per instrument, failures
//! grouped by node and reason, and the success rate against each fault's magnitude.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::RunRecord;

/// Median, 95th percentile and the extremes of a set of values.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The middle value (the mean of the two middle ones for an even count).
    pub median: f64,
    /// The nearest-rank 5th percentile.
    #[serde(default)]
    pub p5: f64,
    /// The nearest-rank 95th percentile.
    pub p95: f64,
    /// The mean.
    pub mean: f64,
    /// The least.
    pub min: f64,
    /// The most.
    pub max: f64,
}

impl Summary {
    pub(crate) fn of(values: &mut [f64]) -> Summary {
        if values.is_empty() {
            return Summary::default();
        }
        values.sort_by(f64::total_cmp);
        let n = values.len();
        let at = |i: usize| values.get(i).copied().unwrap_or(f64::NAN);
        let median = if n % 2 == 1 {
            at(n / 2)
        } else {
            (at(n / 2 - 1) + at(n / 2)) / 2.0
        };
        let rank = |q: f64| ((q * n as f64).ceil() as usize).clamp(1, n) - 1;
        Summary {
            median,
            p5: at(rank(0.05)),
            p95: at(rank(0.95)),
            mean: values.iter().sum::<f64>() / n as f64,
            min: at(0),
            max: at(n - 1),
        }
    }
}

/// One cause of failure: a node and a reason (its numbers left out), with the runs it ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failures {
    /// The path of the node that failed first (the root cause: see `session::Summary::causes`).
    pub node: String,
    /// The reason with every number written `#`: what groups the runs.
    pub pattern: String,
    /// The reason as the first of these runs gave it.
    pub reason: String,
    /// Runs it ended.
    pub count: u64,
    /// Where those runs ended, when elsewhere than at their cause: the first such run's
    /// chain, first cause to last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub because: Option<String>,
    /// Their seeds, in order.
    pub seeds: Vec<u64>,
}

/// Pick attempts on one instrument.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Picks {
    /// The instrument.
    pub id: String,
    /// Runs that tried to pick it.
    pub runs: u64,
    /// Attempts, over all runs.
    pub attempts: u64,
    /// Attempts per run that tried it.
    pub per_run: f64,
}

/// The success rate in one slice of a fault's magnitude.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bin {
    /// The slice's lower end.
    pub low: f64,
    /// Its upper end.
    pub high: f64,
    /// Runs whose fault fell in it.
    pub runs: u64,
    /// How many of them succeeded.
    pub successes: u64,
}

/// The success rate against one fault's magnitude.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Effect {
    /// The fault (`slip`, `blocked_corridor`, ...).
    pub fault: String,
    /// Equal slices of its drawn range (two, 0 and 1, for an event).
    pub bins: Vec<Bin>,
}

/// A study's statistics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Runs made.
    pub runs: u64,
    /// Runs whose mission succeeded.
    pub successes: u64,
    /// `successes / runs`.
    pub success_rate: f64,
    /// The 95 % Wilson score interval of the success rate.
    pub wilson95: [f64; 2],
    /// Mission time, seconds.
    pub mission_time_s: Summary,
    /// Metres truly driven.
    pub distance_m: Summary,
    /// Runs in which the robot touched something.
    pub runs_with_collisions: u64,
    /// Deliveries the simulator's truth contradicts, over all runs (always counted: a study
    /// of a mission that delivers nothing says 0).
    #[serde(default)]
    pub wrong_deliveries: u64,
    /// Runs with at least one of them.
    #[serde(default)]
    pub runs_with_wrong_deliveries: u64,
    /// Instruments set aside in an exception bin over all runs, by reason, the most frequent
    /// first.
    #[serde(default)]
    pub set_aside: Vec<(String, u64)>,
    /// Pick attempts by instrument, the most tried first.
    pub picks: Vec<Picks>,
    /// Causes of failure, the most frequent first.
    pub failures: Vec<Failures>,
    /// Success against each fault's magnitude.
    pub by_fault: Vec<Effect>,
    /// Each value the mission reports (`report:`), over the runs, in the mission's order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub report: Vec<Metric>,
}

/// One reported value over a study's runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    /// Its name on the blackboard.
    pub name: String,
    /// Runs that reported it.
    pub runs: u64,
    /// Its numbers (a flag counts 1 when true), when it holds numbers or flags.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub summary: Option<Summary>,
    /// How many runs gave each value: the [`DISTRIBUTION_KEPT`] most frequent, in the values'
    /// order for numbers (a value of many decimals rounded to 3), the most frequent first for
    /// text.
    pub distribution: Vec<(String, u64)>,
}

/// The most distinct values a metric's distribution lists.
pub const DISTRIBUTION_KEPT: usize = 20;

/// A reported value as a number, when it is one (a flag: 1 or 0).
pub fn metric_number(v: &serde_json::Value) -> Option<f64> {
    match v {
        serde_json::Value::Bool(b) => Some(f64::from(u8::from(*b))),
        v => v.as_f64(),
    }
}

/// A reported value as the distribution shows it.
pub fn metric_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Number(n) if n.is_f64() => {
            let f = n.as_f64().unwrap_or(f64::NAN);
            let r = (f * 1000.0).round() / 1000.0;
            format!("{r}")
        }
        v => v.to_string(),
    }
}

fn metrics(runs: &[RunRecord]) -> Vec<Metric> {
    // The names in the order the runs give them (each run has the mission's).
    let mut names: Vec<&str> = Vec::new();
    for r in runs {
        for k in r.report.keys() {
            if !names.contains(&k.as_str()) {
                names.push(k);
            }
        }
    }
    names
        .into_iter()
        .map(|name| {
            let values: Vec<&serde_json::Value> =
                runs.iter().filter_map(|r| r.report.get(name)).collect();
            let mut numbers: Vec<f64> = values.iter().filter_map(|v| metric_number(v)).collect();
            let summary = (numbers.len() == values.len() && !numbers.is_empty())
                .then(|| Summary::of(&mut numbers));
            let mut by: BTreeMap<String, u64> = BTreeMap::new();
            for v in &values {
                *by.entry(metric_text(v)).or_default() += 1;
            }
            let mut distribution: Vec<(String, u64)> = by.into_iter().collect();
            distribution.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
            distribution.truncate(DISTRIBUTION_KEPT);
            if summary.is_some() {
                // Numbers read as a histogram: in their order.
                let num = |t: &str| t.parse::<f64>().unwrap_or(f64::NAN);
                distribution.sort_by(|a, b| num(&a.0).total_cmp(&num(&b.0)));
            }
            Metric {
                name: name.to_string(),
                runs: values.len() as u64,
                summary,
                distribution,
            }
        })
        .collect()
}

/// The 95 % Wilson score interval of `k` successes in `n` trials.
pub fn wilson(k: u64, n: u64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (k, n) = (k as f64, n as f64);
    let z = 1.959_963_984_540_054_f64;
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// What groups failures: `reason` up to its first `;` (what follows explains this one case),
/// without what it says in parentheses (lists of what was seen), every number (`12`, `-0.35`,
/// `1,198`) written `#`; digits inside a name (`scalpel-handle-4`, `or_3`) stay.
pub fn pattern(reason: &str) -> String {
    let chars: Vec<char> = crate::diag::reason_head(reason).chars().collect();
    let mut out = String::with_capacity(reason.len());
    let mut i = 0;
    let in_name = |c: char| c.is_alphanumeric() || c == '_' || c == '-';
    while let Some(&c) = chars.get(i) {
        let prev = i.checked_sub(1).and_then(|j| chars.get(j)).copied();
        let digit_at = |j: usize| chars.get(j).is_some_and(char::is_ascii_digit);
        let sign = c == '-' && digit_at(i + 1);
        if (c.is_ascii_digit() || sign) && !prev.is_some_and(in_name) {
            i += 1;
            while let Some(&d) = chars.get(i) {
                let joins = (d == '.' || d == ',') && digit_at(i + 1);
                if d.is_ascii_digit() || joins {
                    i += 1;
                } else {
                    break;
                }
            }
            out.push('#');
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

impl Stats {
    /// The statistics of `runs` (in index order).
    pub fn of(runs: &[RunRecord]) -> Stats {
        let n = runs.len() as u64;
        let successes = runs.iter().filter(|r| r.ok).count() as u64;
        let mut times: Vec<f64> = runs.iter().map(|r| r.sim_time_s).collect();
        let mut dist: Vec<f64> = runs.iter().map(|r| r.distance_m).collect();
        let mut picks: BTreeMap<&str, (u64, u64)> = BTreeMap::new();
        for r in runs {
            for (id, a) in &r.picks {
                let e = picks.entry(id).or_default();
                e.0 += 1;
                e.1 += u64::from(*a);
            }
        }
        let mut picks: Vec<Picks> = picks
            .into_iter()
            .map(|(id, (runs, attempts))| Picks {
                id: id.to_string(),
                runs,
                attempts,
                per_run: attempts as f64 / runs.max(1) as f64,
            })
            .collect();
        picks.sort_by(|a, b| b.attempts.cmp(&a.attempts).then(a.id.cmp(&b.id)));
        let mut groups: BTreeMap<(String, String), Failures> = BTreeMap::new();
        for r in runs.iter().filter(|r| !r.ok) {
            // Grouped by the first cause; a run with no chain is its own cause.
            let node = r
                .cause_node
                .clone()
                .or_else(|| r.failed_node.clone())
                .unwrap_or_else(|| "(the time limit)".into());
            let reason = r
                .cause
                .clone()
                .or_else(|| r.reason.clone())
                .unwrap_or_else(|| "still running at --max-time".into());
            let pat = pattern(&reason);
            let g = groups
                .entry((node.clone(), pat.clone()))
                .or_insert_with(|| Failures {
                    node,
                    pattern: pat,
                    reason,
                    count: 0,
                    because: r.because.clone(),
                    seeds: Vec::new(),
                });
            g.count += 1;
            g.seeds.push(r.seed);
        }
        let mut failures: Vec<Failures> = groups.into_values().collect();
        failures.sort_by(|a, b| {
            b.count
                .cmp(&a.count)
                .then(a.node.cmp(&b.node))
                .then(a.pattern.cmp(&b.pattern))
        });
        Stats {
            runs: n,
            successes,
            success_rate: if n == 0 {
                0.0
            } else {
                successes as f64 / n as f64
            },
            wilson95: wilson(successes, n),
            mission_time_s: Summary::of(&mut times),
            distance_m: Summary::of(&mut dist),
            runs_with_collisions: runs.iter().filter(|r| r.collisions > 0).count() as u64,
            wrong_deliveries: runs.iter().map(|r| r.wrong_deliveries.len() as u64).sum(),
            runs_with_wrong_deliveries: runs
                .iter()
                .filter(|r| !r.wrong_deliveries.is_empty())
                .count() as u64,
            set_aside: {
                let mut by: std::collections::BTreeMap<&str, u64> = Default::default();
                for why in runs.iter().flat_map(|r| &r.set_aside) {
                    *by.entry(why.as_str()).or_default() += 1;
                }
                let mut v: Vec<(String, u64)> =
                    by.into_iter().map(|(k, n)| (k.to_string(), n)).collect();
                v.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
                v
            },
            picks,
            failures,
            by_fault: effects(runs),
            report: metrics(runs),
        }
    }
}

/// Success against each fault's magnitude: five equal slices of what the runs drew (two for
/// an event, which a run has or has not).
fn effects(runs: &[RunRecord]) -> Vec<Effect> {
    let mut keys: Vec<&str> = runs
        .iter()
        .flat_map(|r| r.faults.magnitude.keys().map(String::as_str))
        .collect();
    keys.sort_unstable();
    keys.dedup();
    let mut out = Vec::new();
    for key in keys {
        let vals: Vec<(f64, bool)> = runs
            .iter()
            .filter_map(|r| r.faults.magnitude.get(key).map(|v| (*v, r.ok)))
            .collect();
        let lo = vals.iter().map(|v| v.0).fold(f64::INFINITY, f64::min);
        let hi = vals.iter().map(|v| v.0).fold(f64::NEG_INFINITY, f64::max);
        let event = key == "blocked_corridor" || key == "person_crossing";
        let mut bins: Vec<Bin> = if event {
            vec![(0.0, 0.5), (0.5, 1.0)]
        } else if hi > lo {
            (0..5)
                .map(|i| {
                    let w = (hi - lo) / 5.0;
                    (lo + w * i as f64, lo + w * (i + 1) as f64)
                })
                .collect()
        } else {
            vec![(lo, hi)]
        }
        .into_iter()
        .map(|(low, high)| Bin {
            low,
            high,
            runs: 0,
            successes: 0,
        })
        .collect();
        let last = bins.len().saturating_sub(1);
        for (v, ok) in vals {
            let i = bins
                .iter()
                .position(|b| v < b.high)
                .unwrap_or(last)
                .min(last);
            if let Some(b) = bins.get_mut(i) {
                b.runs += 1;
                b.successes += u64::from(ok);
            }
        }
        out.push(Effect {
            fault: key.to_string(),
            bins,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_the_textbook_values() {
        // 81 of 263 (Wilson 1927 via Newcombe 1998, table I): 0.2553–0.3662.
        let [lo, hi] = wilson(81, 263);
        assert!(
            (lo - 0.2553).abs() < 5e-4 && (hi - 0.3662).abs() < 5e-4,
            "{lo} {hi}"
        );
        assert_eq!(wilson(0, 0), [0.0, 1.0]);
        let [lo, hi] = wilson(10, 10);
        assert!(
            (hi - 1.0).abs() < 1e-12 && (lo - 0.7225).abs() < 5e-4,
            "{lo} {hi}"
        );
    }

    #[test]
    fn reasons_group_without_their_numbers() {
        assert_eq!(
            pattern("touched a wall at 3.21, -4.50 after 1,198 s."),
            "touched a wall at #, # after # s."
        );
        assert_eq!(
            pattern("scissors-mayo not seen in the tray (seen: a, b); part of the pile is hidden"),
            "scissors-mayo not seen in the tray"
        );
        assert_eq!(
            pattern("scalpel-handle-4 not seen"),
            "scalpel-handle-4 not seen"
        );
        assert_eq!(pattern("no numbers"), "no numbers");
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let mut v: Vec<f64> = (1..=20).map(f64::from).collect();
        let s = Summary::of(&mut v);
        assert_eq!((s.median, s.p95, s.min, s.max), (10.5, 19.0, 1.0, 20.0));
    }
}
