//! Neighbour search: a cell list feeding a Verlet pair list with a skin.
//!
//! # Order of pairs (part of the determinism contract)
//! The pair list holds every pair (i, j), i < j, of grain slots whose centres are
//! closer than Rᵢ + Rⱼ + skin when the list is built, sorted lexicographically by
//! (i, j). Forces are summed by walking this list once, front to back; the result does
//! not depend on the cell size, the number of cells or how grains fall into them. (The
//! scene renumbers its grains into a spatial order every so many steps, see
//! [`crate::engine::scene::Scene::step`]; the list follows with `Neighbours::renumber`.)
//!
//! Each pair carries its tangential spring ξ (zero while the grains do not touch). A
//! rebuild merges the old list into the new one (both sorted), so springs survive
//! without a hash map. The list is rebuilt when some grain has moved more than skin/2
//! since the last build, which guarantees that no touching pair is missing. Within one
//! `run_steps`, a bound on how far any grain can have moved (`Neighbours::travel`)
//! spares the drift that test while it shows that none is near the limit: the same
//! answer, so the same builds.

use crate::engine::geometry::periodic::{wrap_cell, wrap_dx};
use crate::engine::team::Team;
use crate::math::{Real, Vec3};
use std::sync::Mutex;

/// The squared distance from `r` to `p`, minimum image in x: the staleness test's.
#[inline(always)]
fn distance2(p: Vec3, r: Vec3, periodic: Option<Real>) -> Real {
    let mut d = p - r;
    d.x = wrap_dx(d.x, periodic);
    d.length_squared()
}

/// Whether some `pos[k]` is farther than √`lim` from `reference[k]` (minimum image in
/// x): the staleness test of [`Neighbours::stale`], on any range of grains.
#[inline(always)]
pub(crate) fn moved(pos: &[Vec3], reference: &[Vec3], lim: Real, periodic: Option<Real>) -> bool {
    pos.iter()
        .zip(reference)
        .any(|(p, r)| distance2(*p, *r, periodic) > lim)
}

/// The largest squared distance of a `pos[k]` from its `reference[k]`, as
/// [`moved`] computes it.
#[inline(always)]
pub(crate) fn farthest(pos: &[Vec3], reference: &[Vec3], periodic: Option<Real>) -> Real {
    pos.iter()
        .zip(reference)
        .fold(0.0, |far, (p, r)| far.max(distance2(*p, *r, periodic)))
}

/// What the drift needs to make the staleness test of [`Neighbours::stale`], or to
/// show without it that no grain moved too far (see [`Neighbours::travel`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Reference<'a> {
    /// The positions at the list's build (of a part's grains, in a part).
    pub(crate) pos: &'a [Vec3],
    /// (skin/2)²: the squared distance beyond which the list is stale.
    pub(crate) lim: Real,
    /// [`Neighbours::travel`].
    pub(crate) travel: Option<Real>,
}

impl Reference<'_> {
    /// A bound on a grain's distance from its reference position, once it moved from
    /// within `before` of it by `dt`·v with |v| ≤ `speed`, and its coordinates are at
    /// most `x` in size: the triangle inequality (the minimum image's distance is a
    /// distance), with room for the rounding of the drift, the wrap and the
    /// staleness test's own arithmetic (a few ulps of the coordinates and of the
    /// periodic width, `w`; a relative 1e-12 of the rest).
    #[inline]
    pub(crate) fn after(before: Real, dt: Real, speed: Real, x: Real, w: Real) -> Real {
        (before + dt * speed) * (1.0 + 1e-12) + 8.0 * Real::EPSILON * (x + w)
    }

    /// Whether a grain within `bound` of its reference position is certainly not
    /// farther than the staleness test allows, as that test computes it.
    #[inline]
    pub(crate) fn within(&self, bound: Real) -> bool {
        bound * bound <= self.lim * (1.0 - 1e-9)
    }
}

