//! `errand sim --require "success >= 97%"`: what a study must show for a ward to accept a
//! mission change, checked against its statistics; a requirement that fails makes the command
//! exit 1 (docs/studies.md).
//!
//! A requirement is `SUBJECT OP VALUE`. The subjects: `success` (the success rate, `97%` or
//! `0.97`; `success_low` is its Wilson interval's lower end), `wrong_deliveries` and
//! `collisions` (over all runs), and every per-run value — `mission_time` (seconds),
//! `distance` (metres) and each value the mission reports (`report:`). A per-run value alone
//! must hold in every run (`laps == 3`); `NAME.median`, `.mean`, `.p5`, `.p95`, `.min`,
//! `.max` compare that statistic instead.

use super::{RunRecord, Study};

/// A comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Op {
    /// `>=`
    Ge,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `<`
    Lt,
    /// `==`
    Eq,
    /// `!=`
    Ne,
}

impl Op {
    fn holds(self, a: f64, b: f64) -> bool {
        // Values given to three decimals compare equal to what a run wrote.
        let close = (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0);
        match self {
            Op::Ge => a >= b || close,
            Op::Le => a <= b || close,
            Op::Gt => a > b && !close,
            Op::Lt => a < b && !close,
            Op::Eq => close,
            Op::Ne => !close,
        }
    }

    fn text(self) -> &'static str {
        match self {
            Op::Ge => ">=",
            Op::Le => "<=",
            Op::Gt => ">",
            Op::Lt => "<",
            Op::Eq => "==",
            Op::Ne => "!=",
        }
    }
}

/// A statistic of a per-run value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stat {
    /// Every run's value.
    Every,
    /// The median.
    Median,
    /// The mean.
    Mean,
    /// The 5th percentile.
    P5,
    /// The 95th percentile.
    P95,
    /// The least.
    Min,
    /// The most.
    Max,
}

const STATS: &[(&str, Stat)] = &[
    ("median", Stat::Median),
    ("mean", Stat::Mean),
    ("p5", Stat::P5),
    ("p95", Stat::P95),
    ("min", Stat::Min),
    ("max", Stat::Max),
];

/// What a requirement compares.
#[derive(Debug, Clone, PartialEq)]
pub enum Subject {
    /// The success rate.
    Success,
    /// The Wilson interval's lower end.
    SuccessLow,
    /// Wrong deliveries over all runs.
    WrongDeliveries,
    /// Runs with a collision.
    Collisions,
    /// A per-run value: `mission_time`, `distance`, or one the mission reports.
    PerRun(String, Stat),
}

/// The right-hand side: a number, or text for a reported text value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number (a percentage already divided by 100).
    Number(f64),
    /// Text (`== door_a`, `!= ""`), for `==` and `!=` only.
    Text(String),
}

/// One `--require`.
#[derive(Debug, Clone, PartialEq)]
pub struct Requirement {
    /// As written.
    pub text: String,
    /// What it compares.
    pub subject: Subject,
    /// How.
    pub op: Op,
    /// With what.
    pub value: Value,
}

/// Whether a requirement held, and what the study showed.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Verdict {
    /// The requirement as written.
    pub require: String,
    /// Whether it held.
    pub met: bool,
    /// What the study showed, in words (`97.5 % (195 of 200)`, `laps 2 in 4 of 30 runs:
    /// seeds 3, 9, …`).
    pub shown: String,
}

