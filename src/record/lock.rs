//! One run per tier folder: an advisory lock on `<tier folder>/.lock`, released by
//! the operating system when the process ends, however it ends.
//!
//! A whole-tier run holds it exclusively; shards of a campaign (`--only`) hold it
//! shared, so that the tasks of a job array write into one folder side by side while
//! no whole-tier run (or a second one) can start beside them. The exclusive holder
//! writes its pid and host into the file, for the refusal message of the next run.
//!
//! A run that ends well removes `.lock` ([`FolderLock::release`]) if it holds it
//! exclusively (shards leave it: others may hold it beside them). It unlinks the name
//! while it still holds the lock, and only if the name still leads to the file it
//! locked. A run that opened the old file before the unlink and locks it after the
//! release holds a file no name leads to; [`lock_folder`] therefore checks, once it holds
//! the lock, that `.lock` is still the file it locked (same device and inode), and
//! starts again with the file now at the name if not. So at every moment at most one
//! run (or a set of shards) holds the file at the name, even where the folder itself
//! cannot be locked.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

/// A held lock; dropping it releases it.
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
    _dir: Option<File>,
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

/// Opens the lock file without following a link at its name and without waiting on a
/// pipe there, creating it if missing; on a read-only file system an existing one is
/// opened for reading (a lock needs no write). Returns the file and whether it can be
/// written.
fn open_lock(path: &Path) -> Result<(File, bool), String> {
    let flags = libc::O_NOFOLLOW | libc::O_NONBLOCK | libc::O_CLOEXEC;
    let opened = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .custom_flags(flags)
        .open(path);
    let (file, writable) = match opened {
        Ok(f) => (f, true),
        Err(e) if e.raw_os_error() == Some(libc::EROFS) => {
            let f = OpenOptions::new()
                .read(true)
                .custom_flags(flags)
                .open(path)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            (f, false)
        }
        Err(e) if e.raw_os_error() == Some(libc::ELOOP) => {
            return Err(format!(
                "{}: a symbolic link where silo keeps its lock file; silo never writes \
                 through a link: remove it",
                path.display()
            ))
        }
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    match file.metadata() {
        // A second name for the file (a hard link to a file elsewhere) would have that
        // file truncated and written with the pid.
        Ok(m) if m.is_file() && m.nlink() > 1 => Err(format!(
            "{}: a hard link to another file (it has {} names) where silo keeps its lock \
             file: remove it",
            path.display(),
            m.nlink()
        )),
        Ok(m) if m.is_file() => Ok((file, writable)),
        Ok(_) => Err(format!(
            "{}: not a regular file (a pipe, device or folder) where silo keeps its lock \
             file: remove it",
            path.display()
        )),
        Err(e) => Err(format!("{}: {e}", path.display())),
    }
}

/// Takes the folder's lock without waiting: exclusively, or shared. The error names
/// the lock file and, where it knows, the holder's pid and host.
///
/// The lock is held on `.lock` and on the folder itself: a `.lock` deleted while a run
/// holds it does not let a second run start beside it (its new `.lock` is free, the
/// folder is not). Where the file system cannot lock a folder, `.lock` alone serves.
/// A `.lock` removed by its holder ([`FolderLock::release`]) between this run's opening
/// it and locking it is let go, and the file now at the name tried instead.
pub fn lock_folder(dir: &Path, exclusive: bool) -> Result<FolderLock, String> {
    let path = lock_path(dir);
    // Each retry follows a removal by a run that ended meanwhile; runs do not end
    // that fast for long.
    for _ in 0..16 {
        let (file, writable) = open_lock(&path)?;
        if let Some(lock) = lock_opened(dir, file, writable, exclusive)? {
            return Ok(lock);
        }
    }
    Err(format!(
        "{}: removed again and again by other runs while this one tried to lock it; try          again",
        path.display()
    ))
}

/// Whether `file` is the file at `path` now (same device and inode; a link there is
/// not followed).
fn is_at(file: &File, path: &Path) -> bool {
    match (file.metadata(), std::fs::symlink_metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Locks `file`, just opened at `dir`'s lock path, then the folder. `Ok(None)` where the
/// file is no longer at the path once locked (its holder removed it as it ended): the
/// caller opens the path again.
fn lock_opened(
    dir: &Path,
    mut file: File,
    writable: bool,
    exclusive: bool,
) -> Result<Option<FolderLock>, String> {
    let path = lock_path(dir);
    let named = |e: std::io::Error| format!("{}: {e}", path.display());
    let try_lock = |f: &File| {
        if exclusive {
            f.try_lock()
        } else {
            f.try_lock_shared()
        }
    };
    let busy = |holder: &str| {
        let who = if holder.is_empty() {
            "the shards of a campaign".to_string()
        } else {
            holder.to_string()
        };
        format!(
            "{}: another silo run is writing this folder ({who}); wait for it to end \
             (the lock is released when it exits)",
            path.display()
        )
    };
    match try_lock(&file) {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = (&file).take(4096).read_to_string(&mut holder);
            return Err(busy(holder.trim()));
        }
        Err(TryLockError::Error(e)) => return Err(named(e)),
    }
    if !is_at(&file, &path) {
        return Ok(None);
    }
    let folder = File::open(dir).ok();
    if let Some(d) = &folder {
        if let Err(TryLockError::WouldBlock) = try_lock(d) {
            return Err(busy("its .lock was removed while it runs"));
        }
    }
    if exclusive && writable {
        let me = format!("pid {} on {}\n", std::process::id(), host());
        file.set_len(0).map_err(named)?;
        file.rewind().map_err(named)?;
        file.write_all(me.as_bytes()).map_err(named)?;
    }
    Ok(Some(FolderLock {
        _file: file,
        _dir: folder,
        path,
        exclusive,
    }))
}

impl FolderLock {
    /// Ends a run that went well: removes `.lock` if this lock holds it exclusively and
    /// the name still leads to the file it locked, then releases the lock. Unlinking
    /// removes the name only (a link planted there is removed, never its target). A
    /// shared holder leaves the file, as do a read-only folder and a failed removal:
    /// the next run locks it as before.
    pub fn release(self) {
        if self.exclusive && is_at(&self._file, &self.path) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// The lock a run of `only` (a `--only` range, or the whole tier) takes: a whole-tier
/// run exclusively, a shard shared. A run of an empty range (the Slurm finish step,
/// `--only 0..0`, which writes only what completes the folder) takes it exclusively
/// when no shard holds it, so that it may remove what killed shards left, and shared
/// otherwise.
pub fn lock_for_run(
    dir: &Path,
    only: Option<&std::ops::Range<usize>>,
) -> Result<FolderLock, String> {
    match only {
        None => lock_folder(dir, true),
        Some(r) if r.is_empty() => lock_folder(dir, true).or_else(|_| lock_folder(dir, false)),
        Some(_) => lock_folder(dir, false),
    }
}

/// Removes the temporary files (`.NAME.PID.tmp`) that killed runs left in `dir` and
/// the given subfolders (and links planted at such names: unlinking one removes the
/// link, not its target); call it only while holding the lock exclusively. A subfolder
/// that is a link is not looked into. Returns how many it removed.
pub fn remove_orphans(dir: &Path, subs: &[&str]) -> usize {
    let mut n = 0;
    for d in std::iter::once(dir.to_path_buf()).chain(subs.iter().map(|s| dir.join(s))) {
        if !std::fs::symlink_metadata(&d).is_ok_and(|m| m.is_dir()) {
            continue;
        }
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name();
            let name = name.to_string_lossy();
            let is_file = e.file_type().is_ok_and(|t| t.is_file() || t.is_symlink());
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
    fn a_removed_lock_file_does_not_let_a_second_run_in() {
        let d = tempfile::tempdir().unwrap();
        let _a = lock_folder(d.path(), true).unwrap();
        std::fs::remove_file(lock_path(d.path())).unwrap();
        let e = lock_folder(d.path(), true).unwrap_err();
        assert!(e.contains("another silo run"), "{e}");
        assert!(lock_folder(d.path(), false).is_err());
    }

    #[test]
    fn a_linked_or_piped_lock_is_refused_and_its_target_untouched() {
        let d = tempfile::tempdir().unwrap();
        let decoy = d.path().join("decoy");
        std::fs::write(&decoy, b"keep\n").unwrap();
        let dir = d.path().join("tier");
        std::fs::create_dir(&dir).unwrap();
        std::os::unix::fs::symlink(&decoy, lock_path(&dir)).unwrap();
        let e = lock_folder(&dir, true).unwrap_err();
        assert!(e.contains("a symbolic link"), "{e}");
        assert_eq!(std::fs::read(&decoy).unwrap(), b"keep\n");
        std::fs::remove_file(lock_path(&dir)).unwrap();
        assert!(std::process::Command::new("mkfifo")
            .arg(lock_path(&dir))
            .status()
            .unwrap()
            .success());
        let e = lock_folder(&dir, true).unwrap_err();
        assert!(e.contains("not a regular file"), "{e}");
        std::fs::remove_file(lock_path(&dir)).unwrap();
        std::fs::hard_link(&decoy, lock_path(&dir)).unwrap();
        let e = lock_folder(&dir, true).unwrap_err();
        assert!(e.contains("a hard link"), "{e}");
        assert_eq!(std::fs::read(&decoy).unwrap(), b"keep\n");
    }

    #[test]
    fn a_run_that_ends_removes_its_lock_and_shards_leave_theirs() {
        let d = tempfile::tempdir().unwrap();
        let path = lock_path(d.path());
        let shard = lock_folder(d.path(), false).unwrap();
        let beside = lock_folder(d.path(), false).unwrap();
        shard.release();
        assert!(
            path.exists(),
            "a shard removed the lock of the shard beside it"
        );
        assert!(
            lock_folder(d.path(), true).is_err(),
            "{beside:?} is still held"
        );
        beside.release();
        let whole = lock_folder(d.path(), true).unwrap();
        whole.release();
        assert!(!path.exists(), "the exclusive holder left its .lock");
        // The next run makes it again and holds it.
        let next = lock_folder(d.path(), true).unwrap();
        assert!(path.exists());
        assert!(lock_folder(d.path(), true).is_err());
        drop(next);
    }

    #[test]
    fn a_lock_file_removed_between_open_and_lock_is_not_held() {
        // A waiter opened `.lock`; its holder then released and removed it.
        let d = tempfile::tempdir().unwrap();
        let (stale, writable) = open_lock(&lock_path(d.path())).unwrap();
        lock_folder(d.path(), true).unwrap().release();
        assert!(lock_opened(d.path(), stale, writable, true)
            .unwrap()
            .is_none());
        // The waiter opens the name again: a new file, which it holds, and a second
        // run is refused on it.
        let a = lock_folder(d.path(), true).unwrap();
        assert!(is_at(&a._file, &a.path));
        assert!(lock_folder(d.path(), true).is_err());
        assert!(lock_folder(d.path(), false).is_err());
    }

    #[test]
    fn release_removes_only_the_file_it_locked() {
        let d = tempfile::tempdir().unwrap();
        let decoy = d.path().join("decoy");
        std::fs::write(&decoy, b"keep\n").unwrap();
        let dir = d.path().join("tier");
        std::fs::create_dir(&dir).unwrap();
        let a = lock_folder(&dir, true).unwrap();
        // Someone put a link at the name while the run held the lock.
        std::fs::remove_file(lock_path(&dir)).unwrap();
        std::os::unix::fs::symlink(&decoy, lock_path(&dir)).unwrap();
        a.release();
        let planted = std::fs::symlink_metadata(lock_path(&dir)).unwrap();
        assert!(
            planted.file_type().is_symlink(),
            "the planted link was removed"
        );
        assert_eq!(std::fs::read(&decoy).unwrap(), b"keep\n");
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
