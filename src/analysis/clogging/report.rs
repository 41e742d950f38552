//! The clogging study's REPORT section and CSV tables.

use super::collapse::{Candidate, Collapse, DK_INPUT, POWER_TARGET, POWER_TRIALS, SHIFT_MAX};
use super::exits::Projection;
use super::fits::{Forms, AIC_MARGIN};
use super::rates::QUICK_FOLDER;
use super::sizes::{clog_probability, Interval, MIN_TAIL_AVALANCHES};
use super::study::{Jams, Study, POWER_SEED};
use crate::analysis::jams::STARTUP_GRAINS;
use crate::analysis::stats::FAMILY_ALPHA;
use crate::analysis::{container_name, fmt_f, fmt_p};
use crate::engine::geometry::Container;
use crate::math::Real;
use std::fmt::Write as _;

/// "v [lo, hi]" with `p` decimals ("—" for what is not finite; an open upper end "∞").
fn interval(x: Interval, p: usize) -> String {
    let hi = if x.2 == Real::INFINITY {
        "∞".into()
    } else {
        fmt_f(x.2, p)
    };
    format!("{} [{}, {hi}]", fmt_f(x.0, p), fmt_f(x.1, p))
}

/// A CSV cell: `x` with `p` decimals (scientific with `sci`), empty when not finite.
fn cell(x: Real, p: usize, sci: bool) -> String {
    match (x.is_finite(), sci) {
        (false, _) => String::new(),
        (true, true) => format!("{x:.p$e}"),
        (true, false) => format!("{x:.p$}"),
    }
}

/// "silo 45°".
fn curve_name(c: (Container, Real)) -> String {
    format!("{} {}°", container_name(c.0), c.1)
}

fn points_table(s: &Study) -> String {
    let mut md = String::from(
        "| container | α (°) | D (d) | runs | complete n | open (grains) | S (grains) | ⟨s⟩ [95%] (grains) | interval | p = 1/(⟨s⟩+1) [95%] (10⁻³) | W between clogs (grains/s) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (p, t) in s.points.iter().zip(&s.tails) {
        let (m, how) = p.reported_mean(t.3);
        let cp = clog_probability(m);
        let open: Vec<String> = p.censored.iter().map(|c| c.to_string()).collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {}{} | {} | {} | {} | {} | {how} | {} | {} |",
            container_name(p.system.container),
            p.system.angle_deg,
            p.system.outlet_d,
            p.runs,
            if p.failed > 0 {
                format!(" ({} failed, left out)", p.failed)
            } else {
                String::new()
            },
            p.complete(),
            open.join(", "),
            p.exposure(),
            interval(m, 1),
            interval((1e3 * cp.0, 1e3 * cp.1, 1e3 * cp.2), 3),
            fmt_f(p.flow_rate, 1)
        );
    }
    md
}

fn tail_table(s: &Study) -> String {
    let mut md = format!(
        "\nThe exponential tail, per point (Weibull shape k against k = 1, likelihood \
         ratio; Holm over the {} points tested; fewer than {MIN_TAIL_AVALANCHES} complete \
         avalanches: not tested):\n\n\
         | container | α (°) | D (d) | n | Weibull k [95%] | LR | p raw | p Holm | verdict |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        s.tails.iter().filter(|t| t.0.is_some()).count()
    );
    for (p, (h, raw, adj, v)) in s.points.iter().zip(&s.tails) {
        let (k, lr) = h.map_or(("—".into(), "—".into()), |h| {
            (interval(h.shape, 2), fmt_f(h.weibull_test.0, 2))
        });
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {k} | {lr} | {} | {} | {} |",
            container_name(p.system.container),
            p.system.angle_deg,
            p.system.outlet_d,
            p.complete(),
            fmt_p(*raw),
            fmt_p(*adj),
            v.word()
        );
    }
    md
}

