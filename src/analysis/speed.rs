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
use crate::runner::Record;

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
            let amortised = |r: &Record| r.grain_steps as Real - shared * settle_steps(r);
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
    conclusion(&mut r, study);
    r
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
