//! Flags several commands share, declared once: the simulated world (`--seed`, `--scenario`)
//! and the control loop's pace (`--rate`, `--max-time`). Their defaults are the library's
//! (`errand::session`), so `RunConfig::default()` and the command line cannot disagree.

use std::path::PathBuf;

use errand::session::{DEFAULT_MAX_TIME_S, DEFAULT_RATE_HZ, DEFAULT_SEED};

/// The simulated world: `run`, `sim`, `serve`, `robot-sim`, `vehicle` and `fleet-sim`.
#[derive(clap::Args, Clone, Debug)]
pub struct SimWorld {
    /// Seed of the simulator's randomness (`sim`: the first run's; run i has SEED + i).
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// What the simulated world does: obstacles, noise, trays, the start (docs/files.md).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
}

/// The control loop's pace: `run`, `sim` and `serve`.
#[derive(clap::Args, Clone, Debug)]
pub struct Pace {
    /// Control rate in Hz.
    #[arg(long, default_value_t = DEFAULT_RATE_HZ, value_name = "HZ")]
    pub rate: f64,
    /// Stop (and fail) a mission that has not finished after this much mission time.
    #[arg(long, default_value_t = Seconds(DEFAULT_MAX_TIME_S), value_name = "DURATION",
          value_parser = parse_seconds)]
    pub max_time: Seconds,
}

/// A duration flag's value in seconds, shown the way a technician writes it (`2h`, `10min`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seconds(pub f64);

impl std::fmt::Display for Seconds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self.0;
        if s >= 3600.0 && s % 3600.0 == 0.0 {
            write!(f, "{}h", s / 3600.0)
        } else if s >= 60.0 && s % 60.0 == 0.0 {
            write!(f, "{}min", s / 60.0)
        } else {
            write!(f, "{s}s")
        }
    }
}

fn parse_seconds(s: &str) -> Result<Seconds, String> {
    super::parse_duration_arg(s).map(Seconds)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_duration_shown_reads_back_as_itself() {
        for s in [7200.0, 3600.0, 600.0, 90.0, 2.5, 0.25] {
            let shown = Seconds(s).to_string();
            assert_eq!(parse_seconds(&shown), Ok(Seconds(s)), "{shown}");
        }
        assert_eq!(Seconds(DEFAULT_MAX_TIME_S).to_string(), "2h");
    }
}
