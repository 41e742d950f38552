//! Grain state as struct-of-arrays with stable grain ids.
//!
//! Each field is one contiguous array indexed by the grain's *slot*. Slots are dense
//! (0..len); the *id* of a grain never changes. Slots change when grains are removed
//! (the arrays are compacted in place, keeping the survivors' relative order) and
//! when the scene renumbers its grains into spatial order every few hundred steps
//! (`Particles::permute`, called by the step), so that grains near each other in
//! space are near each other in memory. Both are functions of the state alone, so every loop
//! over slots is deterministic; [`Particles::by_id`] gives the id order, which is what
//! outputs and the state hash use.

use crate::math::{Real, Vec3};

/// The state of every grain in the scene.
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// Centre positions x (m).
    pub pos: Vec<Vec3>,
    /// Translational velocities v (m/s).
    pub vel: Vec<Vec3>,
    /// Angular velocities ω (rad/s).
    pub omega: Vec<Vec3>,
    /// Forces F acting at the current time level (N).
    pub force: Vec<Vec3>,
    /// Torques T acting at the current time level (N·m).
    pub torque: Vec<Vec3>,
    /// Radii R (m).
    pub radius: Vec<Real>,
    /// Masses m (kg).
    pub mass: Vec<Real>,
    /// Stable grain ids (distinct; in no particular order of slots).
    pub id: Vec<u32>,
    /// 1/m, computed once at insertion (the kicks' factor, the same bits as 1.0 / m).
    pub(crate) inv_mass: Vec<Real>,
    /// 1/I, computed once at insertion.
    pub(crate) inv_inertia: Vec<Real>,
    /// The one (radius, mass) of every grain, while all grains have the same.
    uniform: Option<(Real, Real)>,
    /// Whether a grain with another radius or mass was ever added.
    mixed: bool,
    /// The id the next grain gets: one more than the largest so far.
    pub(crate) next_id: u32,
}

/// Buffers that [`Particles::permute`] reuses.
#[derive(Clone, Debug, Default)]
pub(crate) struct Scratch {
    v3: Vec<Vec3>,
    real: Vec<Real>,
    id: Vec<u32>,
}

