//! The model's error in the band rows (#36). The `full` tier runs a model (half the
//! width, at 0.4 T_R) whose error the speed–accuracy chart and the model check measure
//! on a few systems. A band row's margin (±[`PAPER_MARGIN`] of the paper's value) is
//! narrow enough for that error to matter, so each band row is read again against the
//! checks that measure the model's error on its number: its verdict either survives
//! every check's 90% interval of that error or is the model's alone.
//!
//! The conversions: C̃ ∝ W at fixed k, so an error r in ΔW/W moves C̃ by r C̃; an error
//! Δ in W(α)/W(0) at outlet D moves δk(α) by Δ / (dR/dδk), where
//! R = ((D − k(0) + δk)/(D − k(0)))^{3/2} and dR/dδk = 1.5 R^{1/3} / (D − k(0)), both
//! from the tier's own fit. A check is at one outlet, the fit over every D: an error
//! that changes with D is not bounded by it.

use super::beverloo::{band_edges, c_estimate, dk_estimate, PAPER_C, PAPER_MARGIN};
use super::power::PAPER_DK;
use super::table::{verdicts, Row, MODEL_ERROR_SECTION};
use crate::analysis::beverloo::Beverloo;
use crate::analysis::fmt_f;
use crate::analysis::stats::{testable, Estimate, Verdict};
use crate::math::Real;
use std::fmt::Write as _;

/// What a check measures on the silo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Measure {
    /// ΔW/W, relative (the level of a knob over its systems).
    Level,
    /// Δ[W(α)/W(0)] at one outlet.
    Ratio {
        /// The outlet (d).
        outlet_d: Real,
        /// The numerator's angle (degrees).
        angle_deg: Real,
    },
}

/// One measurement of the model's error on the silo, from a run with variants.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// The variant measured.
    pub variant: String,
    /// What it compares, in words (the number, the variant, against what).
    pub what: String,
    /// What it measures.
    pub measure: Measure,
    /// The model's difference from the finer scene, with its error.
    pub delta: Estimate,
}

impl Check {
    /// Its 90% interval, the one the checks' own verdicts use.
    fn interval(&self) -> (Real, Real) {
        let h = self.delta.half_width(0.90);
        (self.delta.value - h, self.delta.value + h)
    }
}

/// The shifts of an estimate under which a verdict still holds at the row's own 95%
/// interval (lo, hi) against the band (a, b): for *reproduced*, the interval stays
/// inside; for *contradicted*, wholly outside on its side; None for the others, which
/// claim nothing a shift could undo.
pub fn surviving_shifts(
    verdict: Verdict,
    (lo, hi): (Real, Real),
    (a, b): (Real, Real),
) -> Option<(Real, Real)> {
    match verdict {
        Verdict::Reproduced => Some((a - lo, b - hi)),
        Verdict::Contradicted if hi < a => Some((Real::NEG_INFINITY, a - hi)),
        Verdict::Contradicted => Some((b - lo, Real::INFINITY)),
        _ => None,
    }
}

/// dR/dδk of R = W(α)/W(0) = ((D − k0 + δk)/(D − k0))^{3/2}, per d, at outlet `d`.
pub fn ratio_slope(d: Real, k0: Real, dk: Real) -> Real {
    let u = d - k0;
    1.5 * ((u + dk) / u).sqrt() / u
}

