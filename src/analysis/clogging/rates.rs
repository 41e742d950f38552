//! Issue #41 step 5: the clogs per grain that the flat silo's avalanches give, against
//! the jam rate per grain of the quick tier's whole discharges at the same D.
//!
//! `silo analyse` reads one folder; the quick tier's runs are read from
//! [`QUICK_FOLDER`] relative to it (in the repository, `results/clogging` beside
//! `results/quick`) where that folder exists, and the comparison is left out, said so,
//! where it does not. The REPORT names the folder and the SHA-256 of its `SHA256SUMS`,
//! so the comparison's other input is pinned too.
//!
//! Each quick run is one discharge: a jammed one is one jam over the grains it
//! discharged, a finished one no jam over its grains ([`jam_rate`]). The avalanches
//! give n clogs over S grains at risk ([`super::sizes`]). Under equal rates, the clogs'
//! share of the n + J events is binomial with probability S/(S + E): the exact
//! conditional test of two Poisson rates ([`binomial_two_sided`]), and the ratio of the
//! rates with its exact interval from the Clopper–Pearson interval of that share.

use super::sizes::{Interval, Point};
use crate::analysis::jams::{binomial_two_sided, clopper_pearson, discharged, STARTUP_GRAINS};
use crate::analysis::speed::jam_rate;
use crate::analysis::{folder_plan, read_planned, AnalysisError};
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;
use std::path::Path;

/// Where the quick tier's Figs. 4–5 runs are looked for, relative to the analysed
/// folder.
pub const QUICK_FOLDER: &str = "../quick/runs/fig4_5_rates/quick";

/// The quick tier's runs, as read.
#[derive(Clone, Debug)]
pub struct Quick {
    /// The folder read, as [`QUICK_FOLDER`] names it.
    pub folder: String,
    /// SHA-256 of its `SHA256SUMS` (empty where it has none).
    pub sums_sha256: String,
    /// Its finished and jammed records.
    pub records: Vec<Record>,
}

/// The quick tier's runs beside `root`, None where the folder is absent.
pub fn read_quick(root: &Path) -> Result<Option<Quick>, AnalysisError> {
    let dir = root.join(QUICK_FOLDER);
    if !dir.join("realisations").is_dir() {
        return Ok(None);
    }
    let (_, plan) = folder_plan(&dir, "quick")?;
    let records = read_planned(&dir, &plan)?
        .into_iter()
        .filter(|r| matches!(r.outcome, Outcome::Finished | Outcome::Jammed))
        .collect();
    let sums_sha256 = std::fs::read(dir.join("SHA256SUMS"))
        .map(|b| crate::record::bytes_sha256(&b))
        .unwrap_or_default();
    Ok(Some(Quick {
        folder: QUICK_FOLDER.into(),
        sums_sha256,
        records,
    }))
}

/// The exact conditional test of two Poisson rates: `k1` events over exposure `e1`
/// against `k2` over `e2`. Returns the ratio λ₁/λ₂ with its exact 95% interval and
/// the two-sided p-value of equal rates; None without an event or an exposure.
///
/// ```
/// use silo::analysis::clogging::two_rates;
/// // 10 events in 1000 against 10 in 1000: equal, p = 1; ratio 1.
/// let (r, p) = two_rates(10, 1000.0, 10, 1000.0).unwrap();
/// assert!((r.0 - 1.0).abs() < 1e-12 && (p - 1.0).abs() < 1e-9);
/// // 20 against 2 at equal exposure: p = 2 P(X ≤ 2), X ~ Bin(22, ½) = 1.2e-4.
/// let (_, p) = two_rates(20, 1.0, 2, 1.0).unwrap();
/// assert!((p - 2.0 * 254.0 / 4194304.0).abs() < 1e-9);
/// ```
pub fn two_rates(k1: u64, e1: Real, k2: u64, e2: Real) -> Option<(Interval, Real)> {
    let n = k1 + k2;
    if n == 0 || !(e1 > 0.0 && e2 > 0.0) {
        return None;
    }
    let share = e1 / (e1 + e2);
    let p = binomial_two_sided(k1, n, share);
    let (lo, hi) = clopper_pearson(k1, n, 0.95);
    let ratio = |pi: Real| pi / (1.0 - pi) * e2 / e1;
    let r = (k1 as Real / e1) / (k2 as Real / e2);
    Some(((r, ratio(lo), ratio(hi)), p))
}

/// One D of the comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct JamComparison {
    /// D (d).
    pub outlet_d: Real,
    /// The avalanches' clogs and grains at risk.
    pub clogs: (u64, u64),
    /// The quick runs, their jams, and the grains they discharged.
    pub quick: (usize, usize, u64),
    /// The quick jams within the first [`STARTUP_GRAINS`] grains.
    pub startup_jams: usize,
    /// λ(avalanches)/λ(quick) with its exact 95% interval, and the two-sided p;
    /// None without an event.
    pub test: Option<(Interval, Real)>,
}

/// The comparison at every D of the flat silo's points that the quick runs share.
/// Returns the rows and the flat silo's D without quick runs.
pub fn compare(points: &[Point], quick: &[Record]) -> (Vec<JamComparison>, Vec<Real>) {
    let (mut rows, mut missing) = (vec![], vec![]);
    let flat = points
        .iter()
        .filter(|p| p.system.container == Container::Silo && p.system.angle_deg == 0.0);
    for p in flat {
        let mine: Vec<&Record> = quick
            .iter()
            .filter(|r| {
                r.container == Container::Silo
                    && r.angle_deg == 0.0
                    && r.outlet_d == p.system.outlet_d
                    && r.variant.is_none()
            })
            .collect();
        if mine.is_empty() {
            missing.push(p.system.outlet_d);
            continue;
        }
        let (jams, grains, _, _) = jam_rate(&mine);
        let startup_jams = mine
            .iter()
            .filter(|r| r.outcome == Outcome::Jammed && discharged(r) < STARTUP_GRAINS)
            .count();
        let (n, s) = (p.complete(), p.exposure());
        rows.push(JamComparison {
            outlet_d: p.system.outlet_d,
            clogs: (n, s),
            quick: (mine.len(), jams, grains),
            startup_jams,
            test: two_rates(n, s as Real, jams as u64, grains as Real),
        });
    }
    (rows, missing)
}
