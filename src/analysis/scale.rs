//! The scale study (issue #16, `experiments/scale.ron`): every reduced scene measured
//! against the paper's own scene (6000 grains, 60 d) on the same systems and seeds.
//!
//! Per scene and system: W with its 95% interval (the pooled t interval of
//! [`crate::analysis::SystemRates`], pooled over the systems of that scene only, since
//! the scatter between realisations depends on the scene's size); W(α)/W(0) against the
//! flat silo of the same D and scene; and, for each reduced scene, its difference from
//! the paper scene with an equivalence verdict
//! ([`crate::analysis::stats::Equivalence`]: two one-sided tests at 5%, margins ±3% on
//! W and ±0.03 on the ratios). Jams are counted per scene with the
//! grains discharged, and a rate per discharged grain with its exact (Garwood) interval.
//!
//! Runs that share a packing are not independent (issue #37 items 6–7). Every silo
//! system of one replica of a scene starts from one settled packing (the same seed: the
//! lid covers the bevel, so the closed silo is the same box); a hopper's box depends on
//! its angle, so it settles its own. Hence:
//! - W(α)/W(0) of a silo system is paired: the ratio per replica, its mean with the t
//!   interval over the pairs ([`crate::analysis::paired`]), a pair whose partner jammed
//!   dropped and counted; a hopper's ratio to the flat silo combines independent errors
//!   (delta method, Welch df).
//! - The scatter between runs is pooled over a scene's systems only where Bartlett's
//!   test of equal relative scatter does not reject it at 5%
//!   ([`crate::analysis::stats::bartlett`]); else each system has its own (n − 1 df).
//!   Pooled, its degrees of freedom count packings, not runs: per group of systems that
//!   share packings, the packings with a rate less one (at most the runs' count).
//! - Different scenes settle their own packings (another box), so a reduced scene's
//!   difference from the paper scene combines independent errors; the systems of one
//!   scene share the paper scene's packings, so their comparisons are not independent
//!   tests, and the quick scene's bias over all systems is estimated jointly
//!   ([`bias`]: a jackknife over replicas, the independent unit).
//!
//! The run folder may be unfinished (the full-scale runs take days of one core): the
//! records present are analysed and the report says how many of the plan are in.

use crate::analysis::profiles::{average, Profile};
use crate::analysis::stats::{difference, poisson_interval, ratio, Estimate};
use crate::analysis::{
    container_name, fmt_e, fmt_f, fmt_p, p_is, per_10k, system_rates_of, AnalysisError, System,
    SystemRates,
};
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::plot::{Panel, Series};
use crate::protocol::Outcome;
use crate::record::{write_atomic, write_sums};
use crate::runner::Record;
use std::fmt::Write;
use std::path::{Path, PathBuf};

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

/// A reduced scene's bias against the paper scene over all systems, jointly.
#[derive(Clone, Debug, PartialEq)]
pub struct Bias {
    /// The mean over the systems of W/W_paper − 1 (each system one vote), with its
    /// jackknife error and Welch df.
    pub estimate: Estimate,
    /// Systems in the mean (two or more rates in both scenes).
    pub systems: Vec<System>,
    /// Systems left out (fewer than two rates in a scene: a jackknife without them
    /// would empty it).
    pub left_out: Vec<System>,
    /// Replicas (independent packings) in the paper scene and in this one.
    pub replicas: (usize, usize),
}

/// The mean over `systems` of W/W_paper − 1 for the reduced scene `variant`, with a
/// delete-one-replica jackknife in each scene: the replica is the independent unit
/// (the systems of one replica share its packing), so leaving one out at a time keeps
/// every correlation between systems in the error. Var = Σ over the two scenes of
/// (R − 1)/R Σᵣ (b₍₋ᵣ₎ − b̄₍·₎)², df by Welch–Satterthwaite from R − 1 each. None
/// without two systems or two replicas a side. Coverage checked on synthetic data with
/// correlated systems in `tests/statistics.rs`.
pub fn bias(records: &[Record], variant: &str) -> Option<Bias> {
    // Per scene: system → [(replica, rate)].
    let table = |v: Option<&str>| {
        let mut t: Vec<(System, Vec<(u32, Real)>)> = vec![];
        for r in records.iter().filter(|r| r.variant.as_deref() == v) {
            let Some(f) = r.rate else { continue };
            let s = System::of(r);
            match t.iter_mut().find(|x| x.0 == s) {
                Some(x) => x.1.push((r.replica, f.rate)),
                None => t.push((s, vec![(r.replica, f.rate)])),
            }
        }
        t.sort_by_key(|x| x.0.sort_key());
        t
    };
    let (p, q) = (table(None), table(Some(variant)));
    let mut systems = vec![];
    let mut left_out = vec![];
    for (s, ps) in &p {
        match q.iter().find(|x| x.0 == *s) {
            Some((_, qs)) if ps.len() >= 2 && qs.len() >= 2 => systems.push(*s),
            Some(_) => left_out.push(*s),
            None => {}
        }
    }
    if systems.len() < 2 {
        return None;
    }
    let pick = |t: &[(System, Vec<(u32, Real)>)], s: &System| {
        t.iter()
            .find(|x| x.0 == *s)
            .map(|x| x.1.clone())
            .unwrap_or_default()
    };
    let mean_without = |v: &[(u32, Real)], drop: Option<u32>| {
        let w: Vec<Real> = v
            .iter()
            .filter(|x| Some(x.0) != drop)
            .map(|x| x.1)
            .collect();
        w.iter().sum::<Real>() / w.len() as Real
    };
    let b = |drop_p: Option<u32>, drop_q: Option<u32>| {
        systems
            .iter()
            .map(|s| mean_without(&pick(&q, s), drop_q) / mean_without(&pick(&p, s), drop_p) - 1.0)
            .sum::<Real>()
            / systems.len() as Real
    };
    let replicas = |t: &[(System, Vec<(u32, Real)>)]| {
        let mut r: Vec<u32> = systems
            .iter()
            .flat_map(|s| pick(t, s).into_iter().map(|x| x.0))
            .collect();
        r.sort_unstable();
        r.dedup();
        r
    };
    let (rp, rq) = (replicas(&p), replicas(&q));
    if rp.len() < 2 || rq.len() < 2 {
        return None;
    }
    let jack = |reps: &[u32], f: &dyn Fn(u32) -> Real| {
        let v: Vec<Real> = reps.iter().map(|&r| f(r)).collect();
        let n = v.len() as Real;
        let m = v.iter().sum::<Real>() / n;
        (n - 1.0) / n * v.iter().map(|x| (x - m).powi(2)).sum::<Real>()
    };
    let vp = jack(&rp, &|r| b(Some(r), None));
    let vq = jack(&rq, &|r| b(None, Some(r)));
    Some(Bias {
        estimate: Estimate {
            value: b(None, None),
            se: (vp + vq).sqrt(),
            df: crate::analysis::stats::welch_df(&[
                (vp, (rp.len() - 1) as Real),
                (vq, (rq.len() - 1) as Real),
            ]),
        },
        systems,
        left_out,
        replicas: (rp.len(), rq.len()),
    })
}

