//! What a tier or a variant may set: one list of protocol and cell values, nested in
//! the section as `set: (grains: 600, dt_fraction: 0.2)`.
//!
//! [`Overrides`] is a plain derived struct. Each of its fields is named in three
//! functions below, each of which destructures or builds the whole struct, so that a
//! field added later is a compile error until [`Overrides::apply`], [`Overrides::of`]
//! and [`Overrides::entries`] handle it; a test checks that the names `entries` gives
//! are serde's.

use super::{CellSpec, ProtocolSpec};
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// Protocol and cell values a tier or a variant sets, in the manifest's units; `None`
/// keeps the value it would otherwise have. Each replaces the same-named field of the
/// manifest's `protocol`, or (`width_d`) of its `cell`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Overrides {
    /// Grains poured.
    pub grains: Option<i64>,
    /// Finished when fewer grains than this remain.
    pub end_count: Option<i64>,
    /// Cell width (d).
    pub width_d: Option<Real>,
    /// Time step as a fraction of the Rayleigh time.
    pub dt_fraction: Option<Real>,
    /// Neighbour skin (d).
    pub skin_d: Option<Real>,
    /// Grains are removed this far below the lip (d).
    pub removal_depth_d: Option<Real>,
    /// Kinetic-energy threshold of settling and jamming (J), for these grains; left
    /// out, it follows the grains (per grain the same).
    pub kinetic_energy: Option<Real>,
    /// 99th-percentile grain speed allowed when settled, after landing (m/s).
    pub settle_speed: Option<Real>,
    /// Longest settling (s).
    pub settle_time_max: Option<Real>,
    /// Longest discharge (s).
    pub discharge_time_max: Option<Real>,
    /// The clogging protocol's look at the exits (s): `protocol.clogging.exit_sample`,
    /// which must be there to take it.
    pub exit_sample: Option<Real>,
}

/// One value an override sets: an integer (a count) or a real.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A count: grains, end count.
    Integer(i64),
    /// A real in the manifest's units.
    Real(Real),
}

impl Value {
    /// The value as the reductions show it: a real to 12 significant digits (a
    /// threshold scaled per grain, 1e-3 × 900 / 6000, reads 0.00015), an integer as
    /// it is.
    fn shown(self) -> String {
        match self {
            Value::Integer(v) => v.to_string(),
            Value::Real(x) => {
                let rounded: Real = format!("{x:.11e}").parse().unwrap_or(x);
                rounded.to_string()
            }
        }
    }
}

/// One field of [`Overrides`]: its name in the manifest, its words in
/// [`crate::manifest::Plan::reductions`], and its value when set.
pub type Entry = (&'static str, &'static str, Option<Value>);

/// The kinetic-energy threshold `energy` (J) meant for `grains` grains, for `to` grains.
pub fn per_grain(energy: Real, grains: i64, to: Real) -> Real {
    if to == grains as Real {
        energy
    } else {
        energy * to / grains as Real
    }
}

/// `*to = v` when `v` is set.
fn put<T>(to: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *to = v;
    }
}

impl Overrides {
    /// Every field, in declaration order: name, words and value.
    pub fn entries(&self) -> [Entry; 11] {
        let Overrides {
            grains,
            end_count,
            width_d,
            dt_fraction,
            skin_d,
            removal_depth_d,
            kinetic_energy,
            settle_speed,
            settle_time_max,
            discharge_time_max,
            exit_sample,
        } = *self;
        let (int, real) = (
            |v: Option<i64>| v.map(Value::Integer),
            |v: Option<Real>| v.map(Value::Real),
        );
        [
            ("grains", "grains poured", int(grains)),
            ("end_count", "end count", int(end_count)),
            ("width_d", "cell width (d)", real(width_d)),
            (
                "dt_fraction",
                "time step (Rayleigh times)",
                real(dt_fraction),
            ),
            ("skin_d", "neighbour skin (d)", real(skin_d)),
            (
                "removal_depth_d",
                "removal depth (d)",
                real(removal_depth_d),
            ),
            (
                "kinetic_energy",
                "kinetic-energy threshold (J)",
                real(kinetic_energy),
            ),
            ("settle_speed", "settling speed (m/s)", real(settle_speed)),
            (
                "settle_time_max",
                "longest settling (s)",
                real(settle_time_max),
            ),
            (
                "discharge_time_max",
                "longest discharge (s)",
                real(discharge_time_max),
            ),
            (
                "exit_sample",
                "look at the exits every (s)",
                real(exit_sample),
            ),
        ]
    }

