//! The cross-entropy method over a [`Motion`]'s numbers (the scoop's
//! keyframes and ramps, then the toss), as the motion searches use it: draw
//! a population around a mean, score it on starts shared by the whole
//! generation, move the mean to the elite's weighted mean and the std
//! towards the elite's spread, never below a floor (so the search keeps
//! exploring after a lucky generation).

use super::scripted::{Motion, NK, NP, TossParams, gauss};

/// Numbers in a motion: the scoop's, then the toss's.
pub const N: usize = NP + 8;

/// What a motion did over a set of starts: (loaded, in the scoop when the
/// scoop ended, fell).
pub type Outcome = (usize, usize, usize);

/// A candidate's fitness: a load counts most, a scoop that held the cube is
/// partial credit, a fall a penalty.
pub fn fitness(o: Outcome) -> f32 {
    o.0 as f32 + 0.3 * o.1 as f32 - 0.5 * o.2 as f32
}

/// Sums per motion the (loaded, scooped, fell) runs of `jobs` (motion,
/// start) pairs, in the order the runs came back.
pub fn tally(motions: usize, jobs: &[(usize, usize)], runs: &[(bool, bool, bool)]) -> Vec<Outcome> {
    let mut out = vec![(0, 0, 0); motions];
    for (&(i, _), o) in jobs.iter().zip(runs) {
        out[i].0 += o.0 as usize;
        out[i].1 += o.1 as usize;
        out[i].2 += o.2 as usize;
    }
    out
}

/// The header of [`MotionSearch::progress`]'s lines, `starts` a generation.
pub fn progress_header(starts: usize) -> String {
    format!("gen | mean: loads scooped falls of {starts} | best candidate | sigma (scoop rad) | s")
}

/// A motion's numbers as one vector.
pub fn to_vector(m: &Motion) -> [f32; N] {
    core::array::from_fn(|i| if i < NP { m.scoop[i] } else { m.toss.0[i - NP] })
}

/// The motion of a vector: ramps at least one step, the toss clamped into
/// [`TossParams::RANGE`].
pub fn to_motion(x: &[f32; N]) -> Motion {
    let mut scoop = [0.0; NP];
    scoop.copy_from_slice(&x[..NP]);
    for d in &mut scoop[NP - NK..] {
        *d = d.max(1.0);
    }
    let toss = TossParams(core::array::from_fn(|i| {
        let (lo, hi) = TossParams::RANGE[i];
        x[NP + i].clamp(lo, hi)
    }));
    Motion { scoop, toss }
}

/// The initial search std of each number: rad for keyframes, steps for
/// ramps, 4% of the range for the toss.
pub fn initial_sigma() -> [f32; N] {
    core::array::from_fn(|i| match i {
        i if i < NP - NK => 0.06,
        i if i < NP => 1.0,
        i => 0.04 * (TossParams::RANGE[i - NP].1 - TossParams::RANGE[i - NP].0),
    })
}

/// The search's state: a mean motion and a std per number.
#[derive(Clone, Debug)]
pub struct MotionSearch {
    /// The mean, as numbers ([`to_vector`]).
    pub mean: [f32; N],
    /// The std of each number.
    pub sigma: [f32; N],
}

impl MotionSearch {
    /// A search from `start` at `scale` times [`initial_sigma`].
    pub fn new(start: &Motion, scale: f32) -> Self {
        Self { mean: to_vector(start), sigma: initial_sigma().map(|s| s * scale) }
    }

    /// `pop` candidates: the mean first, then Gaussian draws around it.
    pub fn sample(&self, rng: &mut impl rand::Rng, pop: usize) -> Vec<[f32; N]> {
        let mut xs = vec![self.mean];
        for _ in 1..pop {
            xs.push(core::array::from_fn(|i| self.mean[i] + gauss(rng) * self.sigma[i]));
        }
        xs
    }

