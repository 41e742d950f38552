//! The clogging protocol (SPEC §9, issue #41): avalanche statistics from one run.
//!
//! ```text
//!   Discharging ──Clogged──▶ Clogged ──Unclogged──▶ Discharging ─ … ─TimedOut──▶ done
//!                               └──────Finished (the target avalanche)──▶ done
//! ```
//!
//! A **clog** is the jam test of SPEC §6.6 met during the flow: the count of grains that
//! have left stood still over a jam interval with the kinetic energy below the
//! threshold. Its **avalanche** is the grains that left since the flow last (re)started
//! (the opening or the unclog before). At a clog the arch is found
//! ([`super::arch::find_arch`]) and recorded, and then the **unclog** takes it away.
//!
//! **Unclog (choice)**: the arch's grains are *removed from the arch* — moved to the top
//! of the column like the grains that left (below), at rest. Removal always breaks the
//! arch, needs no strength to tune (a kick of the arch's grains would: too weak and the
//! arch stands, too strong and the grains above are thrown up, which would disturb
//! the flow that follows) and touches no grain but the arch's, so the flow resumes as
//! the grains above fall into the gap, the same perturbation at every clog. Where no
//! arch is found, the lowest grain over the opening is taken instead (recorded as a
//! clog without an arch).
//!
//! **Recirculation (choice)**: grains are not deleted below the outlet; every record
//! interval, each grain whose centre is `removal_depth` below the lip is moved, at rest,
//! onto the column: in id order, each at y = 0 and a uniform random x across the cell
//! (the hopper's walls kept a radius away), one diameter above the highest grain within
//! a diameter of that x and never below a steep hopper's inclined wall there (where the
//! column does not reach up it), so that it overlaps nothing, lands from about a diameter (a
//! batch placed above the column's highest grain would stack up on the grains still
//! falling and rain from ever higher: measured, that raised W by 17%), and the head
//! stays within a few d of its start. The x are drawn from a ChaCha8 stream of its own, seeded from the pour's
//! seed ([`reinsertion_seed`]), so no other stream moves and the run is a pure
//! function of its protocol.

use super::arch::{find_arch, Arch};
use super::exits::{ExitSampler, Exits};
use super::{emit, Phase, Recorder, Stops, Transition};
use crate::engine::geometry::periodic::wrap_dx;
use crate::engine::geometry::{Cell, Container};
use crate::engine::scene::Scene;
use crate::math::{Real, Vec3};
use crate::rng::Stream;
use serde::{Deserialize, Serialize};

/// What the clogging protocol aims for; the time cap is the protocol's
/// `discharge_time_max`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Clogging {
    /// The run ends (finished) at the clog that closes this many avalanches.
    pub avalanches: u32,
    /// Look for grains crossing the lip every this many seconds and record their
    /// velocities ([`super::exits`]). In the key only where set, so every key made
    /// before it existed is unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit_sample: Option<Real>,
}

/// One avalanche and the clog that ended it. Times are seconds since the opening.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Avalanche {
    /// Its size s: grains that left (crossed the lip) between the flow's start and the
    /// clog.
    pub size: u32,
    /// When the flow started: the opening, or the unclog before.
    pub start: Real,
    /// The count at which the last of its grains had left (the start when none did).
    pub last_exit: Real,
    /// Its duration, `last_exit − start`: the time between the clogs, less the jam
    /// interval it took to see the clog (the counts resolve it to a record interval).
    pub duration: Real,
    /// When the clog was seen (the jam test met): the arch is of this moment.
    pub clogged_at: Real,
    /// The kinetic energy then (J), below the threshold.
    pub kinetic_energy: Real,
    /// The arch, where one spans the outlet.
    pub arch: Option<Arch>,
}

/// What a clogging run records beside the remaining count.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClogReport {
    /// Grains that have left (crossed the lip) since the opening, at every count of
    /// the remaining grains (the same times).
    pub departed: Vec<u32>,
    /// Grains moved back above the column after leaving.
    pub reinserted: u64,
    /// Every avalanche closed by a clog, in order.
    pub avalanches: Vec<Avalanche>,
    /// The avalanche still flowing when the run ended (censored: its size is a lower
    /// bound): grains since the last start, and that start.
    pub open_size: u32,
    /// When the open avalanche started (s).
    pub open_start: Real,
    /// The grains' velocities as they crossed the lip, where
    /// [`Clogging::exit_sample`] is set (absent from the record otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exits: Option<Exits>,
}

impl ClogReport {
    /// The flow rate between clogs (grains/s): the grains of every avalanche, the open
    /// one too, over their durations (the open one's from its start to `end`, s).
    /// None without any flowing time.
    pub fn flow_rate(&self, end: Real) -> Option<Real> {
        let grains: u64 =
            self.avalanches.iter().map(|a| a.size as u64).sum::<u64>() + self.open_size as u64;
        let time: Real =
            self.avalanches.iter().map(|a| a.duration).sum::<Real>() + (end - self.open_start);
        (time > 0.0).then(|| grains as Real / time)
    }
}

