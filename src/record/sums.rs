//! `SHA256SUMS` of a run folder, in the format `sha256sum -c` reads, and atomic writes.

use sha2::{Digest, Sha256};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename,
/// so that a reader never sees a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// The SHA-256 of a file, as lowercase hex.
pub fn file_sha256(path: &Path) -> io::Result<String> {
    let bytes = std::fs::read(path)?;
    Ok(crate::scene::hex(&Sha256::digest(&bytes)))
}

/// Writes `dir/SHA256SUMS` over `files` (paths relative to `dir`), sorted by path,
/// one `<hex>  <path>` line each.
pub fn write_sums(dir: &Path, files: &[PathBuf]) -> io::Result<String> {
    let mut files = files.to_vec();
    files.sort();
    let mut text = String::new();
    for f in &files {
        let h = file_sha256(&dir.join(f))?;
        text.push_str(&format!("{h}  {}\n", f.display()));
    }
    write_atomic(&dir.join("SHA256SUMS"), text.as_bytes())?;
    Ok(text)
}

/// A difference found by [`verify_sums`].
#[derive(Debug, thiserror::Error)]
pub enum SumsError {
    /// The folder has no SHA256SUMS, or it cannot be read.
    #[error("{0}: {1}")]
    Io(PathBuf, io::Error),
    /// A line that is not `<64 hex>  <path>`.
    #[error("{file}:{line}: not a SHA256SUMS line")]
    Malformed {
        /// The SHA256SUMS file.
        file: PathBuf,
        /// Line number.
        line: usize,
    },
}

/// Recomputes every hash in `dir/SHA256SUMS`. Returns one line per file that is
/// missing or differs (empty when everything matches) and the number checked.
pub fn verify_sums(dir: &Path) -> Result<(Vec<String>, usize), SumsError> {
    let sums = dir.join("SHA256SUMS");
    let text = std::fs::read_to_string(&sums).map_err(|e| SumsError::Io(sums.clone(), e))?;
    let mut bad = vec![];
    let mut n = 0;
    for (k, line) in text.lines().enumerate() {
        let (hash, path) = line.split_once("  ").ok_or(SumsError::Malformed {
            file: sums.clone(),
            line: k + 1,
        })?;
        if hash.len() != 64 || !hash.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(SumsError::Malformed {
                file: sums.clone(),
                line: k + 1,
            });
        }
        n += 1;
        match file_sha256(&dir.join(path)) {
            Ok(h) if h == hash => {}
            Ok(h) => bad.push(format!("{path}: FAILED (expected {hash}, got {h})")),
            Err(e) => bad.push(format!("{path}: FAILED to read ({e})")),
        }
    }
    Ok((bad, n))
}
