//! Measurements on recorded runs (SPEC §7): rates per system, the Beverloo fit,
//! velocity profiles; `silo analyse` turns them into tables, figures and REPORT.md.

pub mod beverloo;
pub mod figures;
pub mod findings;
mod format;
pub mod jams;
pub mod paired;
pub mod profiles;
pub mod rate;
pub mod report;
pub mod scale;
pub mod speed;
pub mod stability;
pub mod stats;
pub mod synthetic;

pub(crate) use format::{container_name, fmt_e, fmt_f, fmt_p, p_is, per_10k};

use crate::engine::geometry::Container;
use crate::math::Real;
use crate::protocol::Outcome;
use crate::runner::Record;
use std::path::{Path, PathBuf};

/// The records of one tier folder, with what the tier reduced.
#[derive(Clone, Debug)]
pub struct RunSet {
    /// Experiment name.
    pub experiment: String,
    /// Tier.
    pub tier: String,
    /// The tier folder.
    pub dir: PathBuf,
    /// The tier's reductions, from `run.json`.
    pub reductions: Vec<String>,
    /// Every record the plan names, sorted by system, variant and replica.
    pub records: Vec<Record>,
    /// Record files in `realisations/` that the plan does not name (not analysed).
    pub ignored: Vec<PathBuf>,
}

/// Why the analysis could not be done.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// A file could not be read or written.
    #[error("{0}: {1}")]
    Io(PathBuf, std::io::Error),
    /// A file is not what it should be.
    #[error("{0}: {1}")]
    Format(PathBuf, String),
    /// Nothing to analyse.
    #[error("{0}: no finished run folders (run.json) found")]
    Empty(PathBuf),
}

/// Finds every finished tier folder (one with `run.json`) under `root`, without
/// following symbolic links, and reads the records its plan names (from the folder's
/// own `manifest.ron` and `run.json`): a record left over from an earlier plan is not
/// analysed, and is named in [`RunSet::ignored`].
pub fn load_runs(root: &Path) -> Result<Vec<RunSet>, AnalysisError> {
    let dirs = find_folders(root, |d| d.join("run.json").is_file());
    if dirs.is_empty() {
        return Err(AnalysisError::Empty(root.to_path_buf()));
    }
    let mut sets = vec![];
    for dir in dirs {
        let run_path = dir.join("run.json");
        let text = crate::record::read_text(&run_path)
            .map_err(|e| AnalysisError::Io(run_path.clone(), e))?;
        let run: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| AnalysisError::Format(run_path.clone(), e.to_string()))?;
        let field = |k: &str| run[k].as_str().map(str::to_string);
        let (Some(experiment), Some(tier)) = (field("experiment"), field("tier")) else {
            return Err(AnalysisError::Format(
                run_path,
                "no experiment or tier".into(),
            ));
        };
        let reductions = run["reductions"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|v| v.as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default();
        let manifest_path = dir.join("manifest.ron");
        let plan = crate::manifest::load_from_folder(&manifest_path)
            .and_then(|l| l.plan(&tier))
            .map_err(|e| AnalysisError::Format(manifest_path.clone(), e.to_string()))?;
        let rdir = dir.join("realisations");
        let mut records = vec![];
        let mut planned = std::collections::BTreeSet::new();
        for spec in &plan.realisations {
            let p = rdir.join(format!("{}.json", spec.stem()));
            planned.insert(p.clone());
            let t = crate::record::read_text(&p).map_err(|e| AnalysisError::Io(p.clone(), e))?;
            let r: Record = serde_json::from_str(&t)
                .map_err(|e| AnalysisError::Format(p.clone(), e.to_string()))?;
            if r.spec_sha256 != crate::runner::spec_sha256(&plan, spec) {
                return Err(AnalysisError::Format(
                    p,
                    "made from another spec than the folder's plan (rerun `silo run`)".into(),
                ));
            }
            records.push(r);
        }
        let mut ignored: Vec<PathBuf> = std::fs::read_dir(&rdir)
            .map_err(|e| AnalysisError::Io(rdir.clone(), e))?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "json") && !planned.contains(p))
            .collect();
        ignored.sort();
        records.sort_by_key(|r| (System::of(r).sort_key(), r.variant.clone(), r.replica));
        sets.push(RunSet {
            experiment,
            tier,
            dir,
            reductions,
            records,
            ignored,
        });
    }
    Ok(sets)
}

