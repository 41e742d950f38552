//! One time step, in one place: [`Scene::step`]'s stages, in the order of one
//! function, `advance`, which reads as their numbered list. Who runs the grain stages
//! is the executor's choice ([`crate::engine::executor`]); where the closing half kick goes is decided once, in
//! [`Scene::run_steps`].

use crate::engine::contact::Worst;
use crate::engine::executor::{Executor, List};
use crate::engine::integrate::Kick;
use crate::engine::scene::{ForceState, Scene};
use crate::engine::slots::RENUMBER_EVERY;
use crate::engine::staging::ForcesStart;
use crate::engine::timers::{Stage, StageTimes};
use crate::math::Real;

impl Scene {
    /// Turns the per-stage timers on (with zeroed times) or off.
    pub fn set_profile(&mut self, on: bool) {
        self.work.profile = on.then(Box::default);
    }

    /// The per-stage times, when profiling.
    pub fn profile(&self) -> Option<&StageTimes> {
        self.work.profile.as_deref()
    }

    /// Starts the clock of the next stage (when profiling).
    #[inline]
    fn lap_start(&mut self) {
        if let Some(p) = self.work.profile.as_mut() {
            p.start();
        }
    }

    /// Adds the time since the last lap to `stage` and restarts the clock.
    #[inline]
    fn lap(&mut self, stage: Stage) {
        if let Some(p) = self.work.profile.as_mut() {
            p.lap(stage);
        }
    }
}

/// Why a step could not be taken. The scene is left as it was at the failing step.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum StepError {
    /// An overlap beyond the bound: the time step is too large for the scene.
    #[error(
        "time step too large: with dt = {dt:.4e} s, grain {grain} overlaps {with} by \
         {overlap:.4e} m, beyond the bound of {bound:.4e} m, at t = {time:.6} s \
         (step {step}); use a smaller time-step fraction"
    )]
    Overlap {
        /// Time step (s).
        dt: Real,
        /// Overlap bound (m).
        bound: Real,
        /// The overlap found (m).
        overlap: Real,
        /// Id of the grain.
        grain: u32,
        /// What it overlaps ("grain 17", "wall 2").
        with: String,
        /// Simulated time (s).
        time: Real,
        /// Step number.
        step: u64,
    },
    /// A position or velocity became NaN or infinite.
    #[error("non-finite state of grain {grain} at t = {time:.6} s (step {step}), dt = {dt:.4e} s")]
    NonFinite {
        /// Id of the grain.
        grain: u32,
        /// Simulated time (s).
        time: Real,
        /// Step number.
        step: u64,
        /// Time step (s).
        dt: Real,
    },
}

/// Where a step's closing half kick (stage 7) goes, decided once per step by
/// [`Scene::run_steps`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Closing {
    /// Taken at the end of the step: v(t+Δt) is in the state the step leaves.
    AtEnd,
    /// Carried into the next step's drift, where the executor can take it there
    /// ([`Executor::Parts`]): one pass over the grains and, on several threads, one
    /// hand-over fewer. Never for the last step of a `run_steps`, so the scene is never
    /// seen with a kick carried.
    IntoNextDrift,
}

impl Scene {
    /// Advances the scene by one time step Δt with velocity Verlet.
    ///
    /// The stages, in this order:
    /// 1. half kick: v(t+Δt/2) = v(t) + (Δt/2)·F(t)/m, ω(t+Δt/2) = ω(t) + (Δt/2)·T(t)/I;
    /// 2. drift: x(t+Δt) = x(t) + Δt·v(t+Δt/2), wrapped into the periodic range;
    /// 3. removal: grains below `remove_below` are deleted (stable compaction); at
    ///    steps 1, 1 + [`RENUMBER_EVERY`], …, the grains are then renumbered into
    ///    spatial order (same state, stored so that neighbours sit in nearby slots);
    /// 4. neighbours: the pair list is rebuilt if a grain moved more than skin/2 (tested
    ///    by the drift, or shown not to be by the list's travel bound within one
    ///    `run_steps`);
    /// 5. forces F(t+Δt), T(t+Δt) at x(t+Δt) with the half-step velocities: gravity,
    ///    then grain pairs in pair-list order, then grain–wall contacts in
    ///    (slot, wall) order — a fixed order, so the sums are bit-reproducible;
    /// 6. guard: an overlap above `max_overlap` stops the run with [`StepError::Overlap`];
    /// 7. half kick: v(t+Δt) = v(t+Δt/2) + (Δt/2)·F(t+Δt)/m, and the same for ω.
    ///
    /// `step` is `run_steps(1)`; the order above is that of one function, `advance`.
    /// The stages on the grains (1–2, 5, 7) are the executor's
    /// ([`crate::engine::executor`]): one grain and one
    /// contact at a time ([`crate::engine::one_by_one`]), or, for grains of one size,
    /// in [`crate::engine::parts`] through the batched law ([`crate::engine::staging`],
    /// compiled also for AVX-512 and picked at run time: see [`crate::engine::kernel`]
    /// for why the bits do not change); the kicks and the drift are
    /// [`crate::engine::integrate`]'s, stage 3 [`crate::engine::slots`]', stage 4
    /// [`crate::engine::grid`]'s.
    pub fn step(&mut self) -> Result<(), StepError> {
        self.run_steps(1)
    }

