//! One point (container, D, α) of the clogging study: the avalanche sizes of all its
//! runs pooled, the mean size ⟨s⟩ with its exact interval, the clog probability and
//! rate per grain, and the test of the sizes' exponential tail.
//!
//! **The model.** A clog is taken to come with a constant chance per grain that leaves,
//! so that the clogs form a Poisson process in the grains that leave (the exposure)
//! and an avalanche's size is exponential (geometric in whole grains). Every run ends
//! with an open avalanche (the one flowing at its time cap; none where it stopped at
//! its target clog): a right-censored size, a lower bound. With n complete avalanches
//! and S grains at risk in all (every size, the censored ones included), the maximum-
//! likelihood mean is ⟨s⟩ = S/n (the same for the exponential and the geometric); λ =
//! n/S clogs per grain; p = 1/(⟨s⟩ + 1) = n/(n + S) the clog probability per grain of
//! the geometric sizes (SPEC §9). Replicas are independent packings, so their sizes
//! pool.
//!
//! **The interval** of ⟨s⟩ is the exact chi-square (Garwood) interval of a Poisson
//! count turned round: λ ∈ [χ²_{2n}(2.5%), χ²_{2n+2}(97.5%)] / (2S)
//! ([`crate::analysis::stats::poisson_interval`]), ⟨s⟩ = 1/λ. It holds its level
//! (conservatively) whether a run stopped at its target clog (S then the sum of n
//! exponentials, 2S/⟨s⟩ ~ χ²_{2n}) or at its time cap (n then Poisson), so for the
//! protocol's either-or too; its coverage on synthetic runs of both kinds is tested.
//! Where the tail test rejects exponential sizes, the Weibull fit's mean and its
//! profile-likelihood interval are reported instead ([`super::weibull`]).
//!
//! **The tail test**: the sizes' likelihood, censored sizes included, under a Weibull
//! hazard against the constant one (k = 1, the exponential), by the likelihood ratio
//! (χ² with 1 df): [`crate::analysis::jams::Hazard`], the test the jam hazard of whole
//! discharges uses, a clog after s grains taken at s + ½ grains at risk. Below
//! [`MIN_TAIL_AVALANCHES`] complete avalanches it is not made. Holm over the points.

use super::fits::Obs;
use crate::analysis::jams::Hazard;
use crate::analysis::stats::{holm, poisson_interval, FAMILY_ALPHA};
use crate::analysis::System;
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;

/// The fewest complete avalanches at which the tail test is made **(choice)**: at 20
/// its χ² approximation holds its 5% on exponential sizes (4.8% of 1000 synthetic
/// points, this module's tests); at 10 it was liberal (6.8%).
pub const MIN_TAIL_AVALANCHES: u64 = 20;

/// The avalanches of one point, all its runs pooled.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Container, D (d) and α (degrees).
    pub system: System,
    /// Runs pooled (every one with a clogging report that did not fail).
    pub runs: usize,
    /// Runs left out: failed ones (stopped on an error).
    pub failed: usize,
    /// Sizes of the complete avalanches (grains), run after run.
    pub sizes: Vec<u32>,
    /// The open avalanche of each run (grains; censored: a lower bound of its size).
    pub censored: Vec<u32>,
    /// The flow rate between clogs (grains/s): the grains of every avalanche over
    /// their flowing time, runs pooled ([`crate::protocol::ClogReport::flow_rate`]).
    pub flow_rate: Real,
}

/// An estimate with its 95% interval: (value, low, high).
pub type Interval = (Real, Real, Real);

impl Point {
    /// The complete avalanches n.
    pub fn complete(&self) -> u64 {
        self.sizes.len() as u64
    }

    /// The grains at risk S: every size, complete and censored.
    pub fn exposure(&self) -> u64 {
        self.sizes
            .iter()
            .chain(&self.censored)
            .map(|&s| s as u64)
            .sum()
    }

    /// The clog rate per grain λ = n/S with its exact 95% interval (NaN without a
    /// grain at risk).
    pub fn rate(&self) -> Interval {
        rate_interval(self.complete(), self.exposure() as Real)
    }

    /// ⟨s⟩ = S/n with its exact 95% interval (see the module docs); without a complete
    /// avalanche ⟨s⟩ and the upper end are infinite and the lower end is S/3.69.
    pub fn mean_size(&self) -> Interval {
        let (l, lo, hi) = self.rate();
        (1.0 / l, 1.0 / hi, 1.0 / lo)
    }

    /// ⟨s⟩ and its interval as reported at tail verdict `v`: S/n with the exact χ²
    /// interval unless the exponential tail is rejected, then the Weibull fit's mean
    /// with its profile-likelihood interval ([`super::weibull`]); with the method's
    /// name.
    pub fn reported_mean(&self, v: TailVerdict) -> (Interval, &'static str) {
        match v {
            TailVerdict::Rejected => (
                super::weibull::mean_interval(&self.sizes, &self.censored),
                "Weibull",
            ),
            _ => (self.mean_size(), "χ²"),
        }
    }

    /// The tail test, where the point has [`MIN_TAIL_AVALANCHES`] or more.
    pub fn tail(&self) -> Option<Hazard> {
        if self.complete() < MIN_TAIL_AVALANCHES {
            return None;
        }
        let complete = self.sizes.iter().map(|&s| (true, s));
        // A run stopped at its target clog has an open avalanche of 0 grains: no
        // information, and `Hazard`'s Weibull slope would take ln 0 of it.
        let censored = self.censored.iter().filter(|&&c| c > 0);
        let h = Hazard::of_counts(complete.chain(censored.map(|&c| (false, c))));
        h.weibull_test.1.is_finite().then_some(h)
    }
}

