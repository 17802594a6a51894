//! The hot path allocates nothing after start-up: a counting global
//! allocator watches 100k ticks of observation building, the hierarchy and
//! the action mapping, in f32 and in int8.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use scoop_toss::mlp::DenseMlp;
use scoop_toss::mlp::int8::QuantizedMlp;
use scoop_toss::model::{Model, ModelMeta, Role, Weights};
use scoop_toss::observation::{RobotState, build_observation};
use scoop_toss::policy::{Expert, HierarchicalPolicy, Precision, Selection};
use scoop_toss::robot::action_to_targets;

struct Counting;

thread_local! {
    // Per thread: tests (and the harness) run on other threads meanwhile.
    static TRACKED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if TRACKED.with(Cell::get) {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
    }
}

/// Runs `f` with this thread's allocations counted; returns how many.
fn counting<T>(f: impl FnOnce() -> T) -> (usize, T) {
    let before = ALLOCATIONS.with(Cell::get);
    TRACKED.with(|t| t.set(true));
    let r = f();
    TRACKED.with(|t| t.set(false));
    (ALLOCATIONS.with(Cell::get) - before, r)
}

// SAFETY: forwards to the system allocator, only counting calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn model(role: Role, int8: bool, seed: u64) -> Model {
    let net = DenseMlp::random(&[49, 256, 128, 64, role.out_dim()], seed);
    let weights = if int8 { Weights::Int8(QuantizedMlp::quantize(&net)) } else { Weights::F32(net) };
    Model { meta: ModelMeta::contract(role, "test"), weights }
}

fn ticks_allocate(precision: Precision) -> usize {
    let int8 = precision == Precision::Int8;
    let mut policy = HierarchicalPolicy::with_precision(
        &model(Role::Meta, int8, 1),
        &model(Role::Approach, int8, 2),
        &model(Role::ScoopToss, int8, 3),
        precision,
    )
    .unwrap();
    // The walk network too: the hand-over ticks below run it while the
    // target is far.
    let walk =
        scoop_toss::policy::PolicyNetwork::with_precision(&model(Role::Approach, int8, 4), Role::Approach, precision);
    policy.set_walk(Some(walk.unwrap()));
    let mut state = RobotState::standing();
    let mut prev = [0.0f32; 12];
    let mut targets = [0.0f32; 12];
    let mut used = [0usize; 2];
    let (allocations, ()) = counting(|| {
        for tick in 0..100_000u32 {
            // Vary the inputs so every branch (both experts, forced, meta and
            // the hand-over selector with its walk network) runs.
            let t = tick as f32 * 0.02;
            state.q[4] = 0.8 + 0.3 * t.sin();
            state.gyro[2] = (t * 3.0).cos();
            let target = [2.0 * t.cos(), 2.0 * t.sin(), -0.3];
            let obs = build_observation(&state, &prev, &target);
            let selection = match tick % 10 {
                0 => Selection::Forced(Expert::ScoopToss),
                1..=3 => Selection::Handover,
                _ => Selection::Meta,
            };
            let out = policy.step(&obs, selection);
            used[out.expert as usize] += 1;
            if out.is_finite() {
                action_to_targets(&out.action, &mut targets).unwrap();
                prev = out.action;
            }
        }
    });
    assert!(used[0] > 0 && used[1] > 0, "both experts ran: {used:?}");
    allocations
}

#[test]
fn hundred_thousand_ticks_allocate_nothing() {
    for p in [Precision::F32, Precision::Int8, Precision::Bf16] {
        assert_eq!(ticks_allocate(p), 0, "{} ticks allocated", p.name());
    }
}

#[test]
fn the_counter_counts() {
    let (n, v) = counting(|| std::hint::black_box(vec![1u8; 100]));
    assert_eq!(n, 1);
    drop(v);
}

/// A controller in auto mode over random int8 networks of the real shapes.
fn int8_controller() -> scoop_toss::controller::Controller {
    use scoop_toss::controller::{Controller, ControllerConfig};
    let policy = HierarchicalPolicy::new(
        &model(Role::Meta, true, 1),
        &model(Role::Approach, true, 2),
        &model(Role::ScoopToss, true, 3),
    )
    .unwrap();
    Controller::new(policy, ControllerConfig::default())
}