    /// Takes `n` steps, stopping at the first error. Each step but the last carries
    /// its closing half kick into the next step's drift where the executor can
    /// (`Closing::IntoNextDrift`): the same bits as [`Scene::step`] `n` times. The
    /// scene is left with its wall springs in its own list, kicked or failed alike.
    pub fn run_steps(&mut self, n: u64) -> Result<(), StepError> {
        // Grains may have been moved since the last call: the drift tests them all.
        self.neighbours.travel = None;
        let mut carried = None;
        for k in 0..n {
            let closing = if k + 1 < n {
                Closing::IntoNextDrift
            } else {
                Closing::AtEnd
            };
            match self.advance(carried, closing) {
                Ok(c) => carried = c,
                Err(e) => {
                    self.settle_walls();
                    return Err(e);
                }
            }
        }
        debug_assert!(carried.is_none());
        self.settle_walls();
        Ok(())
    }

    /// One step, [`Scene::step`]'s stages in their order, `carried` the last step's
    /// closing half kick if it was carried into this one's drift; returns this one's
    /// if `closing` carries it. The scene is left as it was at a failing stage.
    fn advance(
        &mut self,
        carried: Option<Kick>,
        closing: Closing,
    ) -> Result<Option<Kick>, StepError> {
        self.lap_start();
        if self.forces == ForceState::Outdated {
            // F(t), T(t), for stage 1: a new scene or new walls.
            debug_assert!(carried.is_none());
            self.first_forces()?;
        }

        // 1–2. v(t+Δt/2) = v(t) + Δt/2·F(t)/m;  x(t+Δt) = x(t) + Δt·v(t+Δt/2)
        let drifted = Executor::of(self)
            .drift(self, carried)
            .map_err(|i| self.non_finite(i))?;
        // Kept through the removal and the renumbering (fewer grains; the same grains
        // in other slots, their reference positions with them); a rebuild makes it 0.
        self.neighbours.travel = drifted.list.travel();
        self.time += self.params.dt;
        self.steps += 1;
        self.grain_steps += self.particles.len() as u64;
        self.lap(Stage::KickAndDrift);

        // 3. Removal, then, every RENUMBER_EVERY steps from the first, grains into
        // spatial order. After a removal, stage 4 tests the survivors.
        let mut list = drifted.list;
        if drifted.below {
            self.remove_below(self.params.remove_below.unwrap_or(Real::NEG_INFINITY));
            list = List::Untested;
            self.lap(Stage::Removal);
        }
        if (self.steps - 1).is_multiple_of(RENUMBER_EVERY) {
            self.renumber_grains();
            self.lap(Stage::Renumbering);
        }

        // 4. Neighbours.
        self.neighbours_stage(list);
        self.lap(Stage::Neighbours);

        // 5. F(t+Δt), T(t+Δt) (one by one where no grain is left to take in parts).
        let ex = Executor::of(self);
        let worst = ex.contacts(self, drifted.start);
        self.forces = ForceState::Current;
        self.lap(Stage::Contacts);

        // 6. The guard.
        self.check_overlap(worst)?;
        self.lap(Stage::Guard);

        // 7. v(t+Δt) = v(t+Δt/2) + Δt/2·F(t+Δt)/m;  ω likewise with T/I
        match (ex, closing) {
            (Executor::Parts { kick, .. }, Closing::IntoNextDrift) => Ok(Some(kick)),
            _ => {
                ex.kick(self);
                self.lap(Stage::ClosingKick);
                Ok(None)
            }
        }
    }

