//! The speed–accuracy study: every variant's rate W against the reference's, with the
//! cost of a discharge, the Pareto front and what common random numbers buy.
//!
//! The cost is counted, not timed: grain-steps per discharge (pour, settling and
//! discharge), a pure function of the records, so the table and chart are the same
//! bytes on every run. Wall time is proportional to it at a fixed skin (the benchmark's
//! rate converts one into the other); measured wall times go to a separate table that
//! is not hashed (`speed_accuracy_wall.csv`), because they differ from run to run.

use super::{mean_se, settle_steps, system_rates_of, wall_time, RunSet, System, SystemRates};
use crate::engine::geometry::Container;
use crate::manifest::{Manifest, Variant};
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;

/// The experiment whose run folders this module reads.
pub const EXPERIMENT: &str = "speed_accuracy";

pub use super::stats::W_MARGIN;
use super::stats::{Equivalence, Estimate};

/// One variant (or the reference) on one system.
#[derive(Clone, Debug)]
pub struct Point {
    /// Variant name; `reference` for the manifest's own values.
    pub variant: String,
    /// The knob it turns (`reference` for the reference).
    pub knob: String,
    /// The knob's value, in words.
    pub value: String,
    /// Rates and outcomes.
    pub rates: SystemRates,
    /// (W − W_ref)/W_ref and its standard error (both means independent).
    pub deviation: (Real, Real),
    /// The deviation as an estimate with its Welch degrees of freedom, and its
    /// equivalence verdict against ±[`W_MARGIN`] (two one-sided tests at 5%).
    pub equivalence: Equivalence,
    /// Half-width of the deviation's 90% interval (NaN without one).
    pub deviation_h90: Real,
    /// Median grain-steps per discharge, pour to end, over the finished realisations
    /// (all, when none finished).
    pub cost: Real,
    /// Median grain-steps of the pour and settling alone.
    pub settle_cost: Real,
    /// Median grain-steps per realisation as run (before sharing packings).
    pub run_cost: Real,
    /// Median over replicas of this point's grain-steps over the reference's for the
    /// same replica (same seed), over the replicas that finished in both (a jammed
    /// discharge ends early): the cost relative to the reference; NaN when none did.
    pub cost_ratio: Real,
    /// Two-sided Fisher exact p-value of "jams as often as the reference".
    pub jam_p: Real,
    /// Median wall time per realisation (s), when timings are present.
    pub wall: Option<Real>,
    /// Whether what is measured equals the reference's bit for bit, replica by replica:
    /// the same remaining count n(t) at every record time and the same W.
    pub identical: bool,
    /// On the Pareto front of (cost, |ΔW|/W) among the points of its system.
    pub pareto: bool,
    /// A paired variant's comparison with the reference, replica by replica (both
    /// discharged from one packing): ΔW/W = W_variant/W_reference − 1 per pair, its
    /// paired t interval and the partners' correlation. `deviation` and `equivalence`
    /// are then this comparison's.
    pub paired: Option<super::paired::Paired>,
}

impl Point {
    /// Whether W is shown equivalent to the reference's within ±[`W_MARGIN`].
    pub fn within_margin(&self) -> bool {
        self.equivalence == Equivalence::Equivalent
    }

    /// Whether the variant may replace the reference on this evidence: identical, or
    /// W equivalent within the margin and jams not significantly more (or less)
    /// frequent (Fisher p ≥ 0.05, a weak check at these counts).
    pub fn usable(&self) -> bool {
        self.identical || (self.within_margin() && self.jam_p >= 0.05)
    }
}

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
}

/// The equivalence margin on the ratio W(α)/W(0) against the reference's: ±0.05
/// **(choice)**, what ±[`W_MARGIN`] on each of the two rates gives a ratio near 1.2
/// (1.2 × √2 × 3% ≈ 0.05).
pub const RATIO_MARGIN: Real = 0.05;

/// The silo's W(α)/W(0) under one variant, from runs that share a packing per replica.
#[derive(Clone, Debug)]
pub struct RatioPoint {
    /// Variant name (`reference` for the reference).
    pub variant: String,
    /// Outlet D (d) and angle α (degrees) of the numerator.
    pub outlet_d: Real,
    /// The angle of the numerator.
    pub angle_deg: Real,
    /// The mean over replicas of the per-replica ratio (both angles from one packing),
    /// with its standard error over replicas.
    pub ratio: super::stats::Estimate,
    /// Replicas with both rates.
    pub replicas: usize,
    /// The difference from the reference's ratio: paired over replicas for a paired
    /// variant (each replica's ratio against the reference replica's), else the
    /// difference of the two means (Welch); `None` for the reference.
    pub delta: Option<super::stats::Estimate>,
    /// Whether `delta` is paired.
    pub paired: bool,
}

impl RatioPoint {
    /// The equivalence verdict on `delta` against ±[`RATIO_MARGIN`].
    pub fn equivalence(&self) -> Equivalence {
        self.delta
            .map_or(Equivalence::NotTestable, |d| d.equivalence(RATIO_MARGIN))
    }
}

