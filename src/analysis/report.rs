//! `silo analyse`: tables, figures and REPORT.md from the run folders under a results
//! folder, with a `SHA256SUMS` over everything it writes.

use super::beverloo::{fit, fit_k};
use super::profiles::{average, Profile};
use super::{load_runs, mean_se, system_rates, AnalysisError, RunSet, System, SystemRates};
use crate::geometry::Container;
use crate::math::Real;
use crate::plot::{render, Panel, Series};
use crate::record::{write_atomic, write_sums};
use rand::{Rng, SeedableRng};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const G: Real = 9.81;
/// Bootstrap resamples of the Beverloo fit.
pub const BOOTSTRAP: usize = 200;
/// Seed of the bootstrap.
pub const BOOTSTRAP_SEED: u64 = 2024;
/// Realisations averaged per velocity profile (SPEC §7).
pub const PROFILE_REALISATIONS: usize = 10;

/// The Beverloo analysis of one container.
#[derive(Clone, Debug, Default)]
pub struct Beverloo {
    /// Angles with a fit (degrees).
    pub angles: Vec<Real>,
    /// C̃ per angle (m) and its bootstrap error.
    pub c: Vec<(Real, Real)>,
    /// k per angle (d) from the free fit, and its error.
    pub k_free: Vec<(Real, Real)>,
    /// Common C̃ (m), the mean over angles, and its error.
    pub c_common: (Real, Real),
    /// k(α) refitted with the common C̃, and its error.
    pub k: Vec<(Real, Real)>,
    /// δk(α) = k(0) − k(α), the widening of the effective opening D − k d in grain
    /// diameters, and its error. SPEC §7 writes k(α) − k(0); the paper's δk is
    /// positive and its effective opening is D + δk d (δk(45°) ≈ 0.5 ⇔ "an opening
    /// 0.5 d wider"), which is this sign.
    pub dk: Vec<(Real, Real)>,
    /// Why there is no fit, if there is none.
    pub error: Option<String>,
}

struct Point {
    d: Real,
    rates: Vec<Real>,
}

/// One Beverloo estimate: free (C̃, k) per angle, the common C̃, k(α) with it.
type Estimate = (Vec<(Real, Real)>, Real, Vec<Real>);

/// Fits every angle with ≥ 3 sizes; errors by bootstrap over realisations.
pub fn beverloo(rates: &[SystemRates], container: Container, d: Real) -> Beverloo {
    let mut angles: Vec<Real> = rates
        .iter()
        .filter(|s| s.system.container == container && !s.rates.is_empty())
        .map(|s| s.system.angle_deg)
        .collect();
    angles.sort_by(|a, b| a.total_cmp(b));
    angles.dedup();
    let data: Vec<Vec<Point>> = angles
        .iter()
        .map(|&a| {
            rates
                .iter()
                .filter(|s| {
                    s.system.container == container
                        && s.system.angle_deg == a
                        && !s.rates.is_empty()
                })
                .map(|s| Point {
                    d: s.system.outlet_d * d,
                    rates: s.rates.clone(),
                })
                .collect()
        })
        .collect();
    // One estimate from per-system means (resampled or not).
    let estimate = |means: &[Vec<(Real, Real)>]| -> Result<Estimate, String> {
        let mut free = vec![];
        for (a, pts) in angles.iter().zip(means) {
            let f = fit(pts, d, G).map_err(|e| format!("{container:?} α = {a}°: {e}"))?;
            free.push((f.c, f.k));
        }
        let c_common = free.iter().map(|f| f.0).sum::<Real>() / free.len() as Real;
        let ks = means
            .iter()
            .map(|pts| fit_k(pts, c_common, d, G))
            .collect::<Result<Vec<_>, _>>()?;
        Ok((free, c_common, ks))
    };
    let means: Vec<Vec<(Real, Real)>> = data
        .iter()
        .map(|pts| pts.iter().map(|p| (p.d, mean_se(&p.rates).0)).collect())
        .collect();
    let (free, c_common, ks) = match angles.is_empty() {
        true => {
            return Beverloo {
                error: Some(format!("{container:?}: no rates")),
                ..Default::default()
            }
        }
        false => match estimate(&means) {
            Ok(e) => e,
            Err(e) => {
                return Beverloo {
                    error: Some(e),
                    ..Default::default()
                }
            }
        },
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
    let mut samples = vec![];
    for _ in 0..BOOTSTRAP {
        let resampled: Vec<Vec<(Real, Real)>> = data
            .iter()
            .map(|pts| {
                pts.iter()
                    .map(|p| {
                        let n = p.rates.len();
                        let m =
                            (0..n).map(|_| p.rates[rng.gen_range(0..n)]).sum::<Real>() / n as Real;
                        (p.d, m)
                    })
                    .collect()
            })
            .collect();
        if let Ok(e) = estimate(&resampled) {
            samples.push(e);
        }
    }
    let sd = |f: &dyn Fn(&Estimate) -> Real| {
        let v: Vec<Real> = samples.iter().map(f).collect();
        let (m, _) = mean_se(&v);
        if v.len() < 2 {
            return Real::NAN;
        }
        (v.iter().map(|x| (x - m) * (x - m)).sum::<Real>() / (v.len() - 1) as Real).sqrt()
    };
    let i0 = angles.iter().position(|&a| a == 0.0);
    let n = angles.len();
    Beverloo {
        angles: angles.clone(),
        c: (0..n).map(|i| (free[i].0, sd(&|s| s.0[i].0))).collect(),
        k_free: (0..n).map(|i| (free[i].1, sd(&|s| s.0[i].1))).collect(),
        c_common: (c_common, sd(&|s| s.1)),
        k: (0..n).map(|i| (ks[i], sd(&|s| s.2[i]))).collect(),
        dk: match i0 {
            Some(z) => (0..n)
                .map(|i| (ks[z] - ks[i], sd(&|s| s.2[z] - s.2[i])))
                .collect(),
            None => vec![],
        },
        error: None,
    }
}

fn fmt_e(x: Real) -> String {
    if x.is_finite() {
        format!("{x:.4e}")
    } else {
        "—".into()
    }
}

fn fmt_f(x: Real, p: usize) -> String {
    if x.is_finite() {
        format!("{x:.p$}")
    } else {
        "—".into()
    }
}

fn container_name(c: Container) -> &'static str {
    match c {
        Container::Silo => "silo",
        Container::Hopper => "hopper",
    }
}

