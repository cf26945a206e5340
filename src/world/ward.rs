//! The ward: the location library (`locations.yaml`) with its map, the robot's footprint and
//! its dock, checked so that every named place is on the map, on free floor for the robot, and
//! reachable from the dock.
//!
//! ```yaml
//! map: maps/ward.yaml            # relative to this file
//! templates: templates/          # the instrument library for trays in this ward
//! robot: { radius_m: 0.25, dock: dock }
//! locations:
//!   dock:           { pose: [1.0, 1.0, 0.0], kind: dock }
//!   central_supply: { pose: [4.5, 2.0, 1.5708], kind: source }
//!   or_3:           { pose: [18.0, 6.5, 0.0], kind: destination, bins: [scissors, forceps, clamp] }
//! ```

use crate::geom::Lens;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::grid::OccupancyGrid;
use crate::diag::{Diagnostic, SourceFile, Span, did_you_mean};
use crate::plan::{Cell, Passable, Reachable};
use crate::yaml::format::{Field, Section, Shape};
use crate::yaml::{Kind, Value, parse_yaml};

/// A small hospital robot's radius when the library does not say.
pub const DEFAULT_RADIUS_M: f64 = 0.25;

/// What a location is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LocationKind {
    /// Where the robot rests and charges.
    Dock,
    /// Where trays of instruments are (supply rooms).
    Source,
    /// Where instruments are delivered (operating rooms), with bins.
    Destination,
    /// Where instruments are set aside (while digging one out, sorting).
    Staging,
    /// The exception bin: instruments a person must look at (`set_aside` puts them there,
    /// with the reason).
    Exceptions,
    /// A place on the way.
    Waypoint,
}

/// The kinds' names in `locations.yaml`.
const KIND_NAMES: [&str; 6] = [
    "dock",
    "source",
    "destination",
    "staging",
    "exceptions",
    "waypoint",
];

impl LocationKind {
    const ALL: [(&'static str, LocationKind); 6] = [
        (KIND_NAMES[0], LocationKind::Dock),
        (KIND_NAMES[1], LocationKind::Source),
        (KIND_NAMES[2], LocationKind::Destination),
        (KIND_NAMES[3], LocationKind::Staging),
        (KIND_NAMES[4], LocationKind::Exceptions),
        (KIND_NAMES[5], LocationKind::Waypoint),
    ];

    /// Its name in `locations.yaml`.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(_, k)| *k == self)
            .map_or("waypoint", |(n, _)| n)
    }
}

/// A named place.
#[derive(Debug, Clone)]
pub struct Location {
    /// Its name, as missions and requests use it.
    pub name: String,
    /// `[x, y, theta]`, map metres and radians.
    pub pose: [f64; 3],
    /// What it is for.
    pub kind: LocationKind,
    /// The bins there, by instrument kind (destinations).
    pub bins: Vec<String>,
    /// Where its name is written in `locations.yaml`.
    pub span: Span,
    /// Its map cell.
    pub cell: Cell,
    /// Why the robot cannot use it (off the map, in a wall, too close to one, cut off from the
    /// dock), if it cannot.
    pub problem: Option<String>,
}

/// The ward a mission runs in.
pub struct Ward {
    /// `locations.yaml` as read.
    pub file: Arc<SourceFile>,
    /// Its map file.
    pub map_path: PathBuf,
    /// The map.
    pub map: OccupancyGrid,
    /// Where the robot's centre may be: free cells, inflated by its radius.
    pub passable: Passable,
    /// The robot's radius.
    pub radius_m: f64,
    /// The dock's location name.
    pub dock: String,
    /// The template library's directory, if given.
    pub templates: Option<PathBuf>,
    /// The template library, when the directory holds one.
    pub library: Option<Arc<crate::vision::library::Library>>,
    /// The tray camera's calibration (`robot: tray_camera:`), if it has one: the simulator
    /// draws through it and identify's pixels reach the robot's frame through it.
    pub tray_lens: Option<Lens>,
    tray_fit: Option<TrayFit>,
    /// The locations, in file order.
    pub locations: Vec<Location>,
    /// Locations the robot cannot use, each pointing into `locations.yaml`. The library still
    /// loads, so that missions naming them are pointed at too.
    pub problems: Vec<Diagnostic>,
    reach: Reachable,
}

