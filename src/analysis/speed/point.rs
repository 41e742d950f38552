//! One point of the speed–accuracy study: a variant (or the reference) on one system,
//! and its verdict in words.

use crate::analysis::stats::{Equivalence, Estimate};
use crate::analysis::SystemRates;
use crate::math::Real;

/// One variant (or the reference) on one system.
#[derive(Clone, Debug)]
pub struct Point {
    /// Variant name; `reference` for the manifest's own values.
    pub variant: String,
    /// The knob it turns (`reference` for the reference).
    pub knob: String,
    /// The knob's value, in words.
    pub value: String,
    /// Rates and outcomes.
    pub rates: SystemRates,
    /// (W − W_ref)/W_ref and its standard error: `estimate`'s value and error.
    pub deviation: (Real, Real),
    /// The deviation with its degrees of freedom: paired where the variant is, else of
    /// two independent means (Welch).
    pub estimate: Estimate,
    /// This system's own equivalence test against ±[`super::W_MARGIN`] (two one-sided
    /// tests at 5%, not adjusted for the other tests): descriptive; the verdict is the
    /// knob's ([`super::Knob`]).
    pub equivalence: Equivalence,
    /// Half-width of the deviation's 90% interval (NaN without one).
    pub deviation_h90: Real,
    /// Median grain-steps per discharge, pour to end, over the finished realisations
    /// (all, when none finished).
    pub cost: Real,
    /// Median grain-steps of the pour and settling alone.
    pub settle_cost: Real,
    /// Median grain-steps per realisation as run (before sharing packings).
    pub run_cost: Real,
    /// Median over replicas of this point's grain-steps over the reference's for the
    /// same replica (same seed), over the replicas that finished in both (a jammed
    /// discharge ends early): the cost relative to the reference; NaN when none did.
    pub cost_ratio: Real,
    /// Two-sided Fisher exact p-value of "jams as often as the reference".
    pub jam_p: Real,
    /// Median wall time per realisation (s), when timings are present.
    pub wall: Option<Real>,
    /// Whether what is measured equals the reference's bit for bit, replica by replica:
    /// the same remaining count n(t) at every record time and the same W.
    pub identical: bool,
    /// On the Pareto front of (cost, |ΔW|/W) among the points of its system.
    pub pareto: bool,
    /// A paired variant's comparison with the reference, replica by replica (both
    /// discharged from one packing): ΔW/W = W_variant/W_reference − 1 per pair, its
    /// paired t interval and the partners' correlation. `deviation` and `equivalence`
    /// are then this comparison's.
    pub paired: Option<crate::analysis::paired::Paired>,
}

/// A point's verdict in the tables: reference, identical, failed or "every run jammed"
/// (no W, so not testable, unless its knob's jams differ) from the point itself, else
/// its knob's, from the decision table ([`super::Knob`]: all of the knob's
/// systems at once, Holm-adjusted over the knobs).
pub(super) fn verdict(study: &super::Study, p: &Point) -> &'static str {
    if p.variant == "reference" {
        "reference"
    } else if p.identical {
        "identical"
    } else if p.rates.rates.is_empty() && p.rates.jammed > 0 && p.rates.finished == 0 {
        // No W to test, but the knob's jams per grain are tested without one.
        match study.knob(&p.variant).map(|k| k.verdict) {
            Some(super::KnobVerdict::JamsDiffer) => "jams differ (every run jammed: no W)",
            _ => "not testable: every run jammed",
        }
    } else if p.rates.rates.is_empty() {
        "failed"
    } else {
        study
            .knob(&p.variant)
            .map_or("not testable at this n", |k| k.verdict.word())
    }
}