/// The Verlet pair list, its tangential springs, and the cell list that builds it.
#[derive(Clone, Debug, Default)]
pub struct Neighbours {
    /// Skin distance added to the contact range (m).
    pub skin: Real,
    /// Pairs (i, j), i < j, sorted lexicographically.
    pub pairs: Vec<[u32; 2]>,
    /// Tangential spring ξ of each pair, in the order of `pairs`.
    pub springs: Vec<Vec3>,
    /// Number of builds so far.
    pub builds: u64,
    /// An upper bound of j − i over the pairs (i, j) of the list: exact after a build
    /// or a renumbering, still a bound after a compaction (which only closes gaps).
    pub(crate) span: usize,
    /// Changes whenever the list does (a build, a renumbering, a compaction).
    pub(crate) version: u64,
    /// Positions at the last build.
    reference: Vec<Vec3>,
    /// An upper bound on every grain's distance from its position at the last build,
    /// where known: 0 after a build, then the drift's (see [`Reference::after`]),
    /// unknown (`None`) whenever grains may have moved otherwise. Only
    /// [`Scene::run_steps`](crate::engine::scene::Scene::run_steps) keeps it over its
    /// steps, where nothing else can move a grain; it forgets it when it starts. Where
    /// the bound shows that no grain can have moved too far, the drift skips the
    /// staleness test (the same answer, without reading the reference positions).
    pub(crate) travel: Option<Real>,
    // Scratch, kept to avoid allocating in the step.
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    cell_fill: Vec<u32>,
    cell_items: Vec<u32>,
    row: Vec<u32>,
    new_pairs: Vec<[u32; 2]>,
    new_springs: Vec<Vec3>,
    renumbered: Vec<([u32; 2], Vec3)>,
    part_rows: Vec<PartRows>,
}

impl Neighbours {
    /// An empty list with the given skin.
    pub fn new(skin: Real) -> Self {
        Neighbours {
            skin,
            ..Default::default()
        }
    }

    /// Changes the skin; the list is rebuilt (springs kept) at the next check.
    pub fn set_skin(&mut self, skin: Real) {
        self.skin = skin;
        self.reference.clear();
        self.travel = None;
    }

    /// Whether some grain has moved more than skin/2 since the last build.
    pub fn stale(&self, pos: &[Vec3], periodic: Option<Real>) -> bool {
        match self.reference(pos.len()) {
            Some(r) => moved(pos, r.pos, r.lim, periodic),
            None => true,
        }
    }

