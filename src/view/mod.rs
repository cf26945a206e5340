//! What a person watches while a mission runs, or a recorded run replays: the state folded from
//! trace events ([`View::apply`]), and its drawing as a full-screen terminal view ([`draw`]).
//!
//! A live run and a replay show the same thing because both are made of the same events: the
//! session writes them into the trace as they happen, a live view reads them from the trace's
//! channel, a replay from the file. The view never asks the robot anything.

mod draw;

use std::collections::{HashMap, VecDeque};

pub use draw::{Footer, draw};

use crate::robot::truth::Shape;
use crate::trace::Event;
use crate::world::Ward;

/// How many log lines the view keeps.
const LOG_LINES: usize = 500;

/// A node of the tree as the view shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Its path.
    pub path: String,
    /// Its name (`name:`), else its type.
    pub label: String,
    /// Its depth below the root.
    pub depth: usize,
    /// Its status: `idle`, `running`, `success`, `failure`, `skipped`.
    pub status: String,
    /// When it entered that status (mission time).
    pub since: f64,
    /// Why it failed, when it did.
    pub reason: Option<String>,
}

/// Everything the view shows, as of mission time [`View::t`].
#[derive(Debug, Clone, Default)]
pub struct View {
    /// The mission's name.
    pub mission: String,
    /// Mission time of the latest event.
    pub t: f64,
    /// The tree, depth first.
    pub rows: Vec<Row>,
    index: HashMap<String, usize>,
    /// The root scope's variables, as text.
    pub blackboard: Vec<(String, String)>,
    /// The estimated pose.
    pub estimate: Option<[f64; 3]>,
    /// The true pose (dry runs).
    pub truth: Option<[f64; 3]>,
    /// The estimated trajectory.
    pub estimate_trail: Vec<(f64, f64)>,
    /// The true trajectory.
    pub true_trail: Vec<(f64, f64)>,
    /// The latest planned path.
    pub plan: Vec<(f64, f64)>,
    /// The latest sonar ranges (metres; `None`: no echo).
    pub sonar: Vec<Option<f64>>,
    /// The sonars' directions (radians, left positive).
    pub sonar_angles: Vec<f64>,
    /// The robot's radius.
    pub radius_m: f64,
    /// Obstacles the sonars marked on the costmap.
    pub hits: Vec<(f64, f64)>,
    /// The scenario's obstacles that appeared (dry runs).
    pub obstacles: Vec<Shape>,
    /// The last `identify` result: what was seen, what lies on what, the pick.
    pub identify: Option<serde_json::Value>,
    /// Log lines, prints and action notes, newest last: (time, node, text).
    pub log: VecDeque<(f64, String, String)>,
    /// How the run ended, once it has: the root's status and the failure's node and reason.
    pub outcome: Option<Outcome>,
    /// A server's side (`serve --live`), once it has said anything.
    pub serving: Option<Serving>,
}

/// What a server (`errand serve`) shows beside the mission it runs: the lines heard and said on
/// its request port, and the queue.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Serving {
    /// (clock `HH:MM:SS` UTC, `<` heard or `>` said, the line), newest last.
    pub lines: VecDeque<(String, char, String)>,
    /// Requests waiting.
    pub waiting: u64,
    /// The request running (`#id FETCH …`).
    pub running: Option<String>,
    /// Requests done.
    pub done: u64,
    /// Requests failed.
    pub failed: u64,
    /// Why waiting requests do not run.
    pub blocked: Option<String>,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// `success` or `failure`.
    pub status: String,
    /// The node whose failure ended the run, and why.
    pub failure: Option<(String, String)>,
    /// How it came to fail, first cause to last, when there was a chain (the `end` event's).
    pub because: Option<String>,
}

impl View {
    /// An empty view.
    pub fn new() -> Self {
        View {
            radius_m: 0.25,
            ..View::default()
        }
    }

    /// The view after `events`, in order.
    pub fn of(events: &[Event]) -> Self {
        let mut v = View::new();
        for e in events {
            v.apply(e);
        }
        v
    }

