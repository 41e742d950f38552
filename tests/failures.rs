//! Where methods fail: the largest stable time step, jamming, degenerate geometry.
//! Each case either works correctly or stops with a clear error; these tests pin which.

mod common;
use common::*;
use silo::analysis::stability::largest_stable_fraction;
use silo::engine::geometry::{Cell, Container};
use silo::engine::material::Material;
use silo::engine::pipeline::StepError;
use silo::engine::scene::Scene;
use silo::math::{Real, Vec3};
use silo::pour::pour;

fn pour_scene(fraction: Real) -> Scene {
    poured(300, 5, Material::PAPER, fraction)
}

#[test]
fn largest_stable_time_step_by_bisection() {
    // The pour of 300 grains (impacts up to ~1 m/s) for 0.1 s, bisected between
    // 0.1 T_R (the default, stable) and 10 T_R (not).
    let (stable, unstable, err) =
        largest_stable_fraction(&pour_scene, 0.1, 10.0, 0.1, 0.02).unwrap();
    // Estimates: the Rayleigh time itself (fraction 1), and Verlet's limit for the Hertz
    // contact, Δt < 2/ω with ω = π/t_c, t_c = 3.76e-5 s at 1 m/s: 2 t_c/π = 1.69 T_R.
    let t_r = Material::PAPER.rayleigh_time(R);
    let hertz = 2.0 * 3.76e-5 / std::f64::consts::PI / t_r;
    println!("largest stable fraction {stable:.3} T_R (first unstable {unstable:.3}); Rayleigh 1.0, Hertz {hertz:.2}");
    assert!(stable > 0.5 && stable < hertz, "{stable}");
    assert!(unstable > stable && unstable <= stable * 1.021);
    // Beyond it the guard stops the run with its message, and nothing is NaN.
    assert!(
        err.to_string()
            .starts_with("time step too large: with dt = "),
        "{err}"
    );
    let mut s = pour_scene(unstable);
    let e = s.run_steps(1_000_000).unwrap_err();
    assert!(matches!(e, StepError::Overlap { .. }), "{e}");
    assert!(s.particles.all_finite());
}

