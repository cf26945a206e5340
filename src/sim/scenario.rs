//! Scenario files: what the world does to the robot in a dry run.
//!
//! ```yaml
//! scenario: cart_in_corridor
//! start: dock                      # a location name, or [x, y, theta]; default: the dock
//! noise: { encoder: 0.001, slip: 0.002, heading_drift: 0.0002, sonar_m: 0.01 }
//! obstacles:
//!   - { name: cart, circle: [8.0, 6.5, 0.35] }                      # there all along
//!   - { name: person, circle: [12.0, 5.6, 0.25], move_to: [12.0, 7.4], speed: 0.6, from_s: 20, until_s: 40 }
//!   - { name: door, rect: [14.5, 7.5, 16.0, 8.0], from_s: 0 }        # a blocked door
//! ```

use std::path::Path;
use std::sync::Arc;

use crate::diag::{Diagnostic, SourceFile, Span};
use crate::robot::truth::Shape;
use crate::world::Start;
use crate::yaml::format::{self, Field, Section};
use crate::yaml::{Kind, Value, parse_yaml};

/// Sensor and drive imperfections.
#[derive(Debug, Clone, PartialEq)]
pub struct Noise {
    /// Relative noise of each encoder increment (σ).
    pub encoder: f64,
    /// Each wheel's fixed slip, drawn per run (σ of the fraction of motion lost).
    pub slip: f64,
    /// Random walk of the heading sensor's bias, rad/√s.
    pub heading_drift: f64,
    /// Ultrasonic range noise (σ), metres.
    pub sonar_m: f64,
}

impl Default for Noise {
    /// A well-kept robot on a hospital floor.
    fn default() -> Self {
        Noise {
            encoder: 0.001,
            slip: 0.002,
            heading_drift: 0.0002,
            sonar_m: 0.01,
        }
    }
}

/// A person, a cart, a closed door.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// What to call it in reports.
    pub name: String,
    /// Where it is when it appears.
    pub shape: Shape,
    /// When it appears, seconds.
    pub from_s: f64,
    /// When it goes, seconds.
    pub until_s: f64,
    /// Where it walks to (its centre), and how fast, m/s.
    pub move_to: Option<((f64, f64), f64)>,
}

impl Obstacle {
    /// Its outline at time `t`, if it is there.
    pub fn at(&self, t: f64) -> Option<Shape> {
        if t < self.from_s || t >= self.until_s {
            return None;
        }
        let Some(((tx, ty), speed)) = self.move_to else {
            return Some(self.shape);
        };
        let (cx, cy) = match self.shape {
            Shape::Circle { x, y, .. } => (x, y),
            Shape::Rect { x0, y0, x1, y1 } => ((x0 + x1) / 2.0, (y0 + y1) / 2.0),
        };
        let len = (tx - cx).hypot(ty - cy);
        let travelled = ((t - self.from_s) * speed).min(len);
        let f = if len > 0.0 { travelled / len } else { 0.0 };
        Some(self.shape.moved((tx - cx) * f, (ty - cy) * f))
    }
}

/// What the world does in one dry run.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Its name.
    pub name: String,
    /// Where the robot starts.
    pub start: Start,
    /// Imperfections.
    pub noise: Noise,
    /// What appears on the floor.
    pub obstacles: Vec<Obstacle>,
    /// Trays whose contents the scenario fixes (other source locations get one of every
    /// instrument in the library).
    pub trays: Vec<TraySpec>,
    /// How often the gripper and the vision go wrong.
    pub faults: Faults,
}

/// Faults a dry run raises: the gripper's, the vision's (smudged codes, the light) and the
/// ultrasonic sensors'.
#[derive(Debug, Clone, PartialEq)]
pub struct Faults {
    /// The gripper's fault rates.
    pub grip: super::GripFaults,
    /// Chance that an instrument's code is smudged past reading (dirty-side debris).
    pub smudge: f64,
    /// Factor on every tray's light (1: as drawn; a dim lamp is below 1, glare above).
    pub lighting_gain: f64,
    /// Chance that an ultrasonic reading is missing (no echo came back).
    pub sonar_dropout: f64,
    /// Chance that an ultrasonic reading is a ghost: an echo at a random range with nothing there.
    pub sonar_ghost: f64,
}

impl Default for Faults {
    fn default() -> Self {
        Faults {
            grip: super::GripFaults::default(),
            smudge: 0.0,
            lighting_gain: 1.0,
            sonar_dropout: 0.0,
            sonar_ghost: 0.0,
        }
    }
}

