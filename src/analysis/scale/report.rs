//! The scale study's table and REPORT section: each system per scene against the paper
//! scene, the scatter per scene, the jams.

use super::findings::findings;
use super::scenes::{short_name, Scene, RATIO_MARGIN, W_MARGIN};
use crate::analysis::stats::Estimate;
use crate::analysis::{container_name, fmt_e, fmt_f, fmt_p, p_is, per_10k, System};
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;
use std::fmt::Write;

/// An estimate and its 95% half-width, each written by `f`: "x ± h", "x (no error)".
fn interval(e: Option<Estimate>, f: impl Fn(Real) -> String) -> String {
    match e {
        Some(e) if e.value.is_finite() => {
            let h = e.half_width(0.95);
            if h.is_finite() {
                format!("{} ± {}", f(e.value), f(h))
            } else {
                format!("{} (no error)", f(e.value))
            }
        }
        _ => "—".into(),
    }
}

/// `tables/scale.csv`: one row per scene and system.
pub fn table(scenes: &[Scene]) -> String {
    let mut csv = String::from(
        "scene,grains,container,outlet_d,angle_deg,realisations,finished,jammed,\
         rate_mean_m3_s,rate_ci95_m3_s,rate_mean_grains_s,rate_ci95_grains_s,rate_df,\
         ratio_to_flat,ratio_ci95,\
         rate_rel_diff_vs_paper,rate_rel_diff_ci90,rate_verdict,\
         ratio_diff_vs_paper,ratio_diff_ci90,ratio_verdict,scatter,ratio_pairs\n",
    );
    let v = |e: Option<Estimate>| e.map_or(Real::NAN, |e| e.value);
    let h = |e: Option<Estimate>, l: Real| e.map_or(Real::NAN, |e| e.half_width(l));
    let word = |e: Option<Estimate>, m: Real| e.map_or("", |e| e.equivalence(m).word());
    for sc in scenes {
        for s in &sc.systems {
            let r = &s.rates;
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                sc.name(),
                sc.grains,
                container_name(r.system.container),
                r.system.outlet_d,
                r.system.angle_deg,
                r.realisations,
                r.finished,
                r.jammed,
                fmt_e(r.mean),
                fmt_e(s.w.half_width(0.95)),
                fmt_f(r.grains_per_s(r.mean), 1),
                fmt_f(r.grains_per_s(s.w.half_width(0.95)), 1),
                r.df,
                fmt_f(v(s.ratio), 4),
                fmt_f(h(s.ratio, 0.95), 4),
                fmt_f(v(s.w_vs_paper), 4),
                fmt_f(h(s.w_vs_paper, 0.90), 4),
                word(s.w_vs_paper, W_MARGIN),
                fmt_f(v(s.ratio_vs_paper), 4),
                fmt_f(h(s.ratio_vs_paper, 0.90), 4),
                word(s.ratio_vs_paper, RATIO_MARGIN),
                if sc.pooling.pooled { "pooled" } else { "own" },
                s.ratio_pairs.map_or(String::new(), |p| p.0.to_string()),
            );
        }
    }
    csv
}

/// The REPORT section: what each reduced scene shows against the paper scene.
/// `planned`: realisations the tier plans, when known.
pub fn report(records: &[Record], scenes: &[Scene], planned: Option<usize>) -> String {
    let mut md = String::new();
    let done: u64 = scenes.iter().map(|s| s.realisations).sum();
    let _ = writeln!(
        md,
        "## Scale: the reduced scenes against the paper's scene\n"
    );
    let _ = writeln!(
        md,
        "Records of `experiments/scale.ron`, tier `paper`: {done} realisations{}. \
         Every silo system of one replica of a scene starts from one settled packing \
         (one seed; the closed silo is one box), a hopper from its own (its box depends \
         on α), and each scene settles its own (another box): runs that share a packing \
         are compared within it, and counted as one.\n\n\
         - **W** ± its 95% t interval: the scatter between runs pooled over the scene's \
         systems where Bartlett's test of equal relative scatter does not reject it (5%), \
         its degrees of freedom counting packings, not runs; else each system's own \
         scatter (n − 1 df; no interval from one run). The test and the choice, per scene, \
         are below the table.\n\
         - **W(α)/W(0)** against the flat silo of the same D in the same scene, ± 95%: for \
         a silo system the mean over replicas of the ratio within each packing (paired t \
         interval over the pairs, their count in brackets; a replica whose partner jammed \
         is dropped); for a hopper, independent means (delta method, Welch df).\n\
         - **vs paper**: a reduced scene is **equivalent** to the paper scene when the 90% \
         interval of the difference lies inside ±{:.0}% of W (±{} on the ratio): two \
         one-sided tests at 5%; **different** when the 95% interval excludes 0; otherwise \
         **not resolved at this n**; **not testable** when a side has no error. The scenes \
         are independent; the systems of one scene are not (they share the paper scene's \
         packings), so each row is a separate question, not a count of independent \
         tests: the scene's bias over all systems is tested jointly below.\n",
        match planned {
            Some(p) if p as u64 > done => format!(" of the {p} planned (the run is unfinished)"),
            Some(p) => format!(" (all {p} planned)"),
            None => String::new(),
        },
        W_MARGIN * 100.0,
        RATIO_MARGIN,
    );
    system_rows(&mut md, scenes);
    scatter_lines(&mut md, scenes);
    md.push_str(&jam_section(records, scenes));
    let _ = writeln!(md, "\n{}", findings(records, scenes));
    md
}

