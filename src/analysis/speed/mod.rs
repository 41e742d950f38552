//! The speed–accuracy study: every variant's rate W against the reference's, with the
//! cost of a discharge, the Pareto front and what common random numbers buy.
//!
//! The cost is counted, not timed: grain-steps per discharge (pour, settling and
//! discharge), a pure function of the records, so the table and chart are the same
//! bytes on every run. Wall time is proportional to it at a fixed skin (the benchmark's
//! rate converts one into the other); measured wall times go to a separate table that
//! is not hashed (`speed_accuracy_wall.csv`), because they differ from run to run.

mod decision;
mod output;
mod paired;
mod point;
mod ratios;
mod report;
mod study;
#[cfg(test)]
mod tests;

pub use decision::{jam_rate, poisson_rates_p, Adjusted, Knob, KnobVerdict, MIN_REPLICAS};
pub use output::{chart, table, wall_table};
pub(crate) use paired::ratio_table;
pub use point::Point;
pub use ratios::{RatioPoint, RATIO_MARGIN};
pub(crate) use report::{knob_table, points_table};
pub use report::{report_section, QUICK_USES};
pub use study::{
    chosen, fisher_exact, study, study_of_plan, SharedPackings, Study, EXPERIMENT, W_MARGIN,
};
