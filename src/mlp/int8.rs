//! int8 inference: per-output-channel symmetric int8 weights, activations
//! quantized per layer and per call to u8 with a zero point, i32
//! accumulation, f32 bias, dequantization and ELU.
//!
//! The network input gets two u8 digits: the first over its range as every
//! layer's, the second its rounding residual at 1/127 of that step, each
//! through the same integer dot product (a hidden layer's input can get
//! them too, [`QuantizedLayer::two_digit_input`]). One u8 range shared by all 49
//! inputs is set by the largest of them (previous actions of 4-5, joint
//! speeds), so one step is about 4 cm of the object's position, coarser
//! than the offsets a scoop adapts to: a scoop_toss clone loaded 133 of 200
//! cubes within 2 cm with one digit where its f32 network loaded 179
//! (`sim/examples/demo_start_loads.rs`). The second digit costs one more
//! pass over the first layer's 12 KB of weights. In the shipped scoop_toss
//! clone one of the 128 activations feeding the third layer spans a range
//! that leaves the rest a few steps: rounding that input alone made 0.0135
//! of the 0.0157 mean action error, and a joint off by more than 0.1 on 23%
//! of hand-over steps (`sim/examples/precision_error.rs`), so that layer
//! gets the second digit too.
//!
//! A layer's weights can get a second digit as well
//! ([`QuantizedLayer::weight_residual`]): per output channel one scale
//! covers the row's largest weight, so a row with a few large weights
//! leaves the rest a few steps. DART refits of the scoop_toss clone grew
//! such rows in the third layer; their int8 files put a joint off by more
//! than 0.1 on 6.9% of hand-over steps against 1.0% for the shipped file,
//! 5.7% from the weights' rounding alone (`sim/examples/precision_error.rs`,
//! `models/checkpoints/scoop_toss_dart_latency`). With a second digit in
//! layer 2 that share fell to 0.9%, and the refit's int8 file loaded 590
//! cubes in the main job where the one-digit file loaded 377 (f32 650).
//! The shipped scoop_toss has the second digit in every layer.
//!
//! Per layer, with input `x` (f32) and weights `W[o][i] ~ s_w[o] * q[o][i]`:
//! `x[i] ~ s_x * (xq[i] - z)` with `s_x = (max(x,0) - min(x,0)) / 255`, so
//! `y[o] = s_x * s_w[o] * (sum_i xq[i] q[o][i] - z * sum_i q[o][i]) + b[o]`.
//! Dynamic (per call) activation ranges need no calibration set and cannot be
//! out of range for inputs the calibration never saw. The u8 x i8 product is
//! exactly what AVX512-VNNI `vpdpbusd` computes, 64 MACs per instruction.
//! Without VNNI, AVX2 widens both to i16 for `vpmaddwd` (16 MACs per
//! instruction, plus the widening).
//!
//! Packed weights: one 64-byte line holds, for 16 outputs (a block), the 4
//! weights of 4 consecutive inputs (a group), the operand layout of
//! `vpdpbusd` against 4 input bytes broadcast to every lane. The kernel works
//! on runs of 8 blocks (then 4, then 1); within a run the lines are ordered
//! `[group][block]`, so a layer's weights are read as one sequential stream
//! (eight interleaved streams defeated the prefetcher: the weights do not
//! fit L1 and come from L2 on every call).

use super::cpu::Isa;
use super::elu::elu_coarse_in_place;
use super::f32_kernel::UnsupportedIsa;
use super::{Activation, DenseLayer, DenseMlp, Scratch};

