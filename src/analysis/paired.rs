//! Paired comparisons: runs that discharge from one settled packing (a paired variant
//! and its reference replica, or two angles of one replica under common random
//! numbers) are not independent, so they are compared within the packing. The
//! difference of each pair is one observation; its mean has the paired t interval over
//! the pairs (n − 1 degrees of freedom), and a pair whose partner has no value (jammed,
//! failed) is dropped and counted.

use super::stats::Estimate;
use crate::math::Real;

/// A paired comparison over replicas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paired {
    /// The mean difference over the pairs, its standard error sd/√n and n − 1 degrees
    /// of freedom (NaN error below two pairs).
    pub estimate: Estimate,
    /// Pairs where both sides have a value.
    pub pairs: usize,
    /// Replicas where one side has a value and its partner has none (dropped).
    pub dropped: usize,
    /// Pearson correlation between the partners' values over the pairs (NaN below three
    /// pairs or without scatter): what pairing bought, 1 − r being the share of the
    /// independent variance left, for equal scatter on both sides.
    pub correlation: Real,
}

/// The paired comparison of `sides`: per replica, the reference's value and the
/// variant's (either `None` where that run has none), compared by `diff(reference,
/// variant)`.
pub fn compare(
    sides: &[(Option<Real>, Option<Real>)],
    diff: impl Fn(Real, Real) -> Real,
) -> Paired {
    let both: Vec<(Real, Real)> = sides.iter().filter_map(|&(a, b)| Some((a?, b?))).collect();
    let dropped = sides
        .iter()
        .filter(|(a, b)| a.is_some() != b.is_some())
        .count();
    let d: Vec<Real> = both.iter().map(|&(a, b)| diff(a, b)).collect();
    let (x, y): (Vec<Real>, Vec<Real>) = both.iter().copied().unzip();
    Paired {
        estimate: mean_estimate(&d),
        pairs: both.len(),
        dropped,
        correlation: correlation(&x, &y),
    }
}

/// The mean of `v` with its standard error s/√n and n − 1 degrees of freedom (NaN
/// error below two values; NaN mean for none).
pub fn mean_estimate(v: &[Real]) -> Estimate {
    let (value, se) = super::mean_se(v);
    Estimate {
        value,
        se: if v.len() < 2 { Real::NAN } else { se },
        df: v.len().saturating_sub(1) as Real,
    }
}

/// Pearson's correlation of `x` and `y` (NaN below three pairs or without scatter).
pub fn correlation(x: &[Real], y: &[Real]) -> Real {
    let n = x.len().min(y.len());
    if n < 3 {
        return Real::NAN;
    }
    let (mx, my) = (
        x[..n].iter().sum::<Real>() / n as Real,
        y[..n].iter().sum::<Real>() / n as Real,
    );
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let (a, b) = (x[k] - mx, y[k] - my);
        sxy += a * b;
        sxx += a * a;
        syy += b * b;
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return Real::NAN;
    }
    sxy / (sxx * syy).sqrt()
}

/// The pairs that would give a paired difference a 90% half-width of `h`, from the
/// standard deviation `sd` of one pair's difference (the t quantile at those pairs'
/// degrees of freedom); `None` beyond 10,000 pairs or without an estimate.
pub fn pairs_for(sd: Real, h: Real) -> Option<usize> {
    if !(sd.is_finite() && h > 0.0) {
        return None;
    }
    (2..=10_000).find(|&n| {
        let t = super::stats::t_quantile(0.95, (n - 1) as Real);
        t * sd / (n as Real).sqrt() <= h
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_jammed_partner_drops_its_pair_and_is_counted() {
        let sides = [
            (Some(1.0), Some(1.02)),
            (Some(1.1), None),
            (None, Some(0.9)),
            (None, None),
            (Some(0.95), Some(0.96)),
            (Some(1.05), Some(1.08)),
        ];
        let p = compare(&sides, |a, b| b / a - 1.0);
        assert_eq!((p.pairs, p.dropped), (3, 2));
        let d = [0.02, 0.96 / 0.95 - 1.0, 1.08 / 1.05 - 1.0];
        assert!((p.estimate.value - d.iter().sum::<Real>() / 3.0).abs() < 1e-15);
        assert_eq!(p.estimate.df, 2.0);
        assert!(p.correlation > 0.9, "{}", p.correlation);
    }

    #[test]
    fn pairs_for_inverts_the_half_width() {
        let n = pairs_for(0.01, 0.005).unwrap();
        let h = |n: usize| {
            super::super::stats::t_quantile(0.95, (n - 1) as Real) * 0.01 / (n as Real).sqrt()
        };
        assert!(h(n) <= 0.005 && h(n - 1) > 0.005, "{n}");
        assert_eq!(pairs_for(Real::NAN, 0.01), None);
    }
}
