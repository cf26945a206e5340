//! VDA 5050 2.0 and 2.1 messages: what master control sends (`order`, `instantActions`), read into
//! typed values with every mistake named, and the header every message errand publishes
//! carries.
//!
//! Field names are the specification's (camelCase on the wire). Optional fields errand does not
//! use are ignored; fields it cannot honour (an edge's `trajectory`, actions on edges) are the
//! order book's to refuse.

use serde::Deserialize;

/// The protocol version errand speaks unless told otherwise: VDA 5050 2.1.0.
pub const VERSION: &str = "2.1.0";

/// The VDA 5050 version a vehicle speaks (`--vda-version`): what its headers say and its
/// topics' second level. Messages of any minor version of its major one are read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Protocol {
    /// 2.0.0, as many deployed master controls speak it.
    V2_0,
    /// 2.1.0.
    #[default]
    V2_1,
}

impl Protocol {
    /// The version every header carries.
    pub const fn version(self) -> &'static str {
        match self {
            Protocol::V2_0 => "2.0.0",
            Protocol::V2_1 => VERSION,
        }
    }

    /// The major version: the topics' `v2`.
    pub const fn major(self) -> u32 {
        2
    }
}

impl std::str::FromStr for Protocol {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "2.0" | "2.0.0" => Ok(Protocol::V2_0),
            "2.1" | "2.1.0" => Ok(Protocol::V2_1),
            "3.0" | "3.0.0" => Err(
                "VDA 5050 3.0 is not spoken yet (its state reports instant actions, power and safety apart): use 2.0 or 2.1".into(),
            ),
            other => Err(format!("`{other}` is not a VDA 5050 version errand speaks: 2.0 or 2.1")),
        }
    }
}

/// What a vehicle takes from master control and what its state carries at most, declared in
/// the factsheet's `protocolLimits` (§6.15): a message beyond one is refused whole with a
/// `validationError` naming the limit, before any of it is acted on.
pub mod limits {
    /// The longest MQTT message read, bytes (`maxStringLens.msgLen`). The vehicle's own
    /// messages stay below it too.
    pub const MSG_LEN: usize = 4 << 20;
    /// The longest id: `orderId`, `nodeId`, `edgeId`, `actionId`, `mapId` (`idLen`).
    pub const ID_LEN: usize = 128;
    /// The longest `actionType`, parameter key (`enumLen`).
    pub const ENUM_LEN: usize = 64;
    /// Nodes in one order (`order.nodes`).
    pub const ORDER_NODES: usize = 128;
    /// Edges in one order (`order.edges`).
    pub const ORDER_EDGES: usize = ORDER_NODES - 1;
    /// Actions on one node (`node.actions`).
    pub const NODE_ACTIONS: usize = 8;
    /// Actions on one edge (`edge.actions`; errand refuses any, as an `orderError`).
    pub const EDGE_ACTIONS: usize = 8;
    /// Parameters of one action (`actions.actionsParameters`).
    pub const ACTION_PARAMETERS: usize = 16;
    /// Instant actions in one message (`instantActions`).
    pub const INSTANT_ACTIONS: usize = 32;
    /// Errors in one state (`state.errors`): the newest kept, a fatal one before any warning.
    pub const STATE_ERRORS: usize = 32;
    /// References of one error (`error.errorReferences`).
    pub const ERROR_REFERENCES: usize = 8;
    /// The longest text the state repeats (an error's description, a reference's value, an
    /// action's description or result), characters: longer text is cut, ending in `…`.
    pub const TEXT_LEN: usize = 400;
}

pub use crate::diag::cut;

/// What a message that is too large says, and where: its id (cut) and its length.
fn too_long(what: &str, id: &str, len: usize, limit: usize, key: &str) -> String {
    format!(
        "{what} `{}` is {len} characters long; this vehicle takes at most {limit} (factsheet protocolLimits.maxStringLens.{key})",
        cut(id, 40)
    )
}

/// A message's arrays and ids within [`limits`]; `Err`: the first one beyond, in words.
pub trait Limited {
    /// Checks the message against [`limits`].
    fn within_limits(&self) -> Result<(), String>;
}

fn id_ok(what: &str, id: &str) -> Result<(), String> {
    let n = id.chars().count();
    if n > limits::ID_LEN {
        return Err(too_long(what, id, n, limits::ID_LEN, "idLen"));
    }
    Ok(())
}

fn count_ok(what: &str, n: usize, limit: usize, key: &str) -> Result<(), String> {
    if n > limit {
        return Err(format!(
            "{what} {n}; this vehicle takes at most {limit} (factsheet protocolLimits.maxArrayLens.{key})"
        ));
    }
    Ok(())
}

