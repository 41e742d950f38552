//! The δk(α; μ) study from records: a Beverloo analysis and a stagnant-zone edge per
//! friction, the asymptote's test at the steepest angle, the collapse tests, and the
//! family's Holm adjustment.

use super::collapse::{self, Collapse, Curve, Measure};
use super::stagnant::{edge_angle_of, EdgeAngle};
use crate::analysis::beverloo::{analyse_seeded, Beverloo, BOOTSTRAP, BOOTSTRAP_SEED};
use crate::analysis::profiles::{average, Profile};
use crate::analysis::stats::{holm, p_equivalent, p_two_sided, Estimate, Evidence, Verdict};
use crate::analysis::stats::{t_cdf, t_quantile, testable, FAMILY_ALPHA};
use crate::analysis::{system_rates_of, System, SystemRates};
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::record::Record;

/// The margin of the asymptote's equivalence test (d): δk at the steepest angle
/// "reaches" 2τ when its 90% interval lies within ±0.1 d of it. **(choice)** A tenth
/// of the asymptote, twice the ±0.05 d precision issue #42 asks of each point: finer
/// than the paper's own reading of Fig. 5(b) (δk(70°) ≈ 0.9), coarse enough to be
/// decided at the quick tier's ±0.06 d.
pub const ASYMPTOTE_MARGIN: Real = 0.1;

/// Seed of the edge angles' bootstrap (plus the friction's index).
pub const EDGE_SEED: u64 = 4242;

/// Seed of the collapse tests' simulated power (plus the measure's index).
pub const POWER_SEED: u64 = 4343;

/// One friction's measurements.
#[derive(Clone, Debug)]
pub struct Friction {
    /// The variant's name (None: the manifest's own material, the anchor).
    pub variant: Option<String>,
    /// μ.
    pub mu: Real,
    /// Rates per system.
    pub rates: Vec<SystemRates>,
    /// The silo's Beverloo analysis: δk(α) with its bootstrap errors and draws.
    pub silo: Beverloo,
    /// The flat silo's stagnant-zone edge.
    pub edge: Option<EdgeAngle>,
}

/// The test of δk at the steepest angle against the asymptote 2τ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AsymptoteTest {
    /// μ.
    pub mu: Real,
    /// The angle (degrees).
    pub angle: Real,
    /// δk − 2τ (d), its bootstrap error and df.
    pub offset: Estimate,
    /// Raw p-values: for, two one-sided tests within ±[`ASYMPTOTE_MARGIN`]; against,
    /// the two-sided test of δk = 2τ.
    pub raw: Evidence,
    /// The same, Holm-adjusted over the study's family.
    pub adjusted: Evidence,
    /// The chance that the equivalence test (unadjusted, 5%) passes if δk were 2τ
    /// exactly, at this error: 2 F_t((m − t(0.95) se)/se) − 1, or 0.
    pub power: Real,
}

/// Everything the report and figure show.
#[derive(Clone, Debug)]
pub struct Study {
    /// Per friction, the anchor (the manifest's own μ) first.
    pub frictions: Vec<Friction>,
    /// The asymptote 2τ (d).
    pub asymptote: Real,
    /// The hopper at the anchor's μ against the flat silo (its α = 0).
    pub hopper: Beverloo,
    /// Per friction, δk at the steepest angle against the asymptote.
    pub asymptote_tests: Vec<AsymptoteTest>,
    /// Per measure: the test (None: not testable) and its Holm-adjusted p-value.
    pub collapse: Vec<(Measure, Option<Collapse>, Real)>,
    /// Per other friction: (μ, r, pairs), the correlation of log W (less its system's
    /// mean) with the anchor's run of the same system and replica, which starts from
    /// the same pour seed.
    pub seed_correlation: Vec<(Real, Real, usize)>,
}

impl AsymptoteTest {
    /// Its verdict from the adjusted p-values (not testable without an error).
    pub fn verdict(&self) -> Verdict {
        if testable(&self.offset) {
            self.adjusted.verdict(FAMILY_ALPHA)
        } else {
            Verdict::NotTestable
        }
    }
}

