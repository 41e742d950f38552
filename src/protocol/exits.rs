//! Exit velocities (SPEC §9, issue #41): each grain's velocity as it crosses the lip
//! plane, for the opening projected along the exiting grains' velocity (Thomas &
//! Durian, PRL 114, 178001, 2015).
//!
//! With [`super::Clogging::exit_sample`] set, the clogging protocol looks at the grains
//! every `exit_sample` seconds (a whole number of steps, at least one) while it runs: a
//! grain whose centre is at or below the lip now and was above it at the last look has
//! crossed since. Below the lip nothing holds it (the floor's underside is the lip
//! plane, SPEC §5; only the lip's edge, within a radius, and other falling grains could
//! touch it), so its crossing is reconstructed for free flight under gravity g:
//! v_x unchanged, v_z,c = −√(v_z² − 2g(z_lip − z)), and x_c = x − v_x τ with
//! τ = (v_z − v_z,c)/(−g) the time since the crossing. At a look every 0.5 ms a grain
//! has fallen well under a tenth of a diameter, so the reconstruction is a small
//! correction (gravity adds at most 5 mm/s to v_z in that time).
//!
//! The record bins the crossings by |x_c| in bins of a quarter diameter from the
//! outlet's centre out to D/2 − R, as far as a centre can cross without overlapping
//! the lip's edge (the last bin takes any beyond), and keeps, per block of
//! [`BLOCK`] seconds since the opening and per bin, the count and the sums of the
//! inward velocity u = −sign(x_c) v_x, the downward velocity w = −v_z,c and
//! cos θ = w/√(u² + w²), θ the angle from the vertical in the x–z plane. The blocks
//! are what the analysis resamples for its intervals (`analysis::clogging::exits`).
//!
//! The look changes nothing: a run is split into more `run_steps` calls, which give
//! the same bits ([`crate::engine::scene::Scene::run_steps`]), and the grains are only
//! read (tested in `tests/clogging.rs`).

use crate::engine::geometry::Cell;
use crate::engine::scene::Scene;
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// Length of a block of the record (s since the opening).
pub const BLOCK: Real = 1.0;
/// Width of an |x| bin, in grain diameters.
pub const BIN_D: Real = 0.25;

/// One block's crossings, per |x| bin.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExitBlock {
    /// Grains that crossed the lip plane, per bin.
    pub count: Vec<u32>,
    /// Σ u, the inward velocity −sign(x_c) v_x at the crossing (m/s), per bin.
    pub inward: Vec<Real>,
    /// Σ w, the downward velocity −v_z at the crossing (m/s), per bin.
    pub downward: Vec<Real>,
    /// Σ cos θ = w/√(u² + w²), per bin.
    pub cos: Vec<Real>,
}

impl ExitBlock {
    fn empty(bins: usize) -> ExitBlock {
        ExitBlock {
            count: vec![0; bins],
            inward: vec![0.0; bins],
            downward: vec![0.0; bins],
            cos: vec![0.0; bins],
        }
    }
}

/// The exit velocities of a run (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Exits {
    /// Width of an |x| bin (m); bin b holds |x_c| in [b, b + 1) × this.
    pub bin: Real,
    /// Length of a block (s).
    pub block: Real,
    /// Block k holds the crossings seen in [k, k + 1) × `block` since the opening.
    pub blocks: Vec<ExitBlock>,
}

/// One grain's crossing of the lip plane, reconstructed for free flight: (x_c, v_x,
/// v_z,c) from its centre height `z` and velocity (`vx`, `vz`) now, below the lip at
/// `lip`, and its `x` now, under gravity `g` (m/s², positive).
pub fn crossing(x: Real, z: Real, vx: Real, vz: Real, lip: Real, g: Real) -> (Real, Real, Real) {
    let fall = (lip - z).max(0.0);
    let vzc = -(vz * vz - 2.0 * g * fall).max(0.0).sqrt();
    // v_z = v_z,c − g τ.
    let tau = if g > 0.0 {
        ((vzc - vz) / g).max(0.0)
    } else {
        0.0
    };
    (x - vx * tau, vx, vzc)
}

