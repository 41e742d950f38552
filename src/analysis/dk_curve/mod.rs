//! Beyond the paper (issue #42, `experiments/dk_curve.ron`): the whole δk(α) curve of
//! the bevelled silo, to 85°, at three frictions.
//!
//! Per friction μ (the manifest's own material the anchor, each `friction` variant
//! another): δk(α) = k(0) − k(α) from the Beverloo fits of [`crate::analysis::beverloo`]
//! with its bootstrap errors and draws; the edge of the flat silo's stagnant zone θ_s
//! from its velocity profiles ([`stagnant`]). Then one family of tests, Holm-adjusted
//! ([`study`]): δk at the steepest angle against the α = 90° limit 2τ (equivalence
//! within [`study::ASYMPTOTE_MARGIN`], and the two-sided test), per μ; and whether the
//! curves collapse when α is measured against θ_s ([`collapse`]: α itself, α/θ_s,
//! α − θ_s), each a Wald test with the bootstrap's joint covariance and its power
//! against the other reading.
//!
//! The realisations are independent runs (no shared packings); a variant's run starts
//! from the same pour seed as the anchor's of the same system and replica, and the
//! report measures the correlation that leaves between their rates.

mod analyse;
pub mod collapse;
mod report;
pub mod stagnant;
pub mod study;
#[cfg(test)]
mod tests;

pub use analyse::analyse;

/// The experiment's name: a results folder whose runs are this experiment's alone
/// gets this analysis.
pub const EXPERIMENT: &str = "dk_curve";
