//! One time step, in one place.

use crate::contact::{hertz_mindlin, torque, Kinematics};
use crate::grid::wrap_dx;
use crate::kernel::{law, Batch, Isa, Shape};
use crate::material::ContactParams;
use crate::math::{Real, Vec3};
use crate::particles::Particles;
use crate::scene::{wrap_x, Scene, WallSpring};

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

/// The largest overlap seen while computing forces, and with what.
#[derive(Clone, Copy, Debug, Default)]
pub struct Worst {
    /// The largest overlap (m).
    pub overlap: Real,
    slot: usize,
    other: Option<(bool, usize)>, // (is_wall, index)
}

impl Worst {
    #[inline]
    fn see(&mut self, overlap: Real, slot: usize, wall: bool, other: usize) {
        if overlap > self.overlap {
            *self = Worst {
                overlap,
                slot,
                other: Some((wall, other)),
            };
        }
    }
}

impl Scene {
    /// Advances the scene by one time step Δt with velocity Verlet.
    ///
    /// The stages, in this order:
    /// 1. half kick: v(t+Δt/2) = v(t) + (Δt/2)·F(t)/m, ω(t+Δt/2) = ω(t) + (Δt/2)·T(t)/I;
    /// 2. drift: x(t+Δt) = x(t) + Δt·v(t+Δt/2), wrapped into the periodic range;
    /// 3. removal: grains below `remove_below` are deleted (stable compaction);
    /// 4. neighbours: the pair list is rebuilt if a grain moved more than skin/2;
    /// 5. forces F(t+Δt), T(t+Δt) at x(t+Δt) with the half-step velocities: gravity,
    ///    then grain pairs in pair-list order, then grain–wall contacts in
    ///    (slot, wall) order — a fixed order, so the sums are bit-reproducible;
    /// 6. guard: an overlap above `max_overlap` stops the run with [`StepError::Overlap`];
    /// 7. half kick: v(t+Δt) = v(t+Δt/2) + (Δt/2)·F(t+Δt)/m, and the same for ω.
    ///
    /// On a processor with AVX-512 the whole step is compiled a second time for it and
    /// picked at run time (see [`crate::kernel`] for why the bits do not change).
    pub fn step(&mut self) -> Result<(), StepError> {
        #[cfg(target_arch = "x86_64")]
        if Isa::detect() == Isa::Avx512 {
            // SAFETY: the processor has AVX-512F, checked at run time.
            return unsafe { self.step_avx512() };
        }
        self.step_impl()
    }

