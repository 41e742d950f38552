//! Velocity Verlet's kick and drift (SPEC §4), each written once:
//! v ← v + (Δt/2)·F/m (and ω ← ω + (Δt/2)·T/I), x ← x + Δt·v, then the periodic wrap.
//! `kick` and `drift` run over the flat components of grains of one mass (in vector
//! registers), `kick_each` over grains of any masses with the same operations per
//! grain; the step's stage order is [`crate::engine::pipeline`]'s.

use crate::engine::geometry::periodic::wrap_x;
use crate::engine::grid::{self, Reference};
use crate::engine::isa::multiversion;
use crate::engine::particles::Particles;
use crate::engine::staging::weigh;
use crate::math::{Real, Vec3};

multiversion! {
    /// The closing half kick of a part's grains: v += (Δt/2)(1/m) F, ω += (Δt/2)(1/I) T.
    pub(crate) fn half_kick(
        vel: &mut [Vec3],
        omega: &mut [Vec3],
        force: &mut [Vec3],
        torque: &mut [Vec3],
        k: Kick,
    ) {
        kick(vel, k.vel, force);
        kick(omega, k.omega, torque);
    }
}

/// The half kick of grains of one mass and inertia: Δt/2 · (1/m, 1/I).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Kick {
    /// Δt/2 · (1/m) (s/kg).
    pub(crate) vel: Real,
    /// Δt/2 · (1/I) (s/(kg m²)).
    pub(crate) omega: Real,
}

/// The kicks the drift takes before x moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Kicks {
    /// Stage 1 alone: v(t+Δt/2) = v(t) + Δt/2·F(t)/m.
    Opening(Kick),
    /// The last step's stage 7, carried here, then this step's stage 1 (the same
    /// Δt/2·F/m, the forces being those of the same state): (v + a·F) + a·F.
    ClosingAndOpening(Kick),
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

/// The drift's constants: its kicks (see
/// [`Parts::drift`](crate::engine::parts::Parts::drift)), Δt, the periodic width, the
/// removal height, the weight.
pub(crate) struct Moves {
    /// The kicks before the drift, of Δt/2 · (1/m, 1/I) each.
    pub(crate) kicks: Kicks,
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
    /// (`reference`: the part's positions at the list's build; `None`: stale) grain by
    /// grain, or, where the list's travel bound shows that none of the block's grains
    /// can have moved too far, the bound alone. Returns whether a grain is below the
    /// removal height, the first grain that is not finite (found by a scan afterwards:
    /// each grain's update is its own, so it is the one a per-grain loop would stop
    /// at), and, unless a grain moved farther than the list allows, the part's new
    /// travel bound.
    pub(crate) fn drift_part(
        pos: &mut [Vec3],
        vel: &mut [Vec3],
        omega: &mut [Vec3],
        force: &mut [Vec3],
        torque: &mut [Vec3],
        m: &Moves,
        reference: Option<Reference<'_>>,
    ) -> Drifted {
        let (mut any_below, mut finite, mut moved) = (false, true, reference.is_none());
        let mut travel: Real = 0.0;
        let width = m.periodic.unwrap_or(0.0);
        let n = pos.len();
        let mut k0 = 0;
        while k0 < n {
            let k1 = (k0 + DRIFT_BLOCK).min(n);
            let (x, v, w) = (&mut pos[k0..k1], &mut vel[k0..k1], &mut omega[k0..k1]);
            let (f, t) = (&mut force[k0..k1], &mut torque[k0..k1]);
            match m.kicks {
                Kicks::ClosingAndOpening(k) => {
                    kick_twice(v, k.vel, f);
                    kick_twice(w, k.omega, t);
                }
                Kicks::Opening(k) => {
                    kick(v, k.vel, f);
                    kick(w, k.omega, t);
                }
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
            if let Some(r) = reference.filter(|_| !moved) {
                // |v| ≤ √3 · the largest |component| < 1.75 · it.
                let (speed, size) = (1.75 * largest(v), largest(x));
                let bound = r.travel.map(|before| Reference::after(before, m.dt, speed, size, width));
                match bound.filter(|&b| r.within(b)) {
                    Some(b) => travel = travel.max(b),
                    None => {
                        let far = grid::farthest(x, &r.pos[k0..k1], m.periodic);
                        moved = far > r.lim;
                        travel = travel.max(Reference::after(far.sqrt(), 0.0, 0.0, size, width));
                    }
                }
            }
            k0 = k1;
        }
        let travel = (!moved).then_some(travel);
        let bad = if finite {
            None
        } else {
            let ok = |i: usize| pos[i].is_finite() && vel[i].is_finite() && omega[i].is_finite();
            (0..n).find(|&i| !ok(i))
        };
        Drifted {
            below: any_below,
            bad,
            travel,
        }
    }
}

/// The largest |component| of the vectors `x` (0 for none; NaN components are passed
/// over: the drift's finiteness test sees them), four lanes at a time.
#[inline(always)]
fn largest(x: &[Vec3]) -> Real {
    let flat: &[Real] = bytemuck::cast_slice(x);
    let bigger = |a: Real, b: Real| if b > a { b } else { a };
    let mut lanes = [0.0; 4];
    let mut chunks = flat.chunks_exact(4);
    for c in &mut chunks {
        for (l, &a) in lanes.iter_mut().zip(c) {
            *l = bigger(*l, a.abs());
        }
    }
    let rest = chunks
        .remainder()
        .iter()
        .fold(0.0, |l, &a| bigger(l, a.abs()));
    lanes.into_iter().fold(rest, bigger)
}

/// What [`drift_part`] found.
pub(crate) struct Drifted {
    /// Whether a grain is below the removal height.
    pub(crate) below: bool,
    /// The first grain whose state is not finite.
    pub(crate) bad: Option<usize>,
    /// A bound on every grain's distance from its reference position (see
    /// [`Neighbours::travel`](crate::engine::grid::Neighbours::travel)), or `None`
    /// where a grain moved farther than the pair list allows (the list is stale).
    pub(crate) travel: Option<Real>,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::geometry::periodic::wrap_dx;

