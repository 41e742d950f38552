//! The contact law over a batch of contacts, in a loop the compiler vectorises.
//!
//! [`crate::engine::contact::hertz_mindlin`] is the law, written once, branch-free. For grains
//! of one size (the study's), the step gathers the touching contacts into a [`Batch`]
//! of up to [`CHUNK`] contacts, struct-of-arrays, evaluates the law for all of them at
//! once with [`law`], and only then adds the forces to the grains, in the same order as
//! the one-contact loop would. [`law`] runs each of the one-contact law's steps for
//! every lane in turn; since the steps have no branches (each `if` is a select between
//! two values that are both computed), its loops run in vector registers, 2, 4 or 8
//! contacts per instruction.
//!
//! # Same bits
//! Each lane performs exactly the IEEE 754 operations of the one-contact call:
//! additions, multiplications, divisions and square roots are correctly rounded in
//! vector registers as in scalar ones, a select returns one of its inputs untouched,
//! and Rust never fuses a multiply and an add on its own. So the forces, torques and
//! springs are the same bits as the one-contact law's, for every instruction set [`law`]
//! picks at run time (the tests compare them all: they guard the vectorisation).
//!
//! A contact enters the batch as the pieces the law is built from:
//! - the normal as `d / dist` (a pair: the centre separation and its length; a wall:
//!   the unit normal itself, which is the one-contact wall's n/1, since x/1 = x
//!   exactly);
//! - the relative surface velocity as `dv − s (w × n)` (a pair: dv = vᵢ − vⱼ,
//!   w = Rᵢωᵢ + Rⱼωⱼ, s = 1, and 1·x = x exactly; a wall: dv = vᵢ, w = ωᵢ, s = Rᵢ,
//!   which is `vᵢ − Rᵢ (ωᵢ × n)` as in the one-contact code).
//!
//! The law's constants are the same for every contact of a batch ([`law`]: pairs, and
//! walls of one material), or each entry's own ([`law_per_lane`]: walls whose kinds
//! have different materials), copied into [`Batch::lane`] from its wall's, with the
//! same operations.

use crate::engine::contact::{
    carried_spring, normal_part, tangential_part, torque, Kinematics, NormalPart,
};
use crate::engine::isa::Isa;
use crate::engine::material::ContactParams;
use crate::math::{rsqrt, Real, Vec3};

/// Contacts per batch: 20 arrays of 128 values, 20 KiB, stay in the L1 cache (25 with
/// [`Batch::lane`], read only by [`law_per_lane`]).
pub const CHUNK: usize = 128;

/// Each entry's own constants of the law: those of [`ContactParams`] that differ
/// between materials (the clamp is every contact's alike).
#[derive(Clone, Debug)]
pub struct LaneConstants {
    /// (4/3) Y* ([`ContactParams::kn`]).
    pub kn: [Real; CHUNK],
    /// 8 G* ([`ContactParams::kt`]).
    pub kt: [Real; CHUNK],
    /// The normal damping's factor ([`ContactParams::gn`]).
    pub gn: [Real; CHUNK],
    /// The tangential damping's factor ([`ContactParams::gt`]).
    pub gt: [Real; CHUNK],
    /// Friction coefficient μ.
    pub mu: [Real; CHUNK],
}

/// The constants shared by every contact of a batch (grains of one size).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    /// Effective radius R* (m).
    pub r_eff: Real,
    /// Effective mass m* (kg).
    pub m_eff: Real,
    /// The factor s of `dv − s (w × n)`: 1 for pairs, the radius for walls.
    pub w_scale: Real,
    /// The radius of body i, for its torque (−R n) × F_t (m).
    pub r_torque: Real,
    /// Pairs: the contact distance Rᵢ + Rⱼ (m), and the batch holds |d|² in `dist`,
    /// its square root and the overlap Rᵢ + Rⱼ − |d| being computed here, out of the
    /// gathering loop. Walls: `None`, `d` is the unit normal, `dist` is not read and
    /// `overlap` is given.
    pub reach: Option<Real>,
}

