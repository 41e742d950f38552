//! The opening projected along the exit velocity, the third candidate of
//! [`super::collapse`]: Thomas & Durian (PRL 114, 178001, 2015) found that the fraction
//! of clogging configurations is a function of the hole's area projected along the
//! exiting grains' velocity. From a tier whose runs looked at their exits
//! ([`crate::protocol::exits`]; `experiments/clogging.ron`'s tier `exits`).
//!
//! **The projected opening.** The outlet is symmetric, so the mean velocity of all the
//! exiting grains is vertical and the whole hole projects along it to D itself: the
//! candidate "D". Locally it does not: the grains crossing in bin b of |x| (a quarter
//! diameter wide, out to D/2 − R, as far as a centre crosses) have a mean exit velocity
//! (ū_b inward, w̄_b downward) at θ̄_b = atan(ū_b/w̄_b) from the vertical, and there the
//! hole projects to cos θ̄_b of its width. The projected opening is the mean of these
//! over the centres' range, scaled to the hole:
//! D⊥ = D · Σ_b Δx_b cos θ̄_b / Σ_b Δx_b, over the bins with crossings. A vertical
//! exit everywhere gives D⊥ = D; converging flow, D⊥ < D. (Also shown, not tested:
//! ⟨cos θ⟩ over the grains, each at its own direction, which the exits' scatter lowers
//! too.)
//!
//! **The interval**: a delete-one jackknife over the record's blocks of 1 s (blocks
//! without a crossing dropped), D⊥ ± t_{B−1, 0.975} × its standard error. A block is
//! about a hundred times the time a grain takes to cross the outlet (d/v ≈ 10 ms), so
//! the blocks are taken as independent; the coverage on synthetic blocks is tested
//! (`tests.rs`). One run per point: the interval is of that run's flow, one packing.
//!
//! **Check**: the look changes nothing, so an exits run is the same flow as the study
//! tier's run of the same system and replica; its complete avalanches must be the first
//! ones of that run ([`same_avalanches`]).

use crate::analysis::stats::t_quantile;
use crate::analysis::System;
use crate::math::Real;
use crate::protocol::exits::{ExitBlock, BIN_D};
use crate::protocol::Outcome;
use crate::record::Record;

/// One point's projected opening.
#[derive(Clone, Debug, PartialEq)]
pub struct Projection {
    /// Container, D (d), α (degrees).
    pub system: System,
    /// Grains seen crossing the lip.
    pub crossings: u64,
    /// Blocks with a crossing (the jackknife's).
    pub blocks: usize,
    /// D⊥ (d).
    pub opening: Real,
    /// Its jackknife standard error (d); NaN with fewer than 2 blocks.
    pub se: Real,
    /// Its 95% interval (d).
    pub lo: Real,
    /// Its 95% interval (d).
    pub hi: Real,
    /// θ̄ of the outermost bin with crossings (degrees from the vertical).
    pub edge_deg: Real,
    /// ⟨cos θ⟩ over the grains.
    pub cos_grains: Real,
}

/// Per-bin sums of `blocks` (all, or all but `skip`): (count, Σu, Σw, Σcos).
fn sums(blocks: &[&ExitBlock], skip: Option<usize>) -> Vec<(Real, Real, Real, Real)> {
    let bins = blocks.first().map_or(0, |b| b.count.len());
    let mut out = vec![(0.0, 0.0, 0.0, 0.0); bins];
    for (k, blk) in blocks.iter().enumerate() {
        if Some(k) == skip {
            continue;
        }
        for (b, o) in out.iter_mut().enumerate() {
            o.0 += blk.count[b] as Real;
            o.1 += blk.inward[b];
            o.2 += blk.downward[b];
            o.3 += blk.cos[b];
        }
    }
    out
}

/// D⊥ / D from per-bin sums, the bins `width` wide but the last, which ends at
/// `reach` (both in d); with each bin's mean angle. None without a crossing.
fn ratio(s: &[(Real, Real, Real, Real)], width: Real, reach: Real) -> Option<(Real, Vec<Real>)> {
    let (mut num, mut den, mut angles) = (0.0, 0.0, vec![]);
    for (b, &(n, u, w, _)) in s.iter().enumerate() {
        if n == 0.0 {
            angles.push(Real::NAN);
            continue;
        }
        let dx = (reach - b as Real * width).clamp(0.0, width);
        let (u, w) = (u / n, w / n);
        let speed = (u * u + w * w).sqrt();
        let cos = if speed > 0.0 { w / speed } else { 1.0 };
        num += dx * cos;
        den += dx;
        angles.push(libm::atan2(u, w).to_degrees());
    }
    (den > 0.0).then(|| (num / den, angles))
}

