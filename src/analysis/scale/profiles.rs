//! The scale study's profile comparison: each reduced scene's mean |v_z| profile
//! against the paper scene's, beside the distance noise alone gives.

use super::scenes::Scene;
use crate::analysis::fmt_f;
use crate::analysis::profiles::{average, Profile};
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;
use std::fmt::Write;

/// Bins of |x| compared in the profile table: centres within this many d of the axis.
pub const PROFILE_HALF_WIDTH_D: Real = 5.0;

/// Relative L1 distance between two mean |v_z| profiles in one layer: Σ|a − b| / Σ b over
/// the |x| bins both have with centres inside [`PROFILE_HALF_WIDTH_D`] (NaN if none).
pub fn profile_distance(a: &Profile, b: &Profile, layer: usize, d: Real) -> Real {
    let (mut num, mut den) = (0.0, 0.0);
    for k in shared_bins(a, b, layer, d) {
        let (va, vb) = (a.vz[layer][k], b.vz[layer][k]);
        num += (va - vb).abs();
        den += vb;
    }
    relative(num, den)
}

/// The distance between two profiles that noise alone gives, from their
/// between-realisation errors: over the bins of [`profile_distance`], Σ E|Δ| / Σ v_b with
/// E|Δ| = √(2/π) · √(se_a² + se_b²) per bin, the mean absolute value of a normal
/// difference with no true one (NaN where a bin has no error: one realisation).
pub fn noise_distance(a: &Profile, b: &Profile, layer: usize, d: Real) -> Real {
    let (mut num, mut den) = (0.0, 0.0);
    for k in shared_bins(a, b, layer, d) {
        let (sa, sb) = (a.vz_se[layer][k], b.vz_se[layer][k]);
        if !(sa.is_finite() && sb.is_finite()) {
            return Real::NAN;
        }
        num += (2.0 / std::f64::consts::PI).sqrt() * sa.hypot(sb);
        den += b.vz[layer][k];
    }
    relative(num, den)
}

/// The |x| bins compared in `layer`, in order: those of `b` with centres inside
/// [`PROFILE_HALF_WIDTH_D`] that `a` has too, where both mean v_z are finite.
fn shared_bins<'a>(
    a: &'a Profile,
    b: &'a Profile,
    layer: usize,
    d: Real,
) -> impl Iterator<Item = usize> + 'a {
    b.x.iter()
        .enumerate()
        .take_while(move |&(k, &x)| !(x > PROFILE_HALF_WIDTH_D * d || k >= a.x.len()))
        .map(|(k, _)| k)
        .filter(move |&k| a.vz[layer][k].is_finite() && b.vz[layer][k].is_finite())
}

/// num / den, NaN unless den > 0.
fn relative(num: Real, den: Real) -> Real {
    if den > 0.0 {
        num / den
    } else {
        Real::NAN
    }
}

/// The profile comparison: per system and layer (L1: 0–2 d, L2: 2–4 d above the lip),
/// each reduced scene's mean |v_z| profile against the paper scene's, as a relative L1
/// distance, beside the distance that noise alone would give from both profiles'
/// between-realisation errors ([`noise_distance`]). Descriptive: no test. The frames
/// averaged are the records' own: where they carry no window (the scale study's were
/// made so), every frame after the skipped ones to the end count.
pub fn profile_section(records: &[Record], scenes: &[Scene], d: Real) -> String {
    let mut md = String::new();
    let of = |v: &Option<String>| -> Vec<Record> {
        records
            .iter()
            .filter(|r| &r.variant == v)
            .cloned()
            .collect()
    };
    let paper = of(&None);
    let mut rows = vec![];
    let mut windows = vec![];
    for s0 in &scenes[0].systems {
        let sys = s0.rates.system;
        let Some(p) = average(&paper, sys, usize::MAX) else {
            continue;
        };
        windows.push(p.window);
        for sc in &scenes[1..] {
            let mine = of(&sc.variant);
            let Some(q) = average(&mine, sys, usize::MAX) else {
                continue;
            };
            windows.push(q.window);
            let cell = |layer: usize| {
                let noise = noise_distance(&q, &p, layer, d);
                format!(
                    "{}% (noise {})",
                    fmt_f(100.0 * profile_distance(&q, &p, layer, d), 1),
                    if noise.is_finite() {
                        format!("{}%", fmt_f(100.0 * noise, 1))
                    } else {
                        "—".into()
                    }
                )
            };
            rows.push(format!(
                "| {} | {} | {} / {} | {} | {} |",
                sys.name(),
                sc.name(),
                q.realisations,
                p.realisations,
                cell(0),
                cell(1)
            ));
        }
    }
    if rows.is_empty() {
        return md;
    }
    let frames = frames_words(records, scenes, &windows);
    let _ = writeln!(
        md,
        "\nVelocity profiles: mean |v_z| per |x| bin of 0.5 d within {PROFILE_HALF_WIDTH_D} d \
         of the axis, in the layers L1 (0–2 d above the lip) and L2 (2–4 d), of every \
         profiled finished run; each reduced scene against the paper scene as Σ|Δv_z| / \
         Σ v_z. {frames} Beside each distance, the distance noise alone would give: \
         Σ √(2/π)·√(se₁² + se₂²) / Σ v_z over the same bins, from each profile's standard \
         errors between its realisations (— where a side has one realisation). \
         Descriptive, no test: a distance well above its noise says the reduced scene's \
         profile differs.\n"
    );
    let _ = writeln!(md, "| system | scene | runs (scene / paper) | L1 | L2 |");
    let _ = writeln!(md, "|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(md, "{r}");
    }
    md
}

/// What the profiles average, in words: where no record carries a window, every frame
/// of the discharge (with the median frames and discharge time per scene); else the
/// windows the records carry.
fn frames_words(records: &[Record], scenes: &[Scene], windows: &[Option<(Real, Real)>]) -> String {
    // Per scene: the median frames averaged and the median discharge time.
    let median = |mut v: Vec<Real>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v.get(v.len() / 2).copied().unwrap_or(Real::NAN)
    };
    let spans: Vec<String> = scenes
        .iter()
        .map(|sc| {
            let mine: Vec<&Record> = records
                .iter()
                .filter(|r| r.variant == sc.variant && r.outcome == Outcome::Finished)
                .filter(|r| r.profiles.is_some())
                .collect();
            format!(
                "{} {} frames of a {} s discharge",
                sc.name(),
                fmt_f(
                    median(
                        mine.iter()
                            .map(|r| r.profiles.as_ref().map_or(0, |p| p.frames) as Real)
                            .collect()
                    ),
                    0
                ),
                fmt_f(median(mine.iter().map(|r| r.discharge_time).collect()), 2)
            )
        })
        .collect();
    if windows.iter().all(|w| w.is_none()) {
        format!(
            "**They average every frame of the discharge** after the skipped ones, until the \
             frames or the discharge run out (medians per run: {}): these records carry no \
             profile window (`experiments/scale.ron` sets none; they are not rerun), so a \
             reduced scene's profile is the mean over its whole discharge, the emptying silo \
             included, not the steady 20–80% window of SPEC §7 and of the figure runs, and the \
             paper scene's covers more of its steady part; the distances below mix that \
             difference of windows with any of the scenes.",
            spans.join("; ")
        )
    } else {
        let w: Vec<String> = windows
            .iter()
            .map(|w| match w {
                Some((a, b)) => format!("{}–{}%", fmt_f(100.0 * a, 0), fmt_f(100.0 * b, 0)),
                None => "the whole discharge".into(),
            })
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        format!(
            "They average the frames of the records' windows: {}.",
            w.join(", ")
        )
    }
}
