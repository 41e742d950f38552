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
//! Intervals of differences and ratios combine independent errors (different scenes do
//! not share packings; within a scene W(α) and W(0) of one replica do, and share
//! positive correlation, so treating them as independent widens the ratio's interval:
//! conservative). Degrees of freedom by Welch–Satterthwaite. The coverage of these
//! intervals is checked on synthetic data in `tests/statistics.rs`.
//!
//! The run folder may be unfinished (the full-scale runs take days of one core): the
//! records present are analysed and the report says how many of the plan are in.

use crate::analysis::profiles::{average, Profile};
use crate::analysis::stats::{difference, poisson_interval, ratio, Estimate};
use crate::analysis::{
    container_name, fmt_e, fmt_f, system_rates_of, AnalysisError, System, SystemRates,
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
    /// The jam model fitted to its records.
    pub jam_fit: crate::analysis::jams::JamFit,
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
    /// W(α)/W(0) against the flat silo of the same D in the same scene (None for it).
    pub ratio: Option<Estimate>,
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
            let rates = system_rates_of(records, v.as_deref());
            let flat = |s: &System| {
                rates.iter().find(|o| {
                    o.system.container == Container::Silo
                        && o.system.angle_deg == 0.0
                        && o.system.outlet_d == s.outlet_d
                })
            };
            let systems = rates
                .iter()
                .map(|r| SceneSystem {
                    w: estimate(r),
                    ratio: flat(&r.system)
                        .filter(|f| f.system != r.system)
                        .map(|f| ratio(estimate(r), estimate(f))),
                    rates: r.clone(),
                    w_vs_paper: None,
                    ratio_vs_paper: None,
                })
                .collect();
            Scene {
                grains: mine.iter().map(|r| r.grains).max().unwrap_or(0),
                systems,
                jams: mine.iter().filter(|r| r.outcome == Outcome::Jammed).count() as u64,
                realisations: mine.len() as u64,
                discharged: mine.iter().map(|r| discharged(r) as u64).sum(),
                grain_steps: mine.iter().map(|r| r.grain_steps).sum(),
                jam_fit: crate::analysis::jams::JamFit::of(mine.iter().copied()),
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

/// Grains that left the silo in a realisation.
pub fn discharged(r: &Record) -> u32 {
    let left = r.remaining.last().map_or(r.grains, |x| x.1);
    r.grains.saturating_sub(left)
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
         ratio_diff_vs_paper,ratio_diff_ci90,ratio_verdict\n",
    );
    let v = |e: Option<Estimate>| e.map_or(Real::NAN, |e| e.value);
    let h = |e: Option<Estimate>, l: Real| e.map_or(Real::NAN, |e| e.half_width(l));
    let word = |e: Option<Estimate>, m: Real| e.map_or("", |e| e.equivalence(m).word());
    for sc in scenes {
        for s in &sc.systems {
            let r = &s.rates;
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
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
            );
        }
    }
    csv
}