/// Everything the analysis found, for the report.
struct Findings<'a> {
    root: &'a Path,
    sets: &'a [RunSet],
    rates: Vec<(String, SystemRates)>,
    silo: Beverloo,
    hopper: Beverloo,
    /// (ours, verdict) for the minimum of v_z(x = 0) near 30°.
    minimum: (String, String),
    /// (ours, verdict) for equal effective openings.
    equivalence: (String, String),
}

/// Runs the whole analysis on `root` (a folder holding run folders, e.g.
/// `results/quick`) and writes `figures/`, `tables/`, `REPORT.md` and `SHA256SUMS`.
/// Returns the files written, relative to `root`.
pub fn analyse(root: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    let sets = load_runs(root)?;
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |e| AnalysisError::Io(p, e)
    };
    for sub in ["figures", "tables"] {
        std::fs::create_dir_all(root.join(sub)).map_err(io(&root.join(sub)))?;
    }
    let mut written: Vec<PathBuf> = vec![];
    fn put(
        root: &Path,
        written: &mut Vec<PathBuf>,
        rel: &str,
        bytes: &[u8],
    ) -> Result<(), AnalysisError> {
        let p = root.join(rel);
        write_atomic(&p, bytes).map_err(|e| AnalysisError::Io(p.clone(), e))?;
        written.push(rel.into());
        Ok(())
    }
    let d = 1e-3;

    // Rates of every run set.
    let mut rates = vec![];
    let mut csv = String::from("experiment,tier,container,outlet_d,angle_deg,realisations,finished,jammed,other,jam_fraction,rate_mean_m3_s,rate_se_m3_s\n");
    for s in &sets {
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
    put(root, &mut written, "tables/rates.csv", csv.as_bytes())?;

    let rates_of = |exp: &str| -> Vec<SystemRates> {
        rates
            .iter()
            .filter(|(e, _)| e == exp)
            .map(|(_, r)| r.clone())
            .collect()
    };
    let fig45 = rates_of("fig4_5_rates");
    let silo = beverloo(&fig45, Container::Silo, d);
    let hopper = beverloo(&fig45, Container::Hopper, d);
    let mut csv = String::from("container,angle_deg,c_m,c_err_m,k_free_d,k_free_err_d,c_common_m,c_common_err_m,k_d,k_err_d,dk_d,dk_err_d\n");
    for (c, b) in [(Container::Silo, &silo), (Container::Hopper, &hopper)] {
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
    put(root, &mut written, "tables/beverloo.csv", csv.as_bytes())?;

    // Figure 3.
    if let Some(set) = sets.iter().find(|s| s.experiment == "fig3_discharge") {
        let svg = figure3(set).map_err(|e| AnalysisError::Format(root.join("figures"), e))?;
        put(
            root,
            &mut written,
            "figures/fig3_discharge.svg",
            svg.as_bytes(),
        )?;
    }
    if !fig45.is_empty() {
        let svg = figure4(&fig45).map_err(|e| AnalysisError::Format(root.join("figures"), e))?;
        put(root, &mut written, "figures/fig4_rates.svg", svg.as_bytes())?;
        let svg = figure5(&fig45, &silo, d)
            .map_err(|e| AnalysisError::Format(root.join("figures"), e))?;
        put(
            root,
            &mut written,
            "figures/fig5_beverloo.svg",
            svg.as_bytes(),
        )?;
    }
    let mut profile_notes = String::new();
    let mut minimum = ("—".to_string(), "not tested in this tier".to_string());
    let mut equivalence = ("—".to_string(), "not tested in this tier".to_string());
    if let Some(set) = sets.iter().find(|s| s.experiment == "fig6_8_profiles") {
        let profiles: Vec<Profile> = system_rates(&set.records)
            .iter()
            .filter_map(|r| average(&set.records, r.system, PROFILE_REALISATIONS))
            .collect();
        let mut csv = String::from(
            "container,outlet_d,angle_deg,realisations,slice_lo_d,slice_hi_d,x_d,vz_m_s,vx_m_s\n",
        );
        for p in &profiles {
            for s in 0..p.vz.len() {
                for b in 0..p.x.len() {
                    let _ = writeln!(
                        csv,
                        "{},{},{},{},{},{},{},{},{}",
                        container_name(p.system.container),
                        p.system.outlet_d,
                        p.system.angle_deg,
                        p.realisations,
                        p.slices[s] / d,
                        p.slices[s + 1] / d,
                        p.x[b] / d,
                        fmt_e(p.vz[s][b]),
                        fmt_e(p.vx[s][b])
                    );
                }
            }
        }
        put(root, &mut written, "tables/profiles.csv", csv.as_bytes())?;
        let (f6, f7, f8, notes) =
            figures678(&profiles, d).map_err(|e| AnalysisError::Format(root.join("figures"), e))?;
        minimum = minimum_near_30(&profiles);
        equivalence = equivalent_openings(&profiles, d);
        put(
            root,
            &mut written,
            "figures/fig6_profiles.svg",
            f6.as_bytes(),
        )?;
        put(
            root,
            &mut written,
            "figures/fig7_centre_edge.svg",
            f7.as_bytes(),
        )?;
        put(
            root,
            &mut written,
            "figures/fig8_equivalent_openings.svg",
            f8.as_bytes(),
        )?;
        profile_notes = notes;
    }

    let findings = Findings {
        root,
        sets: &sets,
        rates,
        silo,
        hopper,
        minimum,
        equivalence,
    };
    let report = report(&findings, &profile_notes, &written);
    put(root, &mut written, "REPORT.md", report.as_bytes())?;

    // SHA256SUMS over the analysis outputs and every run folder's SHA256SUMS.
    let mut files = written.clone();
    for s in &sets {
        if let Ok(rel) = s.dir.join("SHA256SUMS").strip_prefix(root) {
            if s.dir.join("SHA256SUMS").is_file() {
                files.push(rel.to_path_buf());
            }
        }
    }
    write_sums(root, &files).map_err(io(root))?;
    written.push("SHA256SUMS".into());
    Ok(written)
}

fn figure3(set: &RunSet) -> Result<String, String> {
    let mut panels = vec![];
    for (c, title) in [
        (Container::Silo, "(a) bevelled silo"),
        (Container::Hopper, "(b) hopper"),
    ] {
        let mut panel = Panel {
            title: format!("{title}, D = 5.5 d"),
            x_label: "t (s)".into(),
            y_label: "discharged volume V (cm³)".into(),
            ..Default::default()
        };
        for (k, r) in system_rates(&set.records)
            .iter()
            .filter(|r| r.system.container == c)
            .enumerate()
        {
            let recs: Vec<_> = set
                .records
                .iter()
                .filter(|x| System::of(x) == r.system && x.outcome == "finished")
                .collect();
            if recs.is_empty() {
                continue;
            }
            let len = recs.iter().map(|x| x.remaining.len()).max().unwrap_or(0);
            let mut pts = vec![];
            for j in 0..len {
                let vals: Vec<Real> = recs
                    .iter()
                    .filter(|x| j < x.remaining.len())
                    .map(|x| (x.remaining[0].1 - x.remaining[j].1) as Real * x.grain_volume * 1e6)
                    .collect();
                let t = recs
                    .iter()
                    .find(|x| j < x.remaining.len())
                    .map(|x| x.remaining[j].0)
                    .unwrap_or(0.0);
                let (m, se) = mean_se(&vals);
                let bar = if j % 10 == 0 { se } else { 0.0 };
                pts.push((t, m, bar));
            }
            panel.series.push(Series {
                label: format!("α = {}° ({} runs)", r.system.angle_deg, recs.len()),
                points: pts,
                colour: k,
                line: true,
                dashed: c == Container::Silo,
                markers: None,
            });
        }
        panels.push(panel);
    }
    render(&panels, 2, 560, 420)
}

fn figure4(rates: &[SystemRates]) -> Result<String, String> {
    let mut outlets: Vec<Real> = rates.iter().map(|r| r.system.outlet_d).collect();
    outlets.sort_by(|a, b| a.total_cmp(b));
    outlets.dedup();
    let mut a = Panel {
        title: "(a) rate against angle".into(),
        x_label: "α (degrees)".into(),
        y_label: "W (cm³/s)".into(),
        ..Default::default()
    };
    let mut b = Panel {
        title: "(b) normalised rate".into(),
        x_label: "α (degrees)".into(),
        y_label: "W(α) / W(0)".into(),
        ..Default::default()
    };
    for (k, &dd) in outlets.iter().enumerate() {
        for c in [Container::Silo, Container::Hopper] {
            let sys: Vec<&SystemRates> = rates
                .iter()
                .filter(|r| {
                    r.system.container == c && r.system.outlet_d == dd && !r.rates.is_empty()
                })
                .collect();
            if sys.is_empty() {
                continue;
            }
            let label = format!("{} D = {} d", container_name(c), dd);
            let silo = c == Container::Silo;
            a.series.push(Series {
                label: label.clone(),
                points: sys
                    .iter()
                    .map(|r| (r.system.angle_deg, r.mean * 1e6, r.se * 1e6))
                    .collect(),
                colour: k,
                line: true,
                dashed: silo,
                markers: Some(!silo),
            });
            if let Some(w0) = sys.iter().find(|r| r.system.angle_deg == 0.0) {
                b.series.push(Series {
                    label,
                    points: sys
                        .iter()
                        .map(|r| {
                            let q = r.mean / w0.mean;
                            let e =
                                q * ((r.se / r.mean).powi(2) + (w0.se / w0.mean).powi(2)).sqrt();
                            (
                                r.system.angle_deg,
                                q,
                                if r.system.angle_deg == 0.0 { 0.0 } else { e },
                            )
                        })
                        .collect(),
                    colour: k,
                    line: true,
                    dashed: silo,
                    markers: Some(!silo),
                });
            }
        }
    }
    render(&[a, b], 2, 560, 420)
}

fn figure5(rates: &[SystemRates], bev: &Beverloo, d: Real) -> Result<String, String> {
    let mut a = Panel {
        title: "(a) silo: W against D, Beverloo with the common C".into(),
        x_label: "D (d)".into(),
        y_label: "W (cm³/s)".into(),
        ..Default::default()
    };
    for (k, &ang) in bev.angles.iter().enumerate() {
        let sys: Vec<&SystemRates> = rates
            .iter()
            .filter(|r| {
                r.system.container == Container::Silo
                    && r.system.angle_deg == ang
                    && !r.rates.is_empty()
            })
            .collect();
        a.series.push(Series {
            label: format!("α = {ang}°, k = {:.2}", bev.k[k].0),
            points: sys
                .iter()
                .map(|r| (r.system.outlet_d, r.mean * 1e6, r.se * 1e6))
                .collect(),
            colour: k,
            line: false,
            dashed: false,
            markers: Some(false),
        });
        let (lo, hi) = sys.iter().fold((Real::MAX, Real::MIN), |(l, h), r| {
            (l.min(r.system.outlet_d), h.max(r.system.outlet_d))
        });
        let curve = (0..=40)
            .map(|i| {
                let x = lo + (hi - lo) * i as Real / 40.0;
                let e = ((x - bev.k[k].0) * d).max(0.0);
                (x, bev.c_common.0 * G.sqrt() * e * e.sqrt() * 1e6, 0.0)
            })
            .collect();
        a.series.push(Series {
            points: curve,
            colour: k,
            line: true,
            ..Default::default()
        });
    }
    let b = Panel {
        title: "(b) δk(α) = k(0) − k(α): the opening's widening".into(),
        x_label: "α (degrees)".into(),
        y_label: "δk (d)".into(),
        series: vec![Series {
            label: "silo, bootstrap errors".into(),
            points: bev
                .angles
                .iter()
                .zip(&bev.dk)
                .map(|(&x, &(v, e))| (x, v, e))
                .collect(),
            colour: 0,
            line: true,
            dashed: false,
            markers: Some(true),
        }],
        guides: vec![],
    };
    render(&[a, b], 2, 560, 420)
}

fn find(profiles: &[Profile], outlet: Real, angle: Real) -> Option<&Profile> {
    profiles
        .iter()
        .find(|p| p.system.outlet_d == outlet && p.system.angle_deg == angle)
}

fn profile_series(
    p: &Profile,
    slice: usize,
    vz: bool,
    colour: usize,
    label: String,
    dashed: bool,
    d: Real,
) -> Series {
    let v = if vz { &p.vz[slice] } else { &p.vx[slice] };
    Series {
        label,
        points: p
            .x
            .iter()
            .zip(v)
            .filter(|(x, _)| **x <= 10.0 * d)
            .map(|(&x, &y)| (x / d, y, 0.0))
            .collect(),
        colour,
        line: true,
        dashed,
        markers: Some(!dashed),
    }
}

/// The value of a profile at the bin containing |x| = `x`.
fn at(p: &Profile, slice: usize, vz: bool, x: Real) -> Real {
    let w = p.x.get(1).map_or(1.0, |x1| x1 - p.x[0]);
    let b = ((x / w).floor() as usize).min(p.x.len() - 1);
    if vz {
        p.vz[slice][b]
    } else {
        p.vx[slice][b]
    }
}

fn figures678(profiles: &[Profile], d: Real) -> Result<(String, String, String, String), String> {
    let mut outlets: Vec<Real> = profiles.iter().map(|p| p.system.outlet_d).collect();
    outlets.sort_by(|a, b| a.total_cmp(b));
    outlets.dedup();
    let mut angles: Vec<Real> = profiles.iter().map(|p| p.system.angle_deg).collect();
    angles.sort_by(|a, b| a.total_cmp(b));
    angles.dedup();
    let panel = |title: &str, y: &str| Panel {
        title: title.into(),
        x_label: "|x| (d)".into(),
        y_label: y.into(),
        ..Default::default()
    };
    // Fig. 6: (a, b) α = 0 for every D; (c, d) D = 5.5 d for every α; slice L1.
    let mut f6 = vec![
        panel("(a) α = 0, L1: mean |v_z|", "|v_z| (m/s)"),
        panel("(b) α = 0, L1: mean |v_x|", "|v_x| (m/s)"),
        panel("(c) D = 5.5 d, L1: mean |v_z|", "|v_z| (m/s)"),
        panel("(d) D = 5.5 d, L1: mean |v_x|", "|v_x| (m/s)"),
    ];
    for (k, &o) in outlets.iter().enumerate() {
        if let Some(p) = find(profiles, o, 0.0) {
            f6[0].series.push(profile_series(
                p,
                0,
                true,
                k,
                format!("D = {o} d"),
                false,
                d,
            ));
            f6[1].series.push(profile_series(
                p,
                0,
                false,
                k,
                format!("D = {o} d"),
                false,
                d,
            ));
            f6[0].guides.push((0.5 * o, k));
            f6[1].guides.push((0.5 * o, k));
        }
    }
    for (k, &a) in angles.iter().enumerate() {
        if let Some(p) = find(profiles, 5.5, a) {
            f6[2]
                .series
                .push(profile_series(p, 0, true, k, format!("α = {a}°"), false, d));
            f6[3].series.push(profile_series(
                p,
                0,
                false,
                k,
                format!("α = {a}°"),
                false,
                d,
            ));
        }
    }
    for p in &mut f6[2..] {
        p.guides = vec![(2.75, 0), (3.25, 7)];
    }
    // Fig. 7: v_z and v_x at x = 0 and x = D/2 against α, per D.
    let mut f7 = vec![
        Panel {
            title: "(a) |v_z| at x = 0, L1".into(),
            x_label: "α (degrees)".into(),
            y_label: "|v_z| (m/s)".into(),
            ..Default::default()
        },
        Panel {
            title: "(b) |v_z| at x = D/2, L1".into(),
            x_label: "α (degrees)".into(),
            y_label: "|v_z| (m/s)".into(),
            ..Default::default()
        },
        Panel {
            title: "(c) |v_x| at x = 0, L1".into(),
            x_label: "α (degrees)".into(),
            y_label: "|v_x| (m/s)".into(),
            ..Default::default()
        },
        Panel {
            title: "(d) |v_x| at x = D/2, L1".into(),
            x_label: "α (degrees)".into(),
            y_label: "|v_x| (m/s)".into(),
            ..Default::default()
        },
    ];
    for (k, &o) in outlets.iter().enumerate() {
        let ps: Vec<&Profile> = angles
            .iter()
            .filter_map(|&a| find(profiles, o, a))
            .collect();
        for (j, (vz, x)) in [
            (true, 0.0),
            (true, 0.5 * o * d),
            (false, 0.0),
            (false, 0.5 * o * d),
        ]
        .iter()
        .enumerate()
        {
            f7[j].series.push(Series {
                label: format!("D = {o} d"),
                points: ps
                    .iter()
                    .map(|p| (p.system.angle_deg, at(p, 0, *vz, *x), 0.0))
                    .collect(),
                colour: k,
                line: true,
                dashed: false,
                markers: Some(true),
            });
        }
    }
    // Fig. 8: equal effective openings: D = 5.5 d at 45° against D = 6 d at 0°.
    let mut f8 = vec![
        panel("(a) L1 (0-2 d): mean |v_z|", "|v_z| (m/s)"),
        panel("(b) L2 (2-4 d): mean |v_z|", "|v_z| (m/s)"),
        panel("(c) L1: mean |v_x|", "|v_x| (m/s)"),
        panel("(d) L2: mean |v_x|", "|v_x| (m/s)"),
    ];
    let trio = [
        (5.5, 0.0, 0, true),
        (6.0, 0.0, 5, true),
        (5.5, 45.0, 4, false),
    ];
    for &(o, a, c, dashed) in &trio {
        if let Some(p) = find(profiles, o, a) {
            for (j, (slice, vz)) in [(0, true), (1, true), (0, false), (1, false)]
                .iter()
                .enumerate()
            {
                f8[j].series.push(profile_series(
                    p,
                    *slice,
                    *vz,
                    c,
                    format!("D = {o} d, α = {a}°"),
                    dashed,
                    d,
                ));
            }
        }
    }
    for p in &mut f8 {
        p.guides = vec![(2.75, 0), (3.0, 5), (3.25, 4)];
    }
    // How far apart the equivalent openings are, per layer: mean |Δv_z| / mean v_z.
    let mut notes = String::new();
    if let (Some(p), Some(q)) = (find(profiles, 5.5, 45.0), find(profiles, 6.0, 0.0)) {
        let _ = writeln!(notes, "| layer | mean abs. difference of v_z, \\|x\\| < D/2 | same, \\|x\\| ≥ D/2 (to 10 d) |");
        let _ = writeln!(notes, "| --- | --- | --- |");
        for s in 0..p.vz.len() {
            let diff = |inner: bool| {
                let mut v = vec![];
                let mut m = vec![];
                for b in 0..p.x.len() {
                    let x = p.x[b];
                    if (x < 2.75 * d) == inner
                        && x <= 10.0 * d
                        && p.vz[s][b].is_finite()
                        && q.vz[s][b].is_finite()
                    {
                        v.push((p.vz[s][b] - q.vz[s][b]).abs());
                        m.push(0.5 * (p.vz[s][b] + q.vz[s][b]));
                    }
                }
                let (dv, _) = mean_se(&v);
                let (mv, _) = mean_se(&m);
                format!(
                    "{} m/s ({}% of the mean)",
                    fmt_f(dv, 4),
                    fmt_f(100.0 * dv / mv, 0)
                )
            };
            let _ = writeln!(
                notes,
                "| {}–{} d | {} | {} |",
                p.slices[s] / d,
                p.slices[s + 1] / d,
                diff(true),
                diff(false)
            );
        }
    }
    Ok((
        render(&f6, 2, 520, 380)?,
        render(&f7, 2, 520, 380)?,
        render(&f8, 2, 520, 380)?,
        notes,
    ))
}

/// Where v_z(x = 0) in L1 is smallest over α, per D; a minimum near 30° needs angles
/// on both sides of it.
fn minimum_near_30(profiles: &[Profile]) -> (String, String) {
    let mut outlets: Vec<Real> = profiles.iter().map(|p| p.system.outlet_d).collect();
    outlets.sort_by(|a, b| a.total_cmp(b));
    outlets.dedup();
    let mut parts = vec![];
    let mut tested = 0;
    let mut hits = 0;
    for o in outlets {
        let mut ps: Vec<&Profile> = profiles.iter().filter(|p| p.system.outlet_d == o).collect();
        ps.sort_by(|a, b| a.system.angle_deg.total_cmp(&b.system.angle_deg));
        let below = ps.iter().any(|p| p.system.angle_deg < 30.0);
        let above = ps.iter().any(|p| p.system.angle_deg > 30.0);
        if !(below && above && ps.len() >= 3) {
            continue;
        }
        tested += 1;
        let best = ps
            .iter()
            .min_by(|a, b| a.vz[0][0].total_cmp(&b.vz[0][0]))
            .unwrap();
        let a = best.system.angle_deg;
        let interior = a > ps[0].system.angle_deg && a < ps[ps.len() - 1].system.angle_deg;
        if interior && (20.0..=40.0).contains(&a) {
            hits += 1;
        }
        parts.push(format!("D = {o}: smallest at {a}°"));
    }
    if tested == 0 {
        return (
            "—".into(),
            "not tested in this tier (needs 3 or more angles around 30°)".into(),
        );
    }
    (parts.join("; "), verdict(Some(hits * 2 > tested)).into())
}

/// D = 5.5 d at 45° against D = 6 d at 0°: relative difference of v_z in L1 inside
/// |x| < D/2, against that over the layers above 4 d (all |x| ≤ 10 d). Reproduced when
/// the first is more than twice the second.
fn equivalent_openings(profiles: &[Profile], d: Real) -> (String, String) {
    let (Some(p), Some(q)) = (find(profiles, 5.5, 45.0), find(profiles, 6.0, 0.0)) else {
        return ("—".into(), "not tested in this tier".into());
    };
    let rel = |slices: std::ops::Range<usize>, inner: Option<bool>| {
        let (mut num, mut den) = (0.0, 0.0);
        for s in slices {
            for b in 0..p.x.len() {
                let x = p.x[b];
                let keep = x <= 10.0 * d && inner.is_none_or(|i| (x < 2.75 * d) == i);
                if keep && p.vz[s][b].is_finite() && q.vz[s][b].is_finite() {
                    num += (p.vz[s][b] - q.vz[s][b]).abs();
                    den += 0.5 * (p.vz[s][b] + q.vz[s][b]);
                }
            }
        }
        num / den
    };
    let inside = rel(0..1, Some(true));
    let above = rel(2..p.vz.len(), None);
    (
        format!(
            "relative |Δv_z|: {}% in L1 inside x < D/2, {}% above 4 d",
            fmt_f(100.0 * inside, 0),
            fmt_f(100.0 * above, 0)
        ),
        verdict((inside.is_finite() && above.is_finite()).then_some(inside > 2.0 * above)).into(),
    )
}

fn verdict(ok: Option<bool>) -> &'static str {
    match ok {
        Some(true) => "reproduced",
        Some(false) => "not reproduced",
        None => "not tested in this tier",
    }
}

