//! Numeric types and the one place that picks transcendental functions.
//!
//! Every length, time and mass inside the engine is an SI `f64`. Square roots and
//! the four basic operations are correctly rounded by IEEE 754, so they give the same
//! bits on every platform; transcendental functions (`ln`, `pow`, `tan`, …) are not,
//! so the engine takes them from `libm` and computes them once, at setup.

/// The floating-point type of the engine.
pub type Real = f64;

/// Three-component vector (x across the outlet, y between the plates, z up).
pub use glam::DVec3 as Vec3;

/// Two-component vector in the x–z plane of the cell's cross-section.
pub use glam::DVec2 as Vec2;

/// Natural logarithm, platform-independent.
pub fn ln(x: Real) -> Real {
    libm::log(x)
}

/// `x` to the power `y`, platform-independent.
pub fn pow(x: Real, y: Real) -> Real {
    libm::pow(x, y)
}

/// Tangent of an angle in radians, platform-independent.
pub fn tan(x: Real) -> Real {
    libm::tan(x)
}

/// Sine of an angle in radians, platform-independent.
pub fn sin(x: Real) -> Real {
    libm::sin(x)
}

/// Cosine of an angle in radians, platform-independent.
pub fn cos(x: Real) -> Real {
    libm::cos(x)
}

/// The angle of the point (x, y) from the +x axis, in (−π, π], platform-independent.
pub fn atan2(y: Real, x: Real) -> Real {
    libm::atan2(y, x)
}

/// Degrees to radians.
pub fn radians(deg: Real) -> Real {
    deg * (std::f64::consts::PI / 180.0)
}

/// 1/√x for x > 0, from the four basic operations alone (so the same bits on every
/// platform and vector width, like √ itself): an integer first guess (relative error
/// below 3.5%), then four Newton steps y ← y (3/2 − (x/2) y²), each of which squares
/// the error, so that the result is within a few units in the last place. A sixth of
/// the cost of √ and a division where these run eight lanes at a time, because
/// multiplications pipeline and the divider does not.
///
/// For x = 0 it returns a large finite number (≈ 7·10¹⁵⁴): callers multiply it by a
/// quantity that is zero then, or select away the result. NaN stays NaN.
///
/// ```
/// use silo::math::rsqrt;
/// for x in [1e-20, 2.5e-7, 1.0, 2.0, 3.7e15] {
///     let exact = 1.0 / f64::sqrt(x);
///     assert!((rsqrt(x) - exact).abs() <= 4.0 * f64::EPSILON * exact);
/// }
/// ```
#[inline(always)]
pub fn rsqrt(x: Real) -> Real {
    let half = 0.5 * x;
    let mut y = Real::from_bits(0x5FE6_EB50_C7B5_37A9 - (x.to_bits() >> 1));
    y = y * (1.5 - half * y * y);
    y = y * (1.5 - half * y * y);
    y = y * (1.5 - half * y * y);
    y * (1.5 - half * y * y)
}
