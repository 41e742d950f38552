//! Which slot holds which grain: removal below a height (stage 3 of
//! [`Scene::step`]) and, every [`RENUMBER_EVERY`] steps, the renumbering of the grains
//! into spatial order. Both move the storage, not the state: the pair list, its
//! springs and the wall springs follow the grains. Between steps, a protocol may also
//! move grains elsewhere ([`Scene::relocate`]: the clogging protocol's reinsertion).

use crate::engine::geometry::periodic::wrap_x;
use crate::engine::scene::{ForceState, Scene};
use crate::math::{Real, Vec3};

/// Steps between renumberings of the grains into spatial order (see [`Scene::step`]).
/// **(choice)**: grains move well under a diameter in this many steps at this study's
/// speeds and time steps (200 × 1.42e-6 s at 0.5 m/s is 0.14 d), and the renumbering's
/// sorts are under 0.5% of a one-thread profile of the flowing silo at this interval.
pub const RENUMBER_EVERY: u64 = 200;

impl Scene {
    /// Renumbers the grains into spatial order: rows of height 2R_max in z from the
    /// bottom, cells of width 2R_max in x from left to right (both from the origin),
    /// slots kept in their order within a cell. The pair list, its springs and the
    /// wall springs follow the grains. A function of the positions and the previous
    /// slot order alone (not of the skin, the list's cells or the thread count), so the
    /// sums that follow are too; the state itself is unchanged, only stored in another
    /// order.
    pub(crate) fn renumber_grains(&mut self) {
        let p = &self.particles;
        let h = 2.0 * p.radius.iter().copied().fold(0.0, Real::max);
        if p.len() < 2 || h.is_nan() || h <= 0.0 {
            return;
        }
        let keys = &mut self.work.keys;
        keys.clear();
        keys.extend(
            p.pos
                .iter()
                .enumerate()
                .map(|(k, x)| ((x.z / h).floor() as i64, (x.x / h).floor() as i64, k as u32)),
        );
        let mut order = std::mem::take(&mut self.work.order);
        order.clear();
        // Sorted by (row, cell, slot): a counting sort over the (row, cell) boxes, slots
        // in increasing order within each (a stable pass), where the boxes are not
        // many more than the grains; else a comparison sort (distinct keys, the slot
        // breaks ties: an unstable sort is deterministic). The same order either way.
        let (mut lo, mut hi) = ((i64::MAX, i64::MAX), (i64::MIN, i64::MIN));
        for &(row, cell, _) in keys.iter() {
            lo = (lo.0.min(row), lo.1.min(cell));
            hi = (hi.0.max(row), hi.1.max(cell));
        }
        let rows = hi.0.abs_diff(lo.0).saturating_add(1);
        let cells = hi.1.abs_diff(lo.1).saturating_add(1);
        let boxes = rows.saturating_mul(cells);
        if boxes <= 4 * keys.len() as u64 + 64 {
            let at = |&(row, cell, _): &(i64, i64, u32)| {
                (row.abs_diff(lo.0) * cells + cell.abs_diff(lo.1)) as usize
            };
            let count = &mut self.work.boxes;
            count.clear();
            count.resize(boxes as usize + 1, 0);
            for key in keys.iter() {
                count[at(key) + 1] += 1;
            }
            for b in 0..boxes as usize {
                count[b + 1] += count[b];
            }
            order.resize(keys.len(), 0);
            for key in keys.iter() {
                let b = &mut count[at(key)];
                order[*b as usize] = key.2;
                *b += 1;
            }
        } else {
            keys.sort_unstable();
            order.extend(keys.iter().map(|key| key.2));
        }
        if order
            .iter()
            .enumerate()
            .all(|(k, &slot)| slot as usize == k)
        {
            self.work.order = order;
            return;
        }
        self.apply_order(&order);
        self.work.order = order;
    }

