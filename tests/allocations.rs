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
    let mut state = RobotState::standing();
    let mut prev = [0.0f32; 12];
    let mut targets = [0.0f32; 12];
    let mut used = [0usize; 2];
    let (allocations, ()) = counting(|| {
        for tick in 0..100_000u32 {
            // Vary the inputs so every branch (both experts, forced and meta) runs.
            let t = tick as f32 * 0.02;
            state.q[4] = 0.8 + 0.3 * t.sin();
            state.gyro[2] = (t * 3.0).cos();
            let target = [2.0 * t.cos(), 2.0 * t.sin(), -0.3];
            let obs = build_observation(&state, &prev, &target);
            let selection = if tick % 10 == 0 { Selection::Forced(Expert::ScoopToss) } else { Selection::Meta };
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

#[test]
fn controller_ticks_and_recording_allocate_nothing() {
    use scoop_toss::controller::recorder::{Header, Record, Recorder};
    use scoop_toss::controller::{Controller, ControllerConfig, RunMode, TickInput};
    use scoop_toss::messages::{ObjectEntry, ObjectsMsg, RobotStateMsg, TeleopMsg};

    let policy = HierarchicalPolicy::new(
        &model(Role::Meta, true, 1),
        &model(Role::Approach, true, 2),
        &model(Role::ScoopToss, true, 3),
    )
    .unwrap();
    let mut c = Controller::new(policy, ControllerConfig { mode: RunMode::Auto, auto_start: true });
    let dir = tempfile::tempdir().unwrap();
    let header = Header {
        layout_version: scoop_toss::messages::LAYOUT_VERSION,
        record_size: scoop_toss::controller::recorder::RECORD_SIZE,
        mode: "auto".into(),
        auto_start: true,
        models: Default::default(),
        precision: "int8".into(),
    };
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
            rec.record(&Record { tick: seq, state: s, objects, teleop, cmd }).unwrap();
        }
        ran
    });
    assert!(ran > 50_000, "the policy ran on {ran} ticks");
    assert!(c.counters().faults[0] > 0, "the stale path ran");
    assert_eq!(allocations, 0);
}
