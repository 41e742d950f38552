//! A realisation as an explicit state machine (SPEC §6):
//!
//! ```text
//!   Settling ──Settled──▶ Discharging ──Finished──▶ done
//!                              │ └─────Jammed────▶ done
//!                              └───────TimedOut──▶ done
//! ```
//!
//! Settling starts from the seeded pour with the lid closed. The criteria are tested
//! only once the pour has landed (SPEC §6.2): once the kinetic energy, after its peak,
//! has fallen below a tenth of that peak ([`LANDED_FRACTION`]); grains placed at rest
//! meet the energy criterion before they fall. `Settled` fires when, after landing,
//! the kinetic energy is below its threshold and the 99th percentile of grain speeds
//! ([`SETTLE_QUANTILE`]) is below `settle_speed` (a settled bed meets it; the single
//! fastest rattler need not), or when `settle_time_max` has passed; the lid is then
//! removed and t = 0. During the discharge the remaining count (centres above the lip) is taken
//! every `record_interval`, frames go to the recorders every frame interval, and the
//! jam check runs every `jam_interval` once the first grains could have reached the
//! lip (see `jam_from` in [`run_realisation`]).
//!
//! With [`Protocol::clogging`] the discharge is the clogging protocol of [`clog`]
//! instead: a clog is the jam test met, its arch is recorded and broken, and the flow
//! goes on, with the grains that left put back on top of the column:
//!
//! ```text
//!   Discharging ──Clogged──▶ Clogged ──Unclogged──▶ Discharging
//!        │                      └─────Finished (the target avalanche)──▶ done
//!        └───────TimedOut──▶ done
//! ```

use crate::engine::geometry::Cell;
use crate::engine::material::Material;
use crate::engine::pipeline::StepError;
use crate::engine::scene::{Params, Scene};
use crate::math::Real;
use crate::pour::pour;
use serde::{Deserialize, Serialize};

pub mod arch;
pub mod clog;
pub mod exits;

pub use clog::{Avalanche, ClogReport, Clogging};

/// Values that drive one realisation. Serialised whole into a realisation's key
/// ([`crate::record::spec_sha256`]): a field added here changes every key.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    /// Grains poured.
    pub grains: usize,
    /// Grain diameter d (m).
    pub diameter: Real,
    /// Seed of the pour.
    pub seed: u64,
    /// Time step as a fraction of the Rayleigh time.
    pub dt_fraction: Real,
    /// Neighbour-list skin (m).
    pub skin: Real,
    /// Overlap guard (m).
    pub max_overlap: Real,
    /// Kinetic-energy threshold of settling and jamming (J).
    pub settle_energy: Real,
    /// Settled also needs the 99th-percentile grain speed below this (m/s) …
    pub settle_speed: Real,
    /// … unless this much settling time has passed (s).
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
    /// Whether the discharge stops once the rate window has closed (see
    /// [`crate::rate::past_window`]) instead of at the end count. In the key
    /// only where set, so every key made before it existed is unchanged.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stop_at_window: bool,
    /// The clogging protocol ([`clog`]) instead of one discharge to the end count: its
    /// time cap is `discharge_time_max`. In the key only where set, so every key made
    /// before it existed is unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clogging: Option<Clogging>,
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
            skin: 0.2 * d,
            max_overlap: 0.05 * d,
            settle_energy: 1e-3,
            settle_speed: 1e-3,
            settle_time_max: 2.0,
            record_interval: 0.01,
            jam_interval: 0.05,
            end_count: 1000,
            discharge_time_max: 60.0,
            removal_depth: 5.0 * d,
            stop_at_window: false,
            clogging: None,
        }
    }

    /// The engine parameters for this protocol and material.
    pub fn params(&self, material: &Material) -> Params {
        Params {
            skin: self.skin,
            max_overlap: self.max_overlap,
            ..Params::for_grains(material, self.diameter, self.dt_fraction)
        }
    }

    /// The time step Δt = `dt_fraction`·T_R at `material` ([`Params::for_grains`]): the
    /// one derivation that records, estimates and progress bars read.
    pub fn dt(&self, material: &Material) -> Real {
        self.params(material).dt
    }

    /// Grain-steps of `time` simulated seconds at `material`: grains × `time` / Δt.
    pub fn grain_steps(&self, material: &Material, time: Real) -> Real {
        self.grains as Real * time / self.dt(material)
    }

    /// A realisation's expected simulated times (s) through an outlet of `outlet_d`
    /// grain diameters: settling (its limit) and discharge, from Beverloo's law with the
    /// paper's constants, (N − end) / (1.3 √g (D − 1.4 d)^{3/2} / v_grain), at most its
    /// limit. Close enough to balance shards and to drive an ETA. A clogging run is
    /// expected to take its time cap.
    pub fn expected_times(&self, outlet_d: Real) -> (Real, Real) {
        if self.clogging.is_some() {
            return (self.settle_time_max, self.discharge_time_max);
        }
        let d = self.diameter;
        let open = ((outlet_d - 1.4) * d).max(0.5 * d);
        let w = 4.1e-4 * crate::engine::scene::STANDARD_GRAVITY.sqrt() * open * open.sqrt();
        let vg = crate::rate::grain_volume(d);
        let leave = (self.grains - self.end_count.min(self.grains)) as Real * vg / w;
        (self.settle_time_max, leave.min(self.discharge_time_max))
    }

    /// A realisation's expected cost in grain-steps: [`Self::expected_times`] as
    /// [`Self::grain_steps`].
    pub fn expected_grain_steps(&self, material: &Material, outlet_d: Real) -> Real {
        let (s, t) = self.expected_times(outlet_d);
        self.grain_steps(material, s + t)
    }
}

