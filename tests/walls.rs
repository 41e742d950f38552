//! Grains on the exact wall primitives: the bevel's slant, the outlet lip, plates,
//! and the rule that a shared edge never pushes twice.

mod common;
use common::*;
use silo::engine::geometry::{Cell, Container, Wall};
use silo::math::{cos, radians, sin, Real, Vec3};

/// Lets one grain settle under gravity `g` from `start` and returns its final state
/// after `steps` steps: (position, velocity, the wall force = total − m g).
fn settle(cell: &Cell, start: Vec3, g: Vec3, steps: u64) -> (Vec3, Vec3, Vec3) {
    let m = material(0.5, 0.5);
    let p = params(&m, 0.1, g);
    let mut s = scene(&[(start, Vec3::ZERO)], vec![floor(cell, false)], None, m, p);
    s.run_steps(steps).unwrap();
    let f = s.particles.force[0] - mass() * g;
    (s.particles.pos[0], s.particles.vel[0], f)
}

fn assert_equilibrium(f: Vec3, v: Vec3, g: Vec3, normal: Vec3) {
    let w = mass() * g;
    assert!(
        (f + w).length() <= 1e-6 * w.length(),
        "force {f:?} vs weight {w:?}"
    );
    assert!(v.length() < 1e-6, "still moving: {v:?}");
    let angle = f.normalize().angle_between(normal);
    assert!(angle < 1e-9, "normal off by {angle} rad");
}

#[test]
fn grain_rests_on_the_bevel_slant() {
    // Gravity pointing into the slant: the only equilibrium is on the slant's normal.
    for alpha in [20.0, 45.0, 70.0] {
        let cell = silo(5.5, alpha);
        let a = radians(alpha);
        let n = Vec3::new(-sin(a), 0.0, cos(a));
        let g = -9.81 * n;
        // Middle of the slant, one radius out along its normal.
        let mid_x = 0.5 * cell.outlet + 0.5 * cell.bevel_run;
        let mid = Vec3::new(mid_x, 0.0, cell.lip_z() + 0.5 * cell.bevel_run * a.tan());
        let (x, v, f) = settle(&cell, mid + R * n, g, 20_000);
        assert_equilibrium(f, v, g, n);
        // It rests where the Hertz overlap balances its weight.
        let depth = R - (x - mid).dot(n);
        let expected = equilibrium_overlap(&material(0.5, 0.5), mass() * 9.81);
        assert!(
            (depth - expected).abs() < 1e-6 * expected + 1e-12,
            "{depth} vs {expected}"
        );
    }
}

#[test]
fn grain_rests_on_the_outlet_lip_edge() {
    // Gravity pointing at the lip edge from inside the outlet: the contact is with the
    // edge, the normal runs from the edge to the centre.
    for alpha in [0.0, 30.0, 60.0] {
        let cell = silo(5.5, alpha);
        let lip = Vec3::new(0.5 * cell.outlet, 0.0, cell.lip_z());
        for dir in [
            Vec3::new(-1.0, 0.0, 0.2),
            Vec3::new(-1.0, 0.0, -0.5),
            Vec3::NEG_X,
        ] {
            let n = dir.normalize();
            let g = -9.81 * n;
            let (_, v, f) = settle(&cell, lip + R * n, g, 20_000);
            assert_equilibrium(f, v, g, n);
        }
    }
    // With real gravity, a grain straight above the sharp lip sits on it.
    let cell = silo(5.5, 0.0);
    let g = Vec3::new(0.0, 0.0, -9.81);
    let lip = Vec3::new(0.5 * cell.outlet, 0.0, 0.0);
    let (_, v, f) = settle(&cell, lip + R * Vec3::Z, g, 20_000);
    assert_equilibrium(f, v, g, Vec3::Z);
}

/// Distance from q to the segment a–b, written independently of the engine.
fn segment_distance(a: (Real, Real), b: (Real, Real), q: (Real, Real)) -> Real {
    let (dx, dz) = (b.0 - a.0, b.1 - a.1);
    let t = (((q.0 - a.0) * dx + (q.1 - a.1) * dz) / (dx * dx + dz * dz)).clamp(0.0, 1.0);
    let (px, pz) = (a.0 + t * dx, a.1 + t * dz);
    ((q.0 - px).powi(2) + (q.1 - pz).powi(2)).sqrt()
}

