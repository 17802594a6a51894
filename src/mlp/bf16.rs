//! bf16 inference: f32 networks with weights and activations rounded to
//! bfloat16 (round to nearest even), f32 accumulation and f32 ELU.
//!
//! bf16 keeps f32's exponent and 8 bits of mantissa, so it needs no scales
//! and no calibration, and it halves the bytes a forward streams (one
//! network: 108 KB instead of 214 KB). A warm forward is bound by the L2
//! read of its weights, so half the bytes is about half the time. With
//! AVX512-BF16, `vdpbf16ps` multiplies 32 bf16 pairs and adds them into 16
//! f32 lanes; elsewhere a portable loop computes the same products (each is
//! exact in f32) with the same rounding of inputs. The two paths agree to
//! f32 summation error: `vdpbf16ps` adds the pair's products in its own
//! order and flushes denormals to zero, the portable loop does neither.
//!
//! Weights are packed as `[out_pad / B][in_pairs][B][2]`: for each block of
//! `B` outputs and each pair of inputs `(2p, 2p + 1)`, output `o`'s two
//! weights sit side by side, which is what one `vdpbf16ps` lane reads.

use super::elu::elu_coarse_in_place;
use super::f32_kernel::UnsupportedIsa;
use super::{Activation, DenseMlp, Scratch};
use crate::mlp::cpu::Isa;

/// `f32` to bf16 bits, round to nearest even (as `vcvtne2ps2bf16` does,
/// except that it flushes denormals to zero); a NaN stays a (quiet) NaN.
#[inline(always)]
pub fn to_bf16(x: f32) -> u16 {
    let b = x.to_bits();
    if x.is_nan() {
        return ((b >> 16) | 0x40) as u16;
    }
    ((b + 0x7fff + ((b >> 16) & 1)) >> 16) as u16
}

/// bf16 bits to `f32` (exact).
#[inline(always)]
pub fn from_bf16(h: u16) -> f32 {
    f32::from_bits((h as u32) << 16)
}

/// Whether this CPU has AVX512-BF16 (and the AVX-512 base it needs).
pub fn has_avx512_bf16() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        Isa::Avx512.is_supported() && std::is_x86_feature_detected!("avx512bf16")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// One 64-byte line: 32 bf16 values (16 outputs x 2 inputs).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Line([u16; 32]);

/// One packed layer.
#[derive(Clone, Debug)]
struct PackedLayer {
    in_dim: usize,
    /// `in_dim` rounded up to even: the pairs `vdpbf16ps` reads.
    in_pairs: usize,
    out_dim: usize,
    out_pad: usize,
    /// Outputs per column block (16, 64 or 128).
    block: usize,
    /// `out_pad / block * in_pairs * block / 16` lines, zero in the padding.
    weight: Vec<Line>,
    /// `out_pad` f32 biases, zero in the padding.
    bias: Vec<f32>,
}

impl PackedLayer {
    fn pack(l: &super::DenseLayer) -> Self {
        let out16 = l.out_dim.next_multiple_of(16);
        let block = [128, 64, 16].into_iter().find(|&b| out16.is_multiple_of(b)).unwrap_or(16);
        let out_pad = l.out_dim.next_multiple_of(block);
        let in_pairs = l.in_dim.div_ceil(2);
        let lines_per_pair = block / 16;
        let mut weight = vec![Line::default(); out_pad / block * in_pairs * lines_per_pair];
        for o in 0..l.out_dim {
            let (blk, lane) = (o / block, o % block);
            for i in 0..l.in_dim {
                let line = (blk * in_pairs + i / 2) * lines_per_pair + lane / 16;
                weight[line].0[(lane % 16) * 2 + i % 2] = to_bf16(l.weight[o * l.in_dim + i]);
            }
        }
        let mut bias = vec![0.0; out_pad];
        bias[..l.out_dim].copy_from_slice(&l.bias);
        Self { in_dim: l.in_dim, in_pairs, out_dim: l.out_dim, out_pad, block, weight, bias }
    }
}

/// A bf16 MLP ready for batch-1 inference.
#[derive(Clone, Debug)]
pub struct MlpBf16 {
    layers: Vec<PackedLayer>,
    activation: Activation,
    native: bool,
}

impl MlpBf16 {
    /// Rounds `net` to bf16 and packs it for the best path on this CPU
    /// (AVX512-BF16, else portable).
    pub fn new(net: &DenseMlp) -> Self {
        Self::pack(net, has_avx512_bf16())
    }

    /// Packs `net` for a given ISA: `Avx512` or `Avx512Vnni` take the
    /// AVX512-BF16 kernels (refused if this CPU lacks them), every other
    /// level the portable loop.
    pub fn with_isa(net: &DenseMlp, isa: Isa) -> Result<Self, UnsupportedIsa> {
        let native = isa >= Isa::Avx512;
        if !isa.is_supported() || (native && !has_avx512_bf16()) {
            return Err(UnsupportedIsa(isa));
        }
        Ok(Self::pack(net, native))
    }

