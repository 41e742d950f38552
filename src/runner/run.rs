//! Running a tier: the options, what a run did, why it could not go on, and [`run`],
//! which resumes the folder, works through what is left and, once the tier is
//! complete, finalises it.

use super::finalise::finalise;
use super::queue::work_through;
use super::resume::{check_realisation, Found, Todo};
use crate::manifest::{Loaded, Plan};
use crate::record::FolderLock;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Tier name.
    pub tier: String,
    /// Output root; the run goes to `out/<experiment>/<tier>/`.
    pub out: PathBuf,
    /// Worker threads (realisations run in parallel, each serial).
    pub jobs: usize,
    /// Only these realisation indices.
    pub only: Option<Range<usize>>,
    /// Show a progress bar (when stderr is a terminal).
    pub progress: bool,
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// The tier folder.
    pub dir: PathBuf,
    /// Realisations in the tier.
    pub total: usize,
    /// Run now.
    pub ran: usize,
    /// Already done before (skipped).
    pub skipped: usize,
    /// Still missing in the folder (other ranges).
    pub missing: Vec<usize>,
    /// Whether the summary and SHA256SUMS were written (nothing missing).
    pub finalised: bool,
    /// Realisations that failed (their records say why).
    pub failed: Vec<usize>,
    /// Realisations whose record was on disk but could not be trusted, and why.
    pub redone: Vec<(usize, String)>,
}

/// Why a run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    /// Bad manifest or tier.
    #[error(transparent)]
    Manifest(#[from] crate::manifest::ManifestError),
    /// A file could not be written or read.
    #[error("{0}: {1}")]
    Io(PathBuf, std::io::Error),
    /// An output could not be written (the message names the file and the cause).
    #[error("{0}")]
    Output(std::io::Error),
    /// Another run holds the folder.
    #[error("{0}")]
    Lock(String),
    /// Realisations rerun to regenerate a missing output gave other records than the
    /// verified ones on disk: the committed results are not what this code produces.
    /// The records on disk (the paths here), their ledgers and `SHA256SUMS` are left as
    /// they were; each rerun's record is beside its original, as `<stem>.json.rejected`.
    #[error(
        "not reproduced: the rerun gave records other than the verified ones on disk, which \
         are kept as they were (and SHA256SUMS with them); the rerun's record is beside \
         each: {}",
        .0.iter().map(|p| format!("{p} (rerun: {p}.rejected)")).collect::<Vec<_>>().join(", ")
    )]
    NotReproduced(Vec<String>),
    /// `--only` outside the tier.
    #[error("--only {start}..{end}: the tier has realisations 0..{total}")]
    Range {
        /// Start of the range.
        start: usize,
        /// End of the range.
        end: usize,
        /// Realisations in the tier.
        total: usize,
    },
}

/// Runs (the missing part of) a tier and, once complete, writes its summary and sums.
///
/// A realisation is skipped only when [`check_realisation`] verifies its record and
/// outputs; any other record is run again and the reason printed. Where the record
/// verified and only an output was missing (a fresh clone has no trajectories), the
/// rerun must give the record's very bytes back, or the run fails with
/// [`RunnerError::NotReproduced`].
pub fn run(loaded: &Loaded, opts: &RunOptions) -> Result<RunResult, RunnerError> {
    let plan = loaded.plan(&opts.tier)?;
    let total = plan.realisations.len();
    let range = opts.only.clone().unwrap_or(0..total);
    if range.start > range.end || range.end > total {
        return Err(RunnerError::Range {
            start: range.start,
            end: range.end,
            total,
        });
    }
    let say = |line: &str| {
        if opts.progress {
            crate::say(line);
        }
    };
    let (dir, lock, sums) = open_tier(loaded, &plan, opts, &say)?;
    let (todo, redone) = to_do(&dir, &plan, range.clone(), &sums, &say);
    let skipped = range.len() - todo.len();
    let (mut failed, not_reproduced) = work_through(loaded, &plan, &dir, &todo, opts)?;
    // What this run has just written, the ledger it wrote vouches for: the lines of
    // SHA256SUMS for those files named the bytes the run replaced.
    let mut sums = sums;
    for (spec, _) in &todo {
        sums.remove(&format!("realisations/{}.json", spec.stem()));
        sums.remove(&format!("trajectories/{}.mcap", spec.stem()));
    }
    let mut missing = vec![];
    let mut checked = vec![];
    for spec in &plan.realisations {
        match check_realisation(&dir, &plan, spec, &sums) {
            Found::Done { record, files } => checked.push((spec, *record, files)),
            _ => missing.push(spec.index),
        }
    }
    // A record that did not reproduce leaves the folder as it was: nothing is pinned.
    if !not_reproduced.is_empty() {
        return Err(RunnerError::NotReproduced(not_reproduced));
    }
    let finalised = missing.is_empty();
    if finalised {
        finalise(loaded, &plan, &dir, &checked)?;
    }
    // The run went well: its `.lock` is not left behind (a shard's stays, for the
    // shards beside it).
    lock.release();
    failed.sort();
    Ok(RunResult {
        dir,
        total,
        ran: todo.len(),
        skipped,
        missing,
        finalised,
        failed,
        redone,
    })
}

