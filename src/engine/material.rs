//! Material values and the contact constants derived from them once, at setup.
//!
//! SPEC §2–3. The grains share one material. The walls have the grains' material (the
//! paper's walls have the grains' Y and ν) unless [`Material::wall`] gives them their
//! own: a rigid wall, or a steel one under glass beads; and [`Material::wall_kinds`]
//! may give one kind of wall ([`WallKind`]: the plates, the floor, the side walls) a
//! material of its own over that, glass plates on an aluminium floor, say. The
//! effective moduli are then mixed by the standard rules,
//! 1/Y* = (1−ν₁²)/Y₁ + (1−ν₂²)/Y₂ and 1/G* = 2(2−ν₁)(1+ν₁)/Y₁ + 2(2−ν₂)(1+ν₂)/Y₂, a
//! rigid body adding nothing; the restitution and friction of a grain–wall contact are
//! the wall's own. LIGGGHTS takes e and μ from a matrix with an entry per pair of
//! material types; here the grains are one type and each wall kind another, and the
//! grain–wall entry is what that wall's material gives.

pub use crate::engine::geometry::WallKind;
use crate::math::{ln, Real};
use serde::{Deserialize, Serialize};

/// Bulk material of the grains, and of the walls unless [`Material::wall`] or
/// [`Material::wall_kinds`] is set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Density ρ (kg/m³).
    pub density: Real,
    /// Young's modulus Y (Pa).
    pub young: Real,
    /// Poisson ratio ν.
    pub poisson: Real,
    /// Normal coefficient of restitution e, in [0, 1] (for e = 0 see [`damping_beta`]).
    pub restitution: Real,
    /// Coulomb friction coefficient μ ≥ 0.
    pub friction: Real,
    /// Clamp the normal force at zero (LIGGGHTS `limitForce on`), for every contact.
    /// Off in the paper.
    #[serde(default)]
    pub clamp_normal: bool,
    /// The walls' own material; absent: the grains' (the paper's walls). Absent, it is
    /// not serialised, so the key of every record made before walls had one holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall: Option<WallMaterial>,
    /// The materials of single kinds of wall, each over [`Material::wall`] (or the
    /// grains') for the walls of its kind. Empty, it is not serialised, so the key of
    /// every record made before walls had kinds holds.
    #[serde(default, skip_serializing_if = "WallKinds::is_empty")]
    pub wall_kinds: WallKinds,
}

/// A material per [`WallKind`], each optional: where one is given, the walls of that
/// kind have it instead of [`Material::wall`]'s (or the grains').
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallKinds {
    /// The front and back plates at y = ±l/2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plates: Option<WallMaterial>,
    /// The floor with its outlet and bevel, the hopper's inclined walls and the lid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor: Option<WallMaterial>,
    /// The hopper's vertical side walls.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sides: Option<WallMaterial>,
}

impl WallKinds {
    /// No kind with a material of its own.
    pub const NONE: WallKinds = WallKinds {
        plates: None,
        floor: None,
        sides: None,
    };

    /// Whether no kind has a material of its own.
    pub fn is_empty(&self) -> bool {
        *self == WallKinds::NONE
    }

    /// The material of kind `kind`, if it has its own.
    pub fn get(&self, kind: WallKind) -> Option<WallMaterial> {
        match kind {
            WallKind::Plates => self.plates,
            WallKind::Floor => self.floor,
            WallKind::Sides => self.sides,
        }
    }
}

/// The material of the walls, where it is not the grains': of every wall
/// ([`Material::wall`]) or of one kind ([`Material::wall_kinds`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallMaterial {
    /// How the wall deforms: `rigid`, or `elastic(young: …, poisson: …)`.
    pub elasticity: Elasticity,
    /// Coefficient of restitution e of a grain–wall contact, in [0, 1].
    pub restitution: Real,
    /// Coulomb friction μ ≥ 0 of a grain–wall contact.
    pub friction: Real,
}

/// How a body deforms under contact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Elasticity {
    /// Does not deform: the limit Y → ∞, in which ν does not enter.
    Rigid,
    /// Young's modulus Y (Pa) and Poisson ratio ν.
    Elastic {
        /// Young's modulus Y (Pa).
        young: Real,
        /// Poisson ratio ν.
        poisson: Real,
    },
}

