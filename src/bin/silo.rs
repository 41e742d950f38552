//! The `silo` command line.

use clap::{Parser, Subcommand, ValueEnum};
use silo::engine::geometry::{Cell, Container};
use silo::engine::material::Material;
use silo::protocol::{discharge, settle, FrameSchedule, Protocol};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// `println!` that never panics: a closed or full standard output loses the line.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

#[derive(Parser)]
#[command(
    name = "silo",
    version,
    about = "Bit-reproducible DEM of a bevelled silo outlet"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Kind {
    Silo,
    Hopper,
}

#[derive(Subcommand)]
enum Command {
    /// Run the realisations of a manifest's tier (resumable; parallel over --jobs).
    Run {
        /// The experiment manifest (experiments/*.ron).
        manifest: PathBuf,
        /// Tier: smoke, quick or paper (or any the manifest names).
        #[arg(long, default_value = "quick")]
        tier: String,
        /// Output root; results go to OUT/<experiment>/<tier>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Realisations run at once (each one serial and deterministic), at least 1.
        #[arg(long, default_value_t = default_jobs(), value_parser = parse_jobs)]
        jobs: usize,
        /// Only the realisations with index in A..B (for sharding a campaign).
        #[arg(long, value_parser = parse_range)]
        only: Option<std::ops::Range<usize>>,
    },
    /// Analyse the run folders under DIR: rates, Beverloo fit, velocity profiles,
    /// figures and REPORT.md, written into DIR with a SHA256SUMS.
    Analyse {
        /// A results folder holding run folders (e.g. results/quick).
        dir: PathBuf,
    },
    /// Campaigns on a cluster (Slurm job arrays).
    Campaign {
        #[command(subcommand)]
        what: CampaignCommand,
    },
    /// Export a realisation for other tools: `silo export vtk RUN_DIR STEM --out DIR`.
    Export {
        #[command(subcommand)]
        what: ExportCommand,
    },
    /// Print a Foxglove layout framed on a tier's scene (its cell and settled column):
    /// `silo layout experiments/fig3_discharge.ron --tier quick > my-layout.json`.
    Layout {
        /// The experiment manifest.
        manifest: PathBuf,
        /// Tier whose scene (its first realisation's) the camera frames.
        #[arg(long, default_value = "quick")]
        tier: String,
    },
    /// Print the manifest reference (docs/manifest.md): every field, its unit, range
    /// and meaning, from the table validation uses.
    ManifestReference,
    /// Recompute every hash listed in the SHA256SUMS files under DIR.
    Verify {
        /// A tier folder, or any folder above tier folders.
        dir: PathBuf,
        /// Also fail on files that no SHA256SUMS or ledger lists (they are named either
        /// way).
        #[arg(long)]
        strict: bool,
    },
    /// Pour grains into the paper's cell, settle them, open the outlet and let them
    /// drain; print how many left and how long it took.
    Drain {
        /// Grains poured (at most a manifest's 1,000,000).
        #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u32).range(1..=silo::manifest::MAX_GRAINS))]
        grains: u32,
        /// Seed of the pour.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Outlet width D in grain diameters.
        #[arg(long, default_value_t = 5.5)]
        outlet: f64,
        /// Bevel (silo) or wall (hopper) angle α in degrees.
        #[arg(long, default_value_t = 0.0)]
        angle: f64,
        /// Silo or hopper.
        #[arg(long, value_enum, default_value_t = Kind::Silo)]
        container: Kind,
        /// Stop when fewer grains than this remain (at least 1, fewer than --grains).
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..))]
        end: u32,
        /// Time step as a fraction of the Rayleigh time (a manifest's dt_fraction).
        #[arg(long, default_value_t = 0.1, value_parser = ranged("dt_fraction"))]
        dt_fraction: f64,
        /// Maximum settling time (s; a manifest's settle_time_max).
        #[arg(long, default_value_t = 0.5, value_parser = ranged("settle_time_max"))]
        settle_max: f64,
    },
    /// Write a fixture as a LIGGGHTS data file (atom_style granular), for `make bench-peer`.
    PeerData {
        /// The fixture (e.g. benches/fixtures/silo_5k_flowing.bin).
        fixture: PathBuf,
        /// The data file to write.
        out: PathBuf,
    },
    /// Run the flowing silo_5k fixture for TIME seconds and print grain-steps per second
    /// and the flow rate, for `make bench-peer`.
    PeerRun {
        /// The flowing fixture.
        fixture: PathBuf,
        /// Simulated time (s): at least one step, at most a manifest's realisation's
        /// cost (1e12 grain-steps).
        #[arg(long, default_value_t = 0.05, value_parser = positive)]
        time: f64,
        /// Neighbour skin in grain diameters, a manifest's skin_d (the forces, and so
        /// the bits, do not depend on it; only the time does).
        #[arg(long, default_value_t = 0.2, value_parser = ranged("skin_d"))]
        skin: f64,
        /// Threads of the step (the bits do not depend on it).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=256))]
        threads: u32,
        /// Parts the step is cut into (1 to 8 per thread; the bits do not depend on it).
        /// Default: one per core the threads may use, at most one per thread.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=2048))]
        parts: Option<u32>,
        /// Also print each stage's share of the wall time (timers between stages; the
        /// bits do not change).
        #[arg(long)]
        profile: bool,
    },
    /// Time per step against grain count (1000 to 100000 grains) from the settled
    /// fixture: the scaling table of the README.
    Scaling {
        /// The settled fixture.
        #[arg(long, default_value = "benches/fixtures/silo_5k.bin")]
        fixture: PathBuf,
        /// Steps timed per size (after 50 untimed), 1 to 1,000,000.
        #[arg(long, default_value_t = 400, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
        steps: u64,
        /// One size only (a row of the table, without its header); without it, each
        /// size of the table runs in its own process, so that its memory is its own.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        grains: Option<u32>,
        /// Also give the kick-and-drift and the contact stages' ns per grain-step
        /// (timers between stages; the bits do not change).
        #[arg(long)]
        profile: bool,
    },
    /// Write the benchmarks' seeded fixture: 5000 grains settled in the paper's silo
    /// (D = 5.5 d, α = 0).
    Fixture {
        /// Output file.
        #[arg(long, default_value = "benches/fixtures/silo_5k.bin")]
        out: PathBuf,
        /// Seed of the pour.
        #[arg(long, default_value_t = 2026)]
        seed: u64,
        /// Instead: open the outlet of the settled fixture FILE and let it flow 0.2 s.
        #[arg(long)]
        flowing_from: Option<PathBuf>,
    },
}

