//! VDA 5050 figures on loopback, errand's vehicles against a real mosquitto:
//! - order received → first state carrying it: median and p99 over 300 orders to one vehicle;
//! - state messages per second one broker carries with 10 and 50 `fleet-sim` vehicles, each
//!   asked `stateRequest` again as soon as its last state arrived (closed loop, one request
//!   outstanding per vehicle), and the messages a second they publish while all drive orders;
//! - memory per simulated vehicle: `fleet-sim`'s resident set at 10 and at 50 vehicles.
//!
//! `cargo bench --bench vda5050`; needs mosquitto (`apt-get install -y mosquitto`).

#[path = "../tests/support/broker.rs"]
mod broker;

#[path = "support/quick.rs"]
mod quick;

use std::collections::HashMap;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use rumqttc::{Client, Event, MqttOptions, Packet, QoS};
use serde_json::{Value, json};

fn errand(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_errand"))
        .arg("--locations")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("locations.yaml"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start errand")
}

/// A master control on `port`: every message under `uagv/v2/errand/+/<leaf>` as (serial, leaf,
/// body, when).
fn master(port: u16, leaves: &[&str]) -> (Client, Receiver<(String, String, Value, Instant)>) {
    let mut opts = MqttOptions::new(format!("bench-{}", std::process::id()), "127.0.0.1", port);
    opts.set_keep_alive(Duration::from_secs(10))
        .set_max_packet_size(4 << 20, 4 << 20);
    let (client, mut conn) = Client::new(opts, 100_000);
    let (tx, rx) = channel();
    let (ready_tx, ready_rx) = channel();
    let topics: Vec<String> = leaves
        .iter()
        .map(|l| format!("uagv/v2/errand/+/{l}"))
        .collect();
    let c = client.clone();
    std::thread::spawn(move || {
        let mut acks = 0;
        for ev in conn.iter() {
            match ev {
                Ok(Event::Incoming(Packet::ConnAck(_))) => {
                    for t in &topics {
                        c.subscribe(t.clone(), QoS::AtMostOnce).expect("subscribe");
                    }
                }
                Ok(Event::Incoming(Packet::SubAck(_))) => {
                    acks += 1;
                    if acks == topics.len() {
                        let _ = ready_tx.send(());
                    }
                }
                Ok(Event::Incoming(Packet::Publish(p))) => {
                    let mut parts = p.topic.split('/').skip(3);
                    let (Some(serial), Some(leaf)) = (parts.next(), parts.next()) else {
                        continue;
                    };
                    let Ok(body) = serde_json::from_slice::<Value>(&p.payload) else {
                        continue;
                    };
                    if tx
                        .send((serial.into(), leaf.into(), body, Instant::now()))
                        .is_err()
                    {
                        break;
                    }
                }
                Ok(_) => {}
                Err(_) => std::thread::sleep(Duration::from_millis(50)),
            }
        }
    });
    ready_rx
        .recv_timeout(Duration::from_secs(10))
        .expect("subscribed");
    (client, rx)
}

fn header(serial: &str, id: u64) -> serde_json::Map<String, Value> {
    let mut m = serde_json::Map::new();
    m.insert("headerId".into(), id.into());
    m.insert("timestamp".into(), "2026-12-16T12:00:00.00Z".into());
    m.insert("version".into(), "2.1.0".into());
    m.insert("manufacturer".into(), "errand".into());
    m.insert("serialNumber".into(), serial.into());
    m
}

fn send(c: &Client, serial: &str, leaf: &str, body: serde_json::Map<String, Value>) {
    c.publish(
        format!("uagv/v2/errand/{serial}/{leaf}"),
        QoS::AtMostOnce,
        false,
        Value::Object(body).to_string(),
    )
    .expect("publish");
}

fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap_or_default()
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

/// CPU seconds (user + system) a process has used.
fn cpu_s(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let after = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<f64> = after
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    // Fields 14 and 15 of stat (utime, stime) are the 12th and 13th after the name.
    let ticks = f.get(10).copied().unwrap_or(0.0) + f.get(11).copied().unwrap_or(0.0);
    ticks / 100.0
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted.get(i).copied().unwrap_or(f64::NAN)
}

fn latency(b: &broker::Broker) {
    let (c, rx) = master(b.port, &["state"]);
    let mut v = errand(&[
        "vehicle",
        "--broker",
        &b.url(),
        "--manufacturer",
        "errand",
        "--serial",
        "lat",
    ]);
    let until = Instant::now() + Duration::from_secs(30);
    while rx
        .recv_timeout(Duration::from_secs(30))
        .is_ok_and(|m| m.1 != "state")
    {
        assert!(Instant::now() < until, "no state");
    }
    let mut ms = Vec::new();
    for i in 0..quick::scale(300u64, 5) {
        let id = format!("o{i}");
        let mut o = header("lat", i + 1);
        o.insert("orderId".into(), id.clone().into());
        o.insert("orderUpdateId".into(), 0.into());
        o.insert(
            "nodes".into(),
            json!([{"nodeId": "dock", "sequenceId": 0, "released": true, "actions": []}]),
        );
        o.insert("edges".into(), json!([]));
        let t0 = Instant::now();
        send(&c, "lat", "order", o);
        loop {
            let (_, _, s, at) = rx.recv_timeout(Duration::from_secs(10)).expect("a state");
            if s["orderId"] == id.as_str() {
                ms.push((at - t0).as_secs_f64() * 1000.0);
                break;
            }
        }
    }
    let _ = v.kill();
    let _ = v.wait();
    ms.sort_by(f64::total_cmp);
    println!(
        "order → state with it, 1 vehicle, {} orders: median {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        ms.len(),
        pct(&ms, 0.5),
        pct(&ms, 0.99),
        ms.last().copied().unwrap_or(f64::NAN)
    );
}

fn fleet(b: &broker::Broker, n: usize) {
    let (c, rx) = master(b.port, &["state", "visualization"]);
    let url = b.url();
    let robots = n.to_string();
    let mut f = errand(&["fleet-sim", "--robots", &robots, "--broker", &url]);
    // Every vehicle's first state: where it stands.
    let mut at: HashMap<String, (f64, f64)> = HashMap::new();
    let until = Instant::now() + Duration::from_secs(120);
    while at.len() < n {
        let left = until.saturating_duration_since(Instant::now());
        let (serial, leaf, s, _) = rx.recv_timeout(left).expect("every vehicle's state");
        if leaf == "state" {
            at.insert(
                serial,
                (
                    s["agvPosition"]["x"].as_f64().unwrap(),
                    s["agvPosition"]["y"].as_f64().unwrap(),
                ),
            );
        }
    }
    std::thread::sleep(Duration::from_secs(2));
    while rx.try_recv().is_ok() {}
    let rss = rss_kib(f.id());
    // Closed loop: each vehicle asked for its state again when the last one came.
    let mut hid = 1000u64;
    let ask = |serial: &str, hid: &mut u64| {
        *hid += 1;
        let mut m = header(serial, *hid);
        m.insert("actions".into(), json!([{"actionType": "stateRequest", "actionId": format!("s{hid}"), "blockingType": "NONE"}]));
        send(&c, serial, "instantActions", m);
    };
    // Each request's state stays in `actionStates` (errand keeps the last 64 ended instant
    // actions), so the states measured carry a full list.
    let window = Duration::from_secs(10);
    let cpu0 = cpu_s(f.id());
    for s in at.keys() {
        ask(s, &mut hid);
    }
    let t0 = Instant::now();
    let mut states = 0u64;
    while t0.elapsed() < window {
        let Ok((serial, leaf, _, _)) = rx.recv_timeout(Duration::from_secs(5)) else {
            break;
        };
        if leaf == "state" {
            states += 1;
            ask(&serial, &mut hid);
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    let cpu = cpu_s(f.id()) - cpu0;
    println!(
        "{n} vehicles, stateRequest closed loop: {:.0} state messages/s through the broker ({:.1} s, fleet-sim {:.0} % of a core)",
        states as f64 / secs,
        secs,
        100.0 * cpu / secs
    );
    // Every vehicle drives an order to a location and back; count what they publish.
    let places = [
        "corridor_west",
        "central_supply",
        "sorting",
        "staging",
        "or_1",
        "or_2",
        "or_3",
        "sterile_store",
        "corridor_east",
    ];
    let mut serials: Vec<&String> = at.keys().collect();
    serials.sort();
    for (i, s) in serials.iter().enumerate() {
        let (x, y) = at[*s];
        let to = places[i % places.len()];
        hid += 1;
        let mut o = header(s, hid);
        o.insert("orderId".into(), format!("drive{i}").into());
        o.insert("orderUpdateId".into(), 0.into());
        o.insert("nodes".into(), json!([
            {"nodeId": "home", "sequenceId": 0, "released": true, "actions": [], "nodePosition": {"x": x, "y": y, "mapId": "ward"}},
            {"nodeId": to, "sequenceId": 2, "released": true, "actions": []},
            {"nodeId": "home", "sequenceId": 4, "released": true, "actions": [], "nodePosition": {"x": x, "y": y, "mapId": "ward"}},
        ]));
        o.insert("edges".into(), json!([
            {"edgeId": "out", "sequenceId": 1, "released": true, "startNodeId": "home", "endNodeId": to, "actions": []},
            {"edgeId": "back", "sequenceId": 3, "released": true, "startNodeId": to, "endNodeId": "home", "actions": []},
        ]));
        send(&c, s, "order", o);
    }
    while rx.try_recv().is_ok() {}
    let (mut st, mut vis) = (0u64, 0u64);
    let cpu0 = cpu_s(f.id());
    let t0 = Instant::now();
    while t0.elapsed() < window {
        match rx.recv_timeout(Duration::from_secs(5)) {
            Ok((_, leaf, _, _)) if leaf == "state" => st += 1,
            Ok(_) => vis += 1,
            Err(_) => break,
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    let cpu = cpu_s(f.id()) - cpu0;
    println!(
        "{n} vehicles driving orders in real time: {:.1} state + {:.1} visualization messages/s (fleet-sim {:.0} % of a core); resident {:.1} MiB",
        st as f64 / secs,
        vis as f64 / secs,
        100.0 * cpu / secs,
        rss as f64 / 1024.0
    );
    unsafe_term(&mut f);
}

fn unsafe_term(c: &mut Child) {
    let _ = Command::new("kill")
        .arg("-TERM")
        .arg(c.id().to_string())
        .status();
    let until = Instant::now() + Duration::from_secs(20);
    while Instant::now() < until {
        if c.try_wait().ok().flatten().is_some() {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = c.kill();
    let _ = c.wait();
}

fn main() {
    let b = broker::Broker::start();
    latency(&b);
    for n in quick::scale([10, 50], [2, 3]) {
        fleet(&b, n);
    }
}