/// The phase a realisation is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Grains are falling onto the closed outlet.
    Settling,
    /// The lid is gone; grains are leaving.
    Discharging,
    /// Clogging protocol: an arch holds the grains; it is recorded, then broken.
    Clogged,
    /// Done, with this outcome.
    Done(Outcome),
}

/// How a realisation ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Fewer than `end_count` grains remain (or, with [`Protocol::stop_at_window`], the
    /// rate window has closed; with [`Protocol::clogging`], its target avalanche has
    /// ended in a clog).
    Finished,
    /// The count did not change over a jam interval while the kinetic energy was below
    /// the threshold. Kept and flagged, excluded from rates.
    Jammed,
    /// Neither finished nor jammed within `discharge_time_max` (the clogging protocol:
    /// its time cap came before its target).
    TimedOut,
    /// The realisation stopped on an error (the pour, the overlap guard, …); its record
    /// says which. The state machine never ends here: only a record does.
    Failed,
}

impl Outcome {
    /// Its name in records and tables (`finished`, `jammed`, `timed_out`, `failed`).
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Finished => "finished",
            Outcome::Jammed => "jammed",
            Outcome::TimedOut => "timed_out",
            Outcome::Failed => "failed",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A transition of the state machine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Transition {
    /// Settling → Discharging: the lid is removed at this simulated time (s).
    Settled(Real),
    /// Discharging → Done(Finished).
    Finished,
    /// Discharging → Done(Jammed).
    Jammed,
    /// Discharging → Done(TimedOut).
    TimedOut,
    /// Discharging → Clogged (the clogging protocol's jam test met).
    Clogged,
    /// Clogged → Discharging: the arch is broken.
    Unclogged,
}

impl Phase {
    /// The phase after `t`; a transition that does not apply is a bug.
    pub fn next(self, t: Transition) -> Phase {
        match (self, t) {
            (Phase::Settling, Transition::Settled(_)) => Phase::Discharging,
            (Phase::Discharging, Transition::Finished) => Phase::Done(Outcome::Finished),
            (Phase::Discharging, Transition::Jammed) => Phase::Done(Outcome::Jammed),
            (Phase::Discharging, Transition::TimedOut) => Phase::Done(Outcome::TimedOut),
            (Phase::Discharging, Transition::Clogged) => Phase::Clogged,
            (Phase::Clogged, Transition::Unclogged) => Phase::Discharging,
            (Phase::Clogged, Transition::Finished) => Phase::Done(Outcome::Finished),
            (p, t) => unreachable!("no transition {t:?} from {p:?}"),
        }
    }
}

/// The pour has landed once its kinetic energy, past its peak, is below this fraction
/// of the peak.
pub const LANDED_FRACTION: Real = 0.1;

/// The settled-bed speed criterion tests this quantile of grain speeds.
pub const SETTLE_QUANTILE: Real = 0.99;

/// What settling ended on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settling {
    /// Settling time (s), from the pour to the opening.
    pub time: Real,
    /// Kinetic energy at the opening (J).
    pub kinetic_energy: Real,
    /// Largest grain speed at the opening (m/s).
    pub max_speed: Real,
    /// 99th percentile of grain speeds at the opening (m/s): the speed criterion.
    pub speed_p99: Real,
    /// When the pour had landed (s): the first check after the kinetic energy's peak
    /// with the energy below [`LANDED_FRACTION`] of it; the criteria count from here.
    pub landed_at: Option<Real>,
    /// When the kinetic energy first fell below the threshold after landing (s).
    pub energy_met_at: Option<Real>,
    /// When the speed criterion was first met after landing (s), if it was.
    pub speed_met_at: Option<Real>,
    /// Whether settling ended on the time limit rather than both criteria.
    pub hit_time_limit: bool,
}

