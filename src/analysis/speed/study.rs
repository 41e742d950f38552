//! The study of one speed–accuracy run folder: every variant on every system against the
//! reference, its cost, its Pareto front, and what shared packings buy.

use super::decision::Knob;
use super::point::Point;
use super::ratios::{ratios, RatioPoint};
use crate::analysis::stats::{Equivalence, Estimate};
use crate::analysis::{
    mean_se, settle_steps, system_rates_of, wall_time, RunSet, System, SystemRates,
};
use crate::engine::geometry::Container;
use crate::manifest::{Manifest, Variant};
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;

/// The experiment whose run folders this module reads.
pub const EXPERIMENT: &str = "speed_accuracy";

pub use crate::analysis::stats::W_MARGIN;

/// Two-sided Fisher exact test of a 2×2 table: `a` of `n` against `c` of `m`. The
/// p-value sums the probabilities of every table with the same margins that is at
/// most as likely as the one seen.
pub fn fisher_exact(a: usize, n: usize, c: usize, m: usize) -> Real {
    let k = a + c;
    let total = n + m;
    let ln_choose = |n: usize, r: usize| -> Real {
        (0..r)
            .map(|i| ((n - i) as Real).ln() - ((i + 1) as Real).ln())
            .sum()
    };
    let prob = |x: usize| -> Real {
        (ln_choose(k, x) + ln_choose(total - k, n - x) - ln_choose(total, n)).exp()
    };
    let seen = prob(a);
    let lo = k.saturating_sub(m);
    let hi = k.min(n);
    (lo..=hi)
        .map(prob)
        .filter(|&q| q <= seen * (1.0 + 1e-9))
        .sum::<Real>()
        .min(1.0)
}

/// What common random numbers do to the ratio W(α)/W(0) of the silo.
#[derive(Clone, Debug)]
pub struct SharedPackings {
    /// The angle α of the ratio.
    pub angle_deg: Real,
    /// Ratio of means and its standard error, independent packings (the reference).
    pub independent: (Real, Real),
    /// Mean of the per-replica ratios and its standard error, shared packings.
    pub shared: (Real, Real),
    /// Pairs used: replicas where both angles give a rate.
    pub pairs: usize,
    /// Replicas (with or without a rate) whose two settled packings were identical
    /// (same settling time, energy and fastest speed, bit for bit).
    pub identical_packings: usize,
    /// Share of a reference discharge's grain-steps spent in pour and settling.
    pub settle_share: Real,
}

/// The whole study of one run folder.
#[derive(Clone, Debug)]
pub struct Study {
    /// Every point, reference first, then variants in manifest order, per system.
    pub points: Vec<Point>,
    /// Common random numbers, if the run has the `shared_packings` variant on both
    /// silo systems.
    pub shared: Option<SharedPackings>,
    /// W(α)/W(0) of the silo, per variant that runs both angles of one outlet from
    /// one packing per replica, against the reference's.
    pub ratios: Vec<RatioPoint>,
    /// The manifest's variants.
    pub variants: Vec<Variant>,
    /// The decision table: one row per variant, its tests pooled over its systems and
    /// Holm-adjusted over the rows.
    pub knobs: Vec<Knob>,
}

impl Study {
    /// The decision table's row of `variant`.
    pub fn knob(&self, variant: &str) -> Option<&Knob> {
        self.knobs.iter().find(|k| k.variant == variant)
    }
}

/// The model the chart justifies: the cheapest knob of the decision table whose verdict
/// is *identical* or *equivalent* ([`super::decision`]: W's level over its systems and
/// every W(α)/W(0) it measures shown inside their margins, Holm-adjusted over the
/// knobs, and its jams per grain not shown to differ); `None` when no knob is.
pub fn chosen(study: &Study) -> Option<&Knob> {
    study
        .knobs
        .iter()
        .filter(|k| k.usable() && k.cost_ratio.is_finite())
        .min_by(|a, b| a.cost_ratio.total_cmp(&b.cost_ratio))
}

/// The grain-steps of a discharge by `r`'s model run on its own: a paired run (which
/// discharged from its reference `partner`'s packing, settled at the reference's time
/// step, and may have settled it again at its own material) is charged its own
/// settling at its own time step instead: the packing's settling time over its Δt.
fn model_steps(r: &Record, partner: Option<&Record>) -> Real {
    let again = |r: &Record| {
        r.resettling
            .as_ref()
            .map_or(0.0, |s| (s.time / r.dt).round() * r.grains as Real)
    };
    match (&r.packing_sha256, partner) {
        (Some(_), Some(q)) => r.grain_steps as Real - settle_steps(q) - again(r) + settle_steps(r),
        _ => r.grain_steps as Real,
    }
}

