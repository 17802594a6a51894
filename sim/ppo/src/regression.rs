//! Supervised regression of an [`Mlp`] (mean squared error, Adam,
//! mini-batches): behaviour cloning of a demonstration into an actor.

use rand::Rng;
use rand::seq::SliceRandom;

use crate::adam::{Adam, clip_grad_norm};
use crate::mlp::{Mlp, MlpCache};

/// Settings of [`fit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Passes over the data.
    pub epochs: usize,
    /// Rows per Adam step.
    pub batch: usize,
    /// Adam learning rate.
    pub learning_rate: f32,
    /// Gradient norm clip.
    pub max_grad_norm: f32,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self { epochs: 100, batch: 256, learning_rate: 1e-3, max_grad_norm: 1.0 }
    }
}

/// Scratch of [`mse_gradient`]: the batch's inputs and targets (filled by
/// the caller), and the gradient it writes.
#[derive(Clone, Debug, Default)]
pub struct MseScratch {
    /// Inputs `[batch][in_dim]`.
    pub x: Vec<f32>,
    /// Targets `[batch][out_dim]`.
    pub y: Vec<f32>,
    /// `weight` x dMSE/dParams after [`mse_gradient`] (flat, as
    /// [`Mlp::params`]).
    pub grad: Vec<f32>,
    d_output: Vec<f32>,
    cache: MlpCache,
}

impl MseScratch {
    /// Scratch whose matmuls may use `threads` threads.
    pub fn with_threads(threads: usize) -> Self {
        Self { cache: MlpCache::with_threads(threads), ..Self::default() }
    }
}

/// `weight` times the gradient of the mean squared error (per output value)
/// of `net` on the `batch` rows of `s.x` against `s.y`, into `s.grad`;
/// returns the sum of squared errors.
pub fn mse_gradient(net: &Mlp, s: &mut MseScratch, batch: usize, weight: f32) -> f64 {
    let dout = net.out_dim();
    let out = net.forward(&s.x, batch, &mut s.cache);
    let scale = 2.0 * weight / (batch * dout) as f32;
    let mut sum = 0.0f64;
    s.d_output.clear();
    s.d_output.extend(out.iter().zip(&s.y).map(|(p, t)| {
        let e = p - t;
        sum += (e * e) as f64;
        scale * e
    }));
    s.grad.resize(net.num_params(), 0.0);
    net.backward(&mut s.cache, &s.d_output, &mut s.grad);
    sum
}

/// Fits `net` to map rows of `x` (`[n][in_dim]`) to rows of `y`
/// (`[n][out_dim]`); returns the mean squared error (per output value) of
/// each epoch. The last partial batch of an epoch is dropped.
///
/// # Panics
/// If the shapes do not match or there are fewer rows than one batch.
pub fn fit<R: Rng + ?Sized>(net: &mut Mlp, x: &[f32], y: &[f32], o: &FitOptions, rng: &mut R) -> Vec<f32> {
    let (di, dout) = (net.in_dim(), net.out_dim());
    let n = x.len() / di;
    assert_eq!(x.len(), n * di, "x must be [n][in_dim]");
    assert_eq!(y.len(), n * dout, "y must be [n][out_dim]");
    assert!(n >= o.batch && o.batch > 0, "{n} rows, batch {}", o.batch);
    let mut adam = Adam::new(net.num_params(), 0.9, 0.999, 1e-8);
    let mut s = MseScratch::default();
    let mut order: Vec<usize> = (0..n).collect();
    let mut curve = Vec::with_capacity(o.epochs);
    for _ in 0..o.epochs {
        order.shuffle(rng);
        let mut sum = 0.0f64;
        let batches = n / o.batch;
        for b in 0..batches {
            s.x.clear();
            s.y.clear();
            for &i in &order[b * o.batch..(b + 1) * o.batch] {
                s.x.extend_from_slice(&x[i * di..(i + 1) * di]);
                s.y.extend_from_slice(&y[i * dout..(i + 1) * dout]);
            }
            sum += mse_gradient(net, &mut s, o.batch, 1.0);
            clip_grad_norm(&mut [&mut s.grad], o.max_grad_norm);
            let step = adam.begin_step(o.learning_rate);
            adam.update(step, 0, net.params_mut(), &s.grad);
        }
        curve.push((sum / (batches * o.batch * dout) as f64) as f32);
    }
    curve
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::Xoshiro256PlusPlus;

    #[test]
    fn fits_a_smooth_map() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut net = Mlp::new(&[2, 32, 2], &mut rng);
        let mut x = Vec::new();
        let mut y = Vec::new();
        for i in 0..512 {
            let (a, b) = ((i % 32) as f32 / 16.0 - 1.0, (i / 32) as f32 / 8.0 - 1.0);
            x.extend_from_slice(&[a, b]);
            y.extend_from_slice(&[a * b + 0.5, (2.0 * a).sin()]);
        }
        let o = FitOptions { epochs: 300, batch: 64, learning_rate: 3e-3, max_grad_norm: 10.0 };
        let curve = fit(&mut net, &x, &y, &o, &mut rng);
        assert!(curve[0] > 0.05, "starts off: {}", curve[0]);
        assert!(*curve.last().unwrap() < 0.01 * curve[0], "{} -> {}", curve[0], curve.last().unwrap());
    }
}
