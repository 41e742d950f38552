//! Validation: every check a manifest passes before anything runs, and
//! [`ManifestError`], whose message names the file, the place and the allowed range.

use super::bounds::{in_range, is_word, MAX_GRAINS, MAX_REALISATIONS, WORD};
use super::overrides::Value;
use super::plan::{planned_count, selection};
use super::{Loaded, Manifest, Overrides, Tier, Variant, VERSION};
use crate::engine::material::Elasticity;
use crate::math::Real;
use std::path::{Path, PathBuf};

/// A manifest that cannot be used; the message names the file, the place and the
/// allowed range.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The manifest's path.
        file: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// RON syntax error, unknown or missing field, wrong type.
    #[error("{file}:{line}:{col}: {message}")]
    Parse {
        /// The manifest's path.
        file: PathBuf,
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        col: usize,
        /// RON's message.
        message: String,
    },
    /// A value outside its allowed range.
    #[error("{file}: {field} = {value} is out of range: {range}")]
    Value {
        /// The manifest's path.
        file: PathBuf,
        /// The field, as a path (`systems[0].outlets_d[1]`).
        field: String,
        /// The value given.
        value: String,
        /// The allowed range.
        range: String,
    },
    /// The tier asked for does not exist.
    #[error("{file}: tier `{tier}` does not exist; the manifest has: {available}")]
    NoTier {
        /// The manifest's path.
        file: PathBuf,
        /// The tier asked for.
        tier: String,
        /// The tiers it has.
        available: String,
    },
}

/// A value as an error shows it: a number longer than 24 characters (Rust writes 1e300
/// as 301 digits) in exponent form, `1e300`; anything else as it is.
fn shown(value: &dyn std::fmt::Display) -> String {
    let text = value.to_string();
    match text.parse::<f64>() {
        Ok(x) if text.len() > 24 => format!("{x:e}"),
        _ => text,
    }
}

/// A real as the manifest would write it: plain when short, else in e-notation.
fn num(x: Real) -> String {
    let plain = x.to_string();
    if plain.len() <= 12 {
        plain
    } else {
        format!("{x:e}")
    }
}

/// Every check, in order; the first that fails gives the error.
pub(super) fn validate(m: &Manifest, path: &Path) -> Result<(), ManifestError> {
    let ck = Check { path };
    check_names(m, &ck)?;
    check_material(m, &ck)?;
    check_cell(m, &ck)?;
    check_protocol(m, &ck)?;
    check_systems(m, &ck)?;
    check_frames(m, &ck)?;
    check_tiers(m, &ck)?;
    check_variants(m, &ck)?;
    check_plans(m, &ck)
}

/// The error of a manifest whose `version` this engine does not read.
pub(super) fn bad_version(path: &Path, version: u32) -> ManifestError {
    ManifestError::Value {
        file: path.to_path_buf(),
        field: "version".into(),
        value: version.to_string(),
        range: format!(
            "this engine reads version {VERSION} (and version 1, converted as it is read)"
        ),
    }
}

/// Where a check's error points: the manifest's file.
struct Check<'a> {
    path: &'a Path,
}

impl Check<'_> {
    /// `field = value` is outside `range`.
    fn bad(
        &self,
        field: &str,
        value: &dyn std::fmt::Display,
        range: &str,
    ) -> Result<(), ManifestError> {
        Err(ManifestError::Value {
            file: self.path.to_path_buf(),
            field: field.to_string(),
            value: shown(value),
            range: range.to_string(),
        })
    }

    /// `field`'s value `x` is in its [`RANGES`] entry.
    fn range(&self, field: &str, x: Real) -> Result<(), ManifestError> {
        match in_range(field, x) {
            Ok(()) => Ok(()),
            Err(r) => self.bad(field, &num(x), &r),
        }
    }
}