    /// [`Scene::step`] compiled for AVX-512 (and the AVX2 generation below it).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(
        enable = "avx512f,avx512vl,avx512dq,avx512bw,avx512cd,avx2,fma,bmi1,bmi2,lzcnt,popcnt"
    )]
    unsafe fn step_avx512(&mut self) -> Result<(), StepError> {
        self.step_impl()
    }

    #[inline(always)]
    fn step_impl(&mut self) -> Result<(), StepError> {
        if !self.forces_current {
            self.compute_forces()?;
        }
        let dt = self.params.dt;
        let half = 0.5 * dt;
        let p = &mut self.particles;

        // 1–2. v(t+Δt/2) = v(t) + Δt/2·F(t)/m;  x(t+Δt) = x(t) + Δt·v(t+Δt/2)
        let below = self.params.remove_below.unwrap_or(Real::NEG_INFINITY);
        let any_below = match p.uniform() {
            Some(_) => kick_drift_uniform(p, half, dt, self.periodic_x, below),
            None => kick_drift(p, half, dt, self.periodic_x, below),
        };
        let any_below = any_below.map_err(|i| StepError::NonFinite {
            grain: p.id[i],
            time: self.time,
            step: self.steps,
            dt,
        })?;
        self.time += dt;
        self.steps += 1;
        self.grain_steps += p.len() as u64;

        // 3. Removal.
        if any_below {
            self.remove_below(below);
        }

        // 4–6. Neighbours, forces, guard.
        self.compute_forces()?;

        // 7. v(t+Δt) = v(t+Δt/2) + Δt/2·F(t+Δt)/m;  ω likewise with T/I
        let p = &mut self.particles;
        match p.uniform() {
            Some(_) => kick_uniform(p, half),
            None => {
                let n = p.len();
                let (inv_m, inv_i) = (&p.inv_mass[..n], &p.inv_inertia[..n]);
                let (vel, omega) = (&mut p.vel[..n], &mut p.omega[..n]);
                let (force, torq) = (&p.force[..n], &p.torque[..n]);
                for i in 0..n {
                    vel[i] += half * inv_m[i] * force[i];
                    omega[i] += half * inv_i[i] * torq[i];
                }
            }
        }
        Ok(())
    }

    /// Takes `n` steps, stopping at the first error.
    pub fn run_steps(&mut self, n: u64) -> Result<(), StepError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    fn remove_below(&mut self, below: Real) {
        let mut map = std::mem::take(&mut self.new_slot);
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
        self.new_slot = map;
    }

    /// Stages 4–6 of [`Scene::step`]: F(t), T(t) for the current positions and
    /// velocities, updating the springs.
    #[inline(always)]
    pub(crate) fn compute_forces(&mut self) -> Result<(), StepError> {
        self.update_neighbours();
        let g = self.params.gravity;
        let p = &mut self.particles;
        for i in 0..p.len() {
            p.force[i] = p.mass[i] * g;
            p.torque[i] = Vec3::ZERO;
        }
        let mut worst = self.pair_forces();
        let walls = self.wall_forces();
        if walls.overlap > worst.overlap {
            worst = walls;
        }
        self.forces_current = true;
        self.check_overlap(worst)
    }

    /// Stage 4: rebuilds the pair list if a grain moved more than skin/2 since the last
    /// build. Returns whether it rebuilt.
    #[inline(always)]
    pub fn update_neighbours(&mut self) -> bool {
        let periodic = self.periodic_x;
        let stale = self.neighbours.stale(&self.particles.pos, periodic);
        if stale {
            self.neighbours
                .build(&self.particles.pos, &self.particles.radius, periodic);
        }
        stale
    }

    /// Rebuilds the pair list now, whether or not it is stale (for benchmarks).
    pub fn rebuild_neighbours(&mut self) {
        self.neighbours
            .build(&self.particles.pos, &self.particles.radius, self.periodic_x);
    }

    /// Stage 5, grain pairs: adds every pair's contact force and torque, in pair-list
    /// order, and advances the pair springs.
    ///
    /// Grains of one size take the batched law ([`crate::kernel`]), others the
    /// one-contact law; both give the same bits (a test runs a flowing silo both ways).
    #[inline(always)]
    pub fn pair_forces(&mut self) -> Worst {
        match self.particles.uniform() {
            Some((r, m)) if !self.one_by_one => self.pair_forces_batched(r, m),
            _ => self.pair_forces_one_by_one(),
        }
    }

    /// [`Scene::pair_forces`] for grains of radius `r` and mass `m`: the touching pairs
    /// are gathered in pair-list order into batches, and each batch's forces are added
    /// in that order once the batch's law is evaluated.
    #[inline(always)]
    fn pair_forces_batched(&mut self, r: Real, m: Real) -> Worst {
        let periodic = self.periodic_x;
        let dt = self.params.dt;
        let c = self.contact;
        // R* = RR/(R+R), m* = mm/(m+m): the one-contact loop's expressions, its bits.
        let shape = Shape {
            r_eff: r * r / (r + r),
            m_eff: m * m / (m + m),
            w_scale: 1.0,
            r_torque: r,
            reach: Some(r + r),
        };
        let p = &mut self.particles;
        let mut worst = Worst::default();
        let b = &mut self.batch;
        b.len = 0;
        let (pairs, springs) = (&self.neighbours.pairs, &mut self.neighbours.springs);
        let n = p.len();
        let (pos, vel, omega) = (&p.pos[..n], &p.vel[..n], &p.omega[..n]);
        let (force, torq) = (&mut p.force[..n], &mut p.torque[..n]);
        let sum = r + r;
        let reach2 = sum * sum;
        // About half the listed pairs touch, in no pattern: every pair's separation is
        // written to the batch and kept only if it touches, without a branch to
        // mispredict; velocities are fetched for the kept ones only, and the square
        // root and the overlap are the batch's (the worst overlap is seen there).
        for (k, &[i, j]) in pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            assert!(i < j && j < n, "pair list out of date");
            let mut d = pos[i] - pos[j];
            d.x = wrap_dx(d.x, periodic);
            let r2 = d.length_squared();
            let touching = r2 < reach2;
            let spring = springs[k];
            springs[k] = if touching { spring } else { Vec3::ZERO };
            b.stage_if(touching, k as u32, 0, d, r2, 0.0);
            if b.is_full() {
                flush_pairs(
                    &c, &shape, dt, b, pairs, springs, vel, omega, force, torq, &mut worst,
                );
            }
        }
        flush_pairs(
            &c, &shape, dt, b, pairs, springs, vel, omega, force, torq, &mut worst,
        );
        worst
    }

    /// The one-contact form of [`Scene::pair_forces`], for grains of several sizes.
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
            let dist = r2.sqrt();
            let overlap = sum - dist;
            worst.see(overlap, i, false, j);
            if dist == 0.0 {
                // Two centres at one point: no normal. The guard stops the run.
                continue;
            }
            let nrm = d / dist;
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

    /// Stage 5, walls: adds every grain–wall contact force and torque, in (slot, wall)
    /// order, merging the stored springs into the new list.
    ///
    /// Like [`Scene::pair_forces`], batched for grains of one size, the same bits.
    #[inline(always)]
    pub fn wall_forces(&mut self) -> Worst {
        match self.particles.uniform() {
            Some((r, m)) if !self.one_by_one => self.wall_forces_batched(r, m),
            _ => self.wall_forces_one_by_one(),
        }
    }

    /// [`Scene::wall_forces`] for grains of radius `r` and mass `m`, in batches.
    ///
    /// The stored springs are first spread into a dense (slot, wall) table, so that
    /// each grain–wall candidate reads its spring without searching, and every
    /// candidate goes into the batch, kept only if it touches: no branch on contact.
    #[inline(always)]
    fn wall_forces_batched(&mut self, r: Real, m: Real) -> Worst {
        let dt = self.params.dt;
        let c = self.contact;
        let shape = Shape {
            r_eff: r,
            m_eff: m,
            w_scale: r,
            r_torque: r,
            reach: None,
        };
        let p = &mut self.particles;
        let mut worst = Worst::default();
        let b = &mut self.batch;
        b.len = 0;
        let n = p.len();
        let nw = self.walls.len();
        let old = &self.wall_springs;
        let table = &mut self.wall_table;
        if table.len() < n * nw {
            table.resize(n * nw, Vec3::ZERO);
        }
        for o in old {
            table[o.slot as usize * nw + o.wall as usize] = o.spring;
        }
        let next = &mut self.wall_springs_next;
        next.clear();
        let (pos, vel, omega) = (&p.pos[..n], &p.vel[..n], &p.omega[..n]);
        let (force, torq) = (&mut p.force[..n], &mut p.torque[..n]);
        for (i, &x) in pos.iter().enumerate() {
            for (w, wall) in self.walls.iter().enumerate() {
                let (touching, wc) = wall.touch(x, r);
                // A miss offers overlap 0, which never beats the worst.
                let overlap = if touching { wc.overlap } else { 0.0 };
                worst.see(overlap, i, true, w);
                // n/1 = n: the one-contact wall's normal.
                let key = (i * nw + w) as u32;
                b.stage_if(touching, key, i as u32, wc.normal, 1.0, wc.overlap);
                if b.is_full() {
                    flush_walls(&c, &shape, dt, b, nw, table, vel, omega, next, force, torq);
                }
            }
        }
        flush_walls(&c, &shape, dt, b, nw, table, vel, omega, next, force, torq);
        // Back to all zeros for the next step.
        for o in old {
            table[o.slot as usize * nw + o.wall as usize] = Vec3::ZERO;
        }
        std::mem::swap(&mut self.wall_springs, &mut self.wall_springs_next);
        worst
    }

    /// The one-contact form of [`Scene::wall_forces`], for grains of several sizes.
    fn wall_forces_one_by_one(&mut self) -> Worst {
        let dt = self.params.dt;
        let c = self.contact;
        let p = &mut self.particles;
        let mut worst = Worst::default();
        let old = &self.wall_springs;
        let next = &mut self.wall_springs_next;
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
        std::mem::swap(&mut self.wall_springs, &mut self.wall_springs_next);
        worst
    }

    /// Uses the one-contact law even for grains of one size (`true`), or the batched
    /// one (`false`, the default): for tests that the two agree bit for bit.
    pub fn set_one_by_one(&mut self, on: bool) {
        self.one_by_one = on;
    }

    /// Stage 6: the overlap guard.
    #[inline(always)]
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

