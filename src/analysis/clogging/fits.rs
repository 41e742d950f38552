//! ⟨s⟩(D) of one angle by two forms, fitted by the avalanche sizes' likelihood and
//! compared by AIC.
//!
//! - **exp(C D²)** (Thomas & Durian): ⟨s⟩ = A exp(C D²), two parameters;
//! - **the power-law divergence** (Zuriguel et al. 2005): ⟨s⟩ = A (D_c − D)^(−γ), three
//!   parameters (D_c beyond the largest D).
//!
//! **The likelihood.** With exponential sizes, a point's n complete avalanches and S
//! grains at risk (censored sizes included) have the log-likelihood −n ln⟨s⟩ − S/⟨s⟩,
//! which is that of a Poisson count n with mean S/⟨s⟩ less a constant: each form is a
//! Poisson regression of the clog counts on the exposures with the log link, ln λ =
//! b₀ + b₁ z, z = D² (exp form) or z = ln(D_c − D) (power form, D_c profiled: a grid in
//! ln(D_c − D_max) from 0.01 d to 1000 d, then golden section). Fitted by Newton's
//! method (the log-likelihood is concave in (b₀, b₁)); errors from the observed
//! information. A point without a complete avalanche enters with n = 0 and its
//! exposure; it is the likelihood of the data, not least squares on log⟨s⟩, so no
//! point needs a finite ⟨s⟩.
//!
//! **The comparison**: ΔAIC = AIC(power) − AIC(exp), AIC = 2k − 2 ln L. A form is
//! favoured when the other's AIC is [`AIC_MARGIN`] or more above its own; else the
//! forms are not distinguishable at this n. It needs more points than the larger
//! form's parameters (4 or more sizes).

use crate::math::{ln, Real};

/// The AIC difference at which one form is favoured **(choice)**: 2, the usual margin
/// below which two models have comparable support (Burnham & Anderson).
pub const AIC_MARGIN: Real = 2.0;

/// One point as the fits see it: abscissa x (d), complete avalanches n, grains at
/// risk S.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obs {
    /// The abscissa (d): D, or another candidate opening.
    pub x: Real,
    /// Complete avalanches.
    pub n: u64,
    /// Grains at risk.
    pub s: Real,
}

/// A Poisson regression ln λ = b₀ + b₁ (z − z̄) fitted to (z, n, S) points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// The mean z of the points, where the intercept is taken.
    pub z_mean: Real,
    /// b₀ (at z̄) and b₁.
    pub b: [Real; 2],
    /// Their covariance (inverse observed information).
    pub cov: [[Real; 2]; 2],
    /// The log-likelihood Σ (n ln λ − λ S).
    pub loglik: Real,
}

impl Line {
    /// ln λ at z.
    pub fn ln_rate(&self, z: Real) -> Real {
        self.b[0] + self.b[1] * (z - self.z_mean)
    }
}

/// Σ (n ln λ − λ S) of points (z, n, S) under ln λ = b₀ + b₁(z − z̄).
fn loglik(pts: &[(Real, u64, Real)], z_mean: Real, b: [Real; 2]) -> Real {
    pts.iter()
        .map(|&(z, n, s)| {
            let l = b[0] + b[1] * (z - z_mean);
            n as Real * l - s * libm::exp(l)
        })
        .sum()
}

/// The saturated log-likelihood of points (each its own λ = n/S): the deviance's top.
pub fn saturated(obs: &[Obs]) -> Real {
    obs.iter()
        .filter(|o| o.n > 0)
        .map(|o| o.n as Real * (ln(o.n as Real / o.s) - 1.0))
        .sum()
}

