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
    let mut cache = MlpCache::default();
    let mut grad = vec![0.0; net.num_params()];
    let (mut bx, mut by, mut d) = (Vec::new(), Vec::new(), vec![0.0; o.batch * dout]);
    let mut order: Vec<usize> = (0..n).collect();
    let mut curve = Vec::with_capacity(o.epochs);
    for _ in 0..o.epochs {
        order.shuffle(rng);
        let mut sum = 0.0f64;
        let batches = n / o.batch;
        for b in 0..batches {
            bx.clear();
            by.clear();
            for &i in &order[b * o.batch..(b + 1) * o.batch] {
                bx.extend_from_slice(&x[i * di..(i + 1) * di]);
                by.extend_from_slice(&y[i * dout..(i + 1) * dout]);
            }
            let out = net.forward(&bx, o.batch, &mut cache);
            let scale = 2.0 / (o.batch * dout) as f32;
            for ((g, p), t) in d.iter_mut().zip(out).zip(&by) {
                let e = p - t;
                sum += (e * e) as f64;
                *g = scale * e;
            }
            net.backward(&mut cache, &d, &mut grad);
            clip_grad_norm(&mut [&mut grad], o.max_grad_norm);
            let s = adam.begin_step(o.learning_rate);
            adam.update(s, 0, net.params_mut(), &grad);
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