    /// Takes one event in.
    pub fn apply(&mut self, e: &Event) {
        self.t = self.t.max(e.t);
        let data = e.data.as_ref();
        match e.event.as_str() {
            "start" => {
                if let Some(d) = data {
                    self.start(d);
                }
            }
            "status" | "halted" => self.status(e),
            "log" | "print" | "action" => {
                if let Some(text) = &e.text {
                    self.say(e.t, &e.path, text);
                }
            }
            "pose" => {
                let Some(d) = data else { return };
                if let Some(p) = d.get("estimate").and_then(pose) {
                    self.estimate = Some(p);
                    self.estimate_trail.push((p[0], p[1]));
                }
                if let Some(p) = d.get("true").and_then(pose) {
                    self.truth = Some(p);
                    self.true_trail.push((p[0], p[1]));
                }
                if let Some(s) = d.get("sonar").and_then(|s| s.as_array()) {
                    self.sonar = s.iter().map(|r| r.as_f64()).collect();
                }
            }
            "plan" => {
                if let Some(a) = data.and_then(|d| d.as_array()) {
                    self.plan = a.iter().filter_map(point).collect();
                }
            }
            "hit" => self.hits.extend(data.and_then(point)),
            "obstacle" => self.obstacles.extend(data.and_then(shape)),
            "blackboard" => {
                if let Some(m) = data.and_then(|d| d.as_object()) {
                    self.blackboard = m
                        .iter()
                        .map(|(k, v)| (k.clone(), v.as_str().unwrap_or_default().to_string()))
                        .collect();
                }
            }
            "identify" => self.identify = data.cloned(),
            "serve" => {
                let Some(d) = data else { return };
                let text = |k: &str| d.get(k).and_then(|v| v.as_str()).unwrap_or_default();
                let serving = self.serving.get_or_insert_with(Serving::default);
                if serving.lines.len() == LOG_LINES {
                    serving.lines.pop_front();
                }
                serving.lines.push_back((
                    text("clock").to_string(),
                    text("dir").chars().next().unwrap_or('>'),
                    text("line").to_string(),
                ));
            }
            "queue" => {
                let Some(d) = data else { return };
                let serving = self.serving.get_or_insert_with(Serving::default);
                let n = |k: &str| d.get(k).and_then(|v| v.as_u64()).unwrap_or(0);
                let text = |k: &str| d.get(k).and_then(|v| v.as_str()).map(str::to_string);
                serving.waiting = n("waiting");
                serving.done = n("done");
                serving.failed = n("failed");
                serving.running = text("running");
                serving.blocked = text("blocked");
            }
            "end" => {
                let Some(d) = data else { return };
                let text = |k: &str| d.get(k).and_then(|v| v.as_str()).map(str::to_string);
                self.outcome = Some(Outcome {
                    status: text("status").unwrap_or_else(|| "failure".into()),
                    failure: text("failed_node").zip(text("reason")),
                    because: text("because"),
                });
            }
            _ => {}
        }
    }

    fn start(&mut self, d: &serde_json::Value) {
        // A server runs one mission after another: each starts on a clean view, the log and
        // the server's side kept.
        let log = std::mem::take(&mut self.log);
        let serving = self.serving.take();
        let had_run = !self.rows.is_empty();
        *self = View {
            log,
            serving,
            ..View::new()
        };
        self.mission = d
            .get("mission")
            .and_then(|m| m.as_str())
            .unwrap_or_default()
            .to_string();
        self.rows.clear();
        self.index.clear();
        for n in d
            .get("nodes")
            .and_then(|n| n.as_array())
            .into_iter()
            .flatten()
        {
            let text = |k: &str| n.get(k).and_then(|v| v.as_str()).map(str::to_string);
            let Some(path) = text("path") else { continue };
            let label = text("name")
                .or_else(|| text("type"))
                .unwrap_or_else(|| path.clone());
            let depth = n.get("depth").and_then(|d| d.as_u64()).unwrap_or(0) as usize;
            self.index.insert(path.clone(), self.rows.len());
            self.rows.push(Row {
                path,
                label,
                depth,
                status: "idle".into(),
                since: 0.0,
                reason: None,
            });
        }
        if had_run {
            let line = format!("── mission `{}` starts", self.mission);
            self.say(0.0, "", &line);
        }
        if let Some(r) = d.get("robot") {
            if let Some(radius) = r.get("radius_m").and_then(|v| v.as_f64()) {
                self.radius_m = radius;
            }
            if let Some(a) = r.get("sonars").and_then(|v| v.as_array()) {
                self.sonar_angles = a.iter().filter_map(|v| v.as_f64()).collect();
            }
        }
    }

