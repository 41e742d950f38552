//! `silo analyse` on the clogging study: its tier folders' records read (an unfinished
//! folder too), the study, and its tables, figure, REPORT.md and `SHA256SUMS` written.

use super::exits::{projections, same_avalanches, Projection};
use super::figure::panels;
use super::rates::read_quick;
use super::report::{
    collapse_csv, exits_csv, exits_section, fits_csv, jams_csv, points_csv, report,
};
use super::study::study;
use crate::analysis::{find_folders, folder_plan, read_planned, write_outputs, AnalysisError};
use crate::record::Record;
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

/// One tier folder's records: its path, tier, records and planned count, and whether
/// its runs looked at their exits (a tier of exit velocities, not of avalanches).
struct TierRecords {
    dir: PathBuf,
    tier: String,
    records: Vec<Record>,
    planned: usize,
    exits: bool,
}

/// Every tier folder under `root/runs/clogging/` with a record, in path order.
fn tiers(root: &Path) -> Result<Vec<TierRecords>, AnalysisError> {
    let folders = find_folders(&root.join("runs").join(super::EXPERIMENT), |d| {
        d.join("realisations").is_dir()
    });
    let mut out = vec![];
    for dir in folders {
        let tier = dir.file_name().and_then(|t| t.to_str()).ok_or_else(|| {
            AnalysisError::Format(dir.clone(), "the tier folder's name is not text".into())
        })?;
        let tier = tier.to_string();
        let (_, plan) = folder_plan(&dir, &tier)?;
        let records = read_planned(&dir, &plan)?;
        if records.is_empty() {
            continue;
        }
        let exits = plan
            .realisations
            .iter()
            .any(|r| r.protocol.clogging.is_some_and(|c| c.exit_sample.is_some()));
        let planned = plan.realisations.len();
        out.push(TierRecords {
            dir,
            tier,
            records,
            planned,
            exits,
        });
    }
    Ok(out)
}

/// `silo analyse` on a folder whose runs are `clogging`'s alone: reads every record of
/// `root/runs/clogging/<tier>/` (and the quick tier's Figs. 4–5 runs at
/// [`super::rates::QUICK_FOLDER`], where present), writes `tables/clogging_points.csv`,
/// `tables/clogging_fits.csv`, `tables/clogging_collapse.csv`,
/// `tables/clogging_jams.csv`, `figures/clogging.svg`, `REPORT.md` and `SHA256SUMS`
/// into `root` (and, where a tier looked at the exits, `tables/clogging_exits.csv`),
/// and returns their paths. A study tier `T` takes the projected openings D⊥ for its
/// collapse tests from the tier `T-exits` (one that looked at the exits), where its
/// folder lies beside; that tier gets a section of its own.
pub fn analyse(root: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    let all = tiers(root)?;
    let quick = read_quick(root)?;
    let mut md = String::from("# Beyond the paper: clogging\n\n");
    let mut tables = [String::new(), String::new(), String::new(), String::new()];
    let mut figure = vec![];
    let (mut exits_md, mut exits_table) = (String::new(), String::new());
    for t in all.iter().filter(|t| !t.exits) {
        let (dir, tier, records) = (&t.dir, t.tier.as_str(), &t.records);
        let beside = all
            .iter()
            .find(|e| e.exits && e.tier == format!("{tier}-exits"));
        let table: Option<Vec<Projection>> = beside
            .map(|e| projections(&e.records).map_err(|x| AnalysisError::Format(e.dir.clone(), x)))
            .transpose()?;
        let s = study(records, quick.as_ref(), table.clone())
            .map_err(|e| AnalysisError::Format(dir.into(), e))?;
        let rel = |d: &Path| d.strip_prefix(root).unwrap_or(d).display().to_string();
        md.push_str(&report(&s, &rel(dir), tier, records.len(), t.planned));
        if let (Some(e), Some(tab)) = (beside, &table) {
            let check = same_avalanches(&e.records, records);
            exits_md.push_str(&exits_section(
                tab,
                (&rel(&e.dir), &e.tier, e.records.len(), e.planned),
                tier,
                check,
            ));
            append(&mut exits_table, exits_csv(tab, &e.tier));
        }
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
    md.push_str(&exits_md);
    let mut out = vec![
        ("tables/clogging_points.csv", points.into_bytes()),
        ("tables/clogging_fits.csv", fits.into_bytes()),
        ("tables/clogging_collapse.csv", collapse.into_bytes()),
        ("tables/clogging_jams.csv", jams.into_bytes()),
    ];
    if !exits_table.is_empty() {
        out.push(("tables/clogging_exits.csv", exits_table.into_bytes()));
    }
    out.push(("figures/clogging.svg", svg.into_bytes()));
    out.push(("REPORT.md", md.into_bytes()));
    write_outputs(root, out)
}