/// Everything a realisation produced, but its frames (those went to the recorders).
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// How it ended.
    pub outcome: Outcome,
    /// The settling values.
    pub settling: Settling,
    /// (t, remaining) every `record_interval` from the opening, t in seconds.
    pub remaining: Vec<(Real, u32)>,
    /// Steps taken in all.
    pub steps: u64,
    /// Grain-steps taken in all (the sum over steps of the grain count).
    pub grain_steps: u64,
    /// Simulated discharge time (s).
    pub discharge_time: Real,
    /// State hash at the end.
    pub final_hash: String,
    /// The clogging protocol's avalanches and arches, where it ran.
    pub clogging: Option<ClogReport>,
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
    /// A recorder failed.
    #[error("recording failed: {0}")]
    Record(#[from] std::io::Error),
}

/// One frame of the discharge.
pub struct Frame<'a> {
    /// Time since the opening (s).
    pub time: Real,
    /// The scene at that time.
    pub scene: &'a Scene,
    /// Grains remaining above the lip.
    pub remaining: u32,
    /// Height of the lip (m).
    pub lip_z: Real,
    /// The clogging protocol's frame of its n-th clog (from 0), handed over beside the
    /// scheduled frames (the velocity profiles leave it out); None for those.
    pub clog: Option<u32>,
}

/// Something that consumes the frames of a discharge: the one recorder interface that
/// the trajectory hasher, the velocity-profile accumulator and the MCAP and VTK writers
/// ([`crate::record`]) implement. The discharge defines it, so that the protocol needs
/// none of the outputs.
pub trait Recorder {
    /// Called once, at the opening, before the first frame.
    fn setup(&mut self, cell: &Cell, scene: &Scene) -> std::io::Result<()>;
    /// Called for every frame, in time order.
    fn write(&mut self, frame: &Frame) -> std::io::Result<()>;
    /// Called once, after the last frame.
    fn finish(&mut self) -> std::io::Result<()>;
}

/// When to hand frames to the recorders during the discharge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameSchedule {
    /// Interval between frames (s).
    pub interval: Real,
    /// Number of frames, the first at t = 0.
    pub count: u32,
}

/// A poured and settled scene, just before the opening.
#[derive(Clone, Debug)]
pub struct Settled {
    /// The scene, lid closed.
    pub scene: Scene,
    /// The settling values.
    pub settling: Settling,
}

