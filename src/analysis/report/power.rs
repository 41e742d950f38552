//! The power section of REPORT.md: how many realisations the tier needs, from the power
//! model of the findings ([`crate::analysis::findings::RateModel`]).

use super::found::Findings;
use crate::analysis::beverloo::Beverloo;
use crate::analysis::findings::{
    band_power, larger_test, rise_ratios, Power, RateModel, Row, PAPER_DK, PAPER_MARGIN,
    POWER_DRAWS, POWER_SEED,
};
use crate::analysis::fmt_f;
use crate::analysis::stats::FAMILY_ALPHA;
use crate::engine::geometry::Container;
use crate::math::Real;
use std::fmt::Write as _;

/// How many realisations this tier needs: for each finding for which the paper gives
/// an effect size, the power at this tier's design and the n per system for 80%.
pub(super) fn power_section(r: &mut String, f: &Findings, rows: &[Row]) {
    let Some(m) = RateModel::of(&f.scene_rates, &f.silo) else {
        return;
    };
    let family = rows.iter().filter(|x| x.evidence.is_some()).count().max(1);
    let strict = FAMILY_ALPHA / family as Real;
    let mut ns: Vec<usize> = m
        .design
        .iter()
        .filter(|x| x.0.container == Container::Silo)
        .map(|x| x.1)
        .collect();
    ns.sort_unstable();
    let n_now = ns.get(ns.len() / 2).copied().unwrap_or(0) as Real;
    let _ = writeln!(r, "## Power of this tier\n");
    let _ = writeln!(
        r,
        "What the tier's realisations per system were chosen for: each finding for which the paper gives an effect size, the probability of a *reproduced* verdict if the paper's effect were true, at the row's own 5% and with its test for the claim at 5%/{family} (what Holm asks of a row of the {family}-row family when no other row rejects: a lower bound on the power in the findings table), and the n per system that gives 80%. For the steps in W, by simulation of the test as the findings table runs it ({} seeded draws, seed {}): every system of the scene ({} systems, {} silo ones with a median of {} runs each) drawn again with its own runs and the measured scatter (s_p = {}% of W per realisation, df = {}), pooled as the analysis pools, the row's test applied; the paper's W from its δk(45°) = 0.5 d and δk(70°) = 0.9 d through Beverloo's law with our k(0) = {} (W ∝ (D − k d)^1.5); n for 80% with every system at n. For δk, the normal approximation of its band test, the 95% interval inside the paper's value ± {}% (the bootstrap fit is too slow to simulate); the findings table gives C̃'s power the same way. The findings table's power column gives the same numbers.\n",
        POWER_DRAWS,
        POWER_SEED,
        m.design.len(),
        ns.len(),
        n_now,
        fmt_f(100.0 * m.sp, 1),
        m.df,
        fmt_f(m.k0, 2),
        fmt_f(100.0 * PAPER_MARGIN, 0)
    );
    let _ = writeln!(
        r,
        "| finding | paper's effect | power (5% / 5%/{family}) | n per system for 80% at 5% (5%/{family}) |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- |");
    dk_rows(r, &f.silo, n_now, strict);
    larger_row(r, f, rows, &m, n_now, strict);
    let _ = writeln!(
        r,
        "\nNot in the table: the monotonic rise when its steps run over angles where the paper gives no δk (the power column says so), the hopper's findings (the paper gives no effect size for the hopper's steps), the jam fraction (not testable in this tier: see Jams), the minimum near 30° (the paper gives no depth) and equal openings (an equivalence margin of ±5%, not an effect: its power is the chance that the 90% interval falls inside the margin if the profiles above 4 d are equal, which needs their between-realisation error well under 3%). Each tier's realisations per system are in its manifest (`experiments/*.ron`, the tier's `realisations`).\n"
    );
}

/// The power rows of δk(45°) and δk(70°) of the silo: the normal approximation of their
/// band test ([`band_power`]), at the median n now and at the n for 80% (errors scaled
/// as 1/√n).
fn dk_rows(r: &mut String, b: &Beverloo, n_now: Real, strict: Real) {
    for (a, paper) in PAPER_DK {
        let Some(e) = b
            .angles
            .iter()
            .position(|&x| x == a)
            .map(|i| b.dk[i].1)
            .filter(|e| e.is_finite() && *e > 0.0 && b.df > 0)
        else {
            continue;
        };
        let power = |n: Real, alpha: Real| {
            band_power(
                e * (n_now / n).sqrt(),
                paper,
                PAPER_MARGIN,
                b.df as Real,
                alpha,
            )
        };
        let n80 = |alpha: Real| {
            (1..=400)
                .find(|&n| power(n as Real, alpha) >= 0.8)
                .map_or("> 400".into(), |n| n.to_string())
        };
        let _ = writeln!(
            r,
            "| δk({a}°), silo: 95% interval inside {paper} ± {}% | {paper} d | {}% / {}% | {} ({}; errors scaled as 1/√n from the median {n_now}) |",
            fmt_f(100.0 * PAPER_MARGIN, 0),
            fmt_f(100.0 * power(n_now, FAMILY_ALPHA), 0),
            fmt_f(100.0 * power(n_now, strict), 0),
            n80(FAMILY_ALPHA),
            n80(strict)
        );
    }
}

/// The power row of "the relative rise is larger for smaller D" (silo), by the findings
/// table's own simulation where it ran one, where its steps are all at 70°.
fn larger_row(
    r: &mut String,
    f: &Findings,
    rows: &[Row],
    m: &RateModel,
    n_now: Real,
    strict: Real,
) {
    let test = larger_test(Container::Silo);
    let (ratios, _) = rise_ratios(&f.scene_rates, Container::Silo);
    if ratios.len() >= 2 && ratios.iter().all(|x| x.1 == 70.0) {
        let outlets: Vec<Real> = ratios.iter().map(|x| x.0).collect();
        // The same draws as the findings table's row.
        let sim = rows
            .iter()
            .find(|x| x.finding == "the relative rise is larger for smaller D, silo")
            .map(|x| x.power.clone())
            .unwrap_or_else(|| Power::Draws(m.simulate(&test, None, POWER_DRAWS, POWER_SEED)));
        let n80 = m
            .n_for_80(&test, FAMILY_ALPHA)
            .map_or("> 400".into(), |n| n.to_string());
        let _ = writeln!(
            r,
            "| the relative rise is larger for smaller D, silo: W(70°)/W(0) falls at each step in D = {} d | {} | {}% / {}% (the product of the steps' powers, as if they were independent: {}% at 5%) | {} (simulated at 5% only) |",
            outlets.iter().map(|o| o.to_string()).collect::<Vec<_>>().join(", "),
            outlets
                .windows(2)
                .map(|p| format!(
                    "{} − {} = {}",
                    fmt_f(m.ratio(p[0]), 3),
                    fmt_f(m.ratio(p[1]), 3),
                    fmt_f(m.ratio(p[0]) - m.ratio(p[1]), 3)
                ))
                .collect::<Vec<_>>()
                .join("; "),
            fmt_f(100.0 * sim.at(FAMILY_ALPHA).unwrap_or(Real::NAN), 0),
            fmt_f(100.0 * sim.at(strict).unwrap_or(Real::NAN), 0),
            fmt_f(100.0 * m.larger_formula(&outlets, n_now), 0),
            n80
        );
    }
}