impl Particles {
    /// An empty set of grains.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no grains.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Adds a grain at rest and returns its id (one more than the largest id so far).
    pub fn push(&mut self, pos: Vec3, radius: Real, mass: Real) -> u32 {
        let id = self.next_id;
        self.next_id += 1;
        self.pos.push(pos);
        self.vel.push(Vec3::ZERO);
        self.omega.push(Vec3::ZERO);
        self.force.push(Vec3::ZERO);
        self.torque.push(Vec3::ZERO);
        self.radius.push(radius);
        self.mass.push(mass);
        self.id.push(id);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / self.inertia(self.len() - 1));
        match self.uniform {
            None if !self.mixed => self.uniform = Some((radius, mass)),
            Some(u) if u != (radius, mass) => {
                self.uniform = None;
                self.mixed = true;
            }
            _ => {}
        }
        id
    }

    /// The radius and mass every grain shares, if they all share one (the paper's
    /// monodisperse grains); then each pair's R* and m* is one constant.
    pub fn uniform(&self) -> Option<(Real, Real)> {
        self.uniform
    }

    /// Moment of inertia of grain `i`, a solid sphere: I = (2/5) m R².
    pub fn inertia(&self, i: usize) -> Real {
        0.4 * self.mass[i] * self.radius[i] * self.radius[i]
    }

    /// Removes every grain for which `remove(slot, position)` is true, keeping the
    /// order of the others. Fills `new_slot[old] = Some(new)` for survivors and `None`
    /// for removed grains, and returns how many were removed.
    pub fn compact(
        &mut self,
        mut remove: impl FnMut(usize, Vec3) -> bool,
        new_slot: &mut Vec<Option<u32>>,
    ) -> usize {
        let n = self.len();
        new_slot.clear();
        let mut w = 0;
        for r in 0..n {
            if remove(r, self.pos[r]) {
                new_slot.push(None);
                continue;
            }
            new_slot.push(Some(w as u32));
            if w != r {
                self.pos[w] = self.pos[r];
                self.vel[w] = self.vel[r];
                self.omega[w] = self.omega[r];
                self.force[w] = self.force[r];
                self.torque[w] = self.torque[r];
                self.radius[w] = self.radius[r];
                self.mass[w] = self.mass[r];
                self.id[w] = self.id[r];
                self.inv_mass[w] = self.inv_mass[r];
                self.inv_inertia[w] = self.inv_inertia[r];
            }
            w += 1;
        }
        self.pos.truncate(w);
        self.vel.truncate(w);
        self.omega.truncate(w);
        self.force.truncate(w);
        self.torque.truncate(w);
        self.radius.truncate(w);
        self.mass.truncate(w);
        self.id.truncate(w);
        self.inv_mass.truncate(w);
        self.inv_inertia.truncate(w);
        n - w
    }

    /// Renumbers the grains: slot k gets the grain that was in slot `order[k]` (a
    /// permutation of the slots). `scratch` is kept by the caller, so that nothing is
    /// allocated once it has grown.
    pub(crate) fn permute(&mut self, order: &[u32], scratch: &mut Scratch) {
        debug_assert_eq!(order.len(), self.len());
        fn gather<T: Copy>(v: &mut Vec<T>, order: &[u32], s: &mut Vec<T>) {
            s.clear();
            s.extend(order.iter().map(|&k| v[k as usize]));
            std::mem::swap(v, s);
        }
        let Scratch { v3, real, id } = scratch;
        gather(&mut self.pos, order, v3);
        gather(&mut self.vel, order, v3);
        gather(&mut self.omega, order, v3);
        gather(&mut self.force, order, v3);
        gather(&mut self.torque, order, v3);
        gather(&mut self.radius, order, real);
        gather(&mut self.mass, order, real);
        gather(&mut self.inv_mass, order, real);
        gather(&mut self.inv_inertia, order, real);
        gather(&mut self.id, order, id);
    }

    /// The slots in increasing id order.
    pub fn by_id(&self) -> Vec<u32> {
        let mut slots: Vec<u32> = (0..self.len() as u32).collect();
        slots.sort_unstable_by_key(|&s| self.id[s as usize]);
        slots
    }

    /// Total kinetic energy, translational plus rotational (J), summed in slot order.
    pub fn kinetic_energy(&self) -> Real {
        let mut e = 0.0;
        for i in 0..self.len() {
            e += 0.5 * self.mass[i] * self.vel[i].length_squared()
                + 0.5 * self.inertia(i) * self.omega[i].length_squared();
        }
        e
    }

    /// Whether every position, velocity and angular velocity is finite (no NaN, no ∞).
    pub fn all_finite(&self) -> bool {
        self.pos
            .iter()
            .chain(&self.vel)
            .chain(&self.omega)
            .all(|v| v.is_finite())
    }

    /// The speed (m/s) below which a fraction `q` of the grains move (0 < q ≤ 1): the
    /// ⌈q·n⌉-th smallest |v|, by an exact selection (the same bits whatever the order
    /// of equal speeds). 0 for no grain.
    pub fn speed_quantile(&self, q: Real) -> Real {
        let mut v: Vec<Real> = self.vel.iter().map(|v| v.length_squared()).collect();
        if v.is_empty() {
            return 0.0;
        }
        let k = ((q * v.len() as Real).ceil() as usize).clamp(1, v.len()) - 1;
        let (_, kth, _) = v.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
        kth.sqrt()
    }

    /// Largest grain speed |v| (m/s).
    pub fn max_speed(&self) -> Real {
        self.vel
            .iter()
            .map(|v| v.length_squared())
            .fold(0.0, Real::max)
            .sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compaction_keeps_ids_and_order() {
        let mut p = Particles::new();
        for k in 0..6 {
            p.push(Vec3::new(k as Real, 0.0, 0.0), 0.5, 1.0);
        }
        let mut map = Vec::new();
        let removed = p.compact(|s, _| s == 1 || s == 4, &mut map);
        assert_eq!(removed, 2);
        assert_eq!(p.id, vec![0, 2, 3, 5]);
        assert_eq!(p.pos[3].x, 5.0);
        assert_eq!(map, vec![Some(0), None, Some(1), Some(2), None, Some(3)]);
        // New grains continue the id sequence, never reuse a removed id.
        assert_eq!(p.push(Vec3::ZERO, 0.5, 1.0), 6);
    }
}
