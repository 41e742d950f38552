//! A realisation as an explicit state machine: pour → settle → open → discharge →
//! finished or jammed (SPEC §6).

use crate::geometry::Cell;
use crate::material::Material;
use crate::math::Real;
use crate::pipeline::StepError;
use crate::pour::pour;
use crate::scene::{Params, Scene};

/// Values that drive one realisation.
#[derive(Clone, Debug, PartialEq)]
pub struct Protocol {
    /// Grains poured.
    pub grains: usize,
    /// Grain diameter d (m).
    pub diameter: Real,
    /// Seed of the pour.
    pub seed: u64,
    /// Time step as a fraction of the Rayleigh time.
    pub dt_fraction: Real,
    /// Settled when the kinetic energy is below this (J) …
    pub settle_energy: Real,
    /// … and the fastest grain is slower than this (m/s) …
    pub settle_speed: Real,
    /// … or after this much settling time (s), whichever comes first.
    pub settle_time_max: Real,
    /// Interval between counts of the remaining grains (s).
    pub record_interval: Real,
    /// Interval of the jam check (s).
    pub jam_interval: Real,
    /// The discharge ends when fewer grains than this remain.
    pub end_count: usize,
    /// Give up the discharge after this much simulated time (s).
    pub discharge_time_max: Real,
    /// Grains are removed this far below the lip (m).
    pub removal_depth: Real,
}

impl Protocol {
    /// SPEC §6 values for `grains` grains of 1 mm.
    pub fn paper(grains: usize, seed: u64) -> Protocol {
        let d = 1e-3;
        Protocol {
            grains,
            diameter: d,
            seed,
            dt_fraction: 0.1,
            settle_energy: 1e-3,
            settle_speed: 1e-3,
            settle_time_max: 2.0,
            record_interval: 0.01,
            jam_interval: 0.05,
            end_count: 1000,
            discharge_time_max: 60.0,
            removal_depth: 5.0 * d,
        }
    }
}

/// The states of a realisation, with the transitions between them.
#[derive(Clone, Debug, PartialEq)]
pub enum Phase {
    /// Grains are falling onto the closed outlet.
    Settling,
    /// The lid has been removed at t = 0; grains are leaving.
    Discharging,
    /// Fewer than `end_count` grains remain.
    Finished,
    /// The count did not change over a jam interval while the kinetic energy was below
    /// the threshold.
    Jammed,
    /// The discharge ran past `discharge_time_max` without finishing or jamming.
    TimedOut,
}

/// What a realisation produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Final phase: `Finished`, `Jammed` or `TimedOut`.
    pub phase: Phase,
    /// Time spent settling (s).
    pub settle_time: Real,
    /// Kinetic energy when the outlet opened (J).
    pub settle_energy: Real,
    /// Largest grain speed when the outlet opened (m/s).
    pub settle_speed: Real,
    /// (t, remaining) every `record_interval` from the opening.
    pub remaining: Vec<(Real, usize)>,
    /// Steps taken in all.
    pub steps: u64,
    /// State hash at the end.
    pub final_hash: String,
}

/// Runs one realisation in `cell` with `material`: pour, settle, open, discharge.
pub fn run_realisation(
    cell: &Cell,
    material: &Material,
    pr: &Protocol,
) -> Result<Outcome, RunError> {
    let grains =
        pour(cell, material, pr.grains, pr.diameter, pr.seed, 0.05).map_err(RunError::Pour)?;
    let params = Params::for_grains(material, pr.diameter, pr.dt_fraction);
    let mut scene = Scene::new(
        grains,
        cell.walls(true),
        cell.periodic_x(),
        *material,
        params,
    );
    let dt = params.dt;
    let steps_per = |t: Real| ((t / dt).round() as u64).max(1);
    let lip = cell.lip_z();

    // Settling: check the criteria every record interval.
    let check = steps_per(pr.record_interval);
    let (mut ke, mut vmax);
    loop {
        scene.run_steps(check)?;
        ke = scene.particles.kinetic_energy();
        vmax = scene.particles.max_speed();
        let settled = ke < pr.settle_energy && vmax < pr.settle_speed;
        if settled || scene.time >= pr.settle_time_max {
            break;
        }
    }
    let settle_time = scene.time;

    // Opened: the lid goes, t restarts at 0, grains are removed below the lip.
    scene.set_walls(cell.walls(false));
    scene.params.remove_below = Some(lip - pr.removal_depth);
    let mut phase = Phase::Discharging;
    let t0 = scene.time;
    let count = |s: &Scene| s.particles.pos.iter().filter(|p| p.z > lip).count();
    let mut remaining = vec![(0.0, count(&scene))];
    let per_jam = (pr.jam_interval / pr.record_interval).round().max(1.0) as usize;
    while phase == Phase::Discharging {
        scene.run_steps(check)?;
        let n = count(&scene);
        let t = scene.time - t0;
        remaining.push((t, n));
        let k = remaining.len() - 1;
        if n < pr.end_count {
            phase = Phase::Finished;
        } else if k % per_jam == 0
            && remaining[k - per_jam].1 == n
            && scene.particles.kinetic_energy() < pr.settle_energy
        {
            phase = Phase::Jammed;
        } else if t >= pr.discharge_time_max {
            phase = Phase::TimedOut;
        }
    }
    Ok(Outcome {
        phase,
        settle_time,
        settle_energy: ke,
        settle_speed: vmax,
        remaining,
        steps: scene.steps,
        final_hash: scene.state_hash(),
    })
}

/// Why a realisation could not be run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The pour could not place the grains.
    #[error("pour failed: {0}")]
    Pour(String),
    /// A step failed.
    #[error(transparent)]
    Step(#[from] StepError),
}
