//! The speed–accuracy chart and tables: `figures/speed_accuracy.svg`,
//! `tables/speed_accuracy.csv` and the measured wall times.

use super::point::{verdict, Point};
use super::study::Study;
use crate::engine::geometry::Container;
use crate::math::Real;

/// The chart: ΔW/W (signed, ± 1 SE) against the cost per discharge on the silo at α = 0
/// (where every knob is turned), one series per knob (a colour each), the reference
/// marked; the Pareto front (by |ΔW|) is in the table.
pub fn chart(study: &Study) -> Result<String, String> {
    use crate::analysis::fmt_f;
    use crate::plot::{render, Panel, Series, Shape};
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
    let xy = |p: &Point| (p.cost_ratio, 100.0 * p.deviation.0, 100.0 * p.deviation.1);
    let mut panel = Panel {
        title: format!(
            "silo, D = {} d, α = 0: error in W against cost per discharge",
            system.outlet_d
        ),
        x_label: format!(
            "cost per discharge / the reference's ({} × 10⁹ grain-steps)",
            fmt_f(base.cost * 1e-9, 2)
        ),
        y_label: "ΔW / W (%), ± 1 SE".into(),
        ..Default::default()
    };
    let mut knobs: Vec<&str> = vec![];
    for p in &mine {
        if p.variant != "reference" && !knobs.contains(&p.knob.as_str()) {
            knobs.push(&p.knob);
        }
    }
    panel.series.push(Series {
        label: "reference (0.05 T_R)".into(),
        points: vec![xy(base)],
        colour: 0,
        line: false,
        dashed: false,
        markers: Some(true),
        shape: Default::default(),
    });
    for (k, knob) in knobs.iter().enumerate() {
        let mut pts: Vec<(Real, Real, Real)> = mine
            .iter()
            .filter(|p| p.variant != "reference" && p.knob == *knob)
            .map(|p| xy(p))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        panel.series.push(Series {
            label: knob.to_string(),
            points: pts,
            colour: 1 + k % (crate::plot::PALETTE.len() - 1),
            line: false,
            dashed: false,
            markers: Some(k % 2 == 0),
            shape: [Shape::Circle, Shape::Triangle, Shape::Square][k % 3],
        });
    }
    render(&[panel], 1, 900, 560)
}

/// The table behind the chart, one row per point.
pub fn table(study: &Study) -> String {
    use crate::analysis::{container_name, fmt_e};
    use std::fmt::Write as _;
    let mut csv = String::from(
        "variant,knob,value,container,outlet_d,angle_deg,realisations,finished,jammed,other,\
         rate_mean_m3_s,rate_se_m3_s,deviation,deviation_se,deviation_h90,equivalence,jam_p,cost_grain_steps,\
         settle_grain_steps,cost_ratio,identical_to_reference,verdict,pareto\n",
    );
    for p in &study.points {
        let s = &p.rates;
        let _ = writeln!(
            csv,
            "{},\"{}\",\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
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
            fmt_e(p.deviation.0),
            fmt_e(p.deviation.1),
            fmt_e(p.deviation_h90),
            p.equivalence.word(),
            crate::analysis::fmt_f(p.jam_p, 4),
            p.cost,
            p.settle_cost,
            crate::analysis::fmt_f(p.cost_ratio, 4),
            p.identical,
            verdict(p),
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
