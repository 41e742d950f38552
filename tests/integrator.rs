//! The integrator and the scene as a whole: energy, periodic boundary, determinism,
//! the overlap guard.

mod common;
use common::*;
use silo::engine::geometry::{Cell, Container};
use silo::engine::material::Material;
use silo::engine::pipeline::StepError;
use silo::engine::scene::{Params, Scene};
use silo::engine::timers::Stage;
use silo::math::{Real, Vec3};
use silo::pour::pour;

#[test]
fn elastic_frictionless_pile_conserves_energy() {
    // e = 1, μ = 0: no dissipation; velocity Verlet must hold the total energy
    // (kinetic + gravitational + Hertz elastic) to 1e-4 over 1e5 steps of 0.05 T_R.
    // The error goes as Δt²: over pour seeds 1–12 the worst drift is 1.5e-5 … 4.5e-5
    // at 0.05 T_R, but 6.5e-5 … 2.0e-4 (median 1.2e-4) at 0.1 T_R, where a 1e-4 bound
    // holds for a lucky seed only.
    let m = material(1.0, 0.0);
    let cell = Cell::new(Container::Hopper, 8.0 * D, 1.1 * D, 2.0 * D, 0.0, 0.0, D).unwrap();
    let grains = pour(&cell, &m, 40, D, 11, 0.05).unwrap();
    let mut s = Scene::new(
        grains,
        cell.walls(true),
        None,
        m,
        Params::for_grains(&m, D, 0.05),
    );
    let e0 = s.total_energy();
    let mut worst: Real = 0.0;
    let mut contacts = 0;
    for _ in 0..1000 {
        s.run_steps(100).unwrap();
        worst = worst.max((s.total_energy() - e0).abs() / e0);
        let (pairs, walls) = s.contact_count();
        contacts += pairs + walls;
    }
    println!("relative energy drift {worst:.3e}, {contacts} contacts seen");
    assert!(worst < 1e-4, "relative energy drift {worst}");
    // It is a bouncing pile, not a free fall: grains keep meeting each other and walls.
    assert!(contacts > 1000, "{contacts}");
}

#[test]
fn periodic_boundary_is_seamless() {
    // Two grains colliding obliquely across x = ±30 d behave exactly as the same two
    // grains colliding in the middle of the cell.
    let m = material(0.5, 0.5);
    let p = params(&m, 0.1, Vec3::ZERO);
    let cell = silo(5.5, 0.0);
    let w = cell.width;
    let run = |xa: Real, xb: Real| {
        let mut s = scene(
            &[
                (Vec3::new(xa, 0.0, 20.0 * D), Vec3::new(0.3, 0.0, 0.05)),
                (Vec3::new(xb, 0.0, 20.3 * D), Vec3::new(-0.3, 0.0, -0.05)),
            ],
            vec![],
            Some(w),
            m,
            p,
        );
        s.run_steps(200).unwrap();
        s
    };
    let edge = run(0.5 * w - 0.55 * D, -0.5 * w + 0.55 * D);
    let middle = run(-0.55 * D, 0.55 * D);
    let pe = &edge.particles;
    let pm = &middle.particles;
    // Grain k of each scene, by id (the scenes store their grains in spatial order).
    let (se, sm) = (pe.by_id(), pm.by_id());
    assert!(
        pm.vel[sm[0] as usize].x < 0.0,
        "the grains must have collided: {:?}",
        pm.vel[sm[0] as usize]
    );
    for k in 0..2 {
        let (i, j) = (se[k] as usize, sm[k] as usize);
        let close = |a: Vec3, b: Vec3| (a - b).length() <= 1e-9 * b.length().max(1e-30);
        assert!(
            close(pe.vel[i], pm.vel[j]),
            "v {k}: {:?} {:?}",
            pe.vel[i],
            pm.vel[j]
        );
        assert!(
            close(pe.omega[i], pm.omega[j]),
            "ω {k}: {:?} {:?}",
            pe.omega[i],
            pm.omega[j]
        );
        let mut dx = pe.pos[i].x - pm.pos[j].x;
        dx -= w * (dx / w).round();
        assert!((dx - 0.5 * w).abs() < 1e-12 || (dx + 0.5 * w).abs() < 1e-12);
    }
    assert!(
        pm.omega[0].length() > 0.0,
        "an oblique collision spins the grains"
    );
}

#[test]
fn same_scene_twice_gives_the_same_hash() {
    let m = Material::PAPER;
    let run = move || {
        let mut s = poured(300, 5, m, 0.1);
        s.run_steps(3000).unwrap();
        s.state_hash()
    };
    let a = run();
    assert_eq!(a, run());
    // On another thread (the realisations of a campaign run on worker threads): the
    // same bits, so nothing depends on the thread or its scheduling.
    let b = std::thread::spawn(run).join().unwrap();
    assert_eq!(a, b);
}

