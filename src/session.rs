//! The control loop for any robot (`run_robot`: the simulator, a controller over its link, a
//! VDA 5050 vehicle's steps): it ticks the tree, steps the robot and reads its sensors, and keeps
//! what the run leaves behind (summary, trace, the pictures' data). `dry_run` is that loop on the
//! simulated robot in the ward.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crate::actions::RobotWorld;
use crate::bt::{Executor, Failure, Status, Tree};
use crate::diag::Diagnostic;
use crate::grip::OnHalt;
use crate::robot::Robot;
use crate::robot::truth::Shape;
use crate::script::ScriptEngine;
use crate::sim::{Scenario, SimRobot};
use crate::trace::{Event, Trace};
use crate::world::Ward;

/// How to run.
pub struct RunConfig {
    /// Seed of every random thing in the simulator.
    pub seed: u64,
    /// Control period (50 ms: 20 Hz).
    pub period: Duration,
    /// Mission time after which the run is stopped.
    pub max_time: Duration,
    /// Pace ticks to the wall clock.
    pub realtime: bool,
    /// Where status changes and measurements go.
    pub trace: Option<Trace>,
    /// Set (by a signal handler, to the signal's number) to halt the run: the tree is halted,
    /// the robot stopped. 0: no signal.
    pub interrupt: Option<Arc<AtomicUsize>>,
    /// Set to cancel the run (a request cancelled over the link): halted the same way.
    pub cancel: Option<Arc<AtomicBool>>,
    /// What the gripper already holds at the start (left held by the previous mission).
    pub held: Option<crate::grip::Held>,
    /// Metres the robot has driven since its estimate was last corrected against walls (left
    /// by the previous mission).
    pub since_fix_m: f64,
}

/// The seed a run draws its randomness from unless told otherwise (`--seed`).
pub const DEFAULT_SEED: u64 = 1;
/// The control loop's rate unless told otherwise (`--rate`), Hz.
pub const DEFAULT_RATE_HZ: f64 = 20.0;
/// The mission time after which a run fails unless told otherwise (`--max-time`), seconds.
pub const DEFAULT_MAX_TIME_S: f64 = 2.0 * 3600.0;

impl Default for RunConfig {
    /// The command line's defaults ([`DEFAULT_SEED`], [`DEFAULT_RATE_HZ`],
    /// [`DEFAULT_MAX_TIME_S`]), as fast as the machine goes, no trace, nothing to halt it.
    fn default() -> Self {
        RunConfig {
            seed: DEFAULT_SEED,
            period: Duration::from_secs_f64(1.0 / DEFAULT_RATE_HZ),
            max_time: Duration::from_secs_f64(DEFAULT_MAX_TIME_S),
            realtime: false,
            trace: None,
            interrupt: None,
            cancel: None,
            held: None,
            since_fix_m: 0.0,
        }
    }
}

/// What a technician reads at the end.
#[derive(Debug, Clone)]
pub struct Summary {
    /// The mission's name.
    pub mission: String,
    /// Success, failure, or Running when stopped by the time limit.
    pub status: Status,
    /// Mission time.
    pub sim_time_s: f64,
    /// Ticks made.
    pub ticks: u64,
    /// What failed and why: the failure that ended the run.
    pub failure: Option<Failure>,
    /// When it failed, how it came to: the first cause first, `failure` last (one entry when
    /// nothing was tried again). `bt::Executor::causes` says which failures count.
    pub causes: Vec<Failure>,
    /// Metres the robot really drove.
    pub distance_m: f64,
    /// Replans after meeting obstacles.
    pub replans: u32,
    /// Times the robot stopped for something in its way.
    pub obstacles_met: u32,
    /// How far the dead-reckoned pose was from the truth at the end.
    pub dr_error_m: f64,
    /// Times the robot touched something.
    pub collisions: u32,
    /// Where the robot really ended.
    pub true_pose: [f64; 3],
    /// Where it believed it ended.
    pub estimated_pose: [f64; 3],
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Every pick: the instrument, attempts, why it failed.
    pub picks: Vec<crate::grip::PickRecord>,
    /// Every instrument put down: where, in which bin.
    pub delivered: Vec<crate::grip::Delivery>,
    /// The simulator's truth: where every instrument that left the gripper really landed.
    pub true_drops: Vec<crate::robot::truth::Landing>,
    /// The magnet current when the run ended (after the safe stop), amperes.
    pub magnet_a: f64,
    /// Whether the robot knows the truth (a simulator): without it `true_pose`, `dr_error_m` and
    /// `magnet_a` are NaN, `collisions` 0, `true_drops` empty and `distance_m` dead-reckoned.
    pub truth_known: bool,
    /// What the gripper still holds at the end (the magnet on).
    pub held: Option<crate::grip::Held>,
    /// What the mission's `on_halt:` policy did with a held instrument, when the run halted
    /// holding one.
    pub on_halt: Option<String>,
    /// The values the mission reports (`report:`), at the end of the run, in its order.
    pub report: Vec<(String, serde_json::Value)>,
}

impl Summary {
    /// Success (or a root skipped by its guard).
    pub fn ok(&self) -> bool {
        matches!(self.status, Status::Success | Status::Skipped)
    }