fn action_ok(a: &Action) -> Result<(), String> {
    id_ok("actionId", &a.action_id)?;
    let n = a.action_type.chars().count();
    if n > limits::ENUM_LEN {
        return Err(too_long(
            "actionType",
            &a.action_type,
            n,
            limits::ENUM_LEN,
            "enumLen",
        ));
    }
    let params = a.action_parameters.as_deref().unwrap_or_default();
    count_ok(
        &format!("action `{}` has parameters:", cut(&a.action_id, 40)),
        params.len(),
        limits::ACTION_PARAMETERS,
        "actions.actionsParameters",
    )?;
    for p in params {
        let n = p.key.chars().count();
        if n > limits::ENUM_LEN {
            return Err(too_long(
                "a parameter key",
                &p.key,
                n,
                limits::ENUM_LEN,
                "enumLen",
            ));
        }
    }
    Ok(())
}

impl Limited for Order {
    fn within_limits(&self) -> Result<(), String> {
        id_ok("orderId", &self.order_id)?;
        count_ok(
            "the order has nodes:",
            self.nodes.len(),
            limits::ORDER_NODES,
            "order.nodes",
        )?;
        count_ok(
            "the order has edges:",
            self.edges.len(),
            limits::ORDER_EDGES,
            "order.edges",
        )?;
        for n in &self.nodes {
            id_ok("nodeId", &n.node_id)?;
            if let Some(p) = &n.node_position {
                id_ok("mapId", &p.map_id)?;
            }
            count_ok(
                &format!("node `{}` has actions:", cut(&n.node_id, 40)),
                n.actions.len(),
                limits::NODE_ACTIONS,
                "node.actions",
            )?;
            n.actions.iter().try_for_each(action_ok)?;
        }
        for e in &self.edges {
            id_ok("edgeId", &e.edge_id)?;
            id_ok("startNodeId", &e.start_node_id)?;
            id_ok("endNodeId", &e.end_node_id)?;
            count_ok(
                &format!("edge `{}` has actions:", cut(&e.edge_id, 40)),
                e.actions.len(),
                limits::EDGE_ACTIONS,
                "edge.actions",
            )?;
            e.actions.iter().try_for_each(action_ok)?;
        }
        Ok(())
    }
}

impl Limited for InstantActions {
    fn within_limits(&self) -> Result<(), String> {
        count_ok(
            "the message has instant actions:",
            self.actions.len(),
            limits::INSTANT_ACTIONS,
            "instantActions",
        )?;
        self.actions.iter().try_for_each(action_ok)
    }
}

/// An action's parameter: a key and any JSON value.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct ActionParameter {
    /// Its key.
    pub key: String,
    /// Its value (array, boolean, number, string or object).
    pub value: serde_json::Value,
}

/// An action on a node or sent as an instant action.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Action {
    /// `pick`, `drop`, `detectObject`, `errandMission`, `startPause`, ...
    pub action_type: String,
    /// Unique among the order's and the instant actions.
    pub action_id: String,
    /// Free text.
    #[serde(default)]
    pub action_description: Option<String>,
    /// `NONE`, `SOFT` or `HARD`.
    pub blocking_type: BlockingType,
    /// Its parameters.
    #[serde(default)]
    pub action_parameters: Option<Vec<ActionParameter>>,
}

impl Action {
    /// The parameter `key`'s value as text (a string as it is, a number or a boolean written
    /// out), if given.
    pub fn param(&self, key: &str) -> Option<String> {
        let p = self
            .action_parameters
            .as_deref()
            .unwrap_or_default()
            .iter()
            .find(|p| p.key == key)?;
        match &p.value {
            serde_json::Value::String(s) => Some(s.clone()),
            serde_json::Value::Null => None,
            v => Some(v.to_string()),
        }
    }

    /// The parameter `key` as a number, if it is one.
    pub fn number(&self, key: &str) -> Option<f64> {
        self.action_parameters
            .as_deref()
            .unwrap_or_default()
            .iter()
            .find(|p| p.key == key)?
            .value
            .as_f64()
    }
}

/// How an action may run beside driving and other actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "UPPERCASE")]
pub enum BlockingType {
    /// In parallel with other actions, while driving.
    None,
    /// In parallel with other actions, not driving.
    Soft,
    /// Alone, not driving.
    Hard,
}

/// Where a node is, on which map.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct NodePosition {
    /// Metres in the map's frame.
    pub x: f64,
    /// Metres in the map's frame.
    pub y: f64,
    /// Heading the vehicle is to have there, radians (any, when not given).
    #[serde(default)]
    pub theta: Option<f64>,
    /// How far from (x, y) the node counts as reached, metres.
    #[serde(default, rename = "allowedDeviationXY")]
    pub allowed_deviation_xy: Option<f64>,
    /// How far from theta, radians.
    #[serde(default)]
    pub allowed_deviation_theta: Option<f64>,
    /// The map (errand: the ward map file's stem).
    pub map_id: String,
}

