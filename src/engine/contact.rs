//! The Hertz–Mindlin contact law with tangential history (SPEC §3), written once.
//!
//! Grain–grain and grain–wall contacts both call [`hertz_mindlin`]; a wall contact is
//! a pair whose second body has infinite mass and radius, zero velocity and no spin.
//!
//! Sign conventions:
//! - the normal `n` is a unit vector pointing from body j to body i;
//! - the overlap δ = Rᵢ + Rⱼ − |xᵢ − xⱼ| is positive when touching;
//! - `v_rel` is the velocity of i's surface relative to j's at the contact point,
//!   v_rel = vᵢ − vⱼ − (Rᵢωᵢ + Rⱼωⱼ) × n;
//! - the returned force acts on i; j receives its negative.
//!
//! The law needs three square roots and two reciprocal ones per contact: √(R*δ),
//! √(m*√(R*δ)) and the roots of the spring's rescaling and the Coulomb cap. The last
//! two, and the caller's 1/|d| for the normal, are [`crate::math::rsqrt`] (four basic
//! operations only, so the same bits everywhere, and cheaper than √ and a division).

use crate::engine::material::ContactParams;
use crate::math::{rsqrt, Real, Vec3};

/// Kinematics of one contact at the current time level.
#[derive(Clone, Copy, Debug)]
pub struct Kinematics {
    /// Unit normal from j to i.
    pub normal: Vec3,
    /// Overlap δ > 0 (m).
    pub overlap: Real,
    /// Relative surface velocity of i with respect to j at the contact point (m/s).
    pub v_rel: Vec3,
    /// Effective radius R* = RᵢRⱼ/(Rᵢ+Rⱼ), or Rᵢ against a wall (m).
    pub r_eff: Real,
    /// Effective mass m* = mᵢmⱼ/(mᵢ+mⱼ), or mᵢ against a wall (kg).
    pub m_eff: Real,
}

/// What one contact produces in one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    /// Total force on i: F_n n + F_t (N).
    pub force: Vec3,
    /// Tangential part F_t (N); the torque on a body of radius R is (−R n) × F_t.
    pub tangential: Vec3,
    /// Signed normal force F_n = k_n δ − γ_n (v_rel·n) (N); may be slightly negative
    /// at the end of a contact unless the material clamps it.
    pub normal_force: Real,
    /// The tangential spring ξ after this step (m), to be stored for the next one.
    pub spring: Vec3,
}

/// The Hertz–Mindlin force of one contact, advancing its tangential spring by `dt`.
///
/// With s = √(R*δ) and q = √(m* s) (see [`ContactParams`]):
/// - F_n = k_n δ − γ_n (v_rel·n), with k_n = (4/3)Y* s;
/// - ξ is rotated into the current tangent plane keeping its length, then
///   ξ ← ξ + v_t dt, with v_t = v_rel − (v_rel·n) n;
/// - F_t = −k_t ξ − γ_t v_t;
/// - Coulomb: if |k_t ξ| > μ|F_n|, ξ is scaled so that |k_t ξ| = μ|F_n| and
///   F_t = −k_t ξ (sliding, no damping). Otherwise, if the damped F_t exceeds μ|F_n|,
///   it is scaled back to μ|F_n| (ξ untouched), so |F_t| ≤ μ|F_n| always holds.
///
/// It is the three steps [`normal_part`], [`carried_spring`] and [`tangential_part`]
/// in turn; the batched kernel runs each over a whole batch before the next.
///
/// ```
/// # use silo::{engine::{contact::*, material::*}, math::Vec3};
/// // Two 1 mm grains at rest, 1 µm overlap: F_n = (4/3) Y* √(R*δ) δ.
/// let c = ContactParams::new(&Material::PAPER);
/// let m = Material::PAPER.sphere_mass(0.5e-3);
/// let k = Kinematics { normal: Vec3::Z, overlap: 1e-6, v_rel: Vec3::ZERO,
///                      r_eff: 0.25e-3, m_eff: 0.5 * m };
/// let f = hertz_mindlin(&c, &k, Vec3::ZERO, 1e-6);
/// // (4/3)(6.6667e7)(√(2.5e-4 · 1e-6) = 1.5811e-5)(1e-6) = 1.4055e-3 N
/// assert!((f.normal_force - 1.4055e-3).abs() < 1e-7);
/// assert_eq!(f.tangential, Vec3::ZERO);
/// ```
#[inline(always)]
pub fn hertz_mindlin(c: &ContactParams, k: &Kinematics, spring: Vec3, dt: Real) -> ContactForce {
    let p = normal_part(c, k);
    let xi = carried_spring(spring, k.normal, p.vt, dt);
    tangential_part(c, k.normal, &p, xi)
}

/// What the tangential part of the law needs from the normal part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalPart {
    /// The tangential relative velocity v_t = v_rel − (v_rel·n) n (m/s).
    pub vt: Vec3,
    /// s = √(R*δ) (m), the stiffnesses' factor.
    pub s: Real,
    /// q = √(m* s), the dampings' factor.
    pub q: Real,
    /// The signed normal force F_n = k_n δ − γ_n (v_rel·n) (N), clamped at zero if
    /// the material says so.
    pub normal_force: Real,
}

