//! Velocity Verlet's kick and drift (SPEC §4), each written once:
//! v ← v + (Δt/2)·F/m (and ω ← ω + (Δt/2)·T/I), x ← x + Δt·v, then the periodic wrap.
//! [`kick`] and [`drift`] run over the flat components of grains of one mass (in vector
//! registers), [`kick_each`] over grains of any masses with the same operations per
//! grain; the step's stage order is [`crate::engine::pipeline`]'s.

use crate::engine::grid;
use crate::engine::isa::multiversion;
use crate::engine::particles::Particles;
use crate::engine::periodic::wrap_x;
use crate::engine::staging::weigh;
use crate::math::{Real, Vec3};

multiversion! {
    /// The closing half kick of a part's grains: v += (Δt/2)(1/m) F, ω += (Δt/2)(1/I) T.
    pub(crate) fn half_kick(
        vel: &mut [Vec3],
        omega: &mut [Vec3],
        force: &mut [Vec3],
        torque: &mut [Vec3],
        k: (Real, Real),
    ) {
        kick(vel, k.0, force);
        kick(omega, k.1, torque);
    }
}

/// The kick of grains of one mass, y += a·x over the flat components (v += (Δt/2·(1/m))·F
/// with a = Δt/2·(1/m), or ω with T and 1/I): [`kick_each`]'s operations, in vector
/// registers.
#[inline(always)]
pub(crate) fn kick(y: &mut [Vec3], a: Real, x: &[Vec3]) {
    let y: &mut [Real] = bytemuck::cast_slice_mut(y);
    let x: &[Real] = bytemuck::cast_slice(x);
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * *x;
    }
}

/// y += a·x twice, in one pass: (y + a·x) + a·x, the same operations as two
/// [`kick`]s (the last step's closing kick and this one's).
#[inline(always)]
pub(crate) fn kick_twice(y: &mut [Vec3], a: Real, x: &[Vec3]) {
    let y: &mut [Real] = bytemuck::cast_slice_mut(y);
    let x: &[Real] = bytemuck::cast_slice(x);
    for (y, x) in y.iter_mut().zip(x) {
        let ax = a * *x;
        *y = (*y + ax) + ax;
    }
}

/// The drift's constants: Δt/2 · (1/m, 1/I), whether to kick twice (see
/// [`Parts::drift`](crate::engine::parts::Parts::drift)), Δt, the periodic width, the removal height.
pub(crate) struct Moves {
    /// Δt/2 · (1/m, 1/I).
    pub(crate) kick: (Real, Real),
    /// Whether to kick twice (the last step's closing kick and this one's).
    pub(crate) twice: bool,
    /// Δt (s).
    pub(crate) dt: Real,
    /// The periodic width, if periodic (m).
    pub(crate) periodic: Option<Real>,
    /// The removal height (m).
    pub(crate) below: Real,
    /// Each grain's weight m·g (N): once the kicks have read a grain's force and
    /// torque, the drift leaves this weight in its force and zero in its torque, the
    /// start of the contact stage's sums (while the arrays are in the cache).
    pub(crate) weight: Vec3,
}

/// Grains the drift takes at a time: each block's arrays stay in the L1 cache from its
/// kicks to its checks.
const DRIFT_BLOCK: usize = 64;

multiversion! {
    /// Stages 1–2 on one part's grains, a block at a time: the kicks and the drift over
    /// the flat components, each grain's force then its weight and its torque zero
    /// ([`Moves::weight`]), then the wrap, the removal test, the finiteness test and
    /// the staleness test of [`Neighbours::stale`](crate::engine::grid::Neighbours::stale)
    /// (`reference`: the part's positions at the list's build and the squared limit;
    /// `None`: stale) grain by grain. Returns whether a grain is below the removal
    /// height, the first grain that is not finite (found by a scan afterwards: each
    /// grain's update is its own, so it is the one a per-grain loop would stop at),
    /// and whether a grain moved farther than the list allows.
    pub(crate) fn drift_part(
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
            let (f, t) = (&mut force[k0..k1], &mut torque[k0..k1]);
            if m.twice {
                kick_twice(v, m.kick.0, f);
                kick_twice(w, m.kick.1, t);
            } else {
                kick(v, m.kick.0, f);
                kick(w, m.kick.1, t);
            }
            weigh(f, t, m.weight);
            drift(x, m.dt, v);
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

/// The kick of grains of any masses: v += (Δt/2 · (1/m)) F per grain, with `inv` the
/// grains' 1/m (or 1/I for ω and T).
#[inline]
pub(crate) fn kick_each(v: &mut [Vec3], half: Real, inv: &[Real], f: &[Vec3]) {
    for ((v, &inv), f) in v.iter_mut().zip(inv).zip(f) {
        *v += half * inv * *f;
    }
}

/// The drift, x += Δt·v over the flat components.
#[inline(always)]
pub(crate) fn drift(x: &mut [Vec3], dt: Real, v: &[Vec3]) {
    let x: &mut [Real] = bytemuck::cast_slice_mut(x);
    let v: &[Real] = bytemuck::cast_slice(v);
    for (x, v) in x.iter_mut().zip(v) {
        *x += dt * *v;
    }
}

/// Stages 1–2 for grains of any sizes: half kick, drift, wrap. Returns whether a grain
/// is below `below`, or the slot of the first grain whose state is not finite.
pub(crate) fn kick_drift(
    p: &mut Particles,
    half: Real,
    dt: Real,
    periodic: Option<Real>,
    below: Real,
) -> Result<bool, usize> {
    kick_each(&mut p.vel, half, &p.inv_mass, &p.force);
    kick_each(&mut p.omega, half, &p.inv_inertia, &p.torque);
    drift(&mut p.pos, dt, &p.vel);
    let mut any_below = false;
    for x in &mut p.pos {
        if let Some(w) = periodic {
            x.x = wrap_x(x.x, w);
        }
        any_below |= x.z < below;
    }
    let ok = |i: usize| p.pos[i].is_finite() && p.vel[i].is_finite() && p.omega[i].is_finite();
    match (0..p.len()).find(|&i| !ok(i)) {
        Some(i) => Err(i),
        None => Ok(any_below),
    }
}
