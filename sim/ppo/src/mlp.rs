//! A trainable MLP: batched f32 forward that keeps its activations, a
//! hand-written backward, and conversion to and from the runtime's
//! [`DenseMlp`].
//!
//! Layout: all parameters live in one flat vector, layer by layer, each
//! layer its weight `[out][in]` (row-major, the PyTorch `nn.Linear` and
//! [`scoop_toss::mlp::DenseLayer`] layout) followed by its bias `[out]`.
//! One flat vector makes Adam, gradient clipping and checkpoints loops over
//! a slice. Batches are row-major `[batch][width]`.
//!
//! Hidden layers use the runtime's own ELU ([`scoop_toss::mlp::elu`]), so a
//! trained network is run on the robot with the very activation it was
//! trained with; the output layer is linear.

use rand::{Rng, RngExt};
use scoop_toss::mlp::elu::elu_in_place;
use scoop_toss::mlp::{Activation, DenseLayer, DenseMlp};
use serde::{Deserialize, Serialize};

use crate::matmul::{View, gemm};

/// Why a [`DenseMlp`] could not be imported.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ImportError {
    /// No layers at all.
    #[error("network has no layers")]
    Empty,
    /// Layer `k`'s input width differs from layer `k - 1`'s output width, or
    /// its arrays do not match its declared shape.
    #[error("layer {0} has inconsistent shapes")]
    Shape(usize),
}

/// A multi-layer perceptron with ELU hidden layers and a linear output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    dims: Vec<usize>,
    params: Vec<f32>,
}

/// Activations of one forward pass, kept for the backward pass, plus the
/// backward's scratch. Buffers grow to the largest batch seen and are then
/// reused, so a training loop allocates only on its first pass.
#[derive(Clone, Debug, Default)]
pub struct MlpCache {
    /// Threads the matmuls may use (0 or 1: the calling thread only).
    pub threads: usize,
    batch: usize,
    /// `acts[0]` is the input, `acts[l + 1]` the output of layer `l` (after
    /// ELU for hidden layers, linear for the last).
    acts: Vec<Vec<f32>>,
    delta: [Vec<f32>; 2],
}

impl MlpCache {
    /// An empty cache whose matmuls use up to `threads` rayon threads.
    pub fn with_threads(threads: usize) -> Self {
        Self { threads, ..Self::default() }
    }

    /// The last forward's output, `[batch][out]`.
    pub fn output(&self) -> &[f32] {
        let last = self.acts.last().map_or(&[][..], |v| v.as_slice());
        let width = if self.batch == 0 { 0 } else { last.len() / self.batch.max(1) };
        &last[..self.batch * width]
    }
}

impl Mlp {
    /// A network of widths `dims` (input first) initialised like PyTorch's
    /// `nn.Linear` default (weights and biases uniform in +-1/sqrt(fan_in)),
    /// which is what rsl_rl's actor-critic uses.
    ///
    /// # Panics
    /// If there are fewer than two widths or a width is zero.
    pub fn new<R: Rng + ?Sized>(dims: &[usize], rng: &mut R) -> Self {
        assert!(dims.len() >= 2 && dims.iter().all(|&d| d > 0), "need at least two non-zero widths, got {dims:?}");
        let mut params = Vec::with_capacity(count_params(dims));
        for w in dims.windows(2) {
            let bound = 1.0 / (w[0] as f32).sqrt();
            // Weights then bias, the flat layout's order.
            for _ in 0..w[0] * w[1] + w[1] {
                params.push(rng.random_range(-bound..bound));
            }
        }
        Self { dims: dims.to_vec(), params }
    }

    /// Imports a runtime network (a warm start, or a policy trained
    /// elsewhere). Only ELU networks exist in this project, so the
    /// activation always matches.
    pub fn from_dense(net: &DenseMlp) -> Result<Self, ImportError> {
        let first = net.layers.first().ok_or(ImportError::Empty)?;
        let mut dims = vec![first.in_dim];
        let mut params = Vec::new();
        for (k, l) in net.layers.iter().enumerate() {
            let consistent = l.in_dim == dims[k]
                && l.out_dim > 0
                && l.in_dim > 0
                && l.weight.len() == l.in_dim * l.out_dim
                && l.bias.len() == l.out_dim;
            if !consistent {
                return Err(ImportError::Shape(k));
            }
            dims.push(l.out_dim);
            params.extend_from_slice(&l.weight);
            params.extend_from_slice(&l.bias);
        }
        Ok(Self { dims, params })
    }

