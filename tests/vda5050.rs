//! `errand vehicle` as a VDA 5050 2.1 vehicle, against a real broker (mosquitto, started by each
//! test on loopback) and a scripted master control: orders through to FINISHED with a pick and
//! a drop, an update extending the horizon, a cancel mid-drive, pause and resume, a broker
//! restart mid-order, bad input that never moves the robot. Every message errand publishes is
//! validated against the official JSON schema of its topic (`../shared/data/vda5050/2.1.0`).

#[path = "support/broker.rs"]
mod broker;
mod support;
use support::root;

use broker::Broker;

use std::io::Write;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use rumqttc::{Client, Event, MqttOptions, Packet, QoS};
use serde_json::{Value, json};

/// One message errand published: its topic's last level and its body.
#[derive(Debug, Clone)]
struct Msg {
    leaf: String,
    body: Value,
    at: Instant,
}

/// The scripted master control: publishes orders and instant actions, keeps every message the
/// vehicle publishes, and validates each against its topic's official schema.
struct Master {
    client: Client,
    serial: String,
    seen: Arc<(Mutex<Vec<Msg>>, Condvar)>,
    invalid: Arc<Mutex<Vec<String>>>,
    header: u64,
    version: String,
}

fn validators(version: &str) -> Vec<(String, jsonschema::Validator)> {
    let dir = support::shared_data(&format!("vda5050/{version}"));
    ["state", "connection", "factsheet", "visualization"]
        .iter()
        .map(|leaf| {
            let path = dir.join(format!("{leaf}.schema"));
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            // 2.0.0's official state schema has trailing commas (`"y",\n ]`): read past them.
            let text = trailing_commas(&text);
            let schema: Value = serde_json::from_str(&text).expect("the schema is JSON");
            let v = jsonschema::draft202012::new(&schema)
                .unwrap_or_else(|e| panic!("{leaf}.schema: {e}"));
            (leaf.to_string(), v)
        })
        .collect()
}

/// `text` without the commas before a `]` or `}`.
fn trailing_commas(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let chars: Vec<char> = text.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        if c == ',' {
            let next = chars[i + 1..].iter().find(|c| !c.is_whitespace());
            if matches!(next, Some(']') | Some('}')) {
                continue;
            }
        }
        out.push(c);
    }
    out
}

impl Master {
    fn connect(broker: &Broker, serial: &str) -> Master {
        Master::connect_speaking(broker, serial, "2.1.0")
    }

    /// A master control of VDA 5050 `version`, validating against that version's schemas.
    fn connect_speaking(broker: &Broker, serial: &str, version: &str) -> Master {
        let mut opts = MqttOptions::new(
            format!("master-{}-{serial}", std::process::id()),
            "127.0.0.1",
            broker.port,
        );
        // Sends (and, subscribed to every leaf, hears back) up to 16 MiB: the hostile tests
        // publish messages past the vehicle's limit.
        opts.set_keep_alive(Duration::from_secs(5))
            .set_max_packet_size(16 << 20, 16 << 20);
        let (client, mut conn) = Client::new(opts, 64);
        let seen: Arc<(Mutex<Vec<Msg>>, Condvar)> = Arc::default();
        let invalid: Arc<Mutex<Vec<String>>> = Arc::default();
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        {
            let (client, seen, invalid) = (client.clone(), seen.clone(), invalid.clone());
            let topic = format!("uagv/v2/errand/{serial}/+");
            let version = version.to_string();
            std::thread::spawn(move || {
                let validators = validators(&version);
                for ev in conn.iter() {
                    match ev {
                        Ok(Event::Incoming(Packet::ConnAck(_))) => {
                            client
                                .subscribe(topic.clone(), QoS::AtLeastOnce)
                                .expect("subscribe");
                        }
                        Ok(Event::Incoming(Packet::SubAck(_))) => {
                            let _ = ready_tx.send(());
                        }
                        Ok(Event::Incoming(Packet::Publish(p))) => {
                            let leaf = p.topic.rsplit('/').next().unwrap_or("").to_string();
                            if leaf == "order" || leaf == "instantActions" {
                                continue;
                            }
                            let body: Value = match serde_json::from_slice(&p.payload) {
                                Ok(v) => v,
                                Err(e) => {
                                    invalid
                                        .lock()
                                        .unwrap()
                                        .push(format!("{leaf}: not JSON: {e}"));
                                    continue;
                                }
                            };
                            match validators.iter().find(|(l, _)| *l == leaf) {
                                Some((_, v)) => {
                                    let errors: Vec<String> = v
                                        .iter_errors(&body)
                                        .map(|e| format!("{e} at {}", e.instance_path()))
                                        .collect();
                                    if !errors.is_empty() {
                                        invalid.lock().unwrap().push(format!(
                                            "{leaf} message {body} breaks the schema: {}",
                                            errors.join("; ")
                                        ));
                                    }
                                }
                                None => invalid
                                    .lock()
                                    .unwrap()
                                    .push(format!("a message on an unknown topic {}", p.topic)),
                            }
                            let (m, cv) = &*seen;
                            m.lock().unwrap().push(Msg {
                                leaf,
                                body,
                                at: Instant::now(),
                            });
                            cv.notify_all();
                        }
                        Ok(_) => {}
                        Err(_) => std::thread::sleep(Duration::from_millis(100)),
                    }
                }
            });
        }
        ready_rx
            .recv_timeout(Duration::from_secs(10))
            .expect("the master control subscribed");
        Master {
            client,
            serial: serial.into(),
            seen,
            invalid,
            header: 0,
            version: version.into(),
        }
    }

    fn header(&mut self) -> serde_json::Map<String, Value> {
        self.header += 1;
        let mut m = serde_json::Map::new();
        m.insert("headerId".into(), self.header.into());
        m.insert("timestamp".into(), "2026-12-16T12:00:00.00Z".into());
        m.insert("version".into(), self.version.clone().into());
        m.insert("manufacturer".into(), "errand".into());
        m.insert("serialNumber".into(), self.serial.clone().into());
        m
    }

    fn raw(&self, leaf: &str, bytes: Vec<u8>) {
        self.raw_retained(leaf, bytes, false);
    }

