//! One time step, in one place.

use crate::engine::contact::{hertz_mindlin, torque, Kinematics, WallSpring, Worst};
use crate::engine::geometry::periodic::wrap_dx;
use crate::engine::integrate::{self, kick_drift, kick_each, Moves};
use crate::engine::parts::Forces;
use crate::engine::scene::Scene;
use crate::engine::timers::StageTimes;
use crate::math::{rsqrt, Real, Vec3};
use std::time::Instant;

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
            p.at = Some(Instant::now());
        }
    }

    /// Adds the time since the last lap to `stage` and restarts the clock.
    #[inline]
    fn lap(&mut self, stage: usize) {
        if let Some(p) = self.work.profile.as_mut() {
            let now = Instant::now();
            if let Some(at) = p.at {
                p.seconds[stage] += (now - at).as_secs_f64();
            }
            p.at = Some(now);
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

/// Steps between renumberings of the grains into spatial order (see [`Scene::step`]).
/// **(choice)**: grains move well under a diameter in this many steps at this study's
/// speeds and time steps (200 × 1.42e-6 s at 0.5 m/s is 0.14 d), and the renumbering's
/// sorts are under 0.5% of a one-thread profile of the flowing silo at this interval.
pub const RENUMBER_EVERY: u64 = 200;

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
    /// `step` is `run_steps(1)`; the order above is that of one function, `advance`. The
    /// stages themselves are [`crate::engine::integrate`] (1, 2, 7), [`crate::engine::grid`] (4) and the
    /// contact law ([`crate::engine::contact`], batched by [`crate::engine::staging`]).
    /// The stages of grains of one size run in [`crate::engine::parts`], compiled also for
    /// AVX-512 and picked at run time (see [`crate::engine::kernel`] for why the bits do not
    /// change).
    pub fn step(&mut self) -> Result<(), StepError> {
        self.run_steps(1)
    }

    /// [`Scene::step`], where `pending` is the last step's closing half kick if it was
    /// left to this step's drift to take (stage 7 of one step and stage 1 of the next
    /// add Δt/2·F/m to v one after the other, whoever takes them: the same bits), and,
    /// with `defer`, this step's closing half kick is left to the next in the same way
    /// where the batched path would take it: returned, not taken. Only
    /// [`Scene::run_steps`] defers, never after its last step, so the scene is never
    /// seen with a kick pending.
    fn advance(
        &mut self,
        pending: Option<(Real, Real)>,
        defer: bool,
    ) -> Result<Option<(Real, Real)>, StepError> {
        if !self.forces_current {
            debug_assert!(pending.is_none());
            self.compute_forces(None, None, false)?;
        }
        let dt = self.params.dt;
        let half = 0.5 * dt;
        let periodic = self.periodic_x;
        let batched = self.batched();
        self.lap_start();
        let p = &mut self.particles;

        // 1–2. v(t+Δt/2) = v(t) + Δt/2·F(t)/m;  x(t+Δt) = x(t) + Δt·v(t+Δt/2)
        let below = self.params.remove_below.unwrap_or(Real::NEG_INFINITY);
        // One mass and inertia: one (Δt/2·(1/m), Δt/2·(1/I)), the per-grain loop's bits.
        let kick = batched.then(|| (half * p.inv_mass[0], half * p.inv_inertia[0]));
        let reference = self.neighbours.reference(p.len());
        let drifted = match (kick, p.uniform()) {
            (Some(kick), Some((_, m))) => {
                let moves = Moves {
                    kick,
                    twice: pending.is_some(),
                    dt,
                    periodic,
                    below,
                    // The contact stage's m·g (see `contacts`).
                    weight: m * self.params.gravity,
                };
                self.work.parts.drift(p, &moves, reference)
            }
            _ => {
                // Not batched any more (no grains left): the last step's kick first.
                if let Some((km, ki)) = pending {
                    integrate::kick(&mut p.vel, km, &p.force);
                    integrate::kick(&mut p.omega, ki, &p.torque);
                }
                kick_drift(p, half, dt, periodic, below).map(|b| (b, None))
            }
        };
        let (any_below, travel) = match drifted {
            Ok(drifted) => drifted,
            Err(i) => {
                let grain = p.id[i];
                self.settle_walls();
                return Err(StepError::NonFinite {
                    grain,
                    time: self.time,
                    step: self.steps,
                    dt,
                });
            }
        };
        // Kept through the removal and the renumbering (fewer grains; the same grains
        // in other slots, their reference positions with them); a rebuild makes it 0.
        self.neighbours.travel = travel;
        self.time += dt;
        self.steps += 1;
        self.grain_steps += p.len() as u64;
        self.lap(0);

        // 3. Removal.
        if any_below {
            self.remove_below(below);
            self.lap(1);
        }
        // Every RENUMBER_EVERY steps, from the first: grains into spatial order.
        if (self.steps - 1).is_multiple_of(RENUMBER_EVERY) {
            self.renumber_grains();
            self.lap(2);
        }

        // 4–6. Neighbours, forces, guard (and, batched, 7 with the forces). Without a
        // removal, the drift's staleness test is the one stage 4 would make (same
        // positions, same reference; no bound: stale); after one, stage 4 tests the
        // survivors.
        let stale = (kick.is_some() && !any_below).then_some(travel.is_none());
        if self.compute_forces(kick, stale, defer)? {
            return Ok(kick.filter(|_| defer));
        }

        // 7. v(t+Δt) = v(t+Δt/2) + Δt/2·F(t+Δt)/m;  ω likewise with T/I
        let p = &mut self.particles;
        kick_each(&mut p.vel, half, &p.inv_mass, &p.force);
        kick_each(&mut p.omega, half, &p.inv_inertia, &p.torque);
        self.lap(6);
        Ok(None)
    }

    /// Whether the step takes the batched path ([`crate::engine::parts`]): grains of one size.
    fn batched(&self) -> bool {
        self.particles.uniform().is_some() && !self.work.one_by_one && !self.particles.is_empty()
    }

    /// Takes `n` steps, stopping at the first error.
    /// Each step but the last leaves its closing half kick to the next step's drift
    /// (one pass over the grains and, on several threads, one hand-over fewer; the
    /// same bits as [`Scene::step`] `n` times).
    pub fn run_steps(&mut self, n: u64) -> Result<(), StepError> {
        // Grains may have been moved since the last call: the drift tests them all.
        self.neighbours.travel = None;
        let mut pending = None;
        for k in 0..n {
            pending = self.advance(pending, k + 1 < n)?;
        }
        debug_assert!(pending.is_none());
        Ok(())
    }

    /// Renumbers the grains into spatial order: rows of height 2R_max in z from the
    /// bottom, cells of width 2R_max in x from left to right (both from the origin),
    /// slots kept in their order within a cell. The pair list, its springs and the
    /// wall springs follow the grains. A function of the positions and the previous
    /// slot order alone (not of the skin, the list's cells or the thread count), so the
    /// sums that follow are too; the state itself is unchanged, only stored in another
    /// order.
    fn renumber_grains(&mut self) {
        let p = &self.particles;
        let h = 2.0 * p.radius.iter().copied().fold(0.0, Real::max);
        if p.len() < 2 || h.is_nan() || h <= 0.0 {
            return;
        }
        let keys = &mut self.work.keys;
        keys.clear();
        keys.extend(
            p.pos
                .iter()
                .enumerate()
                .map(|(k, x)| ((x.z / h).floor() as i64, (x.x / h).floor() as i64, k as u32)),
        );
        let mut order = std::mem::take(&mut self.work.order);
        order.clear();
        // Sorted by (row, cell, slot): a counting sort over the (row, cell) boxes, slots
        // in increasing order within each (a stable pass), where the boxes are not
        // many more than the grains; else a comparison sort (distinct keys, the slot
        // breaks ties: an unstable sort is deterministic). The same order either way.
        let (mut lo, mut hi) = ((i64::MAX, i64::MAX), (i64::MIN, i64::MIN));
        for &(row, cell, _) in keys.iter() {
            lo = (lo.0.min(row), lo.1.min(cell));
            hi = (hi.0.max(row), hi.1.max(cell));
        }
        let rows = hi.0.abs_diff(lo.0).saturating_add(1);
        let cells = hi.1.abs_diff(lo.1).saturating_add(1);
        let boxes = rows.saturating_mul(cells);
        if boxes <= 4 * keys.len() as u64 + 64 {
            let at = |&(row, cell, _): &(i64, i64, u32)| {
                (row.abs_diff(lo.0) * cells + cell.abs_diff(lo.1)) as usize
            };
            let count = &mut self.work.boxes;
            count.clear();
            count.resize(boxes as usize + 1, 0);
            for key in keys.iter() {
                count[at(key) + 1] += 1;
            }
            for b in 0..boxes as usize {
                count[b + 1] += count[b];
            }
            order.resize(keys.len(), 0);
            for key in keys.iter() {
                let b = &mut count[at(key)];
                order[*b as usize] = key.2;
                *b += 1;
            }
        } else {
            keys.sort_unstable();
            order.extend(keys.iter().map(|key| key.2));
        }
        if order
            .iter()
            .enumerate()
            .all(|(k, &slot)| slot as usize == k)
        {
            self.work.order = order;
            return;
        }
        self.apply_order(&order);
        self.work.order = order;
    }

    /// Stores grain `order[k]` in slot k (a permutation of the slots), with the pair
    /// list, its springs and the wall springs following the grains.
    pub(crate) fn apply_order(&mut self, order: &[u32]) {
        self.settle_walls();
        self.particles.permute(order, &mut self.work.scratch);
        let new_slot = self.neighbours.renumber(order);
        // Wall springs: in (slot, wall) order again, in the new slots.
        for w in &mut self.wall_springs {
            w.slot = new_slot[w.slot as usize];
        }
        self.wall_springs.sort_unstable_by_key(|w| (w.slot, w.wall));
    }

    /// Makes the scene's wall springs the last force evaluation's, if its parts kept
    /// them (see [`Parts::settle_walls`](crate::engine::parts::Parts::settle_walls)).
    pub(crate) fn settle_walls(&mut self) {
        self.work.parts.settle_walls(&mut self.wall_springs);
    }

    fn remove_below(&mut self, below: Real) {
        self.settle_walls();
        let mut map = std::mem::take(&mut self.work.new_slot);
        let n = self.particles.compact(|_, x| x.z < below, &mut map);
        self.removed += n;
        self.neighbours.compact(&map);
        self.wall_springs
            .retain_mut(|w| match map[w.slot as usize] {
                Some(s) => {
                    w.slot = s;
                    true
                }
                None => false,
            });
        self.work.new_slot = map;
    }

    /// Stages 4–6 of [`Scene::step`]: F(t), T(t) for the current positions and
    /// velocities, updating the springs. Batched, with `kick` = Δt/2·(1/m, 1/I) (given
    /// only after this step's batched drift, which left each grain's weight in its
    /// force), it also takes stage 7 when the guard passes (with `defer`, leaves it to
    /// the caller), and returns whether it did. `stale`: whether the pair list is
    /// stale, if already known.
    pub(crate) fn compute_forces(
        &mut self,
        kick: Option<(Real, Real)>,
        stale: Option<bool>,
        defer: bool,
    ) -> Result<bool, StepError> {
        match stale {
            Some(true) => self.rebuild_neighbours(),
            Some(false) => {}
            None => {
                self.update_neighbours();
            }
        }
        self.lap(3);
        let (worst, kicked) = self.contacts(kick, defer);
        self.forces_current = true;
        self.lap(4);
        let guard = self.check_overlap(worst);
        self.lap(5);
        if let Err(e) = guard {
            self.settle_walls();
            return Err(e);
        }
        Ok(kicked)
    }

    /// Stage 5 alone, on the current pair list: gravity, then every pair's and every
    /// grain–wall contact's force and torque, in the fixed order, springs advanced.
    /// Returns the largest overlap (for benchmarks of the contact kernel).
    pub fn contact_forces(&mut self) -> Worst {
        self.contacts(None, false).0
    }

    /// Stage 5, and with `kick` (batched only, after the batched drift: see
    /// [`Scene::compute_forces`]) stage 7 if the guard will pass.
    fn contacts(&mut self, kick: Option<(Real, Real)>, defer: bool) -> (Worst, bool) {
        let Some((r, m)) = self.particles.uniform().filter(|_| self.batched()) else {
            self.settle_walls();
            let g = self.params.gravity;
            let p = &mut self.particles;
            for i in 0..p.len() {
                p.force[i] = p.mass[i] * g;
                p.torque[i] = Vec3::ZERO;
            }
            let mut worst = self.pair_forces_one_by_one();
            let walls = self.wall_forces_one_by_one();
            if walls.overlap > worst.overlap {
                worst = walls;
            }
            return (worst, false);
        };
        let p = &mut self.particles;
        let (span, version) = (self.neighbours.span, self.neighbours.version);
        let (pairs, springs) = self.neighbours.spring_buffers();
        let forces = Forces {
            c: self.contact,
            dt: self.params.dt,
            periodic: self.periodic_x,
            gravity: self.params.gravity,
            r,
            m,
            // The batched drift weighed the grains; nothing has run since but a
            // removal or a renumbering, which move each grain's force with it.
            weighed: kick.is_some(),
            pos: &p.pos,
            vel: &mut p.vel,
            omega: &mut p.omega,
            force: &mut p.force,
            torque: &mut p.torque,
            pairs,
            span,
            version,
            springs,
            walls: &self.walls,
            wall_springs: &mut self.wall_springs,
        };
        self.work
            .parts
            .forces(forces, kick, defer, self.params.max_overlap)
    }

    /// Stage 4: rebuilds the pair list if a grain moved more than skin/2 since the last
    /// build. Returns whether it rebuilt.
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

    /// Stage 5, grain pairs, one contact at a time (grains of several sizes): adds
    /// every pair's contact force and torque, in pair-list order, and advances the
    /// pair springs.
    fn pair_forces_one_by_one(&mut self) -> Worst {
        let periodic = self.periodic_x;
        let dt = self.params.dt;
        let c = self.contact;
        let p = &mut self.particles;
        let mut worst = Worst::default();
        let nb = &mut self.neighbours;
        // Slices of one length n: a single `j < n` per pair (i < j by construction)
        // lets the compiler drop the sixteen per-array bounds checks of the loop.
        let n = p.len();
        // Equal grains: R* = RR/(R+R) and m* = mm/(m+m) once, the same expressions (and
        // so the same bits) as per pair.
        let uniform = p.uniform().map(|(r, m)| (r * r / (r + r), m * m / (m + m)));
        let (pos, vel, omega) = (&p.pos[..n], &p.vel[..n], &p.omega[..n]);
        let (radius, mass) = (&p.radius[..n], &p.mass[..n]);
        let (force, torq) = (&mut p.force[..n], &mut p.torque[..n]);
        for (&[i, j], spring) in nb.pairs.iter().zip(nb.springs.iter_mut()) {
            let (i, j) = (i as usize, j as usize);
            assert!(i < j && j < n, "pair list out of date");
            let mut d = pos[i] - pos[j];
            d.x = wrap_dx(d.x, periodic);
            let (ri, rj) = (radius[i], radius[j]);
            let sum = ri + rj;
            let r2 = d.length_squared();
            if r2 >= sum * sum {
                *spring = Vec3::ZERO;
                continue;
            }
            // 1/|d| once: n = d · (1/|d|), |d| = |d|² · (1/|d|) (the batched law's
            // operations, see crate::engine::kernel).
            let inv = rsqrt(r2);
            let dist = r2 * inv;
            let overlap = sum - dist;
            worst.see(overlap, i, false, j);
            if dist == 0.0 {
                // Two centres at one point: no normal. The guard stops the run.
                continue;
            }
            let nrm = d * inv;
            let (r_eff, m_eff) = match uniform {
                Some(e) => e,
                None => {
                    let (mi, mj) = (mass[i], mass[j]);
                    (ri * rj / sum, mi * mj / (mi + mj))
                }
            };
            let kin = Kinematics {
                normal: nrm,
                overlap,
                v_rel: vel[i] - vel[j] - (ri * omega[i] + rj * omega[j]).cross(nrm),
                r_eff,
                m_eff,
            };
            let f = hertz_mindlin(&c, &kin, *spring, dt);
            *spring = f.spring;
            force[i] += f.force;
            force[j] -= f.force;
            let ti = torque(ri, nrm, f.tangential);
            torq[i] += ti;
            // Equal radii: the same torque, the same bits; no second cross product.
            torq[j] += if rj == ri {
                ti
            } else {
                torque(rj, nrm, f.tangential)
            };
        }
        worst
    }

    /// Stage 5, walls, one contact at a time: adds every grain–wall contact force and
    /// torque, in (slot, wall) order, merging the stored springs into the new list.
    fn wall_forces_one_by_one(&mut self) -> Worst {
        let dt = self.params.dt;
        let c = self.contact;
        let p = &mut self.particles;
        let mut worst = Worst::default();
        let old = &self.wall_springs;
        let next = &mut self.work.wall_springs_next;
        next.clear();
        let mut cursor = 0;
        for i in 0..p.len() {
            let r = p.radius[i];
            for (w, wall) in self.walls.iter().enumerate() {
                let Some(wc) = wall.contact(p.pos[i], r) else {
                    continue;
                };
                let key = (i as u32, w as u32);
                while cursor < old.len() && (old[cursor].slot, old[cursor].wall) < key {
                    cursor += 1;
                }
                let spring = match old.get(cursor) {
                    Some(o) if (o.slot, o.wall) == key => o.spring,
                    _ => Vec3::ZERO,
                };
                worst.see(wc.overlap, i, true, w);
                let n = wc.normal;
                let kin = Kinematics {
                    normal: n,
                    overlap: wc.overlap,
                    v_rel: p.vel[i] - r * p.omega[i].cross(n),
                    r_eff: r,
                    m_eff: p.mass[i],
                };
                let f = hertz_mindlin(&c, &kin, spring, dt);
                p.force[i] += f.force;
                p.torque[i] += torque(r, n, f.tangential);
                next.push(WallSpring {
                    slot: key.0,
                    wall: key.1,
                    spring: f.spring,
                });
            }
        }
        std::mem::swap(&mut self.wall_springs, &mut self.work.wall_springs_next);
        worst
    }

    /// Uses the one-contact law even for grains of one size (`true`), or the batched
    /// one (`false`, the default): for tests that the two agree bit for bit.
    pub fn set_one_by_one(&mut self, on: bool) {
        self.work.one_by_one = on;
    }

    /// Stage 6: the overlap guard.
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
mod tests {
    use super::*;
    use crate::engine::geometry::{Cell, Container};
    use crate::engine::material::Material;
    use crate::engine::scene::Params;
    use crate::pour::pour;

    const D: Real = 1e-3;

    /// 300 grains poured into the paper's silo and run until they press on each other
    /// and on the walls, with springs loaded.
    fn settling() -> Scene {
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

    #[test]
    fn renumbering_moves_the_storage_not_the_state() {
        let s = settling();
        let (pairs, walls) = s.contact_count();
        assert!(
            pairs > 100 && walls > 10,
            "{pairs} pair, {walls} wall contacts"
        );
        let mut t = s.clone();
        // Reversed: every pair is turned round, every spring seen from its other grain.
        let reversed: Vec<u32> = (0..t.particles.len() as u32).rev().collect();
        t.apply_order(&reversed);
        assert_eq!(t.state_hash(), s.state_hash());
        assert_eq!(t.particles.id[0], s.particles.id[s.particles.len() - 1]);
        // The same dynamics from there: only the order of the force sums differs, so
        // the two agree to rounding (a spring turned round with the wrong sign would
        // push the grains apart by far more).
        let (mut s, mut t) = (s, t);
        s.run_steps(400).unwrap();
        t.run_steps(400).unwrap();
        let (bs, bt) = (s.particles.by_id(), t.particles.by_id());
        let mut worst: Real = 0.0;
        for (&a, &b) in bs.iter().zip(&bt) {
            let (a, b) = (a as usize, b as usize);
            assert_eq!(s.particles.id[a], t.particles.id[b]);
            worst = worst.max((s.particles.pos[a] - t.particles.pos[b]).length());
        }
        assert!(worst < 1e-9 * D, "positions differ by {worst:e} m");
    }

    /// `run_steps` leaves each closing half kick to the next step's drift; the state
    /// after it is the same bits as after as many single steps, on one thread and on
    /// several, cut into as many parts or more (where each part also computes the pairs
    /// that reach into it from the one before).
    #[test]
    fn deferred_kicks_and_parts_keep_the_bits() {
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
