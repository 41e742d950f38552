//! Criterion benchmarks on the seeded `silo_5k` fixture: 5000 grains settled in the
//! paper's silo (D = 5.5 d, α = 0, lid closed), written by `silo fixture`.
//!
//! - `silo_5k::contacts`: the contact kernel alone (every grain pair of the list and
//!   every grain–wall contact, forces, torques and springs);
//! - `silo_5k::grid`: one rebuild of the cell list and Verlet pair list;
//! - `silo_5k::step`: one full velocity-Verlet step.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use silo::fixture::{load, silo_5k_scene};
use std::path::Path;

fn fixture() -> silo::scene::Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/fixtures/silo_5k.bin");
    let grains = load(&path).expect("run `silo fixture` to write the fixture");
    let mut s = silo_5k_scene(grains);
    s.run_steps(10).expect("fixture steps");
    s
}

fn silo_5k(c: &mut Criterion) {
    let mut g = c.benchmark_group("silo_5k");
    let base = fixture();
    let n = base.particles.len() as u64;
    g.throughput(Throughput::Elements(n));

    let mut s = base.clone();
    g.bench_function("contacts", |b| {
        b.iter(|| {
            let w = s.pair_forces();
            let v = s.wall_forces();
            w.overlap.max(v.overlap)
        })
    });

    let mut s = base.clone();
    g.bench_function("grid", |b| b.iter(|| s.rebuild_neighbours()));

    let mut s = base.clone();
    g.bench_function("step", |b| b.iter(|| s.step().expect("step")));
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = silo_5k
}
criterion_main!(benches);
