//! Who runs a step's stages on the grains: one grain and one contact at a time
//! (`Executor::OneByOne`, grains of any sizes) or, for grains of one size, the
//! batched law in parts that threads take (`Executor::Parts`). Each executor has the
//! step's three grain stages, `Executor::drift` (1–2), `Executor::contacts` (5) and
//! `Executor::kick` (7), with the same operations, so the same bits; the order of
//! the stages is [`crate::engine::pipeline`]'s.

use crate::engine::contact::Worst;
use crate::engine::integrate::{self, kick_drift, kick_each, Kick, Kicks, Moves};
use crate::engine::material::WallConstants;
use crate::engine::parts::Forces;
use crate::engine::scene::Scene;
use crate::engine::staging::ForcesStart;
use crate::engine::workspace::Path;
use crate::math::{Real, Vec3};

/// The executor of one step's grain stages.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Executor {
    /// Grains of several sizes (or none, or [`Path::OneByOne`]): the per-grain kicks
    /// and drift, the one-contact law ([`crate::engine::one_by_one`]).
    OneByOne,
    /// Grains of one size, in [`crate::engine::parts`].
    Parts {
        /// The one radius (m).
        r: Real,
        /// The one mass (kg).
        m: Real,
        /// Their half kick, Δt/2·(1/m, 1/I): one value, the per-grain loop's bits.
        kick: Kick,
    },
}

/// What the drift found out about the pair list (stage 4 acts on it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum List {
    /// No grain moved more than skin/2 since the build; every grain is within this
    /// bound of its position then ([`crate::engine::grid::Neighbours::travel`]).
    Fresh(Real),
    /// Some grain moved more than skin/2: rebuild.
    Stale,
    /// Not tested (the one-by-one drift, or grains removed since): stage 4 tests it.
    Untested,
}

impl List {
    /// The travel bound it gives, if any.
    pub(crate) fn travel(self) -> Option<Real> {
        match self {
            List::Fresh(travel) => Some(travel),
            List::Stale | List::Untested => None,
        }
    }
}

/// What the drift leaves: whether a grain is below the removal height, what it found
/// out about the pair list, and what the force arrays hold for the contact stage.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Drifted {
    /// Whether a grain is below the removal height.
    pub(crate) below: bool,
    /// The pair list's state.
    pub(crate) list: List,
    /// What the force and torque arrays hold.
    pub(crate) start: ForcesStart,
}

impl Executor {
    /// The executor for `s`'s grains as they are now.
    pub(crate) fn of(s: &Scene) -> Executor {
        let p = &s.particles;
        match p.uniform() {
            Some((r, m)) if s.work.path == Path::Batched && !p.is_empty() => {
                let half = 0.5 * s.params.dt;
                Executor::Parts {
                    r,
                    m,
                    kick: Kick {
                        vel: half * p.inv_mass[0],
                        omega: half * p.inv_inertia[0],
                    },
                }
            }
            _ => Executor::OneByOne,
        }
    }

    /// Stages 1–2, after the last step's closing half kick if it was `carried` here:
    /// v(t+Δt/2) = v(t) + Δt/2·F(t)/m (twice where carried: stage 7 of one step and
    /// stage 1 of the next add Δt/2·F/m to v one after the other, whoever takes them:
    /// the same bits), ω likewise, x(t+Δt) = x(t) + Δt·v(t+Δt/2), wrapped. Grains in
    /// parts also get their weights into their forces and the pair list's test
    /// ([`crate::engine::parts::Parts::drift`]). Returns the slot of the first grain
    /// whose state is not finite, if one is not.
    pub(crate) fn drift(self, s: &mut Scene, carried: Option<Kick>) -> Result<Drifted, usize> {
        let dt = s.params.dt;
        let periodic = s.periodic_x;
        let below = s.params.remove_below.unwrap_or(Real::NEG_INFINITY);
        let p = &mut s.particles;
        match self {
            Executor::Parts { m, kick, .. } => {
                let moves = Moves {
                    kicks: match carried {
                        Some(_) => Kicks::ClosingAndOpening(kick),
                        None => Kicks::Opening(kick),
                    },
                    dt,
                    periodic,
                    below,
                    // The contact stage's m·g (see `contacts`).
                    weight: m * s.params.gravity,
                };
                let reference = s.neighbours.reference(p.len());
                let (below, travel) = s.work.parts.drift(p, &moves, reference)?;
                Ok(Drifted {
                    below,
                    list: travel.map_or(List::Stale, List::Fresh),
                    start: ForcesStart::Weighed,
                })
            }
            Executor::OneByOne => {
                // Not in parts any more (no grains left): the last step's kick first.
                if let Some(k) = carried {
                    integrate::kick(&mut p.vel, k.vel, &p.force);
                    integrate::kick(&mut p.omega, k.omega, &p.torque);
                }
                let below = kick_drift(p, 0.5 * dt, dt, periodic, below)?;
                Ok(Drifted {
                    below,
                    list: List::Untested,
                    start: ForcesStart::Unset,
                })
            }
        }
    }

