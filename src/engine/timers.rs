//! Per-stage wall time of the step, for `silo peer-run --profile`: where the next
//! speed-up should start. Never hashed, never read by the physics.

use std::time::Instant;

/// The stages [`StageTimes`] times, in step order.
pub const STAGES: [&str; 6] = [
    "1-2 kick and drift",
    "3 removal",
    "renumbering",
    "4 neighbour list",
    "5 (and 7) contact forces",
    "6 overlap guard",
];

/// Wall time spent in each of [`STAGES`] (and the closing kick, when it is not fused
/// into the contact stage), for `silo peer-run --profile`: where the next speed-up
/// should start. Timing reads the clock between stages only, so the bits do not change.
#[derive(Clone, Debug, Default)]
pub struct StageTimes {
    /// Seconds per stage, in [`STAGES`] order, then the separate closing kick.
    pub seconds: [f64; 7],
    pub(crate) at: Option<Instant>,
}

impl StageTimes {
    /// Names of the seven entries of [`StageTimes::seconds`].
    pub fn names() -> [&'static str; 7] {
        let mut n = ["7 closing kick"; 7];
        n[..6].copy_from_slice(&STAGES);
        n
    }
}