/// The maximum-likelihood line through points (z, n, S) (S > 0), by Newton's method
/// with step halving. None with fewer than two distinct z, no clog at all, or where
/// the maximum lies at infinity (the clogs all at one end: b₁ runs away).
pub fn poisson_line(pts: &[(Real, u64, Real)]) -> Option<Line> {
    let pts: Vec<(Real, u64, Real)> = pts.iter().copied().filter(|p| p.2 > 0.0).collect();
    let clogs: u64 = pts.iter().map(|p| p.1).sum();
    let (zl, zh) = pts.iter().fold((Real::MAX, Real::MIN), |(lo, hi), p| {
        (lo.min(p.0), hi.max(p.0))
    });
    if clogs == 0 || pts.len() < 2 || zh - zl <= 1e-12 * zh.abs().max(1.0) {
        return None;
    }
    let z_mean = pts.iter().map(|p| p.0).sum::<Real>() / pts.len() as Real;
    let exposure: Real = pts.iter().map(|p| p.2).sum();
    let mut b = [ln(clogs as Real / exposure), 0.0];
    let mut l = loglik(&pts, z_mean, b);
    let info = |b: [Real; 2]| {
        let (mut g, mut h) = ([0.0; 2], [[0.0; 2]; 2]);
        for &(z, n, s) in &pts {
            let dz = z - z_mean;
            let mu = s * libm::exp(b[0] + b[1] * dz);
            let r = n as Real - mu;
            g[0] += r;
            g[1] += r * dz;
            h[0][0] += mu;
            h[0][1] += mu * dz;
            h[1][1] += mu * dz * dz;
        }
        h[1][0] = h[0][1];
        (g, h)
    };
    for _ in 0..200 {
        let (g, h) = info(b);
        let det = h[0][0] * h[1][1] - h[0][1] * h[1][0];
        if det.is_nan() || det <= 0.0 {
            return None;
        }
        let step = [
            (h[1][1] * g[0] - h[0][1] * g[1]) / det,
            (h[0][0] * g[1] - h[1][0] * g[0]) / det,
        ];
        let mut t = 1.0;
        let mut next = [b[0] + step[0], b[1] + step[1]];
        let mut ln_next = loglik(&pts, z_mean, next);
        while (ln_next.is_nan() || ln_next < l - 1e-12 * l.abs()) && t > 1e-10 {
            t *= 0.5;
            next = [b[0] + t * step[0], b[1] + t * step[1]];
            ln_next = loglik(&pts, z_mean, next);
        }
        let moved = (next[0] - b[0]).abs() + (next[1] - b[1]).abs() * (zh - zl);
        (b, l) = (next, ln_next);
        if b[1].abs() * (zh - zl) > 200.0 {
            return None;
        }
        if moved < 1e-11 {
            let (_, h) = info(b);
            let det = h[0][0] * h[1][1] - h[0][1] * h[1][0];
            let cov = [
                [h[1][1] / det, -h[0][1] / det],
                [-h[1][0] / det, h[0][0] / det],
            ];
            return Some(Line {
                z_mean,
                b,
                cov,
                loglik: l,
            });
        }
    }
    None
}

/// The exp(C D²) form's fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpFit {
    /// The regression ln λ on D² (ln⟨s⟩ = −ln λ).
    pub line: Line,
}

impl ExpFit {
    /// C (1/d²) with its standard error: ⟨s⟩ = A exp(C D²).
    pub fn c(&self) -> (Real, Real) {
        (-self.line.b[1], self.line.cov[1][1].sqrt())
    }

    /// ln A.
    pub fn ln_a(&self) -> Real {
        -self.line.ln_rate(0.0)
    }

    /// ln⟨s⟩ at x (d).
    pub fn ln_mean(&self, x: Real) -> Real {
        -self.line.ln_rate(x * x)
    }
}

/// Fits exp(C D²) to the points. None as [`poisson_line`].
pub fn fit_exp(obs: &[Obs]) -> Option<ExpFit> {
    let pts: Vec<(Real, u64, Real)> = obs.iter().map(|o| (o.x * o.x, o.n, o.s)).collect();
    poisson_line(&pts).map(|line| ExpFit { line })
}

/// The power-law form's fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerFit {
    /// D_c (d).
    pub dc: Real,
    /// The regression ln λ on ln(D_c − D) at that D_c: γ = b₁.
    pub line: Line,
}

impl PowerFit {
    /// γ, with its standard error at the fitted D_c.
    pub fn gamma(&self) -> (Real, Real) {
        (self.line.b[1], self.line.cov[1][1].sqrt())
    }

    /// ln⟨s⟩ at x (d), NaN at and beyond D_c.
    pub fn ln_mean(&self, x: Real) -> Real {
        if x < self.dc {
            -self.line.ln_rate(ln(self.dc - x))
        } else {
            Real::NAN
        }
    }

    /// Whether D_c sits at the search's upper end (1000 d beyond the largest D): the
    /// data show no divergence, and the form has become exponential in D.
    pub fn at_edge(&self, obs: &[Obs]) -> bool {
        let top = obs.iter().map(|o| o.x).fold(Real::MIN, Real::max);
        self.dc - top > 0.999 * DC_SPAN.1
    }
}

/// The range of D_c − D_max searched (d).
const DC_SPAN: (Real, Real) = (0.01, 1000.0);

