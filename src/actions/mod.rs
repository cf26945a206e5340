//! The robot actions a mission can use, declared with their arguments and outputs.
//!
//! This is the registry's robot half: `check` validates missions against these signatures, and
//! `tree --format btcpp` declares them as ports. Their behaviour lives in `nav`, `vision` and
//! `grip` and reaches the robot only through the `Robot` trait; an action declared here without an
//! implementation in this build makes `errand run` refuse the mission with the action's name.

use crate::bt::{ActionSpec, ArgSpec, ArgType, OutputSpec, Registry, ValueType};

mod grip;
mod identify;
mod navigate;
mod servo;
mod world;

use grip::{Pick, Place, ReleaseNow};
use identify::Identify;
use navigate::Navigate;
use servo::{Align, DetectCircles};
pub use world::RobotWorld;

const LOCATION: ArgType = ArgType::Value(ValueType::Location);
const PLACE: ArgType = ArgType::Value(ValueType::Place);
const DURATION: ArgType = ArgType::Value(ValueType::Duration);
const FLOAT: ArgType = ArgType::Value(ValueType::Float);
const ITEM: ArgType = ArgType::Value(ValueType::Item);
const TEXT: ArgType = ArgType::Value(ValueType::Text);

/// Every robot action, in the order of the reference.
pub const ROBOT_ACTIONS: &[ActionSpec] = &[
    ActionSpec {
        name: "navigate",
        doc: "Plans with A* from the dead-reckoned pose to the location and follows the path, stopping for and replanning around obstacles the ultrasonic sensors see. Succeeds within tolerance of the goal; fails when no path is left or the time is up.",
        args: &[
            ArgSpec::required(
                "to",
                PLACE,
                "where to go: a name from the location library, or a pose [x, y, theta]",
            ),
            ArgSpec::optional("timeout", DURATION, "10min", "give up after this long"),
            ArgSpec::optional("speed", FLOAT, "0.5", "cruise speed, m/s"),
        ],
        outputs: &[],
        shorthand: Some("to"),
    },
    ActionSpec {
        name: "dock",
        doc: "Navigates to the robot's dock (`robot.dock` in the location library) and docks.",
        args: &[ArgSpec::optional(
            "timeout",
            DURATION,
            "10min",
            "give up after this long",
        )],
        outputs: &[],
        shorthand: None,
    },
    ActionSpec {
        name: "identify",
        doc: "Captures the tray, reads every DataMatrix code, estimates poses, reasons about occlusion and chooses an instrument that nothing lies on, with its pick point. Fails with the reason (e.g. \"occluded by X, Y\") when nothing pickable is seen.",
        args: &[
            ArgSpec::maybe(
                "item",
                ITEM,
                "the instrument wanted; any pickable one when not given",
            ),
            ArgSpec::maybe(
                "kind",
                TEXT,
                "only instruments of this kind (scissors, forceps, ...)",
            ),
            ArgSpec::maybe(
                "on_kind",
                TEXT,
                "only instruments lying on instruments of this kind (to dig one out), as `on` does for one instrument",
            ),
            ArgSpec::maybe(
                "on",
                ITEM,
                "only instruments lying on this one (to dig it out); when its code is hidden, those lying on unidentified parts of the pile",
            ),
        ],
        outputs: &[
            OutputSpec {
                name: "target",
                ty: ValueType::Any,
                doc: "the chosen instrument: id, kind, pick point in the robot frame",
            },
            OutputSpec {
                name: "seen",
                ty: ValueType::Int,
                doc: "how many instruments the camera saw (written even when identify fails: 0 is an empty tray)",
            },
        ],
        shorthand: Some("item"),
    },
    ActionSpec {
        name: "pick",
        doc: "Picks the identified `target` with the electromagnetic gripper: above the point at the approach height, down until contact force, energize at the instrument's calibrated current, lift, verify by load cell. Retries the same instrument, then fails so identify moves on.",
        args: &[
            ArgSpec::optional(
                "attempts",
                ArgType::Count,
                "2",
                "tries on the same instrument",
            ),
            ArgSpec::optional(
                "approach",
                FLOAT,
                "0.08",
                "height above the pick point before descending, m",
            ),
        ],
        outputs: &[OutputSpec {
            name: "held",
            ty: ValueType::Item,
            doc: "the instrument in the gripper",
        }],
        shorthand: None,
    },
    ActionSpec {
        name: "place",
        doc: "Puts the held instrument down here (a staging area or a bin) and releases it with the demagnetizing waveform.",
        args: &[ArgSpec::maybe(
            "bin",
            TEXT,
            "the bin to place into; the one for the instrument's kind when not given",
        )],
        outputs: &[],
        shorthand: Some("bin"),
    },
    ActionSpec {
        name: "deliver",
        doc: "Places the held instrument in the destination's bin for its kind and releases it with the demagnetizing waveform. The robot must be at the destination (navigate there first).",
        args: &[
            ArgSpec::required("at", LOCATION, "the destination"),
            ArgSpec::maybe(
                "bin",
                TEXT,
                "the bin; the one for the instrument's kind when not given",
            ),
        ],
        outputs: &[],
        shorthand: Some("at"),
    },
    ActionSpec {
        name: "release",
        doc: "Releases whatever the gripper holds, with the demagnetizing waveform I = I0·e^(−t)·cos(ωt).",
        args: &[],
        outputs: &[],
        shorthand: None,
    },
    ActionSpec {
        name: "align",
        doc: "Visual servoing: moves the gripper camera until the target's code corners reach where they must be seen from above its pick point (v = −λ L⁺ e with the point interaction matrix, or the seed's set-based law with `mode: set`; translation only), then corrects the target's pick point. Fails on divergence, a lost code or timeout.",
        args: &[
            ArgSpec::optional("gain", FLOAT, "2.0", "λ of the control law, 1/s"),
            ArgSpec::optional(
                "mode",
                ArgType::Choice(&["ibvs", "set"]),
                "ibvs",
                "`ibvs`: v = −λ L⁺ e, corner to corner; `set`: the seed's set-based (non-vector space) law, the corners as a set, no corner paired with its desired one",
            ),
            ArgSpec::optional(
                "tolerance",
                FLOAT,
                "0.005",
                "feature error (normalised image units, 4 corners) at which it has converged",
            ),
            ArgSpec::optional(
                "height",
                FLOAT,
                "0.08",
                "the gripper's height above the pick point, m",
            ),
            ArgSpec::optional("timeout", DURATION, "10s", "give up after this long"),
        ],
        outputs: &[OutputSpec {
            name: "target",
            ty: ValueType::Any,
            doc: "the target, its pick point corrected to where the gripper camera saw its code",
        }],
        shorthand: None,
    },
    ActionSpec {
        name: "detect_circles",
        doc: "Finds circles in the tray camera's picture with the gradient-direction Hough transform (e.g. the two finger rings of closed scissors).",
        args: &[
            ArgSpec::optional("min_r", FLOAT, "8", "smallest radius, px"),
            ArgSpec::optional("max_r", FLOAT, "60", "largest radius, px"),
            ArgSpec::maybe(
                "within",
                FLOAT,
                "only circles whose centre lies this near the target's centre, m",
            ),
            ArgSpec::maybe(
                "expect",
                ArgType::Count,
                "fail unless at least this many are found",
            ),
        ],
        outputs: &[OutputSpec {
            name: "circles",
            ty: ValueType::Any,
            doc: "the circles found, strongest first: x, y (robot frame, m), u, v (px), r (px), r_m, score",
        }],
        shorthand: None,
    },
    ActionSpec {
        name: "wait_for_request",
        doc: "Waits for the next request from the serial link and puts it on the blackboard.",
        args: &[ArgSpec::maybe(
            "timeout",
            DURATION,
            "give up after this long; wait for ever when not given",
        )],
        outputs: &[OutputSpec {
            name: "request",
            ty: ValueType::Any,
            doc: "the request: item, from, to, id",
        }],
        shorthand: None,
    },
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
/// implemented (`navigate`, `dock`, `identify`, `pick`, `place`, `deliver`, `release`,
/// `align`, `detect_circles`).
pub fn for_robot<R: crate::robot::Robot + 'static>() -> Registry<RobotWorld<R>> {
    let mut r = declared();
    let spec = |name: &str| {
        *ROBOT_ACTIONS
            .iter()
            .find(|a| a.name == name)
            .expect("declared above")
    };
    r.register(
        spec("navigate"),
        Box::new(|| {
            Box::new(Navigate {
                nav: None,
                to_dock: false,
            })
        }),
    );
    r.register(spec("identify"), Box::new(|| Box::new(Identify)));
    r.register(
        spec("pick"),
        Box::new(|| {
            Box::new(Pick {
                man: None,
                attempt: 0,
            })
        }),
    );
    r.register(
        spec("place"),
        Box::new(|| {
            Box::new(Place {
                man: None,
                deliver: false,
                to: Default::default(),
            })
        }),
    );
    r.register(
        spec("deliver"),
        Box::new(|| {
            Box::new(Place {
                man: None,
                deliver: true,
                to: Default::default(),
            })
        }),
    );
    r.register(spec("release"), Box::new(|| Box::new(ReleaseNow(None))));
    r.register(spec("align"), Box::new(|| Box::new(Align::default())));
    r.register(spec("detect_circles"), Box::new(|| Box::new(DetectCircles)));
    r.register(
        spec("dock"),
        Box::new(|| {
            Box::new(Navigate {
                nav: None,
                to_dock: true,
            })
        }),
    );
    r
}