/// One form's cells: its parameters and (deviance, df, p).
fn form_cells(f: &Forms) -> (String, String, String, String) {
    let gof = |(dev, p): (Real, Real), k: usize| {
        if dev.is_finite() {
            format!(
                "{} ({} df), p {}",
                fmt_f(dev, 2),
                f.points.saturating_sub(k),
                fmt_p(p)
            )
        } else {
            "—".into()
        }
    };
    let exp = f.exp.map_or("no fit".into(), |e| {
        let (c, se) = e.c();
        format!(
            "C = {} ± {} d⁻², ln A = {}",
            fmt_f(c, 4),
            fmt_f(1.96 * se, 4),
            fmt_f(e.ln_a(), 2)
        )
    });
    let power = f.power.map_or("no fit".into(), |p| {
        let (g, se) = p.gamma();
        format!(
            "D_c = {} d{}, γ = {} ± {}",
            fmt_f(p.dc, 2),
            if p.dc > 100.0 {
                " (no divergence seen)"
            } else {
                ""
            },
            fmt_f(g, 2),
            fmt_f(1.96 * se, 2)
        )
    });
    (
        exp,
        gof(f.goodness(f.exp.map(|e| e.line.loglik), 2), 2),
        power,
        gof(f.goodness(f.power.map(|p| p.line.loglik), 3), 3),
    )
}

fn forms_table(s: &Study) -> String {
    let mut md = format!(
        "\n⟨s⟩(D) per angle by the two forms, fitted by the sizes' likelihood (± are 95%, \
         from the observed information; γ's at the fitted D_c); deviance against each \
         point its own ⟨s⟩; ΔAIC = AIC(power) − AIC(exp), a form favoured at |ΔAIC| ≥ \
         {AIC_MARGIN}:\n\n\
         | angle | points | exp(C D²) | its deviance | power law | its deviance | ΔAIC | verdict |\n\
         |---|---|---|---|---|---|---|---|\n"
    );
    for (c, f) in &s.forms {
        let (e, eg, p, pg) = form_cells(f);
        let _ = writeln!(
            md,
            "| {} | {} | {e} | {eg} | {p} | {pg} | {} | {} |",
            curve_name(*c),
            f.points,
            fmt_f(f.delta_aic, 2),
            f.favoured.word()
        );
    }
    md
}

/// A collapse verdict, with why where not testable.
fn verdict_words(c: &Collapse) -> String {
    if c.why.is_empty() {
        c.verdict.word().into()
    } else {
        format!("{}: {}", c.verdict.word(), c.why)
    }
}

fn collapse_table(s: &Study) -> String {
    let tested = s.collapse.iter().filter(|c| c.test.is_some()).count();
    let mut md = format!(
        "\nWhich opening governs clogging: each angle's points against the flat silo's \
         exp(C D²) curve at the candidate abscissa (likelihood ratio, Holm over the {tested} \
         tests made); Δ₈₀ is the shift of the abscissa towards the other candidate that the \
         test detects with {:.0}% power at the Bonferroni level {} (a lower bound of \
         Holm's power), *collapses* needing Δ₈₀ no larger than the distance to the other \
         candidate (δk for D and D + δk d; for D⊥, the mean |D⊥(D, α) − D⊥(D, 0°)|):\n\n\
         | angle | abscissa | δk (d, input) | distance (d) | points (left out) | LR (df) | p raw | p Holm | Δ₈₀ (d) | verdict |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
        100.0 * POWER_TARGET,
        fmt_f(FAMILY_ALPHA / tested.max(1) as Real, 4)
    );
    for c in &s.collapse {
        let dk = c.dk.map_or("—".into(), |k| fmt_f(k, 2));
        let distance = c.distance.map_or("—".into(), |k| fmt_f(k.abs(), 2));
        let (pts, lr) = match c.test {
            Some(t) => (
                format!("{} ({})", t.df, t.left_out),
                format!("{} ({})", fmt_f(t.lr, 2), t.df),
            ),
            None => ("—".into(), "—".into()),
        };
        let shift = if c.shift80 == Real::INFINITY {
            format!("> {SHIFT_MAX}")
        } else {
            fmt_f(c.shift80, 2)
        };
        let _ = writeln!(
            md,
            "| {} | {} | {dk} | {distance} | {pts} | {lr} | {} | {} | {shift} | {} |",
            curve_name(c.curve),
            c.candidate.words(),
            fmt_p(c.test.map_or(Real::NAN, |t| t.p)),
            fmt_p(c.adjusted),
            verdict_words(c)
        );
    }
    let projected = s
        .collapse
        .iter()
        .any(|c| c.candidate == Candidate::Projected && c.test.is_some());
    if projected {
        md.push_str(
            "\nD⊥ is the opening projected along the exiting grains' velocity (Thomas & \
             Durian), measured by the tier of exit velocities (its section below, with each \
             D⊥'s interval); the test takes it as exact, as it takes δk. For D⊥ the flat \
             silo's own points sit at their own D⊥.\n",
        );
    } else {
        md.push_str(
            "\nThe third candidate, D⊥, the opening projected along the exiting grains' \
             velocity (Thomas & Durian), needs the exit velocities that the tier `exits` of \
             `experiments/clogging.ron` measures (`silo run experiments/clogging.ron --tier \
             exits`, beside this tier's runs).\n",
        );
    }
    md
}

