//! The step for grains of one size, split into parts that threads can take, with the
//! same bits for any number of parts.
//!
//! A step is three parallel stages:
//! - **drift** (each part its range of grains): half kick, drift, wrap, checks;
//! - **contacts** (each part its range of the pair list and its range of grains):
//!   gravity into its grains' force, then its pairs' and its grains' wall contacts
//!   through the batched law ([`crate::kernel`]), each contact's force and torque
//!   kept in the part's list in pair-list or (slot, wall) order, springs advanced in
//!   place (each pair's spring and each grain's wall springs belong to one part);
//! - **sums** (each part its grains): every part's pair contacts, part after part,
//!   added to those of their two grains that are the part's (so each grain receives
//!   its pairs in pair-list order, as in the one-thread loop), then its grains' wall
//!   contacts in (slot, wall) order, then the closing half kick. Only a grain's part
//!   writes its force, so no cache line goes back and forth between threads.
//!
//! So each grain's force is summed in the order of the one-contact loop (gravity,
//! its pairs in pair-list order, its walls in wall order) whatever the number of parts,
//! and the largest overlap is the first largest in that order (each part keeps its
//! first, the parts are merged front to back with a strict comparison). A part count
//! of one runs every stage on the calling thread.

use crate::geometry::Wall;
use crate::grid::{moved, wrap_dx};
use crate::kernel::{law, Batch, Isa, Shape};
use crate::material::ContactParams;
use crate::math::{Real, Vec3};
use crate::particles::Particles;
use crate::pipeline::Worst;
use crate::scene::{wrap_x, WallSpring};
use crate::team::Team;
use std::sync::Mutex;

/// Compiles `$body` twice, for the build's target and for AVX-512, and picks one at
/// run time. The bits do not change (see [`crate::kernel`]); the AVX-512 build of the
/// scalar loops is about 15% faster on the machines this was measured on.
macro_rules! multiversion {
    ($(#[$m:meta])* fn $name:ident($($a:ident: $t:ty),* $(,)?) $(-> $r:ty)? $body:block) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        fn $name($($a: $t),*) $(-> $r)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn imp($($a: $t),*) $(-> $r)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(
                enable = "avx512f,avx512vl,avx512dq,avx512bw,avx512cd,avx2,fma,bmi1,bmi2,lzcnt,popcnt"
            )]
            #[allow(clippy::too_many_arguments)]
            unsafe fn avx512($($a: $t),*) $(-> $r)? { imp($($a),*) }
            #[cfg(target_arch = "x86_64")]
            if Isa::detect() == Isa::Avx512 {
                // SAFETY: the processor has AVX-512F, checked at run time.
                return unsafe { avx512($($a),*) };
            }
            imp($($a),*)
        }
    };
}

/// One contact's result, waiting to be added: force and torque on body i.
#[derive(Clone, Copy, Debug, Default)]
struct Out {
    /// The pair's index in the pair list, or the grain's slot (walls).
    key: u32,
    force: Vec3,
    torque: Vec3,
}

/// What one part owns: its ranges, its batch and its results.
#[derive(Clone, Debug)]
struct Part {
    /// Its grains, slots `grains.0..grains.1`.
    grains: (usize, usize),
    /// Its pairs, `pairs.0..pairs.1` of the pair list.
    pairs: (usize, usize),
    batch: Box<Batch>,
    pair_out: Vec<Out>,
    wall_out: Vec<Out>,
    wall_next: Vec<WallSpring>,
    worst_pairs: Worst,
    worst_walls: Worst,
    /// Drift: whether a grain fell below the removal height; the first grain that is
    /// not finite.
    below: bool,
    bad: Option<usize>,
    /// Drift: whether a grain moved farther than the pair list allows.
    moved: bool,
}