/// The format version and the names that become paths: the experiment's and the tiers'.
fn check_names(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    if m.version != VERSION {
        return Err(bad_version(ck.path, m.version));
    }
    if !is_word(&m.name) {
        return ck.bad("name", &format!("{:?}", m.name), WORD);
    }
    for name in m.tiers.keys() {
        if !is_word(name) {
            return ck.bad(&format!("tiers.{name:?}"), &format!("{name:?}"), WORD);
        }
    }
    Ok(())
}

/// The grain diameter and the material (SPEC §3), the walls' own and each wall kind's
/// where given.
fn check_material(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    ck.range("grain_diameter", m.grain_diameter)?;
    if let Err((field, value, range)) = m.material.validate() {
        return ck.bad(&format!("material.{field}"), &value, range);
    }
    ck.range("material.density", m.material.density)?;
    ck.range("material.young", m.material.young)?;
    let mut friction = vec![("material.friction".to_string(), m.material.friction)];
    for (at, w) in m.material.wall_materials() {
        if let Elasticity::Elastic { young, .. } = w.elasticity {
            ck.range(&format!("material.{at}.young"), young)?;
        }
        friction.push((format!("material.{at}.friction"), w.friction));
    }
    for (field, mu) in friction {
        if mu > 10.0 {
            return ck.bad(&field, &mu, "[0, 10]");
        }
    }
    Ok(())
}

/// The cell's sizes.
fn check_cell(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    let c = &m.cell;
    if !(c.gap_d > 1.0 && c.gap_d <= 4.0) {
        return ck.bad(
            "cell.gap_d",
            &c.gap_d,
            "(1, 4] (wider than a grain, at most a few grains: quasi-2D)",
        );
    }
    ck.range("cell.bevel_run_d", c.bevel_run_d)?;
    ck.range("cell.width_d", c.width_d)?;
    Ok(())
}

/// The protocol's counts and values, and the frames' counts.
fn check_protocol(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    let p = &m.protocol;
    let counts = [
        ("protocol.grains", p.grains, 1, MAX_GRAINS),
        ("protocol.end_count", p.end_count, 1, MAX_GRAINS),
        ("frames.count", m.frames.count, 0, 100_000),
        ("frames.skip", m.frames.skip, 0, 100_000),
        (
            "frames.profile_realisations",
            m.frames.profile_realisations,
            0,
            100_000,
        ),
        (
            "frames.mcap_realisations",
            m.frames.mcap_realisations,
            0,
            100_000,
        ),
    ];
    for (field, v, min, max) in counts {
        if v < min || v > max {
            return ck.bad(field, &v, &format!("an integer in [{min}, {max}]"));
        }
    }
    if let Some(c) = p.clogging {
        if !(1..=100_000).contains(&c.avalanches) {
            return ck.bad(
                "protocol.clogging.avalanches",
                &c.avalanches,
                "an integer in [1, 100000]",
            );
        }
        if let Some(e) = c.exit_sample {
            ck.range("protocol.clogging.exit_sample", e)?;
        }
    }
    ck.range("protocol.dt_fraction", p.dt_fraction)?;
    if let Some((lo, hi)) = m.frames.profile_window {
        if !((0.0..1.0).contains(&lo) && lo < hi && hi <= 1.0) {
            return ck.bad(
                "frames.profile_window",
                &format!("({lo}, {hi})"),
                "(lo, hi) with 0 <= lo < hi <= 1 (fractions of the discharge)",
            );
        }
    }
    for (f, v) in [
        ("protocol.skin_d", p.skin_d),
        ("protocol.max_overlap_d", p.max_overlap_d),
        ("protocol.kinetic_energy", p.kinetic_energy),
        ("protocol.settle_speed", p.settle_speed),
        ("protocol.settle_time_max", p.settle_time_max),
        ("protocol.record_interval", p.record_interval),
        ("protocol.jam_interval", p.jam_interval),
        ("protocol.discharge_time_max", p.discharge_time_max),
        ("protocol.removal_depth_d", p.removal_depth_d),
        ("frames.interval", m.frames.interval),
    ] {
        ck.range(f, v)?;
    }
    if p.end_count >= p.grains {
        return ck.bad(
            "protocol.end_count",
            &p.end_count,
            &format!("< protocol.grains = {}", p.grains),
        );
    }
    Ok(())
}

