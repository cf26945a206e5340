//! One vehicle: master control's messages in, the robot driven and its actions run as missions
//! through `session`, the `state`, `visualization` and `factsheet` messages out.
//!
//! Every step of an order is a small mission run on the same robot: driving an edge is
//! `navigate` to the node's pose; `pick` is `identify` + `pick` (digging as `fetch` does when
//! told where to set instruments aside); `drop` is `deliver`; `detectObject` is `identify`;
//! `errandMission` runs a mission file with parameters. Between ticks of a step (the session's
//! progress callback) the vehicle reads what master control sent, paces the simulator, and
//! publishes. A pause, a cancel or a lost broker halts a drive at once (the session stops the
//! wheels); a pick or a drop under way runs to its end, as an instrument on the magnet must.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use serde_json::{Map, Value, json};

use super::msg::{self, Action, Identity, InstantActions, Order};
use super::order::{Book, Next, Status, Stop, VdaError, map_id};
use crate::bt::Tree;
use crate::robot::Robot;
use crate::session::{Progress, RunConfig, RunEnd};
use crate::world::Ward;

/// What reaches the vehicle from its broker.
#[derive(Debug, Clone)]
pub enum Inbox {
    /// An `order` message's bytes.
    Order(Vec<u8>),
    /// An `instantActions` message's bytes.
    Instant(Vec<u8>),
    /// Connected (again) to the broker.
    Up,
    /// The broker is gone, with why.
    Down(String),
}

/// Where the vehicle's messages go: the MQTT client, or a test's sink. `body` has no header;
/// the bus adds it with the topic's next `headerId`.
pub trait Bus {
    /// Publishes `body` on the vehicle's topic `leaf` (`state`, `visualization`, `factsheet`).
    fn publish(&self, leaf: &str, body: Map<String, Value>, retain: bool);
}

/// How a vehicle runs.
pub struct VehicleConfig {
    /// Who it is on the broker.
    pub me: Identity,
    /// The ward it drives in.
    pub ward: Arc<Ward>,
    /// Control period.
    pub period: Duration,
    /// × real time for a simulated robot (a real one keeps real time whatever this says).
    pub speed: f64,
    /// A step (driving an edge, an action) that takes longer, in mission time, fails.
    pub step_limit: Duration,
    /// `visualization` messages a second.
    pub visualization_hz: f64,
    /// Set to a signal's number to end the vehicle: a step under way is halted, the robot
    /// stopped.
    pub quit: Arc<AtomicUsize>,
    /// Where `errandMission`'s relative mission paths are found (the ward's directory).
    pub missions_dir: std::path::PathBuf,
    /// The wheels' acceleration limit, m/s², for the factsheet (the robot link's `HELLO` does
    /// not carry it).
    pub accel_mps2: f64,
}

/// An action's parameter for the factsheet: key, value type, optional, what it is.
pub type Param = (&'static str, &'static str, bool, &'static str);

/// The node actions errand has, with their parameters, for the factsheet and the checks.
pub const NODE_ACTIONS: [(&str, &str, &[Param]); 4] = [
    (
        "pick",
        "identify the instrument in the tray at this location and pick it with the electromagnetic gripper (the same instrument twice, then look again); with `aside`, dig it out as `fetch` does",
        &[
            (
                "loadId",
                "STRING",
                true,
                "the instrument's library id (or give `item`)",
            ),
            ("item", "STRING", true, "the instrument's library id"),
            (
                "aside",
                "STRING",
                true,
                "a location where instruments lying on it are set aside",
            ),
        ],
    ),
    (
        "drop",
        "deliver the instrument in the gripper into this location's bin for its kind",
        &[],
    ),
    (
        "detectObject",
        "identify what lies in the tray here: the instrument on top that could be picked",
        &[(
            "objectType",
            "STRING",
            true,
            "only instruments of this kind (scissors, forceps, ...)",
        )],
    ),
    (
        "errandMission",
        "run an errand mission file; every other parameter is one of its --param values",
        &[(
            "mission",
            "STRING",
            false,
            "the mission file, relative to the ward's directory",
        )],
    ),
];

/// The instant actions errand takes.
pub const INSTANT_ACTIONS: [(&str, &str); 6] = [
    (
        "startPause",
        "stop driving; an action under way runs to its end",
    ),
    ("stopPause", "drive on"),
    ("cancelOrder", "stop, fail the actions left, end the order"),
    ("stateRequest", "publish the state now"),
    ("factsheetRequest", "publish the factsheet now"),
    (
        "initPosition",
        "set the dead-reckoned pose (x, y, theta, mapId, lastNodeId) while standing",
    ),
];

/// Why a step under way was halted.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Halt {
    Pause,
    Cancel,
    Offline,
    Quit,
}

/// The vehicle's account: the order book and what the state reports.
struct Vehicle<'a> {
    cfg: &'a VehicleConfig,
    geometry: crate::robot::Geometry,
    bus: &'a dyn Bus,
    inbox: &'a Receiver<Inbox>,
    book: Book,
    pose: [f64; 3],
    held: Option<crate::grip::Held>,
    since_fix_m: f64,
    paused: bool,
    online: bool,
    driving: bool,
    velocity: [f64; 3],
    /// The step under way: its halt flag and why it was set.
    halt: Option<Arc<AtomicBool>>,
    halted: Option<Halt>,
    /// A cancelOrder waiting for the step under way to end.
    cancelling: Vec<String>,
    /// The last state published (without header and position) and when.
    said: String,
    said_at: Instant,
    shown_at: Instant,
    /// Pacing of the step under way: its wall-clock start; the mission time last seen.
    wall0: Instant,
    /// The step's recent poses, by mission time: velocity and `driving`.
    trail: std::collections::VecDeque<(f64, [f64; 3])>,
    /// The robot's link is gone for good.
    robot_lost: bool,
    ended: bool,
}