    /// Moves the search to the best quarter of `xs` by `fitness` (higher is
    /// better): log-weighted recombination, as CMA-ES weights its parents,
    /// and the std 60% old, 40% the elite's spread, at least 15% of
    /// [`initial_sigma`]. Returns the order of the candidates, best first.
    pub fn update(&mut self, xs: &[[f32; N]], fitness: &[f32]) -> Vec<usize> {
        let elite = (xs.len() / 4).max(2).min(xs.len());
        let mut order: Vec<usize> = (0..xs.len()).collect();
        order.sort_by(|&i, &j| fitness[j].total_cmp(&fitness[i]));
        let w: Vec<f32> = (0..elite).map(|r| ((elite as f32 + 0.5).ln() - (r as f32 + 1.0).ln()).max(0.0)).collect();
        let ws: f32 = w.iter().sum();
        let new: [f32; N] =
            core::array::from_fn(|i| order[..elite].iter().zip(&w).map(|(&c, wi)| xs[c][i] * wi).sum::<f32>() / ws);
        let floor = initial_sigma();
        for i in 0..N {
            let var =
                order[..elite].iter().zip(&w).map(|(&c, wi)| wi * (xs[c][i] - self.mean[i]).powi(2)).sum::<f32>() / ws;
            self.sigma[i] = (0.6 * self.sigma[i] + 0.4 * var.sqrt()).max(0.15 * floor[i]);
        }
        self.mean = new;
        order
    }

    /// One generation: `pop` candidates (the mean first) scored together by
    /// `score`, then [`Self::update`] by [`fitness`]. Returns the mean's
    /// outcome and the best candidate's.
    pub fn generation(
        &mut self,
        rng: &mut impl rand::Rng,
        pop: usize,
        score: impl FnOnce(&[Motion]) -> Vec<Outcome>,
    ) -> (Outcome, Outcome) {
        let xs = self.sample(rng, pop);
        let ms: Vec<Motion> = xs.iter().map(to_motion).collect();
        let sc = score(&ms);
        let f: Vec<f32> = sc.iter().map(|&o| fitness(o)).collect();
        let order = self.update(&xs, &f);
        (sc[0], sc[order[0]])
    }

    /// Generation `g`'s line under [`progress_header`].
    pub fn progress(&self, g: usize, mean: Outcome, best: Outcome, seconds: f32) -> String {
        format!(
            "{g:>3} | {:>2} {:>2} {:>2} | {:>2} {:>2} {:>2} | {:.3} | {seconds:.0}",
            mean.0,
            mean.1,
            mean.2,
            best.0,
            best.1,
            best.2,
            self.keyframe_sigma()
        )
    }

    /// The mean keyframe std (rad), the search's width in one number.
    pub fn keyframe_sigma(&self) -> f32 {
        self.sigma[..NP - NK].iter().sum::<f32>() / (NP - NK) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_motion_survives_the_round_trip_through_its_numbers() {
        let m = Motion::HANDOVER;
        let back = to_motion(&to_vector(&m));
        assert_eq!(back.scoop, m.scoop);
        assert_eq!(back.toss.0, m.toss.0);
    }

    #[test]
    fn the_search_moves_towards_the_fitter_candidates() {
        // Fitness rewards the first number alone: the mean must move up it.
        let mut s = MotionSearch::new(&Motion::HANDOVER, 1.0);
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(3);
        let start = s.mean[0];
        for _ in 0..10 {
            let xs = s.sample(&mut rng, 16);
            let f: Vec<f32> = xs.iter().map(|x| x[0]).collect();
            let order = s.update(&xs, &f);
            assert!(f[order[0]] >= f[order[15]]);
        }
        assert!(s.mean[0] > start + 0.1, "{} -> {}", start, s.mean[0]);
        assert!(s.sigma.iter().zip(initial_sigma()).all(|(a, b)| *a >= 0.15 * b - 1e-6));
    }
}
