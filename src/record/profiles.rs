//! Velocity profiles (SPEC §7): mean |v_z| and |v_x| per x bin in horizontal slices.

use super::{Frame, Recorder};
use crate::engine::geometry::Cell;
use crate::engine::scene::Scene;
use crate::math::Real;
use serde::{Deserialize, Serialize};
use std::io;

/// Slice boundaries in grain diameters above z = 0: L1 = [0, 2), L2 = [2, 4), then the
/// layers above 4 d, where profiles of equal effective opening should agree.
pub const SLICES_D: [Real; 6] = [0.0, 2.0, 4.0, 6.0, 8.0, 10.0];

/// Sums over frames of |v_z| and |v_x| and counts of grain centres, per slice and x bin.
/// The means are `sum / count`; summing these over realisations and dividing gives the
/// average over every grain-frame, which is what the paper plots.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profiles {
    /// Bin width (m).
    pub bin_width: Real,
    /// Left edge of the first bin (m).
    pub x0: Real,
    /// Slice edges (m), `SLICES_D` times d.
    pub slices: Vec<Real>,
    /// Frames skipped at the start.
    pub skip: u32,
    /// Frames accumulated.
    pub frames: u32,
    /// Σ|v_z| per slice, per bin (m/s).
    pub sum_vz: Vec<Vec<Real>>,
    /// Σ|v_x| per slice, per bin (m/s).
    pub sum_vx: Vec<Vec<Real>>,
    /// Grain-frames per slice, per bin.
    pub count: Vec<Vec<u64>>,
    /// The part of the discharge the frames come from, as fractions of the grains that
    /// leave before the end count (`frames.profile_window`); absent: every frame after
    /// `skip`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<(Real, Real)>,
    #[serde(skip)]
    seen: u32,
    /// The end count and grain volume the window is measured with, and the count at
    /// the opening (the first frame's).
    #[serde(skip)]
    gate: Option<Gate>,
}

#[derive(Clone, Debug, PartialEq, Default)]
struct Gate {
    end_count: u32,
    grain_volume: Real,
    n0: Option<u32>,
}

impl Profiles {
    /// Profiles over the cell's width, bins of `bin_width`, for grains of diameter `d`,
    /// discarding the first `skip` frames.
    pub fn new(cell: &Cell, d: Real, bin_width: Real, skip: u32) -> Profiles {
        let bins = (cell.width / bin_width).round() as usize;
        let ns = SLICES_D.len() - 1;
        Profiles {
            bin_width,
            x0: -0.5 * bins as Real * bin_width,
            slices: SLICES_D.iter().map(|s| s * d).collect(),
            skip,
            frames: 0,
            sum_vz: vec![vec![0.0; bins]; ns],
            sum_vx: vec![vec![0.0; bins]; ns],
            count: vec![vec![0; bins]; ns],
            window: None,
            seen: 0,
            gate: None,
        }
    }

    /// The same profiles, taking only the frames inside `window` (fractions of the
    /// grains that leave before `end_count`, as [`crate::rate::in_window`]
    /// counts them: the rate fit's test).
    pub fn in_window(mut self, window: (Real, Real), end_count: u32, grain_volume: Real) -> Self {
        self.window = Some(window);
        self.gate = Some(Gate {
            end_count,
            grain_volume,
            n0: None,
        });
        self
    }

    /// Whether frame `f` enters the profiles: past the skipped frames and, with a
    /// window, inside it.
    fn takes(&mut self, f: &Frame) -> bool {
        let past_skip = self.seen >= self.skip;
        match (self.window, self.gate.as_mut()) {
            (Some((lo, hi)), Some(g)) => {
                let n0 = *g.n0.get_or_insert(f.remaining);
                past_skip
                    && crate::rate::in_window(n0, f.remaining, g.end_count, g.grain_volume, lo, hi)
            }
            _ => past_skip,
        }
    }

    /// Accumulates the grains of one scene (in slot order).
    pub fn add(&mut self, scene: &Scene) {
        let p = &scene.particles;
        let bins = self.count[0].len();
        for i in 0..p.len() {
            let x = p.pos[i];
            let Some(s) = self
                .slices
                .windows(2)
                .position(|w| x.z >= w[0] && x.z < w[1])
            else {
                continue;
            };
            let b = ((x.x - self.x0) / self.bin_width).floor();
            if b < 0.0 || b >= bins as Real {
                continue;
            }
            let b = b as usize;
            self.sum_vz[s][b] += p.vel[i].z.abs();
            self.sum_vx[s][b] += p.vel[i].x.abs();
            self.count[s][b] += 1;
        }
        self.frames += 1;
    }
}

impl Recorder for Profiles {
    fn setup(&mut self, _: &Cell, _: &Scene) -> io::Result<()> {
        Ok(())
    }
    fn write(&mut self, f: &Frame) -> io::Result<()> {
        // A clog's frame is a still arch, not a frame of the flow.
        if f.clog.is_some() {
            return Ok(());
        }
        if self.takes(f) {
            self.add(f.scene);
        }
        self.seen += 1;
        Ok(())
    }
    fn finish(&mut self) -> io::Result<()> {
        Ok(())
    }
}