impl Requirement {
    /// Parses `SUBJECT OP VALUE`; the error says what is wrong and what is allowed.
    pub fn parse(text: &str) -> Result<Requirement, String> {
        let ops = [
            (">=", Op::Ge),
            ("<=", Op::Le),
            ("==", Op::Eq),
            ("!=", Op::Ne),
            (">", Op::Gt),
            ("<", Op::Lt),
        ];
        let Some((at, sym, op)) = ops
            .iter()
            .filter_map(|&(sym, op)| text.find(sym).map(|i| (i, sym, op)))
            .min_by_key(|&(i, sym, _)| (i, std::cmp::Reverse(sym.len())))
        else {
            return Err(format!(
                "`{text}`: no comparison; write e.g. `success >= 97%` or `laps == 3` (>=, <=, >, <, ==, !=)"
            ));
        };
        let left = text[..at].trim();
        let right = text[at + sym.len()..].trim();
        if left.is_empty() || right.is_empty() {
            return Err(format!(
                "`{text}`: a requirement is `NAME {sym} VALUE`, e.g. `success >= 97%`"
            ));
        }
        let subject = match left {
            "success" => Subject::Success,
            "success_low" => Subject::SuccessLow,
            "wrong_deliveries" => Subject::WrongDeliveries,
            "collisions" => Subject::Collisions,
            other => {
                let (name, stat) = match other.rsplit_once('.') {
                    Some((n, s)) => {
                        let Some(&(_, st)) = STATS.iter().find(|(k, _)| *k == s) else {
                            return Err(format!(
                                "`{text}`: `.{s}` is not a statistic; write one of {}",
                                STATS
                                    .iter()
                                    .map(|(k, _)| format!(".{k}"))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ));
                        };
                        (n, st)
                    }
                    None => (other, Stat::Every),
                };
                if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                    return Err(format!("`{text}`: `{name}` is not a name"));
                }
                Subject::PerRun(name.to_string(), stat)
            }
        };
        let value = if let Some(p) = right.strip_suffix('%') {
            let v: f64 = p
                .trim()
                .parse()
                .map_err(|_| format!("`{text}`: `{right}` is not a percentage"))?;
            Value::Number(v / 100.0)
        } else if let Ok(v) = right.parse::<f64>() {
            Value::Number(v)
        } else if right == "true" || right == "false" {
            Value::Number(if right == "true" { 1.0 } else { 0.0 })
        } else {
            let t = right.trim_matches('"').to_string();
            if !matches!(op, Op::Eq | Op::Ne) {
                return Err(format!(
                    "`{text}`: `{right}` is not a number, and text compares only with == or !="
                ));
            }
            Value::Text(t)
        };
        if matches!(subject, Subject::Success | Subject::SuccessLow)
            && let Value::Number(v) = value
            && !(0.0..=1.0).contains(&v)
        {
            return Err(format!(
                "`{text}`: a success rate is from 0% to 100% (or 0 to 1)"
            ));
        }
        Ok(Requirement {
            text: text.trim().to_string(),
            subject,
            op,
            value,
        })
    }

    /// Checks the requirement against `study`; a per-run value no run reported is an error
    /// (a misspelt name), with the names the study has.
    pub fn check(&self, study: &Study) -> Result<Verdict, String> {
        let st = &study.stats;
        let number = |v: f64, shown: String| -> Result<Verdict, String> {
            let Value::Number(want) = &self.value else {
                return Err(format!("`{}`: compare it with a number", self.text));
            };
            Ok(Verdict {
                require: self.text.clone(),
                met: self.op.holds(v, *want),
                shown,
            })
        };
        match &self.subject {
            Subject::Success => number(
                st.success_rate,
                format!(
                    "success {:.1} % ({} of {})",
                    100.0 * st.success_rate,
                    st.successes,
                    st.runs
                ),
            ),
            Subject::SuccessLow => number(
                st.wilson95[0],
                format!(
                    "success {:.1} %, 95 % interval {:.1}–{:.1} %",
                    100.0 * st.success_rate,
                    100.0 * st.wilson95[0],
                    100.0 * st.wilson95[1]
                ),
            ),
            Subject::WrongDeliveries => number(
                st.wrong_deliveries as f64,
                format!(
                    "{} wrong deliveries in {} runs",
                    st.wrong_deliveries, st.runs_with_wrong_deliveries
                ),
            ),
            Subject::Collisions => number(
                st.runs_with_collisions as f64,
                format!("{} runs with collisions", st.runs_with_collisions),
            ),
            Subject::PerRun(name, stat) => self.per_run(study, name, *stat),
        }
    }

    fn per_run(&self, study: &Study, name: &str, stat: Stat) -> Result<Verdict, String> {
        let value_of = |r: &RunRecord| -> Option<serde_json::Value> {
            match name {
                "mission_time" => serde_json::Number::from_f64(r.sim_time_s).map(Into::into),
                "distance" => serde_json::Number::from_f64(r.distance_m).map(Into::into),
                n => r.report.get(n).cloned(),
            }
        };
        let values: Vec<(u64, serde_json::Value)> = study
            .runs
            .iter()
            .filter_map(|r| value_of(r).map(|v| (r.seed, v)))
            .collect();
        if values.is_empty() {
            let mut known = vec![
                "success",
                "success_low",
                "wrong_deliveries",
                "collisions",
                "mission_time",
                "distance",
            ];
            known.extend(study.stats.report.iter().map(|m| m.name.as_str()));
            let hint = crate::diag::did_you_mean(name, known.iter().copied())
                .map(|s| format!("did you mean `{s}`? "))
                .unwrap_or_default();
            return Err(format!(
                "`{}`: no run reported `{name}`; {hint}the study has {} (a mission reports a value with `report: [{name}]`)",
                self.text,
                known.join(", ")
            ));
        }
        if stat == Stat::Every {
            let fails: Vec<&(u64, serde_json::Value)> =
                values.iter().filter(|(_, v)| !self.holds_for(v)).collect();
            let shown = if fails.is_empty() {
                format!("in all {} runs", values.len())
            } else {
                let mut by: std::collections::BTreeMap<String, Vec<u64>> = Default::default();
                for (seed, v) in &fails {
                    by.entry(super::stats::metric_text(v))
                        .or_default()
                        .push(*seed);
                }
                let parts: Vec<String> = by
                    .iter()
                    .map(|(v, seeds)| {
                        let shown: Vec<String> = seeds.iter().take(8).map(u64::to_string).collect();
                        format!(
                            "{name} {v} in {} (seeds {}{})",
                            crate::diag::count(seeds.len(), "run", "runs"),
                            shown.join(", "),
                            if seeds.len() > 8 { ", …" } else { "" }
                        )
                    })
                    .collect();
                format!(
                    "{} of {} runs: {}",
                    fails.len(),
                    values.len(),
                    parts.join("; ")
                )
            };
            return Ok(Verdict {
                require: self.text.clone(),
                met: fails.is_empty(),
                shown,
            });
        }
        let mut numbers: Vec<f64> = values
            .iter()
            .filter_map(|(_, v)| super::stats::metric_number(v))
            .collect();
        if numbers.len() != values.len() {
            return Err(format!(
                "`{}`: `{name}` is text in some runs; a statistic needs numbers",
                self.text
            ));
        }
        let s = super::stats::Summary::of(&mut numbers);
        let v = match stat {
            Stat::Median => s.median,
            Stat::Mean => s.mean,
            Stat::P5 => s.p5,
            Stat::P95 => s.p95,
            Stat::Min => s.min,
            Stat::Max | Stat::Every => s.max,
        };
        let Value::Number(want) = &self.value else {
            return Err(format!(
                "`{}`: compare a statistic with a number",
                self.text
            ));
        };
        Ok(Verdict {
            require: self.text.clone(),
            met: self.op.holds(v, *want),
            shown: format!(
                "{name} {} {v:.3} over {} runs",
                stat_name(stat),
                values.len()
            ),
        })
    }

    fn holds_for(&self, v: &serde_json::Value) -> bool {
        match (&self.value, v) {
            (Value::Text(t), serde_json::Value::String(s)) => match self.op {
                Op::Eq => s == t,
                _ => s != t,
            },
            (Value::Text(_), _) => self.op == Op::Ne,
            (Value::Number(want), v) => {
                super::stats::metric_number(v).is_some_and(|x| self.op.holds(x, *want))
            }
        }
    }
}

