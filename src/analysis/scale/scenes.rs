//! The scenes of the scale study: each system's W and W(α)/W(0) with their errors, the
//! pooling of the scatter between runs, and the differences from the paper scene.

use crate::analysis::stats::{difference, poisson_interval, ratio, Estimate};
use crate::analysis::{container_name, system_rates_of, System, SystemRates};
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;

pub use crate::analysis::stats::W_MARGIN;
/// Margin of the equivalence test on W(α)/W(0).
pub const RATIO_MARGIN: Real = 0.03;

/// One scene of the study: its records' variant and size.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The variant (None: the paper scene).
    pub variant: Option<String>,
    /// Grains poured (the largest of its records; every record of a scene pours the same).
    pub grains: u32,
    /// Per system.
    pub systems: Vec<SceneSystem>,
    /// Jams, realisations and grains discharged, over every system of the scene.
    pub jams: u64,
    /// Realisations.
    pub realisations: u64,
    /// Grains discharged in all of them.
    pub discharged: u64,
    /// Grain-steps of all of them.
    pub grain_steps: u64,
    /// The jam hazard fitted to its records.
    pub hazard: crate::analysis::jams::Hazard,
    /// How its scatter between runs is estimated.
    pub pooling: Pooling,
}

/// How a scene's scatter between runs is estimated.
#[derive(Clone, Debug, PartialEq)]
pub struct Pooling {
    /// Bartlett's test of equal relative scatter over the scene's systems: (T, df, p);
    /// None with fewer than two systems of two or more rates.
    pub bartlett: Option<(Real, usize, Real)>,
    /// Whether the systems' scatter is pooled (Bartlett does not reject at 5%, or
    /// cannot be run); else each system uses its own.
    pub pooled: bool,
    /// The pooled relative scatter of one run (a planning value where not pooled).
    pub rel_sd: Real,
    /// Its degrees of freedom counting packings: per group of systems that share
    /// packings, the packings with a rate less one, at most the runs' Σ(n − 1).
    pub df: usize,
    /// The degrees of freedom counting runs, Σ(n − 1), for comparison.
    pub df_runs: usize,
    /// Distinct packings with a rate in the scene.
    pub packings: usize,
}

impl Scene {
    /// Its name in tables: "paper" or the variant's.
    pub fn name(&self) -> &str {
        self.variant.as_deref().unwrap_or("paper")
    }

    /// Jams per discharged grain, with its 95% interval.
    pub fn jam_rate(&self) -> (Real, Real, Real) {
        let n = self.discharged.max(1) as Real;
        let (lo, hi) = poisson_interval(self.jams, 0.95);
        (self.jams as Real / n, lo / n, hi / n)
    }
}

/// One system in one scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSystem {
    /// Rates and outcomes.
    pub rates: SystemRates,
    /// W (m³/s) as an estimate.
    pub w: Estimate,
    /// W(α)/W(0) against the flat silo of the same D in the same scene (None for it):
    /// paired within the packing for a silo system, independent for a hopper.
    pub ratio: Option<Estimate>,
    /// For a paired ratio: the pairs it rests on and the replicas dropped (a partner
    /// without a rate).
    pub ratio_pairs: Option<(usize, usize)>,
    /// W / W_paper − 1 (None in the paper scene).
    pub w_vs_paper: Option<Estimate>,
    /// Ratio − ratio_paper (None in the paper scene or without a ratio).
    pub ratio_vs_paper: Option<Estimate>,
}

fn estimate(r: &SystemRates) -> Estimate {
    Estimate {
        value: r.mean,
        se: r.se,
        df: r.df as Real,
    }
}

/// A packing: (variant, seed, the hopper's system; None for a silo).
type PackingId = (Option<String>, u64, Option<System>);

/// A record's packing: records of one variant with the same seed share it when both
/// are silos (the closed silo is one box); a hopper's depends on its angle too.
fn packing_of(r: &Record) -> PackingId {
    (
        r.variant.clone(),
        r.seed,
        (r.container != Container::Silo).then(|| System::of(r)),
    )
}