/// One quantized layer in plain form (the model file's representation).
#[derive(Clone, Debug, PartialEq)]
pub struct QuantizedLayer {
    /// Input width.
    pub in_dim: usize,
    /// Output width.
    pub out_dim: usize,
    /// `out_dim * in_dim` int8 weights, row-major `[out][in]`, in -127..=127.
    pub weight: Vec<i8>,
    /// Per-output-channel scale: `W[o][i] ~ scale[o] * weight[o][i]`.
    pub scale: Vec<f32>,
    /// `out_dim` f32 biases.
    pub bias: Vec<f32>,
    /// The layer's input goes through the dot product as two u8 digits,
    /// the second its rounding residual at 1/127 of the first's step (see
    /// the module docs): always for the network input, for a hidden layer
    /// where one wide activation leaves the others a few steps.
    pub two_digit_input: bool,
    /// The weights' second digit, where the layer has one: `out_dim *
    /// in_dim` int8 rounding residuals of `weight` at 1/127 of its step, so
    /// `W[o][i] ~ scale[o] * (weight[o][i] + weight_residual[o][i] / 127)`.
    /// For a layer whose rows hold a few weights far larger than the rest
    /// (see the module docs); it costs one more pass over the layer.
    pub weight_residual: Option<Vec<i8>>,
}

impl QuantizedLayer {
    /// Symmetric per-output-channel quantization of an f32 layer.
    pub fn quantize(l: &DenseLayer) -> Self {
        let mut weight = Vec::with_capacity(l.weight.len());
        let mut scale = Vec::with_capacity(l.out_dim);
        for row in l.weight.chunks_exact(l.in_dim) {
            let max = row.iter().fold(0.0f32, |m, w| m.max(w.abs()));
            let s = if max > 0.0 { max / 127.0 } else { 1.0 };
            weight.extend(row.iter().map(|w| (w / s).round_ties_even().clamp(-127.0, 127.0) as i8));
            scale.push(s);
        }
        Self {
            in_dim: l.in_dim,
            out_dim: l.out_dim,
            weight,
            scale,
            bias: l.bias.clone(),
            two_digit_input: false,
            weight_residual: None,
        }
    }

    /// Adds the weights' second digit: what rounding `l` (the f32 layer
    /// these weights were quantized from) to `weight` left, at 1/127 of
    /// a step. The residual is within half a step, so it fits in +-64.
    pub fn add_weight_residual(&mut self, l: &DenseLayer) {
        let residual = l
            .weight
            .chunks_exact(self.in_dim)
            .zip(self.weight.chunks_exact(self.in_dim))
            .zip(&self.scale)
            .flat_map(|((row, q), &s)| {
                row.iter().zip(q).map(move |(&w, &q)| {
                    ((w / s - q as f32) * RESIDUAL_STEPS).round_ties_even().clamp(-127.0, 127.0) as i8
                })
            })
            .collect();
        self.weight_residual = Some(residual);
    }

    /// The f32 layer these int8 weights stand for.
    pub fn dequantize(&self) -> DenseLayer {
        let residual = |n: usize| self.weight_residual.as_ref().map_or(0.0, |r| r[n] as f32 / RESIDUAL_STEPS);
        let weight = (0..self.weight.len())
            .map(|n| (self.weight[n] as f32 + residual(n)) * self.scale[n / self.in_dim])
            .collect();
        DenseLayer { in_dim: self.in_dim, out_dim: self.out_dim, weight, bias: self.bias.clone() }
    }
}

/// A quantized MLP in plain form.
#[derive(Clone, Debug, PartialEq)]
pub struct QuantizedMlp {
    /// Layers, input first.
    pub layers: Vec<QuantizedLayer>,
    /// Activation between layers.
    pub activation: Activation,
}

impl QuantizedMlp {
    /// Quantizes every layer of `net`; the network input gets two digits,
    /// the hidden layers' inputs one.
    pub fn quantize(net: &DenseMlp) -> Self {
        let mut layers: Vec<QuantizedLayer> = net.layers.iter().map(QuantizedLayer::quantize).collect();
        if let Some(first) = layers.first_mut() {
            first.two_digit_input = true;
        }
        Self { layers, activation: net.activation }
    }

    /// Per layer, how many u8 digits its input goes through the dot
    /// product as (1 or 2, [`QuantizedLayer::two_digit_input`]).
    pub fn input_digits(&self) -> Vec<u8> {
        self.layers.iter().map(|l| 1 + l.two_digit_input as u8).collect()
    }

    /// Per layer, how many int8 digits its weights have (1 or 2,
    /// [`QuantizedLayer::weight_residual`]).
    pub fn weight_digits(&self) -> Vec<u8> {
        self.layers.iter().map(|l| 1 + l.weight_residual.is_some() as u8).collect()
    }

