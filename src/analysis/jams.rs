//! Jams as a start-up probability and a rate per grain discharged (issue #15 item 4).
//!
//! Model: P(jam in a discharge of N grains) = 1 − (1 − p₀)·exp(−λN). An arch can form
//! while the outlet opens (probability p₀: a jam before [`STARTUP_GRAINS`] grains have
//! left) or at any later grain with the same small chance λ (a Poisson process in the
//! grains discharged). From the records: S start-up jams, J later jams and F finished
//! discharges, with an exposure E = the grains discharged by every run that did not jam
//! at start-up (a later jam's own count, a finished run's whole count). The maximum-
//! likelihood estimates are p̂₀ = S / (S + J + F) and λ̂ = J / E (the start-up runs' few
//! grains are left out of E). Intervals: Clopper–Pearson for p₀, Garwood for λ (exact,
//! given E), each at 97.5% so that the prediction for N grains, taken from the pair of
//! bounds, holds at 95% or more (Bonferroni).

use crate::analysis::scale::discharged;
use crate::analysis::stats::{bisect, inc_beta, poisson_interval};
use crate::math::Real;
use crate::protocol::Outcome;
use crate::runner::Record;

/// A jam with fewer grains discharged counts as a start-up jam. **(choice)**: the first
/// check that can see a stopped flow is one jam interval (0.05 s) after the first
/// change; at these outlets about 30 grains leave in that time.
pub const STARTUP_GRAINS: u32 = 30;

/// The paper's jam fraction: about 25% of discharges of 5000 grains for D ≤ 6 d.
pub const PAPER_FRACTION: Real = 0.25;
/// The grains of the paper's discharge (6000 poured, stopped at 1000 left).
pub const PAPER_GRAINS: Real = 5000.0;

/// The fit of the model to a set of records.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JamFit {
    /// Start-up jams S.
    pub startup: u64,
    /// Later jams J.
    pub later: u64,
    /// Finished discharges F.
    pub finished: u64,
    /// Grains discharged by the runs that did not jam at start-up, E.
    pub exposure: u64,
    /// p̂₀ with its 97.5% interval.
    pub p0: (Real, Real, Real),
    /// λ̂ (per grain) with its 97.5% interval.
    pub lambda: (Real, Real, Real),
}

impl JamFit {
    /// Fits the model to the finished and jammed records (others are left out).
    pub fn of<'a>(records: impl IntoIterator<Item = &'a Record>) -> JamFit {
        JamFit::of_counts(records.into_iter().filter_map(|r| match r.outcome {
            Outcome::Jammed => Some((true, discharged(r))),
            Outcome::Finished => Some((false, discharged(r))),
            _ => None,
        }))
    }

    /// Fits the model to discharges given as (jammed, grains discharged).
    pub fn of_counts(runs: impl IntoIterator<Item = (bool, u32)>) -> JamFit {
        let (mut s, mut j, mut f, mut e) = (0u64, 0u64, 0u64, 0u64);
        for (jammed, out) in runs {
            if jammed && out < STARTUP_GRAINS {
                s += 1;
            } else if jammed {
                j += 1;
                e += out as u64;
            } else {
                f += 1;
                e += out as u64;
            }
        }
        let n = s + j + f;
        let p0 = if n == 0 {
            (Real::NAN, Real::NAN, Real::NAN)
        } else {
            let (lo, hi) = clopper_pearson(s, n, 0.975);
            (s as Real / n as Real, lo, hi)
        };
        let lambda = if e == 0 {
            (Real::NAN, Real::NAN, Real::NAN)
        } else {
            let (lo, hi) = poisson_interval(j, 0.975);
            let e = e as Real;
            (j as Real / e, lo / e, hi / e)
        };
        JamFit {
            startup: s,
            later: j,
            finished: f,
            exposure: e,
            p0,
            lambda,
        }
    }

    /// Realisations fitted.
    pub fn runs(&self) -> u64 {
        self.startup + self.later + self.finished
    }

    /// Its Markdown table cells: runs | start-up jams | later jams | p₀ \[interval\] |
    /// λ per 10⁴ grains \[interval\] | P(jam) for `grains` grains, % \[interval\].
    pub fn cells(&self, grains: Real) -> String {
        let f = crate::analysis::fmt_f;
        let (p, lo, hi) = self.predict(grains);
        format!(
            "{} | {} | {} | {} [{}, {}] | {} [{}, {}] | {}% [{}, {}]",
            self.runs(),
            self.startup,
            self.later,
            f(self.p0.0, 3),
            f(self.p0.1, 3),
            f(self.p0.2, 3),
            f(self.lambda.0 * 1e4, 2),
            f(self.lambda.1 * 1e4, 2),
            f(self.lambda.2 * 1e4, 2),
            f(p * 100.0, 0),
            f(lo * 100.0, 0),
            f(hi * 100.0, 0),
        )
    }

    /// P(jam) in a discharge of `grains` grains, with its (≥ 95%) interval.
    pub fn predict(&self, grains: Real) -> (Real, Real, Real) {
        let p = |p0: Real, l: Real| 1.0 - (1.0 - p0) * (-l * grains).exp();
        (
            p(self.p0.0, self.lambda.0),
            p(self.p0.1, self.lambda.1),
            p(self.p0.2, self.lambda.2),
        )
    }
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