impl Part {
    fn new() -> Part {
        Part {
            grains: (0, 0),
            pairs: (0, 0),
            batch: Batch::new(),
            pair_out: vec![],
            wall_out: vec![],
            wall_next: vec![],
            worst_pairs: Worst::default(),
            worst_walls: Worst::default(),
            below: false,
            bad: None,
            moved: false,
        }
    }
}

/// The parts of a scene's step and the threads that run them.
#[derive(Debug)]
pub struct Parts {
    parts: Vec<Part>,
    /// The parts' pair results while the sums read them all (kept: no allocation).
    outs: Vec<Vec<Out>>,
    team: Option<Team>,
}

impl Default for Parts {
    fn default() -> Self {
        Parts {
            parts: vec![Part::new()],
            outs: vec![],
            team: None,
        }
    }
}

impl Clone for Parts {
    /// A copy with threads of its own (scratch is not copied: it is rebuilt each step).
    fn clone(&self) -> Self {
        Parts::new(self.threads()).expect("cannot start the step's threads")
    }
}

impl Parts {
    /// `threads` parts, each run on its own thread (one: on the caller's thread).
    pub fn new(threads: usize) -> Result<Parts, String> {
        let threads = threads.max(1);
        let team = if threads > 1 {
            Some(Team::new(threads).map_err(|e| format!("cannot start {threads} threads: {e}"))?)
        } else {
            None
        };
        Ok(Parts {
            parts: (0..threads).map(|_| Part::new()).collect(),
            outs: vec![],
            team,
        })
    }

    /// Number of parts (threads).
    pub fn threads(&self) -> usize {
        self.parts.len()
    }

    /// Cuts `n` grains and `pairs` pairs into equal ranges, one per part.
    fn cut(&mut self, n: usize, pairs: usize) {
        let t = self.parts.len();
        for (k, part) in self.parts.iter_mut().enumerate() {
            part.grains = (n * k / t, n * (k + 1) / t);
            part.pairs = (pairs * k / t, pairs * (k + 1) / t);
        }
    }

    /// Runs `f` on every part with its own slices of the grain arrays (`grain`, cut at
    /// the parts' grain ranges) and of the pair springs (cut at its pair range; a
    /// stage without springs passes none), each part on its own thread.
    fn run<const G: usize, F>(&mut self, grain: [&mut [Vec3]; G], springs: &mut [Vec3], f: &F)
    where
        F: Fn(&mut Part, [&mut [Vec3]; G], &mut [Vec3]) + Sync,
    {
        let Some(team) = &self.team else {
            // One part: it owns everything.
            return f(&mut self.parts[0], grain, springs);
        };
        let mut rest = grain;
        let mut rest_springs = springs;
        let with_springs = !rest_springs.is_empty();
        let mut jobs = Vec::with_capacity(self.parts.len());
        for part in self.parts.iter_mut() {
            let g = part.grains.1 - part.grains.0;
            let mine: [&mut [Vec3]; G] = std::array::from_fn(|k| take_front(&mut rest[k], g));
            let p = if with_springs {
                part.pairs.1 - part.pairs.0
            } else {
                0
            };
            let sp = take_front(&mut rest_springs, p);
            jobs.push(Mutex::new(Some((part, mine, sp))));
        }
        team.run(&|k| {
            let job = jobs[k].lock().unwrap_or_else(|e| e.into_inner()).take();
            if let Some((part, g, sp)) = job {
                f(part, g, sp);
            }
        });
    }
}

/// The first `n` values of `s`, leaving the rest in `s`.
fn take_front<'a>(s: &mut &'a mut [Vec3], n: usize) -> &'a mut [Vec3] {
    let (front, back) = std::mem::take(s).split_at_mut(n);
    *s = back;
    front
}

/// Everything the contact stage reads and no part writes.
struct Ctx<'a> {
    c: ContactParams,
    dt: Real,
    periodic: Option<Real>,
    r: Real,
    /// m·g, each grain's gravity.
    weight: Vec3,
    pair_shape: Shape,
    wall_shape: Shape,
    pos: &'a [Vec3],
    vel: &'a [Vec3],
    omega: &'a [Vec3],
    pairs: &'a [[u32; 2]],
    walls: &'a [Wall],
    /// Wall springs by slot × walls + wall.
    table: &'a [Vec3],
}

