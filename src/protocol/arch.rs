//! The arch of a clog (SPEC §9): the chain of touching grains that spans the outlet and
//! carries the load above it, found in the quasi-2D x–z plane of the cell.
//!
//! **(choice)** The arch is the *lowest* chain of touching grains from a grain that
//! touches a wall left of the outlet's centre to one that touches a wall right of it:
//! a shortest path in the contact graph of the grains near the outlet, each grain
//! weighing its height above the lip plus one diameter (so a lower chain wins and a
//! chain of fewer grains wins among equally low ones; ties go to the lower id). The
//! plates (contact normal along y) do not count as supports. A grain *touches* a grain
//! or a wall when they overlap or lie within [`TOUCH`] of each other (a static arch's
//! overlaps are well under a micrometre at these loads).
//!
//! Angles, after Lozano et al. (PRL 109, 068001, 2012): for each arch grain, φ is the
//! angle at its centre between the directions to its left and right neighbours in the
//! arch, measured on the outlet's side (below the arch), in the x–z plane; an end
//! grain's neighbour on its wall side is its contact point with that wall. A straight
//! horizontal arch has φ = 180° everywhere; a dome bulging upward has φ < 180° at its
//! grains; a grain with φ > 180° is a *defect* (the arch bends the wrong way there).
//! Lozano et al. found that the largest angle φ_max sets how easily an arch breaks (a
//! vibrated arch fails at its defects, first at the largest φ): the record keeps every
//! φ, φ_max and the count of defects.

use crate::engine::geometry::Cell;
use crate::engine::scene::Scene;
use crate::math::{atan2, Real, Vec3};
use serde::{Deserialize, Serialize};

/// Grains, or a grain and a wall, closer than this fraction of a diameter touch.
pub const TOUCH: Real = 0.01;

/// The arch of one clog, its grains from left to right.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arch {
    /// Its grains' ids, left to right.
    pub ids: Vec<u32>,
    /// Their centres (m), [x, y, z], in the same order.
    pub positions: Vec<[Real; 3]>,
    /// φ at each grain (degrees), in the same order (see the module docs).
    pub angles_deg: Vec<Real>,
    /// The largest φ (degrees): Lozano et al.'s measure of how easily it breaks.
    pub max_angle_deg: Real,
    /// Grains with φ > 180°.
    pub defects: u32,
}

impl Arch {
    /// Number of grains in the arch.
    pub fn grains(&self) -> usize {
        self.ids.len()
    }
}

/// A grain's support: the contact point (x, z) of its wall contact on one side.
type Support = Option<[Real; 2]>;

/// The arch over the outlet of `cell` in `scene`, if one spans it (see the module
/// docs): grains within D/2 + 3 d of the axis and below D + 3 d above the lip are
/// looked at.
pub fn find_arch(scene: &Scene, cell: &Cell) -> Option<Arch> {
    let p = &scene.particles;
    let d = 2.0 * p.radius.iter().copied().fold(0.0, Real::max);
    let (lip, half) = (cell.lip_z(), 0.5 * cell.outlet);
    let mut near: Vec<usize> = (0..p.len())
        .filter(|&i| p.pos[i].x.abs() < half + 3.0 * d && p.pos[i].z < lip + 2.0 * half + 3.0 * d)
        .collect();
    near.sort_unstable_by_key(|&i| p.id[i]);
    let supports: Vec<(Support, Support)> = near.iter().map(|&i| supports(scene, i, d)).collect();
    let path = lowest_chain(scene, &near, &supports, lip, d)?;
    let left = supports[path[0]].0?;
    let right = supports[*path.last()?].1?;
    let xz = |k: usize| {
        let x = p.pos[near[path[k]]];
        [x.x, x.z]
    };
    let angles_deg: Vec<Real> = (0..path.len())
        .map(|k| {
            let a = if k == 0 { left } else { xz(k - 1) };
            let b = if k + 1 == path.len() {
                right
            } else {
                xz(k + 1)
            };
            lower_angle_deg(xz(k), a, b)
        })
        .collect();
    Some(Arch {
        ids: path.iter().map(|&k| p.id[near[k]]).collect(),
        positions: path.iter().map(|&k| p.pos[near[k]].to_array()).collect(),
        max_angle_deg: angles_deg
            .iter()
            .copied()
            .fold(Real::NEG_INFINITY, Real::max),
        defects: angles_deg.iter().filter(|&&a| a > 180.0).count() as u32,
        angles_deg,
    })
}

