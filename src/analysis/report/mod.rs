//! `silo analyse`: tables, figures and REPORT.md from the run folders under a results
//! folder, with a `SHA256SUMS` over everything it writes.
//!
//! - [`analyse`] (`analyse.rs`) reads the run folders and writes every file;
//! - `prose.rs` writes REPORT.md's sections in words;
//! - `power.rs` the power of this tier, from the findings' power model;
//! - `jams.rs` the jam finding and the Jams section, from one set of numbers.

mod analyse;
mod jams;
mod power;
mod prose;

pub use analyse::{analyse, PROFILE_REALISATIONS};