/// Opens the tier folder for a run: makes it, takes its lock (removing what killed
/// runs left, when the run is the only one), and reads its `SHA256SUMS` (empty when
/// there is none yet or it cannot be trusted).
fn open_tier(
    loaded: &Loaded,
    plan: &Plan,
    opts: &RunOptions,
    say: &dyn Fn(&str),
) -> Result<(PathBuf, FolderLock, BTreeMap<String, String>), RunnerError> {
    // The tier folder and its subfolders are never links (nothing is written through
    // one); missing subfolders are made when a file is first written into them.
    let dir = crate::record::make_dirs(&opts.out, &[&loaded.manifest.name, &plan.tier])
        .map_err(RunnerError::Output)?;
    for sub in ["realisations", "trajectories", "timings", "ledger"] {
        crate::record::check_real_dir(&dir.join(sub), false).map_err(RunnerError::Output)?;
    }
    // One whole-tier run at a time; shards (`--only`) side by side.
    let lock = crate::record::lock_for_run(&dir, opts.only.as_ref()).map_err(RunnerError::Lock)?;
    if lock.exclusive {
        let n = crate::record::remove_orphans(
            &dir,
            &["realisations", "trajectories", "timings", "ledger"],
        );
        if n > 0 {
            say(&format!("removed {n} temporary files left by killed runs"));
        }
    }
    let sums = match crate::record::read_sums(&dir) {
        Ok(s) => s,
        Err(crate::record::SumsError::Io(_, e)) if e.kind() == std::io::ErrorKind::NotFound => {
            BTreeMap::new()
        }
        Err(e) => {
            say(&format!(
                "{e}: ignored; every record is checked against its ledger"
            ));
            BTreeMap::new()
        }
    };
    match super::resume::reopen_if_replanned(&dir, plan, &sums).map_err(RunnerError::Output)? {
        Some(n) => {
            say(&format!(
                "{}: finished under another manifest or tier than this one; reopened for \
                 this plan ({n} records keep the hashes SHA256SUMS gave them, now in their \
                 ledgers; SHA256SUMS, run.json, summary.csv and manifest.ron are written \
                 again once the plan is complete)",
                dir.display()
            ));
            Ok((dir, lock, BTreeMap::new()))
        }
        None => Ok((dir, lock, sums)),
    }
}

/// What the run must do in `range`: each realisation [`check_realisation`] does not
/// find done, with the record bytes its rerun must give back (if any); and those redone,
/// with why.
fn to_do<'p>(
    dir: &Path,
    plan: &'p Plan,
    range: Range<usize>,
    sums: &BTreeMap<String, String>,
    say: &dyn Fn(&str),
) -> (Vec<Todo<'p>>, Vec<(usize, String)>) {
    let mut todo: Vec<Todo> = vec![];
    let mut redone = vec![];
    for spec in &plan.realisations[range] {
        match check_realisation(dir, plan, spec, sums) {
            Found::Done { .. } => {}
            Found::Missing => todo.push((spec, None)),
            Found::Redo { why, expect } => {
                say(&format!("#{} {}: redone: {why}", spec.index, spec.stem()));
                redone.push((spec.index, why));
                todo.push((spec, expect));
            }
        }
    }
    (todo, redone)
}
