//! The speed–accuracy section of REPORT.md: the chart, the table in words, the
//! conclusion.

use super::paired::paired_tables;
use super::point::{verdict, Point};
use super::study::{SharedPackings, Study, W_MARGIN};
use crate::analysis::stats::Equivalence;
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
         more than once are named by their values (not those at the reference's cost). \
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

/// One row per system and variant: W, ΔW/W, jams, verdict, cost.
fn points_table(r: &mut String, study: &Study) {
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
    use crate::analysis::fmt_f;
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
fn quick_uses(r: &mut String, variants: &[&Point]) {
    use crate::analysis::fmt_f;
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
