//! The δk(α; μ) study's REPORT section, CSV table and figure.

use super::collapse::Measure;
use super::stagnant::EDGE_FRACTION;
use super::study::{Friction, Study, ASYMPTOTE_MARGIN};
use crate::analysis::stats::{Estimate, Verdict, FAMILY_ALPHA};
use crate::analysis::{fmt_f, fmt_p};
use crate::math::Real;
use crate::plot::{Panel, Series, Shape};
use std::fmt::Write as _;

/// δk at one angle of a friction as an estimate (the Beverloo df).
fn dk_at(f: &Friction, i: usize) -> Estimate {
    let (value, se) = f.silo.dk[i];
    Estimate {
        value,
        se,
        df: f.silo.df as Real,
    }
}

/// "v ± h" with the 95% half-width, `p` decimals.
fn pm(e: Estimate, p: usize) -> String {
    let h = e.half_width(0.95);
    if h.is_finite() {
        format!("{} ± {}", fmt_f(e.value, p), fmt_f(h, p))
    } else {
        fmt_f(e.value, p)
    }
}

/// The edge angle of a friction as an estimate: the bootstrap sd, with as many df as
/// realisations less one per outlet size.
fn edge_estimate(f: &Friction) -> Option<Estimate> {
    let e = f.edge.as_ref()?;
    Some(Estimate {
        value: e.value,
        se: e.se,
        df: e.realisations.saturating_sub(e.per_outlet.len()) as Real,
    })
}

fn curve_table(s: &Study) -> String {
    let mut md = String::from("| α (°) |");
    for f in &s.frictions {
        let _ = write!(md, " δk at μ = {} (d) |", f.mu);
    }
    md.push_str("\n|---|");
    md.push_str(&"---|".repeat(s.frictions.len()));
    md.push('\n');
    let mut angles: Vec<Real> = s
        .frictions
        .iter()
        .flat_map(|f| f.silo.angles.clone())
        .collect();
    angles.sort_by(|a, b| a.total_cmp(b));
    angles.dedup();
    for a in angles {
        let _ = write!(md, "| {a} |");
        for f in &s.frictions {
            let cell = match f.silo.angles.iter().position(|&x| x == a) {
                Some(i) if !f.silo.dk.is_empty() => pm(dk_at(f, i), 3),
                _ => "—".into(),
            };
            let _ = write!(md, " {cell} |");
        }
        md.push('\n');
    }
    let row = |name: &str, cell: &dyn Fn(&Friction) -> String| {
        let mut r = format!("| {name} |");
        for f in &s.frictions {
            let _ = write!(r, " {} |", cell(f));
        }
        r + "\n"
    };
    md.push_str(&row("θ_s (°)", &|f| {
        edge_estimate(f).map_or("—".into(), |e| pm(e, 1))
    }));
    md.push_str(&row("C̃ common (m)", &|f| fmt_f(f.silo.c_common.0, 4)));
    md.push_str(&row("df of the scatter", &|f| f.silo.df.to_string()));
    md
}

fn no_fit(s: &Study) -> String {
    let mut md = String::new();
    for f in &s.frictions {
        if let Some(e) = &f.silo.error {
            let _ = writeln!(md, "- μ = {}: no Beverloo fit: {e}.", f.mu);
        }
    }
    md
}

fn edges(s: &Study) -> String {
    let mut md = format!(
        "\nThe stagnant zone's edge θ_s (flat silo, from its velocity profiles): in each \
         2 d slice above the outlet the |x| where the mean |v_z| falls below {} of the \
         axis's (linear between bins), a least-squares line through the slices' edges \
         (those at least 1 d from the side wall), its angle to the horizontal; the mean over \
         the outlet sizes. Errors: a bootstrap over realisations per size.\n\n\
         | μ | θ_s (°) | per D (d: °) | at fraction {} / {} (°) |\n|---|---|---|---|\n",
        EDGE_FRACTION,
        0.5 * EDGE_FRACTION,
        2.0 * EDGE_FRACTION
    );
    for f in &s.frictions {
        let Some(e) = &f.edge else {
            let _ = writeln!(md, "| {} | no edge found | — | — |", f.mu);
            continue;
        };
        let per: Vec<String> = e
            .per_outlet
            .iter()
            .map(|(d, a)| format!("{d}: {}", fmt_f(*a, 1)))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} / {} |",
            f.mu,
            edge_estimate(f).map_or("—".into(), |x| pm(x, 1)),
            per.join(", "),
            fmt_f(e.at_other_fractions.0, 1),
            fmt_f(e.at_other_fractions.1, 1)
        );
    }
    md
}