fn stat_name(s: Stat) -> &'static str {
    STATS.iter().find(|(_, x)| *x == s).map_or("", |(k, _)| k)
}

impl std::fmt::Display for Op {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.text())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requirements_parse_as_written() {
        let r = Requirement::parse("success >= 97%").unwrap();
        assert_eq!(r.subject, Subject::Success);
        assert_eq!(r.op, Op::Ge);
        assert_eq!(r.value, Value::Number(0.97));
        let r = Requirement::parse("laps==3").unwrap();
        assert_eq!(r.subject, Subject::PerRun("laps".into(), Stat::Every));
        assert_eq!(r.op, Op::Eq);
        let r = Requirement::parse("mission_time.p95 <= 600").unwrap();
        assert_eq!(r.subject, Subject::PerRun("mission_time".into(), Stat::P95));
        assert_eq!(r.op, Op::Le);
        let r = Requirement::parse("door != \"blocked\"").unwrap();
        assert_eq!(r.value, Value::Text("blocked".into()));
        for bad in [
            "success",
            "success >= 120%",
            "laps.avg == 3",
            "laps > many",
            ">= 3",
        ] {
            assert!(Requirement::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn comparisons_allow_what_a_decimal_cannot_say() {
        assert!(Op::Ge.holds(0.97, 0.97));
        assert!(Op::Eq.holds(0.1 + 0.2, 0.3));
        assert!(!Op::Gt.holds(3.0, 3.0));
        assert!(Op::Lt.holds(2.0, 3.0));
    }
}
