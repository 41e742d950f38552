//! Reading and writing the files of a folder (a results folder, a manifest, a fixture).
//!
//! A results folder is hostile ground: whoever prepared it may have put a symbolic link,
//! a named pipe or a device where a file or folder should be. Every file `silo` reads
//! from such a folder or writes into it goes through this module:
//!
//! - reads ([`read_file`], [`file_sha256`]) open without following a link and without
//!   waiting (`O_NOFOLLOW | O_NONBLOCK`), check with `fstat` that what they opened is a
//!   regular file, and stop at a size bound;
//! - writes ([`write_atomic`], [`create_new`]) create a temporary file that did not
//!   exist (`O_CREAT | O_EXCL | O_NOFOLLOW`: a link planted at its name is removed, never
//!   followed) and rename it over the file's name, which replaces a link there rather
//!   than write through it; a folder in a file's place is refused;
//! - folders the program makes inside an output root ([`make_dirs`]) are refused when a
//!   link or a file stands at their name, so nothing lands outside the root.
//!
//! The root a user names (`--out`, the folder given to `verify` or `analyse`) may itself
//! be a link: only what is below it is checked. Between a check and the use of a folder
//! a racing process could still swap it; the checks close the static cases a prepared
//! folder can set up.

use sha2::{Digest, Sha256};
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Component, Path, PathBuf};

/// The largest file [`read_file`] reads (records, ledgers, sums files and tables are far
/// smaller: the largest committed one is under 100 KiB).
pub const MAX_FOLDER_FILE_BYTES: u64 = 256 << 20;

/// What stands at a path, named for messages: "a symbolic link", "a named pipe", ….
fn kind_of(t: std::fs::FileType) -> &'static str {
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a folder"
    } else if t.is_fifo() {
        "a named pipe"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "a regular file"
    }
}

fn invalid(why: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, why)
}

/// `path` opened for reading if it is a regular file, without following a link at its
/// name (unless `follow`) and without waiting for a writer (a pipe opened with
/// `O_NONBLOCK` returns at once, and the `fstat` that follows refuses it). Returns the
/// file and its size.
fn open_regular(path: &Path, follow: bool) -> io::Result<(File, u64)> {
    let nofollow = if follow { 0 } else { libc::O_NOFOLLOW };
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(nofollow | libc::O_NONBLOCK | libc::O_CLOEXEC)
        .open(path);
    let file = match file {
        Ok(f) => f,
        // ELOOP: the name is a link (O_NOFOLLOW).
        Err(e) if e.raw_os_error() == Some(libc::ELOOP) => {
            return Err(invalid(
                "a symbolic link, not a regular file (a results folder holds its files \
                 itself; silo does not follow links in it)"
                    .into(),
            ))
        }
        Err(e) => return Err(e),
    };
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(invalid(format!(
            "{}, not a regular file (a pipe, device or folder)",
            kind_of(meta.file_type())
        )));
    }
    Ok((file, meta.len()))
}

/// The bytes of `path`, a regular file (see [`open_regular`]), at most `limit` of them:
/// a longer one is refused with [`io::ErrorKind::InvalidData`]. A missing file is
/// [`io::ErrorKind::NotFound`], as from [`std::fs::read`].
pub fn read_regular_at_most(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    read_bounded(open_regular(path, false)?, limit)
}

/// [`read_regular_at_most`] for a file that a folder names rather than holds (the
/// manifest a campaign's `campaign.json` points to): a link at its name is followed,
/// but only a regular file is read, without waiting on a pipe.
pub fn read_named_regular_at_most(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    read_bounded(open_regular(path, true)?, limit)
}

/// At most `limit` bytes of an opened regular file of size `len`.
fn read_bounded((file, len): (File, u64), limit: u64) -> io::Result<Vec<u8>> {
    if len > limit {
        return Err(invalid(format!("longer than {limit} bytes")));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    // The size can grow between fstat and the read: the bound holds regardless.
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(invalid(format!("longer than {limit} bytes")));
    }
    Ok(bytes)
}

/// The bytes of a file that a results folder holds (a record, a ledger, a sums file, a
/// listed output): a regular file, not a link, a pipe or a device, at most
/// [`MAX_FOLDER_FILE_BYTES`]. A missing file is [`io::ErrorKind::NotFound`].
pub fn read_file(path: &Path) -> io::Result<Vec<u8>> {
    read_regular_at_most(path, MAX_FOLDER_FILE_BYTES)
}

/// [`read_file`] as UTF-8 text.
pub fn read_text(path: &Path) -> io::Result<String> {
    String::from_utf8(read_file(path)?).map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e))
}

