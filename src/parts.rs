//! The step for grains of one size, split into parts that threads can take, with the
//! same bits for any number of parts.
//!
//! Each part owns a range of grain slots and the pairs whose grain i is in it (the pair
//! list is sorted by i, so these are a range of it too); the cuts share out pairs and
//! grains together. A step is three parallel stages:
//! - **drift** (each part its range of grains): half kick, drift, wrap, checks;
//! - **contacts** (each part its grains, and the pairs that reach them): gravity into
//!   its grains' force; then the pairs whose grain i is an earlier part's and whose
//!   grain j is its own ("incoming": the earlier part computes them too, for its grain
//!   i), added to grain j only; then its own pairs, added to grain i and, where grain
//!   j is its own too, to grain j; then its grains' wall contacts. All through the
//!   batched law ([`crate::kernel`]). The springs are read from this step's list and
//!   written to a second one (another part may be reading a spring that its owner is
//!   advancing); each pair's new spring and each grain's wall springs are written by
//!   one part, the owner of grain i. Between the steps of one
//!   [`Scene::run_steps`](crate::scene::Scene::run_steps) each part keeps its new
//!   wall springs and walks them at the next step, while the cuts stay the same (the
//!   list stays in that thread's cache); the scene's list is made from them whenever
//!   something else needs it (see [`Parts::settle_walls`]);
//! - **kick** (each part its grains): the closing half kick, once the guard has
//!   passed; between the steps of one `run_steps`, the next drift takes it instead.
//!
//! Only a grain's part writes its force, so no cache line goes back and forth between
//! threads. A grain g's pairs in pair-list order are (i, g) for i < g, by i, then
//! (g, j), by j: those with i in earlier parts come first, then its own part's. So each
//! grain's force is summed in the order of the one-contact loop (gravity, its pairs in
//! pair-list order, its walls in wall order) whatever the number of parts; an incoming
//! pair, computed from the same inputs by the same operations, gives the same bits in
//! both parts. The largest overlap is the first largest in list order (each part keeps
//! the first of its own pairs and walls, the parts are merged front to back with a
//! strict comparison). A part count of one runs every stage on the calling thread.
//!
//! Touching pairs are staged into the batch without branches; where the processor has
//! AVX-512, eight at a time (masks, compression to the front of a register), with
//! the same operations, so the same bits (a unit test compares the two).

use crate::geometry::Wall;
use crate::grid;
use crate::kernel::{law, Batch, Isa, Shape, CHUNK};
use crate::material::ContactParams;
use crate::math::{Real, Vec3};
use glam::BVec3;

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
                // SAFETY: the processor has every feature enabled here (all of
                // `kernel::AVX512_FEATURES`), checked at run time by `Isa::detect`.
                return unsafe { avx512($($a),*) };
            }
            imp($($a),*)
        }
    };
}

