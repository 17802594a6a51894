//! The controller core in-process: pairing, faults, modes, the joystick,
//! fuzzed states, record and replay.

use scoop_toss::controller::recorder::{self, Header, Record, Recorder, bytes_of};
use scoop_toss::controller::state_machine::{FAULT_CLEAR_TICKS, TRANSITION_TICKS};
use scoop_toss::controller::{Controller, ControllerConfig, Fault, Mode, RunMode, STALE_TICKS};
use scoop_toss::messages::{JointCmdMsg, ObjectEntry, ObjectsMsg, RobotStateMsg, TeleopMsg};
use scoop_toss::mlp::DenseMlp;
use scoop_toss::model::{Model, ModelMeta, Role, Weights};
use scoop_toss::observation::RobotState;
use scoop_toss::policy::{Expert, HierarchicalPolicy};
use scoop_toss::robot::{DEFAULT_POSE, NUM_JOINTS, Q_MAX, Q_MIN};

fn model(role: Role, seed: u64) -> Model {
    let net = DenseMlp::random(&[49, 256, 128, 64, role.out_dim()], seed);
    Model { meta: ModelMeta::contract(role, "test"), weights: Weights::F32(net) }
}

fn controller(mode: RunMode) -> Controller {
    let p =
        HierarchicalPolicy::new(&model(Role::Meta, 1), &model(Role::Approach, 2), &model(Role::ScoopToss, 3)).unwrap();
    Controller::new(p, ControllerConfig { mode, auto_start: true, ..ControllerConfig::default() })
}

fn state(seq: u64) -> RobotStateMsg {
    RobotStateMsg::from_state(seq, seq * 20_000_000, &RobotState::standing(), 0)
}

fn objects() -> ObjectsMsg {
    let mut o = ObjectsMsg::EMPTY;
    o.count = 2;
    o.objects[0] = ObjectEntry { position: [1.5, 0.5, -0.28], collected: 0 };
    o.objects[1] = ObjectEntry { position: [0.6, -0.2, -0.28], collected: 0 };
    o
}

fn within_limits(cmd: &JointCmdMsg) -> bool {
    (0..NUM_JOINTS).all(|j| cmd.q_target[j].is_finite() && cmd.q_target[j] >= Q_MIN[j] && cmd.q_target[j] <= Q_MAX[j])
}

/// Ticks with fresh states from `*seq` on; returns the last command.
fn run(c: &mut Controller, seq: &mut u64, n: u32, teleop: &TeleopMsg) -> JointCmdMsg {
    let o = objects();
    let mut last = JointCmdMsg::ZERO;
    for _ in 0..n {
        *seq += 1;
        let s = state(*seq);
        last = c.tick(&scoop_toss::controller::TickInput { state: &s, objects: &o, teleop });
        assert_eq!(last.state_sequence, *seq, "the command answers the state it was computed from");
        assert!(within_limits(&last), "{last:?}");
    }
    last
}

#[test]
fn pairs_stands_up_and_runs_the_meta_policy() {
    let mut c = controller(RunMode::Auto);
    let mut seq = 0;
    let first = run(&mut c, &mut seq, 1, &TeleopMsg::IDLE);
    assert_eq!(first.mode, Mode::StandUp { tick: 0 }.code());
    assert_eq!(first.kp[0], 20.0);
    run(&mut c, &mut seq, TRANSITION_TICKS, &TeleopMsg::IDLE);
    assert_eq!(c.mode(), Mode::Run(RunMode::Auto));
    let cmd = run(&mut c, &mut seq, 1, &TeleopMsg::IDLE);
    assert!(cmd.expert == 0 || cmd.expert == 1, "an expert ran: {}", cmd.expert);
    // Sequence numbers of the commands advance by one per tick.
    let next = run(&mut c, &mut seq, 1, &TeleopMsg::IDLE);
    assert_eq!(next.sequence, cmd.sequence + 1);
}

