//! A flight recording exported to MCAP reads back, with the mcap crate's
//! own reader, as four JSON channels per tick carrying the recorded values.

use scoop_toss::controller::recorder::{Header, Record, Recorder};
use scoop_toss::messages::{JointCmdMsg, ObjectsMsg, RobotStateMsg, TeleopMsg};

#[test]
fn a_recording_exports_to_mcap_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let (rec_path, mcap_path) = (dir.path().join("run.rec"), dir.path().join("run.mcap"));
    let mut rec = Recorder::create(&rec_path, &Header::new("Auto/handover", true, Default::default(), "int8")).unwrap();
    for tick in 1..=30u64 {
        let mut state = RobotStateMsg::ZERO;
        state.sequence = tick;
        state.timestamp_ns = tick * 20_000_000 + 7;
        state.q[4] = 0.01 * tick as f32;
        let mut objects = ObjectsMsg::EMPTY;
        objects.count = 2;
        objects.objects[1].position = [1.0, -0.5, -0.3];
        objects.objects[1].collected = 1;
        let mut cmd = JointCmdMsg::ZERO;
        cmd.state_sequence = tick;
        cmd.q_target[0] = -0.1;
        cmd.expert = (tick % 2) as u8;
        cmd.fault_flags = if tick == 17 { 4 } else { 0 };
        rec.record(&Record { tick, state, objects, teleop: TeleopMsg::IDLE, cmd, latency_ns: 1000 + tick }).unwrap();
    }
    rec.flush().unwrap();
    drop(rec);

    let out = scoop_sim::mcap_export::export(&rec_path, &mcap_path).unwrap();
    assert_eq!((out.ticks, out.messages), (30, 120));
    let bytes = std::fs::read(&mcap_path).unwrap();
    let mut by_topic: std::collections::BTreeMap<String, Vec<(u64, serde_json::Value)>> = Default::default();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        let schema = m.channel.schema.as_ref().expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        by_topic.entry(m.channel.topic.clone()).or_default().push((m.log_time, v));
    }
    assert_eq!(by_topic.keys().cloned().collect::<Vec<_>>().len(), 4);
    for t in scoop_sim::mcap_export::TOPICS {
        assert_eq!(by_topic[t].len(), 30, "{t}");
    }
    let state = &by_topic["/robot/state"];
    assert_eq!(state[9].0, 10 * 20_000_000, "log time: tick x 20 ms");
    assert!((state[9].1["q"][4].as_f64().unwrap() - 0.1).abs() < 1e-6);
    let cmd = &by_topic["/controller/joint_cmd"];
    assert_eq!(cmd[16].1["fault_flags"], 4);
    assert_eq!(cmd[16].1["state_sequence"], 17);
    assert_eq!(cmd[16].1["latency_ns"], 1017, "the tick's latency rides with its command");
    let objects = &by_topic["/robot/objects"][0].1["objects"];
    assert_eq!(objects.as_array().unwrap().len(), 2, "only the valid entries");
    assert_eq!(objects[1]["collected"], true);
}

#[test]
fn a_missing_recording_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let err = scoop_sim::mcap_export::export(&dir.path().join("none.rec"), &dir.path().join("x.mcap")).unwrap_err();
    assert!(matches!(err, scoop_sim::Error::Recording { .. }), "{err:?}");
    assert!(err.to_string().contains("none.rec"), "{err}");
}
