//! The speed–accuracy chart and tables: `figures/speed_accuracy.svg`,
//! `tables/speed_accuracy.csv` and the measured wall times.

use super::point::{verdict, Point};
use super::study::Study;
use crate::engine::geometry::Container;
use crate::math::Real;

/// The chart: ΔW/W (signed, ± 1 SE) against the cost per discharge on the silo at α = 0
/// (where every knob is turned), one series per knob (a colour each), the ±3%
/// equivalence margin shaded, the reference drawn last as a large open diamond (points
/// identical to it, or nearly, show inside it), and each point of a knob with several
/// named by its value, except near the reference where they would crowd it; the
/// Pareto front (by |ΔW|) is in the table.
pub fn chart(study: &Study) -> Result<String, String> {
    use crate::analysis::fmt_f;
    use crate::plot::{render, Band, Panel, Series, Shape};
    let Some(base) = study.points.iter().find(|p| {
        p.variant == "reference"
            && p.rates.system.container == Container::Silo
            && p.rates.system.angle_deg == 0.0
    }) else {
        return Err("no reference on the silo at α = 0".into());
    };
    let system = base.rates.system;
    let mine: Vec<&Point> = study
        .points
        .iter()
        .filter(|p| p.rates.system == system)
        .collect();
    // Costs span a factor of 30 and crowd at the cheap end: a log axis.
    let xy = |p: &Point| {
        (
            p.cost_ratio.log10(),
            100.0 * p.deviation.0,
            100.0 * p.deviation.1,
        )
    };
    let margin = 100.0 * super::W_MARGIN;
    let mut panel = Panel {
        title: format!("silo, D = {} d, α = 0: ΔW/W against cost", system.outlet_d),
        x_label: format!(
            "cost / reference ({} × 10⁹ grain-steps)",
            fmt_f(base.cost * 1e-9, 2)
        ),
        y_label: "ΔW / W (%), ± 1 SE".into(),
        x_log10: true,
        bands: vec![Band {
            y: (-margin, margin),
            label: format!("±{}%: equivalent", fmt_f(margin, 0)),
        }],
        ..Default::default()
    };
    let mut knobs: Vec<&str> = vec![];
    for p in &mine {
        if p.variant != "reference" && !knobs.contains(&p.knob.as_str()) {
            knobs.push(&p.knob);
        }
    }
    for (k, knob) in knobs.iter().enumerate() {
        let mut pts: Vec<&Point> = mine
            .iter()
            .filter(|p| p.variant != "reference" && p.knob == *knob)
            .copied()
            .collect();
        pts.sort_by(|a, b| a.cost_ratio.total_cmp(&b.cost_ratio));
        if pts.len() > 1 {
            let names = names(&pts);
            panel.notes.extend(
                pts.iter()
                    .zip(names)
                    .filter(|(p, _)| (p.cost_ratio - 1.0).abs() > NEAR_REFERENCE)
                    .map(|(p, name)| note(p, name, &mine)),
            );
        }
        panel.series.push(Series {
            label: knob.to_string(),
            points: pts.iter().map(|p| xy(p)).collect(),
            colour: 1 + k % (crate::plot::PALETTE.len() - 1),
            line: false,
            dashed: false,
            markers: Some(k % 2 == 0),
            shape: [Shape::Circle, Shape::Triangle, Shape::Square][k % 3],
        });
    }
    panel.series.push(Series {
        label: "reference".into(),
        points: vec![xy(base)],
        colour: 0,
        line: false,
        dashed: false,
        markers: Some(false),
        shape: Shape::Diamond,
    });
    render(&[panel], 1, 640, 640)
}

/// Points within this cost ratio of the reference's are not named: they sit in its
/// marker, and their knobs' legend entries name them.
const NEAR_REFERENCE: Real = 0.05;