/// The bytes of `path`, a file named on the command line, at most `limit` of them: a
/// longer one (or a device that never ends, `/dev/zero`) is refused after `limit + 1`
/// bytes, with [`io::ErrorKind::InvalidData`]. Unlike [`read_file`], a pipe is read and
/// a link followed: the user named the file.
pub fn read_at_most(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    let mut bytes = vec![];
    File::open(path)?.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(invalid(format!("longer than {limit} bytes")));
    }
    Ok(bytes)
}

/// The SHA-256 of a file (a regular one, opened as [`read_file`] opens it), as
/// lowercase hex, streamed: a large trajectory is not held in memory.
pub fn file_sha256(path: &Path) -> io::Result<String> {
    let (mut file, _) = open_regular(path, false)?;
    let (mut hasher, mut buf) = (Sha256::new(), vec![0u8; 1 << 16]);
    loop {
        match file.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => hasher.update(&buf[..n]),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(crate::engine::scene::hex(&hasher.finalize()))
}

/// Creates `path` as a new, empty file for writing, never through a link: opened with
/// `O_CREAT | O_EXCL | O_NOFOLLOW`, so an existing name is not opened. What a killed run
/// (or someone else) left at that name, a file or a link, is unlinked first (which
/// removes a link itself, not its target); a folder there is refused. A missing parent
/// folder is made (one level: the folder above it must exist).
pub fn create_new(path: &Path) -> io::Result<File> {
    let open = || {
        OpenOptions::new()
            .write(true)
            .create_new(true)
            .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
            .open(path)
    };
    match open() {
        Ok(f) => return Ok(f),
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
            let meta = std::fs::symlink_metadata(path)?;
            if meta.is_dir() {
                return Err(invalid(format!(
                    "{}: a folder where silo writes a file; remove it",
                    path.display()
                )));
            }
            std::fs::remove_file(path)?;
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
                match std::fs::create_dir(parent) {
                    Ok(()) => {}
                    Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
                    Err(e) => return Err(e),
                }
            }
        }
        Err(e) => return Err(e),
    }
    open()
}

/// The temporary name [`write_atomic`] writes `path` under: `.NAME.PID.tmp` beside it
/// (what [`crate::record::remove_orphans`] removes).
pub fn temporary_name(path: &Path) -> PathBuf {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Refuses a folder at the name of a file about to be written: a rename cannot replace
/// it, and it is not silo's to remove. Anything else there (a link, a pipe, a device) is
/// replaced by the rename, which never opens it.
pub fn check_writable_name(path: &Path) -> io::Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => Err(invalid(format!(
            "{}: a folder where silo writes a file; move it away",
            path.display()
        ))),
        Ok(_) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io::Error::new(e.kind(), format!("{}: {e}", path.display()))),
    }
}

/// Writes `bytes` to `path` through a new temporary file in the same folder (see
/// [`create_new`]) and a rename, so that a reader never sees a half-written file and a
/// link at `path` is replaced, never written through. A file that already holds exactly
/// these bytes is left as it is (a resume that changes nothing writes nothing, and so
/// works on a read-only copy). Errors name the file; no temporary file is left behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let named = |e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", path.display()));
    check_writable_name(path)?;
    let unchanged = std::fs::symlink_metadata(path)
        .is_ok_and(|m| m.is_file() && m.len() == bytes.len() as u64)
        && read_file(path).is_ok_and(|old| old == bytes);
    if unchanged {
        return Ok(());
    }
    let tmp = temporary_name(path);
    let written = (|| {
        let mut f = create_new(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(named(e));
    }
    Ok(())
}

/// Makes (where missing) the folders `rel` below `root`, one component at a time, and
/// returns `root/rel`. `root` itself, named by the user, may be a link (it is made with
/// its parents if missing); below it, a link, a file or anything else at a folder's name
/// is refused with a message naming it, so that nothing is written outside the root.
pub fn make_dirs(root: &Path, rel: &[&str]) -> io::Result<PathBuf> {
    let named = |p: &Path, e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", p.display()));
    std::fs::create_dir_all(root).map_err(|e| named(root, e))?;
    let mut p = root.to_path_buf();
    for part in rel {
        for c in Path::new(part).components() {
            let Component::Normal(c) = c else {
                return Err(invalid(format!(
                    "{}: `{part}` is not a folder name inside it",
                    p.display()
                )));
            };
            p.push(c);
            check_real_dir(&p, true)?;
        }
    }
    Ok(p)
}

/// Checks that `p` is a real folder, not a link to one (nor a file, pipe or device);
/// with `create`, a missing one is made.
pub fn check_real_dir(p: &Path, create: bool) -> io::Result<()> {
    let refuse = |what: &str| {
        Err(invalid(format!(
            "{}: {what} where silo expects a folder of its own; silo never writes through \
             a link: remove it (or name the real folder)",
            p.display()
        )))
    };
    match std::fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(m) => refuse(kind_of(m.file_type())),
        Err(e) if e.kind() == io::ErrorKind::NotFound && create => {
            match std::fs::create_dir(p) {
                Ok(()) => Ok(()),
                // Made meanwhile by another run: check what it is.
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => check_real_dir(p, false),
                Err(e) => Err(io::Error::new(e.kind(), format!("{}: {e}", p.display()))),
            }
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io::Error::new(e.kind(), format!("{}: {e}", p.display()))),
    }
}

