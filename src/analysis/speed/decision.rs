//! The decision table of the speed–accuracy study: one row per knob (variant), each
//! tested on all of its data at once and Holm-adjusted over the knobs.
//!
//! A knob's question is whether it may replace the reference, which is one question per
//! knob, not one per system: so its tests pool every system it runs. Two estimates
//! carry them:
//! - the *level*: ΔW/W averaged over the knob's systems. A paired knob takes it per
//!   replica (the mean over its systems of W_knob/W_reference − 1, where every system of
//!   the replica paired) and then the paired t interval over the replicas; the systems
//!   of one replica share a packing, so they are averaged inside the replica and never
//!   counted as independent. An independent knob on one system is its point's Welch
//!   difference; on several, each replica's mean of W/W̄_reference over its systems,
//!   against the reference's, as two independent means (Welch).
//! - the *contrast*: Δ[W(α)/W(0)] against the reference's ratio, wherever the knob runs
//!   both angles from one packing ([`super::ratios`]).
//!
//! *Equivalent* is an intersection–union test: the level inside ±[`W_MARGIN`] and every
//! contrast inside ±[`RATIO_MARGIN`] (two one-sided tests each, the largest p-value
//! decides); *W differs*: the level or a contrast differs from 0 (Bonferroni inside the
//! row). Both p-values, and the jams' (per grain discharged, exact conditional test), are
//! Holm-adjusted over the family before a verdict is read at [`FAMILY_ALPHA`]: every
//! knob of the tier that makes a claim by design, a knob not yet testable counting with
//! p = 1, so that the family is the tier's plan, not the runs that have landed. Below
//! [`MIN_REPLICAS`] replicas a row gets no verdict.

use super::point::Point;
use super::ratios::RATIO_MARGIN;
use crate::analysis::stats::{
    holm, p_equivalent, p_two_sided, testable, welch_df, Estimate, FAMILY_ALPHA, W_MARGIN,
};
use crate::analysis::{RunSet, System};
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;

/// The fewest replicas (complete pairs, for a paired knob) a knob's level needs before
/// its row gets a verdict: 4 **(choice)**, the full tier's design. The t interval is
/// exact for normal scatter at any n ≥ 2, but below 4 its standard deviation is
/// uncertain by more than ±40% (1/√(2 df)) and the normality it rests on cannot be seen
/// in the data, so a verdict would claim more than the runs show.
pub const MIN_REPLICAS: usize = 4;

/// A knob's verdict, from the fixed set of the chart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KnobVerdict {
    /// n(t) and W bit for bit the reference's, replica by replica: no test needed.
    Identical,
    /// No W and no jam: every realisation failed (stopped on an error or timed out).
    Failed,
    /// Fewer than [`MIN_REPLICAS`] replicas, or no scatter to test with.
    NotTestable,
    /// Level and contrasts shown inside their margins (Holm-adjusted p < α), jams not
    /// shown to differ.
    Equivalent,
    /// The jams per grain shown to differ (with W equivalent, not shown to differ, or
    /// not testable: the jams' test needs no W).
    JamsDiffer,
    /// The level or a contrast shown to differ from 0, and not shown equivalent.
    WDiffers,
    /// Neither.
    Unresolved,
}

impl KnobVerdict {
    /// Its words in the report and tables.
    pub fn word(self) -> &'static str {
        match self {
            KnobVerdict::Identical => "identical",
            KnobVerdict::Failed => "failed",
            KnobVerdict::NotTestable => "not testable at this n",
            KnobVerdict::Equivalent => "equivalent",
            KnobVerdict::JamsDiffer => "jams differ",
            KnobVerdict::WDiffers => "W differs",
            KnobVerdict::Unresolved => "not resolved at this n",
        }
    }
}

/// The Holm-adjusted p-values of one knob's row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adjusted {
    /// Of "equivalent" (level and contrasts inside their margins).
    pub equivalent: Real,
    /// Of "differs from 0" (level or a contrast).
    pub differs: Real,
    /// Of "jams per grain differ".
    pub jams: Real,
}

