//! The manifest's serde types, version 2: every section a derived struct, a tier's or
//! a variant's protocol and cell values nested in its `set: (…)` ([`Overrides`]).
//! Version 1 wrote those values flat beside the section's own fields; `super::v1` reads
//! it into these types.

use super::Overrides;
use crate::engine::geometry::Container;
use crate::engine::material::Material;
use crate::math::Real;
use crate::protocol::Protocol;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The manifest version this engine reads and converts to (it reads version 1 too).
pub const VERSION: u32 = 2;

/// An experiment manifest (`experiments/*.ron`), with its tiers `T` and variants `V`:
/// version 2's [`Tier`] and [`Variant`] (the default), or version 1's while it is read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    rename = "Experiment",
    bound(deserialize = "T: Deserialize<'de>, V: Deserialize<'de>")
)]
pub struct Manifest<T = Tier, V = Variant> {
    /// Schema version; must be [`VERSION`].
    pub version: u32,
    /// Experiment name: the output folder's name.
    pub name: String,
    /// What the experiment is, in words (which figure of the paper).
    pub description: String,
    /// Master seed; each realisation's seed is derived from it.
    pub seed: u64,
    /// Grain diameter d (m).
    pub grain_diameter: Real,
    /// Material of the grains, and of the walls unless its `wall` is set.
    pub material: Material,
    /// Cell sizes.
    pub cell: CellSpec,
    /// Protocol values (SPEC §6).
    pub protocol: ProtocolSpec,
    /// The systems: containers, outlet widths, angles, realisations.
    pub systems: Vec<SystemSpec>,
    /// Frames recorded during the discharge.
    pub frames: FrameSpec,
    /// Named tiers; `paper` must have no overrides; no name twice.
    #[serde(deserialize_with = "unique_keys")]
    pub tiers: BTreeMap<String, T>,
    /// Variants of the scene, each turning one knob away from the manifest's values
    /// (the speed–accuracy study); the manifest's own values are the reference, which
    /// is always run. Absent in the figure manifests.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub variants: Vec<V>,
    /// Common random numbers for the manifest's own values too (see
    /// [`Variant::shared_packings`]); a variant that does not set it inherits it.
    #[serde(default)]
    pub shared_packings: bool,
}

/// Sizes of the cell, in grain diameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSpec {
    /// Width in x (d): periodic length of the silo, distance between hopper walls.
    pub width_d: Real,
    /// Gap between the plates (d).
    pub gap_d: Real,
    /// Horizontal run τ of the bevel (d).
    pub bevel_run_d: Real,
}

/// Protocol values of SPEC §6.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProtocolSpec {
    /// Grains poured N.
    pub grains: i64,
    /// Time step as a fraction of the Rayleigh time.
    pub dt_fraction: Real,
    /// Neighbour skin (d).
    pub skin_d: Real,
    /// Overlap guard (d).
    pub max_overlap_d: Real,
    /// Kinetic-energy threshold of settling and jamming (J) for these grains; a tier or
    /// variant that changes the grains without setting it scales it alike (per grain).
    pub kinetic_energy: Real,
    /// 99th-percentile grain speed allowed when settled, after landing (m/s).
    pub settle_speed: Real,
    /// Settling ends after this long at most (s).
    pub settle_time_max: Real,
    /// Interval of the remaining count N(t) (s).
    pub record_interval: Real,
    /// Interval of the jam check (s).
    pub jam_interval: Real,
    /// Finished when fewer grains than this remain.
    pub end_count: i64,
    /// The discharge stops (timed out) after this long (s).
    pub discharge_time_max: Real,
    /// Grains are removed this far below the lip (d).
    pub removal_depth_d: Real,
    /// The clogging protocol (SPEC §9) instead of one discharge to the end count:
    /// absent in the figure manifests.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clogging: Option<CloggingSpec>,
}

