//! Where the full tier's model extrapolates (#36): the model the full-scale
//! speed–accuracy chart names (half the width at 0.4 T_R) against the full width at the
//! same time step, on the systems of the figures' `full` tier furthest from the chart's
//! (`experiments/model_check.ron`). One knob per system, so that each system gets a
//! verdict of its own from the chart's decision table ([`crate::analysis::speed`]):
//! ΔW/W (and W(70°)/W(0) where a system runs both angles) inside its margin, jams per
//! grain not shown to differ, Holm over the knobs.

use crate::analysis::findings::{Check, Measure};
use crate::analysis::speed::{chosen, knob_table, points_table, ratio_table, KnobVerdict, Study};
use crate::analysis::RunSet;
use crate::engine::geometry::Container;
use crate::math::Real;
use std::fmt::Write as _;

/// The experiment's name in its manifest.
pub const EXPERIMENT: &str = "model_check";

/// The REPORT.md section: what is compared, the points, the decision table, the ratio
/// and the conclusion.
pub fn section(study: &Study, set: &RunSet) -> String {
    let mut r = String::new();
    let _ = writeln!(
        r,
        "## Where the full tier's model extrapolates (run `{}`, tier `{}`)\n",
        set.experiment, set.tier
    );
    let _ = writeln!(
        r,
        "The figures' `full` tier runs the model that the speed–accuracy chart names (half \
         the width, 3000 grains and 30 d, at 0.4 T_R), but the chart tested it on the silo \
         at D = 6.5 d, 0° and 45° only. Here the model runs against the full width at the \
         same 0.4 T_R from the pour on (the reference: the chart's knob dt0.4-own, itself \
         equivalent to its 0.05 T_R reference) on the systems furthest from the chart's, \
         one knob per system, so that each gets its own verdict: the decision table's \
         tests, Holm-adjusted over these knobs. Table: `tables/model_check.csv`.\n"
    );
    points_table(&mut r, study);
    knob_table(&mut r, study);
    if !study.ratios.is_empty() {
        ratio_table(&mut r, study);
    }
    let _ = writeln!(r, "\n{}\n", conclusion(study));
    r
}

/// The measurements of the full tier's model error on the silo that the findings' band
/// rows are read against ([`crate::analysis::findings::model_error`]): the chart's
/// chosen model against the chart's reference, then each knob of this check (half the
/// width against the full width, both at 0.4 T_R); ΔW/W of a knob that runs the silo
/// alone, and every Δ[W(α)/W(0)].
pub fn checks(chart: Option<&Study>, check: &Study) -> Vec<Check> {
    let mut out = vec![];
    let mut add = |study: &Study, variant: &str, against: &str| {
        let silo_only = study
            .points
            .iter()
            .filter(|p| p.variant == variant)
            .all(|p| p.rates.system.container == Container::Silo);
        if let Some(k) = study.knob(variant).filter(|_| silo_only) {
            out.push(Check {
                variant: variant.into(),
                what: format!("ΔW/W of `{variant}` ({against})"),
                measure: Measure::Level,
                delta: k.level,
            });
        }
        for x in study.ratios.iter().filter(|x| x.variant == variant) {
            if let Some(delta) = x.delta {
                out.push(Check {
                    variant: variant.into(),
                    what: format!(
                        "Δ[W({}°)/W(0)] of `{variant}` at D = {} d ({against})",
                        x.angle_deg, x.outlet_d
                    ),
                    measure: Measure::Ratio {
                        outlet_d: x.outlet_d,
                        angle_deg: x.angle_deg,
                    },
                    delta,
                });
            }
        }
    };
    if let Some((chart, model)) = chart.and_then(|c| chosen(c).map(|m| (c, m))) {
        add(
            chart,
            &model.variant,
            "the chart's model against its reference, the paper's scene at 0.05 T_R",
        );
    }
    for k in &check.knobs {
        add(
            check,
            &k.variant,
            "half the width against the full width, both at 0.4 T_R",
        );
    }
    out
}

