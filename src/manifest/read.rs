//! Reading a manifest: at most [`MAX_MANIFEST_BYTES`], its `version` first, then the
//! whole file through that version's derived types (version 1 converted to version 2),
//! RON's errors with their line and column, and then [`super::validate`].

use super::schema::{Manifest, VERSION};
use super::v1::{upgrade, ManifestV1};
use super::validate::{bad_version, validate, ManifestError};
use super::Overrides;
use serde::de::DeserializeOwned;
use serde::Deserialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// A manifest with the path and bytes it was read from.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The parsed, validated manifest.
    pub manifest: Manifest,
    /// Its path.
    pub path: PathBuf,
    /// Its bytes as read (a tier folder's `manifest.ron` is these, not the file read
    /// again: it may have been edited since, or be a pipe).
    pub bytes: Vec<u8>,
}

/// The most bytes a manifest may have (the project's largest is under 10 KiB): the read
/// stops there, so a device named as a manifest (`/dev/zero`) cannot make it run forever.
pub const MAX_MANIFEST_BYTES: u64 = 1 << 20;

/// Reads (at most [`MAX_MANIFEST_BYTES`]; a pipe is read like a file), parses and
/// validates a manifest named on the command line.
pub fn load(path: &Path) -> Result<Loaded, ManifestError> {
    load_bytes(path, crate::folder::read_at_most(path, MAX_MANIFEST_BYTES))
}

/// [`load`] for the `manifest.ron` a results folder holds: only a regular file is read
/// (not a link, a pipe or a device, whose open or read could block for ever; see
/// [`crate::record::read_file`]), at most [`MAX_MANIFEST_BYTES`].
pub fn load_from_folder(path: &Path) -> Result<Loaded, ManifestError> {
    load_bytes(
        path,
        crate::folder::read_regular_at_most(path, MAX_MANIFEST_BYTES),
    )
}

/// [`load`] for a manifest that a results folder names (`slurm/campaign.json`): a link
/// is followed, but only a regular file is read (see
/// [`crate::folder::read_named_regular_at_most`]), so a pipe cannot block the reader.
pub fn load_named(path: &Path) -> Result<Loaded, ManifestError> {
    load_bytes(
        path,
        crate::folder::read_named_regular_at_most(path, MAX_MANIFEST_BYTES),
    )
}

fn load_bytes(path: &Path, bytes: std::io::Result<Vec<u8>>) -> Result<Loaded, ManifestError> {
    let io = |source| ManifestError::Io {
        file: path.to_path_buf(),
        source,
    };
    let bytes = bytes.map_err(io)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))?;
    let manifest = parse(text, path)?;
    Ok(Loaded {
        manifest,
        path: path.to_path_buf(),
        bytes,
    })
}

/// Parses and validates manifest text; `path` names it in errors. Version 1 is read
/// and converted to version 2; another version is refused before the rest is read.
pub fn parse(text: &str, path: &Path) -> Result<Manifest, ManifestError> {
    // A byte-order mark, as some editors write, is not RON: read past it.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // Where the version cannot be read alone, the whole file's errors say why.
    let m = match from_ron::<Versioned>(text, path).map(|v| v.version) {
        Ok(1) => upgrade(from_ron::<ManifestV1>(text, path)?),
        Ok(VERSION) | Err(_) => from_ron::<Manifest>(text, path)?,
        Ok(other) => return Err(bad_version(path, other)),
    };
    validate(&m, path)?;
    Ok(m)
}

/// What is read of a manifest before the rest: its version.
#[derive(Deserialize)]
#[serde(rename = "Experiment")]
struct Versioned {
    version: u32,
}

/// `text` read as a `T`, RON's error as a [`ManifestError::Parse`] with its place.
fn from_ron<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, ManifestError> {
    let options =
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    options.from_str(text).map_err(|e| {
        let (line, col) = (e.span.start.line, e.span.start.col);
        let mut message = e.code.to_string();
        // RON reads `6000.0` for an integer field as 6000 followed by a stray `.`.
        let here: Vec<char> = text
            .lines()
            .nth(line.saturating_sub(1))
            .unwrap_or("")
            .chars()
            .collect();
        let at = col.saturating_sub(1);
        if here.get(at) == Some(&'.') && at > 0 && here[at - 1].is_ascii_digit() {
            message =
                format!("{message}: this field is an integer; write it without a decimal point");
        }
        if let Some(hint) = nested_hint(&e.code) {
            message = format!("{message}; {hint}");
        }
        ManifestError::Parse {
            file: path.to_path_buf(),
            line,
            col,
            message,
        }
    })
}

/// For a version-1 override written flat in a version-2 tier or variant, how to write
/// it; for a wall kind that is not one, where that wall belongs.
fn nested_hint(code: &ron::Error) -> Option<String> {
    let ron::Error::NoSuchStructField {
        found,
        outer: Some(outer),
        ..
    } = code
    else {
        return None;
    };
    if outer == "WallKinds" && found == "lid" {
        return Some("the lid is of the floor's kind: give `floor` its material".into());
    }
    let section = matches!(outer.as_str(), "Tier" | "Variant");
    (section && Overrides::fields().contains(&found.as_str())).then(|| {
        format!(
            "in version {VERSION} a tier's or a variant's protocol and cell values go inside \
             `set: (…)`, as `set: ({found}: …)`"
        )
    })
}

impl Loaded {
    /// The SHA-256 of its bytes, as lowercase hex (a plan's `manifest_sha256`).
    pub fn sha256(&self) -> String {
        crate::engine::scene::hex(&Sha256::digest(&self.bytes))
    }
}

/// The manifest of the run folder `dir` and where it was found: its own `manifest.ron`
/// (written when the tier completes), else `manifest` (the command line's), else
/// `experiments/<experiment>.ron` of the current folder, the experiment being the
/// name of `dir`'s parent.
pub fn load_for_run_folder(
    dir: &Path,
    manifest: Option<&Path>,
) -> Result<(Loaded, PathBuf), String> {
    let own = dir.join("manifest.ron");
    let experiment = dir
        .parent()
        .and_then(Path::file_name)
        .and_then(|n| n.to_str())
        .unwrap_or_default();
    let guess = Path::new("experiments").join(format!("{experiment}.ron"));
    let (loaded, from) = if std::fs::symlink_metadata(&own).is_ok() {
        (load_from_folder(&own), own)
    } else if let Some(m) = manifest {
        (load(m), m.to_path_buf())
    } else if guess.is_file() {
        (load(&guess), guess)
    } else {
        return Err(format!(
            "{}: a run folder without its manifest.ron (a run writes it when the tier \
             completes) and no {}: run from the repository's root, or name the manifest \
             (`silo campaign status --manifest`)",
            dir.display(),
            guess.display()
        ));
    };
    let loaded = loaded.map_err(|e| e.to_string())?;
    if loaded.manifest.name != experiment {
        return Err(format!(
            "{}: the folder is of experiment `{experiment}`, {} is of `{}`",
            dir.display(),
            from.display(),
            loaded.manifest.name
        ));
    }
    Ok((loaded, from))
}