/// Fits the power-law divergence to the points, D_c profiled. None with fewer than
/// three distinct D or where no D_c gives a fit.
pub fn fit_power(obs: &[Obs]) -> Option<PowerFit> {
    let top = obs.iter().map(|o| o.x).fold(Real::MIN, Real::max);
    let mut xs: Vec<Real> = obs.iter().map(|o| o.x).collect();
    xs.sort_by(Real::total_cmp);
    xs.dedup();
    if xs.len() < 3 {
        return None;
    }
    let at = |u: Real| {
        let dc = top + libm::exp(u);
        let pts: Vec<(Real, u64, Real)> = obs.iter().map(|o| (ln(dc - o.x), o.n, o.s)).collect();
        poisson_line(&pts).map(|line| PowerFit { dc, line })
    };
    let score = |u: Real| at(u).map_or(Real::NEG_INFINITY, |f| f.line.loglik);
    let (lo, hi) = (ln(DC_SPAN.0), ln(DC_SPAN.1));
    let steps = 200;
    let h = (hi - lo) / steps as Real;
    let mut best = (lo, score(lo));
    for i in 1..=steps {
        let u = lo + h * i as Real;
        let v = score(u);
        if v > best.1 {
            best = (u, v);
        }
    }
    if !best.1.is_finite() {
        return None;
    }
    let (mut a, mut b) = ((best.0 - h).max(lo), (best.0 + h).min(hi));
    let r = 0.5 * (libm::sqrt(5.0) - 1.0);
    for _ in 0..60 {
        let (u1, u2) = (b - r * (b - a), a + r * (b - a));
        if score(u1) > score(u2) {
            b = u2;
        } else {
            a = u1;
        }
    }
    let u = 0.5 * (a + b);
    match at(u) {
        Some(f) if f.line.loglik >= best.1 => Some(f),
        _ => at(best.0),
    }
}

/// Which form the comparison favours, from a fixed set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Favoured {
    /// exp(C D²).
    Exp,
    /// The power-law divergence.
    Power,
    /// |ΔAIC| below the margin.
    Neither,
    /// Too few points, or a form does not fit.
    NotTestable,
}

impl Favoured {
    /// Its words in the report.
    pub fn word(self) -> &'static str {
        match self {
            Favoured::Exp => "exp(C D²) favoured",
            Favoured::Power => "power law favoured",
            Favoured::Neither => "not distinguishable at this n",
            Favoured::NotTestable => "not testable at this n",
        }
    }
}

/// Both forms on one angle's points and their comparison.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forms {
    /// Points with grains at risk.
    pub points: usize,
    /// The exp(C D²) fit.
    pub exp: Option<ExpFit>,
    /// The power-law fit.
    pub power: Option<PowerFit>,
    /// The saturated log-likelihood (each point its own ⟨s⟩).
    pub saturated: Real,
    /// AIC(power) − AIC(exp) (NaN unless both fit).
    pub delta_aic: Real,
    /// The verdict.
    pub favoured: Favoured,
}

impl Forms {
    /// A form's deviance against the saturated model and its χ² p-value (points − k
    /// df), the form's own goodness of fit; NaN where it did not fit or has no df.
    pub fn goodness(&self, loglik: Option<Real>, k: usize) -> (Real, Real) {
        match loglik {
            Some(l) if self.points > k => {
                let dev = (2.0 * (self.saturated - l)).max(0.0);
                (
                    dev,
                    crate::analysis::stats::chi2_tail(dev, (self.points - k) as Real),
                )
            }
            _ => (Real::NAN, Real::NAN),
        }
    }
}

/// Fits both forms to `obs` and compares them (see the module docs).
pub fn compare(obs: &[Obs]) -> Forms {
    let obs: Vec<Obs> = obs.iter().copied().filter(|o| o.s > 0.0).collect();
    let exp = fit_exp(&obs);
    let power = fit_power(&obs);
    let delta_aic = match (exp, power) {
        (Some(e), Some(p)) => (2.0 * 3.0 - 2.0 * p.line.loglik) - (2.0 * 2.0 - 2.0 * e.line.loglik),
        _ => Real::NAN,
    };
    let favoured = if obs.len() < 4 || !delta_aic.is_finite() {
        Favoured::NotTestable
    } else if delta_aic >= AIC_MARGIN {
        Favoured::Exp
    } else if delta_aic <= -AIC_MARGIN {
        Favoured::Power
    } else {
        Favoured::Neither
    };
    Forms {
        points: obs.len(),
        exp,
        power,
        saturated: saturated(&obs),
        delta_aic,
        favoured,
    }
}
