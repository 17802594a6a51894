//! Tick-latency histogram without allocation: log-linear buckets (8 per
//! power of two) from 64 ns to ~17 s, so percentiles are within ~9%.

/// Sub-buckets per power of two.
const SUB: usize = 8;
/// Powers of two covered, starting at 2^6 ns.
const OCTAVES: usize = 28;
const MIN_SHIFT: u32 = 6;

/// A latency histogram.
#[derive(Clone, Debug)]
pub struct LatencyHistogram {
    counts: [u64; SUB * OCTAVES + 1],
    total: u64,
    max: u64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self { counts: [0; SUB * OCTAVES + 1], total: 0, max: 0 }
    }
}

impl LatencyHistogram {
    fn bucket(ns: u64) -> usize {
        let v = ns.max(1 << MIN_SHIFT);
        let octave = (63 - v.leading_zeros()) - MIN_SHIFT;
        let sub = ((v >> (octave + MIN_SHIFT - 3)) & (SUB as u64 - 1)) as usize;
        ((octave as usize) * SUB + sub).min(SUB * OCTAVES)
    }

    fn bucket_upper(b: usize) -> u64 {
        let (octave, sub) = ((b / SUB) as u32, (b % SUB) as u64);
        ((SUB as u64 + sub + 1) << (octave + MIN_SHIFT)) / SUB as u64
    }

    /// Records one latency.
    pub fn record(&mut self, ns: u64) {
        self.counts[Self::bucket(ns)] += 1;
        self.total += 1;
        self.max = self.max.max(ns);
    }

    /// Samples recorded.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// Largest latency seen, ns.
    pub fn max(&self) -> u64 {
        self.max
    }

    /// Upper edge of the bucket holding the `q`-quantile (0..=1), ns; 0 when empty.
    pub fn quantile(&self, q: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (b, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return Self::bucket_upper(b).min(self.max);
            }
        }
        self.max
    }

    /// Non-empty buckets as (upper edge ns, count), in order.
    pub fn buckets(&self) -> impl Iterator<Item = (u64, u64)> + '_ {
        self.counts.iter().enumerate().filter(|(_, c)| **c > 0).map(|(b, &c)| (Self::bucket_upper(b), c))
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_within_the_bucket_resolution() {
        let mut h = LatencyHistogram::default();
        for ns in 1..=10_000u64 {
            h.record(ns * 10); // 10 ns .. 100 us, uniform
        }
        for (q, want) in [(0.5, 50_000.0), (0.99, 99_000.0)] {
            let got = h.quantile(q) as f64;
            assert!((got - want).abs() / want < 0.13, "q{q}: {got} vs {want}");
        }
        assert_eq!(h.max(), 100_000);
        assert_eq!(h.count(), 10_000);
        assert!(h.quantile(1.0) <= h.max());
    }

    #[test]
    fn buckets_are_monotonic() {
        let mut last = 0;
        for ns in (64..10_000_000u64).step_by(997) {
            let b = LatencyHistogram::bucket(ns);
            assert!(b >= last);
            assert!(LatencyHistogram::bucket_upper(b) >= ns, "{ns} above its bucket");
            last = b;
        }
        assert_eq!(LatencyHistogram::default().quantile(0.5), 0);
    }
}