/// The table: each system in each scene, W, W(α)/W(0) and both against the paper scene.
fn system_rows(md: &mut String, scenes: &[Scene]) {
    let _ = writeln!(
        md,
        "| system | scene | grains | runs (jammed) | W (m³/s) | W (grains/s) | W(α)/W(0) | W vs paper | ratio vs paper |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let mut systems: Vec<System> = vec![];
    for sc in scenes {
        for s in &sc.systems {
            if !systems.contains(&s.rates.system) {
                systems.push(s.rates.system);
            }
        }
    }
    for sys in &systems {
        for sc in scenes {
            let Some(s) = sc.systems.iter().find(|s| s.rates.system == *sys) else {
                continue;
            };
            // Differences with their 90% interval: the one the equivalence test uses.
            let vs = |e: Option<Estimate>, m: Real, scale: Real, p: usize, unit: &str| match e {
                Some(e) if e.value.is_finite() => {
                    let h = e.half_width(0.90);
                    let h = if h.is_finite() {
                        format!(" ± {}{unit}", fmt_f(h * scale, p))
                    } else {
                        String::new()
                    };
                    format!(
                        "{:+.p$}{unit}{h}: {}",
                        e.value * scale,
                        e.equivalence(m).word()
                    )
                }
                _ => "—".into(),
            };
            let ratio = match (s.ratio, s.ratio_pairs) {
                (Some(_), Some((n, _))) => format!(
                    "{} ({n} pair{})",
                    interval(s.ratio, |x| fmt_f(x, 3)),
                    if n == 1 { "" } else { "s" }
                ),
                _ => interval(s.ratio, |x| fmt_f(x, 3)),
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} ({}) | {} | {} | {ratio} | {} | {} |",
                sys.name(),
                sc.name(),
                sc.grains,
                s.rates.realisations,
                s.rates.jammed,
                interval(Some(s.w), fmt_e),
                interval(Some(s.w), |x| fmt_f(s.rates.grains_per_s(x), 1)),
                vs(s.w_vs_paper, W_MARGIN, 100.0, 1, "%"),
                vs(s.ratio_vs_paper, RATIO_MARGIN, 1.0, 3, ""),
            );
        }
    }
}

/// Per scene, how its scatter between runs is estimated: Bartlett's test, each system's
/// own scatter and the pooled one with its degrees of freedom.
fn scatter_lines(md: &mut String, scenes: &[Scene]) {
    let _ = writeln!(md, "\nScatter between runs, per scene:\n");
    for sc in scenes {
        let p = &sc.pooling;
        let test = match p.bartlett {
            Some((t, df, pv)) => format!(
                "Bartlett's test of equal relative scatter over its systems T = {} ({df} df), {}",
                fmt_f(t, 2),
                p_is(pv)
            ),
            None => {
                "no test of equal scatter (fewer than two systems with two or more runs)".into()
            }
        };
        let own: Vec<String> = sc
            .systems
            .iter()
            .filter(|s| s.rates.rates.len() >= 2)
            .map(|s| {
                let n = s.rates.rates.len() as Real;
                format!(
                    "{} {}%",
                    short_name(&s.rates.system),
                    fmt_f(100.0 * s.rates.se_own * n.sqrt() / s.rates.mean, 1)
                )
            })
            .collect();
        let _ =
            writeln!(
            md,
            "- **{}**: {test}: {}. Each system's own scatter of one run: {}. Pooled: {}% of W, \
             {} df counting its {} packings ({} counting runs).",
            sc.name(),
            if p.pooled {
                "pooled"
            } else {
                "rejected, so each system uses its own"
            },
            if own.is_empty() { "—".into() } else { own.join(", ") },
            fmt_f(100.0 * p.rel_sd, 1),
            p.df,
            p.packings,
            p.df_runs,
        );
    }
}

