//! The speed–accuracy section of REPORT.md: the chart, the table in words, the
//! conclusion.

use super::decision::{Knob, KnobVerdict};
use super::paired::paired_tables;
use super::point::verdict;
use super::study::{SharedPackings, Study, W_MARGIN};
use crate::analysis::RunSet;
use crate::math::Real;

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
         In the chart the reference is the large open diamond at (1, 0), drawn over the \
         points that sit on it; the ±{m}% margin is shaded; the points of a knob turned \
         more than once are named by their values, less the words they all share (not those at \
         the reference's cost); cost is on a log scale. \
         The reference is the manifest's scene at 0.05 T_R (reduced by the tier as listed \
         under its run above); each variant turns one knob and runs on the silo at α = 0 \
         (common random numbers: on both silo angles). ΔW/W is against the reference on the \
         same system, ± the standard error of the difference of two independent means \
         (Welch degrees of freedom), or of the paired differences for a paired variant. \
         The verdict is the knob's, one per variant from all of its systems at once and \
         Holm-adjusted over the variants (the decision table below says how): \
         *equivalent* means ΔW/W (and W(α)/W(0), where measured) is shown inside its margin \
         and the jams per grain are not shown to differ; *W differs* means a difference \
         from 0 is shown; *not resolved at this n* means neither; *not testable at this n* \
         means fewer than {min} replicas. Cost is the median number of grain-steps per \
         discharge (pour, settling and discharge), counted, so these bytes are the same on \
         every run: divide by the benchmark's rate (README) for seconds; measured wall \
         times are in `tables/speed_accuracy_wall.csv` (not hashed). Table: \
         `tables/speed_accuracy.csv`.\n",
        m = 100.0 * W_MARGIN,
        min = super::MIN_REPLICAS
    );
    points_table(&mut r, study);
    knob_table(&mut r, study);
    paired_tables(&mut r, study, set);
    conclusion(&mut r, study);
    r
}

