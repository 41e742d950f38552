//! Velocity profiles averaged over realisations, folded about x = 0.

use super::System;
use crate::math::Real;
use crate::runner::Record;

/// Mean |v_z| and |v_x| per |x| bin and slice, over the grain-frames of up to
/// `max_realisations` finished realisations of one system.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// The system.
    pub system: System,
    /// Realisations averaged.
    pub realisations: usize,
    /// Centres of the |x| bins (m).
    pub x: Vec<Real>,
    /// Slice edges (m).
    pub slices: Vec<Real>,
    /// Mean |v_z| (m/s) per slice, per bin; NaN where no grain passed.
    pub vz: Vec<Vec<Real>>,
    /// Mean |v_x| (m/s) per slice, per bin.
    pub vx: Vec<Vec<Real>>,
}

/// Averages the profiles of the first `max_realisations` finished realisations (in
/// replica order) of `system`, folding bins at ±x together. None without any.
pub fn average(records: &[Record], system: System, max_realisations: usize) -> Option<Profile> {
    let chosen: Vec<&Record> = records
        .iter()
        .filter(|r| {
            System::of(r) == system
                && r.outcome == crate::protocol::Outcome::Finished
                && r.profiles.is_some()
        })
        .take(max_realisations)
        .collect();
    let first = chosen.first()?.profiles.as_ref()?;
    let bins = first.count[0].len();
    let half = bins / 2;
    let ns = first.slices.len() - 1;
    let mut sz = vec![vec![0.0; half]; ns];
    let mut sx = vec![vec![0.0; half]; ns];
    let mut n = vec![vec![0u64; half]; ns];
    for r in &chosen {
        let p = r.profiles.as_ref()?;
        for s in 0..ns {
            for b in 0..bins {
                // Bin b covers [x0 + b w, x0 + (b+1) w) with x0 = −bins w / 2: fold to |x|.
                let f = if b >= half { b - half } else { half - 1 - b };
                sz[s][f] += p.sum_vz[s][b];
                sx[s][f] += p.sum_vx[s][b];
                n[s][f] += p.count[s][b];
            }
        }
    }
    let mean = |sum: &Vec<Vec<Real>>| -> Vec<Vec<Real>> {
        (0..ns)
            .map(|s| {
                (0..half)
                    .map(|b| {
                        if n[s][b] > 0 {
                            sum[s][b] / n[s][b] as Real
                        } else {
                            Real::NAN
                        }
                    })
                    .collect()
            })
            .collect()
    };
    Some(Profile {
        system,
        realisations: chosen.len(),
        x: (0..half)
            .map(|b| (b as Real + 0.5) * first.bin_width)
            .collect(),
        slices: first.slices.clone(),
        vz: mean(&sz),
        vx: mean(&sx),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::geometry::{Cell, Container};
    use crate::engine::material::Material;
    use crate::engine::particles::Particles;
    use crate::engine::scene::{Params, Scene};
    use crate::math::Vec3;
    use crate::record::Profiles;

    #[test]
    fn binning_gives_a_known_profile() {
        // Grains placed in L1 with |v_z| = 0.1 + |x| and |v_x| = 2|x| (x in m·1000): the
        // folded means return exactly those values at every bin centre.
        let cell = Cell::paper(Container::Silo, 5.5, 0.0).unwrap();
        let d = 1e-3;
        let m = Material::PAPER;
        let mut p = Particles::new();
        for b in 0..120 {
            let x = -0.03 + (b as Real + 0.5) * 0.5e-3;
            p.push(Vec3::new(x, 0.0, 1e-3), 5e-4, m.sphere_mass(5e-4));
            p.vel[b] = Vec3::new(2.0 * x.abs() * 1e3, 0.0, -(0.1 + x.abs() * 1e3));
        }
        let scene = Scene::new(
            p,
            cell.walls(false),
            cell.periodic_x(),
            m,
            Params::for_grains(&m, d, 0.1),
        );
        let mut prof = Profiles::new(&cell, d, 0.5 * d, 0);
        prof.add(&scene);
        prof.add(&scene);
        let rec: Record = serde_json::from_value(serde_json::json!({
            "format": "t", "engine_version": "t", "spec_sha256": "t", "container": "silo", "outlet_d": 5.5, "angle_deg": 0.0, "replica": 0, "seed": 0,
            "grains": 120, "grain_volume": 1.0, "end_count": 0, "dt": 1.0, "outcome": "finished",
            "error": null, "settling": null, "steps": 0, "grain_steps": 0, "discharge_time": 0.0,
            "remaining": [], "rate": null, "profiles": prof, "frames": 2, "frames_sha256": null,
            "final_state_hash": null, "trajectory": null
        }))
        .unwrap();
        let avg = average(&[rec], System::of_parts(Container::Silo, 5.5, 0.0), 10).unwrap();
        assert_eq!(avg.x.len(), 60);
        for (b, &x) in avg.x.iter().enumerate() {
            let vz = avg.vz[0][b];
            assert!((vz - (0.1 + x * 1e3)).abs() < 1e-12, "bin {b}: {vz}");
            assert!((avg.vx[0][b] - 2.0 * x * 1e3).abs() < 1e-12);
            assert!(avg.vz[1][b].is_nan(), "nothing in L2");
        }
    }
}