/// The angle (degrees, in [0, 360)) at `c` from the direction to `left` to the direction
/// to `right`, swept through the side below: (θ_right − θ_left) mod 360°, θ measured
/// anticlockwise from +x in the x–z plane.
///
/// ```
/// use silo::protocol::arch::lower_angle_deg;
/// assert_eq!(lower_angle_deg([0.0, 0.0], [-1.0, 0.0], [1.0, 0.0]), 180.0);
/// // A dome's apex (neighbours below it): under 180°; a dip: over.
/// assert!(lower_angle_deg([0.0, 0.0], [-1.0, -0.5], [1.0, -0.5]) < 180.0);
/// assert!(lower_angle_deg([0.0, 0.0], [-1.0, 0.5], [1.0, 0.5]) > 180.0);
/// ```
pub fn lower_angle_deg(c: [Real; 2], left: [Real; 2], right: [Real; 2]) -> Real {
    let theta = |q: [Real; 2]| atan2(q[1] - c[1], q[0] - c[0]);
    let deg = (theta(right) - theta(left)).to_degrees();
    if deg < 0.0 {
        deg + 360.0
    } else {
        deg
    }
}

/// The contact points (x, z) of grain `i`'s wall contacts left and right of the axis
/// (the one of largest overlap on each side; plates left out), within [`TOUCH`]·d.
fn supports(scene: &Scene, i: usize, d: Real) -> (Support, Support) {
    let (x, r) = (scene.particles.pos[i], scene.particles.radius[i]);
    let (mut left, mut right): ((Real, Support), (Real, Support)) = ((0.0, None), (0.0, None));
    let grown = r + TOUCH * d;
    for wall in &scene.walls {
        let Some(c) = wall.contact(x, grown) else {
            continue;
        };
        if c.normal.y.abs() > 0.5 {
            continue;
        }
        let at: Vec3 = x - r * c.normal;
        let side = if at.x < 0.0 { &mut left } else { &mut right };
        if side.1.is_none() || c.overlap > side.0 {
            *side = (c.overlap, Some([at.x, at.z]));
        }
    }
    (left.1, right.1)
}

/// The lowest chain (indices into `near`) from a grain with a left support to one with
/// a right support, by Dijkstra's algorithm over the touching pairs of `near` (a few
/// dozen grains: the quadratic form), ties to the lower index (`near` is in id order).
fn lowest_chain(
    scene: &Scene,
    near: &[usize],
    supports: &[(Support, Support)],
    lip: Real,
    d: Real,
) -> Option<Vec<usize>> {
    let p = &scene.particles;
    let n = near.len();
    let weight = |k: usize| (p.pos[near[k]].z - lip + d).max(0.1 * d);
    let touch = |a: usize, b: usize| {
        let (i, j) = (near[a], near[b]);
        (p.pos[i] - p.pos[j]).length() < p.radius[i] + p.radius[j] + TOUCH * d
    };
    let mut cost = vec![Real::INFINITY; n];
    let mut from = vec![usize::MAX; n];
    let mut done = vec![false; n];
    for k in 0..n {
        if supports[k].0.is_some() {
            cost[k] = weight(k);
        }
    }
    loop {
        let next = (0..n)
            .filter(|&k| !done[k] && cost[k].is_finite())
            .min_by(|&a, &b| cost[a].total_cmp(&cost[b]).then(a.cmp(&b)))?;
        done[next] = true;
        if supports[next].1.is_some() {
            let mut path = vec![next];
            while from[*path.last()?] != usize::MAX {
                path.push(from[*path.last()?]);
            }
            path.reverse();
            return Some(path);
        }
        for k in 0..n {
            if !done[k] && touch(next, k) && cost[next] + weight(k) < cost[k] {
                cost[k] = cost[next] + weight(k);
                from[k] = next;
            }
        }
    }
}
