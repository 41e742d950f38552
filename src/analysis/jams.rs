//! Jams: how the chance of a jam per grain discharged changes along a discharge, and
//! the jam fraction of whole discharges against the paper's (issue #37 item 5).
//!
//! The paper reports about 25% of its discharges of 5000 grains (6000 poured, stopped
//! at 1000 left) jammed for D ≤ 6 d. A tier whose discharges are shorter can predict
//! that fraction only through a model of the hazard beyond what it observed; a constant
//! rate λ per grain is the simplest such model, and [`Hazard`] tests it against a
//! start-up/later split and a Weibull hazard by likelihood. Where the hazard changes, or
//! the discharges are much shorter than 5000 grains, no prediction is made: the paper's
//! fraction is compared only with discharges of the paper's own length
//! ([`fraction_test`]: the full-scale runs of the scale study).

use crate::analysis::stats::{bisect, inc_beta, poisson_interval};
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;

/// A jam with fewer grains discharged counts as a start-up jam. **(choice)**: the first
/// check that can see a stopped flow is one jam interval (0.05 s) after the first
/// change; at these outlets about 30 grains leave in that time.
pub const STARTUP_GRAINS: u32 = 30;

/// The paper's jam fraction: about 25% of discharges of 5000 grains for D ≤ 6 d.
pub const PAPER_FRACTION: Real = 0.25;
/// The grains of the paper's discharge (6000 poured, stopped at 1000 left).
pub const PAPER_GRAINS: Real = 5000.0;
/// The margin of "about 25%" **(choice)**: a jam fraction whose 95% interval lies
/// inside 25% ± 10 points reproduces it. The paper gives "~25%" with no error; 10
/// points is about the 95% half-width that 75 discharges give at 25%, as many as a
/// full-scale study can hope for.
pub const PAPER_FRACTION_MARGIN: Real = 0.10;

/// Grains that left the silo in a realisation.
pub fn discharged(r: &Record) -> u32 {
    let left = r.remaining.last().map_or(r.grains, |x| x.1);
    r.grains.saturating_sub(left)
}

/// Time at risk of a discharge, in grains: a finished run was at risk for every grain
/// it discharged (censored there); a jam after g grains formed while the (g + 1)-th was
/// due, taken at g + ½ (the middle of that grain's interval).
fn at_risk(jammed: bool, out: u32) -> Real {
    if jammed {
        out as Real + 0.5
    } else {
        out as Real
    }
}

/// The 95% point of χ² with one degree of freedom (the likelihood-ratio interval's
/// cut and the tests' critical value).
pub const CHI2_1_95: Real = 3.841458820694124;

/// P(χ²₁ ≥ x): the p-value of a likelihood-ratio statistic with one degree of freedom.
///
/// ```
/// use silo::analysis::jams::chi2_1_tail;
/// assert!((chi2_1_tail(3.841458820694124) - 0.05).abs() < 1e-12);
/// assert_eq!(chi2_1_tail(0.0), 1.0);
/// ```
pub fn chi2_1_tail(x: Real) -> Real {
    libm::erfc(libm::sqrt(0.5 * x.max(0.0)))
}

/// The per-grain jam hazard of a set of discharges and how it changes with the grains
/// discharged, against a constant rate λ (the model that would let a short discharge
/// predict a long one's jam fraction, 1 − exp(−λN)), by likelihood.
///
/// Two alternatives, each nested in the constant rate and tested by the likelihood
/// ratio (χ² with 1 df):
/// - **start-up and later**: λ₁ over the first [`STARTUP_GRAINS`] grains of a discharge,
///   λ₂ after (the break fixed before these data were seen: the first jam check);
///   λ̂ₖ = Jₖ/Eₖ, the jams and grains at risk in each part, with Garwood 95% intervals
///   given the exposure;
/// - **Weibull**: hazard h(g) = (k/θ)(g/θ)^(k−1), survival exp(−(g/θ)^k); k = 1 is the
///   constant rate, k < 1 a hazard that falls as the discharge goes on. k̂ by maximum of
///   the profile likelihood (θ̂^k = Σ gᵢ^k / J), its 95% interval where the profile lies
///   within χ²₁(0.95)/2 of the maximum.
///
/// Grains at risk per run: see `at_risk` (a jam after g grains at g + ½, a finished run
/// censored at its count). Coverage of the intervals and the size of the tests are
/// checked on synthetic discharges in `tests/statistics.rs`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hazard {
    /// Discharges fitted (finished or jammed).
    pub runs: u64,
    /// Jams J.
    pub jams: u64,
    /// Grains at risk E, over every run.
    pub exposure: Real,
    /// The most grains a finished run discharged: the longest discharge observed, and
    /// the furthest a prediction from these runs may go.
    pub longest: u32,
    /// Constant λ̂ = J/E per grain, with its Garwood 95% interval.
    pub constant: (Real, Real, Real),
    /// Jams in the first [`STARTUP_GRAINS`] grains, and λ̂₁ with its 95% interval.
    pub startup: (u64, Real, Real, Real),
    /// Jams after them, and λ̂₂ with its 95% interval.
    pub later: (u64, Real, Real, Real),
    /// Likelihood-ratio statistic and p-value of start-up/later against constant λ.
    pub piecewise_test: (Real, Real),
    /// Weibull shape k̂ with its 95% profile-likelihood interval (NaN without a jam).
    pub shape: (Real, Real, Real),
    /// Weibull scale θ̂ (grains).
    pub scale: Real,
    /// Likelihood-ratio statistic and p-value of the Weibull hazard against k = 1.
    pub weibull_test: (Real, Real),
}

