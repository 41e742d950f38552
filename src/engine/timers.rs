//! Per-stage wall time of the step, for `silo peer-run --profile`: where the next
//! speed-up should start. Never hashed, never read by the physics.

use std::ops::Index;
use std::time::Instant;

/// A timed stage of the step ([`crate::engine::scene::Scene::step`]'s numbered list),
/// in step order; its discriminant is its entry in [`StageTimes::seconds`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Stages 1–2: the half kick and the drift (with a carried closing kick).
    KickAndDrift = 0,
    /// Stage 3: removal below the removal height.
    Removal = 1,
    /// Stage 3, every [`crate::engine::slots::RENUMBER_EVERY`] steps: the renumbering.
    Renumbering = 2,
    /// Stage 4: the pair list, tested and rebuilt.
    Neighbours = 3,
    /// Stage 5: the contact forces.
    Contacts = 4,
    /// Stage 6: the overlap guard.
    Guard = 5,
    /// Stage 7: the closing half kick, where the step takes it (not carried).
    ClosingKick = 6,
}

impl Stage {
    /// Every stage, in step order (the order of [`StageTimes::seconds`]).
    pub const ALL: [Stage; 7] = [
        Stage::KickAndDrift,
        Stage::Removal,
        Stage::Renumbering,
        Stage::Neighbours,
        Stage::Contacts,
        Stage::Guard,
        Stage::ClosingKick,
    ];

    /// The stage's name in the profile's table.
    pub fn name(self) -> &'static str {
        match self {
            Stage::KickAndDrift => "1-2 kick and drift",
            Stage::Removal => "3 removal",
            Stage::Renumbering => "renumbering",
            Stage::Neighbours => "4 neighbour list",
            Stage::Contacts => "5 contact forces",
            Stage::Guard => "6 overlap guard",
            Stage::ClosingKick => "7 closing kick",
        }
    }
}

/// Wall time spent in each [`Stage`], for `silo peer-run --profile`: where the next
/// speed-up should start. Timing reads the clock between stages only, so the bits do
/// not change.
#[derive(Clone, Debug, Default)]
pub struct StageTimes {
    /// Seconds per stage, in [`Stage::ALL`] order (index them with a [`Stage`]).
    pub seconds: [f64; 7],
    /// When the running stage started.
    at: Option<Instant>,
}

impl StageTimes {
    /// Names of the seven entries of [`StageTimes::seconds`].
    pub fn names() -> [&'static str; 7] {
        Stage::ALL.map(Stage::name)
    }

    /// Starts the clock of the next stage.
    #[inline]
    pub(crate) fn start(&mut self) {
        self.at = Some(Instant::now());
    }

    /// Adds the time since the last lap (or start) to `stage` and restarts the clock.
    #[inline]
    pub(crate) fn lap(&mut self, stage: Stage) {
        let now = Instant::now();
        if let Some(at) = self.at {
            self.seconds[stage as usize] += (now - at).as_secs_f64();
        }
        self.at = Some(now);
    }
}

impl Index<Stage> for StageTimes {
    type Output = f64;

    /// The seconds spent in `stage`.
    fn index(&self, stage: Stage) -> &f64 {
        &self.seconds[stage as usize]
    }
}