    /// The summary as the `--json` document.
    pub fn json(&self) -> serde_json::Value {
        let mut json = serde_json::json!({
            "mission": self.mission,
            "status": if self.ok() { "success" } else { "failure" },
            "sim_time_s": self.sim_time_s,
            "ticks": self.ticks,
            "distance_m": self.distance_m,
            "replans": self.replans,
            "obstacles_met": self.obstacles_met,
            "dr_error_m": self.dr_error_m,
            "collisions": self.collisions,
            "true_pose": self.true_pose,
            "estimated_pose": self.estimated_pose,
        });
        let Some(doc) = json.as_object_mut() else {
            return json;
        };
        if !self.truth_known {
            // A real robot: nobody knows where it truly is.
            doc.insert("dr_error_m".into(), serde_json::Value::Null);
            doc.insert("true_pose".into(), serde_json::Value::Null);
            doc.insert("collisions".into(), serde_json::Value::Null);
        }
        if let Some(f) = &self.failure {
            doc.insert("failed_node".into(), f.path.clone().into());
            doc.insert("reason".into(), f.reason.clone().into());
            let cause = self.cause().unwrap_or(f);
            doc.insert(
                "root_cause".into(),
                serde_json::json!({"node": cause.path, "reason": cause.reason}),
            );
            let chain: Vec<serde_json::Value> = self
                .causes
                .iter()
                .map(|c| serde_json::json!({"node": c.path, "reason": c.reason}))
                .collect();
            doc.insert("causes".into(), chain.into());
        }
        if !self.report.is_empty() {
            let r: serde_json::Map<String, serde_json::Value> =
                self.report.iter().cloned().collect();
            doc.insert("report".into(), r.into());
        }
        if !self.picks.is_empty() || !self.delivered.is_empty() || self.held.is_some() {
            doc.insert("picks".into(), serde_json::json!(self.picks));
            doc.insert("delivered".into(), serde_json::json!(self.delivered));
            doc.insert("bins".into(), serde_json::json!(self.bins()));
            doc.insert("held".into(), serde_json::json!(self.held));
            if self.truth_known {
                doc.insert("true_drops".into(), serde_json::json!(self.true_drops));
                doc.insert("magnet_a".into(), serde_json::json!(self.magnet_a));
                doc.insert(
                    "wrong_deliveries".into(),
                    serde_json::json!(self.wrong_deliveries()),
                );
            }
        }
        if let Some(what) = &self.on_halt {
            doc.insert("on_halt".into(), what.clone().into());
        }
        json
    }

    /// Every delivery the simulator's truth contradicts (empty without a truth): another
    /// instrument than the one errand said it put down, another location or bin, an instrument
    /// that fell where errand put nothing down (the floor, a tray), or one errand counted as put
    /// down that never left the gripper. Each is a sentence naming the instrument.
    pub fn wrong_deliveries(&self) -> Vec<String> {
        if !self.truth_known {
            return Vec::new();
        }
        let place = |loc: &str, bin: &str| match (loc.is_empty(), bin.is_empty()) {
            (true, _) => "the floor".to_string(),
            (false, true) => loc.to_string(),
            (false, false) => format!("{loc}, {bin} bin"),
        };
        let mut said: Vec<Option<&crate::grip::Delivery>> =
            self.delivered.iter().map(Some).collect();
        let mut wrong = Vec::new();
        for (k, truth) in self.true_drops.iter().enumerate() {
            // What errand said it put down there, by name (two trays may each hold one of a
            // pattern), then one it put down there without a readable code (any instrument
            // that landed there), then by name anywhere else (a wrong place).
            let find = |ok: &dyn Fn(&crate::grip::Delivery) -> bool| {
                said.iter().position(|d| d.is_some_and(ok))
            };
            let here = |d: &crate::grip::Delivery| d.to == truth.location && d.bin == truth.bin;
            let same = find(&|d| d.id == truth.id && here(d))
                .or_else(|| find(&|d| d.id == crate::actions::target::UNKNOWN && here(d)))
                .or_else(|| find(&|d| d.id == truth.id));
            match same.and_then(|i| said.get_mut(i).and_then(Option::take)) {
                Some(d) if d.to == truth.location && d.bin == truth.bin => {}
                Some(d) => wrong.push(format!(
                    "{} was to go to {} but landed at {}",
                    truth.id,
                    place(&d.to, &d.bin),
                    place(&truth.location, &truth.bin)
                )),
                None => match said.get_mut(k).and_then(Option::take) {
                    Some(d) => wrong.push(format!(
                        "{} went to {} where errand put down {}",
                        truth.id,
                        place(&truth.location, &truth.bin),
                        d.id
                    )),
                    None => wrong.push(format!(
                        "{} fell on {}, where errand put nothing down",
                        truth.id,
                        place(&truth.location, &truth.bin)
                    )),
                },
            }
        }
        for d in said.into_iter().flatten() {
            wrong.push(format!(
                "{} was counted as put down at {} but never left the gripper",
                d.id,
                place(&d.to, &d.bin)
            ));
        }
        wrong
    }

    /// The first cause of a failed run: what went wrong before anything was tried again.
    pub fn cause(&self) -> Option<&Failure> {
        self.causes.first().or(self.failure.as_ref())
    }

    /// How a failed run came to fail, as one line: the first cause, then each failure after it
    /// (a node's name and its reason; repeats counted), ending with the one that ended the run.
    /// `None` when the failure that ended it is its own cause.
    pub fn because(&self) -> Option<String> {
        because(&self.causes)
    }

    /// How many instruments went into each bin (`location/bin`; `location` alone for a table).
    pub fn bins(&self) -> std::collections::BTreeMap<String, usize> {
        let mut m = std::collections::BTreeMap::new();
        for d in self.delivered.iter().filter(|d| !d.to.is_empty()) {
            let key = if d.bin.is_empty() {
                d.to.clone()
            } else {
                format!("{}/{}", d.to, d.bin)
            };
            *m.entry(key).or_insert(0) += 1;
        }
        m
    }
}

