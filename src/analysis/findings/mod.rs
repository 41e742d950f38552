//! The findings table of REPORT.md (issue #37): one row per finding of the paper, each
//! a test computed by one function here whose words in the table come from the same
//! code, its p-values shown raw and adjusted by Holm's method over the table's rows,
//! and the verdict read from the adjusted ones ([`crate::analysis::stats::Evidence::verdict`]).
//!
//! The family is every row with a test. Each row has two p-values: *for* the claim (the
//! null: the claim fails; a rejection reproduces it) and *against* it (the null: the
//! claim holds; a rejection contradicts it). Holm's adjustment is applied to each kind
//! over the family, so the chance of any false *reproduced* stays at or below 5%, and
//! the same for any false *contradicted*, whatever the dependence between the rows
//! ([`crate::analysis::stats::holm`]).
//!
//! Power ([`RateModel`]): the probability of a *reproduced* verdict if the paper's
//! effect were true, by simulation of the test as implemented on the tier's own design
//! (its systems, their runs, the pooled scatter), shown at the row's 5% and at 5%/m, the
//! level Holm asks of a row when no other row rejects.

mod beside;
mod beverloo;
mod model_error;
mod power;
mod profiles;
mod rates;
mod table;
#[cfg(test)]
mod tests;

pub use beside::{findings_csv, parse_findings_csv, quick_beside, BESIDE_TIER};
pub use beverloo::{beverloo_rows, PAPER_C, PAPER_MARGIN};
pub use model_error::{model_error, ratio_slope, surviving_shifts, Check, Measure, ModelError};
pub use power::{band_power, phi, RateModel, PAPER_DK, POWER_DRAWS, POWER_SEED};
pub(crate) use profiles::profile_rows;
pub use rates::{
    all_up, hopper_above_steps, larger_test, rate_rows, rise_ratios, rise_steps, rise_test, Step,
};
pub use table::{adjusted, table, verdicts, Beside, BesideRow, Power, Row};
