//! The findings on the velocity profiles: the minimum near 30° and the equal effective
//! openings of Fig. 8.

use super::table::{Power, Row};
use crate::analysis::distinct;
use crate::analysis::figures::find;
use crate::analysis::fmt_f;
use crate::analysis::profiles::Profile;
use crate::analysis::stats::Estimate;
use crate::engine::geometry::Container;
use crate::math::Real;

/// Seed of the fitted minimum's bootstrap.
const MINIMUM_SEED: u64 = 30;

/// The findings rows on the profiles: a fitted minimum of v_z(x = 0) in L1 against α
/// per outlet with 4 or more angles around 30°, and for each pair of equal effective
/// openings the paper names its L1-and-above claim and its L2 claim.
pub(crate) fn profile_rows(profiles: &[Profile], d: Real) -> Vec<Row> {
    let mut rows = minimum_rows(profiles);
    for (d1, d2) in crate::analysis::figures::EQUAL_PAIRS {
        rows.extend(equal_opening_rows(profiles, d1, d2, d));
    }
    rows
}

/// A row with no power, evidence or reason yet.
fn row(finding: String, paper: &str, ours: String, test: String) -> Row {
    Row {
        finding,
        paper: paper.into(),
        ours,
        test,
        power: Power::Text("—".into()),
        evidence: None,
        why: String::new(),
    }
}

/// The minimum of v_z(x = 0) in L1 near 30°: a row per silo outlet with a fitted
/// minimum, or one row saying why none could be fitted.
fn minimum_rows(profiles: &[Profile]) -> Vec<Row> {
    use crate::analysis::profiles::{fitted_minimum, MINIMUM_DRAWS};
    let mut rows = vec![];
    let min_test = |df: Real| {
        format!(
            "weighted quadratic in α, parametric bootstrap ({MINIMUM_DRAWS} draws, t errors \
             with {df} df); for: 95% interval inside [15°, 45°] and over 95% of draws \
             upward; against: interval misses [20°, 40°]"
        )
    };
    let outlets = distinct(profiles.iter().map(|p| p.system.outlet_d));
    let mut tested = 0;
    for o in outlets {
        let of_o: Vec<&Profile> = profiles
            .iter()
            .filter(|p| p.system.outlet_d == o && p.system.container == Container::Silo)
            .collect();
        let pts: Vec<(Real, Real, Real)> = of_o
            .iter()
            .map(|p| {
                let (v, se) = crate::analysis::figures::at_se(p, 0, true, 0.0);
                (p.system.angle_deg, v, se)
            })
            .collect();
        // The errors' degrees of freedom: the fewest realisations of an angle, less one.
        let n_min = of_o.iter().map(|p| p.realisations).min().unwrap_or(0);
        let df = n_min.saturating_sub(1) as Real;
        let Some(m) = fitted_minimum(&pts, df, MINIMUM_SEED) else {
            continue;
        };
        tested += 1;
        let mut r = row(
            format!("minimum of v_z(x = 0) in L1 near α ≈ 30°, D = {o} d"),
            "yes (Fig. 7a)",
            format!(
                "lowest at {}° ({} – {}); {}% of draws curve upward; {} angles",
                fmt_f(m.at, 0),
                fmt_f(m.interval.0, 0),
                fmt_f(m.interval.1, 0),
                fmt_f(100.0 * m.upward, 0),
                m.angles
            ),
            min_test(df),
        );
        r.power = Power::Text("— (the paper gives no depth)".into());
        r.evidence = Some(m.evidence);
        rows.push(r);
    }
    if tested == 0 {
        let mut r = row(
            "minimum of v_z(x = 0) in L1 near α ≈ 30°".into(),
            "yes (Fig. 7a)",
            "—".into(),
            "—".into(),
        );
        r.why =
            "needs 4 or more angles around 30° with errors (2 or more realisations each)".into();
        rows.push(r);
    }
    rows
}

/// "head Δv_z = v m/s (lo – hi); mid x% (90%: lo – hi)": an absolute difference with
/// its 95% interval beside a relative one with its 90% interval.
fn difference_words(head: &str, abs: Estimate, mid: &str, rel: Estimate) -> String {
    let (h95, h90) = (abs.half_width(0.95), rel.half_width(0.90));
    format!(
        "{head}Δv_z = {} m/s ({} – {}); {mid}{}% (90%: {} – {})",
        fmt_f(abs.value, 4),
        fmt_f(abs.value - h95, 4),
        fmt_f(abs.value + h95, 4),
        fmt_f(100.0 * rel.value, 1),
        fmt_f(100.0 * (rel.value - h90), 1),
        fmt_f(100.0 * (rel.value + h90), 1)
    )
}

/// The two rows of one pair of equal effective openings (D₁ d at 45°, D₂ d at 0°): its
/// L1-and-above claim and its L2 claim.
fn equal_opening_rows(profiles: &[Profile], d1: Real, d2: Real, d: Real) -> Vec<Row> {
    use crate::analysis::profiles::{equal_openings, PROFILE_MARGIN};
    let mut rows = vec![];
    let margin = fmt_f(100.0 * PROFILE_MARGIN, 0);
    let claim = format!(
        "equal effective openings (D = {d1} d, 45°) and ({d2} d, 0°): differ inside x < D/2 in L1, agree above 4 d"
    );
    let l2_claim = format!(
        "equal effective openings (D = {d1} d, 45°) and ({d2} d, 0°): the difference inside x < D/2 remains in L2 (2–4 d)"
    );
    let test = format!(
        "for: the L1 difference's 95% interval excludes 0 and the layers above are \
         equivalent (two one-sided tests, margin ±{margin}%); against: the L1 difference \
         equivalent within ±{margin}% or the layers above differing (95%), each at 2.5%"
    );
    let l2_test = format!(
        "for: the L2 difference's 95% interval excludes 0; against: it is equivalent \
         within ±{margin}% of the (D₂, 0°) value (two one-sided tests)"
    );
    let e = match (find(profiles, d1, 45.0), find(profiles, d2, 0.0)) {
        (Some(p), Some(q)) => equal_openings(p, q, d),
        _ => None,
    };
    let Some(e) = e else {
        for (c, t) in [(claim, test), (l2_claim, l2_test)] {
            let mut r = row(c, "yes", "—".into(), t);
            r.why = "a system is not run in this tier".into();
            rows.push(r);
        }
        return rows;
    };
    for (c, paper, ours, t, evidence) in [
        (
            claim,
            "yes (Fig. 8)",
            difference_words("inside: ", e.inside, "above 4 d: ", e.above),
            test,
            e.evidence,
        ),
        (
            l2_claim,
            "yes (Fig. 8b)",
            difference_words("L2 inside: ", e.l2, "relative ", e.l2_rel),
            l2_test,
            e.l2_evidence,
        ),
    ] {
        let mut r = row(c, paper, ours, t);
        r.evidence = evidence;
        r.why = "no errors (one realisation)".into();
        rows.push(r);
    }
    rows
}
