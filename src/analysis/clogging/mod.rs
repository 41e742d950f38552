//! Beyond the paper (issue #41, steps 4 and 5; `experiments/clogging.ron`, SPEC §9):
//! clogging by avalanche statistics.
//!
//! From the records of the clogging protocol ([`crate::protocol::ClogReport`]):
//! 1. per point (container, D, α), the avalanche sizes of every run pooled, the open
//!    avalanches right-censored; ⟨s⟩ with its exact interval, the clog probability and
//!    rate per grain, and the test of the exponential tail ([`sizes`]);
//! 2. ⟨s⟩(D) per angle by exp(C D²) and by the power-law divergence, by likelihood,
//!    compared by AIC ([`fits`]);
//! 3. which opening governs clogging: each angle's points against the flat silo's
//!    curve at D, at D + δk(α) d and at D⊥, the opening projected along the exit
//!    velocity that the tier `exits` measures ([`exits`]), with the power of each test
//!    ([`collapse`]);
//! 4. the clogs per grain of the flat silo against the quick tier's jam rate at the
//!    same D, where its runs lie beside the analysed folder ([`rates`]).
//!
//! Synthetic tests of every interval's coverage and every test's size and power are
//! in `tests.rs`.

mod analyse;
pub mod collapse;
pub mod exits;
mod figure;
pub mod fits;
pub mod rates;
mod report;
pub mod sizes;
pub mod study;
#[cfg(test)]
mod tests;
pub mod weibull;

pub use analyse::analyse;
pub use rates::two_rates;

/// The experiment's name: a results folder whose runs are this experiment's alone
/// gets this analysis.
pub const EXPERIMENT: &str = "clogging";