/// The clog probability per grain p = 1/(⟨s⟩ + 1) = n/(n + S) of geometric sizes (SPEC
/// §9), its interval from ⟨s⟩'s.
pub fn clog_probability(mean: Interval) -> Interval {
    let p = |s: Real| 1.0 / (s + 1.0);
    (p(mean.0), p(mean.2), p(mean.1))
}

/// λ = n/S with its exact 95% interval: Garwood's for the count n over the exposure S
/// (NaN for S = 0).
pub fn rate_interval(n: u64, exposure: Real) -> Interval {
    if exposure <= 0.0 {
        return (Real::NAN, Real::NAN, Real::NAN);
    }
    let (lo, hi) = poisson_interval(n, 0.95);
    (n as Real / exposure, lo / exposure, hi / exposure)
}

/// The points of a clogging run's records, in system order: each record's avalanches
/// pooled with its system's. Failed runs are counted and left out; a record without a
/// clogging report (not a clogging run) or of a variant is an error.
pub fn points(records: &[Record]) -> Result<Vec<Point>, String> {
    let mut out: Vec<Point> = vec![];
    for r in records {
        let system = System::of(r);
        let at = match out.iter().position(|p| p.system == system) {
            Some(i) => i,
            None => {
                out.push(Point {
                    system,
                    runs: 0,
                    failed: 0,
                    sizes: vec![],
                    censored: vec![],
                    flow_rate: Real::NAN,
                });
                out.len() - 1
            }
        };
        let p = &mut out[at];
        if let Some(v) = &r.variant {
            return Err(format!(
                "a record of variant `{v}`: the clogging study pools every run of a \
                 system, so it takes the manifest's own runs only"
            ));
        }
        if r.outcome == Outcome::Failed {
            p.failed += 1;
            continue;
        }
        let Some(c) = &r.clogging else {
            return Err(format!(
                "{}, replica {}: a {} record with no clogging report \
                 (not a run of the clogging protocol)",
                system.name(),
                r.replica,
                r.outcome.name()
            ));
        };
        p.runs += 1;
        p.sizes.extend(c.avalanches.iter().map(|a| a.size));
        p.censored.push(c.open_size);
    }
    for p in &mut out {
        p.flow_rate = pooled_flow_rate(records, p.system);
    }
    out.sort_by_key(|p| p.system.sort_key());
    Ok(out)
}

/// Grains over flowing time, the runs of `system` with a clogging report pooled: each
/// run's time its grains over its flow rate. NaN without flowing time.
fn pooled_flow_rate(records: &[Record], system: System) -> Real {
    let (mut grains, mut time) = (0.0, 0.0);
    for r in records.iter().filter(|r| System::of(r) == system) {
        let (Some(c), false) = (&r.clogging, r.outcome == Outcome::Failed) else {
            continue;
        };
        let g = c.avalanches.iter().map(|a| a.size as Real).sum::<Real>() + c.open_size as Real;
        if let Some(w) = c.flow_rate(r.discharge_time).filter(|&w| w > 0.0) {
            grains += g;
            time += g / w;
        }
    }
    if time > 0.0 {
        grains / time
    } else {
        Real::NAN
    }
}

/// A tail test's verdict, from a fixed set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TailVerdict {
    /// The Holm-adjusted p is at or above the family's level.
    NotRejected,
    /// It is below.
    Rejected,
    /// Fewer than [`MIN_TAIL_AVALANCHES`] complete avalanches.
    NotTestable,
}

impl TailVerdict {
    /// Its words in the report.
    pub fn word(self) -> &'static str {
        match self {
            TailVerdict::NotRejected => "exponential tail not rejected",
            TailVerdict::Rejected => "exponential tail rejected",
            TailVerdict::NotTestable => "not testable at this n",
        }
    }
}

/// The tail test of every point: (its fit, p raw, p Holm-adjusted over the points
/// tested, verdict); NaN p's where not testable.
pub fn tail_tests(points: &[Point]) -> Vec<(Option<Hazard>, Real, Real, TailVerdict)> {
    let fits: Vec<Option<Hazard>> = points.iter().map(Point::tail).collect();
    let raw: Vec<Real> = fits.iter().flatten().map(|h| h.weibull_test.1).collect();
    let mut adjusted = holm(&raw).into_iter();
    fits.into_iter()
        .map(|h| match h {
            Some(h) => {
                let adj = adjusted.next().unwrap_or(Real::NAN);
                let v = if adj < FAMILY_ALPHA {
                    TailVerdict::Rejected
                } else {
                    TailVerdict::NotRejected
                };
                (Some(h), h.weibull_test.1, adj, v)
            }
            None => (None, Real::NAN, Real::NAN, TailVerdict::NotTestable),
        })
        .collect()
}

/// The angles (container, α) of the points, silo first, by α.
pub fn curves(points: &[Point]) -> Vec<(Container, Real)> {
    let mut out: Vec<(Container, Real)> = vec![];
    for p in points {
        let c = (p.system.container, p.system.angle_deg);
        if !out.contains(&c) {
            out.push(c);
        }
    }
    out.sort_by(|a, b| (a.0 as u8).cmp(&(b.0 as u8)).then(a.1.total_cmp(&b.1)));
    out
}

/// The points of one angle as observations at D.
pub fn curve_obs(points: &[Point], curve: (Container, Real)) -> Vec<Obs> {
    points
        .iter()
        .filter(|p| (p.system.container, p.system.angle_deg) == curve)
        .map(|p| Obs {
            x: p.system.outlet_d,
            n: p.complete(),
            s: p.exposure() as Real,
        })
        .collect()
}