/// The clogging protocol's values ([`crate::protocol::clog`]); its time cap is the
/// protocol's `discharge_time_max`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CloggingSpec {
    /// The run ends at the clog that closes this many avalanches.
    pub avalanches: i64,
    /// Record the grains' velocities as they cross the lip, looking every this many
    /// seconds ([`crate::protocol::exits`]): absent, none are recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit_sample: Option<Real>,
}

impl ProtocolSpec {
    /// The protocol of one realisation in SI units: these values with `grains`
    /// poured, end count `end`, grain diameter `d` (m) and the pour's `seed`.
    pub fn in_si(&self, grains: usize, end: usize, d: Real, seed: u64) -> Protocol {
        Protocol {
            grains,
            diameter: d,
            seed,
            dt_fraction: self.dt_fraction,
            skin: self.skin_d * d,
            max_overlap: self.max_overlap_d * d,
            settle_energy: self.kinetic_energy,
            settle_speed: self.settle_speed,
            settle_time_max: self.settle_time_max,
            record_interval: self.record_interval,
            jam_interval: self.jam_interval,
            end_count: end,
            discharge_time_max: self.discharge_time_max,
            removal_depth: self.removal_depth_d * d,
            stop_at_window: false,
            clogging: self.clogging.map(|c| crate::protocol::Clogging {
                avalanches: c.avalanches as u32,
                exit_sample: c.exit_sample,
            }),
        }
    }
}

/// One container with its outlets and angles; every (outlet, angle) is a system.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    /// `silo` or `hopper`.
    pub container: Container,
    /// Outlet widths D (d).
    pub outlets_d: Vec<Real>,
    /// Bevel or hopper angles α (degrees).
    pub angles_deg: Vec<Real>,
    /// Realisations per system.
    pub realisations: i64,
}

/// What is recorded during the discharge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    /// Interval between frames (s).
    pub interval: Real,
    /// Frames recorded from the opening.
    pub count: i64,
    /// Frames discarded at the start of the velocity profiles.
    pub skip: i64,
    /// The first this many replicas of each system accumulate velocity profiles.
    pub profile_realisations: i64,
    /// The first this many replicas of each system write an MCAP trajectory.
    pub mcap_realisations: i64,
    /// Where in the discharge the velocity profiles are taken, as fractions of the
    /// grains that leave before the end count: `(0.2, 0.8)` takes the frames between the
    /// 20% and 80% points, the window of the rate fit (while the column is tall and the
    /// flow steady). Absent: every frame after `skip`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile_window: Option<(Real, Real)>,
}

/// Reads a `BTreeMap` and refuses a key given twice (RON's maps keep the last).
fn unique_keys<'de, D, V>(d: D) -> Result<BTreeMap<String, V>, D::Error>
where
    D: serde::Deserializer<'de>,
    V: Deserialize<'de>,
{
    struct Visit<V>(std::marker::PhantomData<V>);
    impl<'de, V: Deserialize<'de>> serde::de::Visitor<'de> for Visit<V> {
        type Value = BTreeMap<String, V>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a map of tiers with distinct names")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut a: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            while let Some((k, v)) = a.next_entry::<String, V>()? {
                if out.contains_key(&k) {
                    return Err(serde::de::Error::custom(format!(
                        "tier `{k}` is given twice"
                    )));
                }
                out.insert(k, v);
            }
            Ok(out)
        }
    }
    d.deserialize_map(Visit(std::marker::PhantomData))
}

impl<T, V> Manifest<T, V> {
    /// The same manifest with each tier converted by `tier` and each variant by
    /// `variant`, at version [`VERSION`] (how version 1 is read).
    pub(super) fn convert<T2, V2>(
        self,
        tier: impl Fn(T) -> T2,
        variant: impl Fn(V) -> V2,
    ) -> Manifest<T2, V2> {
        let Manifest {
            version: _,
            name,
            description,
            seed,
            grain_diameter,
            material,
            cell,
            protocol,
            systems,
            frames,
            tiers,
            variants,
            shared_packings,
        } = self;
        Manifest {
            version: VERSION,
            name,
            description,
            seed,
            grain_diameter,
            material,
            cell,
            protocol,
            systems,
            frames,
            tiers: tiers.into_iter().map(|(k, t)| (k, tier(t))).collect(),
            variants: variants.into_iter().map(variant).collect(),
            shared_packings,
        }
    }
}

