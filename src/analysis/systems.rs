//! Systems (container, D, α) and their rates: the mean W per system with its pooled
//! standard error, jam counts and confidence intervals.

use super::stats;
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::protocol::Outcome;
use crate::record::Record;

/// A system: container, outlet width D (d), angle α (degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct System {
    /// Silo or hopper.
    pub container: Container,
    /// D (d).
    pub outlet_d: Real,
    /// α (degrees).
    pub angle_deg: Real,
}

impl System {
    /// A system from its parts.
    pub fn of_parts(container: Container, outlet_d: Real, angle_deg: Real) -> System {
        System {
            container,
            outlet_d,
            angle_deg,
        }
    }

    /// The system in words, for tables and messages: "silo D = 5.5 d, α = 45°".
    pub fn name(&self) -> String {
        format!(
            "{} D = {} d, α = {}°",
            crate::analysis::container_name(self.container),
            self.outlet_d,
            self.angle_deg
        )
    }

    /// The system of a record.
    pub fn of(r: &Record) -> System {
        System {
            container: r.container,
            outlet_d: r.outlet_d,
            angle_deg: r.angle_deg,
        }
    }
    pub(super) fn sort_key(&self) -> (u8, u64, u64) {
        (
            self.container as u8,
            self.outlet_d.to_bits(),
            self.angle_deg.to_bits(),
        )
    }
}

/// Rates and outcomes of one system.
#[derive(Clone, Debug, PartialEq)]
pub struct SystemRates {
    /// The system.
    pub system: System,
    /// Realisations run.
    pub realisations: usize,
    /// Of which finished.
    pub finished: usize,
    /// Of which jammed.
    pub jammed: usize,
    /// Of which timed out or failed.
    pub other: usize,
    /// W of every finished realisation with a rate (m³/s).
    pub rates: Vec<Real>,
    /// Mean W (m³/s).
    pub mean: Real,
    /// Standard error of the mean (m³/s) from the pooled within-system scatter:
    /// mean × s_p / √n, with s_p from every system of the same run and scene
    /// ([`super::stats::pooled_relative_sd`]); never 0 for n = 1, NaN when nothing
    /// pools.
    pub se: Real,
    /// The system's own sample standard error (NaN below two rates), for comparison.
    pub se_own: Real,
    /// The pooled relative scatter s_p between realisations.
    pub rel_sd: Real,
    /// Degrees of freedom of s_p (and of the t quantiles of [`SystemRates::ci`]).
    pub df: usize,
    /// The grain diameter of its records (m), for W in grains/s; NaN for synthetic
    /// rates.
    pub grain_d: Real,
}

impl SystemRates {
    /// Jam fraction: jammed / realisations.
    pub fn jam_fraction(&self) -> Real {
        self.jammed as Real / self.realisations.max(1) as Real
    }

    /// Half-width of the two-sided `level` confidence interval of the mean:
    /// t_{(1+level)/2, df} × se. NaN when nothing pools.
    pub fn ci(&self, level: Real) -> Real {
        stats::t_quantile(0.5 * (1.0 + level), self.df as Real) * self.se
    }

    /// A rate of this system (its mean, an SE, a half-width; m³/s) in grains/s.
    pub fn grains_per_s(&self, w: Real) -> Real {
        super::units::grains_per_s(w, self.grain_d)
    }
}

/// The distinct values, sorted (outlet sizes, angles).
pub fn distinct(values: impl Iterator<Item = Real>) -> Vec<Real> {
    let mut v: Vec<Real> = values.collect();
    v.sort_by(|a, b| a.total_cmp(b));
    v.dedup();
    v
}

/// Mean and standard error of a sample.
pub fn mean_se(v: &[Real]) -> (Real, Real) {
    if v.is_empty() {
        return (Real::NAN, Real::NAN);
    }
    let n = v.len() as Real;
    let m = v.iter().sum::<Real>() / n;
    if v.len() < 2 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<Real>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Rates per system, sorted by (container, D, α), of the manifest's own values (records
/// of a variant are left out: see [`super::speed`]). Jammed realisations are counted
/// and left out of the mean.
pub fn system_rates(records: &[Record]) -> Vec<SystemRates> {
    system_rates_of(records, None)
}

/// Rates per system of one variant (None: the manifest's own values).
pub fn system_rates_of(records: &[Record], variant: Option<&str>) -> Vec<SystemRates> {
    let records: Vec<&Record> = records
        .iter()
        .filter(|r| r.variant.as_deref() == variant)
        .collect();
    let mut systems: Vec<System> = vec![];
    for r in &records {
        let s = System::of(r);
        if !systems.contains(&s) {
            systems.push(s);
        }
    }
    systems.sort_by_key(|s| s.sort_key());
    let mut out: Vec<SystemRates> = systems
        .into_iter()
        .map(|s| {
            let mine: Vec<&Record> = records
                .iter()
                .copied()
                .filter(|r| System::of(r) == s)
                .collect();
            let rates: Vec<Real> = mine.iter().filter_map(|r| r.rate.map(|f| f.rate)).collect();
            let (mean, se_own) = mean_se(&rates);
            let se_own = if rates.len() < 2 { Real::NAN } else { se_own };
            let count = |o: Outcome| mine.iter().filter(|r| r.outcome == o).count();
            SystemRates {
                system: s,
                realisations: mine.len(),
                finished: count(Outcome::Finished),
                jammed: count(Outcome::Jammed),
                other: mine.len() - count(Outcome::Finished) - count(Outcome::Jammed),
                rates,
                mean,
                se: Real::NAN,
                se_own,
                rel_sd: Real::NAN,
                df: 0,
                grain_d: super::units::grain_diameter(mine.iter().copied()),
            }
        })
        .collect();
    pool(&mut out);
    out
}

/// Sets every system's pooled scatter, its degrees of freedom and each SE (mean × s_p
/// / √n; NaN without a rate) from the rates of all of them
/// ([`super::stats::pooled_relative_sd`]): what [`system_rates`] does after counting.
pub fn pool(systems: &mut [SystemRates]) {
    let samples: Vec<&[Real]> = systems.iter().map(|s| s.rates.as_slice()).collect();
    let (rel_sd, df) = stats::pooled_relative_sd(&samples);
    for s in systems.iter_mut() {
        s.rel_sd = rel_sd;
        s.df = df;
        s.se = if s.rates.is_empty() {
            Real::NAN
        } else {
            s.mean * rel_sd / (s.rates.len() as Real).sqrt()
        };
    }
}

impl SystemRates {
    /// A system of finished realisations with the given rates, its mean and own SE set
    /// and its pooled fields empty (for [`pool`]): synthetic data as the analysis sees
    /// real ones.
    pub fn of_rates(system: System, rates: Vec<Real>) -> SystemRates {
        let (mean, se_own) = mean_se(&rates);
        SystemRates {
            system,
            realisations: rates.len(),
            finished: rates.len(),
            jammed: 0,
            other: 0,
            se_own: if rates.len() < 2 { Real::NAN } else { se_own },
            rates,
            mean,
            se: Real::NAN,
            rel_sd: Real::NAN,
            df: 0,
            grain_d: Real::NAN,
        }
    }
}
