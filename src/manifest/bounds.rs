//! What a value may be: the documented range of every real field, the largest counts
//! and costs, and what a name that becomes a path may hold. Validation, the reference
//! (`docs/manifest.md`) and the command line's options read the same table.

use crate::engine::material::{Elasticity, Material};
use crate::math::Real;
use crate::protocol::Protocol;

/// What a name that becomes a path or a shell word may be: [`is_word`].
pub const WORD: &str = "a word of ASCII letters, digits, '.', '_' and '-' that starts with a \
                        letter or digit (it becomes a folder name)";

/// Whether `s` matches `[A-Za-z0-9][A-Za-z0-9._-]*` (at most 64 characters): safe as
/// a file name and as a shell word, never `.`, `..` or a path.
pub fn is_word(s: &str) -> bool {
    let mut c = s.chars();
    s.len() <= 64
        && c.next().is_some_and(|c| c.is_ascii_alphanumeric())
        && c.all(|c| c.is_ascii_alphanumeric() || "._-".contains(c))
}

/// Most grains in one realisation (memory: about 1 kB a grain with its lists).
pub const MAX_GRAINS: i64 = 1_000_000;
/// Most realisations a tier may plan (memory of the plan, and the folder's size).
pub const MAX_REALISATIONS: u128 = 1_000_000;
/// Most grain-steps one realisation may cost, estimated as grains × (longest
/// settling plus longest discharge) / Δt: 1e12 is about 14 hours of one core at 20 M
/// grain-steps/s (the paper's realisation is at most 1.4e11).
pub const MAX_GRAIN_STEPS: Real = 1e12;

/// The documented range of every real-valued field: (field, low, high, low included).
/// Lengths in d, times in s, energies in J, speeds in m/s.
pub(super) const RANGES: [(&str, Real, Real, bool, &str); 18] = [
    ("grain_diameter", 1e-5, 0.1, true, " m"),
    ("material.density", 100.0, 1e5, true, " kg/m³"),
    ("material.young", 1e4, 1e12, true, " Pa"),
    ("cell.width_d", 0.0, 1e4, false, " d"),
    ("cell.gap_d", 1.0, 4.0, false, " d"),
    ("cell.bevel_run_d", 0.0, 10.0, true, " d"),
    ("dt_fraction", 1e-3, 1.0, true, " Rayleigh times"),
    ("skin_d", 0.0, 2.0, false, " d"),
    ("max_overlap_d", 0.0, 0.5, false, " d"),
    ("kinetic_energy", 0.0, 1e3, false, " J"),
    ("settle_speed", 0.0, 10.0, false, " m/s"),
    ("settle_time_max", 0.0, 100.0, false, " s"),
    ("record_interval", 1e-4, 100.0, true, " s"),
    ("jam_interval", 1e-4, 100.0, true, " s"),
    ("discharge_time_max", 0.0, 1000.0, false, " s"),
    ("removal_depth_d", 0.0, 100.0, false, " d"),
    ("exit_sample", 0.0, 100.0, false, " s"),
    ("frames.interval", 1e-4, 100.0, true, " s"),
];

/// Whether `x` lies in the documented range of the real field `field` (its last path
/// component looked up in the table; a field the table lacks has no range), else the
/// range as words, e.g. `(0, 2] d`. The command line checks its options against the
/// same table: `--skin` is a manifest's `skin_d`, `--dt-fraction` its `dt_fraction`.
///
/// ```
/// use silo::manifest::in_range;
/// assert!(in_range("protocol.skin_d", 0.2).is_ok());
/// assert_eq!(in_range("skin_d", f64::NAN).unwrap_err(), "(0, 2] d");
/// ```
pub fn in_range(field: &str, x: Real) -> Result<(), String> {
    let key = field.rsplit('.').next().unwrap_or(field);
    let key = if field.ends_with("frames.interval") {
        "frames.interval"
    } else {
        key
    };
    let Some(&(_, lo, hi, closed, unit)) = RANGES
        .iter()
        .find(|(f, ..)| *f == key || f.rsplit('.').next() == Some(key))
    else {
        return Ok(());
    };
    let ok = x.is_finite() && (if closed { x >= lo } else { x > lo }) && x <= hi;
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{}{lo}, {hi}]{unit}",
            if closed { "[" } else { "(" }
        ))
    }
}

/// A realisation's estimated cost in grain-steps: grains × (longest settling +
/// longest discharge) / Δt.
pub fn estimated_grain_steps(protocol: &Protocol, material: &Material) -> Real {
    let p = protocol;
    p.grain_steps(material, p.settle_time_max + p.discharge_time_max)
}

/// Checks a realisation's derived values (after the tier's and variant's changes):
/// what no single field can bound. Err: (what, value, allowed range).
pub(super) fn check_derived(
    protocol: &Protocol,
    material: &Material,
    width_d: Real,
) -> Result<(), (&'static str, String, String)> {
    let p = protocol;
    let walls = material
        .wall_materials()
        .filter_map(|(_, w)| match w.elasticity {
            Elasticity::Elastic { young, .. } => Some(("the walls' Young's modulus (Pa)", young)),
            Elasticity::Rigid => None,
        });
    for (what, young) in [("Young's modulus (Pa)", material.young)]
        .into_iter()
        .chain(walls)
    {
        if !(young.is_finite() && (1e4..=1e12).contains(&young)) {
            return Err((what, young.to_string(), "[10000, 1000000000000]".into()));
        }
    }
    if !(width_d.is_finite() && width_d <= 1e4) {
        return Err(("cell width (d)", width_d.to_string(), "<= 10000".into()));
    }
    if p.grains as i64 > MAX_GRAINS {
        return Err(("grains", p.grains.to_string(), format!("<= {MAX_GRAINS}")));
    }
    if p.record_interval > p.settle_time_max.min(p.discharge_time_max) {
        return Err((
            "record_interval (s)",
            p.record_interval.to_string(),
            format!(
                "<= the longest settling and discharge, here {} s",
                p.settle_time_max.min(p.discharge_time_max)
            ),
        ));
    }
    if let Some(e) = p.clogging.and_then(|c| c.exit_sample) {
        if e > p.record_interval {
            return Err((
                "clogging.exit_sample (s)",
                e.to_string(),
                format!("<= the record interval, here {} s", p.record_interval),
            ));
        }
    }
    if p.jam_interval > p.discharge_time_max {
        return Err((
            "jam_interval (s)",
            p.jam_interval.to_string(),
            format!("<= the longest discharge, here {} s", p.discharge_time_max),
        ));
    }
    let cost = estimated_grain_steps(p, material);
    if !(cost.is_finite() && cost <= MAX_GRAIN_STEPS) {
        return Err((
            "estimated cost (grain-steps = grains × (longest settling + longest discharge) / Δt)",
            format!("{cost:.3e}"),
            format!("<= {MAX_GRAIN_STEPS:e} (about 14 hours of one core)"),
        ));
    }
    Ok(())
}
