//! The speed–accuracy section's tables where the tier pairs its variants or shares
//! packings.

use super::decision::jam_rate;
use super::point::Point;
use super::ratios::RATIO_MARGIN;
use super::study::{chosen, Study, W_MARGIN};
use crate::analysis::{container_name, fmt_f, RunSet};
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;
use std::fmt::Write as _;

/// Where the tier pairs its variants or shares packings: the paired comparisons of W,
/// the ratios W(α)/W(0), the jams per grain and the model the chart justifies.
pub(super) fn paired_tables(r: &mut String, study: &Study, set: &RunSet) {
    let paired: Vec<&Point> = study.points.iter().filter(|p| p.paired.is_some()).collect();
    if !paired.is_empty() {
        paired_w_table(r, &paired);
    }
    let independent: Vec<&Point> = study
        .points
        .iter()
        .filter(|p| p.variant != "reference" && p.paired.is_none() && !p.identical)
        .collect();
    if !paired.is_empty() && !independent.is_empty() {
        independent_sizes(r, &independent);
    }
    if !study.ratios.is_empty() {
        ratio_table(r, study);
    }
    if paired.is_empty() {
        return;
    }
    jam_table(r, study, set);
    stops(r, study, set);
    chosen_model(r, study);
}

/// The paired comparisons of W, system by system: per paired point, ΔW/W over its pairs
/// with the paired t interval and the partners' correlation. Descriptive: the verdict
/// is the knob's, over all of its systems (the decision table).
fn paired_w_table(r: &mut String, paired: &[&Point]) {
    let _ = writeln!(
        r,
        "\n### Paired comparisons of W, system by system\n\n\
         A paired variant discharges from the very packing its reference replica \
         discharged from (the record's `packing_sha256`; a softer material is settled \
         again from it first, its `resettling`), so ΔW/W is taken pair by pair \
         (W_variant/W_reference − 1) and its interval is the paired t interval over the \
         pairs (n − 1 degrees of freedom); a pair whose partner jammed or failed is \
         dropped and counted. r is the correlation between partners: pairing leaves \
         1 − r of the independent variance. These rows describe each system on its own and \
         carry no verdict (their intervals are not adjusted for the other tests): a knob's \
         verdict comes from all of its systems at once, in the decision table above.\n"
    );
    let _ = writeln!(
        r,
        "| system | variant | pairs (dropped) | ΔW/W | 90% interval | half-width | r |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- | --- | --- | --- |");
    for p in paired {
        let q = p.paired.as_ref().expect("paired");
        let e = q.estimate;
        let h = e.half_width(0.90);
        let s = p.rates.system;
        let _ = writeln!(
            r,
            "| {} D = {} α = {}° | {} | {} ({}) | {}% | [{}, {}]% | {}% | {} |",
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
        );
    }
}

