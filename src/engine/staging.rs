//! Batching contacts into the kernel and adding its results to the grains, for one
//! part of the step ([`crate::engine::parts`]): the contact stage of a part.
//!
//! Touching pairs and wall contacts are staged into the part's [`Batch`] without
//! branches (where the processor has AVX-512, eight at a time in
//! [`crate::engine::simd`], where it has AVX2, four at a time, with the same
//! operations, so the same bits: the tests below compare them), the batch goes through
//! the law ([`crate::engine::kernel::law`]) and its forces, torques and springs are
//! added to the part's grains in the order of the one-contact loop.

use crate::engine::contact::{WallSpring, Worst};
use crate::engine::geometry::periodic::image_dx;
use crate::engine::geometry::{TwoPlanes, Wall};
use crate::engine::isa::{multiversion, Isa};
use crate::engine::kernel::{law, law_per_lane, Batch, Shape, CHUNK};
use crate::engine::material::{ContactParams, WallConstants};
#[cfg(target_arch = "x86_64")]
use crate::engine::simd::x86;
use crate::math::{Real, Vec3};
use glam::BVec3;

/// What one part owns: its ranges, its batch and its results.
#[derive(Clone, Debug)]
pub(crate) struct Part {
    /// Its place among the parts.
    pub(crate) index: usize,
    /// Its grains, slots `grains.0..grains.1`.
    pub(crate) grains: (usize, usize),
    /// Its pairs, `pairs.0..pairs.1` of the pair list: those whose grain i is its.
    pub(crate) pairs: (usize, usize),
    pub(crate) batch: Box<Batch>,
    /// The incoming pairs (grain i an earlier part's, grain j its own), in pair-list
    /// order, with copies of their springs (which the law advances there, unused: the
    /// owner of grain i keeps them).
    pub(crate) incoming: Vec<[u32; 2]>,
    pub(crate) incoming_springs: Vec<Vec3>,
    pub(crate) wall_next: Vec<WallSpring>,
    /// Where its walk through the last step's wall springs is.
    pub(crate) wall_at: usize,
    pub(crate) worst_pairs: Worst,
    pub(crate) worst_walls: Worst,
    /// Drift: whether a grain fell below the removal height; the first grain that is
    /// not finite.
    pub(crate) below: bool,
    pub(crate) bad: Option<usize>,
    /// Drift: the part's travel bound (see
    /// [`crate::engine::grid::Neighbours::travel`]), `None` where a grain moved
    /// farther than the pair list allows.
    pub(crate) travel: Option<Real>,
}

impl Part {
    /// Part number `index`, with nothing staged.
    pub(crate) fn new(index: usize) -> Part {
        Part {
            index,
            grains: (0, 0),
            pairs: (0, 0),
            batch: Batch::new(),
            incoming: vec![],
            incoming_springs: vec![],
            wall_next: vec![],
            wall_at: 0,
            worst_pairs: Worst::default(),
            worst_walls: Worst::default(),
            below: false,
            bad: None,
            travel: None,
        }
    }
}

/// Everything the contact stage reads and no part writes.
pub(crate) struct Ctx<'a> {
    /// The grain–grain contact constants.
    pub(crate) c: ContactParams,
    /// The grain–wall contact constants: one set, or each wall's.
    pub(crate) wall_c: WallConstants<'a>,
    pub(crate) dt: Real,
    pub(crate) periodic: Option<Real>,
    pub(crate) r: Real,
    /// m·g, each grain's gravity.
    pub(crate) weight: Vec3,
    /// What the grains' forces and torques hold when the stage starts.
    pub(crate) start: ForcesStart,
    pub(crate) pair_shape: Shape,
    pub(crate) wall_shape: Shape,
    pub(crate) pos: &'a [Vec3],
    pub(crate) vel: &'a [Vec3],
    pub(crate) omega: &'a [Vec3],
    pub(crate) pairs: &'a [[u32; 2]],
    /// The widest staging path the processor has (see [`crate::engine::simd`]):
    /// [`Isa::detect`], or, in the tests, a narrower one.
    pub(crate) isa: Isa,
    /// Whether the walls are two planes and profiles, and those planes.
    pub(crate) two_planes: Option<TwoPlanes>,
    pub(crate) walls: &'a [Wall],
    /// The wall springs of the last step, sorted by (slot, wall), or, if the parts
    /// kept theirs, each part's (`wall_prev`, made for the same cuts).
    pub(crate) wall_springs: &'a [WallSpring],
    pub(crate) wall_prev: Option<&'a [Vec<WallSpring>]>,
}

