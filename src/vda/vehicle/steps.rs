//! What each node action runs: the node actions errand has, the small mission each one is
//! (files in `src/vda/missions/`, built into the binary), the mission files an `errandMission`
//! may name, and what a finished action's `resultDescription` says.
//!
//! A master control names an `errandMission` only from the list the vehicle offers (the mission
//! files in the ward's `missions/` directory when it started, in its factsheet): the name is
//! looked up in that list, so nothing master control sends ever becomes a path that is opened.

use std::path::Path;

use serde_json::Value;

use super::VehicleConfig;
use crate::bt::Tree;
use crate::vda::msg::{Action, cut};
use crate::vda::order::Stop;

/// An action's parameter for the factsheet: key, value type, optional, what it is.
pub type Param = (&'static str, &'static str, bool, &'static str);

/// The node actions errand has, with their parameters, for the factsheet and the checks.
pub const NODE_ACTIONS: [(&str, &str, &[Param]); 4] = [
    (
        "pick",
        "identify the instrument in the tray at this location and pick it with the electromagnetic gripper (the same instrument twice, then look again); with `aside`, dig it out as `fetch` does; give loadId or item",
        &[
            (
                "loadId",
                "STRING",
                false,
                "the instrument's library id (`item` is taken in its place)",
            ),
            (
                "item",
                "STRING",
                true,
                "the instrument's library id, in place of loadId",
            ),
            (
                "aside",
                "STRING",
                true,
                "a location where instruments lying on it are set aside",
            ),
        ],
    ),
    (
        "drop",
        "deliver the instrument in the gripper into this location's bin for its kind",
        &[],
    ),
    (
        "detectObject",
        "identify what lies in the tray here: the instrument on top that could be picked",
        &[(
            "objectType",
            "STRING",
            true,
            "only instruments of this kind (scissors, forceps, ...)",
        )],
    ),
    (
        "errandMission",
        "run an errand mission file the vehicle offers; every other parameter is one of its --param values",
        &[(
            "mission",
            "STRING",
            false,
            "the mission, as the vehicle offers it",
        )],
    ),
];

/// `pick` without digging: the instrument identified and picked, twice over.
const PICK: &str = include_str!("../missions/pick.yaml");
/// `pick` with `aside`: digging the instrument out as `missions/fetch.yaml` does.
const PICK_DIGGING: &str = include_str!("../missions/pick_digging.yaml");
/// `drop`: the held instrument into its bin here.
const DROP: &str = include_str!("../missions/drop.yaml");
/// `detectObject`: what could be picked here.
const DETECT: &str = include_str!("../missions/detect.yaml");
/// `detectObject` with `objectType`: what of that kind could be picked here.
const DETECT_KIND: &str = include_str!("../missions/detect_kind.yaml");

/// The built-in missions, by name, for the tests.
pub const BUILT_IN: [(&str, &str); 5] = [
    ("pick", PICK),
    ("pick_digging", PICK_DIGGING),
    ("drop", DROP),
    ("detect", DETECT),
    ("detect_kind", DETECT_KIND),
];

/// At most this many mission files are offered, found at most this deep.
const MAX_OFFERED: usize = 1000;
const MAX_DEPTH: usize = 4;

/// The mission files a master control may name in `errandMission`: every `.yaml`, `.yml` and
/// `.rhai` file under `ward_dir/missions` (subdirectories to 4 levels), named by its path
/// from `ward_dir` with `/` (`missions/inspect.yaml`), sorted. A symbolic link that leads out
/// of that directory is not offered.
pub fn offered(ward_dir: &Path) -> Vec<String> {
    let root = ward_dir.join("missions");
    let Ok(real_root) = root.canonicalize() else {
        return Vec::new();
    };
    let mut found = Vec::new();
    let mut dirs = vec![(root, 0usize)];
    while let Some((dir, depth)) = dirs.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
        entries.sort();
        for p in entries {
            let Ok(real) = p.canonicalize() else {
                continue;
            };
            if !real.starts_with(&real_root) {
                continue;
            }
            if real.is_dir() {
                if depth + 1 < MAX_DEPTH {
                    dirs.push((p, depth + 1));
                }
                continue;
            }
            let mission = p
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e, "yaml" | "yml" | "rhai"));
            let name = p.strip_prefix(ward_dir).ok().and_then(|r| {
                r.components()
                    .map(|c| c.as_os_str().to_str())
                    .collect::<Option<Vec<_>>>()
                    .map(|parts| parts.join("/"))
            });
            if let (true, Some(name)) = (mission && real.is_file(), name) {
                found.push(name);
            }
            if found.len() >= MAX_OFFERED {
                found.sort();
                return found;
            }
        }
    }
    found.sort();
    found
}

