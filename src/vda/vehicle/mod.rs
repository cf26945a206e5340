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

use serde_json::{Map, Value};

mod instant;
pub mod report;
pub mod steps;

pub use report::{INSTANT_ACTIONS, STATE_EVERY, deviation_range, factsheet, localization_score};
pub use steps::NODE_ACTIONS;

use super::msg::{self, Action, Identity, InstantActions, Order};
use super::order::{Book, Next, Status, Stop, VdaError};
use crate::bt::Tree;
use crate::robot::Robot;
use crate::session::{Progress, RunConfig, RunEnd};
use crate::world::Ward;
use steps::{action_tree, said};

/// What reaches the vehicle from its broker.
#[derive(Debug, Clone)]
pub enum Inbox {
    /// An `order` message's bytes.
    Order(Vec<u8>),
    /// An `instantActions` message's bytes.
    Instant(Vec<u8>),
    /// A message on `order` or `instantActions` over [`msg::limits::MSG_LEN`], with its
    /// length: refused unread.
    Oversized(Leaf, usize),
    /// Connected (again) to the broker.
    Up,
    /// The broker is gone, with why.
    Down(String),
}

/// How many messages wait for the vehicle at most: past them the MQTT thread waits, and the
/// broker holds what more comes (memory stays bounded whatever master control sends).
pub const INBOX: usize = 32;

/// A vehicle's inbox: its sender for the MQTT thread, its receiver for [`run`].
pub fn inbox() -> (std::sync::mpsc::SyncSender<Inbox>, Receiver<Inbox>) {
    std::sync::mpsc::sync_channel(INBOX)
}

/// The topics a vehicle reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leaf {
    /// `order`.
    Order,
    /// `instantActions`.
    Instant,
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
    /// The ward's directory: the missions master control may name are found from it.
    pub ward_dir: std::path::PathBuf,
    /// The missions master control may name in `errandMission` ([`steps::offered`]).
    pub missions: Vec<String>,
    /// The wheels' acceleration limit, m/s², for the factsheet (the robot link's `HELLO` does
    /// not carry it).
    pub accel_mps2: f64,
}

impl VehicleConfig {
    /// A vehicle in `ward` at 20 Hz, as fast as the robot goes, steps limited to an hour,
    /// offering the missions of `ward_dir`, its wheels accelerating at `accel_mps2`.
    pub fn new(
        me: Identity,
        ward: Arc<Ward>,
        ward_dir: &std::path::Path,
        accel_mps2: f64,
    ) -> VehicleConfig {
        VehicleConfig {
            me,
            ward,
            period: Duration::from_millis(50),
            speed: f64::INFINITY,
            step_limit: Duration::from_secs(3600),
            visualization_hz: 2.0,
            quit: Arc::new(AtomicUsize::new(0)),
            ward_dir: ward_dir.to_path_buf(),
            missions: steps::offered(ward_dir),
            accel_mps2,
        }
    }
}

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
    cancelling: Vec<(String, String)>,
    /// What the gripper holds while a step runs (`held` is the session's then).
    carrying: Option<crate::grip::Held>,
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

/// Runs the vehicle on `robot` standing at `start` until `cfg.quit` is set or the inbox
/// closes; the robot is stopped at the end.
pub fn run<R: Robot + 'static>(
    cfg: &VehicleConfig,
    robot: R,
    start: [f64; 3],
    inbox: &Receiver<Inbox>,
    bus: &dyn Bus,
) -> Option<R> {
    let mut v = Vehicle::new(cfg, robot.geometry().clone(), bus, inbox, start);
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
    /// A vehicle standing at `start`, offline until the bus says it is up.
    fn new(
        cfg: &'a VehicleConfig,
        geometry: crate::robot::Geometry,
        bus: &'a dyn Bus,
        inbox: &'a Receiver<Inbox>,
        start: [f64; 3],
    ) -> Vehicle<'a> {
        let mut v = Vehicle {
            cfg,
            geometry,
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
            carrying: None,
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
        v
    }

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
                        let (id, update) = (order.order_id.clone(), order.order_update_id);
                        let taken = {
                            let cfg = self.cfg;
                            // One check for each different action and place: what passed once
                            // passes again (a failure ends the check at once).
                            let passed = std::cell::RefCell::new(std::collections::HashSet::new());
                            let capable = |a: &Action, s: &Stop| {
                                let key = (
                                    a.action_type.clone(),
                                    format!("{:?}", a.action_parameters),
                                    s.place.clone(),
                                );
                                if passed.borrow().contains(&key) {
                                    return Ok(());
                                }
                                action_tree(cfg, a, s)?;
                                passed.borrow_mut().insert(key);
                                Ok(())
                            };
                            self.book.take(order, self.pose, &cfg.ward, &capable)
                        };
                        log::info!(
                            "{}: order {} update {update}: {taken:?}",
                            self.cfg.me.serial,
                            crate::diag::printable(&msg::cut(&id, 40)),
                        );
                    }
                }
                self.publish(true);
            }
            Inbox::Oversized(leaf, len) => {
                let topic = self.cfg.me.topic(match leaf {
                    Leaf::Order => "order",
                    Leaf::Instant => "instantActions",
                });
                if leaf == Leaf::Instant {
                    self.book.clear_instant_warnings();
                }
                let leaf = topic.rsplit('/').next().unwrap_or_default().to_string();
                self.invalid(msg::Invalid {
                    why: msg::oversized(&topic, len),
                    references: vec![("topic".into(), leaf)],
                });
                self.publish(true);
            }
            Inbox::Instant(bytes) => {
                let topic = self.cfg.me.topic("instantActions");
                self.book.clear_instant_warnings();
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
                let result = steps::result_of(&a, &summary, trace_events.as_deref());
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
        // Stopped: a cancel asked for during the step ends the order now.
        for (id, why) in std::mem::take(&mut self.cancelling) {
            self.book.cancel(&why);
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
                self.carrying = None;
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
        // While a step runs the session holds the instrument: the state shows it from here.
        self.carrying.clone_from(&p.held);
        // Pacing: the mission's time at `speed` × the wall clock, reading the inbox meanwhile.
        if self.cfg.speed.is_finite() && self.cfg.speed > 0.0 {
            let due = self.wall0 + crate::bt::seconds(p.t / self.cfg.speed);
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
            v.insert("velocity".into(), report::velocity(self.velocity));
            self.bus.publish("visualization", v, false);
            self.shown_at = Instant::now();
        }
        let body = report::state(
            &self.book,
            &report::Standing {
                held: self.held.as_ref().or(self.carrying.as_ref()),
                driving: self.driving,
                paused: self.paused,
            },
        );
        let said = Value::Object(body.clone()).to_string();
        if now || said != self.said || self.said_at.elapsed() >= STATE_EVERY {
            let mut body = body;
            body.insert("agvPosition".into(), self.position());
            body.insert("velocity".into(), report::velocity(self.velocity));
            self.bus.publish("state", body, false);
            self.said = said;
            self.said_at = Instant::now();
        }
    }

    fn position(&self) -> Value {
        report::position(&self.cfg.ward, self.pose, self.since_fix_m)
    }

    /// The factsheet (§6.15), from the robot's geometry and the actions errand has.
    fn factsheet(&self) {
        self.bus.publish(
            "factsheet",
            factsheet(
                &self.cfg.ward,
                &self.geometry,
                self.cfg.accel_mps2,
                &self.cfg.missions,
            ),
            true,
        );
    }
}

#[cfg(test)]
mod tests;