/// One row of the decision table.
#[derive(Clone, Debug)]
pub struct Knob {
    /// Variant name.
    pub variant: String,
    /// Its value, in words.
    pub value: String,
    /// Whether it discharges from its reference replica's packing.
    pub paired: bool,
    /// The systems it runs.
    pub systems: usize,
    /// ΔW/W averaged over its systems, with its standard error and degrees of freedom.
    pub level: Estimate,
    /// Replicas (complete pairs, if paired) behind `level`.
    pub replicas: usize,
    /// Replicas run on every system where a pair lacks a rate (jammed or failed), so
    /// dropped from `level`.
    pub dropped: usize,
    /// Δ[W(α)/W(0)] against the reference's, per ratio it measures.
    pub contrasts: Vec<Estimate>,
    /// Its jams and grains discharged, over its systems.
    pub jams: (usize, u64),
    /// The reference's on the same systems.
    pub reference_jams: (usize, u64),
    /// Two-sided exact p-value of "jams per grain as frequent as the reference's".
    pub jam_p: Real,
    /// Raw p-values of "equivalent" and "differs" (NaN when not testable).
    pub raw: (Real, Real),
    /// Holm-adjusted p-values over the table's testable rows.
    pub adjusted: Option<Adjusted>,
    /// Mean over its systems of the cost per discharge relative to the reference.
    pub cost_ratio: Real,
    /// Mean over its systems of its grain-steps per discharge as a model of its own
    /// (its points' `cost`).
    pub cost: Real,
    /// The verdict.
    pub verdict: KnobVerdict,
    /// A knob that stops at the rate window's end, where its W is its twin's bit for
    /// bit in every run its twin has ([`twin_of`]): the twin's name. Its W tests are
    /// then the twin's (one hypothesis, tested once, not twice in the family).
    pub same_w_as: Option<String>,
    /// Whether it is one of Holm's family: every knob that makes a statistical claim by
    /// design (not identical, not failed, not a stop that shares its twin's W), tested
    /// or not yet testable (then with p = 1, so that the family is the tier's plan and
    /// not what has landed so far).
    pub family: bool,
}

impl Knob {
    /// Whether the knob may replace the reference on this evidence.
    pub fn usable(&self) -> bool {
        matches!(
            self.verdict,
            KnobVerdict::Identical | KnobVerdict::Equivalent
        )
    }

    /// Replicas that would give the level a 90% half-width of `h` at its measured
    /// scatter, once the row has [`MIN_REPLICAS`] (else `None`: a planning number from
    /// fewer would rest on a scatter known to ±70%).
    pub fn replicas_for(&self, h: Real) -> Option<usize> {
        (self.replicas >= MIN_REPLICAS && self.paired).then_some(())?;
        let sd = self.level.se * (self.replicas as Real).sqrt();
        crate::analysis::paired::pairs_for(sd, h)
    }
}

/// Jams per grain discharged of a point's runs: (jams, grains discharged in all, the
/// rate per grain and its exact 95% Poisson interval). A run is exposed for every grain
/// that left, up to its end (finished, jammed or stopped).
pub fn jam_rate(records: &[&Record]) -> (usize, u64, Real, (Real, Real)) {
    let jams = records
        .iter()
        .filter(|r| r.outcome == Outcome::Jammed)
        .count();
    let grains: u64 = records
        .iter()
        .filter_map(|r| Some((r.remaining.first()?.1 - r.remaining.last()?.1) as u64))
        .sum();
    let g = grains.max(1) as Real;
    let (lo, hi) = crate::analysis::stats::poisson_interval(jams as u64, 0.95);
    (jams, grains, jams as Real / g, (lo / g, hi / g))
}

impl Knob {
    /// The replicas that would make this paired knob *equivalent* if its means and
    /// scatter stayed as measured: the fewest n at which its level and every contrast
    /// pass their two one-sided tests at α/`family` (Bonferroni, what Holm asks of the
    /// first row: a planning bound, not a promise). `None` below [`MIN_REPLICAS`], for
    /// an independent knob, or beyond 1000.
    pub fn replicas_for_verdict(&self, family: usize) -> Option<usize> {
        (self.replicas >= MIN_REPLICAS && self.paired && family > 0).then_some(())?;
        let at = |e: &Estimate, n: usize| Estimate {
            value: e.value,
            se: e.se * ((e.df + 1.0) / n as Real).sqrt(),
            df: n as Real - 1.0,
        };
        let alpha = FAMILY_ALPHA / family as Real;
        (MIN_REPLICAS..=1000).find(|&n| {
            p_equivalent(at(&self.level, n), W_MARGIN) < alpha
                && self
                    .contrasts
                    .iter()
                    .all(|c| p_equivalent(at(c, n), RATIO_MARGIN) < alpha)
        })
    }
}