#[test]
fn one_ulp_changes_the_hash() {
    let m = Material::PAPER;
    let s = poured(200, 5, m, 0.1);
    let mut t = s.clone();
    let x = &mut t.particles.pos[17].x;
    *x = Real::from_bits(x.to_bits() + 1);
    assert_ne!(s.state_hash(), t.state_hash());
    // …and it stays different after the dynamics has run.
    let (mut s, mut t) = (s, t);
    s.run_steps(500).unwrap();
    t.run_steps(500).unwrap();
    assert_ne!(s.state_hash(), t.state_hash());
}

#[test]
fn too_large_a_time_step_is_stopped_by_the_guard() {
    // This soft material (Y = 1e8 Pa) runs the pour up to about 1 T_R, ten times the
    // default 0.1 T_R; 1.5 T_R is just beyond, 10 T_R ten times beyond. Either way the
    // overlap passes 5% of d, and the run stops with the error, never with NaN.
    let m = Material::PAPER;
    for fraction in [1.5, 10.0] {
        let mut s = poured(300, 5, m, fraction);
        let err = loop {
            match s.step() {
                Ok(()) => assert!(s.time < 1.0, "the guard never fired at {fraction} T_R"),
                Err(e) => break e,
            }
        };
        assert!(matches!(err, StepError::Overlap { .. }), "{err}");
        let msg = err.to_string();
        let dt = format!("{:.4e}", s.params.dt);
        assert!(
            msg.starts_with(&format!("time step too large: with dt = {dt} s")),
            "{msg}"
        );
        assert!(msg.contains("beyond the bound of 5.0000e-5 m"), "{msg}");
        assert!(msg.ends_with("use a smaller time-step fraction"), "{msg}");
        assert!(s.particles.all_finite());
    }
}

#[test]
fn removal_keeps_ids_and_springs() {
    // Grains that fall below the removal height disappear; the others keep their ids.
    let m = Material::PAPER;
    let cell = Cell::paper(Container::Silo, 5.5, 0.0).unwrap();
    let grains = pour(&cell, &m, 400, D, 2, 0.05).unwrap();
    let mut s = Scene::new(
        grains,
        cell.walls(false),
        cell.periodic_x(),
        m,
        Params::for_grains(&m, D, 0.1),
    );
    s.params.remove_below = Some(-5.0 * D);
    s.run_steps(60_000).unwrap();
    assert!(s.removed > 0, "nothing drained");
    assert_eq!(s.removed + s.particles.len(), 400);
    // Every survivor keeps an id of its own from the 400 poured.
    let mut ids = s.particles.id.clone();
    ids.sort_unstable();
    assert!(ids.windows(2).all(|w| w[0] < w[1]) && ids.iter().all(|&id| id < 400));
    assert!(s.particles.pos.iter().all(|p| p.z >= -5.0 * D));
}

/// The per-stage timers (`silo peer-run --profile`) read the clock between stages and
/// change no bit; the contact stage, the step's main cost, gets time.
#[test]
fn stage_timers_change_no_bit() {
    let p =
        silo::fixture::load(std::path::Path::new("benches/fixtures/silo_5k_flowing.bin")).unwrap();
    let mut a = silo::fixture::silo_5k_flowing_scene(p.clone());
    let mut b = silo::fixture::silo_5k_flowing_scene(p);
    b.set_profile(true);
    a.run_steps(60).unwrap();
    b.run_steps(60).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
    let t = b.profile().unwrap();
    assert!(
        t[Stage::Contacts] > 0.0 && t.seconds.iter().all(|s| *s >= 0.0),
        "{t:?}"
    );
    assert!(a.profile().is_none());
}

/// `run_steps` keeps a bound on how far the grains have moved since the pair list's
/// build and skips the drift's staleness test while the bound shows that no grain can
/// be too far; `step` (one step a call, the bound forgotten at each) tests every grain
/// every step. With a skin of 0.02 d the bound reaches its limit within tens of steps
/// of each build, so both answers are used: the same builds, the same bits.
#[test]
fn long_runs_rebuild_the_list_when_single_steps_do() {
    let p =
        silo::fixture::load(std::path::Path::new("benches/fixtures/silo_5k_flowing.bin")).unwrap();
    let mut long = silo::fixture::silo_5k_flowing_scene(p);
    long.set_skin(0.02 * D);
    let mut single = long.clone();
    let builds = long.neighbour_stats().1;
    for _ in 0..3 {
        long.run_steps(400).unwrap();
    }
    for _ in 0..1200 {
        single.step().unwrap();
    }
    assert_eq!(long.neighbour_stats(), single.neighbour_stats());
    assert_eq!(long.state_hash(), single.state_hash());
    assert!(
        long.neighbour_stats().1 >= builds + 10,
        "too few builds to test"
    );
}