impl Hazard {
    /// Fits the finished and jammed records (others are left out).
    pub fn of<'a>(records: impl IntoIterator<Item = &'a Record>) -> Hazard {
        Hazard::of_counts(records.into_iter().filter_map(|r| match r.outcome {
            Outcome::Jammed => Some((true, discharged(r))),
            Outcome::Finished => Some((false, discharged(r))),
            _ => None,
        }))
    }

    /// Fits discharges given as (jammed, grains discharged).
    pub fn of_counts(runs: impl IntoIterator<Item = (bool, u32)>) -> Hazard {
        let runs: Vec<(bool, Real)> = runs
            .into_iter()
            .map(|(j, out)| (j, at_risk(j, out)))
            .collect();
        let longest = runs
            .iter()
            .filter(|r| !r.0)
            .map(|r| r.1 as u32)
            .max()
            .unwrap_or(0);
        let jams = runs.iter().filter(|r| r.0).count() as u64;
        let exposure: Real = runs.iter().map(|r| r.1).sum();
        let b = STARTUP_GRAINS as Real;
        let (mut j1, mut e1, mut e2) = (0u64, 0.0, 0.0);
        for &(j, t) in &runs {
            e1 += t.min(b);
            e2 += (t - b).max(0.0);
            if j && t < b {
                j1 += 1;
            }
        }
        let j2 = jams - j1;
        let rate = |j: u64, e: Real| {
            if e > 0.0 {
                let (lo, hi) = poisson_interval(j, 0.95);
                (j as Real / e, lo / e, hi / e)
            } else {
                (Real::NAN, Real::NAN, Real::NAN)
            }
        };
        // j ln(j/e), 0 for no jams.
        let xlogx = |j: u64, e: Real| {
            if j == 0 {
                0.0
            } else {
                j as Real * libm::log(j as Real / e)
            }
        };
        let lr_piece = 2.0 * (xlogx(j1, e1) + xlogx(j2, e2) - xlogx(jams, exposure));
        let (shape, scale, weibull_test) = weibull(&runs);
        let (c, s, l) = (rate(jams, exposure), rate(j1, e1), rate(j2, e2));
        Hazard {
            runs: runs.len() as u64,
            jams,
            exposure,
            longest,
            constant: c,
            startup: (j1, s.0, s.1, s.2),
            later: (j2, l.0, l.1, l.2),
            piecewise_test: if jams > 0 && e2 > 0.0 {
                (lr_piece.max(0.0), chi2_1_tail(lr_piece))
            } else {
                (Real::NAN, Real::NAN)
            },
            shape,
            scale,
            weibull_test,
        }
    }

    /// The smaller p-value of the two tests against a constant rate, times 2
    /// (Bonferroni over the two): the hazard is shown to change with the grains
    /// discharged when this is below 0.05. NaN without a jam.
    pub fn changes(&self) -> Real {
        (2.0 * self.piecewise_test.1.min(self.weibull_test.1)).min(1.0)
    }
}

