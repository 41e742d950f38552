//! The findings table of REPORT.md (issue #37): one row per finding of the paper, each
//! a test computed by one function here whose words in the table come from the same
//! code, its p-values shown raw and adjusted by Holm's method over the table's rows,
//! and the verdict read from the adjusted ones ([`super::stats::Evidence::verdict`]).
//!
//! The family is every row with a test. Each row has two p-values: *for* the claim (the
//! null: the claim fails; a rejection reproduces it) and *against* it (the null: the
//! claim holds; a rejection contradicts it). Holm's adjustment is applied to each kind
//! over the family, so the chance of any false *reproduced* stays at or below 5%, and
//! the same for any false *contradicted*, whatever the dependence between the rows
//! ([`super::stats::holm`]).
//!
//! Power ([`RateModel`]): the probability of a *reproduced* verdict if the paper's
//! effect were true, by simulation of the test as implemented on the tier's own design
//! (its systems, their runs, the pooled scatter), shown at the row's 5% and at 5%/m, the
//! level Holm asks of a row when no other row rejects.

use super::beverloo::Beverloo;
use super::distinct;
use super::stats::{
    about, holm, p_above, steps_up, testable, within, Estimate, Evidence, Verdict, FAMILY_ALPHA,
};
use super::{container_name, fmt_e, fmt_f, fmt_p, pool, System, SystemRates};
use crate::engine::geometry::Container;
use crate::math::Real;
use std::fmt::Write as _;

/// The paper's common C̃ in its apparent units ("cm": W in mm³/s, D in mm, g in m/s²).
pub const PAPER_C: Real = 1.32;
/// The margin of "C̃ ≈ 1.32" **(choice)**: ±10%, for a scene reduced from the paper's.
pub const C_MARGIN: Real = 0.10;
/// The paper's δk at 45° and 70° (Fig. 5b), in d.
pub const PAPER_DK: [(Real, Real); 2] = [(45.0, 0.5), (70.0, 0.9)];
/// Draws of the power simulation, and its seed.
pub const POWER_DRAWS: usize = 4000;
/// Seed of the power simulation.
pub const POWER_SEED: u64 = 37;

/// How a row's power is known.
#[derive(Clone, Debug, PartialEq)]
pub enum Power {
    /// Not stated, with the reason (or "—").
    Text(String),
    /// Simulated: the row's *for* p-value in each draw (+∞ where the draw contradicts
    /// the claim or has no test), so that the power at a level α is the share below it.
    Draws(Vec<Real>),
    /// δk's interval test, by its normal approximation ([`dk_power`]): the error, the
    /// paper's value and the degrees of freedom.
    Dk(Real, Real, Real),
}

impl Power {
    /// The probability of a *reproduced* verdict with the row's *for* test at level
    /// `alpha` and its *against* test at 5% (None: not stated). At `alpha` = 5%/m, the
    /// level Holm asks of the row when no other rejects, it is a lower bound on the
    /// power in the table (Holm's adjusted p-values lie between p and m·p).
    pub fn at(&self, alpha: Real) -> Option<Real> {
        match self {
            Power::Text(_) => None,
            Power::Draws(p) => {
                Some(p.iter().filter(|&&x| x < alpha).count() as Real / p.len().max(1) as Real)
            }
            Power::Dk(e, paper, df) => Some(dk_power(*e, *paper, *df, alpha, FAMILY_ALPHA)),
        }
    }

    fn cell(&self, m: usize) -> String {
        match self {
            Power::Text(t) => t.clone(),
            _ => format!(
                "{}% ({}% at 5%/{m})",
                fmt_f(100.0 * self.at(FAMILY_ALPHA).unwrap_or(Real::NAN), 0),
                fmt_f(
                    100.0
                        * self
                            .at(FAMILY_ALPHA / m.max(1) as Real)
                            .unwrap_or(Real::NAN),
                    0
                )
            ),
        }
    }
}

/// One row of the findings table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The finding, in the paper's words.
    pub finding: String,
    /// What the paper says or measures.
    pub paper: String,
    /// Our estimate, with its interval.
    pub ours: String,
    /// The test, in words generated with it.
    pub test: String,
    /// Its power, where the paper gives an effect.
    pub power: Power,
    /// The row's p-values (None: not testable).
    pub evidence: Option<Evidence>,
    /// Why not testable, where `evidence` is None.
    pub why: String,
}