/// The systems: outlets and angles, each outlet fitting every tier's width.
fn check_systems(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    let c = &m.cell;
    if m.systems.is_empty() {
        return ck.bad("systems", &"[]", "at least one system");
    }
    for (k, s) in m.systems.iter().enumerate() {
        if s.realisations < 1 || s.realisations > 100_000 {
            return ck.bad(
                &format!("systems[{k}].realisations"),
                &s.realisations,
                "an integer in [1, 100000]",
            );
        }
        for (x, list) in [("outlets_d", &s.outlets_d), ("angles_deg", &s.angles_deg)] {
            if let Some(j) = (1..list.len()).find(|&j| list[..j].contains(&list[j])) {
                return ck.bad(
                    &format!("systems[{k}].{x}[{j}]"),
                    &list[j],
                    "a value not already in the list",
                );
            }
        }
        if s.outlets_d.is_empty() || s.angles_deg.is_empty() {
            return ck.bad(
                &format!("systems[{k}]"),
                &"no outlets or no angles",
                "at least one of each",
            );
        }
        for (j, &d) in s.outlets_d.iter().enumerate() {
            if !(d > 1.0 && d.is_finite()) {
                return ck.bad(&format!("systems[{k}].outlets_d[{j}]"), &d, "> 1 (D > d)");
            }
            let min_w = d + 2.0 * c.bevel_run_d + 4.0;
            for (f, w) in [("cell.width_d", c.width_d)].into_iter().chain(
                m.tiers
                    .iter()
                    .filter_map(|(n, t)| t.set.width_d.map(|w| (n.as_str(), w))),
            ) {
                if !(w >= min_w && w.is_finite()) {
                    let field = if f == "cell.width_d" {
                        f.to_string()
                    } else {
                        format!("tiers.{f}.width_d")
                    };
                    return ck.bad(&field, &w, &format!(">= D + 2τ + 4 = {min_w} for D = {d}"));
                }
            }
        }
        for (j, &a) in s.angles_deg.iter().enumerate() {
            if !(0.0..90.0).contains(&a) {
                return ck.bad(
                    &format!("systems[{k}].angles_deg[{j}]"),
                    &a,
                    "[0, 90) degrees",
                );
            }
        }
    }
    Ok(())
}

/// The frames skipped, at most those recorded.
fn check_frames(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    if m.frames.skip > m.frames.count {
        return ck.bad(
            "frames.skip",
            &m.frames.skip,
            &format!("<= frames.count = {}", m.frames.count),
        );
    }
    Ok(())
}

/// The tiers: the paper tier overrides nothing; each override in range; subsets of the systems' values; variants by name.
fn check_tiers(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    let names: Vec<&str> = m.variants.iter().map(|v| v.name.as_str()).collect();
    match m.tiers.get("paper") {
        None => {
            return ck.bad(
                "tiers",
                &"no `paper` tier",
                "a `paper` tier (the paper's counts) must exist",
            )
        }
        Some(t)
            if *t
                != Tier {
                    description: t.description.clone(),
                    ..Tier::default()
                } =>
        {
            return ck.bad(
                "tiers.paper",
                &"overrides",
                "the paper tier overrides nothing",
            );
        }
        _ => {}
    }
    for (name, t) in &m.tiers {
        check_tier(m, name, t, ck)?;
    }
    for (name, t) in &m.tiers {
        check_tier_variants(name, t, &names, ck)?;
    }
    Ok(())
}

