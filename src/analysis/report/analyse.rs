//! The orchestration of `silo analyse`: which run folders feed which table, figure and
//! section, the files written and their `SHA256SUMS`.

use super::found::Findings;
use super::prose::report;
use crate::analysis::beverloo::{analyse_container as beverloo, Beverloo};
use crate::analysis::distinct;
use crate::analysis::figures::{figure3, figure4, figure5, figures678};
use crate::analysis::findings::{profile_rows, Beside, Check, Row};
use crate::analysis::profiles::{average, Profile};
use crate::analysis::{
    container_name, fmt_e, fmt_f, load_runs, system_rates, AnalysisError, RunSet, SystemRates,
};
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;
use crate::record::{write_atomic, write_sums};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Realisations averaged per velocity profile (SPEC §7).
pub const PROFILE_REALISATIONS: usize = 10;

/// Runs the whole analysis on `root` (a folder holding run folders, e.g.
/// `results/quick`) and writes `figures/`, `tables/`, `REPORT.md` and `SHA256SUMS`.
/// Returns the files written, relative to `root`.
pub fn analyse(root: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    if crate::analysis::scale::is_scale(root) {
        return crate::analysis::scale::analyse(root);
    }
    if crate::analysis::sole_experiment(root).as_deref()
        == Some(crate::analysis::dk_curve::EXPERIMENT)
    {
        return crate::analysis::dk_curve::analyse(root);
    }
    if crate::analysis::sole_experiment(root).as_deref()
        == Some(crate::analysis::clogging::EXPERIMENT)
    {
        return crate::analysis::clogging::analyse(root);
    }
    let sets = load_runs(root)?;
    for set in &sets {
        for p in &set.ignored {
            crate::say!(
                "silo analyse: {}: not in the folder's plan (tier {}), ignored",
                p.display(),
                set.tier
            );
        }
    }
    for sub in ["figures", "tables"] {
        // Never a link: the figures and tables must land in the root itself.
        crate::record::make_dirs(root, &[sub]).map_err(|e| AnalysisError::Io(root.into(), e))?;
    }
    let mut out = Outputs {
        root,
        written: vec![],
    };
    let d = folder_grain_diameter(root, &sets)?;
    // Beverloo, the findings on W and the jams on every run of the Figs. 4–5 run's
    // scene (#15 item 2, #37 items 2 and 5).
    let (scene, fit_runs) = same_scene_records(&sets, "fig4_5_rates");
    let fit_rates = system_rates(&scene);
    let rates = rate_tables(&mut out, &sets, &scene)?;
    let fig45: Vec<SystemRates> = rates
        .iter()
        .filter(|(e, _)| e == "fig4_5_rates")
        .map(|(_, r)| r.clone())
        .collect();
    let silo = beverloo(&fit_rates, Container::Silo, d);
    let hopper = beverloo(&fit_rates, Container::Hopper, d);
    beverloo_table(&mut out, &silo, &hopper)?;
    if let Some(set) = sets.iter().find(|s| s.experiment == "fig3_discharge") {
        out.svg("figures/fig3_discharge.svg", figure3(set))?;
    }
    if !fig45.is_empty() {
        out.svg("figures/fig4_rates.svg", figure4(&fig45))?;
        out.svg("figures/fig5_beverloo.svg", figure5(&fit_rates, &silo, d))?;
    }
    let (profile_notes, profile_rows) =
        match sets.iter().find(|s| s.experiment == "fig6_8_profiles") {
            Some(set) => profile_outputs(&mut out, set, d)?,
            None => (String::new(), profile_rows(&[], d)),
        };
    let (speed_section, model_checks) = variant_sections(&mut out, &sets)?;
    let findings = Findings {
        root,
        sets: &sets,
        rates,
        silo,
        hopper,
        fit_runs,
        scene,
        scene_rates: fit_rates,
        profile_rows,
        model_checks,
    };
    let (rows, beside) = findings_rows(&mut out, &findings)?;
    let mut report = report(
        &findings,
        &rows,
        beside.as_ref(),
        &profile_notes,
        &out.written,
    );
    if !speed_section.is_empty() {
        report.push('\n');
        report.push_str(&speed_section);
    }
    out.put("REPORT.md", report.as_bytes())?;

    // SHA256SUMS over the analysis outputs and every run folder's SHA256SUMS.
    let mut written = out.written;
    let mut files = written.clone();
    for s in &sets {
        if let Ok(rel) = s.dir.join("SHA256SUMS").strip_prefix(root) {
            if s.dir.join("SHA256SUMS").is_file() {
                files.push(rel.to_path_buf());
            }
        }
    }
    write_sums(root, &files).map_err(|e| AnalysisError::Io(root.to_path_buf(), e))?;
    written.push("SHA256SUMS".into());
    Ok(written)
}