    /// Stages 4–6 before a step whose F(t), T(t) are not known: the pair list, the
    /// forces of the current state (springs advanced, as at any evaluation), the guard.
    fn first_forces(&mut self) -> Result<(), StepError> {
        self.neighbours_stage(List::Untested);
        self.lap(Stage::Neighbours);
        let worst = Executor::of(self).contacts(self, ForcesStart::Unset);
        self.forces = ForceState::Current;
        self.lap(Stage::Contacts);
        let guard = self.check_overlap(worst);
        self.lap(Stage::Guard);
        guard
    }

    /// Stage 5 alone, on the current pair list: gravity, then every pair's and every
    /// grain–wall contact's force and torque, in the fixed order, springs advanced.
    /// Returns the largest overlap (for benchmarks of the contact kernel).
    pub fn contact_forces(&mut self) -> Worst {
        let worst = Executor::of(self).contacts(self, ForcesStart::Unset);
        self.settle_walls();
        worst
    }

    /// Stage 4: rebuilds the pair list where the drift found it stale, or tests it
    /// where the drift did not.
    fn neighbours_stage(&mut self, list: List) {
        match list {
            List::Stale => self.rebuild_neighbours(),
            List::Fresh(_) => {}
            List::Untested => {
                self.update_neighbours();
            }
        }
    }

    /// Stage 4 with its own test: rebuilds the pair list if a grain moved more than
    /// skin/2 since the last build. Returns whether it rebuilt.
    pub fn update_neighbours(&mut self) -> bool {
        let periodic = self.periodic_x;
        let stale = self.neighbours.stale(&self.particles.pos, periodic);
        if stale {
            self.rebuild_neighbours();
        }
        stale
    }

    /// Rebuilds the pair list now, whether or not it is stale (for benchmarks).
    pub fn rebuild_neighbours(&mut self) {
        let p = &self.particles;
        let team = self.work.parts.team();
        self.neighbours
            .build_on(&p.pos, &p.radius, self.periodic_x, team);
    }

    /// The error of a drift that left grain slot `i` not finite.
    fn non_finite(&self, i: usize) -> StepError {
        StepError::NonFinite {
            grain: self.particles.id[i],
            time: self.time,
            step: self.steps,
            dt: self.params.dt,
        }
    }

    /// Stage 6: the overlap guard, the one test of `max_overlap`: the step stops where
    /// the largest overlap is above it.
    fn check_overlap(&self, worst: Worst) -> Result<(), StepError> {
        let p = &self.particles;
        if worst.overlap > self.params.max_overlap {
            let with = match worst.other {
                Some((true, w)) => format!("wall {w}"),
                Some((false, j)) => format!("grain {}", p.id[j]),
                None => String::new(),
            };
            return Err(StepError::Overlap {
                dt: self.params.dt,
                bound: self.params.max_overlap,
                overlap: worst.overlap,
                grain: p.id[worst.slot],
                with,
                time: self.time,
                step: self.steps,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::engine::geometry::{Cell, Container};
    use crate::engine::material::Material;
    use crate::engine::scene::Params;
    use crate::pour::pour;

    /// The grains' diameter (m).
    pub(crate) const D: Real = 1e-3;

    /// 300 grains poured into the paper's silo and run until they press on each other
    /// and on the walls, with springs loaded.
    pub(crate) fn settling() -> Scene {
        let m = Material::PAPER;
        let cell = Cell::paper(Container::Silo, 5.5, 0.0).unwrap();
        let grains = pour(&cell, &m, 300, D, 7, 0.05).unwrap();
        let mut s = Scene::new(
            grains,
            cell.walls(false),
            cell.periodic_x(),
            m,
            Params::for_grains(&m, D, 0.1),
        );
        s.run_steps(80_000).unwrap();
        s
    }

    /// `run_steps` leaves each closing half kick to the next step's drift; the state
    /// after it is the same bits as after as many single steps, on one thread and on
    /// several, cut into as many parts or more (where each part also computes the pairs
    /// that reach into it from the one before).
    #[test]
    fn carried_kicks_and_parts_keep_the_bits() {
        let s = settling();
        let mut one = s.clone();
        for _ in 0..300 {
            one.step().unwrap();
        }
        for (threads, parts) in [(1, 1), (1, 3), (2, 2), (2, 5), (3, 3)] {
            let mut t = s.clone();
            t.set_threads_and_parts(threads, parts).unwrap();
            t.run_steps(300).unwrap();
            assert_eq!(
                t.state_hash(),
                one.state_hash(),
                "{threads} threads, {parts} parts"
            );
        }
    }
}