/// How often the state is published when nothing changes (§6.10: at least every 30 s).
const STATE_EVERY: Duration = Duration::from_secs(30);

/// Runs the vehicle on `robot` standing at `start` until `cfg.quit` is set or the inbox
/// closes; the robot is stopped at the end.
pub fn run<R: Robot + 'static>(
    cfg: &VehicleConfig,
    robot: R,
    start: [f64; 3],
    inbox: &Receiver<Inbox>,
    bus: &dyn Bus,
) -> Option<R> {
    let mut v = Vehicle {
        cfg,
        geometry: robot.geometry().clone(),
        bus,
        inbox,
        book: Book::default(),
        pose: start,
        held: None,
        since_fix_m: 0.0,
        paused: false,
        online: false,
        driving: false,
        velocity: [0.0; 3],
        halt: None,
        halted: None,
        cancelling: Vec::new(),
        said: String::new(),
        said_at: Instant::now(),
        shown_at: Instant::now(),
        wall0: Instant::now(),
        trail: Default::default(),
        robot_lost: false,
        ended: false,
    };
    // The node the vehicle stands on at the start: the location there, if any.
    if let Some(l) = cfg.ward.location_near(start[0], start[1], 0.05) {
        v.book.last_node_id = l.name.clone();
    }
    let mut robot = Some(robot);
    if let Some(r) = &mut robot {
        r.stop();
    }
    while !v.ended {
        v.drain();
        let Some(r) = robot.take().filter(|_| !v.ended) else {
            break;
        };
        if let Some(why) = r.lost().filter(|_| !v.robot_lost) {
            // A controller whose link is gone for good: nothing more is driven. errand must be
            // restarted once the robot is reachable again (docs/vda5050.md).
            v.robot_lost = true;
            let why = format!("lost the robot: {why}");
            v.book.cancel(&why);
            v.book.report(VdaError {
                kind: "robotLinkLost".into(),
                fatal: true,
                description: why,
                references: Vec::new(),
            });
            v.publish(true);
        }
        let next = if v.online && !v.robot_lost {
            v.book.next()
        } else {
            Next::Idle
        };
        robot = match next {
            Next::Act(i) => v.act(r, i),
            Next::Drive if !v.paused => v.drive(r),
            _ => {
                v.wait();
                Some(r)
            }
        };
        if robot.is_none() {
            v.book.report(VdaError {
                kind: "robotLost".into(),
                fatal: true,
                description: "the vehicle lost its robot: errand must be restarted".into(),
                references: Vec::new(),
            });
            v.publish(true);
        }
    }
    if let Some(r) = &mut robot {
        r.stop();
    }
    robot
}

