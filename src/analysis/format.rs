//! How the analysis writes numbers in tables and prose: floats, p-values, containers.

use crate::engine::geometry::Container;
use crate::math::Real;

/// A float in scientific notation with 4 decimals, "—" when not finite.
pub(crate) fn fmt_e(x: Real) -> String {
    if x.is_finite() {
        format!("{x:.4e}")
    } else {
        "—".into()
    }
}

/// A float with `p` decimals, "—" when not finite.
pub(crate) fn fmt_f(x: Real, p: usize) -> String {
    if x.is_finite() {
        format!("{x:.p$}")
    } else {
        "—".into()
    }
}

/// "silo" or "hopper".
pub(crate) fn container_name(c: Container) -> &'static str {
    match c {
        Container::Silo => "silo",
        Container::Hopper => "hopper",
    }
}

/// A p-value for the report: 3 decimals, or "< 0.001".
pub(crate) fn fmt_p(p: Real) -> String {
    if !p.is_finite() {
        "—".into()
    } else if p < 0.001 {
        "< 0.001".into()
    } else {
        fmt_f(p, 3)
    }
}

/// "p = x" with [`fmt_p`]'s x, or "p < 0.001".
pub(crate) fn p_is(p: Real) -> String {
    let x = fmt_p(p);
    if x.starts_with('<') {
        format!("p {x}")
    } else {
        format!("p = {x}")
    }
}

/// A rate per grain and its interval (value, low, high) as "x [lo, hi]" per 10⁴ grains,
/// two decimals.
pub(crate) fn per_10k(x: (Real, Real, Real)) -> String {
    format!(
        "{} [{}, {}]",
        fmt_f(x.0 * 1e4, 2),
        fmt_f(x.1 * 1e4, 2),
        fmt_f(x.2 * 1e4, 2)
    )
}
