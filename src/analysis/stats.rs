//! Small-sample statistics: Student's t distribution (for intervals from a pooled
//! variance with few degrees of freedom) and the pooled within-system scatter of W.
//!
//! The t distribution's CDF comes from the regularised incomplete beta function
//! (continued fraction, Lentz's method), its quantiles by bisection on the CDF: slow
//! next to a table, exact to 1e-12, and the same bits on every machine (`libm`).

use crate::math::{ln, Real};

fn ln_gamma(x: Real) -> Real {
    libm::lgamma(x)
}

/// The continued fraction of the incomplete beta function (x < (a+1)/(a+b+2)).
fn beta_cf(a: Real, b: Real, x: Real) -> Real {
    let tiny = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    // One step of Lentz's method for the next partial numerator `aa`: the factor h
    // is multiplied by.
    let step = |aa: Real, c: &mut Real, d: &mut Real| {
        *d = 1.0 + aa * *d;
        if d.abs() < tiny {
            *d = tiny;
        }
        *c = 1.0 + aa / *c;
        if c.abs() < tiny {
            *c = tiny;
        }
        *d = 1.0 / *d;
        *d * *c
    };
    for m in 1..=300 {
        let m = m as Real;
        let m2 = 2.0 * m;
        h *= step(m * (b - m) * x / ((qam + m2) * (a + m2)), &mut c, &mut d);
        let del = step(
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
            &mut c,
            &mut d,
        );
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// The regularised incomplete beta function I_x(a, b).
pub fn inc_beta(a: Real, b: Real, x: Real) -> Real {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front = (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * ln(x) + b * ln(1.0 - x)).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// P(T ≤ t) for Student's t with `df` degrees of freedom (df ≥ 1).
pub fn t_cdf(t: Real, df: Real) -> Real {
    let x = df / (df + t * t);
    let tail = 0.5 * inc_beta(0.5 * df, 0.5, x);
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// The quantile t_p of Student's t with `df` degrees of freedom: P(T ≤ t_p) = p. NaN
/// for df < 1 or p outside (0, 1).
///
/// ```
/// use silo::analysis::stats::t_quantile;
/// assert!((t_quantile(0.975, 1.0) - 12.7062).abs() < 1e-3);
/// assert!((t_quantile(0.975, 10.0) - 2.2281).abs() < 1e-3);
/// assert!((t_quantile(0.975, 1e6) - 1.95996).abs() < 1e-4);
/// ```
pub fn t_quantile(p: Real, df: Real) -> Real {
    if !(df >= 1.0 && p > 0.0 && p < 1.0) {
        return Real::NAN;
    }
    if p < 0.5 {
        return -t_quantile(1.0 - p, df);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while t_cdf(hi, df) < p {
        hi *= 2.0;
        if hi > 1e12 {
            return Real::INFINITY;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-13 * hi.max(1.0) {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The pooled relative scatter of W within systems: s_p with s_p² = Σ_i Σ_j (w_ij/m_i
/// − 1)² / Σ_i (n_i − 1) over the systems given (each a list of rates), and its degrees
/// of freedom Σ_i (n_i − 1). Relative, because the scatter between realisations is a
/// near-constant fraction of W across outlet sizes and angles; pooled, because two or
/// three realisations per system cannot estimate their own. (NaN, 0) without a system
/// of two or more rates.
pub fn pooled_relative_sd(systems: &[&[Real]]) -> (Real, usize) {
    let (mut ss, mut df) = (0.0, 0usize);
    for rates in systems {
        if rates.len() < 2 {
            continue;
        }
        let m = rates.iter().sum::<Real>() / rates.len() as Real;
        ss += rates.iter().map(|w| (w / m - 1.0).powi(2)).sum::<Real>();
        df += rates.len() - 1;
    }
    if df == 0 {
        (Real::NAN, 0)
    } else {
        ((ss / df as Real).sqrt(), df)
    }
}

/// A verdict on a finding of the paper, from a fixed set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The interval supports the paper's claim.
    Reproduced,
    /// The data do not contradict the claim but cannot confirm it.
    Consistent,
    /// The interval excludes the claim.
    Contradicted,
    /// No test at this n (no error estimate, too few systems).
    NotTestable,
}

impl Verdict {
    /// Its word in the report.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Consistent => "consistent",
            Verdict::Contradicted => "contradicted",
            Verdict::NotTestable => "not testable",
        }
    }
}

/// The regularised upper incomplete gamma function Q(a, x) = Γ(a, x)/Γ(a): a series
/// below x = a + 1, Lentz's continued fraction above (as `beta_cf`).
pub fn gamma_q(a: Real, x: Real) -> Real {
    if x <= 0.0 {
        return 1.0;
    }
    let front = libm::exp(-x + a * ln(x) - ln_gamma(a));
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (1.0 - front * sum).clamp(0.0, 1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as Real) * (i as Real - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (front * h).clamp(0.0, 1.0)
    }
}

/// P(χ²_df ≥ x), the upper tail of the chi-square distribution.
///
/// ```
/// use silo::analysis::stats::chi2_tail;
/// // Tables: χ²₁(0.95) = 3.8415, χ²₅(0.95) = 11.0705, χ²₁₀(0.99) = 23.2093.
/// assert!((chi2_tail(3.8415, 1.0) - 0.05).abs() < 1e-5);
/// assert!((chi2_tail(11.0705, 5.0) - 0.05).abs() < 1e-5);
/// assert!((chi2_tail(23.2093, 10.0) - 0.01).abs() < 1e-5);
/// ```
pub fn chi2_tail(x: Real, df: Real) -> Real {
    gamma_q(0.5 * df, 0.5 * x)
}

/// Bartlett's test that systems share one relative scatter of W: from each system's
/// rates (those with two or more enter) the relative variances sᵢ² of w/w̄ − 1 and the
/// pooled s_p²; T = [(N − k) ln s_p² − Σ (nᵢ − 1) ln sᵢ²] / C, C = 1 + (Σ 1/(nᵢ − 1) −
/// 1/(N − k)) / (3(k − 1)), against χ² with k − 1 df. Returns (T, k − 1, p); None with
/// fewer than two systems to compare or a system without scatter. For independent
/// systems; where systems share packings their variances move together, which makes
/// the test conservative (it rejects less often than its level).
pub fn bartlett(systems: &[&[Real]]) -> Option<(Real, usize, Real)> {
    let mut parts = vec![];
    for rates in systems.iter().filter(|r| r.len() >= 2) {
        let m = rates.iter().sum::<Real>() / rates.len() as Real;
        let ss: Real = rates.iter().map(|w| (w / m - 1.0).powi(2)).sum();
        let df = (rates.len() - 1) as Real;
        parts.push((ss / df, df));
    }
    let k = parts.len();
    if k < 2 || parts.iter().any(|p| p.0 <= 0.0 || p.0.is_nan()) {
        return None;
    }
    let n_k: Real = parts.iter().map(|p| p.1).sum();
    let sp2 = parts.iter().map(|p| p.0 * p.1).sum::<Real>() / n_k;
    let num = n_k * ln(sp2) - parts.iter().map(|p| p.1 * ln(p.0)).sum::<Real>();
    let c = 1.0
        + (parts.iter().map(|p| 1.0 / p.1).sum::<Real>() - 1.0 / n_k) / (3.0 * (k as Real - 1.0));
    let t = num / c;
    Some((t, k - 1, chi2_tail(t, (k - 1) as Real)))
}

/// The family-wise level of the findings table: a verdict other than *consistent*
/// needs its Holm-adjusted p-value below this.
pub const FAMILY_ALPHA: Real = 0.05;

/// What one finding's tests say, as p-values: `for_claim`, of the test whose rejection
/// supports the paper's claim (its null: the claim fails), and `against`, of the test
/// whose rejection excludes it (its null: the claim holds). A row of the findings table
/// holds one; [`holm`] adjusts each over the table's rows and [`Evidence::verdict`]
/// reads the verdict from the adjusted pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evidence {
    /// p-value of the test that supports the claim (1: no such test).
    pub for_claim: Real,
    /// p-value of the test that excludes the claim (1: no such test).
    pub against: Real,
}

impl Evidence {
    /// The verdict at level `alpha`: *contradicted* when `against` < alpha, else
    /// *reproduced* when `for_claim` < alpha, else *consistent*.
    ///
    /// ```
    /// use silo::analysis::stats::{Evidence, Verdict};
    /// let e = |f, a| Evidence { for_claim: f, against: a };
    /// assert_eq!(e(0.01, 0.9).verdict(0.05), Verdict::Reproduced);
    /// assert_eq!(e(0.01, 0.01).verdict(0.05), Verdict::Contradicted);
    /// assert_eq!(e(0.2, 0.9).verdict(0.05), Verdict::Consistent);
    /// ```
    pub fn verdict(&self, alpha: Real) -> Verdict {
        if self.against < alpha {
            Verdict::Contradicted
        } else if self.for_claim < alpha {
            Verdict::Reproduced
        } else {
            Verdict::Consistent
        }
    }
}

/// Holm's step-down adjustment of `p` (any order; NaN not allowed): with the values
/// sorted, p̃₍ᵢ₎ = min(1, max_{j ≤ i} (m − j + 1) p₍ⱼ₎), returned in the input's order.
/// Rejecting where p̃ < α keeps the chance of any false rejection in the family at or
/// below α, whatever the dependence between the tests.
///
/// ```
/// use silo::analysis::stats::holm;
/// // Sorted 0.01, 0.02, 0.04: 3 × 0.01, max(0.03, 2 × 0.02), max(0.04, 0.04).
/// let adj = holm(&[0.04, 0.01, 0.02]);
/// assert!((adj[1] - 0.03).abs() < 1e-15 && (adj[2] - 0.04).abs() < 1e-15);
/// assert!((adj[0] - 0.04).abs() < 1e-15);
/// ```
pub fn holm(p: &[Real]) -> Vec<Real> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]).then(a.cmp(&b)));
    let mut out = vec![Real::NAN; m];
    let mut running: Real = 0.0;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as Real * p[i]).min(1.0));
        out[i] = running;
    }
    out
}