/// One tier's counts, overrides and subsets of the systems' outlets and angles.
fn check_tier(m: &Manifest, name: &str, t: &Tier, ck: &Check<'_>) -> Result<(), ManifestError> {
    let f = |x: &str| format!("tiers.{name}.{x}");
    for (x, v, min, max) in [
        ("realisations", t.realisations, 1, 100_000),
        ("frames", t.frames, 0, 100_000),
        ("frames_skip", t.frames_skip, 0, 100_000),
        ("profile_realisations", t.profile_realisations, 0, 100_000),
        ("mcap_realisations", t.mcap_realisations, 0, 100_000),
    ] {
        if let Some(v) = v {
            if v < min || v > max {
                return ck.bad(&f(x), &v, &format!("an integer in [{min}, {max}]"));
            }
        }
    }
    check_overrides(m, &t.set, &format!("tiers.{name}"), ck)?;
    let (tp, _) = m.values(t, None);
    if tp.end_count >= tp.grains {
        return ck.bad(
            &f("end_count"),
            &tp.end_count,
            &format!("< grains = {}", tp.grains),
        );
    }
    let all_outlets: Vec<Real> = m.systems.iter().flat_map(|s| s.outlets_d.clone()).collect();
    let all_angles: Vec<Real> = m
        .systems
        .iter()
        .flat_map(|s| s.angles_deg.clone())
        .collect();
    for (x, sub, all) in [
        ("outlets_d", &t.outlets_d, &all_outlets),
        ("angles_deg", &t.angles_deg, &all_angles),
    ] {
        if let Some(sub) = sub {
            for (j, v) in sub.iter().enumerate() {
                if sub[..j].contains(v) {
                    return ck.bad(
                        &format!("tiers.{name}.{x}[{j}]"),
                        v,
                        "a value not already in the list",
                    );
                }
                if !all.contains(v) {
                    return ck.bad(
                        &format!("tiers.{name}.{x}[{j}]"),
                        v,
                        "one of the systems' values",
                    );
                }
            }
        }
    }
    let count = t.frames.unwrap_or(m.frames.count);
    let skip = t.frames_skip.unwrap_or(m.frames.skip);
    if skip > count {
        return ck.bad(&f("frames_skip"), &skip, &format!("<= frames = {count}"));
    }
    Ok(())
}

/// The variants tier `name` selects: each one of `names`, none twice.
fn check_tier_variants(
    name: &str,
    t: &Tier,
    names: &[&str],
    ck: &Check<'_>,
) -> Result<(), ManifestError> {
    let sel = t.variants.as_deref().unwrap_or_default();
    for (j, v) in sel.iter().enumerate() {
        if sel[..j].contains(v) {
            return ck.bad(
                &format!("tiers.{name}.variants[{j}]"),
                &format!("{v:?}"),
                "a variant not already in the list",
            );
        }
        if !names.contains(&v.as_str()) {
            return ck.bad(
                &format!("tiers.{name}.variants[{j}]"),
                &format!("{v:?}"),
                "one of the variants' names",
            );
        }
    }
    Ok(())
}

/// The variants: names, systems, overrides and factors that leave a usable scene in every tier.
fn check_variants(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    let names: Vec<&str> = m.variants.iter().map(|v| v.name.as_str()).collect();
    for (i, v) in m.variants.iter().enumerate() {
        check_variant(m, i, v, &names[..i], ck)?;
        check_variant_width(m, i, v, ck)?;
        check_variant_grains(m, i, v, ck)?;
    }
    Ok(())
}

