//! The run folders an analysis reads: their records, checked against the folder's plan,
//! and what each record cost.

use super::System;
use crate::manifest::{Loaded, Plan, RealisationSpec};
use crate::math::Real;
use crate::record::Record;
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
    /// Realisations the plan names.
    pub planned: usize,
    /// Every record the plan names (of an unfinished folder: those present), sorted by
    /// system, variant and replica.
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

/// Finds every tier folder under `root` (one with `run.json`, or an unfinished one:
/// `manifest.ron` and `realisations/` without `run.json`), without following symbolic
/// links, and reads the records its plan names (from the folder's own `manifest.ron`;
/// the tier is `run.json`'s, or the folder's name while unfinished): a record left over
/// from an earlier plan is not analysed, and is named in [`RunSet::ignored`]. A finished
/// folder must hold every planned record; an unfinished one gives those present.
pub fn load_runs(root: &Path) -> Result<Vec<RunSet>, AnalysisError> {
    let dirs = find_folders(root, |d| finished(d) || unfinished(d));
    if dirs.is_empty() {
        return Err(AnalysisError::Empty(root.to_path_buf()));
    }
    let mut sets = vec![];
    for dir in dirs {
        let (experiment, tier, reductions) = match finished(&dir) {
            true => {
                let (e, t, r) = run_json(&dir)?;
                (Some(e), t, Some(r))
            }
            false => (None, tier_of(&dir)?, None),
        };
        let (loaded, plan) = folder_plan(&dir, &tier)?;
        let rdir = dir.join("realisations");
        let mut records = vec![];
        let mut planned = std::collections::BTreeSet::new();
        for spec in &plan.realisations {
            let p = rdir.join(format!("{}.json", spec.stem()));
            planned.insert(p.clone());
            if reductions.is_none() && std::fs::symlink_metadata(&p).is_err() {
                continue;
            }
            records.push(read_checked(&p, &plan, spec)?);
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
            experiment: experiment.unwrap_or_else(|| loaded.manifest.name.clone()),
            tier,
            dir,
            reductions: reductions.unwrap_or_else(|| plan.reductions.clone()),
            planned: plan.realisations.len(),
            records,
            ignored,
        });
    }
    Ok(sets)
}

/// Whether `dir` is a finished tier folder: `silo run` wrote its `run.json`.
fn finished(dir: &Path) -> bool {
    dir.join("run.json").is_file()
}

/// Whether `dir` is a tier folder a run has started and not finished.
fn unfinished(dir: &Path) -> bool {
    !finished(dir) && dir.join("realisations").is_dir()
}

/// The manifest a tier folder `dir` (`…/runs/<experiment>/<tier>`) was run from
/// ([`crate::manifest::load_for_run_folder`]: its own `manifest.ron`, written when the
/// run finishes, else `experiments/<experiment>.ron` of the repository the analysis
/// runs in) and its plan of `tier`. Each record is checked against that plan's spec,
/// so a manifest edited since cannot pass off its records.
pub(crate) fn folder_plan(dir: &Path, tier: &str) -> Result<(Loaded, Plan), AnalysisError> {
    let (loaded, from) = crate::manifest::load_for_run_folder(dir, None)
        .map_err(|e| AnalysisError::Format(dir.join("manifest.ron"), e))?;
    let plan = loaded
        .plan(tier)
        .map_err(|e| AnalysisError::Format(from, e.to_string()))?;
    Ok((loaded, plan))
}

/// An unfinished folder's tier: its name.
fn tier_of(dir: &Path) -> Result<String, AnalysisError> {
    dir.file_name()
        .and_then(|t| t.to_str())
        .map(str::to_string)
        .ok_or_else(|| {
            AnalysisError::Format(dir.into(), "the tier folder's name is not text".into())
        })
}

/// A finished folder's experiment, tier and reductions, from its `run.json`.
fn run_json(dir: &Path) -> Result<(String, String, Vec<String>), AnalysisError> {
    let run_path = dir.join("run.json");
    let text =
        crate::record::read_text(&run_path).map_err(|e| AnalysisError::Io(run_path.clone(), e))?;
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
    Ok((experiment, tier, reductions))
}

/// Reads the record at `p` and checks that it was made from `spec` of `plan`.
fn read_checked(p: &Path, plan: &Plan, spec: &RealisationSpec) -> Result<Record, AnalysisError> {
    let t = crate::record::read_text(p).map_err(|e| AnalysisError::Io(p.into(), e))?;
    let r: Record =
        serde_json::from_str(&t).map_err(|e| AnalysisError::Format(p.into(), e.to_string()))?;
    if r.spec_sha256 != crate::record::spec_sha256(plan, spec) {
        return Err(AnalysisError::Format(
            p.into(),
            "made from another spec than the folder's plan (rerun `silo run`)".into(),
        ));
    }
    Ok(r)
}

/// The records present of a tier folder's plan `plan` (finished or not: a campaign
/// analysed as its records land), each checked against its spec, in plan order.
/// Files the plan does not name are not read.
pub(crate) fn read_planned(dir: &Path, plan: &Plan) -> Result<Vec<Record>, AnalysisError> {
    let rdir = dir.join("realisations");
    let mut records = vec![];
    for spec in &plan.realisations {
        let p = rdir.join(format!("{}.json", spec.stem()));
        match std::fs::symlink_metadata(&p) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            _ => records.push(read_checked(&p, plan, spec)?),
        }
    }
    Ok(records)
}

/// Writes an analysis's `files` (path relative to `root`, bytes) into `root` (its
/// `figures/` and `tables/` made, never through a link) and a `SHA256SUMS` over
/// them; returns the paths written, the sums last.
pub(crate) fn write_outputs(
    root: &Path,
    files: Vec<(&str, Vec<u8>)>,
) -> Result<Vec<PathBuf>, AnalysisError> {
    let io = |p: PathBuf| move |e| AnalysisError::Io(p, e);
    for sub in ["figures", "tables"] {
        crate::record::make_dirs(root, &[sub]).map_err(io(root.to_path_buf()))?;
    }
    let mut written: Vec<PathBuf> = vec![];
    for (rel, bytes) in files {
        let p = root.join(rel);
        crate::record::write_atomic(&p, &bytes).map_err(io(p.clone()))?;
        written.push(rel.into());
    }
    crate::record::write_sums(root, &written).map_err(io(root.to_path_buf()))?;
    written.push("SHA256SUMS".into());
    Ok(written)
}

/// The one experiment whose runs `root/runs/` holds, if it holds exactly one: such a
/// folder gets that experiment's own analysis (the scale study, the δk(α; μ) study).
pub(crate) fn sole_experiment(root: &Path) -> Option<String> {
    let names: Vec<String> = std::fs::read_dir(root.join("runs"))
        .ok()?
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    match names.as_slice() {
        [one] => Some(one.clone()),
        _ => None,
    }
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