/// The jams of each scene: the hazard per grain and its tests against a constant
/// rate, and the one comparison with the paper's ≈ 25% that needs no model: the
/// paper scene's own discharges, which are the paper's length.
fn jam_section(records: &[Record], scenes: &[Scene]) -> String {
    use crate::analysis::jams::{
        fraction_test, PAPER_FRACTION, PAPER_FRACTION_MARGIN, PAPER_GRAINS, STARTUP_GRAINS,
    };
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\nJams per scene, over every system (`analysis::jams::Hazard`): the rate per grain \
         discharged, constant (Garwood 95%), and as it changes along the discharge: λ₁ over \
         the first {STARTUP_GRAINS} grains, λ₂ after, and a Weibull hazard of shape k (k < 1: \
         a rate that falls as the discharge goes on; 95% profile-likelihood interval), each \
         tested against the constant rate by likelihood ratio (χ², 1 df). Scenes are not \
         pooled. No scene's runs are used to predict another length of discharge: a rate \
         that changes along the discharge, or a discharge shorter than the paper's, does \
         not say what {PAPER_GRAINS:.0} grains would do.\n"
    );
    let _ = writeln!(
        md,
        "| scene | grains | runs | jammed | grains at risk | λ (per 10⁴ grains) | start-up: jams, λ₁ | later: jams, λ₂ | LR test, p | Weibull k | LR test, p |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for sc in scenes {
        let h = &sc.hazard;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {}, {} | {}, {} | {} | {} [{}, {}] | {} |",
            sc.name(),
            sc.grains,
            h.runs,
            h.jams,
            fmt_f(h.exposure, 0),
            per_10k(h.constant),
            h.startup.0,
            per_10k((h.startup.1, h.startup.2, h.startup.3)),
            h.later.0,
            per_10k((h.later.1, h.later.2, h.later.3)),
            fmt_p(h.piecewise_test.1),
            fmt_f(h.shape.0, 2),
            fmt_f(h.shape.1, 2),
            fmt_f(h.shape.2, 2),
            fmt_p(h.weibull_test.1),
        );
    }
    // The paper's fraction against the paper scene's own discharges, D ≤ 6 d.
    let full: Vec<&Record> = records
        .iter()
        .filter(|r| {
            r.variant.is_none()
                && r.outlet_d <= 6.0
                && matches!(r.outcome, Outcome::Finished | Outcome::Jammed)
        })
        .collect();
    let k = full.iter().filter(|r| r.outcome == Outcome::Jammed).count() as u64;
    if let Some((f, ev)) =
        fraction_test(k, full.len() as u64, PAPER_FRACTION, PAPER_FRACTION_MARGIN)
    {
        let _ = writeln!(
            md,
            "\n**Jam fraction against the paper's** (≈ {:.0}% of its {PAPER_GRAINS:.0}-grain \
             discharges for D ≤ 6 d, pooled over its 15 angles and both containers): the paper \
             scene's discharges are the paper's own length, so they compare directly. {k} of \
             {} jammed ({}%, Clopper–Pearson 95% interval {} – {}%), over this study's \
             systems (D = 5–6 d; the flat silo at α = 0, which jams most, is {} of the {} \
             runs, against 2 of the paper's 30 systems per outlet). Tests: *reproduced* when \
             the 95% interval lies inside {:.0}% ± {:.0} points (two one-sided exact tests, \
             {}), *contradicted* when the exact two-sided binomial test rejects {:.0}% \
             ({}): **{}**.",
            PAPER_FRACTION * 100.0,
            full.len(),
            fmt_f(100.0 * f.0, 0),
            fmt_f(100.0 * f.1, 0),
            fmt_f(100.0 * f.2, 0),
            full.iter().filter(|r| r.angle_deg == 0.0).count(),
            full.len(),
            PAPER_FRACTION * 100.0,
            PAPER_FRACTION_MARGIN * 100.0,
            p_is(ev.for_claim),
            PAPER_FRACTION * 100.0,
            p_is(ev.against),
            ev.verdict(crate::analysis::stats::FAMILY_ALPHA).word()
        );
    }
    md
}