/// A tray's contents as a scenario fixes them.
#[derive(Debug, Clone)]
pub struct TraySpec {
    /// The location it stands at.
    pub location: String,
    /// Where the location is named in the scenario.
    pub span: Span,
    /// The scenario file.
    pub file: Arc<SourceFile>,
    /// What lies in it.
    pub items: Vec<TrayItem>,
}

impl PartialEq for TraySpec {
    fn eq(&self, other: &Self) -> bool {
        self.location == other.location && self.span == other.span && self.items == other.items
    }
}

/// One instrument of a fixed tray.
#[derive(Debug, Clone, PartialEq)]
pub struct TrayItem {
    /// Library id.
    pub id: String,
    /// The side facing up (random when not given).
    pub side: Option<String>,
    /// Its pose in the camera image, `[x, y, angle]` pixels and radians (random when not given).
    pub at: Option<[f64; 3]>,
    /// Its height in the pile (larger is higher; random order when not given).
    pub z: Option<f64>,
    /// Where it is written.
    pub span: Span,
}

impl Default for Scenario {
    /// An empty ward, the robot at its dock, default noise.
    fn default() -> Self {
        Scenario {
            name: "default".into(),
            start: Start::Dock,
            noise: Noise::default(),
            obstacles: Vec::new(),
            trays: Vec::new(),
            faults: Faults::default(),
        }
    }
}

