//! MCAP files stay shareable: 500 frames of 6000 grains must fit in 100 MB. This test
//! writes a tenth of that (50 frames) with seeded random grains — worse for the
//! compressor than a real packing — and requires a tenth of the budget.
use silo::engine::geometry::{Cell, Container};
use silo::engine::material::Material;
use silo::engine::particles::Particles;
use silo::engine::scene::{Params, Scene};
use silo::math::Vec3;
use silo::record::{Frame, McapRecorder, Recorder};

#[test]
fn fifty_frames_of_6000_grains_fit_in_10_mb() {
    let cell = Cell::paper(Container::Silo, 5.5, 45.0).unwrap();
    let m = Material::PAPER;
    let mut rng = silo::rng::Stream::new(9);
    let mut p = Particles::new();
    for _ in 0..6000 {
        let x = Vec3::new(
            rng.range(-0.03..0.03),
            rng.range(-5e-5..5e-5),
            rng.range(0.0..0.1),
        );
        p.push(x, 5e-4, m.sphere_mass(5e-4));
    }
    let mut scene = Scene::new(
        p,
        cell.walls(false),
        cell.periodic_x(),
        m,
        Params::for_grains(&m, 1e-3, 0.1),
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.mcap");
    let mut w = McapRecorder::new(&path);
    w.setup(&cell, &scene).unwrap();
    for k in 0..50 {
        for i in 0..scene.particles.len() {
            scene.particles.pos[i] += Vec3::new(rng.range(-1e-5..1e-5), 0.0, -3e-3);
            scene.particles.vel[i] = Vec3::new(rng.range(-0.1..0.1), 0.0, rng.range(-0.6..0.0));
        }
        let f = Frame {
            time: 0.01 * k as f64,
            scene: &scene,
            remaining: 6000,
            lip_z: cell.lip_z(),
            clog: None,
        };
        w.write(&f).unwrap();
    }
    w.finish().unwrap();
    let size = std::fs::metadata(&path).unwrap().len();
    println!("50 frames of 6000 grains: {:.2} MB", size as f64 / 1e6);
    assert!(size < 10_000_000, "{size} bytes");
}
