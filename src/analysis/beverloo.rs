//! The Beverloo fit (paper Eq. 1): W = C̃ g^½ (D − k d)^{3/2}, per angle, over sizes.
//!
//! For a fixed k the best C̃ is linear least squares, so the fit is a 1-D search over
//! k: a grid of 4001 values over [−3, D_min/d), then golden-section refinement around
//! the best grid point. Deterministic, no starting guess, no divergence.

use super::{mean_se, SystemRates};
use crate::engine::geometry::Container;
use crate::math::Real;

/// One fitted (C̃, k).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    /// C̃ (m): W = C̃ g^½ (D − k d)^{3/2}.
    pub c: Real,
    /// k (grain diameters).
    pub k: Real,
    /// Sum of squared residuals (m⁶/s²).
    pub residual: Real,
}

/// g^½ (D − k d)^{3/2}, or 0 when D ≤ k d.
fn shape(outlet: Real, k: Real, d: Real, g: Real) -> Real {
    let e = outlet - k * d;
    if e <= 0.0 {
        0.0
    } else {
        g.sqrt() * e * e.sqrt()
    }
}

fn best_c(points: &[(Real, Real)], k: Real, d: Real, g: Real) -> (Real, Real) {
    let (mut fw, mut ff) = (0.0, 0.0);
    for &(outlet, w) in points {
        let f = shape(outlet, k, d, g);
        fw += f * w;
        ff += f * f;
    }
    let c = if ff > 0.0 { fw / ff } else { 0.0 };
    let res = points
        .iter()
        .map(|&(outlet, w)| (w - c * shape(outlet, k, d, g)).powi(2))
        .sum();
    (c, res)
}

fn fixed_c_residual(points: &[(Real, Real)], c: Real, k: Real, d: Real, g: Real) -> Real {
    points
        .iter()
        .map(|&(o, w)| (w - c * shape(o, k, d, g)).powi(2))
        .sum()
}

/// Minimises `f` over [lo, hi]: a grid of 4001 points, then golden section.
fn search(lo: Real, hi: Real, f: impl Fn(Real) -> Real) -> Real {
    let n = 4000;
    let step = (hi - lo) / n as Real;
    let mut best = (lo, f(lo));
    for i in 1..=n {
        let k = lo + step * i as Real;
        let v = f(k);
        if v < best.1 {
            best = (k, v);
        }
    }
    let (mut a, mut b) = ((best.0 - step).max(lo), (best.0 + step).min(hi));
    let r = 0.5 * (5.0_f64.sqrt() - 1.0);
    for _ in 0..100 {
        let x1 = b - r * (b - a);
        let x2 = a + r * (b - a);
        if f(x1) < f(x2) {
            b = x2;
        } else {
            a = x1;
        }
    }
    0.5 * (a + b)
}

/// Fits C̃ and k to (D (m), W (m³/s)) points of at least 3 distinct sizes.
///
/// ```
/// # use silo::analysis::beverloo::fit;
/// let (d, g): (f64, f64) = (1e-3, 9.81);
/// let w = |dd: f64| 0.0132 * g.sqrt() * ((dd - 1.4) * d).powf(1.5);
/// let pts: Vec<(f64, f64)> = [5.0, 5.5, 6.0, 6.5, 7.0].iter().map(|&x| (x * d, w(x))).collect();
/// let f = fit(&pts, d, g).unwrap();
/// assert!((f.k - 1.4).abs() < 1e-6 && (f.c - 0.0132).abs() < 1e-8);
/// ```
pub fn fit(points: &[(Real, Real)], d: Real, g: Real) -> Result<Fit, String> {
    let mut sizes: Vec<Real> = points.iter().map(|p| p.0).collect();
    sizes.sort_by(|a, b| a.total_cmp(b));
    sizes.dedup();
    if sizes.len() < 3 {
        return Err(format!(
            "the Beverloo fit needs at least 3 outlet sizes, got {} ({:?} d)",
            sizes.len(),
            sizes.iter().map(|s| s / d).collect::<Vec<_>>()
        ));
    }
    let hi = sizes[0] / d - 1e-6;
    let k = search(-3.0, hi, |k| best_c(points, k, d, g).1);
    let (c, residual) = best_c(points, k, d, g);
    Ok(Fit { c, k, residual })
}

