//! Saved, seeded grain states for benchmarks: a number measured on a fixture means
//! the same thing next month.
//!
//! Format, little-endian: the 8 bytes `SILOFIX1`, the grain count (u64), then per
//! grain its id (u32), position, velocity, angular velocity (3 × f64 each), radius and
//! mass (f64). Forces and springs are not stored; they are recomputed on load.

use crate::engine::geometry::{Cell, Container};
use crate::engine::material::Material;
use crate::engine::particles::Particles;
use crate::engine::pipeline::StepError;
use crate::engine::scene::{Params, Scene};
use crate::math::{Real, Vec3};
use crate::pour::pour;
use std::io::{self, Write};
use std::path::Path;

const MAGIC: &[u8; 8] = b"SILOFIX1";

/// Writes the grains of `p` to `path` (through a temporary file and a rename).
pub fn save(p: &Particles, path: &Path) -> io::Result<()> {
    let mut buf = Vec::with_capacity(16 + p.len() * 92);
    buf.extend_from_slice(MAGIC);
    buf.extend_from_slice(&(p.len() as u64).to_le_bytes());
    for i in 0..p.len() {
        buf.extend_from_slice(&p.id[i].to_le_bytes());
        for v in [p.pos[i], p.vel[i], p.omega[i]] {
            for c in v.to_array() {
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
        buf.extend_from_slice(&p.radius[i].to_le_bytes());
        buf.extend_from_slice(&p.mass[i].to_le_bytes());
    }
    let tmp = path.with_extension("tmp");
    crate::record::create_new(&tmp)?.write_all(&buf)?;
    std::fs::rename(tmp, path)
}

/// Reads grains written by [`save`]: at most [`crate::manifest::MAX_GRAINS`], every
/// value finite, every grain's diameter in a manifest's `grain_diameter` range and its
/// mass positive. An error names the file (and the grain).
pub fn load(path: &Path) -> io::Result<Particles> {
    let bad = |what: String| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{}: {what}", path.display()),
        )
    };
    let max_grains = crate::manifest::MAX_GRAINS as u64;
    // Read no further than the largest fixture allowed (a device file never ends).
    let limit = 16 + 92 * max_grains;
    let bytes = crate::record::read_at_most(path, limit)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return Err(bad("not a silo fixture (no SILOFIX1 header)".into()));
    }
    let n = u64::from_le_bytes(bytes[8..16].try_into().unwrap());
    if n > max_grains {
        return Err(bad(format!("{n} grains: at most {max_grains}")));
    }
    let n = n as usize;
    if bytes.len() != 16 + n * 92 {
        return Err(bad(format!(
            "{} bytes where {n} grains take {}: truncated or damaged",
            bytes.len(),
            16 + n * 92
        )));
    }
    let mut p = Particles::new();
    let f = |k: usize| f64::from_le_bytes(bytes[k..k + 8].try_into().unwrap());
    for i in 0..n {
        let b = 16 + i * 92;
        let id = u32::from_le_bytes(bytes[b..b + 4].try_into().unwrap());
        let v = |k: usize| Vec3::new(f(b + 4 + 24 * k), f(b + 12 + 24 * k), f(b + 20 + 24 * k));
        let (radius, mass) = (f(b + 76), f(b + 84));
        let grain = |what: String| bad(format!("grain {i} (id {id}): {what}"));
        if ![v(0), v(1), v(2)].iter().all(|v| v.is_finite()) {
            return Err(grain("a position or velocity is not finite".into()));
        }
        if let Err(range) = crate::manifest::in_range("grain_diameter", 2.0 * radius) {
            return Err(grain(format!("diameter {:e} m: {range}", 2.0 * radius)));
        }
        if !(mass.is_finite() && mass > 0.0) {
            return Err(grain(format!("mass {mass:e} kg: > 0")));
        }
        if id == u32::MAX {
            return Err(grain(format!("id: below {}", u32::MAX)));
        }
        p.push(v(0), radius, mass);
        *p.vel.last_mut().unwrap() = v(1);
        *p.omega.last_mut().unwrap() = v(2);
        *p.id.last_mut().unwrap() = id;
        p.next_id = p.next_id.max(id + 1);
    }
    Ok(p)
}