/// Evaluates a batch of pair contacts and adds them in batch (pair-list) order.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn flush_pairs(
    c: &ContactParams,
    shape: &Shape,
    dt: Real,
    b: &mut Batch,
    pairs: &[[u32; 2]],
    springs: &mut [Vec3],
    vel: &[Vec3],
    omega: &[Vec3],
    force: &mut [Vec3],
    torq: &mut [Vec3],
    worst: &mut Worst,
) {
    // The one-contact loop's dv = vᵢ − vⱼ and w = Rᵢωᵢ + Rⱼωⱼ (Rᵢ = Rⱼ = R).
    let r = shape.r_torque;
    for e in 0..b.len {
        let k = b.key[e] as usize;
        let [i, j] = pairs[k];
        let (i, j) = (i as usize, j as usize);
        b.kinematics(e, vel[i] - vel[j], r * omega[i] + r * omega[j], springs[k]);
    }
    law(c, shape, dt, b);
    for e in 0..b.len {
        let k = b.key[e] as usize;
        let [i, j] = pairs[k];
        let (i, j) = (i as usize, j as usize);
        worst.see(b.overlap[e], i, false, j);
        if b.dist[e] == 0.0 {
            // Two centres at one point have no normal: no force, the spring kept; the
            // guard stops the run.
            continue;
        }
        let (f, t, s) = b.out(e);
        springs[k] = s;
        force[i] += f;
        force[j] -= f;
        // Equal radii: the same torque on both grains.
        torq[i] += t;
        torq[j] += t;
    }
    b.len = 0;
}