    /// The positions at the last build, if there are `n` of them, and the squared
    /// displacement beyond which the list is stale, (skin/2)².
    pub(crate) fn reference(&self, n: usize) -> Option<Reference<'_>> {
        (self.reference.len() == n).then(|| Reference {
            pos: &self.reference[..],
            lim: 0.25 * self.skin * self.skin,
            travel: self.travel,
        })
    }

    /// Rebuilds the pair list for positions `pos` (x wrapped into [−w/2, w/2) when
    /// periodic), carrying springs over from the previous list.
    pub fn build(&mut self, pos: &[Vec3], radius: &[Real], periodic: Option<Real>) {
        self.build_on(pos, radius, periodic, None)
    }

    /// [`Neighbours::build`], the rows of the list found by `team`'s threads, each its
    /// range of grains i, if there is one (the same list).
    pub(crate) fn build_on(
        &mut self,
        pos: &[Vec3],
        radius: &[Real],
        periodic: Option<Real>,
        team: Option<&Team>,
    ) {
        let n = pos.len();
        self.builds += 1;
        self.version += 1;
        self.reference.clear();
        self.reference.extend_from_slice(pos);
        self.travel = Some(0.0);
        self.new_pairs.clear();
        self.new_springs.clear();
        if n == 0 {
            std::mem::swap(&mut self.pairs, &mut self.new_pairs);
            std::mem::swap(&mut self.springs, &mut self.new_springs);
            self.span = 0;
            return;
        }
        let rmax = radius.iter().copied().fold(0.0, Real::max);
        let range = 2.0 * rmax + self.skin;

        let layout = Layout::of(pos, range, periodic);
        self.sort_into_cells(pos, &layout);
        let cells = Cells {
            nx: layout.nx,
            nz: layout.nz,
            periodic,
            skin: self.skin,
            cell_of: &self.cell_of,
            cell_start: &self.cell_start,
            cell_items: &self.cell_items,
            pos,
            radius,
            old_pairs: &self.pairs,
            old_springs: &self.springs,
        };
        match team.filter(|t| t.parts() > 1 && n >= 2 * t.parts()) {
            None => cells.rows(
                0..n,
                &mut self.row,
                &mut self.new_pairs,
                &mut self.new_springs,
            ),
            Some(team) => rows_on_team(
                team,
                &cells,
                n,
                &mut self.part_rows,
                &mut self.new_pairs,
                &mut self.new_springs,
            ),
        }
        std::mem::swap(&mut self.pairs, &mut self.new_pairs);
        std::mem::swap(&mut self.springs, &mut self.new_springs);
        self.span = span(&self.pairs);
    }

    /// Counting sort of slots into `layout`'s cells; within a cell, slots stay
    /// ascending (`cell_of`, `cell_start`, `cell_items`).
    fn sort_into_cells(&mut self, pos: &[Vec3], layout: &Layout) {
        let (x0, cw, zmin, ch) = (layout.x0, layout.cw, layout.zmin, layout.ch);
        let (nx, nz) = (layout.nx, layout.nz);
        let (n, ncell) = (pos.len(), nx * nz);
        self.cell_of.clear();
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for p in pos {
            let cx = (((p.x - x0) / cw).floor().max(0.0) as usize).min(nx - 1);
            let cz = (((p.z - zmin) / ch).floor().max(0.0) as usize).min(nz - 1);
            let c = cz * nx + cx;
            self.cell_of.push(c as u32);
            self.cell_start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        self.cell_fill.clear();
        self.cell_fill.extend_from_slice(&self.cell_start);
        for (i, &c) in self.cell_of.iter().enumerate() {
            let f = &mut self.cell_fill[c as usize];
            self.cell_items[*f as usize] = i as u32;
            *f += 1;
        }
    }

    /// The pairs and their springs (in list order), for a force evaluation to advance
    /// in place.
    pub(crate) fn spring_buffers(&mut self) -> (&[[u32; 2]], &mut [Vec3]) {
        (&self.pairs, &mut self.springs)
    }

    /// Follows a renumbering of the grains (`order[new] = old`, a permutation): each
    /// pair's slots renumbered, turned round where that puts them out of order (its
    /// spring then negated: the law is antisymmetric, ξⱼᵢ = −ξᵢⱼ), and the list sorted
    /// again; the reference positions follow the grains. The list holds the same pairs,
    /// so it is exactly as fresh as before. Returns the inverse permutation, old slot →
    /// new slot.
    pub(crate) fn renumber(&mut self, order: &[u32]) -> &[u32] {
        self.version += 1;
        let inverse = &mut self.cell_fill;
        inverse.clear();
        inverse.resize(order.len(), 0);
        for (new, &old) in order.iter().enumerate() {
            inverse[old as usize] = new as u32;
        }
        let both = &mut self.renumbered;
        both.clear();
        both.extend(self.pairs.iter().zip(&self.springs).map(|(&[i, j], &s)| {
            let (a, b) = (inverse[i as usize], inverse[j as usize]);
            if a < b {
                ([a, b], s)
            } else {
                ([b, a], -s)
            }
        }));
        // Sorted by (a, b): a counting sort by a, then each a's few pairs by b (insertion
        // sort). Pairs are distinct, so (a, b) orders them totally: any sort gives this.
        let start = &mut self.cell_start;
        start.clear();
        start.resize(order.len() + 1, 0);
        for &([a, _], _) in both.iter() {
            start[a as usize + 1] += 1;
        }
        for a in 0..order.len() {
            start[a + 1] += start[a];
        }
        self.pairs.resize(both.len(), [0, 0]);
        self.springs.resize(both.len(), Vec3::ZERO);
        // (`cell_fill` holds the inverse; the build's other scratch is free.)
        self.cell_of.clear();
        self.cell_of.extend_from_slice(&start[..order.len()]);
        for &(p, s) in both.iter() {
            let at = &mut self.cell_of[p[0] as usize];
            self.pairs[*at as usize] = p;
            self.springs[*at as usize] = s;
            *at += 1;
        }
        for a in 0..order.len() {
            let (from, to) = (start[a] as usize, start[a + 1] as usize);
            for k in from + 1..to {
                let mut m = k;
                while m > from && self.pairs[m - 1][1] > self.pairs[m][1] {
                    self.pairs.swap(m - 1, m);
                    self.springs.swap(m - 1, m);
                    m -= 1;
                }
            }
        }
        self.span = span(&self.pairs);
        if self.reference.len() == order.len() {
            // `new_springs` is free between builds: the permuted positions go there.
            self.new_springs.clear();
            self.new_springs
                .extend(order.iter().map(|&k| self.reference[k as usize]));
            std::mem::swap(&mut self.reference, &mut self.new_springs);
        } else {
            self.reference.clear();
        }
        &self.cell_fill
    }

    /// Follows a compaction of the grains (`new_slot[old]`, see
    /// [`crate::engine::particles::Particles::compact`]): drops pairs with a removed grain and
    /// renumbers the rest. Slot renumbering is monotone, so the order is kept.
    pub fn compact(&mut self, new_slot: &[Option<u32>]) {
        self.version += 1;
        let mut w = 0;
        for k in 0..self.pairs.len() {
            let [i, j] = self.pairs[k];
            if let (Some(a), Some(b)) = (new_slot[i as usize], new_slot[j as usize]) {
                self.pairs[w] = [a, b];
                self.springs[w] = self.springs[k];
                w += 1;
            }
        }
        self.pairs.truncate(w);
        self.springs.truncate(w);
        let mut w = 0;
        for (old, slot) in new_slot.iter().enumerate() {
            if slot.is_some() && old < self.reference.len() {
                self.reference[w] = self.reference[old];
                w += 1;
            }
        }
        self.reference.truncate(w);
    }
}