fn tests(s: &Study) -> String {
    let mut md = format!(
        "\nThe tests, one family (Holm over its rows, each column; a verdict other than \
         *consistent* needs an adjusted p below {FAMILY_ALPHA}):\n\n\
         | claim | estimate | p for (raw, Holm) | p against (raw, Holm) | verdict | power |\n\
         |---|---|---|---|---|---|\n"
    );
    for t in &s.asymptote_tests {
        let _ = writeln!(
            md,
            "| δk({}°) at μ = {} is the asymptote {} d within ±{ASYMPTOTE_MARGIN} d | δk − 2τ = {} d | {}, {} | {}, {} | {} | {} if δk = 2τ |",
            t.angle,
            t.mu,
            s.asymptote,
            pm(t.offset, 3),
            fmt_p(t.raw.for_claim),
            fmt_p(t.adjusted.for_claim),
            fmt_p(t.raw.against),
            fmt_p(t.adjusted.against),
            t.verdict().word(),
            fmt_f(t.power, 2)
        );
    }
    for (m, c, adj) in &s.collapse {
        let claim = match m {
            Measure::Plain => "δk(α) is the same at every μ".to_string(),
            _ => format!("δk collapses onto one curve in {}", m.words()),
        };
        let Some(c) = c else {
            let _ = writeln!(
                md,
                "| {claim} | — | — | — | {} | — |",
                Verdict::NotTestable.word()
            );
            continue;
        };
        let verdict = if *adj < FAMILY_ALPHA {
            Verdict::Contradicted
        } else {
            Verdict::Consistent
        };
        let _ = writeln!(
            md,
            "| {claim} | rms difference {} d over {} points ({} left out); T² = {} | — | {}, {} | {} | {} against {} |",
            fmt_f(c.rms, 3),
            c.points,
            c.left_out,
            fmt_f(c.t2, 1),
            fmt_p(c.p),
            fmt_p(*adj),
            verdict.word(),
            fmt_f(c.power, 2),
            m.alternative().words()
        );
    }
    md
}

fn methods(s: &Study) -> String {
    let mut md = String::from(
        "\nMethod. δk(α) = k(0) − k(α) from the Beverloo fits per friction (SPEC §7: C̃ and \
         k per α, the common C̃, k refitted); errors by the parametric bootstrap of \
         `silo analyse` (each system's mean W redrawn from its pooled relative scatter), an \
         independent stream per friction; intervals ± t(0.975, df) × error. The asymptote's \
         test: two one-sided tests that δk − 2τ lies within the margin (for) and the \
         two-sided test of δk = 2τ (against). The collapse tests: each other friction's δk \
         mapped onto the anchor's angle of equal measure and compared with the anchor's curve \
         (linear between its angles); Hotelling's T² over all those points with the \
         covariance of 200 paired bootstrap draws (F(p, B − p)); power simulated against the \
         named alternative at 5%. *Consistent* here means not rejected: read it with the \
         power.\n",
    );
    if !s.seed_correlation.is_empty() {
        md.push_str(
            "\nThe frictions are treated as independent runs, but a variant's realisation \
             starts from the same pour seed as the anchor's of the same system and replica. \
             Measured: the correlation of their log W (each less its system's mean) over \
             those pairs is",
        );
        let parts: Vec<String> = s
            .seed_correlation
            .iter()
            .map(|&(mu, r, n)| {
                format!(
                    " {} at μ = {mu} ({n} pairs; |r| > {} would be significant at 5%)",
                    fmt_f(r, 2),
                    fmt_f(1.96 / (n.max(1) as Real).sqrt(), 2)
                )
            })
            .collect();
        md.push_str(&parts.join(";"));
        md.push_str(".\n");
    }
    md.push_str(
        "\nScope: the quick scene (600 grains, 20 d wide). The scale study finds its \
         W(α)/W(0) within 0.02 of the paper scene's at μ = 0.5; that it holds at μ = 0.2 and \
         0.8 is an assumption, not checked here (issue #42's check against the width0.67 \
         scene was not run).\n",
    );
    md
}