/// The scene's pieces a force evaluation needs, borrowed apart.
pub(crate) struct Forces<'a> {
    pub c: ContactParams,
    pub dt: Real,
    pub periodic: Option<Real>,
    pub gravity: Vec3,
    /// The one radius and mass of every grain.
    pub r: Real,
    pub m: Real,
    pub pos: &'a [Vec3],
    pub vel: &'a mut [Vec3],
    pub omega: &'a mut [Vec3],
    pub force: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
    pub pairs: &'a [[u32; 2]],
    pub springs: &'a mut [Vec3],
    pub walls: &'a [Wall],
    pub wall_springs: &'a mut Vec<WallSpring>,
    pub table: &'a mut Vec<Vec3>,
}

impl Parts {
    /// Stages 5–7 of the step for grains of one size: F, T at the current state, the
    /// springs advanced, and, if `kick` = Δt/2 · (1/m, 1/I) and no overlap exceeds
    /// `max_overlap` (the guard will pass), the closing half kick. Returns the largest
    /// overlap and whether it kicked.
    pub(crate) fn forces(
        &mut self,
        s: Forces<'_>,
        kick: Option<(Real, Real)>,
        max_overlap: Real,
    ) -> (Worst, bool) {
        let n = s.pos.len();
        let nw = s.walls.len();
        self.cut(n, s.pairs.len());
        let table = s.table;
        if table.len() < n * nw {
            table.resize(n * nw, Vec3::ZERO);
        }
        for o in s.wall_springs.iter() {
            table[o.slot as usize * nw + o.wall as usize] = o.spring;
        }
        let ctx = Ctx {
            c: s.c,
            dt: s.dt,
            periodic: s.periodic,
            r: s.r,
            weight: s.m * s.gravity,
            // R* = RR/(R+R), m* = mm/(m+m): the one-contact loop's expressions.
            pair_shape: Shape {
                r_eff: s.r * s.r / (s.r + s.r),
                m_eff: s.m * s.m / (s.m + s.m),
                w_scale: 1.0,
                r_torque: s.r,
                reach: Some(s.r + s.r),
            },
            wall_shape: Shape {
                r_eff: s.r,
                m_eff: s.m,
                w_scale: s.r,
                r_torque: s.r,
                reach: None,
            },
            pos: s.pos,
            vel: &*s.vel,
            omega: &*s.omega,
            pairs: s.pairs,
            walls: s.walls,
            table: &table[..],
        };
        // One part adds each batch's forces at once (nothing to wait for); several keep
        // them for the ordered additions below.
        let direct = self.parts.len() == 1;
        self.run(
            [&mut *s.force, &mut *s.torque],
            s.springs,
            &|part, [f, t], sp| contacts(part, &ctx, f, t, sp, direct),
        );
        // Back to all zeros for the next step; the new springs, in (slot, wall) order.
        for o in s.wall_springs.iter() {
            table[o.slot as usize * nw + o.wall as usize] = Vec3::ZERO;
        }
        s.wall_springs.clear();
        for part in &self.parts {
            s.wall_springs.extend_from_slice(&part.wall_next);
        }
        let mut pairs = Worst::default();
        let mut walls = Worst::default();
        for part in &self.parts {
            pairs.merge(part.worst_pairs);
            walls.merge(part.worst_walls);
        }
        let worst = if walls.overlap > pairs.overlap {
            walls
        } else {
            pairs
        };
        // A step the guard stops is left unkicked, as the one-contact step leaves it.
        let kick = kick.filter(|_| worst.overlap <= max_overlap);
        // Each part adds, to its own grains only, every part's pair contacts in order
        // (so each grain sees its pairs in pair-list order), then its walls, then kicks.
        let mut outs = std::mem::take(&mut self.outs);
        outs.resize_with(self.parts.len(), Vec::new);
        for (part, out) in self.parts.iter_mut().zip(outs.iter_mut()) {
            std::mem::swap(&mut part.pair_out, out);
        }
        let pairs = s.pairs;
        self.run(
            [&mut *s.force, &mut *s.torque, &mut *s.vel, &mut *s.omega],
            &mut [],
            &|part, [f, t, v, w], _| {
                if !direct {
                    add_pairs(part.grains, &outs, pairs, f, t);
                }
                add_walls(part, f, t, v, w, kick)
            },
        );
        for (part, out) in self.parts.iter_mut().zip(outs.iter_mut()) {
            std::mem::swap(&mut part.pair_out, out);
        }
        self.outs = outs;
        (worst, kick.is_some())
    }