    /// Exports to the runtime's plain form (same values, bit for bit).
    pub fn to_dense(&self) -> DenseMlp {
        let layers = (0..self.num_layers())
            .map(|l| {
                let (w, b) = self.layer(l);
                DenseLayer { in_dim: self.dims[l], out_dim: self.dims[l + 1], weight: w.to_vec(), bias: b.to_vec() }
            })
            .collect();
        DenseMlp { layers, activation: Activation::Elu }
    }

    /// Layer widths, input first.
    pub fn dims(&self) -> &[usize] {
        &self.dims
    }

    /// Input width.
    pub fn in_dim(&self) -> usize {
        self.dims[0]
    }

    /// Output width.
    pub fn out_dim(&self) -> usize {
        self.dims[self.dims.len() - 1]
    }

    /// Number of linear layers.
    pub fn num_layers(&self) -> usize {
        self.dims.len() - 1
    }

    /// Number of trainable values (the length of [`Mlp::params`]).
    pub fn num_params(&self) -> usize {
        self.params.len()
    }

    /// All parameters, flat (see the module docs for the layout).
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// All parameters, flat and mutable (optimizer steps, tests).
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    /// Weight `[out][in]` and bias of layer `l`.
    fn layer(&self, l: usize) -> (&[f32], &[f32]) {
        let off = layer_offset(&self.dims, l);
        let (i, o) = (self.dims[l], self.dims[l + 1]);
        (&self.params[off..off + i * o], &self.params[off + i * o..off + i * o + o])
    }

    /// Forward pass over `batch` rows of `input` (`[batch][in]`), keeping the
    /// activations in `cache` for [`Mlp::backward`]; returns the output
    /// `[batch][out]`.
    ///
    /// # Panics
    /// If `input.len() != batch * in_dim`.
    pub fn forward<'c>(&self, input: &[f32], batch: usize, cache: &'c mut MlpCache) -> &'c [f32] {
        assert_eq!(input.len(), batch * self.in_dim(), "input must be [batch][in_dim]");
        let n = self.num_layers();
        cache.batch = batch;
        cache.acts.resize_with(n + 1, Vec::new);
        for (l, a) in cache.acts.iter_mut().enumerate() {
            a.resize(batch * self.dims[l], 0.0);
        }
        cache.acts[0].copy_from_slice(input);
        for l in 0..n {
            let (i, o) = (self.dims[l], self.dims[l + 1]);
            let (w, b) = self.layer(l);
            let (before, after) = cache.acts.split_at_mut(l + 1);
            let (x, y) = (&before[l], &mut after[0]);
            // y starts as the bias in every row; the matmul then adds
            // x * W^T on top, saving a separate bias pass.
            for row in y.chunks_exact_mut(o) {
                row.copy_from_slice(b);
            }
            gemm(View::rows(x, batch, i), View::rows(w, o, i).t(), true, y, cache.threads);
            if l + 1 < n {
                elu_in_place(y);
            }
        }
        cache.output()
    }

    /// Backward pass of the last [`Mlp::forward`] on `cache`: given
    /// `d_output` = dLoss/dOutput (`[batch][out]`), writes dLoss/dParams into
    /// `grad` (overwriting it; same flat layout as [`Mlp::params`]).
    ///
    /// # Panics
    /// If the shapes do not match the cached forward.
    pub fn backward(&self, cache: &mut MlpCache, d_output: &[f32], grad: &mut [f32]) {
        let batch = cache.batch;
        let n = self.num_layers();
        assert_eq!(cache.acts.len(), n + 1, "backward needs a forward of this network first");
        assert_eq!(d_output.len(), batch * self.out_dim(), "d_output must be [batch][out_dim]");
        assert_eq!(grad.len(), self.num_params(), "grad must have num_params elements");
        let threads = cache.threads;
        let [cur, next] = &mut cache.delta;
        cur.clear();
        cur.extend_from_slice(d_output);
        for l in (0..n).rev() {
            let (i, o) = (self.dims[l], self.dims[l + 1]);
            let off = layer_offset(&self.dims, l);
            let (gw, rest) = grad[off..off + i * o + o].split_at_mut(i * o);
            let x = &cache.acts[l];
            // dW[o][i] = delta^T [o x batch] * x [batch x i].
            gemm(View::rows(cur, batch, o).t(), View::rows(x, batch, i), false, gw, threads);
            // db = column sums of delta, rows added in order (reproducible).
            rest.fill(0.0);
            for row in cur.chunks_exact(o) {
                for (g, d) in rest.iter_mut().zip(row) {
                    *g += d;
                }
            }
            if l > 0 {
                let (w, _) = self.layer(l);
                next.resize(batch * i, 0.0);
                // dx [batch x i] = delta [batch x o] * W [o x i].
                gemm(View::rows(cur, batch, o), View::rows(w, o, i), false, next, threads);
                // Through the ELU of layer l - 1, from its output a:
                // elu'(z) = 1 for z > 0, exp(z) = a + 1 otherwise (and
                // z > 0 exactly when a > 0), so pre-activations need not be
                // kept.
                for (d, &a) in next.iter_mut().zip(x) {
                    *d *= if a > 0.0 { 1.0 } else { a + 1.0 };
                }
                std::mem::swap(cur, next);
            }
        }
    }
}

