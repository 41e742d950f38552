//! `silo analyse` on the clogging study: its tier folders' records read (an unfinished
//! folder too), the study, and its tables, figure, REPORT.md and `SHA256SUMS` written.

use super::figure::panels;
use super::rates::read_quick;
use super::report::{collapse_csv, fits_csv, jams_csv, points_csv, report};
use super::study::study;
use crate::analysis::{find_folders, folder_plan, read_planned, write_outputs, AnalysisError};
use std::path::{Path, PathBuf};

/// Each panel's size in pixels (two panels a tier, side by side).
pub(super) const FIGURE_PANEL: (u32, u32) = (900, 800);

/// Appends a tier's CSV rows to a table: the header once.
fn append(table: &mut String, rows: String) {
    if table.is_empty() {
        *table = rows;
    } else {
        table.extend(rows.lines().skip(1).map(|l| format!("{l}\n")));
    }
}

/// `silo analyse` on a folder whose runs are `clogging`'s alone: reads every record of
/// `root/runs/clogging/<tier>/` (and the quick tier's Figs. 4–5 runs at
/// [`super::rates::QUICK_FOLDER`], where present), writes `tables/clogging_points.csv`,
/// `tables/clogging_fits.csv`, `tables/clogging_collapse.csv`,
/// `tables/clogging_jams.csv`, `figures/clogging.svg`, `REPORT.md` and `SHA256SUMS`
/// into `root`, and returns their paths.
pub fn analyse(root: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    let folders = find_folders(&root.join("runs").join(super::EXPERIMENT), |d| {
        d.join("realisations").is_dir()
    });
    let quick = read_quick(root)?;
    let mut md = String::from("# Beyond the paper: clogging\n\n");
    let mut tables = [String::new(), String::new(), String::new(), String::new()];
    let mut figure = vec![];
    for dir in &folders {
        let tier = dir.file_name().and_then(|t| t.to_str()).ok_or_else(|| {
            AnalysisError::Format(dir.into(), "the tier folder's name is not text".into())
        })?;
        let (_, plan) = folder_plan(dir, tier)?;
        let records = read_planned(dir, &plan)?;
        if records.is_empty() {
            continue;
        }
        let s =
            study(&records, quick.as_ref()).map_err(|e| AnalysisError::Format(dir.into(), e))?;
        let rel = dir.strip_prefix(root).unwrap_or(dir);
        md.push_str(&report(
            &s,
            &rel.display().to_string(),
            tier,
            records.len(),
            plan.realisations.len(),
        ));
        append(&mut tables[0], points_csv(&s, tier));
        append(&mut tables[1], fits_csv(&s, tier));
        append(&mut tables[2], collapse_csv(&s, tier));
        append(&mut tables[3], jams_csv(&s, tier));
        figure.extend(panels(&s, tier));
    }
    if figure.is_empty() {
        return Err(AnalysisError::Empty(root.to_path_buf()));
    }
    let svg = crate::plot::render(&figure, 2, FIGURE_PANEL.0, FIGURE_PANEL.1)
        .map_err(|e| AnalysisError::Format(root.join("figures/clogging.svg"), e))?;
    let [points, fits, collapse, jams] = tables;
    write_outputs(
        root,
        vec![
            ("tables/clogging_points.csv", points.into_bytes()),
            ("tables/clogging_fits.csv", fits.into_bytes()),
            ("tables/clogging_collapse.csv", collapse.into_bytes()),
            ("tables/clogging_jams.csv", jams.into_bytes()),
            ("figures/clogging.svg", svg.into_bytes()),
            ("REPORT.md", md.into_bytes()),
        ],
    )
}
