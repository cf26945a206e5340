//! A trace as MCAP, for Foxglove: one JSON-encoded channel with a JSON Schema per kind of
//! event. Foxglove's own schemas where one fits (`foxglove.PoseInFrame` for the poses,
//! `foxglove.PosesInFrame` for the planned path, `foxglove.Log`, `foxglove.CompressedImage` for
//! the tray camera's pictures, `foxglove.Grid` for the ward's map on `/map` so the walls show),
//! errand's own for the rest (node status changes, sonar ranges, identify results, the
//! blackboard). Times are mission time since the run's start.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use serde_json::{Value, json};

use super::Event;

/// The frame every pose is in: the ward's map.
const FRAME: &str = "map";

fn stamp(t: f64) -> Value {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn time_schema() -> Value {
    json!({"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}}, "required": ["sec", "nsec"]})
}

fn pose_schema() -> Value {
    let xyz = json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}, "required": ["x", "y", "z"]});
    let q = json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}, "required": ["x", "y", "z", "w"]});
    json!({"type": "object", "properties": {"position": xyz, "orientation": q}, "required": ["position", "orientation"]})
}

/// The channels: topic, schema name, JSON Schema.
fn channels() -> Vec<(&'static str, &'static str, Value)> {
    let t = time_schema();
    vec![
        (
            "/robot/pose/estimate",
            "foxglove.PoseInFrame",
            json!({"title": "foxglove.PoseInFrame", "description": "The robot's dead-reckoned pose", "type": "object",
                "properties": {"timestamp": t, "frame_id": {"type": "string"}, "pose": pose_schema()},
                "required": ["timestamp", "frame_id", "pose"]}),
        ),
        (
            "/robot/pose/true",
            "foxglove.PoseInFrame",
            json!({"title": "foxglove.PoseInFrame", "description": "Where the simulated robot truly is", "type": "object",
                "properties": {"timestamp": t, "frame_id": {"type": "string"}, "pose": pose_schema()},
                "required": ["timestamp", "frame_id", "pose"]}),
        ),
        (
            "/plan",
            "foxglove.PosesInFrame",
            json!({"title": "foxglove.PosesInFrame", "description": "A planned path", "type": "object",
                "properties": {"timestamp": t, "frame_id": {"type": "string"}, "poses": {"type": "array", "items": pose_schema()}},
                "required": ["timestamp", "frame_id", "poses"]}),
        ),
        (
            "/sonar",
            "errand.SonarRanges",
            json!({"title": "errand.SonarRanges", "description": "The ultrasonic ranges, metres (null: no echo), with each sonar's direction from the heading, radians", "type": "object",
                "properties": {"timestamp": t, "ranges": {"type": "array", "items": {"type": ["number", "null"]}}, "angles": {"type": "array", "items": {"type": "number"}}},
                "required": ["timestamp", "ranges"]}),
        ),
        (
            "/tree/status",
            "errand.NodeStatus",
            json!({"title": "errand.NodeStatus", "description": "A node of the mission's tree changed status", "type": "object",
                "properties": {"timestamp": t, "path": {"type": "string"}, "from": {"type": "string"}, "to": {"type": "string"}, "reason": {"type": "string"}},
                "required": ["timestamp", "path", "from", "to"]}),
        ),
        (
            "/log",
            "foxglove.Log",
            json!({"title": "foxglove.Log", "description": "Log lines, prints and action notes", "type": "object",
                "properties": {"timestamp": t, "level": {"type": "integer", "minimum": 0, "maximum": 5}, "message": {"type": "string"}, "name": {"type": "string"}, "file": {"type": "string"}, "line": {"type": "integer", "minimum": 0}},
                "required": ["timestamp", "level", "message", "name", "file", "line"]}),
        ),
        (
            "/camera/tray",
            "foxglove.CompressedImage",
            json!({"title": "foxglove.CompressedImage", "description": "The tray camera's picture identify looked at, a quarter across", "type": "object",
                "properties": {"timestamp": t, "frame_id": {"type": "string"}, "data": {"type": "string", "contentEncoding": "base64"}, "format": {"type": "string"}},
                "required": ["timestamp", "frame_id", "data", "format"]}),
        ),
        (
            "/identify",
            "errand.Identify",
            json!({"title": "errand.Identify", "description": "What identify saw: instruments, what lies on what, the pick", "type": "object",
                "properties": {"timestamp": t, "path": {"type": "string"}, "instruments": {"type": "array"}, "on": {"type": "array"}, "cycles": {"type": "array"}, "pick": {"type": ["object", "null"]}},
                "required": ["timestamp", "path", "instruments", "on"]}),
        ),
        (
            "/blackboard",
            "errand.Blackboard",
            json!({"title": "errand.Blackboard", "description": "The mission's variables, as text, when they change", "type": "object",
                "properties": {"timestamp": t, "values": {"type": "object", "additionalProperties": {"type": "string"}}},
                "required": ["timestamp", "values"]}),
        ),
    ]
}

