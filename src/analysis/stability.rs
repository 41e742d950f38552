//! Where the integrator fails: the largest stable time step, found by bisection.

use crate::engine::pipeline::StepError;
use crate::engine::scene::Scene;
use crate::math::Real;

/// The outcome of a run at one time-step fraction.
#[derive(Clone, Debug, PartialEq)]
pub enum Trial {
    /// Ran for the whole time with every overlap under the bound.
    Stable,
    /// Stopped by the guard (or non-finite state) with this error.
    Stopped(StepError),
}

/// Runs `make(fraction)` for `time` seconds of simulated time.
pub fn trial(make: &dyn Fn(Real) -> Scene, fraction: Real, time: Real) -> Trial {
    let mut s = make(fraction);
    let steps = (time / s.params.dt).ceil() as u64;
    match s.run_steps(steps) {
        Ok(()) => Trial::Stable,
        Err(e) => Trial::Stopped(e),
    }
}

/// The largest time-step fraction (of the Rayleigh time) in [`lo`, `hi`] at which the
/// scene runs `time` seconds without the overlap guard firing, to within `tol`
/// (relative), by bisection. `lo` must be stable and `hi` must not. Returns
/// (largest stable, smallest unstable, the error at the latter).
pub fn largest_stable_fraction(
    make: &dyn Fn(Real) -> Scene,
    mut lo: Real,
    mut hi: Real,
    time: Real,
    tol: Real,
) -> Result<(Real, Real, StepError), String> {
    if let Trial::Stopped(e) = trial(make, lo, time) {
        return Err(format!("the lower bound {lo} T_R is not stable: {e}"));
    }
    let mut err = match trial(make, hi, time) {
        Trial::Stable => return Err(format!("the upper bound {hi} T_R is stable")),
        Trial::Stopped(e) => e,
    };
    while hi - lo > tol * lo {
        let mid = 0.5 * (lo + hi);
        match trial(make, mid, time) {
            Trial::Stable => lo = mid,
            Trial::Stopped(e) => {
                hi = mid;
                err = e;
            }
        }
    }
    Ok((lo, hi, err))
}