/// The names of one knob's points: each value up to any comma or parenthesis ("0.1
/// T_R"); where they all begin alike, less the words they all share at either end
/// ("1e7 Pa at 0.2 of its T_R" and "1e7 Pa at 0.4 of its T_R" are "0.2" and "0.4": the
/// legend names the knob, and the caption says what its values are).
fn names(pts: &[&Point]) -> Vec<String> {
    let short: Vec<Vec<&str>> = pts
        .iter()
        .map(|p| {
            let v = p.value.split([',', '(']).next().unwrap_or(&p.value);
            v.split_whitespace().collect()
        })
        .collect();
    let shortest = short.iter().map(Vec::len).min().unwrap_or(0);
    let at_start = |i: usize| short.iter().all(|w| w[i] == short[0][i]);
    let at_end = |i: usize| {
        let first = short[0][short[0].len() - 1 - i];
        short.iter().all(|w| w[w.len() - 1 - i] == first)
    };
    let head = (0..shortest)
        .take_while(|&i| at_start(i))
        .count()
        .min(shortest.saturating_sub(1));
    let tail = if head == 0 {
        0
    } else {
        (0..shortest - head - 1).take_while(|&i| at_end(i)).count()
    };
    short
        .iter()
        .map(|w| w[head..w.len() - tail].join(" "))
        .collect()
}

/// A point's name beside it, on the side where the nearest other point at about its
/// height (within 1.5 points of ΔW/W) is farther.
fn note(p: &Point, text: String, all: &[&Point]) -> crate::plot::Note {
    use crate::plot::{Note, Side};
    let y = |q: &Point| 100.0 * q.deviation.0;
    // The ends of the x range count as neighbours: there the figure ends.
    let xs = all
        .iter()
        .map(|q| q.cost_ratio.log10())
        .filter(|x| x.is_finite());
    let ends = [
        xs.clone().fold(Real::MAX, Real::min),
        xs.fold(Real::MIN, Real::max),
    ];
    let nearest = |right: bool| {
        all.iter()
            .filter(|q| q.variant != p.variant && (y(q) - y(p)).abs() < 1.5)
            .map(|q| q.cost_ratio.log10())
            .chain(ends)
            .map(|x| x - p.cost_ratio.log10())
            .filter(|&dx| if right { dx >= 0.0 } else { dx <= 0.0 })
            .map(Real::abs)
            .fold(Real::INFINITY, Real::min)
    };
    let side = if nearest(true) >= nearest(false) {
        Side::Right
    } else {
        Side::Left
    };
    Note {
        at: (p.cost_ratio.log10(), y(p)),
        text,
        side,
    }
}

/// The table behind the chart, one row per point.
pub fn table(study: &Study) -> String {
    use crate::analysis::{container_name, fmt_e};
    use std::fmt::Write as _;
    let mut csv = String::from(
        "variant,knob,value,container,outlet_d,angle_deg,realisations,finished,jammed,other,\
         rate_mean_m3_s,rate_se_m3_s,rate_mean_grains_s,rate_se_grains_s,deviation,deviation_se,deviation_h90,equivalence,jam_p,cost_grain_steps,\
         settle_grain_steps,cost_ratio,identical_to_reference,verdict,pareto\n",
    );
    for p in &study.points {
        let s = &p.rates;
        let _ = writeln!(
            csv,
            "{},\"{}\",\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.variant,
            p.knob,
            p.value,
            container_name(s.system.container),
            s.system.outlet_d,
            s.system.angle_deg,
            s.realisations,
            s.finished,
            s.jammed,
            s.other,
            fmt_e(s.mean),
            fmt_e(s.se),
            crate::analysis::fmt_f(s.grains_per_s(s.mean), 1),
            crate::analysis::fmt_f(s.grains_per_s(s.se), 1),
            fmt_e(p.deviation.0),
            fmt_e(p.deviation.1),
            fmt_e(p.deviation_h90),
            p.equivalence.word(),
            crate::analysis::fmt_f(p.jam_p, 4),
            p.cost,
            p.settle_cost,
            crate::analysis::fmt_f(p.cost_ratio, 4),
            p.identical,
            verdict(study, p),
            p.pareto
        );
    }
    csv
}

/// Measured wall times (median per point), when the run's timings are present. Not
/// hashed: they differ from run to run and machine to machine.
pub fn wall_table(study: &Study) -> Option<String> {
    use crate::analysis::container_name;
    use std::fmt::Write as _;
    if study.points.iter().all(|p| p.wall.is_none()) {
        return None;
    }
    let mut csv = String::from(
        "variant,container,outlet_d,angle_deg,realisations,median_wall_s,median_grain_steps,grain_steps_per_s\n",
    );
    for p in &study.points {
        let s = &p.rates.system;
        let w = p.wall.unwrap_or(Real::NAN);
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{:.1},{},{:.3e}",
            p.variant,
            container_name(s.container),
            s.outlet_d,
            s.angle_deg,
            p.rates.realisations,
            w,
            p.run_cost,
            p.run_cost / w
        );
    }
    Some(csv)
}
