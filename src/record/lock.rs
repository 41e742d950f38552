//! One run per tier folder: an advisory lock on `<tier folder>/.lock`, released by
//! the operating system when the process ends, however it ends.
//!
//! A whole-tier run holds it exclusively; shards of a campaign (`--only`) hold it
//! shared, so that the tasks of a job array write into one folder side by side while
//! no whole-tier run (or a second one) can start beside them. The exclusive holder
//! writes its pid and host into the file, for the refusal message of the next run.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// A held lock; dropping it releases it.
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
    /// The lock file.
    pub path: PathBuf,
    /// Whether it is held exclusively.
    pub exclusive: bool,
}

/// The lock file of a tier folder.
pub fn lock_path(dir: &Path) -> PathBuf {
    dir.join(".lock")
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "unknown host".into())
}

/// Takes the folder's lock without waiting: exclusively, or shared. The error names
/// the lock file and, where it knows, the holder's pid and host.
pub fn lock_folder(dir: &Path, exclusive: bool) -> Result<FolderLock, String> {
    let path = lock_path(dir);
    let named = |e: std::io::Error| format!("{}: {e}", path.display());
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(named)?;
    let got = if exclusive {
        file.try_lock()
    } else {
        file.try_lock_shared()
    };
    match got {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            let holder = holder.trim();
            let who = if holder.is_empty() {
                "the shards of a campaign".to_string()
            } else {
                holder.to_string()
            };
            return Err(format!(
                "{}: another silo run is writing this folder ({who}); wait for it to end \
                 (the lock is released when it exits)",
                path.display()
            ));
        }
        Err(TryLockError::Error(e)) => return Err(named(e)),
    }
    if exclusive {
        let me = format!("pid {} on {}\n", std::process::id(), host());
        file.set_len(0).map_err(named)?;
        file.rewind().map_err(named)?;
        file.write_all(me.as_bytes()).map_err(named)?;
    }
    Ok(FolderLock {
        _file: file,
        path,
        exclusive,
    })
}

/// Removes the temporary files (`.NAME.PID.tmp`) that killed runs left in `dir` and
/// the given subfolders; call it only while holding the lock exclusively. Returns how
/// many it removed.
pub fn remove_orphans(dir: &Path, subs: &[&str]) -> usize {
    let mut n = 0;
    for d in std::iter::once(dir.to_path_buf()).chain(subs.iter().map(|s| dir.join(s))) {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name();
            let name = name.to_string_lossy();
            let is_file = e.file_type().is_ok_and(|t| t.is_file());
            if is_file
                && name.starts_with('.')
                && name.ends_with(".tmp")
                && std::fs::remove_file(e.path()).is_ok()
            {
                n += 1;
            }
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_exclusive_run_is_refused_with_the_holders_pid_and_shards_share() {
        let d = tempfile::tempdir().unwrap();
        let a = lock_folder(d.path(), true).unwrap();
        let e = lock_folder(d.path(), true).unwrap_err();
        assert!(e.contains(&format!("pid {}", std::process::id())), "{e}");
        assert!(lock_folder(d.path(), false).is_err());
        drop(a);
        let s1 = lock_folder(d.path(), false).unwrap();
        let _s2 = lock_folder(d.path(), false).unwrap();
        assert!(lock_folder(d.path(), true).is_err());
        drop(s1);
    }

    #[test]
    fn orphans_are_removed_and_nothing_else() {
        let d = tempfile::tempdir().unwrap();
        std::fs::create_dir(d.path().join("realisations")).unwrap();
        std::fs::write(d.path().join(".x.json.123.tmp"), b"").unwrap();
        std::fs::write(d.path().join("realisations/.y.json.9.tmp"), b"").unwrap();
        std::fs::write(d.path().join("realisations/y.json"), b"").unwrap();
        assert_eq!(remove_orphans(d.path(), &["realisations"]), 2);
        assert!(d.path().join("realisations/y.json").exists());
    }
}
