//! The `silo` command line.

use clap::{Parser, Subcommand, ValueEnum};
use silo::geometry::{Cell, Container};
use silo::material::Material;
use silo::protocol::{run_realisation, Protocol};
use std::process::ExitCode;
use std::time::Instant;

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
    /// Pour grains into the paper's cell, settle them, open the outlet and let them
    /// drain; print how many left and how long it took.
    Drain {
        /// Grains poured.
        #[arg(long, default_value_t = 300)]
        grains: usize,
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
        /// Stop when fewer grains than this remain.
        #[arg(long, default_value_t = 50)]
        end: usize,
        /// Time step as a fraction of the Rayleigh time.
        #[arg(long, default_value_t = 0.1)]
        dt_fraction: f64,
        /// Maximum settling time (s).
        #[arg(long, default_value_t = 0.5)]
        settle_max: f64,
    },
    /// Write the benchmarks' seeded fixture: 5000 grains settled in the paper's silo
    /// (D = 5.5 d, α = 0).
    Fixture {
        /// Output file.
        #[arg(long, default_value = "benches/fixtures/silo_5k.bin")]
        out: std::path::PathBuf,
        /// Seed of the pour.
        #[arg(long, default_value_t = 2026)]
        seed: u64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Fixture { out, seed } => {
            let start = Instant::now();
            let scene = match silo::fixture::settle_silo_5k(seed, 1.0) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("silo fixture: {e}");
                    return ExitCode::FAILURE;
                }
            };
            if let Err(e) = silo::fixture::save(&scene.particles, &out) {
                eprintln!("silo fixture: {}: {e}", out.display());
                return ExitCode::FAILURE;
            }
            println!(
                "wrote {} ({} grains settled for {:.3} s, fastest {:.2e} m/s, {:.1} s wall)",
                out.display(),
                scene.particles.len(),
                scene.time,
                scene.particles.max_speed(),
                start.elapsed().as_secs_f64()
            );
            ExitCode::SUCCESS
        }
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
            let cell = match Cell::paper(container, outlet, angle) {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("silo drain: {e}");
                    return ExitCode::from(2);
                }
            };
            let mut pr = Protocol::paper(grains, seed);
            pr.end_count = end;
            pr.dt_fraction = dt_fraction;
            pr.settle_time_max = settle_max;
            // A few hundred grains carry far less energy than 6000: scale the paper's
            // 1 mJ threshold per grain.
            pr.settle_energy = 1e-3 * grains as f64 / 6000.0;
            let start = Instant::now();
            match run_realisation(&cell, &Material::PAPER, &pr) {
                Ok(out) => {
                    let wall = start.elapsed().as_secs_f64();
                    let (t_end, left_in) = *out.remaining.last().unwrap();
                    println!(
                        "poured {grains}, settled after {:.3} s (kinetic energy {:.3e} J, \
                         fastest grain {:.3e} m/s)",
                        out.settle_time, out.settle_energy, out.settle_speed
                    );
                    println!(
                        "{:?}: {} of {} grains left in {:.3} s of discharge; {} steps in {:.2} s \
                         wall time ({:.2} M grain-steps/s)",
                        out.phase,
                        grains - left_in,
                        grains,
                        t_end,
                        out.steps,
                        wall,
                        out.steps as f64 * grains as f64 / wall / 1e6
                    );
                    println!("state hash {}", out.final_hash);
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("silo drain: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}