/// Runs one realisation: pour, settle, open, discharge. `progress` is told the phase
/// and the simulated time now and then (for progress bars); it does not affect the run.
pub fn run_realisation(
    cell: &Cell,
    material: &Material,
    pr: &Protocol,
    frames: FrameSchedule,
    recorders: &mut [&mut dyn Recorder],
    progress: &mut dyn FnMut(Phase, Real),
) -> Result<Report, RunError> {
    let settled = settle(cell, material, pr, progress)?;
    discharge(settled, cell, pr, frames, recorders, progress)
}

/// Pour and settle (SPEC §6.1–6.2). The closed silo is the same flat box for every D
/// and α, so with the same seed and protocol the result is the same for all of them:
/// one settled packing can be cloned into every silo system (see
/// [`crate::record::packing_key`]).
pub fn settle(
    cell: &Cell,
    material: &Material,
    pr: &Protocol,
    progress: &mut dyn FnMut(Phase, Real),
) -> Result<Settled, RunError> {
    let grains =
        pour(cell, material, pr.grains, pr.diameter, pr.seed, 0.05).map_err(RunError::Pour)?;
    let params = pr.params(material);
    let mut scene = Scene::new(
        grains,
        cell.walls(true),
        cell.periodic_x(),
        *material,
        params,
    );
    let settling = settle_scene(&mut scene, pr, 0.0, progress)?;
    Ok(Settled { scene, settling })
}

/// Settles `scene` (SPEC §6.2): steps it a record interval at a time until, after
/// landing, both criteria are met or `pr.settle_time_max` has passed since `t0`; every
/// time in the [`Settling`] counts from `t0`.
fn settle_scene(
    scene: &mut Scene,
    pr: &Protocol,
    t0: Real,
    progress: &mut dyn FnMut(Phase, Real),
) -> Result<Settling, RunError> {
    let dt = scene.params.dt;
    let record = ((pr.record_interval / dt).round() as u64).max(1);

    // Settling: the criteria are checked every record interval.
    let phase = Phase::Settling;
    let (mut energy_met_at, mut speed_met_at) = (None, None);
    let (mut peak, mut landed_at) = (0.0, None);
    loop {
        scene.run_steps(record)?;
        let now = scene.time - t0;
        let ke = scene.particles.kinetic_energy();
        let p99 = scene.particles.speed_quantile(SETTLE_QUANTILE);
        if landed_at.is_none() {
            if ke > peak {
                peak = ke;
            } else if ke < LANDED_FRACTION * peak {
                landed_at = Some(now);
            }
        }
        let landed = landed_at.is_some();
        let energy = landed && ke < pr.settle_energy;
        let speed = landed && p99 < pr.settle_speed;
        if energy && energy_met_at.is_none() {
            energy_met_at = Some(now);
        }
        if speed && speed_met_at.is_none() {
            speed_met_at = Some(now);
        }
        progress(phase, now);
        let both = energy && speed;
        if both || now >= pr.settle_time_max {
            return Ok(Settling {
                time: now,
                kinetic_energy: ke,
                max_speed: scene.particles.max_speed(),
                speed_p99: p99,
                landed_at,
                energy_met_at,
                speed_met_at,
                hit_time_limit: !both,
            });
        }
    }
}

/// A packing settled at another protocol and material (a paired variant's start,
/// [`crate::manifest::Packing`]) made ready for `pr` and `material`: the time step, skin
/// and overlap guard become `pr`'s; where the material differs, it is replaced and the
/// packing settled again by `pr`'s criteria (the times counted from the change), and
/// that settling is returned. The packing's own settling values stay in the result.
pub fn adopt(
    settled: &mut Settled,
    material: &Material,
    pr: &Protocol,
    progress: &mut dyn FnMut(Phase, Real),
) -> Result<Option<Settling>, RunError> {
    let scene = &mut settled.scene;
    let params = pr.params(material);
    let resettle = scene.material != *material;
    if resettle {
        scene.set_material(*material);
    }
    scene.set_time_step(params.dt);
    scene.params.max_overlap = params.max_overlap;
    if scene.params.skin != params.skin {
        scene.set_skin(params.skin);
    }
    if !resettle {
        return Ok(None);
    }
    let t0 = scene.time;
    Ok(Some(settle_scene(scene, pr, t0, progress)?))
}