#[test]
fn each_floor_point_has_one_contact_at_the_true_distance() {
    // Around the bevelled lip the floor is one convex solid: its contact must be at
    // the exact distance to the solid, whatever feature (face, lip, bevel top) is
    // closest, so a grain on a shared edge is pushed once, continuously.
    for (container, alpha) in [
        (Container::Silo, 0.0),
        (Container::Silo, 45.0),
        (Container::Hopper, 30.0),
    ] {
        let cell = Cell::paper(container, 5.5, alpha).unwrap();
        let wall = floor(&cell, false);
        let a = radians(alpha);
        let half = 0.5 * cell.outlet;
        let zeta = cell.depth();
        // The boundary of the solid near the outlet, as long segments.
        let far = 30.0 * D;
        let edges: Vec<((Real, Real), (Real, Real))> = match container {
            Container::Silo => vec![
                ((half, -zeta), (far, -zeta)),
                ((half, -zeta), (half + cell.bevel_run, 0.0)),
                ((half + cell.bevel_run, 0.0), (far, 0.0)),
            ],
            Container::Hopper => vec![
                ((half, 0.0), (far, 0.0)),
                ((half, 0.0), (half + far * cos(a), far * sin(a))),
            ],
        };
        let true_distance = |q| {
            edges
                .iter()
                .map(|&(a, b)| segment_distance(a, b, q))
                .fold(Real::MAX, Real::min)
        };
        let mut touched = 0;
        for i in 0..60 {
            for j in 0..60 {
                let x = half - 1.0 * D + i as Real * 2.5 * D / 60.0;
                let z = -zeta - 1.0 * D + j as Real * (zeta + 2.0 * D) / 60.0;
                let inside = match container {
                    Container::Silo => {
                        x >= half && z <= 0.0 && z >= -zeta && z <= -zeta + (x - half) * a.tan()
                    }
                    Container::Hopper => x >= half && z <= (x - half) * a.tan() && z >= 0.0,
                };
                if inside {
                    continue;
                }
                for sign in [1.0, -1.0] {
                    let p = Vec3::new(sign * x, 0.0, z);
                    let dist = true_distance((x, z));
                    match wall.contact(p, R) {
                        Some(c) => {
                            touched += 1;
                            assert!(
                                ((R - c.overlap) - dist).abs() < 1e-12 * D,
                                "{container:?} {alpha}: at {p:?} distance {} vs {dist}",
                                R - c.overlap
                            );
                            assert!((c.normal.length() - 1.0).abs() < 1e-12);
                            // The left side is the mirror image of the right.
                            let m = wall.contact(Vec3::new(x, 0.0, z), R).unwrap();
                            assert_eq!(c.overlap, m.overlap);
                            assert_eq!(c.normal, Vec3::new(sign * m.normal.x, 0.0, m.normal.z));
                        }
                        None => assert!(
                            !(1e-15..R * (1.0 - 1e-12)).contains(&dist),
                            "{container:?} {alpha}: missed {p:?} at {dist}"
                        ),
                    }
                }
            }
        }
        assert!(touched > 200, "{touched}");
    }
}

#[test]
fn a_grain_in_a_concave_corner_touches_both_walls() {
    // The closed hopper: lid and inclined wall meet at a concave corner, two walls.
    let cell = Cell::paper(Container::Hopper, 5.5, 30.0).unwrap();
    let walls = cell.walls(true);
    let p = Vec3::new(0.5 * cell.outlet - 0.1 * D, 0.0, 0.45 * D);
    let touching: Vec<usize> = (0..walls.len())
        .filter(|&w| walls[w].contact(p, R).is_some())
        .collect();
    assert_eq!(touching.len(), 2, "{touching:?}");
    // At α = 0 the closed hopper is one flat floor: one contact, never two.
    let flat = Cell::paper(Container::Hopper, 5.5, 0.0)
        .unwrap()
        .walls(true);
    for x in [2.74, 2.75, 2.76] {
        let p = Vec3::new(x * D, 0.0, 0.45 * D);
        assert_eq!(flat.iter().filter(|w| w.contact(p, R).is_some()).count(), 1);
    }
    // A plate and the floor meet at a concave edge: a grain in it touches both.
    let silo_walls = silo(5.5, 0.0).walls(true);
    let p = Vec3::new(10.0 * D, 0.055 * D, 0.45 * D);
    assert_eq!(
        silo_walls
            .iter()
            .filter(|w| w.contact(p, R).is_some())
            .count(),
        2
    );
    assert!(matches!(silo_walls[1], Wall::Plane { .. }));
}

/// Every wall of every cell is of the kind a researcher names it: the two plates, the
/// floor (the outlet's profile, the hopper's inclined walls, the lid), the hopper's
/// side walls; a kind keeps its index when the lid is removed.
#[test]
fn every_wall_is_of_its_kind() {
    use silo::engine::geometry::WallKind::{self, Floor, Plates, Sides};
    let kinds = |c: Container, alpha: Real, closed: bool| -> Vec<WallKind> {
        let cell = Cell::paper(c, 5.5, alpha).unwrap();
        cell.walls(closed).iter().map(Wall::kind).collect()
    };
    for alpha in [0.0, 30.0] {
        for closed in [true, false] {
            assert_eq!(
                kinds(Container::Silo, alpha, closed),
                [Plates, Plates, Floor]
            );
        }
        assert_eq!(
            kinds(Container::Hopper, alpha, false),
            [Plates, Plates, Floor, Sides, Sides]
        );
    }
    assert_eq!(
        kinds(Container::Hopper, 0.0, true),
        [Plates, Plates, Floor, Sides, Sides]
    );
    assert_eq!(
        kinds(Container::Hopper, 30.0, true),
        [Plates, Plates, Floor, Sides, Sides, Floor]
    );
    // A bare plane: a horizontal or inclined one is a floor, a vertical one facing y a
    // plate, one facing x a side wall.
    let plane = |normal: Vec3| {
        Wall::Plane {
            normal,
            offset: 0.0,
        }
        .kind()
    };
    assert_eq!(plane(Vec3::Z), Floor);
    assert_eq!(plane(Vec3::new(0.6, 0.0, 0.8)), Floor);
    assert_eq!(plane(Vec3::NEG_Y), Plates);
    assert_eq!(plane(Vec3::new(0.6, 0.8, 0.0)), Sides);
}
