//! Batch-1 inference latency: each network and the full hierarchical tick,
//! f32, int8 and bf16, warm and cold cache, beside the limits of this CPU measured
//! in the same run, and (with `--features peers`) tract and candle.
//!
//! ```text
//! cargo bench --bench inference                      # ours
//! cargo bench --features peers --bench inference     # + tract, candle
//! ```
//!
//! "warm": the same call back to back, weights in L1/L2. "cold": every
//! weight cache line flushed (`clflush`) before each call, so the weights
//! stream from DRAM: what a 50 Hz loop sees when other work ran on its core
//! in the 20 ms between ticks. Times are per call, from `Instant` (about
//! 20 ns of timer overhead included).

#[cfg(feature = "peers")]
#[path = "peers/mod.rs"]
mod peers;

use std::hint::black_box;
use std::time::Instant;

use scoop_toss::mlp::DenseMlp;
use scoop_toss::mlp::cpu::Isa;
use scoop_toss::mlp::f32_kernel::MlpF32;
use scoop_toss::mlp::int8::{MlpInt8, QuantizedMlp};
use scoop_toss::model::{Model, ModelMeta, Role, Weights};
use scoop_toss::observation::{Observation, RobotState, build_observation};
use scoop_toss::policy::{HierarchicalPolicy, PolicyNetwork, Precision, Selection};

const WARM: usize = 20_000;
const COLD: usize = 2_000;

/// Median and tail of per-call times.
#[derive(Clone, Copy)]
struct Stats {
    median_ns: f64,
    p99_ns: f64,
}

/// Times `call(subject)` `n` times, running `before(subject)` untimed
/// before each call (the cache flush of the cold case).
fn time<T>(n: usize, subject: &mut T, before: impl Fn(&T), mut call: impl FnMut(&mut T)) -> Stats {
    for _ in 0..n / 10 {
        before(subject);
        call(subject);
    }
    let mut ns: Vec<f64> = (0..n)
        .map(|_| {
            before(subject);
            let t = Instant::now();
            call(subject);
            t.elapsed().as_nanos() as f64
        })
        .collect();
    ns.sort_by(f64::total_cmp);
    Stats { median_ns: ns[n / 2], p99_ns: ns[n * 99 / 100] }
}

/// Peak f32 FMA throughput of one core (GFLOP/s), 16 independent 512-bit
/// (or 256-bit) accumulator chains.
fn peak_gflops() -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if Isa::Avx512.is_supported() {
            let iters = 20_000_000u64;
            let t = Instant::now();
            // SAFETY: AVX-512F checked above.
            black_box(unsafe { fma_loop_avx512(iters) });
            return (iters * 16 * 16 * 2) as f64 / t.elapsed().as_secs_f64() / 1e9;
        }
        if Isa::Avx2.is_supported() {
            let iters = 20_000_000u64;
            let t = Instant::now();
            // SAFETY: AVX2 and FMA checked above.
            black_box(unsafe { fma_loop_avx2(iters) });
            return (iters * 16 * 8 * 2) as f64 / t.elapsed().as_secs_f64() / 1e9;
        }
    }
    f64::NAN
}

/// 16 independent 256-bit FMA chains (the AVX2 peak, as [`fma_loop_avx512`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn fma_loop_avx2(iters: u64) -> f32 {
    use core::arch::x86_64::*;
    let mut acc = [_mm256_set1_ps(1.0); 16];
    let m = _mm256_set1_ps(0.999_999);
    let a = _mm256_set1_ps(1e-7);
    for _ in 0..iters {
        for v in &mut acc {
            *v = _mm256_fmadd_ps(*v, m, a);
        }
    }
    let mut s = _mm256_setzero_ps();
    for v in acc {
        s = _mm256_add_ps(s, v);
    }
    let mut lanes = [0.0f32; 8];
    // SAFETY: `lanes` holds the 8 floats stored.
    unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), s) };
    lanes.iter().sum()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