/// The REPORT section: what each reduced scene shows against the paper scene.
/// `planned`: realisations the tier plans, when known.
pub fn report(scenes: &[Scene], planned: Option<usize>) -> String {
    let mut md = String::new();
    let done: u64 = scenes.iter().map(|s| s.realisations).sum();
    let _ = writeln!(
        md,
        "## Scale: the reduced scenes against the paper's scene\n"
    );
    let _ = writeln!(
        md,
        "Records of `experiments/scale.ron`, tier `paper`: {done} realisations{}. \
         W ± the 95% pooled t interval (scatter pooled over the systems of each scene, \
         its degrees of freedom in `tables/scale.csv`); W(α)/W(0) against the flat silo \
         of the same D in the same scene, ± 95% (delta method, Welch df). A reduced \
         scene is **equivalent** to the paper scene when the 90% interval of the \
         difference lies inside ±{:.0}% of W (±{} on the ratio): two one-sided tests at \
         5%; **different** when the 95% interval excludes 0; otherwise **not resolved \
         at this n**; **not testable** when a side has no finished run or no scatter \
         estimate (one run per system gives none).\n",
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
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} ({}) | {} | {} | {} | {} |",
                system_name(sys),
                sc.name(),
                sc.grains,
                s.rates.realisations,
                s.rates.jammed,
                interval(Some(s.w), 1e7, 3),
                interval(s.ratio, 1.0, 3),
                vs(s.w_vs_paper, W_MARGIN, 100.0, 1, "%"),
                vs(s.ratio_vs_paper, RATIO_MARGIN, 1.0, 3, ""),
            );
        }
    }
    let _ = writeln!(
        md,
        "\nJams per scene, over every system (a jam rate per discharged grain, with its \
         exact Poisson 95% interval: a discharge of N grains jams with probability about \
         1 − exp(−λN)):\n"
    );
    let _ = writeln!(
        md,
        "| scene | grains | realisations | jammed | grains discharged | λ (per 1000 grains) | grain-steps |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for sc in scenes {
        let (l, lo, hi) = sc.jam_rate();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} [{}, {}] | {:.3e} |",
            sc.name(),
            sc.grains,
            sc.realisations,
            sc.jams,
            sc.discharged,
            fmt_f(l * 1e3, 3),
            fmt_f(lo * 1e3, 3),
            fmt_f(hi * 1e3, 3),
            sc.grain_steps as Real,
        );
    }
    let _ = writeln!(
        md,
        "\nThe jam model P(jam) = 1 − (1 − p₀)·exp(−λN) per scene (`analysis::jams`: p₀ a \
         start-up jam, λ per grain after it; 97.5% intervals each) and the jam fraction it \
         predicts for the paper's 5000-grain discharge, against the paper's ≈ 25% for \
         D ≤ 6 d (our systems mix D = 5–6 d and bevelled outlets, which jam less):\n"
    );
    let _ = writeln!(
        md,
        "| scene | runs | start-up jams | later jams | p₀ | λ (per 10⁴ grains) | P(jam), 5000 grains |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for sc in scenes {
        let f = &sc.jam_fit;
        let _ = writeln!(
            md,
            "| {} | {} |",
            sc.name(),
            f.cells(crate::analysis::jams::PAPER_GRAINS)
        );
    }
    let _ = writeln!(md, "\n{}", findings(scenes));
    md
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

/// The profile comparison: per system and layer (L1: 0–2 d, L2: 2–4 d above the lip),
/// each reduced scene's mean |v_z| profile against the paper scene's, as a relative L1
/// distance, beside the same distance between two halves of the paper scene's own
/// profiled realisations (the noise at that n). Descriptive: no test.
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
    for s0 in &scenes[0].systems {
        let sys = s0.rates.system;
        let Some(p) = average(&paper, sys, usize::MAX) else {
            continue;
        };
        // The noise at this n: replicas split by parity, each half averaged.
        let (even, odd): (Vec<Record>, Vec<Record>) = paper
            .iter()
            .filter(|r| System::of(r) == sys && r.profiles.is_some())
            .cloned()
            .partition(|r| r.replica % 2 == 0);
        let halves = match (
            average(&even, sys, usize::MAX),
            average(&odd, sys, usize::MAX),
        ) {
            (Some(a), Some(b)) => Some((a, b)),
            _ => None,
        };
        for sc in &scenes[1..] {
            let mine = of(&sc.variant);
            let Some(q) = average(&mine, sys, usize::MAX) else {
                continue;
            };
            let cell = |layer: usize| {
                let noise = halves
                    .as_ref()
                    .map_or(Real::NAN, |(a, b)| profile_distance(a, b, layer, d));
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
    let _ = writeln!(
        md,
        "\nVelocity profiles: mean |v_z| per |x| bin of 0.5 d within {PROFILE_HALF_WIDTH_D} d \
         of the axis, in the layers L1 (0–2 d above the lip) and L2 (2–4 d), of every \
         profiled finished run; each reduced scene against the paper scene as Σ|Δv_z| / \
         Σ v_z, beside the same distance between the paper scene's even and odd replicas \
         (the noise at this n; — with fewer than two). Descriptive, no test: a distance \
         well above the noise says the reduced scene's profile differs.\n"
    );
    let _ = writeln!(md, "| system | scene | runs (scene / paper) | L1 | L2 |");
    let _ = writeln!(md, "|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(md, "{r}");
    }
    md
}

/// The findings in words: per reduced scene, how many comparisons are equivalent,
/// different, unresolved or not testable.
pub fn findings(scenes: &[Scene]) -> String {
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
    }
    // Resolution: what the measured scatter lets a difference of W resolve.
    let sd = |sc: &Scene| {
        sc.systems
            .first()
            .map_or((Real::NAN, 0), |s| (s.rates.rel_sd, s.rates.df))
    };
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
        md.push_str(&report(&scenes, planned));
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
        std::fs::create_dir_all(root.join(sub)).map_err(io(root.join(sub)))?;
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
    let path = if own.is_file() {
        own
    } else {
        PathBuf::from("experiments/scale.ron")
    };
    let plan = crate::manifest::load(&path).ok()?.plan(&tier).ok()?;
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
}