/// The first step of [`hertz_mindlin`]: F_n, v_t and the factors s and q.
///
/// Branch-free, like the other two steps: each `if` of the law is a select between
/// two values that are both computed, so that the batched kernel
/// ([`crate::engine::kernel`]), which calls the steps for every lane, runs in vector
/// registers. The values not selected may be infinite or NaN (a zero spring's 0·∞);
/// they are never used.
#[inline(always)]
pub fn normal_part(c: &ContactParams, k: &Kinematics) -> NormalPart {
    let n = k.normal;
    let vn = k.v_rel.dot(n);
    let vt = k.v_rel - vn * n;
    let s = (k.r_eff * k.overlap).sqrt();
    let q = (k.m_eff * s).sqrt();
    let fn_raw = c.kn * s * k.overlap - c.gn * q * vn;
    let normal_force = if c.clamp_normal & (fn_raw < 0.0) {
        0.0
    } else {
        fn_raw
    };
    NormalPart {
        vt,
        s,
        q,
        normal_force,
    }
}

/// The second step of [`hertz_mindlin`]: the stored spring rotated into the tangent
/// plane of the normal `n`, keeping its length, then carried by `vt` over `dt`:
/// ξ(t+Δt) = ξ(t) + Δt·v_t.
#[inline(always)]
pub fn carried_spring(spring: Vec3, n: Vec3, vt: Vec3, dt: Real) -> Vec3 {
    // √(len²/rot²) = len² / √(len² rot²), with one reciprocal root. A spring along the
    // normal (rot² = 0) is dropped; a zero spring stays as it is.
    let len2 = spring.length_squared();
    let rot = spring - spring.dot(n) * n;
    let rot2 = rot.length_squared();
    let stretch = len2 * rsqrt(len2 * rot2);
    let rotated = select(rot2 > 0.0, rot * stretch, Vec3::ZERO);
    select(len2 > 0.0, rotated, spring) + vt * dt
}

/// The last step of [`hertz_mindlin`]: the tangential force from the carried spring
/// `xi`, capped by Coulomb, and the spring to store.
#[inline(always)]
pub fn tangential_part(c: &ContactParams, n: Vec3, p: &NormalPart, xi: Vec3) -> ContactForce {
    let kt = c.kt * p.s;
    let cap = c.mu * p.normal_force.abs();
    let elastic = -kt * xi;
    let el2 = elastic.length_squared();
    let cap2 = cap * cap;
    // Sliding: the spring holds exactly the Coulomb force, undamped.
    let sliding = el2 > cap2;
    let damped = elastic - c.gt * p.q * p.vt;
    let f2 = damped.length_squared();
    // Stuck but over the cap once damped: scaled back to the cap, ξ untouched.
    let capped = f2 > cap2;
    // cap / |elastic| when sliding, cap / |damped| when capped: one reciprocal root of
    // the selected |F|², not two.
    let factor = cap * rsqrt(if sliding { el2 } else { f2 });
    let ft = select(
        sliding,
        elastic * factor,
        select(capped, damped * factor, damped),
    );
    ContactForce {
        force: p.normal_force * n + ft,
        tangential: ft,
        normal_force: p.normal_force,
        spring: select(sliding, xi * factor, xi),
    }
}

/// `a` where `yes`, else `b`, component by component (a select, not a branch).
#[inline(always)]
fn select(yes: bool, a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(
        if yes { a.x } else { b.x },
        if yes { a.y } else { b.y },
        if yes { a.z } else { b.z },
    )
}

/// Torque on a body of radius `r` whose contact point lies at −r n from its centre:
/// T = (−r n) × F_t.
#[inline(always)]
pub fn torque(r: Real, n: Vec3, ft: Vec3) -> Vec3 {
    (-r * n).cross(ft)
}

/// The tangential spring of a grain–wall contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallSpring {
    /// Grain slot.
    pub slot: u32,
    /// Wall index in [`Scene::walls`](crate::engine::scene::Scene::walls).
    pub wall: u32,
    /// Spring ξ (m).
    pub spring: Vec3,
}

/// The largest overlap seen while computing forces, and with what.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Worst {
    /// The largest overlap (m).
    pub overlap: Real,
    /// The grain's slot.
    pub(crate) slot: usize,
    /// What it overlaps: (is a wall, wall index or grain slot).
    pub(crate) other: Option<(bool, usize)>,
}

impl Worst {
    /// Keeps `other` if its overlap is strictly larger: merging the worsts of
    /// consecutive ranges front to back gives the first largest of the whole.
    #[inline]
    pub(crate) fn merge(&mut self, other: Worst) {
        if other.overlap > self.overlap {
            *self = other;
        }
    }

    #[inline]
    pub(crate) fn see(&mut self, overlap: Real, slot: usize, wall: bool, other: usize) {
        if overlap > self.overlap {
            *self = Worst {
                overlap,
                slot,
                other: Some((wall, other)),
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::material::Material;

    #[test]
    fn coulomb_cap_holds_for_random_contacts() {
        // |F_t| ≤ μ|F_n| for any overlap, spring and velocity, 1e-12 relative.
        let c = ContactParams::new(&Material::PAPER);
        let m = Material::PAPER.sphere_mass(0.5e-3);
        let mut rng = crate::rng::Stream::new(7);
        let v3 = |rng: &mut crate::rng::Stream, s: Real| {
            Vec3::new(rng.range(-s..s), rng.range(-s..s), rng.range(-s..s))
        };
        for _ in 0..100_000 {
            let normal = v3(&mut rng, 1.0).normalize();
            let k = Kinematics {
                normal,
                overlap: rng.range(1e-9..5e-5),
                v_rel: v3(&mut rng, 2.0),
                r_eff: 0.25e-3,
                m_eff: 0.5 * m,
            };
            let spring = v3(&mut rng, 1e-5);
            let f = hertz_mindlin(&c, &k, spring, 1.4e-6);
            let lim = c.mu * f.normal_force.abs();
            assert!(f.tangential.length() <= lim * (1.0 + 1e-12), "{f:?}");
            assert!(f.spring.dot(normal).abs() <= 1e-12 * f.spring.length().max(1e-30) + 1e-18);
        }
    }
}
