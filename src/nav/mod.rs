//! Navigation: dead reckoning from wheel encoders and the heading sensor, jump point search (optimal, as A*) on the ward's
//! inflated map, pure-pursuit path following, and avoidance — slow down and stop before what the
//! ultrasonic sensors see, mark it on a local costmap, replan around it, go on; give up with a
//! reason after a timeout or when no path remains.
//!
//! Everything here reads the robot only through `robot::Robot`, so it runs unchanged on the
//! simulator and on the real robot.

mod avoid;
mod odometry;
mod pursuit;

use std::sync::Arc;

use crate::plan::{Algorithm, Cell, Passable, Planner};
use crate::robot::Robot;
use crate::world::Ward;
use odometry::MATCH_EVERY;

pub use odometry::Odometry;
pub use pursuit::{Limits, NavStep, Navigator};

/// Tunables of path following and avoidance.
#[derive(Debug, Clone)]
pub struct NavConfig {
    /// Cruise speed, m/s.
    pub cruise_mps: f64,
    /// Pure-pursuit lookahead, metres.
    pub lookahead_m: f64,
    /// Arrival: distance to the goal (estimated), metres.
    pub goal_tolerance_m: f64,
    /// Arrival: heading error, radians.
    pub heading_tolerance: f64,
    /// Stop when something is this close ahead (from the robot's rim), metres.
    pub stop_m: f64,
    /// Slow down from this distance ahead, metres.
    pub slow_m: f64,
    /// Extra clearance planned around walls beyond the robot's radius, metres.
    pub margin_m: f64,
    /// Obstacles met are forgotten after this long (people and carts move), seconds.
    pub forget_s: f64,
    /// An echo this much nearer than the map explains is an obstacle the map does not have, m.
    pub unexplained_m: f64,
}

impl Default for NavConfig {
    fn default() -> Self {
        NavConfig {
            cruise_mps: 0.5,
            lookahead_m: 0.35,
            goal_tolerance_m: 0.08,
            heading_tolerance: 0.1,
            stop_m: 0.35,
            slow_m: 1.2,
            margin_m: 0.15,
            forget_s: 10.0,
            unexplained_m: 0.2,
        }
    }
}

/// What navigation did, for the run's summary and pictures.
#[derive(Debug, Clone, Default)]
pub struct NavLog {
    /// Every path planned (metres), in order.
    pub plans: Vec<Vec<(f64, f64)>>,
    /// Where the sonars saw obstacles that stopped the robot.
    pub hits: Vec<(f64, f64)>,
    /// Replans after meeting an obstacle.
    pub replans: u32,
    /// Times the robot had to stop for something in its way.
    pub obstacles_met: u32,
    /// The estimated trajectory, one point a tick: (t, x, y).
    pub estimate: Vec<(f64, f64, f64)>,
    /// Distance left along the current navigation's path, while one runs.
    pub distance_left: Option<f64>,
    /// Corrections of the estimate against the walls at a goal: when, and by how much (m).
    pub fixes: Vec<(f64, [f64; 2])>,
}

/// The ward as navigation sees it around the robot: the ward, the dead-reckoned pose and the
/// costmap state that avoidance keeps between ticks. The robot itself is not here: each step
/// is given it (`RobotWorld` holds both, side by side).
pub struct Navigation {
    /// The ward it is in.
    pub ward: Arc<Ward>,
    /// Dead reckoning: the estimated pose, from the encoders and the heading, corrected by walls.
    pub odometry: Odometry,
    /// Tunables.
    pub config: NavConfig,
    /// What navigation did.
    pub log: NavLog,
    /// Obstacles met and when: marked on the costmap until forgotten.
    marks: Vec<(Cell, f64)>,
    /// The ward's map inflated by radius + margin: where paths go.
    roomy: Passable,
    /// The ward's map inflated by radius + 8 cm: where the robot may ever be; the
    /// last check before each motion command.
    safe: Passable,
    planner: Planner,
    /// This tick's echoes the map does not explain.
    echoes: Vec<(usize, f64)>,
    /// The map's clearance field, for casting the echoes the map explains.
    clearance: crate::world::Clearance,
    /// The ranges the map explains along each sonar's rays, for the estimated pose whose bits
    /// are first (`None`: not cast yet): the same while the estimate stands still.
    expected: ([u64; 3], Vec<Option<avoid::Cast>>),
    /// Each sonar's ray that explained its last echo: tried first for the next.
    explainer: Vec<usize>,
    /// The directions, in the robot's frame, of the three points the footprint's sweep checks
    /// on each sonar's cone, for the sonars whose angle and cone bits are first.
    sweep_dirs: (Vec<u64>, Vec<(f64, f64)>),
    ticks: u64,
}

