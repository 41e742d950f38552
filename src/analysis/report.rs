//! `silo analyse`: tables, figures and REPORT.md from the run folders under a results
//! folder, with a `SHA256SUMS` over everything it writes.

use super::beverloo::{analyse_container as beverloo, Beverloo, BOOTSTRAP, BOOTSTRAP_SEED};
use super::distinct;
use super::figures::{figure3, figure4, figure5, figures678, find};
use super::profiles::{average, Profile};
use super::{
    container_name, fmt_e, fmt_f, load_runs, system_rates, AnalysisError, RunSet, SystemRates,
};
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::{write_atomic, write_sums};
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
    /// The runs whose records entered the Beverloo fit.
    fit_runs: Vec<String>,
    /// The findings table's rows on the profiles: the 30° minimum, equal openings.
    profile_rows: String,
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
    let rates = rate_tables(&mut out, &sets)?;
    let fig45: Vec<SystemRates> = rates
        .iter()
        .filter(|(e, _)| e == "fig4_5_rates")
        .map(|(_, r)| r.clone())
        .collect();
    // Beverloo on every outlet size of the Figs. 4–5 run's scene (#15 item 2).
    let (fit_rates, fit_runs) = same_scene_rates(&sets, "fig4_5_rates");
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

/// `tables/rates.csv` (every run set's systems) and `tables/jams.csv`; the rates, by
/// experiment.
fn rate_tables(
    out: &mut Outputs<'_>,
    sets: &[RunSet],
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
    let mut csv = String::from("outlet_d,realisations,jammed,grains_discharged\n");
    for (d, n, j, out) in jams_by_outlet(sets) {
        let _ = writeln!(csv, "{d},{n},{j},{out}");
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
) -> Result<(String, String), AnalysisError> {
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
/// per outlet with 4 or more angles around 30°, and each pair of equal effective
/// openings the paper names.
fn profile_rows(profiles: &[Profile], d: Real) -> String {
    use super::profiles::{equal_openings, fitted_minimum, MINIMUM_DRAWS, PROFILE_MARGIN};
    let mut rows = String::new();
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
        let _ = writeln!(
            rows,
            "| minimum of v_z(x = 0) in L1 near α ≈ 30°, D = {o} d | yes (Fig. 7a) | lowest at {}° ({} – {}); {}% of draws curve upward; {} angles | weighted quadratic in α, parametric bootstrap ({MINIMUM_DRAWS} draws, t errors with {} df); inside [15°, 45°] and ≥ 95% upward | — (the paper gives no depth) | {} |",
            fmt_f(m.at, 0),
            fmt_f(m.interval.0, 0),
            fmt_f(m.interval.1, 0),
            fmt_f(100.0 * m.upward, 0),
            m.angles,
            df,
            m.verdict.word()
        );
    }
    if tested == 0 {
        let _ = writeln!(
            rows,
            "| minimum of v_z(x = 0) in L1 near α ≈ 30° | yes (Fig. 7a) | — | — | — | not testable: needs 4 or more angles around 30° with errors (2 or more realisations each) |"
        );
    }
    for (d1, d2) in super::figures::EQUAL_PAIRS {
        let claim = format!(
            "equal effective openings (D = {d1} d, 45°) and ({d2} d, 0°): differ inside x < D/2 in L1, agree above 4 d"
        );
        let (Some(p), Some(q)) = (find(profiles, d1, 45.0), find(profiles, d2, 0.0)) else {
            let _ = writeln!(
                rows,
                "| {claim} | yes | — | — | — | not testable: a system is not run in this tier |"
            );
            continue;
        };
        let Some(e) = equal_openings(p, q, d) else {
            continue;
        };
        let i95 = e.inside.half_width(0.95);
        let a90 = e.above.half_width(0.90);
        let _ = writeln!(
            rows,
            "| {claim} | yes (Fig. 8) | inside: Δv_z = {} m/s ({} – {}); above 4 d: {}% (90%: {} – {}) | inside: 95% interval excludes 0; above: two one-sided tests, margin ±{}% | — | {} |",
            fmt_f(e.inside.value, 4),
            fmt_f(e.inside.value - i95, 4),
            fmt_f(e.inside.value + i95, 4),
            fmt_f(100.0 * e.above.value, 1),
            fmt_f(100.0 * (e.above.value - a90), 1),
            fmt_f(100.0 * (e.above.value + a90), 1),
            fmt_f(100.0 * PROFILE_MARGIN, 0),
            e.verdict.word()
        );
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

/// Rates per system over every run (variants left out) in the same scene as `experiment`'s,
/// each realisation once (by system and seed), and the runs that entered.
fn same_scene_rates(sets: &[RunSet], experiment: &str) -> (Vec<SystemRates>, Vec<String>) {
    let Some(key) = sets
        .iter()
        .find(|s| s.experiment == experiment)
        .and_then(scene_key)
    else {
        return (vec![], vec![]);
    };
    let mut records: Vec<crate::runner::Record> = vec![];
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
    (system_rates(&records), runs)
}

fn report(f: &Findings, profile_notes: &str, written: &[PathBuf]) -> String {
    let mut r = String::new();
    header(&mut r, f);
    figure_links(&mut r, written);
    rates_section(&mut r, f);
    beverloo_section(&mut r, f);
    findings_section(&mut r, f, profile_notes);
    power_section(&mut r, f);
    r.push_str(&jams_section(f.sets));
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

/// The paper's findings beside ours: one row per finding, each a test with its verdict.
fn findings_section(r: &mut String, f: &Findings, profile_notes: &str) {
    // Claims, each as a test with its interval (pooled errors, t quantiles).
    let _ = writeln!(r, "## The paper's findings beside ours\n");
    let _ = writeln!(
        r,
        "Verdicts from a fixed set: *reproduced* (the interval supports the paper's claim), \
         *consistent* (the data do not contradict it, but cannot confirm it), *contradicted* \
         (the interval excludes it), *not testable* (and why). Steps and differences are \
         one-sided tests at 95% with the pooled errors (t quantile, the run's df); a value is \
         tested by its 95% interval; power is the probability of a *reproduced* verdict if \
         the paper's value were true, where the paper gives one.\n"
    );
    let _ = writeln!(
        r,
        "| finding | paper | ours (95% interval) | test | power | verdict |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- | --- | --- |");
    beverloo_findings(r, &f.silo);
    let fig45 = fig45_rates(f);
    rate_findings(r, &fig45, RateModel::of(f).as_ref());
    jam_finding(r, f);
    r.push_str(&f.profile_rows);
    if !profile_notes.is_empty() {
        let _ = writeln!(r, "\n{profile_notes}");
    }
}

/// The rates of the Figs. 4–5 run.
fn fig45_rates<'a>(f: &'a Findings) -> Vec<&'a SystemRates> {
    f.rates
        .iter()
        .filter(|(e, _)| e == "fig4_5_rates")
        .map(|(_, s)| s)
        .collect()
}

/// Standard normal distribution function.
fn phi(x: Real) -> Real {
    0.5 * (1.0 + libm::erf(x / std::f64::consts::SQRT_2))
}

/// The smallest n per system (≤ 400) at which `power(n)` reaches 80%.
fn n_for_80(power: impl Fn(Real) -> Real) -> String {
    (1..=400)
        .find(|&n| power(n as Real) >= 0.8)
        .map_or("> 400".into(), |n| n.to_string())
}

/// The probability that δk's 95% interval (error `e`, `df` degrees of freedom) contains
/// the paper's value and excludes 0 if the paper is right, v ~ N(paper, e): v in
/// [max(t e, paper − t e), paper + t e] (normal approximation).
fn dk_power(e: Real, paper: Real, df: Real) -> Real {
    let t = super::stats::t_quantile(0.975, df);
    (phi(t) - phi((t * e).max(paper - t * e) / e - paper / e)).max(0.0)
}

/// The paper's effects on W through Beverloo's law with our k(0) (W ∝ (D − k d)^1.5,
/// δk(45°) = 0.5 d, δk(70°) = 0.9 d), and the power of the one-sided steps that test
/// them at n realisations per system, from the measured scatter (normal
/// approximations; errors scale as 1/√n).
struct RateModel {
    /// Pooled relative scatter of one realisation's W, and its df.
    sp: Real,
    df: usize,
    /// The median of finished realisations per silo system.
    n_now: Real,
    k0: Real,
    /// Silo outlet sizes (d).
    outlets: Vec<Real>,
    /// Whether the silo's angles are exactly 0°, 45° and 70° (the steps whose effects
    /// the paper's δk give); the rise's power is only stated then.
    paper_steps: bool,
}

impl RateModel {
    fn of(f: &Findings) -> Option<RateModel> {
        let silo: Vec<&SystemRates> = fig45_rates(f)
            .into_iter()
            .filter(|s| s.system.container == Container::Silo && !s.rates.is_empty())
            .collect();
        let b = &f.silo;
        let k0 = b.angles.iter().position(|&a| a == 0.0).map(|i| b.k[i].0)?;
        let first = silo.first()?;
        if !(first.rel_sd.is_finite() && first.df > 0) {
            return None;
        }
        let mut ns: Vec<usize> = silo.iter().map(|s| s.rates.len()).collect();
        ns.sort_unstable();
        let outlets = distinct(silo.iter().map(|s| s.system.outlet_d));
        let angles = distinct(silo.iter().map(|s| s.system.angle_deg));
        if !(angles.contains(&0.0) && angles.contains(&70.0)) {
            return None;
        }
        Some(RateModel {
            paper_steps: angles == [0.0, 45.0, 70.0],
            sp: first.rel_sd,
            df: first.df,
            n_now: ns[ns.len() / 2] as Real,
            k0,
            outlets,
        })
    }
    fn w(&self, dd: Real, dk: Real) -> Real {
        (dd - self.k0 + dk).max(0.0).powf(1.5)
    }
    fn t95(&self) -> Real {
        super::stats::t_quantile(0.95, self.df as Real)
    }
    /// The relative steps 0° → 45° → 70° at every outlet.
    fn steps(&self) -> Vec<Real> {
        self.outlets
            .iter()
            .flat_map(|&dd| {
                [
                    self.w(dd, 0.5) / self.w(dd, 0.0) - 1.0,
                    self.w(dd, 0.9) / self.w(dd, 0.5) - 1.0,
                ]
            })
            .collect()
    }
    /// Every step up at 95% one-sided: the product of the steps' powers.
    fn rise(&self, n: Real) -> Real {
        self.steps()
            .iter()
            .map(|&e| phi(e / (self.sp * (2.0 / n).sqrt()) - self.t95()))
            .product()
    }
    /// W(70°)/W(0) at outlet `dd`.
    fn ratio(&self, dd: Real) -> Real {
        self.w(dd, 0.9) / self.w(dd, 0.0)
    }
    fn pairs(&self) -> Vec<(Real, Real)> {
        self.outlets.windows(2).map(|p| (p[0], p[1])).collect()
    }
    /// The ratio falling at each step in D, 95% one-sided each.
    fn larger(&self, n: Real) -> Real {
        self.pairs()
            .iter()
            .map(|&(a, c)| {
                let (ra, rc) = (self.ratio(a), self.ratio(c));
                let se = (ra * ra + rc * rc).sqrt() * self.sp * (2.0 / n).sqrt();
                phi((ra - rc) / se - self.t95())
            })
            .product()
    }
}

/// How many realisations this tier needs: for each finding with an effect size in the
/// paper, the power at this tier's n and the n per system for 80%.
fn power_section(r: &mut String, f: &Findings) {
    let Some(m) = RateModel::of(f) else {
        return;
    };
    let b = &f.silo;
    let n_now = m.n_now;
    let _ = writeln!(r, "## Power of this tier\n");
    let _ = writeln!(
        r,
        "What the tier's realisations per system were chosen for: each finding for which the paper gives an effect size, the probability of a *reproduced* verdict at this tier's n (the median of finished realisations per silo system of fig4_5_rates, {}) if the paper's effect were true, and the n per system that gives 80%. Normal approximations with the measured scatter (s_p = {}% of W per realisation, df = {}; errors scale as 1/√n); the paper's steps in W come from its δk(45°) = 0.5 d and δk(70°) = 0.9 d through Beverloo's law with our k(0) = {} (W ∝ (D − k d)^1.5). The findings table's power column gives the same numbers at this n.\n",
        n_now,
        fmt_f(100.0 * m.sp, 1),
        m.df,
        fmt_f(m.k0, 2)
    );
    let _ = writeln!(
        r,
        "| finding | paper's effect | power at n = {n_now} | n per system for 80% |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- |");
    for (a, paper) in [(45.0, 0.5), (70.0, 0.9)] {
        let Some(e) = b
            .angles
            .iter()
            .position(|&x| x == a)
            .map(|i| b.dk[i].1)
            .filter(|e| e.is_finite() && *e > 0.0 && b.df > 0)
        else {
            continue;
        };
        let power = |n: Real| dk_power(e * (n_now / n).sqrt(), paper, b.df as Real);
        let _ = writeln!(
            r,
            "| δk({a}°), silo: interval contains {paper} and excludes 0 | {paper} d | {}% | {} |",
            fmt_f(100.0 * power(n_now), 0),
            n_for_80(power)
        );
    }
    if m.paper_steps {
        let _ = writeln!(
            r,
            "| W rises with α, silo: every step 0° → 45° → 70° up at D = {} d | steps of {}% | {}% | {} |",
            m.outlets.iter().map(|o| o.to_string()).collect::<Vec<_>>().join(", "),
            m.steps().iter().map(|e| fmt_f(100.0 * e, 0)).collect::<Vec<_>>().join(", "),
            fmt_f(100.0 * m.rise(n_now), 0),
            n_for_80(|n| m.rise(n))
        );
    }
    if !m.pairs().is_empty() {
        let _ = writeln!(
            r,
            "| the relative rise is larger for smaller D, silo: W(70°)/W(0) falls at each step in D | {} | {}% | {} |",
            m.pairs()
                .iter()
                .map(|&(a, c)| format!(
                    "{} − {} = {}",
                    fmt_f(m.ratio(a), 3),
                    fmt_f(m.ratio(c), 3),
                    fmt_f(m.ratio(a) - m.ratio(c), 3)
                ))
                .collect::<Vec<_>>()
                .join("; "),
            fmt_f(100.0 * m.larger(n_now), 0),
            n_for_80(|n| m.larger(n))
        );
    }
    let _ = writeln!(
        r,
        "\nNot in the table: the hopper's findings and the jam fraction (the paper gives no effect size for the hopper's steps; its ≈ 25% of 5000-grain discharges is compared through the jam model, whose interval above is the measure), the minimum near 30° (the paper gives no depth) and equal openings (an equivalence margin of ±5%, not an effect: its power is the chance that the 90% interval falls inside the margin if the profiles above 4 d are equal, which needs their between-realisation error well under 3%). Each tier's realisations per system are in its manifest (`experiments/*.ron`, the tier's `realisations`).\n"
    );
}

/// C̃ against the paper's 1.32(1) "cm", δk(45°) and δk(70°) against ≈ 0.5 and 0.9 d.
fn beverloo_findings(r: &mut String, b: &Beverloo) {
    // C̃ in the paper's apparent units: W in mm³/s, D in mm, g in m/s² gives a number
    // the paper writes as 1.32(1) "cm" (W_mm / D_mm^1.5 = 10^4.5 W_m / D_m^1.5, then /10).
    let paper_units = 1e9 / 1e3f64.powf(1.5) / 10.0;
    let row = if b.error.is_none() && b.c_common.1.is_finite() && b.df > 0 {
        let (v, e) = (b.c_common.0 * paper_units, b.c_common.1 * paper_units);
        let (verdict, lo, hi) = super::stats::value(v, e, b.df, 1.32, Some(0.1));
        let (verdict, h) = (verdict.word(), 0.5 * (hi - lo));
        format!(
            "{} \"cm\" ({} – {}); {} m in SI | interval contains 1.32 and is within ±10% | — | {verdict}",
            fmt_f(v, 3),
            fmt_f(v - h, 2),
            fmt_f(v + h, 2),
            fmt_e(b.c_common.0)
        )
    } else {
        "no fit | — | — | not testable: no Beverloo fit in this tier".into()
    };
    let _ = writeln!(
        r,
        "| common C̃ | 1.32(1) \"cm\" (units read as W in mm³/s, D in mm, g in m/s²) | {row} |"
    );
    for (a, paper) in [(45.0, 0.5), (70.0, 0.9)] {
        let ours = b
            .angles
            .iter()
            .position(|&x| x == a)
            .and_then(|i| b.dk.get(i).copied());
        let row = match ours {
            Some((v, e)) if e.is_finite() && e > 0.0 && b.df > 0 => {
                let (verdict, lo, hi) = super::stats::value(v, e, b.df, paper, None);
                // Reproduced needs the interval to contain the paper's value and to
                // exclude 0: its probability if the paper is right.
                let power = dk_power(e, paper, b.df as Real);
                format!(
                    "{} d ({} – {}) | interval contains {paper} and excludes 0 | {}% | {}",
                    fmt_f(v, 2),
                    fmt_f(lo, 2),
                    fmt_f(hi, 2),
                    fmt_f(100.0 * power, 0),
                    verdict.word()
                )
            }
            _ => "— | — | — | not testable: no Beverloo fit with an error in this tier".into(),
        };
        let _ = writeln!(r, "| δk({a}°), silo | ≈ {paper} d | {row} |");
    }
}

/// The findings on W: monotone in α, hopper above silo beyond 50°, the relative rise
/// larger for smaller D; each a set of one-sided steps.
fn rate_findings(r: &mut String, fig45: &[&SystemRates], model: Option<&RateModel>) {
    let power = |c: Container, p: &dyn Fn(&RateModel) -> Real| match model {
        Some(m) if c == Container::Silo => format!("{}%", fmt_f(100.0 * p(m), 0)),
        _ => "—".to_string(),
    };
    let tq = |p: Real, df: usize| super::stats::t_quantile(p, df as Real);
    use super::stats::{all_up, step};
    let claim = |steps: &[Option<i8>]| -> String {
        match all_up(steps) {
            super::stats::Verdict::NotTestable => {
                "not testable: fewer than two systems with errors to compare".into()
            }
            v => v.word().into(),
        }
    };
    for c in [Container::Silo, Container::Hopper] {
        let mut steps = vec![];
        let mut parts = vec![];
        let outlets = distinct(
            fig45
                .iter()
                .filter(|s| s.system.container == c)
                .map(|s| s.system.outlet_d),
        );
        for o in &outlets {
            let ws: Vec<&&SystemRates> = fig45
                .iter()
                .filter(|s| {
                    s.system.container == c && s.system.outlet_d == *o && !s.rates.is_empty()
                })
                .collect();
            for w in ws.windows(2) {
                let st = step(w[1].mean - w[0].mean, w[1].se.hypot(w[0].se), w[0].df);
                parts.push(format!(
                    "D = {o}: {}°→{}° {}",
                    w[0].system.angle_deg,
                    w[1].system.angle_deg,
                    match st {
                        Some(1) => "up",
                        Some(-1) => "down",
                        Some(_) => "unclear",
                        None => "no error",
                    }
                ));
                steps.push(st);
            }
        }
        let _ =
            writeln!(
            r,
            "| W rises monotonically with α, {} | yes | {} | each step up, one-sided | {} | {} |",
            container_name(c),
            if parts.is_empty() { "—".into() } else { parts.join("; ") },
            match model {
                Some(m) if m.paper_steps => power(c, &|m| m.rise(m.n_now)),
                _ => "—".into(),
            },
            claim(&steps)
        );
    }
    // Hopper above silo for α > 50°.
    let mut steps = vec![];
    let mut parts = vec![];
    for s in fig45.iter().filter(|s| {
        s.system.container == Container::Hopper && s.system.angle_deg > 50.0 && !s.rates.is_empty()
    }) {
        if let Some(t) = fig45.iter().find(|t| {
            t.system.container == Container::Silo
                && t.system.outlet_d == s.system.outlet_d
                && t.system.angle_deg == s.system.angle_deg
                && !t.rates.is_empty()
        }) {
            steps.push(step(s.mean - t.mean, s.se.hypot(t.se), s.df));
            parts.push(format!(
                "D = {}, {}°: hopper/silo = {}",
                s.system.outlet_d,
                s.system.angle_deg,
                fmt_f(s.mean / t.mean, 2)
            ));
        }
    }
    let _ = writeln!(
        r,
        "| for α > 50° the hopper's W exceeds the bevelled silo's | yes | {} | hopper − silo > 0, one-sided, each D | — | {} |",
        if parts.is_empty() { "—".into() } else { parts.join("; ") },
        claim(&steps)
    );
    // Relative rise larger for smaller D: the difference of the ratios, step by step.
    for c in [Container::Silo, Container::Hopper] {
        let mut rise = vec![];
        let outlets = distinct(
            fig45
                .iter()
                .filter(|s| s.system.container == c)
                .map(|s| s.system.outlet_d),
        );
        for o in outlets {
            let w = |a: Real| {
                fig45.iter().find(|s| {
                    s.system.container == c
                        && s.system.outlet_d == o
                        && s.system.angle_deg == a
                        && !s.rates.is_empty()
                })
            };
            let top = fig45
                .iter()
                .filter(|s| s.system.container == c && s.system.outlet_d == o)
                .map(|s| s.system.angle_deg)
                .fold(0.0, Real::max);
            if let (Some(w0), Some(w1)) = (w(0.0), w(top)) {
                if top > 0.0 {
                    let ratio = w1.mean / w0.mean;
                    let se = ratio * (w1.se / w1.mean).hypot(w0.se / w0.mean);
                    rise.push((o, top, ratio, se, w0.df));
                }
            }
        }
        let steps: Vec<Option<i8>> = rise
            .windows(2)
            .map(|x| step(x[0].2 - x[1].2, x[0].3.hypot(x[1].3), x[0].4))
            .collect();
        let ours = rise
            .iter()
            .map(|x| {
                let h = tq(0.975, x.4) * x.3;
                format!(
                    "D = {}: W({}°)/W(0) = {} ({} – {})",
                    x.0,
                    x.1,
                    fmt_f(x.2, 3),
                    fmt_f(x.2 - h, 2),
                    fmt_f(x.2 + h, 2)
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
        let _ = writeln!(
            r,
            "| the relative rise is larger for smaller D, {} | yes | {} | ratio(smaller D) − ratio(larger D) > 0, one-sided, each step | {} | {} |",
            container_name(c),
            if ours.is_empty() { "—".into() } else { ours },
            power(c, &|m| m.larger(m.n_now)),
            claim(&steps)
        );
    }
}

/// The jam fraction for D ≤ 6 d predicted for the paper's discharge by the jam model.
fn jam_finding(r: &mut String, f: &Findings) {
    // Jam fractions.
    let mut by_d: Vec<(Real, usize, usize)> = vec![];
    for (_, s) in &f.rates {
        match by_d.iter_mut().find(|x| x.0 == s.system.outlet_d) {
            Some(x) => {
                x.1 += s.jammed;
                x.2 += s.realisations;
            }
            None => by_d.push((s.system.outlet_d, s.jammed, s.realisations)),
        }
    }
    by_d.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The jam model over D ≤ 6 d, predicted for the paper's discharge.
    let fit = crate::analysis::jams::JamFit::of(
        f.sets
            .iter()
            .flat_map(|s| &s.records)
            .filter(|rec| rec.variant.is_none() && rec.outlet_d <= 6.0),
    );
    let (p, lo, hi) = fit.predict(crate::analysis::jams::PAPER_GRAINS);
    let paper = crate::analysis::jams::PAPER_FRACTION;
    let verdict = if !(lo.is_finite() && hi.is_finite()) {
        crate::analysis::stats::Verdict::NotTestable
    } else if paper < lo || paper > hi {
        crate::analysis::stats::Verdict::Contradicted
    } else {
        // Inside an interval this wide: no power to confirm ≈ 25%.
        crate::analysis::stats::Verdict::Consistent
    };
    let _ = writeln!(
        r,
        "| jam fraction, D ≤ 6 d | ≈ 25% of 5000-grain discharges | {}% [{}, {}] predicted for \
         5000 grains by P = 1 − (1 − p₀)e^(−λN) fitted to {} runs ({}) | p₀ and λ by maximum \
         likelihood, exact intervals at 97.5% each | low: the interval spans {} points | {} |",
        fmt_f(p * 100.0, 0),
        fmt_f(lo * 100.0, 0),
        fmt_f(hi * 100.0, 0),
        fit.runs(),
        by_d.iter()
            .filter(|x| x.0 <= 6.0)
            .map(|x| format!("D = {}: {}/{} jammed", x.0, x.1, x.2))
            .collect::<Vec<_>>()
            .join(", "),
        fmt_f((hi - lo) * 100.0, 0),
        verdict.word()
    );
}

/// The paper's jams as a rate per grain discharged: about 25% of discharges of
/// 6000 − 1000 grains jammed for D ≤ 6 d, so λ = −ln(0.75)/5000 per grain.
pub const PAPER_JAMS_PER_GRAIN: Real = 5.753641449035618e-5;

/// Jams per outlet size (the manifests' own values, every run), and as a rate per grain
/// discharged, the one number that compares a small tier with the paper's: a jam is an
/// arch forming while grains pass, so the chance grows with the grains discharged.
pub(crate) fn jams_by_outlet(sets: &[RunSet]) -> Vec<(Real, usize, usize, u64)> {
    let mut by_d: Vec<(Real, usize, usize, u64)> = vec![];
    for rec in sets.iter().flat_map(|s| &s.records) {
        if rec.variant.is_some() || !matches!(rec.outcome, Outcome::Finished | Outcome::Jammed) {
            continue;
        }
        let out = match (rec.remaining.first(), rec.remaining.last()) {
            (Some(a), Some(b)) => a.1.saturating_sub(b.1) as u64,
            _ => 0,
        };
        let jam = (rec.outcome == Outcome::Jammed) as usize;
        match by_d.iter_mut().find(|x| x.0 == rec.outlet_d) {
            Some(x) => {
                x.1 += 1;
                x.2 += jam;
                x.3 += out;
            }
            None => by_d.push((rec.outlet_d, 1, jam, out)),
        }
    }
    by_d.sort_by(|a, b| a.0.total_cmp(&b.0));
    by_d
}

/// The jam model per outlet size ([`crate::analysis::jams`]): start-up probability p₀,
/// rate λ per grain and the predicted jam fraction of the paper's 5000-grain discharge.
fn jam_model_table(sets: &[RunSet]) -> String {
    use crate::analysis::jams::{JamFit, PAPER_FRACTION, PAPER_GRAINS, STARTUP_GRAINS};
    let mut r = String::new();
    let mut outlets: Vec<Real> = vec![];
    for rec in sets.iter().flat_map(|s| &s.records) {
        if rec.variant.is_none() && !outlets.contains(&rec.outlet_d) {
            outlets.push(rec.outlet_d);
        }
    }
    outlets.sort_by(|a, b| a.total_cmp(b));
    let _ = writeln!(
        r,
        "\nThe same runs fitted with P(jam) = 1 − (1 − p₀)·exp(−λN) \
         (`analysis::jams`: p₀ a start-up jam, before {STARTUP_GRAINS} grains have left; λ \
         per grain discharged after that; maximum likelihood, Clopper–Pearson and Garwood \
         intervals at 97.5% each, so the prediction from the pair holds at ≥ 95%), and the \
         jam fraction they predict for the paper's discharge of {PAPER_GRAINS} grains \
         against its ≈ {:.0}% for D ≤ 6 d:\n",
        PAPER_FRACTION * 100.0
    );
    let _ = writeln!(
        r,
        "| D (d) | runs | start-up jams | later jams | p₀ | λ (per 10⁴ grains) | P(jam), 5000 grains | grains exposed | paper |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for d in outlets {
        let fit = JamFit::of(
            sets.iter()
                .flat_map(|s| &s.records)
                .filter(|rec| rec.variant.is_none() && rec.outlet_d == d),
        );
        let (_, lo, hi) = fit.predict(PAPER_GRAINS);
        let paper = if d <= 6.0 {
            let verdict = if PAPER_FRACTION < lo || PAPER_FRACTION > hi {
                "outside our interval"
            } else {
                "inside our interval"
            };
            format!("≈ {:.0}%: {verdict}", PAPER_FRACTION * 100.0)
        } else {
            "no jams".into()
        };
        let _ = writeln!(
            r,
            "| {d} | {} | {} | {paper} |",
            fit.cells(PAPER_GRAINS),
            fit.exposure,
        );
    }
    r
}

fn jams_section(sets: &[RunSet]) -> String {
    let mut r = String::new();
    let by_d = jams_by_outlet(sets);
    if by_d.is_empty() {
        return r;
    }
    let _ = writeln!(r, "\n## Jams against outlet size\n");
    let _ = writeln!(
        r,
        "Every finished or jammed realisation of every run (variants left out). The paper saw \
         about 25% of its discharges of 5000 grains jam for D ≤ 6 d, that is \
         λ = −ln(0.75)/5000 = {} jams per 10⁴ grains discharged; a tier that discharges fewer \
         grains per realisation should see proportionally fewer. With no jam, the bound is \
         the 95% upper limit 3/N.\n",
        fmt_f(PAPER_JAMS_PER_GRAIN * 1e4, 2)
    );
    let _ = writeln!(
        r,
        "| D (d) | realisations | jammed | fraction | grains discharged | jams per 10⁴ grains |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- | --- | --- |");
    for &(d, n, j, out) in &by_d {
        let rate = if j == 0 {
            format!("< {} (95%)", fmt_f(3e4 / out.max(1) as Real, 2))
        } else {
            fmt_f(j as Real * 1e4 / out.max(1) as Real, 2)
        };
        let _ = writeln!(
            r,
            "| {d} | {n} | {j} | {}% | {out} | {rate} |",
            fmt_f(100.0 * j as Real / n as Real, 0)
        );
    }
    let (n, j, out) = by_d
        .iter()
        .filter(|x| x.0 <= 6.0)
        .fold((0, 0, 0), |a, x| (a.0 + x.1, a.1 + x.2, a.2 + x.3));
    r.push_str(&jam_model_table(sets));
    if n > 0 {
        let expected = PAPER_JAMS_PER_GRAIN * out as Real;
        // Poisson probability of seeing at most j jams when `expected` are due.
        let mut term = (-expected).exp();
        let mut cdf = term;
        for k in 1..=j {
            term *= expected / k as Real;
            cdf += term;
        }
        let _ = writeln!(
            r,
            "\nFor D ≤ 6 d: {j} jams in {n} realisations that discharged {out} grains; at the \
             paper's rate {} were due, and at most {j} has probability {}: {}.",
            fmt_f(expected, 1),
            fmt_f(cdf, 3),
            if cdf < 0.05 {
                "fewer jams than the paper's rate (p < 0.05)"
            } else if 1.0 - cdf + term < 0.05 {
                "more jams than the paper's rate (p < 0.05)"
            } else {
                "consistent with the paper's rate; this tier is too small to tell more"
            }
        );
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The power table's normal approximation for a one-sided step (RateModel::rise,
    /// ::larger) against a simulation of the test the findings table runs: two systems
    /// of n realisations with the pooled relative scatter, their SEs as
    /// `system_rates` sets them, `stats::step` at 95%.
    #[test]
    fn the_step_power_approximation_matches_a_simulation() {
        let (sp, df) = (0.041, 96usize);
        let t95 = crate::analysis::stats::t_quantile(0.95, df as Real);
        let mut rng = crate::rng::Stream::new(11);
        for (n, effect) in [(4usize, 0.06), (8, 0.05), (8, 0.10), (24, 0.03)] {
            let trials = 4000;
            let mut up = 0;
            for _ in 0..trials {
                let mean = |w: Real, rng: &mut crate::rng::Stream| {
                    (0..n).map(|_| w * (1.0 + sp * rng.normal())).sum::<Real>() / n as Real
                };
                let (a, b) = (mean(1.0, &mut rng), mean(1.0 + effect, &mut rng));
                let se = |w: Real| w * sp / (n as Real).sqrt();
                if crate::analysis::stats::step(b - a, se(a).hypot(se(b)), df) == Some(1) {
                    up += 1;
                }
            }
            let simulated = up as Real / trials as Real;
            let predicted = phi(effect / (sp * (2.0 / n as Real).sqrt()) - t95);
            // Binomial error of the simulation (≤ 0.008) plus the approximation's.
            assert!(
                (simulated - predicted).abs() < 0.03,
                "n = {n}, effect {effect}: simulated {simulated}, predicted {predicted}"
            );
        }
    }
}
