//! The periodic boundary in x (the paper's cell has none; tests and benchmarks use
//! one), in one form: positions are kept in [−w/2, w/2) ([`wrap_x`]), separations
//! taken to the nearest image ([`image_dx`], written without branches so that the
//! batched staging and the one-contact loops run the same operations; the AVX-512 and
//! AVX2 staging in [`crate::engine::simd`] is its lane-by-lane copy), and cell indices
//! taken round the ring of cells ([`wrap_cell`]).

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

/// Minimum-image x separation in a cell periodic with length `w`: dx − w above w/2,
/// dx + w below −w/2, else dx. Selects, no branches (both tests cannot hold at once,
/// so the order of the selects does not matter).
#[inline(always)]
pub fn image_dx(dx: Real, w: Real) -> Real {
    let half = 0.5 * w;
    let up = if dx < -half { dx + w } else { dx };
    if dx > half {
        dx - w
    } else {
        up
    }
}

/// [`image_dx`] in a cell periodic with length `w`, if periodic, or `dx` itself.
#[inline]
pub fn wrap_dx(dx: Real, periodic: Option<Real>) -> Real {
    match periodic {
        Some(w) => image_dx(dx, w),
        None => dx,
    }
}

/// Cell index `c` (one step outside 0..n at most, or inside) taken round a ring of `n`
/// cells.
#[inline]
pub fn wrap_cell(c: i64, n: usize) -> i64 {
    c.rem_euclid(n as i64)
}