/// One-sided p-value of "the true value is above 0" from an estimate: P(T ≥ x/se), T
/// Student's with the estimate's df (small when the estimate is well above 0).
pub fn p_above(e: Estimate) -> Real {
    1.0 - t_cdf(e.value / e.se, e.df)
}

/// Two-sided p-value of "the true value is 0".
pub fn p_two_sided(e: Estimate) -> Real {
    (2.0 * (1.0 - t_cdf(e.value.abs() / e.se, e.df))).min(1.0)
}

/// The p-value of two one-sided tests that the true value lies inside ±`margin`: the
/// larger of the two one-sided p-values (below 0.05 exactly when the 90% interval lies
/// inside the margin).
pub fn p_equivalent(e: Estimate, margin: Real) -> Real {
    let lo = 1.0 - t_cdf((e.value + margin) / e.se, e.df);
    let hi = t_cdf((e.value - margin) / e.se, e.df);
    lo.max(hi)
}

/// Whether an estimate has an error to test with.
pub fn testable(e: &Estimate) -> bool {
    e.value.is_finite() && e.se.is_finite() && e.se > 0.0 && e.df > 0.0
}

/// "Every step goes up" from the steps' estimates (differences with their errors).
/// For: the largest one-sided p-value of a rise (an intersection–union test: every
/// step must rise at the level, no correction needed); against: the smallest one-sided
/// p-value of a fall times the number of steps (Bonferroni: any one falling excludes
/// the claim). None without steps or with a step that has no error.
///
/// ```
/// use silo::analysis::stats::{steps_up, Estimate};
/// let e = |value, se| Estimate { value, se, df: 1e6 };
/// // z = 3 and z = 1.645: the weaker step decides, p = 0.05.
/// let ev = steps_up(&[e(3.0, 1.0), e(1.6448536, 1.0)]).unwrap();
/// assert!((ev.for_claim - 0.05).abs() < 1e-5);
/// assert!(steps_up(&[]).is_none());
/// ```
pub fn steps_up(steps: &[Estimate]) -> Option<Evidence> {
    if steps.is_empty() || !steps.iter().all(testable) {
        return None;
    }
    let for_claim = steps.iter().map(|s| p_above(*s)).fold(0.0, Real::max);
    let down = steps
        .iter()
        .map(|s| t_cdf(s.value / s.se, s.df))
        .fold(1.0, Real::min);
    Some(Evidence {
        for_claim,
        against: (steps.len() as Real * down).min(1.0),
    })
}

