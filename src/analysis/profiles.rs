//! Velocity profiles averaged over realisations, folded about x = 0, with their
//! between-realisation errors.

use super::stats::Estimate;
use super::System;
use crate::math::Real;
use crate::record::Record;

/// Mean |v_z| and |v_x| per |x| bin and slice, over the grain-frames of up to
/// `max_realisations` finished realisations of one system.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// The system.
    pub system: System,
    /// Realisations averaged.
    pub realisations: usize,
    /// Centres of the |x| bins (m).
    pub x: Vec<Real>,
    /// Slice edges (m).
    pub slices: Vec<Real>,
    /// Mean |v_z| (m/s) per slice, per bin; NaN where no grain passed.
    pub vz: Vec<Vec<Real>>,
    /// Mean |v_x| (m/s) per slice, per bin.
    pub vx: Vec<Vec<Real>>,
    /// Standard error of `vz` between realisations: the standard deviation of the
    /// realisations' own bin means over √n (NaN with fewer than 2 of them in the bin).
    pub vz_se: Vec<Vec<Real>>,
    /// The same for `vx`.
    pub vx_se: Vec<Vec<Real>>,
    /// Each realisation's own mean |v_z| per slice, per bin (NaN where no grain passed).
    pub each_vz: Vec<Vec<Vec<Real>>>,
    /// Where in the discharge the frames come from (the records' window; None: every
    /// frame after the skipped ones).
    pub window: Option<(Real, Real)>,
}

impl Profile {
    /// The mean |v_z| over the bins of `slices` whose centre satisfies `keep`, per
    /// realisation, then averaged over realisations: the estimate with its standard
    /// error (sd/√n, n − 1 degrees of freedom; NaN error for one realisation).
    pub fn region_vz(
        &self,
        slices: std::ops::Range<usize>,
        keep: impl Fn(Real) -> bool,
    ) -> Option<Estimate> {
        let per: Vec<Real> = self
            .each_vz
            .iter()
            .filter_map(|r| {
                let v: Vec<Real> = slices
                    .clone()
                    .flat_map(|s| {
                        self.x
                            .iter()
                            .zip(&r[s])
                            .filter(|(x, v)| keep(**x) && v.is_finite())
                            .map(|(_, v)| *v)
                    })
                    .collect();
                (!v.is_empty()).then(|| v.iter().sum::<Real>() / v.len() as Real)
            })
            .collect();
        if per.is_empty() {
            return None;
        }
        let (m, se) = between(&per);
        Some(Estimate {
            value: m,
            se,
            df: per.len() as Real - 1.0,
        })
    }
}

/// Sums over counts, per slice and bin; NaN where the count is 0.
fn means(sum: &[Vec<Real>], count: &[Vec<u64>]) -> Vec<Vec<Real>> {
    sum.iter()
        .zip(count)
        .map(|(s, c)| {
            s.iter()
                .zip(c)
                .map(|(&v, &k)| if k > 0 { v / k as Real } else { Real::NAN })
                .collect()
        })
        .collect()
}