/// Variant `i`'s own fields: a new name (`earlier` are the names before it), a knob,
/// systems and counts in range, its overrides, a pairing that keeps the scene, and its
/// factors in range.
fn check_variant(
    m: &Manifest,
    i: usize,
    v: &Variant,
    earlier: &[&str],
    ck: &Check<'_>,
) -> Result<(), ManifestError> {
    let f = |x: &str| format!("variants[{i}].{x}");
    if !is_word(&v.name) {
        return ck.bad(&f("name"), &format!("{:?}", v.name), WORD);
    }
    if earlier.contains(&v.name.as_str()) {
        return ck.bad(
            &f("name"),
            &format!("{:?}", v.name),
            "a name no other variant has",
        );
    }
    if v.knob.is_empty() {
        return ck.bad(&f("knob"), &"\"\"", "the knob's name, not empty");
    }
    for (j, &k) in v.systems.iter().flatten().enumerate() {
        if k >= m.systems.len() {
            return ck.bad(
                &format!("variants[{i}].systems[{j}]"),
                &k,
                &format!("a system index in [0, {}]", m.systems.len() - 1),
            );
        }
    }
    if let Some(r) = v.realisations {
        if !(1..=100_000).contains(&r) {
            return ck.bad(&f("realisations"), &r, "an integer in [1, 100000]");
        }
    }
    if let Some(list) = &v.systems {
        if let Some(j) = (1..list.len()).find(|&j| list[..j].contains(&list[j])) {
            return ck.bad(
                &format!("variants[{i}].systems[{j}]"),
                &list[j],
                "a system not already in the list",
            );
        }
    }
    check_overrides(m, &v.set, &format!("variants[{i}]"), ck)?;
    if v.paired == Some(true) {
        // What the pour and settling depend on stays the reference's.
        let real = |x: Option<Real>| x.map(|v| v.to_string());
        let int = |x: Option<i64>| x.map(|v| v.to_string());
        let scene = [
            ("grains_factor", real(v.grains_factor)),
            ("width_factor", real(v.width_factor)),
            ("shared_packings", v.shared_packings.map(|b| b.to_string())),
            ("grains", int(v.set.grains)),
            ("end_count", int(v.set.end_count)),
            ("width_d", real(v.set.width_d)),
            ("kinetic_energy", real(v.set.kinetic_energy)),
            ("settle_speed", real(v.set.settle_speed)),
            ("settle_time_max", real(v.set.settle_time_max)),
        ];
        if let Some((x, Some(value))) = scene.iter().find(|(_, set)| set.is_some()) {
            return ck.bad(
                &f(x),
                value,
                "absent in a paired variant: it starts from the reference's packing, so it \
                 keeps the scene, the grains and the settling (pairing changes only the \
                 discharge: time step, Young's modulus, skin, removal depth, when it stops)",
            );
        }
    }
    for (x, val) in [
        ("young_factor", v.young_factor),
        ("grains_factor", v.grains_factor),
        ("width_factor", v.width_factor),
    ] {
        if let Some(val) = val {
            if !(val.is_finite() && (1e-3..=1e3).contains(&val)) {
                return ck.bad(&f(x), &val, "[0.001, 1000]");
            }
        }
    }
    if let Some(mu) = v.friction {
        if !(mu.is_finite() && (0.0..=10.0).contains(&mu)) {
            return ck.bad(&f("friction"), &mu, "[0, 10]");
        }
    }
    Ok(())
}

/// Variant `i`'s width factor leaves room for the widest outlet it runs, in every tier.
fn check_variant_width(
    m: &Manifest,
    i: usize,
    v: &Variant,
    ck: &Check<'_>,
) -> Result<(), ManifestError> {
    let c = &m.cell;
    let f = |x: &str| format!("variants[{i}].{x}");
    if let Some(wf) = v.width_factor {
        for (name, t) in &m.tiers {
            // The widest outlet this variant runs in this tier, if it runs.
            let runs = t.variants.as_ref().is_none_or(|sel| sel.contains(&v.name));
            let widest = m
                .systems
                .iter()
                .enumerate()
                .filter_map(|(k, s)| selection(t, Some(v), k, s))
                .flat_map(|(outlets, _, _)| outlets)
                .fold(Real::NAN, Real::max);
            if !runs || widest.is_nan() {
                continue;
            }
            let min_w = widest + 2.0 * c.bevel_run_d + 4.0;
            let w = m.values(t, Some(v)).1.width_d * wf;
            if w < min_w {
                return ck.bad(
                    &f("width_factor"),
                    &wf,
                    &format!(
                        "a factor that leaves the width >= D + 2τ + 4 = {min_w} d in tier \
                         `{name}` (here {w} d)"
                    ),
                );
            }
        }
    }
    Ok(())
}

