//! The findings table: its rows, their p-values adjusted by Holm over the family, the
//! verdicts read from them, and the Markdown.

use super::power::band_power;
use crate::analysis::stats::{holm, Evidence, Verdict, FAMILY_ALPHA};
use crate::analysis::{fmt_f, fmt_p};
use crate::math::Real;
use std::fmt::Write as _;

/// The title of REPORT's section on the model's error in the band rows
/// ([`super::model_error`]), to which the table points the verdicts it marks.
pub const MODEL_ERROR_SECTION: &str = "The model's error in the band rows";

/// How a row's power is known.
#[derive(Clone, Debug, PartialEq)]
pub enum Power {
    /// Not stated, with the reason (or "—").
    Text(String),
    /// Simulated: the row's *for* p-value in each draw (+∞ where the draw contradicts
    /// the claim or has no test), so that the power at a level α is the share below it.
    Draws(Vec<Real>),
    /// A test against a band about the paper's value, by its normal approximation
    /// ([`band_power`]).
    Band {
        /// The estimate's standard error.
        se: Real,
        /// The paper's value.
        centre: Real,
        /// The band's half-width, relative to `centre`.
        margin: Real,
        /// The error's degrees of freedom.
        df: Real,
    },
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
            Power::Band {
                se,
                centre,
                margin,
                df,
            } => Some(band_power(*se, *centre, *margin, *df, alpha)),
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

/// One row of another tier's findings table.
#[derive(Clone, Debug, PartialEq)]
pub struct BesideRow {
    /// The finding, in the paper's words: what rows are matched on.
    pub finding: String,
    /// That tier's estimate, with its interval.
    pub ours: String,
    /// Its verdict's word ([`Verdict::word`]).
    pub verdict: String,
    /// Why not testable, where it is not.
    pub why: String,
}

/// Another tier's findings: its name and its rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Beside {
    /// The tier.
    pub tier: String,
    /// Its rows, in its table's order.
    pub rows: Vec<BesideRow>,
}

impl Beside {
    /// The row for `finding`, if that tier has one.
    pub fn row(&self, finding: &str) -> Option<&BesideRow> {
        self.rows.iter().find(|r| r.finding == finding)
    }

    /// The findings whose verdict here differs from that tier's (a row it lacks counts
    /// as differing).
    pub fn disagreements(&self, rows: &[Row]) -> Vec<String> {
        rows.iter()
            .zip(verdicts(rows))
            .filter(|(r, v)| self.row(&r.finding).is_none_or(|b| b.verdict != v.word()))
            .map(|(r, _)| r.finding.clone())
            .collect()
    }
}

/// The findings table in Markdown, with its family and adjustment stated; with
/// `beside`, another tier's estimate and verdict in a column of their own (matched on
/// the finding), and the findings whose verdicts differ named below it. The verdicts of
/// the findings in `models` are marked as the model's alone
/// ([`super::model_error`]).
pub fn table(rows: &[Row], beside: Option<&Beside>, models: &[String]) -> String {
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
    let (head, rule) = match beside {
        Some(b) => (format!(" tier `{}`: ours; verdict |", b.tier), " --- |"),
        None => (String::new(), ""),
    };
    let _ = writeln!(
        r,
        "| finding | paper | ours (95% interval) | test | power | p for / against (raw) | p for / against (Holm) | verdict |{head}"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- | --- | --- | --- | --- |{rule}");
    let adj = adjusted(rows);
    for (row, a) in rows.iter().zip(&adj) {
        let (raw, holm, verdict) = match (row.evidence, a) {
            (Some(e), Some(a)) => (
                format!("{} / {}", fmt_p(e.for_claim), fmt_p(e.against)),
                format!("{} / {}", fmt_p(a.for_claim), fmt_p(a.against)),
                if models.contains(&row.finding) {
                    format!(
                        "{} (the model's: see *{}*)",
                        a.verdict(FAMILY_ALPHA).word(),
                        MODEL_ERROR_SECTION
                    )
                } else {
                    a.verdict(FAMILY_ALPHA).word().to_string()
                },
            ),
            _ => (
                "—".into(),
                "—".into(),
                format!("{}: {}", Verdict::NotTestable.word(), row.why),
            ),
        };
        let other = match beside.map(|b| b.row(&row.finding)) {
            Some(Some(o)) if o.why.is_empty() => format!(" {}; {} |", o.ours, o.verdict),
            Some(Some(o)) => format!(" {}; {}: {} |", o.ours, o.verdict, o.why),
            Some(None) => " — (no such row) |".into(),
            None => String::new(),
        };
        let _ = writeln!(
            r,
            "| {} | {} | {} | {} | {} | {raw} | {holm} | {verdict} |{other}",
            row.finding,
            row.paper,
            row.ours,
            row.test,
            row.power.cell(m)
        );
    }
    if let Some(b) = beside {
        let differ = b.disagreements(rows);
        let _ = writeln!(
            r,
            "\nThe tier `{}`'s column is its own findings table (`tables/findings.csv` of its \
             folder, as its `SHA256SUMS` vouches for it), Holm-adjusted over its own family. {}",
            b.tier,
            if differ.is_empty() {
                "Every verdict is the same in both tiers.".to_string()
            } else {
                format!("The two tiers' verdicts differ on: {}.", differ.join("; "))
            }
        );
    }
    r
}
