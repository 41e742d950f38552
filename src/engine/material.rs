//! Material values and the contact constants derived from them once, at setup.
//!
//! SPEC §2–3. Every grain and every wall share one material (the paper's walls have
//! the grains' Y and ν), so the effective moduli are the same for grain–grain and
//! grain–wall contacts; only the effective radius and mass differ.

use crate::math::{ln, Real};
use serde::{Deserialize, Serialize};

/// Bulk material of grains and walls.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Density ρ (kg/m³).
    pub density: Real,
    /// Young's modulus Y (Pa).
    pub young: Real,
    /// Poisson ratio ν.
    pub poisson: Real,
    /// Normal coefficient of restitution e, in (0, 1].
    pub restitution: Real,
    /// Coulomb friction coefficient μ ≥ 0.
    pub friction: Real,
    /// Clamp the normal force at zero (LIGGGHTS `limitForce on`). Off in the paper.
    #[serde(default)]
    pub clamp_normal: bool,
}

impl Material {
    /// The paper's glass-like spheres: ρ = 2500, Y = 1e8, ν = 0.5, e = 0.5, μ = 0.5.
    pub const PAPER: Material = Material {
        density: 2500.0,
        young: 1e8,
        poisson: 0.5,
        restitution: 0.5,
        friction: 0.5,
        clamp_normal: false,
    };

    /// Shear modulus G = Y / (2(1+ν)).
    pub fn shear_modulus(&self) -> Real {
        self.young / (2.0 * (1.0 + self.poisson))
    }

    /// Mass of a sphere of radius `r`: m = (4/3)πρr³.
    pub fn sphere_mass(&self, r: Real) -> Real {
        4.0 / 3.0 * std::f64::consts::PI * self.density * r * r * r
    }

    /// Rayleigh time T_R = πR√(ρ/G) / (0.1631ν + 0.8766) of a grain of radius `r`.
    ///
    /// ```
    /// # use silo::engine::material::Material;
    /// let t = Material::PAPER.rayleigh_time(0.5e-3);
    /// assert!((t - 1.4198e-5).abs() < 1e-9); // SPEC §3: 1.42e-5 s
    /// ```
    pub fn rayleigh_time(&self, r: Real) -> Real {
        std::f64::consts::PI * r * (self.density / self.shear_modulus()).sqrt()
            / (0.1631 * self.poisson + 0.8766)
    }

    /// Checks that every value is physical; the message names the field and range.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |c: bool, what: &str| if c { Ok(()) } else { Err(what.to_string()) };
        ok(
            self.density > 0.0 && self.density.is_finite(),
            "density must be > 0 kg/m³",
        )?;
        ok(
            self.young > 0.0 && self.young.is_finite(),
            "young must be > 0 Pa",
        )?;
        ok(
            self.poisson > -1.0 && self.poisson < 0.5 + 1e-12,
            "poisson must be in (-1, 0.5]",
        )?;
        ok(
            self.restitution > 0.0 && self.restitution <= 1.0,
            "restitution must be in (0, 1]",
        )?;
        ok(
            self.friction >= 0.0 && self.friction.is_finite(),
            "friction must be >= 0",
        )
    }
}

/// Constants of the Hertz–Mindlin law that do not depend on the pair (SPEC §3).
///
/// With s = √(R*δ) and q = √(m* s), the pair stiffnesses and dampings are
/// k_n = `kn`·s, k_t = `kt`·s, γ_n = `gn`·q, γ_t = `gt`·q, because
/// γ_n = −2√(5/6) β √(S_n m*) with S_n = 2Y*s, and likewise for γ_t with S_t = 8G*s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// Effective Young's modulus Y* = 1 / (2(1−ν²)/Y) (Pa).
    pub y_eff: Real,
    /// Effective shear modulus G* = 1 / (4(2−ν)(1+ν)/Y) (Pa).
    pub g_eff: Real,
    /// β = ln e / √(ln²e + π²), ≤ 0.
    pub beta: Real,
    /// (4/3) Y*.
    pub kn: Real,
    /// 8 G*.
    pub kt: Real,
    /// −2√(5/6) β √(2Y*), ≥ 0.
    pub gn: Real,
    /// −2√(5/6) β √(8G*), ≥ 0.
    pub gt: Real,
    /// Friction coefficient μ.
    pub mu: Real,
    /// Whether the normal force is clamped at zero.
    pub clamp_normal: bool,
}

impl ContactParams {
    /// Derives the constants from a material shared by both bodies.
    ///
    /// ```
    /// # use silo::engine::material::{ContactParams, Material};
    /// let c = ContactParams::new(&Material::PAPER);
    /// assert!((c.y_eff - 6.6667e7).abs() < 1e3);   // SPEC §3
    /// assert!((c.g_eff - 1.1111e7).abs() < 1e3);
    /// assert!((c.beta + 0.2155).abs() < 1e-4);
    /// ```
    pub fn new(m: &Material) -> Self {
        let nu = m.poisson;
        let y_eff = 1.0 / (2.0 * (1.0 - nu * nu) / m.young);
        let g_eff = 1.0 / (2.0 * 2.0 * (2.0 - nu) * (1.0 + nu) / m.young);
        let le = ln(m.restitution);
        let pi = std::f64::consts::PI;
        let beta = le / (le * le + pi * pi).sqrt();
        let c = -2.0 * (5.0_f64 / 6.0).sqrt() * beta;
        ContactParams {
            y_eff,
            g_eff,
            beta,
            kn: 4.0 / 3.0 * y_eff,
            kt: 8.0 * g_eff,
            gn: c * (2.0 * y_eff).sqrt(),
            gt: c * (8.0 * g_eff).sqrt(),
            mu: m.friction,
            clamp_normal: m.clamp_normal,
        }
    }
}