/// The mission an order's action runs at `stop`, built and checked against the ward (so a
/// mistake is an `orderError` when the order arrives, and the same mission runs later).
pub fn action_tree(cfg: &VehicleConfig, a: &Action, s: &Stop) -> Result<Tree, String> {
    let ward = &cfg.ward;
    let here = || {
        s.place.clone().ok_or_else(|| {
            format!(
                "`{}` at node `{}`: the node is at no location of the ward",
                a.action_type, s.node.node_id
            )
        })
    };
    let (text, params): (&str, Vec<(String, String)>) = match a.action_type.as_str() {
        "pick" => {
            let from = here()?;
            let Some(item) = a.param("loadId").or_else(|| a.param("item")) else {
                return Err(format!(
                    "pick `{}` names no instrument: give the parameter loadId (or item), a library id",
                    a.action_id
                ));
            };
            let mut params = vec![("item".to_string(), item), ("from".to_string(), from)];
            let text = if let Some(aside) = a.param("aside") {
                params.push(("aside".into(), aside));
                PICK_DIGGING
            } else {
                PICK
            };
            (text, params)
        }
        "drop" => {
            let to = here()?;
            if ward.location(&to).is_some_and(|l| l.bins.is_empty()) {
                return Err(format!("drop `{}` at `{to}`: it has no bins", a.action_id));
            }
            (DROP, vec![("to".to_string(), to)])
        }
        "detectObject" => match a.param("objectType") {
            Some(kind) => (DETECT_KIND, vec![("kind".to_string(), kind)]),
            None => (DETECT, Vec::new()),
        },
        "errandMission" => return mission_tree(cfg, a),
        other => {
            let known: Vec<&str> = NODE_ACTIONS.iter().map(|(n, _, _)| *n).collect();
            let hint = crate::diag::did_you_mean(other, known.iter().copied())
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
            return Err(format!(
                "action `{other}` at node `{}` is not one this vehicle has{hint}; on nodes it has {}",
                s.node.node_id,
                known.join(", ")
            ));
        }
    };
    let name = format!("vda_{}", a.action_type);
    let tree = crate::mission::load_text(&name, text, crate::actions::ROBOT_ACTIONS)
        .map_err(|d| said(&name, &d))?;
    crate::mission::prepare(&tree, ward, &params)
        .map_err(|d| said(&format!("`{}` `{}`", a.action_type, a.action_id), &d))
}