/// The cell of the `silo_5k` fixtures: the paper's silo, D = 5.5 d, α = 0.
pub fn silo_5k_cell() -> Cell {
    Cell::paper(Container::Silo, 5.5, 0.0).expect("paper geometry")
}

/// The scene of a `silo_5k` fixture: its grains in [`silo_5k_cell`], lid closed,
/// paper material, Δt = 0.1 T_R.
pub fn silo_5k_scene(grains: Particles) -> Scene {
    let cell = silo_5k_cell();
    let m = Material::PAPER;
    Scene::new(
        grains,
        cell.walls(true),
        cell.periodic_x(),
        m,
        Params::for_grains(&m, 1e-3, 0.1),
    )
}

/// Makes the settled `silo_5k` bed: 5000 grains poured with `seed` into
/// [`silo_5k_cell`] and settled until the fastest grain is slower than 1e-3 m/s or
/// `max_time` seconds have passed.
pub fn settle_silo_5k(seed: u64, max_time: Real) -> Result<Scene, StepError> {
    let cell = silo_5k_cell();
    let grains = pour(&cell, &Material::PAPER, 5000, 1e-3, seed, 0.05).expect("pour");
    let mut s = silo_5k_scene(grains);
    let check = (0.01 / s.params.dt).round() as u64;
    while s.time < max_time {
        s.run_steps(check)?;
        if s.particles.max_speed() < 1e-3 {
            break;
        }
    }
    Ok(s)
}

/// The scene of a flowing `silo_5k` fixture: its grains in [`silo_5k_cell`] with the
/// outlet open and grains removed 5 d below the lip, paper material, Δt = 0.1 T_R.
pub fn silo_5k_flowing_scene(grains: Particles) -> Scene {
    let cell = silo_5k_cell();
    let mut s = silo_5k_scene(grains);
    s.set_walls(cell.walls(false));
    s.params.remove_below = Some(cell.lip_z() - 5e-3);
    s
}

/// Makes the flowing `silo_5k` fixture from the settled one: the outlet opened and
/// `time` seconds of discharge, so that contacts are the real mix of sliding, rolling
/// and colliding.
pub fn flow_silo_5k(settled: Particles, time: Real) -> Result<Scene, StepError> {
    let mut s = silo_5k_flowing_scene(settled);
    let steps = (time / s.params.dt).round() as u64;
    s.run_steps(steps)?;
    Ok(s)
}

/// Scenes of `n` grains for the scaling table, all from the settled `silo_5k` bed: the
/// lowest `n` grains of it for `n` ≤ 5000 (cutting in height makes no overlap), and
/// `n / 5000` copies of it side by side in a periodic cell `n / 5000` times as wide
/// for multiples of 5000. The lid is closed and the floor flat, so every grain sees
/// the same kind of neighbourhood whatever `n`.
pub fn scaling_scene(settled: &Particles, n: usize) -> Option<Scene> {
    let w0 = silo_5k_cell().width;
    let m = Material::PAPER;
    let mut p = Particles::new();
    let copies = if n <= settled.len() {
        1
    } else {
        n / settled.len()
    };
    if copies * settled.len() != n && n > settled.len() {
        return None;
    }
    let w = w0 * copies as Real;
    if n <= settled.len() {
        let mut order: Vec<usize> = (0..settled.len()).collect();
        order.sort_by(|&a, &b| settled.pos[a].z.total_cmp(&settled.pos[b].z));
        let mut keep: Vec<usize> = order[..n].to_vec();
        keep.sort();
        for i in keep {
            p.push(settled.pos[i], settled.radius[i], settled.mass[i]);
        }
    } else {
        for c in 0..copies {
            for i in 0..settled.len() {
                let mut x = settled.pos[i];
                x.x += w0 * c as Real - 0.5 * (w - w0);
                p.push(x, settled.radius[i], settled.mass[i]);
            }
        }
    }
    let cell =
        crate::engine::geometry::Cell::new(Container::Silo, w, 1.1e-3, 5.5e-3, 0.0, 0.5e-3, 1e-3)
            .ok()?;
    Some(Scene::new(
        p,
        cell.walls(true),
        cell.periodic_x(),
        m,
        Params::for_grains(&m, 1e-3, 0.1),
    ))
}