fn hopper(s: &Study) -> String {
    let h = &s.hopper;
    if h.dk.is_empty() {
        return String::new();
    }
    let mut md = String::from(
        "\nThe hopper at the anchor's μ, against the flat silo as its α = 0 (its own \
         Beverloo fit), beside the bevel:\n\n| α (°) | δk hopper (d) | δk silo (d) |\n|---|---|---|\n",
    );
    let anchor = &s.frictions[0];
    for (i, &a) in h.angles.iter().enumerate().skip(1) {
        let e = Estimate {
            value: h.dk[i].0,
            se: h.dk[i].1,
            df: h.df as Real,
        };
        let silo = anchor
            .silo
            .angles
            .iter()
            .position(|&x| x == a)
            .map_or("—".into(), |j| pm(dk_at(anchor, j), 3));
        let _ = writeln!(md, "| {a} | {} | {silo} |", pm(e, 3));
    }
    md
}

/// The REPORT section of one tier folder (`folder`, relative), with `records` of its
/// `planned` realisations present.
pub fn report(s: &Study, folder: &str, records: usize, planned: usize) -> String {
    let mut md = format!(
        "Folder `{folder}`: {records} of {planned} planned realisations present{}.\n\n",
        if records < planned {
            " (unfinished: the numbers below are of those)"
        } else {
            ""
        }
    );
    md.push_str(&no_fit(s));
    if s.frictions.iter().any(|f| !f.silo.dk.is_empty()) {
        md.push_str("\nδk(α; μ) (d) with 95% intervals:\n\n");
        md.push_str(&curve_table(s));
    }
    md.push_str(&edges(s));
    md.push_str(&hopper(s));
    md.push_str(&tests(s));
    md.push_str(&methods(s));
    md.push('\n');
    md
}

/// The CSV: one row per friction and angle.
pub fn table(s: &Study) -> String {
    let mut csv = String::from("mu,alpha_deg,dk_d,dk_se_d,dk_half95_d,df,theta_s_deg\n");
    for f in &s.frictions {
        let theta = f.edge.as_ref().map_or(Real::NAN, |e| e.value);
        for (i, a) in f.silo.angles.iter().enumerate() {
            if f.silo.dk.is_empty() {
                break;
            }
            let e = dk_at(f, i);
            let _ = writeln!(
                csv,
                "{},{a},{:.5},{:.5},{:.5},{},{:.2}",
                f.mu,
                e.value,
                e.se,
                e.half_width(0.95),
                f.silo.df,
                theta
            );
        }
    }
    csv
}

/// The figure: δk against α, a curve per μ with 95% bars, the hopper's points, the
/// asymptote dashed.
pub fn figure(s: &Study) -> Panel {
    let mut p = Panel {
        title: format!("δk(α; μ); dashed: 2τ = {} d at α = 90°", s.asymptote),
        x_label: "α (degrees)".into(),
        y_label: "δk (d)".into(),
        guides: vec![(90.0, 7)],
        ..Default::default()
    };
    for (k, f) in s.frictions.iter().enumerate() {
        p.series.push(Series {
            label: format!("bevelled silo, μ = {}", f.mu),
            points: (0..f.silo.dk.len())
                .map(|i| {
                    let e = dk_at(f, i);
                    (f.silo.angles[i], e.value, e.half_width(0.95))
                })
                .collect(),
            colour: k,
            line: true,
            markers: Some(true),
            ..Default::default()
        });
    }
    if !s.hopper.dk.is_empty() {
        p.series.push(Series {
            label: format!("hopper, μ = {}", s.frictions[0].mu),
            points: (0..s.hopper.dk.len())
                .map(|i| {
                    let (v, se) = s.hopper.dk[i];
                    let e = Estimate {
                        value: v,
                        se,
                        df: s.hopper.df as Real,
                    };
                    (s.hopper.angles[i], v, e.half_width(0.95))
                })
                .collect(),
            colour: 3,
            markers: Some(false),
            shape: Shape::Triangle,
            ..Default::default()
        });
    }
    p.series.push(Series {
        label: format!("2τ = {} d", s.asymptote),
        points: vec![(0.0, s.asymptote, 0.0), (90.0, s.asymptote, 0.0)],
        colour: 7,
        line: true,
        dashed: true,
        ..Default::default()
    });
    p
}
