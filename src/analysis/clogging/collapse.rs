//! Which opening governs clogging: does ⟨s⟩ of each bevelled silo and hopper angle,
//! against a candidate abscissa, fall on the flat silo's curve?
//!
//! Three candidates per angle: the real opening D; the effective opening D + δk(α) d
//! (SPEC §9, δk from [`DK_INPUT`]); the opening projected along the exiting grains'
//! velocity, D⊥ (Thomas & Durian), measured by the tier `exits`
//! ([`super::exits`]), where it lies beside the study's. For D⊥ the flat silo's own
//! points move too: its curve is taken at its own D⊥.
//!
//! **The test** (per angle and candidate): a likelihood ratio on the avalanche sizes'
//! likelihood ([`super::fits`]). Under the null the angle's points lie on the flat
//! silo's curve ⟨s⟩ = A exp(C x²) at their candidate abscissa x: one exp(C x²) fit of
//! the flat silo's points and the angle's together. The alternative gives the flat
//! silo its own exp(C D²) fit and each of the angle's points its own ⟨s⟩. LR = 2(ℓ_alt
//! − ℓ_null), χ² with as many df as the angle's points; the flat curve's own error
//! enters through the joint fit. Only points whose x lies inside the flat silo's
//! measured D enter (the curve is interpolated, never extrapolated); the others are
//! counted as left out. Holm over every angle × candidate tested.
//!
//! **Verdicts**: *does not collapse* where the Holm-adjusted p is below 0.05. Else
//! *collapses* where the test would have seen the other candidate: its power, by
//! simulation ([`detectable_shift`]), reaches 80% at a shift of the abscissa no larger
//! than the distance between the candidates towards the other one; else *not
//! resolved at this n*. The other candidate of D is D + δk d and that of D + δk d is D,
//! a distance δk(α); that of D⊥ is D (the hypothesis that the real opening governs,
//! which puts each of the angle's points at the flat silo's D⊥ of the same D), at a
//! distance of the mean over the angle's points of |D⊥(D, α) − D⊥(D, 0°)|. *Not
//! testable* without points in range or a flat fit. The abscissas are taken as exact:
//! δk without an error, D⊥ with its jackknife interval shown beside the test.

use super::exits::{opening_of, Projection};
use super::fits::{fit_exp, saturated, ExpFit, Obs};
use super::sizes::{curves, Point};
use crate::analysis::stats::{chi2_tail, gamma_q, holm, FAMILY_ALPHA};
use crate::analysis::System;
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::rng::Stream;

/// δk(α) (d) relative to the flat silo, per (container, α): **inputs, not measured by
/// the clogging study**. They are the values written in the comment of
/// `experiments/clogging.ron` (its cost estimate), which took them from the scale
/// study's W(α)/W(0) (`results/scale`): 0.25, 0.53, 0.91 d for the 30, 45, 70° bevels,
/// 0.61 and 1.55 d for the 45, 70° hoppers. No error is attached to them; the
/// collapse test treats them as exact. (The quick tier's Beverloo fits, in
/// `results/quick/tables/beverloo.csv`, give 0.27, 0.47 and 0.87 d for the bevels.)
pub const DK_INPUT: [(Container, Real, Real); 6] = [
    (Container::Silo, 0.0, 0.0),
    (Container::Silo, 30.0, 0.25),
    (Container::Silo, 45.0, 0.53),
    (Container::Silo, 70.0, 0.91),
    (Container::Hopper, 45.0, 0.61),
    (Container::Hopper, 70.0, 1.55),
];

/// δk(α) of [`DK_INPUT`] for a container and angle, if listed.
pub fn dk_input(container: Container, angle_deg: Real) -> Option<Real> {
    DK_INPUT
        .iter()
        .find(|e| e.0 == container && e.1 == angle_deg)
        .map(|e| e.2)
}

/// The power a verdict of *collapses* needs against the other candidate.
pub const POWER_TARGET: Real = 0.8;
/// Simulated trials per shift in [`detectable_shift`].
pub const POWER_TRIALS: usize = 400;
/// The largest shift of the abscissa searched (d).
pub const SHIFT_MAX: Real = 3.0;

/// A candidate abscissa.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Candidate {
    /// The real opening D.
    Opening,
    /// D + δk(α) d.
    Effective,
    /// D⊥, D projected along the exiting grains' velocity ([`super::exits`]),
    /// measured by the tier `exits`.
    Projected,
}