/// Open and discharge a settled scene (SPEC §6.3–6.6).
pub fn discharge(
    settled: Settled,
    cell: &Cell,
    pr: &Protocol,
    frames: FrameSchedule,
    recorders: &mut [&mut dyn Recorder],
    progress: &mut dyn FnMut(Phase, Real),
) -> Result<Report, RunError> {
    let Settled {
        mut scene,
        settling,
    } = settled;
    let params = scene.params;
    let dt = params.dt;
    let steps_of = |t: Real| ((t / dt).round() as u64).max(1);
    let lip = cell.lip_z();
    let record = steps_of(pr.record_interval);
    let mut phase = Phase::Settling;
    phase = phase.next(Transition::Settled(settling.time));

    // Opened: the lid goes, t restarts at 0, grains are removed below the lip (the
    // clogging protocol moves them back on top instead).
    scene.set_walls(cell.walls(false));
    let mut clog = pr
        .clogging
        .map(|c| clog::Clogger::new(c, cell, pr.diameter, pr.removal_depth, pr.seed));
    if clog.is_none() {
        scene.params.remove_below = Some(lip - pr.removal_depth);
    }
    let open_step = scene.steps;
    let count = |s: &Scene| s.particles.pos.iter().filter(|p| p.z > lip).count() as u32;
    let mut remaining = vec![(0.0, count(&scene))];
    for r in recorders.iter_mut() {
        r.setup(cell, &scene)?;
    }
    let frame_steps = steps_of(frames.interval);
    let mut frames_written = 0;
    if frames.count > 0 {
        emit(&scene, 0.0, remaining[0].1, lip, None, recorders)?;
        frames_written = 1;
    }
    if let Some(c) = clog.as_mut() {
        c.push(0.0, c.departed(&scene));
        c.open_exits(pr.clogging.and_then(|g| g.exit_sample), dt, &scene);
    }
    let stops = Stops::new(pr, cell, &params, remaining[0].1);
    let time_since_open = |s: &Scene| (s.steps - open_step) as Real * dt;
    while phase == Phase::Discharging {
        // Advance to the next record or frame step, whichever comes first.
        let elapsed = scene.steps - open_step;
        let next_record = (elapsed / record + 1) * record;
        let next_frame = if frames_written < frames.count {
            (elapsed / frame_steps + 1) * frame_steps
        } else {
            u64::MAX
        };
        let target = next_record.min(next_frame);
        match clog.as_mut() {
            Some(c) => c.run_steps(&mut scene, target - elapsed, time_since_open)?,
            None => scene.run_steps(target - elapsed)?,
        }
        let t = time_since_open(&scene);
        if let Some(c) = clog.as_mut().filter(|_| target == next_record) {
            c.reinsert(&mut scene);
        }
        let left = count(&scene);
        if target == next_frame {
            emit(&scene, t, left, lip, None, recorders)?;
            frames_written += 1;
        }
        if target != next_record {
            continue;
        }
        remaining.push((t, left));
        progress(phase, t);
        if let Some(c) = clog.as_mut() {
            phase = c.at_count(phase, &stops, t, &mut scene, left, recorders)?;
        } else if let Some(tr) = stops.check(&remaining, t, left, &scene) {
            phase = phase.next(tr);
        }
    }
    for r in recorders.iter_mut() {
        r.finish()?;
    }
    let Phase::Done(outcome) = phase else {
        unreachable!()
    };
    Ok(Report {
        outcome,
        settling,
        discharge_time: time_since_open(&scene),
        remaining,
        steps: scene.steps,
        grain_steps: scene.grain_steps,
        final_hash: scene.state_hash(),
        clogging: clog.map(clog::Clogger::finish),
    })
}