impl std::fmt::Debug for Ward {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ward")
            .field("file", &self.file.name())
            .field("map", &self.map_path)
            .field("locations", &self.locations.len())
            .finish()
    }
}

/// `locations.yaml`, declared: what the loader accepts, `errand schema locations` and
/// `docs/files.md` describe.
pub const FORMAT: &Section = &Section {
    name: "locations.yaml",
    doc: "The ward: its map, its template library, the robot and every place a mission may name.",
    fields: &[
        Field::required(
            "map",
            Shape::Text,
            "the occupancy map (ROS map_server YAML, or a Moving AI `.map`), relative to this file",
        ),
        Field::optional(
            "templates",
            Shape::Text,
            "the template library: a directory with library.yaml, or the file itself",
        ),
        Field::optional("robot", Shape::Map(ROBOT), "the robot as planning sees it"),
        Field::required(
            "locations",
            Shape::NamedMaps(LOCATION),
            "the named places, in the order locations() gives them",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};
const ROBOT: &Section = &Section {
    name: "robot",
    doc: "The robot as planning sees it.",
    fields: &[
        Field::optional(
            "radius_m",
            Shape::Positive,
            "the robot's radius, metres (default 0.25): walls are inflated by it",
        )
        .above(0.0, Some((5.0, false)))
        .unit("m"),
        Field::optional(
            "dock",
            Shape::Text,
            "the location where the robot rests (default `dock`)",
        ),
        Field::optional(
            "tray_camera",
            Shape::Map(TRAY_CAMERA),
            "the tray camera's calibration and pose over the tray (default: no lens, looking straight down)",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};
const TRAY_CAMERA: &Section = &Section {
    name: "tray_camera",
    doc: "The tray camera, calibrated.",
    fields: &[
        Field::required(
            "calibration",
            Shape::Text,
            "its camera_info YAML (ROS camera_calibration, OpenCV), relative to this file",
        ),
        Field::required(
            "height_m",
            Shape::Positive,
            "the optical centre's height over the tray surface, metres",
        )
        .above(0.01, Some((10.0, false)))
        .unit("m"),
        Field::optional(
            "tilt_deg",
            Shape::Number,
            "how far the optical axis leans forward from straight down, degrees (default 0)",
        )
        .within(-45.0, 45.0)
        .unit("°"),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};
const LOCATION: &Section = &Section {
    name: "location",
    doc: "A named place.",
    fields: &[
        Field::required("pose", Shape::Pose, "[x, y, theta]: map metres and radians"),
        Field::optional(
            "kind",
            Shape::Choice(&KIND_NAMES),
            "what the place is for (default waypoint)",
        ),
        Field::optional(
            "bins",
            Shape::Words,
            "the instrument kinds this place has a bin for",
        ),
    ],
    exactly_one_of: &[],
    text_form: None,
    typos_only: false,
};

/// Where a run starts in the ward.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    /// At the ward's dock.
    Dock,
    /// At a named location.
    Location(String),
    /// At a pose.
    Pose([f64; 3]),
}

impl Ward {
    /// The pose a run starting at `start` starts from: the dock's, a location's, or a pose the
    /// robot can stand on.
    pub fn start_pose(&self, start: &Start) -> Result<[f64; 3], Diagnostic> {
        let by_name = |name: &str| {
            self.location(name).map(|l| l.pose).ok_or_else(|| {
                Diagnostic::new(
                    "scenario::start",
                    format!("the scenario starts at `{name}`, which is not a location"),
                )
            })
        };
        match start {
            Start::Dock => by_name(&self.dock),
            Start::Location(n) => by_name(n),
            Start::Pose(p) => match self.problem_at(p[0], p[1]) {
                None => Ok(*p),
                Some(why) => Err(Diagnostic::new(
                    "scenario::start",
                    format!("the scenario's start pose: {why}"),
                )),
            },
        }
    }

    /// The location called `name`.
    pub fn location(&self, name: &str) -> Option<&Location> {
        self.locations.iter().find(|l| l.name == name)
    }

    /// The location nearest to (x, y), if one lies within `within` metres.
    pub fn location_near(&self, x: f64, y: f64, within: f64) -> Option<&Location> {
        self.locations
            .iter()
            .map(|l| ((l.pose[0] - x).hypot(l.pose[1] - y), l))
            .filter(|(d, _)| *d <= within)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, l)| l)
    }

    /// The names, for suggestions.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.locations.iter().map(|l| l.name.as_str())
    }

    /// Whether the robot can drive from the dock to this cell.
    pub fn reachable(&self, cell: Cell) -> bool {
        self.reach.contains(cell)
    }

    /// Why the robot could not be at `pose`, if it could not: off the map, in a wall, too close
    /// to one, or cut off from the dock.
    pub fn problem_at(&self, x: f64, y: f64) -> Option<String> {
        let Some(cell) = self.map.cell_at(x, y) else {
            let (w, h) = self.map.size_m();
            return Some(format!(
                "({x}, {y}) is off the map, which covers {:.2}…{:.2} m by {:.2}…{:.2} m",
                self.map.origin[0],
                self.map.origin[0] + w,
                self.map.origin[1],
                self.map.origin[1] + h
            ));
        };
        let v = self.map.get(cell);
        if !(0..50).contains(&v) {
            return Some(format!(
                "({x}, {y}) is {} on the map",
                if v < 0 {
                    "unknown space"
                } else {
                    "inside an obstacle"
                }
            ));
        }
        if !self.passable.is_free(cell) {
            return Some(format!(
                "({x}, {y}) is closer than the robot's radius ({} m) to an obstacle",
                self.radius_m
            ));
        }
        if !self.reachable(cell) {
            return Some(format!(
                "({x}, {y}) cannot be reached from the dock `{}`",
                self.dock
            ));
        }
        None
    }

    /// Reads and checks `locations.yaml`; every problem is reported.
    pub fn load(path: &Path) -> Result<Ward, Vec<Diagnostic>> {
        let name = path.display().to_string();
        let file = crate::diag::read_text(path, &name, "ward::read", "the location library")
            .map_err(|d| {
                let help = d.help.clone().unwrap_or_default();
                vec![d.with_help(format!(
                    "{help}; errand reads ./locations.yaml, or the file given with --locations"
                ))]
            })?;
        let doc = parse_yaml(&file).map_err(|d| vec![d])?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_doc(&file, &doc, &dir)
    }

    fn from_doc(file: &Arc<SourceFile>, doc: &Value, dir: &Path) -> Result<Ward, Vec<Diagnostic>> {
        let mut d: Vec<Diagnostic> = Vec::new();
        let at = |span: Span, msg: String, label: &str| {
            Diagnostic::at("ward::library", file, span, msg, label)
        };
        // Every key and value against the declaration, in one pass; what follows checks
        // what spans several values, and what lies outside the file (the map, the templates).
        d.extend(FORMAT.check("ward::key", file, doc, "the location library"));
        if doc.as_map().is_none() {
            return Err(d);
        }
        let (map, map_path) = ward_map(file, doc, dir, &mut d);
        let (templates, library) = ward_templates(file, doc, dir, &mut d);
        // The robot.
        let mut radius_m = DEFAULT_RADIUS_M;
        let mut dock = ("dock".to_string(), None);
        let mut tray_cal = None;
        if let Some(r) = doc.get("robot").filter(|r| r.as_map().is_some()) {
            if let Some(x) = r.get("radius_m").and_then(Value::number) {
                radius_m = x;
            }
            if let Some(v) = r.get("tray_camera") {
                tray_cal = tray_camera(file, dir, v, &mut d);
            }
            if let Some(v) = r.get("dock")
                && let Some(s) = v.as_str()
            {
                dock = (s.to_string(), Some(v.span));
            }
        }
        // The locations.
        let mut locations: Vec<Location> = Vec::new();
        let mut pose_spans = Vec::new();
        // Every name written, parsed or not: a dock whose entry is broken is not also "missing".
        let mut written: Vec<String> = Vec::new();
        if let Some(le) = doc.get("locations").and_then(Value::as_map) {
            for (k, lv) in le {
                written.push(k.name.clone());
                if let Some(l) = parse_location(file, k.name.clone(), k.span, lv, &mut d) {
                    pose_spans.push(lv.get("pose").map_or(k.span, |p| p.span));
                    locations.push(l);
                }
            }
        }
        let Some(map) = map else {
            return Err(d);
        };
        if let Err(why) = crate::plan::inflation_cells(radius_m, map.resolution) {
            d.push(at(
                doc.get("robot").map_or(Span::new(0, 0), |r| r.span),
                why,
                "the robot",
            ));
            return Err(d);
        }
        let passable = map.passable(radius_m);
        let dock_cell = match locations.iter().find(|l| l.name == dock.0) {
            Some(l) => map.cell_at(l.pose[0], l.pose[1]),
            None if written.contains(&dock.0) || doc.get("locations").is_none() => None,
            None => {
                let span = dock.1.unwrap_or(Span::new(0, 0));
                let mut diag = at(
                    span,
                    format!("the dock `{}` is not in `locations`", dock.0),
                    "no such location",
                );
                if let Some(s) = did_you_mean(&dock.0, locations.iter().map(|l| l.name.as_str())) {
                    diag = diag.with_help(format!("did you mean `{s}`?"));
                } else {
                    diag = diag.with_help("add it under `locations:` with `kind: dock`, or name it in `robot: { dock: NAME }`");
                }
                d.push(diag);
                None
            }
        };
        let reach = passable.reachable_from(dock_cell.unwrap_or((u32::MAX, u32::MAX)));
        let mut ward = Ward {
            file: file.clone(),
            map_path,
            map,
            passable,
            radius_m,
            dock: dock.0,
            templates,
            library,
            tray_lens: tray_cal.as_ref().map(|(l, _)| l.clone()),
            tray_fit: tray_cal.map(|(_, f)| f),
            locations: Vec::new(),
            problems: Vec::new(),
            reach,
        };
        for (mut l, span) in locations.into_iter().zip(pose_spans) {
            let [x, y, _] = l.pose;
            // Without a dock nothing is reachable; that is reported once, above.
            let problem = ward
                .problem_at(x, y)
                .filter(|p| dock_cell.is_some() || !p.contains("reached"));
            if let Some(p) = &problem {
                ward.problems.push(
                    at(span, format!("location `{}`: {p}", l.name), "this pose")
                        .with_help("move it onto free floor the robot can drive to; `errand plan --png FILE` draws the map"),
                );
            }
            l.problem = problem;
            l.cell = ward.map.cell_at(x, y).unwrap_or((0, 0));
            ward.locations.push(l);
        }
        if d.is_empty() { Ok(ward) } else { Err(d) }
    }
}

/// The ward's map, loaded from `map:` (inside the ward's directory), and its path.
fn ward_map(
    file: &Arc<SourceFile>,
    doc: &Value,
    dir: &Path,
    d: &mut Vec<Diagnostic>,
) -> (Option<OccupancyGrid>, PathBuf) {
    let at = |span: Span, msg: String, label: &str| {
        Diagnostic::at("ward::library", file, span, msg, label)
    };
    let mut map = None;
    let mut map_path = PathBuf::new();
    if let Some(v) = doc.get("map")
        && let Some(rel) = v.as_str()
    {
        map_path = dir.join(rel);
        let loaded = crate::diag::inside(&map_path, dir)
            .map_err(|why| vec![Diagnostic::new("ward::outside", why.to_string())])
            .and_then(|()| super::load_map(&map_path));
        match loaded {
            Ok(m) => map = Some(m),
            Err(errs) => {
                let why = errs.first().map(|e| e.message.clone()).unwrap_or_default();
                d.push(
                    at(
                        v.span,
                        format!("the ward's map cannot be loaded: {why}"),
                        "this map",
                    )
                    .with_help(
                        if errs.iter().any(|e| e.code.ends_with("::outside")) {
                            crate::diag::OUTSIDE_HELP
                        } else {
                            "the path is relative to the location library"
                        },
                    ),
                );
                d.extend(errs.into_iter().filter(|e| e.file.is_some()));
            }
        }
    }
    (map, map_path)
}

/// The template directory `templates:` names (inside the ward's directory) and its library:
/// named, it must be there (a mission would otherwise drive to a tray before finding out); not
/// named, only missions that look at trays mind.
fn ward_templates(
    file: &Arc<SourceFile>,
    doc: &Value,
    dir: &Path,
    d: &mut Vec<Diagnostic>,
) -> (
    Option<PathBuf>,
    Option<Arc<crate::vision::library::Library>>,
) {
    let at = |span: Span, msg: String, label: &str| {
        Diagnostic::at("ward::library", file, span, msg, label)
    };
    let templates = match doc.get("templates") {
        Some(v) => match v.as_str() {
            Some(rel) => match crate::diag::inside(&dir.join(rel), dir) {
                Ok(()) => Some(dir.join(rel)),
                Err(why) => {
                    d.push(
                        at(
                            v.span,
                            format!("the template library {why}"),
                            "this directory",
                        )
                        .with_help(crate::diag::OUTSIDE_HELP),
                    );
                    None
                }
            },
            None => None,
        },
        None => None,
    };
    let library = match (&templates, doc.get("templates")) {
        (Some(tdir), Some(v)) if !tdir.join("library.yaml").is_file() => {
            d.push(
                at(
                    v.span,
                    format!(
                        "the template library {} is missing: {}",
                        tdir.display(),
                        if tdir.is_dir() {
                            "the directory has no library.yaml"
                        } else {
                            "no such directory"
                        }
                    ),
                    "this directory",
                )
                .with_help("the path is relative to the location library; make a library with `errand templates generate --out DIR`, or remove `templates:` for a ward without trays"),
            );
            None
        }
        (Some(dir), Some(v)) if dir.join("library.yaml").is_file() => {
            match crate::vision::library::Library::load(dir) {
                Ok(l) => Some(Arc::new(l)),
                Err(ds) => {
                    let (line, _) = file.line_col(v.span.start);
                    for x in ds {
                        d.push(x.with_help(format!(
                            "the template library named at {}:{line}",
                            file.name()
                        )));
                    }
                    None
                }
            }
        }
        _ => None,
    };
    (templates, library)
}

/// A location whose keys and values [`FORMAT`] has checked: what is left is its name (typed in
/// serial requests) and its angle (radians, with a hint when it looks like degrees).
fn parse_location(
    file: &Arc<SourceFile>,
    name: String,
    name_span: Span,
    v: &Value,
    d: &mut Vec<Diagnostic>,
) -> Option<Location> {
    let at = |span: Span, msg: String, label: &str| {
        Diagnostic::at("ward::location", file, span, msg, label)
    };
    let ok_name = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if !ok_name {
        d.push(
            at(name_span, format!("`{name}` cannot be a location name"), "not a name")
                .with_help("names start with a letter and hold letters, digits, `_` and `-` (they are typed in serial requests)"),
        );
    }
    v.as_map()?;
    let p = v.get("pose")?;
    let Kind::Seq(items) = &p.kind else {
        return None;
    };
    let pose: [f64; 3] = items
        .iter()
        .map(Value::number)
        .collect::<Option<Vec<f64>>>()?
        .try_into()
        .ok()?;
    let theta = pose[2];
    if theta.abs() > 2.0 * PI + 1e-9 {
        let mut diag = at(
            items.get(2).map_or(p.span, |i| i.span),
            format!("location `{name}`: the angle {theta} is not in radians (−2π…2π)"),
            "angle out of range",
        );
        diag = if theta.abs() <= 360.0 {
            diag.with_help(format!(
                "angles are radians: {theta}° is {:.4}",
                theta.to_radians()
            ))
        } else {
            diag.with_help("give theta in radians, between −π and π")
        };
        d.push(diag);
        return None;
    }
    let kind = v
        .get("kind")
        .and_then(Value::as_str)
        .and_then(|s| LocationKind::ALL.iter().find(|(n, _)| *n == s))
        .map_or(LocationKind::Waypoint, |(_, k)| *k);
    let bins = match v.get("bins").map(|b| &b.kind) {
        Some(Kind::Seq(items)) => items
            .iter()
            .filter_map(|i| i.as_str().map(str::to_string))
            .collect(),
        _ => Vec::new(),
    };
    ok_name.then_some(Location {
        name,
        pose,
        kind,
        bins,
        span: name_span,
        cell: (0, 0),
        problem: None,
    })
}

/// The template directory a location library names (`templates:`, relative to the file), if
/// the file reads and names one. For tools that need the templates but not the ward.
pub fn templates_dir(locations: &Path) -> Option<PathBuf> {
    let file = crate::diag::read_text(
        locations,
        &locations.display().to_string(),
        "ward::read",
        "the location library",
    )
    .ok()?;
    let doc = parse_yaml(&file).ok()?;
    let rel = doc.get("templates")?.as_str()?;
    Some(
        locations
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
            .join(rel),
    )
}

/// `robot: tray_camera:`: the calibration file read, checked against the tray camera's image
/// size and scale (templates are matched at `mm_per_px` at the image centre).
fn tray_camera(
    file: &Arc<SourceFile>,
    dir: &Path,
    v: &Value,
    d: &mut Vec<Diagnostic>,
) -> Option<(Lens, TrayFit)> {
    let here = |span, msg: String, label: &str| {
        Diagnostic::at("ward::key", file, span, msg, label.to_string())
    };
    let cal = v.get("calibration")?;
    let rel = cal.as_str()?;
    let path = dir.join(rel);
    if let Err(why) = crate::diag::inside(&path, dir) {
        d.push(
            here(
                cal.span,
                format!("the camera calibration {why}"),
                "this file",
            )
            .with_help(crate::diag::OUTSIDE_HELP),
        );
        return None;
    }
    let hv = v.get("height_m")?;
    let height_m = hv.number()?;
    let tilt = v
        .get("tilt_deg")
        .map_or(Some(0.0), Value::number)?
        .to_radians();
    let info = match super::camera_info::load(&path) {
        Ok(i) => i,
        Err(mut e) => {
            d.append(&mut e);
            return None;
        }
    };
    let lens = Lens {
        fx: info.k[0],
        fy: info.k[1],
        cx: info.k[2],
        cy: info.k[3],
        dist: info.dist,
        height_m,
        tilt,
    };
    Some((
        lens,
        TrayFit {
            size: info.size,
            calibration: cal.span,
            height: hv.span,
        },
    ))
}

/// What the tray camera's calibration must agree with in the camera of the robot connected,
/// and where `locations.yaml` says it.
#[derive(Debug, Clone)]
struct TrayFit {
    /// The image size it was calibrated at.
    size: (u32, u32),
    calibration: Span,
    height: Span,
}

impl Ward {
    /// Why the ward's tray camera calibration does not fit the tray camera of the robot
    /// connected (`width`×`height` pixels, templates matched at `mm_per_px`), if it does not:
    /// another image size, or a height and focal length that see the tray at another scale.
    /// Checked when a robot is built or connected, against its own camera.
    pub fn tray_camera_problem(
        &self,
        width: u32,
        height: u32,
        mm_per_px: f64,
    ) -> Option<Diagnostic> {
        let (lens, fit) = self.tray_lens.as_ref().zip(self.tray_fit.as_ref())?;
        let here = |span, msg: String, label: &str| {
            Diagnostic::at("ward::key", &self.file, span, msg, label.to_string())
        };
        if fit.size != (width, height) {
            return Some(here(
                fit.calibration,
                format!(
                    "the calibration is of a {}×{} image, but the tray camera takes {width}×{height}",
                    fit.size.0, fit.size.1
                ),
                "another image size",
            ));
        }
        // Templates are matched at the camera's mm per pixel: the lens must see the tray at
        // that scale where its axis meets it (within 10 %).
        let (h, tilt) = (lens.height_m, lens.tilt);
        let seen = 1000.0 * h / (tilt.cos() * lens.fx);
        if (seen / mm_per_px - 1.0).abs() > 0.1 {
            return Some(
                here(
                    fit.height,
                    format!(
                        "at {h} m with fx {} px the camera sees {seen:.3} mm a pixel, not the {mm_per_px} mm its templates are matched at",
                        lens.fx
                    ),
                    "another scale",
                )
                .with_help(format!(
                    "mount it at {:.3} m (or give the height it is at)",
                    mm_per_px * tilt.cos() * lens.fx / 1000.0
                )),
            );
        }
        None
    }
}
