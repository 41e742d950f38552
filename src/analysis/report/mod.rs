//! `silo analyse`: tables, figures and REPORT.md from the run folders under a results
//! folder, with a `SHA256SUMS` over everything it writes.
//!
//! - [`analyse`] (`analyse.rs`) reads the run folders and writes every file;
//! - `found.rs` holds what the analysis found, which the sections are written from;
//! - `prose.rs` writes REPORT.md's sections in words;
//! - `power.rs` the power of this tier, from the findings' power model;
//! - `jams.rs` the jam finding and the Jams section, from one set of numbers.

mod analyse;
mod found;
mod jams;
mod power;
mod prose;

pub use analyse::{analyse, PROFILE_REALISATIONS};