/// A chain of causes as one line (see [`Summary::because`]); `None` for fewer than two.
pub fn because(causes: &[Failure]) -> Option<String> {
    if causes.len() < 2 {
        return None;
    }
    // A node's last path element, without its position among siblings (`identify`), and
    // the reason's head: up to its first `;`, without what it lists in parentheses.
    let name = |path: &str| -> String {
        let last = path.rsplit('/').next().unwrap_or(path);
        last.split('[').next().unwrap_or(last).to_string()
    };
    let head = |reason: &str| -> String {
        let words = crate::diag::reason_head(reason);
        crate::diag::cut(&words.replace(" :", ":").replace(" ,", ","), 100)
    };
    // Each different failure once, in the order it first happened, with how often it did; the
    // one that ended the run last.
    let mut parts: Vec<(String, usize)> = Vec::new();
    for c in causes {
        let piece = format!("{}: {}", name(&c.path), head(&c.reason));
        match parts.iter_mut().find(|(p, _)| *p == piece) {
            Some((_, n)) => *n += 1,
            None => parts.push((piece, 1)),
        }
    }
    if parts.len() < 2 {
        return None;
    }
    let last = causes
        .last()
        .map(|c| format!("{}: {}", name(&c.path), head(&c.reason)));
    let mut shown: Vec<String> = parts
        .iter()
        .map(|(p, n)| {
            if *n > 1 {
                format!("{p} (×{n})")
            } else {
                p.clone()
            }
        })
        .collect();
    if let Some(last) = last
        && parts.last().is_some_and(|(p, _)| *p != last)
    {
        shown.push(format!("ended with {last}"));
    }
    Some(shown.join(" → "))
}

/// The summary as a technician reads it at the end of `errand run`: the outcome, the figures of
/// the drive, then every instrument put down and every pick that was hard or given up.
impl std::fmt::Display for Summary {
    fn fmt(&self, out: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let result = if self.ok() {
            "success".to_string()
        } else {
            let f = self.failure.as_ref();
            format!(
                "failure: {}{}",
                f.map_or("failed".into(), |f| format!("{}: {}", f.path, f.reason)),
                f.and_then(|f| f.loc.as_ref())
                    .map(|l| format!(" ({})", l.display()))
                    .unwrap_or_default()
            )
        };
        writeln!(out, "mission `{}`: {result}", self.mission)?;
        if let Some(chain) = self.because() {
            writeln!(out, "  failed because: {chain}")?;
        }
        writeln!(
            out,
            "  {:.1} s mission time ({:.0}× real time), {:.2} m driven, {} replans, {} obstacles met, {}{}",
            self.sim_time_s,
            self.sim_time_s / self.wall_s.max(1e-6),
            self.distance_m,
            self.replans,
            self.obstacles_met,
            if self.truth_known {
                format!("dead-reckoning error {:.3} m", self.dr_error_m)
            } else {
                "no ground truth (a real robot)".to_string()
            },
            if self.collisions > 0 {
                format!(", {} COLLISIONS", self.collisions)
            } else {
                String::new()
            }
        )?;
        if !self.report.is_empty() {
            let shown: Vec<String> = self
                .report
                .iter()
                .map(|(n, v)| match v {
                    serde_json::Value::String(t) => format!("{n} {}", crate::diag::printable(t)),
                    v => format!("{n} {v}"),
                })
                .collect();
            writeln!(out, "  report: {}", shown.join(", "))?;
        }
        if let Some(what) = &self.on_halt {
            writeln!(out, "  {what}")?;
        }
        for d in &self.delivered {
            let halted = if d.on_halt { " (on_halt)" } else { "" };
            if let Some(why) = &d.set_aside {
                let what = if d.id == crate::actions::target::UNKNOWN {
                    "an unidentified instrument"
                } else {
                    &d.id
                };
                writeln!(out, "  set aside {what} at {}: {why}{halted}", d.to)?;
            } else if d.to.is_empty() {
                writeln!(out, "  let {} go between locations{halted}", d.id)?;
            } else if d.bin.is_empty() {
                writeln!(out, "  set down {} at {}{halted}", d.id, d.to)?;
            } else {
                writeln!(
                    out,
                    "  delivered {} to {}, {} bin{halted}",
                    d.id, d.to, d.bin
                )?;
            }
        }
        if let Some(h) = &self.held {
            writeln!(
                out,
                "  HOLDING {} (picked at {}): the magnet is on at {:.2} A, the robot stopped at ({:.2}, {:.2})",
                h.instance, h.from, h.current_a, self.estimated_pose[0], self.estimated_pose[1]
            )?;
        }
        if self.truth_known {
            // The simulator's truth beside errand's account: anything that did not land where
            // errand believes it put it.
            for l in &self.true_drops {
                let believed = self.delivered.iter().any(|d| {
                    (d.id == l.id || d.id == crate::actions::target::UNKNOWN)
                        && d.to == l.location
                        && d.bin == l.bin
                });
                if !believed {
                    let at = match (l.location.as_str(), l.bin.as_str()) {
                        ("", _) => "on the floor between locations".to_string(),
                        (loc, "") => format!("at {loc}, not in a bin"),
                        (loc, bin) => format!("in the {bin} bin at {loc}"),
                    };
                    writeln!(out, "  truth: {} landed {at}", l.id)?;
                }
            }
        }
        for p in &self.picks {
            match (&p.reason, p.ok) {
                (_, true) if p.attempts > 1 => writeln!(
                    out,
                    "  picked {} at {} in {} attempts",
                    p.id, p.at, p.attempts
                )?,
                (Some(why), false) => writeln!(
                    out,
                    "  gave up picking {} at {} after {}: {why}",
                    p.id,
                    p.at,
                    crate::diag::count(p.attempts as usize, "attempt", "attempts")
                )?,
                _ => {}
            }
        }
        let picked = self.picks.iter().filter(|p| p.ok).count();
        if !self.picks.is_empty() {
            let attempts: u32 = self.picks.iter().map(|p| p.attempts).sum();
            writeln!(
                out,
                "  {} picked in {}",
                crate::diag::count(picked, "instrument", "instruments"),
                crate::diag::count(attempts as usize, "attempt", "attempts")
            )?;
        }
        let bins = self.bins();
        if !bins.is_empty() {
            let tally: Vec<String> = bins.iter().map(|(k, n)| format!("{k} {n}")).collect();
            writeln!(out, "  bins: {}", tally.join(", "))?;
        }
        Ok(())
    }
}