/// Per replica, W(α)/W(0) of `variant` on the silo at outlet `d`, where both angles give
/// a rate (None where either does not), for every replica in `replicas`.
fn replica_ratios(
    set: &RunSet,
    variant: Option<&str>,
    d: Real,
    angle: Real,
    replicas: &[u32],
) -> Vec<Option<Real>> {
    let rate = |a: Real, rep: u32| {
        set.records
            .iter()
            .find(|r| {
                r.variant.as_deref() == variant
                    && r.container == Container::Silo
                    && r.outlet_d == d
                    && r.angle_deg == a
                    && r.replica == rep
            })
            .and_then(|r| r.rate.map(|f| f.rate))
    };
    replicas
        .iter()
        .map(|&rep| Some(rate(angle, rep)? / rate(0.0, rep)?))
        .collect()
}

/// The ratios of every variant that runs both silo angles of an outlet from one packing
/// per replica (all the reference's silo systems of a replica share its seed).
fn ratios(set: &RunSet, manifest: &Manifest, points: &[Point]) -> Vec<RatioPoint> {
    let mut out = vec![];
    let zeros: Vec<&Point> = points
        .iter()
        .filter(|p| {
            p.variant == "reference"
                && p.rates.system.container == Container::Silo
                && p.rates.system.angle_deg == 0.0
        })
        .collect();
    for zero in zeros {
        let d = zero.rates.system.outlet_d;
        let seeds = |variant: Option<&str>, a: Real| -> Vec<(u32, u64)> {
            set.records
                .iter()
                .filter(|r| {
                    r.variant.as_deref() == variant
                        && r.container == Container::Silo
                        && r.outlet_d == d
                        && r.angle_deg == a
                })
                .map(|r| (r.replica, r.seed))
                .collect()
        };
        let angles: Vec<Real> = points
            .iter()
            .filter(|p| {
                p.variant == "reference"
                    && p.rates.system.container == Container::Silo
                    && p.rates.system.outlet_d == d
                    && p.rates.system.angle_deg > 0.0
            })
            .map(|p| p.rates.system.angle_deg)
            .collect();
        for angle in angles {
            // Only where the two angles of a replica share their packing's seed.
            let shares = |v: Option<&str>| {
                let (a, b) = (seeds(v, 0.0), seeds(v, angle));
                !a.is_empty() && a.iter().all(|x| b.contains(x))
            };
            if !shares(None) {
                continue;
            }
            let mut replicas: Vec<u32> = seeds(None, 0.0).iter().map(|x| x.0).collect();
            replicas.sort_unstable();
            let reference = replica_ratios(set, None, d, angle, &replicas);
            let ref_values: Vec<Real> = reference.iter().flatten().copied().collect();
            let ref_estimate = super::paired::mean_estimate(&ref_values);
            out.push(RatioPoint {
                variant: "reference".into(),
                outlet_d: d,
                angle_deg: angle,
                ratio: ref_estimate,
                replicas: ref_values.len(),
                delta: None,
                paired: false,
            });
            for v in &manifest.variants {
                if !shares(Some(&v.name)) {
                    continue;
                }
                let mut reps: Vec<u32> = seeds(Some(&v.name), 0.0).iter().map(|x| x.0).collect();
                reps.sort_unstable();
                let mine = replica_ratios(set, Some(&v.name), d, angle, &reps);
                let values: Vec<Real> = mine.iter().flatten().copied().collect();
                let estimate = super::paired::mean_estimate(&values);
                let paired = v.paired == Some(true);
                let delta = if paired {
                    let sides: Vec<(Option<Real>, Option<Real>)> = reps
                        .iter()
                        .zip(&mine)
                        .map(|(rep, m)| {
                            let k = replicas.iter().position(|x| x == rep);
                            (k.and_then(|k| reference[k]), *m)
                        })
                        .collect();
                    super::paired::compare(&sides, |a, b| b - a).estimate
                } else {
                    super::stats::difference(estimate, ref_estimate)
                };
                out.push(RatioPoint {
                    variant: v.name.clone(),
                    outlet_d: d,
                    angle_deg: angle,
                    ratio: estimate,
                    replicas: values.len(),
                    delta: Some(delta),
                    paired,
                });
            }
        }
    }
    out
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
    let (lo, hi) = super::stats::poisson_interval(jams as u64, 0.95);
    (jams, grains, jams as Real / g, (lo / g, hi / g))
}