/// A node of an order.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Node {
    /// Its id (errand: a location name, or any id with a `nodePosition`).
    pub node_id: String,
    /// Its place in the order: nodes even, edges odd.
    pub sequence_id: u64,
    /// Released (base) or not yet (horizon).
    pub released: bool,
    /// Where it is.
    #[serde(default)]
    pub node_position: Option<NodePosition>,
    /// What to do there, in order.
    pub actions: Vec<Action>,
}

/// An edge of an order.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Edge {
    /// Its id.
    pub edge_id: String,
    /// Its place in the order.
    pub sequence_id: u64,
    /// Released (base) or not yet (horizon).
    pub released: bool,
    /// Where it starts.
    pub start_node_id: String,
    /// Where it ends.
    pub end_node_id: String,
    /// The most speed allowed on it, m/s.
    #[serde(default)]
    pub max_speed: Option<f64>,
    /// A NURBS the vehicle should follow (errand plans its own path: refused).
    #[serde(default)]
    pub trajectory: Option<serde_json::Value>,
    /// Actions while on the edge (errand has none that run while driving: refused).
    pub actions: Vec<Action>,
}

/// The `order` topic's message.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Order {
    /// The header's id.
    pub header_id: u64,
    /// The order's id.
    pub order_id: String,
    /// Which update of it.
    pub order_update_id: u64,
    /// Its nodes.
    pub nodes: Vec<Node>,
    /// Its edges.
    pub edges: Vec<Edge>,
}

/// The `instantActions` topic's message.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct InstantActions {
    /// The header's id.
    pub header_id: u64,
    /// The actions, to run now. (`instantActions`, VDA 5050 1.1's name, which masters written
    /// for 1.1, `vda-5050-lib` among them, still send in 2.0: read when `actions` is absent.)
    #[serde(alias = "instantActions")]
    pub actions: Vec<Action>,
}

/// Who a vehicle is on the broker.
#[derive(Debug, Clone)]
pub struct Identity {
    /// The topics' first level (`uagv`).
    pub interface: String,
    /// The vehicle's manufacturer.
    pub manufacturer: String,
    /// Its serial number.
    pub serial: String,
    /// The protocol version it speaks.
    pub protocol: Protocol,
}

impl Identity {
    /// The topic `uagv/v2/<manufacturer>/<serial>/<leaf>`.
    pub fn topic(&self, leaf: &str) -> String {
        format!(
            "{}/v{}/{}/{}/{leaf}",
            self.interface,
            self.protocol.major(),
            self.manufacturer,
            self.serial
        )
    }

    /// The header of a message on a topic whose last `headerId` was `id`.
    pub fn header(
        &self,
        id: u64,
        at: std::time::SystemTime,
    ) -> serde_json::Map<String, serde_json::Value> {
        let mut m = serde_json::Map::new();
        m.insert("headerId".into(), id.into());
        m.insert("timestamp".into(), timestamp(at).into());
        m.insert("version".into(), self.protocol.version().into());
        m.insert("manufacturer".into(), self.manufacturer.clone().into());
        m.insert("serialNumber".into(), self.serial.clone().into());
        m
    }
}

/// Why a message from master control was not taken: `validationError` with what was wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    /// What was wrong, in words.
    pub why: String,
    /// `headerId` and where the mistake is, as error references.
    pub references: Vec<(String, String)>,
}