impl Elasticity {
    /// The body's shares of 1/Y* and 1/G*: ((1−ν²)/Y, 2(2−ν)(1+ν)/Y), zero if rigid.
    ///
    /// ```
    /// # use silo::engine::material::Elasticity;
    /// let (cy, cg) = Elasticity::Elastic { young: 1e8, poisson: 0.5 }.compliance();
    /// assert_eq!((cy, cg), (0.75e-8, 4.5e-8)); // (1 − 0.25)/1e8, 2·1.5·1.5/1e8
    /// assert_eq!(Elasticity::Rigid.compliance(), (0.0, 0.0));
    /// ```
    pub fn compliance(&self) -> (Real, Real) {
        match *self {
            Elasticity::Rigid => (0.0, 0.0),
            Elasticity::Elastic { young, poisson: nu } => (
                (1.0 - nu * nu) / young,
                2.0 * (2.0 - nu) * (1.0 + nu) / young,
            ),
        }
    }
}

/// Why a material is refused: the field (`young`, `wall.friction`, …), its value and
/// the allowed range in words.
pub type Refusal = (&'static str, Real, &'static str);

/// The [`Fields`] of a wall material at `prefix` (`"wall"`): `wall.young`, ….
macro_rules! fields {
    ($prefix:literal) => {
        Fields {
            prefix: $prefix,
            young: concat!($prefix, ".young"),
            poisson: concat!($prefix, ".poisson"),
            restitution: concat!($prefix, ".restitution"),
            friction: concat!($prefix, ".friction"),
        }
    };
}

/// What a refusal calls Y, ν, e and μ of one body or contact (`young`, `wall.young`,
/// …), and the place of the material they are in (`""` for the grains').
struct Fields {
    prefix: &'static str,
    young: &'static str,
    poisson: &'static str,
    restitution: &'static str,
    friction: &'static str,
}

/// The grains' [`Fields`].
const GRAIN_FIELDS: Fields = Fields {
    prefix: "",
    young: "young",
    poisson: "poisson",
    restitution: "restitution",
    friction: "friction",
};

/// The [`Fields`] of a wall material given in [`Material::wall`] (`None`) or for a kind.
fn wall_fields(kind: Option<WallKind>) -> Fields {
    match kind {
        None => fields!("wall"),
        Some(WallKind::Plates) => fields!("wall_kinds.plates"),
        Some(WallKind::Floor) => fields!("wall_kinds.floor"),
        Some(WallKind::Sides) => fields!("wall_kinds.sides"),
    }
}

/// `Err((field, value, range))` unless `ok`.
fn need(ok: bool, field: &'static str, value: Real, range: &'static str) -> Result<(), Refusal> {
    if ok {
        Ok(())
    } else {
        Err((field, value, range))
    }
}

/// The checks of Y and ν, named `f`.
fn check_elastic(young: Real, nu: Real, f: &Fields) -> Result<(), Refusal> {
    need(young > 0.0 && young.is_finite(), f.young, young, "> 0 Pa")?;
    need(nu > -1.0 && nu < 0.5 + 1e-12, f.poisson, nu, "(-1, 0.5]")
}

/// The checks of e and μ, named `f`.
fn check_contact(e: Real, mu: Real, f: &Fields) -> Result<(), Refusal> {
    need((0.0..=1.0).contains(&e), f.restitution, e, "[0, 1]")?;
    need(mu >= 0.0 && mu.is_finite(), f.friction, mu, ">= 0")
}