impl<'a> Vehicle<'a> {
    /// Handles everything waiting in the inbox, then publishes what changed.
    fn drain(&mut self) {
        loop {
            if self.cfg.quit.load(Ordering::Relaxed) != 0 {
                self.stop_step(Halt::Quit);
                self.ended = true;
            }
            match self.inbox.try_recv() {
                Ok(m) => self.handle(m),
                Err(std::sync::mpsc::TryRecvError::Empty) => break,
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    self.stop_step(Halt::Quit);
                    self.ended = true;
                    break;
                }
            }
        }
        self.publish(false);
    }

    /// Idle: waits for a message, publishing the visualization and the state on time.
    fn wait(&mut self) {
        let tick = Duration::from_secs_f64(1.0 / self.cfg.visualization_hz.max(0.1))
            .min(Duration::from_millis(500));
        match self.inbox.recv_timeout(tick) {
            Ok(m) => self.handle(m),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => self.ended = true,
        }
        self.velocity = [0.0; 3];
        self.driving = false;
        self.drain();
    }

    /// Halts the step under way, if there is one, for `why`.
    fn stop_step(&mut self, why: Halt) {
        if let Some(flag) = &self.halt {
            flag.store(true, Ordering::Relaxed);
            if self.halted.is_none() || why == Halt::Cancel || why == Halt::Quit {
                self.halted = Some(why);
            }
        }
    }

    /// One message from the broker.
    fn handle(&mut self, m: Inbox) {
        match m {
            Inbox::Up => {
                self.online = true;
                self.factsheet();
                self.publish(true);
            }
            Inbox::Down(_) => {
                self.online = false;
                // The robot stops while master control cannot see it; the drive goes on when
                // the broker is back.
                if self.driving_step() {
                    self.stop_step(Halt::Offline);
                }
            }
            Inbox::Order(bytes) => {
                let topic = self.cfg.me.topic("order");
                match msg::read::<Order>(&bytes, &self.cfg.me, &topic) {
                    Err(e) => self.invalid(e),
                    Ok(order) => {
                        let taken = {
                            let cfg = self.cfg;
                            let capable = |a: &Action, s: &Stop| action_tree(cfg, a, s).map(|_| ());
                            self.book.take(order, self.pose, &cfg.ward, &capable)
                        };
                        log::info!(
                            "{}: order {} update {}: {taken:?}",
                            self.cfg.me.serial,
                            self.book.order_id,
                            self.book.order_update_id
                        );
                    }
                }
                self.publish(true);
            }
            Inbox::Instant(bytes) => {
                let topic = self.cfg.me.topic("instantActions");
                match msg::read::<InstantActions>(&bytes, &self.cfg.me, &topic) {
                    Err(e) => self.invalid(e),
                    Ok(m) => {
                        for a in m.actions {
                            self.instant(a, m.header_id);
                        }
                    }
                }
                self.publish(true);
            }
        }
    }

    /// A message that could not be read: `validationError` (§6.6.4.1).
    fn invalid(&mut self, e: msg::Invalid) {
        log::warn!("{}: {}", self.cfg.me.serial, e.why);
        self.book
            .report(VdaError::warning("validationError", e.why, e.references));
    }

    fn driving_step(&self) -> bool {
        self.halt.is_some() && matches!(self.book.next(), Next::Drive)
    }

    /// An instant action (§6.9).
    fn instant(&mut self, a: Action, header_id: u64) {
        let idx = self.book.add_instant(a.clone());
        let result: Result<Option<String>, String> = match a.action_type.as_str() {
            "startPause" => {
                self.paused = true;
                if self.driving_step() {
                    self.stop_step(Halt::Pause);
                }
                Ok(None)
            }
            "stopPause" => {
                self.paused = false;
                Ok(None)
            }
            "stateRequest" => Ok(None),
            "factsheetRequest" => {
                self.factsheet();
                Ok(None)
            }
            "cancelOrder" => {
                let why = format!(
                    "cancelled by master control (cancelOrder `{}`)",
                    a.action_id
                );
                if self.book.cancel(&why) {
                    if self.halt.is_some() {
                        self.stop_step(Halt::Cancel);
                        // FINISHED once the step under way has stopped.
                        self.cancelling.push(a.action_id.clone());
                        return;
                    }
                    Ok(None)
                } else {
                    self.book.report(VdaError::warning(
                        "noOrderToCancel",
                        "cancelOrder: the vehicle has no order running".into(),
                        vec![("actionId".into(), a.action_id.clone())],
                    ));
                    Err("no order to cancel".into())
                }
            }
            "initPosition" => self.init_position(&a),
            other => {
                let known: Vec<&str> = INSTANT_ACTIONS.iter().map(|(n, _)| *n).collect();
                let hint = crate::diag::did_you_mean(other, known.iter().copied())
                    .map(|s| format!(" (did you mean `{s}`?)"))
                    .unwrap_or_default();
                let why = format!(
                    "instant action `{other}` is not one this vehicle has{hint}; it has {}",
                    known.join(", ")
                );
                self.book.report(VdaError::warning(
                    "instantActionError",
                    why.clone(),
                    vec![
                        ("headerId".into(), header_id.to_string()),
                        ("actionId".into(), a.action_id.clone()),
                        ("actionType".into(), other.to_string()),
                    ],
                ));
                Err(why)
            }
        };
        if let Some(s) = self.book.actions.get_mut(idx) {
            match result {
                Ok(r) => {
                    s.status = Status::Finished;
                    s.result = r;
                }
                Err(why) => {
                    s.status = Status::Failed;
                    s.result = Some(why);
                }
            }
        }
    }

    /// `initPosition`: only standing still, on the ward's map, on free floor.
    fn init_position(&mut self, a: &Action) -> Result<Option<String>, String> {
        if self.halt.is_some() {
            return Err(
                "initPosition while the vehicle drives or acts; send it when it stands".into(),
            );
        }
        let (Some(x), Some(y)) = (a.number("x"), a.number("y")) else {
            return Err("initPosition needs the numbers x and y".into());
        };
        let theta = a.number("theta").unwrap_or(self.pose[2]);
        let map = map_id(&self.cfg.ward);
        if let Some(m) = a.param("mapId").filter(|m| *m != map) {
            return Err(format!(
                "initPosition on map `{m}`; this vehicle's ward has map `{map}`"
            ));
        }
        if let Some(why) = self.cfg.ward.problem_at(x, y) {
            return Err(format!("initPosition: {why}"));
        }
        if !theta.is_finite() {
            return Err("initPosition: theta is not a finite number".into());
        }
        self.pose = [x, y, crate::geom::wrap_angle(theta)];
        if let Some(n) = a.param("lastNodeId") {
            self.book.last_node_id = n;
        }
        Ok(Some(format!("pose set to ({x:.3}, {y:.3}, {theta:.3})")))
    }

    /// Drives the first edge left to its node.
    fn drive<R: Robot + 'static>(&mut self, robot: R) -> Option<R> {
        let (Some(stop), Some(edge)) = (self.book.nodes.first(), self.book.edges.first()) else {
            return Some(robot);
        };
        let (x, y) = (stop.at.0, stop.at.1);
        let theta = stop
            .at
            .2
            .unwrap_or_else(|| (y - self.pose[1]).atan2(x - self.pose[0]));
        let cruise = robot.geometry().max_speed_mps.min(0.5);
        let speed = edge.max_speed.map_or(cruise, |v| v.min(cruise));
        let node = stop.node.node_id.clone();
        let text = format!(
            "mission: vda_drive\ntree:\n  navigate: {{ to: [{x}, {y}, {theta}], speed: {speed} }}\n"
        );
        let tree =
            match crate::mission::load_text("vda_drive", &text, crate::actions::ROBOT_ACTIONS) {
                Ok(t) => t,
                Err(d) => {
                    self.fail_order(said("driving", &d), &node);
                    return Some(robot);
                }
            };
        let (robot, end) = self.step(&tree, robot, false);
        let end = end.map(|(summary, _)| summary);
        let robot = robot?;
        match (end, self.halted) {
            (Ok(summary), None) if summary.ok() => {
                self.book.arrive();
                log::info!("{}: reached node {node}", self.cfg.me.serial);
            }
            (_, Some(Halt::Pause | Halt::Offline | Halt::Cancel | Halt::Quit)) => {}
            (Ok(summary), None) => {
                let why = summary
                    .failure
                    .map_or_else(|| "the drive did not end".to_string(), |f| f.reason);
                self.fail_order(format!("driving to node `{node}`: {why}"), &node);
            }
            (Err(why), None) => self.fail_order(why, &node),
        }
        self.halted = None;
        self.publish(true);
        Some(robot)
    }

    /// The order cannot go on: the error, and the order ended as a cancel ends it.
    fn fail_order(&mut self, why: String, node: &str) {
        log::warn!("{}: {why}", self.cfg.me.serial);
        self.book.cancel(&why);
        self.book.report(VdaError::warning(
            "noRouteError",
            why,
            vec![("nodeId".into(), node.to_string())],
        ));
    }

    /// Runs the order action `i` at the node reached.
    fn act<R: Robot + 'static>(&mut self, robot: R, i: usize) -> Option<R> {
        let Some(state) = self.book.actions.get(i) else {
            return Some(robot);
        };
        let a = state.action.clone();
        // The node reached, as placed when the order came (it has left `nodes`).
        let stop = Stop {
            node: crate::vda::msg::Node {
                node_id: self.book.last_node_id.clone(),
                sequence_id: self.book.last_node_seq,
                released: true,
                node_position: None,
                actions: Vec::new(),
            },
            at: (self.pose[0], self.pose[1], Some(self.pose[2])),
            place: self.place_here(),
            deviation_m: super::order::DEFAULT_DEVIATION_M,
        };
        self.set_action(&a.action_id, Status::Initializing, None);
        self.publish(true);
        if a.action_type == "drop" && self.held.is_none() {
            self.action_failed(&a, "drop: the gripper holds nothing".into());
            return Some(robot);
        }
        let tree = match action_tree(self.cfg, &a, &stop) {
            Ok(t) => t,
            Err(why) => {
                self.action_failed(&a, why);
                return Some(robot);
            }
        };
        self.set_action(&a.action_id, Status::Running, None);
        self.publish(true);
        let trace = a.action_type == "detectObject";
        let (robot, end) = self.step(&tree, robot, trace);
        let robot = robot?;
        let (end, trace_events) = match end {
            Ok((summary, events)) => (Ok(summary), events),
            Err(why) => (Err(why), None),
        };
        match (end, self.halted) {
            (_, Some(Halt::Cancel | Halt::Quit)) => {
                let why = "halted: the order was cancelled".to_string();
                let ended = self
                    .book
                    .actions
                    .iter()
                    .rev()
                    .find(|s| s.action.action_id == a.action_id)
                    .is_some_and(|s| s.status.ended());
                if !ended {
                    self.set_action(&a.action_id, Status::Failed, Some(why));
                }
            }
            (Ok(summary), _) if summary.ok() => {
                let result = self.result_of(&a, &summary, trace_events.as_deref());
                self.set_action(&a.action_id, Status::Finished, Some(result));
            }
            (Ok(summary), _) => {
                let why = summary
                    .failure
                    .as_ref()
                    .map_or_else(|| "it did not end".to_string(), |f| f.reason.clone());
                self.action_failed(&a, format!("{}: {why}", a.action_type));
            }
            (Err(why), _) => self.action_failed(&a, why),
        }
        self.halted = None;
        self.publish(true);
        Some(robot)
    }

    /// The ward's location where the vehicle stands (within 0.5 m).
    fn place_here(&self) -> Option<String> {
        let p = self.pose;
        self.cfg
            .ward
            .location_near(p[0], p[1], super::order::DEFAULT_DEVIATION_M)
            .map(|l| l.name.clone())
            .or_else(|| {
                self.cfg
                    .ward
                    .location(&self.book.last_node_id)
                    .map(|l| l.name.clone())
            })
    }

    /// Sets the state of the action `id` (the latest of that id: master control may reuse an
    /// instant action's id).
    fn set_action(&mut self, id: &str, status: Status, result: Option<String>) {
        if let Some(s) = self
            .book
            .actions
            .iter_mut()
            .rev()
            .find(|s| s.action.action_id == id)
        {
            s.status = status;
            if result.is_some() {
                s.result = result;
            }
        }
    }

    /// An order action failed: FAILED with why, and an error naming it (§6.8.2: failed picks
    /// and drops correspond with an error).
    fn action_failed(&mut self, a: &Action, why: String) {
        log::warn!("{}: {why}", self.cfg.me.serial);
        let refs = vec![
            ("actionId".to_string(), a.action_id.clone()),
            ("actionType".to_string(), a.action_type.clone()),
        ];
        self.set_action(&a.action_id, Status::Failed, Some(why.clone()));
        self.book
            .report(VdaError::warning("actionFailed", why, refs));
    }

    /// What a finished action's `resultDescription` says.
    fn result_of(
        &self,
        a: &Action,
        summary: &crate::session::Summary,
        events: Option<&[crate::trace::Event]>,
    ) -> String {
        match a.action_type.as_str() {
            "pick" => summary.picks.iter().rev().find(|p| p.ok).map_or_else(
                || "picked".to_string(),
                |p| {
                    format!(
                        "picked {} at {} in {}",
                        p.id,
                        p.at,
                        crate::diag::count(p.attempts as usize, "attempt", "attempts")
                    )
                },
            ),
            "drop" => summary.delivered.last().map_or_else(
                || "dropped".to_string(),
                |d| format!("put {} into the {} bin at {}", d.id, d.bin, d.to),
            ),
            "detectObject" => events
                .and_then(|t| t.iter().rev().find(|e| e.event == "identify"))
                .and_then(|e| e.data.as_ref())
                .map_or_else(
                    || "detected".to_string(),
                    |d| {
                        let on_top = d
                            .get("pick")
                            .and_then(|p| p.get("instance"))
                            .and_then(Value::as_str)
                            .unwrap_or("nothing pickable");
                        let seen: Vec<&str> = d
                            .get("instruments")
                            .and_then(Value::as_array)
                            .map(|a| {
                                a.iter()
                                    .filter_map(|i| i.get("instance").and_then(Value::as_str))
                                    .collect()
                            })
                            .unwrap_or_default();
                        format!("on top: {on_top}; seen: {}", seen.join(", "))
                    },
                ),
            _ => format!(
                "mission `{}` succeeded in {:.1} s",
                summary.mission, summary.sim_time_s
            ),
        }
    }

    /// Runs one step's mission on the robot: halted by a pause, a cancel, a lost broker or
    /// quitting; the inbox read and the simulator paced between ticks. The robot comes back
    /// (`None`: lost) with the run's summary and, when asked, its trace events.
    #[allow(clippy::type_complexity)]
    fn step<R: Robot + 'static>(
        &mut self,
        tree: &Tree,
        robot: R,
        trace: bool,
    ) -> (
        Option<R>,
        Result<(crate::session::Summary, Option<Vec<crate::trace::Event>>), String>,
    ) {
        let registry = crate::actions::for_robot::<R>();
        if let Some(missing) = tree
            .actions_used()
            .into_iter()
            .find(|a| !registry.runnable(a))
        {
            return (
                Some(robot),
                Err(format!("this build of errand cannot run `{missing}`")),
            );
        }
        let halt = Arc::new(AtomicBool::new(false));
        self.halt = Some(halt.clone());
        self.halted = None;
        self.wall0 = Instant::now();
        self.trail.clear();
        let cfg = RunConfig {
            seed: 0,
            period: self.cfg.period,
            max_time: self.cfg.step_limit,
            realtime: false,
            trace: trace.then(crate::trace::Trace::memory),
            interrupt: None,
            cancel: Some(halt),
            held: self.held.take(),
            since_fix_m: self.since_fix_m,
        };
        let ward = self.cfg.ward.clone();
        let start = self.pose;
        let end = crate::session::run_robot(tree, ward, robot, start, cfg, |p| self.tick(p));
        self.halt = None;
        self.velocity = [0.0; 3];
        self.driving = false;
        for id in std::mem::take(&mut self.cancelling) {
            self.set_action(&id, Status::Finished, None);
        }
        match end {
            Ok(RunEnd {
                summary,
                trace,
                robot,
                pose,
                held,
                since_fix_m,
                ..
            }) => {
                self.pose = pose;
                self.held = held;
                self.since_fix_m = since_fix_m;
                let events = trace.map(|t| t.events().to_vec());
                (Some(robot), Ok((summary, events)))
            }
            // Only a tree with an action this build lacks is refused before it runs, and that
            // was checked above: the robot went with it.
            Err(d) => (None, Err(said("the step", &d))),
        }
    }

    /// Between two ticks of a step: position and velocity, the inbox, pacing, publishing.
    fn tick(&mut self, p: &Progress) {
        // Velocity and `driving` over the last half second of mission time, so that the
        // wheels' settling and the heading sensor's noise do not flicker them.
        self.trail.push_back((p.t, p.pose));
        while self.trail.len() > 2 && self.trail.get(1).is_some_and(|(t, _)| *t <= p.t - 0.5) {
            self.trail.pop_front();
        }
        if let Some(&(t0, q)) = self.trail.front() {
            let dt = p.t - t0;
            if dt > 0.0 {
                let (dx, dy) = (p.pose[0] - q[0], p.pose[1] - q[1]);
                let th = p.pose[2];
                let turn = crate::geom::wrap_angle(p.pose[2] - q[2]);
                self.velocity = [
                    (dx * th.cos() + dy * th.sin()) / dt,
                    (-dx * th.sin() + dy * th.cos()) / dt,
                    turn / dt,
                ];
                self.driving = dx.hypot(dy) > 0.01 || turn.abs() > 0.02;
            }
        }
        self.pose = p.pose;
        self.since_fix_m = p.since_fix_m;
        // Pacing: the mission's time at `speed` × the wall clock, reading the inbox meanwhile.
        if self.cfg.speed.is_finite() && self.cfg.speed > 0.0 {
            let due = self.wall0 + Duration::from_secs_f64(p.t / self.cfg.speed);
            loop {
                let now = Instant::now();
                let Some(w) = due.checked_duration_since(now).filter(|w| !w.is_zero()) else {
                    break;
                };
                match self.inbox.recv_timeout(w) {
                    Ok(m) => self.handle(m),
                    Err(RecvTimeoutError::Timeout) => break,
                    Err(RecvTimeoutError::Disconnected) => {
                        self.stop_step(Halt::Quit);
                        self.ended = true;
                        break;
                    }
                }
            }
        }
        self.drain();
    }

    /// The vehicle's position: dead reckoned, with how sure it is.
    fn position(&self) -> Value {
        json!({
            "x": round(self.pose[0], 4),
            "y": round(self.pose[1], 4),
            "theta": round(self.pose[2], 4),
            "mapId": map_id(&self.cfg.ward),
            "positionInitialized": true,
            "localizationScore": round(localization_score(self.since_fix_m), 3),
            "deviationRange": round(deviation_range(self.since_fix_m), 3),
        })
    }

    fn velocity_doc(&self) -> Value {
        json!({
            "vx": round(self.velocity[0], 4),
            "vy": round(self.velocity[1], 4),
            "omega": round(self.velocity[2], 4),
        })
    }

    /// The state message's body (§6.10.6), without the header.
    fn state(&self) -> Map<String, Value> {
        let b = &self.book;
        let nodes: Vec<Value> = b
            .nodes
            .iter()
            .map(|s| {
                let mut n = json!({
                    "nodeId": s.node.node_id,
                    "sequenceId": s.node.sequence_id,
                    "released": s.node.released,
                });
                if let (Some(o), Some(p)) = (n.as_object_mut(), &s.node.node_position) {
                    let mut pos = json!({"x": p.x, "y": p.y, "mapId": p.map_id});
                    if let (Some(t), Some(po)) = (p.theta, pos.as_object_mut()) {
                        po.insert("theta".into(), t.into());
                    }
                    o.insert("nodePosition".into(), pos);
                }
                n
            })
            .collect();
        let edges: Vec<Value> = b
            .edges
            .iter()
            .map(|e| json!({"edgeId": e.edge_id, "sequenceId": e.sequence_id, "released": e.released}))
            .collect();
        let actions: Vec<Value> = b
            .actions
            .iter()
            .map(|s| {
                let mut a = json!({
                    "actionId": s.action.action_id,
                    "actionType": s.action.action_type,
                    "actionStatus": s.status.word(),
                });
                if let Some(o) = a.as_object_mut() {
                    if let Some(d) = &s.action.action_description {
                        o.insert("actionDescription".into(), d.clone().into());
                    }
                    if let Some(r) = &s.result {
                        o.insert("resultDescription".into(), r.clone().into());
                    }
                }
                a
            })
            .collect();
        let errors: Vec<Value> = b
            .errors
            .iter()
            .map(|e| {
                json!({
                    "errorType": e.kind,
                    "errorLevel": if e.fatal { "FATAL" } else { "WARNING" },
                    "errorDescription": e.description,
                    "errorReferences": e.references.iter().map(|(k, v)| json!({"referenceKey": k, "referenceValue": v})).collect::<Vec<_>>(),
                })
            })
            .collect();
        let loads: Vec<Value> = self
            .held
            .iter()
            .map(|h| {
                json!({
                    "loadId": h.instance,
                    "loadType": h.kind,
                    "loadPosition": "gripper",
                    "weight": round(h.weight_g / 1000.0, 4),
                })
            })
            .collect();
        let mut m = Map::new();
        m.insert("orderId".into(), b.order_id.clone().into());
        m.insert("orderUpdateId".into(), b.order_update_id.into());
        m.insert("lastNodeId".into(), b.last_node_id.clone().into());
        m.insert("lastNodeSequenceId".into(), b.last_node_seq.into());
        m.insert("nodeStates".into(), nodes.into());
        m.insert("edgeStates".into(), edges.into());
        m.insert("driving".into(), self.driving.into());
        m.insert("paused".into(), self.paused.into());
        m.insert("newBaseRequest".into(), false.into());
        m.insert("loads".into(), loads.into());
        m.insert("actionStates".into(), actions.into());
        // errand's robots report no battery: the schema requires the field.
        m.insert(
            "batteryState".into(),
            json!({"batteryCharge": 100.0, "charging": false}),
        );
        m.insert("operatingMode".into(), "AUTOMATIC".into());
        m.insert("errors".into(), errors.into());
        m.insert(
            "safetyState".into(),
            json!({"eStop": "NONE", "fieldViolation": false}),
        );
        m
    }

    /// Publishes the visualization when it is due, and the state when it changed, when
    /// `now`, or when 30 s have passed.
    fn publish(&mut self, now: bool) {
        if !self.online {
            return;
        }
        let period = Duration::from_secs_f64(1.0 / self.cfg.visualization_hz.max(0.01));
        if self.shown_at.elapsed() >= period {
            let mut v = Map::new();
            v.insert("agvPosition".into(), self.position());
            v.insert("velocity".into(), self.velocity_doc());
            self.bus.publish("visualization", v, false);
            self.shown_at = Instant::now();
        }
        let body = self.state();
        let said = Value::Object(body.clone()).to_string();
        if now || said != self.said || self.said_at.elapsed() >= STATE_EVERY {
            let mut body = body;
            body.insert("agvPosition".into(), self.position());
            body.insert("velocity".into(), self.velocity_doc());
            self.bus.publish("state", body, false);
            self.said = said;
            self.said_at = Instant::now();
        }
    }

    /// The factsheet (§6.15), from the robot's geometry and the actions errand has.
    fn factsheet(&self) {
        self.bus.publish(
            "factsheet",
            factsheet(&self.cfg.ward, &self.geometry, self.cfg.accel_mps2),
            true,
        );
    }
}

