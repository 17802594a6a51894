//! f32 inference with weights packed in column blocks.
//!
//! A layer's weights are stored as `[out / B][in][B]`: for each block of `B`
//! outputs, the `B` weights that multiply input `i` are contiguous. The inner
//! loop is then `acc[0..B] += w[i][0..B] * x[i]`, a broadcast and `B / 16`
//! AVX-512 FMAs per input, streaming the weights once in memory order. One
//! network's f32 weights (221 KB) do not fit the 48 KB L1, so a warm forward
//! is bound by L2 bandwidth; the layout keeps the stream sequential.

use super::cpu::Isa;
use super::elu::elu_in_place;
use super::{Activation, DenseMlp, Scratch};

/// 64-byte aligned storage unit (one cache line, one AVX-512 register).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub(crate) struct Line(pub(crate) [f32; 16]);

pub(crate) fn lines_as_f32(v: &[Line]) -> &[f32] {
    // SAFETY: `Line` is `repr(C)` over `[f32; 16]` with no padding (64 bytes,
    // align 64), so a slice of lines is a contiguous slice of f32.
    unsafe { core::slice::from_raw_parts(v.as_ptr().cast::<f32>(), v.len() * 16) }
}

fn lines_as_f32_mut(v: &mut [Line]) -> &mut [f32] {
    // SAFETY: as in `lines_as_f32`, and the borrow is unique.
    unsafe { core::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<f32>(), v.len() * 16) }
}

/// One packed layer.
#[derive(Clone, Debug)]
struct PackedLayer {
    in_dim: usize,
    out_dim: usize,
    /// Outputs rounded up to a multiple of `block`.
    out_pad: usize,
    /// Outputs per column block (16, 64 or 128).
    block: usize,
    /// `[out_pad / block][in_dim][block]`, zero in the padding.
    weight: Vec<Line>,
    /// `out_pad` biases, zero in the padding.
    bias: Vec<f32>,
}

impl PackedLayer {
    fn pack(l: &super::DenseLayer, widest_block: usize) -> Self {
        let out16 = l.out_dim.next_multiple_of(16);
        let block = [128, 64, 16].into_iter().find(|&b| b <= widest_block && out16.is_multiple_of(b)).unwrap_or(16);
        let out_pad = l.out_dim.next_multiple_of(block);
        let mut weight = vec![Line::default(); out_pad * l.in_dim / 16];
        let w = lines_as_f32_mut(&mut weight);
        for o in 0..l.out_dim {
            let (blk, lane) = (o / block, o % block);
            for i in 0..l.in_dim {
                w[(blk * l.in_dim + i) * block + lane] = l.weight[o * l.in_dim + i];
            }
        }
        let mut bias = vec![0.0; out_pad];
        bias[..l.out_dim].copy_from_slice(&l.bias);
        Self { in_dim: l.in_dim, out_dim: l.out_dim, out_pad, block, weight, bias }
    }
}

/// An f32 MLP ready for batch-1 inference on one ISA.
#[derive(Clone, Debug)]
pub struct MlpF32 {
    layers: Vec<PackedLayer>,
    activation: Activation,
    isa: Isa,
}

/// The CPU lacks the instruction set a kernel was asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("this CPU does not support the {0} kernels")]
pub struct UnsupportedIsa(pub Isa);

impl MlpF32 {
    /// Packs `net` for the best ISA of this CPU.
    pub fn new(net: &DenseMlp) -> Self {
        Self::with_isa(net, Isa::detect()).expect("detected ISA is supported")
    }

    /// Packs `net` for a given ISA (tests and benches compare paths).
    pub fn with_isa(net: &DenseMlp, isa: Isa) -> Result<Self, UnsupportedIsa> {
        if !isa.is_supported() {
            return Err(UnsupportedIsa(isa));
        }
        // Wider blocks give more independent FMA chains; AVX2 has 16 ymm
        // registers, so 64 outputs (8 accumulators) is its limit.
        let widest = match isa {
            Isa::Avx512 | Isa::Avx512Vnni => 128,
            Isa::Avx2 | Isa::Portable => 64,
        };
        let layers = net.layers.iter().map(|l| PackedLayer::pack(l, widest)).collect();
        Ok(Self { layers, activation: net.activation, isa })
    }

    /// The ISA the kernels run on.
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

