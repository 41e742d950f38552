//! A convex cross-section profile: faces and corners in the (|x|, z) half-plane.

use super::WallContact;
use crate::math::{Real, Vec2, Vec3};

/// A straight face of a profile: a segment, or a ray when `length` is infinite.
///
/// Points on the face are `origin + s·tangent` for 0 ≤ s ≤ `length` (closed range:
/// the face owns the lines through its ends along its normal; a [`Corner`] region is
/// open, so every outside point belongs to one feature at most).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Face {
    /// Start point (x, z) (m).
    pub origin: Vec2,
    /// Unit direction along the face.
    pub tangent: Vec2,
    /// Outward unit normal, perpendicular to `tangent`, pointing away from the solid.
    pub normal: Vec2,
    /// Length (m); `f64::INFINITY` for a ray.
    pub length: Real,
}

impl Face {
    /// A face from `origin` along `tangent` with outward `normal` (both normalised here).
    pub fn new(origin: Vec2, tangent: Vec2, normal: Vec2, length: Real) -> Self {
        Face {
            origin,
            tangent: tangent.normalize(),
            normal: normal.normalize(),
            length,
        }
    }
}

/// A convex corner: an edge along y where two faces meet (the outlet lip is one).
///
/// A point is closest to the corner when it lies strictly behind both adjacent faces'
/// ranges: (p − c)·u < 0 for each unit direction u pointing from the corner along one
/// of its faces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Corner {
    /// Position (x, z) (m).
    pub point: Vec2,
    /// Unit directions from the corner along its two faces.
    pub away: [Vec2; 2],
}

/// The boundary of a convex solid in the x–z plane, extruded along y and mirrored
/// about x = 0: a grain at x is tested against the profile at |x|, and the normal's
/// x component takes the sign of x. The two mirrored halves must be more than one
/// grain diameter apart (a grain touches one side at most), which [`super::Cell`]
/// checks.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// Faces, in order along the boundary.
    pub faces: Vec<Face>,
    /// Convex corners (only these can be touched; a buried or flat junction has none).
    pub corners: Vec<Corner>,
    /// The highest z of any point of the profile (m), +∞ for a rising ray: a grain
    /// centred more than one radius above it touches nothing, so it is skipped early.
    pub z_max: Real,
}

impl Profile {
    /// A profile from its faces and convex corners.
    pub fn new(faces: Vec<Face>, corners: Vec<Corner>) -> Profile {
        let mut z_max = Real::NEG_INFINITY;
        for f in &faces {
            z_max = z_max.max(f.origin.y);
            z_max = z_max.max(if f.length.is_finite() {
                f.origin.y + f.length * f.tangent.y
            } else if f.tangent.y > 0.0 {
                Real::INFINITY
            } else {
                f.origin.y
            });
        }
        for c in &corners {
            z_max = z_max.max(c.point.y);
        }
        Profile {
            faces,
            corners,
            z_max,
        }
    }

    /// The contact of a grain of radius `r` at `p`, if any: the closest feature.
    #[inline(always)]
    pub fn contact(&self, p: Vec3, r: Real) -> Option<WallContact> {
        if p.z - r > self.z_max {
            return None;
        }
        let sx = if p.x < 0.0 { -1.0 } else { 1.0 };
        let q = Vec2::new(p.x.abs(), p.z);
        let mut best: Option<(Real, Vec2)> = None;
        // A centre exactly on the surface (distance 0) is a contact of overlap R: the
        // overlap guard then stops the run instead of letting the grain pass through.
        let mut consider = |dist: Real, n: Vec2| {
            if dist >= 0.0 && dist < r && best.is_none_or(|(d, _)| dist < d) {
                best = Some((dist, n));
            }
        };
        for f in &self.faces {
            let rel = q - f.origin;
            let s = rel.dot(f.tangent);
            if s >= 0.0 && s <= f.length {
                consider(rel.dot(f.normal), f.normal);
            }
        }
        for c in &self.corners {
            let rel = q - c.point;
            if rel.dot(c.away[0]) < 0.0 && rel.dot(c.away[1]) < 0.0 {
                let d2 = rel.length_squared();
                if d2 < r * r {
                    let d = d2.sqrt();
                    // On the edge itself: no direction; take the bisector of the faces'
                    // outward side (any choice does, the guard stops the run).
                    let n = if d > 0.0 {
                        rel / d
                    } else {
                        -(c.away[0] + c.away[1]).normalize_or(Vec2::Y)
                    };
                    consider(d, n);
                }
            }
        }
        best.map(|(dist, n)| WallContact {
            normal: Vec3::new(sx * n.x, 0.0, n.y),
            overlap: r - dist,
        })
    }
}