    /// The f32 network of the dequantized weights.
    pub fn dequantize(&self) -> DenseMlp {
        DenseMlp { layers: self.layers.iter().map(QuantizedLayer::dequantize).collect(), activation: self.activation }
    }
}

/// 64-byte aligned line of packed int8 weights.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Line([i8; 64]);

#[derive(Clone, Debug)]
struct PackedLayer {
    in_dim: usize,
    /// Input rounded up to a multiple of 4.
    in_pad: usize,
    out_dim: usize,
    /// Output rounded up to a multiple of 16.
    out_pad: usize,
    /// `out_pad / 16 * in_pad / 4` lines, in [`line_index`] order.
    weight: Vec<Line>,
    /// `sum_i q[o][i]`, for the zero-point correction.
    weight_sum: Vec<i32>,
    scale: Vec<f32>,
    bias: Vec<f32>,
    two_digit: bool,
    /// The weights' second digit packed as `weight`, and its sums.
    residual: Option<(Vec<Line>, Vec<i32>)>,
}

impl PackedLayer {
    fn pack(l: &QuantizedLayer) -> Self {
        let in_pad = l.in_dim.next_multiple_of(4);
        let out_pad = l.out_dim.next_multiple_of(16);
        let (weight, weight_sum) = pack_weights(l.in_dim, l.out_dim, &l.weight);
        let residual = l.weight_residual.as_ref().map(|r| pack_weights(l.in_dim, l.out_dim, r));
        let mut scale = vec![0.0; out_pad];
        scale[..l.out_dim].copy_from_slice(&l.scale);
        let mut bias = vec![0.0; out_pad];
        bias[..l.out_dim].copy_from_slice(&l.bias);
        Self {
            in_dim: l.in_dim,
            in_pad,
            out_dim: l.out_dim,
            out_pad,
            weight,
            weight_sum,
            scale,
            bias,
            two_digit: l.two_digit_input,
            residual,
        }
    }
}

/// `out_dim x in_dim` int8 weights (row-major) in [`line_index`] order,
/// with each output's sum for the zero-point correction.
fn pack_weights(in_dim: usize, out_dim: usize, w: &[i8]) -> (Vec<Line>, Vec<i32>) {
    let in_pad = in_dim.next_multiple_of(4);
    let out_pad = out_dim.next_multiple_of(16);
    let groups = in_pad / 4;
    let mut lines = vec![Line([0; 64]); out_pad / 16 * groups];
    let mut sum = vec![0i32; out_pad];
    for o in 0..out_dim {
        for i in 0..in_dim {
            let q = w[o * in_dim + i];
            lines[line_index(out_pad / 16, groups, o / 16, i / 4)].0[(o % 16) * 4 + i % 4] = q;
            sum[o] += q as i32;
        }
    }
    (lines, sum)
}

/// The runs of blocks the kernel processes together: `(first block, run
/// length)`, runs of 8, then 4, then 1.
fn block_runs(blocks: usize) -> impl Iterator<Item = (usize, usize)> {
    let eights = blocks / 8;
    let fours = (blocks - 8 * eights) / 4;
    let ones = blocks - 8 * eights - 4 * fours;
    let runs =
        core::iter::repeat_n(8, eights).chain(core::iter::repeat_n(4, fours)).chain(core::iter::repeat_n(1, ones));
    runs.scan(0, |start, u| {
        let r = (*start, u);
        *start += u;
        Some(r)
    })
}

/// Position of the line of block `blk`, group `g` in a layer of `blocks`
/// blocks and `groups` groups: runs in order, `[group][block in run]`
/// within a run.
fn line_index(blocks: usize, groups: usize, blk: usize, g: usize) -> usize {
    let (start, u) = block_runs(blocks).find(|&(s, u)| blk < s + u).expect("block inside the layer");
    start * groups + g * u + (blk - start)
}

/// An int8 MLP ready for batch-1 inference.
#[derive(Clone, Debug)]
pub struct MlpInt8 {
    layers: Vec<PackedLayer>,
    activation: Activation,
    isa: Isa,
}