/// Parameter count of a network of widths `dims`.
fn count_params(dims: &[usize]) -> usize {
    dims.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
}

/// Offset of layer `l`'s weights in the flat parameter vector.
fn layer_offset(dims: &[usize], l: usize) -> usize {
    count_params(&dims[..=l])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::Xoshiro256PlusPlus;

    #[test]
    fn dense_round_trip_is_exact_and_forward_matches_reference() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let net = Mlp::new(&[5, 16, 8, 3], &mut rng);
        let dense = net.to_dense();
        assert_eq!(Mlp::from_dense(&dense).unwrap(), net);
        let x: Vec<f32> = (0..2 * 5).map(|i| (i as f32 * 0.7).sin() * 2.0).collect();
        let mut cache = MlpCache::default();
        let y = net.forward(&x, 2, &mut cache).to_vec();
        for r in 0..2 {
            let want = dense.forward_reference(&x[r * 5..r * 5 + 5]);
            for (a, b) in y[r * 3..r * 3 + 3].iter().zip(&want) {
                assert!((a - b).abs() < 1e-5, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        // Large enough that gemm really splits the work (its threshold is
        // ~590k multiply-adds per call).
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let net = Mlp::new(&[49, 256, 128, 12], &mut rng);
        let batch = 1024;
        let x: Vec<f32> = (0..batch * 49).map(|i| (i as f32 * 0.013).sin()).collect();
        let d: Vec<f32> = (0..batch * 12).map(|i| (i as f32 * 0.007).cos()).collect();
        let run = |threads| {
            let mut cache = MlpCache::with_threads(threads);
            let y: Vec<u32> = net.forward(&x, batch, &mut cache).iter().map(|v| v.to_bits()).collect();
            let mut g = vec![0.0; net.num_params()];
            net.backward(&mut cache, &d, &mut g);
            (y, g.iter().map(|v| v.to_bits()).collect::<Vec<u32>>())
        };
        assert!(run(1) == run(2), "thread count changed the bits");
    }

    #[test]
    fn import_refuses_inconsistent_shapes() {
        let mut dense = DenseMlp::random(&[4, 6, 2], 3);
        dense.layers[1].in_dim = 5;
        assert_eq!(Mlp::from_dense(&dense), Err(ImportError::Shape(1)));
        assert_eq!(Mlp::from_dense(&DenseMlp { layers: vec![], activation: Activation::Elu }), Err(ImportError::Empty));
    }
}