/// Up to [`CHUNK`] contacts, struct-of-arrays: inputs, the springs (updated in place)
/// and outputs.
#[derive(Clone, Debug)]
pub struct Batch {
    /// Contacts filled so far.
    pub len: usize,
    /// Normal numerator d (m or 1); after the law, the unit normal.
    pub d: [[Real; CHUNK]; 3],
    /// Pairs: normal divisor, |d|² in, |d| out (m², m); walls: not read.
    pub dist: [Real; CHUNK],
    /// Overlap δ (m); for pairs, computed by [`law`].
    pub overlap: [Real; CHUNK],
    /// Velocity part dv (m/s); after the law, v_t.
    pub dv: [[Real; CHUNK]; 3],
    /// Spin part w (m/s or rad/s); after the law, s, q and F_n.
    pub w: [[Real; CHUNK]; 3],
    /// Tangential spring ξ: in, the stored one; out, the one after the step (m).
    pub spring: [[Real; CHUNK]; 3],
    /// Out: total force on body i (N).
    pub force: [[Real; CHUNK]; 3],
    /// Out: torque on body i (N·m).
    pub torque: [[Real; CHUNK]; 3],
    /// Which contact each entry is (a pair index or a wall-spring index), for the caller.
    pub key: [u32; CHUNK],
    /// A grain slot of each entry, for the caller (a pair: grain i).
    pub slot: [u32; CHUNK],
    /// A pair's other grain j, for the caller (walls: unused).
    pub other: [u32; CHUNK],
    /// Scratch for the caller's staging and for the law (kept here so that it is not
    /// zeroed per use).
    pub scratch: [[Real; CHUNK]; 3],
    /// Each entry's constants, for [`law_per_lane`] ([`Batch::constants`]); not read
    /// by [`law`].
    pub lane: LaneConstants,
}

impl Batch {
    /// An empty batch, on the heap (it is 21 KiB).
    pub fn new() -> Box<Batch> {
        Box::new(Batch {
            len: 0,
            d: [[0.0; CHUNK]; 3],
            dist: [1.0; CHUNK],
            overlap: [0.0; CHUNK],
            dv: [[0.0; CHUNK]; 3],
            w: [[0.0; CHUNK]; 3],
            spring: [[0.0; CHUNK]; 3],
            force: [[0.0; CHUNK]; 3],
            torque: [[0.0; CHUNK]; 3],
            scratch: [[0.0; CHUNK]; 3],
            key: [0; CHUNK],
            slot: [0; CHUNK],
            other: [0; CHUNK],
            lane: LaneConstants {
                kn: [0.0; CHUNK],
                kt: [0.0; CHUNK],
                gn: [0.0; CHUNK],
                gt: [0.0; CHUNK],
                mu: [0.0; CHUNK],
            },
        })
    }

    /// How many more contacts the batch can take.
    #[inline]
    pub fn room(&self) -> usize {
        CHUNK - self.len
    }

    /// Sets entry `k`'s velocity part, spin part and stored spring.
    #[inline]
    pub fn kinematics(&mut self, k: usize, dv: Vec3, w: Vec3, spring: Vec3) {
        put(&mut self.dv, k, dv);
        put(&mut self.w, k, w);
        put(&mut self.spring, k, spring);
    }

    /// Sets entry `k`'s velocity part and spin part (its spring staged already).
    #[inline]
    pub fn dv_w(&mut self, k: usize, dv: Vec3, w: Vec3) {
        put(&mut self.dv, k, dv);
        put(&mut self.w, k, w);
    }

    /// Sets entry `k`'s constants of the law, for [`law_per_lane`], to `c`'s.
    #[inline]
    pub fn constants(&mut self, k: usize, c: &ContactParams) {
        let l = &mut self.lane;
        (l.kn[k], l.kt[k], l.gn[k], l.gt[k], l.mu[k]) = (c.kn, c.kt, c.gn, c.gt, c.mu);
    }

    /// Entry `k`'s force, torque and new spring.
    #[inline]
    pub fn out(&self, k: usize) -> (Vec3, Vec3, Vec3) {
        (
            get(&self.force, k),
            get(&self.torque, k),
            get(&self.spring, k),
        )
    }
}

#[inline]
fn put(a: &mut [[Real; CHUNK]; 3], k: usize, v: Vec3) {
    a[0][k] = v.x;
    a[1][k] = v.y;
    a[2][k] = v.z;
}

#[inline]
fn get(a: &[[Real; CHUNK]; 3], k: usize) -> Vec3 {
    Vec3::new(a[0][k], a[1][k], a[2][k])
}

/// Evaluates the Hertz–Mindlin law for the first `b.len` contacts of `b` (up to 7
/// entries after them are computed too and ignored), writing `force`, `torque` and `spring`
/// (and, for pairs, `dist` and `overlap`; `d`, `dv`, `w` and `scratch` are left holding
/// the law's intermediate values), on the widest instruction set this processor has.
/// Same bits on every one.
#[inline]
pub fn law(c: &ContactParams, shape: &Shape, dt: Real, b: &mut Batch) {
    law_on(Isa::detect(), c, shape, dt, b)
}

