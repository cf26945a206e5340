//! What a vehicle says: the `state` body (§6.10.6), its position and velocity, and the
//! `factsheet` (§6.15). Pure functions of the order book and what the robot holds, so every
//! message is built (and tested) without a broker; every text the state repeats from master
//! control is cut to [`limits::TEXT_LEN`], so a state always fits in [`limits::MSG_LEN`].

use std::time::Duration;

use serde_json::{Map, Value, json};

use super::steps::NODE_ACTIONS;
use crate::vda::msg::{cut, limits};
use crate::vda::order::{Book, THETA_MAX, map_id};
use crate::world::Ward;

/// How often the state is published when nothing changes (§6.10: at least every 30 s).
pub const STATE_EVERY: Duration = Duration::from_secs(30);

/// The instant actions errand takes: name, what it does, its parameters.
pub const INSTANT_ACTIONS: [(&str, &str, &[super::steps::Param]); 6] = [
    (
        "startPause",
        "stop driving; an action under way runs to its end",
        &[],
    ),
    ("stopPause", "drive on", &[]),
    (
        "cancelOrder",
        "stop, fail the actions left, end the order",
        &[],
    ),
    ("stateRequest", "publish the state now", &[]),
    ("factsheetRequest", "publish the factsheet now", &[]),
    (
        "initPosition",
        "set the dead-reckoned pose while standing, on free floor of the ward's map",
        &[
            ("x", "FLOAT", false, "metres on the ward's map"),
            ("y", "FLOAT", false, "metres on the ward's map"),
            (
                "theta",
                "FLOAT",
                true,
                "heading, radians (the current one when left out)",
            ),
            (
                "mapId",
                "STRING",
                true,
                "the ward's map (its map file's stem)",
            ),
            (
                "lastNodeId",
                "STRING",
                true,
                "the node the vehicle stands on",
            ),
        ],
    ),
];

/// What the state reports beside the order book.
pub struct Standing<'a> {
    /// The instrument on the magnet, if any.
    pub held: Option<&'a crate::grip::Held>,
    /// Moving now.
    pub driving: bool,
    /// Paused by master control.
    pub paused: bool,
}

/// `v` rounded to `digits` decimals; 0 for what is not finite (JSON has no NaN).
pub fn round(v: f64, digits: i32) -> f64 {
    let k = 10f64.powi(digits);
    let r = (v * k).round() / k;
    if r.is_finite() { r } else { 0.0 }
}

/// How sure the dead-reckoned position is, 0…1: 1 right after the sonars matched walls on the
/// map, falling by e every 10 m driven on encoders and heading alone.
pub fn localization_score(since_fix_m: f64) -> f64 {
    (-since_fix_m.max(0.0) / 10.0).exp()
}

/// The position's likely error, metres: 2 cm at a wall fix, growing 2 % of the distance driven
/// since (the encoders' slip and the heading's drift, as the simulator's defaults make them).
pub fn deviation_range(since_fix_m: f64) -> f64 {
    0.02 + 0.02 * since_fix_m.max(0.0)
}

/// The vehicle's position: dead reckoned, with how sure it is; theta in [−π, π].
pub fn position(ward: &Ward, pose: [f64; 3], since_fix_m: f64) -> Value {
    json!({
        "x": round(pose[0], 4),
        "y": round(pose[1], 4),
        "theta": angle(pose[2]),
        "mapId": map_id(ward),
        "positionInitialized": true,
        "localizationScore": round(localization_score(since_fix_m), 3),
        "deviationRange": round(deviation_range(since_fix_m), 3),
    })
}

/// An angle as the schemas bound it: wrapped into [−π, π] and rounded to 4 decimals, never
/// past the schemas' bound (π rounds to 3.1416, above their 3.14159265359).
pub fn angle(theta: f64) -> f64 {
    round(crate::geom::wrap_angle(theta), 4).clamp(-THETA_MAX, THETA_MAX)
}

/// The velocity in the vehicle's frame.
pub fn velocity(v: [f64; 3]) -> Value {
    json!({
        "vx": round(v[0], 4),
        "vy": round(v[1], 4),
        "omega": round(v[2], 4),
    })
}

