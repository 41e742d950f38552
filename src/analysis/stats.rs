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

/// A one-sided step at 95%: +1 when `diff` > t(0.95, df)·se, −1 when below
/// −t(0.95, df)·se, 0 when neither; None without an error to test against.
pub fn step(diff: Real, se: Real, df: usize) -> Option<i8> {
    if !(se.is_finite() && se > 0.0 && df > 0 && diff.is_finite()) {
        return None;
    }
    let c = t_quantile(0.95, df as Real);
    Some(if diff > c * se {
        1
    } else if diff < -c * se {
        -1
    } else {
        0
    })
}

/// The verdict on a claim that every step goes up: reproduced when each does at 95%,
/// contradicted when any goes down at 95%, else consistent; not testable without steps
/// or with one that has no error.
pub fn all_up(steps: &[Option<i8>]) -> Verdict {
    if steps.is_empty() || steps.iter().any(|s| s.is_none()) {
        Verdict::NotTestable
    } else if steps.contains(&Some(-1)) {
        Verdict::Contradicted
    } else if steps.iter().all(|s| *s == Some(1)) {
        Verdict::Reproduced
    } else {
        Verdict::Consistent
    }
}

/// The verdict on "the value is about `paper`" from an estimate `v` with error `e` and
/// `df` degrees of freedom: contradicted when the 95% interval excludes `paper`,
/// reproduced when it contains it and lies within ±`margin` of it (or, with `margin`
/// None, excludes 0), else consistent. The interval is returned with it.
pub fn value(
    v: Real,
    e: Real,
    df: usize,
    paper: Real,
    margin: Option<Real>,
) -> (Verdict, Real, Real) {
    if !(e.is_finite() && e > 0.0 && df > 0 && v.is_finite()) {
        return (Verdict::NotTestable, Real::NAN, Real::NAN);
    }
    let h = t_quantile(0.975, df as Real) * e;
    let (lo, hi) = (v - h, v + h);
    let verdict = if paper < lo || paper > hi {
        Verdict::Contradicted
    } else if match margin {
        Some(m) => h <= m * paper.abs(),
        None => lo > 0.0 || hi < 0.0,
    } {
        Verdict::Reproduced
    } else {
        Verdict::Consistent
    };
    (verdict, lo, hi)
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

    /// Synthetic data: a real effect gives reproduced, a null consistent (or, rarely,
    /// contradicted), no error not testable; a claimed value far from the data
    /// contradicted.
    #[test]
    fn verdicts_follow_from_their_tests() {
        let mut rng = crate::rng::Stream::new(15);
        let draw = |rng: &mut crate::rng::Stream, effect: Real| {
            // Two systems of 3 realisations with 4% scatter: a step of `effect`.
            let a: Vec<Real> = (0..3).map(|_| 1.0 + 0.04 * rng.normal()).collect();
            let b: Vec<Real> = (0..3).map(|_| 1.0 + effect + 0.04 * rng.normal()).collect();
            let (s, df) = pooled_relative_sd(&[&a, &b]);
            let m = |v: &[Real]| v.iter().sum::<Real>() / v.len() as Real;
            step(m(&b) - m(&a), s * (2.0 / 3.0 as Real).sqrt(), df)
        };
        let (mut up, mut null_ok) = (0, 0);
        for _ in 0..200 {
            up += (all_up(&[draw(&mut rng, 0.3)]) == Verdict::Reproduced) as usize;
            null_ok += (all_up(&[draw(&mut rng, 0.0)]) != Verdict::Reproduced) as usize;
        }
        assert!(
            up > 190,
            "a 30% effect at 4% scatter: reproduced {up} of 200"
        );
        assert!(
            null_ok > 180,
            "a null: not reproduced {null_ok} of 200 (about 95%)"
        );
        assert_eq!(all_up(&[None]), Verdict::NotTestable);
        assert_eq!(all_up(&[]), Verdict::NotTestable);
        assert_eq!(all_up(&[Some(1), Some(-1)]), Verdict::Contradicted);
        assert_eq!(all_up(&[Some(1), Some(0)]), Verdict::Consistent);
        // Values.
        assert_eq!(value(0.51, 0.07, 12, 0.5, None).0, Verdict::Reproduced);
        assert_eq!(value(0.51, 0.3, 12, 0.5, None).0, Verdict::Consistent);
        assert_eq!(value(0.1, 0.03, 12, 0.5, None).0, Verdict::Contradicted);
        assert_eq!(
            value(1.27, 0.075, 12, 1.32, Some(0.1)).0,
            Verdict::Consistent
        );
        assert_eq!(
            value(1.31, 0.02, 12, 1.32, Some(0.1)).0,
            Verdict::Reproduced
        );
        assert_eq!(value(0.5, Real::NAN, 12, 0.5, None).0, Verdict::NotTestable);
        assert_eq!(value(0.5, 0.1, 0, 0.5, None).0, Verdict::NotTestable);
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
