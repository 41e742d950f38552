//! Does δk(α; μ) collapse onto one curve when α is measured against the stagnant
//! zone's edge θ_s(μ)? A Wald test of every friction's points against the anchor's
//! curve, with the joint covariance from the bootstrap draws.
//!
//! Under a measure u(α, θ) the hypothesis is δk(α; μ) = F(u(α, θ_s(μ))) for one F.
//! Each point (α_j, μ) of a friction other than the anchor's maps to the anchor's
//! angle α'_j with u(α'_j, θ_s(anchor)) = u(α_j, θ_s(μ)); the anchor's curve is
//! interpolated linearly there (its α = 0 point is δk = 0 exactly), and the
//! differences d_j = δk(α_j; μ) − δk_anchor(α'_j) stacked over the frictions. Points
//! whose α'_j falls outside the anchor's measured angles are left out (and counted).
//! The covariance S of d comes from B paired draws (draw b of every friction's
//! Beverloo bootstrap and of its edge-angle bootstrap: the frictions' rates and
//! profiles are independent runs); T² = dᵀ S⁻¹ d and (B − p)/(p(B − 1)) T² is
//! F(p, B − p) under the hypothesis, as Hotelling's statistic with S from B − 1 df.
//! The linear interpolation's own error (curvature between the 10° steps) is not in
//! S: the test's size under an exact collapse is checked on synthetic curves of the
//! measured shape in the tests.

use crate::analysis::stats::inc_beta;
use crate::math::Real;

/// How α is measured against the stagnant zone's edge θ_s.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measure {
    /// α itself: δk(α) does not depend on μ at all.
    Plain,
    /// α/θ_s: the bevel's angle as a fraction of the edge's.
    Ratio,
    /// α − θ_s: the bevel's tilt from the edge.
    Difference,
}

impl Measure {
    /// Every measure, in the report's order.
    pub const ALL: [Measure; 3] = [Measure::Plain, Measure::Ratio, Measure::Difference];

    /// The anchor's angle with the same measure as α at edge `theta`, for the anchor's
    /// edge `theta_a` (degrees).
    pub fn to_anchor(self, alpha: Real, theta: Real, theta_a: Real) -> Real {
        match self {
            Measure::Plain => alpha,
            Measure::Ratio => alpha * theta_a / theta,
            Measure::Difference => alpha - theta + theta_a,
        }
    }

    /// Its words in the report.
    pub fn words(self) -> &'static str {
        match self {
            Measure::Plain => "α (no friction effect)",
            Measure::Ratio => "α/θ_s",
            Measure::Difference => "α − θ_s",
        }
    }

    /// The alternative its power is computed against: the plain curves for a
    /// collapse, the ratio collapse for the plain hypothesis.
    pub fn alternative(self) -> Measure {
        match self {
            Measure::Plain => Measure::Ratio,
            _ => Measure::Plain,
        }
    }
}

/// One friction's curve, or one draw of it: δk at each angle (degrees, d) and the
/// stagnant zone's edge angle (degrees).
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Angles (degrees), ascending, the first 0.
    pub angles: Vec<Real>,
    /// δk at each (d); 0 at α = 0.
    pub dk: Vec<Real>,
    /// θ_s (degrees).
    pub theta: Real,
}

impl Curve {
    /// δk at `alpha` by linear interpolation, extrapolated from the end segments.
    fn at(&self, alpha: Real) -> Real {
        let a = &self.angles;
        let i = match a.iter().position(|&x| x > alpha) {
            Some(0) => 0,
            Some(i) => i - 1,
            None => a.len() - 2,
        }
        .min(a.len() - 2);
        let t = (alpha - a[i]) / (a[i + 1] - a[i]);
        self.dk[i] + t * (self.dk[i + 1] - self.dk[i])
    }

    fn covers(&self, alpha: Real) -> bool {
        alpha >= self.angles[0] && alpha <= *self.angles.last().unwrap_or(&0.0)
    }
}

