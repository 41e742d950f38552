//! Resuming a tier folder: what a run finds of each planned realisation, checked
//! against the hashes the folder holds for it.

use crate::manifest::{Plan, RealisationSpec};
use crate::record::{read_ledger, spec_sha256, Record};
use std::collections::BTreeMap;
use std::path::Path;

/// A realisation to run, with the record bytes its rerun must give back (if any).
pub(super) type Todo<'a> = (&'a RealisationSpec, Option<Vec<u8>>);

/// A verified realisation: its spec, record and files with their hashes.
pub type Checked<'a> = (&'a RealisationSpec, Record, Vec<(String, String)>);

/// What a resume found of one planned realisation.
#[derive(Clone, Debug)]
pub enum Found {
    /// Its record and outputs verified against their hashes.
    Done {
        /// The record.
        record: Box<Record>,
        /// Its files (relative to the tier folder) with their verified hashes.
        files: Vec<(String, String)>,
    },
    /// No record yet.
    Missing,
    /// To be run again, and why.
    Redo {
        /// Why, for the run's output.
        why: String,
        /// The record's bytes when the record itself verified and only an output was
        /// missing or damaged: the rerun must give these bytes back.
        expect: Option<Vec<u8>>,
    },
}

/// Checks one planned realisation's record and outputs against the hashes the folder
/// holds for them: `sums` (the tier's `SHA256SUMS`, if any) or the ledger the run that
/// wrote them left. One source of truth per file: where `sums` lists a file, only its
/// hash there vouches for it; a ledger vouches only for a file `sums` does not list (a
/// run not finished yet).
pub fn check_realisation(
    dir: &Path,
    plan: &Plan,
    spec: &RealisationSpec,
    sums: &BTreeMap<String, String>,
) -> Found {
    use crate::record::{bytes_sha256, file_sha256};
    let stem = spec.stem();
    let rel = format!("realisations/{stem}.json");
    let bytes = match crate::record::read_file(&dir.join(&rel)) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Found::Missing,
        Err(e) => {
            return Found::Redo {
                why: format!("{rel}: cannot read ({e})"),
                expect: None,
            }
        }
    };
    let led = read_ledger(dir, &stem);
    let known = |path: &str, hash: &str| match sums.get(path) {
        Some(h) => h == hash,
        None => led.get(path).is_some_and(|h| h == hash),
    };
    let redo = |why: String| Found::Redo { why, expect: None };
    let h = bytes_sha256(&bytes);
    if !known(&rel, &h) {
        return redo(format!(
            "{rel}: its hash is not the one SHA256SUMS (or, where it does not list it, the run's \
             ledger) gives (damaged, edited, or written by no run of this folder)"
        ));
    }
    let record: Record = match serde_json::from_slice(&bytes) {
        Ok(r) => r,
        Err(e) => return redo(format!("{rel}: not a record ({e})")),
    };
    if record.spec_sha256 != spec_sha256(plan, spec) {
        return redo(format!(
            "{rel}: made from another spec (the manifest changed)"
        ));
    }
    if let Some(text) = record
        .seed_string
        .as_deref()
        .filter(|t| *t != record.seed.to_string())
    {
        return redo(format!(
            "{rel}: seed_string `{text}` is not its seed {}",
            record.seed
        ));
    }
    let mut files = vec![(rel, h)];
    if let Some(t) = &record.trajectory {
        let expected = format!("trajectories/{stem}.mcap");
        if *t != expected {
            return redo(format!(
                "{}: names trajectory `{t}`, not `{expected}`",
                files[0].0
            ));
        }
        let why = match file_sha256(&dir.join(t)) {
            Ok(th) if known(t, &th) => {
                files.push((t.clone(), th));
                None
            }
            Ok(_) => Some(format!("{t}: differs from its hash")),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Some(format!(
                "{t}: missing (trajectories are not committed; a rerun regenerates it)"
            )),
            Err(e) => Some(format!("{t}: cannot read ({e})")),
        };
        if let Some(why) = why {
            return Found::Redo {
                why,
                expect: Some(bytes),
            };
        }
    }
    Found::Done {
        record: Box::new(record),
        files,
    }
}

/// Reopens tier folder `dir` where a run finished it under another plan: its
/// `run.json` names another manifest (by hash) or tier than `plan`'s, or cannot be read.
/// A manifest edited to plan more (another replica, a variant added) then extends the
/// folder, which would otherwise go on claiming to be finished under the old plan while
/// the new records land unvouched beside it. Every record and trajectory the folder's
/// `SHA256SUMS` lists (`sums`) gets its ledger back, with the very hashes `SHA256SUMS`
/// gave (so nothing is trusted that was not); then `SHA256SUMS` goes, and after it
/// `run.json`, `summary.csv` and `manifest.ron`, which the run writes again when the new
/// plan is complete. Stopped anywhere, it is done again by the next run. Returns the
/// number of ledgers written, or `None` where the folder was not finished under another
/// plan.
pub(super) fn reopen_if_replanned(
    dir: &Path,
    plan: &Plan,
    sums: &BTreeMap<String, String>,
) -> std::io::Result<Option<usize>> {
    let run_json = dir.join("run.json");
    let run: Option<serde_json::Value> = match crate::record::read_text(&run_json) {
        Ok(text) => serde_json::from_str(&text).ok(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(_) => None,
    };
    let same = run.is_some_and(|r| {
        r["manifest_sha256"].as_str() == Some(plan.manifest_sha256.as_str())
            && r["tier"].as_str() == Some(plan.tier.as_str())
    });
    if same {
        return Ok(None);
    }
    // Per stem: its record's hash, and its trajectory's path and hash.
    type Vouched<'a> = (Option<&'a str>, Option<(&'a str, &'a str)>);
    let mut ledgers: BTreeMap<&str, Vouched> = BTreeMap::new();
    for (path, hash) in sums {
        if let Some(stem) = path
            .strip_prefix("realisations/")
            .and_then(|p| p.strip_suffix(".json"))
        {
            ledgers.entry(stem).or_default().0 = Some(hash);
        } else if let Some(stem) = path
            .strip_prefix("trajectories/")
            .and_then(|p| p.strip_suffix(".mcap"))
        {
            ledgers.entry(stem).or_default().1 = Some((path, hash));
        }
    }
    if !ledgers.is_empty() {
        crate::record::make_dirs(dir, &["ledger"])?;
    }
    let mut written = 0;
    for (stem, (record, trajectory)) in &ledgers {
        // A trajectory without its record has nothing to vouch for it.
        if let Some(record) = record {
            crate::record::write_ledger(dir, stem, record, *trajectory)?;
            written += 1;
        }
    }
    for name in ["SHA256SUMS", "run.json", "summary.csv", "manifest.ron"] {
        match std::fs::remove_file(dir.join(name)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(std::io::Error::new(
                    e.kind(),
                    format!("{}: {e}", dir.join(name).display()),
                ))
            }
            _ => {}
        }
    }
    Ok(Some(written))
}
