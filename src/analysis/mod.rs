//! Measurements on recorded runs (SPEC §7): rates per system, the Beverloo fit,
//! velocity profiles; `silo analyse` turns them into tables, figures and REPORT.md.

pub mod beverloo;
pub mod clogging;
pub mod dk_curve;
pub mod figures;
pub mod findings;
mod format;
pub mod jams;
pub mod model_check;
pub mod paired;
pub mod profiles;
pub use crate::rate;
pub mod report;
mod runs;
pub mod scale;
pub mod speed;
pub mod stability;
pub mod stats;
pub mod synthetic;
mod systems;
mod units;

pub(crate) use format::{container_name, fmt_e, fmt_f, fmt_p, p_is, per_10k};
pub(crate) use runs::{find_folders, read_planned, settle_steps, sole_experiment, wall_time};
pub(crate) use runs::{folder_plan, write_outputs};
pub use runs::{load_runs, AnalysisError, RunSet};
pub use systems::{distinct, mean_se, pool, system_rates, system_rates_of, System, SystemRates};
pub(crate) use units::{grain_diameter, CM3_PER_M3};