fn system_name(s: &System) -> String {
    format!(
        "{} D = {} d, α = {}°",
        container_name(s.container),
        s.outlet_d,
        s.angle_deg
    )
}

fn interval(e: Option<Estimate>, scale: Real, p: usize) -> String {
    match e {
        Some(e) if e.value.is_finite() => {
            let h = e.half_width(0.95);
            if h.is_finite() {
                format!("{} ± {}", fmt_f(e.value * scale, p), fmt_f(h * scale, p))
            } else {
                format!("{} (no error)", fmt_f(e.value * scale, p))
            }
        }
        _ => "—".into(),
    }
}

/// `tables/scale.csv`: one row per scene and system.
pub fn table(scenes: &[Scene]) -> String {
    let mut csv = String::from(
        "scene,grains,container,outlet_d,angle_deg,realisations,finished,jammed,\
         rate_mean_m3_s,rate_ci95_m3_s,rate_df,ratio_to_flat,ratio_ci95,\
         rate_rel_diff_vs_paper,rate_rel_diff_ci90,rate_verdict,\
         ratio_diff_vs_paper,ratio_diff_ci90,ratio_verdict,scatter,ratio_pairs\n",
    );
    let v = |e: Option<Estimate>| e.map_or(Real::NAN, |e| e.value);
    let h = |e: Option<Estimate>, l: Real| e.map_or(Real::NAN, |e| e.half_width(l));
    let word = |e: Option<Estimate>, m: Real| e.map_or("", |e| e.equivalence(m).word());
    for sc in scenes {
        for s in &sc.systems {
            let r = &s.rates;
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                sc.name(),
                sc.grains,
                container_name(r.system.container),
                r.system.outlet_d,
                r.system.angle_deg,
                r.realisations,
                r.finished,
                r.jammed,
                fmt_e(r.mean),
                fmt_e(s.w.half_width(0.95)),
                r.df,
                fmt_f(v(s.ratio), 4),
                fmt_f(h(s.ratio, 0.95), 4),
                fmt_f(v(s.w_vs_paper), 4),
                fmt_f(h(s.w_vs_paper, 0.90), 4),
                word(s.w_vs_paper, W_MARGIN),
                fmt_f(v(s.ratio_vs_paper), 4),
                fmt_f(h(s.ratio_vs_paper, 0.90), 4),
                word(s.ratio_vs_paper, RATIO_MARGIN),
                if sc.pooling.pooled { "pooled" } else { "own" },
                s.ratio_pairs.map_or(String::new(), |p| p.0.to_string()),
            );
        }
    }
    csv
}

/// The REPORT section: what each reduced scene shows against the paper scene.
/// `planned`: realisations the tier plans, when known.
pub fn report(records: &[Record], scenes: &[Scene], planned: Option<usize>) -> String {
    let mut md = String::new();
    let done: u64 = scenes.iter().map(|s| s.realisations).sum();
    let _ = writeln!(
        md,
        "## Scale: the reduced scenes against the paper's scene\n"
    );
    let _ = writeln!(
        md,
        "Records of `experiments/scale.ron`, tier `paper`: {done} realisations{}. \
         Every silo system of one replica of a scene starts from one settled packing \
         (one seed; the closed silo is one box), a hopper from its own (its box depends \
         on α), and each scene settles its own (another box): runs that share a packing \
         are compared within it, and counted as one.\n\n\
         - **W** ± its 95% t interval: the scatter between runs pooled over the scene's \
         systems where Bartlett's test of equal relative scatter does not reject it (5%), \
         its degrees of freedom counting packings, not runs; else each system's own \
         scatter (n − 1 df; no interval from one run). The test and the choice, per scene, \
         are below the table.\n\
         - **W(α)/W(0)** against the flat silo of the same D in the same scene, ± 95%: for \
         a silo system the mean over replicas of the ratio within each packing (paired t \
         interval over the pairs, their count in brackets; a replica whose partner jammed \
         is dropped); for a hopper, independent means (delta method, Welch df).\n\
         - **vs paper**: a reduced scene is **equivalent** to the paper scene when the 90% \
         interval of the difference lies inside ±{:.0}% of W (±{} on the ratio): two \
         one-sided tests at 5%; **different** when the 95% interval excludes 0; otherwise \
         **not resolved at this n**; **not testable** when a side has no error. The scenes \
         are independent; the systems of one scene are not (they share the paper scene's \
         packings), so each row is a separate question, not a count of independent \
         tests: the scene's bias over all systems is tested jointly below.\n",
        match planned {
            Some(p) if p as u64 > done => format!(" of the {p} planned (the run is unfinished)"),
            Some(p) => format!(" (all {p} planned)"),
            None => String::new(),
        },
        W_MARGIN * 100.0,
        RATIO_MARGIN,
    );
    let _ = writeln!(
        md,
        "| system | scene | grains | runs (jammed) | W (1e-7 m³/s) | W(α)/W(0) | W vs paper | ratio vs paper |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let mut systems: Vec<System> = vec![];
    for sc in scenes {
        for s in &sc.systems {
            if !systems.contains(&s.rates.system) {
                systems.push(s.rates.system);
            }
        }
    }
    for sys in &systems {
        for sc in scenes {
            let Some(s) = sc.systems.iter().find(|s| s.rates.system == *sys) else {
                continue;
            };
            // Differences with their 90% interval: the one the equivalence test uses.
            let vs = |e: Option<Estimate>, m: Real, scale: Real, p: usize, unit: &str| match e {
                Some(e) if e.value.is_finite() => {
                    let h = e.half_width(0.90);
                    let h = if h.is_finite() {
                        format!(" ± {}{unit}", fmt_f(h * scale, p))
                    } else {
                        String::new()
                    };
                    format!(
                        "{:+.p$}{unit}{h}: {}",
                        e.value * scale,
                        e.equivalence(m).word()
                    )
                }
                _ => "—".into(),
            };
            let ratio = match (s.ratio, s.ratio_pairs) {
                (Some(_), Some((n, _))) => format!(
                    "{} ({n} pair{})",
                    interval(s.ratio, 1.0, 3),
                    if n == 1 { "" } else { "s" }
                ),
                _ => interval(s.ratio, 1.0, 3),
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} ({}) | {} | {ratio} | {} | {} |",
                system_name(sys),
                sc.name(),
                sc.grains,
                s.rates.realisations,
                s.rates.jammed,
                interval(Some(s.w), 1e7, 3),
                vs(s.w_vs_paper, W_MARGIN, 100.0, 1, "%"),
                vs(s.ratio_vs_paper, RATIO_MARGIN, 1.0, 3, ""),
            );
        }
    }
    let _ = writeln!(md, "\nScatter between runs, per scene:\n");
    for sc in scenes {
        let p = &sc.pooling;
        let test = match p.bartlett {
            Some((t, df, pv)) => format!(
                "Bartlett's test of equal relative scatter over its systems T = {} ({df} df), {}",
                fmt_f(t, 2),
                p_is(pv)
            ),
            None => {
                "no test of equal scatter (fewer than two systems with two or more runs)".into()
            }
        };
        let own: Vec<String> = sc
            .systems
            .iter()
            .filter(|s| s.rates.rates.len() >= 2)
            .map(|s| {
                let n = s.rates.rates.len() as Real;
                format!(
                    "{} {}%",
                    short_name(&s.rates.system),
                    fmt_f(100.0 * s.rates.se_own * n.sqrt() / s.rates.mean, 1)
                )
            })
            .collect();
        let _ =
            writeln!(
            md,
            "- **{}**: {test}: {}. Each system's own scatter of one run: {}. Pooled: {}% of W, \
             {} df counting its {} packings ({} counting runs).",
            sc.name(),
            if p.pooled {
                "pooled"
            } else {
                "rejected, so each system uses its own"
            },
            if own.is_empty() { "—".into() } else { own.join(", ") },
            fmt_f(100.0 * p.rel_sd, 1),
            p.df,
            p.packings,
            p.df_runs,
        );
    }
    md.push_str(&jam_section(records, scenes));
    let _ = writeln!(md, "\n{}", findings(records, scenes));
    md
}

