//! Adam (PyTorch `torch.optim.Adam` semantics, with bias correction) and
//! global gradient-norm clipping (`torch.nn.utils.clip_grad_norm_`).

use serde::{Deserialize, Serialize};

/// Adam state over one flat parameter vector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    /// First-moment decay (PyTorch default 0.9).
    pub beta1: f32,
    /// Second-moment decay (PyTorch default 0.999).
    pub beta2: f32,
    /// Denominator epsilon (PyTorch default 1e-8).
    pub eps: f32,
    /// Steps taken so far (the `t` of the bias correction).
    pub step: u64,
    /// First moments, one per parameter.
    pub m: Vec<f32>,
    /// Second moments, one per parameter.
    pub v: Vec<f32>,
}

impl Adam {
    /// Fresh state for `n` parameters.
    pub fn new(n: usize, beta1: f32, beta2: f32, eps: f32) -> Self {
        Self { beta1, beta2, eps, step: 0, m: vec![0.0; n], v: vec![0.0; n] }
    }

    /// Starts one step: advances `t` and returns the bias-corrected step
    /// size and second-moment correction for [`Adam::update`].
    pub fn begin_step(&mut self, lr: f32) -> StepScale {
        self.step += 1;
        // In f64 so beta^t stays accurate for large t.
        let t = self.step as i32;
        let bc1 = 1.0 - (self.beta1 as f64).powi(t);
        let bc2 = 1.0 - (self.beta2 as f64).powi(t);
        StepScale { step_size: (lr as f64 / bc1) as f32, bc2_sqrt: bc2.sqrt() as f32 }
    }

    /// Applies the step to the parameters `params`, whose gradients are
    /// `grads` and whose moments start at `offset` in this optimizer's flat
    /// state (several tensors share one optimizer, as in PyTorch's one
    /// parameter group).
    ///
    /// `p -= step_size * m / (sqrt(v) / sqrt(bc2) + eps)`, PyTorch's exact
    /// formula (its result differs in rounding from the textbook
    /// `m_hat / (sqrt(v_hat) + eps)`).
    pub fn update(&mut self, scale: StepScale, offset: usize, params: &mut [f32], grads: &[f32]) {
        assert_eq!(params.len(), grads.len(), "one gradient per parameter");
        let m = &mut self.m[offset..offset + params.len()];
        let v = &mut self.v[offset..offset + params.len()];
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        for (((p, &g), m), v) in params.iter_mut().zip(grads).zip(m).zip(v) {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *p -= scale.step_size * *m / (v.sqrt() / scale.bc2_sqrt + eps);
        }
    }
}

/// Per-step constants of one Adam step (see [`Adam::begin_step`]).
#[derive(Clone, Copy, Debug)]
pub struct StepScale {
    step_size: f32,
    bc2_sqrt: f32,
}

impl StepScale {
    /// The same step at `factor` times the learning rate.
    pub fn with_rate_factor(self, factor: f32) -> Self {
        Self { step_size: self.step_size * factor, ..self }
    }
}

/// Scales all gradients so their global L2 norm is at most `max_norm`
/// (PyTorch: `coef = min(1, max_norm / (norm + 1e-6))`); returns the norm
/// before clipping. The sum of squares is taken in f64, in order.
pub fn clip_grad_norm(grads: &mut [&mut [f32]], max_norm: f32) -> f32 {
    let sq: f64 = grads.iter().flat_map(|g| g.iter()).map(|&x| x as f64 * x as f64).sum();
    let norm = sq.sqrt() as f32;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for g in grads.iter_mut() {
            for x in g.iter_mut() {
                *x *= coef;
            }
        }
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_by_lr_in_the_gradient_sign() {
        // With bias correction the first Adam step is lr * sign(g) (up to eps).
        let mut adam = Adam::new(3, 0.9, 0.999, 1e-8);
        let mut p = [1.0f32, 1.0, 1.0];
        let s = adam.begin_step(0.1);
        adam.update(s, 0, &mut p, &[2.0, -0.5, 1e-3]);
        for (x, want) in p.iter().zip([0.9, 1.1, 0.9]) {
            assert!((x - want).abs() < 1e-4, "{x} vs {want}");
        }
    }

    #[test]
    fn clipping_bounds_the_global_norm() {
        let (mut a, mut b) = (vec![3.0f32], vec![4.0f32]);
        let n = clip_grad_norm(&mut [&mut a, &mut b], 1.0);
        assert_eq!(n, 5.0);
        assert!(((a[0] * a[0] + b[0] * b[0]).sqrt() - 1.0).abs() < 1e-5);
        let mut c = vec![0.1f32];
        clip_grad_norm(&mut [&mut c], 1.0);
        assert_eq!(c[0], 0.1);
    }
}
