//! The findings on W: monotone in α, the hopper above the silo beyond 50°, the relative
//! rise larger for smaller D; each a set of one-sided steps.

use super::power::{RateModel, POWER_DRAWS, POWER_SEED};
use super::table::{Power, Row};
use crate::analysis::stats::{p_above, steps_up, Estimate, Evidence};
use crate::analysis::{container_name, distinct, fmt_f, SystemRates};
use crate::engine::geometry::Container;
use crate::math::Real;

/// A labelled step between two systems: (label, difference with its error).
pub type Step = (String, Estimate);

/// The difference b − a of two systems' mean W with the pooled error (independent
/// systems: their own packings), at the pooled degrees of freedom.
fn diff(a: &SystemRates, b: &SystemRates) -> Estimate {
    Estimate {
        value: b.mean - a.mean,
        se: a.se.hypot(b.se),
        df: a.df as Real,
    }
}

/// The rates of container `c` with a mean, sorted by (D, α).
fn of(rates: &[SystemRates], c: Container) -> Vec<&SystemRates> {
    rates
        .iter()
        .filter(|s| s.system.container == c && !s.rates.is_empty())
        .collect()
}

/// Every step between adjacent angles at every outlet of container `c`: the test of
/// "W rises monotonically with α".
pub fn rise_steps(rates: &[SystemRates], c: Container) -> Vec<Step> {
    let mine = of(rates, c);
    let mut steps = vec![];
    for o in distinct(mine.iter().map(|s| s.system.outlet_d)) {
        let ws: Vec<&&SystemRates> = mine.iter().filter(|s| s.system.outlet_d == o).collect();
        for w in ws.windows(2) {
            steps.push((
                format!(
                    "D = {o}: {}°→{}°",
                    w[0].system.angle_deg, w[1].system.angle_deg
                ),
                diff(w[0], w[1]),
            ));
        }
    }
    steps
}

/// Hopper − silo at every outlet and angle above 50° that both ran.
pub fn hopper_above_steps(rates: &[SystemRates]) -> Vec<Step> {
    let silo = of(rates, Container::Silo);
    of(rates, Container::Hopper)
        .into_iter()
        .filter(|h| h.system.angle_deg > 50.0)
        .filter_map(|h| {
            let s = silo.iter().find(|s| {
                s.system.outlet_d == h.system.outlet_d && s.system.angle_deg == h.system.angle_deg
            })?;
            Some((
                format!(
                    "D = {}, {}°: hopper/silo = {}",
                    h.system.outlet_d,
                    h.system.angle_deg,
                    fmt_f(h.mean / s.mean, 2)
                ),
                diff(s, h),
            ))
        })
        .collect()
}

/// W(top)/W(0) at each outlet of container `c` (top: its largest angle there), with the
/// delta-method error of two independent means at the pooled df; and the steps
/// ratio(smaller D) − ratio(next larger D): the test of "the relative rise is larger
/// for smaller D" (adjacent steps share a ratio, so they are correlated; the
/// intersection–union test needs no independence).
pub fn rise_ratios(
    rates: &[SystemRates],
    c: Container,
) -> (Vec<(Real, Real, Estimate)>, Vec<Step>) {
    let mine = of(rates, c);
    let mut ratios = vec![];
    for o in distinct(mine.iter().map(|s| s.system.outlet_d)) {
        let at_o: Vec<&&SystemRates> = mine.iter().filter(|s| s.system.outlet_d == o).collect();
        let (Some(w0), Some(w1)) = (at_o.iter().find(|s| s.system.angle_deg == 0.0), at_o.last())
        else {
            continue;
        };
        if w1.system.angle_deg <= 0.0 {
            continue;
        }
        let r = w1.mean / w0.mean;
        ratios.push((
            o,
            w1.system.angle_deg,
            Estimate {
                value: r,
                se: r * (w1.se / w1.mean).hypot(w0.se / w0.mean),
                df: w0.df as Real,
            },
        ));
    }
    let steps = ratios
        .windows(2)
        .map(|x| {
            (
                format!("D = {} − {}", x[0].0, x[1].0),
                Estimate {
                    value: x[0].2.value - x[1].2.value,
                    se: x[0].2.se.hypot(x[1].2.se),
                    df: x[0].2.df,
                },
            )
        })
        .collect();
    (ratios, steps)
}

/// The evidence of a set of steps that must all go up ([`steps_up`]).
pub fn all_up(steps: &[Step]) -> Option<Evidence> {
    steps_up(&steps.iter().map(|s| s.1).collect::<Vec<_>>())
}

/// A list of steps in words: how many rise at 5% one-sided, and each that does not
/// with its z = difference / SE.
fn steps_words(steps: &[Step]) -> String {
    if steps.is_empty() {
        return "—".into();
    }
    let up = steps.iter().filter(|s| p_above(s.1) < 0.05).count();
    let not: Vec<String> = steps
        .iter()
        .filter(|s| p_above(s.1) >= 0.05 || p_above(s.1).is_nan())
        .map(|s| format!("{} (z = {})", s.0, fmt_f(s.1.value / s.1.se, 2)))
        .collect();
    format!(
        "{} steps, {up} up at 5% one-sided{}",
        steps.len(),
        if not.is_empty() {
            String::new()
        } else {
            format!("; not: {}", not.join("; "))
        }
    )
}

