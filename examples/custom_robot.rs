//! Embedding errand: a robot backend of your own behind the `Robot` trait, driven by errand's
//! navigation unchanged.
//!
//!     cargo run --example custom_robot
//!
//! `IdealRobot` is a kinematic robot without slip, noise or sonars, on the demo ward: the
//! smallest real backend. A hardware backend implements the same six methods over its link.

use std::f64::consts::PI;
use std::sync::Arc;
use std::time::Duration;

use errand::actions::RobotWorld;
use errand::bt::{Executor, Status};
use errand::robot::{Geometry, Robot, RobotError};
use errand::script::ScriptEngine;
use errand::world::Ward;

struct IdealRobot {
    geometry: Geometry,
    pose: [f64; 3],
    wheels: (f64, f64),
    ticks: (f64, f64),
}

impl Robot for IdealRobot {
    fn geometry(&self) -> &Geometry {
        &self.geometry
    }
    fn set_wheels(&mut self, left_mps: f64, right_mps: f64) {
        let m = self.geometry.max_speed_mps;
        self.wheels = (left_mps.clamp(-m, m), right_mps.clamp(-m, m));
    }
    fn encoders(&self) -> (i64, i64) {
        (self.ticks.0 as i64, self.ticks.1 as i64)
    }
    fn heading(&self) -> f64 {
        self.pose[2]
    }
    fn ultrasonic(&self) -> Vec<Option<f64>> {
        vec![None; self.geometry.sonars.len()]
    }
    fn advance(&mut self, dt: Duration) {
        let dt = dt.as_secs_f64();
        let (l, r) = (self.wheels.0 * dt, self.wheels.1 * dt);
        let per_tick = self.geometry.metres_per_tick();
        self.ticks.0 += l / per_tick;
        self.ticks.1 += r / per_tick;
        let th = self.pose[2] + (r - l) / self.geometry.wheel_base_m / 2.0;
        self.pose[0] += (l + r) / 2.0 * th.cos();
        self.pose[1] += (l + r) / 2.0 * th.sin();
        self.pose[2] =
            (self.pose[2] + (r - l) / self.geometry.wheel_base_m + PI).rem_euclid(2.0 * PI) - PI;
    }
    fn fault(&mut self) -> Option<RobotError> {
        None
    }
}

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let ward = Arc::new(Ward::load(&root.join("locations.yaml")).expect("the demo ward"));
    let start = ward.location(&ward.dock).expect("a dock").pose;
    let robot = IdealRobot {
        geometry: Geometry::default(),
        pose: start,
        wheels: (0.0, 0.0),
        ticks: (0.0, 0.0),
    };
    let registry = errand::actions::for_robot::<IdealRobot>();
    let mission = "mission: to_or_2\ntree:\n  sequence:\n    - navigate: or_2\n    - dock: {}\n";
    let tree =
        errand::mission::load_text("to_or_2.yaml", mission, &registry.specs()).expect("checks");
    let engine = ScriptEngine::default();
    let world = RobotWorld::new(robot, ward, start);
    let period = Duration::from_millis(50);
    let mut ex = Executor::new(&tree, &registry, &engine, world)
        .expect("navigate and dock run")
        .with_period(period);
    let outcome = ex.run_with(Duration::from_secs(600), |ex| {
        let now = ex.now().as_secs_f64();
        let w = ex.world_mut();
        w.robot.advance(period);
        w.nav.sense(&w.robot, now);
    });
    let p = ex.world().robot.pose;
    println!(
        "{:?} after {:.1} s, the robot at ({:.2}, {:.2})",
        outcome.status,
        outcome.time.as_secs_f64(),
        p[0],
        p[1]
    );
    assert_eq!(outcome.status, Status::Success);
}