impl Candidate {
    /// Every candidate, in the report's order.
    pub const ALL: [Candidate; 3] = [
        Candidate::Opening,
        Candidate::Effective,
        Candidate::Projected,
    ];

    /// Its words in the report.
    pub fn words(self) -> &'static str {
        match self {
            Candidate::Opening => "D",
            Candidate::Effective => "D + δk d",
            Candidate::Projected => "D⊥ (along the exit velocity)",
        }
    }

    /// The abscissa of `system` with `dk` (δk of its angle) and the exits' table
    /// `exits`, or None (not testable).
    pub fn abscissa(
        self,
        system: System,
        dk: Option<Real>,
        exits: Option<&[Projection]>,
    ) -> Option<Real> {
        match self {
            Candidate::Opening => Some(system.outlet_d),
            Candidate::Effective => dk.map(|k| system.outlet_d + k),
            Candidate::Projected => exits.and_then(|t| opening_of(t, system)),
        }
    }
}

/// A collapse verdict, from a fixed set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Not rejected, with the power to see the other candidate.
    Collapses,
    /// Rejected (Holm-adjusted p < 0.05).
    DoesNotCollapse,
    /// Neither: the test could not have seen the other candidate.
    NotResolved,
    /// No test.
    NotTestable,
}

impl Verdict {
    /// Its words in the report.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Collapses => "collapses",
            Verdict::DoesNotCollapse => "does not collapse",
            Verdict::NotResolved => "not resolved at this n",
            Verdict::NotTestable => "not testable",
        }
    }
}

/// One likelihood-ratio test of an angle's points against the flat silo's curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Test {
    /// The statistic.
    pub lr: Real,
    /// Its df: the angle's points entering.
    pub df: usize,
    /// χ² p-value.
    pub p: Real,
    /// The angle's points outside the flat silo's range, left out.
    pub left_out: usize,
}

/// The flat silo's points' range of x (those with grains at risk).
fn flat_range(flat: &[Obs]) -> (Real, Real) {
    flat.iter()
        .filter(|o| o.s > 0.0)
        .fold((Real::MAX, Real::MIN), |(lo, hi), o| {
            (lo.min(o.x), hi.max(o.x))
        })
}

/// The test of `other` (each at its candidate abscissa) against the flat silo's
/// points `flat` (at D). None without an exp fit or without a point in range.
pub fn lr_test(flat: &[Obs], other: &[Obs]) -> Option<Test> {
    let (lo, hi) = flat_range(flat);
    let eps = 1e-9;
    let inside: Vec<Obs> = other
        .iter()
        .copied()
        .filter(|o| o.s > 0.0 && o.x >= lo - eps && o.x <= hi + eps)
        .collect();
    let with_grains = other.iter().filter(|o| o.s > 0.0).count();
    if inside.is_empty() {
        return None;
    }
    let alone = fit_exp(flat)?;
    let both: Vec<Obs> = flat.iter().chain(&inside).copied().collect();
    let joint = fit_exp(&both)?;
    let lr = (2.0 * (alone.line.loglik + saturated(&inside) - joint.line.loglik)).max(0.0);
    Some(Test {
        lr,
        df: inside.len(),
        p: chi2_tail(lr, inside.len() as Real),
        left_out: with_grains - inside.len(),
    })
}