/// One row per system and variant: W, ΔW/W, jams, verdict, cost.
pub(crate) fn points_table(r: &mut String, study: &Study) {
    use crate::analysis::{container_name, fmt_e, fmt_f};
    use std::fmt::Write as _;
    let _ = writeln!(
        r,
        "| system | variant | value | runs: finished, jammed, failed | W (m³/s) | W (grains/s) | ΔW/W | ± SE | jams: p | verdict | cost (10⁹ grain-steps) | × reference | Pareto |"
    );
    let _ = writeln!(
        r,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for p in &study.points {
        let s = p.rates.system;
        let _ = writeln!(
            r,
            "| {} D = {} α = {}° | {} | {} | {}: {}, {}, {} | {} | {} | {}% | {}% | {} | {} | {} | {} | {} |",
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
            fmt_f(p.rates.grains_per_s(p.rates.mean), 1),
            fmt_f(100.0 * p.deviation.0, 1),
            fmt_f(100.0 * p.deviation.1, 1),
            if p.variant == "reference" {
                "—".to_string()
            } else {
                fmt_f(p.jam_p, 2)
            },
            verdict(study, p),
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

/// The decision table's heading and its method in words.
fn knob_table_words(r: &mut String) {
    use crate::analysis::fmt_f;
    use std::fmt::Write as _;
    let _ = writeln!(
        r,
        "\n### The decision table: one verdict per knob\n\n\
         Whether a knob may replace the reference is one question, so it gets one row and \
         one verdict, from every system it runs. ΔW/W here is its mean over the knob's \
         systems: for a paired knob, taken replica by replica (the mean over the systems \
         of W_knob/W_reference − 1, where every system of the replica paired; the systems \
         of a replica share one packing, so they are averaged inside it and never counted \
         as independent) with the paired t interval over the replicas; for an independent \
         knob on one system, the difference of two independent means (Welch). \
         Δ[W(α)/W(0)] is the W(α)/W(0) table's Δ, where the knob measures it. *Equivalent* \
         is an intersection–union test: ΔW/W inside ±{m}% and every Δ[W(α)/W(0)] inside \
         ±{rm} (two one-sided tests each; the largest p-value is the row's); *differs*: \
         ΔW/W or a Δ[W(α)/W(0)] differs from 0 (two-sided, × the number of them); *jams*: \
         jams per grain discharged against the reference's on the same systems (exact \
         conditional binomial test, two-sided; it needs no W, so a knob whose every run \
         jammed is tested on its jams alone). Each of the three is Holm-adjusted over \
         the family (p̃) and read at 5%: every knob of the tier that makes a claim by \
         design (not identical, not failed, not a stop that shares its twin's W), a knob \
         not yet testable counting with p = 1, so that the family is the tier's plan and \
         not the runs that have landed so far. A row needs {min} replicas \
         (**choice**: below that a scatter estimate is uncertain by more than ±40% and the \
         normality the t interval rests on cannot be seen); the intervals shown are the \
         unadjusted 90% ones. A knob that stops at the rate window's end and has its twin's W \
         bit for bit in every run its twin has (the twin: the same knob without the stop) \
         tests no hypothesis of its own: it takes its twin's W tests and stays out of the \
         family; its jams are its own, tested alone. The last column is the replicas that would give a paired \
         knob's ΔW/W a 90% half-width of ±1.5% at its measured scatter, and the replicas \
         at which its level and contrasts would pass at 5%/(the family's size) if their \
         means and scatter stayed as measured (a planning bound; both only from a paired \
         row with {min} replicas).\n",
        m = fmt_f(100.0 * W_MARGIN, 0),
        rm = fmt_f(super::RATIO_MARGIN, 2),
        min = super::MIN_REPLICAS
    );
}

/// The decision table: one row per knob, its tests over all of its systems, Holm-adjusted
/// over the knobs ([`super::decision`]).
pub(crate) fn knob_table(r: &mut String, study: &Study) {
    use crate::analysis::fmt_f;
    use std::fmt::Write as _;
    if study.knobs.is_empty() {
        return;
    }
    knob_table_words(r);
    let _ = writeln!(
        r,
        "| variant | value | systems | replicas (dropped) | ΔW/W | 90% interval | Δ[W(α)/W(0)] | 90% interval | jams: knob, reference (per 10⁶ grains) | p̃ equivalent | p̃ differs | p̃ jams | verdict | cost × reference | replicas for ±1.5% | replicas for a verdict |"
    );
    let _ = writeln!(
        r,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    let interval = |e: &crate::analysis::stats::Estimate, scale: Real, digits: usize| {
        let h = e.half_width(0.90);
        if h.is_finite() {
            format!(
                "[{}, {}]",
                fmt_f(scale * (e.value - h), digits),
                fmt_f(scale * (e.value + h), digits)
            )
        } else {
            "—".to_string()
        }
    };
    let per = |(j, g): (usize, u64)| {
        format!(
            "{j} in {g} ({})",
            fmt_f(1e6 * j as Real / g.max(1) as Real, 0)
        )
    };
    let family = study.knobs.iter().filter(|k| k.family).count();
    for k in &study.knobs {
        let p = |f: fn(&super::Adjusted) -> Real| {
            k.adjusted
                .as_ref()
                .map_or("—".to_string(), |a| fmt_f(f(a), 3))
        };
        let contrasts = |f: &dyn Fn(&crate::analysis::stats::Estimate) -> String| {
            if k.contrasts.is_empty() {
                "—".to_string()
            } else {
                k.contrasts.iter().map(f).collect::<Vec<_>>().join("; ")
            }
        };
        let _ = writeln!(
            r,
            "| {} | {} | {} | {} ({}) | {} | {} | {} | {} | {}; {} | {} | {} | {} | {} | {} | {} | {} |",
            k.variant,
            k.value,
            k.systems,
            k.replicas,
            k.dropped,
            if k.level.value.is_finite() {
                format!("{}%", fmt_f(100.0 * k.level.value, 2))
            } else {
                "—".to_string()
            },
            match interval(&k.level, 100.0, 2) {
                i if i == "—" => i,
                i => format!("{i}%"),
            },
            contrasts(&|c| fmt_f(c.value, 4)),
            contrasts(&|c| interval(c, 1.0, 4)),
            per(k.jams),
            per(k.reference_jams),
            p(|a| a.equivalent),
            p(|a| a.differs),
            p(|a| a.jams),
            match &k.same_w_as {
                Some(twin) => format!("{} (as `{twin}`: W bit for bit)", k.verdict.word()),
                None => k.verdict.word().to_string(),
            },
            fmt_f(k.cost_ratio, 3),
            k.replicas_for(0.015)
                .map_or("—".to_string(), |n| n.to_string()),
            k.family
                .then(|| k.replicas_for_verdict(family))
                .flatten()
                .map_or("—".to_string(), |n| n.to_string()),
        );
    }
}

/// What the chart shows, knob by knob, and what it says of the `quick` tier.
fn conclusion(r: &mut String, study: &Study) {
    use crate::analysis::fmt_f;
    use std::fmt::Write as _;
    let _ = writeln!(r, "\n### Conclusion\n");
    let knobs: Vec<&Knob> = study.knobs.iter().collect();
    let list = |f: &dyn Fn(&Knob) -> bool| {
        let v: Vec<String> = knobs
            .iter()
            .filter(|k| f(k))
            .map(|k| {
                if k.verdict == KnobVerdict::Failed {
                    return format!("`{}` ({}: every realisation failed)", k.variant, k.value);
                }
                format!(
                    "`{}` ({}: {} ± {}%, cost × {})",
                    k.variant,
                    k.value,
                    fmt_f(100.0 * k.level.value, 1),
                    fmt_f(100.0 * k.level.se, 1),
                    fmt_f(k.cost_ratio, 2)
                )
            })
            .collect();
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join("; ")
        }
    };
    let is = |v: KnobVerdict| move |k: &Knob| k.verdict == v;
    let _ = writeln!(
        r,
        "- Not approximations (n(t) and W bit for bit the reference's, replica by replica; \
         only the wall time changes): {}.",
        list(&is(KnobVerdict::Identical))
    );
    let _ = writeln!(
        r,
        "- Keep W equivalent (within ±{}%), jams not shown to differ, and cost less: {}.",
        fmt_f(100.0 * W_MARGIN, 0),
        list(&|k| k.verdict == KnobVerdict::Equivalent && k.cost_ratio < 1.0)
    );
    let _ = writeln!(
        r,
        "- Change W (a difference from 0 shown, Holm-adjusted): {}.",
        list(&is(KnobVerdict::WDiffers))
    );
    let _ = writeln!(
        r,
        "- Not resolved at this n (neither equivalent nor shown to differ): {}.",
        list(&is(KnobVerdict::Unresolved))
    );
    // A knob with enough replicas and no test is a stop whose twin has runs it has not.
    let waiting = knobs
        .iter()
        .any(|k| k.verdict == KnobVerdict::NotTestable && k.replicas >= super::MIN_REPLICAS);
    let _ = writeln!(
        r,
        "- Not testable at this n (fewer than {} replicas{}): {}.",
        super::MIN_REPLICAS,
        if waiting {
            ", or a stop still missing runs its twin has"
        } else {
            ""
        },
        list(&is(KnobVerdict::NotTestable))
    );
    let _ = writeln!(
        r,
        "- Change the jams per grain (Holm-adjusted p < 0.05): {}.",
        list(&is(KnobVerdict::JamsDiffer))
    );
    let _ = writeln!(
        r,
        "- Fail (every realisation stopped with an error, see their records): {}.",
        list(&is(KnobVerdict::Failed))
    );
    limit(r, study);
    if let Some(c) = &study.shared {
        common_random_numbers(r, c);
    }
    quick_uses(r, study);
}

/// The conclusion's line on what limits the tier: the error itself, where even the
/// narrowest 90% interval of a knob's ΔW/W is as wide as the ±3% margin; else what
/// holds an unresolved knob back.
fn limit(r: &mut String, study: &Study) {
    use crate::analysis::fmt_f;
    use std::fmt::Write as _;
    let narrowest = narrowest_interval(&study.knobs);
    let wide = narrowest >= W_MARGIN;
    let references = study
        .points
        .iter()
        .find(|p| p.variant == "reference" && p.rates.system.angle_deg == 0.0)
        .map_or(0, |p| p.rates.rates.len());
    let (narrowest, margin) = (fmt_f(100.0 * narrowest, 1), fmt_f(100.0 * W_MARGIN, 0));
    if wide {
        let _ = writeln!(
            r,
            "- The statistical error itself is the limit of this tier: with {references} \
             reference realisations the narrowest 90% interval of a knob's ΔW/W is \
             ± {narrowest}%, against the ±{margin}% that equivalence needs; a larger tier \
             narrows it."
        );
    } else {
        let _ = writeln!(
            r,
            "- The error in W alone is not what holds a knob back here: with {references} \
             reference realisations the narrowest 90% interval of a knob's ΔW/W is \
             ± {narrowest}%, inside the ±{margin}% margin. A knob not resolved at this n \
             fails one of its tests (ΔW/W, or a Δ[W(α)/W(0)] against ±{}) at the level \
             Holm's correction over the family asks; the decision table's last column \
             gives the replicas that would resolve it if its mean and scatter held.",
            fmt_f(super::ratios::RATIO_MARGIN, 2)
        );
    }
}

/// The half-width of the narrowest 90% interval of a knob's ΔW/W (infinite where no
/// knob has one). At or above the ±3% margin, the error itself is the tier's limit.
fn narrowest_interval(knobs: &[Knob]) -> Real {
    knobs
        .iter()
        .map(|k| k.level.half_width(0.90))
        .filter(|&e| e > 0.0)
        .fold(Real::INFINITY, Real::min)
}

/// What common random numbers did to the variance of W(α)/W(0), and what they save.
fn common_random_numbers(r: &mut String, c: &SharedPackings) {
    use crate::analysis::fmt_f;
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
fn quick_uses(r: &mut String, study: &Study) {
    use crate::analysis::fmt_f;
    use std::fmt::Write as _;
    if QUICK_USES
        .iter()
        .all(|(name, _)| study.knob(name).is_none())
    {
        // Not this tier's question (the full tier's knobs are paired ones).
        return;
    }
    let _ = writeln!(r, "- The `quick` tier of the figure manifests uses:");
    for (name, what) in QUICK_USES {
        let verdict = match study.knob(name) {
            None => "not measured in this tier".to_string(),
            Some(k) => format!(
                "`{name}`: ΔW/W = {} ± {}%, jams per grain p = {}{}: {} ({}); cost × {}",
                fmt_f(100.0 * k.level.value, 1),
                fmt_f(100.0 * k.level.se, 1),
                fmt_f(k.jam_p, 2),
                k.adjusted.map_or(String::new(), |a| format!(
                    " (Holm p̃ = {})",
                    fmt_f(a.jams, 2)
                )),
                k.verdict.word(),
                if k.usable() {
                    "justified by this chart"
                } else {
                    "not justified by this chart"
                },
                fmt_f(k.cost_ratio, 2)
            ),
        };
        let _ = writeln!(r, "  - {what}: {verdict}.");
    }
    let all = QUICK_USES
        .iter()
        .all(|(name, _)| study.knob(name).is_some_and(|k| k.usable()));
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