/// The model the chart justifies: the cheapest variant whose W is equivalent to the
/// reference's on every silo system it runs (±[`W_MARGIN`]), whose W(α)/W(0) is
/// equivalent (±[`RATIO_MARGIN`]) wherever measured, and whose jams are not
/// significantly more or less frequent (Fisher p ≥ 0.05, a weak check at these
/// counts); `None` when no variant is.
pub fn chosen(study: &Study) -> Option<&Point> {
    let ok = |name: &str| {
        let mine: Vec<&Point> = study.points.iter().filter(|p| p.variant == name).collect();
        let ratios_ok = study
            .ratios
            .iter()
            .filter(|r| r.variant == name)
            .all(|r| r.equivalence() == Equivalence::Equivalent);
        !mine.is_empty() && mine.iter().all(|p| p.usable()) && ratios_ok
    };
    study
        .points
        .iter()
        .filter(|p| {
            p.variant != "reference"
                && p.rates.system.container == Container::Silo
                && p.rates.system.angle_deg == 0.0
                && p.cost_ratio.is_finite()
                && ok(&p.variant)
        })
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

/// The study of a `speed_accuracy` run folder; `manifest` is its `manifest.ron`.
pub fn study(set: &RunSet, manifest: &Manifest) -> Study {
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
            let (w, se) = (rates.mean, rates.se);
            let (w0, se0) = (base.mean, base.se);
            let rate_of = |r: &Record| r.rate.map(|f| f.rate);
            let paired = (v.paired == Some(true)).then(|| {
                let sides: Vec<(Option<Real>, Option<Real>)> = mine
                    .iter()
                    .map(|r| {
                        let q = ref_records.iter().find(|q| q.replica == r.replica);
                        (q.and_then(|q| rate_of(q)), rate_of(r))
                    })
                    .collect();
                super::paired::compare(&sides, |a, b| b / a - 1.0)
            });
            let identical = name.is_some()
                && mine.iter().all(|r| {
                    ref_records.iter().any(|q| {
                        // A jammed pair is identical too when its whole N(t) is.
                        q.replica == r.replica
                            && !q.remaining.is_empty()
                            && q.outcome == r.outcome
                            && q.rate == r.rate
                            && q.remaining == r.remaining
                    })
                });
            let (deviation, equivalence, deviation_h90) = if name.is_none() {
                ((0.0, se0 / w0), Equivalence::NotTestable, Real::NAN)
            } else if identical {
                // The same n(t) replica by replica: no deviation at all.
                ((0.0, 0.0), Equivalence::Equivalent, 0.0)
            } else if let Some(p) = &paired {
                let e = p.estimate;
                ((e.value, e.se), e.equivalence(W_MARGIN), e.half_width(0.90))
            } else {
                let parts = [
                    ((se / w0).powi(2), rates.df as Real),
                    ((w * se0 / (w0 * w0)).powi(2), base.df as Real),
                ];
                let e = Estimate {
                    value: w / w0 - 1.0,
                    se: (parts[0].0 + parts[1].0).sqrt(),
                    df: super::stats::welch_df(&parts),
                };
                ((e.value, e.se), e.equivalence(W_MARGIN), e.half_width(0.90))
            };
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
            points.push(Point {
                variant: v.name.clone(),
                knob: v.knob.clone(),
                value: v.value.clone(),
                rates,
                deviation,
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
            });
        }
    }
    // Pareto front per system, in (cost relative to the reference, |ΔW|/W): no other
    // point is at most as costly and at most as far off, and better in one of the two.
    let snapshot = points.clone();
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
    Study {
        shared: shared_packings(set, manifest, &points),
        ratios: ratios(set, manifest, &points),
        variants: manifest.variants.clone(),
        points,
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

/// The chart: ΔW/W (signed, ± 1 SE) against the cost per discharge on the silo at α = 0
/// (where every knob is turned), one series per knob (a colour each), the reference
/// marked; the Pareto front (by |ΔW|) is in the table.
pub fn chart(study: &Study) -> Result<String, String> {
    use super::fmt_f;
    use crate::plot::{render, Panel, Series, Shape};
    let Some(base) = study.points.iter().find(|p| {
        p.variant == "reference"
            && p.rates.system.container == Container::Silo
            && p.rates.system.angle_deg == 0.0
    }) else {
        return Err("no reference on the silo at α = 0".into());
    };
    let system = base.rates.system;
    let mine: Vec<&Point> = study
        .points
        .iter()
        .filter(|p| p.rates.system == system)
        .collect();
    let xy = |p: &Point| (p.cost_ratio, 100.0 * p.deviation.0, 100.0 * p.deviation.1);
    let mut panel = Panel {
        title: format!(
            "silo, D = {} d, α = 0: error in W against cost per discharge",
            system.outlet_d
        ),
        x_label: format!(
            "cost per discharge / the reference's ({} × 10⁹ grain-steps)",
            fmt_f(base.cost * 1e-9, 2)
        ),
        y_label: "ΔW / W (%), ± 1 SE".into(),
        ..Default::default()
    };
    let mut knobs: Vec<&str> = vec![];
    for p in &mine {
        if p.variant != "reference" && !knobs.contains(&p.knob.as_str()) {
            knobs.push(&p.knob);
        }
    }
    panel.series.push(Series {
        label: "reference (0.05 T_R)".into(),
        points: vec![xy(base)],
        colour: 0,
        line: false,
        dashed: false,
        markers: Some(true),
        shape: Default::default(),
    });
    for (k, knob) in knobs.iter().enumerate() {
        let mut pts: Vec<(Real, Real, Real)> = mine
            .iter()
            .filter(|p| p.variant != "reference" && p.knob == *knob)
            .map(|p| xy(p))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        panel.series.push(Series {
            label: knob.to_string(),
            points: pts,
            colour: 1 + k % (crate::plot::PALETTE.len() - 1),
            line: false,
            dashed: false,
            markers: Some(k % 2 == 0),
            shape: [Shape::Circle, Shape::Triangle, Shape::Square][k % 3],
        });
    }
    render(&[panel], 1, 900, 560)
}

/// The table behind the chart, one row per point.
pub fn table(study: &Study) -> String {
    use super::{container_name, fmt_e};
    use std::fmt::Write as _;
    let mut csv = String::from(
        "variant,knob,value,container,outlet_d,angle_deg,realisations,finished,jammed,other,\
         rate_mean_m3_s,rate_se_m3_s,deviation,deviation_se,deviation_h90,equivalence,jam_p,cost_grain_steps,\
         settle_grain_steps,cost_ratio,identical_to_reference,verdict,pareto\n",
    );
    for p in &study.points {
        let s = &p.rates;
        let _ = writeln!(
            csv,
            "{},\"{}\",\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.variant,
            p.knob,
            p.value,
            container_name(s.system.container),
            s.system.outlet_d,
            s.system.angle_deg,
            s.realisations,
            s.finished,
            s.jammed,
            s.other,
            fmt_e(s.mean),
            fmt_e(s.se),
            fmt_e(p.deviation.0),
            fmt_e(p.deviation.1),
            fmt_e(p.deviation_h90),
            p.equivalence.word(),
            super::fmt_f(p.jam_p, 4),
            p.cost,
            p.settle_cost,
            super::fmt_f(p.cost_ratio, 4),
            p.identical,
            verdict(p),
            p.pareto
        );
    }
    csv
}

/// Measured wall times (median per point), when the run's timings are present. Not
/// hashed: they differ from run to run and machine to machine.
pub fn wall_table(study: &Study) -> Option<String> {
    use super::container_name;
    use std::fmt::Write as _;
    if study.points.iter().all(|p| p.wall.is_none()) {
        return None;
    }
    let mut csv = String::from(
        "variant,container,outlet_d,angle_deg,realisations,median_wall_s,median_grain_steps,grain_steps_per_s\n",
    );
    for p in &study.points {
        let s = &p.rates.system;
        let w = p.wall.unwrap_or(Real::NAN);
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{:.1},{},{:.3e}",
            p.variant,
            container_name(s.container),
            s.outlet_d,
            s.angle_deg,
            p.rates.realisations,
            w,
            p.run_cost,
            p.run_cost / w
        );
    }
    Some(csv)
}

