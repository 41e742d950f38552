//! Seeded insertion of grains at random, non-overlapping positions (SPEC §6.1).

use crate::engine::geometry::{Cell, Container};
use crate::engine::material::Material;
use crate::engine::particles::Particles;
use crate::math::{radians, tan, Real, Vec3};
use crate::rng::Stream;

/// Places `n` grains of diameter `d` in `cell`, above its floor (lid closed), at
/// random positions drawn from a ChaCha8 stream seeded with `seed` (three uniform
/// samples a candidate, x, y, z, by [`Stream::uniform`]), at least
/// `d·(1 + gap)` apart. The region's height is chosen so that grains fill about 30% of
/// its cross-section; grains are drawn one by one by rejection.
///
/// The result depends on `(cell, n, d, seed, gap)` only.
pub fn pour(
    cell: &Cell,
    material: &Material,
    n: usize,
    d: Real,
    seed: u64,
    gap: Real,
) -> Result<Particles, String> {
    let mut rng = Stream::new(seed);
    let r = 0.5 * d;
    let w = cell.width;
    let half_gap = 0.5 * cell.gap - r;
    let slope = match cell.container {
        Container::Silo => 0.0,
        Container::Hopper => tan(radians(cell.angle_deg)),
    };
    let floor = |x: Real| (x.abs() - 0.5 * cell.outlet).max(0.0) * slope;
    // Area taken by the hopper's walls below the fill, up to the wall height.
    let wall_top = floor(0.5 * w);
    let wall_area = 2.0 * 0.5 * (0.5 * w - 0.5 * cell.outlet) * wall_top;
    let fill = 0.30;
    let height = (n as Real * std::f64::consts::PI * r * r / fill + wall_area) / w + 2.0 * d;

    // A grid of cells of side ≥ d (1+gap) holding the slots already placed.
    let min_dist = d * (1.0 + gap);
    let cx = ((w / min_dist).floor() as usize).max(1);
    let cz = ((height / min_dist).floor() as usize + 1).max(1);
    let (csx, csz) = (w / cx as Real, height / (cz - 1).max(1) as Real);
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); cx * cz];
    let mut p = Particles::new();
    let mass = material.sphere_mass(r);
    let (x_lo, x_hi) = match cell.container {
        Container::Silo => (-0.5 * w, 0.5 * w),
        Container::Hopper => (-0.5 * w + r, 0.5 * w - r),
    };
    let periodic = cell.periodic_x();
    let mut attempts = 0u64;
    while p.len() < n {
        let x = rng.uniform(x_lo, x_hi);
        let y = if half_gap > 0.0 {
            rng.uniform(-half_gap, half_gap)
        } else {
            0.0
        };
        let z = rng.uniform(0.0, height);
        attempts += 1;
        if attempts > 10_000 * n as u64 {
            return Err(format!(
                "could not place {n} grains without overlap (placed {})",
                p.len()
            ));
        }
        if z < floor(x) + r * (1.0 + slope * slope).sqrt() {
            continue;
        }
        let q = Vec3::new(x, y, z);
        let gx = (((x + 0.5 * w) / csx) as usize).min(cx - 1);
        let gz = ((z / csz) as usize).min(cz - 1);
        let mut free = true;
        'search: for dz in -1i64..=1 {
            let zz = gz as i64 + dz;
            if zz < 0 || zz >= cz as i64 {
                continue;
            }
            for dx in -1i64..=1 {
                let mut xx = gx as i64 + dx;
                if periodic.is_some() {
                    xx = crate::engine::periodic::wrap_cell(xx, cx);
                } else if xx < 0 || xx >= cx as i64 {
                    continue;
                }
                for &s in &grid[zz as usize * cx + xx as usize] {
                    let mut dv = q - p.pos[s as usize];
                    dv.x = crate::engine::periodic::wrap_dx(dv.x, periodic);
                    if dv.length_squared() < min_dist * min_dist {
                        free = false;
                        break 'search;
                    }
                }
            }
        }
        if free {
            grid[gz * cx + gx].push(p.len() as u32);
            p.push(q, r, mass);
        }
    }
    Ok(p)
}
