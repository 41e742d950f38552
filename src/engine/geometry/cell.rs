//! The quasi-two-dimensional cell of the paper: plates, floor, outlet, lid (SPEC §5).

use super::{Corner, Face, Profile, Wall};
use crate::math::{cos, radians, sin, tan, Real, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Which container the cell is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Container {
    /// Flat-bottomed silo, periodic in x, with an outlet bevelled at α over a
    /// horizontal run τ (α = 0: sharp outlet).
    Silo,
    /// Hopper: plane walls inclined at α rising from the outlet edges, vertical side
    /// walls at x = ±width/2, not periodic.
    Hopper,
}

/// A geometry that cannot be built; the message names the quantity and its range.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GeometryError {
    /// A quantity outside its allowed range.
    #[error("{field} = {value} is out of range: {range}")]
    OutOfRange {
        /// Which quantity.
        field: &'static str,
        /// The value given, in the units of `range`.
        value: Real,
        /// The allowed range, in words.
        range: String,
    },
}

/// The cell: container, sizes and outlet shape, in SI units. Serialised whole into a
/// realisation's key ([`crate::record::spec_sha256`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cell {
    /// Silo or hopper.
    pub container: Container,
    /// Width in x (m): the periodic length of the silo, the distance between the
    /// hopper's side walls.
    pub width: Real,
    /// Gap l between the plates at y = ±l/2 (m).
    pub gap: Real,
    /// Outlet width D (m), centred at x = 0.
    pub outlet: Real,
    /// Bevel or hopper angle α (degrees), in [0, 90).
    pub angle_deg: Real,
    /// Horizontal run τ of the bevel (m); silo only.
    pub bevel_run: Real,
    /// Largest grain diameter the cell must hold (m), for the checks.
    pub grain_diameter: Real,
}

impl Cell {
    /// Builds and checks a cell. Every length is in metres.
    pub fn new(
        container: Container,
        width: Real,
        gap: Real,
        outlet: Real,
        angle_deg: Real,
        bevel_run: Real,
        grain_diameter: Real,
    ) -> Result<Cell, GeometryError> {
        let d = grain_diameter;
        let bad = |field, value, range: String| {
            Err(GeometryError::OutOfRange {
                field,
                value,
                range,
            })
        };
        if !(d > 0.0 && d.is_finite()) {
            return bad("grain diameter", d, "> 0 m".into());
        }
        if !(0.0..90.0).contains(&angle_deg) {
            return bad("angle", angle_deg, "[0, 90) degrees".into());
        }
        if !(outlet > d && outlet.is_finite()) {
            return bad(
                "outlet width D",
                outlet / d,
                "> 1 grain diameter (D > d)".into(),
            );
        }
        if !(gap > d && gap.is_finite()) {
            return bad("gap l", gap / d, "> 1 grain diameter (l > d)".into());
        }
        if !(bevel_run >= 0.0 && bevel_run.is_finite()) {
            return bad("bevel run τ", bevel_run / d, ">= 0 grain diameters".into());
        }
        let min_width = outlet + 2.0 * bevel_run + 4.0 * d;
        if !(width >= min_width && width.is_finite()) {
            return bad(
                "width",
                width / d,
                format!(">= D + 2τ + 4d = {} grain diameters", min_width / d),
            );
        }
        Ok(Cell {
            container,
            width,
            gap,
            outlet,
            angle_deg,
            bevel_run,
            grain_diameter,
        })
    }

    /// The paper's silo: width 60 d, l = 1.1 d, τ = 0.5 d, for d = 1 mm.
    pub fn paper(
        container: Container,
        outlet_d: Real,
        angle_deg: Real,
    ) -> Result<Cell, GeometryError> {
        let d = 1e-3;
        Cell::new(
            container,
            60.0 * d,
            1.1 * d,
            outlet_d * d,
            angle_deg,
            0.5 * d,
            d,
        )
    }

