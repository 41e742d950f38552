//! The jam finding and the Jams section of REPORT.md, from one set of numbers.

use crate::analysis::findings::Row;
use crate::analysis::jams::{
    clopper_pearson, discharged, Hazard, PAPER_FRACTION, PAPER_GRAINS, STARTUP_GRAINS,
};
use crate::analysis::{distinct, fmt_f, fmt_p, p_is, per_10k};
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;
use std::fmt::Write as _;

/// The jam finding and the Jams section from the same numbers: the runs of the Figs.
/// 4–5 scene only (a scene's jams are its own), the fraction per outlet, the hazard
/// along the discharge and its tests against a constant rate, and why this tier cannot
/// test the paper's fraction of 5000-grain discharges.
pub(super) fn jam_report(scene: &[Record]) -> (Row, String) {
    let done: Vec<&Record> = scene
        .iter()
        .filter(|r| matches!(r.outcome, Outcome::Finished | Outcome::Jammed))
        .collect();
    let small: Vec<&Record> = done.iter().copied().filter(|r| r.outlet_d <= 6.0).collect();
    let h = Hazard::of(small.iter().copied());
    let (k, n) = (jammed(&small), small.len() as u64);
    let (lo, hi) = clopper_pearson(k, n.max(1), 0.95);
    let mut lengths: Vec<u32> = done
        .iter()
        .filter(|r| r.outcome == Outcome::Finished)
        .map(|r| discharged(r))
        .collect();
    lengths.sort_unstable();
    let length = lengths.get(lengths.len() / 2).copied().unwrap_or(0);
    let latest = small
        .iter()
        .filter(|r| r.outcome == Outcome::Jammed)
        .map(|r| discharged(r))
        .max()
        .unwrap_or(0);
    let changes = h.changes();
    let hazard_words = format!(
        "the rate per grain {} along the discharge (start-up/later likelihood ratio {}, \
         Weibull k = {} [{}, {}] against k = 1, {}; both tests together, Bonferroni: {})",
        if changes < 0.05 {
            "is not constant: it falls"
        } else {
            "is not shown to change"
        },
        p_is(h.piecewise_test.1),
        fmt_f(h.shape.0, 2),
        fmt_f(h.shape.1, 2),
        fmt_f(h.shape.2, 2),
        p_is(h.weibull_test.1),
        p_is(changes)
    );
    let why = format!(
        "its discharges are {length} grains (median), the paper's \
         {PAPER_GRAINS:.0}, so its fraction needs a model of the hazard over 10 times \
         further than observed, and {hazard_words}; the paper's scene is compared directly \
         in the scale study (`results/scale/REPORT.md`, Jams)"
    );
    let row = Row {
        finding: "jam fraction, D ≤ 6 d".into(),
        paper: format!(
            "≈ {:.0}% of {PAPER_GRAINS:.0}-grain discharges",
            PAPER_FRACTION * 100.0
        ),
        ours: format!(
            "{k} of {n} discharges of ≈ {length} grains jammed ({}%, {} – {}%); the last at \
             {latest} grains",
            fmt_f(100.0 * k as Real / n.max(1) as Real, 0),
            fmt_f(100.0 * lo, 0),
            fmt_f(100.0 * hi, 0)
        ),
        test: "the paper's fraction, of discharges of the paper's length".into(),
        power: crate::analysis::findings::Power::Text("—".into()),
        evidence: None,
        why: why.clone(),
    };
    let mut r = String::new();
    if done.is_empty() {
        return (row, r);
    }
    outlet_table(&mut r, &done);
    let _ = writeln!(
        r,
        "\nFor D ≤ 6 d together: {k} jams in {n} realisations, {} grains at risk; constant \
         λ = {} per 10⁴ grains; λ₁ = {} over the first {STARTUP_GRAINS} grains ({} jams), \
         λ₂ = {} after ({} jams); the last jam came at {latest} grains of discharges of \
         {length}: {hazard_words}.\n",
        fmt_f(h.exposure, 0),
        per_10k(h.constant),
        per_10k((h.startup.1, h.startup.2, h.startup.3)),
        h.startup.0,
        per_10k((h.later.1, h.later.2, h.later.3)),
        h.later.0,
    );
    let _ = writeln!(
        r,
        "The paper's ≈ {:.0}% of {PAPER_GRAINS:.0}-grain discharges: **{}** in this tier: \
         {why}. No \
         prediction for {PAPER_GRAINS:.0} grains is made from these runs.",
        PAPER_FRACTION * 100.0,
        crate::analysis::stats::Verdict::NotTestable.word()
    );
    (row, r)
}

/// The jammed realisations among `v`.
fn jammed(v: &[&Record]) -> u64 {
    v.iter().filter(|r| r.outcome == Outcome::Jammed).count() as u64
}