    /// Stages 1–2 for grains of one mass: v += (Δt/2)(1/m) F, ω += (Δt/2)(1/I) T,
    /// x += Δt v, x wrapped. Returns whether a grain is below `below` and whether a
    /// grain moved farther than the pair list allows (`reference`: the positions at the
    /// list's build and the squared limit, see [`crate::grid::Neighbours::stale`];
    /// `None`: stale), or the slot of the first grain whose state is not finite.
    pub(crate) fn drift(
        &mut self,
        p: &mut Particles,
        kick: (Real, Real),
        dt: Real,
        periodic: Option<Real>,
        below: Real,
        reference: Option<(&[Vec3], Real)>,
    ) -> Result<(bool, bool), usize> {
        self.cut(p.len(), 0);
        self.run(
            [
                &mut p.pos[..],
                &mut p.vel[..],
                &mut p.omega[..],
                &mut p.force[..],
                &mut p.torque[..],
            ],
            &mut [],
            &|part, [x, v, w, f, t], _| {
                let (below, bad) = drift_part(x, v, w, f, t, kick, dt, periodic, below);
                part.below = below;
                part.bad = bad.map(|k| part.grains.0 + k);
                part.moved = match reference {
                    Some((r, lim)) => moved(x, &r[part.grains.0..part.grains.1], lim, periodic),
                    None => true,
                };
            },
        );
        let (mut below, mut stale) = (false, false);
        for part in &self.parts {
            if let Some(bad) = part.bad {
                return Err(bad);
            }
            below |= part.below;
            stale |= part.moved;
        }
        Ok((below, stale))
    }
}

multiversion! {
    /// The contact stage of one part: gravity into its grains, then its pairs' and its
    /// grains' wall contacts through the batched law, results kept in order.
    fn contacts(
        part: &mut Part,
        ctx: &Ctx<'_>,
        force: &mut [Vec3],
        torque: &mut [Vec3],
        springs: &mut [Vec3],
        direct: bool,
    ) {
        for (f, t) in force.iter_mut().zip(torque.iter_mut()) {
            *f = ctx.weight;
            *t = Vec3::ZERO;
        }
        let n = ctx.pos.len();
        let reach2 = {
            let sum = ctx.r + ctx.r;
            sum * sum
        };
        part.pair_out.clear();
        part.worst_pairs = Worst::default();
        part.batch.len = 0;
        let p0 = part.pairs.0;
        // About half the listed pairs touch, in no pattern: every pair's separation is
        // written to the batch and kept only if it touches, without a branch to
        // mispredict; velocities are fetched for the kept ones only, and the square
        // root and the overlap are the batch's (the worst overlap is seen there).
        for (k, &[i, j]) in ctx.pairs[p0..part.pairs.1].iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            assert!(i < j && j < n, "pair list out of date");
            let mut d = ctx.pos[i] - ctx.pos[j];
            d.x = wrap_dx(d.x, ctx.periodic);
            let r2 = d.length_squared();
            let touching = r2 < reach2;
            let spring = springs[k];
            springs[k] = if touching { spring } else { Vec3::ZERO };
            part.batch.stage_if(touching, (p0 + k) as u32, 0, d, r2, 0.0);
            if part.batch.is_full() {
                flush_pairs(part, ctx, springs, direct, force, torque);
            }
        }
        flush_pairs(part, ctx, springs, direct, force, torque);

        part.wall_out.clear();
        part.wall_next.clear();
        part.worst_walls = Worst::default();
        let nw = ctx.walls.len();
        for i in part.grains.0..part.grains.1 {
            let x = ctx.pos[i];
            for (w, wall) in ctx.walls.iter().enumerate() {
                let (touching, wc) = wall.touch(x, ctx.r);
                // A miss offers overlap 0, which never beats the worst.
                let overlap = if touching { wc.overlap } else { 0.0 };
                part.worst_walls.see(overlap, i, true, w);
                // n/1 = n: the one-contact wall's normal.
                let key = (i * nw + w) as u32;
                part.batch.stage_if(touching, key, i as u32, wc.normal, 1.0, wc.overlap);
                if part.batch.is_full() {
                    flush_walls(part, ctx, direct, force, torque);
                }
            }
        }
        flush_walls(part, ctx, direct, force, torque);
    }
}