/// The mean of the finite values of `v` (NaN without one).
fn mean(v: &[Real]) -> Real {
    let f: Vec<Real> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        Real::NAN
    } else {
        f.iter().sum::<Real>() / f.len() as Real
    }
}

/// Two-sided exact test that two Poisson counts have one rate per unit exposure: `a`
/// events in exposure `ga` against `b` in `gb`. Given a + b events, a is binomial with
/// p = ga/(ga + gb); the p-value sums the probabilities of every count at most as likely
/// as `a` ([`crate::analysis::jams::binomial_two_sided`]; 1 with no events or no
/// exposure on a side).
///
/// ```
/// use silo::analysis::speed::poisson_rates_p;
/// assert_eq!(poisson_rates_p(0, 1000, 0, 1000), 1.0);
/// // 6 against 0 at equal exposure: 2 × 0.5⁶.
/// assert!((poisson_rates_p(6, 1000, 0, 1000) - 2.0 * 0.5f64.powi(6)).abs() < 1e-12);
/// ```
pub fn poisson_rates_p(a: usize, ga: u64, b: usize, gb: u64) -> Real {
    if a + b == 0 || ga == 0 || gb == 0 {
        return 1.0;
    }
    let share = ga as Real / (ga + gb) as Real;
    crate::analysis::jams::binomial_two_sided(a as u64, (a + b) as u64, share)
}

/// The level of a paired knob: per replica, the mean over `systems` of W_knob/W_ref − 1
/// where every system paired; then the mean over replicas with its paired t interval.
/// Returns (estimate, complete replicas, dropped replicas).
fn paired_level(set: &RunSet, name: &str, systems: &[System]) -> (Estimate, usize, usize) {
    let rate = |variant: Option<&str>, s: System, rep: u32| -> Option<Option<Real>> {
        let r = set
            .records
            .iter()
            .find(|r| r.variant.as_deref() == variant && System::of(r) == s && r.replica == rep)?;
        Some(r.rate.map(|f| f.rate))
    };
    let mut replicas: Vec<u32> = set
        .records
        .iter()
        .filter(|r| r.variant.as_deref() == Some(name))
        .map(|r| r.replica)
        .collect();
    replicas.sort_unstable();
    replicas.dedup();
    let (mut d, mut dropped) = (vec![], 0);
    for rep in replicas {
        // Run on every system, on both sides: else not yet run, not dropped.
        let sides: Option<Vec<(Option<Real>, Option<Real>)>> = systems
            .iter()
            .map(|&s| Some((rate(None, s, rep)?, rate(Some(name), s, rep)?)))
            .collect();
        let Some(sides) = sides else { continue };
        let each: Option<Vec<Real>> = sides.iter().map(|&(a, b)| Some(b? / a? - 1.0)).collect();
        match each {
            Some(v) => d.push(v.iter().sum::<Real>() / v.len() as Real),
            None => dropped += 1,
        }
    }
    let n = d.len();
    (crate::analysis::paired::mean_estimate(&d), n, dropped)
}

/// The level of an independent knob on several systems: each replica's mean over the
/// systems of W/W̄_ref(system), the knob's against the reference's, as a ratio of two
/// independent means (delta method, Welch df). Returns (estimate, replicas).
fn independent_level(set: &RunSet, name: &str, systems: &[(System, Real)]) -> (Estimate, usize) {
    let per_replica = |variant: Option<&str>| -> Vec<Real> {
        let mut reps: Vec<u32> = set
            .records
            .iter()
            .filter(|r| r.variant.as_deref() == variant)
            .map(|r| r.replica)
            .collect();
        reps.sort_unstable();
        reps.dedup();
        reps.into_iter()
            .filter_map(|rep| {
                let v: Option<Vec<Real>> = systems
                    .iter()
                    .map(|&(s, mean)| {
                        let r = set.records.iter().find(|r| {
                            r.variant.as_deref() == variant
                                && System::of(r) == s
                                && r.replica == rep
                        })?;
                        Some(r.rate?.rate / mean)
                    })
                    .collect();
                v.map(|v| v.iter().sum::<Real>() / v.len() as Real)
            })
            .collect()
    };
    let (x, y) = (per_replica(Some(name)), per_replica(None));
    let (ex, ey) = (
        crate::analysis::paired::mean_estimate(&x),
        crate::analysis::paired::mean_estimate(&y),
    );
    let parts = [
        ((ex.se / ey.value).powi(2), ex.df),
        ((ex.value * ey.se / (ey.value * ey.value)).powi(2), ey.df),
    ];
    let e = Estimate {
        value: ex.value / ey.value - 1.0,
        se: (parts[0].0 + parts[1].0).sqrt(),
        df: welch_df(&parts),
    };
    (e, x.len())
}

