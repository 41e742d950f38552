//! `silo analyse` on the δk(α; μ) study: its tier folders' records read (an unfinished
//! folder too), the study, and its table, figure, REPORT.md and `SHA256SUMS` written.

use super::report::{figure, report, table};
use super::study::study;
use crate::analysis::{find_folders, folder_plan, read_planned, write_outputs, AnalysisError};
use crate::manifest::Plan;
use crate::math::Real;
use std::path::{Path, PathBuf};

/// What one tier folder's plan says the study needs: (variant, μ) per friction, the
/// anchor (the manifest's own material) first; d; the asymptote 2τ (d); and the
/// plan.
struct Design {
    frictions: Vec<(Option<String>, Real)>,
    d: Real,
    asymptote: Real,
    plan: Plan,
}

fn design(dir: &Path) -> Result<Design, AnalysisError> {
    let tier = dir.file_name().and_then(|t| t.to_str()).ok_or_else(|| {
        AnalysisError::Format(dir.into(), "the tier folder's name is not text".into())
    })?;
    let (loaded, plan) = folder_plan(dir, tier)?;
    let mut frictions: Vec<(Option<String>, Real)> = vec![];
    for spec in &plan.realisations {
        if !frictions.iter().any(|f| f.0 == spec.variant) {
            frictions.push((spec.variant.clone(), spec.material.friction));
        }
    }
    frictions.sort_by_key(|f| f.0.is_some());
    let m = &loaded.manifest;
    Ok(Design {
        frictions,
        d: m.grain_diameter,
        asymptote: 2.0 * m.cell.bevel_run_d,
        plan,
    })
}

/// `silo analyse` on a folder whose runs are `dk_curve`'s alone: reads every record
/// of `root/runs/dk_curve/<tier>/`, writes `tables/dk_curve.csv`,
/// `figures/dk_curve.svg`, `REPORT.md` and `SHA256SUMS` into `root`, and returns
/// their paths.
pub fn analyse(root: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    let folders = find_folders(&root.join("runs").join(super::EXPERIMENT), |d| {
        d.join("realisations").is_dir()
    });
    let mut md = String::from(
        "# Beyond the paper: the whole δk(α) curve, across friction\n\n\
         ![δk against α, one curve per friction](figures/dk_curve.svg)\n\n\
         δk(α) of the bevelled silo, one curve per friction μ with 95% intervals (the \
         tables below), the hopper at the anchor's μ as points, and the α = 90° limit \
         2τ dashed. Table: `tables/dk_curve.csv`.\n\n",
    );
    let (mut csv, mut panels) = (String::new(), vec![]);
    for dir in &folders {
        let design = design(dir)?;
        let records = read_planned(dir, &design.plan)?;
        if records.is_empty() {
            continue;
        }
        let s = study(&records, &design.frictions, design.d, design.asymptote);
        let rel = dir.strip_prefix(root).unwrap_or(dir);
        md.push_str(&report(
            &s,
            &rel.display().to_string(),
            records.len(),
            design.plan.realisations.len(),
        ));
        let t = table(&s);
        if csv.is_empty() {
            csv = t;
        } else {
            csv.extend(t.lines().skip(1).map(|l| format!("{l}\n")));
        }
        panels.push(figure(&s));
    }
    if panels.is_empty() {
        return Err(AnalysisError::Empty(root.to_path_buf()));
    }
    let svg = crate::plot::render(&panels, 1, 900, 600 * panels.len() as u32)
        .map_err(|e| AnalysisError::Format(root.join("figures/dk_curve.svg"), e))?;
    write_outputs(
        root,
        vec![
            ("tables/dk_curve.csv", csv.into_bytes()),
            ("figures/dk_curve.svg", svg.into_bytes()),
            ("REPORT.md", md.into_bytes()),
        ],
    )
}
