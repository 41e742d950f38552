//! Closed-form checks of the contact law: restitution, contact duration, sliding.

mod common;
use common::*;
use silo::math::{pow, Real, Vec3};

/// Two grains approaching head-on at relative speed `v`; returns the measured
/// restitution and contact duration.
fn head_on(e: Real, v: Real, fraction: Real) -> (Real, Real) {
    let m = material(e, 0.5);
    let p = params(&m, fraction, Vec3::ZERO);
    let gap = 0.2 * R;
    let mut s = scene(
        &[
            (Vec3::new(-R - gap, 0.0, 0.0), Vec3::new(0.5 * v, 0.0, 0.0)),
            (Vec3::new(R + gap, 0.0, 0.0), Vec3::new(-0.5 * v, 0.0, 0.0)),
        ],
        vec![],
        None,
        m,
        p,
    );
    let (mut start, mut end) = (None, None);
    let v_before = s.particles.vel[0].x - s.particles.vel[1].x;
    while end.is_none() {
        s.step().unwrap();
        let touching = (s.particles.pos[1] - s.particles.pos[0]).length() < 2.0 * R;
        match (start, touching) {
            (None, true) => start = Some(s.time),
            (Some(_), false) => end = Some(s.time),
            _ => {}
        }
        assert!(s.time < 1e-3 + 4.0 * gap / v, "no separation");
    }
    let v_after = s.particles.vel[0].x - s.particles.vel[1].x;
    (-v_after / v_before, end.unwrap() - start.unwrap())
}

/// Resolved with ~800 steps per contact (Δt = 0.005 T_R): the damping force uses the
/// half-step velocity, as in LIGGGHTS, a first-order error that at e = 0.1 costs 1.7%
/// of e at 0.02 T_R and 10% at 0.1 T_R (0.5% and 1.4% at e = 0.5).
#[test]
fn head_on_restitution_equals_e_within_1_percent() {
    for e in [0.1, 0.5, 0.9] {
        for v in [0.1, 1.0] {
            let (measured, _) = head_on(e, v, 0.005);
            assert!(
                (measured - e).abs() <= 0.01 * e,
                "e = {e}, v = {v}: measured {measured}"
            );
        }
    }
}

#[test]
fn contact_duration_matches_hertz_within_2_percent() {
    // Without damping: t_c = 2.87 (m*² / (R* Y*² v₀))^(1/5) = 3.76e-5 s at 1 m/s.
    let m = material(1.0, 0.5);
    let c = silo::engine::material::ContactParams::new(&m);
    let m_eff = 0.5 * mass();
    let r_eff = 0.5 * R;
    for v in [0.5, 1.0, 2.0] {
        let closed = 2.87 * pow(m_eff * m_eff / (r_eff * c.y_eff * c.y_eff * v), 0.2);
        let (e, t) = head_on(1.0, v, 0.02);
        assert!(
            (t - closed).abs() <= 0.02 * closed,
            "v = {v}: {t} vs {closed}"
        );
        assert!((e - 1.0).abs() < 1e-3, "undamped restitution {e}");
    }
    // With damping, SPEC §3 gives numerically integrated durations at 1 m/s.
    for (e, t_spec) in [(0.5, 4.11e-5), (0.9, 3.80e-5), (0.99, 3.76e-5)] {
        let (_, t) = head_on(e, 1.0, 0.02);
        assert!(
            (t - t_spec).abs() <= 0.02 * t_spec,
            "e = {e}: {t} vs {t_spec}"
        );
    }
}

/// Drops a grain with velocity `v` (towards `wall`) and returns the restitution
/// measured along the wall normal `n`.
fn bounce(wall: silo::engine::geometry::Wall, start: Vec3, v: Vec3, n: Vec3, g: Vec3) -> Real {
    let e = 0.5;
    let m = material(e, 0.5);
    let p = params(&m, 0.02, g);
    let mut s = scene(&[(start, v)], vec![wall.clone()], None, m, p);
    let mut before = None;
    loop {
        let v_prev = s.particles.vel[0];
        s.step().unwrap();
        let touching = wall.contact(s.particles.pos[0], R).is_some();
        if touching && before.is_none() {
            before = Some(v_prev.dot(n));
        }
        if let (false, Some(b)) = (touching, before) {
            return -s.particles.vel[0].dot(n) / b;
        }
        assert!(s.time < 5e-3, "no bounce");
    }
}

