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
//!
//! `silo_5k_wall_kinds/contacts` is `silo_5k/contacts` with plates of another material
//! than the floor (glass-like, `material.wall_kinds`), so that every wall contact takes
//! its wall's constants lane by lane ([`silo::engine::kernel::law_per_lane`]): its
//! ratio to `silo_5k/contacts`, measured in one run, is what walls of several
//! materials cost.
//!
//! `law/pairs` is the batched contact law alone ([`silo::engine::kernel::law`]) on one
//! full batch of seeded touching pairs (overlaps up to 2 µm, springs and velocities of
//! the flowing bed's order), each time restoring the inputs the law overwrites; its
//! throughput is in contacts.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use silo::engine::kernel::{law, Batch, Shape, CHUNK};
use silo::engine::material::{ContactParams, Material};
use silo::engine::particles::Particles;
use silo::engine::scene::Scene;
use silo::fixture::{load, silo_5k_flowing_scene, silo_5k_scene};
use silo::math::Vec3;
use silo::rng::Stream;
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

/// The law alone on a full batch of touching pairs of 1 mm grains.
fn law_group(c: &mut Criterion) {
    let params = ContactParams::new(&Material::PAPER);
    let m = Material::PAPER.sphere_mass(0.5e-3);
    let shape = Shape {
        r_eff: 0.25e-3,
        m_eff: 0.5 * m,
        w_scale: 1.0,
        r_torque: 0.5e-3,
        reach: Some(1e-3),
    };
    let mut rng = Stream::new(3);
    let mut v3 = |s: f64| Vec3::new(rng.range(-s..s), rng.range(-s..s), rng.range(-s..s));
    let mut input = Batch::new();
    for k in 0..CHUNK {
        let n = v3(1.0).normalize();
        let d = n * (1e-3 - 2e-6 * v3(1.0).x.abs() - 1e-9);
        for (a, x) in input.d.iter_mut().zip(d.to_array()) {
            a[k] = x;
        }
        input.dist[k] = d.length_squared();
        let (dv, w, spring) = (v3(0.05), v3(0.01), v3(1e-7));
        input.kinematics(k, dv, w, spring);
    }
    input.len = CHUNK;
    let mut g = c.benchmark_group("law");
    g.throughput(Throughput::Elements(CHUNK as u64));
    // Each iteration first restores the inputs the law overwrites (13 KiB of copies,
    // in the L1 cache like the batch).
    let mut batch = input.clone();
    g.bench_function("pairs", |b| {
        b.iter(|| {
            batch.d = input.d;
            batch.dist = input.dist;
            batch.dv = input.dv;
            batch.w = input.w;
            batch.spring = input.spring;
            law(&params, &shape, 1.4e-6, &mut batch);
        })
    });
    g.finish();
}

/// `contacts` of `flowing` with glass-like plates on the grains' own floor.
fn wall_kinds_group(c: &mut Criterion, flowing: &Scene) {
    use silo::engine::material::{Elasticity, WallKinds, WallMaterial};
    let glass = WallMaterial {
        elasticity: Elasticity::Elastic {
            young: 6.3e10,
            poisson: 0.23,
        },
        restitution: 0.9,
        friction: 0.2,
    };
    let mut s = flowing.clone();
    s.set_material(Material {
        wall_kinds: WallKinds {
            plates: Some(glass),
            ..WallKinds::NONE
        },
        ..*s.material()
    });
    let mut g = c.benchmark_group("silo_5k_wall_kinds");
    g.throughput(Throughput::Elements(s.particles.len() as u64));
    g.bench_function("contacts", |b| b.iter(|| s.contact_forces().overlap));
    g.finish();
}

fn benches(c: &mut Criterion) {
    law_group(c);
    let mut flowing = silo_5k_flowing_scene(grains("silo_5k_flowing.bin"));
    flowing.run_steps(10).expect("fixture steps");
    wall_kinds_group(c, &flowing);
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