/// The rows' Holm-adjusted evidence, in their order (None where not testable).
pub fn adjusted(rows: &[Row]) -> Vec<Option<Evidence>> {
    let tested: Vec<&Evidence> = rows.iter().filter_map(|r| r.evidence.as_ref()).collect();
    let f = holm(&tested.iter().map(|e| e.for_claim).collect::<Vec<_>>());
    let a = holm(&tested.iter().map(|e| e.against).collect::<Vec<_>>());
    let mut k = 0;
    rows.iter()
        .map(|r| {
            r.evidence.map(|_| {
                k += 1;
                Evidence {
                    for_claim: f[k - 1],
                    against: a[k - 1],
                }
            })
        })
        .collect()
}

/// The verdict of each row: from the Holm-adjusted p-values at 5%.
pub fn verdicts(rows: &[Row]) -> Vec<Verdict> {
    adjusted(rows)
        .iter()
        .map(|e| e.map_or(Verdict::NotTestable, |e| e.verdict(FAMILY_ALPHA)))
        .collect()
}

/// The findings table in Markdown, with its family and adjustment stated.
pub fn table(rows: &[Row]) -> String {
    let mut r = String::new();
    let m = rows.iter().filter(|x| x.evidence.is_some()).count();
    let _ = writeln!(
        r,
        "Verdicts from a fixed set: *reproduced* (the test for the claim rejects its \
         failure), *consistent* (neither test rejects: the data do not contradict the claim \
         but cannot confirm it), *contradicted* (the test against the claim rejects it), \
         *not testable* (and why). Each row states its two tests; both p-values are shown \
         raw and adjusted for the {m} rows with a test (the family) by Holm's step-down \
         method, each kind over the family, and the verdict uses the adjusted ones at 5%: \
         the chance of any false *reproduced* in this table, and of any false \
         *contradicted*, is at most 5%. Steps and differences use the pooled errors (t \
         quantiles with the run's df); power is the probability of a *reproduced* verdict \
         if the paper's value were true, at the row's own 5% and (in brackets) with its \
         test for the claim at 5%/{m}, what Holm asks of a row when no other rejects: a \
         lower bound on the power in this table.\n"
    );
    let _ = writeln!(
        r,
        "| finding | paper | ours (95% interval) | test | power | p for / against (raw) | p for / against (Holm) | verdict |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    let adj = adjusted(rows);
    for (row, a) in rows.iter().zip(&adj) {
        let (raw, holm, verdict) = match (row.evidence, a) {
            (Some(e), Some(a)) => (
                format!("{} / {}", fmt_p(e.for_claim), fmt_p(e.against)),
                format!("{} / {}", fmt_p(a.for_claim), fmt_p(a.against)),
                a.verdict(FAMILY_ALPHA).word().to_string(),
            ),
            _ => (
                "—".into(),
                "—".into(),
                format!("{}: {}", Verdict::NotTestable.word(), row.why),
            ),
        };
        let _ = writeln!(
            r,
            "| {} | {} | {} | {} | {} | {raw} | {holm} | {verdict} |",
            row.finding,
            row.paper,
            row.ours,
            row.test,
            row.power.cell(m)
        );
    }
    r
}

/// Standard normal distribution function.
pub fn phi(x: Real) -> Real {
    0.5 * (1.0 + libm::erf(x / std::f64::consts::SQRT_2))
}

/// The probability that δk's two-sided test of 0 rejects at `alpha_for` and its test
/// of the paper's value does not at `alpha_against` (error `e`, `df` degrees of
/// freedom) if the paper is right, v ~ N(paper, e): v in [max(t_f e, paper − t_a e),
/// paper + t_a e] (normal approximation; the bootstrap fit is too slow to simulate a
/// few thousand times).
pub fn dk_power(e: Real, paper: Real, df: Real, alpha_for: Real, alpha_against: Real) -> Real {
    let t = |a: Real| super::stats::t_quantile(1.0 - 0.5 * a, df);
    let (tf, ta) = (t(alpha_for), t(alpha_against));
    (phi(ta) - phi((tf * e).max(paper - ta * e) / e - paper / e)).max(0.0)
}

/// C̃ against the paper's 1.32(1) "cm", δk(45°) and δk(70°) against ≈ 0.5 and 0.9 d.
pub fn beverloo_rows(b: &Beverloo) -> Vec<Row> {
    // C̃ in the paper's apparent units: W in mm³/s, D in mm, g in m/s² gives a number
    // the paper writes as 1.32(1) "cm" (W_mm / D_mm^1.5 = 10^4.5 W_m / D_m^1.5, then /10).
    let paper_units = 1e9 / 1e3f64.powf(1.5) / 10.0;
    let (lo_band, hi_band) = (PAPER_C * (1.0 - C_MARGIN), PAPER_C * (1.0 + C_MARGIN));
    let c_test = format!(
        "for: 95% interval inside {PAPER_C} ± {:.0}% ({} – {}; two one-sided t tests at \
         2.5%); against: 95% interval wholly outside it",
        100.0 * C_MARGIN,
        fmt_f(lo_band, 4),
        fmt_f(hi_band, 4)
    );
    let mut rows = vec![];
    let c = Estimate {
        value: b.c_common.0 * paper_units,
        se: b.c_common.1 * paper_units,
        df: b.df as Real,
    };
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
            power: Power::Text("—".into()),
            evidence: within(c, PAPER_C, C_MARGIN),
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
        let dk = b
            .angles
            .iter()
            .position(|&x| x == a)
            .and_then(|i| b.dk.get(i).copied())
            .map(|(v, e)| Estimate {
                value: v,
                se: e,
                df: b.df as Real,
            })
            .filter(testable);
        let test = format!("for: 95% interval excludes 0; against: it excludes {paper}");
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
                    power: Power::Dk(e.se, paper, e.df),
                    evidence: about(e, paper),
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

/// The paper's effects on W through Beverloo's law with our k(0) (W ∝ (D − k d)^1.5,
/// δk(45°) = 0.5 d, δk(70°) = 0.9 d), and the power of a test on the tier's design at
/// the measured scatter, by simulation: every system of the scene drawn again with its
/// own number of runs, pooled as the analysis pools them, and the row's own test run.
#[derive(Clone, Debug, PartialEq)]
pub struct RateModel {
    /// Pooled relative scatter of one realisation's W, and its df.
    pub sp: Real,
    /// Its degrees of freedom.
    pub df: usize,
    /// Our k(0) (d).
    pub k0: Real,
    /// Every system of the scene with its runs that have a rate.
    pub design: Vec<(System, usize)>,
}

impl RateModel {
    /// From the scene's rates and its Beverloo fit (None without k(0) or a scatter).
    pub fn of(rates: &[SystemRates], b: &Beverloo) -> Option<RateModel> {
        let k0 = b.angles.iter().position(|&a| a == 0.0).map(|i| b.k[i].0)?;
        let first = rates.first()?;
        if !(first.rel_sd.is_finite() && first.df > 0 && k0.is_finite()) {
            return None;
        }
        Some(RateModel {
            sp: first.rel_sd,
            df: first.df,
            k0,
            design: rates
                .iter()
                .filter(|s| !s.rates.is_empty())
                .map(|s| (s.system, s.rates.len()))
                .collect(),
        })
    }

    /// The paper's δk at an angle (0 at 0°), where it gives one.
    pub fn paper_dk(angle: Real) -> Option<Real> {
        if angle == 0.0 {
            return Some(0.0);
        }
        PAPER_DK.iter().find(|x| x.0 == angle).map(|x| x.1)
    }

    /// The paper's W at a silo system, up to a constant (None where the paper gives no
    /// δk or for a hopper).
    pub fn paper_w(&self, s: &System) -> Option<Real> {
        if s.container != Container::Silo {
            return None;
        }
        let dk = RateModel::paper_dk(s.angle_deg)?;
        Some((s.outlet_d - self.k0 + dk).max(0.0).powf(1.5))
    }

    /// Whether the paper gives W at every silo system the test `uses`.
    pub fn covers(&self, uses: impl Fn(&System) -> bool) -> bool {
        self.design
            .iter()
            .filter(|(s, _)| uses(s))
            .all(|(s, _)| self.paper_w(s).is_some())
    }

    /// The row's *for* p-value in each of `draws` simulated data sets (+∞ where a draw
    /// contradicts the claim or has no test), with `n` runs per system (None: the
    /// design's own), the systems without a paper value drawn around 1 (they enter the
    /// pooled scatter only). Seeded: the same bits on every machine.
    pub fn simulate(
        &self,
        test: &dyn Fn(&[SystemRates]) -> Option<Evidence>,
        n: Option<usize>,
        draws: usize,
        seed: u64,
    ) -> Vec<Real> {
        let mut rng = crate::rng::Stream::new(seed);
        (0..draws)
            .map(|_| {
                let mut rates: Vec<SystemRates> = self
                    .design
                    .iter()
                    .map(|&(s, own)| {
                        let w = self.paper_w(&s).unwrap_or(1.0);
                        let rates = (0..n.unwrap_or(own))
                            .map(|_| w * (1.0 + self.sp * rng.normal()))
                            .collect();
                        SystemRates::of_rates(s, rates)
                    })
                    .collect();
                pool(&mut rates);
                match test(&rates) {
                    Some(e) if e.against >= FAMILY_ALPHA => e.for_claim,
                    _ => Real::INFINITY,
                }
            })
            .collect()
    }

    /// The smallest n per system (2 to 400) at which the simulated power at `alpha`
    /// reaches 80% ([`POWER_DRAWS`]/4 draws each, a planning value to about ±2%), by
    /// doubling and then bisection (power grows with n); None beyond 400.
    pub fn n_for_80(
        &self,
        test: &dyn Fn(&[SystemRates]) -> Option<Evidence>,
        alpha: Real,
    ) -> Option<usize> {
        let power = |n: usize| {
            let p = self.simulate(test, Some(n), POWER_DRAWS / 4, POWER_SEED + n as u64);
            p.iter().filter(|&&x| x < alpha).count() as Real / p.len() as Real
        };
        // Doubling: the first n (2, 4, …, 400) with 80%.
        let mut hi = 2usize;
        while power(hi) < 0.8 {
            if hi == 400 {
                return None;
            }
            hi = (2 * hi).min(400);
        }
        let mut lo = (hi / 2).max(1);
        if hi == 2 {
            return Some(2);
        }
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if power(mid) >= 0.8 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi.max(2))
    }

    /// W(70°)/W(0) at outlet `dd` under the paper's δk.
    pub fn ratio(&self, dd: Real) -> Real {
        let w = |dk: Real| (dd - self.k0 + dk).max(0.0).powf(1.5);
        w(0.9) / w(0.0)
    }

    /// The power of "the ratio falls at each step in D" at n per system as the product
    /// of the steps' one-sided powers (normal approximation treating the steps as
    /// independent, which they are not where two steps share an outlet's ratio): the
    /// formula an earlier report used, kept to compare with the simulation.
    pub fn larger_formula(&self, outlets: &[Real], n: Real) -> Real {
        let t95 = super::stats::t_quantile(0.95, self.df as Real);
        outlets
            .windows(2)
            .map(|p| {
                let (ra, rc) = (self.ratio(p[0]), self.ratio(p[1]));
                let se = (ra * ra + rc * rc).sqrt() * self.sp * (2.0 / n).sqrt();
                phi((ra - rc) / se - t95)
            })
            .product()
    }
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
        rows.push(Row {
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
            why: no_steps.clone(),
        });
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::stats::Verdict;

    fn sys(c: Container, d: Real, a: Real) -> System {
        System::of_parts(c, d, a)
    }

    /// Rows from chosen evidence: Holm adjusts over the testable rows only, the
    /// verdict follows the adjusted values, and a row that passes alone fails in a
    /// family (p = 0.013 among 13 tests).
    #[test]
    fn holm_over_the_table_decides_the_verdicts() {
        let row = |f: Real, a: Real| Row {
            finding: "x".into(),
            paper: "y".into(),
            ours: "z".into(),
            test: "t".into(),
            power: Power::Text("—".into()),
            evidence: Some(Evidence {
                for_claim: f,
                against: a,
            }),
            why: String::new(),
        };
        let mut rows: Vec<Row> = (0..12).map(|_| row(1e-6, 1.0)).collect();
        rows.push(row(0.013, 1.0));
        let mut blank = row(1.0, 1.0);
        blank.evidence = None;
        blank.why = "reason".into();
        rows.push(blank);
        let v = verdicts(&rows);
        assert_eq!(v[0], Verdict::Reproduced);
        // Sorted last of 13: (13 − 13 + 1) × 0.013 = 0.013 < 0.05: still reproduced
        // after twelve tiny ones; alone among equals it would need 13 × 0.013.
        assert_eq!(v[12], Verdict::Reproduced);
        assert_eq!(v[13], Verdict::NotTestable);
        let mut rows: Vec<Row> = (0..12).map(|_| row(0.5, 1.0)).collect();
        rows.push(row(0.013, 1.0));
        let v = verdicts(&rows);
        assert_eq!(v[12], Verdict::Consistent, "13 × 0.013 = 0.169");
        assert_eq!(adjusted(&rows)[12].unwrap().for_claim, 13.0 * 0.013);
        // Contradicted wins over reproduced.
        let v = verdicts(&[row(1e-6, 1e-6)]);
        assert_eq!(v[0], Verdict::Contradicted);
        let t = table(&rows);
        assert!(
            t.contains("0.013 / 1.000 | 0.169 / 1.000 | consistent"),
            "{t}"
        );
    }

    fn rates_of(spec: &[(System, Real, &[Real])], sp: Real) -> Vec<SystemRates> {
        let mut v: Vec<SystemRates> = spec
            .iter()
            .map(|(s, w, z)| {
                SystemRates::of_rates(*s, z.iter().map(|z| w * (1.0 + sp * z)).collect())
            })
            .collect();
        pool(&mut v);
        v
    }

    /// The monotonic rise uses every step of every outlet: one flat step among rising
    /// ones makes it consistent; one falling step contradicts it.
    #[test]
    fn every_angle_step_enters_the_rise() {
        let z: &[Real] = &[-1.0, 0.0, 1.0, -0.5, 0.5];
        let s = |d, a| sys(Container::Silo, d, a);
        let base = [
            (s(5.0, 0.0), 1.0, z),
            (s(5.0, 45.0), 1.2, z),
            (s(5.0, 70.0), 1.4, z),
            (s(6.0, 0.0), 1.0, z),
            (s(6.0, 15.0), 1.0, z),
            (s(6.0, 45.0), 1.2, z),
        ];
        let r = rates_of(&base, 0.02);
        let steps = rise_steps(&r, Container::Silo);
        assert_eq!(steps.len(), 4, "{steps:?}");
        let e = all_up(&steps).unwrap();
        assert_eq!(e.verdict(0.05), Verdict::Consistent, "{e:?}");
        let mut falling = base;
        falling[4].1 = 0.8;
        let e = all_up(&rise_steps(&rates_of(&falling, 0.02), Container::Silo)).unwrap();
        assert_eq!(e.verdict(0.05), Verdict::Contradicted, "{e:?}");
        let mut rising = base;
        rising[4].1 = 1.1;
        let e = all_up(&rise_steps(&rates_of(&rising, 0.02), Container::Silo)).unwrap();
        assert_eq!(e.verdict(0.05), Verdict::Reproduced, "{e:?}");
        // A system with one run and no pooled scatter: not testable.
        let one = rates_of(
            &[(s(5.0, 0.0), 1.0, &[0.0]), (s(5.0, 45.0), 1.2, &[0.0])],
            0.02,
        );
        assert!(all_up(&rise_steps(&one, Container::Silo)).is_none());
    }

    /// Power by simulation of the test as implemented against the independent-steps
    /// formula: with two outlets (one step) they agree within the simulation's error;
    /// with three, the two steps share the middle outlet's ratio and are negatively
    /// correlated, so both rising is rarer than the product of their powers.
    #[test]
    fn simulated_power_matches_the_formula_only_where_steps_are_independent() {
        let design = |outlets: &[Real]| RateModel {
            sp: 0.041,
            df: 96,
            k0: 1.33,
            design: outlets
                .iter()
                .flat_map(|&d| {
                    [0.0, 70.0].map(|a| (System::of_parts(Container::Silo, d, a), 8usize))
                })
                .chain(
                    (0..12).map(|k| (System::of_parts(Container::Hopper, 5.0, k as Real), 8usize)),
                )
                .collect(),
        };
        let test = larger_test(Container::Silo);
        let share = |p: &[Real]| p.iter().filter(|&&x| x < 0.05).count() as Real / p.len() as Real;
        let two = design(&[5.0, 6.0]);
        assert_eq!(two.design.len(), 16);
        let sim = share(&two.simulate(&test, None, 4000, 1));
        let df = (16 * 7) as Real;
        let formula = RateModel {
            df: df as usize,
            ..two.clone()
        }
        .larger_formula(&[5.0, 6.0], 8.0);
        assert!(
            (sim - formula).abs() < 0.03,
            "one step: simulated {sim}, formula {formula}"
        );
        let three = design(&[5.0, 6.0, 7.0]);
        let sim = share(&three.simulate(&test, None, 4000, 2));
        let formula = RateModel {
            df: (18 * 7) as usize,
            ..three.clone()
        }
        .larger_formula(&[5.0, 6.0, 7.0], 8.0);
        assert!(
            sim < formula - 0.03,
            "two steps sharing a ratio: simulated {sim}, formula {formula}"
        );
        // More runs, more power; n for 80% is where the simulation says.
        let n = three.n_for_80(&test, 0.05).unwrap();
        let at = |n: usize| share(&three.simulate(&test, Some(n), 4000, 3));
        assert!(
            at(n + 2) >= 0.77 && at(n.saturating_sub(3).max(2)) < 0.8,
            "n = {n}"
        );
    }

    /// The C̃ row's edges: the stated test is the 95% interval inside ±10% of 1.32, so an
    /// interval from 1.1877 is consistent and one from 1.1890 reproduced; wholly outside
    /// is contradicted; no error is not testable.
    #[test]
    fn the_c_row_tests_its_interval_against_the_band() {
        let b = |c: Real, e: Real| Beverloo {
            angles: vec![0.0],
            c: vec![(c, e)],
            k_free: vec![(1.3, 0.1)],
            c_common: (c, e),
            k: vec![(1.3, 0.1)],
            dk: vec![(0.0, 0.0)],
            error: None,
            skipped: vec![],
            df: 207,
        };
        let units = 1e9 / 1e3f64.powf(1.5) / 10.0;
        let t = super::super::stats::t_quantile(0.975, 207.0);
        // An interval [lo, lo + 0.1699] in "cm".
        let row = |lo: Real| {
            let h = 0.08495;
            beverloo_rows(&b((lo + h) / units, h / t / units)).remove(0)
        };
        let v = |r: &Row| r.evidence.unwrap().verdict(0.05);
        assert_eq!(v(&row(1.1877)), Verdict::Consistent);
        assert_eq!(v(&row(1.1890)), Verdict::Reproduced);
        assert_eq!(v(&row(1.50)), Verdict::Contradicted);
        assert_eq!(
            v(&row(1.10)),
            Verdict::Consistent,
            "straddles the lower edge"
        );
        assert!(row(1.1877).test.contains("1.1880 – 1.4520"));
        assert!(
            row(1.1877).ours.contains("(1.1877 – 1.3576)"),
            "{}",
            row(1.1877).ours
        );
        let none = beverloo_rows(&b(4e-4, Real::NAN)).remove(0);
        assert!(none.evidence.is_none());
        // δk rows: excludes 0 and contains the paper's → reproduced; excludes the
        // paper's → contradicted; too wide → consistent.
        let dk = |v: Real, e: Real| {
            let mut x = b(4e-4, 1e-5);
            x.angles = vec![0.0, 45.0, 70.0];
            x.dk = vec![(0.0, 0.0), (v, e), (0.9, 0.04)];
            beverloo_rows(&x)[1].evidence.unwrap().verdict(0.05)
        };
        assert_eq!(dk(0.47, 0.03), Verdict::Reproduced);
        assert_eq!(dk(0.2, 0.03), Verdict::Contradicted);
        assert_eq!(dk(0.3, 0.3), Verdict::Consistent);
    }
}