fn median(mut v: Vec<Real>) -> Real {
    if v.is_empty() {
        return Real::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The study of a `speed_accuracy` run folder; `manifest` is its `manifest.ron`. Its
/// decision table's family is the variants with records; [`study_of_plan`] names the
/// tier's plan instead.
pub fn study(set: &RunSet, manifest: &Manifest) -> Study {
    study_of_plan(set, manifest, &[])
}

/// The study of a run folder whose tier plans the variants `planned`: each is a member
/// of the decision table's family ([`super::Knob::family`]) whether or not its records
/// have landed.
pub fn study_of_plan(set: &RunSet, manifest: &Manifest, planned: &[String]) -> Study {
    let reference = system_rates_of(&set.records, None);
    let mut points = vec![];
    let of = |v: Option<&str>, s: System| -> Vec<&Record> {
        set.records
            .iter()
            .filter(|r| r.variant.as_deref() == v && System::of(r) == s)
            .collect()
    };
    let reference_variant = Variant {
        name: "reference".into(),
        knob: "reference".into(),
        value: "the manifest's values".into(),
        ..Variant::default()
    };
    for base in &reference {
        let ref_records = of(None, base.system);
        for v in std::iter::once(&reference_variant).chain(&manifest.variants) {
            let name = (v.name != "reference").then_some(v.name.as_str());
            let mine = of(name, base.system);
            if mine.is_empty() {
                continue;
            }
            let Some(rates) = system_rates_of(&set.records, name)
                .into_iter()
                .find(|r| r.system == base.system)
            else {
                continue;
            };
            points.push(point(set, &reference, base, &ref_records, v, &mine, rates));
        }
    }
    mark_pareto(&mut points);
    let ratios = ratios(set, manifest, &points);
    Study {
        shared: shared_packings(set, manifest, &points),
        knobs: super::decision::knobs(set, &points, &ratios, &manifest.variants, planned),
        ratios,
        variants: manifest.variants.clone(),
        points,
    }
}

/// One point: `v`'s runs `mine` on `base`'s system against the reference's
/// `ref_records` there, with its deviation, jams, costs and wall time.
fn point(
    set: &RunSet,
    reference: &[SystemRates],
    base: &SystemRates,
    ref_records: &[&Record],
    v: &Variant,
    mine: &[&Record],
    rates: SystemRates,
) -> Point {
    let name = (v.name != "reference").then_some(v.name.as_str());
    let rate_of = |r: &Record| r.rate.map(|f| f.rate);
    let paired = (v.paired == Some(true)).then(|| {
        let sides: Vec<(Option<Real>, Option<Real>)> = mine
            .iter()
            .map(|r| {
                let q = ref_records.iter().find(|q| q.replica == r.replica);
                (q.and_then(|q| rate_of(q)), rate_of(r))
            })
            .collect();
        crate::analysis::paired::compare(&sides, |a, b| b / a - 1.0)
    });
    let identical = name.is_some() && identical_runs(mine, ref_records);
    let estimate = deviation_of(name.is_none(), identical, paired.as_ref(), &rates, base);
    let (equivalence, deviation_h90) = equivalence_of(name.is_none(), identical, &estimate);
    let jam_p = fisher_exact(
        rates.jammed,
        rates.realisations,
        base.jammed,
        base.realisations,
    );
    // One packing serves every silo system of a replica under shared packings:
    // the pour and settling are paid once per replica, not once per system.
    let shared = if v.shared_packings == Some(true) {
        let systems = reference
            .iter()
            .filter(|s| s.system.container == base.system.container)
            .count()
            .max(1) as Real;
        1.0 - 1.0 / systems
    } else {
        0.0
    };
    let amortised = |r: &Record| {
        let partner = ref_records.iter().find(|q| q.replica == r.replica);
        model_steps(r, partner.copied()) - shared * settle_steps(r)
    };
    // Costs of full discharges: those that finished, when any did.
    let finished: Vec<&&Record> = mine
        .iter()
        .filter(|r| r.outcome == Outcome::Finished)
        .collect();
    let full: Vec<&&Record> = if finished.is_empty() {
        mine.iter().collect()
    } else {
        finished
    };
    let run_cost = median(full.iter().map(|r| r.grain_steps as Real).collect());
    // The reference's own cost is its grain-steps (it settles its packing).
    let cost = median(full.iter().map(|r| amortised(r)).collect());
    let settle_cost = median(full.iter().map(|r| settle_steps(r)).collect());
    let walls: Vec<Real> = mine.iter().filter_map(|r| wall_time(&set.dir, r)).collect();
    let cost_ratio = if name.is_none() {
        1.0
    } else {
        median(
            mine.iter()
                .filter_map(|r| {
                    // A full discharge against a full discharge: a jam ends
                    // a realisation early and would pass for a saving.
                    let q = ref_records.iter().find(|q| q.replica == r.replica)?;
                    let full = |x: &Record| x.outcome == Outcome::Finished;
                    (full(q) && full(r)).then(|| amortised(r) / q.grain_steps as Real)
                })
                .collect(),
        )
    };
    Point {
        variant: v.name.clone(),
        knob: v.knob.clone(),
        value: v.value.clone(),
        rates,
        deviation: (estimate.value, estimate.se),
        estimate,
        equivalence,
        deviation_h90,
        cost,
        settle_cost,
        run_cost,
        cost_ratio,
        jam_p,
        wall: (walls.len() == mine.len()).then(|| median(walls)),
        identical,
        pareto: false,
        paired,
    }
}

/// Whether every run of `mine` measured what the reference's run of its replica did,
/// bit for bit: the same outcome, rate and remaining count n(t) at every record time.
fn identical_runs(mine: &[&Record], ref_records: &[&Record]) -> bool {
    mine.iter().all(|r| {
        ref_records.iter().any(|q| {
            // A jammed pair is identical too when its whole N(t) is.
            q.replica == r.replica
                && !q.remaining.is_empty()
                && q.outcome == r.outcome
                && q.rate == r.rate
                && q.remaining == r.remaining
        })
    })
}

/// A point's own equivalence test and 90% half-width: none for the reference, exact
/// for an identical point, else its estimate's against ±[`W_MARGIN`].
fn equivalence_of(reference: bool, identical: bool, e: &Estimate) -> (Equivalence, Real) {
    if reference {
        (Equivalence::NotTestable, Real::NAN)
    } else if identical {
        (Equivalence::Equivalent, 0.0)
    } else {
        (e.equivalence(W_MARGIN), e.half_width(0.90))
    }
}

/// The deviation of a point's W from the reference's, ΔW/W with its standard error
/// and degrees of freedom: the reference's own relative error (no df) for the reference,
/// zero when identical, paired where the variant is, else of two independent means
/// (Welch df).
fn deviation_of(
    reference: bool,
    identical: bool,
    paired: Option<&crate::analysis::paired::Paired>,
    rates: &SystemRates,
    base: &SystemRates,
) -> Estimate {
    let (w, se) = (rates.mean, rates.se);
    let (w0, se0) = (base.mean, base.se);
    if reference {
        Estimate {
            value: 0.0,
            se: se0 / w0,
            df: Real::NAN,
        }
    } else if identical {
        // The same n(t) replica by replica: no deviation at all.
        Estimate {
            value: 0.0,
            se: 0.0,
            df: Real::NAN,
        }
    } else if let Some(p) = paired {
        p.estimate
    } else {
        let parts = [
            ((se / w0).powi(2), rates.df as Real),
            ((w * se0 / (w0 * w0)).powi(2), base.df as Real),
        ];
        Estimate {
            value: w / w0 - 1.0,
            se: (parts[0].0 + parts[1].0).sqrt(),
            df: crate::analysis::stats::welch_df(&parts),
        }
    }
}

/// Marks the Pareto front per system, in (cost relative to the reference, |ΔW|/W): no
/// other point is at most as costly and at most as far off, and better in one of the two.
fn mark_pareto(points: &mut [Point]) {
    let snapshot = points.to_vec();
    let on_chart = |p: &Point| p.deviation.0.is_finite() && p.cost_ratio.is_finite();
    for p in points.iter_mut() {
        let e = p.deviation.0.abs();
        p.pareto = on_chart(p)
            && !snapshot.iter().any(|q| {
                let f = q.deviation.0.abs();
                on_chart(q)
                    && q.rates.system == p.rates.system
                    && q.variant != p.variant
                    && q.cost_ratio <= p.cost_ratio
                    && f <= e
                    && (q.cost_ratio < p.cost_ratio || f < e)
            });
    }
}

fn shared_packings(set: &RunSet, manifest: &Manifest, points: &[Point]) -> Option<SharedPackings> {
    let v = manifest
        .variants
        .iter()
        .find(|v| v.shared_packings == Some(true))?;
    let silo: Vec<&SystemRates> = points
        .iter()
        .filter(|p| p.variant == "reference" && p.rates.system.container == Container::Silo)
        .map(|p| &p.rates)
        .collect();
    let zero = silo.iter().find(|s| s.system.angle_deg == 0.0)?;
    let other = silo.iter().find(|s| s.system.angle_deg > 0.0)?;
    let (m0, s0, m1, s1) = (zero.mean, zero.se, other.mean, other.se);
    let ratio = m1 / m0;
    let independent = (
        ratio,
        ratio * ((s0 / m0).powi(2) + (s1 / m1).powi(2)).sqrt(),
    );
    let pick = |s: System| -> Vec<&Record> {
        set.records
            .iter()
            .filter(|r| r.variant.as_deref() == Some(v.name.as_str()) && System::of(r) == s)
            .collect()
    };
    let (a, b) = (pick(zero.system), pick(other.system));
    if a.is_empty() || b.is_empty() {
        // Not run in this tier.
        return None;
    }
    let mut ratios = vec![];
    let mut identical = 0;
    for r0 in &a {
        let Some(r1) = b.iter().find(|r| r.replica == r0.replica) else {
            continue;
        };
        if r0.settling.is_some() && r0.settling == r1.settling {
            identical += 1;
        }
        if let (Some(w0), Some(w1)) = (r0.rate, r1.rate) {
            ratios.push(w1.rate / w0.rate);
        }
    }
    let reference = points
        .iter()
        .find(|p| p.variant == "reference" && p.rates.system == zero.system)?;
    Some(SharedPackings {
        angle_deg: other.system.angle_deg,
        independent,
        shared: mean_se(&ratios),
        pairs: ratios.len(),
        identical_packings: identical,
        settle_share: reference.settle_cost / reference.cost,
    })
}