/// What one part owns: its ranges, its batch and its results.
#[derive(Clone, Debug)]
struct Part {
    /// Its place among the parts.
    index: usize,
    /// Its grains, slots `grains.0..grains.1`.
    grains: (usize, usize),
    /// Its pairs, `pairs.0..pairs.1` of the pair list: those whose grain i is its.
    pairs: (usize, usize),
    batch: Box<Batch>,
    /// The incoming pairs (grain i an earlier part's, grain j its own), in pair-list
    /// order, with their springs, and room for the springs the law returns (unused:
    /// the owner of grain i keeps them).
    incoming: Vec<[u32; 2]>,
    incoming_springs: Vec<Vec3>,
    incoming_next: Vec<Vec3>,
    wall_next: Vec<WallSpring>,
    /// Where its walk through the last step's wall springs is.
    wall_at: usize,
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
    fn new(index: usize) -> Part {
        Part {
            index,
            grains: (0, 0),
            pairs: (0, 0),
            batch: Batch::new(),
            incoming: vec![],
            incoming_springs: vec![],
            incoming_next: vec![],
            wall_next: vec![],
            wall_at: 0,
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
    team: Option<Team>,
    /// The grain count and list version the cuts were made for (`None`: grains only).
    cut_for: Option<(usize, u64)>,
    /// Each part's new wall springs of the last force evaluation, when the scene's
    /// list has not been made from them yet (`walls_pending`): each part then walks
    /// its own, in its own thread's cache, as long as the cuts stay the same.
    wall_prev: Vec<Vec<WallSpring>>,
    walls_pending: bool,
}

impl Default for Parts {
    fn default() -> Self {
        Parts {
            parts: vec![Part::new(0)],
            team: None,
            cut_for: None,
            wall_prev: vec![vec![]],
            walls_pending: false,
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
            parts: (0..threads).map(Part::new).collect(),
            team,
            cut_for: None,
            wall_prev: vec![vec![]; threads],
            walls_pending: false,
        })
    }

    /// Number of parts (threads).
    pub fn threads(&self) -> usize {
        self.parts.len()
    }

    /// The threads, if more than one.
    pub(crate) fn team(&self) -> Option<&Team> {
        self.team.as_ref()
    }

    /// Cuts `n` grains into ranges, one per part, and the pair list (sorted by grain i)
    /// at their starts, so that each part's pairs have their grain i in it. Low slots
    /// are grain i of more pairs than high ones (i < j), so the cuts share out pairs
    /// and grains together (a grain's walls and sums cost about one pair), not grains.
    fn cut(&mut self, n: usize, pairs: &[[u32; 2]]) {
        let t = self.parts.len();
        let before = |g: usize| pairs.partition_point(|p| (p[0] as usize) < g);
        let total = pairs.len() + n;
        let mut start = (0, 0);
        for (k, part) in self.parts.iter_mut().enumerate() {
            let end = if k + 1 == t {
                (n, pairs.len())
            } else {
                let target = total * (k + 1) / t;
                // The first grain whose pairs and grains before it reach the target.
                let (mut lo, mut hi) = (start.0, n);
                while lo < hi {
                    let mid = (lo + hi) / 2;
                    if before(mid) + mid < target {
                        lo = mid + 1;
                    } else {
                        hi = mid;
                    }
                }
                (lo, before(lo))
            };
            part.grains = (start.0, end.0);
            part.pairs = (start.1, end.1);
            start = end;
        }
    }

    /// Runs `f` on every part with its own slices of the grain arrays (`grain`, cut at
    /// the parts' grain ranges) and of the pair springs (cut at its pair range; a
    /// stage without springs passes none), each part on its own thread.
    fn run<const G: usize, F>(&mut self, grain: [&mut [Vec3]; G], springs: &mut [Vec3], f: &F)
    where
        F: Fn(&mut Part, [&mut [Vec3]; G], &mut [Vec3]) + Sync,
    {
        run_parts(&mut self.parts, self.team.as_ref(), grain, springs, f)
    }
}

/// [`Parts::run`] on the parts and team borrowed apart from the rest of [`Parts`].
fn run_parts<const G: usize, F>(
    parts: &mut [Part],
    team: Option<&Team>,
    grain: [&mut [Vec3]; G],
    springs: &mut [Vec3],
    f: &F,
) where
    F: Fn(&mut Part, [&mut [Vec3]; G], &mut [Vec3]) + Sync,
{
    let Some(team) = team else {
        // One part: it owns everything.
        return f(&mut parts[0], grain, springs);
    };
    let mut rest = grain;
    let mut rest_springs = springs;
    let with_springs = !rest_springs.is_empty();
    let mut jobs = Vec::with_capacity(parts.len());
    for part in parts.iter_mut() {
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
    /// This step's pair springs, in list order.
    springs: &'a [Vec3],
    /// An upper bound of j − i over the pairs.
    span: usize,
    /// Whether the processor has what [`x86::stage_pairs`] needs.
    avx512: bool,
    /// Whether the walls are two planes and profiles, and those planes.
    two_planes: Option<TwoPlanes>,
    walls: &'a [Wall],
    /// The wall springs of the last step, sorted by (slot, wall), or, if the parts
    /// kept theirs, each part's (`wall_prev`, made for the same cuts).
    wall_springs: &'a [WallSpring],
    wall_prev: Option<&'a [Vec<WallSpring>]>,
}

/// Walls that are two planes (the plates) and profiles (the floor): the planes, by
/// wall index, unit normal and offset, and the highest point of any profile, above
/// which a grain farther than its radius touches none of them
/// ([`crate::geometry::Profile::contact`]'s first test).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TwoPlanes {
    planes: [(usize, Vec3, Real); 2],
    z_max: Real,
}

impl TwoPlanes {
    fn of(walls: &[Wall]) -> Option<TwoPlanes> {
        let mut planes = [(0, Vec3::ZERO, 0.0); 2];
        let (mut found, mut z_max) = (0, Real::NEG_INFINITY);
        for (w, wall) in walls.iter().enumerate() {
            match wall {
                Wall::Plane { normal, offset } => {
                    if found == 2 {
                        return None;
                    }
                    planes[found] = (w, *normal, *offset);
                    found += 1;
                }
                Wall::Profile(p) => z_max = z_max.max(p.z_max),
            }
        }
        (found == 2).then_some(TwoPlanes { planes, z_max })
    }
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
    /// An upper bound of j − i over `pairs`.
    pub span: usize,
    /// The list's version ([`crate::grid::Neighbours`]): the cuts are kept while it
    /// and the grain count stay the same.
    pub version: u64,
    /// This step's pair springs, and where the advanced ones go (same length).
    pub springs: &'a [Vec3],
    pub springs_next: &'a mut [Vec3],
    pub walls: &'a [Wall],
    pub wall_springs: &'a mut Vec<WallSpring>,
}

impl Parts {
    /// Stages 5–7 of the step for grains of one size: F, T at the current state, the
    /// springs advanced, and, if `kick` = Δt/2 · (1/m, 1/I) and no overlap exceeds
    /// `max_overlap` (the guard will pass), the closing half kick, unless `defer` leaves
    /// it to the caller. Returns the largest overlap and whether it kicked (or would
    /// have).
    pub(crate) fn forces(
        &mut self,
        s: Forces<'_>,
        kick: Option<(Real, Real)>,
        defer: bool,
        max_overlap: Real,
    ) -> (Worst, bool) {
        let n = s.pos.len();
        if self.cut_for != Some((n, s.version)) {
            // The parts' wall springs were made for the old cuts.
            self.settle_walls(s.wall_springs);
            self.cut(n, s.pairs);
            self.cut_for = Some((n, s.version));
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
            springs: s.springs,
            span: s.span,
            avx512: simd_stage(),
            two_planes: TwoPlanes::of(s.walls),
            walls: s.walls,
            wall_springs: &s.wall_springs[..],
            wall_prev: self.walls_pending.then_some(&self.wall_prev[..]),
        };
        run_parts(
            &mut self.parts,
            self.team.as_ref(),
            [&mut *s.force, &mut *s.torque],
            s.springs_next,
            &|part, [f, t], sp| contacts(part, &ctx, f, t, sp),
        );
        // The new wall springs stay with the parts (the old lists become their
        // buffers); the scene's list is made from them when it is next needed.
        for (part, prev) in self.parts.iter_mut().zip(self.wall_prev.iter_mut()) {
            std::mem::swap(&mut part.wall_next, prev);
        }
        self.walls_pending = true;
        if !defer {
            self.settle_walls(s.wall_springs);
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
        if let Some(kick) = kick.filter(|_| !defer) {
            self.run(
                [&mut *s.force, &mut *s.torque, &mut *s.vel, &mut *s.omega],
                &mut [],
                &|_, [f, t, v, w], _| half_kick(v, w, f, t, kick),
            );
        }
        (worst, kick.is_some())
    }

    /// Makes `scene`'s wall springs, sorted by (slot, wall), the parts' new ones if
    /// these are pending (the first part's list becomes the scene's, the others' are
    /// appended); else leaves it.
    pub(crate) fn settle_walls(&mut self, scene: &mut Vec<WallSpring>) {
        if !std::mem::take(&mut self.walls_pending) {
            return;
        }
        std::mem::swap(scene, &mut self.wall_prev[0]);
        for prev in &self.wall_prev[1..] {
            scene.extend_from_slice(prev);
        }
    }

    /// Stages 1–2 for grains of one mass: v += (Δt/2)(1/m) F, ω += (Δt/2)(1/I) T
    /// (`twice`: two such additions, the last step's closing kick and this one's),
    /// x += Δt v, x wrapped. Returns whether a grain is below `below` and whether a
    /// grain moved farther than the pair list allows (`reference`: the positions at the
    /// list's build and the squared limit, see [`crate::grid::Neighbours::stale`];
    /// `None`: stale), or the slot of the first grain whose state is not finite.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn drift(
        &mut self,
        p: &mut Particles,
        kick: (Real, Real),
        twice: bool,
        dt: Real,
        periodic: Option<Real>,
        below: Real,
        reference: Option<(&[Vec3], Real)>,
    ) -> Result<(bool, bool), usize> {
        // The last force evaluation's cuts (it was of these grains), or even ones.
        if self.parts.last().map(|p| p.grains.1) != Some(p.len()) {
            self.cut(p.len(), &[]);
            self.cut_for = None;
        }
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
                let reference = reference.map(|(r, lim)| (&r[part.grains.0..part.grains.1], lim));
                let moves = Moves {
                    kick,
                    twice,
                    dt,
                    periodic,
                    below,
                };
                let (below, bad, moved) = drift_part(x, v, w, f, t, &moves, reference);
                part.below = below;
                part.bad = bad.map(|k| part.grains.0 + k);
                part.moved = moved;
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
    /// The contact stage of one part: gravity into its grains, then its incoming
    /// pairs, its own pairs and its grains' wall contacts through the batched law,
    /// each batch's results added to its grains at once. `force`, `torque` are its
    /// grains' (from slot `part.grains.0`), `springs` its pairs' new springs.
    fn contacts(
        part: &mut Part,
        ctx: &Ctx<'_>,
        force: &mut [Vec3],
        torque: &mut [Vec3],
        springs: &mut [Vec3],
    ) {
        for (f, t) in force.iter_mut().zip(torque.iter_mut()) {
            *f = ctx.weight;
            *t = Vec3::ZERO;
        }
        let reach2 = {
            let sum = ctx.r + ctx.r;
            sum * sum
        };
        part.worst_pairs = Worst::default();
        part.batch.len = 0;
        let (g0, g1) = part.grains;

        // Incoming pairs: grain i in an earlier part, so i ≥ g0 − span, and j its own.
        let mut incoming = std::mem::take(&mut part.incoming);
        let mut incoming_springs = std::mem::take(&mut part.incoming_springs);
        let mut incoming_next = std::mem::take(&mut part.incoming_next);
        incoming.clear();
        incoming_springs.clear();
        if g0 > 0 {
            let from = ctx.pairs.partition_point(|p| (p[0] as usize) < g0.saturating_sub(ctx.span));
            for k in from..part.pairs.0 {
                let [i, j] = ctx.pairs[k];
                if (g0..g1).contains(&(j as usize)) {
                    debug_assert!((i as usize) < g0);
                    incoming.push([i, j]);
                    incoming_springs.push(ctx.springs[k]);
                }
            }
        }
        incoming_next.clear();
        incoming_next.resize(incoming.len(), Vec3::ZERO);
        pair_blocks::<true>(part, ctx, &incoming, &incoming_springs, &mut incoming_next, 0, reach2, force, torque);
        part.incoming = incoming;
        part.incoming_springs = incoming_springs;
        part.incoming_next = incoming_next;

        // Its own pairs.
        let (p0, p1) = part.pairs;
        pair_blocks::<false>(part, ctx, &ctx.pairs[p0..p1], &ctx.springs[p0..p1], springs, p0, reach2, force, torque);

        part.wall_next.clear();
        // The first of the last step's wall springs that can be one of this part's.
        let old = match ctx.wall_prev {
            Some(prev) => &prev[part.index][..],
            None => ctx.wall_springs,
        };
        part.wall_at = old.partition_point(|o| (o.slot as usize) < g0);
        part.worst_walls = Worst::default();
        // Blocks of grains whose wall candidates cannot overfill the batch.
        let nw = ctx.walls.len().max(1);
        let mut i0 = g0;
        while i0 < g1 {
            let i1 = (i0 + part.batch.room() / nw).min(g1);
            stage_walls(part, ctx, i0..i1);
            i0 = i1;
            if part.batch.room() < nw.max(16) {
                flush_walls(part, ctx, old, force, torque);
            }
        }
        flush_walls(part, ctx, old, force, torque);
    }
}

/// The pairs `pairs` (pairs `base..` of the list, or, `INCOMING`, a part's incoming
/// pairs, `base` 0) through the law in batches, with their springs `old` and the new
/// ones written to `next`; their forces added to the part's grains (`force`, `torque`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_blocks<const INCOMING: bool>(
    part: &mut Part,
    ctx: &Ctx<'_>,
    pairs: &[[u32; 2]],
    old: &[Vec3],
    next: &mut [Vec3],
    base: usize,
    reach2: Real,
    force: &mut [Vec3],
    torque: &mut [Vec3],
) {
    // Blocks of pairs that cannot overfill the batch; it is evaluated once nearly
    // full, so that its vectors run on real contacts.
    let mut k0 = 0;
    while k0 < pairs.len() {
        let k1 = (k0 + part.batch.room()).min(pairs.len());
        let block = &pairs[k0..k1];
        let (old, new) = (&old[k0..k1], &mut next[k0..k1]);
        match ctx.periodic {
            Some(w) => {
                stage_pairs::<true>(&mut part.batch, ctx, block, old, new, base + k0, w, reach2)
            }
            None => stage_pairs::<false>(
                &mut part.batch,
                ctx,
                block,
                old,
                new,
                base + k0,
                0.0,
                reach2,
            ),
        }
        k0 = k1;
        if part.batch.room() < 16 {
            flush_pairs::<INCOMING>(part, ctx, next, base, force, torque);
        }
    }
    // The incoming pairs' contacts are added before the part's own (list order).
    flush_pairs::<INCOMING>(part, ctx, next, base, force, torque);
}

/// Stages the wall contacts of grains `grains` (at most the batch's room / walls):
/// every (grain, wall) candidate is written after the batch's last entry and kept if
/// it touches, as for pairs.
#[inline(always)]
fn stage_walls(part: &mut Part, ctx: &Ctx<'_>, grains: std::ops::Range<usize>) {
    let nw = ctx.walls.len();
    let b = &mut part.batch;
    let worst = &mut part.worst_walls;
    debug_assert!(grains.len() * nw <= CHUNK - b.len);
    // Eight grains at a time in AVX-512 registers where the walls allow (two planes,
    // the rest profiles that these grains are all above) and the processor has them;
    // the others one at a time: the same operations, the same entries in the same
    // order, the same worst.
    let mut i = grains.start;
    #[cfg(target_arch = "x86_64")]
    if let (true, Some(two)) = (ctx.avx512, ctx.two_planes.as_ref()) {
        while i + 8 <= grains.end {
            // SAFETY: the processor has AVX-512 (checked when `ctx` was made); the
            // block's candidates fit in the batch, so sixteen entries from its end do.
            if !unsafe { x86::stage_walls(b, ctx.pos, i, ctx.r, nw, two, worst) } {
                stage_walls_one_by_one(b, worst, ctx, i..i + 8);
            }
            i += 8;
        }
    }
    stage_walls_one_by_one(b, worst, ctx, i..grains.end);
}

/// [`stage_walls`] one grain and one wall at a time.
#[inline(always)]
fn stage_walls_one_by_one(
    b: &mut Batch,
    worst: &mut Worst,
    ctx: &Ctx<'_>,
    grains: std::ops::Range<usize>,
) {
    let nw = ctx.walls.len();
    let mut len = b.len;
    for i in grains {
        let x = ctx.pos[i];
        for (w, wall) in ctx.walls.iter().enumerate() {
            let (touching, wc) = wall.touch(x, ctx.r);
            // A miss offers overlap 0, which never beats the worst.
            let overlap = if touching { wc.overlap } else { 0.0 };
            worst.see(overlap, i, true, w);
            let e = len.min(CHUNK - 1);
            b.key[e] = (i * nw + w) as u32;
            b.slot[e] = i as u32;
            b.d[0][e] = wc.normal.x;
            b.d[1][e] = wc.normal.y;
            b.d[2][e] = wc.normal.z;
            b.overlap[e] = wc.overlap;
            len = e + touching as usize;
        }
    }
    b.len = len;
}

/// Stages the touching pairs of `block` (pairs `base..`, at most the batch's room) into
/// the batch with their springs `old`, and writes to `new` each pair's spring if it
/// touches (the law overwrites it), zero if not. About half the
/// listed pairs touch, in no pattern: every pair is written after the batch's last
/// entry and kept only if it touches, without a branch to mispredict; the square root
/// and the overlap are the batch's (the worst overlap is seen there).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn stage_pairs<const PERIODIC: bool>(
    b: &mut Batch,
    ctx: &Ctx<'_>,
    block: &[[u32; 2]],
    old: &[Vec3],
    new: &mut [Vec3],
    base: usize,
    width: Real,
    reach2: Real,
) {
    debug_assert!(block.len() <= CHUNK - b.len);
    assert!(old.len() == block.len() && new.len() == block.len());
    // Eight pairs at a time in AVX-512 registers where the processor has them, the
    // rest (or all) one at a time: the same operations, so the same bits.
    #[cfg(target_arch = "x86_64")]
    let done = if ctx.avx512 {
        // SAFETY: the processor has AVX-512 (checked when `ctx` was made).
        unsafe { x86::stage_pairs::<PERIODIC>(b, ctx.pos, block, old, new, base, width, reach2) }
    } else {
        0
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = 0;
    let (block, base) = (&block[done..], base + done);
    let (old, new) = (&old[done..], &mut new[done..]);
    let n = ctx.pos.len();
    let half = 0.5 * width;
    let mut len = b.len;
    for (k, ((&[i, j], &s), spring)) in block.iter().zip(old).zip(new.iter_mut()).enumerate() {
        let (i, j) = (i as usize, j as usize);
        assert!(i < j && j < n, "pair list out of date");
        let mut d = ctx.pos[i] - ctx.pos[j];
        if PERIODIC {
            // wrap_dx without branches: the same operation on the same value.
            let dx = d.x;
            let up = if dx < -half { dx + width } else { dx };
            d.x = if dx > half { dx - width } else { up };
        }
        let r2 = d.length_squared();
        let touching = r2 < reach2;
        *spring = Vec3::select(BVec3::splat(touching), s, Vec3::ZERO);
        // `len` < CHUNK here (the block fits); the min only spares a bounds check.
        let e = len.min(CHUNK - 1);
        b.key[e] = (base + k) as u32;
        b.slot[e] = i as u32;
        b.other[e] = j as u32;
        b.d[0][e] = d.x;
        b.d[1][e] = d.y;
        b.d[2][e] = d.z;
        b.dist[e] = r2;
        b.spring[0][e] = s.x;
        b.spring[1][e] = s.y;
        b.spring[2][e] = s.z;
        len = e + touching as usize;
    }
    b.len = len;
}

/// Evaluates a batch of pair contacts and adds them to the part's grains: to both
/// grains of its own pairs where grain j is its too (else to grain i only; grain j's
/// part adds it), to grain j only of `INCOMING` pairs. Writes each pair's new spring
/// to `next[key − base]` and sees its overlap, its own pairs only.
#[inline(always)]
fn flush_pairs<const INCOMING: bool>(
    part: &mut Part,
    ctx: &Ctx<'_>,
    next: &mut [Vec3],
    base: usize,
    force: &mut [Vec3],
    torq: &mut [Vec3],
) {
    let b = &mut part.batch;
    let (g0, g1) = part.grains;
    // The one-contact loop's dv = vᵢ − vⱼ and w = Rᵢωᵢ + Rⱼωⱼ (Rᵢ = Rⱼ = R); the
    // springs are staged.
    let r = ctx.r;
    for e in 0..b.len {
        let (i, j) = (b.slot[e] as usize, b.other[e] as usize);
        let w = r * ctx.omega[i] + r * ctx.omega[j];
        b.dv_w(e, ctx.vel[i] - ctx.vel[j], w);
    }
    law(&ctx.c, &ctx.pair_shape, ctx.dt, b);
    for e in 0..b.len {
        let (i, j) = (b.slot[e] as usize, b.other[e] as usize);
        if !INCOMING {
            part.worst_pairs.see(b.overlap[e], i, false, j);
        }
        if b.dist[e] == 0.0 {
            // Two centres at one point have no normal: no force, the spring kept; the
            // guard stops the run.
            continue;
        }
        let (f, t, spring) = b.out(e);
        // Equal radii: the same torque on both grains.
        if INCOMING {
            force[j - g0] -= f;
            torq[j - g0] += t;
        } else {
            next[b.key[e] as usize - base] = spring;
            force[i - g0] += f;
            torq[i - g0] += t;
            if j < g1 {
                force[j - g0] -= f;
                torq[j - g0] += t;
            }
        }
    }
    b.len = 0;
}

/// Evaluates a batch of wall contacts (key: slot × walls + wall), adds them to the
/// part's grains (after all its pairs) and keeps their new springs in batch ((slot,
/// wall)) order.
#[inline(always)]
fn flush_walls(
    part: &mut Part,
    ctx: &Ctx<'_>,
    old: &[WallSpring],
    force: &mut [Vec3],
    torq: &mut [Vec3],
) {
    let b = &mut part.batch;
    let g0 = part.grains.0;
    let nw = ctx.walls.len();
    // dv = vᵢ, w = ωᵢ, and the law's s = R: the one-contact wall's v − R(ω × n). The
    // spring: the last step's, found by walking its list (sorted by key, like the
    // batch) alongside; zero for a new contact.
    let mut at = part.wall_at;
    let key_of = |o: &WallSpring| o.slot * nw as u32 + o.wall;
    for e in 0..b.len {
        let i = b.slot[e] as usize;
        let key = b.key[e];
        while at < old.len() && key_of(&old[at]) < key {
            at += 1;
        }
        let spring = match old.get(at) {
            Some(o) if key_of(o) == key => o.spring,
            _ => Vec3::ZERO,
        };
        b.kinematics(e, ctx.vel[i], ctx.omega[i], spring);
    }
    part.wall_at = at;
    law(&ctx.c, &ctx.wall_shape, ctx.dt, b);
    for e in 0..b.len {
        let slot = b.slot[e];
        let (f, t, spring) = b.out(e);
        part.wall_next.push(WallSpring {
            slot,
            wall: b.key[e] % nw as u32,
            spring,
        });
        force[slot as usize - g0] += f;
        torq[slot as usize - g0] += t;
    }
    b.len = 0;
}

multiversion! {
    /// The closing half kick of a part's grains: v += (Δt/2)(1/m) F, ω += (Δt/2)(1/I) T.
    fn half_kick(
        vel: &mut [Vec3],
        omega: &mut [Vec3],
        force: &mut [Vec3],
        torque: &mut [Vec3],
        kick: (Real, Real),
    ) {
        axpy(vel, kick.0, force);
        axpy(omega, kick.1, torque);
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

/// y += a·x twice, in one pass: (y + a·x) + a·x, the same operations as two [`axpy`].
#[inline(always)]
fn axpy_twice(y: &mut [Vec3], a: Real, x: &[Vec3]) {
    let y: &mut [Real] = bytemuck::cast_slice_mut(y);
    let x: &[Real] = bytemuck::cast_slice(x);
    for (y, x) in y.iter_mut().zip(x) {
        let ax = a * *x;
        *y = (*y + ax) + ax;
    }
}

/// The drift's constants: Δt/2 · (1/m, 1/I), whether to kick twice (see
/// [`Parts::drift`]), Δt, the periodic width, the removal height.
struct Moves {
    kick: (Real, Real),
    twice: bool,
    dt: Real,
    periodic: Option<Real>,
    below: Real,
}

/// Grains the drift takes at a time: each block's arrays stay in the L1 cache from its
/// kicks to its checks.
const DRIFT_BLOCK: usize = 64;

multiversion! {
    /// Stages 1–2 on one part's grains, a block at a time: the kicks and the drift over
    /// the flat components, then the wrap, the removal test, the finiteness test and
    /// the staleness test of [`Neighbours::stale`](crate::grid::Neighbours::stale)
    /// (`reference`: the part's positions at the list's build and the squared limit;
    /// `None`: stale) grain by grain. Returns whether a grain is below the removal
    /// height, the first grain that is not finite (found by a scan afterwards: each
    /// grain's update is its own, so it is the one a per-grain loop would stop at),
    /// and whether a grain moved farther than the list allows.
    fn drift_part(
        pos: &mut [Vec3],
        vel: &mut [Vec3],
        omega: &mut [Vec3],
        force: &mut [Vec3],
        torque: &mut [Vec3],
        m: &Moves,
        reference: Option<(&[Vec3], Real)>,
    ) -> (bool, Option<usize>, bool) {
        let (mut any_below, mut finite, mut moved) = (false, true, reference.is_none());
        let n = pos.len();
        let mut k0 = 0;
        while k0 < n {
            let k1 = (k0 + DRIFT_BLOCK).min(n);
            let (x, v, w) = (&mut pos[k0..k1], &mut vel[k0..k1], &mut omega[k0..k1]);
            let (f, t) = (&force[k0..k1], &torque[k0..k1]);
            if m.twice {
                axpy_twice(v, m.kick.0, f);
                axpy_twice(w, m.kick.1, t);
            } else {
                axpy(v, m.kick.0, f);
                axpy(w, m.kick.1, t);
            }
            axpy(x, m.dt, v);
            for x in x.iter_mut() {
                if let Some(w) = m.periodic {
                    x.x = wrap_x(x.x, w);
                }
                any_below |= x.z < m.below;
            }
            let all_finite = |v: &[Vec3]| {
                let flat: &[Real] = bytemuck::cast_slice(v);
                flat.iter().fold(true, |ok, x| ok & x.is_finite())
            };
            finite &= all_finite(x) & all_finite(v) & all_finite(w);
            if let Some((r, lim)) = reference {
                moved = moved || grid::moved(x, &r[k0..k1], lim, m.periodic);
            }
            k0 = k1;
        }
        if finite {
            return (any_below, None, moved);
        }
        let ok = |i: usize| pos[i].is_finite() && vel[i].is_finite() && omega[i].is_finite();
        (any_below, (0..n).find(|&i| !ok(i)), moved)
    }
}

/// Whether the pair stage can run in AVX-512 registers here.
fn simd_stage() -> bool {
    #[cfg(target_arch = "x86_64")]
    return x86::available();
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The pair stage in AVX-512 registers.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Batch, Real, TwoPlanes, Vec3, Worst, CHUNK};
    use std::arch::x86_64::*;

    /// Whether the processor has what [`stage_pairs`] needs.
    pub(super) fn available() -> bool {
        crate::kernel::Isa::detect() == crate::kernel::Isa::Avx512
    }

    /// Lane `t` of x, y or z (`c`) of eight springs stored x y z x y z … in three
    /// registers: indices into the first two registers, then into (that, third).
    const fn deinterleave(c: usize) -> ([i64; 8], [i64; 8]) {
        let (mut first, mut second) = ([0; 8], [0; 8]);
        let mut t = 0;
        while t < 8 {
            let at = 3 * t + c;
            if at < 16 {
                first[t] = at as i64;
                second[t] = t as i64;
            } else {
                second[t] = (8 + at - 16) as i64;
            }
            t += 1;
        }
        (first, second)
    }

    /// Stages the wall contacts of grains `i..i + 8` as [`super::stage_walls_one_by_one`]
    /// does, if none of them is within its radius of the profiles' highest point (so
    /// that the profiles give no contact and no overlap): the two planes' candidates,
    /// (i, a), (i, b), (i + 1, a), …, computed lane by lane with the same operations
    /// (n·x − offset as glam's dot, then R − dist), the touching ones compressed to the
    /// batch's end; the worst seen in that order. Returns false, staging nothing, if
    /// some grain is that close.
    ///
    /// # Safety
    /// The processor must have AVX-512F, VL, BW and DQ, and BMI2; the batch must have
    /// room for sixteen entries.
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,popcnt,bmi2")]
    pub(super) unsafe fn stage_walls(
        b: &mut Batch,
        pos: &[Vec3],
        i: usize,
        r: Real,
        nw: usize,
        two: &TwoPlanes,
        worst: &mut Worst,
    ) -> bool {
        assert!(i + 8 <= pos.len() && b.len + 16 <= CHUNK);
        assert!((i + 8) * nw < i32::MAX as usize);
        let p: *const f64 = pos.as_ptr().add(i).cast();
        let s = [
            _mm512_loadu_pd(p),
            _mm512_loadu_pd(p.add(8)),
            _mm512_loadu_pd(p.add(16)),
        ];
        const IDX: [([i64; 8], [i64; 8]); 3] = [deinterleave(0), deinterleave(1), deinterleave(2)];
        let mut c = [_mm512_setzero_pd(); 3];
        for (to, (f, z)) in c.iter_mut().zip(IDX.iter()) {
            let f = _mm512_loadu_si512(f.as_ptr().cast());
            let z = _mm512_loadu_si512(z.as_ptr().cast());
            *to = _mm512_permutex2var_pd(_mm512_permutex2var_pd(s[0], f, s[1]), z, s[2]);
        }
        let [x, y, z] = c;
        let rv = _mm512_set1_pd(r);
        // The profiles' first test: p.z − R > z_max, for every grain.
        let far = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(_mm512_sub_pd(z, rv), _mm512_set1_pd(two.z_max));
        if far != 0xff {
            return false;
        }
        // dist = n·x − offset, glam's dot: (nx x + ny y) + nz z; touching: 0 ≤ dist < R.
        // (No closure: see `stage_pairs`.)
        let mut touch = [(0u8, _mm512_setzero_pd()); 2];
        for (to, &(_, n, off)) in touch.iter_mut().zip(two.planes.iter()) {
            let dot = _mm512_add_pd(
                _mm512_add_pd(
                    _mm512_mul_pd(_mm512_set1_pd(n.x), x),
                    _mm512_mul_pd(_mm512_set1_pd(n.y), y),
                ),
                _mm512_mul_pd(_mm512_set1_pd(n.z), z),
            );
            let dist = _mm512_sub_pd(dot, _mm512_set1_pd(off));
            let m = _mm512_cmp_pd_mask::<_CMP_GE_OQ>(dist, _mm512_setzero_pd())
                & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(dist, rv);
            *to = (m, _mm512_sub_pd(rv, dist));
        }
        let [(ma, oa), (mb, ob)] = touch;
        // The worst: only if some touching candidate beats it, in candidate order.
        let beat = _mm512_set1_pd(worst.overlap);
        let beats = _mm512_mask_cmp_pd_mask::<_CMP_GT_OQ>(ma, oa, beat)
            | _mm512_mask_cmp_pd_mask::<_CMP_GT_OQ>(mb, ob, beat);
        if beats != 0 {
            let (mut va, mut vb) = ([0.0; 8], [0.0; 8]);
            _mm512_storeu_pd(va.as_mut_ptr(), _mm512_maskz_mov_pd(ma, oa));
            _mm512_storeu_pd(vb.as_mut_ptr(), _mm512_maskz_mov_pd(mb, ob));
            for t in 0..8 {
                worst.see(va[t], i + t, true, two.planes[0].0);
                worst.see(vb[t], i + t, true, two.planes[1].0);
            }
        }
        // Candidates in (grain, wall) order: a and b interleaved, four grains a register.
        let lo = _mm512_setr_epi64(0, 8, 1, 9, 2, 10, 3, 11);
        let hi = _mm512_setr_epi64(4, 12, 5, 13, 6, 14, 7, 15);
        let (ma, mb) = (ma as u32, mb as u32);
        let masks = [
            (_pdep_u32(ma & 0xf, 0x55) | _pdep_u32(mb & 0xf, 0xaa)) as u8,
            (_pdep_u32(ma >> 4, 0x55) | _pdep_u32(mb >> 4, 0xaa)) as u8,
        ];
        let (wa, na) = (two.planes[0].0, two.planes[0].1);
        let (wb, nb) = (two.planes[1].0, two.planes[1].1);
        let normal = [
            _mm512_setr_pd(na.x, nb.x, na.x, nb.x, na.x, nb.x, na.x, nb.x),
            _mm512_setr_pd(na.y, nb.y, na.y, nb.y, na.y, nb.y, na.y, nb.y),
            _mm512_setr_pd(na.z, nb.z, na.z, nb.z, na.z, nb.z, na.z, nb.z),
        ];
        let (i32_, nw32) = (i as i32, nw as i32);
        let mut len = b.len;
        for (half, (idx, m)) in [lo, hi].into_iter().zip(masks).enumerate() {
            let e = len;
            let overlap = _mm512_permutex2var_pd(oa, idx, ob);
            _mm512_storeu_pd(
                b.overlap.as_mut_ptr().add(e),
                _mm512_maskz_compress_pd(m, overlap),
            );
            for (c, n) in normal.iter().enumerate() {
                _mm512_storeu_pd(b.d[c].as_mut_ptr().add(e), _mm512_maskz_compress_pd(m, *n));
            }
            let g = i32_ + 4 * half as i32;
            let slot = _mm256_setr_epi32(g, g, g + 1, g + 1, g + 2, g + 2, g + 3, g + 3);
            let key = _mm256_add_epi32(
                _mm256_mullo_epi32(slot, _mm256_set1_epi32(nw32)),
                _mm256_setr_epi32(
                    wa as i32, wb as i32, wa as i32, wb as i32, wa as i32, wb as i32, wa as i32,
                    wb as i32,
                ),
            );
            _mm256_storeu_si256(
                b.key.as_mut_ptr().add(e).cast(),
                _mm256_maskz_compress_epi32(m, key),
            );
            _mm256_storeu_si256(
                b.slot.as_mut_ptr().add(e).cast(),
                _mm256_maskz_compress_epi32(m, slot),
            );
            len += m.count_ones() as usize;
        }
        b.len = len;
        true
    }

    /// Stages the first multiple of eight pairs of `block` as [`super::stage_pairs`]
    /// does, eight at a time, with the same operations lane by lane (a select is a
    /// blend, a kept entry is compressed to the front of a register and stored at the
    /// batch's end); returns how many pairs it staged.
    ///
    /// # Safety
    /// The processor must have AVX-512F, VL, BW and DQ, and BMI2.
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,popcnt,bmi2")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn stage_pairs<const PERIODIC: bool>(
        b: &mut Batch,
        pos: &[Vec3],
        block: &[[u32; 2]],
        old: &[Vec3],
        new: &mut [Vec3],
        base: usize,
        width: Real,
        reach2: Real,
    ) -> usize {
        let groups = block.len() / 8;
        let mut len = b.len;
        // The block fits in the batch, so eight entries from `len` always do while
        // eight pairs remain.
        assert!(len + 8 * groups <= CHUNK && old.len() >= 8 * groups && new.len() >= 8 * groups);
        assert!(pos.len() < i32::MAX as usize);
        let n = _mm256_set1_epi32(pos.len() as i32);
        let half = _mm512_set1_pd(0.5 * width);
        let neg_half = _mm512_set1_pd(-(0.5 * width));
        let w = _mm512_set1_pd(width);
        let reach2 = _mm512_set1_pd(reach2);
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        // No closures here: one that takes a vector or a mask and is not inlined would
        // lack AVX-512 (LLVM then fails to build it, as in the doc tests' builds).
        const IDX: [([i64; 8], [i64; 8]); 3] = [deinterleave(0), deinterleave(1), deinterleave(2)];
        let mut idx = [(_mm512_setzero_si512(), _mm512_setzero_si512()); 3];
        for (to, (f, s)) in idx.iter_mut().zip(IDX.iter()) {
            *to = (
                _mm512_loadu_si512(f.as_ptr().cast()),
                _mm512_loadu_si512(s.as_ptr().cast()),
            );
        }
        // The separations first, one pair at a time (eight-lane gathers measured no
        // faster than this): loads in order, no dependence on `len`.
        let sep = &mut b.scratch;
        for (k, &[i, j]) in block[..8 * groups].iter().enumerate() {
            let d = pos[i as usize] - pos[j as usize];
            sep[0][k] = d.x;
            sep[1][k] = d.y;
            sep[2][k] = d.z;
        }
        for g in 0..groups {
            let k = 8 * g;
            // [i0 j0 i1 j1 …]: the low and high halves of eight 64-bit lanes.
            let ij = _mm512_loadu_si512(block.as_ptr().add(k).cast());
            let i = _mm512_cvtepi64_epi32(ij);
            let j = _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(ij));
            let ok = _mm256_cmplt_epu32_mask(i, j) & _mm256_cmplt_epu32_mask(j, n);
            assert!(ok == 0xff, "pair list out of date");
            let mut dx = _mm512_loadu_pd(sep[0].as_ptr().add(k));
            let dy = _mm512_loadu_pd(sep[1].as_ptr().add(k));
            let dz = _mm512_loadu_pd(sep[2].as_ptr().add(k));
            if PERIODIC {
                let up = _mm512_mask_blend_pd(
                    _mm512_cmp_pd_mask::<_CMP_LT_OQ>(dx, neg_half),
                    dx,
                    _mm512_add_pd(dx, w),
                );
                dx = _mm512_mask_blend_pd(
                    _mm512_cmp_pd_mask::<_CMP_GT_OQ>(dx, half),
                    up,
                    _mm512_sub_pd(dx, w),
                );
            }
            let r2 = _mm512_add_pd(
                _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                _mm512_mul_pd(dz, dz),
            );
            let m = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r2, reach2);
            // The springs, kept where touching, zero elsewhere; x y z x y z ….
            let sp: *const f64 = old.as_ptr().add(k).cast();
            let to: *mut f64 = new.as_mut_ptr().add(k).cast();
            let s = [
                _mm512_loadu_pd(sp),
                _mm512_loadu_pd(sp.add(8)),
                _mm512_loadu_pd(sp.add(16)),
            ];
            // Bit t of m to bits 3t, 3t + 1 and 3t + 2.
            let once = _pdep_u32(m as u32, 0x0024_9249);
            let spread = once | once << 1 | once << 2;
            for (q, s) in s.iter().enumerate() {
                let keep = (spread >> (8 * q)) as u8;
                _mm512_storeu_pd(to.add(8 * q), _mm512_maskz_mov_pd(keep, *s));
            }
            let e = len;
            let mut put = [dx, dy, dz, r2, dx, dx, dx];
            for (c, (a, z)) in idx.iter().enumerate() {
                put[4 + c] =
                    _mm512_permutex2var_pd(_mm512_permutex2var_pd(s[0], *a, s[1]), *z, s[2]);
            }
            let to = [
                b.d[0].as_mut_ptr(),
                b.d[1].as_mut_ptr(),
                b.d[2].as_mut_ptr(),
                b.dist.as_mut_ptr(),
                b.spring[0].as_mut_ptr(),
                b.spring[1].as_mut_ptr(),
                b.spring[2].as_mut_ptr(),
            ];
            for (to, v) in to.into_iter().zip(put) {
                _mm512_storeu_pd(to.add(e), _mm512_maskz_compress_pd(m, v));
            }
            let key = _mm256_add_epi32(_mm256_set1_epi32((base + k) as i32), lanes);
            let to = [
                b.key.as_mut_ptr(),
                b.slot.as_mut_ptr(),
                b.other.as_mut_ptr(),
            ];
            for (to, v) in to.into_iter().zip([key, i, j]) {
                _mm256_storeu_si256(to.add(e).cast(), _mm256_maskz_compress_epi32(m, v));
            }
            len += m.count_ones() as usize;
        }
        b.len = len;
        8 * groups
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;

    /// The wall stage in AVX-512 registers stages the same entries, the same bits, in
    /// the same order, and sees the same worst overlap as the one-at-a-time loop, on
    /// grains touching the plates or not, and near the floor (where it hands over).
    #[test]
    #[cfg_attr(
        no_avx512_host,
        ignore = "skipped: this processor lacks a feature of kernel::AVX512_FEATURES"
    )]
    fn wall_stage_is_the_same_in_vector_registers() {
        assert!(
            simd_stage(),
            "run on a processor without every AVX-512 feature: nothing to compare"
        );
        use crate::geometry::{Cell, Container};
        let (d, r) = (1e-3, 0.5e-3);
        let cell = Cell::paper(Container::Silo, 5.5, 0.0).unwrap();
        let walls = cell.walls(false);
        assert!(TwoPlanes::of(&walls).is_some());
        let mut rng = crate::rng::Stream::new(9);
        let n = 3000;
        // Half of the centres within 0.05 d of the mid-plane (touching a plate when
        // beyond it), a few just outside; heights from below the floor to 40 d.
        let pos: Vec<Vec3> = (0..n)
            .map(|k| {
                let y = rng.range(-0.07 * d..0.07 * d);
                let z = if k % 5 == 0 {
                    rng.range(-0.6 * d..1.2 * d)
                } else {
                    rng.range(0.0..40.0 * d)
                };
                Vec3::new(rng.range(-30.0 * d..30.0 * d), y, z)
            })
            .collect();
        let c = ContactParams::new(&Material::PAPER);
        let shape = Shape {
            r_eff: r,
            m_eff: 1.0,
            w_scale: r,
            r_torque: r,
            reach: None,
        };
        let ctx = |avx512| Ctx {
            c,
            dt: 1e-6,
            periodic: None,
            r,
            weight: Vec3::ZERO,
            pair_shape: shape,
            wall_shape: shape,
            pos: &pos,
            vel: &pos,
            omega: &pos,
            pairs: &[],
            springs: &[],
            span: 0,
            avx512,
            two_planes: TwoPlanes::of(&walls),
            walls: &walls,
            wall_springs: &[],
            wall_prev: None,
        };
        let nw = walls.len();
        let (mut kept, mut handed) = (0, 0);
        let mut at = 0;
        let mut round = 0;
        while at < n {
            // Blocks of every length up to the batch's room, from varied fills.
            let fill = round % 13;
            let take = (round % 37 + 1).min((CHUNK - fill) / nw).min(n - at);
            let mut out = vec![];
            for avx512 in [false, true] {
                let mut part = Part::new(0);
                part.batch.len = fill;
                // A worst to beat, sometimes.
                part.worst_walls
                    .see(if round % 3 == 0 { 0.02 * d } else { 0.0 }, 0, true, 0);
                stage_walls(&mut part, &ctx(avx512), at..at + take);
                let b = &part.batch;
                let e = b.len;
                let bits = |a: &[Real]| a[fill..e].iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                out.push((
                    e,
                    [&b.d[0][..], &b.d[1], &b.d[2], &b.overlap].map(bits),
                    (b.key[fill..e].to_vec(), b.slot[fill..e].to_vec()),
                    part.worst_walls,
                ));
            }
            assert_eq!(out[0], out[1], "grains {at}..{}", at + take);
            kept += out[0].0 - fill;
            handed += pos[at..at + take].iter().filter(|p| p.z - r <= 0.0).count();
            at += take;
            round += 1;
        }
        assert!(
            kept > 500 && handed > 100,
            "{kept} contacts, {handed} near the floor"
        );
    }

    /// The pair stage in AVX-512 registers stages the same entries, the same bits, and
    /// leaves the same springs as the one-pair-at-a-time loop, periodic or not.
    #[test]
    #[cfg_attr(
        no_avx512_host,
        ignore = "skipped: this processor lacks a feature of kernel::AVX512_FEATURES"
    )]
    fn pair_stage_is_the_same_in_vector_registers() {
        assert!(
            simd_stage(),
            "run on a processor without every AVX-512 feature: nothing to compare"
        );
        let mut rng = crate::rng::Stream::new(5);
        let (n, r, width) = (400, 0.5e-3, 12e-3);
        let pos: Vec<Vec3> = (0..n)
            .map(|_| {
                let mut v = || rng.range(-0.5 * width..0.5 * width);
                Vec3::new(v(), 0.2 * v(), 0.2 * v())
            })
            .collect();
        // Some pairs touch, some do not, some across the periodic edge.
        let mut pairs = vec![];
        for i in 0..n as u32 {
            for j in i + 1..n as u32 {
                let mut d = pos[i as usize] - pos[j as usize];
                d.x = crate::grid::wrap_dx(d.x, Some(width));
                if d.length() < 2.6 * r {
                    pairs.push([i, j]);
                }
            }
        }
        assert!(pairs.len() > 300, "{} pairs", pairs.len());
        let springs: Vec<Vec3> = (0..pairs.len())
            .map(|_| {
                Vec3::new(
                    rng.uniform(0.0, 1.0),
                    rng.uniform(0.0, 1.0),
                    rng.uniform(0.0, 1.0),
                ) * 1e-6
            })
            .collect();
        let c = ContactParams::new(&Material::PAPER);
        let shape = Shape {
            r_eff: 0.5 * r,
            m_eff: 1.0,
            w_scale: 1.0,
            r_torque: r,
            reach: Some(2.0 * r),
        };
        for periodic in [None, Some(width)] {
            let ctx = |avx512| Ctx {
                c,
                dt: 1e-6,
                periodic,
                r,
                weight: Vec3::ZERO,
                pair_shape: shape,
                wall_shape: shape,
                pos: &pos,
                vel: &pos,
                omega: &pos,
                pairs: &pairs,
                springs: &springs,
                span: n,
                avx512,
                two_planes: None,
                walls: &[],
                wall_springs: &[],
                wall_prev: None,
            };
            let reach2 = (2.0 * r) * (2.0 * r);
            let mut touched = 0;
            // Blocks of every length up to the batch, from every kind of start.
            let mut at = 0;
            let mut len = 0;
            while at < pairs.len() {
                let take = (len % 37 + 1).min(pairs.len() - at);
                let block = &pairs[at..at + take];
                let mut out = vec![];
                for avx512 in [false, true] {
                    let mut b = Batch::new();
                    b.len = len % 11;
                    let old = &springs[at..at + take];
                    let mut sp = vec![Vec3::splat(7.0); take];
                    let (w, p) = match periodic {
                        Some(w) => (w, true),
                        None => (0.0, false),
                    };
                    if p {
                        stage_pairs::<true>(
                            &mut b,
                            &ctx(avx512),
                            block,
                            old,
                            &mut sp,
                            at,
                            w,
                            reach2,
                        );
                    } else {
                        stage_pairs::<false>(
                            &mut b,
                            &ctx(avx512),
                            block,
                            old,
                            &mut sp,
                            at,
                            w,
                            reach2,
                        );
                    }
                    let e = b.len;
                    let bits = |a: &[Real]| a[..e].iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    let sp: Vec<_> = sp.iter().map(|v| v.to_array().map(Real::to_bits)).collect();
                    out.push((
                        e,
                        [
                            &b.d[0][..],
                            &b.d[1],
                            &b.d[2],
                            &b.dist,
                            &b.spring[0],
                            &b.spring[1],
                            &b.spring[2],
                        ]
                        .map(bits),
                        (
                            b.key[..e].to_vec(),
                            b.slot[..e].to_vec(),
                            b.other[..e].to_vec(),
                        ),
                        sp,
                    ));
                }
                assert_eq!(
                    out[0],
                    out[1],
                    "block {at}..{}, periodic {periodic:?}",
                    at + take
                );
                touched += out[0].0 - len % 11;
                at += take;
                len += 1;
            }
            assert!(touched > 100 && touched < pairs.len(), "{touched} touching");
        }
    }
}
