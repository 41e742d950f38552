//! One point of the speed–accuracy study: a variant (or the reference) on one system,
//! and its verdict in words.

use crate::analysis::stats::Equivalence;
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
    /// (W − W_ref)/W_ref and its standard error (both means independent).
    pub deviation: (Real, Real),
    /// The deviation as an estimate with its Welch degrees of freedom, and its
    /// equivalence verdict against ±[`super::W_MARGIN`] (two one-sided tests at 5%).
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

impl Point {
    /// Whether W is shown equivalent to the reference's within ±[`super::W_MARGIN`].
    pub fn within_margin(&self) -> bool {
        self.equivalence == Equivalence::Equivalent
    }

    /// Whether the variant may replace the reference on this evidence: identical, or
    /// W equivalent within the margin and jams not significantly more (or less)
    /// frequent (Fisher p ≥ 0.05, a weak check at these counts).
    pub fn usable(&self) -> bool {
        self.identical || (self.within_margin() && self.jam_p >= 0.05)
    }
}

/// A point's verdict in the tables: reference, identical, failed, not testable,
/// equivalent, or why not.
pub(super) fn verdict(p: &Point) -> &'static str {
    if p.variant == "reference" {
        "reference"
    } else if p.identical {
        "identical"
    } else if p.rates.rates.is_empty() {
        "failed"
    } else if !p.deviation.1.is_finite() || p.equivalence == Equivalence::NotTestable {
        // One realisation in every system of the point: no scatter to compare with.
        "not testable at this n"
    } else if p.usable() {
        "equivalent"
    } else {
        match p.equivalence {
            Equivalence::Different => "W differs",
            Equivalence::Unresolved => "not resolved at this n",
            _ => "jams differ",
        }
    }
}