unsafe fn fma_loop_avx512(iters: u64) -> f32 {
    use core::arch::x86_64::*;
    let mut acc = [_mm512_set1_ps(1.0); 16];
    let m = _mm512_set1_ps(0.999_999);
    let a = _mm512_set1_ps(1e-7);
    for _ in 0..iters {
        for v in &mut acc {
            *v = _mm512_fmadd_ps(*v, m, a);
        }
    }
    let mut s = _mm512_setzero_ps();
    for v in acc {
        s = _mm512_add_ps(s, v);
    }
    _mm512_reduce_add_ps(s)
}

/// Read bandwidth (GB/s) over a buffer of `bytes`, read again and again:
/// the fastest of several read loops (512-bit and 256-bit loads, 4 to 16
/// accumulators, plain adds or FMAs as the kernels use them), so the bound
/// is what this CPU's loads allow rather than one loop's shape. A kernel
/// that still beats it is reported after the table.
fn read_bandwidth(bytes: usize) -> f64 {
    let buf: Vec<f32> = (0..bytes.next_multiple_of(512) / 4).map(|i| i as f32).collect();
    let reps = (2_000_000_000 / bytes).max(10);
    let measure = |read: &dyn Fn(&[f32]) -> f32| {
        black_box(read(black_box(&buf)));
        let t = Instant::now();
        for _ in 0..reps {
            black_box(read(black_box(&buf)));
        }
        (buf.len() * 4 * reps) as f64 / t.elapsed().as_secs_f64() / 1e9
    };
    // f64::max skips the NaN: the first measurement becomes the best.
    let mut best = f64::NAN;
    #[cfg(target_arch = "x86_64")]
    {
        let mut keep = |gbps: f64| best = best.max(gbps);
        // Every AVX-512 or AVX2 CPU this targets has FMA; the loops need it
        // for their FMA form.
        if is_x86_feature_detected!("fma") && Isa::Avx512.is_supported() {
            // SAFETY (each closure): AVX-512F and FMA checked above.
            keep(measure(&|b| unsafe { read_avx512::<4, false>(b) }));
            keep(measure(&|b| unsafe { read_avx512::<8, false>(b) }));
            keep(measure(&|b| unsafe { read_avx512::<16, false>(b) }));
            keep(measure(&|b| unsafe { read_avx512::<8, true>(b) }));
        }
        if is_x86_feature_detected!("fma") && is_x86_feature_detected!("avx2") {
            // SAFETY (each closure): AVX2 and FMA checked above.
            keep(measure(&|b| unsafe { read_avx2::<8, false>(b) }));
            keep(measure(&|b| unsafe { read_avx2::<16, false>(b) }));
            keep(measure(&|b| unsafe { read_avx2::<8, true>(b) }));
        }
    }
    best
}

/// Reads `b` with 512-bit loads into `A` accumulators: added, or (`FMA`,
/// the kernels' shape) fed to an FMA with a broadcast input.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
unsafe fn read_avx512<const A: usize, const FMA: bool>(b: &[f32]) -> f32 {
    use core::arch::x86_64::*;
    let mut acc = [_mm512_setzero_ps(); A];
    let x = _mm512_set1_ps(0.5);
    for c in b.chunks_exact(16 * A) {
        for (k, a) in acc.iter_mut().enumerate() {
            // SAFETY: `c` holds 16 * A floats, lane group k reads 16 of them.
            let w = unsafe { _mm512_loadu_ps(c.as_ptr().add(16 * k)) };
            *a = if FMA { _mm512_fmadd_ps(w, x, *a) } else { _mm512_add_ps(*a, w) };
        }
    }
    let mut s = _mm512_setzero_ps();
    for a in acc {
        s = _mm512_add_ps(s, a);
    }
    _mm512_reduce_add_ps(s)
}

/// [`read_avx512`] with 256-bit loads.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn read_avx2<const A: usize, const FMA: bool>(b: &[f32]) -> f32 {
    use core::arch::x86_64::*;
    let mut acc = [_mm256_setzero_ps(); A];
    let x = _mm256_set1_ps(0.5);
    for c in b.chunks_exact(8 * A) {
        for (k, a) in acc.iter_mut().enumerate() {
            // SAFETY: `c` holds 8 * A floats, lane group k reads 8 of them.
            let w = unsafe { _mm256_loadu_ps(c.as_ptr().add(8 * k)) };
            *a = if FMA { _mm256_fmadd_ps(w, x, *a) } else { _mm256_add_ps(*a, w) };
        }
    }
    let mut s = _mm256_setzero_ps();
    for a in acc {
        s = _mm256_add_ps(s, a);
    }
    let mut lanes = [0.0f32; 8];
    // SAFETY: `lanes` holds 8 floats.
    unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), s) };
    lanes.iter().sum()
}