/// Evaluates a batch of wall contacts (key: slot × walls + wall) and appends them, in
/// batch ((slot, wall)) order, to the new spring list, adding their forces.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn flush_walls(
    c: &ContactParams,
    shape: &Shape,
    dt: Real,
    b: &mut Batch,
    walls: usize,
    table: &[Vec3],
    vel: &[Vec3],
    omega: &[Vec3],
    next: &mut Vec<WallSpring>,
    force: &mut [Vec3],
    torq: &mut [Vec3],
) {
    // dv = vᵢ, w = ωᵢ, and the law's s = R: the one-contact wall's v − R(ω × n).
    for e in 0..b.len {
        let i = b.slot[e] as usize;
        b.kinematics(e, vel[i], omega[i], table[b.key[e] as usize]);
    }
    law(c, shape, dt, b);
    for e in 0..b.len {
        let key = b.key[e] as usize;
        let (slot, wall) = (b.slot[e] as usize, key % walls);
        let (f, t, s) = b.out(e);
        next.push(WallSpring {
            slot: slot as u32,
            wall: wall as u32,
            spring: s,
        });
        force[slot] += f;
        torq[slot] += t;
    }
    b.len = 0;
}

/// Stages 1–2 for grains of any sizes: half kick, drift, wrap. Returns whether a grain
/// is below `below`, or the slot of the first grain whose state is not finite.
fn kick_drift(
    p: &mut Particles,
    half: Real,
    dt: Real,
    periodic: Option<Real>,
    below: Real,
) -> Result<bool, usize> {
    let mut any_below = false;
    for i in 0..p.len() {
        let inv_m = p.inv_mass[i];
        let inv_i = p.inv_inertia[i];
        p.vel[i] += half * inv_m * p.force[i];
        p.omega[i] += half * inv_i * p.torque[i];
        let mut x = p.pos[i] + dt * p.vel[i];
        if let Some(w) = periodic {
            x.x = wrap_x(x.x, w);
        }
        p.pos[i] = x;
        any_below |= x.z < below;
        if !(x.is_finite() && p.vel[i].is_finite() && p.omega[i].is_finite()) {
            return Err(i);
        }
    }
    Ok(any_below)
}

