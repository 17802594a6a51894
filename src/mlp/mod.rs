//! Multi-layer perceptrons for batch-1 inference on the robot: the paper's
//! 49 -> 256 -> 128 -> 64 -> out ELU networks in f32 and int8.
//!
//! - [`DenseLayer`] / [`DenseMlp`]: plain row-major weights, the interchange
//!   form (model files, trainers, peers) and the naive reference.
//! - [`f32_kernel::MlpF32`]: weights packed in column blocks, SIMD with
//!   runtime ISA detection.
//! - [`int8::MlpInt8`]: per-output-channel symmetric int8 weights, dynamic
//!   per-layer u8 activations, i32 accumulation (AVX512-VNNI, else AVX2).
//! - [`bf16::MlpBf16`]: f32 networks rounded to bfloat16, f32 accumulation
//!   (AVX512-BF16 when present): half the bytes of f32, no calibration.
//!
//! Every forward writes into caller-owned buffers ([`Scratch`]) and
//! allocates nothing.

pub mod bf16;
pub mod cpu;
pub mod elu;
pub mod f32_kernel;
pub mod int8;

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// What every packed network offers, whatever its number format (f32,
/// int8, bf16): the policy runs any of them through this one interface,
/// statically dispatched (no virtual call on the tick).
pub trait MlpKernel {
    /// The instruction set the kernels run on.
    fn isa(&self) -> cpu::Isa;
    /// Bytes of packed weights one forward reads.
    fn weight_bytes(&self) -> usize;
    /// Evicts the weights from the CPU caches (benchmarks: the cold case).
    fn flush_from_cache(&self);
    /// Buffers sized for one forward.
    fn scratch(&self) -> Scratch;
    /// One forward of `input` into `out`; allocates nothing.
    fn forward(&self, input: &[f32], scratch: &mut Scratch, out: &mut [f32]);
}

/// Implements [`MlpKernel`] by the kernel types' own methods of the same
/// names (which callers may also use without the trait in scope).
macro_rules! impl_mlp_kernel {
    ($($t:ty),*) => {$(
        impl MlpKernel for $t {
            fn isa(&self) -> cpu::Isa {
                <$t>::isa(self)
            }
            fn weight_bytes(&self) -> usize {
                <$t>::weight_bytes(self)
            }
            fn flush_from_cache(&self) {
                <$t>::flush_from_cache(self)
            }
            fn scratch(&self) -> Scratch {
                <$t>::scratch(self)
            }
            #[inline(always)]
            fn forward(&self, input: &[f32], scratch: &mut Scratch, out: &mut [f32]) {
                <$t>::forward(self, input, scratch, out)
            }
        }
    )*};
}
impl_mlp_kernel!(f32_kernel::MlpF32, int8::MlpInt8, bf16::MlpBf16);

/// Hidden-layer activation. The paper uses ELU (alpha 1) everywhere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// `x` for x > 0, `exp(x) - 1` otherwise.
    Elu,
}

/// One fully connected layer, `y = W x + b`, `W` row-major `[out][in]`
/// (the PyTorch `nn.Linear` layout).
#[derive(Clone, Debug, PartialEq)]
pub struct DenseLayer {
    /// Input width.
    pub in_dim: usize,
    /// Output width.
    pub out_dim: usize,
    /// `out_dim * in_dim` weights, row `o` holds the weights of output `o`.
    pub weight: Vec<f32>,
    /// `out_dim` biases.
    pub bias: Vec<f32>,
}

/// An MLP in plain form: layers in order, the activation after every layer
/// but the last (linear output).
#[derive(Clone, Debug, PartialEq)]
pub struct DenseMlp {
    /// The layers, input first.
    pub layers: Vec<DenseLayer>,
    /// Activation between layers.
    pub activation: Activation,
}

impl DenseMlp {
    /// A network of widths `dims` (input first) with Xavier-uniform-like
    /// normal init (std sqrt(2 / (in + out))) and small biases, seeded.
    /// Only for tests, benches and sizing: an untrained network.
    pub fn random(dims: &[usize], seed: u64) -> Self {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let layers = dims
            .windows(2)
            .map(|w| {
                let (i, o) = (w[0], w[1]);
                let std = (2.0 / (i + o) as f32).sqrt();
                let n = Normal::new(0.0, std).expect("finite std");
                let b = Normal::new(0.0, 0.05f32).expect("finite std");
                DenseLayer {
                    in_dim: i,
                    out_dim: o,
                    weight: (0..i * o).map(|_| n.sample(&mut rng)).collect(),
                    bias: (0..o).map(|_| b.sample(&mut rng)).collect(),
                }
            })
            .collect();
        Self { layers, activation: Activation::Elu }
    }

    /// Layer widths, input first.
    pub fn dims(&self) -> Vec<usize> {
        let mut d: Vec<usize> = self.layers.iter().map(|l| l.in_dim).collect();
        d.extend(self.layers.last().map(|l| l.out_dim));
        d
    }

    /// Input width.
    pub fn in_dim(&self) -> usize {
        self.layers.first().map_or(0, |l| l.in_dim)
    }

    /// Output width.
    pub fn out_dim(&self) -> usize {
        self.layers.last().map_or(0, |l| l.out_dim)
    }

    /// Number of multiply-accumulates per forward.
    pub fn macs(&self) -> usize {
        self.layers.iter().map(|l| l.in_dim * l.out_dim).sum()
    }

    /// Naive reference forward in f64 with libm `exp` (for tests and error
    /// reports; allocates).
    pub fn forward_reference(&self, input: &[f32]) -> Vec<f32> {
        let mut x: Vec<f64> = input.iter().map(|&v| v as f64).collect();
        for (k, l) in self.layers.iter().enumerate() {
            let mut y: Vec<f64> = (0..l.out_dim)
                .map(|o| {
                    let row = &l.weight[o * l.in_dim..(o + 1) * l.in_dim];
                    row.iter().zip(&x).map(|(&w, &v)| w as f64 * v).sum::<f64>() + l.bias[o] as f64
                })
                .collect();
            if k + 1 < self.layers.len() {
                for v in &mut y {
                    *v = if *v > 0.0 { *v } else { v.exp_m1() };
                }
            }
            x = y;
        }
        x.into_iter().map(|v| v as f32).collect()
    }
}

/// Reusable activation buffers for one network (or the widest of several).
/// Sized at construction; a forward never grows them.
#[derive(Clone, Debug)]
pub struct Scratch {
    pub(crate) a: Vec<f32>,
    pub(crate) b: Vec<f32>,
    pub(crate) q: Vec<u8>,
    pub(crate) acc: Vec<i32>,
}

impl Scratch {
    /// Buffers wide enough for any layer up to `width` (padded) units.
    pub fn with_width(width: usize) -> Self {
        let w = width.next_multiple_of(64) + 64;
        Self { a: vec![0.0; w], b: vec![0.0; w], q: vec![0; w], acc: vec![0; w] }
    }
}