/// Reads a message of type `T` off the wire, checking the header first: its length, JSON,
/// then the version (2.x), then that it is for this vehicle, then every field's type, then
/// [`limits`].
pub fn read<T: serde::de::DeserializeOwned + Limited>(
    bytes: &[u8],
    me: &Identity,
    topic: &str,
) -> Result<T, Invalid> {
    // §7.1: the topic as its last level (`order`, `instantActions`), as a master matches it.
    let leaf = topic.rsplit('/').next().unwrap_or(topic).to_string();
    let invalid = |why: String| Invalid {
        why,
        references: vec![("topic".into(), leaf.clone())],
    };
    if bytes.len() > limits::MSG_LEN {
        return Err(invalid(oversized(topic, bytes.len())));
    }
    let value: serde_json::Value = serde_json::from_slice(bytes)
        .map_err(|e| invalid(format!("the {topic} message is not JSON: {e}")))?;
    let Some(obj) = value.as_object() else {
        return Err(invalid(format!("the {topic} message is not a JSON object")));
    };
    // Past this point every refusal names what of the message could be read: its header and,
    // for an order, which order and update (so that master control can match the refusal).
    let mut known = vec![("topic".to_string(), leaf.clone())];
    if let Some(h) = obj.get("headerId").and_then(serde_json::Value::as_u64) {
        known.push(("headerId".into(), h.to_string()));
    }
    if let Some(o) = obj.get("orderId").and_then(serde_json::Value::as_str) {
        known.push(("orderId".into(), cut(o, limits::ID_LEN)));
        if let Some(u) = obj.get("orderUpdateId").and_then(serde_json::Value::as_u64) {
            known.push(("orderUpdateId".into(), u.to_string()));
        }
    }
    let invalid = |why: String| Invalid {
        why,
        references: known.clone(),
    };
    let text = |key: &str| obj.get(key).and_then(|v| v.as_str());
    match text("version") {
        Some(v) if v.split('.').next() == Some(me.protocol.major().to_string().as_str()) => {}
        Some(v) => {
            return Err(invalid(format!(
                "the {topic} message is VDA 5050 version {}; this vehicle speaks {}",
                cut(v, 40),
                me.protocol.version()
            )));
        }
        None => {
            return Err(invalid(format!(
                "the {topic} message has no `version` string"
            )));
        }
    }
    for (key, mine) in [
        ("manufacturer", &me.manufacturer),
        ("serialNumber", &me.serial),
    ] {
        match text(key) {
            Some(v) if v == mine => {}
            Some(v) => {
                return Err(invalid(format!(
                    "the {topic} message is for {key} `{}`; this vehicle is `{mine}`",
                    cut(v, 40)
                )));
            }
            None => {
                return Err(invalid(format!(
                    "the {topic} message has no `{key}` string"
                )));
            }
        }
    }
    if text("timestamp").is_none() {
        return Err(invalid(format!(
            "the {topic} message has no `timestamp` string"
        )));
    }
    let read: T = serde_path_to_error::deserialize(value).map_err(|e| {
        let at = e.path().to_string();
        invalid(format!("the {topic} message's `{at}`: {}", e.inner()))
    })?;
    read.within_limits()
        .map_err(|why| invalid(format!("the {topic} message: {why}")))?;
    Ok(read)
}

/// Why a message over [`limits::MSG_LEN`] is refused.
pub fn oversized(topic: &str, len: usize) -> String {
    format!(
        "the {topic} message is {len} bytes; this vehicle reads messages of at most {} bytes (factsheet protocolLimits.maxStringLens.msgLen): it was not read",
        limits::MSG_LEN
    )
}

/// `at` as ISO 8601 UTC with milliseconds (`2026-12-16T22:45:43.123Z`).
pub fn timestamp(at: std::time::SystemTime) -> String {
    let d = at.duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    let secs = d.as_secs();
    let (days, rest) = (secs / 86_400, secs % 86_400);
    let (y, m, day) = civil_from_days(days as i64);
    format!(
        "{y:04}-{m:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rest / 3600,
        rest / 60 % 60,
        rest % 60,
        d.subsec_millis()
    )
}

/// The proleptic Gregorian date of day `z` after 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_are_iso_8601_utc() {
        let t = std::time::UNIX_EPOCH + std::time::Duration::from_millis(1_797_461_143_123);
        assert_eq!(timestamp(t), "2026-12-16T22:45:43.123Z");
        assert_eq!(timestamp(std::time::UNIX_EPOCH), "1970-01-01T00:00:00.000Z");
        let leap = std::time::UNIX_EPOCH + std::time::Duration::from_secs(951_782_400);
        assert_eq!(timestamp(leap), "2000-02-29T00:00:00.000Z");
    }

    fn me() -> Identity {
        Identity {
            interface: "uagv".into(),
            manufacturer: "errand".into(),
            serial: "r1".into(),
            protocol: Default::default(),
        }
    }

    #[test]
    fn messages_for_another_vehicle_or_version_are_named() {
        let read_order = |s: &str| read::<Order>(s.as_bytes(), &me(), "order");
        let e = read_order("{").unwrap_err();
        assert!(e.why.contains("not JSON"), "{e:?}");
        let e = read_order(r#"{"version":"3.0.0"}"#).unwrap_err();
        assert!(e.why.contains("version 3.0.0"), "{e:?}");
        let e = read_order(
            r#"{"version":"2.1.0","manufacturer":"x","serialNumber":"r1","timestamp":"t"}"#,
        )
        .unwrap_err();
        assert!(e.why.contains("manufacturer `x`"), "{e:?}");
        let e = read_order(
            r#"{"version":"2.1.0","manufacturer":"errand","serialNumber":"r1","timestamp":"t","headerId":1,"orderId":"o","orderUpdateId":"0","nodes":[],"edges":[]}"#,
        )
        .unwrap_err();
        assert!(e.why.contains("`orderUpdateId`: invalid type"), "{e:?}");
    }
}