/// The first folder on the way from `dir` to `rel` that is a symbolic link, if any: a
/// listed path must not lead outside its folder through one. (`rel`'s last component
/// is not looked at: [`read_file`] and [`file_sha256`] refuse a link there.)
pub fn link_in(dir: &Path, rel: &str) -> Option<String> {
    let mut p = dir.to_path_buf();
    let mut shown = PathBuf::new();
    let parts: Vec<Component> = Path::new(rel).components().collect();
    for c in parts.iter().take(parts.len().saturating_sub(1)) {
        p.push(c);
        shown.push(c);
        if std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_symlink()) {
            return Some(shown.display().to_string());
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_replaces_a_link_and_never_writes_through_it() {
        let d = tempfile::tempdir().unwrap();
        let decoy = d.path().join("decoy");
        std::fs::write(&decoy, b"keep").unwrap();
        let at = d.path().join("f");
        std::os::unix::fs::symlink(&decoy, &at).unwrap();
        // A link planted at the temporary name as well.
        std::os::unix::fs::symlink(&decoy, temporary_name(&at)).unwrap();
        write_atomic(&at, b"new").unwrap();
        assert_eq!(std::fs::read(&decoy).unwrap(), b"keep");
        assert!(std::fs::symlink_metadata(&at).unwrap().is_file());
        assert_eq!(std::fs::read(&at).unwrap(), b"new");
        assert!(!temporary_name(&at).exists());
    }

    #[test]
    fn a_folder_at_a_files_name_is_refused_and_nothing_is_left() {
        let d = tempfile::tempdir().unwrap();
        let at = d.path().join("r.json");
        std::fs::create_dir(&at).unwrap();
        let e = write_atomic(&at, b"x").unwrap_err().to_string();
        assert!(e.contains("a folder where silo writes a file"), "{e}");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    #[test]
    fn unchanged_bytes_are_not_rewritten() {
        let d = tempfile::tempdir().unwrap();
        let at = d.path().join("f");
        write_atomic(&at, b"same").unwrap();
        let ino = |p: &Path| std::os::unix::fs::MetadataExt::ino(&std::fs::metadata(p).unwrap());
        let before = ino(&at);
        write_atomic(&at, b"same").unwrap();
        assert_eq!(ino(&at), before);
        write_atomic(&at, b"other").unwrap();
        assert_ne!(ino(&at), before);
    }

    #[test]
    fn reads_refuse_links_pipes_and_devices_without_blocking() {
        let d = tempfile::tempdir().unwrap();
        let fifo = d.path().join("p");
        assert!(std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success());
        let e = read_file(&fifo).unwrap_err().to_string();
        assert!(e.contains("a named pipe, not a regular file"), "{e}");
        let link = d.path().join("l");
        std::os::unix::fs::symlink("/etc/hostname", &link).unwrap();
        let e = file_sha256(&link).unwrap_err().to_string();
        assert!(e.contains("a symbolic link, not a regular file"), "{e}");
        let e = read_file(Path::new("/dev/null")).unwrap_err().to_string();
        assert!(e.contains("a device"), "{e}");
        std::fs::write(d.path().join("big"), vec![0u8; 11]).unwrap();
        let e = read_regular_at_most(&d.path().join("big"), 10).unwrap_err();
        assert!(e.to_string().contains("longer than 10 bytes"), "{e}");
    }

    #[test]
    fn folders_below_the_root_are_never_links() {
        let d = tempfile::tempdir().unwrap();
        let elsewhere = tempfile::tempdir().unwrap();
        std::os::unix::fs::symlink(elsewhere.path(), d.path().join("exp")).unwrap();
        let e = make_dirs(d.path(), &["exp", "tier"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a symbolic link where silo expects a folder"),
            "{e}"
        );
        assert_eq!(std::fs::read_dir(elsewhere.path()).unwrap().count(), 0);
        let ok = make_dirs(d.path(), &["a", "b"]).unwrap();
        assert!(ok.is_dir());
        assert!(make_dirs(d.path(), &["../x"]).is_err());
        assert_eq!(link_in(d.path(), "exp/tier/x"), Some("exp".to_string()));
        assert_eq!(link_in(d.path(), "a/b"), None);
        assert_eq!(
            link_in(d.path(), "exp"),
            None,
            "the last component is the reader's"
        );
    }
}