/// The differences of `others` from `anchor` under `m` at the points `keep` names
/// (per other curve, per angle), or, without `keep`, at those the anchor covers, with
/// the mask used. When `truth` is given the other curves are taken to follow it
/// instead of their own δk: the differences the test would see on average then.
fn differences(
    anchor: &Curve,
    others: &[Curve],
    m: Measure,
    keep: Option<&[Vec<bool>]>,
    truth: Option<Measure>,
) -> (Vec<Real>, Vec<Vec<bool>>) {
    let mut d = vec![];
    let mut mask = vec![];
    for (c, other) in others.iter().enumerate() {
        let mut row = vec![];
        for (j, (&a, &v)) in other.angles.iter().zip(&other.dk).enumerate() {
            let at = m.to_anchor(a, other.theta, anchor.theta);
            let k = match keep {
                Some(k) => k[c][j],
                None => a > 0.0 && anchor.covers(at),
            };
            row.push(k);
            if k {
                let own = match truth {
                    Some(t) => anchor.at(t.to_anchor(a, other.theta, anchor.theta)),
                    None => v,
                };
                d.push(own - anchor.at(at));
            }
        }
        mask.push(row);
    }
    (d, mask)
}

/// The test of one measure.
#[derive(Clone, Debug, PartialEq)]
pub struct Collapse {
    /// The measure.
    pub measure: Measure,
    /// Points compared (p).
    pub points: usize,
    /// Points left out: their anchor angle lies outside the anchor's measured range.
    pub left_out: usize,
    /// Root-mean-square difference from the anchor's curve (d).
    pub rms: Real,
    /// Hotelling's T².
    pub t2: Real,
    /// Draws the covariance came from (B).
    pub draws: usize,
    /// p-value of the collapse (F(p, B − p)).
    pub p: Real,
    /// The chance that the test rejects at 5% if [`Measure::alternative`] held
    /// instead, simulated from N(δ_alt, S) (NaN: not computed).
    pub power: Real,
}

/// The test of `m` from the anchor's and the others' curves and their paired draws
/// (`draws[b]` = (anchor, others) of draw b). None with no point to compare, fewer
/// draws than points + 2, or a singular covariance.
pub fn test(
    anchor: &Curve,
    others: &[Curve],
    draws: &[(Curve, Vec<Curve>)],
    m: Measure,
    seed: u64,
) -> Option<Collapse> {
    let (d, mask) = differences(anchor, others, m, None, None);
    let p = d.len();
    let total: usize = others
        .iter()
        .map(|c| c.angles.iter().filter(|&&a| a > 0.0).count())
        .sum();
    let b = draws.len();
    if p == 0 || b < p + 2 {
        return None;
    }
    let sample: Vec<Vec<Real>> = draws
        .iter()
        .map(|(a, o)| differences(a, o, m, Some(&mask), None).0)
        .collect();
    let s = covariance(&sample);
    let l = cholesky(&s)?;
    let t2 = quadratic(&l, &d);
    let f = (b - p) as Real / (p as Real * (b - 1) as Real);
    let p_value = f_tail(f * t2, p as Real, (b - p) as Real);
    let alt = differences(anchor, others, m, Some(&mask), Some(m.alternative())).0;
    let power = simulated_power(&l, &alt, f, p, b, seed);
    Some(Collapse {
        measure: m,
        points: p,
        left_out: total - p,
        rms: (d.iter().map(|x| x * x).sum::<Real>() / p as Real).sqrt(),
        t2,
        draws: b,
        p: p_value,
        power,
    })
}

/// Draws of the simulated power.
pub const POWER_DRAWS: usize = 2000;

/// P(the test rejects at 5%) for d ~ N(`mean`, L Lᵀ): [`POWER_DRAWS`] draws.
fn simulated_power(l: &[Vec<Real>], mean: &[Real], f: Real, p: usize, b: usize, seed: u64) -> Real {
    let mut rng = crate::rng::Stream::new(seed);
    let mut hits = 0;
    for _ in 0..POWER_DRAWS {
        let z: Vec<Real> = (0..p).map(|_| rng.normal()).collect();
        let d: Vec<Real> = (0..p)
            .map(|i| mean[i] + (0..=i).map(|k| l[i][k] * z[k]).sum::<Real>())
            .collect();
        hits += usize::from(f_tail(f * quadratic(l, &d), p as Real, (b - p) as Real) < 0.05);
    }
    hits as Real / POWER_DRAWS as Real
}

