//! The scale study's findings in words: per reduced scene, the verdicts counted, its
//! joint bias, and what the measured scatter lets a difference of W resolve.

use super::bias::bias;
use super::scenes::{short_name, Scene, SceneSystem, RATIO_MARGIN, W_MARGIN};
use crate::analysis::stats::Estimate;
use crate::analysis::{fmt_f, p_is};
use crate::math::Real;
use crate::record::Record;
use std::fmt::Write;

/// The findings in words: per reduced scene, how many comparisons are equivalent,
/// different, unresolved or not testable (not independent tests: they share the paper
/// scene's packings), and the scene's bias over all systems, tested jointly.
pub fn findings(records: &[Record], scenes: &[Scene]) -> String {
    let mut md = String::from("What the comparisons show, scene by scene:\n\n");
    for sc in &scenes[1..] {
        scene_lines(&mut md, records, sc);
    }
    resolution_lines(&mut md, scenes);
    let _ = writeln!(
        md,
        "\nA scene is confirmed for a finding only where its comparison is equivalent; \
         \"not testable\" and \"not resolved\" say that the full-scale runs so far cannot \
         decide, not that the reduced scene holds."
    );
    md
}

/// One reduced scene's line: its comparisons counted by verdict (W and W(α)/W(0)), and
/// its bias over all systems, jointly, where [`bias`] can estimate it.
fn scene_lines(md: &mut String, records: &[Record], sc: &Scene) {
    let count = |pick: &dyn Fn(&SceneSystem) -> Option<(Estimate, Real)>| {
        let mut n = [0usize; 4];
        for s in &sc.systems {
            if let Some((e, m)) = pick(s) {
                n[e.equivalence(m) as usize] += 1;
            }
        }
        n
    };
    let w = count(&|s| s.w_vs_paper.map(|e| (e, W_MARGIN)));
    let r = count(&|s| s.ratio_vs_paper.map(|e| (e, RATIO_MARGIN)));
    let say = |n: [usize; 4]| {
        format!(
            "{} equivalent, {} different, {} not resolved, {} not testable",
            n[0], n[1], n[2], n[3]
        )
    };
    let _ = writeln!(
        md,
        "- **{}** ({} grains): W {}; W(α)/W(0) {}.",
        sc.name(),
        sc.grains,
        say(w),
        say(r)
    );
    let Some(b) = sc.variant.as_deref().and_then(|v| bias(records, v)) else {
        return;
    };
    let e = b.estimate;
    let (h95, h90) = (e.half_width(0.95), e.half_width(0.90));
    let p = crate::analysis::stats::p_two_sided(e);
    let _ = writeln!(
        md,
        "  - Its bias over all systems, jointly: the mean of W/W_paper − 1 over {} \
         systems{} is {}% (95% interval {} – {}%; jackknife over {} + {} replicas, the \
         independent packings, {} df): {}{}.",
        b.systems.len(),
        if b.left_out.is_empty() {
            String::new()
        } else {
            format!(
                " ({} left out: fewer than two runs with a rate in a scene)",
                b.left_out
                    .iter()
                    .map(short_name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        },
        fmt_f(100.0 * e.value, 2),
        fmt_f(100.0 * (e.value - h95), 2),
        fmt_f(100.0 * (e.value + h95), 2),
        b.replicas.0,
        b.replicas.1,
        fmt_f(e.df, 1),
        if p < 0.05 {
            format!("different from 0 ({})", p_is(p))
        } else {
            format!("not shown to differ from 0 ({})", p_is(p))
        },
        if e.value.abs() + h90 < W_MARGIN {
            format!(
                "; its 90% interval ({} – {}%) lies inside ±{:.0}%",
                fmt_f(100.0 * (e.value - h90), 2),
                fmt_f(100.0 * (e.value + h90), 2),
                W_MARGIN * 100.0
            )
        } else {
            format!(
                "; its 90% interval ({} – {}%) is not inside ±{:.0}%",
                fmt_f(100.0 * (e.value - h90), 2),
                fmt_f(100.0 * (e.value + h90), 2),
                W_MARGIN * 100.0
            )
        }
    );
}

/// Resolution: what the measured scatter lets a difference of W resolve (the pooled
/// scatter as a planning value, its df counting packings), per reduced scene.
fn resolution_lines(md: &mut String, scenes: &[Scene]) {
    let sd = |sc: &Scene| (sc.pooling.rel_sd, sc.pooling.df);
    let (sp, dfp) = sd(&scenes[0]);
    for sc in &scenes[1..] {
        let (sq, dfq) = sd(sc);
        if !(sp.is_finite() && sq.is_finite()) {
            let _ = writeln!(
                md,
                "- Resolution of **{}**: no scatter estimate yet (paper scene: {}; this \
                 scene: {}): it needs two finished runs of one system in each.",
                sc.name(),
                if sp.is_finite() { "some" } else { "none" },
                if sq.is_finite() { "some" } else { "none" },
            );
            continue;
        }
        // Planning values (normal quantile, the measured relative scatters).
        let h = |np: Real, nq: Real| 1.645 * (sp * sp / np + sq * sq / nq).sqrt();
        let need = (1..=400).find(|&n| h(n as Real, 8.0 * n as Real) < W_MARGIN);
        // The finished runs per system now (medians), for the half-width at this n.
        let median = |sc: &Scene| {
            let mut n: Vec<usize> = sc.systems.iter().map(|s| s.rates.rates.len()).collect();
            n.sort_unstable();
            n.get(n.len() / 2).copied().unwrap_or(0).max(1) as Real
        };
        let (np, nq) = (median(&scenes[0]), median(sc));
        let _ = writeln!(
            md,
            "- Resolution of **{}**: relative scatter of one run {:.1}% in the paper scene \
             ({dfp} df), {:.1}% in this one ({dfq} df); the 90% half-width of a W \
             difference is about {:.1}% at the finished runs now ({np} + {nq} per system, \
             medians), {:.1}% at 4 + 4, {:.1}% at 4 + 32 (equivalence then needs the \
             difference itself within ±3% less that); resolving ±{:.0}% needs {}{}.",
            sc.name(),
            sp * 100.0,
            sq * 100.0,
            h(np, nq) * 100.0,
            h(4.0, 4.0) * 100.0,
            h(4.0, 32.0) * 100.0,
            W_MARGIN * 100.0,
            match need {
                Some(n) => format!(
                    "about {n} full-scale and {} reduced runs per system (8 reduced per \
                     full-scale one: they are ~{}× cheaper)",
                    8 * n,
                    (scenes[0].grain_steps as Real
                        / scenes[0].realisations.max(1) as Real
                        / (sc.grain_steps as Real / sc.realisations.max(1) as Real))
                        .round()
                ),
                None => "more than 400 full-scale runs per system".into(),
            },
            if dfp.min(dfq) < 5 {
                " (a rough planning value: a scatter from fewer than 5 df is itself uncertain by a factor of 2 or more)"
            } else {
                ""
            }
        );
    }
}