/// The look at the crossings during a run.
pub(super) struct ExitSampler {
    /// Steps between looks.
    steps: u64,
    /// Whether each grain (by id) was above the lip at the last look.
    above: Vec<bool>,
    lip: Real,
    g: Real,
    bins: usize,
    exits: Exits,
}

impl ExitSampler {
    /// A look every `every` s (steps of `dt`) at the grains of `scene` in `cell`, of
    /// diameter `d`, starting from their places now.
    pub(super) fn new(every: Real, dt: Real, cell: &Cell, d: Real, scene: &Scene) -> Self {
        let p = &scene.particles;
        let ids = p.id.iter().map(|&i| i as usize + 1).max().unwrap_or(0);
        let bin = BIN_D * d;
        let mut s = ExitSampler {
            steps: ((every / dt).round() as u64).max(1),
            above: vec![false; ids],
            lip: cell.lip_z(),
            g: -scene.params.gravity.z,
            bins: (((0.5 * cell.outlet - 0.5 * d) / bin).ceil() as usize).max(1),
            exits: Exits {
                bin,
                block: BLOCK,
                blocks: vec![],
            },
        };
        s.mark(scene);
        s
    }

    /// Steps between looks.
    pub(super) fn steps(&self) -> u64 {
        self.steps
    }

    fn mark(&mut self, scene: &Scene) {
        let p = &scene.particles;
        for (i, &id) in p.id.iter().enumerate() {
            self.above[id as usize] = p.pos[i].z > self.lip;
        }
    }

    /// The look at `t` (s since the opening): every grain that crossed since the last.
    pub(super) fn look(&mut self, scene: &Scene, t: Real) {
        let p = &scene.particles;
        let k = (t / BLOCK).floor().max(0.0) as usize;
        for i in 0..p.len() {
            let (q, v) = (p.pos[i], p.vel[i]);
            if q.z > self.lip || !self.above[p.id[i] as usize] {
                continue;
            }
            while self.exits.blocks.len() <= k {
                self.exits.blocks.push(ExitBlock::empty(self.bins));
            }
            let (xc, vx, vzc) = crossing(q.x, q.z, v.x, v.z, self.lip, self.g);
            let b = ((xc.abs() / self.exits.bin) as usize).min(self.bins - 1);
            let (u, w) = (-xc.signum() * vx, -vzc);
            let speed = (u * u + w * w).sqrt();
            let blk = &mut self.exits.blocks[k];
            blk.count[b] += 1;
            blk.inward[b] += u;
            blk.downward[b] += w;
            blk.cos[b] += if speed > 0.0 { w / speed } else { 1.0 };
        }
        self.mark(scene);
    }

    /// The record.
    pub(super) fn finish(self) -> Exits {
        self.exits
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grain that crossed the lip at x₀ with (v_x, v_z,c) and fell freely for τ is
    /// put back at its crossing exactly.
    #[test]
    fn a_free_fall_is_undone() {
        let (g, lip) = (9.81, -0.2e-3);
        for &(x0, vx, vz0, tau) in &[
            (1e-3, -0.05, -0.1, 4e-4),
            (-2e-3, 0.08, -0.02, 5e-4),
            (0.0, 0.0, 0.0, 1e-4),
        ] {
            let x = x0 + vx * tau;
            let z = lip + vz0 * tau - 0.5 * g * tau * tau;
            let vz = vz0 - g * tau;
            let (xc, vxc, vzc) = crossing(x, z, vx, vz, lip, g);
            assert!((xc - x0).abs() < 1e-12, "{xc} {x0}");
            assert_eq!(vxc, vx);
            assert!((vzc - vz0).abs() < 1e-9, "{vzc} {vz0}");
        }
    }
}