/// The section on the exit velocities of the tier `exits` (its folder, tier, records
/// and planned count in `at`), for the study tier `study`, with the check that its runs'
/// avalanches are the study tier's ((compared, agreeing, the systems that differ)).
pub fn exits_section(
    table: &[Projection],
    at: (&str, &str, usize, usize),
    study: &str,
    check: (usize, usize, Vec<crate::analysis::System>),
) -> String {
    let (folder, tier, records, planned) = at;
    let mut md = format!(
        "## Exit velocities: tier `{tier}` (`{folder}`), for tier `{study}`\n\n\
         {records} of {planned} planned realisations present. Each run looked for grains \
         crossing the lip every few steps and kept their velocities there \
         (`src/protocol/exits.rs`). D⊥ = D · mean over the |x| bins (a quarter diameter, \
         out to D/2 − R) of cos θ̄, θ̄ the bin's mean exit direction from the vertical; \
         95% interval by a delete-one jackknife over 1 s blocks (t with blocks − 1 df; \
         coverage tested on synthetic blocks); one run, one packing, a point. θ̄ at the edge \
         is the outermost bin's; ⟨cos θ⟩ is over the grains (their scatter lowers it too; \
         shown, not tested).\n\n\
         | container | D (d) | α (°) | crossings | blocks | D⊥ (d) [95%] | D⊥/D | θ̄ at the edge (°) | ⟨cos θ⟩ grains |\n\
         |---|---|---|---|---|---|---|---|---|\n"
    );
    for p in table {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            container_name(p.system.container),
            p.system.outlet_d,
            p.system.angle_deg,
            p.crossings,
            p.blocks,
            interval((p.opening, p.lo, p.hi), 3),
            fmt_f(p.opening / p.system.outlet_d, 3),
            fmt_f(p.edge_deg, 1),
            fmt_f(p.cos_grains, 3)
        );
    }
    let (compared, agree, differ) = check;
    let _ = writeln!(
        md,
        "\nThe look changes nothing: of {compared} runs with a run of the same system and \
         replica in tier `{study}`, {agree} have that run's first avalanches, size for size \
         and clog for clog{}.\n",
        if differ.is_empty() {
            String::new()
        } else {
            let names: Vec<String> = differ.iter().map(|s| s.name()).collect();
            format!("; **these differ**: {}", names.join(", "))
        }
    );
    md
}

/// `tables/clogging_exits.csv`: the projected openings of the tier `tier`.
pub fn exits_csv(table: &[Projection], tier: &str) -> String {
    let mut csv = String::from(
        "tier,container,outlet_d,angle_deg,crossings,blocks,d_perp_d,se_d,lo_d,hi_d,edge_deg,cos_grains\n",
    );
    for p in table {
        let _ = writeln!(
            csv,
            "{tier},{},{},{},{},{},{},{},{},{},{},{}",
            container_name(p.system.container),
            p.system.outlet_d,
            p.system.angle_deg,
            p.crossings,
            p.blocks,
            cell(p.opening, 4, false),
            cell(p.se, 4, false),
            cell(p.lo, 4, false),
            cell(p.hi, 4, false),
            cell(p.edge_deg, 2, false),
            cell(p.cos_grains, 4, false)
        );
    }
    csv
}