/// Fits k alone with C̃ fixed (the refit of k(α) with the common C̃).
pub fn fit_k(points: &[(Real, Real)], c: Real, d: Real, g: Real) -> Result<Real, String> {
    let dmin = points.iter().map(|p| p.0).fold(Real::MAX, Real::min);
    if points.is_empty() {
        return Err("no points to fit k".into());
    }
    Ok(search(-3.0, dmin / d - 1e-6, |k| {
        fixed_c_residual(points, c, k, d, g)
    }))
}

/// g (m/s²) used by the fits: the scene's.
pub const G: Real = crate::engine::scene::STANDARD_GRAVITY;
/// Parametric-bootstrap draws of the Beverloo fit.
pub const BOOTSTRAP: usize = 200;
/// Seed of the bootstrap.
pub const BOOTSTRAP_SEED: u64 = 2024;

/// The Beverloo analysis of one container.
#[derive(Clone, Debug, Default)]
pub struct Beverloo {
    /// Angles with a fit (degrees).
    pub angles: Vec<Real>,
    /// C̃ per angle (m) and its bootstrap error.
    pub c: Vec<(Real, Real)>,
    /// k per angle (d) from the free fit, and its error.
    pub k_free: Vec<(Real, Real)>,
    /// Common C̃ (m), the mean over angles, and its error.
    pub c_common: (Real, Real),
    /// k(α) refitted with the common C̃, and its error.
    pub k: Vec<(Real, Real)>,
    /// δk(α) = k(0) − k(α), the widening of the effective opening D − k d in grain
    /// diameters, and its error. SPEC §7 writes k(α) − k(0); the paper's δk is
    /// positive and its effective opening is D + δk d (δk(45°) ≈ 0.5 ⇔ "an opening
    /// 0.5 d wider"), which is this sign.
    pub dk: Vec<(Real, Real)>,
    /// The bootstrap's draws of δk(α), one vector over [`Beverloo::angles`] per draw
    /// that fitted (the joint distribution, for tests across angles; empty without the
    /// α = 0 fit).
    pub dk_draws: Vec<Vec<Real>>,
    /// Why there is no fit, if there is none.
    pub error: Option<String>,
    /// Angles left out for having rates at fewer than 3 sizes, with those sizes (d).
    pub skipped: Vec<(Real, Vec<Real>)>,
    /// Degrees of freedom of the pooled scatter the errors come from: the t quantile
    /// of an interval is taken with these.
    pub df: usize,
}

struct Point {
    d: Real,
    rates: Vec<Real>,
    /// The pooled relative scatter of one realisation's W.
    rel_sd: Real,
}

/// One Beverloo estimate: free (C̃, k) per angle, the common C̃, k(α) with it.
type Estimate = (Vec<(Real, Real)>, Real, Vec<Real>);

/// Per angle, (D, mean W) of each system: what an estimate is fitted to.
type Means = [Vec<(Real, Real)>];

/// Fits every angle with rates at ≥ 3 sizes (the others are listed in
/// [`Beverloo::skipped`]). Errors by a parametric bootstrap: each system's
/// mean W is drawn again from N(W̄, (W̄ s_p)²/n) with the pooled relative scatter s_p
/// of the run ([`super::stats::pooled_relative_sd`]), and every fit repeated; the
/// error is the standard deviation of the refitted values. (A bootstrap over two or
/// three realisations per system has only a few distinct resamples and its variance is
/// biased low by (n−1)/n.) Its coverage is checked on synthetic data in the tests.
pub fn analyse_container(rates: &[SystemRates], container: Container, d: Real) -> Beverloo {
    analyse_seeded(rates, container, d, BOOTSTRAP_SEED)
}