/// An untrained model in the file form `precision` loads (bf16 packs an
/// f32 file).
fn model(role: Role, precision: Precision, seed: u64) -> Model {
    let net = DenseMlp::random(&role.dims(), seed);
    let weights = match precision {
        Precision::Int8 => Weights::Int8(QuantizedMlp::quantize(&net)),
        Precision::F32 | Precision::Bf16 => Weights::F32(net),
    };
    Model { meta: ModelMeta::contract(role, "bench: random init"), weights }
}

fn network(role: Role, precision: Precision, seed: u64) -> PolicyNetwork {
    PolicyNetwork::with_precision(&model(role, precision, seed), role, precision).expect("contract model")
}

fn observation() -> Observation {
    build_observation(&RobotState::standing(), &[0.1; 12], &[1.2, -0.4, -0.25])
}

struct Row {
    case: String,
    warm: Stats,
    cold: Option<Stats>,
    bound_ns: f64,
}

fn main() {
    #[cfg(feature = "peers")]
    // SAFETY: first thing in main, before any other thread exists (it sets
    // an environment variable).
    unsafe {
        peers::candle_single_thread();
    }
    let isa = Isa::detect();
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap_or("").trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    println!("# Inference latency, batch 1\n");
    println!(
        "CPU: {cpu}; kernels: f32 {isa}, int8 {}, bf16 {}",
        MlpInt8::new(&QuantizedMlp::quantize(&DenseMlp::random(&Role::Approach.dims(), 1))).isa(),
        if scoop_toss::mlp::bf16::has_avx512_bf16() { "avx512-bf16" } else { "portable" }
    );

    let expert_f32 = MlpF32::new(&DenseMlp::random(&Role::Approach.dims(), 1));
    let f32_bytes = expert_f32.weight_bytes();
    let int8_bytes = network(Role::Approach, Precision::Int8, 1).weight_bytes();
    let bf16_bytes = network(Role::Approach, Precision::Bf16, 1).weight_bytes();
    let gflops = peak_gflops();
    let bw = read_bandwidth(f32_bytes);
    let bw8 = read_bandwidth(int8_bytes.next_multiple_of(256));
    let bw16 = read_bandwidth(bf16_bytes.next_multiple_of(512));
    let macs = DenseMlp::random(&Role::Approach.dims(), 1).macs();
    let flop_ns = 2.0 * macs as f64 / gflops;
    println!(
        "Limits measured now: FMA peak {gflops:.0} GFLOP/s -> FLOP bound {flop_ns:.0} ns per expert ({macs} MACs); \
         read bandwidth over {} KB {bw:.0} GB/s -> f32 bound {:.0} ns; over {} KB {bw8:.0} GB/s -> int8 bound {:.0} ns; \
         over {} KB {bw16:.0} GB/s -> bf16 bound {:.0} ns\n",
        f32_bytes / 1024,
        f32_bytes as f64 / bw,
        int8_bytes / 1024,
        int8_bytes as f64 / bw8,
        bf16_bytes / 1024,
        bf16_bytes as f64 / bw16,
    );

    let obs = observation();
    let mut rows = Vec::new();
    for precision in [Precision::F32, Precision::Int8, Precision::Bf16] {
        let p = precision.name();
        let (bytes, gbps) = match precision {
            Precision::F32 => (f32_bytes, bw),
            Precision::Int8 => (int8_bytes, bw8),
            Precision::Bf16 => (bf16_bytes, bw16),
        };
        for role in [Role::Approach, Role::Meta] {
            let mut net = network(role, precision, 2);
            let mut out = [0.0f32; 12];
            let n = role.out_dim();
            let warm = time(WARM, &mut net, |_| (), |net| net.run(black_box(&obs), &mut out[..n]));
            let cold =
                time(COLD, &mut net, |net| net.flush_from_cache(), |net| net.run(black_box(&obs), &mut out[..n]));
            // The FLOP bound binds f32 only (VNNI does 4x and vdpbf16ps 2x
            // the MACs of an FMA).
            let bound = match precision {
                Precision::F32 => (net.weight_bytes() as f64 / gbps).max(flop_ns),
                _ => net.weight_bytes() as f64 / gbps,
            };
            rows.push(Row { case: format!("{} {p}", role.name()), warm, cold: Some(cold), bound_ns: bound });
        }
        let mut policy = HierarchicalPolicy::with_precision(
            &model(Role::Meta, precision, 1),
            &model(Role::Approach, precision, 2),
            &model(Role::ScoopToss, precision, 3),
            precision,
        )
        .unwrap();
        let state = RobotState::standing();
        let tick = |policy: &mut HierarchicalPolicy| {
            let o = build_observation(black_box(&state), &[0.0; 12], black_box(&[1.0, 0.2, -0.3]));
            black_box(policy.step(&o, Selection::Meta));
        };
        let warm = time(WARM, &mut policy, |_| (), tick);
        let cold = time(COLD, &mut policy, |p| p.flush_from_cache(), tick);
        rows.push(Row {
            case: format!("tick {p} (obs + meta + expert)"),
            warm,
            cold: Some(cold),
            bound_ns: 2.0 * bytes as f64 / gbps,
        });
    }
    for weight_digits in [&[][..], &[2], &[0, 1, 2, 3]] {
        // The shipped scoop_toss's int8 form: its third layer's input in
        // two digits as well (`QuantizedLayer::two_digit_input`); then that
        // layer's weights too (`QuantizedLayer::weight_residual`).
        let f = DenseMlp::random(&Role::Approach.dims(), 2);
        let mut q = QuantizedMlp::quantize(&f);
        q.layers[2].two_digit_input = true;
        for &k in weight_digits {
            q.layers[k].add_weight_residual(&f.layers[k]);
        }
        let m = Model { meta: ModelMeta::contract(Role::ScoopToss, "bench: random init"), weights: Weights::Int8(q) };
        let mut net = PolicyNetwork::with_precision(&m, Role::ScoopToss, Precision::Int8).expect("contract model");
        let mut out = [0.0f32; 12];
        let warm = time(WARM, &mut net, |_| (), |net| net.run(black_box(&obs), &mut out));
        let cold = time(COLD, &mut net, |net| net.flush_from_cache(), |net| net.run(black_box(&obs), &mut out));
        let bound_ns = net.weight_bytes() as f64 / bw8;
        rows.push(Row {
            case: format!("scoop_toss int8, inputs 0 and 2 in two digits, weights of layers {weight_digits:?}"),
            warm,
            cold: Some(cold),
            bound_ns,
        });
    }
    for alt in Isa::supported().into_iter().filter(|&i| i != isa && i != Isa::Avx512Vnni) {
        let net = MlpF32::with_isa(&DenseMlp::random(&Role::Approach.dims(), 1), alt).unwrap();
        let (mut s, mut out, x) = (net.scratch(), [0.0f32; 12], [0.3f32; 49]);
        let warm = time(WARM / 4, &mut s, |_| (), |s| net.forward(black_box(&x), s, &mut out));
        rows.push(Row { case: format!("approach f32 on {alt}"), warm, cold: None, bound_ns: f32_bytes as f64 / bw });
    }
    let int8_isa = MlpInt8::new(&QuantizedMlp::quantize(&DenseMlp::random(&Role::Approach.dims(), 1))).isa();
    for alt in [Isa::Portable, Isa::Avx2].into_iter().filter(|&i| i.is_supported() && i != int8_isa) {
        let net =
            MlpInt8::with_isa(&QuantizedMlp::quantize(&DenseMlp::random(&Role::Approach.dims(), 1)), alt).unwrap();
        let (mut s, mut out, x) = (net.scratch(), [0.0f32; 12], [0.3f32; 49]);
        let warm = time(WARM / 4, &mut s, |_| (), |s| net.forward(black_box(&x), s, &mut out));
        rows.push(Row { case: format!("approach int8 on {alt}"), warm, cold: None, bound_ns: int8_bytes as f64 / bw8 });
    }
    #[cfg(feature = "peers")]
    let peer_rows = peer_rows(&obs);
    #[cfg(not(feature = "peers"))]
    let peer_rows: Vec<Row> = Vec::new();

    println!("| case | warm median ns | warm p99 ns | cold median ns | cold p99 ns | bound ns | warm / bound |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    for r in rows.iter().chain(&peer_rows) {
        let (cm, cp) =
            r.cold.map_or(("-".into(), "-".into()), |c| (format!("{:.0}", c.median_ns), format!("{:.0}", c.p99_ns)));
        println!(
            "| {} | {:.0} | {:.0} | {cm} | {cp} | {:.0} | {:.2} |",
            r.case,
            r.warm.median_ns,
            r.warm.p99_ns,
            r.bound_ns,
            r.warm.median_ns / r.bound_ns
        );
    }
    // The check that makes the column mean what it says: none of our
    // kernels may run faster than the bound (peers have none).
    let beaten: Vec<String> = rows
        .iter()
        .filter(|r| r.warm.median_ns < r.bound_ns)
        .map(|r| format!("{} ({:.2})", r.case, r.warm.median_ns / r.bound_ns))
        .collect();
    if rows.iter().all(|r| r.bound_ns.is_nan()) {
        println!("\nNo read loop runs on this CPU (no AVX2 or AVX-512), so there is no bound to check.");
    } else if beaten.is_empty() {
        println!("\nEvery kernel's warm median is at or above its bound (the bound holds on this CPU).");
    } else {
        println!(
            "\nWARNING: faster than the read probe, so the bound does not hold on this CPU: {}",
            beaten.join(", ")
        );
    }
    let find = |name: &str| rows.iter().chain(&peer_rows).find(|r| r.case.starts_with(name)).map(|r| r.warm.median_ns);
    if let (Some(f), Some(q), Some(h)) = (find("tick f32"), find("tick int8"), find("tick bf16")) {
        println!("\nTick, warm median: f32 {f:.0} ns, int8 {q:.0} ns, bf16 {h:.0} ns.");
        for peer in ["tract", "candle"] {
            if let Some(p) = find(&format!("tick {peer}")) {
                println!("{peer} tick / ours: f32 {:.1}x, int8 {:.1}x, bf16 {:.1}x", p / f, p / q, p / h);
            }
        }
    }
}