#[test]
fn an_episode_start_from_the_simulator_starts_the_controller_over() {
    let mut c = controller(RunMode::Auto);
    let mut seq = 0;
    run(&mut c, &mut seq, TRANSITION_TICKS + 5, &TeleopMsg::IDLE);
    assert_eq!(c.mode(), Mode::Run(RunMode::Auto));
    // The robot was put back with bent knees: the controller stands up again
    // from that pose instead of carrying the last targets on.
    let mut put_back = RobotState::standing();
    put_back.q[2] = -2.2;
    seq += 1;
    let s = RobotStateMsg::from_state(seq, 0, &put_back, scoop_toss::messages::status::EPISODE_START);
    let o = objects();
    let cmd = c.tick(&scoop_toss::controller::TickInput { state: &s, objects: &o, teleop: &TeleopMsg::IDLE });
    assert!(matches!(c.mode(), Mode::StandUp { .. }), "{:?}", c.mode());
    assert!((cmd.q_target[2] + 2.2).abs() < 0.05, "starts from the measured pose: {}", cmd.q_target[2]);
    // Without the bit the same jump is just a state: still running.
    let mut d = controller(RunMode::Auto);
    let mut seq = 0;
    run(&mut d, &mut seq, TRANSITION_TICKS + 5, &TeleopMsg::IDLE);
    let s = RobotStateMsg::from_state(seq + 1, 0, &put_back, 0);
    d.tick(&scoop_toss::controller::TickInput { state: &s, objects: &o, teleop: &TeleopMsg::IDLE });
    assert_eq!(d.mode(), Mode::Run(RunMode::Auto));
}

#[test]
fn stale_state_damps_within_three_ticks_and_re_pairs_through_stand_up() {
    let mut c = controller(RunMode::Auto);
    let mut seq = 0;
    run(&mut c, &mut seq, TRANSITION_TICKS + 5, &TeleopMsg::IDLE);
    let (s, o) = (state(seq), objects());
    let input = scoop_toss::controller::TickInput { state: &s, objects: &o, teleop: &TeleopMsg::IDLE };
    let mut damped_after = None;
    for k in 1..=10u32 {
        let cmd = c.tick(&input);
        assert!(within_limits(&cmd));
        if cmd.mode == (Mode::Damping { clear_ticks: 0 }).code() {
            assert_eq!(cmd.kp, [0.0; NUM_JOINTS]);
            assert_ne!(cmd.fault_flags & Fault::Stale.bit(), 0);
            damped_after.get_or_insert(k);
        }
    }
    assert_eq!(damped_after, Some(STALE_TICKS + 1), "damping on the first tick past {STALE_TICKS} stale ticks");
    assert!(c.counters().faults[Fault::Stale as usize] > 0);
    // The peer comes back: a few good ticks, then stand-up, then running.
    let cmd = run(&mut c, &mut seq, FAULT_CLEAR_TICKS, &TeleopMsg::IDLE);
    assert_eq!(cmd.mode, Mode::StandUp { tick: 0 }.code());
    run(&mut c, &mut seq, TRANSITION_TICKS, &TeleopMsg::IDLE);
    assert_eq!(c.mode(), Mode::Run(RunMode::Auto));
}

#[test]
fn nan_state_damps_at_once() {
    let mut c = controller(RunMode::Auto);
    let mut seq = 0;
    run(&mut c, &mut seq, TRANSITION_TICKS + 2, &TeleopMsg::IDLE);
    let mut s = state(seq + 1);
    s.q[4] = f32::NAN;
    let o = objects();
    let cmd = c.tick(&scoop_toss::controller::TickInput { state: &s, objects: &o, teleop: &TeleopMsg::IDLE });
    assert!(matches!(c.mode(), Mode::Damping { .. }));
    assert_ne!(cmd.fault_flags & Fault::NonFiniteState.bit(), 0);
    assert!(within_limits(&cmd));
    let mut s = state(seq + 2);
    s.status = scoop_toss::messages::status::ESTOP;
    let cmd = c.tick(&scoop_toss::controller::TickInput { state: &s, objects: &o, teleop: &TeleopMsg::IDLE });
    assert_ne!(cmd.fault_flags & Fault::Estop.bit(), 0);
}

