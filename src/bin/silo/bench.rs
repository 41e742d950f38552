//! The benchmark and demonstration commands: `drain`, `fixture`, `peer-data`,
//! `peer-run` and `scaling`, each with its options. They time the engine on the seeded
//! fixtures (`benches/fixtures/`) and print tables for README and BENCHMARKS; none of
//! them writes a campaign's results.

use super::{finish, finish_or_refuse, positive, ranged, Failure};
use clap::{Args, ValueEnum};
use silo::engine::geometry::{Cell, Container};
use silo::engine::material::Material;
use silo::engine::timers::Stage;
use silo::protocol::{discharge, settle, FrameSchedule, Protocol, Report};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Clone, Copy, ValueEnum)]
pub enum Kind {
    Silo,
    Hopper,
}

/// The options of `silo drain`.
#[derive(Args)]
pub struct DrainArgs {
    /// Grains poured (at most a manifest's 1,000,000).
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u32).range(1..=silo::manifest::MAX_GRAINS))]
    pub grains: u32,
    /// Seed of the pour.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Outlet width D in grain diameters.
    #[arg(long, default_value_t = 5.5)]
    pub outlet: f64,
    /// Bevel (silo) or wall (hopper) angle α in degrees.
    #[arg(long, default_value_t = 0.0)]
    pub angle: f64,
    /// Silo or hopper.
    #[arg(long, value_enum, default_value_t = Kind::Silo)]
    pub container: Kind,
    /// Stop when fewer grains than this remain (at least 1, fewer than --grains).
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..))]
    pub end: u32,
    /// Time step as a fraction of the Rayleigh time (a manifest's dt_fraction).
    #[arg(long, default_value_t = 0.1, value_parser = ranged("dt_fraction"))]
    pub dt_fraction: f64,
    /// Maximum settling time (s; a manifest's settle_time_max).
    #[arg(long, default_value_t = 0.5, value_parser = ranged("settle_time_max"))]
    pub settle_max: f64,
}

/// The options of `silo peer-data`.
#[derive(Args)]
pub struct PeerDataArgs {
    /// The fixture (e.g. benches/fixtures/silo_5k_flowing.bin).
    pub fixture: PathBuf,
    /// The data file to write.
    pub out: PathBuf,
}

/// The options of `silo peer-run`.
#[derive(Args)]
pub struct PeerRunArgs {
    /// The flowing fixture.
    pub fixture: PathBuf,
    /// Simulated time (s): at least one step, at most a manifest's realisation's
    /// cost (1e12 grain-steps).
    #[arg(long, default_value_t = 0.05, value_parser = positive)]
    pub time: f64,
    /// Neighbour skin in grain diameters, a manifest's skin_d (the forces, and so
    /// the bits, do not depend on it; only the time does).
    #[arg(long, default_value_t = 0.2, value_parser = ranged("skin_d"))]
    pub skin: f64,
    /// Threads of the step (the bits do not depend on it).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=256))]
    pub threads: u32,
    /// Parts the step is cut into (1 to 8 per thread; the bits do not depend on it).
    /// Default: one per core the threads may use, at most one per thread.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=2048))]
    pub parts: Option<u32>,
    /// Also print each stage's share of the wall time (timers between stages; the
    /// bits do not change).
    #[arg(long)]
    pub profile: bool,
}

/// The options of `silo scaling`.
#[derive(Args)]
pub struct ScalingArgs {
    /// The settled fixture.
    #[arg(long, default_value = "benches/fixtures/silo_5k.bin")]
    pub fixture: PathBuf,
    /// Steps timed per size (after 50 untimed), 1 to 1,000,000.
    #[arg(long, default_value_t = 400, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub steps: u64,
    /// One size only (a row of the table, without its header); without it, each
    /// size of the table runs in its own process, so that its memory is its own.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub grains: Option<u32>,
    /// Also give the kick-and-drift and the contact stages' ns per grain-step
    /// (timers between stages; the bits do not change).
    #[arg(long)]
    pub profile: bool,
}

