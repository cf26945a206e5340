//! The vehicle's handling of messages, without a broker or a robot: what master control sends
//! goes into the vehicle's `handle`, and what it publishes is kept by a sink.

#![allow(clippy::unwrap_used, clippy::indexing_slicing, reason = "tests")]

use std::cell::RefCell;
use std::path::Path;
use std::sync::mpsc::{Receiver, channel};

use serde_json::{Map, Value, json};

use super::*;

/// Keeps what the vehicle publishes.
#[derive(Default)]
struct Sink(RefCell<Vec<(String, Map<String, Value>)>>);

impl Bus for Sink {
    fn publish(&self, leaf: &str, body: Map<String, Value>, _retain: bool) {
        self.0.borrow_mut().push((leaf.to_string(), body));
    }
}

impl Sink {
    fn last_state(&self) -> Value {
        let all = self.0.borrow();
        let (_, s) = all.iter().rev().find(|(l, _)| l == "state").unwrap();
        Value::Object(s.clone())
    }
}

fn cfg() -> VehicleConfig {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ward = Ward::load(&root.join("locations.yaml")).unwrap();
    VehicleConfig::new(
        Identity {
            interface: "uagv".into(),
            manufacturer: "errand".into(),
            serial: "u1".into(),
            protocol: Default::default(),
        },
        Arc::new(ward),
        root,
        1.5, // the simulator's wheels (sim::WHEEL_ACCEL_MPS2, a layer above)
    )
}

const DOCK: [f64; 3] = [1.75, 2.75, std::f64::consts::FRAC_PI_2];

/// A vehicle at the dock, online, and what it published.
fn with_vehicle(f: impl FnOnce(&mut Vehicle<'_>, &Sink)) {
    let cfg = cfg();
    let sink = Sink::default();
    let (_tx, rx): (_, Receiver<Inbox>) = channel();
    let mut v = Vehicle::new(&cfg, crate::robot::Geometry::default(), &sink, &rx, DOCK);
    v.handle(Inbox::Up);
    f(&mut v, &sink);
}

fn header() -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("headerId".into(), 7.into());
    m.insert("timestamp".into(), "2026-12-16T12:00:00.00Z".into());
    m.insert("version".into(), "2.1.0".into());
    m.insert("manufacturer".into(), "errand".into());
    m.insert("serialNumber".into(), "u1".into());
    m
}

fn instant(actions: Value) -> Inbox {
    let mut m = header();
    m.insert("actions".into(), actions);
    Inbox::Instant(Value::Object(m).to_string().into_bytes())
}

fn order(id: &str, nodes: Value, edges: Value) -> Inbox {
    let mut m = header();
    m.insert("orderId".into(), id.into());
    m.insert("orderUpdateId".into(), 0.into());
    m.insert("nodes".into(), nodes);
    m.insert("edges".into(), edges);
    Inbox::Order(Value::Object(m).to_string().into_bytes())
}