/// The band rows' sensitivity to the model's error: the section in words (empty
/// without a check), and the findings whose verdict holds only if the model's error is
/// smaller than the checks show, or that no check measures (the table marks them).
pub fn model_error(b: &Beverloo, rows: &[Row], checks: &[Check]) -> ModelError {
    let checks: Vec<&Check> = checks.iter().filter(|c| testable(&c.delta)).collect();
    let mut out = ModelError::default();
    if checks.is_empty() || b.error.is_some() {
        return out;
    }
    // A row with no test (no fit with an error) has nothing to read again.
    let all = verdicts(rows);
    let verdict_of = |finding: &str| {
        rows.iter()
            .zip(&all)
            .find(|(r, _)| r.finding == finding)
            .map(|(_, v)| *v)
            .filter(|v| *v != Verdict::NotTestable)
    };
    let r = &mut out.section;
    let _ = writeln!(
        r,
        "### {MODEL_ERROR_SECTION}\n\n\
         This tier's numbers are its model's (the reductions above). A band row's margin \
         (±{:.0}% of the paper's value) is narrow enough for the model's error to matter, \
         so each is read again against the checks in this folder that measure that error \
         on its number, by their 90% intervals: C̃ moves by ΔW/W · C̃ (C̃ ∝ W at fixed k); \
         δk(α) by Δ[W(α)/W(0)] / (dR/dδk) at the check's outlet D, R = ((D − k(0) + \
         δk)/(D − k(0)))^{{3/2}}, dR/dδk = 1.5 R^{{1/3}}/(D − k(0)), from this fit. A verdict \
         holds for a shift that keeps the row's 95% interval on its side of the band's edges. \
         A check is at one outlet and the fit is over every D: an error that changes with D \
         is not bounded by it. The other rows compare this tier's systems with each other, \
         where an error common to them cancels; how the error changes from one system to \
         the next the checks do not measure, so those rows are not read against it here.\n",
        100.0 * PAPER_MARGIN
    );
    let k0 = b
        .angles
        .iter()
        .position(|&a| a == 0.0)
        .and_then(|i| b.k.get(i))
        .map(|k| k.0);
    if let Some(v) = verdict_of("common C̃") {
        let c = c_estimate(b);
        let shifts: Vec<(&Check, (Real, Real))> = checks
            .iter()
            .filter(|x| x.measure == Measure::Level)
            .map(|x| {
                let (lo, hi) = x.interval();
                (*x, (lo * c.value, hi * c.value))
            })
            .collect();
        if !row_line(r, "common C̃", v, c, band_edges(PAPER_C), &shifts, 4) {
            out.models.push("common C̃".into());
        }
    }
    for (a, paper) in PAPER_DK {
        let finding = format!("δk({a}°), silo");
        let (Some(v), Some(e), Some(k0)) = (verdict_of(&finding), dk_estimate(b, a), k0) else {
            continue;
        };
        let shifts: Vec<(&Check, (Real, Real))> = checks
            .iter()
            .filter_map(|x| match x.measure {
                Measure::Ratio {
                    outlet_d,
                    angle_deg,
                } if angle_deg == a => {
                    let s = ratio_slope(outlet_d, k0, e.value);
                    let (lo, hi) = x.interval();
                    Some((*x, (lo / s, hi / s)))
                }
                _ => None,
            })
            .collect();
        if !row_line(r, &finding, v, e, band_edges(paper), &shifts, 2) {
            out.models.push(finding);
        }
    }
    r.push('\n');
    out
}

/// [`model_error`]'s answer.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelError {
    /// The section, in Markdown (empty: no check in the folder).
    pub section: String,
    /// The findings whose verdict is the model's alone.
    pub models: Vec<String>,
}