    fn pack(net: &DenseMlp, native: bool) -> Self {
        Self { layers: net.layers.iter().map(PackedLayer::pack).collect(), activation: net.activation, native }
    }

    /// Whether the kernels use the AVX512-BF16 instructions.
    pub fn is_native(&self) -> bool {
        self.native
    }

    /// The ISA level of the kernels (`Avx512` when native).
    pub fn isa(&self) -> Isa {
        if self.native { Isa::Avx512 } else { Isa::Portable }
    }

    /// Input width.
    pub fn in_dim(&self) -> usize {
        self.layers[0].in_dim
    }

    /// Output width.
    pub fn out_dim(&self) -> usize {
        self.layers[self.layers.len() - 1].out_dim
    }

    /// Bytes of packed weights and biases a forward reads.
    pub fn weight_bytes(&self) -> usize {
        self.layers.iter().map(|l| l.weight.len() * 64 + l.bias.len() * 4).sum()
    }

    /// Evicts this network's weights from the CPU caches (benchmarks: the
    /// cold-cache case).
    pub fn flush_from_cache(&self) {
        use super::cpu::{as_bytes, flush_from_cache};
        for l in &self.layers {
            flush_from_cache(as_bytes(&l.weight));
            flush_from_cache(as_bytes(&l.bias));
        }
    }

    /// Scratch buffers sized for this network.
    pub fn scratch(&self) -> Scratch {
        Scratch::with_width(self.scratch_width())
    }

    /// The width [`MlpBf16::scratch`] allocates and `forward` checks: the
    /// activations (`a`) and the input pairs (`acc`) of the widest layer.
    fn scratch_width(&self) -> usize {
        self.layers.iter().map(|l| l.out_pad.max(l.in_pairs)).max().unwrap_or(0)
    }