    /// Stage 5 on the current pair list: F(t+Δt), T(t+Δt) at x(t+Δt) with the
    /// half-step velocities, gravity first, then grain pairs in pair-list order, then
    /// grain–wall contacts in (slot, wall) order, the springs advanced. `start`: what
    /// the force arrays hold (the one-by-one stage writes gravity in any case).
    /// Returns the largest overlap, the first largest in that order.
    pub(crate) fn contacts(self, s: &mut Scene, start: ForcesStart) -> Worst {
        assert_eq!(
            s.walls.len(),
            s.wall_contacts.len(),
            "walls changed without Scene::set_walls"
        );
        let Executor::Parts { r, m, .. } = self else {
            s.settle_walls();
            let g = s.params.gravity;
            let p = &mut s.particles;
            for i in 0..p.len() {
                p.force[i] = p.mass[i] * g;
                p.torque[i] = Vec3::ZERO;
            }
            let mut worst = s.pair_forces_one_by_one();
            let walls = s.wall_forces_one_by_one();
            if walls.overlap > worst.overlap {
                worst = walls;
            }
            return worst;
        };
        let p = &mut s.particles;
        let (span, version) = (s.neighbours.span, s.neighbours.version);
        let (pairs, springs) = s.neighbours.spring_buffers();
        let forces = Forces {
            c: s.contact,
            wall_c: WallConstants::of(&s.wall_contacts),
            dt: s.params.dt,
            periodic: s.periodic_x,
            gravity: s.params.gravity,
            r,
            m,
            start,
            pos: &p.pos,
            vel: &p.vel,
            omega: &p.omega,
            force: &mut p.force,
            torque: &mut p.torque,
            pairs,
            span,
            version,
            springs,
            walls: &s.walls,
            wall_springs: &mut s.wall_springs,
        };
        s.work.parts.forces(forces)
    }

    /// Stage 7: v(t+Δt) = v(t+Δt/2) + Δt/2·F(t+Δt)/m; ω likewise with T/I.
    pub(crate) fn kick(self, s: &mut Scene) {
        let p = &mut s.particles;
        match self {
            Executor::Parts { kick, .. } => s.work.parts.kick(p, kick),
            Executor::OneByOne => {
                let half = 0.5 * s.params.dt;
                kick_each(&mut p.vel, half, &p.inv_mass, &p.force);
                kick_each(&mut p.omega, half, &p.inv_inertia, &p.torque);
            }
        }
    }
}

impl Scene {
    /// Uses the one-contact law even for grains of one size (`true`), or the batched
    /// one (`false`, the default): for tests that the two agree bit for bit.
    pub fn set_one_by_one(&mut self, on: bool) {
        self.work.path = if on { Path::OneByOne } else { Path::Batched };
    }

    /// Makes the scene's wall springs the last force evaluation's, if its parts kept
    /// them (see [`Parts::settle_walls`](crate::engine::parts::Parts::settle_walls)).
    pub(crate) fn settle_walls(&mut self) {
        self.work.parts.settle_walls(&mut self.wall_springs);
    }
}