/// The test of "the relative rise is larger for smaller D" for container `c`, as the
/// findings table and the power simulation run it.
pub fn larger_test(c: Container) -> impl Fn(&[SystemRates]) -> Option<Evidence> {
    move |rates: &[SystemRates]| all_up(&rise_ratios(rates, c).1)
}

/// The test of "W rises monotonically with α" for container `c`.
pub fn rise_test(c: Container) -> impl Fn(&[SystemRates]) -> Option<Evidence> {
    move |rates: &[SystemRates]| all_up(&rise_steps(rates, c))
}

/// The findings on W, from every system of the scene's runs (`runs`: their names):
/// monotone in α, hopper above silo beyond 50°, the relative rise larger for smaller
/// D; each a set of one-sided steps.
pub fn rate_rows(rates: &[SystemRates], runs: &str, model: Option<&RateModel>) -> Vec<Row> {
    let mut rows = vec![];
    let no_steps = "fewer than two systems with errors to compare".to_string();
    for c in [Container::Silo, Container::Hopper] {
        let steps = rise_steps(rates, c);
        let angles = distinct(of(rates, c).iter().map(|s| s.system.angle_deg));
        let power = match model {
            Some(m) if c == Container::Silo && m.covers(|s| s.container == c) => {
                Power::Draws(m.simulate(&rise_test(c), None, POWER_DRAWS, POWER_SEED))
            }
            _ if c == Container::Silo => Power::Text(format!(
                "— (the paper's δk is at 45° and 70° only; these steps run over {}°)",
                angles
                    .iter()
                    .map(|a| a.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
            _ => Power::Text("—".into()),
        };
        rows.push(Row {
            finding: format!("W rises monotonically with α, {}", container_name(c)),
            paper: "yes".into(),
            ours: steps_words(&steps),
            test: format!(
                "for: every step between adjacent angles at every D of {runs} (merged per \
                 system) up, one-sided t at 5% each (the largest p); against: a step down \
                 (the smallest p × steps)"
            ),
            power,
            evidence: all_up(&steps),
            why: no_steps.clone(),
        });
    }
    let steps = hopper_above_steps(rates);
    rows.push(Row {
        finding: "for α > 50° the hopper's W exceeds the bevelled silo's".into(),
        paper: "yes".into(),
        ours: if steps.is_empty() {
            "—".into()
        } else {
            steps
                .iter()
                .map(|s| s.0.clone())
                .collect::<Vec<_>>()
                .join("; ")
        },
        test: "for: hopper − silo > 0 at each D and angle above 50°, one-sided t at 5% each; \
               against: one below 0 (smallest p × pairs)"
            .into(),
        power: Power::Text("— (the paper gives no effect size)".into()),
        evidence: all_up(&steps),
        why: no_steps.clone(),
    });
    for c in [Container::Silo, Container::Hopper] {
        rows.push(larger_row(rates, c, model, &no_steps));
    }
    rows
}

/// The row "the relative rise is larger for smaller D" of container `c`: W(70°)/W(0)
/// per outlet, its steps one-sided, and its power where the model covers them.
fn larger_row(
    rates: &[SystemRates],
    c: Container,
    model: Option<&RateModel>,
    no_steps: &str,
) -> Row {
    let (ratios, steps) = rise_ratios(rates, c);
    let power = match model {
        Some(m)
            if c == Container::Silo
                && ratios.iter().all(|x| x.1 == 70.0)
                && m.covers(|s| {
                    s.container == c && (s.angle_deg == 0.0 || s.angle_deg == 70.0)
                }) =>
        {
            Power::Draws(m.simulate(&larger_test(c), None, POWER_DRAWS, POWER_SEED))
        }
        _ if c == Container::Silo => {
            Power::Text("— (the paper's δk(70°) does not cover these angles)".into())
        }
        _ => Power::Text("—".into()),
    };
    Row {
        finding: format!(
            "the relative rise is larger for smaller D, {}",
            container_name(c)
        ),
        paper: "yes".into(),
        ours: if ratios.is_empty() {
            "—".into()
        } else {
            ratios
                .iter()
                .map(|x| {
                    let h = x.2.half_width(0.95);
                    format!(
                        "D = {}: W({}°)/W(0) = {} ({} – {})",
                        x.0,
                        x.1,
                        fmt_f(x.2.value, 3),
                        fmt_f(x.2.value - h, 2),
                        fmt_f(x.2.value + h, 2)
                    )
                })
                .collect::<Vec<_>>()
                .join("; ")
        },
        test: "for: ratio(smaller D) − ratio(next larger D) > 0 at each step, one-sided t \
               at 5% each; against: one below 0 (smallest p × steps)"
            .into(),
        power,
        evidence: all_up(&steps),
        why: no_steps.to_string(),
    }
}