/// The seed of the reinsertion's stream: the first 8 bytes (little-endian) of
/// SHA-256("silo-reinsert-v1" ‖ seed), seed little-endian.
pub fn reinsertion_seed(seed: u64) -> u64 {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(b"silo-reinsert-v1");
    h.update(seed.to_le_bytes());
    let b = h.finalize();
    u64::from_le_bytes(b[..8].try_into().expect("8 bytes"))
}

/// The state of a clogging run between counts.
pub(super) struct Clogger<'a> {
    cell: &'a Cell,
    /// The avalanche target.
    target: u32,
    rng: Stream,
    /// Grains are moved back once their centre is below this (m).
    below: Real,
    /// Grain diameter (m).
    d: Real,
    /// The count index at which the flow last started.
    start_k: usize,
    /// The time of every count (s since the opening).
    times: Vec<Real>,
    /// The look at the grains crossing the lip, where asked for.
    exits: Option<ExitSampler>,
    /// The record being built.
    pub(super) report: ClogReport,
}

impl<'a> Clogger<'a> {
    /// A clogging run in `cell` aiming at `c`, grains of diameter `d` moved back from
    /// `removal_depth` below the lip, the stream from `seed`.
    pub(super) fn new(
        c: Clogging,
        cell: &'a Cell,
        d: Real,
        removal_depth: Real,
        seed: u64,
    ) -> Self {
        Clogger {
            cell,
            target: c.avalanches,
            rng: Stream::new(reinsertion_seed(seed)),
            below: cell.lip_z() - removal_depth,
            d,
            start_k: 0,
            times: vec![],
            exits: None,
            report: ClogReport::default(),
        }
    }

    /// Starts the look at the exits, where asked for (`every` s, steps of `dt`), from
    /// the grains of `scene` as they are at the opening.
    pub(super) fn open_exits(&mut self, every: Option<Real>, dt: Real, scene: &Scene) {
        self.exits = every.map(|e| ExitSampler::new(e, dt, self.cell, self.d, scene));
    }

    /// Runs `n` steps of `scene`, looking at the exits in between where asked for;
    /// `t` gives the time since the opening of a scene.
    pub(super) fn run_steps(
        &mut self,
        scene: &mut Scene,
        n: u64,
        t: impl Fn(&Scene) -> Real,
    ) -> Result<(), crate::engine::pipeline::StepError> {
        let Some(ex) = self.exits.as_mut() else {
            return scene.run_steps(n);
        };
        let mut done = 0;
        while done < n {
            let k = ex.steps().min(n - done);
            scene.run_steps(k)?;
            done += k;
            ex.look(scene, t(scene));
        }
        Ok(())
    }

    /// The count just taken at `t` (s since the opening), `left` grains above the lip:
    /// where the jam test is met, the avalanche is closed, the clog's frame handed to
    /// the recorders and the run finished at the target or the arch broken; else the
    /// run times out at the cap. Returns the phase after.
    pub(super) fn at_count(
        &mut self,
        phase: Phase,
        stops: &Stops,
        t: Real,
        scene: &mut Scene,
        left: u32,
        recorders: &mut [&mut dyn Recorder],
    ) -> std::io::Result<Phase> {
        self.push(t, self.departed(scene));
        let k = self.counts().len() - 1;
        if self.may_clog(k, stops.per_jam) && stops.still(k, t, |j| self.counts()[j], scene) {
            let phase = phase.next(Transition::Clogged);
            let done = self.clogged(scene);
            let n = self.report.avalanches.len() as u32 - 1;
            emit(scene, t, left, self.cell.lip_z(), Some(n), recorders)?;
            if done {
                return Ok(phase.next(Transition::Finished));
            }
            self.unclog(scene);
            return Ok(phase.next(Transition::Unclogged));
        }
        if t >= stops.pr.discharge_time_max {
            return Ok(phase.next(Transition::TimedOut));
        }
        Ok(phase)
    }

    /// Moves every grain below the removal depth back above the column (see the module
    /// docs) and counts them as reinserted.
    pub(super) fn reinsert(&mut self, scene: &mut Scene) {
        let p = &scene.particles;
        let mut out: Vec<usize> = (0..p.len()).filter(|&i| p.pos[i].z < self.below).collect();
        self.report.reinserted += out.len() as u64;
        out.sort_unstable_by_key(|&i| p.id[i]);
        self.place_on_top(scene, &out);
    }