/// [`analyse_container`] with the bootstrap drawn from `seed`: analyses whose draws
/// are combined (the δk(α; μ) study pairs draw b of each friction) need independent
/// streams.
pub fn analyse_seeded(rates: &[SystemRates], container: Container, d: Real, seed: u64) -> Beverloo {
    let (angles, skipped) = fittable(rates, container);
    if angles.is_empty() && !skipped.is_empty() {
        return Beverloo {
            error: Some(format!(
                "{container:?}: no angle has rates at 3 or more outlet sizes ({})",
                skipped
                    .iter()
                    .map(|(a, d)| format!("α = {a}°: {d:?} d"))
                    .collect::<Vec<_>>()
                    .join("; ")
            )),
            skipped,
            ..Default::default()
        };
    }
    let data = points(rates, container, &angles, d);
    // One estimate from per-system means (resampled or not).
    let estimate = |means: &[Vec<(Real, Real)>]| -> Result<Estimate, String> {
        let mut free = vec![];
        for (a, pts) in angles.iter().zip(means) {
            let f = fit(pts, d, G).map_err(|e| format!("{container:?} α = {a}°: {e}"))?;
            free.push((f.c, f.k));
        }
        let c_common = free.iter().map(|f| f.0).sum::<Real>() / free.len() as Real;
        let ks = means
            .iter()
            .map(|pts| fit_k(pts, c_common, d, G))
            .collect::<Result<Vec<_>, _>>()?;
        Ok((free, c_common, ks))
    };
    let means: Vec<Vec<(Real, Real)>> = data
        .iter()
        .map(|pts| pts.iter().map(|p| (p.d, mean_se(&p.rates).0)).collect())
        .collect();
    let (free, c_common, ks) = match angles.is_empty() {
        true => {
            return Beverloo {
                error: Some(format!("{container:?}: no rates")),
                ..Default::default()
            }
        }
        false => match estimate(&means) {
            Ok(e) => e,
            Err(e) => {
                return Beverloo {
                    error: Some(e),
                    ..Default::default()
                }
            }
        },
    };
    let samples = bootstrap(&data, &estimate, seed);
    let sd = |f: &dyn Fn(&Estimate) -> Real| {
        let v: Vec<Real> = samples.iter().map(f).collect();
        let (m, _) = mean_se(&v);
        if v.len() < 2 {
            return Real::NAN;
        }
        (v.iter().map(|x| (x - m) * (x - m)).sum::<Real>() / (v.len() - 1) as Real).sqrt()
    };
    let i0 = angles.iter().position(|&a| a == 0.0);
    let n = angles.len();
    Beverloo {
        angles: angles.clone(),
        c: (0..n).map(|i| (free[i].0, sd(&|s| s.0[i].0))).collect(),
        k_free: (0..n).map(|i| (free[i].1, sd(&|s| s.0[i].1))).collect(),
        c_common: (c_common, sd(&|s| s.1)),
        k: (0..n).map(|i| (ks[i], sd(&|s| s.2[i]))).collect(),
        dk: match i0 {
            Some(z) => (0..n)
                .map(|i| (ks[z] - ks[i], sd(&|s| s.2[z] - s.2[i])))
                .collect(),
            None => vec![],
        },
        dk_draws: match i0 {
            Some(z) => samples
                .iter()
                .map(|s| (0..n).map(|i| s.2[z] - s.2[i]).collect())
                .collect(),
            None => vec![],
        },
        error: None,
        skipped,
        df: rates
            .iter()
            .find(|s| s.system.container == container)
            .map_or(0, |s| s.df),
    }
}