/// The mission an order's action runs at `stop`, built and checked against the ward (so a
/// mistake is an `orderError` when the order arrives, and the same mission runs later).
fn action_tree(cfg: &VehicleConfig, a: &Action, s: &Stop) -> Result<Tree, String> {
    let ward = &cfg.ward;
    let here = || {
        s.place.clone().ok_or_else(|| {
            format!(
                "`{}` at node `{}`: the node is at no location of the ward",
                a.action_type, s.node.node_id
            )
        })
    };
    let (text, params): (String, Vec<(String, String)>) = match a.action_type.as_str() {
        "pick" => {
            let from = here()?;
            let Some(item) = a.param("loadId").or_else(|| a.param("item")) else {
                return Err(format!(
                    "pick `{}` names no instrument: give the parameter loadId (or item), a library id",
                    a.action_id
                ));
            };
            let mut params = vec![("item".to_string(), item), ("from".to_string(), from)];
            let text = if let Some(aside) = a.param("aside") {
                params.push(("aside".into(), aside));
                PICK_DIGGING
            } else {
                PICK
            };
            (text.to_string(), params)
        }
        "drop" => {
            let to = here()?;
            if ward.location(&to).is_some_and(|l| l.bins.is_empty()) {
                return Err(format!("drop `{}` at `{to}`: it has no bins", a.action_id));
            }
            (DROP.to_string(), vec![("to".to_string(), to)])
        }
        "detectObject" => match a.param("objectType") {
            Some(kind) => (DETECT_KIND.to_string(), vec![("kind".to_string(), kind)]),
            None => (DETECT.to_string(), Vec::new()),
        },
        "errandMission" => {
            let Some(file) = a.param("mission") else {
                return Err(format!(
                    "errandMission `{}` names no mission: give the parameter mission, a file",
                    a.action_id
                ));
            };
            let path = cfg.missions_dir.join(&file);
            let tree = crate::mission::load_in(&path, crate::actions::ROBOT_ACTIONS, ward)
                .map_err(|d| said(&format!("errandMission `{file}`"), &d))?;
            let params: Vec<(String, String)> = a
                .action_parameters
                .as_deref()
                .unwrap_or_default()
                .iter()
                .filter(|p| p.key != "mission")
                .map(|p| {
                    let v = match &p.value {
                        Value::String(s) => s.clone(),
                        v => v.to_string(),
                    };
                    (p.key.clone(), v)
                })
                .collect();
            return crate::mission::prepare(&tree, ward, &params)
                .map_err(|d| said(&format!("errandMission `{file}`"), &d));
        }
        other => {
            let known: Vec<&str> = NODE_ACTIONS.iter().map(|(n, _, _)| *n).collect();
            let hint = crate::diag::did_you_mean(other, known.iter().copied())
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
            return Err(format!(
                "action `{other}` at node `{}` is not one this vehicle has{hint}; on nodes it has {}",
                s.node.node_id,
                known.join(", ")
            ));
        }
    };
    let name = format!("vda_{}", a.action_type);
    let tree = crate::mission::load_text(&name, &text, crate::actions::ROBOT_ACTIONS)
        .map_err(|d| said(&name, &d))?;
    crate::mission::prepare(&tree, ward, &params)
        .map_err(|d| said(&format!("`{}` `{}`", a.action_type, a.action_id), &d))
}