/// Hands the frame of `scene` at `t` (s since the opening), with `left` grains above
/// the lip at `lip` (m), to every recorder; `clog` marks a clog's frame.
fn emit(
    scene: &Scene,
    t: Real,
    left: u32,
    lip: Real,
    clog: Option<u32>,
    recorders: &mut [&mut dyn Recorder],
) -> std::io::Result<()> {
    let f = Frame {
        time: t,
        scene,
        remaining: left,
        lip_z: lip,
        clog,
    };
    for r in recorders.iter_mut() {
        r.write(&f)?;
    }
    Ok(())
}

/// When a discharge ends (SPEC §6.4–6.6), tested at every count of the remaining grains:
/// finished below the end count (or once the rate window has closed, with
/// [`Protocol::stop_at_window`]), jammed when the count stood still over a jam interval
/// with the kinetic energy below the threshold, timed out after `discharge_time_max`.
struct Stops<'a> {
    pr: &'a Protocol,
    /// Counts per jam interval.
    per_jam: usize,
    /// The first jam check (s since the opening).
    jam_from: Real,
    /// Grains above the lip at the opening.
    n0: u32,
    /// πd³/6 (m³).
    grain_volume: Real,
    /// The upper end of the rate window.
    hi: Real,
}

impl<'a> Stops<'a> {
    /// The stops of `pr` in `cell` with `params`, `n0` grains above the lip at the opening.
    fn new(pr: &'a Protocol, cell: &Cell, params: &Params, n0: u32) -> Stops<'a> {
        let per_jam = ((pr.jam_interval / pr.record_interval).round() as usize).max(1);
        // The first jam check waits one jam interval plus the free-fall time from one
        // diameter above the floor to the lip: before that no grain can have left, and a
        // deep bevel (α → 90°) would otherwise look jammed at the first check. For the
        // paper's angles (ζ ≤ 1.4 d) this moves the first check from 0.05 s to 0.1 s.
        let jam_from =
            pr.jam_interval + (2.0 * (cell.depth() + pr.diameter) / params.gravity.length()).sqrt();
        let grain_volume = crate::rate::grain_volume(pr.diameter);
        let (_, hi) = crate::rate::RATE_WINDOW;
        Stops {
            pr,
            per_jam,
            jam_from,
            n0,
            grain_volume,
            hi,
        }
    }

    /// The jam test (SPEC §6.6) at count `k`, taken at `t`, of the counts `at(j)`: a
    /// jam check is due, the count `at(k)` is the one a jam interval before, and the
    /// kinetic energy is below the threshold.
    fn still(&self, k: usize, t: Real, at: impl Fn(usize) -> u32, scene: &Scene) -> bool {
        k.is_multiple_of(self.per_jam)
            && t >= self.jam_from
            && at(k - self.per_jam) == at(k)
            && scene.particles.kinetic_energy() < self.pr.settle_energy
    }

    /// Whether the rate window has closed at `left` grains, where the protocol stops there.
    fn window_closed(&self, left: u32) -> bool {
        let pr = self.pr;
        pr.stop_at_window
            && crate::rate::past_window(
                self.n0,
                left,
                pr.end_count as u32,
                self.grain_volume,
                self.hi,
            )
    }

    /// The transition due at the count just taken, `left` grains at `t` (the last entry
    /// of `remaining`), if any.
    fn check(
        &self,
        remaining: &[(Real, u32)],
        t: Real,
        left: u32,
        scene: &Scene,
    ) -> Option<Transition> {
        let pr = self.pr;
        let k = remaining.len() - 1;
        if (left as usize) < pr.end_count || self.window_closed(left) {
            Some(Transition::Finished)
        } else if self.still(k, t, |j| remaining[j].1, scene) {
            Some(Transition::Jammed)
        } else if t >= pr.discharge_time_max {
            Some(Transition::TimedOut)
        } else {
            None
        }
    }
}