/// What the force and torque arrays hold when the contact stage starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ForcesStart {
    /// Each grain's weight and zero: the batched drift left them so
    /// ([`crate::engine::integrate::Moves::weight`]); nothing has run since but a
    /// removal or a renumbering, which move each grain's force with it.
    Weighed,
    /// Anything (the last evaluation's): the stage writes the weights first.
    Unset,
}

/// Each grain's force its weight, its torque zero: the start of its contact sums.
#[inline(always)]
pub(crate) fn weigh(force: &mut [Vec3], torque: &mut [Vec3], weight: Vec3) {
    for (f, t) in force.iter_mut().zip(torque.iter_mut()) {
        *f = weight;
        *t = Vec3::ZERO;
    }
}

/// Copies into `part` its incoming pairs (grain i an earlier part's, so i ≥ g0 −
/// span, and grain j its own) and their springs, from the list `pairs` and its springs
/// `springs` (this step's). Made before any part's contact stage starts, since each part
/// advances its own pairs' springs in place.
pub(crate) fn gather_incoming(part: &mut Part, pairs: &[[u32; 2]], springs: &[Vec3], span: usize) {
    let (g0, g1) = part.grains;
    part.incoming.clear();
    part.incoming_springs.clear();
    if g0 == 0 {
        return;
    }
    let from = pairs.partition_point(|p| (p[0] as usize) < g0.saturating_sub(span));
    for k in from..part.pairs.0 {
        let [i, j] = pairs[k];
        if (g0..g1).contains(&(j as usize)) {
            debug_assert!((i as usize) < g0);
            part.incoming.push([i, j]);
            part.incoming_springs.push(springs[k]);
        }
    }
}