/// The cells of a build: side at least the pair range in x and z (the gap holds one
/// cell in y), `nx` × `nz` of them from (`x0`, `zmin`), `cw` wide and `ch` high.
#[derive(Clone, Copy, Debug)]
struct Layout {
    x0: Real,
    nx: usize,
    cw: Real,
    zmin: Real,
    nz: usize,
    ch: Real,
}

impl Layout {
    /// The cells for grains at `pos` and pairs closer than `range`: across the
    /// periodic width where there is one, else across the grains' extent.
    fn of(pos: &[Vec3], range: Real, periodic: Option<Real>) -> Layout {
        let (mut xmin, mut xmax, mut zmin, mut zmax) = (Real::MAX, Real::MIN, Real::MAX, Real::MIN);
        for p in pos {
            xmin = xmin.min(p.x);
            xmax = xmax.max(p.x);
            zmin = zmin.min(p.z);
            zmax = zmax.max(p.z);
        }
        let (x0, nx, cw) = match periodic {
            Some(w) => {
                let nx = ((w / range).floor() as usize).max(1);
                // Fewer than 3 cells would visit a cell twice; fall back to one cell.
                let nx = if nx < 3 { 1 } else { nx };
                (-0.5 * w, nx, w / nx as Real)
            }
            None => {
                let nx = (((xmax - xmin) / range).floor() as usize).max(1);
                (xmin, nx, ((xmax - xmin) / nx as Real).max(range))
            }
        };
        let nz = (((zmax - zmin) / range).floor() as usize).max(1);
        let ch = ((zmax - zmin) / nz as Real).max(range);
        Layout {
            x0,
            nx,
            cw,
            zmin,
            nz,
            ch,
        }
    }
}

/// The rows of the pair list of grains `0..n` found by `team`'s parts, each its range
/// of grains i (even), into its own lists (`part_rows`); then each copies its lists
/// to their place in `new_pairs`, `new_springs`: the list [`Cells::rows`] makes on one
/// thread.
fn rows_on_team(
    team: &Team,
    cells: &Cells<'_>,
    n: usize,
    part_rows: &mut Vec<PartRows>,
    new_pairs: &mut Vec<[u32; 2]>,
    new_springs: &mut Vec<Vec3>,
) {
    let t = team.parts();
    part_rows.resize_with(t, Default::default);
    let outs: Vec<Mutex<&mut PartRows>> = part_rows.iter_mut().map(Mutex::new).collect();
    team.run(t, &|k| {
        let mut out = outs[k].lock().unwrap_or_else(|e| e.into_inner());
        let PartRows {
            row,
            pairs,
            springs,
        } = &mut **out;
        pairs.clear();
        springs.clear();
        cells.rows(n * k / t..n * (k + 1) / t, row, pairs, springs);
    });
    drop(outs);
    let total = part_rows.iter().map(|o| o.pairs.len()).sum();
    new_pairs.resize(total, [0, 0]);
    new_springs.resize(total, Vec3::ZERO);
    let mut pairs_rest = &mut new_pairs[..];
    let mut springs_rest = &mut new_springs[..];
    let mut jobs = Vec::with_capacity(t);
    for o in part_rows.iter() {
        let (p, rest) = std::mem::take(&mut pairs_rest).split_at_mut(o.pairs.len());
        pairs_rest = rest;
        let (s, rest) = std::mem::take(&mut springs_rest).split_at_mut(o.pairs.len());
        springs_rest = rest;
        jobs.push(Mutex::new((p, s, o)));
    }
    team.run(t, &|k| {
        let mut job = jobs[k].lock().unwrap_or_else(|e| e.into_inner());
        let (p, s, o) = &mut *job;
        p.copy_from_slice(&o.pairs);
        s.copy_from_slice(&o.springs);
    });
}

/// What the rows of the pair list are found from: the cells, the grains and the old
/// list (for its springs).
struct Cells<'a> {
    nx: usize,
    nz: usize,
    periodic: Option<Real>,
    skin: Real,
    cell_of: &'a [u32],
    cell_start: &'a [u32],
    cell_items: &'a [u32],
    pos: &'a [Vec3],
    radius: &'a [Real],
    old_pairs: &'a [[u32; 2]],
    old_springs: &'a [Vec3],
}

