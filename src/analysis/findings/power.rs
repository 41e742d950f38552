//! The power model of the findings: the paper's effects through Beverloo's law, the
//! power of each row's test on the tier's design by simulation, and the normal
//! approximation for the rows tested against a band about the paper's value (C̃, δk).

use crate::analysis::beverloo::Beverloo;
use crate::analysis::stats::{Evidence, FAMILY_ALPHA};
use crate::analysis::{pool, System, SystemRates};
use crate::engine::geometry::Container;
use crate::math::Real;

/// The paper's δk at 45° and 70° (Fig. 5b), in d.
pub const PAPER_DK: [(Real, Real); 2] = [(45.0, 0.5), (70.0, 0.9)];
/// Draws of the power simulation, and its seed.
pub const POWER_DRAWS: usize = 4000;
/// Seed of the power simulation.
pub const POWER_SEED: u64 = 37;

/// Standard normal distribution function.
pub fn phi(x: Real) -> Real {
    0.5 * (1.0 + libm::erf(x / std::f64::consts::SQRT_2))
}

/// The probability of a *reproduced* verdict from [`crate::analysis::stats::within`] at
/// level `alpha` (its (1 − α) interval inside centre ± margin, relative) if the paper
/// is right, v ~ N(centre, e): |v − centre| ≤ centre·margin − t e, with t the
/// t quantile at 1 − α/2 on `df` degrees of freedom (normal approximation of v; the
/// bootstrap fit is too slow to simulate a few thousand times). Its *against* test
/// (the 95% interval wholly outside) cannot reject where the interval lies inside.
///
/// ```
/// use silo::analysis::findings::band_power;
/// // The margin is 0.05; at e = 0.01 and t ≈ 1.96 the interval fits if |v − 0.5| ≤ 0.0304.
/// let p = band_power(0.01, 0.5, 0.1, 1e6, 0.05);
/// assert!((p - 0.9978).abs() < 1e-3, "{p}");
/// // An interval wider than the band never fits.
/// assert_eq!(band_power(0.03, 0.5, 0.1, 1e6, 0.05), 0.0);
/// ```
pub fn band_power(e: Real, centre: Real, margin: Real, df: Real, alpha: Real) -> Real {
    let t = crate::analysis::stats::t_quantile(1.0 - 0.5 * alpha, df);
    let room = (centre * margin).abs() / e - t;
    if room > 0.0 {
        2.0 * phi(room) - 1.0
    } else {
        0.0
    }
}

/// The paper's effects on W through Beverloo's law with our k(0) (W ∝ (D − k d)^1.5,
/// δk(45°) = 0.5 d, δk(70°) = 0.9 d), and the power of a test on the tier's design at
/// the measured scatter, by simulation: every system of the scene drawn again with its
/// own number of runs, pooled as the analysis pools them, and the row's own test run.
#[derive(Clone, Debug, PartialEq)]
pub struct RateModel {
    /// Pooled relative scatter of one realisation's W, and its df.
    pub sp: Real,
    /// Its degrees of freedom.
    pub df: usize,
    /// Our k(0) (d).
    pub k0: Real,
    /// Every system of the scene with its runs that have a rate.
    pub design: Vec<(System, usize)>,
}

impl RateModel {
    /// From the scene's rates and its Beverloo fit (None without k(0) or a scatter).
    pub fn of(rates: &[SystemRates], b: &Beverloo) -> Option<RateModel> {
        let k0 = b.angles.iter().position(|&a| a == 0.0).map(|i| b.k[i].0)?;
        let first = rates.first()?;
        if !(first.rel_sd.is_finite() && first.df > 0 && k0.is_finite()) {
            return None;
        }
        Some(RateModel {
            sp: first.rel_sd,
            df: first.df,
            k0,
            design: rates
                .iter()
                .filter(|s| !s.rates.is_empty())
                .map(|s| (s.system, s.rates.len()))
                .collect(),
        })
    }

    /// The paper's δk at an angle (0 at 0°), where it gives one.
    pub fn paper_dk(angle: Real) -> Option<Real> {
        if angle == 0.0 {
            return Some(0.0);
        }
        PAPER_DK.iter().find(|x| x.0 == angle).map(|x| x.1)
    }