/// What `silo export` writes.
#[derive(Subcommand)]
enum ExportCommand {
    /// Rerun one realisation of a finished tier folder (checked against its record's
    /// trajectory hash) and write its discharge as VTK XML PolyData: a .vtp per frame
    /// (id, radius, velocity, speed of every grain), walls.vtp and discharge.pvd, the time
    /// series ParaView opens.
    Vtk {
        /// A finished tier folder (e.g. results/quick/runs/fig3_discharge/quick).
        run_dir: PathBuf,
        /// The realisation's stem (its record is realisations/STEM.json).
        stem: String,
        /// The folder to write.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum CampaignCommand {
    /// Write (and with --submit, submit) a Slurm job array running a tier in shards,
    /// and a final job that completes, verifies and analyses the folder.
    Slurm {
        /// The experiment manifest.
        manifest: PathBuf,
        /// Tier.
        #[arg(long)]
        tier: String,
        /// Output root, shared by every task.
        #[arg(long)]
        out: PathBuf,
        /// Array tasks, 1 to 100,000 (no more than the tier's realisations are used).
        #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        tasks: u32,
        /// Slurm partition.
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per task (HH:MM:SS or D-HH:MM:SS); a warning when shorter than
        /// the longest shard's estimate.
        #[arg(long, default_value = "24:00:00")]
        time: String,
        /// One more sbatch option for both scripts, e.g. `--sbatch=--account=proj`
        /// (repeatable).
        #[arg(long = "sbatch", value_name = "OPTION", allow_hyphen_values = true)]
        sbatch: Vec<String>,
        /// Call sbatch and print the job ids.
        #[arg(long)]
        submit: bool,
    },
    /// Realisations done, running, missing and jammed for the campaigns under DIR.
    Status {
        /// The output root (or a tier folder) of a campaign.
        dir: PathBuf,
    },
}

fn campaign(what: CampaignCommand) -> ExitCode {
    match what {
        CampaignCommand::Slurm {
            manifest,
            tier,
            out,
            tasks,
            partition,
            time,
            sbatch,
            submit,
        } => {
            let loaded = match silo::manifest::load(&manifest) {
                Ok(l) => l,
                Err(e) => {
                    silo::say!("silo campaign slurm: {e}");
                    return ExitCode::from(2);
                }
            };
            let opts = silo::campaign::SlurmOptions {
                tier,
                out,
                tasks: tasks as usize,
                partition,
                time,
                extra: sbatch,
            };
            let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("silo"));
            let scripts = match silo::campaign::write_slurm(&loaded, &opts, &exe) {
                Ok(s) => s,
                Err(e) => {
                    silo::say!("silo campaign slurm: {e}");
                    return ExitCode::from(2);
                }
            };
            for w in &scripts.warnings {
                silo::say!("silo campaign slurm: warning: {w}");
            }
            out!(
                "# {}\n{}",
                scripts.dir.join("array.sbatch").display(),
                scripts.array
            );
            out!(
                "# {}\n{}",
                scripts.dir.join("finish.sbatch").display(),
                scripts.finish
            );
            if submit {
                match silo::campaign::submit(&scripts) {
                    Ok((a, f)) => {
                        out!("submitted: array job {a}, final job {f} (afterany:{a})")
                    }
                    Err(e) => {
                        silo::say!("silo campaign slurm: {e}");
                        return ExitCode::FAILURE;
                    }
                }
            }
            ExitCode::SUCCESS
        }
        CampaignCommand::Status { dir } => match silo::campaign::status(&dir) {
            Ok(r) => {
                out!("{}", r.trim_end());
                ExitCode::SUCCESS
            }
            Err(e) => {
                silo::say!("silo campaign status: {e}");
                ExitCode::FAILURE
            }
        },
    }
}