    /// Moves the grains `slots` (in this order) onto the column, at rest: each at a
    /// uniform random x, one diameter above the highest grain centre within a diameter
    /// of that x (those already moved included; the floor where there is none), and
    /// never below the hopper's wall there ([`Self::above_wall`]), so it overlaps
    /// nothing and falls at most about a diameter.
    fn place_on_top(&mut self, scene: &mut Scene, slots: &[usize]) {
        if slots.is_empty() {
            return;
        }
        let p = &scene.particles;
        let (w, d) = (self.cell.width, self.d);
        let (lo, hi) = match self.cell.container {
            Container::Silo => (-0.5 * w, 0.5 * w),
            Container::Hopper => (-0.5 * w + 0.5 * d, 0.5 * w - 0.5 * d),
        };
        let periodic = scene.periodic_x;
        let mut moves: Vec<(usize, Vec3)> = Vec::with_capacity(slots.len());
        for &i in slots {
            let x = self.rng.uniform(lo, hi);
            let near = |q: Vec3| wrap_dx(q.x - x, periodic).abs() < d;
            let staying = (0..p.len())
                .filter(|j| !slots.contains(j))
                .map(|j| p.pos[j]);
            let top = staying
                .chain(moves.iter().map(|m| m.1))
                .filter(|&q| near(q))
                .map(|q| q.z)
                .fold(self.cell.lip_z().max(0.0), Real::max);
            moves.push((i, Vec3::new(x, 0.0, (top + d).max(self.above_wall(x)))));
        }
        scene.relocate(&moves);
    }

    /// The lowest centre height at which a grain at `x` clears the hopper's inclined
    /// wall there, z = (|x| − D/2) tan α, touching it (−∞ for the silo, whose floor
    /// is the lip). Where the column does not reach up the wall (a steep hopper with
    /// few grains), "a diameter above the highest grain near x, or the floor" would put
    /// the grain inside the wall.
    fn above_wall(&self, x: Real) -> Real {
        match self.cell.container {
            Container::Silo => Real::NEG_INFINITY,
            Container::Hopper => {
                let slope = crate::math::tan(crate::math::radians(self.cell.angle_deg));
                (x.abs() - 0.5 * self.cell.outlet).max(0.0) * slope
                    + 0.5 * self.d * (1.0 + slope * slope).sqrt()
            }
        }
    }

    /// Grains that have left by now: those reinserted and those below the lip.
    pub(super) fn departed(&self, scene: &Scene) -> u32 {
        let lip = self.cell.lip_z();
        let below = scene.particles.pos.iter().filter(|x| x.z <= lip).count();
        (self.report.reinserted + below as u64) as u32
    }

    /// Takes the count of grains that have left by time `t` (s since the opening).
    pub(super) fn push(&mut self, t: Real, departed: u32) {
        self.report.departed.push(departed);
        self.times.push(t);
    }

    /// The counts so far, their index k the remaining count's.
    pub(super) fn counts(&self) -> &[u32] {
        &self.report.departed
    }

    /// Whether a clog may be seen at count `k`: a full jam interval of `per_jam` counts
    /// since the flow last started.
    pub(super) fn may_clog(&self, k: usize, per_jam: usize) -> bool {
        k >= self.start_k + per_jam
    }

    /// Closes the avalanche at the clog seen at the last count, with its arch. Returns
    /// whether the target is reached.
    pub(super) fn clogged(&mut self, scene: &Scene) -> bool {
        let (dep, k0) = (&self.report.departed, self.start_k);
        let k = dep.len() - 1;
        let last = (k0 + 1..=k)
            .rev()
            .find(|&j| dep[j - 1] != dep[j])
            .unwrap_or(k0);
        let (start, last_exit) = (self.times[k0], self.times[last]);
        self.report.avalanches.push(Avalanche {
            size: dep[k] - dep[k0],
            start,
            last_exit,
            duration: last_exit - start,
            clogged_at: self.times[k],
            kinetic_energy: scene.particles.kinetic_energy(),
            arch: find_arch(scene, self.cell),
        });
        // The next avalanche (if any) starts here.
        self.start_k = k;
        self.report.avalanches.len() as u32 >= self.target
    }

    /// The unclog: the last clog's arch grains (or, without an arch, the lowest grain
    /// over the opening) go to the top; the flow restarts from the count of the clog.
    pub(super) fn unclog(&mut self, scene: &mut Scene) {
        let p = &scene.particles;
        let arch = self.report.avalanches.last().and_then(|a| a.arch.as_ref());
        let mut slots: Vec<usize> = match arch {
            Some(a) => (0..p.len()).filter(|&i| a.ids.contains(&p.id[i])).collect(),
            None => {
                let (lip, half) = (self.cell.lip_z(), 0.5 * self.cell.outlet);
                (0..p.len())
                    .filter(|&i| p.pos[i].x.abs() < half && p.pos[i].z > lip)
                    .min_by(|&a, &b| {
                        p.pos[a]
                            .z
                            .total_cmp(&p.pos[b].z)
                            .then(p.id[a].cmp(&p.id[b]))
                    })
                    .into_iter()
                    .collect()
            }
        };
        slots.sort_unstable_by_key(|&i| p.id[i]);
        self.place_on_top(scene, &slots);
    }

    /// The report at the end of the run.
    pub(super) fn finish(mut self) -> ClogReport {
        let (dep, k0) = (&self.report.departed, self.start_k);
        self.report.open_size = dep[dep.len() - 1] - dep[k0];
        self.report.open_start = self.times[k0];
        self.report.exits = self.exits.map(ExitSampler::finish);
        self.report
    }
}
