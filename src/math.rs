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

/// Degrees to radians.
pub fn radians(deg: Real) -> Real {
    deg * (std::f64::consts::PI / 180.0)
}