/// What the `quick` tier of the figure manifests reduces, and the variant that measures
/// each reduction on its own: (variant, what the quick tier does).
pub const QUICK_USES: [(&str, &str); 3] = [
    ("dt0.1", "a time step of 0.1 T_R"),
    (
        "grains0.67",
        "600 grains in a 20 d wide cell (end count 100), against 900 here",
    ),
    ("settle0.4", "settling for at most 0.4 s"),
];

fn verdict(p: &Point) -> &'static str {
    if p.variant == "reference" {
        "reference"
    } else if p.identical {
        "identical"
    } else if p.rates.rates.is_empty() {
        "failed"
    } else if !p.deviation.1.is_finite() || p.equivalence == Equivalence::NotTestable {
        // One realisation in every system of the point: no scatter to compare with.
        "not testable at this n"
    } else if p.usable() {
        "equivalent"
    } else {
        match p.equivalence {
            Equivalence::Different => "W differs",
            Equivalence::Unresolved => "not resolved at this n",
            _ => "jams differ",
        }
    }
}

/// The REPORT.md section: the chart, the table in words and the conclusion.
pub fn report_section(study: &Study, set: &RunSet) -> String {
    use std::fmt::Write as _;
    let mut r = String::new();
    let _ = writeln!(
        r,
        "## Speed against accuracy (run `{}`, tier `{}`)\n",
        set.experiment, set.tier
    );
    let _ = writeln!(
        r,
        "![error in W against cost per discharge](figures/speed_accuracy.svg)\n\n\
         The reference is the manifest's scene at 0.05 T_R (reduced by the tier as listed \
         under its run above); each variant turns one knob and runs on the silo at α = 0 \
         (common random numbers: on both silo angles). ΔW/W is against the reference on the \
         same system, ± the standard error of the difference of two independent means \
         (Welch degrees of freedom). *Equivalent* means the 90% interval of ΔW/W lies inside \
         ±{m}% (two one-sided tests at 5%) and the jams are not significantly more or less \
         frequent (two-sided Fisher exact test, p ≥ 0.05); *W differs* means the 95% \
         interval excludes 0; *not resolved at this n* means neither. Cost is the median number of grain-steps per \
         discharge (pour, settling and discharge), counted, so these bytes are the same on \
         every run: divide by the benchmark's rate (README) for seconds; measured wall \
         times are in `tables/speed_accuracy_wall.csv` (not hashed). Table: \
         `tables/speed_accuracy.csv`.\n",
        m = 100.0 * W_MARGIN
    );
    points_table(&mut r, study);
    paired_tables(&mut r, study, set);
    conclusion(&mut r, study);
    r
}