/// The projected opening of a run's exit `blocks` at outlet `outlet_d` (d), or None
/// without a crossing (see the module docs).
pub fn projection(system: System, blocks: &[ExitBlock]) -> Option<Projection> {
    let reach = 0.5 * system.outlet_d - 0.5;
    let used: Vec<&ExitBlock> = blocks
        .iter()
        .filter(|b| b.count.iter().any(|&c| c > 0))
        .collect();
    let all = sums(&used, None);
    let (r, angles) = ratio(&all, BIN_D, reach)?;
    let opening = system.outlet_d * r;
    let nb = used.len();
    let (se, half) = if nb >= 2 {
        let leave: Vec<Real> = (0..nb)
            .filter_map(|k| ratio(&sums(&used, Some(k)), BIN_D, reach))
            .map(|(r, _)| system.outlet_d * r)
            .collect();
        let m = leave.iter().sum::<Real>() / leave.len() as Real;
        let ss: Real = leave.iter().map(|x| (x - m) * (x - m)).sum();
        let se = ((nb as Real - 1.0) / nb as Real * ss).sqrt();
        (se, t_quantile(0.975, nb as Real - 1.0) * se)
    } else {
        (Real::NAN, Real::NAN)
    };
    let crossings: Real = all.iter().map(|s| s.0).sum();
    Some(Projection {
        system,
        crossings: crossings as u64,
        blocks: nb,
        opening,
        se,
        lo: opening - half,
        hi: opening + half,
        edge_deg: angles
            .iter()
            .rev()
            .find(|a| a.is_finite())
            .copied()
            .unwrap_or(Real::NAN),
        cos_grains: all.iter().map(|s| s.3).sum::<Real>() / crossings,
    })
}

/// Whether a record looked at its exits.
pub fn has_exits(r: &Record) -> bool {
    r.clogging.as_ref().is_some_and(|c| c.exits.is_some())
}

/// The projected opening of every system of an exits tier's `records` (one run a
/// system: the first replica's where a system has more), in the records' order; a
/// failed run or one without exits is an error naming it.
pub fn projections(records: &[Record]) -> Result<Vec<Projection>, String> {
    let mut out: Vec<Projection> = vec![];
    for r in records {
        let system = System::of(r);
        let name = || format!("{}, replica {}", system.name(), r.replica);
        if r.outcome == Outcome::Failed {
            return Err(format!("{}: the exits run failed", name()));
        }
        let Some(ex) = r.clogging.as_ref().and_then(|c| c.exits.as_ref()) else {
            return Err(format!(
                "{}: a record without exits in an exits tier",
                name()
            ));
        };
        if out.iter().any(|p| p.system == system) {
            continue;
        }
        if let Some(p) = projection(system, &ex.blocks) {
            out.push(p);
        }
    }
    out.sort_by_key(|p| p.system.sort_key());
    Ok(out)
}

/// D⊥ (d) of `system` in `table`, where measured.
pub fn opening_of(table: &[Projection], system: System) -> Option<Real> {
    table.iter().find(|p| p.system == system).map(|p| p.opening)
}

/// The check of the module docs: for every exits record, whether the study tier's
/// record of the same system and replica (in `study`) begins with its complete
/// avalanches, size for size. Returns (records compared, those that agree, the
/// systems that do not).
pub fn same_avalanches(exits: &[Record], study: &[Record]) -> (usize, usize, Vec<System>) {
    let (mut compared, mut agree, mut differ) = (0, 0, vec![]);
    for e in exits {
        let Some(s) = study
            .iter()
            .find(|s| System::of(s) == System::of(e) && s.replica == e.replica)
        else {
            continue;
        };
        let (Some(a), Some(b)) = (&e.clogging, &s.clogging) else {
            continue;
        };
        compared += 1;
        let n = a.avalanches.len();
        let same = b.avalanches.len() >= n
            && a.avalanches
                .iter()
                .zip(&b.avalanches)
                .all(|(x, y)| x.size == y.size && x.clogged_at == y.clogged_at);
        if same {
            agree += 1;
        } else {
            differ.push(System::of(e));
        }
    }
    (compared, agree, differ)
}