#[test]
fn joystick_mode_steers_the_approach_expert_and_the_button_scoops() {
    let mut c = controller(RunMode::Teleop);
    let mut seq = 0;
    run(&mut c, &mut seq, TRANSITION_TICKS + 1, &TeleopMsg::IDLE);
    assert_eq!(c.mode(), Mode::Run(RunMode::Teleop));
    let centred = run(&mut c, &mut seq, 1, &TeleopMsg::IDLE);
    assert_eq!(centred.expert, 255, "stick centred: hold");
    let stick = TeleopMsg { stick: [0.0, 1.0], ..TeleopMsg::IDLE };
    assert_eq!(run(&mut c, &mut seq, 3, &stick).expert, Expert::Approach as u8);
    // The button with an object within reach (0.63 m): collect it, approach
    // first; with none within reach: scoop_toss where the robot stands.
    let button = TeleopMsg { scoop_button: 1, ..TeleopMsg::IDLE };
    assert_eq!(run(&mut c, &mut seq, 3, &button).expert, Expert::Approach as u8);
    let mut far = objects();
    far.objects[1].position = [1.2, -0.9, -0.28];
    let s = state(seq + 1);
    seq += 1;
    let cmd = c.tick(&scoop_toss::controller::TickInput { state: &s, objects: &far, teleop: &button });
    assert_eq!(cmd.expert, Expert::ScoopToss as u8);
    // A mode request switches to forced scoop_toss directly.
    let req = TeleopMsg { sequence: 1, mode_request: 6, ..TeleopMsg::IDLE };
    run(&mut c, &mut seq, 1, &req);
    assert_eq!(c.mode(), Mode::Run(RunMode::Forced(Expert::ScoopToss)));
    // ... and sit-down ends in passive.
    let sit = TeleopMsg { sequence: 2, mode_request: 7, ..TeleopMsg::IDLE };
    run(&mut c, &mut seq, TRANSITION_TICKS + 1, &sit);
    assert_eq!(c.mode(), Mode::Passive);
}

#[test]
fn a_million_fuzzed_states_never_give_a_bad_target() {
    let mut c = controller(RunMode::Auto);
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng
    };
    let specials = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e38, -1e38, 1e-40, -0.0, 0.0];
    let o = objects();
    let mut good = state(0);
    let mut faults = 0u64;
    for i in 0..1_000_000u64 {
        let mut s = good;
        s.sequence = i + 1;
        let fields: &mut [f32] = match next() % 5 {
            0 => &mut s.q,
            1 => &mut s.dq,
            2 => &mut s.orientation,
            3 => &mut s.gyro,
            _ => &mut s.accel,
        };
        let k = (next() as usize) % fields.len();
        match next() % 4 {
            0 => fields[k] = specials[(next() % specials.len() as u64) as usize],
            1 => fields[k] = f32::from_bits(next() as u32),
            2 => fields[k] += ((next() % 1000) as f32 - 500.0) * 0.001, // a plausible wiggle
            _ => {}
        }
        if next() % 50 == 0 {
            s.status = next() as u32;
        }
        let cmd = c.tick(&scoop_toss::controller::TickInput { state: &s, objects: &o, teleop: &TeleopMsg::IDLE });
        assert!(within_limits(&cmd), "tick {i}: {cmd:?}");
        assert!(cmd.kp.iter().chain(&cmd.kd).all(|g| g.is_finite() && *g >= 0.0));
        faults += (cmd.fault_flags != 0) as u64;
        if cmd.fault_flags == 0 && next() % 2 == 0 {
            good = s; // wander through valid states too
        }
    }
    assert!(faults > 100_000, "the fuzzer produced faults: {faults}");
    assert!(c.counters().ticks == 1_000_000);

    // Rare corruption between long runs of perturbed valid states, so the
    // networks run on fuzzed inputs too.
    let mut c = controller(RunMode::Auto);
    let mut ran = 0u64;
    for i in 0..200_000u64 {
        let mut s = state(i + 1);
        for q in s.q.iter_mut().chain(&mut s.dq).chain(&mut s.gyro) {
            *q += ((next() % 2001) as f32 - 1000.0) * 2e-4;
        }
        if next() % 1000 == 0 {
            s.q[(next() % 12) as usize] = specials[(next() % specials.len() as u64) as usize];
        }
        let cmd = c.tick(&scoop_toss::controller::TickInput { state: &s, objects: &o, teleop: &TeleopMsg::IDLE });
        assert!(within_limits(&cmd), "tick {i}: {cmd:?}");
        ran += (cmd.expert != 255) as u64;
    }
    assert!(ran > 100_000, "experts ran on {ran} of 200k perturbed ticks");
}