/// Variant `i`'s grains and end count, after its factors, in every tier: an end count
/// of at least 1 and below the grains.
fn check_variant_grains(
    m: &Manifest,
    i: usize,
    v: &Variant,
    ck: &Check<'_>,
) -> Result<(), ManifestError> {
    let f = |x: &str| format!("variants[{i}].{x}");
    for (name, t) in &m.tiers {
        let scale = v.grains_factor.unwrap_or(1.0) * v.width_factor.unwrap_or(1.0);
        let (vp, _) = m.values(t, Some(v));
        let grains = (vp.grains as Real * scale).round();
        let end = (vp.end_count as Real * scale).round();
        if (v.grains_factor, v.width_factor) == (None, None) && end >= grains {
            return ck.bad(
                &f(if v.set.grains.is_some() {
                    "grains"
                } else {
                    "end_count"
                }),
                &format!("{grains} grains, end count {end}"),
                &format!("an end count below the grains in tier `{name}`"),
            );
        }
        if grains < 1.0 || end >= grains || end < 1.0 {
            let field = match (v.grains_factor, v.width_factor) {
                (Some(_), None) => f("grains_factor"),
                (None, Some(_)) => f("width_factor"),
                _ => format!("variants[{i}].grains_factor × width_factor"),
            };
            return ck.bad(
                &field,
                &scale,
                &format!(
                    "a factor that leaves an end count of at least 1 and below the grains \
                     in tier `{name}` (here {grains} grains, end count {end})"
                ),
            );
        }
    }
    Ok(())
}

/// The values `set` gives, each in its range: counts in [1, [`MAX_GRAINS`]], reals in
/// [`in_range`]'s table; `at` names the section (`tiers.quick`, `variants[2]`). The
/// look at the exits only where `m` runs the clogging protocol.
fn check_overrides(
    m: &Manifest,
    set: &Overrides,
    at: &str,
    ck: &Check<'_>,
) -> Result<(), ManifestError> {
    if set.exit_sample.is_some() && m.protocol.clogging.is_none() {
        return ck.bad(
            &format!("{at}.exit_sample"),
            &"set",
            "only where protocol.clogging is set (the exits are the clogging protocol's)",
        );
    }
    for (x, _, v) in set.entries() {
        match v {
            Some(Value::Integer(v)) if !(1..=MAX_GRAINS).contains(&v) => {
                return ck.bad(
                    &format!("{at}.{x}"),
                    &v,
                    &format!("an integer in [1, {MAX_GRAINS}]"),
                );
            }
            Some(Value::Real(v)) => ck.range(&format!("{at}.{x}"), v)?,
            _ => {}
        }
    }
    Ok(())
}

/// Every tier planned: bounded first (counted without building), then expanded, so that each realisation's derived values and cost are checked before any run.
fn check_plans(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    // Every tier planned: bounded first (counted without building), then expanded,
    // so that each realisation's derived values and cost are checked before any run.
    for (name, t) in &m.tiers {
        let count = planned_count(m, t);
        if count > MAX_REALISATIONS {
            return ck.bad(
                &format!("tiers.{name}"),
                &format!("{count} realisations"),
                &format!("at most {MAX_REALISATIONS} realisations a tier"),
            );
        }
        if count == 0 {
            return ck.bad(
                &format!("tiers.{name}"),
                &"no realisation",
                "a selection of at least one system and replica",
            );
        }
    }
    let loaded = Loaded {
        manifest: m.clone(),
        path: ck.path.to_path_buf(),
        bytes: vec![],
    };
    for name in m.tiers.keys() {
        loaded.plan(name)?;
    }
    Ok(())
}