/// The conclusion in words, from the knobs' verdicts; a knob whose every run jammed
/// (no W to test) says so, and the containers whose findings rest on a knob not shown
/// equivalent are named.
pub fn conclusion(study: &Study) -> String {
    let all_jammed = |variant: &str| {
        let mut mine = study
            .points
            .iter()
            .filter(|p| p.variant == variant)
            .peekable();
        mine.peek().is_some() && mine.all(|p| p.rates.finished == 0 && p.rates.jammed > 0)
    };
    let values: Vec<String> = study
        .knobs
        .iter()
        .map(|k| {
            if all_jammed(&k.variant) {
                let per = |(j, g): (usize, u64)| format!("{j} jams in {g} grains");
                format!(
                    "{}, where every run jammed before its rate window closed (the jams per \
                     grain, {} against the full width's {}: p̃ = {})",
                    k.value,
                    per(k.jams),
                    per(k.reference_jams),
                    crate::analysis::fmt_f(k.adjusted.map_or(Real::NAN, |a| a.jams), 2)
                )
            } else {
                k.value.clone()
            }
        })
        .collect();
    let verdicts: Vec<(&str, KnobVerdict)> = study
        .knobs
        .iter()
        .zip(&values)
        .map(|(k, v)| (v.as_str(), k.verdict))
        .collect();
    // The containers of the knobs not shown equivalent: every finding on a container's
    // rates, ratios or jams uses each of its outlet sizes in the figures' scene.
    let mut containers: Vec<&str> = study
        .knobs
        .iter()
        .filter(|k| !matches!(k.verdict, KnobVerdict::Equivalent | KnobVerdict::Identical))
        .flat_map(|k| study.points.iter().filter(|p| p.variant == k.variant))
        .map(|p| crate::analysis::container_name(p.rates.system.container))
        .collect();
    containers.sort_unstable();
    containers.dedup();
    let mut c = conclusion_of(&verdicts);
    if !containers.is_empty() {
        let _ = write!(
            c,
            " The findings table's rows on the {} W, ratios and jams use every outlet size \
             of the figures' scene, these systems included: their verdicts rest on the model \
             there too.",
            containers
                .iter()
                .map(|c| format!("{c}'s"))
                .collect::<Vec<_>>()
                .join(" and ")
        );
    }
    c
}

/// [`conclusion`] from each knob's value and verdict: the model holds where every
/// knob is *equivalent* (or *identical*); any other verdict, *not testable* included,
/// names its system as not shown.
fn conclusion_of(verdicts: &[(&str, KnobVerdict)]) -> String {
    if verdicts.is_empty() {
        return "No knob of the check has run yet: the model is not tested beyond the chart's \
                systems."
            .into();
    }
    let (held, not): (Vec<_>, Vec<_>) = verdicts
        .iter()
        .partition(|(_, v)| matches!(v, KnobVerdict::Equivalent | KnobVerdict::Identical));
    let words = |x: &[&(&str, KnobVerdict)]| {
        x.iter()
            .map(|(value, v)| format!("{value} ({})", v.word()))
            .collect::<Vec<_>>()
            .join("; ")
    };
    if not.is_empty() {
        return format!(
            "The model is shown equivalent to the full width on every system checked: {}. \
             The full tier's findings on these systems may rest on it.",
            words(&held)
        );
    }
    format!(
        "The model is not shown equivalent to the full width on: {}{}. There the full \
         tier's numbers carry the model's unresolved or measured difference.",
        words(&not),
        if held.is_empty() {
            String::new()
        } else {
            format!(" (it is on: {})", words(&held))
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every knob equivalent: the model holds; one short of that (unresolved, or not
    /// testable) names that system and the others apart; none run: not tested.
    #[test]
    fn the_conclusion_holds_only_where_every_knob_is_equivalent() {
        let all = conclusion_of(&[
            ("a", KnobVerdict::Equivalent),
            ("b", KnobVerdict::Identical),
        ]);
        assert!(all.starts_with("The model is shown equivalent"), "{all}");
        let one = conclusion_of(&[
            ("a", KnobVerdict::Equivalent),
            ("b", KnobVerdict::Unresolved),
        ]);
        assert!(
            one.contains("not shown equivalent to the full width on: b (not resolved at this n) (it is on: a (equivalent))"),
            "{one}"
        );
        let untested = conclusion_of(&[("a", KnobVerdict::NotTestable)]);
        assert!(
            untested.contains("on: a (not testable at this n)."),
            "{untested}"
        );
        assert!(conclusion_of(&[]).starts_with("No knob"));
    }
}
