//! `silo verify`: every `SHA256SUMS` under a folder recomputed, every tier folder
//! checked complete against its own plan, and every file that nothing vouches for
//! named.
//!
//! Which folders: every folder under the root (itself included, links not followed, so
//! a link loop cannot make the walk run forever) that holds a `SHA256SUMS`, or that is
//! a tier folder, one with any of `manifest.ron`, `run.json`, `summary.csv`,
//! `realisations/`, `trajectories/`, `timings/` or `ledger/`. A tier folder that has
//! neither a `SHA256SUMS` nor a `ledger/` fails: nothing vouches for what it holds.
//!
//! A tier folder knows what it should hold: `manifest.ron` and `run.json` name the
//! manifest, the tier and its number of realisations, so the plan is expanded again and
//! every planned realisation's record (and the trajectory it names) must be listed and
//! match. Without `run.json` (which is then a failure of its own) the tier is the
//! folder's name, and the plan is checked all the same. Trajectories
//! (`trajectories/*.mcap`) are large and not committed: one that is listed but absent
//! is reported as absent by design, not as a failure (`silo run` regenerates it byte
//! for byte, checking the record); one that is present must match.
//!
//! A listed file is read only as a regular file reached without a symbolic link (see
//! [`crate::record::read_file`]). Files that no `SHA256SUMS` lists are named as
//! unlisted (and fail the check under `--strict`), except what is outside the sums by
//! design: `timings/`, `slurm/`, `.lock`, the wall-time table of the speed–accuracy
//! study, and the folders verified on their own. A link that leaves its folder, and a
//! `.rejected` record (a rerun that did not give the record beside it back), always
//! fail.
//!
//! A tier folder that is not finished (no `SHA256SUMS` yet, a long campaign committed
//! as its realisations land) holds the ledgers its runs wrote (`ledger/*.sha256`):
//! each record, and the trajectory it names, is checked against its ledger, and the
//! folder is reported as unfinished, never as complete.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `verify` found in one folder.
#[derive(Clone, Debug)]
pub struct FolderReport {
    /// The folder.
    pub dir: PathBuf,
    /// Files that matched.
    pub ok: usize,
    /// Problems, one line each; empty when the folder verifies.
    pub bad: Vec<String>,
    /// Listed trajectories absent by design.
    pub absent: Vec<String>,
    /// For a tier folder: the realisations its plan has.
    pub planned: Option<usize>,
    /// Files (relative to the folder) that neither `SHA256SUMS` nor a ledger lists, and
    /// that are not outside them by design: problems under `--strict`.
    pub unlisted: Vec<String>,
    /// Whether the folder is an unfinished tier folder, checked against its ledgers.
    pub unfinished: bool,
}

impl FolderReport {
    /// Nothing checked yet.
    fn empty(dir: &Path) -> FolderReport {
        FolderReport {
            dir: dir.to_path_buf(),
            ok: 0,
            bad: vec![],
            absent: vec![],
            planned: None,
            unlisted: vec![],
            unfinished: false,
        }
    }
}

/// Whether a listed file may be absent: a trajectory.
pub fn optional(path: &str) -> bool {
    path.starts_with("trajectories/") && path.ends_with(".mcap")
}

/// What marks a tier folder (see the module docs).
const TIER_MARKS: [&str; 7] = [
    "manifest.ron",
    "run.json",
    "summary.csv",
    "realisations",
    "trajectories",
    "timings",
    "ledger",
];

/// Whether anything stands at `p` (a link included, not followed).
fn exists(p: &Path) -> bool {
    std::fs::symlink_metadata(p).is_ok()
}

/// Whether `d` holds a `SHA256SUMS`.
fn has_sums(d: &Path) -> bool {
    exists(&d.join("SHA256SUMS"))
}

/// Whether `d` is a tier folder by what it holds.
fn is_tier_folder(d: &Path) -> bool {
    TIER_MARKS.iter().any(|m| exists(&d.join(m)))
}

/// Whether `verify` checks `d` as a folder of its own.
fn is_checked_folder(d: &Path) -> bool {
    has_sums(d) || is_tier_folder(d)
}

/// Every folder under `dir` (itself included) that holds a `SHA256SUMS` or is a tier
/// folder (see the module docs), in path order, without following symbolic links.
pub fn sums_folders(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        if is_checked_folder(&d) {
            out.push(d.clone());
        }
        if let Ok(entries) = std::fs::read_dir(&d) {
            let mut subs: Vec<PathBuf> = entries
                .flatten()
                .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
                .map(|e| e.path())
                .collect();
            subs.sort();
            stack.extend(subs.into_iter().rev());
        }
    }
    out
}