/// The options of `silo fixture`.
#[derive(Args)]
pub struct FixtureArgs {
    /// Output file.
    #[arg(long, default_value = "benches/fixtures/silo_5k.bin")]
    pub out: PathBuf,
    /// Seed of the pour.
    #[arg(long, default_value_t = 2026)]
    pub seed: u64,
    /// Instead: open the outlet of the settled fixture FILE and let it flow 0.2 s.
    #[arg(long)]
    pub flowing_from: Option<PathBuf>,
}

impl DrainArgs {
    /// Runs `silo drain`.
    pub fn run(self) -> ExitCode {
        drain(self)
    }
}

impl PeerDataArgs {
    /// Runs `silo peer-data`.
    pub fn run(self) -> ExitCode {
        finish("peer-data", peer_data(&self.fixture, &self.out))
    }
}

impl PeerRunArgs {
    /// Runs `silo peer-run`.
    pub fn run(self) -> ExitCode {
        let parts = self.parts.map(|p| p as usize);
        finish_or_refuse(
            "peer-run",
            peer_run(
                &self.fixture,
                self.time,
                self.skin,
                (self.threads as usize, parts),
                self.profile,
            ),
        )
    }
}

impl ScalingArgs {
    /// Runs `silo scaling`.
    pub fn run(self) -> ExitCode {
        let grains = self.grains.map(|n| n as usize);
        finish(
            "scaling",
            scaling(&self.fixture, self.steps, grains, self.profile),
        )
    }
}

impl FixtureArgs {
    /// Runs `silo fixture`.
    pub fn run(self) -> ExitCode {
        fixture(&self.out, self.seed, self.flowing_from.as_deref())
    }
}

fn load_fixture(path: &std::path::Path) -> Result<silo::engine::particles::Particles, String> {
    silo::fixture::load(path).map_err(|e| e.to_string())
}