/// `errandMission`: a mission the vehicle offers, with the other parameters as its `--param`s.
fn mission_tree(cfg: &VehicleConfig, a: &Action) -> Result<Tree, String> {
    let Some(file) = a.param("mission") else {
        return Err(format!(
            "errandMission `{}` names no mission: give the parameter mission, one of those the factsheet lists",
            a.action_id
        ));
    };
    if !cfg.missions.contains(&file) {
        let hint = crate::diag::did_you_mean(&file, cfg.missions.iter().map(String::as_str))
            .map(|s| format!(" (did you mean `{s}`?)"))
            .unwrap_or_default();
        let offered = if cfg.missions.is_empty() {
            "it offers none (the ward has no missions/ directory)".to_string()
        } else {
            format!("it offers {}", cfg.missions.join(", "))
        };
        return Err(format!(
            "errandMission `{}`: `{}` is not a mission this vehicle offers{hint}; {offered}",
            a.action_id,
            crate::diag::printable(&cut(&file, 80))
        ));
    }
    let path = cfg.ward_dir.join(&file);
    let ward = &cfg.ward;
    let tree = crate::mission::load_in(&path, crate::actions::ROBOT_ACTIONS, ward)
        .map_err(|d| said(&format!("errandMission `{file}`"), &d))?;
    let params: Vec<(String, String)> = a
        .action_parameters
        .as_deref()
        .unwrap_or_default()
        .iter()
        .filter(|p| p.key != "mission")
        .map(|p| {
            let v = match &p.value {
                Value::String(s) => s.clone(),
                v => v.to_string(),
            };
            (p.key.clone(), v)
        })
        .collect();
    crate::mission::prepare(&tree, ward, &params)
        .map_err(|d| said(&format!("errandMission `{file}`"), &d))
}

/// What a finished action's `resultDescription` says.
pub fn result_of(
    a: &Action,
    summary: &crate::session::Summary,
    events: Option<&[crate::trace::Event]>,
) -> String {
    match a.action_type.as_str() {
        "pick" => summary.picks.iter().rev().find(|p| p.ok).map_or_else(
            || "picked".to_string(),
            |p| {
                format!(
                    "picked {} at {} in {}",
                    p.id,
                    p.at,
                    crate::diag::count(p.attempts as usize, "attempt", "attempts")
                )
            },
        ),
        "drop" => summary.delivered.last().map_or_else(
            || "dropped".to_string(),
            |d| format!("put {} into the {} bin at {}", d.id, d.bin, d.to),
        ),
        "detectObject" => events
            .and_then(|t| t.iter().rev().find(|e| e.event == "identify"))
            .and_then(|e| e.data.as_ref())
            .map_or_else(
                || "detected".to_string(),
                |d| {
                    let on_top = d
                        .get("pick")
                        .and_then(|p| p.get("instance"))
                        .and_then(Value::as_str)
                        .unwrap_or("nothing pickable");
                    let seen: Vec<&str> = d
                        .get("instruments")
                        .and_then(Value::as_array)
                        .map(|a| {
                            a.iter()
                                .filter_map(|i| i.get("instance").and_then(Value::as_str))
                                .collect()
                        })
                        .unwrap_or_default();
                    format!("on top: {on_top}; seen: {}", seen.join(", "))
                },
            ),
        _ => format!(
            "mission `{}` succeeded in {:.1} s",
            summary.mission, summary.sim_time_s
        ),
    }
}

