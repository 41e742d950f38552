//! Experiment manifests: the RON schema, versioned, validated into clear errors, and
//! expanded into the list of realisations of a tier.
//!
//! A manifest describes one experiment of the paper at its full size (the `paper`
//! values) and names its tiers; a tier may reduce realisations, angles, outlets or the
//! scene, and [`Plan::reductions`] lists every value a tier changed, for the report.
//! Lengths are in grain diameters d (fields ending in `_d`), angles in degrees, times
//! in seconds, energies in joules.
//!
//! | file | owns |
//! | --- | --- |
//! | `schema.rs` | the serde types of version 2, the one `experiments/` is written in |
//! | `overrides.rs` | what a tier or a variant sets: [`Overrides`], applied and listed |
//! | `v1.rs` | version 1 (overrides flat beside a section's fields), read and converted |
//! | `read.rs` | reading a file: size bounds, the version, RON's errors |
//! | `bounds.rs` | every documented range, shared by validation, reference and CLI |
//! | `validate.rs` | [`ManifestError`] and the checks a manifest passes before any run |
//! | `plan.rs` | a tier expanded into [`RealisationSpec`]s, with their seeds |
//! | `reference.rs` | `docs/manifest.md`, generated from the bounds |

mod bounds;
mod overrides;
mod plan;
mod read;
mod reference;
mod schema;
mod v1;
mod validate;

pub use bounds::{
    estimated_grain_steps, in_range, is_word, MAX_GRAINS, MAX_GRAIN_STEPS, MAX_REALISATIONS, WORD,
};
pub use overrides::Overrides;
pub use plan::{realisation_seed, shared_seed, stem, Packing, Plan, RealisationSpec};
pub use read::{
    load, load_for_run_folder, load_from_folder, load_named, parse, Loaded, MAX_MANIFEST_BYTES,
};
pub use reference::{fields as reference_fields, reference};
pub use schema::{
    CellSpec, CloggingSpec, FrameSpec, Manifest, ProtocolSpec, SystemSpec, Tier, Variant, VERSION,
};
pub use validate::ManifestError;