fn report(f: &Findings, profile_notes: &str, written: &[PathBuf]) -> String {
    let mut r = String::new();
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
        let outcomes = |o: &str| s.records.iter().filter(|x| x.outcome == o).count();
        let _ = writeln!(
            r,
            "{} realisations: {} finished, {} jammed, {} timed out, {} failed. Folder: `{}`.\n",
            s.records.len(),
            outcomes("finished"),
            outcomes("jammed"),
            outcomes("timed_out"),
            outcomes("failed"),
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
            "Fig. 8: equal effective openings, D = 5.5 d at 45° against D = 6 d at 0°",
        ),
    ] {
        if fig(name) {
            let _ = writeln!(r, "### {title}\n\n![{title}](figures/{name})\n");
        }
    }

    // Rates table.
    let _ = writeln!(r, "## Rates per system\n");
    let _ = writeln!(
        r,
        "| run | container | D (d) | α (°) | runs | jammed | W (m³/s) | SE |"
    );
    let _ = writeln!(r, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    for (e, s) in &f.rates {
        let _ = writeln!(
            r,
            "| {e} | {} | {} | {} | {} | {} | {} | {} |",
            container_name(s.system.container),
            s.system.outlet_d,
            s.system.angle_deg,
            s.realisations,
            s.jammed,
            fmt_e(s.mean),
            if s.rates.len() > 1 {
                fmt_e(s.se)
            } else {
                "—".into()
            }
        );
    }

    // Beverloo.
    let _ = writeln!(r, "\n## Beverloo fit (Figs. 4–5 run)\n");
    for (name, b) in [("silo", &f.silo), ("hopper", &f.hopper)] {
        match &b.error {
            Some(e) => {
                let _ = writeln!(r, "- {name}: no fit: {e}");
            }
            None => {
                let _ = writeln!(
                    r,
                    "- {name}: common C̃ = {} ± {} m; per angle (α: k, δk): {}",
                    fmt_e(b.c_common.0),
                    fmt_e(b.c_common.1),
                    b.angles
                        .iter()
                        .enumerate()
                        .map(|(i, a)| format!(
                            "{a}°: {} ± {}, {}",
                            fmt_f(b.k[i].0, 2),
                            fmt_f(b.k[i].1, 2),
                            b.dk.get(i).map_or("—".into(), |dk| format!(
                                "{} ± {}",
                                fmt_f(dk.0, 2),
                                fmt_f(dk.1, 2)
                            ))
                        ))
                        .collect::<Vec<_>>()
                        .join("; ")
                );
            }
        }
    }
    let _ = writeln!(r, "\nErrors: standard deviation over {BOOTSTRAP} bootstrap resamples of the realisations (seed {BOOTSTRAP_SEED}); fits are unweighted least squares on the per-system means. δk(α) = k(0) − k(α), the widening of the effective opening D − k d: SPEC §7 writes k(α) − k(0), but the paper's δk is positive with D_eff = D + δk d, which is this sign.\n");

    // Claims.
    let _ = writeln!(r, "## The paper's findings beside ours\n");
    let _ = writeln!(r, "| finding | paper | ours | verdict |");
    let _ = writeln!(r, "| --- | --- | --- | --- |");
    let b = &f.silo;
    let _ = writeln!(
        r,
        "| common C̃ | 1.32(1) cm (units unclear) | {} | not comparable (the paper's units are unclear) |",
        if b.error.is_none() { format!("{} ± {} m", fmt_e(b.c_common.0), fmt_e(b.c_common.1)) } else { "no fit".into() }
    );
    for (a, paper) in [(45.0, 0.5), (70.0, 0.9)] {
        let ours = b
            .angles
            .iter()
            .position(|&x| x == a)
            .and_then(|i| b.dk.get(i).copied());
        let (txt, ok) = match ours {
            Some((v, e)) if e.is_finite() => {
                let ok = if e > 0.5 * paper {
                    None
                } else {
                    Some((v - paper).abs() <= 2.0 * e)
                };
                (format!("{} ± {} d", fmt_f(v, 2), fmt_f(e, 2)), ok)
            }
            _ => ("—".into(), None),
        };
        let v = match (ok, ours) {
            (None, Some(_)) => "inconclusive: error above half the paper's value",
            _ => verdict(ok),
        };
        let _ = writeln!(r, "| δk({a}°), silo | ≈ {paper} d | {txt} | {v} |");
    }
    let fig45: Vec<&SystemRates> = f
        .rates
        .iter()
        .filter(|(e, _)| e == "fig4_5_rates")
        .map(|(_, s)| s)
        .collect();
    for c in [Container::Silo, Container::Hopper] {
        let mut fails = vec![];
        let mut tested = false;
        let mut outlets: Vec<Real> = fig45
            .iter()
            .filter(|s| s.system.container == c)
            .map(|s| s.system.outlet_d)
            .collect();
        outlets.sort_by(|a, b| a.total_cmp(b));
        outlets.dedup();
        for o in &outlets {
            let ws: Vec<&&SystemRates> = fig45
                .iter()
                .filter(|s| {
                    s.system.container == c && s.system.outlet_d == *o && !s.rates.is_empty()
                })
                .collect();
            if ws.len() >= 2 {
                tested = true;
                if !ws.windows(2).all(|w| w[1].mean > w[0].mean) {
                    fails.push(format!("D = {o} d"));
                }
            }
        }
        let ours = if !tested {
            "—".into()
        } else if fails.is_empty() {
            "rises at every D".into()
        } else {
            format!("not monotonic at {}", fails.join(", "))
        };
        let _ = writeln!(
            r,
            "| W rises monotonically with α, {} | yes | {ours} | {} |",
            container_name(c),
            verdict(tested.then_some(fails.is_empty()))
        );
    }
    // Hopper above silo for α > 50°.
    let mut cmp = vec![];
    for s in fig45.iter().filter(|s| {
        s.system.container == Container::Hopper && s.system.angle_deg > 50.0 && !s.rates.is_empty()
    }) {
        if let Some(t) = fig45.iter().find(|t| {
            t.system.container == Container::Silo
                && t.system.outlet_d == s.system.outlet_d
                && t.system.angle_deg == s.system.angle_deg
                && !t.rates.is_empty()
        }) {
            cmp.push((
                s.system.outlet_d,
                s.system.angle_deg,
                s.mean > t.mean,
                s.mean / t.mean,
            ));
        }
    }
    let ours = cmp
        .iter()
        .map(|c| format!("D = {}, {}°: hopper/silo = {}", c.0, c.1, fmt_f(c.3, 2)))
        .collect::<Vec<_>>()
        .join("; ");
    let _ = writeln!(
        r,
        "| for α > 50° the hopper's W exceeds the bevelled silo's | yes | {} | {} |",
        if ours.is_empty() { "—".into() } else { ours },
        verdict((!cmp.is_empty()).then(|| cmp.iter().all(|c| c.2)))
    );
    // Relative rise larger for smaller D.
    for c in [Container::Silo, Container::Hopper] {
        let mut rise = vec![];
        let mut outlets: Vec<Real> = fig45
            .iter()
            .filter(|s| s.system.container == c)
            .map(|s| s.system.outlet_d)
            .collect();
        outlets.sort_by(|a, b| a.total_cmp(b));
        outlets.dedup();
        for o in outlets {
            let w = |a: Real| {
                fig45
                    .iter()
                    .find(|s| {
                        s.system.container == c
                            && s.system.outlet_d == o
                            && s.system.angle_deg == a
                            && !s.rates.is_empty()
                    })
                    .map(|s| s.mean)
            };
            let top = fig45
                .iter()
                .filter(|s| s.system.container == c && s.system.outlet_d == o)
                .map(|s| s.system.angle_deg)
                .fold(0.0, Real::max);
            if let (Some(w0), Some(w1)) = (w(0.0), w(top)) {
                if top > 0.0 {
                    rise.push((o, top, w1 / w0));
                }
            }
        }
        let ok = (rise.len() >= 2).then(|| rise.windows(2).all(|w| w[1].2 < w[0].2));
        let ours = rise
            .iter()
            .map(|x| format!("D = {}: W({}°)/W(0) = {}", x.0, x.1, fmt_f(x.2, 3)))
            .collect::<Vec<_>>()
            .join("; ");
        let _ = writeln!(
            r,
            "| the relative rise is larger for smaller D, {} | yes | {} | {} |",
            container_name(c),
            if ours.is_empty() { "—".into() } else { ours },
            verdict(ok)
        );
    }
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
    let small: (usize, usize) = by_d
        .iter()
        .filter(|x| x.0 <= 6.0)
        .fold((0, 0), |a, x| (a.0 + x.1, a.1 + x.2));
    let _ = writeln!(
        r,
        "| jam fraction, D ≤ 6 d | ≈ 25% | {} ({}) | {} |",
        if small.1 > 0 {
            format!("{}%", fmt_f(100.0 * small.0 as Real / small.1 as Real, 0))
        } else {
            "—".into()
        },
        by_d.iter()
            .map(|x| format!("D = {}: {}/{}", x.0, x.1, x.2))
            .collect::<Vec<_>>()
            .join(", "),
        if small.1 == 0 {
            "not tested in this tier"
        } else if (small.0 as Real / small.1 as Real - 0.25).abs() < 0.1 {
            "reproduced"
        } else {
            "not reproduced"
        }
    );
    let _ = writeln!(
        r,
        "| minimum of v_z(x = 0) in L1 near α ≈ 30° | yes | {} | {} |",
        f.minimum.0, f.minimum.1
    );
    let _ = writeln!(
        r,
        "| equal effective openings differ inside x < D/2, agree above 4 d | yes | {} | {} |",
        f.equivalence.0, f.equivalence.1
    );
    if !profile_notes.is_empty() {
        let _ = writeln!(r, "\nEqual effective openings, D = 5.5 d at 45° against D = 6 d at 0° (mean over bins of |Δv_z|):\n\n{profile_notes}");
    }
    r
}
