//! The discharge rate W of one realisation: the least-squares slope of the discharged
//! volume V(t) over its steady part.

use crate::math::Real;
use serde::{Deserialize, Serialize};

/// A fitted rate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateFit {
    /// W (m³/s).
    pub rate: Real,
    /// First time of the window (s).
    pub t_start: Real,
    /// Last time of the window (s).
    pub t_end: Real,
    /// Points in the window.
    pub points: u32,
}

/// The window of the rate fit, as fractions of the grains that leave before the end
/// count (SPEC §7): from the 20% point to the 80% point.
pub const RATE_WINDOW: (Real, Real) = (0.2, 0.8);

/// The volume πd³/6 of a grain of diameter `d` (m³), computed in one place for the
/// records and the discharge's window stop.
pub fn grain_volume(d: Real) -> Real {
    std::f64::consts::PI * d * d * d / 6.0
}

/// Whether a count `n` is past the window's upper end `hi`: more than `hi` of the volume
/// that leaves has left, by [`in_window`]'s own arithmetic. Every point that
/// [`fit_rate`] uses comes before the first such count, and none after it is in the
/// window unless the count rises again (a grain that left coming back above the lip),
/// so a discharge that stops there ([`crate::protocol::Protocol::stop_at_window`]) has
/// the fit of one that goes on, bit for bit (tested).
pub fn past_window(n0: u32, n: u32, end_count: u32, grain_volume: Real, hi: Real) -> bool {
    !in_window(n0, n, end_count, grain_volume, 0.0, hi)
}

/// Whether a count `n` lies in the window `(lo, hi)` of a discharge that started with
/// `n0` grains and ends below `end_count`: the discharged volume between `lo` and `hi`
/// of the volume that leaves (the test [`fit_rate`] applies to each count).
pub fn in_window(n0: u32, n: u32, end_count: u32, grain_volume: Real, lo: Real, hi: Real) -> bool {
    let total = n0.saturating_sub(end_count) as Real * grain_volume;
    let v = n0.saturating_sub(n) as Real * grain_volume;
    v >= lo * total && v <= hi * total
}

/// Least-squares slope of V(t) = (n₀ − n(t))·`grain_volume`, using the points whose
/// discharged volume lies between `lo` and `hi` (fractions, SPEC §7: 0.2 and 0.8) of
/// the volume that leaves before the end count, (n₀ − `end_count`)·`grain_volume`.
/// `remaining` is (t, n(t)) with n₀ = n(0). None with fewer than 3 points.
///
/// ```
/// # use silo::rate::fit_rate;
/// // 100 grains leave at 50 grains/s; each has volume 1e-9 m³.
/// let n: Vec<(f64, u32)> = (0..=200).map(|k| (0.01 * k as f64, 100 - (k / 2).min(100) as u32)).collect();
/// let fit = fit_rate(&n, 1e-9, 0, 0.2, 0.8).unwrap();
/// assert!((fit.rate - 5e-8).abs() < 1e-10);
/// ```
pub fn fit_rate(
    remaining: &[(Real, u32)],
    grain_volume: Real,
    end_count: u32,
    lo: Real,
    hi: Real,
) -> Option<RateFit> {
    let n0 = remaining.first()?.1;
    let window: Vec<(Real, Real)> = remaining
        .iter()
        .filter(|&&(_, n)| in_window(n0, n, end_count, grain_volume, lo, hi))
        .map(|&(t, n)| (t, n0.saturating_sub(n) as Real * grain_volume))
        .collect();
    if window.len() < 3 {
        return None;
    }
    let k = window.len() as Real;
    let tm = window.iter().map(|p| p.0).sum::<Real>() / k;
    let vm = window.iter().map(|p| p.1).sum::<Real>() / k;
    let (mut stt, mut stv) = (0.0, 0.0);
    for &(t, v) in &window {
        stt += (t - tm) * (t - tm);
        stv += (t - tm) * (v - vm);
    }
    if stt <= 0.0 {
        return None;
    }
    Some(RateFit {
        rate: stv / stt,
        t_start: window[0].0,
        t_end: window[window.len() - 1].0,
        points: window.len() as u32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_slope_through_noise() {
        // n(t) = 6000 − 600 t grains, with ±2 grains of seeded noise, sampled every
        // 0.01 s: the fit over 20–80% recovers 600 grains/s within 1%.
        let mut rng = crate::rng::Stream::new(1);
        let vg = 5.236e-10;
        let n: Vec<(Real, u32)> = (0..=1000)
            .map(|k| {
                let t = 0.01 * k as Real;
                let ideal = (6000.0 - 600.0 * t).max(900.0);
                let noisy = if k == 0 {
                    6000.0
                } else {
                    ideal + rng.range(-2.0..2.0)
                };
                (t, noisy.round() as u32)
            })
            .collect();
        let fit = fit_rate(&n, vg, 1000, 0.2, 0.8).unwrap();
        let expected = 600.0 * vg;
        assert!((fit.rate - expected).abs() < 0.01 * expected, "{fit:?}");
        assert!(fit.t_start > 1.6 && fit.t_end < 6.8, "{fit:?}");
    }

    #[test]
    fn a_count_cut_at_the_first_point_past_the_window_has_the_same_fit() {
        // A discharge with noise, cut where a run that stops at the window's end
        // stops: at the first count past the 80% point.
        let mut rng = crate::rng::Stream::new(7);
        let vg = grain_volume(1e-3);
        let mut n = 6000.0;
        let full: Vec<(Real, u32)> = (0..=1200)
            .map(|k| {
                if k > 0 {
                    n = (n - 5.0 + rng.range(-3.0..3.0)).max(900.0);
                }
                (0.01 * k as Real, n.round() as u32)
            })
            .collect();
        let n0 = full[0].1;
        let cut = full
            .iter()
            .position(|&(_, c)| past_window(n0, c, 1000, vg, RATE_WINDOW.1))
            .unwrap();
        assert!(cut > 10 && cut < full.len() - 10, "{cut}");
        let (lo, hi) = RATE_WINDOW;
        let whole = fit_rate(&full, vg, 1000, lo, hi).unwrap();
        let stopped = fit_rate(&full[..=cut], vg, 1000, lo, hi).unwrap();
        assert_eq!(whole, stopped);
        // One point fewer and the last window point is lost: the cut is the earliest.
        let short = fit_rate(&full[..cut - 1], vg, 1000, lo, hi).unwrap();
        assert_ne!(whole, short);
    }
}