fn short_name(s: &System) -> String {
    format!(
        "{} {} {}°",
        container_name(s.container),
        s.outlet_d,
        s.angle_deg
    )
}

/// The jams of each scene: the hazard per grain and its tests against a constant
/// rate, and the one comparison with the paper's ≈ 25% that needs no model: the
/// paper scene's own discharges, which are the paper's length.
fn jam_section(records: &[Record], scenes: &[Scene]) -> String {
    use crate::analysis::jams::{
        fraction_test, PAPER_FRACTION, PAPER_FRACTION_MARGIN, PAPER_GRAINS, STARTUP_GRAINS,
    };
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\nJams per scene, over every system (`analysis::jams::Hazard`): the rate per grain \
         discharged, constant (Garwood 95%), and as it changes along the discharge: λ₁ over \
         the first {STARTUP_GRAINS} grains, λ₂ after, and a Weibull hazard of shape k (k < 1: \
         a rate that falls as the discharge goes on; 95% profile-likelihood interval), each \
         tested against the constant rate by likelihood ratio (χ², 1 df). Scenes are not \
         pooled. No scene's runs are used to predict another length of discharge: a rate \
         that changes along the discharge, or a discharge shorter than the paper's, does \
         not say what {PAPER_GRAINS:.0} grains would do.\n"
    );
    let _ = writeln!(
        md,
        "| scene | grains | runs | jammed | grains at risk | λ (per 10⁴ grains) | start-up: jams, λ₁ | later: jams, λ₂ | LR test, p | Weibull k | LR test, p |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for sc in scenes {
        let h = &sc.hazard;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {}, {} | {}, {} | {} | {} [{}, {}] | {} |",
            sc.name(),
            sc.grains,
            h.runs,
            h.jams,
            fmt_f(h.exposure, 0),
            per_10k(h.constant),
            h.startup.0,
            per_10k((h.startup.1, h.startup.2, h.startup.3)),
            h.later.0,
            per_10k((h.later.1, h.later.2, h.later.3)),
            fmt_p(h.piecewise_test.1),
            fmt_f(h.shape.0, 2),
            fmt_f(h.shape.1, 2),
            fmt_f(h.shape.2, 2),
            fmt_p(h.weibull_test.1),
        );
    }
    // The paper's fraction against the paper scene's own discharges, D ≤ 6 d.
    let full: Vec<&Record> = records
        .iter()
        .filter(|r| {
            r.variant.is_none()
                && r.outlet_d <= 6.0
                && matches!(r.outcome, Outcome::Finished | Outcome::Jammed)
        })
        .collect();
    let k = full.iter().filter(|r| r.outcome == Outcome::Jammed).count() as u64;
    if let Some((f, ev)) =
        fraction_test(k, full.len() as u64, PAPER_FRACTION, PAPER_FRACTION_MARGIN)
    {
        let _ = writeln!(
            md,
            "\n**Jam fraction against the paper's** (≈ {:.0}% of its {PAPER_GRAINS:.0}-grain \
             discharges for D ≤ 6 d, pooled over its 15 angles and both containers): the paper \
             scene's discharges are the paper's own length, so they compare directly. {k} of \
             {} jammed ({}%, Clopper–Pearson 95% interval {} – {}%), over this study's \
             systems (D = 5–6 d; the flat silo at α = 0, which jams most, is {} of the {} \
             runs, against 2 of the paper's 30 systems per outlet). Tests: *reproduced* when \
             the 95% interval lies inside {:.0}% ± {:.0} points (two one-sided exact tests, \
             {}), *contradicted* when the exact two-sided binomial test rejects {:.0}% \
             ({}): **{}**.",
            PAPER_FRACTION * 100.0,
            full.len(),
            fmt_f(100.0 * f.0, 0),
            fmt_f(100.0 * f.1, 0),
            fmt_f(100.0 * f.2, 0),
            full.iter().filter(|r| r.angle_deg == 0.0).count(),
            full.len(),
            PAPER_FRACTION * 100.0,
            PAPER_FRACTION_MARGIN * 100.0,
            p_is(ev.for_claim),
            PAPER_FRACTION * 100.0,
            p_is(ev.against),
            ev.verdict(crate::analysis::stats::FAMILY_ALPHA).word()
        );
    }
    md
}

