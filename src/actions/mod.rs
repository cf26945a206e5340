//! The robot actions a mission can use, declared with their arguments and outputs.
//!
//! This is the registry's robot half: `check` validates missions against these signatures, and
//! `tree --format btcpp` declares them as ports. Their behaviour lives in `nav`, `vision` and
//! `grip` and reaches the robot only through the `Robot` trait; an action declared here without an
//! implementation in this build makes `errand run` refuse the mission with the action's name.

use crate::bt::{ActionSpec, ArgType, Registry, ValueType};

mod circles;
mod grip;
mod handeye;
mod identify;
mod navigate;
mod servo;
pub mod target;
mod verify;
mod world;

use circles::DetectCircles;
use grip::{Pick, Place, ReleaseNow, Verify};
use identify::Identify;
use navigate::Navigate;
use servo::Align;
pub use world::RobotWorld;

pub(super) const LOCATION: ArgType = ArgType::Value(crate::world::types::LOCATION);
pub(super) const WHERE: ArgType = ArgType::Value(crate::world::types::PLACE);
pub(super) const DURATION: ArgType = ArgType::Value(ValueType::Duration);
pub(super) const FLOAT: ArgType = ArgType::Value(ValueType::Float);
pub(super) const ITEM: ArgType = ArgType::Value(crate::world::types::ITEM);
pub(super) const TEXT: ArgType = ArgType::Value(ValueType::Text);

/// Every robot action, in the order of the reference.
pub const ROBOT_ACTIONS: &[ActionSpec] = &[
    navigate::NAVIGATE,
    navigate::DOCK,
    identify::IDENTIFY,
    grip::PICK,
    grip::PLACE,
    grip::DELIVER,
    grip::SET_ASIDE,
    grip::RELEASE,
    grip::VERIFY,
    servo::ALIGN,
    circles::DETECT_CIRCLES,
];

/// A registry with every robot action declared (signatures only).
pub fn declared<W>() -> Registry<W> {
    let mut r = Registry::new();
    for spec in ROBOT_ACTIONS {
        r.declare(*spec);
    }
    r
}

/// The registry for a robot in a ward: every robot action declared, the ones this build can run
/// implemented (`navigate`, `dock`, `identify`, `pick`, `place`, `deliver`, `set_aside`, `release`,
/// `verify`, `align`, `detect_circles`).
pub fn for_robot<R: crate::robot::Robot + 'static>() -> Registry<RobotWorld<R>> {
    let mut r = declared();
    r.register(
        navigate::NAVIGATE,
        Box::new(|| {
            Box::new(Navigate {
                nav: None,
                to_dock: false,
            })
        }),
    );
    r.register(identify::IDENTIFY, Box::new(|| Box::new(Identify)));
    r.register(
        grip::PICK,
        Box::new(|| {
            Box::new(Pick {
                man: None,
                attempt: 0,
                target: None,
                hangs: None,
            })
        }),
    );
    r.register(
        grip::PLACE,
        Box::new(|| {
            Box::new(Place {
                man: None,
                deliver: false,
                aside: false,
                to: Default::default(),
                reason: None,
            })
        }),
    );
    r.register(
        grip::DELIVER,
        Box::new(|| {
            Box::new(Place {
                man: None,
                deliver: true,
                aside: false,
                to: Default::default(),
                reason: None,
            })
        }),
    );
    r.register(
        grip::SET_ASIDE,
        Box::new(|| {
            Box::new(Place {
                man: None,
                deliver: false,
                aside: true,
                to: Default::default(),
                reason: None,
            })
        }),
    );
    r.register(grip::RELEASE, Box::new(|| Box::new(ReleaseNow(None))));
    r.register(grip::VERIFY, Box::new(|| Box::new(Verify)));
    r.register(servo::ALIGN, Box::new(|| Box::new(Align::default())));
    r.register(
        circles::DETECT_CIRCLES,
        Box::new(|| Box::new(DetectCircles)),
    );
    r.register(
        navigate::DOCK,
        Box::new(|| {
            Box::new(Navigate {
                nav: None,
                to_dock: true,
            })
        }),
    );
    r
}
