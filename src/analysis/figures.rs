//! The figures of the paper (Figs. 3–8) as SVG, from rates, fits and profiles.

use super::beverloo::{Beverloo, G};
use super::distinct;
use super::profiles::Profile;
use super::{
    container_name, fmt_f, mean_se, system_rates, RunSet, System, SystemRates, CM3_PER_M3,
};
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::plot::{render, Panel, Series, Shape};
use crate::protocol::Outcome;
use crate::record::Record;
use std::fmt::Write as _;

/// The bevel's run τ in grain diameters: the paper's d/2 (SPEC §2, `cell.bevel_run_d`
/// in every manifest), for the guides at D/2 + τ and Fig. 5(b)'s α = 90° limit.
const TAU_D: Real = 0.5;

pub(crate) fn figure3(set: &RunSet) -> Result<String, String> {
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
                .filter(|x| System::of(x) == r.system && x.outcome == Outcome::Finished)
                .collect();
            if recs.is_empty() {
                continue;
            }
            let pts = mean_discharge(&recs, 10);
            panel.series.push(Series {
                label: format!("α = {}° ({} runs)", r.system.angle_deg, recs.len()),
                points: pts,
                colour: k,
                line: true,
                dashed: c == Container::Silo,
                markers: None,
                shape: Default::default(),
            });
        }
        panels.push(panel);
    }
    render(&panels, 2, 560, 420)
}

/// Mean discharged volume (cm³) against time over finished records, with the standard
/// error between them on every `bar_every`-th point (0 for none).
fn mean_discharge(recs: &[&Record], bar_every: usize) -> Vec<(Real, Real, Real)> {
    let len = recs.iter().map(|x| x.remaining.len()).max().unwrap_or(0);
    let mut pts = vec![];
    for j in 0..len {
        let vals: Vec<Real> = recs
            .iter()
            .filter(|x| j < x.remaining.len())
            .map(|x| (x.remaining[0].1 - x.remaining[j].1) as Real * x.grain_volume * CM3_PER_M3)
            .collect();
        let t = recs
            .iter()
            .find(|x| j < x.remaining.len())
            .map(|x| x.remaining[j].0)
            .unwrap_or(0.0);
        let (m, se) = mean_se(&vals);
        let bar = if bar_every > 0 && j % bar_every == 0 {
            se
        } else {
            0.0
        };
        pts.push((t, m, bar));
    }
    pts
}

pub(crate) fn figure4(rates: &[SystemRates]) -> Result<String, String> {
    let outlets = distinct(rates.iter().map(|r| r.system.outlet_d));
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
                    .map(|r| (r.system.angle_deg, r.mean * CM3_PER_M3, r.se * CM3_PER_M3))
                    .collect(),
                colour: k,
                line: true,
                dashed: silo,
                markers: Some(!silo),
                shape: Default::default(),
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
                    shape: Default::default(),
                });
            }
        }
    }
    render(&[a, b], 2, 560, 420)
}

pub(crate) fn figure5(rates: &[SystemRates], bev: &Beverloo, d: Real) -> Result<String, String> {
    let mut a = Panel {
        title: "(a) silo: W(D), Beverloo, common C".into(),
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
                .map(|r| (r.system.outlet_d, r.mean * CM3_PER_M3, r.se * CM3_PER_M3))
                .collect(),
            colour: k,
            line: false,
            dashed: false,
            markers: Some(false),
            shape: Default::default(),
        });
        let (lo, hi) = sys.iter().fold((Real::MAX, Real::MIN), |(l, h), r| {
            (l.min(r.system.outlet_d), h.max(r.system.outlet_d))
        });
        let curve = (0..=40)
            .map(|i| {
                let x = lo + (hi - lo) * i as Real / 40.0;
                let e = ((x - bev.k[k].0) * d).max(0.0);
                (
                    x,
                    bev.c_common.0 * G.sqrt() * e * e.sqrt() * CM3_PER_M3,
                    0.0,
                )
            })
            .collect();
        a.series.push(Series {
            points: curve,
            colour: k,
            line: true,
            ..Default::default()
        });
    }
    let mut b = Panel {
        title: "(b) widening δk(α) = k(0) − k(α)".into(),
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
            shape: Default::default(),
        }],
        ..Default::default()
    };
    // The paper's open square: at α = 90° the slant is gone and the outlet is 2τ wider.
    b.series.push(Series {
        label: format!("α = 90°: 2τ = {} d (expected)", 2.0 * TAU_D),
        points: vec![(90.0, 2.0 * TAU_D, 0.0)],
        colour: 0,
        markers: Some(false),
        shape: Shape::Square,
        ..Default::default()
    });
    render(&[a, b], 2, 560, 420)
}

pub(crate) fn find(profiles: &[Profile], outlet: Real, angle: Real) -> Option<&Profile> {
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
    let (v, e) = if vz {
        (&p.vz[slice], &p.vz_se[slice])
    } else {
        (&p.vx[slice], &p.vx_se[slice])
    };
    Series {
        label,
        points: p
            .x
            .iter()
            .zip(v.iter().zip(e))
            .filter(|(x, _)| **x <= 10.0 * d)
            .map(|(&x, (&y, &se))| (x / d, y, if se.is_finite() { se } else { 0.0 }))
            .collect(),
        colour,
        line: true,
        dashed,
        markers: Some(!dashed),
        shape: Default::default(),
    }
}

