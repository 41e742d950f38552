//! `silo analyse` on the scale study: its records read, its table, figure, REPORT.md and
//! `SHA256SUMS` written, and what the runs cost.

use super::profiles::profile_section;
use super::report::{report, table};
use super::scenes::{scenes, short_name, Scene, SceneSystem, RATIO_MARGIN, W_MARGIN};
use crate::analysis::stats::Estimate;
use crate::analysis::{fmt_e, fmt_f, AnalysisError};
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::plot::{Band, Panel, Series, Shape};
use crate::record::Record;
use crate::record::{write_atomic, write_sums};
use std::fmt::Write;
use std::path::{Path, PathBuf};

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
        md.push_str(&profile_section(
            &records,
            &scenes,
            crate::analysis::grain_diameter(&records),
        ));
        md.push_str(&cost_section(dir, &records, &scenes));
        let t = table(&scenes);
        if csv.is_empty() {
            csv = t;
        } else {
            csv.extend(t.lines().skip(1).map(|l| format!("{l}\n")));
        }
        panels.extend(figure(&scenes));
    }
    md.push_str(
        "\n## The figure\n\n![each system against the paper scene](figures/scale.svg)\n\n\
         Each system's difference from the paper scene against the grains poured, with \
         its 90% interval (the one the equivalence test reads; the table's ± above) and \
         the equivalence margin shaded: (a) W / W_paper − 1, (b) W(α)/W(0) less the \
         paper scene's (silo systems paired within packings). The paper scene is the \
         point at 0; the systems are set a little apart in x; silos filled circles, \
         hoppers open triangles.\n",
    );
    let io = |p: PathBuf| move |e| AnalysisError::Io(p, e);
    for sub in ["figures", "tables"] {
        crate::record::make_dirs(root, &[sub]).map_err(io(root.to_path_buf()))?;
    }
    let svg = crate::plot::render(&panels, 2, 640, 560)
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
        let settle: Real = mine.iter().map(|r| crate::analysis::settle_steps(r)).sum();
        let timed: Vec<(Real, Real)> = mine
            .iter()
            .filter_map(|r| crate::analysis::wall_time(dir, r).map(|w| (w, r.grain_steps as Real)))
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

/// The figure: each system's difference from the paper scene against the scene's
/// grains, with its 90% interval (the one the equivalence test reads) and the ±3%
/// margin shaded: (a) W / W_paper − 1 in %, (b) W(α)/W(0) less the paper scene's. The
/// paper scene is the point at 0; the systems are set apart a little in x so that
/// their bars do not hide each other, and not joined (each scene reduces the paper's
/// in its own way: a line between them would read as a trend). Silos are filled
/// circles, hoppers open triangles. Only (a) names the systems (the colours are the
/// same in (b)).
fn figure(scenes: &[Scene]) -> Vec<Panel> {
    let (x0, x1) = (
        scenes.iter().map(|s| s.grains).min().unwrap_or(0) as Real,
        scenes.iter().map(|s| s.grains).max().unwrap_or(1) as Real,
    );
    let band = |m: Real, unit: &str| Band {
        y: (-m, m),
        label: format!("±{}{unit}: equivalent", crate::plot::tick(m, 0.01)),
    };
    let mut w = Panel {
        title: "(a) W against the paper scene's".into(),
        x_label: "grains poured".into(),
        y_label: "W / W_paper − 1 (%), 90%".into(),
        bands: vec![band(100.0 * W_MARGIN, "%")],
        ..Panel::default()
    };
    let mut r = Panel {
        title: "(b) W(α)/W(0) against the paper's".into(),
        x_label: "grains poured".into(),
        y_label: "W(α)/W(0) − paper's, 90%".into(),
        bands: vec![band(RATIO_MARGIN, "")],
        ..Panel::default()
    };
    let systems = &scenes[0].systems;
    for (k, s0) in systems.iter().enumerate() {
        let sys = s0.rates.system;
        let dodge = (k as Real - 0.5 * (systems.len() - 1) as Real) * 0.012 * (x1 - x0);
        let pick = |f: &dyn Fn(&SceneSystem) -> Option<Estimate>, scale: Real| {
            scenes
                .iter()
                .filter_map(|sc| {
                    let s = sc.systems.iter().find(|s| s.rates.system == sys)?;
                    let x = sc.grains as Real + dodge;
                    if sc.variant.is_none() {
                        return Some((x, 0.0, 0.0));
                    }
                    let e = f(s)?;
                    let h = e.half_width(0.90);
                    let h = if h.is_finite() { h * scale } else { 0.0 };
                    Some((x, e.value * scale, h))
                })
                .collect::<Vec<_>>()
        };
        let silo = sys.container == Container::Silo;
        let series = |label: String, points| Series {
            label,
            points,
            colour: k % crate::plot::PALETTE.len(),
            markers: Some(silo),
            shape: if silo { Shape::Circle } else { Shape::Triangle },
            ..Series::default()
        };
        w.series
            .push(series(short_name(&sys), pick(&|s| s.w_vs_paper, 100.0)));
        let ratio = pick(&|s| s.ratio_vs_paper, 1.0);
        if ratio.len() > 1 {
            r.series.push(series(String::new(), ratio));
        }
    }
    vec![w, r]
}
