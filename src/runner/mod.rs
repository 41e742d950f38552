//! Campaigns: the realisations of a manifest's tier, run in parallel, resumable, into
//! a folder whose `SHA256SUMS` pins every output.
//!
//! Layout of `OUT/<experiment>/<tier>/`:
//! - `manifest.ron`: the manifest's bytes; `run.json`: engine version, manifest hash,
//!   tier and every reduction the tier makes;
//! - `realisations/<stem>.json`: one record per realisation (outcome, settling values,
//!   N(t), rate, profiles, hashes); its presence means the realisation is done;
//! - `trajectories/<stem>.mcap`: the MCAP trajectories the manifest selects;
//! - `summary.csv`: one row per realisation;
//! - `timings/<stem>.json`: wall time per realisation — the one thing that differs
//!   between runs, so it is outside `SHA256SUMS`; a rerun that only regenerates a
//!   missing trajectory (its record given back byte for byte) keeps the timing of the
//!   run that made the record;
//! - `ledger/<stem>.sha256`: the SHA-256 of the record and trajectory a run wrote, which
//!   a resume checks them against while the tier's `SHA256SUMS` does not exist yet
//!   (see [`check_realisation`]); removed once `SHA256SUMS` is written, and committed
//!   with the records of a folder that is not finished;
//! - `.lock`: held while a run writes the folder (see [`crate::record::lock_folder`]),
//!   removed when a whole-tier run (or the finish of a campaign) ends well;
//! - `SHA256SUMS`: every other file, sorted by path.
//!
//! Every file is written to a temporary name and renamed. The summary, `run.json` and
//! `SHA256SUMS` are written once every realisation of the tier has its record, so runs
//! of disjoint `--only` ranges into one folder end with the same bytes as one run.
//!
//! The record itself, its key and its reading and writing are [`crate::record`]'s; here
//! are the run ([`run`]), the queue its workers share, one realisation ([`run_one`]),
//! the resume ([`check_realisation`]) and the finalising ([`finalise`]).

mod finalise;
mod one;
mod progress;
mod queue;
mod resume;
mod run;

pub use finalise::finalise;
pub use one::{export_vtk, run_one};
pub use progress::{log_every, LOG_EVERY_DEFAULT, LOG_EVERY_VAR};
pub use resume::{check_realisation, Checked, Found};
pub use run::{run, RunOptions, RunResult, RunnerError};
