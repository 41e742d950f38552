//! `SHA256SUMS` of a run folder, in the format `sha256sum -c` reads.
//!
//! A sums file is read strictly ([`read_sums`]): every line `<64 hex>  <path>`, the
//! path relative and inside the folder (no `/` at the start, no `..`), no path twice,
//! at least one line. Hex is accepted in either case and compared in lower case.

use crate::folder::{file_sha256, read_text, write_atomic};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io;
use std::path::{Component, Path, PathBuf};

/// The SHA-256 of bytes, as lowercase hex.
pub fn bytes_sha256(bytes: &[u8]) -> String {
    crate::engine::scene::hex(&Sha256::digest(bytes))
}

/// Writes `dir/SHA256SUMS` from `(path, hash)` pairs (paths relative to `dir`, hashes
/// already checked by the caller), sorted by path, one `<hex>  <path>` line each.
pub fn write_sums_of(dir: &Path, entries: &BTreeMap<String, String>) -> io::Result<String> {
    let mut text = String::new();
    for (path, hash) in entries {
        text.push_str(&format!("{hash}  {path}\n"));
    }
    write_atomic(&dir.join("SHA256SUMS"), text.as_bytes())?;
    Ok(text)
}

/// Writes `dir/SHA256SUMS` over `files` (paths relative to `dir`), hashing each now.
pub fn write_sums(dir: &Path, files: &[PathBuf]) -> io::Result<String> {
    let mut entries = BTreeMap::new();
    for f in files {
        let p = dir.join(f);
        let h = file_sha256(&p)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", p.display())))?;
        entries.insert(f.display().to_string(), h);
    }
    write_sums_of(dir, &entries)
}

/// A sums file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SumsError {
    /// The folder has no SHA256SUMS, or it cannot be read.
    #[error("{0}: {1}")]
    Io(PathBuf, io::Error),
    /// A line that is not `<64 hex>  <relative path inside the folder>`, or a path
    /// listed twice.
    #[error("{file}:{line}: {why}")]
    Malformed {
        /// The SHA256SUMS file.
        file: PathBuf,
        /// Line number.
        line: usize,
        /// What is wrong with it.
        why: String,
    },
    /// No line at all: an empty list proves nothing.
    #[error("{0}: lists no file")]
    Empty(PathBuf),
}

/// Whether `path` is relative and stays inside its folder (no root, no `..`).
pub fn is_inside(path: &str) -> bool {
    !path.is_empty()
        && Path::new(path)
            .components()
            .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
}

/// Reads `dir/SHA256SUMS` strictly: path → lowercase hash.
pub fn read_sums(dir: &Path) -> Result<BTreeMap<String, String>, SumsError> {
    let sums = dir.join("SHA256SUMS");
    let text = read_text(&sums).map_err(|e| SumsError::Io(sums.clone(), e))?;
    let mut out = BTreeMap::new();
    for (k, line) in text.lines().enumerate() {
        let bad = |why: &str| SumsError::Malformed {
            file: sums.clone(),
            line: k + 1,
            why: why.to_string(),
        };
        let (hash, path) = line
            .split_once("  ")
            .ok_or_else(|| bad("not a `<hash>  <path>` line"))?;
        if hash.len() != 64 || !hash.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(bad("the hash is not 64 hexadecimal digits"));
        }
        if !is_inside(path) {
            return Err(bad(&format!(
                "`{path}` is not a relative path inside the folder"
            )));
        }
        if out
            .insert(path.to_string(), hash.to_ascii_lowercase())
            .is_some()
        {
            return Err(bad(&format!("`{path}` is listed twice")));
        }
    }
    if out.is_empty() {
        return Err(SumsError::Empty(sums));
    }
    Ok(out)
}

/// What [`verify_sums`] found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Verified {
    /// Files whose hash matched.
    pub ok: usize,
    /// One line per file that is missing (and not optional) or differs.
    pub bad: Vec<String>,
    /// Optional files that are absent (listed, not present, not counted as bad).
    pub absent: Vec<String>,
}

/// Recomputes every hash in `dir/SHA256SUMS`. A listed file for which `optional`
/// holds may be absent (it is reported in [`Verified::absent`]); when present it must
/// match like any other.
pub fn verify_sums_with(
    dir: &Path,
    optional: &dyn Fn(&str) -> bool,
) -> Result<(Verified, BTreeMap<String, String>), SumsError> {
    let entries = read_sums(dir)?;
    let mut v = Verified::default();
    for (path, hash) in &entries {
        // A link on the way (a folder of the path) could lead anywhere: not followed.
        if let Some(link) = crate::folder::link_in(dir, path) {
            v.bad.push(format!(
                "{path}: FAILED: `{link}` is a symbolic link (a results folder holds its files \
                 itself; silo does not follow links in it)"
            ));
            continue;
        }
        let p = dir.join(path);
        match file_sha256(&p) {
            Ok(h) if &h == hash => v.ok += 1,
            Ok(h) => v
                .bad
                .push(format!("{path}: FAILED (expected {hash}, got {h})")),
            Err(e) if e.kind() == io::ErrorKind::NotFound && optional(path) => {
                v.absent.push(path.clone())
            }
            Err(e) => v.bad.push(format!("{path}: FAILED to read ({e})")),
        }
    }
    Ok((v, entries))
}

/// Recomputes every hash in `dir/SHA256SUMS`. Returns one line per file that is
/// missing or differs (empty when everything matches) and the number checked.
pub fn verify_sums(dir: &Path) -> Result<(Vec<String>, usize), SumsError> {
    let (v, entries) = verify_sums_with(dir, &|_| false)?;
    Ok((v.bad, entries.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sums_with(text: &str) -> Result<BTreeMap<String, String>, SumsError> {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("SHA256SUMS"), text).unwrap();
        read_sums(d.path())
    }

    #[test]
    fn sums_are_read_strictly() {
        let h = "a".repeat(64);
        assert!(matches!(sums_with(""), Err(SumsError::Empty(_))));
        for path in ["/etc/passwd", "../x", "a/../../b", ""] {
            let e = sums_with(&format!("{h}  {path}\n")).unwrap_err();
            assert!(e.to_string().contains("not a relative path"), "{path}: {e}");
        }
        let e = sums_with(&format!("{h}  a\n{h}  a\n")).unwrap_err();
        assert!(e.to_string().contains("listed twice"), "{e}");
        let e = sums_with(&format!("{}  a\n", "g".repeat(64))).unwrap_err();
        assert!(e.to_string().contains("64 hexadecimal"), "{e}");
        let upper = sums_with(&format!("{}  a/b.json\n", "AB".repeat(32))).unwrap();
        assert_eq!(upper["a/b.json"], "ab".repeat(32));
    }

    #[test]
    fn verify_accepts_uppercase_hex_and_optional_absent_files() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("a"), b"x").unwrap();
        let h = file_sha256(&d.path().join("a")).unwrap().to_uppercase();
        let gone = "b".repeat(64);
        std::fs::write(
            d.path().join("SHA256SUMS"),
            format!("{h}  a\n{gone}  t/x.mcap\n{gone}  r.json\n"),
        )
        .unwrap();
        let (v, _) = verify_sums_with(d.path(), &|p| p.ends_with(".mcap")).unwrap();
        assert_eq!(v.ok, 1);
        assert_eq!(v.absent, vec!["t/x.mcap".to_string()]);
        assert_eq!(v.bad.len(), 1, "{v:?}");
        assert!(v.bad[0].starts_with("r.json: FAILED to read"));
    }
}
