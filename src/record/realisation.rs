//! The record of one realisation, `realisations/<stem>.json` of a tier folder: its
//! type, its bytes, where it lives, and reading and writing it with the ledger and the
//! timing beside it (the folder's layout is in [`crate::runner`]). A record is found by
//! its key, [`spec_sha256`](super::spec_sha256).

use super::{write_atomic, Profiles};
use crate::manifest::RealisationSpec;
use crate::math::Real;
use crate::protocol::{ClogReport, Outcome, Settling};
use crate::rate::RateFit;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The record of one realisation, `realisations/<stem>.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// Format tag.
    pub format: String,
    /// Engine version that produced it.
    pub engine_version: String,
    /// SHA-256 of everything that defines the realisation (see [`spec_sha256`](super::spec_sha256)): the
    /// record is a pure function of it, whatever the manifest, tier or index.
    pub spec_sha256: String,
    /// `silo` or `hopper`.
    pub container: crate::engine::geometry::Container,
    /// Outlet width D (d).
    pub outlet_d: Real,
    /// Angle α (degrees).
    pub angle_deg: Real,
    /// Replica within the system.
    pub replica: u32,
    /// Seed of the pour.
    pub seed: u64,
    /// The seed in decimal digits, for JSON readers that hold numbers as doubles (exact
    /// only to 2⁵³; most seeds are larger). Written by every run; a record whose string
    /// is not its seed's is rejected when read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed_string: Option<String>,
    /// Grains poured.
    pub grains: u32,
    /// Grain volume πd³/6 (m³).
    pub grain_volume: Real,
    /// End count.
    pub end_count: u32,
    /// Time step (s).
    pub dt: Real,
    /// `finished`, `jammed`, `timed_out`, or `failed`.
    pub outcome: Outcome,
    /// The error, when `failed`.
    pub error: Option<String>,
    /// Settling values (SPEC §6.2), absent when failed before opening.
    pub settling: Option<Settling>,
    /// Steps taken.
    pub steps: u64,
    /// Grain-steps taken.
    pub grain_steps: u64,
    /// Simulated discharge time (s).
    pub discharge_time: Real,
    /// Remaining count every record interval: [t (s), n].
    pub remaining: Vec<(Real, u32)>,
    /// Discharge rate W, for finished realisations with enough points.
    pub rate: Option<RateFit>,
    /// Velocity profiles, for the realisations the manifest selects.
    pub profiles: Option<Profiles>,
    /// Frames handed to the recorders.
    pub frames: u32,
    /// SHA-256 chain over every frame's state (see `FrameHasher`).
    pub frames_sha256: Option<String>,
    /// State hash at the end.
    pub final_state_hash: Option<String>,
    /// The MCAP file, relative to the tier folder, if one was written.
    pub trajectory: Option<String>,
    /// The variant (speed–accuracy study); absent for a manifest's own values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variant: Option<String>,
    /// A paired variant's: the key ([`packing_key`](super::packing_key)) of the reference's packing it
    /// started from; `settling` is then that packing's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub packing_sha256: Option<String>,
    /// A paired variant's at another material: its settling again from that packing at
    /// its own material and time step, times counted from the change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resettling: Option<Settling>,
    /// The clogging protocol's avalanches, clogs and arches, where it ran (`rate` is
    /// then absent: W is the flow between clogs, [`ClogReport::flow_rate`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clogging: Option<ClogReport>,
}

/// The tier folder of a run.
pub fn tier_dir(out: &Path, experiment: &str, tier: &str) -> PathBuf {
    out.join(experiment).join(tier)
}

/// Reads the record of a realisation, if it exists and was made from this very spec.
/// Checks nothing else: a resume uses [`crate::runner::check_realisation`].
pub fn read_record(dir: &Path, spec: &RealisationSpec, spec_hash: &str) -> Option<Record> {
    let path = dir
        .join("realisations")
        .join(format!("{}.json", spec.stem()));
    let text = super::read_text(&path).ok()?;
    let r: Record = serde_json::from_str(&text).ok()?;
    (r.spec_sha256 == spec_hash).then_some(r)
}

/// The hashes a run wrote for a realisation (its ledger, `ledger/<stem>.sha256`, in
/// `sha256sum` format): what a resume checks the files against before the tier's
/// `SHA256SUMS` exists. Path → lowercase hash; empty when absent or malformed.
pub fn read_ledger(dir: &Path, stem: &str) -> BTreeMap<String, String> {
    let text =
        super::read_text(&dir.join("ledger").join(format!("{stem}.sha256"))).unwrap_or_default();
    let mut out = BTreeMap::new();
    for line in text.lines() {
        match line.split_once("  ") {
            Some((h, p)) if h.len() == 64 && h.bytes().all(|b| b.is_ascii_hexdigit()) => {
                out.insert(p.to_string(), h.to_ascii_lowercase());
            }
            _ => return BTreeMap::new(),
        }
    }
    out
}

/// Writes the ledger of realisation `stem`: the hash of its record and, if it has one,
/// of its trajectory (`(path, hash)`), in `sha256sum` format, trajectory first.
pub fn write_ledger(
    dir: &Path,
    stem: &str,
    record_sha256: &str,
    trajectory: Option<(&str, &str)>,
) -> std::io::Result<()> {
    let mut ledger = String::new();
    if let Some((t, h)) = trajectory {
        ledger.push_str(&format!("{h}  {t}\n"));
    }
    ledger.push_str(&format!("{record_sha256}  realisations/{stem}.json\n"));
    write_atomic(
        &dir.join("ledger").join(format!("{stem}.sha256")),
        ledger.as_bytes(),
    )
}

/// The bytes of a record file.
pub fn record_json(rec: &Record) -> std::io::Result<Vec<u8>> {
    Ok((serde_json::to_string_pretty(rec).map_err(std::io::Error::other)? + "\n").into_bytes())
}

/// Puts a rerun's record that is not the verified one on disk beside it, as
/// `realisations/<stem>.json.rejected` (and its trajectory, which the rerun wrote, as
/// `trajectories/<stem>.mcap.rejected`); the record, its ledger and `SHA256SUMS` stay.
pub fn reject(
    dir: &Path,
    spec: &RealisationSpec,
    rec: &Record,
    json: &[u8],
) -> std::io::Result<()> {
    let stem = spec.stem();
    if let Some(t) = &rec.trajectory {
        let (from, to) = (dir.join(t), dir.join(format!("{t}.rejected")));
        super::check_writable_name(&to)?;
        std::fs::rename(&from, &to)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", from.display())))?;
    }
    let rejected = dir
        .join("realisations")
        .join(format!("{stem}.json.rejected"));
    super::write_atomic(&rejected, json)
}

/// Writes a realisation's record `json`, its ledger (the hashes of the record and
/// trajectory just written) and its timing (`timings/<stem>.json`: wall time and
/// grain-steps). A `rerun` (a record that was on disk and verified, run again for its
/// missing trajectory and giving the same bytes) keeps the timing already there: that
/// is the cost of the run that made the record, and a committed folder's timings stay as
/// committed.
pub fn write_realisation(
    dir: &Path,
    spec: &RealisationSpec,
    rec: &Record,
    json: &[u8],
    wall: f64,
    rerun: bool,
) -> std::io::Result<()> {
    use super::{bytes_sha256, file_sha256};
    let stem = spec.stem();
    let rec_path = dir.join("realisations").join(format!("{stem}.json"));
    // Before the ledger: a folder at the record's name fails the run here,
    // with nothing written.
    super::check_writable_name(&rec_path)?;
    let trajectory = match &rec.trajectory {
        Some(t) => {
            let p = dir.join(t);
            let h = file_sha256(&p)
                .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", p.display())))?;
            Some((t.as_str(), h))
        }
        None => None,
    };
    // The ledger first: a record on disk always has the hash it is checked against.
    write_ledger(
        dir,
        &stem,
        &bytes_sha256(json),
        trajectory.as_ref().map(|(t, h)| (*t, h.as_str())),
    )?;
    let timing_path = dir.join("timings").join(format!("{stem}.json"));
    let kept =
        rerun && std::fs::symlink_metadata(&timing_path).is_ok_and(|m| m.file_type().is_file());
    if !kept {
        let timing = format!(
            "{{\"index\":{},\"wall_time_s\":{wall:.3},\"grain_steps\":{}}}\n",
            spec.index, rec.grain_steps
        );
        write_atomic(&timing_path, timing.as_bytes())?;
    }
    write_atomic(&rec_path, json)
}