/// The Jams section's heading, what it counts, and its table: per outlet the fraction,
/// the start-up and later jams, the hazard and its tests against a constant rate.
fn outlet_table(r: &mut String, done: &[&Record]) {
    // The scene, from the records themselves (each tier pours its own count).
    let counts = |f: fn(&Record) -> u32| {
        let mut v: Vec<u32> = done.iter().map(|r| f(r)).collect();
        v.sort_unstable();
        v.dedup();
        v.iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(" or ")
    };
    let _ = writeln!(r, "\n## Jams against outlet size\n");
    let _ = writeln!(
        r,
        "Every finished or jammed realisation of the Figs. 4–5 scene's runs ({} grains \
         poured, end count {}; the speed–accuracy runs are another scene, with their own \
         section), variants left out, each realisation once. Fractions with Clopper–Pearson \
         95% intervals; start-up jams are those before {STARTUP_GRAINS} grains had left. \
         The hazard (`analysis::jams::Hazard`) is the rate per grain at risk: constant \
         (Garwood 95%), split at {STARTUP_GRAINS} grains (λ₁ before, λ₂ after), and \
         Weibull of shape k (k < 1: a rate that falls along the discharge; 95% \
         profile-likelihood interval), each tested against the constant rate by \
         likelihood ratio (χ², 1 df). Per outlet, so that a mixture of outlets with \
         different rates does not make a falling hazard by itself.\n",
        counts(|r| r.grains),
        counts(|r| r.end_count)
    );
    let _ = writeln!(
        r,
        "| D (d) | realisations | jammed | fraction | start-up / later jams | grains at risk | λ (per 10⁴ grains) | λ₁ / λ₂ (per 10⁴ grains) | LR p | Weibull k | LR p |"
    );
    let _ = writeln!(
        r,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for d in distinct(done.iter().map(|r| r.outlet_d)) {
        let mine: Vec<&Record> = done.iter().copied().filter(|r| r.outlet_d == d).collect();
        let hd = Hazard::of(mine.iter().copied());
        let j = jammed(&mine);
        let (lo, hi) = clopper_pearson(j, mine.len() as u64, 0.95);
        let _ = writeln!(
            r,
            "| {d} | {} | {j} | {}% [{}, {}] | {} / {} | {} | {} | {} / {} | {} | {} | {} |",
            mine.len(),
            fmt_f(100.0 * j as Real / mine.len() as Real, 0),
            fmt_f(100.0 * lo, 0),
            fmt_f(100.0 * hi, 0),
            hd.startup.0,
            hd.later.0,
            fmt_f(hd.exposure, 0),
            per_10k(hd.constant),
            fmt_f(hd.startup.1 * 1e4, 1),
            fmt_f(hd.later.1 * 1e4, 2),
            fmt_p(hd.piecewise_test.1),
            fmt_f(hd.shape.0, 2),
            fmt_p(hd.weibull_test.1)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One verdict in both places: the jam row of the findings table and the Jams
    /// section's conclusion come from one function and say the same.
    #[test]
    fn the_jam_row_and_section_agree() {
        let rec = |jammed: bool, out: u32, d: Real| -> Record {
            serde_json::from_value(serde_json::json!({
                "format": "t", "engine_version": "t", "spec_sha256": "t", "container": "silo",
                "outlet_d": d, "angle_deg": 0.0, "replica": 0, "seed": 0, "grains": 600,
                "grain_volume": 1.0, "end_count": 100, "dt": 1.0,
                "outcome": if jammed { "jammed" } else { "finished" },
                "error": null, "settling": null, "steps": 0, "grain_steps": 0,
                "discharge_time": 0.0, "remaining": [[0.0, 600], [1.0, 600 - out]],
                "rate": null, "profiles": null, "frames": 0, "frames_sha256": null,
                "final_state_hash": null, "trajectory": null
            }))
            .unwrap()
        };
        let mut scene: Vec<Record> = (0..60).map(|_| rec(false, 500, 5.0)).collect();
        scene.extend([4, 9, 12, 40, 150].map(|g| rec(true, g, 5.0)));
        scene.extend((0..30).map(|_| rec(false, 500, 7.0)));
        let (row, section) = jam_report(&scene);
        assert!(row.evidence.is_none());
        assert!(
            row.why.starts_with("its discharges are 500 grains"),
            "{}",
            row.why
        );
        assert!(section.contains(&row.why), "{section}");
        assert!(section.contains("**not testable**"));
        assert!(row.ours.starts_with("5 of 65 discharges"), "{}", row.ours);
        assert!(
            !section.contains("5000 grains:"),
            "no prediction for the paper's length"
        );
    }
}