/// The Weibull fit of (jammed, grains at risk): (k̂ with its 95% interval, θ̂, (LR
/// statistic against k = 1, p-value)); NaN without a jam.
fn weibull(runs: &[(bool, Real)]) -> ((Real, Real, Real), Real, (Real, Real)) {
    let nan3 = (Real::NAN, Real::NAN, Real::NAN);
    let jams = runs.iter().filter(|r| r.0).count() as Real;
    let top = runs.iter().map(|r| r.1).fold(0.0, Real::max);
    if jams == 0.0 || top <= 0.0 {
        return (nan3, Real::NAN, (Real::NAN, Real::NAN));
    }
    // Grains at risk over the longest (for range), which shifts ℓ by a constant only.
    let t: Vec<(bool, Real)> = runs.iter().map(|&(j, x)| (j, x / top)).collect();
    let logs: Real = t.iter().filter(|r| r.0).map(|r| libm::log(r.1)).sum();
    // ℓ_p(k) = J ln k − J ln(S_k / J) + (k − 1) Σ_jams ln tᵢ − J, S_k = Σ tᵢ^k.
    let profile = |k: Real| {
        let s: Real = t.iter().map(|r| libm::pow(r.1, k)).sum();
        jams * libm::log(k) - jams * libm::log(s / jams) + (k - 1.0) * logs - jams
    };
    // Its slope, J/k − J S'_k/S_k + Σ ln tᵢ, falls with k (ℓ_p is concave).
    let slope = |k: Real| {
        let (mut s, mut ds) = (0.0, 0.0);
        for r in &t {
            let p = libm::pow(r.1, k);
            s += p;
            ds += p * libm::log(r.1);
        }
        jams / k - jams * ds / s + logs
    };
    let (lo, hi) = (1e-3, 20.0);
    let k = if slope(hi) > 0.0 {
        hi
    } else if slope(lo) < 0.0 {
        lo
    } else {
        bisect(lo, hi, |k| slope(k) > 0.0)
    };
    let top_l = profile(k);
    let inside = |x: Real| 2.0 * (top_l - profile(x)) <= CHI2_1_95;
    let k_lo = if inside(lo) {
        lo
    } else {
        bisect(lo, k, |x| !inside(x))
    };
    let k_hi = if inside(hi) {
        hi
    } else {
        bisect(k, hi, inside)
    };
    let s: Real = t.iter().map(|r| libm::pow(r.1, k)).sum();
    let theta = top * libm::pow(s / jams, 1.0 / k);
    let lr = (2.0 * (top_l - profile(1.0))).max(0.0);
    ((k, k_lo, k_hi), theta, (lr, chi2_1_tail(lr)))
}

/// The jam fraction of a set of discharges against a claimed fraction `paper`: k of n
/// jammed, the Clopper–Pearson 95% interval, and the evidence: for, two one-sided exact
/// binomial tests at 2.5% that the fraction lies within ±`margin` (absolute) of
/// `paper` (below 0.05 exactly when the interval lies inside); against, the exact
/// two-sided binomial test of `paper` (the probabilities no larger than the observed
/// one, summed: [`binomial_two_sided`]).
pub fn fraction_test(
    k: u64,
    n: u64,
    paper: Real,
    margin: Real,
) -> Option<((Real, Real, Real), crate::analysis::stats::Evidence)> {
    if n == 0 {
        return None;
    }
    let (lo, hi) = clopper_pearson(k, n, 0.95);
    let (a, b) = ((paper - margin).max(0.0), (paper + margin).min(1.0));
    // P(X ≥ k; a) and P(X ≤ k; b).
    let above = if k == 0 {
        1.0
    } else {
        inc_beta(k as Real, (n - k + 1) as Real, a)
    };
    let below = if k == n {
        1.0
    } else {
        inc_beta((n - k) as Real, (k + 1) as Real, 1.0 - b)
    };
    Some((
        (k as Real / n as Real, lo, hi),
        crate::analysis::stats::Evidence {
            for_claim: (2.0 * above.max(below)).min(1.0),
            against: binomial_two_sided(k, n, paper),
        },
    ))
}

/// The exact two-sided binomial test that `k` of `n` come from a success probability
/// `p` (0 < p < 1): the probabilities of every count no more likely than `k`, summed.
///
/// ```
/// use silo::analysis::jams::binomial_two_sided;
/// // 0 of 10 at p = 0.5: 2 × 0.5¹⁰ (the counts 0 and 10).
/// assert!((binomial_two_sided(0, 10, 0.5) - 2.0 / 1024.0).abs() < 1e-12);
/// assert!((binomial_two_sided(5, 10, 0.5) - 1.0).abs() < 1e-12);
/// ```
pub fn binomial_two_sided(k: u64, n: u64, p: Real) -> Real {
    let ln_pmf = |x: u64| {
        let (x, nn) = (x as Real, n as Real);
        libm::lgamma(nn + 1.0) - libm::lgamma(x + 1.0) - libm::lgamma(nn - x + 1.0)
            + x * libm::log(p)
            + (nn - x) * libm::log(1.0 - p)
    };
    let observed = ln_pmf(k);
    let two_sided: Real = (0..=n)
        .map(ln_pmf)
        .filter(|&l| l <= observed + 1e-7)
        .map(libm::exp)
        .sum();
    two_sided.min(1.0)
}