/// The angles of `container` with rates at 3 or more outlet sizes (2 parameters), in
/// order, and the others with the sizes they have.
fn fittable(rates: &[SystemRates], container: Container) -> (Vec<Real>, Vec<(Real, Vec<Real>)>) {
    let mut angles: Vec<Real> = rates
        .iter()
        .filter(|s| s.system.container == container && !s.rates.is_empty())
        .map(|s| s.system.angle_deg)
        .collect();
    angles.sort_by(|a, b| a.total_cmp(b));
    angles.dedup();
    // Only the angles with rates at 3 or more sizes can be fitted (2 parameters); the
    // others are named in `skipped`.
    let sizes = |a: Real| {
        let mut d: Vec<Real> = rates
            .iter()
            .filter(|s| s.system.container == container && s.system.angle_deg == a)
            .filter(|s| !s.rates.is_empty())
            .map(|s| s.system.outlet_d)
            .collect();
        d.sort_by(|x, y| x.total_cmp(y));
        d.dedup();
        d
    };
    let skipped: Vec<(Real, Vec<Real>)> = angles
        .iter()
        .map(|&a| (a, sizes(a)))
        .filter(|(_, d)| d.len() < 3)
        .collect();
    angles.retain(|&a| sizes(a).len() >= 3);
    (angles, skipped)
}

/// Per angle, its systems with rates as fit points (D in metres).
fn points(
    rates: &[SystemRates],
    container: Container,
    angles: &[Real],
    d: Real,
) -> Vec<Vec<Point>> {
    angles
        .iter()
        .map(|&a| {
            rates
                .iter()
                .filter(|s| {
                    s.system.container == container
                        && s.system.angle_deg == a
                        && !s.rates.is_empty()
                })
                .map(|s| Point {
                    d: s.system.outlet_d * d,
                    rates: s.rates.clone(),
                    rel_sd: s.rel_sd,
                })
                .collect()
        })
        .collect()
}

/// The estimates of [`BOOTSTRAP`] parametric draws from `seed`: each
/// system's mean W drawn again from N(W̄, (W̄ s_p)²/n), the fits that succeed.
fn bootstrap(
    data: &[Vec<Point>],
    estimate: &dyn Fn(&Means) -> Result<Estimate, String>,
    seed: u64,
) -> Vec<Estimate> {
    let mut rng = crate::rng::Stream::new(seed);
    let mut samples = vec![];
    for _ in 0..BOOTSTRAP {
        let resampled: Vec<Vec<(Real, Real)>> = data
            .iter()
            .map(|pts| {
                pts.iter()
                    .map(|p| {
                        let n = p.rates.len() as Real;
                        let m = mean_se(&p.rates).0;
                        (p.d, m * (1.0 + p.rel_sd / n.sqrt() * rng.normal()))
                    })
                    .collect()
            })
            .collect();
        if let Ok(e) = estimate(&resampled) {
            samples.push(e);
        }
    }
    samples
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_known_c_and_k_from_noisy_rates() {
        let (d, g): (Real, Real) = (1e-3, 9.81);
        let mut rng = crate::rng::Stream::new(5);
        for (c, k) in [(0.0132, 1.2), (0.010, 0.5), (0.02, 2.0)] {
            let pts: Vec<(Real, Real)> = [5.0, 5.5, 6.0, 6.5, 7.0_f64]
                .iter()
                .flat_map(|&x| {
                    let w = c * g.sqrt() * ((x - k) * d).powf(1.5);
                    (0..20)
                        .map(|_| (x * d, w * (1.0 + rng.range(-0.01..0.01))))
                        .collect::<Vec<_>>()
                })
                .collect();
            let f = fit(&pts, d, g).unwrap();
            assert!((f.k - k).abs() < 0.05, "k {} vs {k}", f.k);
            assert!((f.c - c).abs() < 0.02 * c, "c {} vs {c}", f.c);
            let k2 = fit_k(&pts, c, d, g).unwrap();
            assert!((k2 - k).abs() < 0.02, "k with fixed c: {k2}");
        }
    }

    #[test]
    fn fewer_than_three_sizes_is_a_clear_error() {
        let err = fit(&[(5e-3, 1e-7), (6e-3, 2e-7), (6e-3, 2.1e-7)], 1e-3, 9.81).unwrap_err();
        assert_eq!(
            err,
            "the Beverloo fit needs at least 3 outlet sizes, got 2 ([5.0, 6.0] d)"
        );
    }
}