/// `pick` without digging: the instrument identified and picked, twice over.
const PICK: &str = "mission: vda_pick
params:
  item: { type: item }
  from: { type: location }
tree:
  retry:
    times: 2
    do:
      sequence:
        - identify: { item: $item }
        - pick: { attempts: 2 }
";

/// `pick` with `aside`: digging the instrument out as `missions/fetch.yaml` does.
const PICK_DIGGING: &str = "mission: vda_pick
params:
  item: { type: item }
  from: { type: location }
  aside: { type: location }
tree:
  retry:
    times: 16
    do:
      fallback:
        - force_failure:
            sequence:
              - identify: { on: $item }
              - pick: { attempts: 2 }
              - navigate: { to: $aside }
              - place: {}
              - navigate: { to: $from }
        - sequence:
            - identify: { item: $item }
            - pick: { attempts: 2 }
";

/// `drop`: the held instrument into its bin here.
const DROP: &str = "mission: vda_drop
params:
  to: { type: location }
tree:
  deliver: { at: $to }
";

/// `detectObject`: what could be picked here.
const DETECT: &str = "mission: vda_detect
tree:
  identify: {}
";

/// `detectObject` with `objectType`: what of that kind could be picked here.
const DETECT_KIND: &str = "mission: vda_detect
params:
  kind: { type: string }
