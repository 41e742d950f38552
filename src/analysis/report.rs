//! `silo analyse`: tables, figures and REPORT.md from the run folders under a results
//! folder, with a `SHA256SUMS` over everything it writes.

use super::beverloo::{analyse_container as beverloo, Beverloo, BOOTSTRAP, BOOTSTRAP_SEED};
use super::distinct;
use super::figures::{figure3, figure4, figure5, figures678, find};
use super::findings::{Power, Row};
use super::profiles::{average, Profile};
use super::{
    container_name, fmt_e, fmt_f, load_runs, system_rates, AnalysisError, RunSet, SystemRates,
};
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::{write_atomic, write_sums};
use crate::runner::Record;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Realisations averaged per velocity profile (SPEC §7).
pub const PROFILE_REALISATIONS: usize = 10;

/// Everything the analysis found, for the report.
struct Findings<'a> {
    root: &'a Path,
    sets: &'a [RunSet],
    rates: Vec<(String, SystemRates)>,
    silo: Beverloo,
    hopper: Beverloo,
    /// The runs whose records entered the Beverloo fit: the Figs. 4–5 scene's.
    fit_runs: Vec<String>,
    /// Every realisation of that scene, once (variants left out).
    scene: Vec<Record>,
    /// Its rates per system (pooled over the scene): what the Beverloo fit and the
    /// findings on W use.
    scene_rates: Vec<SystemRates>,
    /// The findings table's rows on the profiles: the 30° minimum, equal openings.
    profile_rows: Vec<Row>,
}