/// The decision table of a study's points: one row per variant, Holm-adjusted over the
/// rows that can be tested.
pub(super) fn knobs(
    set: &RunSet,
    points: &[Point],
    ratios: &[super::RatioPoint],
    variants: &[crate::manifest::Variant],
    planned: &[String],
) -> Vec<Knob> {
    let mut rows: Vec<Knob> = variants
        .iter()
        .filter_map(|v| {
            let mine: Vec<&Point> = points.iter().filter(|p| p.variant == v.name).collect();
            if !mine.is_empty() {
                Some(row(set, v, &mine, points, ratios))
            } else {
                // Planned, nothing landed yet: a member of the family, not testable.
                planned.contains(&v.name).then(|| not_run(v))
            }
        })
        .collect();
    // A stop has its twin's W by design (its tests prove it): no hypothesis of its own,
    // unless a W of its differs from its twin's. Until every run is in, not testable and
    // a member (p = 1): it may yet differ, and the family is the plan's, whatever order
    // the runs land in.
    let mut same = vec![];
    for i in 0..rows.len() {
        let Some(v) = variants.iter().find(|v| v.name == rows[i].variant) else {
            continue;
        };
        let Some(twin) = twin_of(v, variants) else {
            continue;
        };
        let j = rows.iter().position(|k| k.variant == twin.name);
        match (identity(set, &v.name, &twin.name), j) {
            (Identity::Refuted, _) => {}
            (Identity::Same, Some(j)) => {
                rows[i].raw = (Real::NAN, Real::NAN);
                rows[i].same_w_as = Some(rows[j].variant.clone());
                rows[i].family = false;
                same.push((i, j));
            }
            (Identity::Incomplete, _) => rows[i].raw = (Real::NAN, Real::NAN),
            (Identity::Same, None) => {
                rows[i].raw = (Real::NAN, Real::NAN);
                rows[i].family = false;
            }
        }
    }
    adjust(&mut rows);
    for &(i, j) in &same {
        let twin = rows[j].clone();
        let k = &mut rows[i];
        (k.level, k.replicas, k.dropped) = (twin.level, twin.replicas, twin.dropped);
        k.contrasts = twin.contrasts;
        k.raw = twin.raw;
        // Its jams are its own (it sees fewer grains), tested alone and unadjusted:
        // stricter than an adjusted p-value would be.
        let jams = k.jam_p;
        k.adjusted = twin.adjusted.map(|a| Adjusted { jams, ..a });
        k.verdict = match twin.verdict {
            KnobVerdict::Equivalent if jams < FAMILY_ALPHA => KnobVerdict::JamsDiffer,
            v => v,
        };
    }
    rows
}

/// The variant that `v`, a knob stopping at the rate window's end, differs from only by
/// the stop: the same overrides, pairing, factors and systems.
pub(super) fn twin_of<'a>(
    v: &crate::manifest::Variant,
    all: &'a [crate::manifest::Variant],
) -> Option<&'a crate::manifest::Variant> {
    if v.stop_at_window != Some(true) {
        return None;
    }
    all.iter()
        .find(|w| w.stop_at_window != Some(true) && w.paired == v.paired && same_values(v, w))
}

/// Whether variants `a` and `b` turn the same values on the same systems (overrides and
/// factors), whatever their pairing and stop.
pub(super) fn same_values(a: &crate::manifest::Variant, b: &crate::manifest::Variant) -> bool {
    a.set == b.set
        && a.young_factor == b.young_factor
        && a.width_factor == b.width_factor
        && a.grains_factor == b.grains_factor
        && a.friction == b.friction
        && a.systems == b.systems
}