/// Progress while running, for the terminal.
pub struct Progress {
    /// Mission time.
    pub t: f64,
    /// Lines logged or printed since the last call.
    pub notes: Vec<(Duration, String)>,
    /// Estimated pose.
    pub pose: [f64; 3],
    /// The deepest running node.
    pub node: String,
    /// Distance left to the current navigation goal.
    pub distance_left: Option<f64>,
    /// Metres driven since the estimate was last corrected against walls.
    pub since_fix_m: f64,
    /// What the gripper holds now.
    pub held: Option<crate::grip::Held>,
}

/// The simulated robot for a run in `ward` under `scenario`: its start, the trays at the
/// sources, the stations with their bins, the scenario's grip faults.
pub fn sim_robot(
    ward: &Ward,
    scenario: Scenario,
    seed: u64,
) -> Result<(SimRobot, [f64; 3]), Vec<Diagnostic>> {
    let start = ward.start_pose(&scenario.start).map_err(|d| vec![d])?;
    let trays = crate::sim::trays_for(ward, &scenario, seed)?;
    let faults = scenario.faults.grip.clone();
    let mut sim = SimRobot::new(ward.map.clone(), start, scenario, seed);
    if let Some(cam) = &sim.geometry().camera
        && let Some(d) = ward.tray_camera_problem(cam.width, cam.height, cam.mm_per_px)
    {
        return Err(vec![d]);
    }
    sim = sim.with_tray_lens(ward.tray_lens.clone());
    if let Some(lib) = &ward.library {
        sim = sim.with_trays(lib.clone(), trays);
    }
    let stations = ward
        .locations
        .iter()
        .map(|l| crate::sim::Station {
            name: l.name.clone(),
            pose: l.pose,
            bins: l.bins.clone(),
        })
        .collect();
    Ok((sim.with_stations(stations).with_grip_faults(faults), start))
}

/// Why a robot over its link cannot run missions in a ward.
#[derive(Debug)]
pub enum RobotError {
    /// It could not be reached, or refused to talk.
    Connect(crate::robot::remote::ConnectError),
    /// Its tray camera is not the one the ward's calibration is of (pointing into
    /// `locations.yaml`).
    Camera(Diagnostic),
}

impl std::fmt::Display for RobotError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RobotError::Connect(e) => e.fmt(f),
            RobotError::Camera(d) => f.write_str(&d.message),
        }
    }
}

/// The robot over `link` for runs in `ward`: connected, its tray camera checked against the
/// ward's calibration and given the lens (the simulator's is checked the same way by
/// [`sim_robot`]). `serve`, `vehicle` and `run` build their robots here.
pub fn remote_robot(
    ward: &Ward,
    link: &crate::robot::remote::Link,
    cfg: crate::robot::remote::RemoteConfig,
) -> Result<crate::robot::remote::Remote, RobotError> {
    let remote = crate::robot::remote::Remote::connect(link, cfg).map_err(RobotError::Connect)?;
    if let Some(cam) = &remote.geometry().camera
        && let Some(d) = ward.tray_camera_problem(cam.width, cam.height, cam.mm_per_px)
    {
        return Err(RobotError::Camera(d));
    }
    Ok(remote.with_tray_lens(ward.tray_lens.clone()))
}

/// Runs `tree` against the simulated robot in `ward`.
pub fn dry_run(
    tree: &Tree,
    ward: Arc<Ward>,
    scenario: Scenario,
    cfg: RunConfig,
    progress: impl FnMut(&Progress),
) -> Result<(Summary, RunLog, Option<Trace>), Vec<Diagnostic>> {
    let (sim, start) = sim_robot(&ward, scenario, cfg.seed)?;
    let end = run_robot(tree, ward, sim, start, cfg, progress)?;
    Ok((end.summary, end.log, end.trace))
}

/// What [`run_robot`] hands back: the run's account, and the robot with where it believes it
/// stands, for the next mission.
pub struct RunEnd<R> {
    /// What a technician reads.
    pub summary: Summary,
    /// What the run leaves for pictures.
    pub log: RunLog,
    /// The trace, if one was recorded.
    pub trace: Option<Trace>,
    /// The robot.
    pub robot: R,
    /// Its dead-reckoned pose at the end.
    pub pose: [f64; 3],
    /// What it still holds (the magnet on), for the next mission.
    pub held: Option<crate::grip::Held>,
    /// Metres driven since the estimate was last corrected against walls, for the next mission.
    pub since_fix_m: f64,
}

