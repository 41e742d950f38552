//! Stage 5 one contact at a time, for grains of several sizes (and, on request, of
//! one: [`Scene::set_one_by_one`]): the one-contact law over the pair list, then over
//! every grain–wall candidate, in the fixed order. The batched stage
//! ([`crate::engine::parts`]) sums the same terms in the same order, so the same bits.

use crate::engine::contact::{hertz_mindlin, torque, Kinematics, WallSpring, Worst};
use crate::engine::geometry::periodic::wrap_dx;
use crate::engine::scene::Scene;
use crate::math::{rsqrt, Vec3};

impl Scene {
    /// Stage 5, grain pairs, one contact at a time (grains of several sizes): adds
    /// every pair's contact force and torque, in pair-list order, and advances the
    /// pair springs.
    pub(crate) fn pair_forces_one_by_one(&mut self) -> Worst {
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
    /// torque, each with its wall's constants, in (slot, wall) order, merging the
    /// stored springs into the new list.
    pub(crate) fn wall_forces_one_by_one(&mut self) -> Worst {
        let dt = self.params.dt;
        let p = &mut self.particles;
        let mut worst = Worst::default();
        let old = &self.wall_springs;
        let next = &mut self.work.wall_springs_next;
        next.clear();
        let mut cursor = 0;
        for i in 0..p.len() {
            let r = p.radius[i];
            for (w, (wall, c)) in self.walls.iter().zip(&self.wall_contacts).enumerate() {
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
                // The wall's own constants (its kind's material).
                let f = hertz_mindlin(c, &kin, spring, dt);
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
}