/// For each variant that stops at the rate window's end, whether its W is, replica by
/// replica and bit for bit, the W of the variant that differs from it only by going on
/// to the end count.
fn stops(r: &mut String, study: &Study, set: &RunSet) {
    use std::fmt::Write as _;
    let all = &study.variants;
    for v in all.iter().filter(|v| v.stop_at_window == Some(true)) {
        let Some(twin) = all.iter().find(|w| {
            w.stop_at_window != Some(true)
                && w.set == v.set
                && w.paired == v.paired
                && w.young_factor == v.young_factor
                && w.width_factor == v.width_factor
                && w.grains_factor == v.grains_factor
                && w.systems == v.systems
        }) else {
            continue;
        };
        type Run = (super::System, u32, Option<super::rate::RateFit>, Outcome);
        let rates = |name: &str| -> Vec<Run> {
            set.records
                .iter()
                .filter(|q| q.variant.as_deref() == Some(name))
                .map(|q| (super::System::of(q), q.replica, q.rate, q.outcome))
                .collect()
        };
        let (mine, theirs) = (rates(&v.name), rates(&twin.name));
        let both: Vec<_> = mine
            .iter()
            .filter_map(|a| {
                let b = theirs.iter().find(|b| b.0 == a.0 && b.1 == a.1)?;
                (b.3 == Outcome::Finished && a.2.is_some()).then_some((a.2, b.2))
            })
            .collect();
        let same = both.iter().filter(|(a, b)| a == b).count();
        let saved: Vec<Real> = study
            .points
            .iter()
            .filter(|p| p.variant == v.name)
            .filter_map(|p| {
                let t = study
                    .points
                    .iter()
                    .find(|q| q.variant == twin.name && q.rates.system == p.rates.system)?;
                Some(1.0 - p.cost_ratio / t.cost_ratio)
            })
            .collect();
        let _ = writeln!(
            r,
            "\nStopping at the rate window's end: `{}` against `{}` (the same but for the \
             stop), W the same bit for bit in {} of {} replicas where `{}` finished{}; cost \
             saved per discharge {}.",
            v.name,
            twin.name,
            same,
            both.len(),
            twin.name,
            if same == both.len() {
                ""
            } else {
                " (NOT in every one)"
            },
            if saved.is_empty() {
                "—".to_string()
            } else {
                saved
                    .iter()
                    .map(|x| format!("{}%", super::fmt_f(100.0 * x, 1)))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
    }
}

/// Where the tier pairs its variants or shares packings: the paired comparisons of W,
/// the ratios W(α)/W(0), the jams per grain and the model the chart justifies.
fn paired_tables(r: &mut String, study: &Study, set: &RunSet) {
    use super::{container_name, fmt_f};
    use std::fmt::Write as _;
    let paired: Vec<&Point> = study.points.iter().filter(|p| p.paired.is_some()).collect();
    if !paired.is_empty() {
        let _ = writeln!(
            r,
            "\n### Paired comparisons of W\n\n\
             A paired variant discharges from the very packing its reference replica \
             discharged from (the record's `packing_sha256`; a softer material is settled \
             again from it first, its `resettling`), so ΔW/W is taken pair by pair \
             (W_variant/W_reference − 1) and its interval is the paired t interval over the \
             pairs (n − 1 degrees of freedom); a pair whose partner jammed or failed is \
             dropped and counted. r is the correlation between partners: pairing leaves \
             1 − r of the independent variance. The target is a 90% half-width of at most \
             ±1.5%, so that ±{m}% can be decided; the last column is the pairs that would \
             give it at the measured scatter of the differences.\n",
            m = fmt_f(100.0 * W_MARGIN, 0)
        );
        let _ = writeln!(
            r,
            "| system | variant | pairs (dropped) | ΔW/W | 90% interval | half-width | r | verdict | pairs for ±1.5% |"
        );
        let _ = writeln!(r, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
        for p in &paired {
            let q = p.paired.as_ref().expect("paired");
            let e = q.estimate;
            let h = e.half_width(0.90);
            let sd = e.se * (q.pairs as Real).sqrt();
            let s = p.rates.system;
            let _ = writeln!(
                r,
                "| {} D = {} α = {}° | {} | {} ({}) | {}% | [{}, {}]% | {}% | {} | {} | {} |",
                container_name(s.container),
                s.outlet_d,
                s.angle_deg,
                p.variant,
                q.pairs,
                q.dropped,
                fmt_f(100.0 * e.value, 2),
                fmt_f(100.0 * (e.value - h), 2),
                fmt_f(100.0 * (e.value + h), 2),
                fmt_f(100.0 * h, 2),
                fmt_f(q.correlation, 2),
                verdict(p),
                super::paired::pairs_for(sd, 0.015).map_or("—".to_string(), |n| n.to_string()),
            );
        }
    }
    let independent: Vec<&Point> = study
        .points
        .iter()
        .filter(|p| p.variant != "reference" && p.paired.is_none() && !p.identical)
        .collect();
    if !paired.is_empty() && !independent.is_empty() {
        let _ = writeln!(
            r,
            "\nIndependent variants (scenes of their own, compared as two independent means): \
             the realisations per side that would give a 90% half-width of ±1.5% at the \
             pooled scatter of one run's W (s):\n"
        );
        for p in &independent {
            let s = p.rates.rel_sd;
            let n = (2..=10_000).find(|&n| {
                super::stats::t_quantile(0.95, (2 * n - 2) as Real) * s * (2.0 / n as Real).sqrt()
                    <= 0.015
            });
            let _ = writeln!(
                r,
                "- `{}` on {} D = {} α = {}°: s = {}%, n = {} per side (here {}).",
                p.variant,
                container_name(p.rates.system.container),
                p.rates.system.outlet_d,
                p.rates.system.angle_deg,
                fmt_f(100.0 * s, 2),
                n.map_or("—".to_string(), |n| n.to_string()),
                p.rates.rates.len()
            );
        }
    }
    if !study.ratios.is_empty() {
        let _ = writeln!(
            r,
            "\n### W(α)/W(0) of the silo\n\n\
             Both angles of a replica discharge from one packing, so the ratio is taken per \
             replica and averaged (± its standard error over replicas). Δ is against the \
             reference's ratio: paired replica by replica for a paired variant, else the \
             difference of the two means (Welch). *Equivalent*: the 90% interval of Δ inside \
             ±{} (a choice: what ±{}% on each rate gives a ratio near 1.2).\n",
            fmt_f(RATIO_MARGIN, 2),
            fmt_f(100.0 * W_MARGIN, 0)
        );
        let _ = writeln!(
            r,
            "| D | α | variant | replicas | W(α)/W(0) | ± SE | Δ | 90% interval | paired | verdict |"
        );
        let _ = writeln!(
            r,
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        );
        for q in &study.ratios {
            let (d, iv) = match q.delta {
                Some(d) => {
                    let h = d.half_width(0.90);
                    (
                        fmt_f(d.value, 4),
                        format!("[{}, {}]", fmt_f(d.value - h, 4), fmt_f(d.value + h, 4)),
                    )
                }
                None => ("—".into(), "—".into()),
            };
            let _ = writeln!(
                r,
                "| {} | {}° | {} | {} | {} | {} | {} | {} | {} | {} |",
                q.outlet_d,
                q.angle_deg,
                q.variant,
                q.replicas,
                fmt_f(q.ratio.value, 4),
                fmt_f(q.ratio.se, 4),
                d,
                iv,
                if q.paired { "yes" } else { "" },
                if q.delta.is_some() {
                    q.equivalence().word()
                } else {
                    "reference"
                }
            );
        }
    }
    if paired.is_empty() {
        return;
    }
    let _ = writeln!(
        r,
        "\n### Jams per grain discharged\n\n\
         Each run is exposed for every grain that left before it ended; the rate is jams \
         over those grains, with its exact (Garwood) 95% interval. A run stopped at the \
         rate window's end is exposed for fewer grains and cannot see a later jam.\n"
    );
    let _ = writeln!(
        r,
        "| system | variant | jams | grains discharged | per 1000 grains | 95% interval |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- | --- | --- |");
    for p in &study.points {
        let s = p.rates.system;
        let name = (p.variant != "reference").then_some(p.variant.as_str());
        let mine: Vec<&Record> = set
            .records
            .iter()
            .filter(|r| r.variant.as_deref() == name && super::System::of(r) == s)
            .collect();
        let (jams, grains, rate, (lo, hi)) = jam_rate(&mine);
        let _ = writeln!(
            r,
            "| {} D = {} α = {}° | {} | {} | {} | {} | [{}, {}] |",
            container_name(s.container),
            s.outlet_d,
            s.angle_deg,
            p.variant,
            jams,
            grains,
            fmt_f(1000.0 * rate, 3),
            fmt_f(1000.0 * lo, 3),
            fmt_f(1000.0 * hi, 3)
        );
    }
    stops(r, study, set);
    let _ = writeln!(r, "\n### The model this chart justifies\n");
    match chosen(study) {
        Some(p) => {
            let _ = writeln!(
                r,
                "`{}` ({}): W equivalent within ±{}% on every silo system it runs, \
                 W(α)/W(0) within ±{} wherever measured, jams not significantly different; \
                 its cost per discharge is × {} the reference's.",
                p.variant,
                p.value,
                fmt_f(100.0 * W_MARGIN, 0),
                fmt_f(RATIO_MARGIN, 2),
                fmt_f(p.cost_ratio, 3)
            );
            if let Some(default) = study
                .points
                .iter()
                .find(|q| q.variant == "p-dt0.1" && q.rates.system == p.rates.system)
            {
                let _ = writeln!(
                    r,
                    "Against the paper's scene at the default 0.1 T_R (`p-dt0.1`, cost × {}), it \
                     costs × {} per discharge, so the paper's 8820 discharges would take × {} \
                     of their cost at 0.1 T_R (README's Cost section prices that in core-hours \
                     at `make bench-discharge`'s rate).",
                    fmt_f(default.cost_ratio, 3),
                    fmt_f(p.cost_ratio / default.cost_ratio, 3),
                    fmt_f(p.cost_ratio / default.cost_ratio, 3)
                );
            }
        }
        None => {
            let _ = writeln!(
                r,
                "None yet: no variant is shown equivalent on W (±{}%) on every silo system it \
                 runs, on W(α)/W(0) (±{}) and on the jams. Nothing cheaper than the reference \
                 is justified by this chart at this n.",
                fmt_f(100.0 * W_MARGIN, 0),
                fmt_f(RATIO_MARGIN, 2)
            );
        }
    }
}

/// One row per system and variant: W, ΔW/W, jams, verdict, cost.
fn points_table(r: &mut String, study: &Study) {
    use super::{container_name, fmt_e, fmt_f};
    use std::fmt::Write as _;
    let _ = writeln!(
        r,
        "| system | variant | value | runs: finished, jammed, failed | W (m³/s) | ΔW/W | ± SE | jams: p | verdict | cost (10⁹ grain-steps) | × reference | Pareto |"
    );
    let _ = writeln!(
        r,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for p in &study.points {
        let s = p.rates.system;
        let _ = writeln!(
            r,
            "| {} D = {} α = {}° | {} | {} | {}: {}, {}, {} | {} | {}% | {}% | {} | {} | {} | {} | {} |",
            container_name(s.container),
            s.outlet_d,
            s.angle_deg,
            p.variant,
            p.value,
            p.rates.realisations,
            p.rates.finished,
            p.rates.jammed,
            p.rates.other,
            fmt_e(p.rates.mean),
            fmt_f(100.0 * p.deviation.0, 1),
            fmt_f(100.0 * p.deviation.1, 1),
            if p.variant == "reference" {
                "—".to_string()
            } else {
                fmt_f(p.jam_p, 2)
            },
            verdict(p),
            fmt_f(p.cost * 1e-9, 3),
            if p.rates.rates.is_empty() {
                "—".to_string()
            } else {
                fmt_f(p.cost_ratio, 2)
            },
            if p.pareto { "yes" } else { "" }
        );
    }
}

/// What the chart shows, variant by variant, and what it says of the `quick` tier.
fn conclusion(r: &mut String, study: &Study) {
    use super::fmt_f;
    use std::fmt::Write as _;
    let _ = writeln!(r, "\n### Conclusion\n");
    let variants: Vec<&Point> = study
        .points
        .iter()
        .filter(|p| p.variant != "reference" && p.rates.system.angle_deg == 0.0)
        .collect();
    let list = |f: &dyn Fn(&Point) -> bool| {
        let v: Vec<String> = variants
            .iter()
            .filter(|p| f(p))
            .map(|p| {
                if p.rates.rates.is_empty() {
                    return format!(
                        "`{}` ({}: {} of {} failed)",
                        p.variant, p.value, p.rates.other, p.rates.realisations
                    );
                }
                let dev = {
                    format!(
                        "{} ± {}%",
                        fmt_f(100.0 * p.deviation.0, 1),
                        fmt_f(100.0 * p.deviation.1, 1)
                    )
                };
                format!(
                    "`{}` ({}: {dev}, cost × {})",
                    p.variant,
                    p.value,
                    fmt_f(p.cost_ratio, 2)
                )
            })
            .collect();
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join("; ")
        }
    };
    let _ = writeln!(
        r,
        "- Not approximations (n(t) and W bit for bit the reference's, replica by replica; \
         only the wall time changes): {}.",
        list(&|p| p.identical)
    );
    let _ = writeln!(
        r,
        "- Keep W equivalent (within ±{}%), jams as frequent (p ≥ 0.05), and cost less: {}.",
        fmt_f(100.0 * W_MARGIN, 0),
        list(&|p| !p.identical && p.usable() && p.cost_ratio < 1.0)
    );
    let _ = writeln!(
        r,
        "- Change W (its 95% interval excludes 0): {}.",
        list(&|p| p.equivalence == Equivalence::Different)
    );
    let _ = writeln!(
        r,
        "- Not resolved at this n (neither equivalent nor shown to differ): {}.",
        list(&|p| p.equivalence == Equivalence::Unresolved)
    );
    let _ = writeln!(
        r,
        "- Change the jam frequency (p < 0.05): {}.",
        list(&|p| !p.identical && p.jam_p < 0.05)
    );
    let _ = writeln!(
        r,
        "- Fail (every realisation stopped with an error, see their records): {}.",
        list(&|p| p.rates.rates.is_empty() && p.rates.other > 0)
    );
    let _ = writeln!(
        r,
        "- The statistical error itself is the limit of this tier: with {} reference \
         realisations the narrowest 90% interval of a deviation is ± {}%, against the ±{}% \
         that equivalence needs; a larger tier narrows it.",
        study
            .points
            .iter()
            .find(|p| p.variant == "reference" && p.rates.system.angle_deg == 0.0)
            .map_or(0, |p| p.rates.rates.len()),
        fmt_f(
            100.0
                * variants
                    .iter()
                    .map(|p| p.deviation_h90)
                    .filter(|&e| e > 0.0)
                    .fold(Real::INFINITY, Real::min),
            1
        ),
        fmt_f(100.0 * W_MARGIN, 0)
    );
    if let Some(c) = &study.shared {
        common_random_numbers(r, c);
    }
    quick_uses(r, &variants);
}

/// What common random numbers did to the variance of W(α)/W(0), and what they save.
fn common_random_numbers(r: &mut String, c: &SharedPackings) {
    use super::fmt_f;
    use std::fmt::Write as _;
    let var = (c.shared.1 / c.independent.1).powi(2);
    let _ = writeln!(
        r,
        "- Common random numbers: W({a}°)/W(0) = {} ± {} with independent packings \
         (the reference), {} ± {} with one packing per replica ({} pairs where both \
         angles give a rate; the two angles' packings identical bit for bit in {} replicas): the variance of the ratio is × {}. Pour and \
         settling are {}% of a reference discharge's grain-steps; shared, they are paid \
         once per replica instead of once per system (the runner settles one packing and \
         clones it into every realisation that shares it): {}% saved here (two silo \
         systems), {}% for the 75 silo systems (15 angles × 5 sizes) of Figs. 4–5.",
        fmt_f(c.independent.0, 3),
        fmt_f(c.independent.1, 3),
        fmt_f(c.shared.0, 3),
        fmt_f(c.shared.1, 3),
        c.pairs,
        c.identical_packings,
        fmt_f(var, 2),
        fmt_f(100.0 * c.settle_share, 0),
        fmt_f(100.0 * c.settle_share * 0.5, 0),
        fmt_f(100.0 * c.settle_share * (1.0 - 1.0 / 75.0), 0),
        a = c.angle_deg,
    );
}

/// Whether the chart justifies each reduction the `quick` tier of the figure
/// manifests uses.
fn quick_uses(r: &mut String, variants: &[&Point]) {
    use super::fmt_f;
    use std::fmt::Write as _;
    let _ = writeln!(r, "- The `quick` tier of the figure manifests uses:");
    for (name, what) in QUICK_USES {
        let verdict = match variants.iter().find(|p| p.variant == name) {
            None => "not measured in this tier".to_string(),
            Some(p) => format!(
                "`{name}`: ΔW/W = {} ± {}%, jams p = {}: {}; cost × {}",
                fmt_f(100.0 * p.deviation.0, 1),
                fmt_f(100.0 * p.deviation.1, 1),
                fmt_f(p.jam_p, 2),
                if p.usable() {
                    "justified by this chart"
                } else {
                    "not justified by this chart"
                },
                fmt_f(p.cost_ratio, 2)
            ),
        };
        let _ = writeln!(r, "  - {what}: {verdict}.");
    }
    let all = QUICK_USES.iter().all(|(name, _)| {
        variants
            .iter()
            .find(|p| p.variant == *name)
            .is_some_and(|p| p.usable())
    });
    let _ = writeln!(
        r,
        "\n{}",
        if all {
            "So the `quick` tier stays as it is: this chart justifies each of its reductions."
        } else {
            "This chart does not justify every reduction of the `quick` tier (see above)."
        }
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::stats::{t_quantile, Estimate};

    /// A ratio's Δ whose 90% interval ends just inside ±[`RATIO_MARGIN`] is equivalent;
    /// just outside, not (and not different while its 95% interval holds 0).
    #[test]
    fn the_ratio_verdict_is_its_90_percent_interval_against_the_margin() {
        let df = 3.0;
        let h = t_quantile(0.95, df) * 0.01;
        let point = |value: Real| RatioPoint {
            variant: "v".into(),
            outlet_d: 6.5,
            angle_deg: 45.0,
            ratio: Estimate {
                value: 1.2,
                se: 0.01,
                df,
            },
            replicas: 4,
            delta: Some(Estimate {
                value,
                se: 0.01,
                df,
            }),
            paired: true,
        };
        assert_eq!(
            point(RATIO_MARGIN - h - 1e-6).equivalence(),
            Equivalence::Equivalent
        );
        assert_eq!(
            point(RATIO_MARGIN - h + 1e-6).equivalence(),
            Equivalence::Unresolved
        );
        assert_eq!(
            point(-(RATIO_MARGIN - h - 1e-6)).equivalence(),
            Equivalence::Equivalent
        );
        let wide = RatioPoint {
            delta: Some(Estimate {
                value: 0.01,
                se: 0.03,
                df,
            }),
            ..point(0.0)
        };
        assert_eq!(wide.equivalence(), Equivalence::Unresolved);
        assert_eq!(
            RatioPoint {
                delta: None,
                ..point(0.0)
            }
            .equivalence(),
            Equivalence::NotTestable
        );
    }

    /// A paired ΔW/W's interval is the paired t interval: pairs whose mean difference
    /// sits just inside ±[`W_MARGIN`] by its 90% half-width are equivalent, just outside
    /// not.
    #[test]
    fn the_paired_w_verdict_is_its_90_percent_interval_against_the_margin() {
        let verdict = |shift: Real| {
            let d = [shift - 0.002, shift, shift + 0.002];
            let sides: Vec<(Option<Real>, Option<Real>)> =
                d.iter().map(|&x| (Some(1.0), Some(1.0 + x))).collect();
            super::super::paired::compare(&sides, |a, b| b / a - 1.0)
                .estimate
                .equivalence(W_MARGIN)
        };
        let h = t_quantile(0.95, 2.0) * 0.002 / (3.0 as Real).sqrt();
        assert_eq!(verdict(W_MARGIN - h - 1e-6), Equivalence::Equivalent);
        assert_ne!(verdict(W_MARGIN - h + 1e-6), Equivalence::Equivalent);
    }
}