impl Material {
    /// The paper's glass-like spheres: ρ = 2500, Y = 1e8, ν = 0.5, e = 0.5, μ = 0.5;
    /// the walls of the same material.
    pub const PAPER: Material = Material {
        density: 2500.0,
        young: 1e8,
        poisson: 0.5,
        restitution: 0.5,
        friction: 0.5,
        clamp_normal: false,
        wall: None,
        wall_kinds: WallKinds::NONE,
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

    /// The grains' elasticity.
    pub fn elasticity(&self) -> Elasticity {
        Elasticity::Elastic {
            young: self.young,
            poisson: self.poisson,
        }
    }

    /// The material of a wall whose kind has none of its own: [`Material::wall`], or
    /// the grains' where it is absent.
    pub fn walls(&self) -> WallMaterial {
        self.wall.unwrap_or(WallMaterial {
            elasticity: self.elasticity(),
            restitution: self.restitution,
            friction: self.friction,
        })
    }

    /// The material of the walls of kind `kind`: its own ([`Material::wall_kinds`]),
    /// else [`Material::walls`].
    ///
    /// ```
    /// # use silo::engine::material::{Elasticity, Material, WallKind, WallKinds, WallMaterial};
    /// let glass = WallMaterial {
    ///     elasticity: Elasticity::Elastic { young: 6.3e10, poisson: 0.23 },
    ///     restitution: 0.9,
    ///     friction: 0.2,
    /// };
    /// let kinds = WallKinds { plates: Some(glass), ..WallKinds::NONE };
    /// let m = Material { wall_kinds: kinds, ..Material::PAPER };
    /// assert_eq!(m.wall_of(WallKind::Plates), glass);
    /// assert_eq!(m.wall_of(WallKind::Floor), Material::PAPER.walls());
    /// ```
    pub fn wall_of(&self, kind: WallKind) -> WallMaterial {
        self.wall_kinds.get(kind).unwrap_or_else(|| self.walls())
    }

    /// The wall materials the material gives, with where: `("wall", …)` for
    /// [`Material::wall`], then `("wall_kinds.plates", …)` and the other kinds' in
    /// [`WallKind::ALL`]'s order.
    pub fn wall_materials(&self) -> impl Iterator<Item = (&'static str, WallMaterial)> + '_ {
        self.given_walls().map(|(f, w)| (f.prefix, w))
    }

    /// [`Material::wall_materials`] with the names of their fields.
    fn given_walls(&self) -> impl Iterator<Item = (Fields, WallMaterial)> + '_ {
        let kinds = WallKind::ALL.map(|k| (Some(k), self.wall_kinds.get(k)));
        [(None, self.wall)]
            .into_iter()
            .chain(kinds)
            .filter_map(|(kind, w)| w.map(|w| (wall_fields(kind), w)))
    }

    /// Every wall material the material gives ([`Material::wall_materials`]), to change.
    pub fn wall_materials_mut(&mut self) -> impl Iterator<Item = &mut WallMaterial> {
        let k = &mut self.wall_kinds;
        self.wall
            .iter_mut()
            .chain(k.plates.iter_mut())
            .chain(k.floor.iter_mut())
            .chain(k.sides.iter_mut())
    }

    /// Checks that every value is physical: Err names the field (`wall.young` for the
    /// walls', `wall_kinds.plates.young` for the plates'), its value and the allowed
    /// range.
    ///
    /// ```
    /// # use silo::engine::material::{Elasticity, Material, WallMaterial};
    /// let wall = WallMaterial { elasticity: Elasticity::Rigid, restitution: 1.5, friction: 0.3 };
    /// let m = Material { wall: Some(wall), ..Material::PAPER };
    /// assert_eq!(m.validate(), Err(("wall.restitution", 1.5, "[0, 1]")));
    /// # use silo::engine::material::WallKinds;
    /// let soft = WallMaterial { elasticity: Elasticity::Elastic { young: 1e8, poisson: 0.7 },
    ///                           restitution: 0.5, friction: 0.3 };
    /// let kinds = WallKinds { sides: Some(soft), ..WallKinds::NONE };
    /// let m = Material { wall_kinds: kinds, ..Material::PAPER };
    /// assert_eq!(m.validate(), Err(("wall_kinds.sides.poisson", 0.7, "(-1, 0.5]")));
    /// ```
    pub fn validate(&self) -> Result<(), Refusal> {
        need(
            self.density > 0.0 && self.density.is_finite(),
            "density",
            self.density,
            "> 0 kg/m³",
        )?;
        check_elastic(self.young, self.poisson, &GRAIN_FIELDS)?;
        check_contact(self.restitution, self.friction, &GRAIN_FIELDS)?;
        for (f, w) in self.given_walls() {
            if let Elasticity::Elastic { young, poisson } = w.elasticity {
                check_elastic(young, poisson, &f)?;
            }
            check_contact(w.restitution, w.friction, &f)?;
        }
        Ok(())
    }
}

/// β = ln e / √(ln²e + π²) of the damping (SPEC §3), in [−1, 0]; at e = 0, where the
/// formula is −∞/∞, its limit −1.
///
/// The dampings γ = −2√(5/6) β √(S m*) stay finite at β = −1, so e = 0 is allowed, but
/// β(e) is the linear spring–dashpot's relation, and with the Hertz spring β = −1 is
/// not perfectly plastic. Unclamped (the paper's law), a grain dropped on a wall never
/// leaves it: the damping force turns attractive as it moves out, and its overlap and
/// speed fade without reaching zero. With [`Material::clamp_normal`] it leaves with
/// e = 0.135 (`tests/collisions.rs`, `e_zero_is_not_perfectly_plastic`).
///
/// ```
/// # use silo::engine::material::damping_beta;
/// assert!((damping_beta(0.5) + 0.2155).abs() < 1e-4);
/// assert_eq!(damping_beta(1.0), 0.0);
/// assert_eq!(damping_beta(0.0), -1.0);
/// ```
pub fn damping_beta(e: Real) -> Real {
    if e > 0.0 {
        let le = ln(e);
        let pi = std::f64::consts::PI;
        le / (le * le + pi * pi).sqrt()
    } else {
        -1.0
    }
}

/// Constants of the Hertz–Mindlin law that do not depend on the pair (SPEC §3).
///
/// With s = √(R*δ) and q = √(m* s), the pair stiffnesses and dampings are
/// k_n = `kn`·s, k_t = `kt`·s, γ_n = `gn`·q, γ_t = `gt`·q, because
/// γ_n = −2√(5/6) β √(S_n m*) with S_n = 2Y*s, and likewise for γ_t with S_t = 8G*s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// Effective Young's modulus Y* = 1 / ((1−ν₁²)/Y₁ + (1−ν₂²)/Y₂) (Pa).
    pub y_eff: Real,
    /// Effective shear modulus G* = 1 / (2(2−ν₁)(1+ν₁)/Y₁ + 2(2−ν₂)(1+ν₂)/Y₂) (Pa).
    pub g_eff: Real,
    /// β = ln e / √(ln²e + π²), in [−1, 0] ([`damping_beta`]).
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
    /// The constants of a grain–grain contact, both bodies of material `m`.
    ///
    /// ```
    /// # use silo::engine::material::{ContactParams, Material};
    /// let c = ContactParams::new(&Material::PAPER);
    /// assert!((c.y_eff - 6.6667e7).abs() < 1e3);   // SPEC §3
    /// assert!((c.g_eff - 1.1111e7).abs() < 1e3);
    /// assert!((c.beta + 0.2155).abs() < 1e-4);
    /// ```
    pub fn new(m: &Material) -> Self {
        let body = m.elasticity();
        Self::between(body, body, m.restitution, m.friction, m.clamp_normal)
    }