fn jams_section(s: &Study) -> String {
    let mut md = String::from(
        "\nStep 5: the clogs per grain of the flat silo's avalanches against the jam rate \
         per grain of the quick tier's whole discharges (its Figs. 4–5 runs) at the same \
         D.\n\n",
    );
    let (q, rows, missing) = match &s.jams {
        Jams::Absent => {
            let _ = writeln!(
                md,
                "Not compared: `{QUICK_FOLDER}` (the quick tier's Figs. 4–5 runs, relative \
                 to this folder) is not present."
            );
            return md;
        }
        Jams::Compared(q, rows, missing) => (q, rows, missing),
    };
    let scene = q.records.first().map_or(String::new(), |r| {
        format!(
            "; {} runs of {} grains draining to {}",
            q.records.len(),
            r.grains,
            r.end_count
        )
    });
    let _ = writeln!(
        md,
        "Read from `{}` (its `SHA256SUMS` has SHA-256 {}{scene}).\n",
        q.folder,
        if q.sums_sha256.is_empty() {
            "— (none)"
        } else {
            &q.sums_sha256
        }
    );
    if !rows.is_empty() {
        md.push_str(
            &format!("| D (d) | clogs / grains (avalanches) | λ (10⁻⁴ per grain) | quick runs | jams / grains | of them in the first {STARTUP_GRAINS} grains | λ quick (10⁻⁴) | ratio [95%] | p (exact) |\n\
             |---|---|---|---|---|---|---|---|---|\n"),
        );
        for r in rows {
            let l = |k: u64, e: u64| 1e4 * k as Real / e.max(1) as Real;
            let (ratio, p) = r
                .test
                .map_or(("—".into(), Real::NAN), |(x, p)| (interval(x, 2), p));
            let _ = writeln!(
                md,
                "| {} | {} / {} | {} | {} | {} / {} | {} | {} | {ratio} | {} |",
                r.outlet_d,
                r.clogs.0,
                r.clogs.1,
                fmt_f(l(r.clogs.0, r.clogs.1), 2),
                r.quick.0,
                r.quick.1,
                r.quick.2,
                r.startup_jams,
                fmt_f(l(r.quick.1 as u64, r.quick.2), 2),
                fmt_p(p)
            );
        }
    }
    if !missing.is_empty() {
        let ds: Vec<String> = missing.iter().map(|d| d.to_string()).collect();
        let _ = writeln!(
            md,
            "{}Not compared at D = {} d: the quick runs have no flat silo there.",
            if rows.is_empty() { "" } else { "\n" },
            ds.join(", ")
        );
    } else if rows.is_empty() {
        let _ = writeln!(md, "Not compared: this study has no flat silo.");
    }
    md
}

fn methods() -> String {
    let dk: Vec<String> = DK_INPUT
        .iter()
        .filter(|e| e.2 > 0.0)
        .map(|e| format!("{} {}° {} d", container_name(e.0), e.1, e.2))
        .collect();
    format!(
        "\nMethod, in words.\n\n\
         - **Points.** Per (container, D, α) the avalanches of every run are pooled: the \
         replicas are independent packings (where the manifest shares packings, the silo \
         systems of one replica start from one packing: only their first avalanche does, and \
         the points are treated as independent). Each run's open avalanche, the one flowing \
         when it stopped, enters as a right-censored size (a lower bound), never as a \
         complete one and never dropped. Failed runs are left out and counted.\n\
         - **⟨s⟩.** ⟨s⟩ = S/n, S the grains at risk (every size, the censored ones included), \
         n the complete avalanches: the maximum-likelihood mean of exponential (and of \
         geometric) sizes under right censoring. Its 95% interval is the exact chi-square \
         interval [2S/χ²₂ₙ₊₂(0.975), 2S/χ²₂ₙ(0.025)] (Garwood's for the count n, turned \
         round; conservative whether a run stopped at its target clog or at its time cap), \
         used where the tail test does not reject the exponential (and where it is not \
         testable); where it rejects it, ⟨s⟩ is the mean of the Weibull fit of the whole-grain \
         sizes (each size interval-censored to its grain, the open ones right-censored) \
         with its 95% profile-likelihood interval (column *interval*: χ² or Weibull). \
         p = 1/(⟨s⟩ + 1) = n/(n + S) is the clog probability per grain of geometric sizes \
         (SPEC §9), λ = n/S the clogs per grain. Without a complete avalanche ⟨s⟩ is not \
         finite and the point is not testable anywhere.\n\
         - **The tail.** The sizes' likelihood, censored ones included, under a Weibull \
         hazard against the constant one (k = 1: exponential sizes), a clog after s grains \
         taken at s + ½ grains at risk; the likelihood ratio against χ² with 1 df; made at \
         {MIN_TAIL_AVALANCHES} or more complete avalanches; Holm over the points.\n\
         - **The two forms.** exp(C D²) (⟨s⟩ = A exp(C D²), Thomas & Durian) and the \
         power-law divergence ⟨s⟩ = A (D_c − D)^(−γ) (Zuriguel et al. 2005), each fitted \
         by the exponential sizes' likelihood (the Poisson likelihood of the clog counts \
         given the grains at risk, log link; D_c profiled from 0.01 to 1000 d beyond the \
         largest D), not by least squares on log⟨s⟩; compared by AIC on the same data, a \
         form favoured at ΔAIC ≥ {AIC_MARGIN}, else not distinguishable at this n; 4 or more \
         sizes needed. The power law's third parameter lets it mimic exp(C D²) over a short \
         range of D: at the paper tier's design (2.5–5 d, about 100, 99, 32 and 16 \
         avalanches) synthetic data from either form give the wrong form in 5–13% of trials \
         and *not distinguishable* in most (printed by `cargo test --lib \
         analysis::clogging::tests::the_form_comparison`). The fits and the collapse tests \
         use the exponential likelihood; where a point's tail is rejected, read their \
         p-values as approximate.\n\
         - **Collapse.** Per angle and candidate abscissa, a likelihood ratio: the flat \
         silo's points and the angle's on one exp(C x²) curve against the flat silo on its \
         own curve and each of the angle's points free (χ² with the angle's points as df); \
         only points inside the flat silo's measured D enter (no extrapolation). Holm over \
         the angles × candidates tested. The power: clog counts simulated at the observed \
         exposures from the flat silo's fit, the angle's at its abscissa shifted towards \
         the other candidate, {POWER_TRIALS} trials per shift with common random numbers \
         (seed {POWER_SEED}, stream {POWER_SEED} + the test's row), the shift Δ₈₀ of \
         {:.0}% power by bisection up to {SHIFT_MAX} d; *collapses* needs Δ₈₀ no larger \
         than the distance to the other candidate: δk(α) between D and D + δk d; for D⊥, \
         whose other candidate is D (each point at the flat silo's D⊥ of the same D), the \
         mean over the angle's points of |D⊥(D, α) − D⊥(D, 0°)|.\n\
         - **δk(α) is an input, not measured here**: {} (the comment of \
         `experiments/clogging.ron`, from the scale study's W(α)/W(0)), without errors.\n\
         - **Step 5.** Clogs over grains at risk against the quick runs' jams over the \
         grains they discharged (a jammed run one jam); under equal rates the clogs' share \
         of all events is binomial with the exposures' share: the exact conditional test, \
         the ratio's interval from the Clopper–Pearson interval of that share. The scenes \
         differ: a recirculated column at a near-constant head here, a draining one there.\n",
        100.0 * POWER_TARGET,
        dk.join(", ")
    )
}