/// A tier: overrides of the paper values. Every field is optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Tier {
    /// What the tier is for.
    pub description: String,
    /// At most this many realisations per system.
    pub realisations: Option<i64>,
    /// Only these outlet widths (d), a subset of the systems'.
    pub outlets_d: Option<Vec<Real>>,
    /// Only these angles (degrees), a subset of the systems'.
    pub angles_deg: Option<Vec<Real>>,
    /// Frames recorded.
    pub frames: Option<i64>,
    /// Frames skipped at the start of the profiles.
    pub frames_skip: Option<i64>,
    /// Replicas per system with profiles.
    pub profile_realisations: Option<i64>,
    /// Replicas per system with MCAP files.
    pub mcap_realisations: Option<i64>,
    /// Only these variants (by name); every variant when absent.
    pub variants: Option<Vec<String>>,
    /// Common random numbers in this tier (see [`Variant::shared_packings`]): the
    /// reference's, and every variant's that does not set its own; the manifest's
    /// when absent.
    pub shared_packings: Option<bool>,
    /// The protocol and cell values it sets: `set: (grains: 900, width_d: 20.0)`.
    pub set: Overrides,
}

/// One knob turned away from the reference (the manifest's values after the tier's
/// overrides). Every value field is optional; a variant sets one knob, sometimes
/// two that belong together (the settling criteria). Its overrides replace the
/// tier's values; its factors apply to them, so a variant means the same thing in
/// every tier.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// Short name, the prefix of its file names: letters, digits, '_', '-' and '.'.
    pub name: String,
    /// The knob it turns: the chart's series (`"time step"`).
    pub knob: String,
    /// The knob's value in words, for tables (`"0.2 T_R"`).
    pub value: String,
    /// Only these systems (indices into `systems`); every system when absent.
    pub systems: Option<Vec<usize>>,
    /// This many realisations per system instead of the system's (more or fewer),
    /// at most the tier's where the tier sets a count.
    pub realisations: Option<i64>,
    /// Young's modulus times this (an elastic wall material's too); the time step
    /// follows, as a fixed fraction of the (longer) Rayleigh time.
    pub young_factor: Option<Real>,
    /// The Coulomb friction μ of grains and walls (a wall material's too) instead of
    /// the material's (the knob of δk(α; μ)). The record's key holds the material, so it makes new
    /// records only where it is set.
    pub friction: Option<Real>,
    /// Grains poured and end count times this (rounded), at the same width.
    pub grains_factor: Option<Real>,
    /// Width times this, with grains and end count scaled alike: the same column
    /// height.
    pub width_factor: Option<Real>,
    /// Common random numbers: the pour's seed depends on the container and the
    /// replica only, not on D or α, so every silo system of one replica starts from
    /// the very same settled packing (the closed silo is the same flat box for every
    /// D and α).
    pub shared_packings: Option<bool>,
    /// Paired with the reference: each realisation starts from the settled packing
    /// of the reference's realisation of the same system and replica, so that the
    /// difference between the two comes from the discharge alone. Only for knobs
    /// that keep the scene and its settling (time step, Young's modulus, skin,
    /// removal depth, when the discharge stops); where the material changes, the
    /// packing is first re-settled at the variant's material and time step (the
    /// criteria of settling, counted from the change).
    pub paired: Option<bool>,
    /// Stop the discharge once the rate window has closed (more than 80% of the
    /// grains that leave before the end count have left), instead of at the end
    /// count: W is then the same as the full discharge's, bit for bit, for less
    /// cost; a jam after the window is not seen.
    pub stop_at_window: Option<bool>,
    /// The protocol and cell values it sets: `set: (dt_fraction: 0.2)`.
    #[serde(default)]
    pub set: Overrides,
}
