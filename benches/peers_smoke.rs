//! Smoke test of the peer engine wrappers (tract, candle): agreement with the
//! f64 reference on random inputs, then batch-1 latency (median, p99) and
//! heap allocations per call.
//!
//! `cargo bench --features peers --bench peers_smoke`. candle runs on one
//! thread unless `RAYON_NUM_THREADS` is set (see `peers/mod.rs`).

#[path = "peers/mod.rs"]
mod peers;

use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use scoop_toss::mlp::DenseMlp;
use scoop_toss::model::Role;

use peers::{CandleMlp, TractMlp};

/// Counts every allocation (and reallocation) made by the process.
struct CountingAlloc;

static ALLOCS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards every call to `System` unchanged; the counter is a side
// effect only.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

const CHECK_INPUTS: usize = 100;
const WARMUP: usize = 200;
const TIMED: usize = 2000;
const TOLERANCE: f32 = 1e-4;

type Forward<'a> = &'a dyn Fn(&[f32], &mut [f32]);

fn main() {
    // SAFETY: first thing in main, before any thread is spawned.
    let candle_threads = unsafe { peers::candle_single_thread() };
    println!(
        "candle matmul threads: {candle_threads} (RAYON_NUM_THREADS={})",
        std::env::var("RAYON_NUM_THREADS").unwrap_or_default()
    );

    for dims in [&Role::Approach.dims()[..], &Role::Meta.dims()] {
        let net = DenseMlp::random(dims, 1);
        let tract = TractMlp::new(&net).expect("tract model");
        let candle = CandleMlp::new(&net).expect("candle model");

        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let normal = Normal::new(0.0f32, 1.0).expect("finite std");
        let inputs: Vec<Vec<f32>> =
            (0..CHECK_INPUTS).map(|_| (0..net.in_dim()).map(|_| normal.sample(&mut rng)).collect()).collect();
        let refs: Vec<Vec<f32>> = inputs.iter().map(|x| net.forward_reference(x)).collect();

        let engines: [(&str, Forward); 2] =
            [("tract", &|x, y| tract.forward(x, y)), ("candle", &|x, y| candle.forward(x, y))];
        println!("net {dims:?}");
        for (name, forward) in engines {
            let mut out = vec![0.0f32; net.out_dim()];
            let mut max_err = 0.0f32;
            for (x, r) in inputs.iter().zip(&refs) {
                forward(x, &mut out);
                let err = out.iter().zip(r).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
                max_err = max_err.max(if err.is_nan() { f32::INFINITY } else { err });
            }
            assert!(max_err < TOLERANCE, "{name} {dims:?}: max abs error {max_err:e} >= {TOLERANCE:e}");

            for k in 0..WARMUP {
                forward(black_box(&inputs[k % CHECK_INPUTS]), black_box(&mut out));
            }
            let mut ns = Vec::with_capacity(TIMED);
            let allocs_before = ALLOCS.load(Ordering::Relaxed);
            for k in 0..TIMED {
                let x = &inputs[k % CHECK_INPUTS];
                let t0 = Instant::now();
                forward(black_box(x), black_box(&mut out));
                ns.push(t0.elapsed().as_nanos() as u64);
            }
            let allocs = ALLOCS.load(Ordering::Relaxed) - allocs_before;
            ns.sort_unstable();
            let median = ns[TIMED / 2];
            let p99 = ns[(TIMED * 99).div_ceil(100) - 1];
            println!(
                "  {name:>6}: max abs err {max_err:.2e}, median {median} ns, p99 {p99} ns, {:.1} allocs/call",
                allocs as f64 / TIMED as f64
            );
        }
    }
}
