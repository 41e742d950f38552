//! The silo's W(α)/W(0) under each variant that runs both angles from one packing per
//! replica, against the reference's.

use super::point::Point;
use crate::analysis::stats::Equivalence;
use crate::analysis::RunSet;
use crate::engine::geometry::Container;
use crate::manifest::Manifest;
use crate::math::Real;

/// The equivalence margin on the ratio W(α)/W(0) against the reference's: ±0.05
/// **(choice)**, what ±[`super::W_MARGIN`] on each of the two rates gives a ratio near 1.2
/// (1.2 × √2 × 3% ≈ 0.05).
pub const RATIO_MARGIN: Real = 0.05;

/// The silo's W(α)/W(0) under one variant, from runs that share a packing per replica.
#[derive(Clone, Debug)]
pub struct RatioPoint {
    /// Variant name (`reference` for the reference).
    pub variant: String,
    /// Outlet D (d) and angle α (degrees) of the numerator.
    pub outlet_d: Real,
    /// The angle of the numerator.
    pub angle_deg: Real,
    /// The mean over replicas of the per-replica ratio (both angles from one packing),
    /// with its standard error over replicas.
    pub ratio: crate::analysis::stats::Estimate,
    /// Replicas with both rates.
    pub replicas: usize,
    /// The difference from the reference's ratio: paired over replicas for a paired
    /// variant (each replica's ratio against the reference replica's), else the
    /// difference of the two means (Welch); `None` for the reference.
    pub delta: Option<crate::analysis::stats::Estimate>,
    /// Whether `delta` is paired.
    pub paired: bool,
}

impl RatioPoint {
    /// The equivalence verdict on `delta` against ±[`RATIO_MARGIN`].
    pub fn equivalence(&self) -> Equivalence {
        self.delta
            .map_or(Equivalence::NotTestable, |d| d.equivalence(RATIO_MARGIN))
    }
}

/// Per replica, W(α)/W(0) of `variant` on the silo at outlet `d`, where both angles give
/// a rate (None where either does not), for every replica in `replicas`.
fn replica_ratios(
    set: &RunSet,
    variant: Option<&str>,
    d: Real,
    angle: Real,
    replicas: &[u32],
) -> Vec<Option<Real>> {
    let rate = |a: Real, rep: u32| {
        set.records
            .iter()
            .find(|r| {
                r.variant.as_deref() == variant
                    && r.container == Container::Silo
                    && r.outlet_d == d
                    && r.angle_deg == a
                    && r.replica == rep
            })
            .and_then(|r| r.rate.map(|f| f.rate))
    };
    replicas
        .iter()
        .map(|&rep| Some(rate(angle, rep)? / rate(0.0, rep)?))
        .collect()
}

/// The ratios of every variant that runs both silo angles of an outlet from one packing
/// per replica (all the reference's silo systems of a replica share its seed).
pub(super) fn ratios(set: &RunSet, manifest: &Manifest, points: &[Point]) -> Vec<RatioPoint> {
    let mut out = vec![];
    let zeros: Vec<&Point> = points
        .iter()
        .filter(|p| {
            p.variant == "reference"
                && p.rates.system.container == Container::Silo
                && p.rates.system.angle_deg == 0.0
        })
        .collect();
    for zero in zeros {
        let d = zero.rates.system.outlet_d;
        let seeds = |variant: Option<&str>, a: Real| -> Vec<(u32, u64)> {
            set.records
                .iter()
                .filter(|r| {
                    r.variant.as_deref() == variant
                        && r.container == Container::Silo
                        && r.outlet_d == d
                        && r.angle_deg == a
                })
                .map(|r| (r.replica, r.seed))
                .collect()
        };
        let angles: Vec<Real> = points
            .iter()
            .filter(|p| {
                p.variant == "reference"
                    && p.rates.system.container == Container::Silo
                    && p.rates.system.outlet_d == d
                    && p.rates.system.angle_deg > 0.0
            })
            .map(|p| p.rates.system.angle_deg)
            .collect();
        for angle in angles {
            // Only where the two angles of a replica share their packing's seed, in
            // every replica that has run both (an unfinished folder may lack some).
            let shares = |v: Option<&str>| {
                let (a, b) = (seeds(v, 0.0), seeds(v, angle));
                let both: Vec<&(u32, u64)> =
                    a.iter().filter(|x| b.iter().any(|y| y.0 == x.0)).collect();
                !both.is_empty() && both.iter().all(|x| b.contains(x))
            };
            if !shares(None) {
                continue;
            }
            let mut replicas: Vec<u32> = seeds(None, 0.0).iter().map(|x| x.0).collect();
            replicas.sort_unstable();
            let reference = replica_ratios(set, None, d, angle, &replicas);
            let ref_values: Vec<Real> = reference.iter().flatten().copied().collect();
            let ref_estimate = crate::analysis::paired::mean_estimate(&ref_values);
            out.push(RatioPoint {
                variant: "reference".into(),
                outlet_d: d,
                angle_deg: angle,
                ratio: ref_estimate,
                replicas: ref_values.len(),
                delta: None,
                paired: false,
            });
            for v in &manifest.variants {
                if !shares(Some(&v.name)) {
                    continue;
                }
                let mut reps: Vec<u32> = seeds(Some(&v.name), 0.0).iter().map(|x| x.0).collect();
                reps.sort_unstable();
                let mine = replica_ratios(set, Some(&v.name), d, angle, &reps);
                let values: Vec<Real> = mine.iter().flatten().copied().collect();
                let estimate = crate::analysis::paired::mean_estimate(&values);
                let paired = v.paired == Some(true);
                let delta = if paired {
                    let sides: Vec<(Option<Real>, Option<Real>)> = reps
                        .iter()
                        .zip(&mine)
                        .map(|(rep, m)| {
                            let k = replicas.iter().position(|x| x == rep);
                            (k.and_then(|k| reference[k]), *m)
                        })
                        .collect();
                    crate::analysis::paired::compare(&sides, |a, b| b - a).estimate
                } else {
                    crate::analysis::stats::difference(estimate, ref_estimate)
                };
                out.push(RatioPoint {
                    variant: v.name.clone(),
                    outlet_d: d,
                    angle_deg: angle,
                    ratio: estimate,
                    replicas: values.len(),
                    delta: Some(delta),
                    paired,
                });
            }
        }
    }
    out
}
