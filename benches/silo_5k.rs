//! Criterion benchmarks on seeded, saved fixtures of the paper's silo (D = 5.5 d,
//! α = 0), written by `make fixture`:
//!
//! - `silo_5k`: `benches/fixtures/silo_5k_flowing.bin`, 4885 grains 0.2 s after the
//!   outlet opened, so that contacts are the real mix of sliding, rolling and
//!   colliding (issue #5);
//! - `silo_5k_settled`: `benches/fixtures/silo_5k.bin`, 5000 grains settled on the
//!   closed outlet (issue #2).
//!
//! Each group has `contacts` (the contact kernel alone: every pair of the list and
//! every grain–wall contact, forces, torques, springs), `grid` (one rebuild of the cell
//! list and Verlet list) and `step` (one full velocity-Verlet step). Throughput is in
//! grains, so criterion's "elem/s" is grain-steps per second.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use silo::engine::particles::Particles;
use silo::engine::scene::Scene;
use silo::fixture::{load, silo_5k_flowing_scene, silo_5k_scene};
use std::path::Path;

fn grains(name: &str) -> Particles {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("benches/fixtures")
        .join(name);
    load(&path).expect("run `make fixture` to write the fixtures")
}

fn group(c: &mut Criterion, name: &str, base: Scene) {
    let mut g = c.benchmark_group(name);
    g.throughput(Throughput::Elements(base.particles.len() as u64));
    let mut s = base.clone();
    g.bench_function("contacts", |b| b.iter(|| s.contact_forces().overlap));
    let mut s = base.clone();
    g.bench_function("grid", |b| b.iter(|| s.rebuild_neighbours()));
    // Steps change the scene; a fresh copy every 2000 steps keeps it near the fixture.
    let mut s = base.clone();
    let mut n = 0;
    g.bench_function("step", |b| {
        b.iter(|| {
            n += 1;
            if n % 2000 == 0 {
                s = base.clone();
            }
            s.step().expect("step")
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    let mut flowing = silo_5k_flowing_scene(grains("silo_5k_flowing.bin"));
    flowing.run_steps(10).expect("fixture steps");
    group(c, "silo_5k", flowing);
    let mut settled = silo_5k_scene(grains("silo_5k.bin"));
    settled.run_steps(10).expect("fixture steps");
    group(c, "silo_5k_settled", settled);
}

criterion_group! {
    name = silo_benches;
    config = Criterion::default().sample_size(30);
    targets = benches
}
criterion_main!(silo_benches);