#[test]
fn a_small_outlet_jams_and_the_campaign_goes_on() {
    let loaded =
        silo::manifest::load(std::path::Path::new("tests/manifests/jam_small_outlet.ron")).unwrap();
    let out = tempfile::tempdir().unwrap();
    let opts = silo::runner::RunOptions {
        tier: "smoke".into(),
        out: out.path().to_path_buf(),
        jobs: 2,
        only: None,
        progress: false,
    };
    let r = silo::runner::run(&loaded, &opts).unwrap();
    assert!(r.finalised && r.failed.is_empty());
    let csv = std::fs::read_to_string(r.dir.join("summary.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 4);
    for row in &rows {
        let (outlet, outcome, rate) = (row[2], row[6], row[15]);
        match outlet {
            "2.5" => {
                assert_eq!(outcome, "jammed", "{row:?}");
                assert_eq!(rate, "", "a jammed realisation has no rate");
            }
            _ => assert_eq!(outcome, "finished", "{row:?}"),
        }
    }
    let rates =
        silo::analysis::system_rates(&silo::analysis::load_runs(out.path()).unwrap()[0].records);
    let small = rates.iter().find(|s| s.system.outlet_d == 2.5).unwrap();
    assert_eq!(
        (small.jammed, small.realisations, small.rates.len()),
        (2, 2, 0)
    );
    assert_eq!(small.jam_fraction(), 1.0);
}

#[test]
fn nearly_vertical_bevel_drains() {
    // α = 89°: ζ = τ tan α = 28.6 d, a deep funnel; the geometry is valid and drains.
    let cell = Cell::new(
        Container::Silo,
        20.0 * D,
        1.1 * D,
        5.5 * D,
        89.0,
        0.5 * D,
        D,
    )
    .unwrap();
    assert!((cell.depth() / D - 28.64).abs() < 0.01);
    let mut pr = silo::protocol::Protocol::paper(150, 4);
    pr.end_count = 60;
    pr.settle_time_max = 0.15;
    pr.settle_energy = 2.5e-5;
    pr.discharge_time_max = 2.0;
    let frames = silo::protocol::FrameSchedule {
        interval: 0.01,
        count: 0,
    };
    let rep = silo::protocol::run_realisation(
        &cell,
        &Material::PAPER,
        &pr,
        frames,
        &mut [],
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(rep.outcome, silo::protocol::Outcome::Finished);
    // α = 90° itself is refused before anything runs.
    let e = Cell::new(
        Container::Silo,
        20.0 * D,
        1.1 * D,
        5.5 * D,
        90.0,
        0.5 * D,
        D,
    )
    .unwrap_err();
    assert_eq!(e.to_string(), "angle = 90 is out of range: [0, 90) degrees");
}

#[test]
fn a_bevel_with_no_run_is_the_sharp_outlet() {
    // τ = 0: ζ = 0 whatever α, and the walls are exactly those of the sharp outlet.
    let flat = Cell::new(Container::Silo, 60.0 * D, 1.1 * D, 5.5 * D, 0.0, 0.5 * D, D).unwrap();
    let no_run = Cell::new(Container::Silo, 60.0 * D, 1.1 * D, 5.5 * D, 45.0, 0.0, D).unwrap();
    assert_eq!(no_run.depth(), 0.0);
    assert_eq!(no_run.walls(false), flat.walls(false));
    assert_eq!(no_run.walls(true), flat.walls(true));
}

#[test]
fn a_grain_exactly_on_the_lip_edge_stops_the_run() {
    // Its centre on the edge means an overlap of R: the guard names it, no NaN.
    let cell = silo(5.5, 45.0);
    let m = Material::PAPER;
    let lip = Vec3::new(0.5 * cell.outlet, 0.0, cell.lip_z());
    let mut s = scene(
        &[(lip, Vec3::ZERO)],
        cell.walls(false),
        cell.periodic_x(),
        m,
        params(&m, 0.1, Vec3::new(0.0, 0.0, -9.81)),
    );
    let e = s.step().unwrap_err().to_string();
    assert!(
        e.contains("grain 0 overlaps wall 2 by 5.0000e-4 m, beyond the bound of 5.0000e-5 m"),
        "{e}"
    );
    assert!(s.particles.pos[0].is_finite());
}

#[test]
fn a_grain_exactly_at_the_periodic_boundary_is_wrapped_and_interacts() {
    let cell = silo(5.5, 0.0);
    let w = cell.width;
    let m = material(0.5, 0.5);
    let mut s = scene(
        &[
            (Vec3::new(0.5 * w, 0.0, 20.0 * D), Vec3::ZERO),
            (Vec3::new(0.5 * w - 0.98 * D, 0.0, 20.0 * D), Vec3::ZERO),
        ],
        vec![],
        Some(w),
        m,
        params(&m, 0.1, Vec3::ZERO),
    );
    assert_eq!(
        s.particles.pos[0].x,
        -0.5 * w,
        "x = w/2 is the same point as x = -w/2"
    );
    s.run_steps(200).unwrap();
    // They overlapped by 0.02 d across the boundary and pushed each other apart.
    assert!(s.particles.vel[0].x > 0.0 && s.particles.vel[1].x < 0.0);
    assert!((s.particles.vel[0].x + s.particles.vel[1].x).abs() < 1e-12);
}

#[test]
fn two_grains_at_the_same_point_stop_the_run() {
    let m = Material::PAPER;
    let x = Vec3::new(0.0, 0.0, 20.0 * D);
    let mut s = scene(
        &[(x, Vec3::ZERO), (x, Vec3::ZERO)],
        vec![],
        None,
        m,
        params(&m, 0.1, Vec3::ZERO),
    );
    let e = s.step().unwrap_err().to_string();
    assert!(e.contains("grain 0 overlaps grain 1 by 1.0000e-3 m"), "{e}");
    assert!(s.particles.all_finite());
    // The pour never makes such a pair: its grains are at least d (1 + gap) apart.
    let cell = silo(5.5, 0.0);
    let p = pour(&cell, &m, 500, D, 1, 0.05).unwrap();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let mut d = p.pos[i] - p.pos[j];
            d.x = silo::engine::periodic::wrap_dx(d.x, cell.periodic_x());
            assert!(d.length() >= 1.05 * D * (1.0 - 1e-12));
        }
    }
}
