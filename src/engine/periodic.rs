//! The periodic boundary in x (the paper's cell has none; tests and benchmarks use
//! one): positions are kept in [−w/2, w/2), separations taken to the nearest image.

use crate::math::Real;

/// Wraps `x` into [−w/2, w/2).
#[inline]
pub fn wrap_x(x: Real, w: Real) -> Real {
    let h = 0.5 * w;
    if x >= h {
        x - w
    } else if x < -h {
        x + w
    } else {
        x
    }
}

/// Minimum-image x separation in a cell periodic with length `w`, or `dx` itself.
#[inline]
pub fn wrap_dx(dx: Real, periodic: Option<Real>) -> Real {
    match periodic {
        Some(w) if dx > 0.5 * w => dx - w,
        Some(w) if dx < -0.5 * w => dx + w,
        _ => dx,
    }
}