/// What the control loop keeps between ticks: what it has already traced and shown, and what
/// may stop the run.
struct Watch {
    period: Duration,
    realtime: bool,
    robotic: bool,
    wall: Instant,
    plans_seen: usize,
    hits_seen: usize,
    ticks: u64,
    obstacles_seen: Vec<String>,
    shapes: Vec<crate::robot::truth::Shape>,
    board: serde_json::Map<String, serde_json::Value>,
    interrupt: Option<Arc<AtomicUsize>>,
    cancel: Option<Arc<AtomicBool>>,
}

/// What the live view stores in [`RunConfig::interrupt`] when a person quits it: no signal's
/// number, so the summary says who stopped the run.
pub const QUIT: usize = 1 << 16;

/// Why a run halts on signal `n`, as the summary says it.
pub fn signal_reason(n: usize) -> String {
    let what = match n {
        2 => "interrupted (Ctrl-C, SIGINT)".to_string(),
        15 => "stopped by SIGTERM".to_string(),
        1 => "stopped by SIGHUP (the terminal closed)".to_string(),
        QUIT => "quit from the live view".to_string(),
        n => format!("stopped by signal {n}"),
    };
    format!("{what}: the tree was halted and the robot stopped")
}

impl Watch {
    /// After each tick: the physics and the sensors, the gripper's pending release, what may
    /// stop the run, the trace, progress, pacing.
    fn between<R: Robot>(
        &mut self,
        ex: &mut Executor<'_, RobotWorld<R>>,
        progress: &mut impl FnMut(&Progress),
    ) {
        self.ticks += 1;
        if let Some(n) = self
            .interrupt
            .as_ref()
            .map(|f| f.load(Ordering::Relaxed))
            .filter(|&n| n != 0)
        {
            ex.stop(signal_reason(n));
        }
        if self
            .cancel
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
        {
            ex.stop("cancelled by request: the tree was halted and the robot stopped");
        }
        let now = ex.now();
        let period = self.period;
        let world = ex.world_mut();
        world.robot.advance(period);
        world.nav.sense(&world.robot, now.as_secs_f64());
        let RobotWorld { grip, robot, .. } = world;
        grip.service(robot, now.as_secs_f64());
        if let Some(why) = world.robot.lost() {
            ex.stop(format!("lost the robot: {why}"));
        }
        let world = ex.world_mut();
        let t = now.as_secs_f64();
        let mut new_shapes = Vec::new();
        for (name, shape) in world.robot.scenario_obstacles(t) {
            if !self.obstacles_seen.contains(&name) {
                self.obstacles_seen.push(name.clone());
                self.shapes.push(shape);
                new_shapes.push((name, shape));
            }
        }
        let new_plans: Vec<Vec<(f64, f64)>> = world
            .nav
            .log
            .plans
            .get(self.plans_seen..)
            .unwrap_or_default()
            .to_vec();
        let new_hits: Vec<(f64, f64)> = world
            .nav
            .log
            .hits
            .get(self.hits_seen..)
            .unwrap_or_default()
            .to_vec();
        self.plans_seen = world.nav.log.plans.len();
        self.hits_seen = world.nav.log.hits.len();
        let truth = world.robot.truth();
        let est = world.nav.odometry.pose();
        let ticks = self.ticks;
        let sonar = if ticks.is_multiple_of(5) {
            world.robot.ultrasonic()
        } else {
            Vec::new()
        };
        if self.robotic
            && let Some(trace) = ex.trace_mut()
        {
            for p in new_plans {
                trace.record(Event::data(now, "plan", serde_json::json!(p)));
            }
            for (name, shape) in new_shapes {
                let outline = match shape {
                    crate::robot::truth::Shape::Circle { x, y, r } => {
                        serde_json::json!({"name": name, "circle": [x, y, r]})
                    }
                    crate::robot::truth::Shape::Rect { x0, y0, x1, y1 } => {
                        serde_json::json!({"name": name, "rect": [x0, y0, x1, y1]})
                    }
                };
                trace.record(Event::data(now, "obstacle", outline));
            }
            for h in new_hits {
                trace.record(Event::data(now, "hit", serde_json::json!([h.0, h.1])));
            }
            if ticks.is_multiple_of(5) {
                let r = |v: f64| (v * 1000.0).round() / 1000.0;
                let mut pose = serde_json::Map::new();
                pose.insert(
                    "estimate".into(),
                    serde_json::json!([r(est[0]), r(est[1]), r(est[2])]),
                );
                if let Some(truth) = truth {
                    pose.insert(
                        "true".into(),
                        serde_json::json!([r(truth[0]), r(truth[1]), r(truth[2])]),
                    );
                }
                let sonar: Vec<Option<f64>> = sonar.iter().map(|s| s.map(r)).collect();
                pose.insert("sonar".into(), serde_json::json!(sonar));
                let pose = serde_json::Value::Object(pose);
                trace.record(Event::data(now, "pose", pose));
            }
        }
        if self.robotic && ticks.is_multiple_of(5) && ex.trace_mut().is_some() {
            let board = blackboard_doc(ex);
            if board != self.board {
                if let Some(trace) = ex.trace_mut() {
                    trace.record(Event::data(now, "blackboard", board.clone().into()));
                }
                self.board = board;
            }
        }
        let notes = ex.take_notes();
        let distance_left = ex.world().nav.log.distance_left;
        let node = ex.running_path().unwrap_or("").to_string();
        let since_fix_m = ex.world().nav.odometry.since_fix_m;
        let held = ex.world().grip.held.clone();
        progress(&Progress {
            t,
            notes,
            pose: est,
            node,
            distance_left,
            since_fix_m,
            held,
        });
        if self.realtime {
            let due = self.wall + ex.now();
            if let Some(w) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(w);
            }
        }
    }
}