/// [`law`] on a chosen instruction set; one this processor lacks falls back to a
/// narrower one.
pub fn law_on(isa: Isa, c: &ContactParams, shape: &Shape, dt: Real, b: &mut Batch) {
    dispatch::<false>(isa, c, shape, dt, b)
}

/// [`law`] with each entry's own k_n, k_t, γ_n and γ_t factors and μ, those of
/// [`Batch::lane`] ([`Batch::constants`]), in place of `c`'s, which gives the clamp
/// only: each entry the bits of the one-contact law with its own constants.
#[inline]
pub fn law_per_lane(c: &ContactParams, shape: &Shape, dt: Real, b: &mut Batch) {
    law_per_lane_on(Isa::detect(), c, shape, dt, b)
}

/// [`law_per_lane`] on a chosen instruction set, as [`law_on`].
pub fn law_per_lane_on(isa: Isa, c: &ContactParams, shape: &Shape, dt: Real, b: &mut Batch) {
    dispatch::<true>(isa, c, shape, dt, b)
}

/// [`law_on`] (`PER_LANE` false) or [`law_per_lane_on`].
#[inline(always)]
fn dispatch<const PER_LANE: bool>(
    isa: Isa,
    c: &ContactParams,
    shape: &Shape,
    dt: Real,
    b: &mut Batch,
) {
    #[cfg(target_arch = "x86_64")]
    {
        match isa {
            // SAFETY: the processor has every feature of the path, checked at run time.
            Isa::Avx512 if Isa::detect() == Isa::Avx512 => unsafe {
                return law_avx512::<PER_LANE>(c, shape, dt, b);
            },
            // SAFETY: as above.
            Isa::Avx512 | Isa::Avx2 if Isa::detect() != Isa::Baseline => unsafe {
                return law_avx2::<PER_LANE>(c, shape, dt, b);
            },
            _ => {}
        }
    }
    let _ = isa;
    law_body::<PER_LANE>(c, shape, dt, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn law_avx512<const PER_LANE: bool>(
    c: &ContactParams,
    shape: &Shape,
    dt: Real,
    b: &mut Batch,
) {
    law_body::<PER_LANE>(c, shape, dt, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn law_avx2<const PER_LANE: bool>(
    c: &ContactParams,
    shape: &Shape,
    dt: Real,
    b: &mut Batch,
) {
    law_body::<PER_LANE>(c, shape, dt, b)
}

#[inline(always)]
fn law_body<const PER_LANE: bool>(c: &ContactParams, shape: &Shape, dt: Real, b: &mut Batch) {
    match shape.reach {
        Some(reach) => lanes::<true, PER_LANE>(c, shape, reach, dt, b),
        None => lanes::<false, PER_LANE>(c, shape, 0.0, dt, b),
    }
}

/// `c` with entry `k`'s own constants ([`Batch::lane`]) in place of its per-material
/// ones.
#[inline(always)]
fn lane_constants(c: &ContactParams, l: &LaneConstants, k: usize) -> ContactParams {
    ContactParams {
        kn: l.kn[k],
        kt: l.kt[k],
        gn: l.gn[k],
        gt: l.gt[k],
        mu: l.mu[k],
        ..*c
    }
}

/// [`crate::engine::contact::hertz_mindlin`] (the law, written once and branch-free) for every
/// lane: the batch's arrays are loaded into the law's vectors and stored back.
///
/// The normal, then each of the law's three steps, runs over the whole batch before the
/// next, its results kept in the arrays the batch no longer needs (`d` takes the
/// normal, `dv` v_t, `w` s, q and F_n, `scratch` the carried spring). One lane of the
/// whole law is a chain of a few hundred dependent operations, too long for the
/// processor's out-of-order window to overlap two vectors of it; each step's loop is
/// short enough for several to overlap (`law/pairs` in `make bench`; BENCHMARKS.md has
/// the figures). The operations, and so the bits, are the same. The carried spring goes to `scratch`, not back to `spring`: storing into
/// `spring` either it or the rescaled one made a masked store, slow on AMD.
/// `PER_LANE`: each lane's constants are its own ([`lane_constants`]), else `c`.
#[inline(always)]
fn lanes<const PAIRS: bool, const PER_LANE: bool>(
    c: &ContactParams,
    shape: &Shape,
    reach: Real,
    dt: Real,
    b: &mut Batch,
) {
    let Shape {
        r_eff,
        m_eff,
        w_scale,
        r_torque,
        ..
    } = *shape;
    // The filled entries, and up to 7 more so that whole vectors run (lanes are
    // independent: what the extra ones hold is computed and ignored).
    let end = b.len.next_multiple_of(8).min(CHUNK);
    if PAIRS {
        // n = d · (1/|d|), |d| = |d|² · (1/|d|), δ = Rᵢ + Rⱼ − |d|. Walls: the unit
        // normal and the overlap as given.
        for k in 0..end {
            let d2 = b.dist[k];
            let inv = rsqrt(d2);
            let dist = d2 * inv;
            b.dist[k] = dist;
            b.overlap[k] = reach - dist;
            let normal = get(&b.d, k) * inv;
            put(&mut b.d, k, normal);
        }
    }
    for k in 0..end {
        let normal = get(&b.d, k);
        let kin = Kinematics {
            normal,
            overlap: b.overlap[k],
            // v_rel = dv − s (w × n)
            v_rel: get(&b.dv, k) - w_scale * get(&b.w, k).cross(normal),
            r_eff,
            m_eff,
        };
        // Not PER_LANE, `own` is unused and compiled away.
        let own = lane_constants(c, &b.lane, k);
        let c = if PER_LANE { &own } else { c };
        let p = normal_part(c, &kin);
        put(&mut b.dv, k, p.vt);
        put(&mut b.w, k, Vec3::new(p.s, p.q, p.normal_force));
    }
    for k in 0..end {
        let xi = carried_spring(get(&b.spring, k), get(&b.d, k), get(&b.dv, k), dt);
        put(&mut b.scratch, k, xi);
    }
    for k in 0..end {
        let normal = get(&b.d, k);
        let [s, q, normal_force] = get(&b.w, k).to_array();
        let p = NormalPart {
            vt: get(&b.dv, k),
            s,
            q,
            normal_force,
        };
        // Not PER_LANE, `own` is unused and compiled away.
        let own = lane_constants(c, &b.lane, k);
        let c = if PER_LANE { &own } else { c };
        let f = tangential_part(c, normal, &p, get(&b.scratch, k));
        put(&mut b.spring, k, f.spring);
        put(&mut b.force, k, f.force);
        put(&mut b.torque, k, torque(r_torque, normal, f.tangential));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::contact::hertz_mindlin;
    use crate::engine::material::Material;

    /// Random contacts, half of them with a zero spring, some sliding, some stuck,
    /// some with a spring along the normal, some with a zero spin part.
    fn fill(rng: &mut crate::rng::Stream, b: &mut Batch, wall: bool) {
        let mut v3 = |s: Real| Vec3::new(rng.range(-s..s), rng.range(-s..s), rng.range(-s..s));
        b.len = 0;
        for k in 0..CHUNK {
            let d = if wall { v3(1.0).normalize() } else { v3(1e-3) };
            // Pairs: |d|² in, and the overlap follows from it.
            let dist = if wall { 1.0 } else { d.length_squared() };
            let overlap = v3(5e-5).x.abs() + 1e-9;
            let spring = match k % 4 {
                0 => Vec3::ZERO,
                1 => d * 1e-3,
                _ => v3(2e-5),
            };
            let w = if k % 7 == 0 { Vec3::ZERO } else { v3(1.0) };
            let dv = v3(0.5);
            b.key[k] = k as u32;
            put(&mut b.d, k, d);
            b.dist[k] = dist;
            b.overlap[k] = overlap;
            b.kinematics(k, dv, w, spring);
        }
        b.len = CHUNK;
    }

    /// The law's output `b` for the contacts `input` has, entry by entry, the bits of
    /// the one-contact law with the constants `c_of(entry)`.
    fn assert_one_contact_bits(
        isa: Isa,
        input: &Batch,
        b: &Batch,
        shape: &Shape,
        c_of: &dyn Fn(usize) -> ContactParams,
    ) {
        for k in 0..CHUNK {
            let d = get(&input.d, k);
            // Pairs: the one-contact loop's n = d · (1/|d|); walls: n as given.
            let (normal, overlap) = match shape.reach {
                Some(reach) => {
                    let inv = rsqrt(input.dist[k]);
                    (d * inv, reach - input.dist[k] * inv)
                }
                None => (d, input.overlap[k]),
            };
            assert_eq!(b.overlap[k].to_bits(), overlap.to_bits());
            let w = get(&input.w, k);
            let v_rel = if shape.reach.is_none() {
                get(&input.dv, k) - shape.w_scale * w.cross(normal)
            } else {
                get(&input.dv, k) - w.cross(normal)
            };
            let kin = Kinematics {
                normal,
                overlap,
                v_rel,
                r_eff: shape.r_eff,
                m_eff: shape.m_eff,
            };
            let f = hertz_mindlin(&c_of(k), &kin, get(&input.spring, k), 1.4e-6);
            let t = torque(shape.r_torque, normal, f.tangential);
            let (force, tq, spring) = b.out(k);
            // Same bits, but any NaN equals any NaN: which NaN an invalid
            // operation gives depends on operand order (Rust does not fix NaN
            // bits), and a NaN stops the run whatever its bits.
            let bits = |v: Vec3| v.to_array().map(|x| (!x.is_nan()).then(|| x.to_bits()));
            assert_eq!(bits(force), bits(f.force), "{isa:?} force {k}");
            assert_eq!(bits(tq), bits(t), "{isa:?} torque {k}");
            assert_eq!(bits(spring), bits(f.spring), "{isa:?} spring {k}");
        }
    }

    /// A wall's shape: R* = R, m* = m, the torque arm and spin scale R.
    fn wall_shape() -> Shape {
        Shape {
            r_eff: 0.5e-3,
            m_eff: Material::PAPER.sphere_mass(0.5e-3),
            w_scale: 0.5e-3,
            r_torque: 0.5e-3,
            reach: None,
        }
    }

    #[test]
    fn every_instruction_set_gives_the_one_contact_laws_bits() {
        let m = Material::PAPER.sphere_mass(0.5e-3);
        for clamp in [false, true] {
            let c = ContactParams::new(&Material {
                clamp_normal: clamp,
                ..Material::PAPER
            });
            let mut rng = crate::rng::Stream::new(11);
            for round in 0..200 {
                let wall = round % 2 == 1;
                let shape = if wall {
                    wall_shape()
                } else {
                    Shape {
                        r_eff: 0.25e-3,
                        m_eff: 0.5 * m,
                        w_scale: 1.0,
                        r_torque: 0.5e-3,
                        reach: Some(1e-3),
                    }
                };
                let mut input = Batch::new();
                fill(&mut rng, &mut input, wall);
                for isa in Isa::available() {
                    let mut b = input.clone();
                    law_on(isa, &c, &shape, 1.4e-6, &mut b);
                    assert_one_contact_bits(isa, &input, &b, &shape, &|_| c);
                }
            }
        }
    }

    /// With each entry's own constants (walls of three materials: the grains', rigid
    /// and slippery, elastic and elastic-ish), every instruction set gives each entry
    /// the one-contact law's bits with its own constants; with every entry's the same,
    /// the bits of [`law`] with those.
    #[test]
    fn per_lane_constants_give_each_entry_its_own_laws_bits() {
        use crate::engine::material::{Elasticity, WallMaterial};
        let walls = [
            None,
            Some(WallMaterial {
                elasticity: Elasticity::Rigid,
                restitution: 0.9,
                friction: 0.1,
            }),
            Some(WallMaterial {
                elasticity: Elasticity::Elastic {
                    young: 6.3e10,
                    poisson: 0.23,
                },
                restitution: 0.0,
                friction: 0.8,
            }),
        ];
        let shape = wall_shape();
        let mut rng = crate::rng::Stream::new(13);
        for clamp in [false, true] {
            let cs = walls.map(|wall| {
                ContactParams::grain_wall(&Material {
                    clamp_normal: clamp,
                    wall,
                    ..Material::PAPER
                })
            });
            assert!(cs[0] != cs[1] && cs[1] != cs[2] && cs[0] != cs[2]);
            for round in 0..50 {
                let mut input = Batch::new();
                fill(&mut rng, &mut input, true);
                let of = |k: usize| cs[(k * 7 + round) % 3];
                for k in 0..CHUNK {
                    input.constants(k, &of(k));
                }
                for isa in Isa::available() {
                    let mut b = input.clone();
                    law_per_lane_on(isa, &cs[0], &shape, 1.4e-6, &mut b);
                    assert_one_contact_bits(isa, &input, &b, &shape, &of);
                    // One material in every entry: law's bits.
                    let mut same = input.clone();
                    for k in 0..CHUNK {
                        same.constants(k, &cs[1]);
                    }
                    let mut shared = same.clone();
                    law_per_lane_on(isa, &cs[0], &shape, 1.4e-6, &mut same);
                    law_on(isa, &cs[1], &shape, 1.4e-6, &mut shared);
                    // Any NaN equals any NaN, as above.
                    let bits = |b: &Batch| {
                        [b.force, b.torque, b.spring]
                            .map(|a| a.map(|x| x.map(|x| (!x.is_nan()).then(|| x.to_bits()))))
                    };
                    assert_eq!(bits(&same), bits(&shared), "{isa:?}");
                }
            }
        }
    }
}