/// "The value is `centre` within ±`margin` (relative)" from an estimate: for, two
/// one-sided tests at 2.5% each that it lies inside [centre(1 − margin), centre(1 +
/// margin)] (below 0.05 exactly when the 95% interval lies inside); against, that it
/// lies outside (below 0.05 exactly when the 95% interval lies wholly beyond one edge).
/// None without an error.
///
/// ```
/// use silo::analysis::stats::{within, Estimate, Verdict};
/// // 1.32 ± 10% is [1.188, 1.452]; an interval from 1.1877 is just outside it.
/// let h = 0.08495; // the half-width t(0.975, df) · se, df large
/// let e = |lo: f64| Estimate { value: lo + h, se: h / 1.959964, df: 1e6 };
/// assert_eq!(within(e(1.1877), 1.32, 0.1).unwrap().verdict(0.05), Verdict::Consistent);
/// assert_eq!(within(e(1.1890), 1.32, 0.1).unwrap().verdict(0.05), Verdict::Reproduced);
/// ```
pub fn within(e: Estimate, centre: Real, margin: Real) -> Option<Evidence> {
    if !testable(&e) {
        return None;
    }
    let (a, b) = (centre * (1.0 - margin), centre * (1.0 + margin));
    let za = (e.value - a) / e.se;
    let zb = (e.value - b) / e.se;
    // Inside: above a and below b, each one-sided.
    let inside = (1.0 - t_cdf(za, e.df)).max(t_cdf(zb, e.df));
    // Outside: below a, or above b.
    let outside = t_cdf(za, e.df).min(1.0 - t_cdf(zb, e.df));
    Some(Evidence {
        for_claim: (2.0 * inside).min(1.0),
        against: (2.0 * outside).min(1.0),
    })
}

