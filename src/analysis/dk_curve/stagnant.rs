//! The edge of the flat silo's stagnant zone, from its velocity profiles: in each
//! slice above the outlet, the |x| where the mean |v_z| falls below [`EDGE_FRACTION`]
//! of its value on the axis; a straight line through those edges; its angle to the
//! horizontal.

use crate::analysis::profiles::Profile;
use crate::math::Real;

/// The edge of the flowing region: where |v_z| falls below this fraction of the
/// axis's |v_z| in the same slice (issue #42: "where v_z falls below a small
/// fraction of its axis value"). **(choice)** 0.1; the report gives the angle at 0.05
/// and 0.2 beside it, so that the choice's weight can be seen.
pub const EDGE_FRACTION: Real = 0.1;

/// Slices whose edge is closer than this to the side wall (in d) are left out: there
/// the wall's own shear, not the stagnant zone, slows the grains.
pub const WALL_CLEARANCE_D: Real = 1.0;

/// The edge's |x| in one slice's folded profile (bins at `x`, values `v`, the first
/// bin on the axis): the first fall below `fraction` of the axis value, interpolated
/// linearly between the bins either side. None if the axis bin is empty or not
/// moving, or if no bin falls below.
pub fn edge_x(x: &[Real], v: &[Real], fraction: Real) -> Option<Real> {
    let axis = *v.first()?;
    if !(axis.is_finite() && axis > 0.0) {
        return None;
    }
    let level = fraction * axis;
    let mut prev = (x[0], axis);
    for (&xi, &vi) in x.iter().zip(v).skip(1) {
        if !vi.is_finite() {
            continue;
        }
        if vi < level {
            let (x0, v0) = prev;
            return Some(x0 + (xi - x0) * (v0 - level) / (v0 - vi));
        }
        prev = (xi, vi);
    }
    None
}

/// The edge's angle to the horizontal (degrees) from one set of slice profiles
/// (`vz[slice][bin]`, bins at `x`, slice edges `slices`, m): the least-squares line
/// x_e = a + b z through the edges of the slices that have one at least
/// [`WALL_CLEARANCE_D`] inside the wall, and atan(1/b). None with fewer than two such
/// slices; 90° when the edge does not widen upwards (b ≤ 0).
pub fn edge_angle(
    x: &[Real],
    slices: &[Real],
    vz: &[Vec<Real>],
    d: Real,
    fraction: Real,
) -> Option<Real> {
    let bin = x.get(1).map_or(d, |x1| x1 - x[0]);
    let wall = x.last()? + 0.5 * bin;
    let pts: Vec<(Real, Real)> = vz
        .iter()
        .enumerate()
        .filter_map(|(s, v)| {
            let z = 0.5 * (slices[s] + slices[s + 1]);
            edge_x(x, v, fraction)
                .filter(|&xe| xe < wall - WALL_CLEARANCE_D * d)
                .map(|xe| (z, xe))
        })
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as Real;
    let (mz, mx) = (
        pts.iter().map(|p| p.0).sum::<Real>() / n,
        pts.iter().map(|p| p.1).sum::<Real>() / n,
    );
    let szz: Real = pts.iter().map(|p| (p.0 - mz).powi(2)).sum();
    let szx: Real = pts.iter().map(|p| (p.0 - mz) * (p.1 - mx)).sum();
    let b = szx / szz;
    Some(if b <= 0.0 {
        90.0
    } else {
        (1.0 / b).atan().to_degrees()
    })
}

/// Every realisation of a profile.
fn all(p: &Profile) -> Vec<&Vec<Vec<Real>>> {
    p.each_vz.iter().collect()
}

/// The unweighted mean over the chosen realisations of their own bin means (NaN
/// where none of them has the bin): the profile a bootstrap draw resamples.
fn mean_of(each: &[&Vec<Vec<Real>>]) -> Vec<Vec<Real>> {
    let (ns, nb) = (each[0].len(), each[0][0].len());
    (0..ns)
        .map(|s| {
            (0..nb)
                .map(|b| {
                    let v: Vec<Real> = each
                        .iter()
                        .map(|r| r[s][b])
                        .filter(|v| v.is_finite())
                        .collect();
                    if v.is_empty() {
                        Real::NAN
                    } else {
                        v.iter().sum::<Real>() / v.len() as Real
                    }
                })
                .collect()
        })
        .collect()
}

/// The stagnant zone's edge angle of one friction: the mean over outlet sizes of each
/// size's angle, with bootstrap draws over realisations.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EdgeAngle {
    /// The angle (degrees), the mean over [`EdgeAngle::per_outlet`].
    pub value: Real,
    /// Its bootstrap standard deviation (degrees).
    pub se: Real,
    /// Realisations with profiles, all sizes together.
    pub realisations: usize,
    /// (D in d, its angle in degrees) per outlet size with an edge.
    pub per_outlet: Vec<(Real, Real)>,
    /// The angle at [`EDGE_FRACTION`] halved and doubled (degrees; NaN: no edge).
    pub at_other_fractions: (Real, Real),
    /// The draws: each size's realisations resampled with replacement, the mean angle
    /// again (draws where a size has no edge are left out).
    pub draws: Vec<Real>,
}