    fn raw_retained(&self, leaf: &str, bytes: Vec<u8>, retain: bool) {
        self.client
            .publish(
                format!("uagv/v2/errand/{}/{leaf}", self.serial),
                QoS::AtLeastOnce,
                retain,
                bytes,
            )
            .expect("publish");
    }

    /// An order: `nodes` as (nodeId, released, actions), edges between them released as their
    /// end node is; sequence ids from `first_seq`.
    fn order(&mut self, id: &str, update: u64, first_seq: u64, nodes: &[(&str, bool, Value)]) {
        let mut m = self.header();
        m.insert("orderId".into(), id.into());
        m.insert("orderUpdateId".into(), update.into());
        let ns: Vec<Value> = nodes
            .iter()
            .enumerate()
            .map(|(k, (n, released, actions))| {
                json!({"nodeId": n, "sequenceId": first_seq + 2 * k as u64, "released": released, "actions": actions})
            })
            .collect();
        let es: Vec<Value> = nodes
            .windows(2)
            .enumerate()
            .map(|(k, w)| {
                json!({
                    "edgeId": format!("{}-{}", w[0].0, w[1].0),
                    "sequenceId": first_seq + 2 * k as u64 + 1,
                    "released": w[1].1,
                    "startNodeId": w[0].0, "endNodeId": w[1].0, "actions": [],
                })
            })
            .collect();
        m.insert("nodes".into(), ns.into());
        m.insert("edges".into(), es.into());
        self.send("order", Value::Object(m));
    }

    /// An order written out whole: its nodes and edges as JSON.
    fn order_json(&mut self, id: &str, update: u64, nodes: Value, edges: Value) {
        let mut o = self.header();
        o.insert("orderId".into(), id.into());
        o.insert("orderUpdateId".into(), update.into());
        o.insert("nodes".into(), nodes);
        o.insert("edges".into(), edges);
        self.send("order", Value::Object(o));
    }

    fn send(&self, leaf: &str, body: Value) {
        self.raw(leaf, body.to_string().into_bytes());
    }

    fn instant(&mut self, id: &str, kind: &str, params: Value) {
        let mut m = self.header();
        m.insert(
            "actions".into(),
            json!([{"actionType": kind, "actionId": id, "blockingType": "HARD", "actionParameters": params}]),
        );
        self.send("instantActions", Value::Object(m));
    }

    /// How many messages so far.
    fn mark(&self) -> usize {
        self.seen.0.lock().unwrap().len()
    }

    /// The first message on `leaf` after `from` for which `pred` holds.
    fn wait(
        &self,
        from: usize,
        leaf: &str,
        secs: u64,
        what: &str,
        pred: impl Fn(&Value) -> bool,
    ) -> (usize, Value) {
        let until = Instant::now() + Duration::from_secs(secs);
        let (m, cv) = &*self.seen;
        let mut seen = m.lock().unwrap();
        loop {
            if let Some((i, msg)) = seen
                .iter()
                .enumerate()
                .skip(from)
                .find(|(_, msg)| msg.leaf == leaf && pred(&msg.body))
            {
                return (i + 1, msg.body.clone());
            }
            let now = Instant::now();
            if now >= until {
                let last = seen
                    .iter()
                    .rev()
                    .find(|m| m.leaf == leaf)
                    .map(|m| m.body.to_string());
                panic!("no {leaf} message {what} within {secs} s; the last was {last:?}");
            }
            seen = cv.wait_timeout(seen, until - now).unwrap().0;
        }
    }

    /// The latest message on `leaf`.
    fn latest(&self, leaf: &str) -> Option<Msg> {
        self.seen
            .0
            .lock()
            .unwrap()
            .iter()
            .rev()
            .find(|m| m.leaf == leaf)
            .cloned()
    }

    fn all(&self, leaf: &str) -> Vec<Msg> {
        self.seen
            .0
            .lock()
            .unwrap()
            .iter()
            .filter(|m| m.leaf == leaf)
            .cloned()
            .collect()
    }

    fn assert_all_valid(&self) {
        let bad = self.invalid.lock().unwrap();
        assert!(
            bad.is_empty(),
            "messages that break the VDA 5050 schema:\n{}",
            bad.join("\n")
        );
    }
}

/// `errand vehicle` as a child process; killed when dropped.
struct Vehicle {
    child: Option<Child>,
    log: PathBuf,
    _dir: tempfile::TempDir,
}

impl Vehicle {
    fn start(broker: &Broker, serial: &str, speed: f64) -> Vehicle {
        let speed = speed.to_string();
        let url = broker.url();
        Vehicle::spawn(&[
            "vehicle",
            "--broker",
            &url,
            "--manufacturer",
            "errand",
            "--serial",
            serial,
            "--speed",
            &speed,
        ])
    }