/// Mean and standard error (sd/√n) of realisation values; NaN error below 2.
fn between(v: &[Real]) -> (Real, Real) {
    let n = v.len() as Real;
    let m = v.iter().sum::<Real>() / n;
    if v.len() < 2 {
        return (m, Real::NAN);
    }
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<Real>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Averages the profiles of the first `max_realisations` finished realisations (in
/// replica order) of `system`, folding bins at ±x together. None without any.
pub fn average(records: &[Record], system: System, max_realisations: usize) -> Option<Profile> {
    let chosen: Vec<&Record> = records
        .iter()
        .filter(|r| {
            System::of(r) == system
                && r.outcome == crate::protocol::Outcome::Finished
                && r.profiles.is_some()
        })
        .take(max_realisations)
        .collect();
    let first = chosen.first()?.profiles.as_ref()?;
    let bins = first.count[0].len();
    let half = bins / 2;
    let ns = first.slices.len() - 1;
    let mut sz = vec![vec![0.0; half]; ns];
    let mut sx = vec![vec![0.0; half]; ns];
    let mut n = vec![vec![0u64; half]; ns];
    // Each realisation's folded means, for the errors between realisations.
    let mut each_z = vec![];
    let mut each_x = vec![];
    for r in &chosen {
        let p = r.profiles.as_ref()?;
        let mut rz = vec![vec![0.0; half]; ns];
        let mut rx = vec![vec![0.0; half]; ns];
        let mut rn = vec![vec![0u64; half]; ns];
        for s in 0..ns {
            for b in 0..bins {
                // Bin b covers [x0 + b w, x0 + (b+1) w) with x0 = −bins w / 2: fold to |x|.
                let f = if b >= half { b - half } else { half - 1 - b };
                rz[s][f] += p.sum_vz[s][b];
                rx[s][f] += p.sum_vx[s][b];
                rn[s][f] += p.count[s][b];
            }
        }
        for s in 0..ns {
            for f in 0..half {
                sz[s][f] += rz[s][f];
                sx[s][f] += rx[s][f];
                n[s][f] += rn[s][f];
            }
        }
        each_z.push(means(&rz, &rn));
        each_x.push(means(&rx, &rn));
    }
    let se = |each: &Vec<Vec<Vec<Real>>>| -> Vec<Vec<Real>> {
        (0..ns)
            .map(|s| {
                (0..half)
                    .map(|f| {
                        let v: Vec<Real> = each
                            .iter()
                            .map(|r| r[s][f])
                            .filter(|v| v.is_finite())
                            .collect();
                        if v.is_empty() {
                            Real::NAN
                        } else {
                            between(&v).1
                        }
                    })
                    .collect()
            })
            .collect()
    };
    Some(Profile {
        system,
        realisations: chosen.len(),
        x: (0..half)
            .map(|b| (b as Real + 0.5) * first.bin_width)
            .collect(),
        slices: first.slices.clone(),
        vz: means(&sz, &n),
        vx: means(&sx, &n),
        vz_se: se(&each_z),
        vx_se: se(&each_x),
        each_vz: each_z,
        window: first.window,
    })
}

/// Margin of the equal-openings equivalence test: the mean |v_z| over the layers above
/// 4 d of the two systems agree when the 90% interval of their relative difference lies
/// inside ±5% (two one-sided tests at 5%).
pub const PROFILE_MARGIN: Real = 0.05;

/// Draws of the parametric bootstrap for the fitted minimum.
pub const MINIMUM_DRAWS: usize = 2000;

/// The minimum of v_z(x = 0) against α for one outlet, from a weighted quadratic fit.
#[derive(Clone, Debug, PartialEq)]
pub struct Minimum {
    /// Angles fitted.
    pub angles: usize,
    /// Where the fitted quadratic is lowest on the fitted range of α (degrees).
    pub at: Real,
    /// 2.5% and 97.5% points of `at` over the bootstrap draws (degrees).
    pub interval: (Real, Real),
    /// Share of draws whose quadratic curves upward (c > 0).
    pub upward: Real,
    /// The bootstrap's p-values: for "a minimum near 30°", the largest of 2 × the share
    /// of draws lowest below 15°, 2 × the share lowest above 45° and the share that does
    /// not curve upward (below 0.05 when the 95% interval lies inside [15°, 45°] and
    /// more than 95% of draws curve upward); against it, 2 × the smaller of the shares
    /// lowest at or above 20° and at or below 40° (below 0.05 when the interval misses
    /// [20°, 40°]).
    pub evidence: super::stats::Evidence,
    /// The verdict on "a minimum near 30°" from `evidence` at 5%, before any correction
    /// for the other findings.
    pub verdict: super::stats::Verdict,
}

/// A draw from Student's t with `df` degrees of freedom (normal for infinite df): a
/// normal over the root of a chi-square (a sum of squared normals, `df` rounded down,
/// at least 1) over its degrees of freedom.
fn student(rng: &mut crate::rng::Stream, df: Real) -> Real {
    let z = rng.normal();
    if !df.is_finite() {
        return z;
    }
    let k = (df.floor() as usize).max(1);
    let chi2: Real = (0..k).map(|_| rng.normal().powi(2)).sum();
    z / (chi2 / k as Real).sqrt()
}

/// Weighted least-squares quadratic v = a + b u + c u² (u = α − centre), weights 1/se².
fn quadratic(points: &[(Real, Real, Real)], centre: Real) -> Option<[Real; 3]> {
    let mut m = [[0.0; 3]; 3];
    let mut r = [0.0; 3];
    for &(a, v, se) in points {
        let u = a - centre;
        let w = 1.0 / (se * se);
        let basis = [1.0, u, u * u];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += w * basis[i] * basis[j];
            }
            r[i] += w * basis[i] * v;
        }
    }
    // Cramer's rule on the 3 × 3 normal equations.
    let det = |m: &[[Real; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    if !(d.abs() > 0.0 && d.is_finite()) {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = r[i];
        }
        *o = det(&mk) / d;
    }
    Some(out)
}

/// The lowest point of a + b u + c u² on [lo, hi] (u = α − centre), in α.
fn lowest(q: [Real; 3], centre: Real, lo: Real, hi: Real) -> Real {
    let f = |a: Real| {
        let u = a - centre;
        q[0] + q[1] * u + q[2] * u * u
    };
    let mut best = if f(lo) <= f(hi) { lo } else { hi };
    if q[2] > 0.0 {
        let a = (centre - q[1] / (2.0 * q[2])).clamp(lo, hi);
        if f(a) < f(best) {
            best = a;
        }
    }
    best
}

/// Fits a quadratic to (α, v, se) points and finds where it is lowest, with a 95%
/// interval from a parametric bootstrap (each v drawn again as v + se·T, T from
/// Student's t with `df` degrees of freedom — the errors' own, n − 1 for n
/// realisations; infinite for known errors — `MINIMUM_DRAWS` times, seeded by `seed`).
/// Needs 4 or more angles with finite, positive errors, some below and some above 30°.
///
/// Verdict on "a minimum near 30°" (see [`Minimum::evidence`]): *reproduced* when the
/// interval lies inside [15°, 45°] and over 95% of the draws curve upward;
/// *contradicted* when the interval misses [20°, 40°] altogether (the lowest point is
/// elsewhere, an end included); otherwise *consistent*.
pub fn fitted_minimum(points: &[(Real, Real, Real)], df: Real, seed: u64) -> Option<Minimum> {
    let pts: Vec<(Real, Real, Real)> = points
        .iter()
        .copied()
        .filter(|p| p.1.is_finite() && p.2.is_finite() && p.2 > 0.0)
        .collect();
    let lo = pts.iter().map(|p| p.0).fold(Real::INFINITY, Real::min);
    let hi = pts.iter().map(|p| p.0).fold(Real::NEG_INFINITY, Real::max);
    if pts.len() < 4 || lo >= 30.0 || hi <= 30.0 {
        return None;
    }
    let centre = 0.5 * (lo + hi);
    let q = quadratic(&pts, centre)?;
    let at = lowest(q, centre, lo, hi);
    let mut rng = crate::rng::Stream::new(seed);
    let mut ats = Vec::with_capacity(MINIMUM_DRAWS);
    let mut up = 0usize;
    for _ in 0..MINIMUM_DRAWS {
        let draw: Vec<(Real, Real, Real)> = pts
            .iter()
            .map(|&(a, v, se)| (a, v + se * student(&mut rng, df), se))
            .collect();
        let Some(qd) = quadratic(&draw, centre) else {
            continue;
        };
        if qd[2] > 0.0 {
            up += 1;
        }
        ats.push(lowest(qd, centre, lo, hi));
    }
    if ats.is_empty() {
        return None;
    }
    ats.sort_by(|a, b| a.total_cmp(b));
    let pick = |p: Real| ats[((p * (ats.len() - 1) as Real).round() as usize).min(ats.len() - 1)];
    let interval = (pick(0.025), pick(0.975));
    let upward = up as Real / ats.len() as Real;
    let share = |f: &dyn Fn(Real) -> bool| {
        ats.iter().filter(|&&a| f(a)).count() as Real / ats.len() as Real
    };
    let evidence = super::stats::Evidence {
        for_claim: (2.0 * share(&|a| a < 15.0))
            .max(2.0 * share(&|a| a > 45.0))
            .max(1.0 - upward)
            .min(1.0),
        against: (2.0 * share(&|a| a >= 20.0).min(share(&|a| a <= 40.0))).min(1.0),
    };
    Some(Minimum {
        angles: pts.len(),
        at,
        interval,
        upward,
        evidence,
        verdict: evidence.verdict(0.05),
    })
}

/// The equal-openings comparison of (D₁ at 45°) `p` with (D₂ at 0°) `q`: the mean |v_z|
/// in L1 and in L2 inside |x| < D₁/2 (the paper: they differ there, and the difference
/// remains in L2) and over the layers above 4 d to |x| = 10 d (the paper: they agree
/// there), each per realisation, then averaged.
#[derive(Clone, Debug, PartialEq)]
pub struct EqualOpenings {
    /// (D₁, D₂) in d.
    pub pair: (Real, Real),
    /// p − q in L1 inside D₁/2 (m/s).
    pub inside: Estimate,
    /// p − q in L2 inside D₁/2 (m/s).
    pub l2: Estimate,
    /// The same relative to q's L2 value.
    pub l2_rel: Estimate,
    /// p/q − 1 above 4 d.
    pub above: Estimate,
    /// The tests of "differ inside in L1, agree above 4 d": for, the larger of the
    /// two-sided p of the L1 difference (0) and the two one-sided tests' p of the
    /// layers above within ±[`PROFILE_MARGIN`]; against, 2 × the smaller of the two
    /// one-sided tests' p of the L1 difference within the margin (relative to q) and the
    /// two-sided p of the layers above. None without errors.
    pub evidence: Option<super::stats::Evidence>,
    /// The tests of "the difference remains in L2": for, the two-sided p of the L2
    /// difference; against, the two one-sided tests' p of it within the margin.
    pub l2_evidence: Option<super::stats::Evidence>,
    /// The verdict on the L1 and above claim at 5%, before any correction for the
    /// other findings: *reproduced* when the inside difference excludes 0 (95%) and the
    /// layers above are equivalent within ±[`PROFILE_MARGIN`]; *contradicted* when the
    /// inside is equivalent within the margin (relative to q) or the layers above differ
    /// (95% excludes 0; either at 2.5%); otherwise *consistent*; *not testable* without
    /// errors.
    pub verdict: super::stats::Verdict,
    /// The verdict on the L2 claim at 5%.
    pub l2_verdict: super::stats::Verdict,
}

/// See [`EqualOpenings`]; `d` is the grain diameter (m). None without both profiles.
pub fn equal_openings(p: &Profile, q: &Profile, d: Real) -> Option<EqualOpenings> {
    use super::stats::{difference, p_equivalent, p_two_sided, ratio, testable, Evidence, Verdict};
    let d1 = p.system.outlet_d;
    let ns = p.vz.len();
    let inner = |x: Real| x < 0.5 * d1 * d;
    let upper = |x: Real| x <= 10.0 * d;
    let (pi, qi) = (p.region_vz(0..1, inner)?, q.region_vz(0..1, inner)?);
    let (p2, q2) = (p.region_vz(1..2, inner)?, q.region_vz(1..2, inner)?);
    let (pa, qa) = (p.region_vz(2..ns, upper)?, q.region_vz(2..ns, upper)?);
    let inside = difference(pi, qi);
    let l2 = difference(p2, q2);
    let mut above = ratio(pa, qa);
    above.value -= 1.0;
    let rel = |e: Estimate, base: Estimate| Estimate {
        value: e.value / base.value,
        se: e.se / base.value,
        df: e.df,
    };
    let (inside_rel, l2_rel) = (rel(inside, qi), rel(l2, q2));
    let evidence = (testable(&inside) && testable(&above)).then(|| Evidence {
        for_claim: p_two_sided(inside).max(p_equivalent(above, PROFILE_MARGIN)),
        against: (2.0 * p_equivalent(inside_rel, PROFILE_MARGIN).min(p_two_sided(above))).min(1.0),
    });
    let l2_evidence = testable(&l2).then(|| Evidence {
        for_claim: p_two_sided(l2),
        against: p_equivalent(l2_rel, PROFILE_MARGIN),
    });
    let verdict = |e: Option<Evidence>| e.map_or(Verdict::NotTestable, |e| e.verdict(0.05));
    Some(EqualOpenings {
        pair: (d1, q.system.outlet_d),
        inside,
        l2,
        l2_rel,
        above,
        evidence,
        l2_evidence,
        verdict: verdict(evidence),
        l2_verdict: verdict(l2_evidence),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::geometry::{Cell, Container};
    use crate::engine::material::Material;
    use crate::engine::particles::Particles;
    use crate::engine::scene::{Params, Scene};
    use crate::math::Vec3;
    use crate::record::Profiles;

    #[test]
    fn binning_gives_a_known_profile() {
        // Grains placed in L1 with |v_z| = 0.1 + |x| and |v_x| = 2|x| (x in m·1000): the
        // folded means return exactly those values at every bin centre.
        let cell = Cell::paper(Container::Silo, 5.5, 0.0).unwrap();
        let d = 1e-3;
        let m = Material::PAPER;
        let mut p = Particles::new();
        for b in 0..120 {
            let x = -0.03 + (b as Real + 0.5) * 0.5e-3;
            p.push(Vec3::new(x, 0.0, 1e-3), 5e-4, m.sphere_mass(5e-4));
            p.vel[b] = Vec3::new(2.0 * x.abs() * 1e3, 0.0, -(0.1 + x.abs() * 1e3));
        }
        let scene = Scene::new(
            p,
            cell.walls(false),
            cell.periodic_x(),
            m,
            Params::for_grains(&m, d, 0.1),
        );
        let mut prof = Profiles::new(&cell, d, 0.5 * d, 0);
        prof.add(&scene);
        prof.add(&scene);
        let rec: Record = serde_json::from_value(serde_json::json!({
            "format": "t", "engine_version": "t", "spec_sha256": "t", "container": "silo", "outlet_d": 5.5, "angle_deg": 0.0, "replica": 0, "seed": 0,
            "grains": 120, "grain_volume": 1.0, "end_count": 0, "dt": 1.0, "outcome": "finished",
            "error": null, "settling": null, "steps": 0, "grain_steps": 0, "discharge_time": 0.0,
            "remaining": [], "rate": null, "profiles": prof, "frames": 2, "frames_sha256": null,
            "final_state_hash": null, "trajectory": null
        }))
        .unwrap();
        let avg = average(&[rec], System::of_parts(Container::Silo, 5.5, 0.0), 10).unwrap();
        assert_eq!(avg.x.len(), 60);
        for (b, &x) in avg.x.iter().enumerate() {
            let vz = avg.vz[0][b];
            assert!((vz - (0.1 + x * 1e3)).abs() < 1e-12, "bin {b}: {vz}");
            assert!((avg.vx[0][b] - 2.0 * x * 1e3).abs() < 1e-12);
            assert!(avg.vz[1][b].is_nan(), "nothing in L2");
        }
    }
}