/// The edge angle from the flat silo's profiles at each outlet size (`profiles`: one
/// per size, with the realisations' own bin means), `draws` bootstrap draws with
/// `seed`. None when no size has an edge.
pub fn edge_angle_of(profiles: &[Profile], d: Real, draws: usize, seed: u64) -> Option<EdgeAngle> {
    let at = |p: &Profile, each: &[&Vec<Vec<Real>>], f: Real| {
        edge_angle(&p.x, &p.slices, &mean_of(each), d, f)
    };
    let per_outlet: Vec<(Real, Real)> = profiles
        .iter()
        .filter(|p| !p.each_vz.is_empty())
        .filter_map(|p| at(p, &all(p), EDGE_FRACTION).map(|a| (p.system.outlet_d, a)))
        .collect();
    if per_outlet.is_empty() {
        return None;
    }
    let used: Vec<&Profile> = profiles
        .iter()
        .filter(|p| per_outlet.iter().any(|o| o.0 == p.system.outlet_d))
        .collect();
    let mean = |f: Real| -> Real {
        let v: Vec<Real> = used.iter().filter_map(|p| at(p, &all(p), f)).collect();
        if v.len() == used.len() {
            v.iter().sum::<Real>() / v.len() as Real
        } else {
            Real::NAN
        }
    };
    let mut rng = crate::rng::Stream::new(seed);
    let mut out = vec![];
    for _ in 0..draws {
        let mut sum = 0.0;
        let mut ok = true;
        for p in &used {
            let n = p.each_vz.len();
            let pick: Vec<&Vec<Vec<Real>>> = (0..n).map(|_| &p.each_vz[rng.below(n)]).collect();
            match at(p, &pick, EDGE_FRACTION) {
                Some(a) => sum += a,
                None => ok = false,
            }
        }
        if ok {
            out.push(sum / used.len() as Real);
        }
    }
    let value = per_outlet.iter().map(|o| o.1).sum::<Real>() / per_outlet.len() as Real;
    Some(EdgeAngle {
        value,
        se: sd(&out),
        realisations: used.iter().map(|p| p.each_vz.len()).sum(),
        per_outlet,
        at_other_fractions: (mean(0.5 * EDGE_FRACTION), mean(2.0 * EDGE_FRACTION)),
        draws: out,
    })
}

/// The sample standard deviation (NaN below two values).
pub(super) fn sd(v: &[Real]) -> Real {
    if v.len() < 2 {
        return Real::NAN;
    }
    let m = v.iter().sum::<Real>() / v.len() as Real;
    (v.iter().map(|x| (x - m).powi(2)).sum::<Real>() / (v.len() - 1) as Real).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flowing region bounded by a line at `theta` degrees from the outlet's edge at
    /// D/2: |v_z| = 1 inside, 0.01 outside, sampled in 0.5 d bins.
    fn wedge(theta: Real, half_d: Real) -> (Vec<Real>, Vec<Real>, Vec<Vec<Real>>) {
        let d = 1e-3;
        let x: Vec<Real> = (0..20).map(|b| (b as Real + 0.5) * 0.5 * d).collect();
        let slices: Vec<Real> = (0..6).map(|s| 2.0 * s as Real * d).collect();
        let vz = (0..5)
            .map(|s| {
                let z = 0.5 * (slices[s] + slices[s + 1]);
                let edge = half_d * d + z / theta.to_radians().tan();
                x.iter()
                    .map(|&xi| if xi < edge { 1.0 } else { 0.01 })
                    .collect()
            })
            .collect();
        (x, slices, vz)
    }

    #[test]
    fn a_straight_edge_gives_its_angle_back() {
        for theta in [50.0, 60.0, 70.0] {
            let (x, s, vz) = wedge(theta, 2.5);
            let a = edge_angle(&x, &s, &vz, 1e-3, EDGE_FRACTION).unwrap();
            // Bins of 0.5 d quantise each edge by up to 0.25 d.
            assert!((a - theta).abs() < 4.0, "{a} for {theta}");
        }
    }

    #[test]
    fn edges_at_the_wall_and_empty_axes_are_left_out() {
        let (x, s, mut vz) = wedge(20.0, 2.5);
        // At 20° every slice's edge but the lowest's is at the wall (10 d): too few.
        assert!(edge_angle(&x, &s, &vz, 1e-3, EDGE_FRACTION).is_none());
        vz[0][0] = Real::NAN;
        assert_eq!(edge_x(&x, &vz[0], 0.1), None);
        assert_eq!(edge_x(&x, &[1.0, 0.5, 0.2], 0.1), None);
        let xe = edge_x(&[0.0, 1.0], &[1.0, 0.0], 0.1).unwrap();
        assert!((xe - 0.9).abs() < 1e-12);
    }
}