/// The folders under `root` (itself included) for which `is_leaf` holds, not looking
/// inside them, in path order, without following symbolic links.
pub(crate) fn find_folders(root: &Path, is_leaf: impl Fn(&Path) -> bool) -> Vec<PathBuf> {
    let mut found = vec![];
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        if is_leaf(&d) {
            found.push(d);
            continue;
        }
        if let Ok(entries) = std::fs::read_dir(&d) {
            stack.extend(
                entries
                    .flatten()
                    .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
                    .map(|e| e.path()),
            );
        }
    }
    found.sort();
    found
}

/// A system: container, outlet width D (d), angle α (degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct System {
    /// Silo or hopper.
    pub container: Container,
    /// D (d).
    pub outlet_d: Real,
    /// α (degrees).
    pub angle_deg: Real,
}

impl System {
    /// A system from its parts.
    pub fn of_parts(container: Container, outlet_d: Real, angle_deg: Real) -> System {
        System {
            container,
            outlet_d,
            angle_deg,
        }
    }

    /// The system of a record.
    pub fn of(r: &Record) -> System {
        System {
            container: r.container,
            outlet_d: r.outlet_d,
            angle_deg: r.angle_deg,
        }
    }
    fn sort_key(&self) -> (u8, u64, u64) {
        (
            self.container as u8,
            self.outlet_d.to_bits(),
            self.angle_deg.to_bits(),
        )
    }
}

/// Rates and outcomes of one system.
#[derive(Clone, Debug, PartialEq)]
pub struct SystemRates {
    /// The system.
    pub system: System,
    /// Realisations run.
    pub realisations: usize,
    /// Of which finished.
    pub finished: usize,
    /// Of which jammed.
    pub jammed: usize,
    /// Of which timed out or failed.
    pub other: usize,
    /// W of every finished realisation with a rate (m³/s).
    pub rates: Vec<Real>,
    /// Mean W (m³/s).
    pub mean: Real,
    /// Standard error of the mean (m³/s) from the pooled within-system scatter:
    /// mean × s_p / √n, with s_p from every system of the same run and scene
    /// ([`stats::pooled_relative_sd`]); never 0 for n = 1, NaN when nothing pools.
    pub se: Real,
    /// The system's own sample standard error (NaN below two rates), for comparison.
    pub se_own: Real,
    /// The pooled relative scatter s_p between realisations.
    pub rel_sd: Real,
    /// Degrees of freedom of s_p (and of the t quantiles of [`SystemRates::ci`]).
    pub df: usize,
}

impl SystemRates {
    /// Jam fraction: jammed / realisations.
    pub fn jam_fraction(&self) -> Real {
        self.jammed as Real / self.realisations.max(1) as Real
    }

    /// Half-width of the two-sided `level` confidence interval of the mean:
    /// t_{(1+level)/2, df} × se. NaN when nothing pools.
    pub fn ci(&self, level: Real) -> Real {
        stats::t_quantile(0.5 * (1.0 + level), self.df as Real) * self.se
    }
}

/// The distinct values, sorted (outlet sizes, angles).
pub fn distinct(values: impl Iterator<Item = Real>) -> Vec<Real> {
    let mut v: Vec<Real> = values.collect();
    v.sort_by(|a, b| a.total_cmp(b));
    v.dedup();
    v
}