/// One band row's line: its verdict, the shifts it survives, each check's shift and
/// whether the verdict holds over all of them (false: it claims something that a
/// check's error could undo, or that no check measures).
fn row_line(
    r: &mut String,
    finding: &str,
    verdict: Verdict,
    e: Estimate,
    band: (Real, Real),
    shifts: &[(&Check, (Real, Real))],
    digits: usize,
) -> bool {
    let h = e.half_width(0.95);
    let (lo, hi) = (e.value - h, e.value + h);
    let signed = |x: Real| {
        if x.is_infinite() {
            if x > 0.0 { "+∞" } else { "−∞" }.to_string()
        } else {
            format!("{}{}", if x >= 0.0 { "+" } else { "" }, fmt_f(x, digits))
        }
    };
    let _ = write!(
        r,
        "- **{finding}** (*{}*; 95% interval {} – {}, band {} – {}): ",
        verdict.word(),
        fmt_f(lo, digits),
        fmt_f(hi, digits),
        fmt_f(band.0, digits),
        fmt_f(band.1, digits)
    );
    let survive = surviving_shifts(verdict, (lo, hi), band);
    match survive {
        Some((s0, s1)) => {
            let _ = write!(
                r,
                "the verdict holds for a shift of {} to {}. ",
                signed(s0),
                signed(s1)
            );
        }
        None => {
            let _ = write!(
                r,
                "a *{}* verdict claims nothing a shift could undo. ",
                verdict.word()
            );
        }
    }
    if shifts.is_empty() {
        let _ = writeln!(
            r,
            "No check in this folder measures the model's error on it{}.",
            if survive.is_some() {
                ": the verdict is the model's"
            } else {
                ""
            }
        );
        return survive.is_none();
    }
    let each: Vec<String> = shifts
        .iter()
        .map(|(c, (s0, s1))| {
            let (d0, d1) = c.interval();
            format!(
                "{}, 90% interval [{}, {}]: a shift of {} to {}",
                c.what,
                fmt_f(d0, 4),
                fmt_f(d1, 4),
                signed(*s0),
                signed(*s1)
            )
        })
        .collect();
    let _ = write!(r, "{}. ", each.join("; "));
    let outside: Vec<String> = shifts
        .iter()
        .filter(|(_, (s0, s1))| survive.is_some_and(|(a, b)| *s0 < a || *s1 > b))
        .map(|(c, _)| format!("`{}`", c.variant))
        .collect();
    let _ = writeln!(
        r,
        "{}",
        match survive {
            None => String::new(),
            Some(_) if outside.is_empty() =>
                "Every check's shift lies inside: the verdict holds against each check's error."
                    .to_string(),
            Some(_) => format!(
                "The shift of {} reaches outside: the verdict is the model's, and holds for \
                 the finer scene only if the model's error is smaller than the checks can show.",
                outside.join(", ")
            ),
        }
    );
    survive.is_none() || outside.is_empty()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::findings::beverloo_rows;

    /// A *reproduced* verdict survives the shifts that keep its interval inside the
    /// band; a *contradicted* one, those that keep it on its side; the others claim
    /// nothing a shift could undo.
    #[test]
    fn a_verdict_survives_the_shifts_that_keep_its_interval_on_its_side() {
        let band = (0.81, 0.99);
        let (a, b) = surviving_shifts(Verdict::Reproduced, (0.84, 0.87), band).unwrap();
        assert!(
            (a + 0.03).abs() < 1e-12 && (b - 0.12).abs() < 1e-12,
            "{a} {b}"
        );
        let below = surviving_shifts(Verdict::Contradicted, (0.70, 0.75), band).unwrap();
        assert_eq!(below.0, Real::NEG_INFINITY);
        assert!((below.1 - 0.06).abs() < 1e-12);
        let above = surviving_shifts(Verdict::Contradicted, (1.00, 1.05), band).unwrap();
        assert!((above.0 + 0.01).abs() < 1e-12 && above.1 == Real::INFINITY);
        assert_eq!(
            surviving_shifts(Verdict::Consistent, (0.8, 0.9), band),
            None
        );
        assert_eq!(
            surviving_shifts(Verdict::NotTestable, (0.8, 0.9), band),
            None
        );
    }

    /// dR/dδk against a central difference of R = ((D − k0 + δk)/(D − k0))^{3/2}.
    #[test]
    fn the_ratio_slope_is_the_derivative_of_the_beverloo_ratio() {
        let r = |d: Real, k0: Real, dk: Real| ((d - k0 + dk) / (d - k0)).powf(1.5);
        for (d, k0, dk) in [(5.5, 1.4, 0.86), (6.5, 1.2, 0.47), (7.0, 2.0, 0.0)] {
            let h = 1e-6;
            let numeric = (r(d, k0, dk + h) - r(d, k0, dk - h)) / (2.0 * h);
            assert!(
                (ratio_slope(d, k0, dk) - numeric).abs() < 1e-8,
                "{d} {k0} {dk}"
            );
        }
    }

    /// The fit of a tier: δk(45°) and δk(70°) each reproduced (narrow intervals inside
    /// their bands), C̃ inside its band.
    fn fit() -> Beverloo {
        let units = 1e9 / 1e3f64.powf(1.5) / 10.0;
        Beverloo {
            angles: vec![0.0, 45.0, 70.0],
            c: vec![(1.33 / units, 0.005 / units); 3],
            k_free: vec![(1.4, 0.05); 3],
            c_common: (1.33 / units, 0.005 / units),
            k: vec![(1.4, 0.01), (0.93, 0.01), (0.54, 0.01)],
            dk: vec![(0.0, 0.0), (0.47, 0.007), (0.86, 0.007)],
            df: 200,
            ..Default::default()
        }
    }

    fn ratio(variant: &str, angle_deg: Real, value: Real, se: Real) -> Check {
        Check {
            variant: variant.into(),
            what: format!("Δ of `{variant}`"),
            measure: Measure::Ratio {
                outlet_d: 5.5,
                angle_deg,
            },
            delta: Estimate {
                value,
                se,
                df: 10.0,
            },
        }
    }

    /// The edge: a check whose 90% shift ends just inside the shifts δk(70°)'s verdict
    /// survives leaves it standing; just outside, it is the model's.
    #[test]
    fn a_check_reaching_just_past_the_surviving_shift_makes_the_verdict_the_models() {
        let b = fit();
        let rows = beverloo_rows(&b);
        let e = dk_estimate(&b, 70.0).unwrap();
        let h = e.half_width(0.95);
        let (lo_shift, _) = surviving_shifts(
            Verdict::Reproduced,
            (e.value - h, e.value + h),
            band_edges(0.9),
        )
        .unwrap();
        let slope = ratio_slope(5.5, b.k[0].0, e.value);
        // A check centred on 0 whose 90% interval reaches a shift of `reach` below 0.
        let reaching = |reach: Real| {
            let t = Estimate {
                value: 0.0,
                se: 1.0,
                df: 10.0,
            }
            .half_width(0.90);
            ratio("edge", 70.0, 0.0, reach * slope / t)
        };
        let inside = model_error(&b, &rows, &[reaching(-lo_shift * (1.0 - 1e-6))]);
        assert!(
            !inside.models.contains(&"δk(70°), silo".to_string()),
            "{inside:?}"
        );
        let outside = model_error(&b, &rows, &[reaching(-lo_shift * (1.0 + 1e-6))]);
        assert!(
            outside.models.contains(&"δk(70°), silo".to_string()),
            "{outside:?}"
        );
    }

    /// A check whose shift stays inside leaves a verdict standing; one that reaches
    /// outside, or a row that no check measures, makes the verdict the model's; no
    /// testable check: no section at all.
    #[test]
    fn a_band_verdict_is_the_models_where_a_check_can_undo_it() {
        let b = fit();
        let rows = beverloo_rows(&b);
        let v = verdicts(&rows);
        assert!(v.iter().all(|v| *v == Verdict::Reproduced), "{v:?}");
        let level = Check {
            variant: "level".into(),
            what: "ΔW/W of `level`".into(),
            measure: Measure::Level,
            delta: Estimate {
                value: -0.004,
                se: 0.004,
                df: 10.0,
            },
        };
        // At D = 5.5 d, k0 = 1.4, δk = 0.86: dR/dδk ≈ 0.41 per d. The 70° band is
        // −0.03 to +0.12 d of shift: ±0.004 in the ratio (±0.01 d) stays inside, a
        // 90% interval reaching −0.03 (−0.07 d) does not.
        let inside = model_error(&b, &rows, &[level.clone(), ratio("a", 70.0, 0.0, 0.002)]);
        assert_eq!(inside.models, vec!["δk(45°), silo".to_string()]);
        assert!(inside.section.contains(
            "No check in this folder measures the model's error on it: the verdict is the model's."
        ));
        assert!(inside.section.contains("Every check's shift lies inside"));
        let wide = model_error(&b, &rows, &[level, ratio("b", 70.0, 0.0, 0.016)]);
        assert_eq!(
            wide.models,
            vec!["δk(45°), silo".to_string(), "δk(70°), silo".to_string()]
        );
        assert!(wide.section.contains("The shift of `b` reaches outside"));
        let untested = ratio("c", 70.0, 0.0, Real::NAN);
        assert_eq!(model_error(&b, &rows, &[untested]), ModelError::default());
        // C̃ and δk(70°) with no error: their rows are not testable, and are not read
        // again.
        let mut no_error = fit();
        no_error.c_common.1 = Real::NAN;
        no_error.dk[2].1 = Real::NAN;
        let untestable = beverloo_rows(&no_error);
        let m = model_error(&no_error, &untestable, &[ratio("a", 70.0, 0.0, 0.002)]);
        assert!(!m.section.contains("δk(70°)"), "{}", m.section);
        assert!(!m.section.contains("**common C̃**"), "{}", m.section);
        assert!(m.section.contains("**δk(45°), silo**"), "{}", m.section);
        // The table marks the model's verdicts, and only those.
        let t = crate::analysis::findings::table(&rows, None, &wide.models);
        assert_eq!(t.matches("reproduced (the model's").count(), 2, "{t}");
    }
}