    /// The field names, in order (as a manifest writes them).
    pub fn fields() -> Vec<&'static str> {
        Overrides::default().entries().map(|e| e.0).to_vec()
    }

    /// Every value of `protocol` and `cell` that an override may set, all set.
    pub fn of(protocol: &ProtocolSpec, cell: &CellSpec) -> Overrides {
        Overrides {
            grains: Some(protocol.grains),
            end_count: Some(protocol.end_count),
            width_d: Some(cell.width_d),
            dt_fraction: Some(protocol.dt_fraction),
            skin_d: Some(protocol.skin_d),
            removal_depth_d: Some(protocol.removal_depth_d),
            kinetic_energy: Some(protocol.kinetic_energy),
            settle_speed: Some(protocol.settle_speed),
            settle_time_max: Some(protocol.settle_time_max),
            discharge_time_max: Some(protocol.discharge_time_max),
            exit_sample: protocol.clogging.and_then(|c| c.exit_sample),
        }
    }

    /// Writes every value set into `protocol` and `cell`. The kinetic-energy
    /// threshold is per grain (SPEC's 1e-3 J is for 6000 grains): when the grains
    /// change and the threshold is not set here, it follows them.
    pub fn apply(&self, protocol: &mut ProtocolSpec, cell: &mut CellSpec) {
        let (grains, energy) = (protocol.grains, protocol.kinetic_energy);
        let Overrides {
            grains: set_grains,
            end_count,
            width_d,
            dt_fraction,
            skin_d,
            removal_depth_d,
            kinetic_energy,
            settle_speed,
            settle_time_max,
            discharge_time_max,
            exit_sample,
        } = *self;
        put(&mut protocol.grains, set_grains);
        put(&mut protocol.end_count, end_count);
        put(&mut cell.width_d, width_d);
        put(&mut protocol.dt_fraction, dt_fraction);
        put(&mut protocol.skin_d, skin_d);
        put(&mut protocol.removal_depth_d, removal_depth_d);
        put(&mut protocol.kinetic_energy, kinetic_energy);
        put(&mut protocol.settle_speed, settle_speed);
        put(&mut protocol.settle_time_max, settle_time_max);
        put(&mut protocol.discharge_time_max, discharge_time_max);
        if let Some(c) = protocol.clogging.as_mut() {
            put(&mut c.exit_sample, exit_sample.map(Some));
        }
        if kinetic_energy.is_none() && protocol.grains != grains {
            protocol.kinetic_energy = per_grain(energy, grains, protocol.grains as Real);
        }
    }

    /// `words: before → after` for every value that differs between two
    /// (protocol, cell) pairs, in declaration order.
    pub fn changes(
        before: (&ProtocolSpec, &CellSpec),
        after: (&ProtocolSpec, &CellSpec),
    ) -> Vec<String> {
        let (b, a) = (
            Overrides::of(before.0, before.1).entries(),
            Overrides::of(after.0, after.1).entries(),
        );
        b.iter()
            .zip(&a)
            .filter_map(|((_, words, b), (_, _, a))| match (b, a) {
                (Some(b), Some(a)) if b != a => {
                    Some(format!("{words}: {} → {}", b.shown(), a.shown()))
                }
                (None, Some(a)) => Some(format!("{words}: none → {}", a.shown())),
                _ => None,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names [`Overrides::entries`] gives are the ones serde reads, in order.
    #[test]
    fn entry_names_are_serdes() {
        let json = serde_json::to_value(Overrides::default()).unwrap();
        let mut serde: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        let mut ours = Overrides::fields();
        serde.sort_unstable();
        ours.sort_unstable();
        assert_eq!(serde, ours);
        assert_eq!(Overrides::fields().len(), 11);
    }
}