/// What a stop's W is against its twin's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Identity {
    /// The same bit for bit in every run its twin has.
    Same,
    /// Different in a run both have.
    Refuted,
    /// The same where both have a run, but some are missing.
    Incomplete,
}

/// `stop`'s W against `twin`'s, run by run (system and replica).
fn identity(set: &RunSet, stop: &str, twin: &str) -> Identity {
    let of = |name: &str| -> Vec<&Record> {
        set.records
            .iter()
            .filter(|r| r.variant.as_deref() == Some(name))
            .collect()
    };
    let (mine, theirs) = (of(stop), of(twin));
    let partner = |t: &Record| {
        mine.iter()
            .find(|m| System::of(m) == System::of(t) && m.replica == t.replica)
    };
    if theirs
        .iter()
        .any(|t| partner(t).is_some_and(|m| m.rate != t.rate))
    {
        Identity::Refuted
    } else if !theirs.is_empty()
        && theirs
            .iter()
            .all(|t| partner(t).is_some_and(|m| m.rate.is_some()))
    {
        Identity::Same
    } else {
        Identity::Incomplete
    }
}

/// Holm-adjusts the p-values of the family's rows (a member not yet testable counts
/// with p = 1) and reads the verdicts of those tested (both raw p-values finite) at
/// [`FAMILY_ALPHA`]; the others keep theirs. The jams' test needs no W: it is every
/// member's own p-value (1 with no exposure on a side, [`poisson_rates_p`]), and a
/// member with no W test but jams on both sides ([`jams_testable`]) gets its adjusted
/// jams p-value (the others NaN) and *jams differ* where it rejects.
pub(super) fn adjust(rows: &mut [Knob]) {
    let family: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].family).collect();
    let tested = |i: usize| rows[i].raw.0.is_finite() && rows[i].raw.1.is_finite();
    // A member not yet testable enters with p = 1: it counts, and rejects nothing.
    let pick = |f: &dyn Fn(&Knob) -> Real| -> Vec<Real> {
        family
            .iter()
            .map(|&i| if tested(i) { f(&rows[i]) } else { 1.0 })
            .collect()
    };
    let (eq, diff) = (holm(&pick(&|k| k.raw.0)), holm(&pick(&|k| k.raw.1)));
    let jam = holm(&family.iter().map(|&i| rows[i].jam_p).collect::<Vec<_>>());
    let tested: Vec<bool> = family.iter().map(|&i| tested(i)).collect();
    for (j, &i) in family.iter().enumerate() {
        let k = &mut rows[i];
        if !tested[j] {
            if jams_testable(k) {
                k.adjusted = Some(Adjusted {
                    equivalent: Real::NAN,
                    differs: Real::NAN,
                    jams: jam[j],
                });
                if jam[j] < FAMILY_ALPHA {
                    k.verdict = KnobVerdict::JamsDiffer;
                }
            }
            continue;
        }
        let a = Adjusted {
            equivalent: eq[j],
            differs: diff[j],
            jams: jam[j],
        };
        k.adjusted = Some(a);
        k.verdict = match (a.equivalent < FAMILY_ALPHA, a.jams < FAMILY_ALPHA) {
            (true, false) => KnobVerdict::Equivalent,
            (true, true) => KnobVerdict::JamsDiffer,
            _ if a.differs < FAMILY_ALPHA => KnobVerdict::WDiffers,
            (false, true) => KnobVerdict::JamsDiffer,
            (false, false) => KnobVerdict::Unresolved,
        };
    }
}

/// Whether a knob's jams per grain can be tested against the reference's without a W:
/// both sides discharged grains and at least one jammed (else the exact test has
/// nothing to weigh).
fn jams_testable(k: &Knob) -> bool {
    k.jams.1 > 0 && k.reference_jams.1 > 0 && k.jams.0 + k.reference_jams.0 > 0
}

/// Whether an estimate can carry a verdict: an error to test with, from at least
/// [`MIN_REPLICAS`] replicas (df + 1; Welch df may be fractional).
pub(super) fn enough(e: &Estimate) -> bool {
    testable(e) && e.df + 1.0 >= MIN_REPLICAS as Real - 1e-9
}