/// Each finished run's log W less the mean log W of its system, by (system, replica),
/// for the runs of `variant`.
fn residuals(records: &[Record], variant: Option<&str>) -> Vec<((System, u32), Real)> {
    let mine: Vec<(System, u32, Real)> = records
        .iter()
        .filter(|r| r.variant.as_deref() == variant)
        .filter_map(|r| Some((System::of(r), r.replica, r.rate?.rate.ln())))
        .collect();
    mine.iter()
        .map(|&(s, rep, lw)| {
            let same: Vec<Real> = mine.iter().filter(|m| m.0 == s).map(|m| m.2).collect();
            (
                (s, rep),
                lw - same.iter().sum::<Real>() / same.len() as Real,
            )
        })
        .collect()
}

/// [`Study::seed_correlation`].
fn seed_correlation(records: &[Record], frictions: &[Friction]) -> Vec<(Real, Real, usize)> {
    let Some(anchor) = frictions.first() else {
        return vec![];
    };
    let a = residuals(records, anchor.variant.as_deref());
    frictions[1..]
        .iter()
        .map(|f| {
            let pairs: Vec<(Real, Real)> = residuals(records, f.variant.as_deref())
                .into_iter()
                .filter_map(|(k, v)| a.iter().find(|x| x.0 == k).map(|x| (x.1, v)))
                .collect();
            let dot = |g: &dyn Fn(&(Real, Real)) -> Real| pairs.iter().map(g).sum::<Real>();
            let r = dot(&|p| p.0 * p.1) / (dot(&|p| p.0 * p.0) * dot(&|p| p.1 * p.1)).sqrt();
            (f.mu, r, pairs.len())
        })
        .collect()
}

/// The raw p-values of the asymptote's row from δk − 2τ: for, two one-sided tests
/// that it lies within ±[`ASYMPTOTE_MARGIN`] (below 0.05 exactly when its 90% interval
/// lies inside); against, the two-sided test of 0. Both 1 without an error.
pub fn asymptote_evidence(offset: Estimate) -> Evidence {
    if !testable(&offset) {
        return Evidence {
            for_claim: 1.0,
            against: 1.0,
        };
    }
    Evidence {
        for_claim: p_equivalent(offset, ASYMPTOTE_MARGIN),
        against: p_two_sided(offset),
    }
}

/// The power of the asymptote's equivalence test at the error of `e`, if the truth
/// were 2τ exactly (NaN without an error).
pub fn equivalence_power(e: Estimate) -> Real {
    if !testable(&e) {
        return Real::NAN;
    }
    let z = (ASYMPTOTE_MARGIN - t_quantile(0.95, e.df) * e.se) / e.se;
    (2.0 * t_cdf(z, e.df) - 1.0).max(0.0)
}

/// The flat silo's profiles of one friction, one per outlet size.
fn flat_profiles(records: &[&Record], rates: &[SystemRates]) -> Vec<Profile> {
    let mine: Vec<Record> = records.iter().map(|r| (*r).clone()).collect();
    rates
        .iter()
        .filter(|s| s.system.container == Container::Silo && s.system.angle_deg == 0.0)
        .filter_map(|s| average(&mine, s.system, usize::MAX))
        .collect()
}

/// The friction's measurements; `index` picks its bootstrap seeds, so that the
/// frictions' draws are independent (the anchor's are those of `silo analyse`).
fn friction(
    records: &[Record],
    variant: Option<String>,
    mu: Real,
    index: u64,
    d: Real,
) -> Friction {
    let rates = system_rates_of(records, variant.as_deref());
    let silo = analyse_seeded(&rates, Container::Silo, d, BOOTSTRAP_SEED + index);
    let mine: Vec<&Record> = records.iter().filter(|r| r.variant == variant).collect();
    let edge = edge_angle_of(
        &flat_profiles(&mine, &rates),
        d,
        BOOTSTRAP,
        EDGE_SEED + index,
    );
    Friction {
        variant,
        mu,
        rates,
        silo,
        edge,
    }
}

/// The hopper's analysis at the anchor's μ: its systems with the flat silo's as its
/// α = 0 (SPEC §4: the hopper at α = 0 is the flat-bottomed silo).
fn hopper(rates: &[SystemRates], d: Real) -> Beverloo {
    let with_flat: Vec<SystemRates> = rates
        .iter()
        .filter(|s| s.system.container == Container::Hopper || s.system.angle_deg == 0.0)
        .map(|s| SystemRates {
            system: System {
                container: Container::Hopper,
                ..s.system
            },
            ..s.clone()
        })
        .collect();
    analyse_seeded(&with_flat, Container::Hopper, d, BOOTSTRAP_SEED)
}