fn errors(state: &Value) -> Vec<(String, String)> {
    state["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                e["errorType"].as_str().unwrap().to_string(),
                e["errorDescription"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn unknown(n: usize) -> Value {
    (0..n)
        .map(|k| json!({"actionType": format!("dance{k}"), "actionId": format!("d{k}"), "blockingType": "NONE"}))
        .collect()
}

/// The size of the largest state message published so far.
fn largest_state(sink: &Sink) -> usize {
    sink.0
        .borrow()
        .iter()
        .filter(|(l, _)| l == "state")
        .map(|(_, b)| Value::Object(b.clone()).to_string().len())
        .max()
        .unwrap()
}

/// #33 (1): one message of 12,000 unknown instant actions made the state larger than the
/// vehicle's own publish limit. Now it is refused whole, naming the limit; a message within
/// the limit reports each unknown action, and the next message clears those warnings.
#[test]
fn many_instant_actions_are_refused_and_their_warnings_cleared() {
    with_vehicle(|v, sink| {
        v.handle(instant(unknown(12_000)));
        let s = sink.last_state();
        let e = errors(&s);
        assert_eq!(e.len(), 1, "{e:?}");
        assert_eq!(e[0].0, "validationError");
        assert!(
            e[0].1.contains("at most 32") && e[0].1.contains("maxArrayLens.instantActions"),
            "{e:?}"
        );
        assert!(largest_state(sink) < 64 << 10);

        v.handle(instant(unknown(limits_instant())));
        let e = errors(&sink.last_state());
        assert_eq!(e.len(), limits_instant(), "{e:?}");
        assert!(e.iter().all(|(k, _)| k == "instantActionError"));

        v.handle(instant(
            json!([{"actionType": "stateRequest", "actionId": "s1", "blockingType": "NONE"}]),
        ));
        let s = sink.last_state();
        assert!(errors(&s).is_empty(), "{s}");
        // The ended instant actions kept stay bounded too.
        for k in 0..10 {
            v.handle(instant(
                unknown(limits_instant())
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|a| {
                        let mut a = a.clone();
                        a["actionId"] = format!("r{k}-{}", a["actionId"].as_str().unwrap()).into();
                        a
                    })
                    .collect(),
            ));
        }
        let s = sink.last_state();
        assert!(s["actionStates"].as_array().unwrap().len() <= crate::vda::order::KEEP_INSTANT);
        assert!(errors(&s).len() <= msg::limits::STATE_ERRORS);
    });
}

fn limits_instant() -> usize {
    msg::limits::INSTANT_ACTIONS
}

/// #33 (1): an order whose unknown `nodeId` is 2.5 MB was echoed twice into the state's error.
#[test]
fn a_huge_node_id_is_refused_and_not_echoed() {
    with_vehicle(|v, sink| {
        let id: String = std::iter::repeat_n('n', 2_500_000).collect();
        v.handle(order(
            "o1",
            json!([{"nodeId": id, "sequenceId": 0, "released": true, "actions": []}]),
            json!([]),
        ));
        let s = sink.last_state();
        let e = errors(&s);
        assert_eq!(e.len(), 1, "{e:?}");
        assert!(e[0].1.contains("idLen"), "{e:?}");
        assert!(largest_state(sink) < 16 << 10, "{}", largest_state(sink));
    });
}

/// #33 (2): a message over the limit is refused once, naming the limit.
#[test]
fn an_oversized_message_is_refused_naming_the_limit() {
    with_vehicle(|v, sink| {
        v.handle(Inbox::Oversized(Leaf::Order, 5 << 20));
        let e = errors(&sink.last_state());
        assert_eq!(e.len(), 1, "{e:?}");
        assert!(
            e[0].1.contains("5242880 bytes") && e[0].1.contains("msgLen"),
            "{e:?}"
        );
        // The same message again is the same single error.
        v.handle(Inbox::Oversized(Leaf::Order, 5 << 20));
        assert_eq!(errors(&sink.last_state()).len(), 1);
        assert_eq!(v.book.order_id, "");
    });
}

/// #33 (5): a node's theta of 1e17 was taken, and the node never reached.
#[test]
fn a_theta_outside_the_schemas_range_is_refused() {
    with_vehicle(|v, sink| {
        v.handle(order(
            "o1",
            json!([
                {"nodeId": "dock", "sequenceId": 0, "released": true, "actions": []},
                {"nodeId": "p", "sequenceId": 2, "released": true, "actions": [],
                 "nodePosition": {"x": 3.0, "y": 2.75, "theta": 1e17, "mapId": "ward"}},
            ]),
            json!([{"edgeId": "e", "sequenceId": 1, "released": true, "startNodeId": "dock", "endNodeId": "p", "actions": []}]),
        ));
        let e = errors(&sink.last_state());
        assert!(
            e.len() == 1 && e[0].0 == "validationError" && e[0].1.contains("[-π, π]"),
            "{e:?}"
        );
        assert_eq!(v.book.order_id, "");
    });
}

/// #33 (3): `errandMission` ran any file; now only the missions the vehicle offers.
#[test]
fn an_errand_mission_outside_the_offered_ones_is_an_order_error() {
    with_vehicle(|v, sink| {
        for (k, bad) in [
            "../../../../../../etc/hostname",
            "locations.yaml",
            "/etc/passwd",
        ]
        .into_iter()
        .enumerate()
        {
            v.handle(order(
                &format!("o{k}"),
                json!([{"nodeId": "dock", "sequenceId": 0, "released": true, "actions": [
                    {"actionType": "errandMission", "actionId": "m", "blockingType": "HARD",
                     "actionParameters": [{"key": "mission", "value": bad}]}]}]),
                json!([]),
            ));
            let e = errors(&sink.last_state());
            assert!(
                e.iter().any(|(k, d)| k == "orderError"
                    && d.contains("is not a mission this vehicle offers")
                    && d.contains("missions/inspect.yaml")),
                "{bad}: {e:?}"
            );
            assert_eq!(v.book.order_id, "", "{bad}");
        }
    });
}

/// #33 (4): a big order was checked action by action, holding up a pause behind it. Now an
/// order is at most the declared limits, a new order while one runs is refused before any
/// action is built, and each different action is built once.
#[test]
fn the_largest_order_is_checked_and_a_second_refused_before_building() {
    with_vehicle(|v, sink| {
        let nodes: Vec<Value> = (0..msg::limits::ORDER_NODES)
            .map(|k| {
                let actions: Vec<Value> = (0..msg::limits::NODE_ACTIONS)
                    .map(|j| json!({"actionType": "detectObject", "actionId": format!("a{k}-{j}"), "blockingType": "HARD"}))
                    .collect();
                let name = if k % 2 == 0 { "dock" } else { "central_supply" };
                json!({"nodeId": name, "sequenceId": 2 * k, "released": true, "actions": actions})
            })
            .collect();
        let edges: Vec<Value> = (0..msg::limits::ORDER_EDGES)
            .map(|k| {
                let (a, b) = if k % 2 == 0 { ("dock", "central_supply") } else { ("central_supply", "dock") };
                json!({"edgeId": format!("e{k}"), "sequenceId": 2 * k + 1, "released": true, "startNodeId": a, "endNodeId": b, "actions": []})
            })
            .collect();
        v.handle(order("big", nodes.clone().into(), edges.clone().into()));
        let s = sink.last_state();
        assert_eq!(s["orderId"], "big", "{:?}", errors(&s));
        // Another order while this one runs: refused, saying so.
        v.handle(order("next", nodes.into(), edges.into()));
        let e = errors(&sink.last_state());
        assert!(
            e.iter()
                .any(|(k, d)| k == "orderError" && d.contains("still running")),
            "{e:?}"
        );
    });
}

/// A pause and a resume reach the state at once.
#[test]
fn pause_and_resume_are_in_the_state() {
    with_vehicle(|v, sink| {
        v.handle(instant(
            json!([{"actionType": "startPause", "actionId": "p", "blockingType": "HARD"}]),
        ));
        assert_eq!(sink.last_state()["paused"], true);
        v.handle(instant(
            json!([{"actionType": "stopPause", "actionId": "q", "blockingType": "HARD"}]),
        ));
        let s = sink.last_state();
        assert_eq!(s["paused"], false);
        assert!(errors(&s).is_empty());
    });
}