#[test]
fn record_and_replay_are_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rec");
    let header = Header::new("auto", true, Default::default(), "int8");
    // A header written before the precision field still reads (empty).
    let old: Header =
        serde_json::from_str(r#"{"layout_version":1,"record_size":8,"mode":"auto","auto_start":true,"models":{}}"#)
            .unwrap();
    assert_eq!(old.precision, "");
    let mut rec = Recorder::create(&path, &header).unwrap();
    let mut c = controller(RunMode::Auto);
    let o = objects();
    let mut outputs = Vec::new();
    for seq in 1..=400u64 {
        let mut s = state(seq);
        s.q[1] = DEFAULT_POSE[1] + 0.1 * (seq as f32 * 0.1).sin();
        s.gyro[2] = 0.3 * (seq as f32 * 0.05).cos();
        let teleop = TeleopMsg::IDLE;
        let cmd = c.tick(&scoop_toss::controller::TickInput { state: &s, objects: &o, teleop: &teleop });
        rec.record(&Record { tick: seq, state: s, objects: o, teleop, cmd, latency_ns: 0 }).unwrap();
        outputs.push(cmd);
    }
    rec.flush().unwrap();
    drop(rec);
    let (h, records) = recorder::read(&path).unwrap();
    assert_eq!(h, header);
    assert_eq!(records.len(), 400);
    let mut fresh = controller(RunMode::Auto);
    for (r, want) in records.iter().zip(&outputs) {
        let got =
            fresh.tick(&scoop_toss::controller::TickInput { state: &r.state, objects: &r.objects, teleop: &r.teleop });
        assert_eq!(bytes_of(&got), bytes_of(want), "tick {}", r.tick);
        assert_eq!(bytes_of(&r.cmd), bytes_of(want));
    }
    // A torn last record (process killed mid-write) is dropped, the rest kept.
    let len = std::fs::metadata(&path).unwrap().len();
    let f = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
    f.set_len(len - 100).unwrap();
    assert_eq!(recorder::read(&path).unwrap().1.len(), 399);
    // Not a recording.
    std::fs::write(&path, b"hello world, not a recording").unwrap();
    assert!(matches!(recorder::read(&path), Err(recorder::RecordingError::Format(_))));
}

#[test]
fn loading_says_which_kernels_run() {
    use scoop_toss::policy::Precision;
    let dir = tempfile::tempdir().unwrap();
    for (role, seed) in [(Role::Meta, 1), (Role::Approach, 2), (Role::ScoopToss, 3)] {
        model(role, seed).save(dir.path().join(Precision::F32.file_name(role))).unwrap();
    }
    let cfg = ControllerConfig::default();
    let (_, hashes, lines) = scoop_toss::controller::load(dir.path(), Precision::Bf16, cfg).unwrap();
    assert_eq!(hashes.len(), 3);
    assert!(lines.iter().any(|l| l.starts_with("approach: bf16 kernels")), "{lines:?}");
    assert!(lines.iter().any(|l| l.contains("as bf16")), "{lines:?}");
    // No int8 files there: a clear error naming the file.
    let e = scoop_toss::controller::load(dir.path(), Precision::Int8, cfg).err().unwrap().to_string();
    assert!(e.contains("meta.int8.safetensors"), "{e}");
}