/// For the independent variants, the realisations per side a ±1.5% half-width needs at
/// the pooled scatter of one run's W.
fn independent_sizes(r: &mut String, independent: &[&Point]) {
    let _ = writeln!(
        r,
        "\nIndependent variants (scenes of their own, compared as two independent means): \
         the realisations per side that would give a 90% half-width of ±1.5% at the \
         pooled scatter of one run's W (s):\n"
    );
    for p in independent {
        let s = p.rates.rel_sd;
        let n = (2..=10_000).find(|&n| {
            crate::analysis::stats::t_quantile(0.95, (2 * n - 2) as Real)
                * s
                * (2.0 / n as Real).sqrt()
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

/// The silo's W(α)/W(0) per variant against the reference's, with its verdict.
pub(crate) fn ratio_table(r: &mut String, study: &Study) {
    let _ = writeln!(
        r,
        "\n### W(α)/W(0) of the silo\n\n\
         Both angles of a replica discharge from one packing, so the ratio is taken per \
         replica and averaged (± its standard error over replicas). Δ is against the \
         reference's ratio: paired replica by replica for a paired variant, else the \
         difference of the two means (Welch). *Equivalent*: the 90% interval of Δ inside \
         ±{} (a choice: what ±{}% on each rate gives a ratio near 1.2). The verdict here is \
         this row's own test, unadjusted; a knob's verdict combines it with its ΔW/W in the \
         decision table.\n",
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
            match q.delta {
                None => "reference",
                Some(d) if !super::decision::enough(&d) => "not testable at this n",
                Some(_) => q.equivalence().word(),
            }
        );
    }
}

/// Jams per grain discharged, per point, with the exact 95% interval.
fn jam_table(r: &mut String, study: &Study, set: &RunSet) {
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
            .filter(|r| r.variant.as_deref() == name && crate::analysis::System::of(r) == s)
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
}

/// The model the chart justifies ([`chosen`]), and its cost against the default 0.1 T_R.
fn chosen_model(r: &mut String, study: &Study) {
    let _ = writeln!(r, "\n### The model this chart justifies\n");
    match chosen(study) {
        Some(k) => {
            let _ = writeln!(
                r,
                "`{}` ({}): equivalent in the decision table (ΔW/W over its systems within \
                 ±{}%, W(α)/W(0) within ±{} wherever measured, Holm-adjusted over the knobs; \
                 its jams per grain not shown to differ, which at these counts is a weak \
                 check, not a proof of the same jam rate); its cost per discharge is × {} \
                 the reference's.",
                k.variant,
                k.value,
                fmt_f(100.0 * W_MARGIN, 0),
                fmt_f(RATIO_MARGIN, 2),
                fmt_f(k.cost_ratio, 3)
            );
            paired_scope(r, study, k);
            if k.variant == "p-dt0.1" {
                let _ = writeln!(
                    r,
                    "That is the paper's scene at the default 0.1 T_R itself: the 0.05 T_R \
                     reference's extra cost is not needed, and nothing cheaper is justified \
                     yet. At this system's cost per discharge ({} × 10⁹ grain-steps; smaller \
                     outlets discharge for longer), the paper's 8820 discharges take {} × 10¹² \
                     grain-steps: divide by `make bench-discharge`'s rate for core-hours \
                     (README's Cost section does, on a named machine).",
                    fmt_f(k.cost * 1e-9, 2),
                    fmt_f(8820.0 * k.cost * 1e-12, 1)
                );
            } else if let Some(default) = study.knob("p-dt0.1") {
                let _ = writeln!(
                    r,
                    "Against the paper's scene at the default 0.1 T_R (`p-dt0.1`, cost × {}), it \
                     costs × {} per discharge. At this system's cost per discharge ({} × 10⁹ \
                     grain-steps, against {} × 10⁹ at 0.1 T_R; smaller outlets discharge for \
                     longer), the paper's 8820 discharges would take {} × 10¹² grain-steps \
                     against {} × 10¹²: divide by `make bench-discharge`'s rate for core-hours \
                     (README's Cost section does, on a named machine).",
                    fmt_f(default.cost_ratio, 3),
                    fmt_f(k.cost_ratio / default.cost_ratio, 3),
                    fmt_f(k.cost * 1e-9, 2),
                    fmt_f(default.cost * 1e-9, 2),
                    fmt_f(8820.0 * k.cost * 1e-12, 1),
                    fmt_f(8820.0 * default.cost * 1e-12, 1)
                );
            }
        }
        None => {
            let _ = writeln!(
                r,
                "None yet: no knob is shown equivalent in the decision table (ΔW/W over its \
                 systems within ±{}% and W(α)/W(0) within ±{}, Holm-adjusted, jams not shown \
                 to differ). Nothing cheaper than the reference is justified by this chart at \
                 this n.",
                fmt_f(100.0 * W_MARGIN, 0),
                fmt_f(RATIO_MARGIN, 2)
            );
        }
    }
}

/// What a paired model's verdict covers against what its cost charges: it discharged
/// from a packing its reference settled at the reference's time step, but is priced as
/// a run on its own, settled at its own ([`super::study`]'s `model_steps`). The knob that
/// turns the same values from the pour on, unpaired ([`own_of`]), tests that price.
fn paired_scope(r: &mut String, study: &Study, k: &super::decision::Knob) {
    if !k.paired {
        return;
    }
    let own = study
        .variants
        .iter()
        .find(|v| v.name == k.variant)
        .and_then(|v| own_of(v, &study.variants))
        .and_then(|v| study.knob(&v.name));
    let tested = match own {
        Some(o) if !o.level.value.is_finite() => format!(
            "`{}` ({}), the same values from the pour on with packings of its own, is to test \
             that price: *{}* yet.",
            o.variant,
            o.value,
            o.verdict.word()
        ),
        Some(o) => {
            let h = o.level.half_width(0.90);
            format!(
                "`{}` ({}), the same values from the pour on with packings of its own, \
                 tests that price: *{}* (ΔW/W = {}%, 90% [{}, {}]%, cost × {}).",
                o.variant,
                o.value,
                o.verdict.word(),
                fmt_f(100.0 * o.level.value, 2),
                fmt_f(100.0 * (o.level.value - h), 2),
                fmt_f(100.0 * (o.level.value + h), 2),
                fmt_f(o.cost_ratio, 3)
            )
        }
        None => "No knob here settles at its time step, so that part is untested.".into(),
    };
    let _ = writeln!(
        r,
        "It is paired, so its verdict covers the discharge at its values from a packing \
         settled at the reference's time step; its cost charges the settling at the knob's \
         own time step instead, as a run on its own would settle. {tested}"
    );
}

/// The unpaired variant that turns the same values as the paired `v` (overrides,
/// factors, systems; no stop): `v` run from the pour on.
pub(super) fn own_of<'a>(
    v: &crate::manifest::Variant,
    all: &'a [crate::manifest::Variant],
) -> Option<&'a crate::manifest::Variant> {
    all.iter().find(|w| {
        w.paired != Some(true)
            && w.stop_at_window != Some(true)
            && super::decision::same_values(v, w)
    })
}

/// For each variant that stops at the rate window's end, whether its W is, replica by
/// replica and bit for bit, the W of the variant that differs from it only by going on
/// to the end count.
fn stops(r: &mut String, study: &Study, set: &RunSet) {
    use std::fmt::Write as _;
    let all = &study.variants;
    for v in all.iter().filter(|v| v.stop_at_window == Some(true)) {
        let Some(twin) = super::decision::twin_of(v, all) else {
            continue;
        };
        type Run = (
            crate::analysis::System,
            u32,
            Option<crate::analysis::rate::RateFit>,
            Outcome,
        );
        let rates = |name: &str| -> Vec<Run> {
            set.records
                .iter()
                .filter(|q| q.variant.as_deref() == Some(name))
                .map(|q| (crate::analysis::System::of(q), q.replica, q.rate, q.outcome))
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
                    .map(|x| format!("{}%", crate::analysis::fmt_f(100.0 * x, 1)))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
    }
}