/// P(F > x) for Snedecor's F with (a, b) degrees of freedom.
pub fn f_tail(x: Real, a: Real, b: Real) -> Real {
    if x.is_nan() || x <= 0.0 {
        return 1.0;
    }
    1.0 - inc_beta(0.5 * a, 0.5 * b, a * x / (a * x + b))
}

/// The sample covariance of the rows of `v` (each row one draw).
fn covariance(v: &[Vec<Real>]) -> Vec<Vec<Real>> {
    let (n, p) = (v.len(), v[0].len());
    let mean: Vec<Real> = (0..p)
        .map(|j| v.iter().map(|r| r[j]).sum::<Real>() / n as Real)
        .collect();
    (0..p)
        .map(|i| {
            (0..p)
                .map(|j| {
                    v.iter()
                        .map(|r| (r[i] - mean[i]) * (r[j] - mean[j]))
                        .sum::<Real>()
                        / (n - 1) as Real
                })
                .collect()
        })
        .collect()
}

/// The lower Cholesky factor of a symmetric positive-definite matrix (None if not).
fn cholesky(s: &[Vec<Real>]) -> Option<Vec<Vec<Real>>> {
    let p = s.len();
    let mut l = vec![vec![0.0; p]; p];
    for i in 0..p {
        for j in 0..=i {
            let sum: Real = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let v = s[i][i] - sum;
                let floor = 1e-12 * s[i][i].abs().max(Real::MIN_POSITIVE);
                if v.is_nan() || v <= floor {
                    return None;
                }
                l[i][i] = v.sqrt();
            } else {
                l[i][j] = (s[i][j] - sum) / l[j][j];
            }
        }
    }
    Some(l)
}

/// dᵀ (L Lᵀ)⁻¹ d by forward substitution: |L⁻¹ d|².
fn quadratic(l: &[Vec<Real>], d: &[Real]) -> Real {
    let mut y = vec![0.0; d.len()];
    for i in 0..d.len() {
        let s: Real = (0..i).map(|k| l[i][k] * y[k]).sum();
        y[i] = (d[i] - s) / l[i][i];
    }
    y.iter().map(|v| v * v).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f_tail_matches_known_values() {
        // F(1, b) is t² with b df: P(F > t(0.975, 10)²) = 0.05.
        let t = crate::analysis::stats::t_quantile(0.975, 10.0);
        assert!((f_tail(t * t, 1.0, 10.0) - 0.05).abs() < 1e-9);
        // F(2, ∞) tail is exp(−x) (χ²₂/2): b large.
        assert!((f_tail(1.5, 2.0, 1e7) - (-1.5_f64).exp()).abs() < 1e-5);
    }

    #[test]
    fn the_quadratic_form_inverts_the_covariance() {
        let s = vec![vec![4.0, 2.0], vec![2.0, 3.0]];
        let l = cholesky(&s).unwrap();
        // S⁻¹ = [[3, −2], [−2, 4]] / 8: dᵀ S⁻¹ d for d = (1, 1) is 3/8.
        assert!((quadratic(&l, &[1.0, 1.0]) - 0.375).abs() < 1e-12);
        assert!(cholesky(&[vec![1.0, 1.0], vec![1.0, 1.0]]).is_none());
    }

    #[test]
    fn measures_map_to_the_anchor() {
        assert_eq!(Measure::Ratio.to_anchor(30.0, 60.0, 50.0), 25.0);
        assert_eq!(Measure::Difference.to_anchor(30.0, 60.0, 50.0), 20.0);
        let c = Curve {
            angles: vec![0.0, 10.0, 20.0],
            dk: vec![0.0, 0.2, 0.3],
            theta: 55.0,
        };
        assert!((c.at(15.0) - 0.25).abs() < 1e-12);
        assert!((c.at(30.0) - 0.4).abs() < 1e-12);
        assert!(c.covers(20.0) && !c.covers(20.5));
    }
}