/// A Poisson draw of mean `mu` by inversion of the uniform `u` ∈ [0, 1): the smallest
/// k with P(N ≤ k) > u (monotone in `mu` for a fixed `u`, so common random numbers
/// give power curves without jitter). Summed term by term below a mean of 600, by
/// bisection on the regularised gamma function above.
pub fn poisson_draw(u: Real, mu: Real) -> u64 {
    if mu.is_nan() || mu <= 0.0 {
        return 0;
    }
    if mu < 600.0 {
        let (mut k, mut term) = (0u64, libm::exp(-mu));
        let (mut cdf, top) = (term, (mu + 40.0 * mu.sqrt() + 40.0) as u64);
        while cdf <= u && k < top {
            k += 1;
            term *= mu / k as Real;
            cdf += term;
        }
        return k;
    }
    let (mut lo, mut hi) = (0u64, (mu + 40.0 * mu.sqrt() + 40.0) as u64);
    while lo < hi {
        let mid = (lo + hi) / 2;
        // P(N ≤ k) = Q(k + 1, μ).
        if gamma_q((mid + 1) as Real, mu) > u {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    lo
}

/// The shift of the angle's abscissa (d, in the direction `sign` = ±1) that the test
/// at `level` detects with [`POWER_TARGET`] power: simulated clog counts at the
/// observed exposures, the flat silo's from its own exp fit `truth` at D, the angle's
/// from it at x + sign·Δ; [`POWER_TRIALS`] trials per Δ with common random numbers
/// (seeded by `seed`), Δ by bisection on [0, [`SHIFT_MAX`]] (infinite where even that
/// is not detected).
pub fn detectable_shift(
    flat: &[Obs],
    other: &[Obs],
    truth: &ExpFit,
    sign: Real,
    level: Real,
    seed: u64,
) -> Real {
    let mut rng = Stream::new(seed);
    let k = flat.len() + other.len();
    let u: Vec<Real> = (0..POWER_TRIALS * k)
        .map(|_| rng.uniform(0.0, 1.0))
        .collect();
    let power = |shift: Real| {
        let mut hits = 0;
        for t in 0..POWER_TRIALS {
            let draw = |i: usize, o: &Obs, x: Real| Obs {
                n: poisson_draw(u[t * k + i], o.s * libm::exp(-truth.ln_mean(x))),
                ..*o
            };
            let f: Vec<Obs> = flat
                .iter()
                .enumerate()
                .map(|(i, o)| draw(i, o, o.x))
                .collect();
            let a: Vec<Obs> = other
                .iter()
                .enumerate()
                .map(|(i, o)| draw(flat.len() + i, o, o.x + sign * shift))
                .collect();
            hits += usize::from(lr_test(&f, &a).is_some_and(|t| t.p < level));
        }
        hits as Real / POWER_TRIALS as Real
    };
    if power(SHIFT_MAX) < POWER_TARGET {
        return Real::INFINITY;
    }
    let (mut lo, mut hi) = (0.0, SHIFT_MAX);
    for _ in 0..12 {
        let mid = 0.5 * (lo + hi);
        if power(mid) >= POWER_TARGET {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// A tested row's verdict (see the module docs): *does not collapse* below the family's
/// level after Holm (`adjusted`); else *collapses* where the shift seen with 80% power
/// (`shift80`, d) is no larger than the distance to the other candidate (`distance`,
/// d, its sign ignored; none or 0: nothing to see); else *not resolved at this n*.
pub fn verdict_of(adjusted: Real, shift80: Real, distance: Option<Real>) -> Verdict {
    if adjusted < FAMILY_ALPHA {
        Verdict::DoesNotCollapse
    } else if distance.is_some_and(|k| k.abs() > 0.0 && shift80 <= k.abs()) {
        Verdict::Collapses
    } else {
        Verdict::NotResolved
    }
}

/// One angle × candidate of the collapse study.
#[derive(Clone, Debug, PartialEq)]
pub struct Collapse {
    /// Container and α (degrees) of the angle.
    pub curve: (Container, Real),
    /// The candidate abscissa.
    pub candidate: Candidate,
    /// δk(α) input (d), where listed.
    pub dk: Option<Real>,
    /// The distance to the other candidate (d) that a verdict of *collapses* needs
    /// the power for (see the module docs), where known.
    pub distance: Option<Real>,
    /// The test, where made.
    pub test: Option<Test>,
    /// Its Holm-adjusted p (NaN where not tested).
    pub adjusted: Real,
    /// The shift detected with 80% power at the Bonferroni level (d), towards the
    /// other candidate (NaN where not tested, infinite beyond [`SHIFT_MAX`]).
    pub shift80: Real,
    /// The verdict.
    pub verdict: Verdict,
    /// Why not testable, where it is not.
    pub why: &'static str,
}

/// Why a test could not be made: the first reason that applies.
fn why_not(
    cand: Candidate,
    dk: Option<Real>,
    exits: Option<&[Projection]>,
    flat: Option<&ExpFit>,
) -> &'static str {
    match (cand, dk, exits, flat) {
        (Candidate::Projected, _, None, _) => {
            "no exit velocities beside (the tier `exits` of experiments/clogging.ron)"
        }
        (Candidate::Effective, None, _, _) => "no δk input for this angle",
        (_, _, _, None) => "no exp fit of the flat silo (fewer than 2 sizes or no clog)",
        (Candidate::Projected, ..) => "no D⊥ for every point of the angle and the flat silo",
        _ => "no point inside the flat silo's D",
    }
}

/// The points of one curve as observations at a candidate's abscissa (None where
/// the candidate has none for one of them).
fn observations(
    points: &[&Point],
    c: Candidate,
    dk: Option<Real>,
    exits: Option<&[Projection]>,
) -> Option<Vec<Obs>> {
    points
        .iter()
        .map(|p| {
            Some(Obs {
                x: c.abscissa(p.system, dk, exits)?,
                n: p.complete(),
                s: p.exposure() as Real,
            })
        })
        .collect()
}

/// The distance from D⊥ to D for the points `other` of an angle (signed: the mean
/// over them of D⊥(D, α) − D⊥(D, 0°), the flat silo's D⊥ at the same D), or None
/// where one lacks either.
fn projected_distance(other: &[&Point], exits: Option<&[Projection]>) -> Option<Real> {
    let t = exits?;
    let gaps: Option<Vec<Real>> = other
        .iter()
        .map(|p| {
            let flat = System::of_parts(Container::Silo, p.system.outlet_d, 0.0);
            Some(opening_of(t, p.system)? - opening_of(t, flat)?)
        })
        .collect();
    let gaps = gaps?;
    (!gaps.is_empty()).then(|| gaps.iter().sum::<Real>() / gaps.len() as Real)
}

/// The collapse study of `points` (see the module docs), D⊥ from `exits` where
/// given; power simulations seeded from `seed` (one stream per test, seed + its
/// index).
pub fn study(points: &[Point], exits: Option<&[Projection]>, seed: u64) -> Vec<Collapse> {
    let of = |c: Container, a: Real| -> Vec<&Point> {
        points
            .iter()
            .filter(|p| p.system.container == c && p.system.angle_deg == a)
            .collect()
    };
    // The flat silo at each candidate's abscissa (its own δk is 0), and its fit there.
    let flat_at = |cand: Candidate| observations(&of(Container::Silo, 0.0), cand, Some(0.0), exits);
    let flats: Vec<(Option<Vec<Obs>>, Option<ExpFit>)> = Candidate::ALL
        .iter()
        .map(|&c| {
            let f = flat_at(c);
            let fit = f.as_ref().and_then(|f| fit_exp(f));
            (f, fit)
        })
        .collect();
    let curves: Vec<(Container, Real)> = curves(points)
        .into_iter()
        .filter(|&c| c != (Container::Silo, 0.0))
        .collect();
    let mut out: Vec<Collapse> = vec![];
    let mut obs: Vec<(Option<Vec<Obs>>, usize)> = vec![];
    for &(c, a) in &curves {
        let dk = dk_input(c, a);
        for (ci, cand) in Candidate::ALL.into_iter().enumerate() {
            let o = observations(&of(c, a), cand, dk, exits);
            let (flat, truth) = &flats[ci];
            let distance = match cand {
                Candidate::Projected => projected_distance(&of(c, a), exits),
                _ => dk,
            };
            out.push(Collapse {
                curve: (c, a),
                candidate: cand,
                dk,
                distance,
                test: o
                    .as_ref()
                    .zip(flat.as_ref())
                    .and_then(|(o, f)| lr_test(f, o)),
                adjusted: Real::NAN,
                shift80: Real::NAN,
                verdict: Verdict::NotTestable,
                why: why_not(cand, dk, exits, truth.as_ref()),
            });
            obs.push((o, ci));
        }
    }
    let raw: Vec<Real> = out.iter().filter_map(|c| c.test.map(|t| t.p)).collect();
    let (adjusted, level) = (holm(&raw), FAMILY_ALPHA / raw.len().max(1) as Real);
    let mut next = adjusted.into_iter();
    for (i, c) in out.iter_mut().enumerate() {
        let (o, ci) = &obs[i];
        let (Some(_), Some(o), (Some(flat), Some(truth))) = (c.test, o, &flats[*ci]) else {
            continue;
        };
        c.adjusted = next.next().unwrap_or(Real::NAN);
        // Towards the other candidate: D + δk d lies above D; D (for D⊥) lies on the
        // other side of the signed distance.
        let sign = match c.candidate {
            Candidate::Opening => 1.0,
            Candidate::Effective => -1.0,
            Candidate::Projected => -c.distance.map_or(1.0, Real::signum),
        };
        c.shift80 = detectable_shift(flat, o, truth, sign, level, seed + i as u64);
        c.why = "";
        c.verdict = verdict_of(c.adjusted, c.shift80, c.distance);
    }
    out
}