/// A scenario file, declared: what the loader accepts, `errand schema scenario` and
/// `docs/files.md` describe.
pub const FORMAT: &Section = &Section {
    name: "scenario",
    doc: "What the world does to the robot in a dry run: where it starts, what is in its way, what lies in the trays, what goes wrong.",
    fields: &[
        Field::optional("scenario", format::Shape::Text, "its name in reports"),
        Field::optional(
            "start",
            format::Shape::PoseOrName,
            "where the robot starts: a location's name or [x, y, theta] (default the dock)",
        ),
        Field::optional(
            "noise",
            format::Shape::Map(NOISE),
            "sensor and drive imperfections",
        ),
        Field::optional(
            "obstacles",
            format::Shape::ListOf(OBSTACLE),
            "what the map does not show",
        ),
        Field::optional(
            "trays",
            format::Shape::NamedLists(TRAY_ITEM),
            "source locations mapped to the instruments their trays hold",
        ),
        Field::optional(
            "faults",
            format::Shape::Map(FAULTS),
            "chances that things go wrong",
        ),
        Field::optional(
            "lighting_gain",
            format::Shape::Positive,
            "factor on every tray's light, at most 4 (below 1 a dim lamp, above 1 glare)",
        )
        .above(0.0, Some((4.0, true))),
        Field::optional(
            "arm_offset",
            format::Shape::Numbers(2),
            "[forward, left] metres (at most 0.05 each): where the gripper truly lands relative to where the arm reports",
        )
        .within(-0.05, 0.05)
        .unit("m"),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};
const NOISE: &Section = &Section {
    name: "noise",
    doc: "Sensor and drive imperfections (σ of each).",
    fields: &[
        Field::share("encoder", "relative noise of each encoder increment"),
        Field::share("slip", "each wheel's fixed slip, drawn per run"),
        Field::share(
            "heading_drift",
            "random walk of the heading sensor's bias, rad/√s",
        )
        .unit("rad/√s"),
        Field::share("sonar_m", "ultrasonic range noise, metres").unit("m"),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};
const OBSTACLE: &Section = &Section {
    name: "obstacle",
    doc: "A person, a cart, a closed door: a circle or a rectangle, maybe walking.",
    fields: &[
        Field::optional("name", format::Shape::Text, "what reports call it"),
        Field::optional(
            "circle",
            format::Shape::Numbers(3),
            "[x, y, radius], metres",
        ),
        Field::optional(
            "rect",
            format::Shape::Numbers(4),
            "[x0, y0, x1, y1] with x0 < x1 and y0 < y1, metres",
        ),
        Field::optional("from_s", format::Shape::Number, "when it appears, seconds")
            .at_least(0.0)
            .unit("s"),
        Field::optional("until_s", format::Shape::Number, "when it goes, seconds")
            .at_least(0.0)
            .unit("s"),
        Field::optional(
            "move_to",
            format::Shape::Numbers(2),
            "[x, y]: where its centre walks to",
        ),
        Field::optional(
            "speed",
            format::Shape::Positive,
            "how fast it walks, m/s (default 1)",
        )
        .unit("m/s"),
    ],
    exactly_one_of: &["circle", "rect"],
    text_form: None,
    typos_only: false,
};
const TRAY_ITEM: &Section = &Section {
    name: "tray instrument",
    doc: "An instrument a scenario puts in a tray.",
    fields: &[
        Field::required(
            "id",
            format::Shape::Text,
            "an instrument of the template library",
        ),
        Field::optional(
            "side",
            format::Shape::Text,
            "which side lies up (default: random)",
        ),
        Field::optional(
            "at",
            format::Shape::Numbers(3),
            "[x, y, angle]: camera pixels and radians (default: random)",
        ),
        Field::optional(
            "z",
            format::Shape::Number,
            "the stacking order: higher lies on lower",
        ),
    ],
    exactly_one_of: &[],
    text_form: Some("an instrument id, or `id:side` (`scissors-mayo:back`)"),
    typos_only: false,
};
const FAULTS: &Section = &Section {
    name: "faults",
    doc: "Chances, from 0 to 1, that things go wrong.",
    fields: &[
        Field::optional(
            "slip",
            format::Shape::Fraction,
            "a pick that should hold slips off anyway",
        ),
        Field::optional(
            "stick",
            format::Shape::Fraction,
            "an instrument stays stuck even after the demagnetizing waveform",
        ),
        Field::optional(
            "stick_abrupt",
            format::Shape::Fraction,
            "an instrument stays stuck when the current is cut without the waveform",
        ),
        Field::optional(
            "neighbour",
            format::Shape::Fraction,
            "the magnet takes an instrument beside the one under it instead",
        ),
        Field::optional(
            "smudge",
            format::Shape::Fraction,
            "an instrument's code is smudged past reading",
        ),
        Field::optional(
            "sonar_dropout",
            format::Shape::Fraction,
            "an ultrasonic reading is missing (no echo came back)",
        ),
        Field::optional(
            "sonar_ghost",
            format::Shape::Fraction,
            "an ultrasonic reading is a ghost echo at a random range",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};

/// `v` as exactly `N` numbers.
fn numbers<const N: usize>(v: &Value) -> Option<[f64; N]> {
    match &v.kind {
        Kind::Seq(items) => {
            let found: Option<Vec<f64>> = items.iter().map(Value::number).collect();
            found?.try_into().ok()
        }
        _ => None,
    }
}

impl Scenario {
    /// Reads a scenario file; every problem is reported.
    pub fn load(path: &Path) -> Result<Scenario, Vec<Diagnostic>> {
        let name = path.display().to_string();
        let file = crate::diag::read_text(path, &name, "scenario::read", "the scenario")
            .map_err(|d| vec![d])?;
        let doc = parse_yaml(&file).map_err(|d| vec![d])?;
        Self::from_doc(&file, &doc)
    }

    /// The scenario in `doc`: [`FORMAT`] checks every key and value; what is left here is
    /// what spans several values (a circle's radius, a rectangle's corners).
    fn from_doc(file: &Arc<SourceFile>, doc: &Value) -> Result<Scenario, Vec<Diagnostic>> {
        let mut d = FORMAT.check("scenario::field", file, doc, "the scenario");
        if doc.as_map().is_none() {
            return Err(d);
        }
        let number = |v: &Value, key: &str| v.get(key).and_then(Value::number);
        let mut s = Scenario::default();
        if let Some(n) = doc.get("scenario").and_then(Value::as_str) {
            s.name = n.to_string();
        }
        if let Some(v) = doc.get("start") {
            match (&v.kind, numbers::<3>(v)) {
                (Kind::Str(n), _) => s.start = Start::Location(n.clone()),
                (_, Some(p)) => s.start = Start::Pose(p),
                _ => {}
            }
        }
        if let Some(v) = doc.get("noise") {
            let n = &mut s.noise;
            for (key, to) in [
                ("encoder", &mut n.encoder),
                ("slip", &mut n.slip),
                ("heading_drift", &mut n.heading_drift),
                ("sonar_m", &mut n.sonar_m),
            ] {
                if let Some(x) = number(v, key) {
                    *to = x;
                }
            }
        }
        if let Some(Kind::Seq(items)) = doc.get("obstacles").map(|v| &v.kind) {
            for (i, o) in items.iter().enumerate() {
                if let Some(ob) = obstacle(file, o, i, &mut d) {
                    s.obstacles.push(ob);
                }
            }
        }
        if let Some(v) = doc.get("faults") {
            let f = &mut s.faults;
            for (key, to) in [
                ("slip", &mut f.grip.slip),
                ("stick", &mut f.grip.stick),
                ("stick_abrupt", &mut f.grip.stick_abrupt),
                ("neighbour", &mut f.grip.neighbour),
                ("smudge", &mut f.smudge),
                ("sonar_dropout", &mut f.sonar_dropout),
                ("sonar_ghost", &mut f.sonar_ghost),
            ] {
                if let Some(x) = number(v, key) {
                    *to = x;
                }
            }
        }
        if let Some(g) = number(doc, "lighting_gain") {
            s.faults.lighting_gain = g;
        }
        if let Some(xy) = doc.get("arm_offset").and_then(numbers::<2>) {
            s.faults.grip.arm_offset = xy;
        }
        if let Some(locs) = doc.get("trays").and_then(Value::as_map) {
            for (k, items) in locs {
                let Kind::Seq(list) = &items.kind else {
                    continue;
                };
                let mut spec = TraySpec {
                    location: k.name.clone(),
                    span: k.span,
                    file: file.clone(),
                    items: Vec::new(),
                };
                for it in list {
                    if let Some(item) = tray_item(it) {
                        spec.items.push(item);
                    }
                }
                s.trays.push(spec);
            }
        }
        if d.is_empty() { Ok(s) } else { Err(d) }
    }
}

/// A tray instrument as written: `scissors-mayo`, `scissors-mayo:back`, or a mapping.
fn tray_item(it: &Value) -> Option<TrayItem> {
    match &it.kind {
        Kind::Str(text) => {
            let (id, side) = match text.split_once(':') {
                Some((i, s)) => (i.trim().to_string(), Some(s.trim().to_string())),
                None => (text.trim().to_string(), None),
            };
            Some(TrayItem {
                id,
                side,
                at: None,
                z: None,
                span: it.span,
            })
        }
        Kind::Map(_) => Some(TrayItem {
            id: it.get("id").and_then(Value::as_str)?.to_string(),
            side: it.get("side").and_then(Value::as_str).map(str::to_string),
            at: it.get("at").and_then(numbers::<3>),
            z: it.get("z").and_then(Value::number),
            span: it.span,
        }),
        _ => None,
    }
}

/// An obstacle whose values [`FORMAT`] found well formed; what is checked here spans several
/// of them.
fn obstacle(
    file: &Arc<SourceFile>,
    o: &Value,
    i: usize,
    d: &mut Vec<Diagnostic>,
) -> Option<Obstacle> {
    let at = |span: Span, msg: String, label: &str| {
        Diagnostic::at("scenario::obstacle", file, span, msg, label)
    };
    o.as_map()?;
    let name = o
        .get("name")
        .and_then(Value::as_str)
        .map_or(format!("obstacle {}", i + 1), str::to_string);
    let shape = match (o.get("circle"), o.get("rect")) {
        (Some(c), None) => match numbers(c)? {
            [x, y, r] if r > 0.0 => Some(Shape::Circle { x, y, r }),
            _ => {
                d.push(at(
                    c.span,
                    format!("`circle` is [x, y, radius] with a positive radius, found {c}"),
                    "not a circle",
                ));
                None
            }
        },
        (None, Some(r)) => match numbers(r)? {
            [x0, y0, x1, y1] if x0 < x1 && y0 < y1 => Some(Shape::Rect { x0, y0, x1, y1 }),
            _ => {
                d.push(at(
                    r.span,
                    format!("`rect` is [x0, y0, x1, y1] with x0 < x1 and y0 < y1, found {r}"),
                    "not a rectangle",
                ));
                None
            }
        },
        _ => None,
    };
    let time = |key: &str| o.get(key).and_then(Value::number);
    let move_to = o.get("move_to").and_then(numbers::<2>).map(|[x, y]| {
        let speed = o.get("speed").and_then(Value::number).unwrap_or(1.0);
        ((x, y), speed)
    });
    Some(Obstacle {
        name,
        shape: shape?,
        from_s: time("from_s").unwrap_or(0.0),
        until_s: time("until_s").unwrap_or(f64::INFINITY),
        move_to,
    })
}
