//! Fault profiles: what can go wrong in a dry-run study, as rates and ranges each run draws its
//! own faults from.
//!
//! ```yaml
//! faults: worn_robot
//! slip: [0, 0.3]                  # a number, or [low, high]: each run draws its own
//! smudge: 0.05
//! lighting_gain: [0.6, 1.4]
//! blocked_corridor: { chance: 0.2, from_s: [0, 300], for_s: [30, 240] }
//! person_crossing: { chance: 0.5, from_s: [0, 300], speed: [0.4, 1.4] }
//! ```
//!
//! A run's faults are drawn from its seed alone (a generator of their own, apart from the
//! simulator's), so `errand run --seed S --faults FILE` draws the same ones as run S of a study.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::diag::{Diagnostic, SourceFile};
use crate::rng::Rng;
use crate::robot::truth::Shape;
use crate::sim::{Obstacle, Scenario};
use crate::world::Ward;
use crate::yaml::format::{self, Field, Section};
use crate::yaml::{Kind, Value, parse_yaml};

/// A value each run draws: fixed, or uniform in `[low, high]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range {
    /// The least it can be.
    pub low: f64,
    /// The most it can be.
    pub high: f64,
}

impl Range {
    fn draw(&self, rng: &mut Rng) -> f64 {
        self.low + (self.high - self.low) * rng.uniform()
    }
}

/// An event that happens in some runs: how likely, when, for how long or how fast.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// The chance a run has it.
    pub chance: f64,
    /// When it starts, seconds of mission time.
    pub from_s: Range,
    /// How long it lasts (a blocked corridor), seconds.
    pub for_s: Range,
    /// How fast it walks (a person), m/s.
    pub speed: Range,
}

/// A fault profile: every fault it names, with what runs draw it from.
#[derive(Debug, Clone)]
pub struct Profile {
    /// Its name in reports.
    pub name: String,
    /// Where it was read from.
    pub path: String,
    /// The drawn faults (`slip`, `smudge`, ...), in the order of [`FORMAT`].
    pub ranges: Vec<(&'static str, Range)>,
    /// A corridor blocked for a while (a bed, a cart, cleaning).
    pub blocked_corridor: Option<Event>,
    /// A person crossing a corridor.
    pub person_crossing: Option<Event>,
    /// Where the events can be placed, worked out once for the ward (its map's path) the
    /// profile is first drawn in: every run of a study draws in the same ward.
    corridors: std::sync::OnceLock<(std::path::PathBuf, std::sync::Arc<Spots>)>,
}

/// The faults one run drew: each fault's magnitude by name, and the obstacles it put on the
/// floor.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Drawn {
    /// Each drawn fault's value (`slip`: the chance a pick slips, `arm_offset_m`: metres, ...;
    /// `blocked_corridor`/`person_crossing`: 1 when the run has one, else 0).
    pub magnitude: BTreeMap<String, f64>,
    /// The obstacles drawn, as a scenario would write them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<DrawnObstacle>,
    /// The arm's drawn calibration error, `[forward, left]` metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm_offset: Option<[f64; 2]>,
}

/// An obstacle a run drew.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrawnObstacle {
    /// `blocked corridor` or `person`.
    pub name: String,
    /// `[x, y, radius]`, metres.
    pub circle: [f64; 3],
    /// Where it walks to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub move_to: Option<[f64; 2]>,
    /// How fast, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// When it appears and goes, seconds.
    pub from_s: f64,
    /// When it goes, seconds.
    pub until_s: f64,
}