/// The records `realisations/*.json` a folder holds, relative to it, sorted.
fn record_names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir.join("realisations"))
        .map(|e| {
            e.flatten()
                .map(|e| format!("realisations/{}", e.file_name().to_string_lossy()))
                .filter(|n| n.ends_with(".json"))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// Verifies an unfinished tier folder: every ledger's files, and that every record has
/// a ledger. `planned` stays None: the plan is not known before `run.json` exists.
fn verify_unfinished(dir: &Path) -> (FolderReport, BTreeSet<String>) {
    let mut r = FolderReport::empty(dir);
    r.unfinished = true;
    let mut listed = BTreeSet::new();
    let mut ledgers: Vec<PathBuf> = std::fs::read_dir(dir.join("ledger"))
        .map(|e| e.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    ledgers.sort();
    for l in ledgers {
        if l.extension().is_none_or(|x| x != "sha256") {
            continue;
        }
        let text = match crate::record::read_text(&l) {
            Ok(t) => t,
            Err(e) => {
                r.bad.push(format!("{}: cannot read ({e})", l.display()));
                continue;
            }
        };
        for line in text.lines() {
            let Some((hash, path)) = line.split_once("  ") else {
                r.bad
                    .push(format!("{}: not a `<hash>  <path>` line", l.display()));
                continue;
            };
            if !crate::record::is_inside(path) {
                r.bad
                    .push(format!("{}: `{path}` is outside the folder", l.display()));
                continue;
            }
            listed.insert(path.to_string());
            if let Some(link) = crate::record::link_in(dir, path) {
                r.bad.push(format!(
                    "{path}: FAILED: `{link}` is a symbolic link (a results folder holds its \
                     files itself)"
                ));
                continue;
            }
            match crate::record::file_sha256(&dir.join(path)) {
                Ok(h) if h.eq_ignore_ascii_case(hash) => r.ok += 1,
                Ok(_) => r
                    .bad
                    .push(format!("{path}: FAILED (differs from its ledger)")),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound && optional(path) => {
                    r.absent.push(path.to_string())
                }
                Err(e) => r.bad.push(format!("{path}: FAILED to read ({e})")),
            }
        }
    }
    let names = record_names(dir);
    if names.is_empty() {
        r.bad.push(
            "realisations/: no record, so nothing to verify (an unfinished folder holds the \
             records its runs have finished, each with its ledger)"
                .into(),
        );
    }
    for n in names {
        if !listed.contains(&n) {
            r.bad.push(format!("{n}: no ledger vouches for it"));
        }
    }
    (r, listed)
}

/// The plan of the tier folder `dir`, from its `manifest.ron` and `run.json` (or, when
/// `run.json` cannot be read, the folder's name as the tier: its absence is reported
/// elsewhere, and the plan is still checked).
fn folder_plan(dir: &Path) -> Result<crate::manifest::Plan, String> {
    let run_path = dir.join("run.json");
    let run: Option<serde_json::Value> = crate::record::read_text(&run_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let manifest = dir.join("manifest.ron");
    let loaded = crate::manifest::load_from_folder(&manifest)
        .map_err(|e| format!("{e}: the folder's completeness cannot be checked"))?;
    let Some(run) = run else {
        let tier = dir
            .file_name()
            .and_then(|n| n.to_str())
            .ok_or_else(|| format!("{}: no tier name", dir.display()))?;
        return loaded.plan(tier).map_err(|e| {
            format!("{e} (run.json is unreadable, so the tier was taken from the folder's name)")
        });
    };
    let tier = run["tier"]
        .as_str()
        .ok_or_else(|| format!("{}: no tier", run_path.display()))?;
    if run["manifest_sha256"].as_str() != Some(loaded.sha256().as_str()) {
        return Err(format!(
            "{}: its manifest_sha256 is not the hash of manifest.ron",
            run_path.display()
        ));
    }
    let plan = loaded.plan(tier).map_err(|e| e.to_string())?;
    if run["realisations"].as_u64() != Some(plan.realisations.len() as u64) {
        return Err(format!(
            "{}: says {} realisations, the plan has {}",
            run_path.display(),
            run["realisations"],
            plan.realisations.len()
        ));
    }
    Ok(plan)
}

/// Checks a finished tier folder against its plan: every planned record (and the
/// trajectory it names) listed, made from the plan's spec; nothing listed that the plan
/// does not have.
fn check_complete(
    dir: &Path,
    entries: &std::collections::BTreeMap<String, String>,
) -> FolderReport {
    let mut r = FolderReport::empty(dir);
    for f in ["manifest.ron", "run.json", "summary.csv"] {
        if !entries.contains_key(f) {
            r.bad.push(format!("{f}: not listed in SHA256SUMS"));
        }
    }
    let listed_records: BTreeSet<&String> = entries
        .keys()
        .filter(|k| k.starts_with("realisations/") && k.ends_with(".json"))
        .collect();
    if listed_records.is_empty() {
        r.bad
            .push("SHA256SUMS lists no record (realisations/*.json)".into());
    }
    let plan = match folder_plan(dir) {
        Ok(p) => p,
        Err(e) => {
            r.bad.push(e);
            return r;
        }
    };
    r.planned = Some(plan.realisations.len());
    let mut expected: BTreeSet<String> = BTreeSet::new();
    for spec in &plan.realisations {
        let rel = format!("realisations/{}.json", spec.stem());
        expected.insert(rel.clone());
        if !entries.contains_key(&rel) {
            r.bad.push(format!(
                "{rel}: planned realisation #{} not listed in SHA256SUMS",
                spec.index
            ));
            continue;
        }
        let Some(rec) = crate::record::read_text(&dir.join(&rel))
            .ok()
            .and_then(|t| serde_json::from_str::<crate::record::Record>(&t).ok())
        else {
            r.bad.push(format!("{rel}: not a record"));
            continue;
        };
        if rec.spec_sha256 != crate::record::spec_sha256(&plan, spec) {
            r.bad
                .push(format!("{rel}: made from another spec than the plan's"));
        }
        if let Some(t) = &rec.trajectory {
            expected.insert(t.clone());
            if !entries.contains_key(t) {
                r.bad
                    .push(format!("{t}: named by {rel}, not listed in SHA256SUMS"));
            }
        }
    }
    for k in entries.keys() {
        let planned_kind = k.starts_with("realisations/") || k.starts_with("trajectories/");
        if planned_kind && !expected.contains(k) {
            r.bad.push(format!(
                "{k}: listed in SHA256SUMS, but no planned realisation has it"
            ));
        }
    }
    r
}

/// Files outside an analysed root's sums by design: wall times, which differ between
/// runs (see [`crate::analysis::speed`]).
const UNHASHED_TABLES: [&str; 1] = ["tables/speed_accuracy_wall.csv"];

/// Whether `path` (relative to its folder) is outside the folder's sums by design (see
/// the module docs): the sums themselves, the lock, wall times, Slurm's scripts and
/// logs, and an unfinished folder's ledgers (the list it is checked against).
fn outside_sums_by_design(path: &str, unfinished: bool) -> bool {
    let first = path.split('/').next().unwrap_or(path);
    matches!(first, "SHA256SUMS" | ".lock" | "timings" | "slurm")
        || (unfinished && first == "ledger")
        || UNHASHED_TABLES.contains(&path)
}

/// Walks `dir` (links not followed, folders verified on their own skipped) and sorts
/// what no list vouches for: unlisted files, and the links that leave the folder and the
/// `.rejected` records, which are problems in any case.
fn unlisted_in(dir: &Path, listed: &BTreeSet<String>, r: &mut FolderReport) {
    let root = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    let mut stack = vec![(dir.to_path_buf(), String::new())];
    let mut found = vec![];
    while let Some((d, rel)) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let path = if rel.is_empty() {
                name.clone()
            } else {
                format!("{rel}/{name}")
            };
            if outside_sums_by_design(&path, r.unfinished) {
                continue;
            }
            let Ok(t) = e.file_type() else { continue };
            if t.is_dir() {
                if !is_checked_folder(&e.path()) {
                    stack.push((e.path(), path));
                }
                continue;
            }
            found.push((path, e.path(), t));
        }
    }
    found.sort_by(|a, b| a.0.cmp(&b.0));
    for (path, full, t) in found {
        if t.is_symlink() {
            let inside = std::fs::canonicalize(&full).is_ok_and(|c| c.starts_with(&root));
            if !inside {
                let target = std::fs::read_link(&full)
                    .map_or_else(|_| "?".into(), |p| p.display().to_string());
                r.bad.push(format!(
                    "{path}: a symbolic link that leaves the folder (to {target}); a results \
                     folder holds its files itself"
                ));
                continue;
            }
        }
        if path.ends_with(".rejected") {
            r.bad.push(format!(
                "{path}: a rerun's output that did not reproduce the verified one beside it \
                 (`silo run` said so); compare the two, then remove one"
            ));
            continue;
        }
        if !listed.contains(&path) {
            r.unlisted.push(path);
        }
    }
}

/// Verifies one folder: its sums and, for a tier folder, its completeness; the files
/// nothing vouches for are in [`FolderReport::unlisted`].
pub fn verify_folder(dir: &Path) -> FolderReport {
    if !has_sums(dir) {
        if !exists(&dir.join("ledger")) {
            let mut r = FolderReport::empty(dir);
            let n = record_names(dir).len();
            r.bad.push(format!(
                "no SHA256SUMS and no ledger/: nothing vouches for this tier folder's files \
                 ({n} records); a finished folder has SHA256SUMS, an unfinished one the \
                 ledgers of its runs"
            ));
            return r;
        }
        let (mut r, listed) = verify_unfinished(dir);
        unlisted_in(dir, &listed, &mut r);
        return r;
    }
    let (verified, entries) = match crate::record::verify_sums_with(dir, &optional) {
        Ok(v) => v,
        Err(e) => {
            let mut r = FolderReport::empty(dir);
            r.bad.push(e.to_string());
            return r;
        }
    };
    let tier = is_tier_folder(dir)
        || entries.keys().any(|k| {
            k.starts_with("realisations/")
                || k.starts_with("trajectories/")
                || matches!(k.as_str(), "manifest.ron" | "run.json" | "summary.csv")
        });
    let mut r = if tier {
        check_complete(dir, &entries)
    } else {
        FolderReport::empty(dir)
    };
    r.ok = verified.ok;
    r.absent = verified.absent;
    let mut bad = verified.bad;
    bad.append(&mut r.bad);
    r.bad = bad;
    let listed: BTreeSet<String> = entries.into_keys().collect();
    unlisted_in(dir, &listed, &mut r);
    r
}

/// Verifies every folder with a `SHA256SUMS`, and every tier folder, under `dir`;
/// returns the report text and whether everything verified. Unlisted files are named
/// but pass (see [`verify_tree_with`]).
pub fn verify_tree(dir: &Path) -> (String, bool) {
    verify_tree_with(dir, false)
}

/// [`verify_tree`]; with `strict`, a file that nothing lists fails the check too.
pub fn verify_tree_with(dir: &Path, strict: bool) -> (String, bool) {
    let folders = sums_folders(dir);
    let mut text = String::new();
    if folders.is_empty() {
        let _ = writeln!(text, "{}: no SHA256SUMS found", dir.display());
        return (text, false);
    }
    let mut ok = true;
    let (mut absent, mut unlisted) = (0, 0);
    for d in folders {
        let mut r = verify_folder(&d);
        if strict {
            for u in &r.unlisted {
                r.bad.push(format!(
                    "{u}: listed in no SHA256SUMS or ledger (--strict: every file is vouched for)"
                ));
            }
        }
        let plan = if r.unfinished {
            ", UNFINISHED: checked against the runs' ledgers; SHA256SUMS is written when every \
             planned realisation is done"
                .to_string()
        } else {
            r.planned.map_or(String::new(), |n| {
                format!(", all {n} planned realisations listed")
            })
        };
        if r.bad.is_empty() {
            let _ = write!(text, "{}: {} files OK{plan}", d.display(), r.ok);
        } else {
            ok = false;
            let _ = write!(
                text,
                "{}: {} problem{} ({} files OK)",
                d.display(),
                r.bad.len(),
                if r.bad.len() == 1 { "" } else { "s" },
                r.ok
            );
        }
        if !r.absent.is_empty() {
            let _ = write!(text, "; {} trajectories absent by design", r.absent.len());
        }
        if !r.unlisted.is_empty() && !strict {
            let _ = write!(text, "; {} unlisted files", r.unlisted.len());
        }
        text.push('\n');
        for b in &r.bad {
            let _ = writeln!(text, "  {b}");
        }
        if !strict {
            for u in r.unlisted.iter().take(20) {
                let _ = writeln!(text, "  unlisted: {u}");
            }
            if r.unlisted.len() > 20 {
                let _ = writeln!(text, "  … and {} more unlisted", r.unlisted.len() - 20);
            }
        }
        absent += r.absent.len();
        unlisted += r.unlisted.len();
    }
    if absent > 0 {
        let _ = writeln!(
            text,
            "{absent} listed trajectories (*.mcap) are absent: they are not committed (see \
             .gitignore); `silo run` (or `make reproduce`) regenerates them and checks that \
             the rerun gives the committed record byte for byte. Present ones were checked."
        );
    }
    if unlisted > 0 && !strict {
        let _ = writeln!(
            text,
            "{unlisted} files are listed in no SHA256SUMS or ledger: nothing vouches for them \
             (`silo verify --strict` fails on them)"
        );
    }
    (text, ok)
}