/// The rate of each record of `system` in `mine` with its packing.
fn rates_by_packing(mine: &[&Record], system: System) -> Vec<(PackingId, Real)> {
    mine.iter()
        .filter(|r| System::of(r) == system)
        .filter_map(|r| r.rate.map(|f| (packing_of(r), f.rate)))
        .collect()
}

/// The scene's pooling decision and its degrees of freedom counting packings.
fn pooling(mine: &[&Record], rates: &[SystemRates]) -> Pooling {
    use crate::analysis::stats::{bartlett, pooled_relative_sd};
    let samples: Vec<&[Real]> = rates.iter().map(|s| s.rates.as_slice()).collect();
    let bartlett = bartlett(&samples);
    let (rel_sd, df_runs) = pooled_relative_sd(&samples);
    // Each system's packings; systems that share one are grouped (a union of
    // overlapping sets, by repeated merging: a handful of systems).
    let sets: Vec<Vec<_>> = rates
        .iter()
        .map(|s| {
            rates_by_packing(mine, s.system)
                .into_iter()
                .map(|x| x.0)
                .collect()
        })
        .collect();
    let mut group: Vec<usize> = (0..sets.len()).collect();
    loop {
        let mut changed = false;
        for i in 0..sets.len() {
            for j in 0..sets.len() {
                if group[i] != group[j] && sets[i].iter().any(|p| sets[j].contains(p)) {
                    let (a, b) = (group[i].min(group[j]), group[i].max(group[j]));
                    group.iter_mut().filter(|g| **g == b).for_each(|g| *g = a);
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let mut df = 0;
    let mut all = vec![];
    for g in crate::analysis::distinct(group.iter().map(|&g| g as Real)) {
        let members: Vec<usize> = (0..sets.len())
            .filter(|&i| group[i] as Real == g && sets[i].len() >= 2)
            .collect();
        let runs: usize = members.iter().map(|&i| sets[i].len() - 1).sum();
        let mut packs = vec![];
        for &i in &members {
            for p in &sets[i] {
                if !packs.contains(p) {
                    packs.push(p.clone());
                }
            }
        }
        df += runs.min(packs.len().saturating_sub(1));
    }
    for set in &sets {
        for p in set {
            if !all.contains(p) {
                all.push(p.clone());
            }
        }
    }
    Pooling {
        pooled: bartlett.is_none_or(|b| b.2 >= 0.05),
        bartlett,
        rel_sd,
        df: if rel_sd.is_finite() { df } else { 0 },
        df_runs,
        packings: all.len(),
    }
}

/// Sets each system's SE, df and relative scatter from the scene's pooling: pooled
/// (df counting packings) or the system's own (n − 1 df; none below two rates).
fn apply(rates: &mut [SystemRates], p: &Pooling) {
    for s in rates.iter_mut() {
        let n = s.rates.len();
        if p.pooled {
            s.rel_sd = p.rel_sd;
            s.df = p.df;
            s.se = if n == 0 || p.df == 0 {
                Real::NAN
            } else {
                s.mean * p.rel_sd / (n as Real).sqrt()
            };
        } else {
            s.se = s.se_own;
            s.df = n.saturating_sub(1);
            s.rel_sd = s.se_own * (n as Real).sqrt() / s.mean;
        }
    }
}

/// W(α)/W(0) of `r` against the flat silo `f` of one scene: paired by packing when both
/// are silos (the mean over replicas of the ratio, t interval over the pairs), else the
/// ratio of independent means.
fn scene_ratio(
    mine: &[&Record],
    r: &SystemRates,
    f: &SystemRates,
) -> (Estimate, Option<(usize, usize)>) {
    if r.system.container != Container::Silo {
        return (ratio(estimate(r), estimate(f)), None);
    }
    let (a, b) = (
        rates_by_packing(mine, f.system),
        rates_by_packing(mine, r.system),
    );
    let mut packs: Vec<_> = a.iter().map(|x| x.0.clone()).collect();
    for x in &b {
        if !packs.contains(&x.0) {
            packs.push(x.0.clone());
        }
    }
    // Replicas where a record of either system ran, also without a rate (jammed).
    for rec in mine.iter().filter(|x| {
        (System::of(x) == f.system || System::of(x) == r.system)
            && matches!(x.outcome, Outcome::Finished | Outcome::Jammed)
    }) {
        let p = packing_of(rec);
        if !packs.contains(&p) {
            packs.push(p);
        }
    }
    let sides: Vec<(Option<Real>, Option<Real>)> = packs
        .iter()
        .map(|p| {
            let pick = |v: &[(_, Real)]| v.iter().find(|x| &x.0 == p).map(|x| x.1);
            (pick(&a), pick(&b))
        })
        .collect();
    let paired = crate::analysis::paired::compare(&sides, |w0, w| w / w0);
    (paired.estimate, Some((paired.pairs, paired.dropped)))
}

/// The scenes of the records (the paper scene first, then the variants by name), each
/// with its systems compared with the paper scene's.
pub fn scenes(records: &[Record]) -> Vec<Scene> {
    let mut variants: Vec<Option<String>> = vec![None];
    for r in records {
        if !variants.contains(&r.variant) {
            variants.push(r.variant.clone());
        }
    }
    variants[1..].sort();
    let mut out: Vec<Scene> = variants
        .into_iter()
        .map(|v| {
            let mine: Vec<&Record> = records.iter().filter(|r| r.variant == v).collect();
            let mut rates = system_rates_of(records, v.as_deref());
            let pooling = pooling(&mine, &rates);
            apply(&mut rates, &pooling);
            let flat = |s: &System| {
                rates.iter().find(|o| {
                    o.system.container == Container::Silo
                        && o.system.angle_deg == 0.0
                        && o.system.outlet_d == s.outlet_d
                })
            };
            let systems = rates
                .iter()
                .map(|r| {
                    let (ratio, ratio_pairs) =
                        match flat(&r.system).filter(|f| f.system != r.system) {
                            Some(f) => {
                                let (e, p) = scene_ratio(&mine, r, f);
                                (Some(e), p)
                            }
                            None => (None, None),
                        };
                    SceneSystem {
                        w: estimate(r),
                        ratio,
                        ratio_pairs,
                        rates: r.clone(),
                        w_vs_paper: None,
                        ratio_vs_paper: None,
                    }
                })
                .collect();
            Scene {
                grains: mine.iter().map(|r| r.grains).max().unwrap_or(0),
                systems,
                jams: mine.iter().filter(|r| r.outcome == Outcome::Jammed).count() as u64,
                realisations: mine.len() as u64,
                discharged: mine
                    .iter()
                    .map(|r| crate::analysis::jams::discharged(r) as u64)
                    .sum(),
                grain_steps: mine.iter().map(|r| r.grain_steps).sum(),
                hazard: crate::analysis::jams::Hazard::of(mine.iter().copied()),
                pooling,
                variant: v,
            }
        })
        .collect();
    let paper = out[0].systems.clone();
    for scene in &mut out[1..] {
        for s in &mut scene.systems {
            let Some(p) = paper.iter().find(|p| p.rates.system == s.rates.system) else {
                continue;
            };
            let rel = ratio(s.w, p.w);
            s.w_vs_paper = Some(Estimate {
                value: rel.value - 1.0,
                ..rel
            });
            s.ratio_vs_paper = match (s.ratio, p.ratio) {
                (Some(a), Some(b)) => Some(difference(a, b)),
                _ => None,
            };
        }
    }
    out
}

/// A system in lists: "silo 5.5 45°".
pub(super) fn short_name(s: &System) -> String {
    format!(
        "{} {} {}°",
        container_name(s.container),
        s.outlet_d,
        s.angle_deg
    )
}