/// The state message's body (§6.10.6), without header, position and velocity.
pub fn state(b: &Book, s: &Standing<'_>) -> Map<String, Value> {
    let nodes: Vec<Value> = b
        .nodes
        .iter()
        .map(|s| {
            let mut n = json!({
                "nodeId": s.node.node_id,
                "sequenceId": s.node.sequence_id,
                "released": s.node.released,
            });
            if let (Some(o), Some(p)) = (n.as_object_mut(), &s.node.node_position) {
                let mut pos = json!({"x": p.x, "y": p.y, "mapId": p.map_id});
                if let (Some(t), Some(po)) = (p.theta, pos.as_object_mut()) {
                    po.insert("theta".into(), t.into());
                }
                o.insert("nodePosition".into(), pos);
            }
            n
        })
        .collect();
    let edges: Vec<Value> = b
        .edges
        .iter()
        .map(|e| json!({"edgeId": e.edge_id, "sequenceId": e.sequence_id, "released": e.released}))
        .collect();
    let actions: Vec<Value> = b
        .actions
        .iter()
        .map(|s| {
            let mut a = json!({
                "actionId": s.action.action_id,
                "actionType": s.action.action_type,
                "actionStatus": s.status.word(),
            });
            if let Some(o) = a.as_object_mut() {
                if let Some(d) = &s.action.action_description {
                    o.insert("actionDescription".into(), cut(d, limits::TEXT_LEN).into());
                }
                if let Some(r) = &s.result {
                    o.insert("resultDescription".into(), cut(r, limits::TEXT_LEN).into());
                }
            }
            a
        })
        .collect();
    let errors: Vec<Value> = b
        .errors
        .iter()
        .map(|e| {
            json!({
                "errorType": e.kind,
                "errorLevel": if e.fatal { "FATAL" } else { "WARNING" },
                "errorDescription": e.description,
                "errorReferences": e.references.iter().map(|(k, v)| json!({"referenceKey": k, "referenceValue": v})).collect::<Vec<_>>(),
            })
        })
        .collect();
    let loads: Vec<Value> = s
        .held
        .iter()
        .map(|h| {
            json!({
                "loadId": h.instance,
                "loadType": h.kind,
                "loadPosition": "gripper",
                "weight": round(h.weight_g / 1000.0, 4),
            })
        })
        .collect();
    let mut m = Map::new();
    m.insert("orderId".into(), b.order_id.clone().into());
    m.insert("orderUpdateId".into(), b.order_update_id.into());
    m.insert("lastNodeId".into(), b.last_node_id.clone().into());
    m.insert("lastNodeSequenceId".into(), b.last_node_seq.into());
    m.insert("nodeStates".into(), nodes.into());
    m.insert("edgeStates".into(), edges.into());
    m.insert("driving".into(), s.driving.into());
    m.insert("paused".into(), s.paused.into());
    m.insert("newBaseRequest".into(), false.into());
    m.insert("loads".into(), loads.into());
    m.insert("actionStates".into(), actions.into());
    // errand's robots report no battery: the schema requires the field.
    m.insert(
        "batteryState".into(),
        json!({"batteryCharge": 100.0, "charging": false}),
    );
    m.insert("operatingMode".into(), "AUTOMATIC".into());
    m.insert("errors".into(), errors.into());
    m.insert(
        "safetyState".into(),
        json!({"eStop": "NONE", "fieldViolation": false}),
    );
    m
}

