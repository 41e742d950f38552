//! Closed-form checks of the contact law: restitution, contact duration, sliding.

mod common;
use common::*;
use silo::engine::geometry::Wall;
use silo::engine::material::{Elasticity, Material, WallKind, WallKinds, WallMaterial};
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

/// What a grain of material `m` thrown normally at speed `v` at a wall shows, gravity
/// off, with Δt = `fraction`·T_R, by the time it leaves or by 1 ms.
struct Drop {
    /// Time from the first step that ends touching to the first that ends apart (s);
    /// `None` if still touching at 1 ms.
    duration: Option<Real>,
    /// The largest overlap at the end of a step (m).
    max_overlap: Real,
    /// The overlap at the end (m).
    last_overlap: Real,
    /// The velocity along the wall's normal at the end / the speed before: the
    /// restitution once the grain has left.
    restitution: Real,
    /// The time step (s).
    dt: Real,
    /// Whether it ever touched another of the walls.
    touched_other: bool,
}

/// A grain of material `m` started at `at` with speed `v` against the normal `n` of
/// wall `target` of `walls` (which it must reach before any other): what
/// [`Drop`] says.
fn impact(
    m: Material,
    walls: &[Wall],
    target: usize,
    at: Vec3,
    n: Vec3,
    v: Real,
    fraction: Real,
) -> Drop {
    let p = params(&m, fraction, Vec3::ZERO);
    let mut s = scene(&[(at, -v * n)], walls.to_vec(), None, m, p);
    let (mut start, mut end, mut max_overlap) = (None, None, 0.0);
    let (mut overlap, mut touched_other) = (0.0, false);
    while end.is_none() && s.time < 1e-3 {
        s.step().unwrap();
        let x = s.particles.pos[0];
        overlap = walls[target].contact(x, R).map_or(0.0, |c| c.overlap);
        touched_other |= (0..walls.len()).any(|w| w != target && walls[w].contact(x, R).is_some());
        max_overlap = Real::max(max_overlap, overlap);
        match (start, overlap > 0.0) {
            (None, true) => start = Some(s.time),
            (Some(_), false) => end = Some(s.time),
            _ => {}
        }
    }
    Drop {
        duration: end.map(|end| end - start.unwrap()),
        max_overlap,
        last_overlap: overlap,
        restitution: s.particles.vel[0].dot(n) / v,
        dt: p.dt,
        touched_other,
    }
}

/// [`impact`] on the plane z = 0, dropped from just above it.
fn drop_on_plane(m: Material, v: Real, fraction: Real) -> Drop {
    let plane = Wall::Plane {
        normal: Vec3::Z,
        offset: 0.0,
    };
    impact(
        m,
        &[plane],
        0,
        Vec3::new(0.0, 0.0, 1.01 * R),
        Vec3::Z,
        v,
        fraction,
    )
}

/// Hertz's undamped normal impact at speed `v` with effective values Y*, R*, m*:
/// (δ_max, t_c). Energy, ½ m* v² = (8/15) Y* √R* δ_max^{5/2}, gives
/// δ_max = (15 m* v² / (16 Y* √R*))^{2/5}; the time in contact is
/// t_c = 2 ∫₀^δmax dδ / √(v² − (16/15)(Y*√R*/m*) δ^{5/2}) = 2 (δ_max / v) I, with
/// I = ∫₀¹ dx / √(1 − x^{5/2}) = (2/5) B(2/5, 1/2) = (2/5) Γ(2/5) Γ(1/2) / Γ(9/10)
/// = 1.4716376: t_c = 2.9432752 δ_max / v = 2.8682657 (m*² / (R* Y*² v))^{1/5}.
fn hertz_impact(y_eff: Real, r_eff: Real, m_eff: Real, v: Real) -> (Real, Real) {
    let max = pow(15.0 * m_eff * v * v / (16.0 * y_eff * r_eff.sqrt()), 0.4);
    (max, 2.0 * 1.4716376 * max / v)
}

/// Compares a drop with [`hertz_impact`] at the effective modulus `y_eff` (R* = R and
/// m* = m on a wall). The duration is measured in whole steps, each end within one
/// step after the true instant, so to Δt, plus the integrator's O(Δt²) error (below
/// 1e-3 at ~500 steps a contact); the overlap's sampled maximum misses the true one by
/// (5/8)(vΔt/δ_max)² relative (≈ 1e-6 here), so 1e-3 covers the integrator.
fn assert_hertz(m: Material, y_eff: Real) {
    assert_hertz_with(y_eff, |v| drop_on_plane(m, v, 0.005));
}

