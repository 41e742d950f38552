//! `silo verify`: every `SHA256SUMS` under a folder recomputed, and every tier folder
//! checked complete against its own plan.
//!
//! A tier folder knows what it should hold: `manifest.ron` and `run.json` name the
//! manifest, the tier and its number of realisations, so the plan is expanded again and
//! every planned realisation's record (and the trajectory it names) must be listed and
//! match. Trajectories (`trajectories/*.mcap`) are large and not committed: one that is
//! listed but absent is reported as absent by design, not as a failure (`silo run`
//! regenerates it byte for byte, checking the record); one that is present must match.
//! The walk does not follow symbolic links, so a link loop cannot make it run forever.
//!
//! A tier folder that is not finished (no `SHA256SUMS` yet, a long campaign committed
//! as its realisations land) holds the ledgers its runs wrote (`ledger/*.sha256`):
//! each record, and the trajectory it names, is checked against its ledger, and the
//! folder is reported as unfinished, never as complete.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `verify` found in one folder with a `SHA256SUMS`.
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
        }
    }
}

/// Whether a listed file may be absent: a trajectory.
pub fn optional(path: &str) -> bool {
    path.starts_with("trajectories/") && path.ends_with(".mcap")
}

/// Every folder under `dir` (itself included) that holds a `SHA256SUMS`, or that is
/// an unfinished tier folder (a `ledger/` and no `SHA256SUMS`), in path order, without
/// following symbolic links.
pub fn sums_folders(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        if d.join("SHA256SUMS").is_file() || d.join("ledger").is_dir() {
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

/// Verifies an unfinished tier folder: every ledger's files, and that every record has
/// a ledger. `planned` stays None: the plan is not known before `run.json` exists.
fn verify_unfinished(dir: &Path) -> FolderReport {
    let mut r = FolderReport::empty(dir);
    let mut listed = std::collections::BTreeSet::new();
    let mut ledgers: Vec<PathBuf> = std::fs::read_dir(dir.join("ledger"))
        .map(|e| e.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    ledgers.sort();
    for l in ledgers {
        if l.extension().is_none_or(|x| x != "sha256") {
            continue;
        }
        let text = crate::record::read_text(&l).unwrap_or_default();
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
    let mut names: Vec<String> = std::fs::read_dir(dir.join("realisations"))
        .map(|e| {
            e.flatten()
                .map(|e| format!("realisations/{}", e.file_name().to_string_lossy()))
                .filter(|n| n.ends_with(".json"))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    for n in names {
        if !listed.contains(&n) {
            r.bad.push(format!("{n}: no ledger vouches for it"));
        }
    }
    r
}

/// Verifies one folder: its sums and, for a tier folder, its completeness.
pub fn verify_folder(dir: &Path) -> FolderReport {
    if !dir.join("SHA256SUMS").exists() {
        return verify_unfinished(dir);
    }
    let mut r = FolderReport::empty(dir);
    let entries = match crate::record::verify_sums_with(dir, &optional) {
        Ok((v, entries)) => {
            r.ok = v.ok;
            r.bad = v.bad;
            r.absent = v.absent;
            entries
        }
        Err(e) => {
            r.bad.push(e.to_string());
            return r;
        }
    };
    if !dir.join("run.json").exists() {
        return r;
    }
    // A tier folder: its plan, from its own manifest and run.json.
    let plan = (|| -> Result<_, String> {
        let run_path = dir.join("run.json");
        let text = crate::record::read_text(&run_path)
            .map_err(|e| format!("{}: {e}", run_path.display()))?;
        let run: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", run_path.display()))?;
        let tier = run["tier"]
            .as_str()
            .ok_or_else(|| format!("{}: no tier", run_path.display()))?;
        let loaded = crate::manifest::load(&dir.join("manifest.ron")).map_err(|e| e.to_string())?;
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
    })();
    let plan = match plan {
        Ok(p) => p,
        Err(e) => {
            r.bad.push(e);
            return r;
        }
    };
    r.planned = Some(plan.realisations.len());
    for f in ["manifest.ron", "run.json", "summary.csv"] {
        if !entries.contains_key(f) {
            r.bad.push(format!("{f}: not listed in SHA256SUMS"));
        }
    }
    for spec in &plan.realisations {
        let rel = format!("realisations/{}.json", spec.stem());
        if !entries.contains_key(&rel) {
            r.bad.push(format!(
                "{rel}: planned realisation #{} not listed in SHA256SUMS",
                spec.index
            ));
            continue;
        }
        let Some(rec) = crate::record::read_text(&dir.join(&rel))
            .ok()
            .and_then(|t| serde_json::from_str::<crate::runner::Record>(&t).ok())
        else {
            r.bad.push(format!("{rel}: not a record"));
            continue;
        };
        if rec.spec_sha256 != crate::runner::spec_sha256(&plan, spec) {
            r.bad
                .push(format!("{rel}: made from another spec than the plan's"));
        }
        if let Some(t) = &rec.trajectory {
            if !entries.contains_key(t) {
                r.bad
                    .push(format!("{t}: named by {rel}, not listed in SHA256SUMS"));
            }
        }
    }
    r
}

/// Verifies every folder with a `SHA256SUMS` under `dir`; returns the report text and
/// whether everything verified.
pub fn verify_tree(dir: &Path) -> (String, bool) {
    let folders = sums_folders(dir);
    let mut text = String::new();
    if folders.is_empty() {
        let _ = writeln!(text, "{}: no SHA256SUMS found", dir.display());
        return (text, false);
    }
    let mut ok = true;
    let mut absent = 0;
    for d in folders {
        let r = verify_folder(&d);
        let unfinished = !d.join("SHA256SUMS").exists();
        let plan = if unfinished {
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
        text.push('\n');
        for b in &r.bad {
            let _ = writeln!(text, "  {b}");
        }
        absent += r.absent.len();
    }
    if absent > 0 {
        let _ = writeln!(
            text,
            "{absent} listed trajectories (*.mcap) are absent: they are not committed (see \
             .gitignore); `silo run` (or `make reproduce`) regenerates them and checks that \
             the rerun gives the committed record byte for byte. Present ones were checked."
        );
    }
    (text, ok)
}