    /// Depth of the outlet lip below the floor, ζ = τ tan α (silo); 0 for the hopper.
    pub fn depth(&self) -> Real {
        match self.container {
            Container::Silo => self.bevel_run * tan(radians(self.angle_deg)),
            Container::Hopper => 0.0,
        }
    }

    /// Height of the outlet lip, z = −ζ: grains above it are inside the container.
    pub fn lip_z(&self) -> Real {
        -self.depth()
    }

    /// The periodic length in x, if the cell is periodic (the silo).
    pub fn periodic_x(&self) -> Option<Real> {
        (self.container == Container::Silo).then_some(self.width)
    }

    /// The walls, in their fixed order: the two plates, the floor (the silo's floor, or
    /// the hopper's inclined walls), the hopper's side walls, then the hopper's lid while
    /// `lid_closed` (the silo's lid is the flat floor itself). A wall keeps its index
    /// when the lid is removed, so tangential springs carry over.
    pub fn walls(&self, lid_closed: bool) -> Vec<Wall> {
        let half_gap = 0.5 * self.gap;
        let mut walls = vec![
            Wall::Plane {
                normal: Vec3::Y,
                offset: -half_gap,
            },
            Wall::Plane {
                normal: Vec3::NEG_Y,
                offset: -half_gap,
            },
        ];
        let a = radians(self.angle_deg);
        let (sa, ca) = (sin(a), cos(a));
        let up = Vec2::new(ca, sa);
        let up_normal = Vec2::new(-sa, ca);
        let lip = Vec2::new(0.5 * self.outlet, self.lip_z());
        let flat = |origin: Vec2| Face::new(origin, Vec2::X, Vec2::Y, Real::INFINITY);
        let under = |origin: Vec2| Face::new(origin, Vec2::X, Vec2::NEG_Y, Real::INFINITY);
        let profile = |faces, corners| Wall::Profile(Profile::new(faces, corners));
        match (self.container, lid_closed) {
            // Closed silo: the lid is flush with the floor, a flat box for every D, α.
            (Container::Silo, true) => walls.push(profile(vec![flat(Vec2::ZERO)], vec![])),
            (Container::Silo, false) if self.angle_deg == 0.0 || self.bevel_run == 0.0 => {
                let lip = Vec2::new(0.5 * self.outlet, 0.0);
                walls.push(profile(
                    vec![under(lip), flat(lip)],
                    vec![Corner {
                        point: lip,
                        away: [Vec2::X, Vec2::X],
                    }],
                ));
            }
            (Container::Silo, false) => {
                let top = Vec2::new(0.5 * self.outlet + self.bevel_run, 0.0);
                walls.push(profile(
                    vec![
                        under(lip),
                        Face::new(lip, up, up_normal, self.bevel_run / ca),
                        flat(top),
                    ],
                    vec![
                        Corner {
                            point: lip,
                            away: [Vec2::X, up],
                        },
                        Corner {
                            point: top,
                            away: [Vec2::X, -up],
                        },
                    ],
                ));
            }
            (Container::Hopper, closed) => {
                let incline = Face::new(lip, up, up_normal, Real::INFINITY);
                let mut lid = None;
                if closed && self.angle_deg == 0.0 {
                    walls.push(profile(vec![flat(Vec2::ZERO)], vec![]));
                } else if closed {
                    // The lid and the inclined walls meet at a concave corner: two walls,
                    // the lid last so that the other walls keep their index on opening.
                    walls.push(profile(vec![incline], vec![]));
                    lid = Some(profile(
                        vec![Face::new(Vec2::ZERO, Vec2::X, Vec2::Y, 0.5 * self.outlet)],
                        vec![],
                    ));
                } else {
                    walls.push(profile(
                        vec![under(lip), incline],
                        vec![Corner {
                            point: lip,
                            away: [Vec2::X, up],
                        }],
                    ));
                }
                let half = 0.5 * self.width;
                walls.push(Wall::Plane {
                    normal: Vec3::X,
                    offset: -half,
                });
                walls.push(Wall::Plane {
                    normal: Vec3::NEG_X,
                    offset: -half,
                });
                walls.extend(lid);
            }
        }
        walls
    }
}