tree:
  identify: { kind: $kind }
";

/// Diagnostics in one line, for a `resultDescription` or an error.
fn said(what: &str, d: &[crate::diag::Diagnostic]) -> String {
    let all: Vec<String> = d
        .iter()
        .map(|d| match &d.help {
            Some(h) => format!("{} ({h})", d.message),
            None => d.message.clone(),
        })
        .collect();
    format!("{what}: {}", all.join("; "))
}

fn round(v: f64, digits: i32) -> f64 {
    let k = 10f64.powi(digits);
    let r = (v * k).round() / k;
    if r.is_finite() { r } else { 0.0 }
}

/// How sure the dead-reckoned position is, 0…1: 1 right after the sonars matched walls on the
/// map, falling by e every 10 m driven on encoders and heading alone.
pub fn localization_score(since_fix_m: f64) -> f64 {
    (-since_fix_m.max(0.0) / 10.0).exp()
}

/// The position's likely error, metres: 2 cm at a wall fix, growing 2 % of the distance driven
/// since (the encoders' slip and the heading's drift, as the simulator's defaults make them).
pub fn deviation_range(since_fix_m: f64) -> f64 {
    0.02 + 0.02 * since_fix_m.max(0.0)
}

/// The factsheet's body (§6.15), from the ward's robot and the actions errand has.
pub fn factsheet(
    ward: &Ward,
    geometry: &crate::robot::Geometry,
    accel_mps2: f64,
) -> Map<String, Value> {
    let r = geometry.radius_m;
    // The heaviest instrument of the ward's template library, kilograms.
    let heaviest = ward.library.as_ref().map_or(0.0, |l| {
        l.instruments.iter().map(|i| i.weight_g).fold(0.0, f64::max) / 1000.0
    });
    let mut actions: Vec<Value> = NODE_ACTIONS
        .iter()
        .map(|(name, doc, params)| {
            json!({
                "actionType": name,
                "actionDescription": doc,
                "actionScopes": ["NODE"],
                "actionParameters": params.iter().map(|(k, t, optional, d)| json!({
                    "key": k, "valueDataType": t, "description": d, "isOptional": optional,
                })).collect::<Vec<_>>(),
                // `blockingTypes` is left out: 2.1.0's schema puts its enum on the array
                // itself, so no value of it validates.
            })
        })
        .collect();
    actions.extend(INSTANT_ACTIONS.iter().map(|(name, doc)| {
        json!({"actionType": name, "actionDescription": doc, "actionScopes": ["INSTANT"]})
    }));
    let half_base = geometry.wheel_base_m / 2.0;
    let wheel = |y: f64| {
        json!({
            "type": "DRIVE", "isActiveDriven": true, "isActiveSteered": false,
            "position": {"x": 0.0, "y": y},
            "diameter": geometry.wheel_radius_m * 2.0, "width": 0.03,
        })
    };
    let circle: Vec<Value> = (0..16)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 16.0;
            json!({"x": round(r * a.cos(), 4), "y": round(r * a.sin(), 4)})
        })
        .collect();
    let mut m = Map::new();
    m.insert(
        "typeSpecification".into(),
        json!({
            "seriesName": "errand",
            "seriesDescription": "hospital instrument runner: dead reckoning with ultrasonic avoidance, tray vision, electromagnetic gripper",
            "agvKinematic": "DIFF",
            "agvClass": "CARRIER",
            "maxLoadMass": round(heaviest, 3),
            "localizationTypes": ["DMC"],
            "navigationTypes": ["AUTONOMOUS"],
        }),
    );
    m.insert(
        "physicalParameters".into(),
        json!({
            "speedMin": 0.0,
            "speedMax": geometry.max_speed_mps,
            "accelerationMax": accel_mps2,
            "decelerationMax": accel_mps2,
            "heightMax": 1.0,
            "width": 2.0 * r,
            "length": 2.0 * r,
        }),
    );
    m.insert(
        "protocolLimits".into(),
        json!({
            "maxStringLens": {},
            "maxArrayLens": {},
            "timing": {
                "minOrderInterval": 0.05,
                "minStateInterval": 0.05,
                "defaultStateInterval": STATE_EVERY.as_secs_f64(),
                "visualizationInterval": 0.5,
            },
        }),
    );
    m.insert(
        "protocolFeatures".into(),
        json!({
            "optionalParameters": [
                {"parameter": "order.nodes.nodePosition", "support": "SUPPORTED", "description": "a node that is not a location of the ward"},
                {"parameter": "order.edges.maxSpeed", "support": "SUPPORTED"},
            ],
            "agvActions": actions,
        }),
    );
    m.insert(
        "agvGeometry".into(),
        json!({
            "wheelDefinitions": [wheel(half_base), wheel(-half_base)],
            "envelopes2d": [{"set": "footprint", "polygonPoints": circle, "description": "the robot's footprint circle"}],
        }),
    );
    m.insert(
        "loadSpecification".into(),
        json!({
            "loadPositions": ["gripper"],
            "loadSets": [{"setName": "instrument", "loadType": "surgical instrument", "loadPositions": ["gripper"], "maxWeight": round(heaviest, 3)}],
        }),
    );
    m
}