    /// The constants of a grain–wall contact with a wall whose kind has no material of
    /// its own: the grains' elasticity against the walls' ([`Material::walls`]), the
    /// walls' restitution and friction. Without a wall material,
    /// [`ContactParams::new`]'s, bit for bit.
    ///
    /// ```
    /// # use silo::engine::material::{ContactParams, Elasticity, Material, WallMaterial};
    /// let wall = WallMaterial { elasticity: Elasticity::Rigid, restitution: 0.9, friction: 0.2 };
    /// let c = ContactParams::grain_wall(&Material { wall: Some(wall), ..Material::PAPER });
    /// assert!((c.y_eff - 1e8 / 0.75).abs() < 1e-6); // Y* = Y/(1 − ν²) on a rigid wall
    /// assert_eq!(c.mu, 0.2);
    /// let same = ContactParams::grain_wall(&Material::PAPER);
    /// assert_eq!(same, ContactParams::new(&Material::PAPER));
    /// ```
    pub fn grain_wall(m: &Material) -> Self {
        Self::grain_and(m, m.walls())
    }

    /// The constants of a grain–wall contact with a wall of kind `kind`
    /// ([`Material::wall_of`]); where the kind has no material of its own,
    /// [`ContactParams::grain_wall`]'s.
    ///
    /// ```
    /// # use silo::engine::material::*;
    /// let rigid = WallMaterial { elasticity: Elasticity::Rigid, restitution: 0.9, friction: 0.2 };
    /// let m = Material {
    ///     wall_kinds: WallKinds { floor: Some(rigid), ..WallKinds::NONE },
    ///     ..Material::PAPER
    /// };
    /// let floor = ContactParams::grain_wall_of(&m, WallKind::Floor);
    /// assert!((floor.y_eff - 1e8 / 0.75).abs() < 1e-6); // Y/(1 − ν²), the grain's alone
    /// let plates = ContactParams::grain_wall_of(&m, WallKind::Plates);
    /// assert_eq!(plates, ContactParams::new(&Material::PAPER));
    /// ```
    pub fn grain_wall_of(m: &Material, kind: WallKind) -> Self {
        Self::grain_and(m, m.wall_of(kind))
    }