/// Bins of |x| compared in the profile table: centres within this many d of the axis.
pub const PROFILE_HALF_WIDTH_D: Real = 5.0;

/// Relative L1 distance between two mean |v_z| profiles in one layer: Σ|a − b| / Σ b over
/// the |x| bins both have with centres inside [`PROFILE_HALF_WIDTH_D`] (NaN if none).
pub fn profile_distance(a: &Profile, b: &Profile, layer: usize, d: Real) -> Real {
    let (mut num, mut den) = (0.0, 0.0);
    for (k, &x) in b.x.iter().enumerate() {
        if x > PROFILE_HALF_WIDTH_D * d || k >= a.x.len() {
            break;
        }
        let (va, vb) = (a.vz[layer][k], b.vz[layer][k]);
        if va.is_finite() && vb.is_finite() {
            num += (va - vb).abs();
            den += vb;
        }
    }
    if den > 0.0 {
        num / den
    } else {
        Real::NAN
    }
}

/// The distance between two profiles that noise alone gives, from their
/// between-realisation errors: over the bins of [`profile_distance`], Σ E|Δ| / Σ v_b with
/// E|Δ| = √(2/π) · √(se_a² + se_b²) per bin, the mean absolute value of a normal
/// difference with no true one (NaN where a bin has no error: one realisation).
pub fn noise_distance(a: &Profile, b: &Profile, layer: usize, d: Real) -> Real {
    let (mut num, mut den) = (0.0, 0.0);
    for (k, &x) in b.x.iter().enumerate() {
        if x > PROFILE_HALF_WIDTH_D * d || k >= a.x.len() {
            break;
        }
        let (va, vb) = (a.vz[layer][k], b.vz[layer][k]);
        if va.is_finite() && vb.is_finite() {
            let (sa, sb) = (a.vz_se[layer][k], b.vz_se[layer][k]);
            if !(sa.is_finite() && sb.is_finite()) {
                return Real::NAN;
            }
            num += (2.0 / std::f64::consts::PI).sqrt() * sa.hypot(sb);
            den += vb;
        }
    }
    if den > 0.0 {
        num / den
    } else {
        Real::NAN
    }
}

/// The profile comparison: per system and layer (L1: 0–2 d, L2: 2–4 d above the lip),
/// each reduced scene's mean |v_z| profile against the paper scene's, as a relative L1
/// distance, beside the distance that noise alone would give from both profiles'
/// between-realisation errors ([`noise_distance`]). Descriptive: no test. The frames
/// averaged are the records' own: where they carry no window (the scale study's were
/// made so), every frame after the skipped ones to the end count.
pub fn profile_section(records: &[Record], scenes: &[Scene], d: Real) -> String {
    let mut md = String::new();
    let of = |v: &Option<String>| -> Vec<Record> {
        records
            .iter()
            .filter(|r| &r.variant == v)
            .cloned()
            .collect()
    };
    let paper = of(&None);
    let mut rows = vec![];
    let mut windows = vec![];
    for s0 in &scenes[0].systems {
        let sys = s0.rates.system;
        let Some(p) = average(&paper, sys, usize::MAX) else {
            continue;
        };
        windows.push(p.window);
        for sc in &scenes[1..] {
            let mine = of(&sc.variant);
            let Some(q) = average(&mine, sys, usize::MAX) else {
                continue;
            };
            windows.push(q.window);
            let cell = |layer: usize| {
                let noise = noise_distance(&q, &p, layer, d);
                format!(
                    "{}% (noise {})",
                    fmt_f(100.0 * profile_distance(&q, &p, layer, d), 1),
                    if noise.is_finite() {
                        format!("{}%", fmt_f(100.0 * noise, 1))
                    } else {
                        "—".into()
                    }
                )
            };
            rows.push(format!(
                "| {} | {} | {} / {} | {} | {} |",
                system_name(&sys),
                sc.name(),
                q.realisations,
                p.realisations,
                cell(0),
                cell(1)
            ));
        }
    }
    if rows.is_empty() {
        return md;
    }
    // Per scene: the median frames averaged and the median discharge time.
    let median = |mut v: Vec<Real>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v.get(v.len() / 2).copied().unwrap_or(Real::NAN)
    };
    let spans: Vec<String> = scenes
        .iter()
        .map(|sc| {
            let mine: Vec<&Record> = records
                .iter()
                .filter(|r| r.variant == sc.variant && r.outcome == Outcome::Finished)
                .filter(|r| r.profiles.is_some())
                .collect();
            format!(
                "{} {} frames of a {} s discharge",
                sc.name(),
                fmt_f(
                    median(
                        mine.iter()
                            .map(|r| r.profiles.as_ref().map_or(0, |p| p.frames) as Real)
                            .collect()
                    ),
                    0
                ),
                fmt_f(median(mine.iter().map(|r| r.discharge_time).collect()), 2)
            )
        })
        .collect();
    let frames = if windows.iter().all(|w| w.is_none()) {
        format!(
            "**They average every frame of the discharge** after the skipped ones, until the \
             frames or the discharge run out (medians per run: {}): these records carry no \
             profile window (`experiments/scale.ron` sets none; they are not rerun), so a \
             reduced scene's profile is the mean over its whole discharge, the emptying silo \
             included, not the steady 20–80% window of SPEC §7 and of the figure runs, and the \
             paper scene's covers more of its steady part; the distances below mix that \
             difference of windows with any of the scenes.",
            spans.join("; ")
        )
    } else {
        let w: Vec<String> = windows
            .iter()
            .map(|w| match w {
                Some((a, b)) => format!("{}–{}%", fmt_f(100.0 * a, 0), fmt_f(100.0 * b, 0)),
                None => "the whole discharge".into(),
            })
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        format!(
            "They average the frames of the records' windows: {}.",
            w.join(", ")
        )
    };
    let _ = writeln!(
        md,
        "\nVelocity profiles: mean |v_z| per |x| bin of 0.5 d within {PROFILE_HALF_WIDTH_D} d \
         of the axis, in the layers L1 (0–2 d above the lip) and L2 (2–4 d), of every \
         profiled finished run; each reduced scene against the paper scene as Σ|Δv_z| / \
         Σ v_z. {frames} Beside each distance, the distance noise alone would give: \
         Σ √(2/π)·√(se₁² + se₂²) / Σ v_z over the same bins, from each profile's standard \
         errors between its realisations (— where a side has one realisation). \
         Descriptive, no test: a distance well above its noise says the reduced scene's \
         profile differs.\n"
    );
    let _ = writeln!(md, "| system | scene | runs (scene / paper) | L1 | L2 |");
    let _ = writeln!(md, "|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(md, "{r}");
    }
    md
}

