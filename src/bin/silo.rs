//! The `silo` command line. The benchmark and demonstration commands (`drain`,
//! `fixture`, `peer-data`, `peer-run`, `scaling`) live in `silo/bench.rs`.

use clap::{Parser, Subcommand};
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

// A second file of this binary: `src/bin/silo/` holds no `main.rs`, so Cargo does not
// take it for a binary of its own.
#[path = "silo/bench.rs"]
mod bench;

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
    Drain(bench::DrainArgs),
    /// Write a fixture as a LIGGGHTS data file (atom_style granular), for `make bench-peer`.
    PeerData(bench::PeerDataArgs),
    /// Run the flowing silo_5k fixture for TIME seconds and print grain-steps per second
    /// and the flow rate, for `make bench-peer`.
    PeerRun(bench::PeerRunArgs),
    /// Time per step against grain count (1000 to 100000 grains) from the settled
    /// fixture: the scaling table of BENCHMARKS.md.
    Scaling(bench::ScalingArgs),
    /// Write the benchmarks' seeded fixture: 5000 grains settled in the paper's silo
    /// (D = 5.5 d, α = 0).
    Fixture(bench::FixtureArgs),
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
    /// Realisations done, running, missing and jammed for the campaigns and local run
    /// folders under DIR.
    Status {
        /// The output root (or a tier folder) of a campaign or of `silo run`.
        dir: PathBuf,
        /// The manifest a local run folder runs, where it has no `manifest.ron` yet
        /// (default: `experiments/<experiment>.ron`).
        #[arg(long)]
        manifest: Option<PathBuf>,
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
        CampaignCommand::Status { dir, manifest } => {
            match silo::campaign::status(&dir, manifest.as_deref()) {
                Ok(r) => {
                    out!("{}", r.trim_end());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    silo::say!("silo campaign status: {e}");
                    ExitCode::FAILURE
                }
            }
        }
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
        Command::PeerData(a) => a.run(),
        Command::PeerRun(a) => a.run(),
        Command::Scaling(a) => a.run(),
        Command::Fixture(a) => a.run(),
        Command::Drain(a) => a.run(),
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
