//! The findings on the Beverloo fit: C̃ against the paper's, δk(45°) and δk(70°).

use super::power::PAPER_DK;
use super::table::{Power, Row};
use crate::analysis::beverloo::Beverloo;
use crate::analysis::stats::{testable, within, Estimate};
use crate::analysis::{fmt_e, fmt_f};
use crate::math::Real;

/// The paper's common C̃ in its apparent units ("cm": W in mm³/s, D in mm, g in m/s²).
pub const PAPER_C: Real = 1.32;
/// The margin of the paper's values that this table tests, C̃ ≈ 1.32 "cm", δk(45°) ≈
/// 0.5 d and δk(70°) ≈ 0.9 d **(choice)**: ±10% of each, for a scene reduced from the
/// paper's and for values the paper reads off its Fig. 5b to one decimal. A point test
/// of the paper's value would call a difference of a few hundredths of d a
/// contradiction once the tier's interval is that narrow, finer than the paper states.
pub const PAPER_MARGIN: Real = 0.10;

/// The edges of the band about `centre`: ±[`PAPER_MARGIN`] of it.
pub(super) fn band_edges(centre: Real) -> (Real, Real) {
    (centre * (1.0 - PAPER_MARGIN), centre * (1.0 + PAPER_MARGIN))
}

/// The test of a band row, in words: `centre` ± [`PAPER_MARGIN`], the band's edges at
/// `digits`.
fn band_test(centre: Real, digits: usize) -> String {
    let (lo, hi) = band_edges(centre);
    format!(
        "for: 95% interval inside {centre} ± {:.0}% ({} – {}; two one-sided t tests at \
         2.5%); against: 95% interval wholly outside it",
        100.0 * PAPER_MARGIN,
        fmt_f(lo, digits),
        fmt_f(hi, digits)
    )
}

/// The common C̃ in the paper's apparent units ("cm"), with its error: what the C̃ row
/// tests.
pub(super) fn c_estimate(b: &Beverloo) -> Estimate {
    // W in mm³/s, D in mm, g in m/s² gives a number the paper writes as 1.32(1) "cm"
    // (W_mm / D_mm^1.5 = 10^4.5 W_m / D_m^1.5, then /10).
    let paper_units = 1e9 / 1e3f64.powf(1.5) / 10.0;
    Estimate {
        value: b.c_common.0 * paper_units,
        se: b.c_common.1 * paper_units,
        df: b.df as Real,
    }
}

/// δk(`a`) of the fit, with its error, where it has a testable one: what the δk rows
/// test.
pub(super) fn dk_estimate(b: &Beverloo, a: Real) -> Option<Estimate> {
    b.angles
        .iter()
        .position(|&x| x == a)
        .and_then(|i| b.dk.get(i).copied())
        .map(|(v, e)| Estimate {
            value: v,
            se: e,
            df: b.df as Real,
        })
        .filter(testable)
}

/// C̃ against the paper's 1.32(1) "cm", δk(45°) and δk(70°) against ≈ 0.5 and 0.9 d,
/// each within ±[`PAPER_MARGIN`] ([`within`]).
pub fn beverloo_rows(b: &Beverloo) -> Vec<Row> {
    let c_test = band_test(PAPER_C, 4);
    let mut rows = vec![];
    let c = c_estimate(b);
    let paper = "1.32(1) \"cm\" (units read as W in mm³/s, D in mm, g in m/s²)".to_string();
    if b.error.is_none() && testable(&c) {
        let h = c.half_width(0.95);
        rows.push(Row {
            finding: "common C̃".into(),
            paper,
            ours: format!(
                "{} \"cm\" ({} – {}); {} m in SI",
                fmt_f(c.value, 4),
                fmt_f(c.value - h, 4),
                fmt_f(c.value + h, 4),
                fmt_e(b.c_common.0)
            ),
            test: c_test,
            power: Power::Band {
                se: c.se,
                centre: PAPER_C,
                margin: PAPER_MARGIN,
                df: c.df,
            },
            evidence: within(c, PAPER_C, PAPER_MARGIN),
            why: String::new(),
        });
    } else {
        rows.push(Row {
            finding: "common C̃".into(),
            paper,
            ours: "no fit".into(),
            test: c_test,
            power: Power::Text("—".into()),
            evidence: None,
            why: "no Beverloo fit with an error in this tier".into(),
        });
    }
    for (a, paper) in PAPER_DK {
        let dk = dk_estimate(b, a);
        let test = band_test(paper, 3);
        rows.push(match dk {
            Some(e) => {
                let h = e.half_width(0.95);
                Row {
                    finding: format!("δk({a}°), silo"),
                    paper: format!("≈ {paper} d"),
                    ours: format!(
                        "{} d ({} – {})",
                        fmt_f(e.value, 2),
                        fmt_f(e.value - h, 2),
                        fmt_f(e.value + h, 2)
                    ),
                    test,
                    power: Power::Band {
                        se: e.se,
                        centre: paper,
                        margin: PAPER_MARGIN,
                        df: e.df,
                    },
                    evidence: within(e, paper, PAPER_MARGIN),
                    why: String::new(),
                }
            }
            None => Row {
                finding: format!("δk({a}°), silo"),
                paper: format!("≈ {paper} d"),
                ours: "—".into(),
                test,
                power: Power::Text("—".into()),
                evidence: None,
                why: "no Beverloo fit with an error in this tier".into(),
            },
        });
    }
    rows
}