/// The grain diameter (m) of every record in the folder, from the records' grain
/// volume π d³/6, rounded to 12 significant digits so that the manifest's 1e-3 reads
/// back as the same double; an error naming the folder when its runs disagree (the
/// Beverloo fit and the profiles' bins are in units of one d), and 1 mm (the SPEC's
/// d) when it holds no record.
fn folder_grain_diameter(root: &Path, sets: &[RunSet]) -> Result<Real, AnalysisError> {
    let round = |x: Real| {
        let scale = (10.0 as Real).powi(11 - x.log10().floor() as i32);
        (x * scale).round() / scale
    };
    let mut seen: Vec<Real> = vec![];
    for s in sets {
        for r in &s.records {
            let d = round(crate::analysis::units::grain_diameter([r]));
            if !seen.contains(&d) {
                seen.push(d);
            }
        }
    }
    match seen.as_slice() {
        [] => Ok(1e-3),
        [d] => Ok(*d),
        many => Err(AnalysisError::Format(
            root.to_path_buf(),
            format!(
                "its runs' grains differ in diameter ({} m): analyse one grain size per folder",
                many.iter()
                    .map(|d| format!("{d:e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}

/// The files an analysis writes under its root, in the order written (the ones
/// `SHA256SUMS` lists).
struct Outputs<'a> {
    root: &'a Path,
    written: Vec<PathBuf>,
}

impl Outputs<'_> {
    /// Writes `bytes` to `rel` under the root, atomically, and lists it.
    fn put(&mut self, rel: &str, bytes: &[u8]) -> Result<(), AnalysisError> {
        let p = self.root.join(rel);
        write_atomic(&p, bytes).map_err(|e| AnalysisError::Io(p.clone(), e))?;
        self.written.push(rel.into());
        Ok(())
    }

    /// Writes a figure, or the error that drawing it gave.
    fn svg(&mut self, rel: &str, svg: Result<String, String>) -> Result<(), AnalysisError> {
        let svg = svg.map_err(|e| AnalysisError::Format(self.root.join("figures"), e))?;
        self.put(rel, svg.as_bytes())
    }
}

/// `tables/rates.csv` (every run set's systems) and `tables/jams.csv` (the Figs. 4–5
/// scene's realisations per outlet); the rates, by experiment.
fn rate_tables(
    out: &mut Outputs<'_>,
    sets: &[RunSet],
    scene: &[Record],
) -> Result<Vec<(String, SystemRates)>, AnalysisError> {
    // Rates of every run set.
    let mut rates = vec![];
    let mut csv = String::from("experiment,tier,container,outlet_d,angle_deg,realisations,finished,jammed,other,jam_fraction,rate_mean_m3_s,rate_se_m3_s,rate_mean_grains_s,rate_se_grains_s\n");
    for s in sets {
        for r in system_rates(&s.records) {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                s.experiment,
                s.tier,
                container_name(r.system.container),
                r.system.outlet_d,
                r.system.angle_deg,
                r.realisations,
                r.finished,
                r.jammed,
                r.other,
                r.jam_fraction(),
                fmt_e(r.mean),
                fmt_e(r.se),
                fmt_f(r.grains_per_s(r.mean), 1),
                fmt_f(r.grains_per_s(r.se), 1)
            );
            rates.push((s.experiment.clone(), r));
        }
    }
    out.put("tables/rates.csv", csv.as_bytes())?;
    let mut csv = String::from(
        "outlet_d,realisations,jammed,startup_jams,grains_discharged,grains_at_risk\n",
    );
    let done: Vec<&Record> = scene
        .iter()
        .filter(|r| matches!(r.outcome, Outcome::Finished | Outcome::Jammed))
        .collect();
    for d in distinct(done.iter().map(|r| r.outlet_d)) {
        let mine: Vec<&Record> = done.iter().copied().filter(|r| r.outlet_d == d).collect();
        let h = crate::analysis::jams::Hazard::of(mine.iter().copied());
        let out: u64 = mine
            .iter()
            .map(|r| crate::analysis::jams::discharged(r) as u64)
            .sum();
        let _ = writeln!(
            csv,
            "{d},{},{},{},{out},{}",
            h.runs, h.jams, h.startup.0, h.exposure
        );
    }
    out.put("tables/jams.csv", csv.as_bytes())?;

    Ok(rates)
}

/// `tables/beverloo.csv`: both containers' fits, angle by angle.
fn beverloo_table(
    out: &mut Outputs<'_>,
    silo: &Beverloo,
    hopper: &Beverloo,
) -> Result<(), AnalysisError> {
    let mut csv = String::from("container,angle_deg,c_m,c_err_m,k_free_d,k_free_err_d,c_common_m,c_common_err_m,k_d,k_err_d,dk_d,dk_err_d\n");
    for (c, b) in [(Container::Silo, silo), (Container::Hopper, hopper)] {
        for i in 0..b.angles.len() {
            let dk = b.dk.get(i).copied().unwrap_or((Real::NAN, Real::NAN));
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{},{},{}",
                container_name(c),
                b.angles[i],
                fmt_e(b.c[i].0),
                fmt_e(b.c[i].1),
                fmt_f(b.k_free[i].0, 4),
                fmt_f(b.k_free[i].1, 4),
                fmt_e(b.c_common.0),
                fmt_e(b.c_common.1),
                fmt_f(b.k[i].0, 4),
                fmt_f(b.k[i].1, 4),
                fmt_f(dk.0, 4),
                fmt_f(dk.1, 4)
            );
        }
    }
    out.put("tables/beverloo.csv", csv.as_bytes())?;

    Ok(())
}

/// The average profile per system of the Figs. 6–8 run, `tables/profiles.csv` and
/// Figs. 6–8; (the notes on equal openings, the findings rows on the profiles).
fn profile_outputs(
    out: &mut Outputs<'_>,
    set: &RunSet,
    d: Real,
) -> Result<(String, Vec<Row>), AnalysisError> {
    let profiles: Vec<Profile> = system_rates(&set.records)
        .iter()
        .filter_map(|r| average(&set.records, r.system, PROFILE_REALISATIONS))
        .collect();
    let mut csv = String::from(
        "container,outlet_d,angle_deg,realisations,slice_lo_d,slice_hi_d,x_d,vz_m_s,vz_se_m_s,vx_m_s,vx_se_m_s\n",
    );
    for p in &profiles {
        for s in 0..p.vz.len() {
            for b in 0..p.x.len() {
                let _ = writeln!(
                    csv,
                    "{},{},{},{},{},{},{},{},{},{},{}",
                    container_name(p.system.container),
                    p.system.outlet_d,
                    p.system.angle_deg,
                    p.realisations,
                    p.slices[s] / d,
                    p.slices[s + 1] / d,
                    p.x[b] / d,
                    fmt_e(p.vz[s][b]),
                    fmt_e(p.vz_se[s][b]),
                    fmt_e(p.vx[s][b]),
                    fmt_e(p.vx_se[s][b])
                );
            }
        }
    }
    out.put("tables/profiles.csv", csv.as_bytes())?;
    let (f6, f7, [f8, f8_text], notes) = figures678(&profiles, &set.records, d)
        .map_err(|e| AnalysisError::Format(out.root.join("figures"), e))?;
    out.put("figures/fig6_profiles.svg", f6.as_bytes())?;
    out.put("figures/fig7_centre_edge.svg", f7.as_bytes())?;
    out.put("figures/fig8_equivalent_openings.svg", f8.as_bytes())?;
    out.put("figures/fig8_text_pair.svg", f8_text.as_bytes())?;
    let window = match profiles.first().and_then(|p| p.window) {
        Some((lo, hi)) => format!(
            "the frames between the {}% and {}% points of each discharge (`frames.profile_window`: while the column is tall and the flow steady; the rate fit's window is 20–80%)",
            fmt_f(100.0 * lo, 0),
            fmt_f(100.0 * hi, 0)
        ),
        None => "every frame after the skipped ones, to the end count".into(),
    };
    let notes = format!(
        "Profiles (Figs. 6–8, `tables/profiles.csv`) average {window}, over up to {PROFILE_REALISATIONS} finished realisations per system; their error bars are ± 1 standard error between realisations (the standard deviation of the realisations' own bin means over √n).\n\n{notes}"
    );
    Ok((notes, profile_rows(&profiles, d)))
}

/// The findings table's rows, and the quick tier's findings beside them or why not.
type FindingsRows = (Vec<Row>, Option<Result<Beside, String>>);

/// The findings table's rows (none without a run of Figs. 3–8), written as
/// `tables/findings.csv`, and the quick tier's beside them where this is another tier's
/// folder.
fn findings_rows(out: &mut Outputs<'_>, f: &Findings) -> Result<FindingsRows, AnalysisError> {
    if super::prose::no_figure_runs(f.sets) {
        return Ok((vec![], None));
    }
    let rows = super::prose::finding_rows(f);
    let csv = crate::analysis::findings::findings_csv(&rows);
    out.put("tables/findings.csv", csv.as_bytes())?;
    let tiers: Vec<String> = f.sets.iter().map(|s| s.tier.clone()).collect();
    Ok((
        rows,
        crate::analysis::findings::quick_beside(f.root, &tiers),
    ))
}

/// The sections of the runs with variants: the speed–accuracy chart, then the check of
/// the full tier's model; and, where the folder checks its model, the measurements of
/// that model's error that the findings' band rows are read against.
fn variant_sections(
    out: &mut Outputs<'_>,
    sets: &[RunSet],
) -> Result<(String, Vec<Check>), AnalysisError> {
    let find = |name: &str| sets.iter().find(|s| s.experiment == name);
    let chart = match find(crate::analysis::speed::EXPERIMENT) {
        Some(set) => Some(speed_outputs(out, set)?),
        None => None,
    };
    let mut r = chart.as_ref().map_or(String::new(), |c| c.0.clone());
    let mut checks = vec![];
    if let Some(set) = find(crate::analysis::model_check::EXPERIMENT) {
        let study = variant_study(out, set)?;
        r.push_str(&crate::analysis::model_check::section(&study, set));
        checks = crate::analysis::model_check::checks(chart.as_ref().map(|c| &c.1), &study);
    }
    Ok((r, checks))
}

/// The study of a run with variants against its reference, over its tier's planned
/// variants, and its table `tables/<experiment>.csv`.
fn variant_study(
    out: &mut Outputs<'_>,
    set: &RunSet,
) -> Result<crate::analysis::speed::Study, AnalysisError> {
    let (loaded, plan) = crate::analysis::folder_plan(&set.dir, &set.tier)?;
    let mut planned: Vec<String> = plan
        .realisations
        .iter()
        .filter_map(|r| r.variant.clone())
        .collect();
    planned.dedup();
    let study = crate::analysis::speed::study_of_plan(set, &loaded.manifest, &planned);
    out.put(
        &format!("tables/{}.csv", set.experiment),
        crate::analysis::speed::table(&study).as_bytes(),
    )?;
    Ok(study)
}

/// The speed–accuracy run: its table, chart, measured wall times (not hashed) and
/// REPORT section, and its study.
fn speed_outputs(
    out: &mut Outputs<'_>,
    set: &RunSet,
) -> Result<(String, crate::analysis::speed::Study), AnalysisError> {
    let study = variant_study(out, set)?;
    out.svg(
        "figures/speed_accuracy.svg",
        crate::analysis::speed::chart(&study),
    )?;
    if let Some(wall) = crate::analysis::speed::wall_table(&study) {
        // Measured, so not hashed and not in `written`.
        let p = out.root.join("tables/speed_accuracy_wall.csv");
        write_atomic(&p, wall.as_bytes()).map_err(|e| AnalysisError::Io(p.clone(), e))?;
    }
    Ok((crate::analysis::speed::report_section(&study, set), study))
}

/// What makes two runs' W comparable: the records' grains, end count, time step and
/// grain volume, and the tier's reductions other than frames and the systems chosen.
fn scene_key(set: &RunSet) -> Option<(Vec<String>, u32, u32, u64, u64)> {
    let r = set.records.first()?;
    let reductions = set
        .reductions
        .iter()
        .filter(|x| !x.starts_with("frames") && !x.starts_with("systems["))
        .cloned()
        .collect();
    Some((
        reductions,
        r.grains,
        r.end_count,
        r.dt.to_bits(),
        r.grain_volume.to_bits(),
    ))
}

/// Every realisation (variants left out) of the runs in the same scene as
/// `experiment`'s, each once (by system, seed and replica), and the runs that entered.
fn same_scene_records(sets: &[RunSet], experiment: &str) -> (Vec<Record>, Vec<String>) {
    let Some(key) = sets
        .iter()
        .find(|s| s.experiment == experiment)
        .and_then(scene_key)
    else {
        return (vec![], vec![]);
    };
    let mut records: Vec<Record> = vec![];
    let mut runs = vec![];
    for set in sets.iter().filter(|s| scene_key(s).as_ref() == Some(&key)) {
        runs.push(set.experiment.clone());
        for r in set.records.iter().filter(|r| r.variant.is_none()) {
            let dup = records.iter().any(|o| {
                crate::analysis::System::of(o) == crate::analysis::System::of(r)
                    && o.seed == r.seed
                    && o.replica == r.replica
            });
            if !dup {
                records.push(r.clone());
            }
        }
    }
    (records, runs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set_of(volumes: &[Real]) -> RunSet {
        let records = volumes
            .iter()
            .map(|&v| {
                let mut r = crate::analysis::synthetic::record(None, "silo", 5.0, 0.0, 0, 1, None);
                r.grain_volume = v;
                r
            })
            .collect();
        RunSet {
            experiment: "e".into(),
            tier: "t".into(),
            dir: PathBuf::from("/nonexistent"),
            reductions: vec![],
            planned: volumes.len(),
            records,
            ignored: vec![],
        }
    }

    /// The grain diameter comes from the records, reads the manifest's 1e-3 back as the
    /// same double, and a folder of two grain sizes is refused by name.
    #[test]
    fn the_grain_diameter_is_the_records_and_must_be_one() {
        let v = |d: Real| std::f64::consts::PI * d * d * d / 6.0;
        let root = Path::new("results/x");
        assert_eq!(
            folder_grain_diameter(root, &[set_of(&[v(1e-3)])]).unwrap(),
            1e-3
        );
        assert_eq!(
            folder_grain_diameter(root, &[set_of(&[v(2.5e-3), v(2.5e-3)])]).unwrap(),
            2.5e-3
        );
        assert_eq!(folder_grain_diameter(root, &[]).unwrap(), 1e-3);
        let err = folder_grain_diameter(root, &[set_of(&[v(1e-3)]), set_of(&[v(2e-3)])])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("results/x") && err.contains("differ in diameter"),
            "{err}"
        );
    }
}