/// The exact (Clopper–Pearson) two-sided `level` interval of a binomial proportion
/// from `k` successes in `n` trials.
pub fn clopper_pearson(k: u64, n: u64, level: Real) -> (Real, Real) {
    let alpha = 0.5 * (1.0 - level);
    let (k, n) = (k as Real, n as Real);
    // The p at which I_p(a, b) = target, by bisection (increasing in p).
    let inverse = |a: Real, b: Real, target: Real| bisect(0.0, 1.0, |p| inc_beta(a, b, p) < target);
    let lower = if k == 0.0 {
        0.0
    } else {
        inverse(k, n - k + 1.0, alpha)
    };
    let upper = if k == n {
        1.0
    } else {
        inverse(k + 1.0, n - k, 1.0 - alpha)
    };
    (lower, upper)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A constant hazard is not rejected; jams bunched at the start of every discharge
    /// give a Weibull shape below 1 and reject it.
    #[test]
    fn the_hazard_tests_see_a_falling_rate_and_not_a_constant_one() {
        // 200 discharges of 500 grains; a jam every 2000 grains, spread evenly in g.
        let even: Vec<(bool, u32)> = (0..200u32)
            .map(|i| {
                if i % 20 == 0 {
                    (true, 25 * (i / 20) * 2 + 10)
                } else {
                    (false, 500)
                }
            })
            .collect();
        let h = Hazard::of_counts(even.iter().copied());
        assert_eq!((h.runs, h.jams), (200, 10));
        assert!(h.weibull_test.1 > 0.05, "{h:?}");
        assert!(h.shape.1 < 1.0 && 1.0 < h.shape.2, "{h:?}");
        // The same jams, all in the first 20 grains.
        let early: Vec<(bool, u32)> = (0..200u32)
            .map(|i| {
                if i % 20 == 0 {
                    (true, 2 + i / 20)
                } else {
                    (false, 500)
                }
            })
            .collect();
        let h = Hazard::of_counts(early.iter().copied());
        assert!(h.shape.0 < 0.5 && h.shape.2 < 1.0, "{h:?}");
        assert!(
            h.weibull_test.1 < 1e-3 && h.piecewise_test.1 < 1e-3,
            "{h:?}"
        );
        assert_eq!((h.startup.0, h.later.0), (10, 0));
        assert!(h.changes() < 0.05);
        assert_eq!(h.longest, 500);
        // No jam: nothing to fit.
        let none = Hazard::of_counts([(false, 500); 10]);
        assert!(none.shape.0.is_nan() && none.constant.0 == 0.0);
    }

    /// The fraction test's edges: 8 of 28 (29%, interval 13–49%) is consistent with
    /// 25%; 0 of 28 excludes it; 250 of 1000 reproduces it within ±10 points.
    #[test]
    fn the_fraction_test_reads_its_interval() {
        use crate::analysis::stats::Verdict;
        let v = |k, n| fraction_test(k, n, 0.25, 0.1).unwrap();
        let (f, ev) = v(8, 28);
        assert!(
            (f.1 - 0.132).abs() < 1e-3 && (f.2 - 0.487).abs() < 1e-3,
            "{f:?}"
        );
        assert_eq!(ev.verdict(0.05), Verdict::Consistent);
        assert!(ev.against > 0.5, "{ev:?}");
        assert_eq!(v(0, 28).1.verdict(0.05), Verdict::Contradicted);
        assert_eq!(v(250, 1000).1.verdict(0.05), Verdict::Reproduced);
        // Just outside [15%, 35%] against just inside: 20 of 100 has the 95% interval
        // 12.7–29.2% (its lower end below 15%), 25 of 100 has 16.9–34.7%.
        assert_eq!(v(20, 100).1.verdict(0.05), Verdict::Consistent);
        let (f, ev) = v(25, 100);
        assert!(f.1 > 0.15 && f.2 < 0.35, "{f:?}");
        assert_eq!(ev.verdict(0.05), Verdict::Reproduced);
        assert!(fraction_test(0, 0, 0.25, 0.1).is_none());
    }

    #[test]
    fn clopper_pearson_matches_known_values() {
        // 95%: 0 of 10 → [0, 0.3085]; 3 of 10 → [0.0667, 0.6525]; 10 of 10 → [0.6915, 1].
        let (lo, hi) = clopper_pearson(0, 10, 0.95);
        assert!(lo == 0.0 && (hi - 0.3085).abs() < 1e-4, "{lo} {hi}");
        let (lo, hi) = clopper_pearson(3, 10, 0.95);
        assert!(
            (lo - 0.0667).abs() < 1e-4 && (hi - 0.6525).abs() < 1e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = clopper_pearson(10, 10, 0.95);
        assert!((lo - 0.6915).abs() < 1e-4 && hi == 1.0, "{lo} {hi}");
    }
}