    fn spawn(args: &[&str]) -> Vehicle {
        let dir = tempfile::tempdir().expect("temp dir");
        let log = dir.path().join("vehicle.log");
        let child = Command::new(env!("CARGO_BIN_EXE_errand"))
            .args(["--locations"])
            .arg(root().join("locations.yaml"))
            .args(args)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).expect("log"))
            .current_dir(dir.path())
            .spawn()
            .expect("start errand vehicle");
        Vehicle {
            child: Some(child),
            log,
            _dir: dir,
        }
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// SIGTERM, and its exit status.
    fn terminate(&mut self) -> std::process::ExitStatus {
        let mut c = self.child.take().expect("running");
        unsafe {
            libc::kill(c.id() as i32, libc::SIGTERM);
        }
        let until = Instant::now() + Duration::from_secs(15);
        loop {
            if let Some(s) = c.try_wait().expect("wait") {
                return s;
            }
            assert!(
                Instant::now() < until,
                "errand vehicle did not stop on SIGTERM"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Drop for Vehicle {
    fn drop(&mut self) {
        self.kill();
        if std::thread::panicking() {
            let _ = writeln!(std::io::stderr(), "errand vehicle said:\n{}", self.log());
        }
    }
}

fn action<'a>(state: &'a Value, id: &str) -> Option<&'a Value> {
    state["actionStates"]
        .as_array()?
        .iter()
        .find(|a| a["actionId"] == id)
}

fn status(state: &Value, id: &str) -> String {
    action(state, id)
        .map(|a| a["actionStatus"].as_str().unwrap_or("").to_string())
        .unwrap_or_default()
}

fn position(state: &Value) -> (f64, f64) {
    (
        state["agvPosition"]["x"].as_f64().expect("x"),
        state["agvPosition"]["y"].as_f64().expect("y"),
    )
}

fn errors_of(state: &Value, kind: &str) -> Vec<String> {
    state["errors"]
        .as_array()
        .map(|e| {
            e.iter()
                .filter(|e| e["errorType"] == kind)
                .map(|e| e["errorDescription"].as_str().unwrap_or("").to_string())
                .collect()
        })
        .unwrap_or_default()
}

/// The references of the first error of `kind`: (referenceKey, referenceValue).
fn references(state: &Value, kind: &str) -> Vec<(String, String)> {
    state["errors"]
        .as_array()
        .and_then(|e| e.iter().find(|e| e["errorType"] == kind))
        .and_then(|e| e["errorReferences"].as_array())
        .map(|r| {
            r.iter()
                .map(|r| {
                    (
                        r["referenceKey"].as_str().unwrap_or("").to_string(),
                        r["referenceValue"].as_str().unwrap_or("").to_string(),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

fn pick(id: &str, item: &str) -> Value {
    json!([{"actionType": "pick", "actionId": id, "blockingType": "HARD",
            "actionParameters": [{"key": "loadId", "value": item}]}])
}

fn drop_here(id: &str) -> Value {
    json!([{"actionType": "drop", "actionId": id, "blockingType": "HARD"}])
}

fn none() -> Value {
    json!([])
}

#[test]
fn orders_with_detect_pick_and_drop_run_to_finished_and_an_update_extends_the_horizon() {
    let broker = Broker::start();
    let mut master = Master::connect(&broker, "r1");
    let mut vehicle = Vehicle::start(&broker, "r1", 40.0);
    master.wait(0, "connection", 20, "ONLINE", |c| {
        c["connectionState"] == "ONLINE"
    });
    let (_, sheet) = master.wait(0, "factsheet", 20, "at all", |_| true);
    let types: Vec<&str> = sheet["protocolFeatures"]["agvActions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["actionType"].as_str().unwrap())
        .collect();
    for t in [
        "pick",
        "drop",
        "detectObject",
        "errandMission",
        "cancelOrder",
        "initPosition",
    ] {
        assert!(types.contains(&t), "the factsheet lacks {t}: {types:?}");
    }
    let (m, idle) = master.wait(0, "state", 20, "at the dock", |s| s["lastNodeId"] == "dock");
    assert_eq!(idle["driving"], false);

    // 1. What lies on top of the pile at central_supply?
    let detect =
        json!([{"actionType": "detectObject", "actionId": "look", "blockingType": "HARD"}]);
    master.order(
        "o1",
        0,
        0,
        &[("dock", true, none()), ("central_supply", true, detect)],
    );
    let (m, s) = master.wait(m, "state", 5, "holding o1", |s| s["orderId"] == "o1");
    assert_eq!(status(&s, "look"), "WAITING", "{s}");
    let (m, _) = master.wait(m, "state", 60, "driving", |s| s["driving"] == true);
    let (m, s) = master.wait(m, "state", 120, "with look FINISHED", |s| {
        status(s, "look") == "FINISHED"
    });
    assert_eq!(s["lastNodeId"], "central_supply");
    let said = action(&s, "look").unwrap()["resultDescription"]
        .as_str()
        .unwrap()
        .to_string();
    let top = said
        .strip_prefix("on top: ")
        .and_then(|r| r.split(';').next())
        .unwrap_or_else(|| panic!("detectObject said {said}"))
        .split('#')
        .next()
        .unwrap()
        .to_string();

    // 2. A new order from where o1 ended: pick it, with the drive on to `sorting` still in the
    //    horizon; the vehicle waits at the decision point.
    master.order(
        "o2",
        0,
        10,
        &[
            ("central_supply", true, pick("take", &top)),
            ("sorting", false, drop_here("put")),
        ],
    );
    let (m, s) = master.wait(m, "state", 5, "holding o2", |s| s["orderId"] == "o2");
    assert_eq!(s["nodeStates"][0]["nodeId"], "sorting");
    assert_eq!(s["nodeStates"][0]["released"], false);
    let (m, s) = master.wait(m, "state", 240, "with take FINISHED", |s| {
        status(s, "take") == "FINISHED"
    });
    assert!(
        s["loads"][0]["loadType"].as_str().is_some(),
        "a load after the pick: {s}"
    );
    assert!(
        s["loads"][0]["loadId"].as_str().unwrap().starts_with(&top),
        "the load is what was picked: {s}"
    );
    // Nothing released is left: it stays at the decision point.
    std::thread::sleep(Duration::from_millis(600));
    let now = master.latest("state").unwrap().body;
    assert_eq!(now["lastNodeId"], "central_supply", "{now}");
    assert_eq!(now["driving"], false);

    // 3. The update releases the horizon, stitched at central_supply (sequence 10).
    master.order(
        "o2",
        1,
        10,
        &[
            ("central_supply", true, none()),
            ("sorting", true, drop_here("put")),
        ],
    );
    let (m, s) = master.wait(m, "state", 5, "update 1", |s| s["orderUpdateId"] == 1);
    assert_eq!(s["nodeStates"][0]["released"], true, "{s}");
    let (done, s) = master.wait(m, "state", 240, "with put FINISHED", |s| {
        status(s, "put") == "FINISHED"
    });
    // Every state from the pick to the drop lists the load: on the way too (#37).
    let carrying: Vec<Msg> = master.all("state");
    let between: Vec<&Msg> = carrying
        .iter()
        .skip_while(|s| status(&s.body, "take") != "FINISHED")
        .take_while(|s| status(&s.body, "put") != "FINISHED" && status(&s.body, "put") != "RUNNING")
        .collect();
    assert!(
        between.iter().any(|s| s.body["driving"] == true),
        "states while it drove with the load: {}",
        between.len()
    );
    for st in &between {
        assert!(
            st.body["loads"][0]["loadId"]
                .as_str()
                .is_some_and(|l| l.starts_with(&top)),
            "a state while carrying without its load: {}",
            st.body
        );
    }
    let _ = done;
    assert_eq!(s["lastNodeId"], "sorting");
    assert_eq!(s["lastNodeSequenceId"], 12);
    assert_eq!(s["nodeStates"].as_array().unwrap().len(), 0);
    assert_eq!(s["loads"].as_array().unwrap().len(), 0, "dropped: {s}");
    assert!(
        action(&s, "put").unwrap()["resultDescription"]
            .as_str()
            .unwrap()
            .contains("bin"),
        "{s}"
    );
    assert!(s["errors"].as_array().unwrap().is_empty(), "{s}");
    // The visualization came at a few Hz throughout.
    let vis = master.all("visualization");
    let span = (vis.last().unwrap().at - vis[0].at).as_secs_f64();
    let gaps: Vec<f64> = vis
        .windows(2)
        .map(|w| (w[1].at - w[0].at).as_secs_f64())
        .collect();
    assert!(
        vis.len() >= 3 && vis.len() as f64 >= span * 1.5 && gaps.iter().all(|g| *g < 2.0),
        "{} visualization messages over {span:.1} s, gaps {gaps:?}",
        vis.len()
    );

    // An orderly exit: OFFLINE, then the process ends 0.
    let m = master.mark();
    let st = vehicle.terminate();
    assert!(st.success(), "{st:?}\n{}", vehicle.log());
    master.wait(m, "connection", 10, "OFFLINE", |c| {
        c["connectionState"] == "OFFLINE"
    });
    master.assert_all_valid();
}

#[test]
fn pause_resume_and_a_cancel_mid_drive_stop_the_robot_and_fail_what_was_left() {
    let broker = Broker::start();
    let mut master = Master::connect(&broker, "r2");
    let _vehicle = Vehicle::start(&broker, "r2", 10.0);
    let (m, _) = master.wait(0, "state", 20, "at the dock", |s| s["lastNodeId"] == "dock");
    // A cancel with no order is FAILED with noOrderToCancel.
    master.instant("c0", "cancelOrder", json!([]));
    let (m, s) = master.wait(m, "state", 5, "c0 FAILED", |s| status(s, "c0") == "FAILED");
    assert_eq!(errors_of(&s, "noOrderToCancel").len(), 1, "{s}");
    let refs = references(&s, "noOrderToCancel");
    for (k, v) in [
        ("actionId", "c0"),
        ("actionType", "cancelOrder"),
        ("topic", "instantActions"),
    ] {
        assert!(
            refs.contains(&(k.to_string(), v.to_string())),
            "{k}={v} in {refs:?}"
        );
    }

    master.order(
        "long",
        0,
        0,
        &[
            ("dock", true, none()),
            ("corridor_east", true, none()),
            ("sorting", true, drop_here("d")),
        ],
    );
    let (m, _) = master.wait(m, "state", 20, "driving", |s| {
        s["orderId"] == "long" && s["driving"] == true
    });
    std::thread::sleep(Duration::from_millis(800));
    master.instant("p", "startPause", json!([]));
    let (m, s) = master.wait(m, "state", 5, "paused", |s| {
        s["paused"] == true && status(s, "p") == "FINISHED"
    });
    let (m, _) = master.wait(m, "state", 5, "standing", |s| s["driving"] == false);
    let held_at = position(&s);
    std::thread::sleep(Duration::from_millis(1500));
    let still = position(&master.latest("visualization").unwrap().body);
    let moved = (still.0 - held_at.0).hypot(still.1 - held_at.1);
    assert!(moved < 0.2, "paused, it moved {moved:.2} m");
    assert!(held_at.0 > 1.8, "it had left the dock: {held_at:?}");
    master.instant("r", "stopPause", json!([]));
    let (m, _) = master.wait(m, "state", 5, "resumed", |s| {
        s["paused"] == false && s["driving"] == true
    });
    std::thread::sleep(Duration::from_millis(800));
    let before = position(&master.latest("visualization").unwrap().body);
    assert!(
        (before.0 - still.0).hypot(before.1 - still.1) > 0.1,
        "it drove on"
    );

    let before_cancel = master.mark();
    master.instant("c1", "cancelOrder", json!([]));
    let (m, s) = master.wait(m, "state", 10, "c1 FINISHED", |s| {
        status(s, "c1") == "FINISHED"
    });
    // §6.8.4: until the cancel is FINISHED the order stands as it was (nodes, edges, its
    // actions not yet FAILED); FINISHED comes with the robot standing (#37).
    let states = master.all("state");
    for st in states.iter().skip(before_cancel) {
        if status(&st.body, "c1") == "RUNNING" {
            assert!(
                !st.body["nodeStates"].as_array().unwrap().is_empty()
                    && status(&st.body, "d") != "FAILED",
                "the order went before the robot stopped: {}",
                st.body
            );
        }
    }
    assert_eq!(s["driving"], false, "FINISHED while driving: {s}");
    assert_eq!(status(&s, "d"), "FAILED", "{s}");
    assert!(s["nodeStates"].as_array().unwrap().is_empty(), "{s}");
    assert!(s["edgeStates"].as_array().unwrap().is_empty(), "{s}");
    assert_eq!(s["orderId"], "long", "the order's ids are kept");
    let stopped = position(&s);
    std::thread::sleep(Duration::from_millis(1500));
    let after = position(&master.latest("visualization").unwrap().body);
    assert!(
        (after.0 - stopped.0).hypot(after.1 - stopped.1) < 0.2,
        "cancelled at {stopped:?}, then at {after:?}"
    );
    // A new order is taken from where it stands (a node at its position).
    let (x, y) = after;
    master.order_json(
        "back",
        0,
        json!([
            {"nodeId": "here", "sequenceId": 0, "released": true, "actions": [],
             "nodePosition": {"x": x, "y": y, "mapId": "ward", "allowedDeviationXY": 0.5}},
            {"nodeId": "dock", "sequenceId": 2, "released": true, "actions": []},
        ]),
        json!([{"edgeId": "h-d", "sequenceId": 1, "released": true, "startNodeId": "here", "endNodeId": "dock", "actions": [], "maxSpeed": 0.3}]),
    );
    master.wait(m, "state", 120, "back at the dock", |s| {
        s["orderId"] == "back" && s["lastNodeId"] == "dock"
    });
    master.assert_all_valid();
}

#[test]
fn bad_input_is_answered_in_state_errors_and_never_moves_the_robot() {
    let broker = Broker::start();
    let mut master = Master::connect(&broker, "r3");
    let mut vehicle = Vehicle::start(&broker, "r3", 10.0);
    let (mut m, s0) = master.wait(0, "state", 20, "at the dock", |s| s["lastNodeId"] == "dock");
    let home = position(&s0);
    let mut expect =
        |master: &mut Master, what: &str, kind: &str, needle: &str, send: &dyn Fn(&mut Master)| {
            send(master);
            let (next, s) = master.wait(m, "state", 10, what, |s| {
                errors_of(s, kind).iter().any(|e| e.contains(needle))
            });
            m = next;
            let p = position(&s);
            assert!(
                (p.0 - home.0).hypot(p.1 - home.1) < 1e-6,
                "{what}: it moved to {p:?}"
            );
            assert_eq!(s["driving"], false, "{what}");
            assert_eq!(s["orderId"], "", "{what}: nothing was taken: {s}");
        };
    expect(
        &mut master,
        "for malformed JSON",
        "validationError",
        "not JSON",
        &|m| m.raw("order", b"{\"headerId\": 1, \"nodes\": [".to_vec()),
    );
    expect(
        &mut master,
        "for another version",
        "validationError",
        "version 3.0.0",
        &|m| {
            let mut h = m.header();
            h.insert("version".into(), "3.0.0".into());
            m.send("order", Value::Object(h));
        },
    );
    expect(
        &mut master,
        "for a wrong type",
        "validationError",
        "orderUpdateId",
        &|m| {
            let mut h = m.header();
            h.insert("orderId".into(), "x".into());
            h.insert("orderUpdateId".into(), "zero".into());
            h.insert("nodes".into(), json!([]));
            h.insert("edges".into(), json!([]));
            m.send("order", Value::Object(h));
        },
    );
    expect(
        &mut master,
        "for an unknown location",
        "validationError",
        "or_9",
        &|m| {
            m.order(
                "lost",
                0,
                0,
                &[("dock", true, none()), ("or_9", true, none())],
            );
        },
    );
    expect(
        &mut master,
        "for an action it does not have",
        "orderError",
        "lift",
        &|m| {
            let lift = json!([{"actionType": "lift", "actionId": "l", "blockingType": "HARD"}]);
            m.order(
                "lift",
                0,
                0,
                &[("dock", true, none()), ("or_1", true, lift)],
            );
        },
    );
    expect(
        &mut master,
        "for an unknown instrument",
        "orderError",
        "scissors-mayonnaise",
        &|m| {
            m.order(
                "inst",
                0,
                0,
                &[
                    ("dock", true, none()),
                    ("central_supply", true, pick("k", "scissors-mayonnaise")),
                ],
            );
        },
    );
    expect(
        &mut master,
        "for a node inside a wall",
        "noRouteError",
        "wall",
        &|m| {
            m.order_json(
        "wall",
        0,
        json!([
                    {"nodeId": "dock", "sequenceId": 0, "released": true, "actions": []},
                    {"nodeId": "wall", "sequenceId": 2, "released": true, "actions": [],
                     "nodePosition": {"x": 0.05, "y": 0.05, "mapId": "ward"}},
                ]),
        json!([{"edgeId": "e", "sequenceId": 1, "released": true, "startNodeId": "dock", "endNodeId": "wall", "actions": []}]),
    );
        },
    );
    expect(
        &mut master,
        "for a broken sequence",
        "validationError",
        "sequenceId",
        &|m| {
            m.order_json(
        "seq",
        0,
        json!([
                    {"nodeId": "dock", "sequenceId": 0, "released": true, "actions": []},
                    {"nodeId": "or_1", "sequenceId": 2, "released": true, "actions": []},
                ]),
        json!([{"edgeId": "e", "sequenceId": 5, "released": true, "startNodeId": "dock", "endNodeId": "or_1", "actions": []}]),
    );
        },
    );
    expect(
        &mut master,
        "for an unknown instant action",
        "instantActionError",
        "teleport",
        &|m| {
            m.instant("t", "teleport", json!([]));
        },
    );
    expect(
        &mut master,
        "for a message to another vehicle",
        "validationError",
        "serialNumber",
        &|m| {
            let mut h = m.header();
            h.insert("serialNumber".into(), "someone-else".into());
            h.insert("actions".into(), json!([]));
            m.send("instantActions", Value::Object(h));
        },
    );
    expect(
        &mut master,
        "for a mission file that is not there",
        "orderError",
        "nope.yaml",
        &|m| {
            let run = json!([{"actionType": "errandMission", "actionId": "x", "blockingType": "HARD",
                          "actionParameters": [{"key": "mission", "value": "missions/nope.yaml"}]}]);
            m.order("nope", 0, 0, &[("dock", true, run), ("or_1", true, none())]);
        },
    );
    expect(
        &mut master,
        "for a mission parameter that is not a location",
        "orderError",
        "or_7",
        &|m| {
            let run = json!([{"actionType": "errandMission", "actionId": "x", "blockingType": "HARD",
                          "actionParameters": [{"key": "mission", "value": "missions/inspect.yaml"},
                                               {"key": "at", "value": "or_7"}]}]);
            m.order(
                "param",
                0,
                0,
                &[("dock", true, run), ("or_1", true, none())],
            );
        },
    );
    // Still alive, and a good order is taken: the warnings of the refused ones are cleared. Its
    // one action runs a mission file with a parameter: `inspect` drives to the tray, identifies
    // what lies on top, and docks.
    let run = json!([{"actionType": "errandMission", "actionId": "look", "blockingType": "HARD",
                      "actionParameters": [{"key": "mission", "value": "missions/inspect.yaml"},
                                           {"key": "at", "value": "central_supply"}]}]);
    master.order(
        "good",
        0,
        0,
        &[("dock", true, none()), ("corridor_west", true, run)],
    );
    let (m, s) = master.wait(m, "state", 5, "holding good", |s| s["orderId"] == "good");
    assert!(
        errors_of(&s, "validationError").is_empty() && errors_of(&s, "orderError").is_empty(),
        "{s}"
    );
    let (_, s) = master.wait(m, "state", 120, "look FINISHED", |s| {
        status(s, "look") == "FINISHED"
    });
    assert_eq!(s["lastNodeId"], "corridor_west");
    let said = action(&s, "look").unwrap()["resultDescription"]
        .as_str()
        .unwrap();
    assert!(said.contains("mission `inspect` succeeded"), "{said}");
    let at = position(&s);
    assert!(
        (at.0 - home.0).hypot(at.1 - home.1) < 0.3,
        "inspect docks at the end: {at:?}"
    );
    assert!(
        vehicle
            .child
            .as_mut()
            .unwrap()
            .try_wait()
            .unwrap()
            .is_none(),
        "still running"
    );
    master.assert_all_valid();
}

#[test]
fn a_broker_restart_mid_order_stops_the_robot_and_the_order_goes_on() {
    let mut broker = Broker::start();
    let master = Master::connect(&broker, "r4");
    let mut vehicle = Vehicle::start(&broker, "r4", 5.0);
    let (m, _) = master.wait(0, "state", 20, "at the dock", |s| s["lastNodeId"] == "dock");
    let mut master = master;
    master.order(
        "far",
        0,
        0,
        &[
            ("dock", true, none()),
            ("corridor_west", true, none()),
            ("or_1", true, none()),
        ],
    );
    master.wait(m, "state", 20, "driving", |s| {
        s["orderId"] == "far" && s["driving"] == true
    });
    std::thread::sleep(Duration::from_millis(1000));
    let before = position(&master.latest("visualization").unwrap().body);
    broker.kill();
    // Down for 3 s, at 5x real time: 15 s of mission time, 7 m at cruise speed, had it driven on.
    std::thread::sleep(Duration::from_secs(3));
    broker.restart();
    let (m, _) = master.wait(master.mark(), "connection", 30, "ONLINE again", |c| {
        c["connectionState"] == "ONLINE"
    });
    let (m, s) = master.wait(m, "state", 10, "republished", |s| s["orderId"] == "far");
    let after = position(&s);
    let drift = (after.0 - before.0).hypot(after.1 - before.1);
    assert!(
        drift < 1.5,
        "the robot drove {drift:.2} m while the broker was gone"
    );
    master.wait(m, "state", 120, "at or_1", |s| s["lastNodeId"] == "or_1");
    assert!(
        vehicle.log().contains("lost the broker"),
        "{}",
        vehicle.log()
    );
    // Killed without a goodbye: the broker sends the last will.
    let m = master.mark();
    vehicle.kill();
    master.wait(m, "connection", 30, "CONNECTIONBROKEN", |c| {
        c["connectionState"] == "CONNECTIONBROKEN"
    });
    master.assert_all_valid();
}

#[test]
fn fleet_sim_puts_each_vehicle_at_its_own_dock_and_each_takes_its_own_orders() {
    let broker = Broker::start();
    let mut masters: Vec<Master> = (1..=3)
        .map(|i| Master::connect(&broker, &format!("sim{i}")))
        .collect();
    let url = broker.url();
    let mut fleet = Vehicle::spawn(&[
        "fleet-sim",
        "--robots",
        "3",
        "--broker",
        &url,
        "--speed",
        "20",
    ]);
    let mut at = Vec::new();
    for m in &masters {
        m.wait(0, "connection", 30, "ONLINE", |c| {
            c["connectionState"] == "ONLINE"
        });
        let (_, s) = m.wait(0, "state", 30, "at all", |_| true);
        at.push(position(&s));
    }
    for (i, a) in at.iter().enumerate() {
        for b in at.iter().skip(i + 1) {
            let d = (a.0 - b.0).hypot(a.1 - b.1);
            assert!(d >= 0.8, "two vehicles docked {d:.2} m apart: {at:?}");
        }
    }
    // The second vehicle drives from where it stands; the others stay.
    let (x, y) = at[1];
    let m2 = &mut masters[1];
    m2.order_json(
        "go",
        0,
        json!([
            {"nodeId": "start", "sequenceId": 0, "released": true, "actions": [],
             "nodePosition": {"x": x, "y": y, "theta": std::f64::consts::FRAC_PI_2, "mapId": "ward"}},
            {"nodeId": "corridor_west", "sequenceId": 2, "released": true, "actions": []},
        ]),
        json!([{"edgeId": "e", "sequenceId": 1, "released": true, "startNodeId": "start", "endNodeId": "corridor_west", "actions": []}]),
    );
    m2.wait(0, "state", 60, "at corridor_west", |s| {
        s["lastNodeId"] == "corridor_west"
    });
    for (i, m) in masters.iter().enumerate().filter(|(i, _)| *i != 1) {
        let p = position(&m.latest("visualization").unwrap().body);
        assert!(
            (p.0 - at[i].0).hypot(p.1 - at[i].1) < 1e-6,
            "sim{} moved",
            i + 1
        );
    }
    let marks: Vec<usize> = masters.iter().map(Master::mark).collect();
    let st = fleet.terminate();
    assert!(st.success(), "{st:?}\n{}", fleet.log());
    for (m, from) in masters.iter().zip(marks) {
        m.wait(from, "connection", 10, "OFFLINE", |c| {
            c["connectionState"] == "OFFLINE"
        });
        m.assert_all_valid();
    }
}

#[test]
fn a_vehicle_drives_a_robot_over_its_link() {
    use std::io::BufRead;
    let broker = Broker::start();
    let master = Master::connect(&broker, "r5");
    /// Killed when dropped, a failing test included.
    struct Killed(Child);
    impl Drop for Killed {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let mut sim = Killed(
        Command::new(env!("CARGO_BIN_EXE_errand"))
            .args(["--locations"])
            .arg(root().join("locations.yaml"))
            .args(["robot-sim", "--listen", "0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start robot-sim"),
    );
    let mut first = String::new();
    std::io::BufReader::new(sim.0.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let addr = first
        .split_whitespace()
        .last()
        .unwrap_or_default()
        .to_string();
    assert!(first.starts_with("robot-sim: serving"), "{first}");
    let url = broker.url();
    // robot-sim prints its address as a --robot spec (`tcp:HOST:PORT`).
    let robot = if addr.starts_with("tcp:") {
        addr.clone()
    } else {
        format!("tcp:{addr}")
    };
    let mut vehicle = Vehicle::spawn(&[
        "vehicle",
        "--broker",
        &url,
        "--manufacturer",
        "errand",
        "--serial",
        "r5",
        "--robot",
        &robot,
    ]);
    let (m, s) = master.wait(0, "state", 30, "at the dock", |s| s["lastNodeId"] == "dock");
    assert_eq!(position(&s), (1.75, 2.75));
    let mut master = master;
    master.order(
        "link",
        0,
        0,
        &[("dock", true, none()), ("corridor_west", true, none())],
    );
    let (_, s) = master.wait(m, "state", 120, "at corridor_west", |s| {
        s["lastNodeId"] == "corridor_west"
    });
    let (x, y) = position(&s);
    assert!((x - 1.75).hypot(y - 6.5) < 0.3, "{s}");
    let st = vehicle.terminate();
    assert!(st.success(), "{st:?}\n{}", vehicle.log());
    master.assert_all_valid();
}

/// #33 (1, 2, 4): what one message from anyone with publish rights did to a vehicle — a state
/// larger than its own publish limit (12,000 unknown instant actions, a 2.5 MB node id), a
/// retained order over 4 MiB (a reconnect loop), a 3 MB order that held a pause up for 11 s —
/// is refused, once, naming the limit, with the vehicle online throughout, a pause taking
/// effect at once, and the next good order taken.
#[test]
fn one_message_cannot_take_the_vehicle_offline() {
    let broker = Broker::start();
    let mut master = Master::connect(&broker, "r7");
    let mut vehicle = Vehicle::start(&broker, "r7", 10.0);
    let (m, _) = master.wait(0, "state", 20, "at the dock", |s| s["lastNodeId"] == "dock");
    let broken = |master: &Master| {
        master
            .all("connection")
            .iter()
            .filter(|c| c.body["connectionState"] == "CONNECTIONBROKEN")
            .count()
    };

    // 12,000 unknown instant actions in one 0.8 MB message.
    let mut h = master.header();
    let many: Vec<Value> = (0..12_000)
        .map(|k| json!({"actionType": format!("dance{k}"), "actionId": format!("d{k}"), "blockingType": "NONE"}))
        .collect();
    h.insert("actions".into(), many.into());
    master.send("instantActions", Value::Object(h));
    let (m, s) = master.wait(m, "state", 10, "refusing 12,000 instant actions", |s| {
        errors_of(s, "validationError")
            .iter()
            .any(|e| e.contains("maxArrayLens.instantActions"))
    });
    assert!(
        s.to_string().len() < 64 << 10,
        "a state of {} bytes",
        s.to_string().len()
    );

    // An order whose node id is 2.5 MB.
    let id: String = std::iter::repeat_n('n', 2_500_000).collect();
    master.order_json(
        "long",
        0,
        json!([{"nodeId": id, "sequenceId": 0, "released": true, "actions": []}]),
        json!([]),
    );
    let (m, s) = master.wait(m, "state", 10, "refusing a 2.5 MB node id", |s| {
        errors_of(s, "validationError")
            .iter()
            .any(|e| e.contains("idLen"))
    });
    assert!(
        s.to_string().len() < 64 << 10,
        "a state of {} bytes",
        s.to_string().len()
    );

    // A retained order over 4 MiB: refused once; the connection stays.
    let mut big = master.header();
    big.insert("orderId".into(), "big".into());
    big.insert("padding".into(), "x".repeat(5 << 20).into());
    master.raw_retained("order", Value::Object(big).to_string().into_bytes(), true);
    let (m, _) = master.wait(m, "state", 20, "refusing a 5 MiB order", |s| {
        errors_of(s, "validationError")
            .iter()
            .any(|e| e.contains("msgLen") && e.contains("4194304"))
    });

    // A 3 MB order of 40,000 actions, a pause right behind it: the pause is in the next
    // states (before: 11 s later).
    let actions: Vec<Value> = (0..40_000)
        .map(|k| json!({"actionType": "detectObject", "actionId": format!("a{k}"), "blockingType": "HARD"}))
        .collect();
    master.order_json(
        "huge",
        0,
        json!([{"nodeId": "dock", "sequenceId": 0, "released": true, "actions": actions}]),
        json!([]),
    );
    let sent = Instant::now();
    master.instant("p1", "startPause", json!([]));
    let (m, s) = master.wait(m, "state", 10, "paused", |s| s["paused"] == true);
    let waited = sent.elapsed();
    assert!(
        waited < Duration::from_secs(3),
        "the pause took {waited:?} behind the order"
    );
    assert_eq!(s["orderId"], "", "the huge order was refused: {s}");
    master.instant("p2", "stopPause", json!([]));
    let (m, _) = master.wait(m, "state", 10, "resumed", |s| s["paused"] == false);

    // Still online, never broken; the retained message is read again on a new connection and
    // refused again, not a reconnect loop.
    std::thread::sleep(Duration::from_secs(2));
    assert_eq!(broken(&master), 0, "the vehicle's connection broke");
    vehicle.terminate();
    let mut vehicle = Vehicle::start(&broker, "r7", 10.0);
    let (m, _) = master.wait(m, "connection", 20, "ONLINE again", |c| {
        c["connectionState"] == "ONLINE"
    });
    let (m, _) = master.wait(m, "state", 20, "refusing the retained order again", |s| {
        errors_of(s, "validationError")
            .iter()
            .any(|e| e.contains("msgLen"))
    });
    std::thread::sleep(Duration::from_secs(2));
    assert_eq!(broken(&master), 0, "the vehicle's connection broke");
    // Clear the retained message; a good order is taken.
    master.raw_retained("order", Vec::new(), true);
    master.order(
        "good",
        0,
        0,
        &[("dock", true, none()), ("corridor_west", true, none())],
    );
    let (m, _) = master.wait(m, "state", 10, "holding good", |s| s["orderId"] == "good");

    // #33 (6): a peer's text reaches the vehicle's log (the technician's terminal) with its
    // control characters replaced: a wrong version, a refused order id and node id.
    let evil = "9\u{1b}]0;PWNED\u{7}\u{1b}[2J";
    let mut h = master.header();
    h.insert("version".into(), evil.into());
    h.insert("orderId".into(), "x".into());
    master.send("order", Value::Object(h));
    master.order_json(
        &format!("o{evil}"),
        0,
        json!([{"nodeId": format!("n{evil}"), "sequenceId": 0, "released": true, "actions": []}]),
        json!([]),
    );
    master.wait(m, "state", 10, "refusing the node", |s| {
        errors_of(s, "validationError")
            .iter()
            .any(|e| e.contains("PWNED"))
            || errors_of(s, "orderError")
                .iter()
                .any(|e| e.contains("PWNED"))
            || s["errors"].to_string().contains("PWNED")
    });
    vehicle.terminate();
    let log = vehicle.log();
    assert!(log.contains("PWNED"), "the refusals are logged:\n{log}");
    assert!(
        !log.contains('\u{1b}') && !log.contains('\u{7}'),
        "a control character reached the log:\n{log:?}"
    );
    master.assert_all_valid();
}

/// Whether an error of `kind` carries every (key, value) of `want`.
fn refers(state: &Value, kind: &str, want: &[(&str, &str)]) -> bool {
    state["errors"].as_array().is_some_and(|errors| {
        errors.iter().filter(|e| e["errorType"] == kind).any(|e| {
            want.iter().all(|(k, v)| {
                e["errorReferences"].as_array().is_some_and(|r| {
                    r.iter()
                        .any(|r| r["referenceKey"] == *k && r["referenceValue"] == *v)
                })
            })
        })
    })
}

#[test]
fn every_refusal_carries_the_references_a_master_matches_it_by() {
    // VDA 5050 §7.1: headerId, the topic (`order` or `instantActions`), orderId and
    // orderUpdateId for an order, actionId and actionType for an action; matched here as
    // vda-5050-lib's MasterController matches them (by key and value).
    let broker = Broker::start();
    let mut master = Master::connect(&broker, "r7");
    let _vehicle = Vehicle::start(&broker, "r7", 20.0);
    let (m, _) = master.wait(0, "state", 20, "at the dock", |s| s["lastNodeId"] == "dock");
    // An order errand cannot do (a node that is nowhere): orderError, or noRouteError.
    master.order(
        "nowhere",
        3,
        0,
        &[("dock", true, none()), ("atlantis", true, none())],
    );
    let want = [
        ("topic", "order"),
        ("orderId", "nowhere"),
        ("orderUpdateId", "3"),
    ];
    let (m, s) = master.wait(m, "state", 5, "the refusal", |s| {
        s["errors"].as_array().is_some_and(|e| {
            e.iter().any(|e| {
                e["errorReferences"]
                    .as_array()
                    .is_some_and(|r| r.iter().any(|r| r["referenceValue"] == "nowhere"))
            })
        })
    });
    let kind = s["errors"][0]["errorType"].as_str().unwrap().to_string();
    assert!(refers(&s, &kind, &want), "{s}");
    assert!(
        references(&s, &kind).iter().any(|(k, _)| k == "headerId"),
        "{s}"
    );
    // A malformed order (a field of the wrong type) still names which order it was.
    let mut o = master.header();
    o.insert("orderId".into(), "typo".into());
    o.insert("orderUpdateId".into(), 7.into());
    o.insert("nodes".into(), json!("not a list"));
    o.insert("edges".into(), json!([]));
    master.send("order", Value::Object(o));
    let (m, s) = master.wait(m, "state", 5, "validationError for typo", |s| {
        refers(s, "validationError", &[("orderId", "typo")])
    });
    assert!(
        refers(
            &s,
            "validationError",
            &[("topic", "order"), ("orderUpdateId", "7")]
        ),
        "{s}"
    );
    // An instant action it does not have.
    master.instant("x1", "selfDestruct", json!([]));
    let (m, s) = master.wait(m, "state", 5, "instantActionError", |s| {
        status(s, "x1") == "FAILED"
    });
    assert!(
        refers(
            &s,
            "instantActionError",
            &[
                ("topic", "instantActions"),
                ("actionId", "x1"),
                ("actionType", "selfDestruct")
            ]
        ),
        "{s}"
    );
    // An instant action that fails (initPosition off the map) is an instantActionError too.
    master.instant(
        "i1",
        "initPosition",
        json!([{"key": "x", "value": -50.0}, {"key": "y", "value": -50.0}]),
    );
    let (_, s) = master.wait(m, "state", 5, "i1 FAILED", |s| status(s, "i1") == "FAILED");
    assert!(
        refers(&s, "instantActionError", &[("actionId", "i1")]),
        "{s}"
    );
    master.assert_all_valid();
}

#[test]
fn a_vehicle_speaks_vda_5050_2_0_when_told_and_reads_what_2_0_masters_send() {
    let broker = Broker::start();
    let mut master = Master::connect_speaking(&broker, "v20", "2.0.0");
    let _vehicle = Vehicle::spawn(&[
        "vehicle",
        "--broker",
        &broker.url(),
        "--manufacturer",
        "errand",
        "--serial",
        "v20",
        "--speed",
        "40",
        "--vda-version",
        "2.0",
    ]);
    let (_, sheet) = master.wait(0, "factsheet", 20, "at all", |_| true);
    assert_eq!(sheet["version"], "2.0.0", "{sheet}");
    let (m, s) = master.wait(0, "state", 20, "at the dock", |s| s["lastNodeId"] == "dock");
    assert_eq!(s["version"], "2.0.0");
    // An order through, as a 2.0 master writes it.
    master.order(
        "o20",
        0,
        0,
        &[("dock", true, none()), ("central_supply", true, none())],
    );
    let (m, _) = master.wait(m, "state", 120, "at central_supply", |s| {
        s["orderId"] == "o20" && s["lastNodeId"] == "central_supply"
    });
    // Instant actions under `instantActions`, the name masters written for 1.1 still use.
    let mut msg = master.header();
    msg.insert(
        "instantActions".into(),
        json!([{"actionType": "stateRequest", "actionId": "sr", "blockingType": "NONE"}]),
    );
    master.send("instantActions", Value::Object(msg));
    master.wait(m, "state", 5, "sr FINISHED", |s| {
        status(s, "sr") == "FINISHED"
    });
    master.assert_all_valid();
}