/// The curve of one friction (its δk and edge), or of its draw `b`.
fn curve(f: &Friction, b: Option<usize>) -> Option<Curve> {
    let edge = f.edge.as_ref()?;
    let (dk, theta) = match b {
        None => (f.silo.dk.iter().map(|v| v.0).collect(), edge.value),
        Some(b) => (f.silo.dk_draws.get(b)?.clone(), *edge.draws.get(b)?),
    };
    (f.silo.angles.first() == Some(&0.0) && f.silo.angles.len() >= 2).then(|| Curve {
        angles: f.silo.angles.clone(),
        dk,
        theta,
    })
}

/// The collapse test of `m` over the frictions (the first the anchor).
fn collapse_test(frictions: &[Friction], m: Measure, seed: u64) -> Option<Collapse> {
    let anchor = curve(frictions.first()?, None)?;
    let others: Vec<Curve> = frictions[1..]
        .iter()
        .map(|f| curve(f, None))
        .collect::<Option<_>>()?;
    let draws: Vec<(Curve, Vec<Curve>)> = (0..BOOTSTRAP)
        .map_while(|b| {
            let a = curve(&frictions[0], Some(b))?;
            let o = frictions[1..]
                .iter()
                .map(|f| curve(f, Some(b)))
                .collect::<Option<_>>()?;
            Some((a, o))
        })
        .collect();
    collapse::test(&anchor, &others, &draws, m, seed)
}

/// The study of `records` with `frictions` ((variant, μ), the anchor first), grains
/// of diameter `d`, and the asymptote 2τ (d).
pub fn study(
    records: &[Record],
    frictions: &[(Option<String>, Real)],
    d: Real,
    asymptote: Real,
) -> Study {
    let frictions: Vec<Friction> = frictions
        .iter()
        .enumerate()
        .map(|(i, (v, mu))| friction(records, v.clone(), *mu, i as u64, d))
        .collect();
    let mut tests: Vec<AsymptoteTest> = frictions
        .iter()
        .filter_map(|f| {
            let i = f.silo.angles.len().checked_sub(1)?;
            let (v, se) = *f.silo.dk.get(i)?;
            let offset = Estimate {
                value: v - asymptote,
                se,
                df: f.silo.df as Real,
            };
            let raw = asymptote_evidence(offset);
            Some(AsymptoteTest {
                mu: f.mu,
                angle: f.silo.angles[i],
                offset,
                raw,
                adjusted: raw,
                power: equivalence_power(offset),
            })
        })
        .collect();
    let collapse: Vec<(Measure, Option<Collapse>)> = Measure::ALL
        .iter()
        .enumerate()
        .map(|(i, &m)| (m, collapse_test(&frictions, m, POWER_SEED + i as u64)))
        .collect();
    // One family: every row's "for" p-values, and its "against" p-values, each
    // Holm-adjusted over all of them (a row without a test counts as p = 1).
    let fors: Vec<Real> = tests
        .iter()
        .map(|t| t.raw.for_claim)
        .chain(collapse.iter().map(|_| 1.0))
        .collect();
    let against: Vec<Real> = tests
        .iter()
        .map(|t| t.raw.against)
        .chain(collapse.iter().map(|c| c.1.as_ref().map_or(1.0, |c| c.p)))
        .collect();
    let (fa, aa) = (holm(&fors), holm(&against));
    for (i, t) in tests.iter_mut().enumerate() {
        t.adjusted = Evidence {
            for_claim: fa[i],
            against: aa[i],
        };
    }
    let n = tests.len();
    let hopper = frictions
        .first()
        .map_or_else(Beverloo::default, |f| hopper(&f.rates, d));
    Study {
        seed_correlation: seed_correlation(records, &frictions),
        frictions,
        asymptote,
        hopper,
        asymptote_tests: tests,
        collapse: collapse
            .into_iter()
            .enumerate()
            .map(|(i, (m, c))| (m, c, aa[n + i]))
            .collect(),
    }
}