    /// Runs the network on `input`, writing `out_dim` values to `out`.
    /// Allocates nothing.
    ///
    /// # Panics
    /// If a buffer is smaller than the network needs (checked once per call).
    pub fn forward(&self, input: &[f32], scratch: &mut Scratch, out: &mut [f32]) {
        assert!(input.len() >= self.in_dim() && out.len() >= self.out_dim(), "buffer too small");
        let need = self.scratch_width();
        assert!(scratch.a.len() >= need && scratch.acc.len() >= need, "scratch too small");
        #[cfg(target_arch = "x86_64")]
        if self.native {
            // SAFETY: `native` is set only where AVX512-BF16 was detected.
            unsafe { forward_avx512_bf16(self, input, scratch, out) };
            return;
        }
        forward_generic(self, input, scratch, out, dense_portable);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512bf16,avx2,fma")]
unsafe fn forward_avx512_bf16(net: &MlpBf16, input: &[f32], scratch: &mut Scratch, out: &mut [f32]) {
    forward_generic(net, input, scratch, out, |l, x, y| {
        // SAFETY: this function only runs where AVX512-BF16 is supported;
        // `x` holds `in_pairs` pairs and `y` `out_pad` values.
        unsafe { dense_native(l, x, y) }
    })
}

/// Rounds `x` to bf16 pairs in `xb` (`u32` = element `2p` low, `2p + 1`
/// high), zero-padding an odd tail.
#[inline(always)]
fn round_activations(x: &[f32], xb: &mut [i32]) {
    let (pairs, rest) = x.as_chunks::<2>();
    for (b, p) in xb.iter_mut().zip(pairs) {
        *b = (to_bf16(p[0]) as u32 | (to_bf16(p[1]) as u32) << 16) as i32;
    }
    if let [last] = rest {
        xb[pairs.len()] = to_bf16(*last) as i32;
    }
}

/// The layer loop, inlined into each ISA wrapper.
#[inline(always)]
fn forward_generic(
    net: &MlpBf16,
    input: &[f32],
    scratch: &mut Scratch,
    out: &mut [f32],
    dense: impl Fn(&PackedLayer, &[i32], &mut [f32]),
) {
    let Scratch { a, acc: xb, .. } = scratch;
    let last = net.layers.len() - 1;
    for (k, l) in net.layers.iter().enumerate() {
        let x: &[f32] = if k == 0 { &input[..l.in_dim] } else { &a[..l.in_dim] };
        round_activations(x, &mut xb[..l.in_pairs]);
        let y = &mut a[..l.out_pad];
        dense(l, &xb[..l.in_pairs], y);
        if k < last {
            match net.activation {
                Activation::Elu => elu_coarse_in_place(&mut y[..l.out_dim]),
            }
        } else {
            out[..l.out_dim].copy_from_slice(&y[..l.out_dim]);
        }
    }
}

/// `y = W x + b` in plain Rust: the products of two bf16 are exact in f32.
fn dense_portable(l: &PackedLayer, xb: &[i32], y: &mut [f32]) {
    let lines_per_pair = l.block / 16;
    for (blk, yb) in y[..l.out_pad].chunks_exact_mut(l.block).enumerate() {
        yb.copy_from_slice(&l.bias[blk * l.block..(blk + 1) * l.block]);
        for (p, &x2) in xb.iter().enumerate() {
            let (x0, x1) = (from_bf16(x2 as u16), from_bf16((x2 as u32 >> 16) as u16));
            let first = (blk * l.in_pairs + p) * lines_per_pair;
            for (u, line) in l.weight[first..first + lines_per_pair].iter().enumerate() {
                for j in 0..16 {
                    let (w0, w1) = (from_bf16(line.0[2 * j]), from_bf16(line.0[2 * j + 1]));
                    yb[16 * u + j] += w0 * x0 + w1 * x1;
                }
            }
        }
    }
}

/// `y = W x + b` with `vdpbf16ps`, one accumulator per 16 outputs of the
/// block (8 independent chains for the 128-wide blocks).
///
/// # Safety
/// The CPU must support AVX512-BF16; `xb` holds `in_pairs` values and `y`
/// `out_pad`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bf16")]
unsafe fn dense_native(l: &PackedLayer, xb: &[i32], y: &mut [f32]) {
    debug_assert!(xb.len() >= l.in_pairs && y.len() >= l.out_pad);
    let w = l.weight.as_ptr().cast::<u16>();
    let blocks = l.out_pad / l.block;
    for blk in 0..blocks {
        // SAFETY (all calls): block `blk` owns lines `blk * in_pairs * U ..
        // (blk + 1) * in_pairs * U` of `weight`, and 16 * U values of `y`
        // and `bias` from `blk * block`.
        unsafe {
            let wb = w.add(blk * l.in_pairs * l.block * 2);
            let (yb, bb) = (y.as_mut_ptr().add(blk * l.block), l.bias.as_ptr().add(blk * l.block));
            match l.block {
                128 => bf16_block::<8>(wb, xb.as_ptr(), l.in_pairs, bb, yb),
                64 => bf16_block::<4>(wb, xb.as_ptr(), l.in_pairs, bb, yb),
                _ => bf16_block::<1>(wb, xb.as_ptr(), l.in_pairs, bb, yb),
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn bf16_block<const U: usize>(w: *const u16, xb: *const i32, pairs: usize, bias: *const f32, y: *mut f32) {
    use core::arch::x86_64::*;
    // SAFETY: the caller guarantees AVX512-BF16 and in-bounds pointers;
    // `Line` alignment makes every weight load aligned.
    unsafe {
        let mut acc = [_mm512_setzero_ps(); U];
        for (u, a) in acc.iter_mut().enumerate() {
            *a = _mm512_loadu_ps(bias.add(16 * u));
        }
        for p in 0..pairs {
            let x2: __m512bh = core::mem::transmute(_mm512_set1_epi32(xb.add(p).read()));
            for (u, a) in acc.iter_mut().enumerate() {
                let wv: __m512bh = core::mem::transmute(_mm512_load_si512(w.add((p * U + u) * 32).cast()));
                *a = _mm512_dpbf16_ps(*a, x2, wv);
            }
        }
        for (u, a) in acc.iter().enumerate() {
            _mm512_storeu_ps(y.add(16 * u), *a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_is_to_nearest_even() {
        assert_eq!(to_bf16(1.0), 0x3f80);
        // 1 + 2^-8 is halfway between 1 and 1 + 2^-7: ties to the even 1.
        assert_eq!(to_bf16(1.0 + 1.0 / 256.0), 0x3f80);
        // Just above halfway rounds up.
        assert_eq!(to_bf16(f32::from_bits(0x3f80_8001)), 0x3f81);
        // 1 + 3 * 2^-8 is halfway between 0x3f81 and 0x3f82: to the even 0x3f82.
        assert_eq!(to_bf16(1.0 + 3.0 / 256.0), 0x3f82);
        assert_eq!(from_bf16(to_bf16(-2.5)), -2.5);
        assert!(from_bf16(to_bf16(f32::NAN)).is_nan());
        assert_eq!(from_bf16(to_bf16(f32::INFINITY)), f32::INFINITY);
    }

    #[test]
    fn a_layer_packs_pairs_side_by_side() {
        let l = super::super::DenseLayer {
            in_dim: 3,
            out_dim: 2,
            weight: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            bias: vec![0.5, -0.5],
        };
        let p = PackedLayer::pack(&l);
        assert_eq!((p.in_pairs, p.out_pad, p.block, p.weight.len()), (2, 16, 16, 2));
        let v = |line: usize, k: usize| from_bf16(p.weight[line].0[k]);
        // Pair 0 holds inputs 0 and 1 of outputs 0 and 1; pair 1 input 2 and a zero.
        assert_eq!([v(0, 0), v(0, 1), v(0, 2), v(0, 3)], [1.0, 2.0, 4.0, 5.0]);
        assert_eq!([v(1, 0), v(1, 1), v(1, 2), v(1, 3)], [3.0, 0.0, 6.0, 0.0]);
    }
}