/// The trace's first event: the mission and its tree, node by node in depth-first order with
/// its depth and the name a technician gave it, so a trace alone can show the tree (a replay).
fn start_event(tree: &Tree, robot: &crate::robot::Geometry) -> serde_json::Value {
    let mut depth = vec![0usize; tree.len()];
    let nodes: Vec<serde_json::Value> = (0..tree.len())
        .map(|i| {
            let node = tree.node(i as crate::bt::NodeId);
            let d = depth.get(i).copied().unwrap_or(0);
            for &c in &node.children {
                if let Some(slot) = depth.get_mut(c as usize) {
                    *slot = d + 1;
                }
            }
            let mut n = serde_json::json!({
                "path": node.path,
                "type": node.type_name,
                "depth": d,
            });
            if let (Some(name), Some(o)) = (&node.name, n.as_object_mut()) {
                o.insert("name".into(), name.clone().into());
            }
            n
        })
        .collect();
    let sonars: Vec<f64> = robot.sonars.iter().map(|s| s.angle).collect();
    serde_json::json!({
        "mission": tree.name,
        "nodes": nodes,
        "robot": {"radius_m": robot.radius_m, "sonars": sonars},
    })
}

/// The root scope's variables as text, for the trace's `blackboard` events.
fn blackboard_doc<W>(ex: &Executor<'_, W>) -> serde_json::Map<String, serde_json::Value> {
    ex.blackboard()
        .root_values()
        .into_iter()
        .map(|(name, v)| {
            let text = if v.is_string() {
                v.into_string().unwrap_or_default()
            } else {
                v.to_string()
            };
            (name, serde_json::Value::String(text))
        })
        .collect()
}

/// How long `on_halt: { carry_to: … }` may take to carry a held instrument to its safe place.
const CARRY_LIMIT: Duration = Duration::from_secs(600);

/// Runs `tree` on `robot` (the simulator, or a real robot over its link) standing at `start`.
pub fn run_robot<R: Robot + 'static>(
    tree: &Tree,
    ward: Arc<Ward>,
    robot: R,
    start: [f64; 3],
    mut cfg: RunConfig,
    mut progress: impl FnMut(&Progress),
) -> Result<RunEnd<R>, Vec<Diagnostic>> {
    // Real hardware keeps real time: the run paces its ticks to it.
    let realtime = cfg.realtime || robot.realtime();
    let mut world = RobotWorld::new(robot, ward, start);
    let policy = tree.extensions.get::<OnHalt>().cloned().unwrap_or_default();
    world.on_halt = policy.clone();
    world.grip.held = cfg.held.take();
    world.nav.odometry.since_fix_m = cfg.since_fix_m;
    if let Some(h) = &world.grip.held {
        world.grip.current_a = h.current_a;
    }
    let registry = crate::actions::for_robot::<R>();
    let engine = ScriptEngine::default();
    // A signal or a cancel stops a running script at once, not when it ends.
    let (interrupt, cancel) = (cfg.interrupt.clone(), cfg.cancel.clone());
    engine.halt_when(move || {
        interrupt
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed) != 0)
            || cancel.as_ref().is_some_and(|f| f.load(Ordering::Relaxed))
    });
    let mut ex = Executor::new(tree, &registry, &engine, world).map_err(no_implementation)?;
    ex = ex.with_period(cfg.period);
    if let Some(mut t) = cfg.trace.take() {
        let mut start = start_event(tree, ex.world().robot.geometry());
        // A simulator's seed makes the run again; a real robot's run has none.
        if ex.world().robot.truth().is_some()
            && let Some(o) = start.as_object_mut()
        {
            o.insert("seed".into(), cfg.seed.into());
        }
        t.record(Event::data(Duration::ZERO, "start", start));
        ex = ex.with_trace(t);
    }
    let mut watch = Watch {
        period: cfg.period,
        realtime,
        robotic: !tree.actions_used().is_empty(),
        wall: Instant::now(),
        plans_seen: 0,
        hits_seen: 0,
        ticks: 0,
        obstacles_seen: Vec::new(),
        shapes: Vec::new(),
        board: serde_json::Map::new(),
        interrupt: cfg.interrupt.clone(),
        cancel: cfg.cancel.clone(),
    };
    let period = cfg.period;
    let outcome = ex.run_with(cfg.max_time, |ex| watch.between(ex, &mut progress));
    ex.world_mut().robot.stop();
    let reported = report_values(tree, ex.blackboard());
    let mut clock = ex.now();
    debug_assert_eq!(clock, outcome.time);
    let mut trace = ex.take_trace();
    let mut world = ex.into_world();
    let finished = matches!(outcome.status, Status::Success | Status::Skipped);
    let mut on_halt = None;
    if let Some(h) = world.grip.held.clone().filter(|_| !finished) {
        match &policy {
            OnHalt::Hold => {}
            OnHalt::Release => on_halt = Some(release_on_halt(&mut world, h, clock)),
            OnHalt::CarryTo(to) => {
                if let Some(carry) = tree.recovery.as_deref() {
                    // A fresh signal stops the carrying too (and the instrument stays held); a
                    // cancelled request still has its instrument carried away.
                    if let Some(f) = &watch.interrupt {
                        f.store(0, Ordering::Relaxed);
                    }
                    watch.cancel = None;
                    let mut carrier = Executor::new(carry, &registry, &engine, world)
                        .map_err(no_implementation)?
                        .with_period(period)
                        .with_clock(clock);
                    if let Some(t) = trace.take() {
                        carrier = carrier.with_trace(t);
                    }
                    let carried =
                        carrier.run_with(CARRY_LIMIT, |ex| watch.between(ex, &mut progress));
                    carrier.world_mut().robot.stop();
                    clock = carrier.now();
                    trace = carrier.take_trace();
                    world = carrier.into_world();
                    if carried.status == Status::Success {
                        on_halt = Some(format!(
                            "on_halt: carried {} to {to} and put it down",
                            h.instance
                        ));
                        if let Some(d) = world.grip.deliveries.last_mut() {
                            d.on_halt = true;
                        }
                    } else {
                        on_halt = Some(format!(
                            "on_halt: could not carry {} to {to} ({}); holding it",
                            h.instance,
                            carried
                                .failure
                                .as_ref()
                                .map_or("stopped", |f| f.reason.as_str())
                        ));
                    }
                }
            }
        }
    }
    // Mission time: the tree's, and carrying a held instrument away; not the safe stop.
    let mission_time = clock;
    end_safe(&mut world, clock, period, finished, &mut on_halt);
    let est = world.nav.odometry.pose();
    let mut summary = summary_of(tree, outcome, &mut world, mission_time, watch.wall, on_halt);
    summary.report = reported;
    if let Some(t) = &mut trace {
        // The last event says how the run ended, so a trace alone tells it (`trace summary`,
        // replays), a run stopped by a signal or the time limit included.
        t.record(Event::data(mission_time, "end", end_event(&summary)));
    }
    let log = run_log(&world, watch.shapes);
    Ok(RunEnd {
        summary,
        log,
        trace,
        since_fix_m: world.nav.odometry.since_fix_m,
        held: world.grip.held,
        robot: world.robot,
        pose: est,
    })
}