fn fixture(out: &std::path::Path, seed: u64, flowing_from: Option<&std::path::Path>) -> ExitCode {
    let start = Instant::now();
    let made = match flowing_from {
        Some(settled) => match silo::fixture::load(settled) {
            Ok(p) => silo::fixture::flow_silo_5k(p, 0.2),
            Err(e) => {
                silo::say!("silo fixture: {e}");
                return ExitCode::FAILURE;
            }
        },
        None => silo::fixture::settle_silo_5k(seed, 1.0),
    };
    let scene = match made {
        Ok(s) => s,
        Err(e) => {
            silo::say!("silo fixture: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(e) = silo::fixture::save(&scene.particles, out) {
        silo::say!("silo fixture: {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    out!(
        "wrote {} ({} grains after {:.3} s, fastest {:.2e} m/s, {:.1} s wall)",
        out.display(),
        scene.particles.len(),
        scene.time,
        scene.particles.max_speed(),
        start.elapsed().as_secs_f64()
    );
    ExitCode::SUCCESS
}

/// `silo drain`: pour, settle, open, drain; the phases' shares of the wall time.
fn drain(a: DrainArgs) -> ExitCode {
    let DrainArgs {
        grains,
        seed,
        outlet,
        angle,
        container,
        end,
        dt_fraction,
        settle_max,
    } = a;
    let (grains, end) = (grains as usize, end as usize);
    let container = match container {
        Kind::Silo => Container::Silo,
        Kind::Hopper => Container::Hopper,
    };
    let cell = match Cell::paper(container, outlet, angle) {
        Ok(c) => c,
        Err(e) => {
            silo::say!("silo drain: {e}");
            return ExitCode::from(2);
        }
    };
    if end >= grains {
        silo::say!("silo drain: --end {end}: must be fewer than --grains ({grains})");
        return ExitCode::from(2);
    }
    let mut pr = Protocol::paper(grains, seed);
    pr.end_count = end;
    pr.dt_fraction = dt_fraction;
    pr.settle_time_max = settle_max;
    // A few hundred grains carry far less energy than 6000: scale the paper's 1 mJ
    // threshold per grain.
    pr.settle_energy = 1e-3 * grains as f64 / 6000.0;
    let frames = FrameSchedule {
        interval: 0.01,
        count: 0,
    };
    let material = Material::PAPER;
    let dt = pr.dt(&material);
    let start = Instant::now();
    // (simulated time, wall time) at each settling check, to split the settling's
    // wall time at the landing.
    let mut marks: Vec<(f64, f64)> = vec![];
    let run = settle(&cell, &material, &pr, &mut |_, t| {
        marks.push((t, start.elapsed().as_secs_f64()))
    })
    .and_then(|settled| {
        let settled_wall = start.elapsed().as_secs_f64();
        let settled_steps = settled.scene.grain_steps;
        discharge(settled, &cell, &pr, frames, &mut [], &mut |_, _| {})
            .map(|out| (settled_wall, settled_steps, out))
    });
    match run {
        Ok((settled_wall, settled_steps, out)) => {
            let wall = start.elapsed().as_secs_f64();
            print_drain(
                grains,
                dt,
                &marks,
                (settled_wall, settled_steps, wall),
                &out,
            );
            out!("state hash {}", out.final_hash);
            ExitCode::SUCCESS
        }
        Err(e) => {
            silo::say!("silo drain: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Prints what `silo drain` did: the settling, the discharge, and each phase's share
/// of the `wall` time (the settling's ended at `settled_wall`, after `settled_steps`
/// grain-steps; `marks` are the (simulated, wall) times of the settling checks).
fn print_drain(
    grains: usize,
    dt: f64,
    marks: &[(f64, f64)],
    (settled_wall, settled_steps, wall): (f64, u64, f64),
    out: &Report,
) {
    let (t_end, left_in) = *out.remaining.last().expect("one count at least");
    let s = out.settling;
    out!(
        "poured {grains}, settled after {:.3} s (landed at {}, kinetic energy {:.3e} J, 99th percentile speed {:.3e} m/s{})",
        s.time,
        s.landed_at.map_or("never".into(), |t| format!("{t:.3} s")),
        s.kinetic_energy,
        s.speed_p99,
        if s.hit_time_limit { ", time limit" } else { "" }
    );
    out!(
        "{:?}: {} of {grains} grains discharged in {t_end:.3} s ({left_in} left); {} steps in {wall:.2} s wall time \
         ({:.2} M grain-steps/s)",
        out.outcome,
        grains - left_in as usize,
        out.steps,
        out.grain_steps as f64 / wall / 1e6
    );
    // Phases: every grain is in the box until the opening, so the fall and the
    // settling after it cost the grain count per step.
    let landed = s.landed_at.unwrap_or(s.time);
    let fall_steps = (landed / dt).round() as u64 * grains as u64;
    let landed_wall = marks
        .iter()
        .find(|(t, _)| *t >= landed - 0.5 * dt)
        .map_or(settled_wall, |m| m.1);
    let phases = [
        (
            "pour and fall (to the landing)",
            landed,
            landed_wall,
            fall_steps,
        ),
        (
            "settling (landing to the criteria)",
            s.time - landed,
            settled_wall - landed_wall,
            settled_steps - fall_steps.min(settled_steps),
        ),
        (
            "discharge",
            t_end,
            wall - settled_wall,
            out.grain_steps - settled_steps,
        ),
    ];
    out!("| phase | simulated s | wall s | grain-steps | M grain-steps/s | share of wall |");
    out!("| --- | --- | --- | --- | --- | --- |");
    for (name, sim, w, gs) in phases {
        out!(
            "| {name} | {sim:.3} | {w:.1} | {gs:.4e} | {:.2} | {:.1}% |",
            gs as f64 / w.max(1e-9) / 1e6,
            100.0 * w / wall.max(1e-9)
        );
    }
    out!(
        "| total | {:.3} | {wall:.1} | {:.4e} | {:.2} | 100% |",
        s.time + t_end,
        out.grain_steps as f64,
        out.grain_steps as f64 / wall.max(1e-9) / 1e6
    );
}

fn peer_data(fixture: &std::path::Path, out: &std::path::Path) -> Result<(), String> {
    let p = load_fixture(fixture)?;
    let cell = silo::fixture::silo_5k_cell();
    let ztop = p.pos.iter().map(|x| x.z).fold(0.0, f64::max) + 0.01;
    let mut s = String::new();
    s.push_str(&format!(
        "LIGGGHTS data file from {} (silo peer-data)\n\n",
        fixture.display()
    ));
    s.push_str(&format!("{} atoms\n1 atom types\n\n", p.len()));
    s.push_str(&format!(
        "{:e} {:e} xlo xhi\n",
        -0.5 * cell.width,
        0.5 * cell.width
    ));
    s.push_str(&format!(
        "{:e} {:e} ylo yhi\n",
        -0.5 * cell.gap,
        0.5 * cell.gap
    ));
    s.push_str(&format!(
        "{:e} {:e} zlo zhi\n\nAtoms\n\n",
        cell.lip_z() - 5e-3,
        ztop
    ));
    let m = Material::PAPER;
    for i in 0..p.len() {
        let x = p.pos[i];
        s.push_str(&format!(
            "{} 1 {:e} {:e} {:e} {:e} {:e}\n",
            i + 1,
            2.0 * p.radius[i],
            m.density,
            x.x,
            x.y,
            x.z
        ));
    }
    s.push_str("\nVelocities\n\n");
    for i in 0..p.len() {
        let (v, w) = (p.vel[i], p.omega[i]);
        s.push_str(&format!(
            "{} {:e} {:e} {:e} {:e} {:e} {:e}\n",
            i + 1,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z
        ));
    }
    std::fs::write(out, s).map_err(|e| format!("{}: {e}", out.display()))
}

fn peer_run(
    fixture: &std::path::Path,
    time: f64,
    skin: f64,
    (threads, parts): (usize, Option<usize>),
    profile: bool,
) -> Result<(), Failure> {
    let p = load_fixture(fixture).map_err(Failure::Failed)?;
    let n0 = p.len();
    let mut s = silo::fixture::silo_5k_flowing_scene(p);
    s.set_skin(skin * 1e-3);
    match parts {
        Some(parts) => s.set_threads_and_parts(threads, parts),
        None => s.set_threads(threads),
    }
    .map_err(Failure::Refused)?;
    s.set_profile(profile);
    let steps = (time / s.params.dt).round();
    if steps < 1.0 {
        return Err(Failure::Refused(format!(
            "--time {time:e}: shorter than one step ({:e} s)",
            s.params.dt
        )));
    }
    let cost = steps * n0 as f64;
    if cost > silo::manifest::MAX_GRAIN_STEPS {
        return Err(Failure::Refused(format!(
            "--time {time:e}: {cost:.2e} grain-steps, above a manifest realisation's bound of {:e}",
            silo::manifest::MAX_GRAIN_STEPS
        )));
    }
    let steps = steps as u64;
    let start = Instant::now();
    s.run_steps(steps)
        .map_err(|e| Failure::Failed(e.to_string()))?;
    let wall = start.elapsed().as_secs_f64();
    let left = n0 - s.particles.len();
    out!(
        "silo: {} thread(s) in {} part(s), {steps} steps, {n0} -> {} grains, {:.3} s wall, {:.3} M grain-steps/s, {:.1} grains/s deleted, state {}",
        s.threads(),
        s.parts(),
        s.particles.len(),
        wall,
        s.grain_steps as f64 / wall / 1e6,
        left as f64 / (steps as f64 * s.params.dt),
        &s.state_hash()[..16]
    );
    if let Some(p) = s.profile() {
        let total: f64 = p.seconds.iter().sum();
        out!("| stage | seconds | share |\n| --- | --- | --- |");
        for (name, t) in silo::engine::timers::StageTimes::names()
            .iter()
            .zip(p.seconds)
        {
            out!("| {name} | {t:.3} | {:.1}% |", 100.0 * t / total.max(1e-12));
        }
    }
    let (listed, builds) = s.neighbour_stats();
    let (touching, walls) = s.contact_count();
    let per = |k: usize| k as f64 / s.particles.len() as f64;
    out!(
        "contacts at the end, per grain: {:.2} pairs listed, {:.2} touching, {:.2} wall contacts; {builds} list builds",
        per(listed),
        per(touching),
        per(walls)
    );
    Ok(())
}

/// The sizes of `silo scaling`'s table: up to 5000 cut from the settled fixture, above
/// it copies of it side by side.
const SCALING_SIZES: [usize; 8] = [1000, 2500, 5000, 10000, 20000, 40000, 70000, 100000];

fn scaling(
    fixture: &std::path::Path,
    steps: u64,
    grains: Option<usize>,
    profile: bool,
) -> Result<(), String> {
    let Some(n) = grains else {
        // The fixture checked before the table starts (each row loads it again).
        load_fixture(fixture)?;
        let (head, rule) = if profile {
            (
                " kick and drift ns | neighbour list ns | contacts ns | list builds |",
                " --- | --- | --- | --- |",
            )
        } else {
            ("", "")
        };
        out!("| grains | ms per step | ns per grain-step | M grain-steps/s | peak memory per grain (bytes) |{head}");
        out!("| --- | --- | --- | --- | --- |{rule}");
        let me = std::env::current_exe().map_err(|e| format!("this program's path: {e}"))?;
        for n in SCALING_SIZES {
            let status = std::process::Command::new(&me)
                .arg("scaling")
                .arg("--fixture")
                .arg(fixture)
                .args(["--steps", &steps.to_string(), "--grains", &n.to_string()])
                .args(profile.then_some("--profile"))
                .status()
                .map_err(|e| format!("{}: {e}", me.display()))?;
            if !status.success() {
                return Err(format!("the {n}-grain row failed ({status})"));
            }
        }
        return Ok(());
    };
    let settled = load_fixture(fixture)?;
    let base = peak_memory();
    let Some(mut s) = silo::fixture::scaling_scene(&settled, n) else {
        return Err(format!(
            "--grains {n}: at most {} or a multiple of it",
            settled.len()
        ));
    };
    let fail = |e: silo::engine::pipeline::StepError| format!("{n} grains: {e}");
    s.run_steps(50).map_err(fail)?;
    s.set_profile(profile);
    let (g0, builds) = (s.grain_steps, s.neighbour_stats().1);
    let start = Instant::now();
    s.run_steps(steps).map_err(fail)?;
    let wall = start.elapsed().as_secs_f64();
    let gs = (s.grain_steps - g0) as f64;
    let memory = match (base, peak_memory()) {
        (Some(a), Some(b)) => format!("{:.0}", b.saturating_sub(a) as f64 / n as f64),
        _ => "—".into(),
    };
    // The stages' timers: the kick and drift, the neighbour list, the contact forces.
    let stages = s.profile().map_or(String::new(), |p| {
        format!(
            " {:.1} | {:.1} | {:.1} | {} |",
            1e9 * p[Stage::KickAndDrift] / gs,
            1e9 * p[Stage::Neighbours] / gs,
            1e9 * p[Stage::Contacts] / gs,
            s.neighbour_stats().1 - builds
        )
    });
    out!(
        "| {} | {:.3} | {:.1} | {:.2} | {memory} |{stages}",
        s.particles.len(),
        1e3 * wall / steps as f64,
        1e9 * wall / gs,
        gs / wall / 1e6
    );
    Ok(())
}

/// This process's peak resident memory (bytes), where the system reports it (Linux:
/// `VmHWM` in /proc/self/status).
fn peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