/// Evaluates a batch of pair contacts and keeps their results in batch order, or,
/// `direct` (one part, which owns every grain), adds them to both grains now.
#[inline(always)]
fn flush_pairs(
    part: &mut Part,
    ctx: &Ctx<'_>,
    springs: &mut [Vec3],
    direct: bool,
    force: &mut [Vec3],
    torq: &mut [Vec3],
) {
    let b = &mut part.batch;
    let p0 = part.pairs.0;
    // The one-contact loop's dv = vᵢ − vⱼ and w = Rᵢωᵢ + Rⱼωⱼ (Rᵢ = Rⱼ = R).
    let r = ctx.r;
    for e in 0..b.len {
        let k = b.key[e] as usize;
        let [i, j] = ctx.pairs[k];
        let (i, j) = (i as usize, j as usize);
        let w = r * ctx.omega[i] + r * ctx.omega[j];
        b.kinematics(e, ctx.vel[i] - ctx.vel[j], w, springs[k - p0]);
    }
    law(&ctx.c, &ctx.pair_shape, ctx.dt, b);
    for e in 0..b.len {
        let k = b.key[e] as usize;
        let [i, j] = ctx.pairs[k];
        part.worst_pairs
            .see(b.overlap[e], i as usize, false, j as usize);
        if b.dist[e] == 0.0 {
            // Two centres at one point have no normal: no force, the spring kept; the
            // guard stops the run.
            continue;
        }
        let (f, t, spring) = b.out(e);
        springs[k - p0] = spring;
        if direct {
            let (i, j) = (i as usize, j as usize);
            force[i] += f;
            force[j] -= f;
            // Equal radii: the same torque on both grains.
            torq[i] += t;
            torq[j] += t;
        } else {
            part.pair_out.push(Out {
                key: k as u32,
                force: f,
                torque: t,
            });
        }
    }
    b.len = 0;
}

/// Evaluates a batch of wall contacts (key: slot × walls + wall) and keeps their
/// results and new springs in batch ((slot, wall)) order; `direct`, it adds them to
/// the grains now (after all pairs: one part's walls come after its pairs).
#[inline(always)]
fn flush_walls(
    part: &mut Part,
    ctx: &Ctx<'_>,
    direct: bool,
    force: &mut [Vec3],
    torq: &mut [Vec3],
) {
    let b = &mut part.batch;
    let nw = ctx.walls.len();
    // dv = vᵢ, w = ωᵢ, and the law's s = R: the one-contact wall's v − R(ω × n).
    for e in 0..b.len {
        let i = b.slot[e] as usize;
        b.kinematics(e, ctx.vel[i], ctx.omega[i], ctx.table[b.key[e] as usize]);
    }
    law(&ctx.c, &ctx.wall_shape, ctx.dt, b);
    for e in 0..b.len {
        let slot = b.slot[e];
        let (f, t, spring) = b.out(e);
        part.wall_next.push(WallSpring {
            slot,
            wall: b.key[e] % nw as u32,
            spring,
        });
        if direct {
            force[slot as usize] += f;
            torq[slot as usize] += t;
        } else {
            part.wall_out.push(Out {
                key: slot,
                force: f,
                torque: t,
            });
        }
    }
    b.len = 0;
}