#[test]
fn restitution_on_floor_and_plate_within_1_percent() {
    let cell = silo(5.5, 0.0);
    let g = Vec3::new(0.0, 0.0, -9.81);
    // Floor, with gravity, impact at 1 m/s; away from the outlet.
    let on_floor = bounce(
        floor(&cell, true),
        Vec3::new(10.0 * D, 0.0, R + 0.1 * R),
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::Z,
        g,
    );
    assert!((on_floor - 0.5).abs() <= 0.005, "floor: {on_floor}");
    // The plate at y = +l/2, hit sideways at 0.2 m/s (gravity does not act along y).
    let plate = cell.walls(true)[1].clone();
    let on_plate = bounce(
        plate,
        Vec3::new(10.0 * D, 0.0, 20.0 * D),
        Vec3::new(0.0, 0.2, 0.0),
        Vec3::NEG_Y,
        g,
    );
    assert!((on_plate - 0.5).abs() <= 0.005, "plate: {on_plate}");
}

#[test]
fn sliding_grain_starts_rolling_at_five_sevenths() {
    // A sphere sliding at v0 without spin: friction μmg decelerates it and spins it up
    // until v = Rω, at v = (5/7) v0 after t = 2 v0 / (7 μ g).
    let mu = 0.5;
    let g = 9.81;
    let m = material(0.5, mu);
    let p = params(&m, 0.1, Vec3::new(0.0, 0.0, -g));
    let cell = silo(5.5, 0.0);
    let v0 = 0.5;
    let z = R - equilibrium_overlap(&m, mass() * g);
    let mut s = scene(
        &[(Vec3::new(-20.0 * D, 0.0, z), Vec3::new(v0, 0.0, 0.0))],
        vec![floor(&cell, true)],
        Some(cell.width),
        m,
        p,
    );
    let t_expected = 2.0 * v0 / (7.0 * mu * g);
    loop {
        s.step().unwrap();
        // The friction force never exceeds μ times the normal force.
        let f = s.particles.force[0];
        let normal = f.z + mass() * g;
        assert!(f.x.abs() <= mu * normal.abs() * (1.0 + 1e-12));
        let slip = s.particles.vel[0].x - R * s.particles.omega[0].y;
        if slip <= 0.0 {
            let v = s.particles.vel[0].x;
            assert!(
                (s.time - t_expected).abs() <= 0.02 * t_expected,
                "t = {}",
                s.time
            );
            assert!(
                (v - 5.0 / 7.0 * v0).abs() <= 0.02 * 5.0 / 7.0 * v0,
                "v = {v}"
            );
            break;
        }
        assert!(s.time < 2.0 * t_expected, "never rolled");
    }
}

#[test]
fn coulomb_cap_holds_in_a_sheared_contact() {
    // A contact whose overlap breathes and whose tangential velocity rises, reverses
    // and falls: stick, slip and reversal, step after step.
    use silo::engine::contact::{hertz_mindlin, Kinematics};
    let m = material(0.5, 0.5);
    let c = silo::engine::material::ContactParams::new(&m);
    let dt = 1.4e-6;
    let mut xi = Vec3::ZERO;
    let mut slipped = 0;
    for k in 0..20_000 {
        let t = k as Real * dt;
        let overlap = 1e-6 * (1.5 + (t * 2e3).sin());
        let vt = 0.05 * (t * 300.0).sin() * Vec3::new(1.0, 0.3, 0.0);
        let kin = Kinematics {
            normal: Vec3::Z,
            overlap,
            v_rel: vt + Vec3::new(0.0, 0.0, 1e-3 * (t * 2e3).cos()),
            r_eff: 0.5 * R,
            m_eff: 0.5 * mass(),
        };
        let f = hertz_mindlin(&c, &kin, xi, dt);
        xi = f.spring;
        let lim = c.mu * f.normal_force.abs();
        assert!(f.tangential.length() <= lim * (1.0 + 1e-12), "step {k}");
        if f.tangential.length() >= lim * (1.0 - 1e-12) {
            slipped += 1;
        }
    }
    assert!(
        slipped > 1000,
        "the contact must slide part of the time: {slipped}"
    );
}