impl MlpInt8 {
    /// Packs `net` for the best path on this CPU (VNNI, else AVX2, else
    /// portable).
    pub fn new(net: &QuantizedMlp) -> Self {
        Self::with_isa(net, Isa::detect()).expect("detected ISA is supported")
    }

    /// Packs `net` for a given path: `Avx512Vnni` (`vpdpbusd`), `Avx2`
    /// (`vpmaddwd`; `Avx512` without VNNI maps to it) or `Portable`. All
    /// give the same bits.
    pub fn with_isa(net: &QuantizedMlp, isa: Isa) -> Result<Self, UnsupportedIsa> {
        if !isa.is_supported() {
            return Err(UnsupportedIsa(isa));
        }
        let isa = if isa == Isa::Avx512 { Isa::Avx2 } else { isa };
        Ok(Self { layers: net.layers.iter().map(PackedLayer::pack).collect(), activation: net.activation, isa })
    }

    /// The ISA the integer kernels run on.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Input width.
    pub fn in_dim(&self) -> usize {
        self.layers[0].in_dim
    }

    /// Output width.
    pub fn out_dim(&self) -> usize {
        self.layers[self.layers.len() - 1].out_dim
    }

    /// Bytes of packed weights, scales, sums and biases a forward reads.
    pub fn weight_bytes(&self) -> usize {
        self.layers
            .iter()
            .map(|l| {
                let residual = l.residual.as_ref().map_or(0, |(w, _)| w.len() * 64 + l.out_pad * 4);
                l.weight.len() * 64 + l.out_pad * 12 + residual
            })
            .sum()
    }

    /// Evicts this network's weights from the CPU caches (benchmarks: the
    /// cold-cache case).
    pub fn flush_from_cache(&self) {
        use super::cpu::{as_bytes, flush_from_cache};
        for l in &self.layers {
            flush_from_cache(as_bytes(&l.weight));
            flush_from_cache(as_bytes(&l.weight_sum));
            flush_from_cache(as_bytes(&l.scale));
            flush_from_cache(as_bytes(&l.bias));
            if let Some((w, sum)) = &l.residual {
                flush_from_cache(as_bytes(w));
                flush_from_cache(as_bytes(sum));
            }
        }
    }

    /// Scratch buffers sized for this network.
    pub fn scratch(&self) -> Scratch {
        Scratch::with_width(self.width())
    }

    /// Widest buffer a forward uses (an input's two digits side by side).
    fn width(&self) -> usize {
        self.layers.iter().map(|l| l.out_pad.max(if l.two_digit { 2 } else { 1 } * l.in_pad)).fold(0, usize::max)
    }