    /// Stores grain `order[k]` in slot k (a permutation of the slots), with the pair
    /// list, its springs and the wall springs following the grains.
    pub(crate) fn apply_order(&mut self, order: &[u32]) {
        self.settle_walls();
        self.particles.permute(order, &mut self.work.scratch);
        let new_slot = self.neighbours.renumber(order);
        // Wall springs: in (slot, wall) order again, in the new slots.
        for w in &mut self.wall_springs {
            w.slot = new_slot[w.slot as usize];
        }
        self.wall_springs.sort_unstable_by_key(|w| (w.slot, w.wall));
    }

    /// Stage 3: deletes the grains below `below` (a stable compaction), with their
    /// pairs and wall springs; the others keep their order.
    pub(crate) fn remove_below(&mut self, below: Real) {
        self.settle_walls();
        let mut map = std::mem::take(&mut self.work.new_slot);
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
        self.work.new_slot = map;
    }
}

impl Scene {
    /// Moves each grain `slot` to its position `to` and puts it at rest (v = ω = 0),
    /// between steps: its grain–grain and grain–wall springs are zeroed or dropped (its
    /// old contacts are gone), x is wrapped where periodic, and the next step rebuilds
    /// the pair list (the grains moved farther than the skin) and computes F, T anew
    /// before its first kick. The positions must not overlap other grains or walls;
    /// the caller chooses them so.
    pub fn relocate(&mut self, moves: &[(usize, Vec3)]) {
        if moves.is_empty() {
            return;
        }
        let n = self.particles.len();
        let mut moved = vec![false; n];
        for &(slot, to) in moves {
            let p = &mut self.particles;
            p.pos[slot] = match self.periodic_x {
                Some(w) => Vec3::new(wrap_x(to.x, w), to.y, to.z),
                None => to,
            };
            p.vel[slot] = Vec3::ZERO;
            p.omega[slot] = Vec3::ZERO;
            moved[slot] = true;
        }
        let nb = &mut self.neighbours;
        for (pair, xi) in nb.pairs.iter().zip(nb.springs.iter_mut()) {
            if moved[pair[0] as usize] || moved[pair[1] as usize] {
                *xi = Vec3::ZERO;
            }
        }
        nb.travel = None;
        self.wall_springs.retain(|w| !moved[w.slot as usize]);
        self.forces = ForceState::Outdated;
    }
}

#[cfg(test)]
mod tests {
    use crate::engine::pipeline::tests::{settling, D};
    use crate::math::Real;

    /// Renumbering stores the same state in other slots, and the dynamics from there
    /// agree with the original's to rounding.
    #[test]
    fn renumbering_moves_the_storage_not_the_state() {
        let s = settling();
        let (pairs, walls) = s.contact_count();
        assert!(
            pairs > 100 && walls > 10,
            "{pairs} pair, {walls} wall contacts"
        );
        let mut t = s.clone();
        // Reversed: every pair is turned round, every spring seen from its other grain.
        let reversed: Vec<u32> = (0..t.particles.len() as u32).rev().collect();
        t.apply_order(&reversed);
        assert_eq!(t.state_hash(), s.state_hash());
        assert_eq!(t.particles.id[0], s.particles.id[s.particles.len() - 1]);
        // The same dynamics from there: only the order of the force sums differs, so
        // the two agree to rounding (a spring turned round with the wrong sign would
        // push the grains apart by far more).
        let (mut s, mut t) = (s, t);
        s.run_steps(400).unwrap();
        t.run_steps(400).unwrap();
        let (bs, bt) = (s.particles.by_id(), t.particles.by_id());
        let mut worst: Real = 0.0;
        for (&a, &b) in bs.iter().zip(&bt) {
            let (a, b) = (a as usize, b as usize);
            assert_eq!(s.particles.id[a], t.particles.id[b]);
            worst = worst.max((s.particles.pos[a] - t.particles.pos[b]).length());
        }
        assert!(worst < 1e-9 * D, "positions differ by {worst:e} m");
    }
}
