//! The speed–accuracy verdicts at the edges of their margins.

use super::*;
use crate::analysis::stats::{t_quantile, Equivalence, Estimate};
use crate::math::Real;

/// A ratio's Δ whose 90% interval ends just inside ±[`RATIO_MARGIN`] is equivalent;
/// just outside, not (and not different while its 95% interval holds 0).
#[test]
fn the_ratio_verdict_is_its_90_percent_interval_against_the_margin() {
    let df = 3.0;
    let h = t_quantile(0.95, df) * 0.01;
    let point = |value: Real| RatioPoint {
        variant: "v".into(),
        outlet_d: 6.5,
        angle_deg: 45.0,
        ratio: Estimate {
            value: 1.2,
            se: 0.01,
            df,
        },
        replicas: 4,
        delta: Some(Estimate {
            value,
            se: 0.01,
            df,
        }),
        paired: true,
    };
    assert_eq!(
        point(RATIO_MARGIN - h - 1e-6).equivalence(),
        Equivalence::Equivalent
    );
    assert_eq!(
        point(RATIO_MARGIN - h + 1e-6).equivalence(),
        Equivalence::Unresolved
    );
    assert_eq!(
        point(-(RATIO_MARGIN - h - 1e-6)).equivalence(),
        Equivalence::Equivalent
    );
    let wide = RatioPoint {
        delta: Some(Estimate {
            value: 0.01,
            se: 0.03,
            df,
        }),
        ..point(0.0)
    };
    assert_eq!(wide.equivalence(), Equivalence::Unresolved);
    assert_eq!(
        RatioPoint {
            delta: None,
            ..point(0.0)
        }
        .equivalence(),
        Equivalence::NotTestable
    );
}

/// A paired ΔW/W's interval is the paired t interval: pairs whose mean difference
/// sits just inside ±[`W_MARGIN`] by its 90% half-width are equivalent, just outside
/// not.
#[test]
fn the_paired_w_verdict_is_its_90_percent_interval_against_the_margin() {
    let verdict = |shift: Real| {
        let d = [shift - 0.002, shift, shift + 0.002];
        let sides: Vec<(Option<Real>, Option<Real>)> =
            d.iter().map(|&x| (Some(1.0), Some(1.0 + x))).collect();
        crate::analysis::paired::compare(&sides, |a, b| b / a - 1.0)
            .estimate
            .equivalence(W_MARGIN)
    };
    let h = t_quantile(0.95, 2.0) * 0.002 / (3.0 as Real).sqrt();
    assert_eq!(verdict(W_MARGIN - h - 1e-6), Equivalence::Equivalent);
    assert_ne!(verdict(W_MARGIN - h + 1e-6), Equivalence::Equivalent);
}