/// The row of a planned knob with no record yet: not testable, in the family.
pub(super) fn not_run(v: &crate::manifest::Variant) -> Knob {
    let none = Estimate {
        value: Real::NAN,
        se: Real::NAN,
        df: Real::NAN,
    };
    Knob {
        variant: v.name.clone(),
        value: v.value.clone(),
        paired: v.paired == Some(true),
        systems: 0,
        level: none,
        replicas: 0,
        dropped: 0,
        contrasts: vec![],
        jams: (0, 0),
        reference_jams: (0, 0),
        jam_p: 1.0,
        raw: (Real::NAN, Real::NAN),
        adjusted: None,
        cost_ratio: Real::NAN,
        cost: Real::NAN,
        verdict: KnobVerdict::NotTestable,
        same_w_as: None,
        family: true,
    }
}

/// One knob's row before the adjustment: its level, contrasts, jams, raw p-values and
/// the verdicts that need no test.
fn row(
    set: &RunSet,
    v: &crate::manifest::Variant,
    mine: &[&Point],
    points: &[Point],
    ratios: &[super::RatioPoint],
) -> Knob {
    let systems: Vec<System> = mine.iter().map(|p| p.rates.system).collect();
    let paired = v.paired == Some(true);
    let (level, replicas, dropped) = if paired {
        paired_level(set, &v.name, &systems)
    } else if let [p] = mine {
        (p.estimate, p.rates.rates.len(), 0)
    } else {
        let means: Vec<(System, Real)> = systems
            .iter()
            .filter_map(|&s| {
                let r = points
                    .iter()
                    .find(|p| p.variant == "reference" && p.rates.system == s)?;
                Some((s, r.rates.mean))
            })
            .collect();
        let (e, n) = independent_level(set, &v.name, &means);
        (e, n, 0)
    };
    let contrasts: Vec<Estimate> = ratios
        .iter()
        .filter(|r| r.variant == v.name)
        .filter_map(|r| r.delta)
        .collect();
    let records = |name: Option<&str>| -> Vec<&Record> {
        set.records
            .iter()
            .filter(|r| r.variant.as_deref() == name && systems.contains(&System::of(r)))
            .collect()
    };
    let (j, g, _, _) = jam_rate(&records(Some(&v.name)));
    let (rj, rg, _, _) = jam_rate(&records(None));
    let costs: Vec<Real> = mine
        .iter()
        .map(|p| p.cost_ratio)
        .filter(|c| c.is_finite())
        .collect();
    let can_test = replicas >= MIN_REPLICAS && enough(&level) && contrasts.iter().all(enough);
    let raw = if can_test {
        let equivalent = contrasts
            .iter()
            .map(|c| p_equivalent(*c, RATIO_MARGIN))
            .fold(p_equivalent(level, W_MARGIN), Real::max);
        let differs = contrasts
            .iter()
            .map(|c| p_two_sided(*c))
            .fold(p_two_sided(level), Real::min);
        (
            equivalent,
            (differs * (1 + contrasts.len()) as Real).min(1.0),
        )
    } else {
        (Real::NAN, Real::NAN)
    };
    let verdict = if mine.iter().all(|p| p.identical) {
        KnobVerdict::Identical
    } else if mine
        .iter()
        .all(|p| p.rates.rates.is_empty() && p.rates.jammed == 0)
    {
        // No W and no jam: every realisation stopped on an error (or timed out). A knob
        // whose runs all jammed has no W either, but nothing failed: not testable.
        KnobVerdict::Failed
    } else {
        KnobVerdict::NotTestable
    };
    Knob {
        variant: v.name.clone(),
        value: v.value.clone(),
        paired,
        systems: systems.len(),
        level,
        replicas,
        dropped,
        contrasts,
        jams: (j, g),
        reference_jams: (rj, rg),
        jam_p: poisson_rates_p(j, g, rj, rg),
        raw: if verdict == KnobVerdict::NotTestable {
            raw
        } else {
            (Real::NAN, Real::NAN)
        },
        adjusted: None,
        cost_ratio: mean(&costs),
        cost: mean(&mine.iter().map(|p| p.cost).collect::<Vec<_>>()),
        family: verdict == KnobVerdict::NotTestable,
        verdict,
        same_w_as: None,
    }
}