/// Exit status of a command: its error, if any, printed as `silo CMD: error`.
fn finish(cmd: &str, result: Result<(), String>) -> ExitCode {
    finish_or_refuse(cmd, result.map_err(Failure::Failed))
}

/// Why a command stopped: its options refused before anything ran (exit status 2, as
/// clap's own refusals), or a failure while it ran (1).
enum Failure {
    Refused(String),
    Failed(String),
}

/// [`finish`], with refusals apart.
fn finish_or_refuse(cmd: &str, result: Result<(), Failure>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Refused(e)) => {
            silo::say!("silo {cmd}: {e}");
            ExitCode::from(2)
        }
        Err(Failure::Failed(e)) => {
            silo::say!("silo {cmd}: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A clap parser for a real option with the range of the manifest field `field`
/// ([`silo::manifest::in_range`]): the command line and the manifests share their bounds.
fn ranged(field: &'static str) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync {
    move |s| {
        let x: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
        silo::manifest::in_range(field, x)
            .map(|()| x)
            .map_err(|range| format!("{s} is out of range: {range} (a manifest's {field})"))
    }
}

/// A clap parser for a finite positive real.
fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("`{s}` is not a finite number > 0")),
    }
}

fn load_fixture(path: &std::path::Path) -> Result<silo::engine::particles::Particles, String> {
    silo::fixture::load(path).map_err(|e| e.to_string())
}

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn parse_jobs(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=4096).contains(&n) => Ok(n),
        _ => Err(format!("`{s}` is not a number of jobs in [1, 4096]")),
    }
}

fn parse_range(s: &str) -> Result<std::ops::Range<usize>, String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("`{s}` is not a range A..B"))?;
    let a: usize = a.parse().map_err(|_| format!("`{a}` is not an index"))?;
    let b: usize = b.parse().map_err(|_| format!("`{b}` is not an index"))?;
    if a > b {
        return Err(format!("empty range {a}..{b}"));
    }
    Ok(a..b)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            manifest,
            tier,
            out,
            jobs,
            only,
        } => run(&manifest, &tier, out, jobs, only),
        Command::Verify { dir, strict } => verify(&dir, strict),
        Command::Layout { manifest, tier } => layout(&manifest, &tier),
        Command::ManifestReference => {
            out!("{}", silo::manifest::reference().trim_end());
            ExitCode::SUCCESS
        }
        Command::Campaign { what } => campaign(what),
        Command::Export {
            what: ExportCommand::Vtk { run_dir, stem, out },
        } => match silo::runner::export_vtk(&run_dir, &stem, &out) {
            Ok(n) => {
                out!(
                    "{}: {n} frames (grains_*.vtp), walls.vtp; open discharge.pvd in ParaView",
                    out.display()
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                silo::say!("silo export vtk: {e}");
                ExitCode::FAILURE
            }
        },
        Command::PeerData { fixture, out } => finish("peer-data", peer_data(&fixture, &out)),
        Command::PeerRun {
            fixture,
            time,
            skin,
            threads,
            parts,
            profile,
        } => finish_or_refuse(
            "peer-run",
            peer_run(
                &fixture,
                time,
                skin,
                (threads as usize, parts.map(|p| p as usize)),
                profile,
            ),
        ),
        Command::Scaling {
            fixture,
            steps,
            grains,
            profile,
        } => finish(
            "scaling",
            scaling(&fixture, steps, grains.map(|n| n as usize), profile),
        ),
        Command::Analyse { dir } => match silo::analysis::report::analyse(&dir) {
            Ok(files) => {
                for f in files {
                    out!("{}", dir.join(f).display());
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                silo::say!("silo analyse: {e}");
                ExitCode::FAILURE
            }
        },
        Command::Fixture {
            out,
            seed,
            flowing_from,
        } => fixture(&out, seed, flowing_from.as_deref()),
        Command::Drain {
            grains,
            seed,
            outlet,
            angle,
            container,
            end,
            dt_fraction,
            settle_max,
        } => {
            let container = match container {
                Kind::Silo => Container::Silo,
                Kind::Hopper => Container::Hopper,
            };
            drain(
                grains as usize,
                seed,
                outlet,
                angle,
                container,
                end as usize,
                dt_fraction,
                settle_max,
            )
        }
    }
}

