//! What the analysis found: what REPORT.md's sections are written from.

use crate::analysis::beverloo::Beverloo;
use crate::analysis::findings::{Check, Row};
use crate::analysis::{RunSet, SystemRates};
use crate::record::Record;
use std::path::Path;

/// Everything the analysis found, for the report.
pub(super) struct Findings<'a> {
    /// The results folder analysed.
    pub(super) root: &'a Path,
    /// Its run folders.
    pub(super) sets: &'a [RunSet],
    /// The rates of every run folder's systems, by experiment.
    pub(super) rates: Vec<(String, SystemRates)>,
    /// The Beverloo fit of the silo.
    pub(super) silo: Beverloo,
    /// The Beverloo fit of the hopper.
    pub(super) hopper: Beverloo,
    /// The runs whose records entered the Beverloo fit: the Figs. 4–5 scene's.
    pub(super) fit_runs: Vec<String>,
    /// Every realisation of that scene, once (variants left out).
    pub(super) scene: Vec<Record>,
    /// Its rates per system (pooled over the scene): what the Beverloo fit and the
    /// findings on W use.
    pub(super) scene_rates: Vec<SystemRates>,
    /// The findings table's rows on the profiles: the 30° minimum, equal openings.
    pub(super) profile_rows: Vec<Row>,
    /// The measurements of this tier's model error, where the folder checks its model
    /// (the band rows are read against them).
    pub(super) model_checks: Vec<Check>,
}