/// The value of a profile at |x| = `x`, approached from the inside: the bin
/// [b·w, (b+1)·w) with b = ⌈x/w⌉ − 1 (bin 0 for x = 0), which contains x or, where x
/// falls on a bin edge (x = D/2 for D = 5, 6, 7 d with bins of 0.5 d), is the last bin
/// inside it: the outlet's edge bin, not the first one beyond the outlet (issue #15).
/// Returns the value with its standard error between realisations (NaN below 2).
pub(crate) fn at_se(p: &Profile, slice: usize, vz: bool, x: Real) -> (Real, Real) {
    let w = p.x.get(1).map_or(1.0, |x1| x1 - p.x[0]);
    // A relative 1e-9 below, so that an edge computed a rounding above stays an edge.
    let b = ((x / w * (1.0 - 1e-9)).ceil() as usize)
        .saturating_sub(1)
        .min(p.x.len() - 1);
    if vz {
        (p.vz[slice][b], p.vz_se[slice][b])
    } else {
        (p.vx[slice][b], p.vx_se[slice][b])
    }
}

/// The pairs of equal effective opening the paper names: (D₁ at 45°, D₂ = D₁ + d/2 at
/// 0°). Its text compares 5.5 d with 6 d; Fig. 8's caption, dashed lines and inset
/// 6 d with 6.5 d.
pub(crate) const EQUAL_PAIRS: [(Real, Real); 2] = [(6.0, 6.5), (5.5, 6.0)];

/// Figs. 6, 7, 8 (the caption's pair, then the text's), and the notes on the pairs.
pub(crate) fn figures678(
    profiles: &[Profile],
    records: &[Record],
    d: Real,
) -> Result<(String, String, [String; 2], String), String> {
    let outlets = distinct(profiles.iter().map(|p| p.system.outlet_d));
    let angles = distinct(profiles.iter().map(|p| p.system.angle_deg));
    Ok((
        render(&fig6(profiles, &outlets, &angles, d), 2, 520, 380)?,
        render(&fig7(profiles, &outlets, &angles, d), 2, 520, 380)?,
        [
            render(&fig8(profiles, records, EQUAL_PAIRS[0], d), 2, 520, 380)?,
            render(&fig8(profiles, records, EQUAL_PAIRS[1], d), 2, 520, 380)?,
        ],
        EQUAL_PAIRS
            .iter()
            .map(|&pair| equal_openings_notes(profiles, pair, d))
            .collect::<Vec<_>>()
            .join("\n"),
    ))
}

/// A profile panel: |x| (d) across, `y` up.
fn profile_panel(title: &str, y: &str) -> Panel {
    Panel {
        title: title.into(),
        x_label: "|x| (d)".into(),
        y_label: y.into(),
        ..Default::default()
    }
}

/// Fig. 6's panels: (a, b) α = 0 for every D; (c, d) D = 5.5 d for every α; slice L1.
fn fig6(profiles: &[Profile], outlets: &[Real], angles: &[Real], d: Real) -> Vec<Panel> {
    let panel = profile_panel;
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
    f6
}

/// Fig. 7's panels: v_z and v_x at x = 0 and x = D/2 against α, per D.
fn fig7(profiles: &[Profile], outlets: &[Real], angles: &[Real], d: Real) -> Vec<Panel> {
    // Fig. 7: v_z and v_x at x = 0 and x = D/2 against α, per D.
    let mut f7 = vec![
        Panel {
            title: "(a) |v_z| at x = 0, L1".into(),
            x_label: "α (degrees)".into(),
            y_label: "|v_z| (m/s)".into(),
            ..Default::default()
        },
        Panel {
            title: "(b) |v_z| at x = D/2 (bin just inside), L1".into(),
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
            title: "(d) |v_x| at x = D/2 (bin just inside), L1".into(),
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
                    .map(|p| {
                        let (v, se) = at_se(p, 0, *vz, *x);
                        (p.system.angle_deg, v, if se.is_finite() { se } else { 0.0 })
                    })
                    .collect(),
                colour: k,
                line: true,
                dashed: false,
                markers: Some(true),
                shape: Default::default(),
            });
        }
    }
    f7
}