/// The findings in words: per reduced scene, how many comparisons are equivalent,
/// different, unresolved or not testable (not independent tests: they share the paper
/// scene's packings), and the scene's bias over all systems, tested jointly.
pub fn findings(records: &[Record], scenes: &[Scene]) -> String {
    let mut md = String::from("What the comparisons show, scene by scene:\n\n");
    for sc in &scenes[1..] {
        let count = |pick: &dyn Fn(&SceneSystem) -> Option<(Estimate, Real)>| {
            let mut n = [0usize; 4];
            for s in &sc.systems {
                if let Some((e, m)) = pick(s) {
                    n[e.equivalence(m) as usize] += 1;
                }
            }
            n
        };
        let w = count(&|s| s.w_vs_paper.map(|e| (e, W_MARGIN)));
        let r = count(&|s| s.ratio_vs_paper.map(|e| (e, RATIO_MARGIN)));
        let say = |n: [usize; 4]| {
            format!(
                "{} equivalent, {} different, {} not resolved, {} not testable",
                n[0], n[1], n[2], n[3]
            )
        };
        let _ = writeln!(
            md,
            "- **{}** ({} grains): W {}; W(α)/W(0) {}.",
            sc.name(),
            sc.grains,
            say(w),
            say(r)
        );
        let Some(b) = sc.variant.as_deref().and_then(|v| bias(records, v)) else {
            continue;
        };
        let e = b.estimate;
        let (h95, h90) = (e.half_width(0.95), e.half_width(0.90));
        let p = crate::analysis::stats::p_two_sided(e);
        let _ = writeln!(
            md,
            "  - Its bias over all systems, jointly: the mean of W/W_paper − 1 over {} \
             systems{} is {}% (95% interval {} – {}%; jackknife over {} + {} replicas, the \
             independent packings, {} df): {}{}.",
            b.systems.len(),
            if b.left_out.is_empty() {
                String::new()
            } else {
                format!(
                    " ({} left out: fewer than two runs with a rate in a scene)",
                    b.left_out
                        .iter()
                        .map(short_name)
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            },
            fmt_f(100.0 * e.value, 2),
            fmt_f(100.0 * (e.value - h95), 2),
            fmt_f(100.0 * (e.value + h95), 2),
            b.replicas.0,
            b.replicas.1,
            fmt_f(e.df, 1),
            if p < 0.05 {
                format!("different from 0 ({})", p_is(p))
            } else {
                format!("not shown to differ from 0 ({})", p_is(p))
            },
            if e.value.abs() + h90 < W_MARGIN {
                format!(
                    "; its 90% interval ({} – {}%) lies inside ±{:.0}%",
                    fmt_f(100.0 * (e.value - h90), 2),
                    fmt_f(100.0 * (e.value + h90), 2),
                    W_MARGIN * 100.0
                )
            } else {
                format!(
                    "; its 90% interval ({} – {}%) is not inside ±{:.0}%",
                    fmt_f(100.0 * (e.value - h90), 2),
                    fmt_f(100.0 * (e.value + h90), 2),
                    W_MARGIN * 100.0
                )
            }
        );
    }
    // Resolution: what the measured scatter lets a difference of W resolve (the pooled
    // scatter as a planning value, its df counting packings).
    let sd = |sc: &Scene| (sc.pooling.rel_sd, sc.pooling.df);
    let (sp, dfp) = sd(&scenes[0]);
    for sc in &scenes[1..] {
        let (sq, dfq) = sd(sc);
        if !(sp.is_finite() && sq.is_finite()) {
            let _ = writeln!(
                md,
                "- Resolution of **{}**: no scatter estimate yet (paper scene: {}; this \
                 scene: {}): it needs two finished runs of one system in each.",
                sc.name(),
                if sp.is_finite() { "some" } else { "none" },
                if sq.is_finite() { "some" } else { "none" },
            );
            continue;
        }
        // Planning values (normal quantile, the measured relative scatters).
        let h = |np: Real, nq: Real| 1.645 * (sp * sp / np + sq * sq / nq).sqrt();
        let need = (1..=400).find(|&n| h(n as Real, 8.0 * n as Real) < W_MARGIN);
        // The finished runs per system now (medians), for the half-width at this n.
        let median = |sc: &Scene| {
            let mut n: Vec<usize> = sc.systems.iter().map(|s| s.rates.rates.len()).collect();
            n.sort_unstable();
            n.get(n.len() / 2).copied().unwrap_or(0).max(1) as Real
        };
        let (np, nq) = (median(&scenes[0]), median(sc));
        let _ = writeln!(
            md,
            "- Resolution of **{}**: relative scatter of one run {:.1}% in the paper scene \
             ({dfp} df), {:.1}% in this one ({dfq} df); the 90% half-width of a W \
             difference is about {:.1}% at the finished runs now ({np} + {nq} per system, \
             medians), {:.1}% at 4 + 4, {:.1}% at 4 + 32 (equivalence then needs the \
             difference itself within ±3% less that); resolving ±{:.0}% needs {}{}.",
            sc.name(),
            sp * 100.0,
            sq * 100.0,
            h(np, nq) * 100.0,
            h(4.0, 4.0) * 100.0,
            h(4.0, 32.0) * 100.0,
            W_MARGIN * 100.0,
            match need {
                Some(n) => format!(
                    "about {n} full-scale and {} reduced runs per system (8 reduced per \
                     full-scale one: they are ~{}× cheaper)",
                    8 * n,
                    (scenes[0].grain_steps as Real
                        / scenes[0].realisations.max(1) as Real
                        / (sc.grain_steps as Real / sc.realisations.max(1) as Real))
                        .round()
                ),
                None => "more than 400 full-scale runs per system".into(),
            },
            if dfp.min(dfq) < 5 {
                " (a rough planning value: a scatter from fewer than 5 df is itself uncertain by a factor of 2 or more)"
            } else {
                ""
            }
        );
    }
    let _ = writeln!(
        md,
        "\nA scene is confirmed for a finding only where its comparison is equivalent; \
         \"not testable\" and \"not resolved\" say that the full-scale runs so far cannot \
         decide, not that the reduced scene holds."
    );
    md
}

/// Whether `root` holds the scale study's runs alone (`runs/scale/…` and no other
/// experiment): then `silo analyse` runs [`analyse`] instead of the figure analysis.
pub fn is_scale(root: &Path) -> bool {
    let Ok(entries) = std::fs::read_dir(root.join("runs")) else {
        return false;
    };
    let names: Vec<String> = entries
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names == ["scale"]
}

/// `silo analyse` on the scale study: reads every record of `root/runs/scale/<tier>/`
/// (an unfinished folder too: its records are checked by `silo verify` against the
/// run's ledgers), writes `tables/scale.csv`, `figures/scale.svg`, `REPORT.md` and a
/// `SHA256SUMS` over them into `root`, and returns their paths.
pub fn analyse(root: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    // The tier folders that hold records, finished or not.
    let folders = crate::analysis::find_folders(&root.join("runs").join("scale"), |d| {
        d.join("realisations").is_dir()
    });
    if folders.is_empty() {
        return Err(AnalysisError::Empty(root.to_path_buf()));
    }
    let mut md = String::from("# The scale study\n\n");
    let mut csv = String::new();
    let mut panels = vec![];
    for dir in &folders {
        let rdir = dir.join("realisations");
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&rdir)
            .map_err(|e| AnalysisError::Io(rdir.clone(), e))?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        paths.sort();
        let mut records = vec![];
        for p in paths {
            let t = crate::record::read_text(&p).map_err(|e| AnalysisError::Io(p.clone(), e))?;
            let r: Record = serde_json::from_str(&t)
                .map_err(|e| AnalysisError::Format(p.clone(), e.to_string()))?;
            records.push(r);
        }
        if records.is_empty() {
            continue;
        }
        let planned = planned_in(dir);
        let scenes = scenes(&records);
        let rel = dir.strip_prefix(root).unwrap_or(dir);
        let _ = writeln!(md, "Folder `{}`.\n", rel.display());
        md.push_str(&report(&records, &scenes, planned));
        md.push_str(&profile_section(&records, &scenes, diameter(&records)));
        md.push_str(&cost_section(dir, &records, &scenes));
        let t = table(&scenes);
        if csv.is_empty() {
            csv = t;
        } else {
            csv.extend(t.lines().skip(1).map(|l| format!("{l}\n")));
        }
        panels.extend(figure(&scenes));
    }
    let io = |p: PathBuf| move |e| AnalysisError::Io(p, e);
    for sub in ["figures", "tables"] {
        crate::record::make_dirs(root, &[sub]).map_err(io(root.to_path_buf()))?;
    }
    let svg = crate::plot::render(&panels, 2, 1400, 560)
        .map_err(|e| AnalysisError::Format(root.join("figures/scale.svg"), e))?;
    let files: Vec<(&str, Vec<u8>)> = vec![
        ("tables/scale.csv", csv.into_bytes()),
        ("figures/scale.svg", svg.into_bytes()),
        ("REPORT.md", md.into_bytes()),
    ];
    let mut written: Vec<PathBuf> = vec![];
    for (rel, bytes) in files {
        let p = root.join(rel);
        write_atomic(&p, &bytes).map_err(io(p.clone()))?;
        written.push(rel.into());
    }
    write_sums(root, &written).map_err(io(root.to_path_buf()))?;
    written.push("SHA256SUMS".into());
    Ok(written)
}

