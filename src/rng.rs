//! The project's random numbers: one ChaCha8 stream (`rand_chacha`, whose output is
//! fixed by the cipher) and our own few samplers on it, so that no bit of a result
//! depends on a crate's sampling code, which may change in any release.

use crate::math::Real;
use rand_chacha::rand_core::{Rng as _, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A seeded stream of random numbers.
#[derive(Clone, Debug)]
pub struct Stream(ChaCha8Rng);

impl Stream {
    /// The ChaCha8 stream of `seed` (`seed_from_u64`).
    pub fn new(seed: u64) -> Stream {
        Stream(ChaCha8Rng::seed_from_u64(seed))
    }

    /// The stream's next 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// A uniform sample of [lo, hi): the next 64 bits' top 53 as a fraction of 2⁵³,
    /// scaled. Exactly `lo + (hi - lo) * u` with u = k / 2⁵³.
    ///
    /// ```
    /// let mut s = silo::rng::Stream::new(1);
    /// let x = s.uniform(-1.0, 1.0);
    /// assert!((-1.0..1.0).contains(&x));
    /// ```
    pub fn uniform(&mut self, lo: Real, hi: Real) -> Real {
        let u = (self.next_u64() >> 11) as Real * (1.0 / (1u64 << 53) as Real);
        lo + (hi - lo) * u
    }

    /// [`Stream::uniform`] over a range.
    pub fn range(&mut self, r: std::ops::Range<Real>) -> Real {
        self.uniform(r.start, r.end)
    }

    /// A standard normal sample (Box–Muller on two uniforms, the cosine branch; `libm`
    /// functions, so the same bits everywhere).
    pub fn normal(&mut self) -> Real {
        let u1 = 1.0 - self.uniform(0.0, 1.0); // (0, 1]: ln is finite
        let u2 = self.uniform(0.0, 1.0);
        (-2.0 * crate::math::ln(u1)).sqrt() * crate::math::cos(2.0 * std::f64::consts::PI * u2)
    }

    /// A uniform integer in [0, n), n ≥ 1, without bias: 64-bit draws above the
    /// largest multiple of n are drawn again.
    pub fn below(&mut self, n: usize) -> usize {
        assert!(n >= 1, "below(0)");
        let n = n as u64;
        let zone = u64::MAX - u64::MAX % n;
        loop {
            let x = self.next_u64();
            if x < zone {
                return (x % n) as usize;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stream_is_pinned_and_samples_stay_in_range() {
        // ChaCha8 from seed_from_u64 is fixed by the cipher (the same in rand_chacha
        // 0.3 and 0.10); a change here changes every pour.
        let mut s = Stream::new(17653452136479794111);
        assert_eq!(s.next_u64(), 2418994928720831926);
        assert_eq!(s.next_u64(), 8644234622725141863);
        let mut s = Stream::new(3);
        for _ in 0..10_000 {
            let x = s.uniform(2.0, 3.0);
            assert!((2.0..3.0).contains(&x));
            assert!(s.below(7) < 7);
        }
        // below is uniform: each of 5 values within 5 sigma of 2000 in 10000 draws.
        let mut counts = [0; 5];
        for _ in 0..10_000 {
            counts[s.below(5)] += 1;
        }
        assert!(
            counts.iter().all(|&c| (c as i64 - 2000).abs() < 200),
            "{counts:?}"
        );
    }
}
