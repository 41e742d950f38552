//! The walls as a viewer draws them, for the MCAP and VTK writers.

use crate::engine::geometry::{Cell, Container};
use crate::math::{Real, Vec3};

/// The walls as a viewer draws them (one definition for the MCAP and VTK writers): the
/// cell's width, a drawing height for the plates, the gap, and the floor's (or the
/// hopper's walls') cross-section as polylines in the mid-plane (x, 0, z), left and right
/// of the outlet.
#[derive(Clone, Debug, PartialEq)]
pub struct WallOutline {
    /// Width in x (m).
    pub width: Real,
    /// Height the plates are drawn to (m).
    pub height: Real,
    /// Gap between the plates (m).
    pub gap: Real,
    /// The floor's cross-section, as polylines.
    pub strips: Vec<Vec<Vec3>>,
}

impl WallOutline {
    /// The outline of `cell`.
    pub fn of(cell: &Cell) -> WallOutline {
        let w = cell.width;
        let (half_d, tau, zeta) = (0.5 * cell.outlet, cell.bevel_run, cell.depth());
        let height = 0.25 * w.max(0.06);
        let p = |x: Real, z: Real| Vec3::new(x, 0.0, z);
        let strips = match cell.container {
            Container::Silo => vec![
                vec![
                    p(-0.5 * w, 0.0),
                    p(-half_d - tau, 0.0),
                    p(-half_d, -zeta),
                    p(-0.5 * w, -zeta),
                ],
                vec![
                    p(0.5 * w, 0.0),
                    p(half_d + tau, 0.0),
                    p(half_d, -zeta),
                    p(0.5 * w, -zeta),
                ],
            ],
            Container::Hopper => {
                let h = (0.5 * w - half_d) * crate::math::tan(crate::math::radians(cell.angle_deg));
                vec![
                    vec![p(-0.5 * w, height.max(h)), p(-0.5 * w, h), p(-half_d, 0.0)],
                    vec![p(0.5 * w, height.max(h)), p(0.5 * w, h), p(half_d, 0.0)],
                ]
            }
        };
        WallOutline {
            width: w,
            height,
            gap: cell.gap,
            strips,
        }
    }
}