/// Fig. 8's panels for the pair (D₁, D₂): D₁ and D₂ at 0° (dashed, open and filled
/// circles) and D₁ at 45° (solid, triangles), v_z and v_x in L1 and L2, with guides at
/// D₁/2, D₂/2 and D₁/2 + τ; panel (b) has the inset of discharged volume against time
/// for (D₁, 45°) and (D₂, 0°), the equal flow rate.
fn fig8(profiles: &[Profile], records: &[Record], (d1, d2): (Real, Real), d: Real) -> Vec<Panel> {
    let panel = profile_panel;
    let mut f8 = vec![
        panel("(a) L1 (0-2 d): mean |v_z|", "|v_z| (m/s)"),
        panel("(b) L2 (2-4 d): mean |v_z|", "|v_z| (m/s)"),
        panel("(c) L1: mean |v_x|", "|v_x| (m/s)"),
        panel("(d) L2: mean |v_x|", "|v_x| (m/s)"),
    ];
    let trio = [
        (d1, 0.0, 0, true, Some(false), Shape::Circle),
        (d2, 0.0, 5, true, Some(true), Shape::Circle),
        (d1, 45.0, 4, false, Some(true), Shape::Triangle),
    ];
    for &(o, a, c, dashed, markers, shape) in &trio {
        if let Some(p) = find(profiles, o, a) {
            for (j, (slice, vz)) in [(0, true), (1, true), (0, false), (1, false)]
                .iter()
                .enumerate()
            {
                let mut s =
                    profile_series(p, *slice, *vz, c, format!("D = {o} d, α = {a}°"), dashed, d);
                s.markers = markers;
                s.shape = shape;
                f8[j].series.push(s);
            }
        }
    }
    for p in &mut f8 {
        p.guides = vec![(0.5 * d1, 0), (0.5 * d2, 5), (0.5 * d1 + TAU_D, 4)];
    }
    let mut inset = Panel {
        title: "equal rates".into(),
        x_label: "t (s)".into(),
        y_label: "V (cm³)".into(),
        ..Default::default()
    };
    for &(o, a, c, dashed) in &[(d1, 45.0, 4, false), (d2, 0.0, 5, true)] {
        let recs: Vec<&Record> = records
            .iter()
            .filter(|r| {
                System::of(r) == System::of_parts(Container::Silo, o, a)
                    && r.outcome == Outcome::Finished
            })
            .collect();
        if !recs.is_empty() {
            inset.series.push(Series {
                points: mean_discharge(&recs, 0),
                colour: c,
                line: true,
                dashed,
                ..Default::default()
            });
        }
    }
    if !inset.series.is_empty() {
        f8[1].inset = Some(Box::new(inset));
    }
    f8
}

/// How far apart the equivalent openings are, per layer: mean |Δv_z| / mean v_z
/// inside and outside D/2 (a Markdown table; empty without both profiles).
fn equal_openings_notes(profiles: &[Profile], (d1, d2): (Real, Real), d: Real) -> String {
    // How far apart the equivalent openings are, per layer: mean |Δv_z| / mean v_z.
    let mut notes = String::new();
    if let (Some(p), Some(q)) = (find(profiles, d1, 45.0), find(profiles, d2, 0.0)) {
        let _ = writeln!(
            notes,
            "Equal effective openings, D = {d1} d at 45° against D = {d2} d at 0° (mean over bins of |Δv_z|; noise alone makes it positive):\n"
        );
        let _ = writeln!(notes, "| layer | mean abs. difference of v_z, \\|x\\| < D/2 | same, \\|x\\| ≥ D/2 (to 10 d) |");
        let _ = writeln!(notes, "| --- | --- | --- |");
        for s in 0..p.vz.len() {
            let diff = |inner: bool| {
                let mut v = vec![];
                let mut m = vec![];
                for b in 0..p.x.len() {
                    let x = p.x[b];
                    if (x < 0.5 * d1 * d) == inner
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
    notes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::System;
    use crate::engine::geometry::Container;

    #[test]
    fn the_edge_value_is_the_bin_just_inside_the_outlet() {
        let d = 1e-3;
        let w = 0.5 * d;
        let bins = 20;
        let p = Profile {
            system: System::of_parts(Container::Silo, 5.0, 0.0),
            realisations: 1,
            x: (0..bins).map(|b| (b as Real + 0.5) * w).collect(),
            slices: vec![0.0, 2.0 * d],
            vz: vec![(0..bins).map(|b| b as Real).collect()],
            vx: vec![(0..bins).map(|b| -(b as Real)).collect()],
            vz_se: vec![vec![Real::NAN; bins]],
            vx_se: vec![vec![Real::NAN; bins]],
            each_vz: vec![],
            window: None,
        };
        // D = 5 d: x = D/2 = 2.5 d is the edge between bins 4 and 5: bin 4 (inside).
        assert_eq!(at_se(&p, 0, true, 0.5 * 5.0 * d).0, 4.0);
        // D = 5.5 d: 2.75 d lies inside bin 5.
        assert_eq!(at_se(&p, 0, true, 0.5 * 5.5 * d).0, 5.0);
        // D = 6 and 7 d: edges, bins 5 and 6.
        assert_eq!(at_se(&p, 0, false, 0.5 * 6.0 * d).0, -5.0);
        assert_eq!(at_se(&p, 0, true, 0.5 * 7.0 * d).0, 6.0);
        assert_eq!(at_se(&p, 0, true, 0.0).0, 0.0);
        // Beyond the last bin: the last bin.
        assert_eq!(at_se(&p, 0, true, 50.0 * d).0, 19.0);
    }
}