/// What the runs cost, per scene: grain-steps as the records count them (each counts
/// its pour and settling, which a shared packing computes once per replica), and the
/// wall time where `timings/` has it (measured on the machine that ran them, so the
/// core-hours of the whole are estimated from those records' rate).
pub fn cost_section(dir: &Path, records: &[Record], scenes: &[Scene]) -> String {
    let mut md = String::from(
        "\nCost per scene: grain-steps as each record counts them (pour, settling and \
         discharge; a packing shared by the silo systems of one replica is settled once, \
         so the settling is counted once per system here but computed once per replica), \
         and the wall time of one core where the folder's `timings/` has it (measured where \
         they ran, beside other work; not every record's timing was kept). Core-hours of \
         the whole scene are its grain-steps at the timed records' rate.\n\n\
         | scene | realisations | grain-steps | of which settling | timed | their wall (h) | their rate (M grain-steps/s) | core-hours, all (estimated) |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for sc in scenes {
        let mine: Vec<&Record> = records.iter().filter(|r| r.variant == sc.variant).collect();
        let steps: Real = mine.iter().map(|r| r.grain_steps as Real).sum();
        let settle: Real = mine.iter().map(|r| super::settle_steps(r)).sum();
        let timed: Vec<(Real, Real)> = mine
            .iter()
            .filter_map(|r| super::wall_time(dir, r).map(|w| (w, r.grain_steps as Real)))
            .collect();
        let wall: Real = timed.iter().map(|t| t.0).sum();
        let rate = timed.iter().map(|t| t.1).sum::<Real>() / wall;
        let (h, r, est) = if timed.is_empty() {
            ("—".to_string(), "—".to_string(), "—".to_string())
        } else {
            (
                fmt_f(wall / 3600.0, 2),
                fmt_f(rate * 1e-6, 1),
                fmt_f(steps / rate / 3600.0, 1),
            )
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {h} | {r} | {est} |",
            sc.name(),
            mine.len(),
            fmt_e(steps),
            fmt_e(settle),
            timed.len(),
        );
    }
    md
}

/// The grain diameter of the records (from the grain volume π d³/6).
fn diameter(records: &[Record]) -> Real {
    records.first().map_or(1e-3, |r| {
        crate::math::pow(6.0 * r.grain_volume / std::f64::consts::PI, 1.0 / 3.0)
    })
}