fn pose(p: &Value, t: f64) -> Option<Value> {
    let (x, y, th) = (
        p.get(0)?.as_f64()?,
        p.get(1)?.as_f64()?,
        p.get(2)?.as_f64()?,
    );
    Some(json!({"timestamp": stamp(t), "frame_id": FRAME, "pose": {
        "position": {"x": x, "y": y, "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": (th / 2.0).sin(), "w": (th / 2.0).cos()},
    }}))
}

/// The messages one event becomes: (topic, message).
pub fn messages(e: &Event, sonar_angles: &[f64]) -> Vec<(&'static str, Value)> {
    let t = e.t;
    let d = e.data.as_ref();
    let mut out = Vec::new();
    match e.event.as_str() {
        "pose" => {
            let Some(d) = d else { return out };
            out.extend(
                d.get("estimate")
                    .and_then(|p| pose(p, t))
                    .map(|m| ("/robot/pose/estimate", m)),
            );
            out.extend(
                d.get("true")
                    .and_then(|p| pose(p, t))
                    .map(|m| ("/robot/pose/true", m)),
            );
            if let Some(r) = d.get("sonar") {
                out.push((
                    "/sonar",
                    json!({"timestamp": stamp(t), "ranges": r, "angles": sonar_angles}),
                ));
            }
        }
        "plan" => {
            let poses: Vec<Value> = d
                .and_then(|d| d.as_array())
                .into_iter()
                .flatten()
                .filter_map(|p| {
                    let (x, y) = (p.get(0)?.as_f64()?, p.get(1)?.as_f64()?);
                    Some(json!({"position": {"x": x, "y": y, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}))
                })
                .collect();
            out.push((
                "/plan",
                json!({"timestamp": stamp(t), "frame_id": FRAME, "poses": poses}),
            ));
        }
        "status" | "halted" => {
            let mut m = json!({
                "timestamp": stamp(t),
                "path": e.path,
                "from": e.from.clone().unwrap_or_default(),
                "to": e.to.clone().unwrap_or_default(),
            });
            if let (Some(r), Some(o)) = (&e.reason, m.as_object_mut()) {
                o.insert("reason".into(), r.clone().into());
            }
            out.push(("/tree/status", m));
        }
        "log" | "print" | "action" => {
            // foxglove.Log levels: 2 info; a failure reads as a warning.
            out.push((
                "/log",
                json!({
                    "timestamp": stamp(t), "level": 2,
                    "message": e.text.clone().unwrap_or_default(),
                    "name": e.path, "file": "", "line": 0,
                }),
            ));
        }
        "identify" => {
            let Some(d) = d else { return out };
            if let Some(pic) = d
                .get("picture")
                .and_then(|p| p.as_str())
                .filter(|p| !p.is_empty())
            {
                out.push(("/camera/tray", json!({"timestamp": stamp(t), "frame_id": "tray_camera", "data": pic, "format": "png"})));
            }
            let mut m = d.clone();
            if let Some(o) = m.as_object_mut() {
                o.remove("picture");
                o.insert("timestamp".into(), stamp(t));
                o.insert("path".into(), e.path.clone().into());
            }
            out.push(("/identify", m));
        }
        "blackboard" => {
            out.push((
                "/blackboard",
                json!({"timestamp": stamp(t), "values": d.cloned().unwrap_or(Value::Null)}),
            ));
        }
        _ => {}
    }
    out
}

/// How many messages went to each topic.
pub type Counts = BTreeMap<String, u64>;

/// The ward's map as plain data (this module knows nothing of wards): cells row by row from
/// the bottom, as `nav_msgs/OccupancyGrid` has them: −1 unknown, 0 free … 100 occupied.
#[derive(Debug, Clone)]
pub struct MapGrid {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Metres per cell.
    pub resolution: f64,
    /// `[x, y, yaw]` of the lower-left corner.
    pub origin: [f64; 3],
    /// `width × height` cells, the bottom row first.
    pub cells: Vec<i8>,
}

fn grid_schema() -> Value {
    let t = time_schema();
    json!({"title": "foxglove.Grid", "description": "The ward's map: one byte a cell, 0 free, 100 wall, 255 unknown", "type": "object",
        "properties": {
            "timestamp": t, "frame_id": {"type": "string"}, "pose": pose_schema(),
            "column_count": {"type": "integer", "minimum": 0},
            "cell_size": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}}, "required": ["x", "y"]},
            "row_stride": {"type": "integer", "minimum": 0}, "cell_stride": {"type": "integer", "minimum": 0},
            "fields": {"type": "array", "items": {"type": "object", "properties": {"name": {"type": "string"}, "offset": {"type": "integer", "minimum": 0}, "type": {"type": "integer", "minimum": 0}}, "required": ["name", "offset", "type"]}},
            "data": {"type": "string", "contentEncoding": "base64"},
        },
        "required": ["timestamp", "frame_id", "pose", "column_count", "cell_size", "row_stride", "cell_stride", "fields", "data"]})
}