/// Mean and standard error of a sample.
pub fn mean_se(v: &[Real]) -> (Real, Real) {
    if v.is_empty() {
        return (Real::NAN, Real::NAN);
    }
    let n = v.len() as Real;
    let m = v.iter().sum::<Real>() / n;
    if v.len() < 2 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<Real>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Rates per system, sorted by (container, D, α), of the manifest's own values (records
/// of a variant are left out: see [`speed`]). Jammed realisations are counted and left
/// out of the mean.
pub fn system_rates(records: &[Record]) -> Vec<SystemRates> {
    system_rates_of(records, None)
}

/// Rates per system of one variant (None: the manifest's own values).
pub fn system_rates_of(records: &[Record], variant: Option<&str>) -> Vec<SystemRates> {
    let records: Vec<&Record> = records
        .iter()
        .filter(|r| r.variant.as_deref() == variant)
        .collect();
    let mut systems: Vec<System> = vec![];
    for r in &records {
        let s = System::of(r);
        if !systems.contains(&s) {
            systems.push(s);
        }
    }
    systems.sort_by_key(|s| s.sort_key());
    let mut out: Vec<SystemRates> = systems
        .into_iter()
        .map(|s| {
            let mine: Vec<&Record> = records
                .iter()
                .copied()
                .filter(|r| System::of(r) == s)
                .collect();
            let rates: Vec<Real> = mine.iter().filter_map(|r| r.rate.map(|f| f.rate)).collect();
            let (mean, se_own) = mean_se(&rates);
            let se_own = if rates.len() < 2 { Real::NAN } else { se_own };
            let count = |o: Outcome| mine.iter().filter(|r| r.outcome == o).count();
            SystemRates {
                system: s,
                realisations: mine.len(),
                finished: count(Outcome::Finished),
                jammed: count(Outcome::Jammed),
                other: mine.len() - count(Outcome::Finished) - count(Outcome::Jammed),
                rates,
                mean,
                se: Real::NAN,
                se_own,
                rel_sd: Real::NAN,
                df: 0,
            }
        })
        .collect();
    pool(&mut out);
    out
}

/// Sets every system's pooled scatter, its degrees of freedom and each SE (mean × s_p
/// / √n; NaN without a rate) from the rates of all of them
/// ([`stats::pooled_relative_sd`]): what [`system_rates`] does after counting.
pub fn pool(systems: &mut [SystemRates]) {
    let samples: Vec<&[Real]> = systems.iter().map(|s| s.rates.as_slice()).collect();
    let (rel_sd, df) = stats::pooled_relative_sd(&samples);
    for s in systems.iter_mut() {
        s.rel_sd = rel_sd;
        s.df = df;
        s.se = if s.rates.is_empty() {
            Real::NAN
        } else {
            s.mean * rel_sd / (s.rates.len() as Real).sqrt()
        };
    }
}

impl SystemRates {
    /// A system of finished realisations with the given rates, its mean and own SE set
    /// and its pooled fields empty (for [`pool`]): synthetic data as the analysis sees
    /// real ones.
    pub fn of_rates(system: System, rates: Vec<Real>) -> SystemRates {
        let (mean, se_own) = mean_se(&rates);
        SystemRates {
            system,
            realisations: rates.len(),
            finished: rates.len(),
            jammed: 0,
            other: 0,
            se_own: if rates.len() < 2 { Real::NAN } else { se_own },
            rates,
            mean,
            se: Real::NAN,
            rel_sd: Real::NAN,
            df: 0,
        }
    }
}

/// Grain-steps of a record's pour and settling: its settling time in steps × grains.
pub(crate) fn settle_steps(r: &Record) -> Real {
    r.settling
        .as_ref()
        .map_or(0.0, |s| (s.time / r.dt).round() * r.grains as Real)
}

/// The wall time of a record (s), from `timings/<stem>.json` of its tier folder `dir`,
/// if present (measured, so outside the hashes).
pub(crate) fn wall_time(dir: &Path, r: &Record) -> Option<Real> {
    let stem = crate::manifest::stem(
        r.variant.as_deref(),
        r.container,
        r.outlet_d,
        r.angle_deg,
        r.replica,
    );
    let p = dir.join("timings").join(format!("{stem}.json"));
    let v: serde_json::Value = serde_json::from_str(&crate::record::read_text(&p).ok()?).ok()?;
    v["wall_time_s"].as_f64()
}