    /// The constants of a contact of a grain of material `m` with a wall of material
    /// `w`.
    fn grain_and(m: &Material, w: WallMaterial) -> Self {
        Self::between(
            m.elasticity(),
            w.elasticity,
            w.restitution,
            w.friction,
            m.clamp_normal,
        )
    }

    /// The constants of a contact between bodies `a` and `b` (not both rigid), with
    /// restitution `e`, friction `mu` and the normal force clamped or not. For two equal
    /// bodies the sums of the compliances are the doubled compliance, exactly (a factor
    /// 2 rounds nothing), so the constants are bit for bit those of the one-material
    /// formulas Y* = Y/(2(1−ν²)), G* = Y/(4(2−ν)(1+ν)).
    pub fn between(a: Elasticity, b: Elasticity, e: Real, mu: Real, clamp_normal: bool) -> Self {
        let (ya, ga) = a.compliance();
        let (yb, gb) = b.compliance();
        let y_eff = 1.0 / (ya + yb);
        let g_eff = 1.0 / (ga + gb);
        let beta = damping_beta(e);
        let c = -2.0 * (5.0_f64 / 6.0).sqrt() * beta;
        ContactParams {
            y_eff,
            g_eff,
            beta,
            kn: 4.0 / 3.0 * y_eff,
            kt: 8.0 * g_eff,
            gn: c * (2.0 * y_eff).sqrt(),
            gt: c * (8.0 * g_eff).sqrt(),
            mu,
            clamp_normal,
        }
    }
}

/// The grain–wall constants the batched contact stage evaluates the law with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum WallConstants<'a> {
    /// Every wall's are these: one set for a whole batch, as for pairs.
    One(ContactParams),
    /// Each wall's own, by wall index: copied into each entry of a batch
    /// ([`crate::engine::kernel::Batch::constants`]) for the law to read lane by lane.
    PerWall(&'a [ContactParams]),
}

impl<'a> WallConstants<'a> {
    /// The constants of walls whose own are `per_wall` (by wall index): `One` where
    /// they are all the same.
    pub(crate) fn of(per_wall: &'a [ContactParams]) -> Self {
        match per_wall {
            [first, rest @ ..] if rest.iter().all(|c| c == first) => WallConstants::One(*first),
            _ => WallConstants::PerWall(per_wall),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Walls of one material take the one-set path, whatever gave it them; walls of
    /// two, each its own.
    #[test]
    fn walls_of_one_material_share_one_set_of_constants() {
        let paper = ContactParams::grain_wall(&Material::PAPER);
        let own = Material::PAPER.walls();
        let every_kind = Material {
            wall: Some(own),
            wall_kinds: WallKinds {
                plates: Some(own),
                floor: Some(own),
                sides: Some(own),
            },
            ..Material::PAPER
        };
        let of = |m: &Material| WallKind::ALL.map(|k| ContactParams::grain_wall_of(m, k));
        assert_eq!(
            WallConstants::of(&of(&every_kind)),
            WallConstants::One(paper)
        );
        let rigid_floor = Material {
            wall_kinds: WallKinds {
                floor: Some(WallMaterial {
                    elasticity: Elasticity::Rigid,
                    ..own
                }),
                ..WallKinds::NONE
            },
            ..Material::PAPER
        };
        let cs = of(&rigid_floor);
        assert_eq!((cs[0], cs[2]), (paper, paper));
        assert_ne!(cs[1], paper);
        assert_eq!(WallConstants::of(&cs), WallConstants::PerWall(&cs));
        assert_eq!(WallConstants::of(&[]), WallConstants::PerWall(&[]));
    }
}
