//! `figures/clogging.svg`: ⟨s⟩ against D and against D + δk d, per angle, on a log
//! scale, with the 95% intervals and the flat silo's exp(C D²) fit.

use super::collapse::dk_input;
use super::study::Study;
use crate::analysis::container_name;
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::plot::{Panel, Series, Shape};

/// log₁₀ of an interval as (centre, half-height): the larger of its two sides, so the
/// bar holds the whole interval (NaN where ⟨s⟩ is not finite).
fn log_bar(m: (Real, Real, Real)) -> (Real, Real) {
    let (c, lo, hi) = (libm::log10(m.0), libm::log10(m.1), libm::log10(m.2));
    if !c.is_finite() {
        return (Real::NAN, 0.0);
    }
    let h = (c - lo).max(hi - c);
    (c, if h.is_finite() { h } else { 0.0 })
}

/// One panel: every angle's ⟨s⟩ at D + `effective`·δk, the flat silo's fit dashed.
fn panel(s: &Study, effective: bool, tier: &str) -> Panel {
    let mut p = Panel {
        title: if effective {
            format!("{tier}: against D + δk d (δk: inputs)")
        } else {
            format!("{tier}: ⟨s⟩ against D, 95% bars")
        },
        x_label: if effective {
            "D + δk d (d)".into()
        } else {
            "D (d)".into()
        },
        y_label: "log₁₀ ⟨s⟩ (grains)".into(),
        ..Default::default()
    };
    let curves = super::sizes::curves(&s.points);
    for (k, &(c, a)) in curves.iter().enumerate() {
        let dk = if effective { dk_input(c, a) } else { Some(0.0) };
        let Some(dk) = dk else { continue };
        let points = s
            .points
            .iter()
            .zip(&s.tails)
            .filter(|(p, _)| (p.system.container, p.system.angle_deg) == (c, a))
            .map(|(p, t)| {
                let (y, h) = log_bar(p.reported_mean(t.3).0);
                (p.system.outlet_d + dk, y, h)
            })
            .collect();
        p.series.push(Series {
            label: format!("{} {a}°", container_name(c)),
            points,
            colour: k,
            line: true,
            markers: Some(c == Container::Silo),
            shape: if c == Container::Silo {
                Shape::Circle
            } else {
                Shape::Triangle
            },
            ..Default::default()
        });
    }
    let flat = s
        .forms
        .iter()
        .find(|(c, _)| *c == (Container::Silo, 0.0))
        .and_then(|(_, f)| f.exp);
    let range = s
        .points
        .iter()
        .filter(|p| (p.system.container, p.system.angle_deg) == (Container::Silo, 0.0))
        .map(|p| p.system.outlet_d)
        .fold((Real::MAX, Real::MIN), |(lo, hi), d| (lo.min(d), hi.max(d)));
    if let Some(fit) = flat {
        let steps = 40;
        let points = (0..=steps)
            .map(|i| {
                let x = range.0 + (range.1 - range.0) * i as Real / steps as Real;
                (x, fit.ln_mean(x) / std::f64::consts::LN_10, 0.0)
            })
            .collect();
        p.series.push(Series {
            label: "silo 0°, exp(C D²)".into(),
            points,
            colour: 7,
            line: true,
            dashed: true,
            ..Default::default()
        });
    }
    p
}

/// The figure's two panels of one tier folder: against D, against D + δk d.
pub fn panels(s: &Study, tier: &str) -> [Panel; 2] {
    [panel(s, false, tier), panel(s, true, tier)]
}
