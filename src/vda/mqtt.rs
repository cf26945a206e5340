//! The vehicle's MQTT client (rumqttc, MQTT 3.1.1, no TLS built): the `connection` topic's
//! ONLINE / OFFLINE and its CONNECTIONBROKEN last will, `order` and `instantActions`
//! subscribed again on every connection, and a broker that goes away reconnected with back-off.
//!
//! One thread per vehicle drives rumqttc's connection and hands what arrives to the vehicle's
//! inbox; the vehicle publishes through [`Mqtt`], which never blocks its control loop (a
//! message that does not fit in the client's queue while the broker is away is dropped: the
//! state is published again on reconnecting).

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::SyncSender;
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime};

use rumqttc::{Client, Event, LastWill, MqttOptions, Packet, QoS};
use serde_json::{Map, Value};

use super::msg::{Identity, limits};
use super::vehicle::{Bus, Inbox, Leaf};

/// The largest packet MQTT 3.1.1 can carry: its remaining length's largest value.
const MQTT_MAX_PACKET: usize = 268_435_455;

/// Where the broker is: `mqtt://HOST:PORT` (`PORT` 1883 when left out).
#[derive(Debug, Clone, PartialEq)]
pub struct Broker {
    /// Host name or address.
    pub host: String,
    /// TCP port.
    pub port: u16,
}

impl std::str::FromStr for Broker {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let rest = s
            .strip_prefix("mqtt://")
            .or_else(|| s.strip_prefix("tcp://"))
            .unwrap_or(s);
        if s.contains("://") && !(s.starts_with("mqtt://") || s.starts_with("tcp://")) {
            return Err(format!(
                "`{s}`: errand speaks plain MQTT over TCP (`mqtt://HOST:PORT`); TLS and websockets are not built"
            ));
        }
        let (host, port) = match rest.rsplit_once(':') {
            Some((h, p)) => (
                h,
                p.parse::<u16>().map_err(|_| {
                    format!("`{s}`: the port `{p}` is not a number from 1 to 65535")
                })?,
            ),
            None => (rest, 1883),
        };
        let host = host.trim_start_matches('[').trim_end_matches(']');
        if host.is_empty() || port == 0 || rest.contains('/') {
            return Err(format!("`{s}` is not `mqtt://HOST:PORT`"));
        }
        Ok(Broker {
            host: host.to_string(),
            port,
        })
    }
}

/// Headers' ids, one counter per topic (§6.4: incremented with each message sent).
#[derive(Default)]
struct Ids(Mutex<HashMap<String, u64>>);

impl Ids {
    fn next(&self, leaf: &str) -> u64 {
        let Ok(mut m) = self.0.lock() else {
            return 0;
        };
        let id = m.entry(leaf.to_string()).or_insert(0);
        let this = *id;
        *id += 1;
        this
    }
}