impl Navigation {
    /// The location the robot believes it stands at (within 0.5 m of its pose), if any.
    pub fn location_here(&self) -> Option<&crate::world::Location> {
        let p = self.odometry.pose();
        self.ward.location_near(p[0], p[1], 0.5)
    }

    /// The robot in the ward, its dead reckoning starting at `start`.
    pub fn new<R: Robot + ?Sized>(robot: &R, ward: Arc<Ward>, start: [f64; 3]) -> Self {
        let config = NavConfig::default();
        let roomy = ward.map.passable(ward.radius_m + config.margin_m);
        let safe = ward.map.passable(ward.radius_m + 0.08);
        let odometry = Odometry::new(start, robot);
        let clearance = ward.map.clearance();
        Navigation {
            ward,
            odometry,
            config,
            log: NavLog::default(),
            marks: Vec::new(),
            roomy,
            safe,
            planner: Planner::new(),
            echoes: Vec::new(),
            clearance,
            expected: ([0; 3], Vec::new()),
            explainer: Vec::new(),
            sweep_dirs: (Vec::new(), Vec::new()),
            ticks: 0,
        }
    }

    /// Reads the sensors once per tick (the control loop calls it).
    pub fn sense<R: Robot + ?Sized>(&mut self, robot: &R, now: f64) {
        self.odometry.update(robot);
        self.ticks += 1;
        if self.ticks.is_multiple_of(MATCH_EVERY) {
            self.correct_from_walls(robot);
        }
        let p = self.odometry.pose();
        self.log.estimate.push((now, p[0], p[1]));
        self.echoes = self.find_unexplained_echoes(robot);
    }

    /// A path from the estimated pose to `goal` on the costmap (ward + obstacles met), with the
    /// margin when there is room for it.
    pub(super) fn plan_to(
        &mut self,
        goal: (f64, f64),
        now: f64,
    ) -> Result<Vec<(f64, f64)>, String> {
        let map = &self.ward.map;
        self.marks.retain(|(_, t)| now - t < self.config.forget_s);
        let cells: Vec<Cell> = self.marks.iter().map(|(c, _)| *c).collect();
        let r_cells = self.ward.radius_m / map.resolution;
        let p = self.odometry.pose();
        let from = map
            .cell_at(p[0], p[1])
            .ok_or("the robot believes it is off the map")?;
        let to = map
            .cell_at(goal.0, goal.1)
            .ok_or("the goal is off the map")?;
        let mut last = String::new();
        for base in [&self.roomy, &self.ward.passable] {
            let grid = base.with_blocked(&cells, r_cells + 1.0);
            let Some(start) = grid.nearest_free(from, 12) else {
                last = "the robot is boxed in".into();
                continue;
            };
            match self.planner.plan(&grid, start, to, Algorithm::Jps) {
                Ok(path) => {
                    let mut pts: Vec<(f64, f64)> = path
                        .cells
                        .iter()
                        .step_by(4)
                        .map(|&c| map.centre(c))
                        .collect();
                    pts.push(goal);
                    self.log.plans.push(pts.clone());
                    return Ok(pts);
                }
                Err(e) => last = e.to_string(),
            }
        }
        Err(last)
    }
}

/// A side echo nearer than this pushes the robot away from it, metres.
const SIDE_M: f64 = 0.1;

/// Anything — a wall included — this close ahead stops forward motion, metres.
const BUMPER_M: f64 = 0.06;

/// Seconds without getting nearer the goal at all after which `navigate` gives up, three times over
/// (or its `wait:`, if longer): the way keeps opening and closing.
const NO_PROGRESS_S: f64 = 60.0;