fn run(
    manifest: &std::path::Path,
    tier: &str,
    out: PathBuf,
    jobs: usize,
    only: Option<std::ops::Range<usize>>,
) -> ExitCode {
    let loaded = match silo::manifest::load(manifest) {
        Ok(l) => l,
        Err(e) => {
            silo::say!("silo run: {e}");
            return ExitCode::from(2);
        }
    };
    let every = std::env::var(silo::runner::LOG_EVERY_VAR).ok();
    if let Err(e) = silo::runner::log_every(every.as_deref()) {
        silo::say!("silo run: {e}");
        return ExitCode::from(2);
    }
    // Check the tier before anything runs, and print what it reduces.
    let plan = match loaded.plan(tier) {
        Ok(p) => p,
        Err(e) => {
            silo::say!("silo run: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(r) = &only {
        if r.end > plan.realisations.len() {
            silo::say!(
                "silo run: --only {}..{}: tier `{tier}` of {} has realisations 0..{}",
                r.start,
                r.end,
                manifest.display(),
                plan.realisations.len()
            );
            return ExitCode::from(2);
        }
    }
    silo::say!(
        "{}: tier {}, {} realisations{}",
        loaded.manifest.name,
        tier,
        plan.realisations.len(),
        if plan.reductions.is_empty() {
            String::new()
        } else {
            format!("; reduced from the paper: {}", plan.reductions.join("; "))
        }
    );
    let opts = silo::runner::RunOptions {
        tier: tier.to_string(),
        out,
        jobs,
        only,
        progress: true,
    };
    let start = Instant::now();
    match silo::runner::run(&loaded, &opts) {
        Ok(r) => {
            silo::say!(
                "{}: ran {}{}, {} already done and verified, {} missing in the folder; {:.1} s",
                r.dir.display(),
                r.ran,
                match r.redone.len() {
                    0 => String::new(),
                    n => format!(" ({n} redone: see above)"),
                },
                r.skipped,
                r.missing.len(),
                start.elapsed().as_secs_f64()
            );
            if r.finalised {
                silo::say!("wrote {}", r.dir.join("SHA256SUMS").display());
            } else {
                silo::say!(
                    "SHA256SUMS not written until every realisation is done (missing: {:?})",
                    r.missing
                );
            }
            if r.failed.is_empty() {
                ExitCode::SUCCESS
            } else {
                silo::say!("failed realisations (see their records): {:?}", r.failed);
                ExitCode::FAILURE
            }
        }
        Err(e) => {
            silo::say!("silo run: {e}");
            ExitCode::FAILURE
        }
    }
}

fn layout(manifest: &std::path::Path, tier: &str) -> ExitCode {
    let plan = match silo::manifest::load(manifest).and_then(|l| l.plan(tier)) {
        Ok(p) => p,
        Err(e) => {
            silo::say!("silo layout: {e}");
            return ExitCode::from(2);
        }
    };
    let Some(r) = plan.realisations.first() else {
        silo::say!(
            "silo layout: tier `{tier}` of {} runs nothing",
            manifest.display()
        );
        return ExitCode::from(2);
    };
    let (c, p) = (&r.cell, &r.protocol);
    let height = silo::record::column_height(p.grains, p.diameter, c.width, c.gap);
    out!(
        "{}",
        silo::record::foxglove_layout(c.width, height, p.diameter).trim_end()
    );
    ExitCode::SUCCESS
}

fn verify(dir: &std::path::Path, strict: bool) -> ExitCode {
    let (text, ok) = silo::verify::verify_tree_with(dir, strict);
    out!("{}", text.trim_end());
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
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

#[allow(clippy::too_many_arguments)]
fn drain(
    grains: usize,
    seed: u64,
    outlet: f64,
    angle: f64,
    container: Container,
    end: usize,
    dt_fraction: f64,
    settle_max: f64,
) -> ExitCode {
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
    let dt = pr.params(&material).dt;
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
            out!(
                "| phase | simulated s | wall s | grain-steps | M grain-steps/s | share of wall |"
            );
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
            out!("state hash {}", out.final_hash);
            ExitCode::SUCCESS
        }
        Err(e) => {
            silo::say!("silo drain: {e}");
            ExitCode::FAILURE
        }
    }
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
    // The stages' timers: 0 is the kick and drift, 3 the neighbour list, 4 the
    // contact forces.
    let stages = s.profile().map_or(String::new(), |p| {
        format!(
            " {:.1} | {:.1} | {:.1} | {} |",
            1e9 * p.seconds[0] / gs,
            1e9 * p.seconds[3] / gs,
            1e9 * p.seconds[4] / gs,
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