    /// The drift's staleness answer is the exact test's whether it came from the travel
    /// bound or from the test: grains already up to the limit from their reference
    /// positions, moved to about the limit, some across the periodic seam.
    #[test]
    fn the_travel_bound_never_changes_the_staleness_answer() {
        let mut rng = crate::rng::Stream::new(11);
        let (lim, dt, width) = (0.25e-8, 1e-6, 0.06);
        let half = Real::sqrt(lim);
        let unit = |rng: &mut crate::rng::Stream| {
            let v = Vec3::new(rng.normal(), rng.normal(), rng.normal());
            v / v.length()
        };
        let (mut bounded, mut tested, mut stale) = (0, 0, 0);
        for case in 0..3000 {
            let periodic = (case % 4 < 2).then_some(width);
            let n = 1 + case % 150;
            let reference: Vec<Vec3> = (0..n)
                .map(|k| {
                    // Every third grain just inside the seam.
                    let seam = 0.5 * width - rng.range(0.0..1e-4);
                    let x = if k % 3 == 0 {
                        seam
                    } else {
                        rng.range(-0.02..0.02)
                    };
                    Vec3::new(x, rng.range(-5e-4..5e-4), rng.range(0.0..0.1))
                })
                .collect();
            let before = half * rng.range(0.0..1.0);
            let mut pos: Vec<Vec3> = reference
                .iter()
                .map(|r| {
                    let mut x = *r + unit(&mut rng) * (before * rng.range(0.0..1.0));
                    if let Some(w) = periodic {
                        x.x = wrap_x(x.x, w);
                    }
                    x
                })
                .collect();
            // This step's travel: well within what is left to the limit, about it, or
            // beyond it.
            let share = [0.2..0.5, 0.9..1.1, 1.5..3.0][case % 3].clone();
            let speed = (half - before) * rng.range(share) / dt;
            let mut vel: Vec<Vec3> = (0..n)
                .map(|_| unit(&mut rng) * (speed * rng.range(0.0..1.0)))
                .collect();
            let (mut omega, mut force, mut torque) = (
                vec![Vec3::ZERO; n],
                vec![Vec3::ZERO; n],
                vec![Vec3::ZERO; n],
            );
            let moves = Moves {
                kicks: Kicks::Opening(Kick {
                    vel: 0.0,
                    omega: 0.0,
                }),
                dt,
                periodic,
                below: Real::NEG_INFINITY,
                weight: Vec3::ZERO,
            };
            // A true bound of the distances before (their rounding included).
            let travel = Some(before * (1.0 + 1e-9) + 1e-15);
            let r = Reference {
                pos: &reference,
                lim,
                travel,
            };
            let d = drift_part(
                &mut pos,
                &mut vel,
                &mut omega,
                &mut force,
                &mut torque,
                &moves,
                Some(r),
            );
            let exact = grid::moved(&pos, &reference, lim, periodic);
            assert_eq!(d.travel.is_none(), exact, "case {case}");
            if exact {
                stale += 1;
                continue;
            }
            // The new bound holds, and came from the old one or from the test.
            let far = pos.iter().zip(&reference).fold(0.0, |far: Real, (p, r)| {
                let mut e = *p - *r;
                e.x = wrap_dx(e.x, periodic);
                far.max(e.length())
            });
            let after = d.travel.expect("a bound");
            assert!(after >= far, "case {case}: {after} < {far}");
            if after > far + 1e-12 {
                bounded += 1;
            } else {
                tested += 1;
            }
        }
        assert!(
            bounded > 100 && tested > 100 && stale > 100,
            "{bounded} {tested} {stale}"
        );
    }
}