/// The equivalence margin on W, relative to the reference's W: ±3%, a fifth of the
/// paper's smallest effect (the 15% rise of W from α = 0 to 45°).
pub const W_MARGIN: Real = 0.03;

/// What a comparison with a reference can say: an equivalence test (two one-sided
/// tests) against a stated margin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Equivalence {
    /// The 90% interval of the difference lies inside ±margin (two one-sided tests at
    /// 5% each reject a difference of the margin or more).
    Equivalent,
    /// The 95% interval of the difference excludes 0, and the scene is not equivalent.
    Different,
    /// Neither: the interval is too wide at this n to tell.
    Unresolved,
    /// No interval: a side has no finished run or no scatter estimate.
    NotTestable,
}

impl Equivalence {
    /// Its words in the report.
    pub fn word(self) -> &'static str {
        match self {
            Equivalence::Equivalent => "equivalent",
            Equivalence::Different => "different",
            Equivalence::Unresolved => "not resolved at this n",
            Equivalence::NotTestable => "not testable",
        }
    }
}

/// An estimate with its standard error and degrees of freedom.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The value.
    pub value: Real,
    /// Its standard error (NaN: none).
    pub se: Real,
    /// Degrees of freedom of `se` (Welch–Satterthwaite, may be fractional).
    pub df: Real,
}

impl Estimate {
    /// Half-width of the two-sided `level` interval (NaN without an error).
    pub fn half_width(&self, level: Real) -> Real {
        if self.se.is_finite() && self.df > 0.0 {
            t_quantile(0.5 * (1.0 + level), self.df) * self.se
        } else {
            Real::NAN
        }
    }

    /// The equivalence verdict on this estimate as a difference with margin `m`.
    pub fn equivalence(&self, m: Real) -> Equivalence {
        let (h90, h95) = (self.half_width(0.90), self.half_width(0.95));
        if !(h90.is_finite() && self.value.is_finite()) {
            Equivalence::NotTestable
        } else if self.value.abs() + h90 < m {
            Equivalence::Equivalent
        } else if self.value.abs() > h95 {
            Equivalence::Different
        } else {
            Equivalence::Unresolved
        }
    }
}

/// Welch–Satterthwaite degrees of freedom of a sum of independent variances `v_i` with
/// `df_i` degrees of freedom each (NaN if any has none).
pub fn welch_df(parts: &[(Real, Real)]) -> Real {
    let total: Real = parts.iter().map(|p| p.0).sum();
    let mut denom = 0.0;
    for &(v, df) in parts {
        if !(df > 0.0 && v.is_finite()) {
            return Real::NAN;
        }
        denom += v * v / df;
    }
    if denom > 0.0 {
        total * total / denom
    } else {
        Real::NAN
    }
}

/// The ratio a/b of two independent estimates, its error by the delta method.
pub fn ratio(a: Estimate, b: Estimate) -> Estimate {
    let r = a.value / b.value;
    let (ra, rb) = (a.se / a.value, b.se / b.value);
    Estimate {
        value: r,
        se: r.abs() * (ra * ra + rb * rb).sqrt(),
        df: welch_df(&[(ra * ra, a.df), (rb * rb, b.df)]),
    }
}

/// The difference a − b of two independent estimates.
pub fn difference(a: Estimate, b: Estimate) -> Estimate {
    Estimate {
        value: a.value - b.value,
        se: (a.se * a.se + b.se * b.se).sqrt(),
        df: welch_df(&[(a.se * a.se, a.df), (b.se * b.se, b.df)]),
    }
}