multiversion! {
    /// The contact stage of one part: gravity into its grains (unless the drift put
    /// it there), then its incoming pairs ([`gather_incoming`]), its own pairs and its
    /// grains' wall contacts through the batched law, each batch's results added to
    /// its grains at once. `force`, `torque` are its grains' (from slot
    /// `part.grains.0`), `springs` its pairs' springs, this step's, advanced in place.
    pub(crate) fn contacts(
        part: &mut Part,
        ctx: &Ctx<'_>,
        force: &mut [Vec3],
        torque: &mut [Vec3],
        springs: &mut [Vec3],
    ) {
        if ctx.start == ForcesStart::Unset {
            weigh(force, torque, ctx.weight);
        }
        let reach2 = {
            let sum = ctx.r + ctx.r;
            sum * sum
        };
        part.worst_pairs = Worst::default();
        part.batch.len = 0;
        let (g0, g1) = part.grains;

        let incoming = std::mem::take(&mut part.incoming);
        let mut incoming_springs = std::mem::take(&mut part.incoming_springs);
        pair_blocks::<true>(part, ctx, &incoming, &mut incoming_springs, 0, reach2, force, torque);
        part.incoming = incoming;
        part.incoming_springs = incoming_springs;

        // Its own pairs.
        let (p0, p1) = part.pairs;
        pair_blocks::<false>(part, ctx, &ctx.pairs[p0..p1], springs, p0, reach2, force, torque);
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
/// pairs, `base` 0) through the law in batches, their springs `springs` advanced in
/// place; their forces added to the part's grains (`force`, `torque`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_blocks<const INCOMING: bool>(
    part: &mut Part,
    ctx: &Ctx<'_>,
    pairs: &[[u32; 2]],
    springs: &mut [Vec3],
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
        let sp = &mut springs[k0..k1];
        match ctx.periodic {
            Some(w) => stage_pairs::<true>(&mut part.batch, ctx, block, sp, base + k0, w, reach2),
            None => stage_pairs::<false>(&mut part.batch, ctx, block, sp, base + k0, 0.0, reach2),
        }
        k0 = k1;
        if part.batch.room() < 16 {
            flush_pairs::<INCOMING>(part, ctx, springs, base, force, torque);
        }
    }
    // The incoming pairs' contacts are added before the part's own (list order).
    flush_pairs::<INCOMING>(part, ctx, springs, base, force, torque);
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
    // Eight grains at a time in AVX-512 registers, or four in AVX2 ones, where the
    // walls allow (two planes, the rest profiles that these grains are all above) and
    // the processor has them; the others one at a time: the same operations, the same
    // entries in the same order, the same worst. (Each grain has at least two
    // candidates and the block's fit in the batch, so 2 × 8 entries from its end do
    // while eight grains remain, 2 × 4 while four do.)
    let mut i = grains.start;
    #[cfg(target_arch = "x86_64")]
    match (ctx.isa.supported(), ctx.two_planes.as_ref()) {
        (Isa::Avx512, Some(two)) => {
            while i + 8 <= grains.end {
                // SAFETY: the processor has AVX-512 (`supported` is at most what
                // `Isa::detect` found); sixteen entries fit, as above.
                if !unsafe { x86::stage_walls(b, ctx.pos, i, ctx.r, nw, two, worst) } {
                    stage_walls_one_by_one(b, worst, ctx, i..i + 8);
                }
                i += 8;
            }
        }
        (Isa::Avx2, Some(two)) => {
            while i + 4 <= grains.end {
                // SAFETY: the processor has AVX2, as above; eight entries fit.
                if !unsafe { x86::stage_walls_avx2(b, ctx.pos, i, ctx.r, nw, two, worst) } {
                    stage_walls_one_by_one(b, worst, ctx, i..i + 4);
                }
                i += 4;
            }
        }
        _ => {}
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
/// the batch with their springs `springs`, which it leaves where a pair touches (the law
/// overwrites it) and zeroes where not. About half the
/// listed pairs touch, in no pattern: every pair is written after the batch's last
/// entry and kept only if it touches, without a branch to mispredict; the square root
/// and the overlap are the batch's (the worst overlap is seen there).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn stage_pairs<const PERIODIC: bool>(
    b: &mut Batch,
    ctx: &Ctx<'_>,
    block: &[[u32; 2]],
    springs: &mut [Vec3],
    base: usize,
    width: Real,
    reach2: Real,
) {
    debug_assert!(block.len() <= CHUNK - b.len);
    assert!(springs.len() == block.len());
    // Eight pairs at a time in AVX-512 registers, or four in AVX2 ones, where the
    // processor has them, the rest (or all) one at a time: the same operations, so
    // the same bits.
    #[cfg(target_arch = "x86_64")]
    let done = match ctx.isa.supported() {
        // SAFETY: the processor has AVX-512 (`supported` is at most what `Isa::detect`
        // found).
        Isa::Avx512 => unsafe {
            x86::stage_pairs::<PERIODIC>(b, ctx.pos, block, springs, base, width, reach2)
        },
        // SAFETY: likewise, AVX2.
        Isa::Avx2 => unsafe {
            x86::stage_pairs_avx2::<PERIODIC>(b, ctx.pos, block, springs, base, width, reach2)
        },
        Isa::Baseline => 0,
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = 0;
    let (block, base) = (&block[done..], base + done);
    let springs = &mut springs[done..];
    let n = ctx.pos.len();
    let mut len = b.len;
    for (k, (&[i, j], spring)) in block.iter().zip(springs.iter_mut()).enumerate() {
        let s = *spring;
        let (i, j) = (i as usize, j as usize);
        assert!(i < j && j < n, "pair list out of date");
        let mut d = ctx.pos[i] - ctx.pos[j];
        if PERIODIC {
            // The one form of the wrap, without branches.
            d.x = image_dx(d.x, width);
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
/// to `springs[key − base]` and sees its overlap, its own pairs only.
#[inline(always)]
fn flush_pairs<const INCOMING: bool>(
    part: &mut Part,
    ctx: &Ctx<'_>,
    springs: &mut [Vec3],
    base: usize,
    force: &mut [Vec3],
    torq: &mut [Vec3],
) {
    let b = &mut part.batch;
    let (g0, g1) = part.grains;
    // The one-contact loop's dv = vᵢ − vⱼ and w = Rᵢωᵢ + Rⱼωⱼ (Rᵢ = Rⱼ = R); the
    // springs are staged.
    let r = ctx.r;
    // `len` ≤ CHUNK always; saying so spares the batch's arrays their bounds checks.
    let len = b.len.min(CHUNK);
    for e in 0..len {
        let (i, j) = (b.slot[e] as usize, b.other[e] as usize);
        let w = r * ctx.omega[i] + r * ctx.omega[j];
        b.dv_w(e, ctx.vel[i] - ctx.vel[j], w);
    }
    law(&ctx.c, &ctx.pair_shape, ctx.dt, b);
    for e in 0..len {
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
            springs[b.key[e] as usize - base] = spring;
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

/// Evaluates a batch of wall contacts (key: slot × walls + wall), with one set of
/// constants or each entry its wall's (copied in by wall index), adds them to the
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
    // As for pairs: `len` ≤ CHUNK, said so to spare the bounds checks.
    let len = b.len.min(CHUNK);
    for e in 0..len {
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
    match ctx.wall_c {
        WallConstants::One(c) => law(&c, &ctx.wall_shape, ctx.dt, b),
        WallConstants::PerWall(per_wall) => {
            for e in 0..len {
                b.constants(e, &per_wall[(b.key[e] % nw as u32) as usize]);
            }
            // No wall, no entry: nothing to evaluate.
            if let Some(c) = per_wall.first() {
                law_per_lane(c, &ctx.wall_shape, ctx.dt, b);
            }
        }
    }
    for e in 0..len {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::material::Material;

    /// The vector paths this processor has, with at least one (else the test fails:
    /// it is ignored where build.rs found no AVX2).
    fn vector_paths() -> Vec<Isa> {
        let v: Vec<Isa> = Isa::available()
            .into_iter()
            .filter(|&i| i != Isa::Baseline)
            .collect();
        assert!(
            !v.is_empty(),
            "run on a processor without AVX2: nothing to compare"
        );
        v
    }

    /// A context for the staging tests: the paper's material, the grains' radius the
    /// shape's torque arm, the positions also as velocities and spins, one shape for
    /// pairs and walls, no gravity, no wall springs.
    fn test_ctx<'a>(
        isa: Isa,
        shape: Shape,
        pos: &'a [Vec3],
        pairs: &'a [[u32; 2]],
        periodic: Option<Real>,
        walls: &'a [Wall],
    ) -> Ctx<'a> {
        Ctx {
            c: ContactParams::new(&Material::PAPER),
            wall_c: WallConstants::One(ContactParams::new(&Material::PAPER)),
            dt: 1e-6,
            periodic,
            r: shape.r_torque,
            weight: Vec3::ZERO,
            start: ForcesStart::Unset,
            pair_shape: shape,
            wall_shape: shape,
            pos,
            vel: pos,
            omega: pos,
            pairs,
            isa,
            two_planes: TwoPlanes::of(walls),
            walls,
            wall_springs: &[],
            wall_prev: None,
        }
    }

    /// The wall stage in AVX-512 and in AVX2 registers stages the same entries, the
    /// same bits, in the same order, and sees the same worst overlap as the
    /// one-at-a-time loop, on grains touching the plates or not, and near the floor
    /// (where it hands over).
    #[test]
    #[cfg_attr(
        no_avx2_host,
        ignore = "skipped: this processor lacks a feature of isa::AVX2_FEATURES"
    )]
    fn wall_stage_is_the_same_in_vector_registers() {
        let paths = [vec![Isa::Baseline], vector_paths()].concat();
        use crate::engine::geometry::{Cell, Container};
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
        let shape = Shape {
            r_eff: r,
            m_eff: 1.0,
            w_scale: r,
            r_torque: r,
            reach: None,
        };
        let ctx = |isa| test_ctx(isa, shape, &pos, &[], None, &walls);
        let nw = walls.len();
        let (mut kept, mut handed) = (0, 0);
        let mut at = 0;
        let mut round = 0;
        while at < n {
            // Blocks of every length up to the batch's room, from varied fills.
            let fill = round % 13;
            let take = (round % 37 + 1).min((CHUNK - fill) / nw).min(n - at);
            let mut out = vec![];
            for &isa in &paths {
                let mut part = Part::new(0);
                part.batch.len = fill;
                // A worst to beat, sometimes.
                part.worst_walls
                    .see(if round % 3 == 0 { 0.02 * d } else { 0.0 }, 0, true, 0);
                stage_walls(&mut part, &ctx(isa), at..at + take);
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
            for (o, isa) in out.iter().zip(&paths).skip(1) {
                assert_eq!(out[0], *o, "{isa:?}, grains {at}..{}", at + take);
            }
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

    /// A pair list whose pair has i > j (out of date after a renumbering) stops the
    /// pair stage with that message on every path, wherever the pair sits in a block.
    #[test]
    fn an_out_of_date_pair_stops_every_path() {
        let pos: Vec<Vec3> = (0..40)
            .map(|k| Vec3::new(k as Real * 1e-3, 0.0, 0.0))
            .collect();
        let shape = Shape {
            r_eff: 0.25e-3,
            m_eff: 1.0,
            w_scale: 1.0,
            r_torque: 0.5e-3,
            reach: Some(1e-3),
        };
        let ok: Vec<[u32; 2]> = (0..16).map(|k| [k, k + 1]).collect();
        for isa in Isa::available() {
            for bad in [0, 3, 7, 12, 15] {
                let mut pairs = ok.clone();
                pairs[bad] = [pairs[bad][1], pairs[bad][0]];
                let ctx = test_ctx(isa, shape, &pos, &pairs, None, &[]);
                let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    let mut b = Batch::new();
                    let mut springs = vec![Vec3::ZERO; pairs.len()];
                    stage_pairs::<false>(&mut b, &ctx, &pairs, &mut springs, 0, 0.0, 1e-6);
                }));
                let message = caught
                    .expect_err("an out-of-date pair was staged")
                    .downcast::<&str>()
                    .map(|m| m.to_string())
                    .unwrap_or_default();
                assert!(
                    message.contains("pair list out of date"),
                    "{isa:?}, pair {bad}: {message:?}"
                );
            }
        }
    }

    /// The pair stage in AVX-512 and in AVX2 registers stages the same entries, the
    /// same bits, and leaves the same springs as the one-pair-at-a-time loop, periodic
    /// or not.
    #[test]
    #[cfg_attr(
        no_avx2_host,
        ignore = "skipped: this processor lacks a feature of isa::AVX2_FEATURES"
    )]
    fn pair_stage_is_the_same_in_vector_registers() {
        let paths = [vec![Isa::Baseline], vector_paths()].concat();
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
                d.x = crate::engine::geometry::periodic::wrap_dx(d.x, Some(width));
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
        let shape = Shape {
            r_eff: 0.5 * r,
            m_eff: 1.0,
            w_scale: 1.0,
            r_torque: r,
            reach: Some(2.0 * r),
        };
        for periodic in [None, Some(width)] {
            let ctx = |isa| test_ctx(isa, shape, &pos, &pairs, periodic, &[]);
            let reach2 = (2.0 * r) * (2.0 * r);
            let mut touched = 0;
            // Blocks of every length up to the batch, from every kind of start.
            let mut at = 0;
            let mut len = 0;
            while at < pairs.len() {
                let take = (len % 37 + 1).min(pairs.len() - at);
                let block = &pairs[at..at + take];
                let mut out = vec![];
                for &isa in &paths {
                    let mut b = Batch::new();
                    b.len = len % 11;
                    let mut sp = springs[at..at + take].to_vec();
                    let (w, p) = match periodic {
                        Some(w) => (w, true),
                        None => (0.0, false),
                    };
                    if p {
                        stage_pairs::<true>(&mut b, &ctx(isa), block, &mut sp, at, w, reach2);
                    } else {
                        stage_pairs::<false>(&mut b, &ctx(isa), block, &mut sp, at, w, reach2);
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
                for (o, isa) in out.iter().zip(&paths).skip(1) {
                    assert_eq!(
                        out[0],
                        *o,
                        "{isa:?}, block {at}..{}, periodic {periodic:?}",
                        at + take
                    );
                }
                touched += out[0].0 - len % 11;
                at += take;
                len += 1;
            }
            assert!(touched > 100 && touched < pairs.len(), "{touched} touching");
        }
    }
}