/// [`assert_hertz`] for the impacts `drop(v)` at 0.5, 1 and 2 m/s.
fn assert_hertz_with(y_eff: Real, drop: impl Fn(Real) -> Drop) {
    for v in [0.5, 1.0, 2.0] {
        let d = drop(v);
        let (max, t_c) = hertz_impact(y_eff, R, mass(), v);
        let t = d.duration.expect("the grain leaves");
        assert!(
            (t - t_c).abs() <= d.dt + 1e-3 * t_c,
            "v = {v}: t_c {t} vs {t_c} (Δt {})",
            d.dt
        );
        assert!(
            (d.max_overlap - max).abs() <= 1e-3 * max,
            "v = {v}: δ_max {} vs {max}",
            d.max_overlap
        );
        assert!((d.restitution - 1.0).abs() < 1e-3, "e = {}", d.restitution);
        assert!(!d.touched_other, "v = {v}: it touched another wall");
    }
}

/// The paper's grains (e = 1 on the wall, undamped) on a wall of material `wall`.
fn on_wall(elasticity: Elasticity, restitution: Real) -> Material {
    Material {
        wall: Some(WallMaterial {
            elasticity,
            restitution,
            friction: 0.5,
        }),
        // The grains' own restitution must not enter a grain–wall contact.
        ..material(0.3, 0.5)
    }
}

#[test]
fn a_sphere_on_a_rigid_plane_matches_hertz() {
    // Rigid: Y* = Y / (1 − ν²), the grain's alone.
    let m = Material::PAPER;
    assert_hertz(
        on_wall(Elasticity::Rigid, 1.0),
        m.young / (1.0 - m.poisson * m.poisson),
    );
}

#[test]
fn a_sphere_on_a_wall_of_another_material_matches_hertz() {
    // 1/Y* = (1 − ν₁²)/Y₁ + (1 − ν₂²)/Y₂, here 0.75e-8 + 0.9375e-8.
    let (young, poisson) = (1e8, 0.25);
    let wall = Elasticity::Elastic { young, poisson };
    let m = Material::PAPER;
    let y_eff = 1.0 / ((1.0 - m.poisson * m.poisson) / m.young + (1.0 - poisson * poisson) / young);
    assert!((y_eff - 5.9259e7).abs() < 1e3);
    assert_hertz(on_wall(wall, 1.0), y_eff);
    // Damped, it bounces with the wall's restitution, not the grains' (0.3).
    for v in [0.1, 1.0] {
        let e = drop_on_plane(on_wall(wall, 0.8), v, 0.005).restitution;
        assert!((e - 0.8).abs() <= 0.01 * 0.8, "v = {v}: e = {e}");
    }
}

/// The grains' material (restitution 0.3) with every wall of `wall`'s stiff steel-like
/// one but the plates, which are `plates`, and the floor, `floor`: a contact that took
/// the grains' or `wall`'s material, or the other kind's, would show it.
fn plates_and_floor(plates: WallMaterial, floor: WallMaterial) -> Material {
    let steel = Elasticity::Elastic {
        young: 2e11,
        poisson: 0.3,
    };
    Material {
        wall: Some(WallMaterial {
            elasticity: steel,
            restitution: 0.6,
            friction: 0.7,
        }),
        wall_kinds: WallKinds {
            plates: Some(plates),
            floor: Some(floor),
            sides: None,
        },
        ..material(0.3, 0.5)
    }
}

/// Plates and floor of different materials in the closed silo: a grain dropped onto
/// the floor between the plates meets Hertz's closed forms with the floor's Y*, one
/// thrown across the gap at a plate with the plate's, each bounces with its own wall's
/// e, and swapping the two materials swaps the results.
#[test]
fn each_wall_kind_has_its_own_material() {
    let m = Material::PAPER;
    let (young, poisson) = (1e8, 0.25);
    let elastic = WallMaterial {
        elasticity: Elasticity::Elastic { young, poisson },
        restitution: 1.0,
        friction: 0.5,
    };
    let rigid = WallMaterial {
        elasticity: Elasticity::Rigid,
        ..elastic
    };
    let grain = (1.0 - m.poisson * m.poisson) / m.young;
    let y_rigid = 1.0 / grain;
    let y_mixed = 1.0 / (grain + (1.0 - poisson * poisson) / young);
    let walls = silo(5.5, 0.0).walls(true);
    assert_eq!(walls.len(), 3);
    // Impacts on wall `target` from `at` along its normal `n`, of material m.
    let walls = &walls;
    let toward = |target: usize, at: Vec3, n: Vec3| {
        move |m: Material| move |v| impact(m, walls, target, at, n, v, 0.005)
    };
    // Onto the floor (wall 2), midway between the plates, well away from them; from
    // mid-gap across to the plate at y = +l/2 (wall 1, normal −y), far above the floor.
    let onto_floor = toward(2, Vec3::new(10.0 * D, 0.0, 1.01 * R), Vec3::Z);
    let at_plate = toward(1, Vec3::new(10.0 * D, 0.0, 20.0 * D), Vec3::NEG_Y);
    let glass_on_rigid = plates_and_floor(elastic, rigid);
    assert_hertz_with(y_rigid, onto_floor(glass_on_rigid));
    assert_hertz_with(y_mixed, at_plate(glass_on_rigid));
    let rigid_on_glass = plates_and_floor(rigid, elastic);
    assert_hertz_with(y_mixed, onto_floor(rigid_on_glass));
    assert_hertz_with(y_rigid, at_plate(rigid_on_glass));
    // Damped, each kind's own restitution: plates 0.8, floor 0.4 (the grains' 0.3,
    // `wall`'s 0.6).
    let damped = plates_and_floor(
        WallMaterial {
            restitution: 0.8,
            ..elastic
        },
        WallMaterial {
            restitution: 0.4,
            ..rigid
        },
    );
    for v in [0.1, 1.0] {
        let floor = onto_floor(damped)(v).restitution;
        assert!(
            (floor - 0.4).abs() <= 0.01 * 0.4,
            "v = {v}: floor e = {floor}"
        );
        let plate = at_plate(damped)(v).restitution;
        assert!(
            (plate - 0.8).abs() <= 0.01 * 0.8,
            "v = {v}: plate e = {plate}"
        );
    }
}