    /// Runs the network on `input`, writing `out_dim` values to `out`.
    /// Allocates nothing.
    ///
    /// # Panics
    /// If a buffer is smaller than the network needs (checked once per call).
    pub fn forward(&self, input: &[f32], scratch: &mut Scratch, out: &mut [f32]) {
        assert!(input.len() >= self.in_dim() && out.len() >= self.out_dim(), "buffer too small");
        let need = self.width();
        assert!(scratch.a.len() >= need && scratch.q.len() >= need && scratch.acc.len() >= need, "scratch too small");
        match self.isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `with_isa` checked the CPU supports AVX512-VNNI.
            Isa::Avx512Vnni => unsafe { forward_vnni(self, input, scratch, out) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `with_isa` checked the CPU supports AVX2 and FMA.
            Isa::Avx2 => unsafe { forward_avx2(self, input, scratch, out) },
            _ => forward_generic(self, input, scratch, out, dot_run_portable),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vnni,avx2,fma")]
unsafe fn forward_vnni(net: &MlpInt8, input: &[f32], scratch: &mut Scratch, out: &mut [f32]) {
    forward_generic(net, input, scratch, out, |l, w, xq, run, acc| {
        // SAFETY: this function only runs where VNNI is supported, and the
        // packed layer and buffers have the sizes `dot_run_vnni` reads.
        unsafe { dot_run_vnni(l, w, xq, run, acc) }
    })
}

/// The int8 network on AVX2: the dot products through `vpmaddwd`
/// ([`dot_run_avx2`]), the float stages compiled for AVX2. Integer sums
/// are exact and the float stages are plain mul/add (never fused), so the
/// bits are the portable path's.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn forward_avx2(net: &MlpInt8, input: &[f32], scratch: &mut Scratch, out: &mut [f32]) {
    forward_generic(net, input, scratch, out, |l, w, xq, run, acc| {
        // SAFETY: this function only runs where AVX2 is supported, and the
        // packed layer and buffers have the sizes `dot_run_avx2` reads.
        unsafe { dot_run_avx2(l, w, xq, run, acc) }
    })
}

/// Integer dot products of one run of blocks with AVX2, which has no u8 x
/// i8 -> i32 dot product (`vpmaddubsw` saturates at i16): each line's 64
/// weights are widened to i16 and multiplied against the group's 4 inputs,
/// also widened, by `vpmaddwd` (pairs summed exactly into i32); the two
/// pair sums of each output are added once, after the last group.
///
/// # Safety
/// The CPU must support AVX2; `run` is one of the layer's [`block_runs`],
/// `weight` holds the layer's lines, `xq` holds `in_pad` bytes and `acc`
/// `16 * run.1` values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn dot_run_avx2(l: &PackedLayer, weight: &[Line], xq: &[u8], run: (usize, usize), acc: &mut [i32]) {
    let (w, groups) = run_lines(l, weight, xq, run, acc);
    // SAFETY: `run_lines` gives the run's first line; the caller's
    // guarantees cover the rest.
    unsafe {
        match run.1 {
            8 => avx2_blocks::<8>(w, xq.as_ptr(), groups, acc.as_mut_ptr()),
            4 => avx2_blocks::<4>(w, xq.as_ptr(), groups, acc.as_mut_ptr()),
            _ => avx2_blocks::<1>(w, xq.as_ptr(), groups, acc.as_mut_ptr()),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn avx2_blocks<const U: usize>(w: *const i8, xq: *const u8, groups: usize, out: *mut i32) {
    use core::arch::x86_64::*;
    // SAFETY: the caller guarantees AVX2 support and in-bounds pointers.
    unsafe {
        // Per block, four accumulators of 8 i32: outputs 4q..4q+4, each as
        // two pair sums (inputs 0+1 and 2+3 of every group).
        let mut acc = [[_mm256_setzero_si256(); 4]; U];
        for g in 0..groups {
            let x = xq.add(4 * g);
            let x4 = (*x as i64) | (*x.add(1) as i64) << 16 | (*x.add(2) as i64) << 32 | (*x.add(3) as i64) << 48;
            let xv = _mm256_set1_epi64x(x4);
            for (u, a) in acc.iter_mut().enumerate() {
                let line = w.add((g * U + u) * 64);
                for (q, a) in a.iter_mut().enumerate() {
                    let wv = _mm256_cvtepi8_epi16(_mm_load_si128(line.add(16 * q).cast()));
                    *a = _mm256_add_epi32(*a, _mm256_madd_epi16(wv, xv));
                }
            }
        }
        for (u, a) in acc.iter().enumerate() {
            // hadd gives [o0 o1 o4 o5 | o2 o3 o6 o7] per pair of
            // accumulators; the 64-bit permute puts them in order.
            for h in 0..2 {
                let r = _mm256_hadd_epi32(a[2 * h], a[2 * h + 1]);
                let r = _mm256_permute4x64_epi64(r, 0b11_01_10_00);
                _mm256_storeu_si256(out.add(16 * u + 8 * h).cast(), r);
            }
        }
    }
}

/// Running min and max of a layer's outputs in sixteen independent lanes
/// (a single running min/max is a serial chain the compiler will not
/// reorder), and whether all were finite. The lanes start at 0, so the
/// range always includes 0.
#[derive(Clone, Copy)]
struct Range {
    lo: [f32; 16],
    hi: [f32; 16],
    finite: bool,
}

impl Range {
    const ZERO: Self = Self { lo: [0.0; 16], hi: [0.0; 16], finite: true };

    /// Adds `x`: whole chunks of 16 here, a tail (only the network input
    /// has one) through [`Range::add_tail`].
    #[inline(always)]
    fn add(&mut self, x: &[f32]) {
        let (chunks, rest) = x.as_chunks::<16>();
        // Locals, not fields: through `self` the lanes stayed in memory and
        // the loop did not vectorize.
        let (mut lo, mut hi, mut finite) = (self.lo, self.hi, self.finite);
        for c in chunks {
            for j in 0..16 {
                lo[j] = if c[j] < lo[j] { c[j] } else { lo[j] };
                hi[j] = if c[j] > hi[j] { c[j] } else { hi[j] };
                finite &= c[j].is_finite();
            }
        }
        *self = Self { lo, hi, finite };
        if !rest.is_empty() {
            self.add_tail(rest);
        }
    }

    #[inline(never)]
    fn add_tail(&mut self, rest: &[f32]) {
        for (j, &v) in rest.iter().enumerate() {
            self.lo[j] = if v < self.lo[j] { v } else { self.lo[j] };
            self.hi[j] = if v > self.hi[j] { v } else { self.hi[j] };
            self.finite &= v.is_finite();
        }
    }

    /// The u8 scale and zero point of the range, or `None` if a value was
    /// NaN or infinite (the caller then reports a non-finite output rather
    /// than computing with a meaningless range).
    #[inline(always)]
    fn quantization(mut self) -> Option<(f32, f32)> {
        if !self.finite {
            return None;
        }
        // Pairwise halving: 4 dependent steps instead of a 16-long chain.
        for half in [8, 4, 2, 1] {
            for j in 0..half {
                self.lo[j] = if self.lo[j + half] < self.lo[j] { self.lo[j + half] } else { self.lo[j] };
                self.hi[j] = if self.hi[j + half] > self.hi[j] { self.hi[j + half] } else { self.hi[j] };
            }
        }
        let range = self.hi[0] - self.lo[0];
        let s = if range > 0.0 && range.is_finite() { range / 255.0 } else { 1.0 };
        let z = (-self.lo[0] * (1.0 / s)).round_ties_even().clamp(0.0, 255.0);
        Some((s, z))
    }
}

/// The float stages around the integer dot product; inlined into each ISA
/// wrapper. Every float operation is plain mul/add so all paths agree bit
/// for bit.
///
/// A layer runs as a sequence of block runs (8, 4, 1 blocks of 16 outputs):
/// each run's dot product is followed at once by its dequantization, ELU
/// and the running range of the next layer's input, so that float work
/// overlaps the weight stream of the next run instead of waiting for the
/// whole layer.
#[inline(always)]
fn forward_generic(
    net: &MlpInt8,
    input: &[f32],
    scratch: &mut Scratch,
    out: &mut [f32],
    dot_run: impl Fn(&PackedLayer, &[Line], &[u8], (usize, usize), &mut [i32]),
) {
    let Scratch { a, q, acc, .. } = scratch;
    let last = net.layers.len() - 1;
    let mut range = Range::ZERO;
    range.add(&input[..net.layers[0].in_dim]);
    for (k, l) in net.layers.iter().enumerate() {
        let x: &[f32] = if k == 0 { &input[..l.in_dim] } else { &a[..l.in_dim] };
        let Some((s_x, z)) = range.quantization() else {
            out[..net.out_dim()].fill(f32::NAN);
            return;
        };
        let (xq, xr) = q.split_at_mut(l.in_pad);
        quantize_activations(x, s_x, z, xq);
        // The input's second digit (see the module docs).
        let s_r = s_x * (1.0 / RESIDUAL_STEPS);
        if l.two_digit {
            quantize_residual(x, (s_x, z), s_r, xq, &mut xr[..l.in_pad]);
        }
        let (s_x, z) = (s_x, z as i32);
        let hidden = k < last;
        range = Range::ZERO;
        for (start, u) in block_runs(l.out_pad / 16) {
            let o = start * 16..(start + u) * 16;
            dot_run(l, &l.weight, xq, (start, u), &mut acc[o.clone()]);
            let y = &mut a[o.clone()];
            // Zipped equal-length slices: indexing here kept bounds checks in
            // the loop and stopped it vectorizing.
            let terms =
                acc[o.clone()].iter().zip(&l.weight_sum[o.clone()]).zip(&l.scale[o.clone()]).zip(&l.bias[o.clone()]);
            for (y, (((&acc, &sum), &scale), &bias)) in y.iter_mut().zip(terms) {
                *y = (acc - z * sum) as f32 * (s_x * scale) + bias;
            }
            // A second digit's product, added to the first's: `(weights,
            // their sums)` against an input digit at `(zero point, step)`.
            let add_digit = |y: &mut [f32], (w, sum): (&[Line], &[i32]), x: &[u8], (zero, step): (i32, f32)| {
                let mut acc_r = [0i32; 128];
                let acc_r = &mut acc_r[..u * 16];
                dot_run(l, w, x, (start, u), acc_r);
                let terms = acc_r.iter().zip(&sum[o.clone()]).zip(&l.scale[o.clone()]);
                for (y, ((&acc, &sum), &scale)) in y.iter_mut().zip(terms) {
                    *y += (acc - zero * sum) as f32 * (step * scale);
                }
            };
            if l.two_digit {
                add_digit(y, (&l.weight, &l.weight_sum), &xr[..l.in_pad], (RESIDUAL_ZERO, s_r));
            }
            // The weights' second digit against the input's first (its
            // product with the input's second digit is 1/127 smaller still
            // and left out).
            if let Some((w_r, sum_r)) = &l.residual {
                add_digit(y, (w_r, sum_r), xq, (z, s_x * (1.0 / RESIDUAL_STEPS)));
            }
            if hidden {
                // The padding outputs are 0 (zero weights, scale and bias),
                // and ELU(0) = 0: they leave the range as it is.
                match net.activation {
                    Activation::Elu => elu_coarse_in_place(y),
                }
                range.add(y);
            }
        }
        if !hidden {
            out[..l.out_dim].copy_from_slice(&a[..l.out_dim]);
        }
    }
}

/// Steps of a second digit (an input's or the weights') per step of the
/// first.
const RESIDUAL_STEPS: f32 = 127.0;
/// Zero point of the input's second digit.
const RESIDUAL_ZERO: i32 = 128;

/// The second digit of `x` (first digit `xq` at scale and zero point
/// `first`): its rounding residual at scale `s_r`, zero point
/// [`RESIDUAL_ZERO`], zero-filling the padding. The residual is within half a
/// step of the first digit (one step where the range's zero point rounded),
/// well inside the +-128 of `s_r` = step / 127.
#[inline(always)]
fn quantize_residual(x: &[f32], first: (f32, f32), s_r: f32, xq: &[u8], xr: &mut [u8]) {
    let (s, z) = first;
    let inv = 1.0 / s_r;
    for ((r, &v), &q) in xr.iter_mut().zip(x).zip(xq) {
        *r = round_to_u8((v - (q as f32 - z) * s) * inv + RESIDUAL_ZERO as f32);
    }
    xr[x.len()..].fill(0);
}

/// Quantizes `x` into `xq` (u8 with scale `s` and zero point `z`),
/// zero-filling the padding.
#[inline(always)]
fn quantize_activations(x: &[f32], s: f32, z: f32, xq: &mut [u8]) {
    let inv = 1.0 / s;
    for (q, &v) in xq.iter_mut().zip(x) {
        *q = round_to_u8(v * inv + z);
    }
    xq[x.len()..].fill(0);
}

/// `t` clamped to 0..=255 and rounded to the nearest integer (ties to even).
#[inline(always)]
fn round_to_u8(t: f32) -> u8 {
    // Adding 1.5 * 2^23 rounds to the nearest integer and leaves it in the
    // low mantissa bits: a pure bit operation that vectorizes, unlike a
    // float -> u8 cast.
    (t.clamp(0.0, 255.0) + 12_582_912.0).to_bits() as u8
}

/// Integer dot products of the blocks `run = (first, count)` of one layer,
/// plain Rust; `acc` holds the run's `16 * count` outputs.
fn dot_run_portable(l: &PackedLayer, weight: &[Line], xq: &[u8], run: (usize, usize), acc: &mut [i32]) {
    dot_run_plain(l, weight, xq, run, acc)
}

/// [`dot_run_portable`]'s body, inlined into each caller so that it is
/// compiled for the caller's target features.
#[inline(always)]
fn dot_run_plain(l: &PackedLayer, weight: &[Line], xq: &[u8], run: (usize, usize), acc: &mut [i32]) {
    let groups = l.in_pad / 4;
    let (start, u) = run;
    for (b, a) in acc.chunks_exact_mut(16).enumerate() {
        // Block `start + b`'s line of group g is `start * groups + g * u +
        // b` ([`line_index`]), computed here once rather than per group.
        let first = start * groups + b;
        let mut s = [0i32; 16];
        for (g, x4) in xq[..l.in_pad].chunks_exact(4).enumerate() {
            let w = &weight[first + g * u].0;
            for j in 0..16 {
                for k in 0..4 {
                    s[j] += x4[k] as i32 * w[j * 4 + k] as i32;
                }
            }
        }
        a.copy_from_slice(&s);
    }
}

/// Integer dot products of one run of 8, 4 or 1 blocks with `vpdpbusd`;
/// the run's independent accumulators hide the instruction's latency.
/// `weight` is the layer's weights or their second digit, packed alike.
///
/// # Safety
/// The CPU must support AVX512-VNNI; `run` is one of the layer's
/// [`block_runs`], `weight` holds the layer's lines, `xq` holds `in_pad`
/// bytes and `acc` `16 * run.1` values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
unsafe fn dot_run_vnni(l: &PackedLayer, weight: &[Line], xq: &[u8], run: (usize, usize), acc: &mut [i32]) {
    let (w, groups) = run_lines(l, weight, xq, run, acc);
    // SAFETY: `run_lines` gives the run's first line; the caller's
    // guarantees cover the rest.
    unsafe {
        match run.1 {
            8 => vnni_blocks::<8>(w, xq.as_ptr(), groups, acc.as_mut_ptr()),
            4 => vnni_blocks::<4>(w, xq.as_ptr(), groups, acc.as_mut_ptr()),
            _ => vnni_blocks::<1>(w, xq.as_ptr(), groups, acc.as_mut_ptr()),
        }
    }
}

/// The first line of the run `run = (first, count)` in `weight` and the
/// layer's groups, for the SIMD dot products: the run owns lines `first *
/// groups .. (first + count) * groups` (the packing order of
/// [`block_runs`]) of the `blocks * groups` lines.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn run_lines(l: &PackedLayer, weight: &[Line], xq: &[u8], run: (usize, usize), acc: &[i32]) -> (*const i8, usize) {
    let groups = l.in_pad / 4;
    debug_assert!(xq.len() >= l.in_pad && acc.len() >= 16 * run.1 && weight.len() == l.weight.len());
    debug_assert!(matches!(run.1, 8 | 4 | 1) && run.0 + run.1 <= l.out_pad / 16, "{run:?}");
    (weight[run.0 * groups..].as_ptr().cast::<i8>(), groups)
}

#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn vnni_blocks<const U: usize>(w: *const i8, xq: *const u8, groups: usize, out: *mut i32) {
    use core::arch::x86_64::*;
    // SAFETY: the caller guarantees VNNI support and in-bounds pointers.
    unsafe {
        let mut acc = [_mm512_setzero_si512(); U];
        for g in 0..groups {
            let x4 = _mm512_set1_epi32(xq.add(4 * g).cast::<i32>().read_unaligned());
            for (u, a) in acc.iter_mut().enumerate() {
                let wv = _mm512_load_si512(w.add((g * U + u) * 64).cast());
                *a = _mm512_dpbusd_epi32(*a, x4, wv);
            }
        }
        for (u, a) in acc.iter().enumerate() {
            _mm512_storeu_si512(out.add(16 * u).cast(), *a);
        }
    }
}