    /// Bytes of packed weights and biases a forward reads.
    pub fn weight_bytes(&self) -> usize {
        self.layers.iter().map(|l| l.weight.len() * 64 + l.bias.len() * 4).sum()
    }

    /// Evicts this network's weights from the CPU caches (benchmarks: the
    /// cold-cache case).
    pub fn flush_from_cache(&self) {
        for l in &self.layers {
            super::cpu::flush_from_cache(super::cpu::as_bytes(&l.weight));
            super::cpu::flush_from_cache(super::cpu::as_bytes(&l.bias));
        }
    }

    /// Scratch buffers sized for this network.
    pub fn scratch(&self) -> Scratch {
        Scratch::with_width(self.layers.iter().map(|l| l.out_pad.max(l.in_dim)).max().unwrap_or(0))
    }

    /// Runs the network on `input` (`in_dim` values), writing `out_dim`
    /// values to `out`. Allocates nothing.
    ///
    /// # Panics
    /// If `input`, `out` or `scratch` are smaller than the network needs
    /// (a programming error, checked once per call, never in the loops).
    pub fn forward(&self, input: &[f32], scratch: &mut Scratch, out: &mut [f32]) {
        assert!(input.len() >= self.in_dim() && out.len() >= self.out_dim(), "buffer too small");
        assert!(scratch.a.len() >= self.layers.iter().map(|l| l.out_pad).max().unwrap_or(0), "scratch too small");
        match self.isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `with_isa` checked the CPU supports these features.
            Isa::Avx512 | Isa::Avx512Vnni => unsafe { forward_avx512(self, input, scratch, out) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            Isa::Avx2 => unsafe { forward_avx2(self, input, scratch, out) },
            _ => forward_generic::<false>(self, input, scratch, out),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx2,fma")]
unsafe fn forward_avx512(net: &MlpF32, input: &[f32], scratch: &mut Scratch, out: &mut [f32]) {
    forward_generic::<true>(net, input, scratch, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn forward_avx2(net: &MlpF32, input: &[f32], scratch: &mut Scratch, out: &mut [f32]) {
    forward_generic::<true>(net, input, scratch, out)
}

/// The whole forward, inlined into each `target_feature` wrapper so the
/// compiler vectorizes it for that ISA. `FMA` selects fused multiply-add
/// (a soft-float call on targets without it, hence off for portable).
#[inline(always)]
fn forward_generic<const FMA: bool>(net: &MlpF32, input: &[f32], scratch: &mut Scratch, out: &mut [f32]) {
    let Scratch { a, b, .. } = scratch;
    let last = net.layers.len() - 1;
    for (k, l) in net.layers.iter().enumerate() {
        // Layer 0 reads the input; then the two buffers alternate.
        let (x, y): (&[f32], &mut [f32]) = match k {
            0 => (&input[..l.in_dim], &mut a[..l.out_pad]),
            k if k % 2 == 1 => (&a[..l.in_dim], &mut b[..l.out_pad]),
            _ => (&b[..l.in_dim], &mut a[..l.out_pad]),
        };
        let w = lines_as_f32(&l.weight);
        match l.block {
            128 => dense::<128, FMA>(w, &l.bias, x, y),
            64 => dense::<64, FMA>(w, &l.bias, x, y),
            _ => dense::<16, FMA>(w, &l.bias, x, y),
        }
        if k < last {
            match net.activation {
                Activation::Elu => elu_in_place(&mut y[..l.out_dim]),
            }
        } else {
            out[..l.out_dim].copy_from_slice(&y[..l.out_dim]);
        }
    }
}

/// `y[0..out_pad] = W x + b` for one packed layer with blocks of `B`.
#[inline(always)]
fn dense<const B: usize, const FMA: bool>(w: &[f32], bias: &[f32], x: &[f32], y: &mut [f32]) {
    let n = x.len();
    for ((wb, bb), yb) in w.chunks_exact(n * B).zip(bias.chunks_exact(B)).zip(y.chunks_exact_mut(B)) {
        let mut acc = [0.0f32; B];
        acc.copy_from_slice(bb);
        let (rows, _) = wb.as_chunks::<B>();
        for (wi, &xi) in rows.iter().zip(x) {
            for j in 0..B {
                acc[j] = if FMA { wi[j].mul_add(xi, acc[j]) } else { acc[j] + wi[j] * xi };
            }
        }
        yb.copy_from_slice(&acc);
    }
}