#[test]
fn controller_ticks_and_recording_allocate_nothing() {
    use scoop_toss::controller::TickInput;
    use scoop_toss::controller::recorder::{Header, Record, Recorder};
    use scoop_toss::messages::{ObjectEntry, ObjectsMsg, RobotStateMsg, TeleopMsg};

    let mut c = int8_controller();
    let dir = tempfile::tempdir().unwrap();
    let header = Header::new("auto", true, Default::default(), "int8");
    let mut rec = Recorder::create(dir.path().join("r.rec"), &header).unwrap();
    let mut objects = ObjectsMsg::EMPTY;
    objects.count = 1;
    objects.objects[0] = ObjectEntry { position: [1.0, 0.3, -0.28], collected: 0 };
    let (allocations, ran) = counting(|| {
        let mut ran = 0;
        for seq in 1..=100_000u64 {
            let mut s = RobotStateMsg::from_state(seq, 0, &RobotState::standing(), 0);
            // Every 5000 ticks a stale stretch: the fault path runs too.
            if seq % 5000 < 5 {
                s.sequence = seq - seq % 5000;
            }
            let teleop = TeleopMsg::IDLE;
            let cmd = c.tick(&TickInput { state: &s, objects: &objects, teleop: &teleop });
            ran += (cmd.expert != 255) as u32;
            rec.record(&Record { tick: seq, state: s, objects, teleop, cmd, latency_ns: 0 }).unwrap();
        }
        ran
    });
    assert!(ran > 50_000, "the policy ran on {ran} ticks");
    assert!(c.counters().faults[0] > 0, "the stale path ran");
    assert_eq!(allocations, 0);
}

/// The whole real-time loop (`realtime::run`: wait, receive, tick, publish,
/// hand the record and the status line to the side threads, telemetry),
/// paired over iceoryx2 with the stand-in robot process, recording and
/// status lines on. From tick 500 to tick 3000 the loop's thread makes
/// exactly one allocation per message it publishes and none of its own:
/// iceoryx2 0.10's `Publisher::loan_uninit` wraps each loaned sample's
/// shared state in a fresh reference count (`ChunkMutSharedState::new`), a
/// ~40-byte block from the allocator's thread cache; nothing in this project
/// allocates.
#[test]
fn the_realtime_loop_with_recording_allocates_nothing() {
    use scoop_toss::controller::realtime::{self, LoopConfig, Sync, Wake};
    use scoop_toss::controller::recorder::Header;
    use scoop_toss::messages::ServiceNames;

    const FROM: u64 = 500;
    const TO: u64 = 3000;
    fn on_tick(t: u64) {
        if t == FROM {
            TRACKED.with(|c| c.set(true));
        }
        if t == TO {
            TRACKED.with(|c| c.set(false));
        }
    }
    let prefix = format!("scooptest/{}-alloc-loop", std::process::id());
    let robot = std::process::Command::new(env!("CARGO_BIN_EXE_scoop-standin"))
        .args(["--prefix", &prefix, "--ticks", "0", "--timeout-ms", "200"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    struct Kill(std::process::Child);
    impl Drop for Kill {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let _robot = Kill(robot);
    let mut c = int8_controller();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("loop.rec");
    let header = Header::new("auto", true, Default::default(), "int8");
    let cfg = LoopConfig {
        names: ServiceNames::new(&prefix),
        node_name: "alloc-test-controller".into(),
        sync: Sync::Lockstep,
        wake: Wake::Event,
        record: Some((path.clone(), header)),
        max_ticks: Some(TO),
        telemetry_every: 10,
        print_every: 100,
        on_tick: Some(on_tick),
    };
    let before = ALLOCATIONS.with(Cell::get);
    let s = realtime::run(&mut c, &cfg).unwrap();
    let allocations = ALLOCATIONS.with(Cell::get) - before;
    assert_eq!(s.ticks, TO);
    assert!(c.counters().expert_switches + s.latency.count() > 0);
    assert_eq!(s.side.recording_error, None);
    let (_, records) = scoop_toss::controller::recorder::read(&path).unwrap();
    assert_eq!(records.len() as u64 + s.side.records_dropped, TO, "every tick recorded or counted as dropped");
    // Ticks FROM+1..=TO each publish a command, and every 10th telemetry.
    let publishes = (TO - FROM) + (TO - FROM) / 10;
    assert_eq!(
        allocations as u64, publishes,
        "allocations on the loop's thread in ticks {FROM}..{TO}: one per iceoryx2 publish ({publishes}), none of ours"
    );
}
