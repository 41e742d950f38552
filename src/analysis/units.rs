//! The units rates are shown in, and the one conversion between them: tables give W in
//! m³/s and beside it in grains/s (the unit LIGGGHTS users quote), figures in cm³/s.

use crate::math::Real;
use crate::record::Record;

/// cm³ in one m³: figures show W in cm³/s.
pub(crate) const CM3_PER_M3: Real = 1e6;

/// W in grains per second from W in m³/s, for grains of diameter `d` (m): W / (π d³/6).
///
/// ```text
/// 1 mm grains: 1 grain = 5.236e-10 m³, so 3.3523e-7 m³/s = 640.2 grains/s
/// ```
pub(crate) fn grains_per_s(w: Real, d: Real) -> Real {
    w / (std::f64::consts::PI * d * d * d / 6.0)
}

/// The grain diameter of `records` (m), from the first one's grain volume π d³/6; NaN
/// without records.
pub(crate) fn grain_diameter<'a>(records: impl IntoIterator<Item = &'a Record>) -> Real {
    records.into_iter().next().map_or(Real::NAN, |r| {
        crate::math::pow(6.0 * r.grain_volume / std::f64::consts::PI, 1.0 / 3.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rate_of_1mm_grains_in_grains_per_second() {
        // π (1e-3)³ / 6 = 5.2360e-10 m³ a grain: 3.3523e-7 / 5.2360e-10 = 640.24.
        let g = grains_per_s(3.3523e-7, 1e-3);
        assert!((g - 640.24).abs() < 0.01, "{g}");
    }
}
