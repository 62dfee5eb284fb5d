//! Seeded, reproducible sampling of problem parameters.

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

/// Random numbers for sampling `theta`: sample `i` of seed `s` is a pure function of
/// `(s, i)`, whatever was drawn before it and on whichever thread.
///
/// ChaCha8 keyed by the seed, one stream per sample index. Uniform numbers are
/// `lo + (hi - lo) * k / 2^53` with `k` the top 53 bits of one 64-bit draw, written out
/// here rather than taken from a distribution crate so that the mapping never changes
/// under us.
#[derive(Debug, Clone)]
pub struct Sampler {
    rng: ChaCha8Rng,
}

impl Sampler {
    /// The generator for sample `index` of `seed`.
    pub fn for_sample(seed: u64, index: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(index);
        Self { rng }
    }

    /// A number uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let k = self.rng.next_u64() >> 11;
        let u = k as f64 * (1.0 / (1u64 << 53) as f64);
        lo + (hi - lo) * u
    }

    /// Shuffles `items` in place (Fisher-Yates, one draw per position from the end), so
    /// that a seeded order is the same on every machine.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = ((self.uniform(0.0, 1.0) * (i + 1) as f64) as usize).min(i);
            items.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_independent_of_order() {
        let a: Vec<f64> = (0..4).map(|_| Sampler::for_sample(7, 3).uniform(0.0, 1.0)).collect();
        assert!(a.windows(2).all(|p| p[0] == p[1]));
        let mut s3 = Sampler::for_sample(7, 3);
        let mut s4 = Sampler::for_sample(7, 4);
        assert_ne!(s3.uniform(0.0, 1.0), s4.uniform(0.0, 1.0));
    }

    #[test]
    fn shuffle_is_a_seeded_permutation() {
        let mut a: Vec<usize> = (0..50).collect();
        let mut b = a.clone();
        Sampler::for_sample(3, 1).shuffle(&mut a);
        Sampler::for_sample(3, 1).shuffle(&mut b);
        assert_eq!(a, b);
        assert_ne!(a, (0..50).collect::<Vec<_>>());
        let mut sorted = a.clone();
        sorted.sort();
        assert_eq!(sorted, (0..50).collect::<Vec<_>>());
        let mut empty: [u8; 0] = [];
        Sampler::for_sample(3, 1).shuffle(&mut empty);
    }

    #[test]
    fn uniform_stays_in_range() {
        let mut s = Sampler::for_sample(1, 0);
        for _ in 0..10_000 {
            let x = s.uniform(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&x));
        }
    }
}