/// The values the mission reports (`report:`), from the root scope at the end of the run.
pub fn report_values(
    tree: &Tree,
    board: &crate::bt::Blackboard,
) -> Vec<(String, serde_json::Value)> {
    tree.report
        .iter()
        .filter_map(|name| {
            // Never written (an output of an action that did not run): not reported.
            let v = board.get(0, name).filter(|v| !v.is_unit())?;
            let j = if let Ok(b) = v.as_bool() {
                serde_json::Value::Bool(b)
            } else if let Ok(i) = v.as_int() {
                i.into()
            } else if let Ok(f) = v.as_float() {
                serde_json::Number::from_f64(f).map_or(serde_json::Value::Null, Into::into)
            } else if v.is_string() {
                v.clone().into_string().unwrap_or_default().into()
            } else {
                v.to_string().into()
            };
            Some((name.clone(), j))
        })
        .collect()
}

/// Why a run cannot start: actions declared (so the mission checks) but not implemented.
fn no_implementation(missing: Vec<String>) -> Vec<Diagnostic> {
    vec![
        Diagnostic::new(
            "run::no_implementation",
            format!(
                "this build of errand cannot run {}",
                missing
                    .iter()
                    .map(|m| format!("`{m}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
        .with_help("these actions are declared (so the mission checks) but not implemented yet"),
    ]
}

/// `on_halt: release`: lets `h` go where the robot stands, with the waveform; what it did.
fn release_on_halt<R: Robot>(
    world: &mut RobotWorld<R>,
    h: crate::grip::Held,
    clock: Duration,
) -> String {
    let here = world
        .nav
        .location_here()
        .map(|l| l.name.clone())
        .unwrap_or_default();
    let said = format!(
        "on_halt: release: let {} go {}",
        h.instance,
        if here.is_empty() {
            "between locations".to_string()
        } else {
            format!("at {here}")
        }
    );
    world.grip.deliveries.push(crate::grip::Delivery {
        id: h.id,
        to: here,
        bin: String::new(),
        on_halt: true,
        set_aside: None,
    });
    world.grip.begin_release(clock.as_secs_f64());
    said
}

/// The robot ends safe: wheels stopped; a release under way (or a magnet that may be on with
/// nothing held) runs the demagnetizing waveform down to 0; a held instrument stays held.
fn end_safe<R: Robot>(
    world: &mut RobotWorld<R>,
    clock: Duration,
    period: Duration,
    finished: bool,
    on_halt: &mut Option<String>,
) {
    if let Some(h) = &world.grip.held {
        let i = h.current_a;
        world.robot.set_magnet(i);
        world.grip.current_a = i;
        if on_halt.is_none() && !finished {
            *on_halt = Some(format!(
                "on_halt: hold: {} held with the magnet on, the robot stopped",
                h.instance
            ));
        }
    } else if world.grip.magnet_may_be_on() {
        let t0 = clock.as_secs_f64();
        world.grip.begin_release(t0);
        let mut t = t0;
        let RobotWorld { grip, robot, .. } = world;
        while robot.lost().is_none() && grip.service(robot, t) && t < t0 + 10.0 {
            robot.advance(period);
            t += period.as_secs_f64();
        }
        robot.set_magnet(0.0);
        settle(robot, period);
    }
}

/// The run's summary: the robot's account, and the simulator's truth beside it when known.
fn summary_of<R: Robot>(
    tree: &Tree,
    outcome: crate::bt::Outcome,
    world: &mut RobotWorld<R>,
    mission_time: Duration,
    wall: Instant,
    on_halt: Option<String>,
) -> Summary {
    let est = world.nav.odometry.pose();
    let truth = world.robot.truth();
    let known = world.robot.truth_summary();
    let estimate = world.nav.log.estimate.iter().map(|&(_, x, y)| (x, y));
    let dead_reckoned: f64 = estimate
        .clone()
        .zip(estimate.skip(1))
        .map(|(a, b)| (b.0 - a.0).hypot(b.1 - a.1))
        .sum();
    Summary {
        mission: tree.name.clone(),
        status: outcome.status,
        sim_time_s: mission_time.as_secs_f64(),
        ticks: outcome.ticks,
        failure: outcome.failure,
        causes: outcome.causes,
        distance_m: known.as_ref().map_or(dead_reckoned, |k| k.distance_m),
        replans: world.nav.log.replans,
        obstacles_met: world.nav.log.obstacles_met,
        dr_error_m: truth.map_or(f64::NAN, |t| (t[0] - est[0]).hypot(t[1] - est[1])),
        collisions: known.as_ref().map_or(0, |k| k.collisions),
        true_pose: truth.unwrap_or([f64::NAN; 3]),
        estimated_pose: est,
        wall_s: wall.elapsed().as_secs_f64(),
        picks: world.grip.picks.clone(),
        delivered: world.grip.deliveries.clone(),
        true_drops: known.as_ref().map_or_else(Vec::new, |k| k.drops.clone()),
        magnet_a: known.as_ref().map_or(f64::NAN, |k| k.magnet_a),
        truth_known: known.is_some() && truth.is_some(),
        held: world.grip.held.clone(),
        on_halt,
        report: Vec::new(),
    }
}

/// The trace's last event: how the run ended.
fn end_event(summary: &Summary) -> serde_json::Value {
    let mut end = serde_json::json!({
        "status": if summary.ok() { "success" } else { "failure" },
    });
    if let (Some(f), Some(o)) = (&summary.failure, end.as_object_mut()) {
        o.insert("failed_node".into(), f.path.clone().into());
        o.insert("reason".into(), f.reason.clone().into());
        if let Some(chain) = summary.because() {
            o.insert("because".into(), chain.into());
        }
    }
    end
}

/// What the run leaves for pictures.
fn run_log<R: Robot>(world: &RobotWorld<R>, shapes: Vec<Shape>) -> RunLog {
    RunLog {
        plans: world.nav.log.plans.clone(),
        truth: world
            .robot
            .true_trail()
            .iter()
            .map(|&(_, x, y)| (x, y))
            .collect(),
        estimate: world
            .nav
            .log
            .estimate
            .iter()
            .map(|&(_, x, y)| (x, y))
            .collect(),
        hits: world.nav.log.hits.clone(),
        obstacles: shapes,
    }
}

/// Lets go of what the gripper holds, where the robot stands, with the demagnetizing waveform
/// from `i0` amperes (a technician's `RELEASE`, a hand under it): the load cell's reading after
/// it, grams.
pub fn release_here<R: Robot>(robot: &mut R, i0: f64, period: Duration) -> f64 {
    robot.stop();
    let release = crate::grip::Release::new(i0.max(0.5), 0.0, &crate::grip::GripConfig::default());
    let mut t = 0.0;
    while robot.lost().is_none() && !release.step(robot, t) {
        robot.advance(period);
        t += period.as_secs_f64();
    }
    robot.set_magnet(0.0);
    settle(robot, period);
    robot.load_cell()
}

/// With the magnet at 0, lets 0.3 s pass so that what was let go lands (the simulator drops it
/// once the current has stayed at zero) before anyone reads the load cell or the truth.
fn settle<R: Robot>(robot: &mut R, period: Duration) {
    let mut t = 0.0;
    while robot.lost().is_none() && t < 0.3 {
        robot.advance(period);
        t += period.as_secs_f64();
    }
}

/// What a run leaves for pictures.
#[derive(Debug, Clone, Default)]
pub struct RunLog {
    /// Planned paths.
    pub plans: Vec<Vec<(f64, f64)>>,
    /// The true trajectory.
    pub truth: Vec<(f64, f64)>,
    /// The dead-reckoned trajectory.
    pub estimate: Vec<(f64, f64)>,
    /// Where sonars saw what stopped the robot.
    pub hits: Vec<(f64, f64)>,
    /// Obstacles of the scenario that appeared.
    pub obstacles: Vec<Shape>,
}

impl RunLog {
    /// The run as a trace recorded it (`plan`, `pose`, `hit` and `obstacle` events), to draw it
    /// again later (`errand render`).
    pub fn from_trace(events: &[Event]) -> RunLog {
        let pt = |v: &serde_json::Value| -> Option<(f64, f64)> {
            Some((v.get(0)?.as_f64()?, v.get(1)?.as_f64()?))
        };
        let nums = |v: &serde_json::Value| -> Option<Vec<f64>> {
            v.as_array()?.iter().map(|x| x.as_f64()).collect()
        };
        let mut log = RunLog::default();
        for e in events {
            let Some(d) = &e.data else { continue };
            match e.event.as_str() {
                "plan" => {
                    if let Some(a) = d.as_array() {
                        log.plans.push(a.iter().filter_map(pt).collect());
                    }
                }
                "pose" => {
                    if let Some(p) = d.get("true").and_then(pt) {
                        log.truth.push(p);
                    }
                    if let Some(p) = d.get("estimate").and_then(pt) {
                        log.estimate.push(p);
                    }
                }
                "hit" => log.hits.extend(pt(d)),
                "obstacle" => {
                    let circle = d.get("circle").and_then(nums);
                    let rect = d.get("rect").and_then(nums);
                    if let Some(&[x, y, r]) = circle.as_deref() {
                        log.obstacles.push(Shape::Circle { x, y, r });
                    } else if let Some(&[x0, y0, x1, y1]) = rect.as_deref() {
                        log.obstacles.push(Shape::Rect { x0, y0, x1, y1 });
                    }
                }
                _ => {}
            }
        }
        log
    }
}