/// The REPORT section of one tier folder (`folder`, relative, of tier `tier`), with
/// `records` of its `planned` realisations present.
pub fn report(s: &Study, folder: &str, tier: &str, records: usize, planned: usize) -> String {
    let mut md = format!(
        "## Tier `{tier}` (`{folder}`)\n\n{records} of {planned} planned realisations present{}.\n\n",
        if records < planned {
            " (unfinished: the numbers below are of those)"
        } else {
            ""
        }
    );
    md.push_str(&points_table(s));
    md.push_str(&tail_table(s));
    md.push_str(&forms_table(s));
    md.push_str(&collapse_table(s));
    md.push_str(&jams_section(s));
    md.push_str(&methods());
    md.push('\n');
    md
}

/// `tables/clogging_points.csv`'s rows of one tier (with its header).
pub fn points_csv(s: &Study, tier: &str) -> String {
    let mut csv = String::from("tier,container,angle_deg,outlet_d,runs,failed,complete,censored_grains,exposure_grains,mean_size,mean_lo95,mean_hi95,interval,p_clog,p_lo95,p_hi95,rate_per_grain,flow_rate_grains_s,weibull_k,weibull_k_lo95,weibull_k_hi95,tail_lr,tail_p,tail_p_holm,tail_verdict\n");
    for (p, (h, raw, adj, v)) in s.points.iter().zip(&s.tails) {
        let (m, how) = p.reported_mean(*v);
        let cp = clog_probability(m);
        let k = h.map_or((Real::NAN, Real::NAN, Real::NAN), |h| h.shape);
        let lr = h.map_or(Real::NAN, |h| h.weibull_test.0);
        let open: u64 = p.censored.iter().map(|&c| c as u64).sum();
        let nums = [
            cell(m.0, 4, false),
            cell(m.1, 4, false),
            cell(m.2, 4, false),
            how.into(),
            cell(cp.0, 6, true),
            cell(cp.1, 6, true),
            cell(cp.2, 6, true),
            cell(p.rate().0, 6, true),
            cell(p.flow_rate, 2, false),
            cell(k.0, 4, false),
            cell(k.1, 4, false),
            cell(k.2, 4, false),
            cell(lr, 4, false),
            cell(*raw, 6, false),
            cell(*adj, 6, false),
        ];
        let _ = writeln!(
            csv,
            "{tier},{},{},{},{},{},{},{open},{},{},{}",
            container_name(p.system.container),
            p.system.angle_deg,
            p.system.outlet_d,
            p.runs,
            p.failed,
            p.complete(),
            p.exposure(),
            nums.join(","),
            v.word()
        );
    }
    csv
}