/// Runs the whole analysis on `root` (a folder holding run folders, e.g.
/// `results/quick`) and writes `figures/`, `tables/`, `REPORT.md` and `SHA256SUMS`.
/// Returns the files written, relative to `root`.
pub fn analyse(root: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    if crate::analysis::scale::is_scale(root) {
        return crate::analysis::scale::analyse(root);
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
    let d = 1e-3;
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
    let speed_section = match sets
        .iter()
        .find(|s| s.experiment == super::speed::EXPERIMENT)
    {
        Some(set) => speed_outputs(&mut out, set)?,
        None => String::new(),
    };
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
    };
    let mut report = report(&findings, &profile_notes, &out.written);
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
    let mut csv = String::from("experiment,tier,container,outlet_d,angle_deg,realisations,finished,jammed,other,jam_fraction,rate_mean_m3_s,rate_se_m3_s\n");
    for s in sets {
        for r in system_rates(&s.records) {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{},{},{}",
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
                fmt_e(r.se)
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
        let h = super::jams::Hazard::of(mine.iter().copied());
        let out: u64 = mine.iter().map(|r| super::jams::discharged(r) as u64).sum();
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

/// Seed of the fitted minimum's bootstrap.
const MINIMUM_SEED: u64 = 30;

/// The findings rows on the profiles: a fitted minimum of v_z(x = 0) in L1 against α
/// per outlet with 4 or more angles around 30°, and for each pair of equal effective
/// openings the paper names its L1-and-above claim and its L2 claim.
fn profile_rows(profiles: &[Profile], d: Real) -> Vec<Row> {
    use super::profiles::{equal_openings, fitted_minimum, MINIMUM_DRAWS, PROFILE_MARGIN};
    let mut rows = vec![];
    let row = |finding: String, paper: &str, ours: String, test: String| Row {
        finding,
        paper: paper.into(),
        ours,
        test,
        power: Power::Text("—".into()),
        evidence: None,
        why: String::new(),
    };
    let min_test = |df: Real| {
        format!(
            "weighted quadratic in α, parametric bootstrap ({MINIMUM_DRAWS} draws, t errors \
             with {df} df); for: 95% interval inside [15°, 45°] and over 95% of draws \
             upward; against: interval misses [20°, 40°]"
        )
    };
    let outlets = distinct(profiles.iter().map(|p| p.system.outlet_d));
    let mut tested = 0;
    for o in outlets {
        let of_o: Vec<&Profile> = profiles
            .iter()
            .filter(|p| p.system.outlet_d == o && p.system.container == Container::Silo)
            .collect();
        let pts: Vec<(Real, Real, Real)> = of_o
            .iter()
            .map(|p| {
                let (v, se) = super::figures::at_se(p, 0, true, 0.0);
                (p.system.angle_deg, v, se)
            })
            .collect();
        // The errors' degrees of freedom: the fewest realisations of an angle, less one.
        let n_min = of_o.iter().map(|p| p.realisations).min().unwrap_or(0);
        let df = n_min.saturating_sub(1) as Real;
        let Some(m) = fitted_minimum(&pts, df, MINIMUM_SEED) else {
            continue;
        };
        tested += 1;
        let mut r = row(
            format!("minimum of v_z(x = 0) in L1 near α ≈ 30°, D = {o} d"),
            "yes (Fig. 7a)",
            format!(
                "lowest at {}° ({} – {}); {}% of draws curve upward; {} angles",
                fmt_f(m.at, 0),
                fmt_f(m.interval.0, 0),
                fmt_f(m.interval.1, 0),
                fmt_f(100.0 * m.upward, 0),
                m.angles
            ),
            min_test(df),
        );
        r.power = Power::Text("— (the paper gives no depth)".into());
        r.evidence = Some(m.evidence);
        rows.push(r);
    }
    if tested == 0 {
        let mut r = row(
            "minimum of v_z(x = 0) in L1 near α ≈ 30°".into(),
            "yes (Fig. 7a)",
            "—".into(),
            "—".into(),
        );
        r.why =
            "needs 4 or more angles around 30° with errors (2 or more realisations each)".into();
        rows.push(r);
    }
    let margin = fmt_f(100.0 * PROFILE_MARGIN, 0);
    for (d1, d2) in super::figures::EQUAL_PAIRS {
        let claim = format!(
            "equal effective openings (D = {d1} d, 45°) and ({d2} d, 0°): differ inside x < D/2 in L1, agree above 4 d"
        );
        let l2_claim = format!(
            "equal effective openings (D = {d1} d, 45°) and ({d2} d, 0°): the difference inside x < D/2 remains in L2 (2–4 d)"
        );
        let test = format!(
            "for: the L1 difference's 95% interval excludes 0 and the layers above are \
             equivalent (two one-sided tests, margin ±{margin}%); against: the L1 difference \
             equivalent within ±{margin}% or the layers above differing (95%), each at 2.5%"
        );
        let l2_test = format!(
            "for: the L2 difference's 95% interval excludes 0; against: it is equivalent \
             within ±{margin}% of the (D₂, 0°) value (two one-sided tests)"
        );
        let e = match (find(profiles, d1, 45.0), find(profiles, d2, 0.0)) {
            (Some(p), Some(q)) => equal_openings(p, q, d),
            _ => None,
        };
        let Some(e) = e else {
            for (c, t) in [(claim, test), (l2_claim, l2_test)] {
                let mut r = row(c, "yes", "—".into(), t);
                r.why = "a system is not run in this tier".into();
                rows.push(r);
            }
            continue;
        };
        let i95 = e.inside.half_width(0.95);
        let a90 = e.above.half_width(0.90);
        let mut r = row(
            claim,
            "yes (Fig. 8)",
            format!(
                "inside: Δv_z = {} m/s ({} – {}); above 4 d: {}% (90%: {} – {})",
                fmt_f(e.inside.value, 4),
                fmt_f(e.inside.value - i95, 4),
                fmt_f(e.inside.value + i95, 4),
                fmt_f(100.0 * e.above.value, 1),
                fmt_f(100.0 * (e.above.value - a90), 1),
                fmt_f(100.0 * (e.above.value + a90), 1)
            ),
            test,
        );
        r.evidence = e.evidence;
        r.why = "no errors (one realisation)".into();
        rows.push(r);
        let (h95, h90) = (e.l2.half_width(0.95), e.l2_rel.half_width(0.90));
        let mut r = row(
            l2_claim,
            "yes (Fig. 8b)",
            format!(
                "L2 inside: Δv_z = {} m/s ({} – {}); relative {}% (90%: {} – {})",
                fmt_f(e.l2.value, 4),
                fmt_f(e.l2.value - h95, 4),
                fmt_f(e.l2.value + h95, 4),
                fmt_f(100.0 * e.l2_rel.value, 1),
                fmt_f(100.0 * (e.l2_rel.value - h90), 1),
                fmt_f(100.0 * (e.l2_rel.value + h90), 1)
            ),
            l2_test,
        );
        r.evidence = e.l2_evidence;
        r.why = "no errors (one realisation)".into();
        rows.push(r);
    }
    rows
}

/// The speed–accuracy run: its table, chart, measured wall times (not hashed) and
/// REPORT section.
fn speed_outputs(out: &mut Outputs<'_>, set: &RunSet) -> Result<String, AnalysisError> {
    let path = set.dir.join("manifest.ron");
    let text = crate::record::read_text(&path).map_err(|e| AnalysisError::Io(path.clone(), e))?;
    let manifest = crate::manifest::parse(&text, &path)
        .map_err(|e| AnalysisError::Format(path.clone(), e.to_string()))?;
    let study = super::speed::study(set, &manifest);
    out.put(
        "tables/speed_accuracy.csv",
        super::speed::table(&study).as_bytes(),
    )?;
    out.svg("figures/speed_accuracy.svg", super::speed::chart(&study))?;
    if let Some(wall) = super::speed::wall_table(&study) {
        // Measured, so not hashed and not in `written`.
        let p = out.root.join("tables/speed_accuracy_wall.csv");
        write_atomic(&p, wall.as_bytes()).map_err(|e| AnalysisError::Io(p.clone(), e))?;
    }
    Ok(super::speed::report_section(&study, set))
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

fn report(f: &Findings, profile_notes: &str, written: &[PathBuf]) -> String {
    let mut r = String::new();
    header(&mut r, f);
    figure_links(&mut r, written);
    rates_section(&mut r, f);
    beverloo_section(&mut r, f);
    let rows = finding_rows(f);
    findings_section(&mut r, &rows, profile_notes);
    power_section(&mut r, f, &rows);
    r.push_str(&jam_report(&f.scene).1);
    r
}

/// The title, what made the report, and each run with its reductions.
fn header(r: &mut String, f: &Findings) {
    let tiers: Vec<String> = f
        .sets
        .iter()
        .map(|s| s.tier.clone())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let _ = writeln!(
        r,
        "# Report: bevelled silo outlet, tier {}\n",
        tiers.join(", ")
    );
    let _ = writeln!(
        r,
        "Generated by `silo analyse` from the run folders below; regenerate everything with \
         `make reproduce` (tier `quick`) or `make reproduce TIER=paper`. Every number here comes \
         from `tables/*.csv`, which come from the runs' records. Rates W are in m³/s (figures: \
         cm³/s); C̃ is in metres (W = C̃ g^½ (D − k d)^{{3/2}}, SI)."
    );
    let _ = writeln!(r, "\nThe engine's choices beyond SPEC.md are listed in the README; all values marked (choice) in SPEC are used as written.\n");
    for s in f.sets {
        let _ = writeln!(r, "## Run `{}`, tier `{}`\n", s.experiment, s.tier);
        let outcomes = |o: Outcome| s.records.iter().filter(|x| x.outcome == o).count();
        let _ = writeln!(
            r,
            "{} realisations: {} finished, {} jammed, {} timed out, {} failed. Folder: `{}`.\n",
            s.records.len(),
            outcomes(Outcome::Finished),
            outcomes(Outcome::Jammed),
            outcomes(Outcome::TimedOut),
            outcomes(Outcome::Failed),
            s.dir.strip_prefix(f.root).unwrap_or(&s.dir).display()
        );
        if s.reductions.is_empty() {
            let _ = writeln!(r, "No reductions: the paper's counts.\n");
        } else {
            let _ = writeln!(r, "Reductions of this tier from the paper's values:\n");
            for red in &s.reductions {
                let _ = writeln!(r, "- {red}");
            }
            r.push('\n');
        }
    }
}

/// The figures written, each under its title.
fn figure_links(r: &mut String, written: &[PathBuf]) {
    let fig = |name: &str| {
        written
            .iter()
            .any(|w| w.to_str() == Some(&format!("figures/{name}")))
    };
    for (name, title) in [
        (
            "fig3_discharge.svg",
            "Fig. 3: discharged volume against time (D = 5.5 d)",
        ),
        (
            "fig4_rates.svg",
            "Fig. 4: rate against angle, silo (dashed, open) and hopper (solid, filled)",
        ),
        (
            "fig5_beverloo.svg",
            "Fig. 5: rate against outlet size and δk(α)",
        ),
        ("fig6_profiles.svg", "Fig. 6: velocity profiles in L1"),
        (
            "fig7_centre_edge.svg",
            "Fig. 7: velocities at x = 0 and x = D/2 against α",
        ),
        (
            "fig8_equivalent_openings.svg",
            "Fig. 8: equal effective openings, D = 6 d at 45° against D = 6.5 d at 0° (the caption's pair; inset: discharged volume)",
        ),
        (
            "fig8_text_pair.svg",
            "Fig. 8 for the text's pair: D = 5.5 d at 45° against D = 6 d at 0°",
        ),
    ] {
        if fig(name) {
            let _ = writeln!(r, "### {title}\n\n![{title}](figures/{name})\n");
        }
    }
}

/// W per system with its SE and 95% interval, and the pooled scatter per run.
fn rates_section(r: &mut String, f: &Findings) {
    // Rates table.
    let _ = writeln!(r, "## Rates per system\n");
    let _ = writeln!(
        r,
        "SE is the standard error of the mean from the scatter between realisations pooled \
         over the systems of each run (two or three realisations cannot estimate their own; \
         the scatter is relative, a near-constant fraction of W): SE = W̄ s_p / √n. The 95% \
         interval is W̄ ± t(0.975, df) SE with the run's degrees of freedom. Coverage of these \
         intervals at their nominal rates is checked on synthetic data (`tests/statistics.rs`).\n"
    );
    let mut pooled: Vec<(String, Real, usize)> = vec![];
    for (e, s) in &f.rates {
        if !pooled.iter().any(|p| &p.0 == e) {
            pooled.push((e.clone(), s.rel_sd, s.df));
        }
    }
    for (e, sd, df) in &pooled {
        let _ = writeln!(r, "- {e}: s_p = {:.1}% of W, df = {df}", 100.0 * sd);
    }
    let _ = writeln!(
        r,
        "\n| run | container | D (d) | α (°) | runs | jammed | W (m³/s) | SE | 95% interval |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for (e, s) in &f.rates {
        let ci = s.ci(0.95);
        let _ = writeln!(
            r,
            "| {e} | {} | {} | {} | {} | {} | {} | {} | {} |",
            container_name(s.system.container),
            s.system.outlet_d,
            s.system.angle_deg,
            s.realisations,
            s.jammed,
            fmt_e(s.mean),
            fmt_e(s.se),
            if ci.is_finite() {
                format!("{} – {}", fmt_e(s.mean - ci), fmt_e(s.mean + ci))
            } else {
                "—".into()
            }
        );
    }
}

/// The Beverloo fits: common C̃, free C̃ per angle, k and δk, and how the errors are made.
fn beverloo_section(r: &mut String, f: &Findings) {
    // Beverloo.
    let _ = writeln!(
        r,
        "\n## Beverloo fit (every outlet size of the Figs. 4–5 scene)\n\nFitted on the \
         per-system means over the runs of that scene ({}: the same grains, end count, \
         width, thresholds and time step), each realisation once, so that an angle gets every \
         size any of them ran (D = 5.5 d from Figs. 3 and 6–8).\n",
        f.fit_runs.join(", ")
    );
    for (name, b) in [("silo", &f.silo), ("hopper", &f.hopper)] {
        match &b.error {
            Some(e) => {
                let _ = writeln!(r, "- {name}: no fit: {e}");
            }
            None => {
                if !b.skipped.is_empty() {
                    let _ = writeln!(
                        r,
                        "- {name}: left out (rates at fewer than 3 outlet sizes): {}",
                        b.skipped
                            .iter()
                            .map(|(a, d)| format!("α = {a}°: {d:?} d"))
                            .collect::<Vec<_>>()
                            .join("; ")
                    );
                }
                let _ = writeln!(
                    r,
                    "- {name}: common C̃ = {} ± {} m; free fit per angle (α: C̃, 95% interval): \
                     {}; with the common C̃ (α: k, δk): {}",
                    fmt_e(b.c_common.0),
                    fmt_e(b.c_common.1),
                    b.angles
                        .iter()
                        .enumerate()
                        .map(|(i, a)| {
                            let h = if b.df == 0 {
                                Real::NAN
                            } else {
                                crate::analysis::stats::t_quantile(0.975, b.df as Real) * b.c[i].1
                            };
                            format!(
                                "{a}°: {} ({} – {})",
                                fmt_e(b.c[i].0),
                                fmt_e(b.c[i].0 - h),
                                fmt_e(b.c[i].0 + h)
                            )
                        })
                        .collect::<Vec<_>>()
                        .join("; "),
                    b.angles
                        .iter()
                        .enumerate()
                        .map(|(i, a)| format!(
                            "{a}°: {} ± {}, {}",
                            fmt_f(b.k[i].0, 2),
                            fmt_f(b.k[i].1, 2),
                            match b.dk.get(i) {
                                // δk(0) = k(0) − k(0): zero by definition, not a measurement.
                                Some(_) if *a == 0.0 => "0 by definition".to_string(),
                                Some(dk) => format!("{} ± {}", fmt_f(dk.0, 2), fmt_f(dk.1, 2)),
                                None => "—".into(),
                            }
                        ))
                        .collect::<Vec<_>>()
                        .join("; ")
                );
            }
        }
    }
    let _ = writeln!(
        r,
        "\nErrors: standard deviation over {BOOTSTRAP} draws of a parametric bootstrap (seed \
         {BOOTSTRAP_SEED}): each system's mean W drawn again from a normal distribution with the \
         pooled scatter of those runs (SE = W̄ s_p / √n, above) and every fit repeated; a 95% \
         interval is ± t(0.975, df) times the error, df = {} (silo), {} (hopper); coverage \
         checked on synthetic data (`tests/statistics.rs`). Fits are unweighted least squares on \
         the per-system means. δk(α) = k(0) − k(α), the widening of the effective opening \
         D − k d: SPEC §7 writes k(α) − k(0), but the paper's δk is positive with D_eff = D + δk \
         d, which is this sign.\n",
        f.silo.df, f.hopper.df
    );
}

/// The paper's findings beside ours: one row per finding, each a test with its verdict
/// ([`super::findings`]).
fn findings_section(r: &mut String, rows: &[Row], profile_notes: &str) {
    let _ = writeln!(r, "## The paper's findings beside ours\n");
    let _ = writeln!(r, "{}", super::findings::table(rows));
    if !profile_notes.is_empty() {
        let _ = writeln!(r, "{profile_notes}");
    }
}

/// Every row of the findings table, in its order.
fn finding_rows(f: &Findings) -> Vec<Row> {
    use super::findings::{beverloo_rows, rate_rows, RateModel};
    let mut rows = beverloo_rows(&f.silo);
    let model = RateModel::of(&f.scene_rates, &f.silo);
    rows.extend(rate_rows(
        &f.scene_rates,
        &f.fit_runs.join(", "),
        model.as_ref(),
    ));
    rows.push(jam_report(&f.scene).0);
    rows.extend(f.profile_rows.iter().cloned());
    rows
}

/// How many realisations this tier needs: for each finding for which the paper gives
/// an effect size, the power at this tier's design and the n per system for 80%.
fn power_section(r: &mut String, f: &Findings, rows: &[Row]) {
    use super::findings::{dk_power, larger_test, rise_ratios, Power, RateModel, PAPER_DK};
    use super::stats::FAMILY_ALPHA;
    let Some(m) = RateModel::of(&f.scene_rates, &f.silo) else {
        return;
    };
    let family = rows.iter().filter(|x| x.evidence.is_some()).count().max(1);
    let strict = FAMILY_ALPHA / family as Real;
    let b = &f.silo;
    let mut ns: Vec<usize> = m
        .design
        .iter()
        .filter(|x| x.0.container == Container::Silo)
        .map(|x| x.1)
        .collect();
    ns.sort_unstable();
    let n_now = ns.get(ns.len() / 2).copied().unwrap_or(0) as Real;
    let _ = writeln!(r, "## Power of this tier\n");
    let _ = writeln!(
        r,
        "What the tier's realisations per system were chosen for: each finding for which the paper gives an effect size, the probability of a *reproduced* verdict if the paper's effect were true, at the row's own 5% and with its test for the claim at 5%/{family} (what Holm asks of a row of the {family}-row family when no other row rejects: a lower bound on the power in the findings table), and the n per system that gives 80%. For the steps in W, by simulation of the test as the findings table runs it ({} seeded draws, seed {}): every system of the scene ({} systems, {} silo ones with a median of {} runs each) drawn again with its own runs and the measured scatter (s_p = {}% of W per realisation, df = {}), pooled as the analysis pools, the row's test applied; the paper's W from its δk(45°) = 0.5 d and δk(70°) = 0.9 d through Beverloo's law with our k(0) = {} (W ∝ (D − k d)^1.5); n for 80% with every system at n. For δk, the normal approximation of its interval test (the bootstrap fit is too slow to simulate). The findings table's power column gives the same numbers.\n",
        super::findings::POWER_DRAWS,
        super::findings::POWER_SEED,
        m.design.len(),
        ns.len(),
        n_now,
        fmt_f(100.0 * m.sp, 1),
        m.df,
        fmt_f(m.k0, 2)
    );
    let _ = writeln!(
        r,
        "| finding | paper's effect | power (5% / 5%/{family}) | n per system for 80% at 5% (5%/{family}) |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- |");
    for (a, paper) in PAPER_DK {
        let Some(e) = b
            .angles
            .iter()
            .position(|&x| x == a)
            .map(|i| b.dk[i].1)
            .filter(|e| e.is_finite() && *e > 0.0 && b.df > 0)
        else {
            continue;
        };
        let power = |n: Real, alpha: Real| {
            dk_power(
                e * (n_now / n).sqrt(),
                paper,
                b.df as Real,
                alpha,
                FAMILY_ALPHA,
            )
        };
        let n80 = |alpha: Real| {
            (1..=400)
                .find(|&n| power(n as Real, alpha) >= 0.8)
                .map_or("> 400".into(), |n| n.to_string())
        };
        let _ = writeln!(
            r,
            "| δk({a}°), silo: interval contains {paper} and excludes 0 | {paper} d | {}% / {}% | {} ({}; errors scaled as 1/√n from the median {n_now}) |",
            fmt_f(100.0 * power(n_now, FAMILY_ALPHA), 0),
            fmt_f(100.0 * power(n_now, strict), 0),
            n80(FAMILY_ALPHA),
            n80(strict)
        );
    }
    let test = larger_test(Container::Silo);
    let (ratios, _) = rise_ratios(&f.scene_rates, Container::Silo);
    if ratios.len() >= 2 && ratios.iter().all(|x| x.1 == 70.0) {
        let outlets: Vec<Real> = ratios.iter().map(|x| x.0).collect();
        // The same draws as the findings table's row.
        let sim = rows
            .iter()
            .find(|x| x.finding == "the relative rise is larger for smaller D, silo")
            .map(|x| x.power.clone())
            .unwrap_or_else(|| {
                Power::Draws(m.simulate(
                    &test,
                    None,
                    super::findings::POWER_DRAWS,
                    super::findings::POWER_SEED,
                ))
            });
        let n80 = m
            .n_for_80(&test, FAMILY_ALPHA)
            .map_or("> 400".into(), |n| n.to_string());
        let _ = writeln!(
            r,
            "| the relative rise is larger for smaller D, silo: W(70°)/W(0) falls at each step in D = {} d | {} | {}% / {}% (the product of the steps' powers, as if they were independent: {}% at 5%) | {} (simulated at 5% only) |",
            outlets.iter().map(|o| o.to_string()).collect::<Vec<_>>().join(", "),
            outlets
                .windows(2)
                .map(|p| format!(
                    "{} − {} = {}",
                    fmt_f(m.ratio(p[0]), 3),
                    fmt_f(m.ratio(p[1]), 3),
                    fmt_f(m.ratio(p[0]) - m.ratio(p[1]), 3)
                ))
                .collect::<Vec<_>>()
                .join("; "),
            fmt_f(100.0 * sim.at(FAMILY_ALPHA).unwrap_or(Real::NAN), 0),
            fmt_f(100.0 * sim.at(strict).unwrap_or(Real::NAN), 0),
            fmt_f(100.0 * m.larger_formula(&outlets, n_now), 0),
            n80
        );
    }
    let _ = writeln!(
        r,
        "\nNot in the table: the monotonic rise when its steps run over angles where the paper gives no δk (the power column says so), the hopper's findings (the paper gives no effect size for the hopper's steps), the jam fraction (not testable in this tier: see Jams), the minimum near 30° (the paper gives no depth) and equal openings (an equivalence margin of ±5%, not an effect: its power is the chance that the 90% interval falls inside the margin if the profiles above 4 d are equal, which needs their between-realisation error well under 3%). Each tier's realisations per system are in its manifest (`experiments/*.ron`, the tier's `realisations`).\n"
    );
}

/// The jam finding and the Jams section from the same numbers: the runs of the Figs.
/// 4–5 scene only (a scene's jams are its own), the fraction per outlet, the hazard
/// along the discharge and its tests against a constant rate, and why this tier cannot
/// test the paper's fraction of 5000-grain discharges.
fn jam_report(scene: &[Record]) -> (Row, String) {
    use super::jams::discharged;
    use super::jams::{clopper_pearson, Hazard, PAPER_FRACTION, PAPER_GRAINS, STARTUP_GRAINS};
    use super::{fmt_p, p_is, per_10k};
    let done: Vec<&Record> = scene
        .iter()
        .filter(|r| matches!(r.outcome, Outcome::Finished | Outcome::Jammed))
        .collect();
    let small: Vec<&Record> = done.iter().copied().filter(|r| r.outlet_d <= 6.0).collect();
    let h = Hazard::of(small.iter().copied());
    let jammed = |v: &[&Record]| v.iter().filter(|r| r.outcome == Outcome::Jammed).count() as u64;
    let (k, n) = (jammed(&small), small.len() as u64);
    let (lo, hi) = clopper_pearson(k, n.max(1), 0.95);
    let mut lengths: Vec<u32> = done
        .iter()
        .filter(|r| r.outcome == Outcome::Finished)
        .map(|r| discharged(r))
        .collect();
    lengths.sort_unstable();
    let length = lengths.get(lengths.len() / 2).copied().unwrap_or(0);
    let latest = small
        .iter()
        .filter(|r| r.outcome == Outcome::Jammed)
        .map(|r| discharged(r))
        .max()
        .unwrap_or(0);
    let changes = h.changes();
    let hazard_words = format!(
        "the rate per grain {} along the discharge (start-up/later likelihood ratio {}, \
         Weibull k = {} [{}, {}] against k = 1, {}; both tests together, Bonferroni: {})",
        if changes < 0.05 {
            "is not constant: it falls"
        } else {
            "is not shown to change"
        },
        p_is(h.piecewise_test.1),
        fmt_f(h.shape.0, 2),
        fmt_f(h.shape.1, 2),
        fmt_f(h.shape.2, 2),
        p_is(h.weibull_test.1),
        p_is(changes)
    );
    let why = format!(
        "its discharges are {length} grains (median), the paper's \
         {PAPER_GRAINS:.0}, so its fraction needs a model of the hazard over 10 times \
         further than observed, and {hazard_words}; the paper's scene is compared directly \
         in the scale study (`results/scale/REPORT.md`, Jams)"
    );
    let row = Row {
        finding: "jam fraction, D ≤ 6 d".into(),
        paper: format!(
            "≈ {:.0}% of {PAPER_GRAINS:.0}-grain discharges",
            PAPER_FRACTION * 100.0
        ),
        ours: format!(
            "{k} of {n} discharges of ≈ {length} grains jammed ({}%, {} – {}%); the last at \
             {latest} grains",
            fmt_f(100.0 * k as Real / n.max(1) as Real, 0),
            fmt_f(100.0 * lo, 0),
            fmt_f(100.0 * hi, 0)
        ),
        test: "the paper's fraction, of discharges of the paper's length".into(),
        power: super::findings::Power::Text("—".into()),
        evidence: None,
        why: why.clone(),
    };
    let mut r = String::new();
    if done.is_empty() {
        return (row, r);
    }
    let _ = writeln!(r, "\n## Jams against outlet size\n");
    let _ = writeln!(
        r,
        "Every finished or jammed realisation of the Figs. 4–5 scene's runs (600 grains \
         and their end count; the speed–accuracy runs are another scene, with their own \
         section), variants left out, each realisation once. Fractions with Clopper–Pearson \
         95% intervals; start-up jams are those before {STARTUP_GRAINS} grains had left. \
         The hazard (`analysis::jams::Hazard`) is the rate per grain at risk: constant \
         (Garwood 95%), split at {STARTUP_GRAINS} grains (λ₁ before, λ₂ after), and \
         Weibull of shape k (k < 1: a rate that falls along the discharge; 95% \
         profile-likelihood interval), each tested against the constant rate by \
         likelihood ratio (χ², 1 df). Per outlet, so that a mixture of outlets with \
         different rates does not make a falling hazard by itself.\n"
    );
    let _ = writeln!(
        r,
        "| D (d) | realisations | jammed | fraction | start-up / later jams | grains at risk | λ (per 10⁴ grains) | λ₁ / λ₂ (per 10⁴ grains) | LR p | Weibull k | LR p |"
    );
    let _ = writeln!(
        r,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for d in distinct(done.iter().map(|r| r.outlet_d)) {
        let mine: Vec<&Record> = done.iter().copied().filter(|r| r.outlet_d == d).collect();
        let hd = Hazard::of(mine.iter().copied());
        let j = jammed(&mine);
        let (lo, hi) = clopper_pearson(j, mine.len() as u64, 0.95);
        let _ = writeln!(
            r,
            "| {d} | {} | {j} | {}% [{}, {}] | {} / {} | {} | {} | {} / {} | {} | {} | {} |",
            mine.len(),
            fmt_f(100.0 * j as Real / mine.len() as Real, 0),
            fmt_f(100.0 * lo, 0),
            fmt_f(100.0 * hi, 0),
            hd.startup.0,
            hd.later.0,
            fmt_f(hd.exposure, 0),
            per_10k(hd.constant),
            fmt_f(hd.startup.1 * 1e4, 1),
            fmt_f(hd.later.1 * 1e4, 2),
            fmt_p(hd.piecewise_test.1),
            fmt_f(hd.shape.0, 2),
            fmt_p(hd.weibull_test.1)
        );
    }
    let _ = writeln!(
        r,
        "\nFor D ≤ 6 d together: {k} jams in {n} realisations, {} grains at risk; constant \
         λ = {} per 10⁴ grains; λ₁ = {} over the first {STARTUP_GRAINS} grains ({} jams), \
         λ₂ = {} after ({} jams); the last jam came at {latest} grains of discharges of \
         {length}: {hazard_words}.\n",
        fmt_f(h.exposure, 0),
        per_10k(h.constant),
        per_10k((h.startup.1, h.startup.2, h.startup.3)),
        h.startup.0,
        per_10k((h.later.1, h.later.2, h.later.3)),
        h.later.0,
    );
    let _ = writeln!(
        r,
        "The paper's ≈ {:.0}% of {PAPER_GRAINS:.0}-grain discharges: **{}** in this tier: \
         {why}. No \
         prediction for {PAPER_GRAINS:.0} grains is made from these runs.",
        PAPER_FRACTION * 100.0,
        super::stats::Verdict::NotTestable.word()
    );
    (row, r)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One verdict in both places: the jam row of the findings table and the Jams
    /// section's conclusion come from one function and say the same.
    #[test]
    fn the_jam_row_and_section_agree() {
        let rec = |jammed: bool, out: u32, d: Real| -> Record {
            serde_json::from_value(serde_json::json!({
                "format": "t", "engine_version": "t", "spec_sha256": "t", "container": "silo",
                "outlet_d": d, "angle_deg": 0.0, "replica": 0, "seed": 0, "grains": 600,
                "grain_volume": 1.0, "end_count": 100, "dt": 1.0,
                "outcome": if jammed { "jammed" } else { "finished" },
                "error": null, "settling": null, "steps": 0, "grain_steps": 0,
                "discharge_time": 0.0, "remaining": [[0.0, 600], [1.0, 600 - out]],
                "rate": null, "profiles": null, "frames": 0, "frames_sha256": null,
                "final_state_hash": null, "trajectory": null
            }))
            .unwrap()
        };
        let mut scene: Vec<Record> = (0..60).map(|_| rec(false, 500, 5.0)).collect();
        scene.extend([4, 9, 12, 40, 150].map(|g| rec(true, g, 5.0)));
        scene.extend((0..30).map(|_| rec(false, 500, 7.0)));
        let (row, section) = jam_report(&scene);
        assert!(row.evidence.is_none());
        assert!(
            row.why.starts_with("its discharges are 500 grains"),
            "{}",
            row.why
        );
        assert!(section.contains(&row.why), "{section}");
        assert!(section.contains("**not testable**"));
        assert!(row.ours.starts_with("5 of 65 discharges"), "{}", row.ours);
        assert!(
            !section.contains("5000 grains:"),
            "no prediction for the paper's length"
        );
    }
}