    /// The paper's W at a silo system, up to a constant (None where the paper gives no
    /// δk or for a hopper).
    pub fn paper_w(&self, s: &System) -> Option<Real> {
        if s.container != Container::Silo {
            return None;
        }
        let dk = RateModel::paper_dk(s.angle_deg)?;
        Some((s.outlet_d - self.k0 + dk).max(0.0).powf(1.5))
    }

    /// Whether the paper gives W at every silo system the test `uses`.
    pub fn covers(&self, uses: impl Fn(&System) -> bool) -> bool {
        self.design
            .iter()
            .filter(|(s, _)| uses(s))
            .all(|(s, _)| self.paper_w(s).is_some())
    }

    /// The row's *for* p-value in each of `draws` simulated data sets (+∞ where a draw
    /// contradicts the claim or has no test), with `n` runs per system (None: the
    /// design's own), the systems without a paper value drawn around 1 (they enter the
    /// pooled scatter only). Seeded: the same bits on every machine.
    pub fn simulate(
        &self,
        test: &dyn Fn(&[SystemRates]) -> Option<Evidence>,
        n: Option<usize>,
        draws: usize,
        seed: u64,
    ) -> Vec<Real> {
        let mut rng = crate::rng::Stream::new(seed);
        (0..draws)
            .map(|_| {
                let mut rates: Vec<SystemRates> = self
                    .design
                    .iter()
                    .map(|&(s, own)| {
                        let w = self.paper_w(&s).unwrap_or(1.0);
                        let rates = (0..n.unwrap_or(own))
                            .map(|_| w * (1.0 + self.sp * rng.normal()))
                            .collect();
                        SystemRates::of_rates(s, rates)
                    })
                    .collect();
                pool(&mut rates);
                match test(&rates) {
                    Some(e) if e.against >= FAMILY_ALPHA => e.for_claim,
                    _ => Real::INFINITY,
                }
            })
            .collect()
    }

    /// The smallest n per system (2 to 400) at which the simulated power at `alpha`
    /// reaches 80% ([`POWER_DRAWS`]/4 draws each, a planning value to about ±2%), by
    /// doubling and then bisection (power grows with n); None beyond 400.
    pub fn n_for_80(
        &self,
        test: &dyn Fn(&[SystemRates]) -> Option<Evidence>,
        alpha: Real,
    ) -> Option<usize> {
        let power = |n: usize| {
            let p = self.simulate(test, Some(n), POWER_DRAWS / 4, POWER_SEED + n as u64);
            p.iter().filter(|&&x| x < alpha).count() as Real / p.len() as Real
        };
        // Doubling: the first n (2, 4, …, 400) with 80%.
        let mut hi = 2usize;
        while power(hi) < 0.8 {
            if hi == 400 {
                return None;
            }
            hi = (2 * hi).min(400);
        }
        let mut lo = (hi / 2).max(1);
        if hi == 2 {
            return Some(2);
        }
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if power(mid) >= 0.8 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi.max(2))
    }

    /// W(70°)/W(0) at outlet `dd` under the paper's δk.
    pub fn ratio(&self, dd: Real) -> Real {
        let w = |dk: Real| (dd - self.k0 + dk).max(0.0).powf(1.5);
        w(0.9) / w(0.0)
    }

    /// The power of "the ratio falls at each step in D" at n per system as the product
    /// of the steps' one-sided powers (normal approximation treating the steps as
    /// independent, which they are not where two steps share an outlet's ratio): the
    /// formula an earlier report used, kept to compare with the simulation.
    pub fn larger_formula(&self, outlets: &[Real], n: Real) -> Real {
        let t95 = crate::analysis::stats::t_quantile(0.95, self.df as Real);
        outlets
            .windows(2)
            .map(|p| {
                let (ra, rc) = (self.ratio(p[0]), self.ratio(p[1]));
                let se = (ra * ra + rc * rc).sqrt() * self.sp * (2.0 / n).sqrt();
                phi((ra - rc) / se - t95)
            })
            .product()
    }
}