/// Realisations the tier folder plans: from its `manifest.ron` and `run.json` when
/// finished, else from the manifest in `experiments/` when run from the repository.
fn planned_in(dir: &Path) -> Option<usize> {
    let tier = dir.file_name()?.to_str()?.to_string();
    let own = dir.join("manifest.ron");
    let loaded = if std::fs::symlink_metadata(&own).is_ok() {
        crate::manifest::load_from_folder(&own)
    } else {
        crate::manifest::load(Path::new("experiments/scale.ron"))
    };
    let plan = loaded.ok()?.plan(&tier).ok()?;
    Some(plan.realisations.len())
}

/// The figure: W, and W(α)/W(0), of each system against the scene's grains, with the
/// paper scene's 95% interval as a band (two dashed lines).
fn figure(scenes: &[Scene]) -> Vec<Panel> {
    let mut w = Panel {
        title: "W against scene size (paper scene: 95% band)".into(),
        x_label: "grains poured".into(),
        y_label: "W (1e-7 m³/s)".into(),
        ..Panel::default()
    };
    let mut r = Panel {
        title: "W(α)/W(0) against scene size (paper scene: 95% band)".into(),
        x_label: "grains poured".into(),
        y_label: "W(α)/W(0)".into(),
        ..Panel::default()
    };
    let (x0, x1) = (
        scenes.iter().map(|s| s.grains).min().unwrap_or(0) as Real,
        scenes.iter().map(|s| s.grains).max().unwrap_or(1) as Real,
    );
    for (k, s0) in scenes[0].systems.iter().enumerate() {
        let sys = s0.rates.system;
        let colour = k % crate::plot::PALETTE.len();
        let pick = |f: &dyn Fn(&SceneSystem) -> Option<Estimate>, scale: Real| {
            scenes
                .iter()
                .filter_map(|sc| {
                    let s = sc.systems.iter().find(|s| s.rates.system == sys)?;
                    let e = f(s)?;
                    let h = e.half_width(0.95);
                    Some((
                        sc.grains as Real,
                        e.value * scale,
                        if h.is_finite() { h * scale } else { 0.0 },
                    ))
                })
                .collect::<Vec<_>>()
        };
        let band = |e: Option<Estimate>, scale: Real| -> Vec<Series> {
            let Some(e) = e.filter(|e| e.half_width(0.95).is_finite()) else {
                return vec![];
            };
            let h = e.half_width(0.95);
            [e.value - h, e.value + h]
                .into_iter()
                .map(|y| Series {
                    label: String::new(),
                    points: vec![(x0, y * scale, 0.0), (x1, y * scale, 0.0)],
                    colour,
                    line: true,
                    dashed: true,
                    markers: None,
                    shape: Default::default(),
                })
                .collect()
        };
        w.series.push(Series {
            label: system_name(&sys),
            points: pick(&|s| Some(s.w), 1e7),
            colour,
            line: true,
            dashed: false,
            markers: Some(sys.container == Container::Silo),
            shape: Default::default(),
        });
        w.series.extend(band(Some(s0.w), 1e7));
        if s0.ratio.is_some()
            || scenes.iter().any(|sc| {
                sc.systems
                    .iter()
                    .any(|s| s.rates.system == sys && s.ratio.is_some())
            })
        {
            r.series.push(Series {
                label: system_name(&sys),
                points: pick(&|s| s.ratio, 1.0),
                colour,
                line: true,
                dashed: false,
                markers: Some(sys.container == Container::Silo),
                shape: Default::default(),
            });
            r.series.extend(band(s0.ratio, 1.0));
        }
    }
    vec![w, r]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::stats::{welch_df, Equivalence};

    #[test]
    fn garwood_interval_matches_known_values() {
        // Standard table values (95%): k = 0 → [0, 3.689]; k = 1 → [0.0253, 5.572];
        // k = 10 → [4.795, 18.39].
        let (lo, hi) = poisson_interval(0, 0.95);
        assert_eq!(lo, 0.0);
        assert!((hi - 3.689).abs() < 1e-3, "{hi}");
        let (lo, hi) = poisson_interval(1, 0.95);
        assert!(
            (lo - 0.0253).abs() < 1e-4 && (hi - 5.572).abs() < 1e-3,
            "{lo} {hi}"
        );
        let (lo, hi) = poisson_interval(10, 0.95);
        assert!(
            (lo - 4.795).abs() < 1e-3 && (hi - 18.39).abs() < 1e-2,
            "{lo} {hi}"
        );
    }

    #[test]
    fn equivalence_needs_a_narrow_interval_inside_the_margin() {
        let e = |value, se, df| Estimate { value, se, df };
        assert_eq!(
            e(0.0, 0.005, 20.0).equivalence(0.03),
            Equivalence::Equivalent
        );
        assert_eq!(
            e(0.05, 0.005, 20.0).equivalence(0.03),
            Equivalence::Different
        );
        assert_eq!(
            e(0.0, 0.05, 20.0).equivalence(0.03),
            Equivalence::Unresolved
        );
        assert_eq!(
            e(0.0, Real::NAN, 0.0).equivalence(0.03),
            Equivalence::NotTestable
        );
        // Inside the margin but not surely so: not resolved; surely off zero: different.
        assert_eq!(
            e(0.02, 0.01, 20.0).equivalence(0.03),
            Equivalence::Unresolved
        );
        assert_eq!(
            e(0.025, 0.01, 20.0).equivalence(0.03),
            Equivalence::Different
        );
    }

    #[test]
    fn profile_distance_is_relative_and_limited_to_the_centre() {
        let d = 1e-3;
        let prof = |v: Vec<Real>| Profile {
            system: System::of_parts(Container::Silo, 5.5, 0.0),
            realisations: 1,
            x: (0..v.len()).map(|b| (b as Real + 0.5) * 0.5 * d).collect(),
            slices: vec![0.0, 2.0 * d],
            vz: vec![v.clone()],
            vx: vec![v.clone()],
            vz_se: vec![vec![Real::NAN; v.len()]],
            vx_se: vec![vec![Real::NAN; v.len()]],
            each_vz: vec![],
            window: None,
        };
        let a = prof(vec![1.0; 20]);
        assert_eq!(profile_distance(&a, &a, 0, d), 0.0);
        // 10% higher everywhere: 0.1; a change beyond 5 d does not count.
        let mut b = vec![1.1; 20];
        b[15] = 100.0;
        assert!((profile_distance(&prof(b), &a, 0, d) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn welch_df_of_equal_parts_adds_up() {
        assert!((welch_df(&[(1.0, 5.0), (1.0, 5.0)]) - 10.0).abs() < 1e-12);
        assert!(welch_df(&[(1.0, 5.0), (1.0, 0.0)]).is_nan());
    }

    /// A record for the tests: a silo's seed is its replica (one packing per replica),
    /// a hopper's its own.
    fn rec(
        variant: Option<&str>,
        c: &str,
        d: Real,
        a: Real,
        replica: u32,
        w: Option<Real>,
    ) -> Record {
        let mut v = serde_json::json!({
            "format": "t", "engine_version": "t", "spec_sha256": "t", "container": c,
            "outlet_d": d, "angle_deg": a, "replica": replica,
            "seed": if c == "silo" { replica as u64 } else { 100 + replica as u64 },
            "grains": 600, "grain_volume": 1.0, "end_count": 100, "dt": 1.0,
            "outcome": if w.is_some() { "finished" } else { "jammed" },
            "error": null, "settling": null, "steps": 0, "grain_steps": 0,
            "discharge_time": 0.0, "remaining": [[0.0, 600], [1.0, 100]],
            "rate": w.map(|w| serde_json::json!({"rate": w, "t_start": 0.0, "t_end": 1.0, "points": 10})),
            "profiles": null, "frames": 0, "frames_sha256": null,
            "final_state_hash": null, "trajectory": null
        });
        if let Some(name) = variant {
            v["variant"] = serde_json::json!(name);
        }
        serde_json::from_value(v).unwrap()
    }

    /// Shared packings (issue #37 item 6): two silo systems on the same four packings
    /// and a hopper on its own four pool with 3 + 3 df (packings less one per group),
    /// not the runs' 9; the silo's W(α)/W(0) is the mean of the ratios within each
    /// packing, with a jammed partner's replica dropped and counted.
    #[test]
    fn shared_packings_are_paired_and_counted_once() {
        let w0 = [1.00, 1.05, 0.97, 1.02];
        let mut records = vec![];
        for (r, &w) in w0.iter().enumerate() {
            let r = r as u32;
            records.push(rec(None, "silo", 5.5, 0.0, r, (r != 3).then_some(w)));
            records.push(rec(
                None,
                "silo",
                5.5,
                45.0,
                r,
                Some(1.2 * w * (1.0 + 0.001 * r as Real)),
            ));
            records.push(rec(
                None,
                "hopper",
                5.5,
                45.0,
                r,
                Some(1.25 + 0.01 * r as Real),
            ));
        }
        let sc = scenes(&records);
        let p = &sc[0].pooling;
        assert_eq!((p.df, p.df_runs, p.packings), (6, 8, 8), "{p:?}");
        let s = sc[0]
            .systems
            .iter()
            .find(|s| {
                s.rates.system.angle_deg == 45.0 && s.rates.system.container == Container::Silo
            })
            .unwrap();
        assert_eq!(s.ratio_pairs, Some((3, 1)));
        let want = (0..3)
            .map(|r| 1.2 * (1.0 + 0.001 * r as Real))
            .sum::<Real>()
            / 3.0;
        let e = s.ratio.unwrap();
        assert!((e.value - want).abs() < 1e-12 && e.df == 2.0, "{e:?}");
        // The packing effect cancels in the pairs: the ratio's error is far below the
        // 2.5% scatter of W itself.
        assert!(e.se < 0.002, "{e:?}");
        // The hopper's ratio to the flat silo is of independent means (no pairs).
        let h = sc[0]
            .systems
            .iter()
            .find(|s| s.rates.system.container == Container::Hopper)
            .unwrap();
        assert!(h.ratio.is_some() && h.ratio_pairs.is_none());
    }

    /// Pooling only where Bartlett's test does not reject equal relative scatter:
    /// scatters of 1% and 8% over 12 runs each are each system's own.
    #[test]
    fn unequal_scatter_is_not_pooled() {
        let mut rng = crate::rng::Stream::new(5);
        let mut records = vec![];
        for r in 0..12u32 {
            records.push(rec(
                None,
                "hopper",
                5.5,
                45.0,
                r,
                Some(1.0 + 0.01 * rng.normal()),
            ));
            records.push(rec(
                None,
                "hopper",
                5.5,
                70.0,
                r,
                Some(1.0 + 0.08 * rng.normal()),
            ));
        }
        let sc = scenes(&records);
        assert!(!sc[0].pooling.pooled, "{:?}", sc[0].pooling);
        assert!(sc[0].pooling.bartlett.unwrap().2 < 0.001);
        for s in &sc[0].systems {
            assert_eq!(s.rates.df, 11);
            assert!((s.rates.se - s.rates.se_own).abs() < 1e-15);
        }
        // Equal scatter pools.
        let mut records = vec![];
        for r in 0..12u32 {
            for a in [45.0, 70.0] {
                records.push(rec(
                    None,
                    "hopper",
                    5.5,
                    a,
                    r,
                    Some(1.0 + 0.03 * rng.normal()),
                ));
            }
        }
        assert!(scenes(&records)[0].pooling.pooled);
    }

    /// The noise beside a profile distance: √(2/π) √(se₁² + se₂²) per bin over Σ v.
    #[test]
    fn the_noise_distance_comes_from_the_standard_errors() {
        let d = 1e-3;
        let prof = |se: Real| Profile {
            system: System::of_parts(Container::Silo, 5.5, 0.0),
            realisations: 4,
            x: (0..20).map(|b| (b as Real + 0.5) * 0.5 * d).collect(),
            slices: vec![0.0, 2.0 * d],
            vz: vec![vec![1.0; 20]],
            vx: vec![vec![1.0; 20]],
            vz_se: vec![vec![se; 20]],
            vx_se: vec![vec![se; 20]],
            each_vz: vec![],
            window: None,
        };
        let n = noise_distance(&prof(0.03), &prof(0.04), 0, d);
        assert!(
            (n - (2.0 / std::f64::consts::PI).sqrt() * 0.05).abs() < 1e-12,
            "{n}"
        );
        assert!(noise_distance(&prof(Real::NAN), &prof(0.04), 0, d).is_nan());
    }
}