/// One thread's rows of a build on several: its scratch row, its pairs and springs.
#[derive(Clone, Debug, Default)]
struct PartRows {
    row: Vec<u32>,
    pairs: Vec<[u32; 2]>,
    springs: Vec<Vec3>,
}

impl Cells<'_> {
    /// Appends to `pairs` the pairs (i, j), i < j, of grains i in `grains`, sorted, and
    /// to `springs` their springs from the old list (zero for a new pair).
    fn rows(
        &self,
        grains: std::ops::Range<usize>,
        row: &mut Vec<u32>,
        pairs: &mut Vec<[u32; 2]>,
        springs: &mut Vec<Vec3>,
    ) {
        let (nx, nz, periodic, pos, radius) =
            (self.nx, self.nz, self.periodic, self.pos, self.radius);
        let from = pairs.len();
        for i in grains.clone() {
            let c = self.cell_of[i] as usize;
            let (cx, cz) = (c % nx, c / nx);
            row.clear();
            for dz in -1i64..=1 {
                let z = cz as i64 + dz;
                if z < 0 || z >= nz as i64 {
                    continue;
                }
                for dx in -1i64..=1 {
                    if nx == 1 && dx != 0 {
                        continue;
                    }
                    let mut x = cx as i64 + dx;
                    if periodic.is_some() {
                        x = wrap_cell(x, nx);
                    } else if x < 0 || x >= nx as i64 {
                        continue;
                    }
                    let cell = z as usize * nx + x as usize;
                    let items = &self.cell_items
                        [self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize];
                    for &j in items {
                        if (j as usize) <= i {
                            continue;
                        }
                        let j = j as usize;
                        let mut d = pos[i] - pos[j];
                        d.x = wrap_dx(d.x, periodic);
                        let lim = radius[i] + radius[j] + self.skin;
                        if d.length_squared() < lim * lim {
                            row.push(j as u32);
                        }
                    }
                }
            }
            row.sort_unstable();
            for &j in row.iter() {
                pairs.push([i as u32, j]);
            }
        }

        // Merge springs from the old list (both lists sorted by (i, j)).
        let old = self.old_pairs;
        let mut k = old.partition_point(|p| (p[0] as usize) < grains.start);
        for p in &pairs[from..] {
            while k < old.len() && old[k] < *p {
                k += 1;
            }
            let s = if k < old.len() && old[k] == *p {
                self.old_springs[k]
            } else {
                Vec3::ZERO
            };
            springs.push(s);
        }
    }
}

/// The largest j − i over `pairs` (0 for none).
fn span(pairs: &[[u32; 2]]) -> usize {
    pairs
        .iter()
        .fold(0, |m, &[i, j]| m.max(j.saturating_sub(i))) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(pos: &[Vec3], r: Real, skin: Real, periodic: Option<Real>) -> Vec<[u32; 2]> {
        let mut out = vec![];
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let mut d = pos[i] - pos[j];
                d.x = wrap_dx(d.x, periodic);
                if d.length() < 2.0 * r + skin {
                    out.push([i as u32, j as u32]);
                }
            }
        }
        out
    }

    #[test]
    fn cell_list_finds_exactly_the_brute_force_pairs() {
        let mut rng = crate::rng::Stream::new(3);
        for periodic in [Some(0.02), None] {
            let pos: Vec<Vec3> = (0..800)
                .map(|_| {
                    Vec3::new(
                        rng.range(-0.01..0.01),
                        rng.range(-5e-5..5e-5),
                        rng.range(0.0..0.03),
                    )
                })
                .collect();
            let radius = vec![5e-4; pos.len()];
            let mut nb = Neighbours::new(2e-4);
            nb.build(&pos, &radius, periodic);
            assert_eq!(nb.pairs, brute(&pos, 5e-4, 2e-4, periodic), "{periodic:?}");
            // Springs on some pairs; moved grains; rebuilt on one thread and on several:
            // the same list and the same springs carried over.
            for (k, s) in nb.springs.iter_mut().enumerate() {
                *s = Vec3::splat(k as Real);
            }
            let moved: Vec<Vec3> = pos
                .iter()
                .map(|p| *p + Vec3::new(1e-4, 0.0, -5e-5))
                .collect();
            let mut one = nb.clone();
            one.build(&moved, &radius, periodic);
            assert!(one.springs.iter().any(|s| *s != Vec3::ZERO));
            for threads in [2, 3] {
                let team = Team::with_parts(threads, threads).unwrap();
                let mut many = nb.clone();
                many.build_on(&moved, &radius, periodic, Some(&team));
                assert_eq!((&many.pairs, &many.springs), (&one.pairs, &one.springs));
                assert_eq!(many.span, one.span);
            }
        }
    }
}