/// The factsheet's body (§6.15), from the ward's robot and the actions errand has;
/// `missions`: the mission files an `errandMission` may name.
pub fn factsheet(
    ward: &Ward,
    geometry: &crate::robot::Geometry,
    accel_mps2: f64,
    missions: &[String],
) -> Map<String, Value> {
    let r = geometry.radius_m;
    // The heaviest instrument of the ward's template library, kilograms.
    let heaviest = ward.library.as_ref().map_or(0.0, |l| {
        l.instruments.iter().map(|i| i.weight_g).fold(0.0, f64::max) / 1000.0
    });
    let params = |params: &[super::steps::Param], name: &str| -> Vec<Value> {
        params
            .iter()
            .map(|(k, t, optional, d)| {
                let mut d = (*d).to_string();
                if name == "errandMission" && *k == "mission" {
                    d = format!(
                        "{d}: {}",
                        if missions.is_empty() {
                            "none (the ward has no missions/ directory)".to_string()
                        } else {
                            missions.join(", ")
                        }
                    );
                }
                json!({"key": k, "valueDataType": t, "description": d, "isOptional": optional})
            })
            .collect()
    };
    let mut actions: Vec<Value> = NODE_ACTIONS
        .iter()
        .map(|(name, doc, p)| {
            json!({
                "actionType": name,
                "actionDescription": doc,
                "actionScopes": ["NODE"],
                "actionParameters": params(p, name),
                // `blockingTypes` is left out: 2.1.0's schema puts its enum on the array
                // itself, so no value of it validates.
            })
        })
        .collect();
    actions.extend(INSTANT_ACTIONS.iter().map(|(name, doc, p)| {
        json!({"actionType": name, "actionDescription": doc, "actionScopes": ["INSTANT"],
               "actionParameters": params(p, name)})
    }));
    let half_base = geometry.wheel_base_m / 2.0;
    let wheel = |y: f64| {
        json!({
            "type": "DRIVE", "isActiveDriven": true, "isActiveSteered": false,
            "position": {"x": 0.0, "y": y},
            "diameter": geometry.wheel_radius_m * 2.0, "width": 0.03,
        })
    };
    let circle: Vec<Value> = (0..16)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 16.0;
            json!({"x": round(r * a.cos(), 4), "y": round(r * a.sin(), 4)})
        })
        .collect();
    let mut m = Map::new();
    m.insert(
        "typeSpecification".into(),
        json!({
            "seriesName": "errand",
            "seriesDescription": "hospital instrument runner: dead reckoning with ultrasonic avoidance, tray vision, electromagnetic gripper",
            "agvKinematic": "DIFF",
            "agvClass": "CARRIER",
            "maxLoadMass": round(heaviest, 3),
            "localizationTypes": ["DMC"],
            "navigationTypes": ["AUTONOMOUS"],
        }),
    );
    m.insert(
        "physicalParameters".into(),
        json!({
            "speedMin": 0.0,
            "speedMax": geometry.max_speed_mps,
            "accelerationMax": accel_mps2,
            "decelerationMax": accel_mps2,
            // A vehicle of one height: 2.0 requires heightMin, 2.1 takes it.
            "heightMin": 1.0,
            "heightMax": 1.0,
            "width": 2.0 * r,
            "length": 2.0 * r,
        }),
    );
    m.insert(
        "protocolLimits".into(),
        json!({
            "maxStringLens": {
                "msgLen": limits::MSG_LEN,
                "idLen": limits::ID_LEN,
                "enumLen": limits::ENUM_LEN,
            },
            "maxArrayLens": {
                "order.nodes": limits::ORDER_NODES,
                "order.edges": limits::ORDER_EDGES,
                "node.actions": limits::NODE_ACTIONS,
                "edge.actions": limits::EDGE_ACTIONS,
                "actions.actionsParameters": limits::ACTION_PARAMETERS,
                "instantActions": limits::INSTANT_ACTIONS,
                "state.errors": limits::STATE_ERRORS,
                "error.errorReferences": limits::ERROR_REFERENCES,
            },
            "timing": {
                "minOrderInterval": 0.05,
                "minStateInterval": 0.05,
                "defaultStateInterval": STATE_EVERY.as_secs_f64(),
                "visualizationInterval": 0.5,
            },
        }),
    );
    m.insert(
        "protocolFeatures".into(),
        json!({
            "optionalParameters": [
                {"parameter": "order.nodes.nodePosition", "support": "SUPPORTED", "description": "a node that is not a location of the ward"},
                {"parameter": "order.edges.maxSpeed", "support": "SUPPORTED"},
            ],
            "agvActions": actions,
        }),
    );
    m.insert(
        "agvGeometry".into(),
        json!({
            "wheelDefinitions": [wheel(half_base), wheel(-half_base)],
            "envelopes2d": [{"set": "footprint", "polygonPoints": circle, "description": "the robot's footprint circle"}],
        }),
    );
    m.insert(
        "loadSpecification".into(),
        json!({
            "loadPositions": ["gripper"],
            "loadSets": [{"setName": "instrument", "loadType": "surgical instrument", "loadPositions": ["gripper"], "maxWeight": round(heaviest, 3)}],
        }),
    );
    m
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing, reason = "tests")]
    use super::*;
    use crate::vda::msg::{Action, ActionParameter, BlockingType, Node};
    use crate::vda::order::{ActionState, Status, Stop, VdaError};

    fn held(instance: &str, weight_g: f64) -> crate::grip::Held {
        crate::grip::Held {
            id: "scissors-mayo".into(),
            instance: instance.into(),
            kind: "scissors".into(),
            weight_g,
            current_a: 0.8,
            from: "central_supply".into(),
            hangs: None,
        }
    }

    fn long(c: char) -> String {
        std::iter::repeat_n(c, 100_000).collect()
    }

    fn action(id: &str, description: Option<String>) -> Action {
        Action {
            action_type: "detectObject".into(),
            action_id: id.into(),
            action_description: description,
            blocking_type: BlockingType::Hard,
            action_parameters: Some(vec![ActionParameter {
                key: "objectType".into(),
                value: long('p').into(),
            }]),
        }
    }

    /// The largest book master control can make the vehicle hold (every limit at its most,
    /// every text at its longest) still gives a state well under the message limit.
    #[test]
    fn the_largest_state_fits_in_a_message() {
        let id = |c: char, k: usize| format!("{c}{k:0>width$}", width = limits::ID_LEN - 1);
        let mut b = Book {
            order_id: id('o', 0),
            last_node_id: id('n', 0),
            ..Book::default()
        };
        for k in 0..limits::ORDER_NODES {
            b.nodes.push(Stop {
                node: Node {
                    node_id: id('n', k),
                    sequence_id: 2 * k as u64,
                    released: true,
                    node_position: Some(crate::vda::msg::NodePosition {
                        x: 1e300,
                        y: -1e300,
                        theta: Some(3.0),
                        allowed_deviation_xy: None,
                        allowed_deviation_theta: None,
                        map_id: id('m', k),
                    }),
                    actions: Vec::new(),
                },
                at: (0.0, 0.0, None),
                place: None,
                deviation_m: 0.5,
            });
            for j in 0..limits::NODE_ACTIONS {
                b.actions.push(ActionState {
                    action: action(&id('a', k * 100 + j), Some(long('d'))),
                    status: Status::Failed,
                    result: Some(long('r')),
                    node_seq: Some(2 * k as u64),
                });
            }
        }
        for k in 0..crate::vda::order::KEEP_INSTANT {
            b.actions.push(ActionState {
                action: action(&id('i', k), Some(long('d'))),
                status: Status::Failed,
                result: Some(long('r')),
                node_seq: None,
            });
        }
        for k in 0..limits::STATE_ERRORS * 4 {
            b.report(VdaError::warning(
                "instantActionError",
                format!("{k}{}", long('e')),
                (0..100)
                    .map(|j| (format!("{j}{}", long('k')), long('v')))
                    .collect(),
            ));
        }
        assert_eq!(b.errors.len(), limits::STATE_ERRORS);
        assert!(
            b.errors
                .iter()
                .all(|e| e.references.len() == limits::ERROR_REFERENCES)
        );
        let held = held(&id('h', 0), 60.0);
        let s = Standing {
            held: Some(&held),
            driving: true,
            paused: false,
        };
        let text = Value::Object(state(&b, &s)).to_string();
        assert!(
            text.len() < limits::MSG_LEN / 2,
            "the largest state is {} bytes",
            text.len()
        );
        assert!(text.contains('…'), "long texts are cut");
    }

    #[test]
    fn loads_list_what_the_magnet_holds() {
        let held = held("scissors-mayo#1", 61.0);
        let b = Book::default();
        let with = state(
            &b,
            &Standing {
                held: Some(&held),
                driving: false,
                paused: false,
            },
        );
        assert_eq!(
            with["loads"],
            json!([{"loadId": "scissors-mayo#1", "loadType": "scissors", "loadPosition": "gripper", "weight": 0.061}])
        );
        let without = state(
            &b,
            &Standing {
                held: None,
                driving: false,
                paused: true,
            },
        );
        assert_eq!(without["loads"], json!([]));
        assert_eq!(without["paused"], json!(true));
    }

    #[test]
    fn angles_stay_within_the_schemas_bounds() {
        // corridor_east's θ in locations.yaml: just past π.
        let past_pi = std::f64::consts::PI + 7.3e-6;
        for t in [past_pi, -past_pi, 7.0, std::f64::consts::PI, -100.0] {
            let a = angle(t);
            assert!(a.abs() <= THETA_MAX, "{t} → {a}");
        }
        // Just past π is just past −π: wrapped, then held inside the bound.
        assert_eq!(angle(past_pi), -THETA_MAX);
        assert_eq!(angle(0.5), 0.5);
        assert_eq!(round(f64::NAN, 3), 0.0);
    }

    #[test]
    fn the_factsheet_declares_its_limits_and_every_actions_parameters() {
        let ward =
            Ward::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("locations.yaml"))
                .unwrap();
        let f = factsheet(
            &ward,
            &crate::robot::Geometry::default(),
            0.5,
            &["missions/inspect.yaml".to_string()],
        );
        let limits = &f["protocolLimits"];
        assert_eq!(limits["maxStringLens"]["msgLen"], json!(limits::MSG_LEN));
        assert_eq!(
            limits["maxArrayLens"]["instantActions"],
            json!(limits::INSTANT_ACTIONS)
        );
        let actions = f["protocolFeatures"]["agvActions"].as_array().unwrap();
        let init = actions
            .iter()
            .find(|a| a["actionType"] == "initPosition")
            .unwrap();
        let keys: Vec<&str> = init["actionParameters"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["key"].as_str().unwrap())
            .collect();
        assert_eq!(keys, ["x", "y", "theta", "mapId", "lastNodeId"]);
        let mission = actions
            .iter()
            .find(|a| a["actionType"] == "errandMission")
            .unwrap();
        assert!(
            mission["actionParameters"][0]["description"]
                .as_str()
                .unwrap()
                .contains("missions/inspect.yaml")
        );
    }
}