#[cfg(feature = "peers")]
fn peer_rows(obs: &Observation) -> Vec<Row> {
    let meta = DenseMlp::random(&Role::Meta.dims(), 1);
    let expert = DenseMlp::random(&Role::Approach.dims(), 2);
    let mut input = [0.0f32; 49];
    ModelMeta::contract(Role::Approach, "").obs.apply(obs, &mut input);
    let mut rows = Vec::new();
    let (mut o12, mut o2) = ([0.0f32; 12], [0.0f32; 2]);
    let (tm, te) = (peers::TractMlp::new(&meta).unwrap(), peers::TractMlp::new(&expert).unwrap());
    let warm = time(WARM / 4, &mut o12, |_| (), |o| te.forward(black_box(&input), o));
    rows.push(Row { case: "approach tract".into(), warm, cold: None, bound_ns: f64::NAN });
    let warm = time(
        WARM / 4,
        &mut (),
        |_| (),
        |_| {
            tm.forward(black_box(&input), &mut o2);
            te.forward(black_box(&input), &mut o12);
        },
    );
    rows.push(Row { case: "tick tract (meta + expert)".into(), warm, cold: None, bound_ns: f64::NAN });
    let (cm, ce) = (peers::CandleMlp::new(&meta).unwrap(), peers::CandleMlp::new(&expert).unwrap());
    let warm = time(WARM / 4, &mut o12, |_| (), |o| ce.forward(black_box(&input), o));
    rows.push(Row { case: "approach candle".into(), warm, cold: None, bound_ns: f64::NAN });
    let warm = time(
        WARM / 4,
        &mut (),
        |_| (),
        |_| {
            cm.forward(black_box(&input), &mut o2);
            ce.forward(black_box(&input), &mut o12);
        },
    );
    rows.push(Row { case: "tick candle (meta + expert)".into(), warm, cold: None, bound_ns: f64::NAN });
    rows
}
