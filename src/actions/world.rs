//! The world robot actions act on: the robot in the ward as navigation keeps it, and what the
//! gripper holds and has done. The session's control loop owns it between ticks.

use std::sync::Arc;

use crate::grip::GripState;
use crate::grip::OnHalt;
use crate::nav::Navigation;
use crate::robot::Robot;
use crate::world::Ward;

/// The robot, the ward, and errand's own account of them.
pub struct RobotWorld<R: Robot> {
    /// The robot (simulated or real).
    pub robot: R,
    /// The ward, the dead-reckoned pose and the costmap.
    pub nav: Navigation,
    /// What the gripper holds and has done.
    pub grip: GripState,
    /// The mission's policy for a held instrument when a node is halted: `place` and `release`
    /// halted mid-way keep holding unless it is [`OnHalt::Release`].
    pub on_halt: OnHalt,
    /// The tray camera's last picture and where it was taken (`identify` keeps it): what the
    /// gripper camera's look before a pick is registered on.
    pub tray_shot: Option<TrayShot>,
}

/// A picture of the tray at a location.
pub struct TrayShot {
    /// Where the robot stood.
    pub location: String,
    /// The picture.
    pub picture: Arc<image::GrayImage>,
    /// What identify found in it (where each instrument lay, for the gripper camera's check of
    /// what the magnet took).
    pub found: Arc<Vec<crate::vision::identify::Found>>,
}

impl<R: Robot> RobotWorld<R> {
    /// The robot in the ward, its dead reckoning starting at `start`, holding nothing.
    pub fn new(robot: R, ward: Arc<Ward>, start: [f64; 3]) -> Self {
        RobotWorld {
            nav: Navigation::new(&robot, ward, start),
            robot,
            grip: GripState::default(),
            on_halt: OnHalt::Hold,
            tray_shot: None,
        }
    }
}