multiversion! {
    /// Adds every part's pair contacts, part after part (pair-list order), to those of
    /// their two grains that are in `grains` (the slices start at `grains.0`).
    fn add_pairs(
        grains: (usize, usize),
        outs: &[Vec<Out>],
        pairs: &[[u32; 2]],
        force: &mut [Vec3],
        torque: &mut [Vec3],
    ) {
        let (g0, g1) = grains;
        for out in outs {
            for o in out {
                let [i, j] = pairs[o.key as usize];
                let (i, j) = (i as usize, j as usize);
                if (g0..g1).contains(&i) {
                    force[i - g0] += o.force;
                    torque[i - g0] += o.torque;
                }
                // Equal radii: the same torque on both grains.
                if (g0..g1).contains(&j) {
                    force[j - g0] -= o.force;
                    torque[j - g0] += o.torque;
                }
            }
        }
    }
}

multiversion! {
    /// Adds a part's wall contacts to its grains, then the closing half kick, if any.
    fn add_walls(
        part: &mut Part,
        force: &mut [Vec3],
        torque: &mut [Vec3],
        vel: &mut [Vec3],
        omega: &mut [Vec3],
        kick: Option<(Real, Real)>,
    ) {
        let g0 = part.grains.0;
        for o in &part.wall_out {
            let i = o.key as usize - g0;
            force[i] += o.force;
            torque[i] += o.torque;
        }
        if let Some((km, ki)) = kick {
            axpy(vel, km, force);
            axpy(omega, ki, torque);
        }
    }
}

/// y += a·x over the flat components: the per-grain loop's v += (Δt/2·(1/m))·F, the
/// same operations, in vector registers.
#[inline(always)]
fn axpy(y: &mut [Vec3], a: Real, x: &[Vec3]) {
    let y: &mut [Real] = bytemuck::cast_slice_mut(y);
    let x: &[Real] = bytemuck::cast_slice(x);
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * *x;
    }
}

multiversion! {
    /// Stages 1–2 on one part's grains; the first grain that is not finite is found by
    /// a scan afterwards (each grain's update is its own, so it is the one a per-grain
    /// loop would stop at).
    fn drift_part(
        pos: &mut [Vec3],
        vel: &mut [Vec3],
        omega: &mut [Vec3],
        force: &mut [Vec3],
        torque: &mut [Vec3],
        kick: (Real, Real),
        dt: Real,
        periodic: Option<Real>,
        below: Real,
    ) -> (bool, Option<usize>) {
        axpy(vel, kick.0, force);
        axpy(omega, kick.1, torque);
        axpy(pos, dt, vel);
        let mut any_below = false;
        for x in pos.iter_mut() {
            if let Some(w) = periodic {
                x.x = wrap_x(x.x, w);
            }
            any_below |= x.z < below;
        }
        let finite = |v: &[Vec3]| {
            let flat: &[Real] = bytemuck::cast_slice(v);
            flat.iter().fold(true, |ok, x| ok & x.is_finite())
        };
        if finite(pos) & finite(vel) & finite(omega) {
            return (any_below, None);
        }
        let ok = |i: usize| pos[i].is_finite() && vel[i].is_finite() && omega[i].is_finite();
        (any_below, (0..pos.len()).find(|&i| !ok(i)))
    }
}
