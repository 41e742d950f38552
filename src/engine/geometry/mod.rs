//! Walls as exact analytic primitives, and the cell built from them (SPEC §5).
//!
//! Two primitives suffice for this study:
//! - [`Wall::Plane`]: an infinite plane; a grain touches it from the side its normal
//!   points to (the plates at y = ±l/2, the hopper's side walls, the closed silo's
//!   floor);
//! - [`Wall::Profile`]: a chain of segments and rays in the x–z cross-section, extruded
//!   along y and mirrored about x = 0 (the floor with its outlet, the hopper's
//!   inclined walls, the hopper's lid).
//!
//! A profile bounds a convex solid, so a grain outside it is closest to exactly one
//! feature: a face (its projection falls inside the face) or a corner (the edge along
//! y where two faces meet; the outlet lip is one). Each wall therefore gives at most
//! one contact, with the exact normal, and a grain on a shared edge is never pushed
//! twice. Concave junctions (plate and floor, lid and hopper wall) are always between
//! two different walls, and a grain in such a corner correctly touches both.
//!
//! Each wall is of one [`WallKind`] (plates, floor, side walls), which a manifest may
//! give a material of its own ([`crate::engine::material::WallKinds`]).

mod cell;
pub mod periodic;
mod profile;

pub use cell::{Cell, Container, GeometryError};
pub use profile::{Corner, Face, Profile};

use crate::math::{Real, Vec3};

/// A wall: one of a closed set of analytic primitives.
#[derive(Clone, Debug, PartialEq)]
pub enum Wall {
    /// The plane n·x = `offset`; grains touch it from the side `normal` points to.
    Plane {
        /// Unit normal pointing into the cell.
        normal: Vec3,
        /// n·x on the plane (m).
        offset: Real,
    },
    /// An extruded, mirrored cross-section profile.
    Profile(Profile),
}

/// What a wall is in the cell, as a researcher names it: the closed set of kinds a
/// manifest may give a material of their own (`material.wall_kinds`).
///
/// The kind follows from the wall's shape in the frame of SPEC §1, where y is the
/// direction across the gap ([`Wall::kind`]): a plane facing ±y is a plate, another
/// vertical plane a side wall, anything else (a profile, a plane that is not
/// vertical) the floor. The lid is part of the floor: the silo's
/// is the flat floor itself while it is closed (one wall), and the hopper's takes the
/// material of the inclined walls it closes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum WallKind {
    /// The front and back plates at y = ±l/2 (glass in real quasi-2D silos).
    Plates,
    /// The floor with its outlet and bevel, the hopper's inclined walls, the lid.
    Floor,
    /// The hopper's vertical side walls at x = ±width/2.
    Sides,
}

impl WallKind {
    /// Every kind, in the order the manifest lists them.
    pub const ALL: [WallKind; 3] = [WallKind::Plates, WallKind::Floor, WallKind::Sides];

    /// The kind's name in a manifest: `plates`, `floor` or `sides`.
    pub fn name(self) -> &'static str {
        match self {
            WallKind::Plates => "plates",
            WallKind::Floor => "floor",
            WallKind::Sides => "sides",
        }
    }
}

/// A contact between a grain and a wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContact {
    /// Unit normal from the wall to the grain's centre.
    pub normal: Vec3,
    /// Overlap δ = R − distance, positive when touching (m).
    pub overlap: Real,
}

impl Wall {
    /// The wall's [`WallKind`]: a plane whose normal is ±y is a plate, another vertical
    /// plane (normal in the x–y plane) a side wall; a profile or a plane that is not
    /// vertical is the floor.
    ///
    /// ```
    /// # use silo::engine::geometry::{Cell, Container, WallKind};
    /// let hopper = Cell::paper(Container::Hopper, 5.5, 30.0).unwrap();
    /// let kinds: Vec<WallKind> = hopper.walls(true).iter().map(|w| w.kind()).collect();
    /// use WallKind::*;
    /// assert_eq!(kinds, [Plates, Plates, Floor, Sides, Sides, Floor]); // the lid last
    /// ```
    pub fn kind(&self) -> WallKind {
        match self {
            Wall::Plane { normal, .. } if normal.x == 0.0 && normal.z == 0.0 => WallKind::Plates,
            Wall::Plane { normal, .. } if normal.z == 0.0 => WallKind::Sides,
            Wall::Plane { .. } | Wall::Profile(_) => WallKind::Floor,
        }
    }

    /// The contact of a grain of radius `r` centred at `p` with this wall, if touching.
    #[inline]
    pub fn contact(&self, p: Vec3, r: Real) -> Option<WallContact> {
        match self {
            Wall::Plane { normal, offset } => {
                let dist = normal.dot(p) - offset;
                (dist >= 0.0 && dist < r).then_some(WallContact {
                    normal: *normal,
                    overlap: r - dist,
                })
            }
            Wall::Profile(profile) => profile.contact(p, r),
        }
    }

    /// [`Wall::contact`] without a branch on whether the grain touches a plane: the
    /// contact, and whether it is one (if not, the contact is meaningless).
    #[inline(always)]
    pub fn touch(&self, p: Vec3, r: Real) -> (bool, WallContact) {
        match self {
            Wall::Plane { normal, offset } => {
                let dist = normal.dot(p) - offset;
                let contact = WallContact {
                    normal: *normal,
                    overlap: r - dist,
                };
                ((dist >= 0.0) & (dist < r), contact)
            }
            Wall::Profile(profile) => match profile.contact(p, r) {
                Some(c) => (true, c),
                None => (
                    false,
                    WallContact {
                        normal: Vec3::Z,
                        overlap: 0.0,
                    },
                ),
            },
        }
    }
}

/// Walls that are two planes (the plates) and profiles (the floor): the planes, by
/// wall index, unit normal and offset, and the highest point of any profile, above
/// which a grain farther than its radius touches none of them
/// ([`Profile::contact`]'s first test).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TwoPlanes {
    /// The two planes: wall index, unit normal, offset.
    pub(crate) planes: [(usize, Vec3, Real); 2],
    /// The highest point of any profile (m).
    pub(crate) z_max: Real,
}

impl TwoPlanes {
    /// The planes of `walls` if they are two planes and profiles.
    pub(crate) fn of(walls: &[Wall]) -> Option<TwoPlanes> {
        let mut planes = [(0, Vec3::ZERO, 0.0); 2];
        let (mut found, mut z_max) = (0, Real::NEG_INFINITY);
        for (w, wall) in walls.iter().enumerate() {
            match wall {
                Wall::Plane { normal, offset } => {
                    if found == 2 {
                        return None;
                    }
                    planes[found] = (w, *normal, *offset);
                    found += 1;
                }
                Wall::Profile(p) => z_max = z_max.max(p.z_max),
            }
        }
        (found == 2).then_some(TwoPlanes { planes, z_max })
    }
}