/// [`kick_drift`] for grains of one mass and inertia: Δt/2·(1/m) is one number, so
/// each kick is one multiply-add over the flat components, which the compiler runs in
/// vector registers; the same operations as per grain, the same bits. A grain that is
/// not finite is found by a scan afterwards (each grain's update is its own, so the
/// first bad one is the one the per-grain loop would stop at).
#[inline(always)]
fn kick_drift_uniform(
    p: &mut Particles,
    half: Real,
    dt: Real,
    periodic: Option<Real>,
    below: Real,
) -> Result<bool, usize> {
    kick_uniform(p, half);
    let n = p.len();
    {
        let pos: &mut [Real] = bytemuck::cast_slice_mut(&mut p.pos[..n]);
        let vel: &[Real] = bytemuck::cast_slice(&p.vel[..n]);
        for (x, v) in pos.iter_mut().zip(vel) {
            *x += dt * *v;
        }
    }
    let mut any_below = false;
    for x in &mut p.pos[..n] {
        if let Some(w) = periodic {
            x.x = wrap_x(x.x, w);
        }
        any_below |= x.z < below;
    }
    let finite = |v: &[Vec3]| {
        let flat: &[Real] = bytemuck::cast_slice(v);
        flat.iter().fold(true, |ok, x| ok & x.is_finite())
    };
    if !(finite(&p.pos) & finite(&p.vel) & finite(&p.omega)) {
        let bad = (0..n)
            .find(|&i| !(p.pos[i].is_finite() && p.vel[i].is_finite() && p.omega[i].is_finite()));
        return Err(bad.unwrap_or(0));
    }
    Ok(any_below)
}

/// Half kick of v and ω for grains of one mass and inertia, over flat components.
#[inline(always)]
fn kick_uniform(p: &mut Particles, half: Real) {
    let n = p.len();
    if n == 0 {
        return;
    }
    // The per-grain loop's (Δt/2·(1/m))·F, with one 1/m for all.
    let (km, ki) = (half * p.inv_mass[0], half * p.inv_inertia[0]);
    let axpy = |y: &mut [Vec3], a: Real, x: &[Vec3]| {
        let y: &mut [Real] = bytemuck::cast_slice_mut(y);
        let x: &[Real] = bytemuck::cast_slice(x);
        for (y, x) in y.iter_mut().zip(x) {
            *y += a * *x;
        }
    };
    axpy(&mut p.vel[..n], km, &p.force[..n]);
    axpy(&mut p.omega[..n], ki, &p.torque[..n]);
}