/// A fault profile, declared: what the loader accepts, `errand schema faults` and
/// `docs/studies.md` describe.
pub const FORMAT: &Section = &Section {
    name: "fault profile",
    doc: "What can go wrong in a dry-run study: each fault a number, or [low, high] that each run draws its own value from.",
    fields: &[
        Field::optional("faults", format::Shape::Text, "its name in reports"),
        Field::drawn_share(
            "slip",
            "chance that a pick which should hold slips off anyway (0–1)",
        ),
        Field::drawn_share(
            "stick",
            "chance that an instrument stays stuck to the magnet after the demagnetizing waveform (0–1)",
        ),
        Field::drawn_share(
            "neighbour",
            "chance that the magnet takes an instrument beside the one under it instead (0–1)",
        ),
        Field::drawn_share(
            "smudge",
            "chance that an instrument's code is smudged past reading (0–1)",
        ),
        Field::optional(
            "lighting_gain",
            format::Shape::Range,
            "factor on every tray's light (above 0, at most 4)",
        )
        .within(1e-3, 4.0),
        Field::drawn_share(
            "sonar_dropout",
            "chance that an ultrasonic reading is missing (0–1)",
        ),
        Field::drawn_share(
            "sonar_ghost",
            "chance that an ultrasonic reading is a ghost echo (0–1)",
        ),
        Field::drawn_share(
            "wheel_slip",
            "σ of each wheel's fixed slip, the fraction of motion lost (0–1)",
        ),
        Field::drawn_share(
            "heading_drift",
            "random walk of the heading sensor's bias, rad/√s (0–1)",
        ),
        Field::optional(
            "arm_offset_m",
            format::Shape::Range,
            "the arm's calibration error, metres in a random direction (at most 0.05)",
        )
        .within(0.0, 0.05)
        .unit("m"),
        Field::optional(
            "blocked_corridor",
            format::Shape::Map(BLOCKED),
            "a corridor blocked wall to wall for a while",
        ),
        Field::optional(
            "person_crossing",
            format::Shape::Map(PERSON),
            "a person walking across a corridor",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};
const BLOCKED: &Section = &Section {
    name: "blocked corridor",
    doc: "A bed, a cart or a wet floor blocking a corridor from wall to wall for a while.",
    fields: &[
        Field::required(
            "chance",
            format::Shape::Fraction,
            "how likely a run has one",
        ),
        Field::optional(
            "from_s",
            format::Shape::Range,
            "when it appears, seconds of mission time (default [0, 300])",
        )
        .within(0.0, 1e6)
        .unit("s"),
        Field::optional(
            "for_s",
            format::Shape::Range,
            "how long it stays, seconds (default [30, 240])",
        )
        .within(0.0, 1e6)
        .unit("s"),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};
const PERSON: &Section = &Section {
    name: "person crossing",
    doc: "A person walking across a corridor.",
    fields: &[
        Field::required(
            "chance",
            format::Shape::Fraction,
            "how likely a run has one",
        ),
        Field::optional(
            "from_s",
            format::Shape::Range,
            "when they step out, seconds of mission time (default [0, 300])",
        )
        .within(0.0, 1e6)
        .unit("s"),
        Field::optional(
            "speed",
            format::Shape::Range,
            "how fast they walk, m/s (default [0.4, 1.4])",
        )
        .within(0.01, 5.0)
        .unit("m/s"),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};

/// `v` as a range: a number, or `[low, high]` with low ≤ high (its limits are the
/// declaration's, checked with the rest of the file).
fn range(file: &Arc<SourceFile>, key: &str, v: &Value, d: &mut Vec<Diagnostic>) -> Option<Range> {
    match &v.kind {
        Kind::Seq(items) => match items.as_slice() {
            [a, b] => match (a.number(), b.number()) {
                (Some(low), Some(high)) if low <= high => Some(Range { low, high }),
                (Some(_), Some(_)) => {
                    d.push(Diagnostic::at(
                        "faults::value",
                        file,
                        v.span,
                        format!("`{key}` is [low, high] with low ≤ high, found {v}"),
                        "not a range",
                    ));
                    None
                }
                _ => None,
            },
            _ => None,
        },
        _ => v.number().map(|x| Range { low: x, high: x }),
    }
}

impl Profile {
    /// Reads a fault profile; every problem is reported at its place.
    pub fn load(path: &Path) -> Result<Profile, Vec<Diagnostic>> {
        let name = path.display().to_string();
        let file = crate::diag::read_text(path, &name, "faults::read", "the fault profile")
            .map_err(|d| vec![d])?;
        let doc = parse_yaml(&file).map_err(|d| vec![d])?;
        Self::from_doc(&file, &doc, &name)
    }

    fn from_doc(
        file: &Arc<SourceFile>,
        doc: &Value,
        path: &str,
    ) -> Result<Profile, Vec<Diagnostic>> {
        // Every key and value against the declaration (the ranges included); what is left
        // here is each range's low ≤ high.
        let mut d = FORMAT.check("faults::field", file, doc, "the fault profile");
        if doc.as_map().is_none() {
            return Err(d);
        }
        let stem = Path::new(path)
            .file_stem()
            .map_or_else(|| path.to_string(), |s| s.to_string_lossy().into_owned());
        let mut p = Profile {
            name: stem,
            path: path.to_string(),
            ranges: Vec::new(),
            blocked_corridor: None,
            person_crossing: None,
            corridors: std::sync::OnceLock::new(),
        };
        for f in FORMAT.fields {
            let Some(v) = doc.get(f.key) else { continue };
            match f.key {
                "faults" => {
                    if let Some(n) = v.as_str() {
                        p.name = n.to_string();
                    }
                }
                "blocked_corridor" => p.blocked_corridor = event(file, v, &mut d),
                "person_crossing" => p.person_crossing = event(file, v, &mut d),
                key => {
                    if let Some(r) = range(file, key, v, &mut d) {
                        p.ranges.push((f.key, r));
                    }
                }
            }
        }
        if d.is_empty() { Ok(p) } else { Err(d) }
    }

    /// The faults of the run with `seed`, in `ward`: the same every time for the same seed.
    pub fn draw(&self, ward: &Ward, seed: u64) -> Drawn {
        let mut rng = Rng::new(seed ^ 0xfa17_5eed_d1ce_0001);
        let mut out = Drawn::default();
        for (key, r) in &self.ranges {
            let x = r.draw(&mut rng);
            out.magnitude.insert((*key).to_string(), x);
            if *key == "arm_offset_m" {
                let a = rng.uniform() * std::f64::consts::TAU;
                out.arm_offset = Some([x * a.cos(), x * a.sin()]);
            }
        }
        let events = self.blocked_corridor.is_some() || self.person_crossing.is_some();
        let spots = if events {
            self.corridors_of(ward)
        } else {
            std::sync::Arc::new(Spots { cells: Vec::new() })
        };
        if let Some(e) = &self.blocked_corridor {
            let happens = rng.uniform() < e.chance;
            let at = spots.pick(&mut rng);
            let (from, dur) = (e.from_s.draw(&mut rng), e.for_s.draw(&mut rng));
            let placed = happens.then_some(at).flatten();
            if let Some(s) = placed {
                out.obstacles.push(DrawnObstacle {
                    name: "blocked corridor".into(),
                    circle: [s.x, s.y, s.half_width + 0.1],
                    move_to: None,
                    speed: None,
                    from_s: from,
                    until_s: from + dur,
                });
            }
            out.magnitude.insert(
                "blocked_corridor".into(),
                f64::from(u8::from(placed.is_some())),
            );
        }
        if let Some(e) = &self.person_crossing {
            let happens = rng.uniform() < e.chance;
            let at = spots.pick(&mut rng);
            let (from, speed) = (e.from_s.draw(&mut rng), e.speed.draw(&mut rng));
            let placed = happens.then_some(at).flatten();
            if let Some(s) = placed {
                // From one wall to the other, across the corridor.
                let reach = s.half_width + 0.3;
                let (c, sn) = (s.across.cos(), s.across.sin());
                out.obstacles.push(DrawnObstacle {
                    name: "person".into(),
                    circle: [s.x - reach * c, s.y - reach * sn, 0.25],
                    move_to: Some([s.x + reach * c, s.y + reach * sn]),
                    speed: Some(speed),
                    from_s: from,
                    until_s: from + 2.0 * reach / speed + 2.0,
                });
            }
            out.magnitude.insert(
                "person_crossing".into(),
                f64::from(u8::from(placed.is_some())),
            );
        }
        out
    }
}

impl Profile {
    /// The corridors of `ward`, from the cache when it is the ward they were found in.
    fn corridors_of(&self, ward: &Ward) -> std::sync::Arc<Spots> {
        let (path, spots) = self
            .corridors
            .get_or_init(|| (ward.map_path.clone(), std::sync::Arc::new(Spots::new(ward))));
        if *path == ward.map_path {
            spots.clone()
        } else {
            std::sync::Arc::new(Spots::new(ward))
        }
    }
}

/// A blocked corridor or a person crossing, as [`FORMAT`] has checked it.
fn event(file: &Arc<SourceFile>, v: &Value, d: &mut Vec<Diagnostic>) -> Option<Event> {
    v.as_map()?;
    let before = d.len();
    let mut e = Event {
        chance: 0.0,
        from_s: Range {
            low: 0.0,
            high: 300.0,
        },
        for_s: Range {
            low: 30.0,
            high: 240.0,
        },
        speed: Range {
            low: 0.4,
            high: 1.4,
        },
    };
    e.chance = v.get("chance").and_then(Value::number)?;
    for (k, slot) in [
        ("from_s", &mut e.from_s),
        ("for_s", &mut e.for_s),
        ("speed", &mut e.speed),
    ] {
        if let Some(x) = v.get(k).and_then(|x| range(file, k, x, d)) {
            *slot = x;
        }
    }
    (d.len() == before).then_some(e)
}

/// Where a corridor can be blocked or crossed: passable cells between walls no more than
/// 2.4 m apart, at least 1 m from every location (a tray or a dock stays reachable).
#[derive(Debug)]
struct Spots {
    cells: Vec<Spot>,
}

#[derive(Debug, Clone, Copy)]
struct Spot {
    x: f64,
    y: f64,
    /// Half the corridor's width here, metres.
    half_width: f64,
    /// The direction across it, radians.
    across: f64,
}

impl Spots {
    fn new(ward: &Ward) -> Spots {
        let map = &ward.map;
        let clearance = map.clearance();
        let mut cells = Vec::new();
        // Every fourth cell is plenty and keeps this cheap on large maps.
        for r in (0..map.height).step_by(4) {
            for c in (0..map.width).step_by(4) {
                if !ward.passable.is_free((c, r)) {
                    continue;
                }
                let (x, y) = map.centre((c, r));
                if ward
                    .locations
                    .iter()
                    .any(|l| (l.pose[0] - x).hypot(l.pose[1] - y) < 1.0)
                {
                    continue;
                }
                // The narrowest way through this point.
                let mut best: Option<(f64, f64)> = None;
                for k in 0..8 {
                    let a = k as f64 * std::f64::consts::PI / 8.0;
                    let w = map.ray(&clearance, x, y, a, 3.0)
                        + map.ray(&clearance, x, y, a + std::f64::consts::PI, 3.0);
                    if best.is_none_or(|(bw, _)| w < bw) {
                        best = Some((w, a));
                    }
                }
                if let Some((w, a)) = best
                    && w <= 2.4
                {
                    // Centred between the walls.
                    let off = (map.ray(&clearance, x, y, a, 3.0) - w / 2.0).clamp(-1.2, 1.2);
                    cells.push(Spot {
                        x: x + off * a.cos(),
                        y: y + off * a.sin(),
                        half_width: w / 2.0,
                        across: a,
                    });
                }
            }
        }
        Spots { cells }
    }

    fn pick(&self, rng: &mut Rng) -> Option<Spot> {
        let n = self.cells.len() as u64;
        let k = rng.next_u64();
        (n > 0)
            .then(|| self.cells.get((k % n) as usize).copied())
            .flatten()
    }
}

impl Drawn {
    /// `scenario` with these faults in it.
    pub fn apply(&self, scenario: &mut Scenario) {
        for (key, &x) in &self.magnitude {
            match key.as_str() {
                "slip" => scenario.faults.grip.slip = x,
                "stick" => scenario.faults.grip.stick = x,
                "neighbour" => scenario.faults.grip.neighbour = x,
                "smudge" => scenario.faults.smudge = x,
                "lighting_gain" => scenario.faults.lighting_gain = x,
                "sonar_dropout" => scenario.faults.sonar_dropout = x,
                "sonar_ghost" => scenario.faults.sonar_ghost = x,
                "wheel_slip" => scenario.noise.slip = x,
                "heading_drift" => scenario.noise.heading_drift = x,
                _ => {}
            }
        }
        if let Some(o) = self.arm_offset {
            scenario.faults.grip.arm_offset = o;
        }
        for o in &self.obstacles {
            let [x, y, r] = o.circle;
            scenario.obstacles.push(Obstacle {
                name: o.name.clone(),
                shape: Shape::Circle { x, y, r },
                from_s: o.from_s,
                until_s: o.until_s,
                move_to: o.move_to.map(|[mx, my]| ((mx, my), o.speed.unwrap_or(1.0))),
            });
        }
    }
}
