//! Flight recordings (`scoop_toss::controller::recorder`) as MCAP files, the
//! container Foxglove and the other robotics log tools open: one channel per
//! message of a tick, JSON-encoded with a JSON schema, so a reader plots
//! joint targets, states, modes, faults and the controller's tick latency
//! over time without this project's types.
//!
//! | topic | from | fields |
//! |---|---|---|
//! | `/robot/state` | `RobotStateMsg` | sequence, timestamp_ns, orientation (w x y z), gyro, accel, q, dq, tau_est, status |
//! | `/robot/objects` | `ObjectsMsg` | sequence, timestamp_ns, objects (position, collected) |
//! | `/robot/teleop` | `TeleopMsg` | sequence, mode_request, scoop_button, stick |
//! | `/controller/joint_cmd` | `JointCmdMsg` | sequence, state_sequence, q_target, kp, kd, expert, mode, fault_flags, latency_ns (the tick's, from the record) |
//!
//! A message's log time is its tick times the 20 ms control period (a
//! recording's own clock, deterministic); its publish time is the state's
//! `timestamp_ns`. Each channel's metadata names the joint order; the
//! recording's header (mode, models, precision) is the file's `recording`
//! metadata record.

use std::collections::BTreeMap;
use std::path::Path;

use scoop_toss::controller::recorder::{self, Record};
use scoop_toss::robot::{CONTROL_DT, JOINT_NAMES};
use serde_json::{Value, json};

/// The topics in the order their channels are written.
pub const TOPICS: [&str; 4] = ["/robot/state", "/robot/objects", "/robot/teleop", "/controller/joint_cmd"];

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Exported {
    /// Ticks of the recording.
    pub ticks: usize,
    /// Messages written (four per tick).
    pub messages: usize,
}

/// Converts the flight recording at `recording` into an MCAP file at `out`.
pub fn export(recording: &Path, out: &Path) -> crate::Result<Exported> {
    let (header, records) = recorder::read(recording)
        .map_err(|source| crate::Error::Recording { path: recording.to_path_buf(), source })?;
    let file = std::fs::File::create(out).map_err(crate::Error::io(&out))?;
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .create(std::io::BufWriter::new(file))
        .map_err(crate::Error::mcap(out))?;
    let header_json = serde_json::to_value(&header).map_err(crate::Error::json(recording))?;
    let mut md: BTreeMap<String, String> = BTreeMap::new();
    if let Value::Object(m) = header_json {
        for (k, v) in m {
            md.insert(k, v.to_string());
        }
    }
    w.write_metadata(&mcap::records::Metadata { name: "recording".into(), metadata: md })
        .map_err(crate::Error::mcap(out))?;
    let joints = serde_json::to_string(&JOINT_NAMES).expect("names serialize");
    let channel_md: BTreeMap<String, String> = [("joint_order".to_string(), joints)].into();
    let mut channels = [0u16; 4];
    for (c, topic) in channels.iter_mut().zip(TOPICS) {
        let schema = serde_json::to_vec(&schema(topic)).expect("a schema serializes");
        let s = w.add_schema(&schema_name(topic), "jsonschema", &schema).map_err(crate::Error::mcap(out))?;
        *c = w.add_channel(s, topic, "json", &channel_md).map_err(crate::Error::mcap(out))?;
    }
    let mut messages = 0;
    let period_ns = (CONTROL_DT as f64 * 1e9).round() as u64;
    for (k, r) in records.iter().enumerate() {
        let log_time = r.tick * period_ns;
        for (c, body) in channels.iter().zip(bodies(r)) {
            let data = serde_json::to_vec(&body).expect("plain values serialize");
            let h = mcap::records::MessageHeader {
                channel_id: *c,
                sequence: k as u32,
                log_time,
                publish_time: r.state.timestamp_ns,
            };
            w.write_to_known_channel(&h, &data).map_err(crate::Error::mcap(out))?;
            messages += 1;
        }
    }
    w.finish().map_err(crate::Error::mcap(out))?;
    Ok(Exported { ticks: records.len(), messages })
}

fn schema_name(topic: &str) -> String {
    match topic {
        "/robot/state" => "scoop_toss.RobotState",
        "/robot/objects" => "scoop_toss.Objects",
        "/robot/teleop" => "scoop_toss.Teleop",
        _ => "scoop_toss.JointCmd",
    }
    .into()
}

/// A tick's four messages as JSON, in [`TOPICS`] order.
pub fn bodies(r: &Record) -> [Value; 4] {
    let s = &r.state;
    let o = &r.objects;
    let n = (o.count as usize).min(o.objects.len());
    let t = &r.teleop;
    let c = &r.cmd;
    [
        json!({
            "sequence": s.sequence, "timestamp_ns": s.timestamp_ns, "orientation": s.orientation,
            "gyro": s.gyro, "accel": s.accel, "q": s.q, "dq": s.dq, "tau_est": s.tau_est, "status": s.status,
        }),
        json!({
            "sequence": o.sequence, "timestamp_ns": o.timestamp_ns,
            "objects": o.objects[..n].iter().map(|e| json!({"position": e.position, "collected": e.collected != 0})).collect::<Vec<_>>(),
        }),
        json!({"sequence": t.sequence, "mode_request": t.mode_request, "scoop_button": t.scoop_button, "stick": t.stick}),
        json!({
            "sequence": c.sequence, "state_sequence": c.state_sequence, "q_target": c.q_target, "kp": c.kp,
            "kd": c.kd, "expert": c.expert, "mode": c.mode, "fault_flags": c.fault_flags, "latency_ns": r.latency_ns,
        }),
    ]
}

/// The JSON schema of a topic's messages.
fn schema(topic: &str) -> Value {
    let int = json!({"type": "integer"});
    let arr = |n: usize| json!({"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n});
    let props = match topic {
        "/robot/state" => json!({
            "sequence": int, "timestamp_ns": int, "orientation": arr(4), "gyro": arr(3), "accel": arr(3),
            "q": arr(12), "dq": arr(12), "tau_est": arr(12), "status": int,
        }),
        "/robot/objects" => json!({
            "sequence": int, "timestamp_ns": int,
            "objects": {"type": "array", "items": {"type": "object", "properties": {"position": arr(3), "collected": {"type": "boolean"}}}},
        }),
        "/robot/teleop" => json!({"sequence": int, "mode_request": int, "scoop_button": int, "stick": arr(2)}),
        _ => json!({
            "sequence": int, "state_sequence": int, "q_target": arr(12), "kp": arr(12), "kd": arr(12),
            "expert": int, "mode": int, "fault_flags": int, "latency_ns": int,
        }),
    };
    json!({"type": "object", "title": schema_name(topic), "properties": props})
}