/// `tables/clogging_fits.csv`'s rows of one tier (with its header).
pub fn fits_csv(s: &Study, tier: &str) -> String {
    let mut csv = String::from("tier,container,angle_deg,points,exp_c_per_d2,exp_c_se,exp_ln_a,exp_deviance,exp_gof_p,power_dc_d,power_gamma,power_gamma_se,power_deviance,power_gof_p,delta_aic,verdict\n");
    for (c, f) in &s.forms {
        let nan2 = (Real::NAN, Real::NAN);
        let (ce, la) = f.exp.map_or((nan2, Real::NAN), |e| (e.c(), e.ln_a()));
        let (dc, g) = f.power.map_or((Real::NAN, nan2), |p| (p.dc, p.gamma()));
        let eg = f.goodness(f.exp.map(|e| e.line.loglik), 2);
        let pg = f.goodness(f.power.map(|p| p.line.loglik), 3);
        let nums = [
            cell(ce.0, 6, false),
            cell(ce.1, 6, false),
            cell(la, 4, false),
            cell(eg.0, 4, false),
            cell(eg.1, 6, false),
            cell(dc, 4, false),
            cell(g.0, 4, false),
            cell(g.1, 4, false),
            cell(pg.0, 4, false),
            cell(pg.1, 6, false),
            cell(f.delta_aic, 4, false),
        ];
        let _ = writeln!(
            csv,
            "{tier},{},{},{},{},{}",
            container_name(c.0),
            c.1,
            f.points,
            nums.join(","),
            f.favoured.word()
        );
    }
    csv
}

/// `tables/clogging_collapse.csv`'s rows of one tier (with its header).
pub fn collapse_csv(s: &Study, tier: &str) -> String {
    let mut csv = String::from(
        "tier,container,angle_deg,abscissa,dk_d,distance_d,points,left_out,lr,df,p,p_holm,shift80_d,verdict\n",
    );
    for c in &s.collapse {
        let (pts, out, lr, p) = c.test.map_or((0, 0, Real::NAN, Real::NAN), |t| {
            (t.df, t.left_out, t.lr, t.p)
        });
        let nums = [
            cell(c.dk.unwrap_or(Real::NAN), 2, false),
            cell(c.distance.map_or(Real::NAN, Real::abs), 3, false),
            pts.to_string(),
            out.to_string(),
            cell(lr, 4, false),
            pts.to_string(),
            cell(p, 6, false),
            cell(c.adjusted, 6, false),
            if c.shift80 == Real::INFINITY {
                format!(">{SHIFT_MAX}")
            } else {
                cell(c.shift80, 3, false)
            },
        ];
        let _ = writeln!(
            csv,
            "{tier},{},{},{},{},{}",
            container_name(c.curve.0),
            c.curve.1,
            c.candidate.words(),
            nums.join(","),
            verdict_words(c)
        );
    }
    csv
}

/// `tables/clogging_jams.csv`'s rows of one tier (with its header): step 5.
pub fn jams_csv(s: &Study, tier: &str) -> String {
    let mut csv = String::from("tier,outlet_d,clogs,clog_grains,quick_runs,quick_jams,quick_startup_jams,quick_grains,ratio,ratio_lo95,ratio_hi95,p\n");
    if let Jams::Compared(_, rows, _) = &s.jams {
        for r in rows {
            let ((x, lo, hi), p) = r
                .test
                .unwrap_or(((Real::NAN, Real::NAN, Real::NAN), Real::NAN));
            let _ = writeln!(
                csv,
                "{tier},{},{},{},{},{},{},{},{},{},{},{}",
                r.outlet_d,
                r.clogs.0,
                r.clogs.1,
                r.quick.0,
                r.quick.1,
                r.startup_jams,
                r.quick.2,
                cell(x, 4, false),
                cell(lo, 4, false),
                cell(hi, 4, false),
                cell(p, 6, false)
            );
        }
    }
    csv
}