/// e = 0 is allowed, with β = −1 (the limit of ln e / √(ln²e + π²)), and the dampings
/// stay finite; but β(e) is the linear spring–dashpot's relation, and the Hertz law
/// with β = −1 is not perfectly plastic. Unclamped (the paper's law), the grain never
/// leaves: the damping force turns attractive as it moves out and holds it, its overlap
/// and outward speed fading (by 1 ms, ~30 contact times: overlap 1e-4 of its maximum,
/// speed a few 1e-6 of the impact's). Clamped at zero, it leaves with e = 0.135 at
/// every speed (the law has no velocity scale).
#[test]
fn e_zero_is_not_perfectly_plastic() {
    let m = on_wall(Elasticity::Rigid, 0.0);
    assert_eq!(
        silo::engine::material::ContactParams::grain_wall(&m).beta,
        -1.0
    );
    for v in [0.1, 1.0] {
        let d = drop_on_plane(m, v, 0.005);
        assert_eq!(d.duration, None, "v = {v}: the grain left");
        assert!(d.last_overlap > 0.0 && d.last_overlap < 1e-3 * d.max_overlap);
        assert!(
            d.restitution > 0.0 && d.restitution < 1e-4,
            "v = {v}: {}",
            d.restitution
        );
    }
    let clamped = Material {
        clamp_normal: true,
        ..m
    };
    for v in [0.1, 1.0] {
        let d = drop_on_plane(clamped, v, 0.005);
        assert!(d.duration.is_some(), "v = {v}: the grain stayed");
        assert!(
            (d.restitution - 0.135).abs() < 1e-3,
            "v = {v}: e = {}",
            d.restitution
        );
    }
}

/// A sphere sliding at v0 without spin on the floor, of material `m`: friction μmg
/// (μ the floor's) decelerates it and spins it up until v = Rω, at v = (5/7) v0 after
/// t = 2 v0 / (7 μ g).
fn rolls_at_five_sevenths(m: Material) {
    let mu = m.wall_of(WallKind::Floor).friction;
    let g = 9.81;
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
                "μ = {mu}: t = {}",
                s.time
            );
            assert!(
                (v - 5.0 / 7.0 * v0).abs() <= 0.02 * 5.0 / 7.0 * v0,
                "μ = {mu}: v = {v}"
            );
            break;
        }
        assert!(s.time < 2.0 * t_expected, "never rolled");
    }
}

#[test]
fn sliding_grain_starts_rolling_at_five_sevenths() {
    rolls_at_five_sevenths(material(0.5, 0.5));
    // On a rigid wall of its own friction, the wall's μ sets the time, not the grains'.
    rolls_at_five_sevenths(Material {
        wall: Some(WallMaterial {
            elasticity: Elasticity::Rigid,
            restitution: 0.5,
            friction: 0.2,
        }),
        ..material(0.5, 0.5)
    });
    // On a floor of its own μ, the floor's: not the plates' nor `wall`'s.
    let floor = WallMaterial {
        elasticity: Elasticity::Rigid,
        restitution: 0.5,
        friction: 0.2,
    };
    let m = plates_and_floor(
        WallMaterial {
            friction: 0.9,
            ..floor
        },
        floor,
    );
    assert_eq!(
        (m.wall_of(WallKind::Floor).friction, m.walls().friction),
        (0.2, 0.7)
    );
    rolls_at_five_sevenths(m);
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
