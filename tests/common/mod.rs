//! Helpers shared by the integration tests: small scenes built by hand.
#![allow(dead_code)]

use silo::engine::geometry::{Cell, Container, Wall};
use silo::engine::material::Material;
use silo::engine::particles::Particles;
use silo::engine::scene::{Params, Scene};
use silo::math::{Real, Vec3};

/// Grain diameter and radius (m).
pub const D: Real = 1e-3;
/// Grain radius (m).
pub const R: Real = 0.5e-3;

/// Mass of one paper grain.
pub fn mass() -> Real {
    Material::PAPER.sphere_mass(R)
}

/// The paper's material with another restitution and friction.
pub fn material(e: Real, mu: Real) -> Material {
    Material {
        restitution: e,
        friction: mu,
        ..Material::PAPER
    }
}

/// Parameters with time step `fraction`·T_R and gravity `g`.
pub fn params(m: &Material, fraction: Real, g: Vec3) -> Params {
    Params {
        gravity: g,
        ..Params::for_grains(m, D, fraction)
    }
}

/// A scene with the given grains (position, velocity) and walls.
pub fn scene(
    grains: &[(Vec3, Vec3)],
    walls: Vec<Wall>,
    periodic: Option<Real>,
    m: Material,
    p: Params,
) -> Scene {
    let mut parts = Particles::new();
    for &(x, v) in grains {
        parts.push(x, R, m.sphere_mass(R));
        *parts.vel.last_mut().unwrap() = v;
    }
    Scene::new(parts, walls, periodic, m, p)
}

/// The paper's silo cell with outlet `outlet_d` (in d) and angle `angle`.
pub fn silo(outlet_d: Real, angle: Real) -> Cell {
    Cell::paper(Container::Silo, outlet_d, angle).unwrap()
}

/// The floor wall (index 2) of a cell, with the lid open or closed.
pub fn floor(cell: &Cell, closed: bool) -> Wall {
    cell.walls(closed)[2].clone()
}

/// Static overlap of a grain of material `m` pressed with force `f` on the floor:
/// f = (4/3) Y* √R δ^{3/2}, Y* the grain–floor one.
pub fn equilibrium_overlap(m: &Material, f: Real) -> Real {
    use silo::engine::material::{ContactParams, WallKind};
    let c = ContactParams::grain_wall_of(m, WallKind::Floor);
    silo::math::pow(f / (c.kn * R.sqrt()), 2.0 / 3.0)
}

/// `n` grains poured with `seed` into the paper's silo (D = 5.5 d, α = 30°), lid
/// closed, Δt = `fraction`·T_R.
pub fn poured(n: usize, seed: u64, m: Material, fraction: Real) -> Scene {
    let cell = Cell::paper(Container::Silo, 5.5, 30.0).unwrap();
    let grains = silo::pour::pour(&cell, &m, n, D, seed, 0.05).unwrap();
    Scene::new(
        grains,
        cell.walls(true),
        cell.periodic_x(),
        m,
        Params::for_grains(&m, D, fraction),
    )
}

/// A Python virtual environment under cargo's scratch folder for tests, `name`, with
/// `packages` installed from PyPI (once; pip skips what is there): its python3.
pub fn python_venv(name: &str, packages: &[&str]) -> std::path::PathBuf {
    use std::process::Command;
    let venv = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let py = venv.join("bin/python3");
    if !py.exists() {
        let ok = Command::new("python3")
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .expect("python3 on PATH")
            .success();
        assert!(ok, "python3 -m venv failed");
    }
    let ok = Command::new(&py)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ])
        .args(packages)
        .status()
        .unwrap()
        .success();
    assert!(ok, "pip install {packages:?} failed");
    py
}