/// Diagnostics in one line, for a `resultDescription` or an error.
pub fn said(what: &str, d: &[crate::diag::Diagnostic]) -> String {
    let all: Vec<String> = d
        .iter()
        .map(|d| match &d.help {
            Some(h) => format!("{} ({h})", d.message),
            None => d.message.clone(),
        })
        .collect();
    format!("{what}: {}", all.join("; "))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing, reason = "tests")]
    use super::*;
    use crate::vda::msg::{ActionParameter, BlockingType, Node};

    fn root() -> &'static Path {
        Path::new(env!("CARGO_MANIFEST_DIR"))
    }

    fn cfg(ward_dir: &Path) -> VehicleConfig {
        let ward = crate::world::Ward::load(&root().join("locations.yaml")).unwrap();
        VehicleConfig::new(
            crate::vda::msg::Identity {
                interface: "uagv".into(),
                manufacturer: "errand".into(),
                serial: "t".into(),
                protocol: Default::default(),
            },
            std::sync::Arc::new(ward),
            ward_dir,
            1.5,
        )
    }

    fn act(kind: &str, params: &[(&str, &str)]) -> Action {
        Action {
            action_type: kind.into(),
            action_id: "a1".into(),
            action_description: None,
            blocking_type: BlockingType::Hard,
            action_parameters: Some(
                params
                    .iter()
                    .map(|(k, v)| ActionParameter {
                        key: (*k).into(),
                        value: (*v).into(),
                    })
                    .collect(),
            ),
        }
    }

    fn at(place: &str) -> Stop {
        Stop {
            node: Node {
                node_id: place.into(),
                sequence_id: 0,
                released: true,
                node_position: None,
                actions: Vec::new(),
            },
            at: (0.0, 0.0, None),
            place: Some(place.into()),
            deviation_m: 0.5,
        }
    }

    #[test]
    fn every_built_in_mission_loads() {
        for (name, text) in BUILT_IN {
            crate::mission::load_text(name, text, crate::actions::ROBOT_ACTIONS)
                .unwrap_or_else(|d| panic!("{name}: {}", said(name, &d)));
        }
        let c = cfg(root());
        for (kind, params) in [
            ("pick", vec![("loadId", "scissors-mayo")]),
            (
                "pick",
                vec![("item", "scissors-mayo"), ("aside", "sterile_store")],
            ),
            ("drop", vec![]),
            ("detectObject", vec![]),
            ("detectObject", vec![("objectType", "scissors")]),
        ] {
            let place = if kind == "drop" {
                "or_3"
            } else {
                "central_supply"
            };
            action_tree(&c, &act(kind, &params), &at(place))
                .unwrap_or_else(|e| panic!("{kind} {params:?}: {e}"));
        }
        let e = action_tree(&c, &act("pick", &[]), &at("central_supply")).unwrap_err();
        assert!(e.contains("names no instrument"), "{e}");
        let e = action_tree(&c, &act("lift", &[]), &at("central_supply")).unwrap_err();
        assert!(e.contains("not one this vehicle has"), "{e}");
    }

    /// A master control names only what the vehicle offers: paths out of the ward, into it
    /// past `missions/`, absolute ones and links that lead out are all the same refusal, and
    /// none of them is looked at on disk (so the refusal tells nothing of what exists).
    #[test]
    fn only_offered_missions_run() {
        let dir = tempfile::tempdir().unwrap();
        let ward_dir = dir.path().join("ward");
        std::fs::create_dir_all(ward_dir.join("missions/sub")).unwrap();
        let inspect = std::fs::read_to_string(root().join("missions/inspect.yaml")).unwrap();
        std::fs::write(ward_dir.join("missions/inspect.yaml"), &inspect).unwrap();
        std::fs::write(ward_dir.join("missions/sub/again.yaml"), &inspect).unwrap();
        std::fs::write(ward_dir.join("missions/notes.txt"), "x").unwrap();
        std::fs::write(ward_dir.join("app.yaml"), "db_password: hunter2\n").unwrap();
        std::fs::write(dir.path().join("outside.yaml"), &inspect).unwrap();
        std::os::unix::fs::symlink(
            dir.path().join("outside.yaml"),
            ward_dir.join("missions/link.yaml"),
        )
        .unwrap();
        assert_eq!(
            offered(&ward_dir),
            ["missions/inspect.yaml", "missions/sub/again.yaml"]
        );
        let mut c = cfg(&ward_dir);
        c.missions = offered(&ward_dir);
        let ok = action_tree(
            &c,
            &act("errandMission", &[("mission", "missions/inspect.yaml")]),
            &at("central_supply"),
        );
        assert!(ok.is_ok(), "{:?}", ok.err());
        for bad in [
            "app.yaml",
            "../outside.yaml",
            "missions/../app.yaml",
            "missions/link.yaml",
            "/etc/hostname",
            "../../../../../../etc/hostname",
            "missions/nope.yaml",
            "missions/notes.txt",
        ] {
            let e =
                action_tree(&c, &act("errandMission", &[("mission", bad)]), &at("x")).unwrap_err();
            assert!(
                e.contains("is not a mission this vehicle offers")
                    && e.contains("it offers missions/inspect.yaml, missions/sub/again.yaml")
                    && !e.contains("db_password")
                    && !e.contains("No such file"),
                "{bad}: {e}"
            );
        }
        assert!(offered(&dir.path().join("nowhere")).is_empty());
    }
}