/// The map as a `foxglove.Grid` message.
fn grid_message(m: &MapGrid) -> Value {
    use base64::Engine as _;
    let bytes: Vec<u8> = m
        .cells
        .iter()
        .map(|&c| if c < 0 { 255 } else { c as u8 })
        .collect();
    let yaw = m.origin[2];
    json!({
        "timestamp": stamp(0.0), "frame_id": FRAME,
        "pose": {"position": {"x": m.origin[0], "y": m.origin[1], "z": 0.0},
                 "orientation": {"x": 0.0, "y": 0.0, "z": (yaw / 2.0).sin(), "w": (yaw / 2.0).cos()}},
        "column_count": m.width,
        "cell_size": {"x": m.resolution, "y": m.resolution},
        "row_stride": m.width, "cell_stride": 1,
        // 1: UINT8 in foxglove.NumericType.
        "fields": [{"name": "occupancy", "offset": 0, "type": 1}],
        "data": base64::engine::general_purpose::STANDARD.encode(bytes),
    })
}

/// Writes `events` to `w` as MCAP, with `map` on `/map` when given; the messages written per
/// topic.
pub fn write<W: Write + Seek>(
    events: &[Event],
    map: Option<&MapGrid>,
    w: W,
) -> Result<Counts, String> {
    let err = |e: mcap::McapError| e.to_string();
    let opts = mcap::WriteOptions::new()
        .compression(None)
        .profile("errand")
        .library(concat!("errand ", env!("CARGO_PKG_VERSION")));
    let mut out = opts.create(w).map_err(err)?;
    let mut ids: BTreeMap<&str, u16> = BTreeMap::new();
    for (topic, name, schema) in channels() {
        let data = serde_json::to_vec(&schema).map_err(|e| e.to_string())?;
        let sid = out.add_schema(name, "jsonschema", &data).map_err(err)?;
        let cid = out
            .add_channel(sid, topic, "json", &BTreeMap::new())
            .map_err(err)?;
        ids.insert(topic, cid);
    }
    let sonar_angles: Vec<f64> = events
        .iter()
        .find(|e| e.event == "start")
        .and_then(|e| {
            e.data
                .as_ref()?
                .get("robot")?
                .get("sonars")?
                .as_array()
                .cloned()
        })
        .unwrap_or_default()
        .iter()
        .filter_map(|v| v.as_f64())
        .collect();
    let mut counts = Counts::new();
    if let Some(m) = map {
        let data = serde_json::to_vec(&grid_schema()).map_err(|e| e.to_string())?;
        let sid = out
            .add_schema("foxglove.Grid", "jsonschema", &data)
            .map_err(err)?;
        let channel_id = out
            .add_channel(sid, "/map", "json", &BTreeMap::new())
            .map_err(err)?;
        let data = serde_json::to_vec(&grid_message(m)).map_err(|e| e.to_string())?;
        out.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id,
                sequence: 0,
                log_time: 0,
                publish_time: 0,
            },
            &data,
        )
        .map_err(err)?;
        counts.insert("/map".into(), 1);
    }
    for e in events {
        for (topic, msg) in messages(e, &sonar_angles) {
            let Some(&channel_id) = ids.get(topic) else {
                continue;
            };
            let seq = counts.entry(topic.to_string()).or_insert(0);
            let ns = (e.t.max(0.0) * 1e9).round() as u64;
            let data = serde_json::to_vec(&msg).map_err(|e| e.to_string())?;
            out.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id,
                    sequence: *seq as u32,
                    log_time: ns,
                    publish_time: ns,
                },
                &data,
            )
            .map_err(err)?;
            *seq += 1;
        }
    }
    out.finish().map_err(err)?;
    Ok(counts)
}
