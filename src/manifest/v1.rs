//! Version 1 of the manifest, read and converted to version 2: a tier's or a variant's
//! protocol and cell values stood flat beside its own fields (`dt_fraction: 0.2` beside
//! `name`), where version 2 nests them in `set: (dt_fraction: 0.2)`.
//!
//! Campaign folders hold version-1 copies of their manifests (`manifest.ron`), and
//! resume from them; so version 1 is read, through these derived types, for good. The
//! structs keep version 1's names and field order, so that its messages (an unknown
//! field lists every allowed name) read as they did.

use super::schema::{Manifest, Tier as TierV2, Variant as VariantV2};
use super::Overrides;
use crate::math::Real;
use serde::Deserialize;

/// A version-1 manifest: version 2's top level, with version 1's tiers and variants.
pub type ManifestV1 = Manifest<Tier, Variant>;

/// A version-1 tier: [`TierV2`]'s own fields, then the overrides, flat.
#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(missing_docs)]
pub struct Tier {
    description: String,
    realisations: Option<i64>,
    outlets_d: Option<Vec<Real>>,
    angles_deg: Option<Vec<Real>>,
    frames: Option<i64>,
    frames_skip: Option<i64>,
    profile_realisations: Option<i64>,
    mcap_realisations: Option<i64>,
    variants: Option<Vec<String>>,
    shared_packings: Option<bool>,
    grains: Option<i64>,
    end_count: Option<i64>,
    width_d: Option<Real>,
    dt_fraction: Option<Real>,
    skin_d: Option<Real>,
    removal_depth_d: Option<Real>,
    kinetic_energy: Option<Real>,
    settle_speed: Option<Real>,
    settle_time_max: Option<Real>,
    discharge_time_max: Option<Real>,
}

/// A version-1 variant: [`VariantV2`]'s own fields, then the overrides, flat.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Variant {
    name: String,
    knob: String,
    value: String,
    systems: Option<Vec<usize>>,
    realisations: Option<i64>,
    young_factor: Option<Real>,
    grains_factor: Option<Real>,
    width_factor: Option<Real>,
    shared_packings: Option<bool>,
    paired: Option<bool>,
    stop_at_window: Option<bool>,
    grains: Option<i64>,
    end_count: Option<i64>,
    width_d: Option<Real>,
    dt_fraction: Option<Real>,
    skin_d: Option<Real>,
    removal_depth_d: Option<Real>,
    kinetic_energy: Option<Real>,
    settle_speed: Option<Real>,
    settle_time_max: Option<Real>,
    discharge_time_max: Option<Real>,
}

/// The version-2 manifest that a version-1 one means.
pub fn upgrade(m: ManifestV1) -> Manifest {
    m.convert(Tier::upgrade, Variant::upgrade)
}

impl Tier {
    /// The same tier in version 2.
    fn upgrade(self) -> TierV2 {
        let Tier {
            description,
            realisations,
            outlets_d,
            angles_deg,
            frames,
            frames_skip,
            profile_realisations,
            mcap_realisations,
            variants,
            shared_packings,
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
        } = self;
        TierV2 {
            description,
            realisations,
            outlets_d,
            angles_deg,
            frames,
            frames_skip,
            profile_realisations,
            mcap_realisations,
            variants,
            shared_packings,
            set: Overrides {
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
                exit_sample: None,
            },
        }
    }
}

impl Variant {
    /// The same variant in version 2.
    fn upgrade(self) -> VariantV2 {
        let Variant {
            name,
            knob,
            value,
            systems,
            realisations,
            young_factor,
            grains_factor,
            width_factor,
            shared_packings,
            paired,
            stop_at_window,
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
        } = self;
        VariantV2 {
            name,
            knob,
            value,
            systems,
            realisations,
            young_factor,
            friction: None,
            grains_factor,
            width_factor,
            shared_packings,
            paired,
            stop_at_window,
            set: Overrides {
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
                exit_sample: None,
            },
        }
    }
}