    fn status(&mut self, e: &Event) {
        let to = e.to.clone().unwrap_or_else(|| "idle".into());
        let i = match self.index.get(&e.path) {
            Some(&i) => i,
            None => {
                // A trace without a `start` event (written before it existed): rows in the
                // order nodes first change, their depth from the path.
                let depth = e.path.matches('/').count();
                let label = e
                    .path
                    .rsplit('/')
                    .next()
                    .unwrap_or_default()
                    .split('[')
                    .next()
                    .unwrap_or_default()
                    .to_string();
                self.index.insert(e.path.clone(), self.rows.len());
                self.rows.push(Row {
                    path: e.path.clone(),
                    label,
                    depth,
                    status: "idle".into(),
                    since: 0.0,
                    reason: None,
                });
                self.rows.len() - 1
            }
        };
        let root = i == 0 || !e.path.contains('/');
        if let Some(row) = self.rows.get_mut(i) {
            row.status.clone_from(&to);
            row.since = e.t;
            row.reason = e.reason.clone();
        }
        if to == "failure"
            && let Some(reason) = &e.reason
            && !root
            && self.outcome.is_none()
        {
            self.say(e.t, &e.path, &format!("failed: {reason}"));
        }
        if root {
            self.outcome = match to.as_str() {
                "success" | "skipped" => Some(Outcome {
                    status: "success".into(),
                    failure: None,
                    because: None,
                }),
                "failure" => Some(Outcome {
                    status: "failure".into(),
                    failure: self.last_failure(),
                    because: None,
                }),
                _ => None,
            };
        }
    }

    /// The leaf failure that ended the run: the latest failure with a reason (the executor's
    /// rule: the run's failure is the latest leaf failure before the root failed).
    fn last_failure(&self) -> Option<(String, String)> {
        self.rows
            .iter()
            .filter(|r| r.status == "failure" && r.reason.is_some())
            .max_by(|a, b| a.since.total_cmp(&b.since))
            .map(|r| (r.path.clone(), r.reason.clone().unwrap_or_default()))
    }

    fn say(&mut self, t: f64, path: &str, text: &str) {
        if self.log.len() == LOG_LINES {
            self.log.pop_front();
        }
        self.log.push_back((t, path.to_string(), text.to_string()));
    }

    /// The row of the deepest running node, if one runs.
    pub fn running_row(&self) -> Option<usize> {
        self.rows.iter().rposition(|r| r.status == "running")
    }
}

fn point(v: &serde_json::Value) -> Option<(f64, f64)> {
    Some((v.get(0)?.as_f64()?, v.get(1)?.as_f64()?))
}

fn pose(v: &serde_json::Value) -> Option<[f64; 3]> {
    Some([
        v.get(0)?.as_f64()?,
        v.get(1)?.as_f64()?,
        v.get(2)?.as_f64()?,
    ])
}

/// A `obstacle` event's shape.
pub fn shape(d: &serde_json::Value) -> Option<Shape> {
    let nums = |v: &serde_json::Value| -> Option<Vec<f64>> {
        v.as_array()?.iter().map(|x| x.as_f64()).collect()
    };
    if let Some(c) = d.get("circle").and_then(nums)
        && let [x, y, r] = c[..]
    {
        return Some(Shape::Circle { x, y, r });
    }
    if let Some(c) = d.get("rect").and_then(nums)
        && let [x0, y0, x1, y1] = c[..]
    {
        return Some(Shape::Rect { x0, y0, x1, y1 });
    }
    None
}

/// The ward as the map panel draws it: wall cells as points, the map's bounds, the locations.
#[derive(Debug, Clone, Default)]
pub struct Backdrop {
    /// Occupied cells' centres (metres), at most [`MAX_WALL_POINTS`] of them.
    pub walls: Vec<(f64, f64)>,
    /// `[x0, x1]`, `[y0, y1]` in metres.
    pub bounds: ([f64; 2], [f64; 2]),
    /// Location names and where they are.
    pub locations: Vec<(String, f64, f64)>,
}

/// Enough points to draw any map at a terminal's resolution.
pub const MAX_WALL_POINTS: usize = 40_000;

impl Backdrop {
    /// The ward's map and locations.
    pub fn of(ward: &Ward) -> Self {
        let map = &ward.map;
        let cells = (map.width as usize) * (map.height as usize);
        // Every `step`-th row and column of a big map: still far finer than the terminal.
        let mut step = 1u32;
        while cells / ((step * step) as usize) > MAX_WALL_POINTS * 4 {
            step += 1;
        }
        let mut walls = Vec::new();
        for r in (0..map.height).step_by(step as usize) {
            for c in (0..map.width).step_by(step as usize) {
                if map.get((c, r)) >= 50 {
                    walls.push(map.centre((c, r)));
                }
            }
        }
        if walls.len() > MAX_WALL_POINTS {
            let keep = walls.len().div_ceil(MAX_WALL_POINTS);
            walls = walls.into_iter().step_by(keep).collect();
        }
        let (a, b) = (
            map.centre((0, map.height.saturating_sub(1))),
            map.centre((map.width.saturating_sub(1), 0)),
        );
        let half = map.resolution / 2.0;
        Backdrop {
            walls,
            bounds: ([a.0 - half, b.0 + half], [a.1 - half, b.1 + half]),
            locations: ward
                .locations
                .iter()
                .map(|l| (l.name.clone(), l.pose[0], l.pose[1]))
                .collect(),
        }
    }
}