/// A vehicle's connection to its broker.
pub struct Mqtt {
    client: Client,
    me: Identity,
    ids: Arc<Ids>,
    closing: Arc<AtomicBool>,
    /// Connected to the broker now.
    online: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// The `connection` message in `state`.
fn connection(me: &Identity, ids: &Ids, state: &str) -> Vec<u8> {
    let mut m = me.header(ids.next("connection"), SystemTime::now());
    m.insert("connectionState".into(), state.into());
    Value::Object(m).to_string().into_bytes()
}

/// How long to wait before connecting again after the `n`th failure in a row: 0.2 s doubling to
/// 5 s.
fn back_off(n: u32) -> Duration {
    Duration::from_millis(200u64.saturating_mul(1 << n.min(5))).min(Duration::from_secs(5))
}

impl Mqtt {
    /// Connects `me` to `broker` (in the background: a broker not up yet is tried again with
    /// back-off) and hands what arrives to `inbox`.
    pub fn connect(
        broker: &Broker,
        me: &Identity,
        inbox: SyncSender<Inbox>,
    ) -> Result<Mqtt, String> {
        let ids = Arc::new(Ids::default());
        let id = format!("errand-{}-{}", me.manufacturer, me.serial);
        let mut opts = MqttOptions::new(id, broker.host.clone(), broker.port);
        // §6.14: a heartbeat of about 15 s; the will is set when the connection is made.
        opts.set_keep_alive(Duration::from_secs(15))
            .set_clean_session(true)
            // Any packet MQTT allows is read, so one too large for the vehicle is refused as a
            // message (a `validationError`) instead of breaking the connection: a retained
            // one would break every reconnection after it. Nothing errand sends is as large.
            .set_max_packet_size(MQTT_MAX_PACKET, limits::MSG_LEN + 4096)
            .set_last_will(LastWill::new(
                me.topic("connection"),
                connection(me, &ids, "CONNECTIONBROKEN"),
                QoS::AtLeastOnce,
                true,
            ));
        let (client, mut conn) = Client::new(opts, 256);
        let closing = Arc::new(AtomicBool::new(false));
        let online = Arc::new(AtomicBool::new(false));
        let thread = {
            let (client, me, ids, closing, online) = (
                client.clone(),
                me.clone(),
                ids.clone(),
                closing.clone(),
                online.clone(),
            );
            let where_ = format!("{}:{}", broker.host, broker.port);
            std::thread::Builder::new()
                .name(format!("mqtt-{}", me.serial))
                .spawn(move || {
                    let order = me.topic("order");
                    let instant = me.topic("instantActions");
                    let mut up = false;
                    let mut failures = 0u32;
                    for event in conn.iter() {
                        match event {
                            Ok(Event::Incoming(Packet::ConnAck(ack))) => {
                                if ack.code != rumqttc::ConnectReturnCode::Success {
                                    log::warn!(
                                        "{}: the broker refused the connection: {:?}",
                                        me.serial,
                                        ack.code
                                    );
                                    continue;
                                }
                                failures = 0;
                                let _ = client.try_subscribe(order.clone(), QoS::AtLeastOnce);
                                let _ = client.try_subscribe(instant.clone(), QoS::AtLeastOnce);
                                let _ = client.try_publish(
                                    me.topic("connection"),
                                    QoS::AtLeastOnce,
                                    true,
                                    connection(&me, &ids, "ONLINE"),
                                );
                                up = true;
                                online.store(true, Ordering::Relaxed);
                                log::info!("{}: connected to the broker", me.serial);
                                if inbox.send(Inbox::Up).is_err() {
                                    break;
                                }
                            }
                            Ok(Event::Incoming(Packet::Publish(p))) => {
                                let leaf = if p.topic == order {
                                    Leaf::Order
                                } else if p.topic == instant {
                                    Leaf::Instant
                                } else {
                                    continue;
                                };
                                let m = if p.payload.len() > limits::MSG_LEN {
                                    Inbox::Oversized(leaf, p.payload.len())
                                } else if leaf == Leaf::Order {
                                    Inbox::Order(p.payload.to_vec())
                                } else {
                                    Inbox::Instant(p.payload.to_vec())
                                };
                                if inbox.send(m).is_err() {
                                    break;
                                }
                            }
                            Ok(_) => {}
                            Err(e) => {
                                if closing.load(Ordering::Relaxed) {
                                    break;
                                }
                                if up {
                                    log::warn!("{}: lost the broker: {e}", me.serial);
                                    up = false;
                                    online.store(false, Ordering::Relaxed);
                                    if inbox.send(Inbox::Down(e.to_string())).is_err() {
                                        break;
                                    }
                                } else if failures.is_multiple_of(10) {
                                    // A broker never reached (a wrong address, not up yet): said
                                    // at once, then every tenth try.
                                    log::warn!(
                                        "{}: cannot reach the broker at {where_}: {e}; trying again",
                                        me.serial
                                    );
                                }
                                std::thread::sleep(back_off(failures));
                                failures = failures.saturating_add(1);
                            }
                        }
                        if closing.load(Ordering::Relaxed) && !up {
                            break;
                        }
                    }
                })
                .map_err(|e| format!("cannot start the MQTT thread: {e}"))?
        };
        Ok(Mqtt {
            client,
            me: me.clone(),
            ids,
            closing,
            online,
            thread: Some(thread),
        })
    }

    /// An orderly goodbye (§6.14): OFFLINE on the `connection` topic, then MQTT's disconnect,
    /// so the broker does not send the will. Waits up to `wait` for it to go out. `false`: the
    /// broker was not connected, so nothing went out.
    pub fn close(mut self, wait: Duration) -> bool {
        let online = self.online.load(Ordering::Relaxed);
        let _ = self.client.try_publish(
            self.me.topic("connection"),
            QoS::AtLeastOnce,
            true,
            connection(&self.me, &self.ids, "OFFLINE"),
        );
        // The OFFLINE message goes out before the disconnect: both go through the same queue.
        let _ = self.client.try_disconnect();
        self.closing.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let until = std::time::Instant::now() + wait;
            while !t.is_finished() && std::time::Instant::now() < until {
                std::thread::sleep(Duration::from_millis(10));
            }
            if t.is_finished() {
                let _ = t.join();
            }
        }
        online
    }
}

impl Bus for Mqtt {
    fn publish(&self, leaf: &str, body: Map<String, Value>, retain: bool) {
        let mut m = self.me.header(self.ids.next(leaf), SystemTime::now());
        m.extend(body);
        let bytes = Value::Object(m).to_string().into_bytes();
        if bytes.len() > limits::MSG_LEN {
            // Never sent: a packet over the client's limit would break the connection.
            log::error!(
                "{}: a {leaf} message of {} bytes is over the {} byte limit and was not sent",
                self.me.serial,
                bytes.len(),
                limits::MSG_LEN
            );
            return;
        }
        if let Err(e) = self
            .client
            .try_publish(self.me.topic(leaf), QoS::AtMostOnce, retain, bytes)
        {
            log::debug!("{}: {leaf} not sent: {e}", self.me.serial);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn broker_addresses() {
        let b: Broker = "mqtt://127.0.0.1:1884".parse().unwrap();
        assert_eq!((b.host.as_str(), b.port), ("127.0.0.1", 1884));
        let b: Broker = "broker.ward".parse().unwrap();
        assert_eq!((b.host.as_str(), b.port), ("broker.ward", 1883));
        assert!(
            "mqtts://x:8883"
                .parse::<Broker>()
                .unwrap_err()
                .contains("TLS")
        );
        assert!("mqtt://x:http".parse::<Broker>().is_err());
        assert!("mqtt://:1883".parse::<Broker>().is_err());
    }

    #[test]
    fn back_off_doubles_to_five_seconds() {
        assert_eq!(back_off(0), Duration::from_millis(200));
        assert_eq!(back_off(1), Duration::from_millis(400));
        assert_eq!(back_off(9), Duration::from_secs(5));
    }
}