/// The point where `above` turns false on [lo, hi], by 200 halvings: `above(x)` says
/// the point lies above x. The midpoint of the last interval.
pub fn bisect(mut lo: Real, mut hi: Real, above: impl Fn(Real) -> bool) -> Real {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if above(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The exact (Garwood) two-sided `level` interval of a Poisson mean from a count `k`.
pub fn poisson_interval(k: u64, level: Real) -> (Real, Real) {
    let alpha = 0.5 * (1.0 - level);
    // P(X ≤ k; μ), summed in a stable way.
    let cdf = |k: u64, mu: Real| -> Real {
        let (mut term, mut sum) = ((-mu).exp(), 0.0);
        for j in 0..=k {
            if j > 0 {
                term *= mu / j as Real;
            }
            sum += term;
        }
        sum
    };
    let solve = |f: &dyn Fn(Real) -> Real, target: Real| {
        // f decreasing in μ from 1 to 0: bisection on [0, hi].
        let mut hi = 10.0 + 10.0 * k as Real;
        while f(hi) > target {
            hi *= 2.0;
        }
        bisect(0.0, hi, |mu| f(mu) > target)
    };
    // Lower: P(X ≥ k; μ) = α/2, i.e. P(X ≤ k − 1; μ) = 1 − α/2. Upper: P(X ≤ k; μ) = α/2.
    let lower = if k == 0 {
        0.0
    } else {
        solve(&|mu| cdf(k - 1, mu), 1.0 - alpha)
    };
    let upper = solve(&|mu| cdf(k, mu), alpha);
    (lower, upper)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_tables() {
        // Student's tables: t_{0.975} and t_{0.84} (a 68% two-sided interval).
        for (df, q975) in [
            (1.0, 12.7062),
            (2.0, 4.3027),
            (3.0, 3.1824),
            (5.0, 2.5706),
            (30.0, 2.0423),
        ] {
            assert!((t_quantile(0.975, df) - q975).abs() < 2e-4, "df {df}");
        }
        assert!((t_quantile(0.025, 4.0) + 2.7764).abs() < 2e-4);
        assert!((t_cdf(0.0, 7.0) - 0.5).abs() < 1e-15);
        assert!(t_quantile(0.5, 0.0).is_nan());
    }

    /// Synthetic data: a real effect gives reproduced, a null not (at about its 5%),
    /// no error no test; each test's edges where its words put them.
    #[test]
    fn evidence_follows_from_its_tests() {
        let mut rng = crate::rng::Stream::new(15);
        let draw = |rng: &mut crate::rng::Stream, effect: Real| {
            // Two systems of 3 realisations with 4% scatter: a step of `effect`.
            let a: Vec<Real> = (0..3).map(|_| 1.0 + 0.04 * rng.normal()).collect();
            let b: Vec<Real> = (0..3).map(|_| 1.0 + effect + 0.04 * rng.normal()).collect();
            let (s, df) = pooled_relative_sd(&[&a, &b]);
            let m = |v: &[Real]| v.iter().sum::<Real>() / v.len() as Real;
            Estimate {
                value: m(&b) - m(&a),
                se: s * (2.0 / 3.0 as Real).sqrt(),
                df: df as Real,
            }
        };
        let (mut up, mut null_ok) = (0, 0);
        for _ in 0..400 {
            let v = |e| steps_up(&[e]).unwrap().verdict(0.05);
            up += (v(draw(&mut rng, 0.3)) == Verdict::Reproduced) as usize;
            null_ok += (v(draw(&mut rng, 0.0)) != Verdict::Reproduced) as usize;
        }
        assert!(
            up > 380,
            "a 30% effect at 4% scatter: reproduced {up} of 400"
        );
        assert!(
            (365..=395).contains(&null_ok),
            "a null: not reproduced {null_ok} of 400 (about 95%)"
        );
        let e = |value: Real, se: Real, df: Real| Estimate { value, se, df };
        // Steps: just above and just below t(0.95, 12) = 1.7823 standard errors.
        let t = t_quantile(0.95, 12.0);
        let v = |s: &[Estimate]| steps_up(s).unwrap().verdict(0.05);
        assert_eq!(v(&[e(t * 1.001, 1.0, 12.0)]), Verdict::Reproduced);
        assert_eq!(v(&[e(t * 0.999, 1.0, 12.0)]), Verdict::Consistent);
        assert_eq!(
            v(&[e(5.0, 1.0, 12.0), e(0.0, 1.0, 12.0)]),
            Verdict::Consistent
        );
        // A fall at z = −2.2 alone contradicts (p = 0.024); among three steps it needs
        // 3 × p < 0.05, so it does not.
        assert_eq!(v(&[e(-2.2, 1.0, 12.0)]), Verdict::Contradicted);
        assert_eq!(
            v(&[e(-2.2, 1.0, 12.0), e(5.0, 1.0, 12.0), e(5.0, 1.0, 12.0)]),
            Verdict::Consistent
        );
        assert!(steps_up(&[e(1.0, Real::NAN, 12.0)]).is_none());
        assert!(steps_up(&[]).is_none());
        // Within ±10% of 1.32: the interval of 1.27 ± 2.179 × 0.039 reaches 1.185 <
        // 1.188, consistent; ± 2.179 × 0.037 reaches 1.189, reproduced.
        let v = |x: Estimate| within(x, 1.32, 0.1).unwrap().verdict(0.05);
        assert_eq!(v(e(1.27, 0.039, 12.0)), Verdict::Consistent);
        assert_eq!(v(e(1.27, 0.037, 12.0)), Verdict::Reproduced);
        assert_eq!(v(e(1.0, 0.02, 12.0)), Verdict::Contradicted);
        assert!(within(e(1.3, Real::NAN, 12.0), 1.32, 0.1).is_none());
        // Equivalence within ±5%: the 90% interval 0.02 ± 1.7823 × 0.0168 = 0.0499.
        assert!(p_equivalent(e(0.02, 0.0168, 12.0), 0.05) < 0.05);
        assert!(p_equivalent(e(0.02, 0.0169, 12.0), 0.05) > 0.05);
    }

    #[test]
    fn holm_is_monotone_and_no_smaller_than_the_raw_values() {
        let p = [0.2, 0.001, 0.03, 0.04, 0.5];
        let adj = holm(&p);
        // Sorted 0.001, 0.03, 0.04, 0.2, 0.5: ×5, ×4, ×3, ×2, ×1, then running maxima.
        let want = [0.4, 0.005, 0.12, 0.12, 0.5];
        for (a, w) in adj.iter().zip(want) {
            assert!((a - w).abs() < 1e-12, "{adj:?}");
        }
        assert!(adj.iter().zip(&p).all(|(a, p)| a >= p));
        assert_eq!(holm(&[0.9, 0.9]), vec![1.0, 1.0]);
        assert!(holm(&[]).is_empty());
    }

    #[test]
    fn chi2_and_bartlett_match_known_values() {
        // χ²₂ tail is exp(−x/2).
        assert!((chi2_tail(3.0, 2.0) - (-1.5f64).exp()).abs() < 1e-12);
        assert!((chi2_tail(0.5, 30.0) - 1.0).abs() < 1e-12);
        // Equal sample variances give T = 0; the groups (1, 2, 3) and (2, 6, 10), by
        // hand on their relative residuals.
        let a = [1.0, 2.0, 3.0];
        let (t, df, p) = bartlett(&[&a, &a]).unwrap();
        assert!(t.abs() < 1e-12 && df == 1 && (p - 1.0).abs() < 1e-12);
        let b = [2.0, 6.0, 10.0];
        // Relative variances 0.25 and 0.4444: T = [4 ln 0.34722 − 2 ln 0.25 − 2 ln
        // 0.44444] / (1 + (1/2 + 1/2 − 1/4)/3) = 0.13275 / 1.25.
        let (t, _, _) = bartlett(&[&a, &b]).unwrap();
        let want = (4.0 * (0.347_222_222_222_222_2f64).ln()
            - 2.0 * (0.25f64).ln()
            - 2.0 * (0.444_444_444_444_444_4f64).ln())
            / 1.25;
        assert!((t - want).abs() < 1e-9, "{t} {want}");
        assert!(bartlett(&[&a]).is_none());
    }

    #[test]
    fn pooled_sd_weights_by_degrees_of_freedom() {
        let a = [1.0, 1.2];
        let b = [2.0];
        let (s, df) = pooled_relative_sd(&[&a, &b]);
        assert_eq!(df, 1);
        let m = 1.1;
        let want = (((1.0 / m - 1.0) as Real).powi(2) + ((1.2 / m - 1.0) as Real).powi(2)).sqrt();
        assert!((s - want).abs() < 1e-12);
        assert!(pooled_relative_sd(&[&b]).0.is_nan());
    }
}
