//! ⟨s⟩ where the tail test rejects exponential sizes: the mean of the Weibull fit (the
//! alternative the test prefers) with its profile-likelihood interval.
//!
//! A size of s whole grains is a continuous Weibull size X in [s, s + 1) (interval
//! censored), an open avalanche of c grains X ≥ c. With shape k, mean μ and scale θ =
//! μ/Γ(1 + 1/k), survival S(x) = exp(−(x/θ)^k), the log-likelihood ℓ(k, μ) sums
//! ln(S(s) − S(s + 1)) over the clogs and ln S(c) over the open avalanches: the exact
//! likelihood of whole-grain sizes (at k = 1, the geometric one). The profile ℓ_p(μ) =
//! max_k ℓ(k, μ) (golden section on ln k over [0.05, 20]); μ̂ its maximum; the 95%
//! interval where 2(ℓ_p(μ̂) − ℓ_p(μ)) ≤ χ²₁(0.95). Reported less ½ (⟨s⟩ = E⌊X⌋ ≈ E X
//! − ½), in whole grains.

use crate::analysis::jams::CHI2_1_95;
use crate::math::{ln, Real};

/// ℓ(k, μ) of whole-grain sizes (clogs) and open ones (censored), each given as
/// (ln s, ln(s + 1)) and ln c (ln 0 = −∞ for a size of 0).
fn loglik(sizes: &[(Real, Real)], open: &[Real], k: Real, mu: Real) -> Real {
    let ln_theta = ln(mu / libm::tgamma(1.0 + 1.0 / k));
    let h = |ln_x: Real| libm::exp(k * (ln_x - ln_theta));
    // ln(S(s) − S(s + 1)) = −H(s) + ln(1 − e^{−(H(s+1) − H(s))}), H = −ln S.
    let clogs: Real = sizes
        .iter()
        .map(|&(a, b)| {
            let (a, b) = (h(a), h(b));
            -a + ln(-libm::expm1(a - b))
        })
        .sum();
    clogs - open.iter().map(|&c| h(c)).sum::<Real>()
}

/// Golden section for the maximum of `f` over [lo, hi] (40 steps, one evaluation
/// each): (the argument, the maximum).
fn golden_max(mut lo: Real, mut hi: Real, f: impl Fn(Real) -> Real) -> (Real, Real) {
    let r = 0.5 * (libm::sqrt(5.0) - 1.0);
    let (mut a, mut b) = (hi - r * (hi - lo), lo + r * (hi - lo));
    let (mut fa, mut fb) = (f(a), f(b));
    for _ in 0..40 {
        if fa > fb {
            (hi, b, fb) = (b, a, fa);
            a = hi - r * (hi - lo);
            fa = f(a);
        } else {
            (lo, a, fa) = (a, b, fb);
            b = lo + r * (hi - lo);
            fb = f(b);
        }
    }
    if fa > fb {
        (a, fa)
    } else {
        (b, fb)
    }
}

/// ℓ_p(μ): the best shape at mean μ.
fn profile(sizes: &[(Real, Real)], open: &[Real], mu: Real) -> Real {
    golden_max(ln(0.05), ln(20.0), |u| {
        loglik(sizes, open, libm::exp(u), mu)
    })
    .1
}

/// The point where `inside` turns false between `a` (inside) and `b` (outside), by
/// 50 halvings of ln.
fn edge(a: Real, b: Real, inside: impl Fn(Real) -> bool) -> Real {
    let (mut a, mut b) = (ln(a), ln(b));
    for _ in 0..50 {
        let m = 0.5 * (a + b);
        if inside(libm::exp(m)) {
            a = m;
        } else {
            b = m;
        }
    }
    libm::exp(0.5 * (a + b))
}

/// ⟨s⟩ with its 95% profile-likelihood interval from complete sizes `sizes` and open
/// ones `open_sizes`, as (value, low, high) (see the module docs); NaN without a
/// complete avalanche.
pub fn mean_interval(sizes: &[u32], open_sizes: &[u32]) -> (Real, Real, Real) {
    let clogs: Vec<(Real, Real)> = sizes
        .iter()
        .map(|&s| (ln(s as Real), ln(s as Real + 1.0)))
        .collect();
    let open: Vec<Real> = open_sizes
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| ln(c as Real))
        .collect();
    if clogs.is_empty() {
        return (Real::NAN, Real::NAN, Real::NAN);
    }
    let total: u64 = sizes.iter().chain(open_sizes).map(|&s| s as u64).sum();
    let rough = (total as Real / clogs.len() as Real).max(1.0);
    let l = |mu: Real| profile(&clogs, &open, mu);
    let (u, top) = golden_max(ln(rough / 20.0), ln(rough * 20.0), |u| l(libm::exp(u)));
    let mu = libm::exp(u);
    let inside = |m: Real| 2.0 * (top - l(m)) <= CHI2_1_95;
    let (mut a, mut b) = (mu / 2.0, mu * 2.0);
    while inside(a) && a > mu * 1e-6 {
        a /= 2.0;
    }
    while inside(b) && b < mu * 1e6 {
        b *= 2.0;
    }
    (
        mu - 0.5,
        edge(mu, a, inside) - 0.5,
        edge(mu, b, inside) - 0.5,
    )
}
