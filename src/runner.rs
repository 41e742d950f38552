//! Campaigns: the realisations of a manifest's tier, run in parallel, resumable, into
//! a folder whose `SHA256SUMS` pins every output.
//!
//! Layout of `OUT/<experiment>/<tier>/`:
//! - `manifest.ron`: the manifest's bytes; `run.json`: engine version, manifest hash,
//!   tier and every reduction the tier makes;
//! - `realisations/<stem>.json`: one record per realisation (outcome, settling values,
//!   N(t), rate, profiles, hashes); its presence means the realisation is done;
//! - `trajectories/<stem>.mcap`: the MCAP trajectories the manifest selects;
//! - `summary.csv`: one row per realisation;
//! - `timings/<stem>.json`: wall time per realisation — the one thing that differs
//!   between runs, so it is outside `SHA256SUMS`;
//! - `ledger/<stem>.sha256`: the SHA-256 of the record and trajectory a run wrote, which
//!   a resume checks them against while the tier's `SHA256SUMS` does not exist yet
//!   (see [`check_realisation`]); removed once `SHA256SUMS` is written, and committed
//!   with the records of a folder that is not finished;
//! - `.lock`: held while a run writes the folder (see [`crate::record::lock_folder`]);
//! - `SHA256SUMS`: every other file, sorted by path.
//!
//! Every file is written to a temporary name and renamed. The summary, `run.json` and
//! `SHA256SUMS` are written once every realisation of the tier has its record, so runs
//! of disjoint `--only` ranges into one folder end with the same bytes as one run.

use crate::analysis::rate::{fit_rate, RateFit};
use crate::engine::material::Material;
use crate::manifest::{Loaded, Plan, RealisationSpec};
use crate::math::Real;
use crate::protocol::{discharge, settle, FrameSchedule, Outcome, Phase, Settled, Settling};
use crate::record::{write_atomic, write_sums_of, FrameHasher, McapRecorder, Profiles, Recorder};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};
use std::io::IsTerminal;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

/// The record of one realisation, `realisations/<stem>.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// Format tag.
    pub format: String,
    /// Engine version that produced it.
    pub engine_version: String,
    /// SHA-256 of everything that defines the realisation (see [`spec_sha256`]): the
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
    /// A paired variant's: the key ([`packing_key`]) of the reference's packing it
    /// started from; `settling` is then that packing's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub packing_sha256: Option<String>,
    /// A paired variant's at another material: its settling again from that packing at
    /// its own material and time step, times counted from the change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resettling: Option<Settling>,
}

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Tier name.
    pub tier: String,
    /// Output root; the run goes to `out/<experiment>/<tier>/`.
    pub out: PathBuf,
    /// Worker threads (realisations run in parallel, each serial).
    pub jobs: usize,
    /// Only these realisation indices.
    pub only: Option<Range<usize>>,
    /// Show a progress bar (when stderr is a terminal).
    pub progress: bool,
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// The tier folder.
    pub dir: PathBuf,
    /// Realisations in the tier.
    pub total: usize,
    /// Run now.
    pub ran: usize,
    /// Already done before (skipped).
    pub skipped: usize,
    /// Still missing in the folder (other ranges).
    pub missing: Vec<usize>,
    /// Whether the summary and SHA256SUMS were written (nothing missing).
    pub finalised: bool,
    /// Realisations that failed (their records say why).
    pub failed: Vec<usize>,
    /// Realisations whose record was on disk but could not be trusted, and why.
    pub redone: Vec<(usize, String)>,
}

/// Why a run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    /// Bad manifest or tier.
    #[error(transparent)]
    Manifest(#[from] crate::manifest::ManifestError),
    /// A file could not be written or read.
    #[error("{0}: {1}")]
    Io(PathBuf, std::io::Error),
    /// An output could not be written (the message names the file and the cause).
    #[error("{0}")]
    Output(std::io::Error),
    /// Another run holds the folder.
    #[error("{0}")]
    Lock(String),
    /// Realisations rerun to regenerate a missing output gave other records than the
    /// verified ones on disk: the committed results are not what this code produces.
    /// The records on disk (the paths here), their ledgers and `SHA256SUMS` are left as
    /// they were; each rerun's record is beside its original, as `<stem>.json.rejected`.
    #[error(
        "not reproduced: the rerun gave records other than the verified ones on disk, which \
         are kept as they were (and SHA256SUMS with them); the rerun's record is beside \
         each: {}",
        .0.iter().map(|p| format!("{p} (rerun: {p}.rejected)")).collect::<Vec<_>>().join(", ")
    )]
    NotReproduced(Vec<String>),
    /// `--only` outside the tier.
    #[error("--only {start}..{end}: the tier has realisations 0..{total}")]
    Range {
        /// Start of the range.
        start: usize,
        /// End of the range.
        end: usize,
        /// Realisations in the tier.
        total: usize,
    },
}

/// The tier folder of a run.
pub fn tier_dir(out: &Path, experiment: &str, tier: &str) -> PathBuf {
    out.join(experiment).join(tier)
}

/// Everything that defines a realisation, as typed values: its key is their serde
/// serialisation, so a field added to the material, the cell or the protocol is in the
/// key without anyone listing it.
#[derive(Serialize)]
struct SpecKey<'a> {
    format: &'static str,
    engine_version: &'static str,
    material: &'a Material,
    cell: &'a crate::engine::geometry::Cell,
    protocol: &'a crate::protocol::Protocol,
    frames: FramesKey,
    profiles: bool,
    mcap: bool,
    stem: String,
    /// A paired variant's start, the key of the packing it discharges from; absent
    /// otherwise, so that every other key is unchanged.
    #[serde(skip_serializing_if = "Option::is_none")]
    start: Option<String>,
}

/// What the frame schedule adds to a realisation's key.
#[derive(Serialize)]
struct FramesKey {
    interval: Real,
    count: i64,
    skip: i64,
    /// Only where profiles are taken and a window is set, so that every other key (and
    /// every record made before windows existed) is unchanged.
    #[serde(skip_serializing_if = "Option::is_none")]
    profile_window: Option<(Real, Real)>,
}

/// SHA-256 of everything that defines a realisation, as canonical JSON (keys sorted at
/// every level, as `serde_json::Value` writes them): the engine version, the material,
/// the cell, the protocol (with its seed), the frames and what is recorded. Editing a
/// manifest elsewhere (another tier, a description) leaves it unchanged, so finished
/// realisations stay finished.
pub fn spec_sha256(plan: &Plan, spec: &RealisationSpec) -> String {
    use sha2::{Digest, Sha256};
    let key = SpecKey {
        format: "silo-spec-v1",
        engine_version: crate::ENGINE_VERSION,
        material: &spec.material,
        cell: &spec.cell,
        protocol: &spec.protocol,
        frames: FramesKey {
            interval: plan.frames.interval,
            count: plan.frames.count,
            skip: plan.frames.skip,
            profile_window: plan.frames.profile_window.filter(|_| spec.profiles),
        },
        profiles: spec.profiles,
        mcap: spec.mcap,
        stem: spec.stem(),
        start: spec.start.as_ref().map(|_| packing_key(spec)),
    };
    let canon = serde_json::to_value(&key).expect("a spec serialises");
    crate::engine::scene::hex(&Sha256::digest(canon.to_string().as_bytes()))
}

/// Reads the record of a realisation, if it exists and was made from this very spec.
/// Checks nothing else: a resume uses [`check_realisation`].
pub fn read_record(dir: &Path, spec: &RealisationSpec, spec_hash: &str) -> Option<Record> {
    let path = dir
        .join("realisations")
        .join(format!("{}.json", spec.stem()));
    let text = crate::record::read_text(&path).ok()?;
    let r: Record = serde_json::from_str(&text).ok()?;
    (r.spec_sha256 == spec_hash).then_some(r)
}

/// A realisation to run, with the record bytes its rerun must give back (if any).
type Todo<'a> = (&'a RealisationSpec, Option<Vec<u8>>);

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

/// The hashes a run wrote for a realisation (its ledger, `ledger/<stem>.sha256`, in
/// `sha256sum` format): what a resume checks the files against before the tier's
/// `SHA256SUMS` exists. Path → lowercase hash; empty when absent or malformed.
fn ledger(dir: &Path, stem: &str) -> BTreeMap<String, String> {
    let text = crate::record::read_text(&dir.join("ledger").join(format!("{stem}.sha256")))
        .unwrap_or_default();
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
    let led = ledger(dir, &stem);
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

/// What a settled packing is a pure function of, as typed values: the key is their
/// serialisation (see [`packing_key`]).
#[derive(Serialize)]
struct PackingKey<'a> {
    format: &'static str,
    engine_version: &'static str,
    material: &'a Material,
    cell: BoxKey<'a>,
    protocol: SettleKey,
}

/// The closed box a packing settles in. The closed silo is the same flat box for every
/// outlet and angle (its lid spans the outlet and the bevel), so only its sizes enter;
/// the closed hopper's box depends on D and α, so its whole cell does.
#[derive(Serialize)]
struct BoxKey<'a> {
    width: Real,
    gap: Real,
    grain_diameter: Real,
    #[serde(skip_serializing_if = "Option::is_none")]
    hopper: Option<&'a crate::engine::geometry::Cell>,
}

/// The protocol's values that the pour and settling read.
#[derive(Serialize)]
struct SettleKey {
    grains: usize,
    diameter: Real,
    seed: u64,
    dt_fraction: Real,
    skin: Real,
    max_overlap: Real,
    settle_energy: Real,
    settle_speed: Real,
    settle_time_max: Real,
    record_interval: Real,
}

/// The key of a realisation's settled packing ([`RealisationSpec::packing`]): SHA-256
/// of everything the pour and the settling depend on. Realisations with equal keys
/// settle to the same bits, so one settled scene, cloned, serves them all: silo
/// systems of one replica under common random numbers (same seed, grains, width,
/// material and settling criteria), and a paired variant with its reference.
pub fn packing_key(spec: &RealisationSpec) -> String {
    use sha2::{Digest, Sha256};
    let crate::manifest::Packing {
        cell,
        material,
        protocol: p,
    } = &spec.packing();
    let key = PackingKey {
        format: "silo-packing-v1",
        engine_version: crate::ENGINE_VERSION,
        material,
        cell: BoxKey {
            width: cell.width,
            gap: cell.gap,
            grain_diameter: cell.grain_diameter,
            hopper: (cell.container != crate::engine::geometry::Container::Silo).then_some(cell),
        },
        protocol: SettleKey {
            grains: p.grains,
            diameter: p.diameter,
            seed: p.seed,
            dt_fraction: p.dt_fraction,
            skin: p.skin,
            max_overlap: p.max_overlap,
            settle_energy: p.settle_energy,
            settle_speed: p.settle_speed,
            settle_time_max: p.settle_time_max,
            record_interval: p.record_interval,
        },
    };
    let canon = serde_json::to_value(&key).expect("a packing key serialises");
    crate::engine::scene::hex(&Sha256::digest(canon.to_string().as_bytes()))
}

/// Runs one realisation and builds its record; writes the MCAP file if selected.
pub fn run_one(
    loaded: &Loaded,
    plan: &Plan,
    spec: &RealisationSpec,
    dir: &Path,
    progress: &mut dyn FnMut(Phase, Real),
) -> std::io::Result<Record> {
    run_one_from(loaded, plan, spec, dir, None, progress)
}

/// Reruns realisation `stem` of the finished tier folder `run_dir` (its own
/// `manifest.ron` and `run.json`) and writes its discharge as VTK into `out`
/// ([`crate::record::VtkRecorder`]). The rerun is checked against the folder's record:
/// its trajectory hash (every frame's full state) must equal the record's
/// `frames_sha256`, so the files show the very realisation the record describes.
/// Returns the frames written.
pub fn export_vtk(run_dir: &Path, stem: &str, out: &Path) -> Result<usize, String> {
    let manifest = run_dir.join("manifest.ron");
    let run_json = run_dir.join("run.json");
    let text = crate::record::read_text(&run_json).map_err(|e| {
        format!(
            "{}: {e} (a finished tier folder has one)",
            run_json.display()
        )
    })?;
    let run: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", run_json.display()))?;
    let tier = run["tier"]
        .as_str()
        .ok_or_else(|| format!("{}: no tier", run_json.display()))?;
    let loaded = crate::manifest::load_from_folder(&manifest).map_err(|e| e.to_string())?;
    let plan = loaded.plan(tier).map_err(|e| e.to_string())?;
    let Some(spec) = plan.realisations.iter().find(|s| s.stem() == stem) else {
        return Err(format!(
            "{}: no realisation {stem:?} in tier {tier} (its records are realisations/<stem>.json)",
            run_dir.display()
        ));
    };
    let rec_path = run_dir.join("realisations").join(format!("{stem}.json"));
    let rec: Record = crate::record::read_text(&rec_path)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        .map_err(|e| format!("{}: {e}", rec_path.display()))?;
    let frames = FrameSchedule {
        interval: plan.frames.interval,
        count: plan.frames.count as u32,
    };
    // The folder made before the rerun, whose settling alone may take minutes.
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut hasher = FrameHasher::default();
    let mut vtk = crate::record::VtkRecorder::new(out).with_interval(frames.interval);
    let mut recorders: Vec<&mut dyn Recorder> = vec![&mut hasher, &mut vtk];
    let pr = &spec.protocol;
    let mut settled = settle_packing(spec, &mut |_, _| {})?;
    if spec.start.is_some() {
        crate::protocol::adopt(&mut settled, &spec.material, pr, &mut |_, _| {})
            .map_err(|e| e.to_string())?;
    }
    discharge(
        settled,
        &spec.cell,
        pr,
        frames,
        &mut recorders,
        &mut |_, _| {},
    )
    .map_err(|e| format!("{}: {e}", out.display()))?;
    drop(recorders);
    if hasher.digest() != rec.frames_sha256.as_deref() {
        return Err(format!(
            "{}: the rerun's frames (hash {:?}) are not the record's ({:?}): a different \
             engine or a damaged folder",
            rec_path.display(),
            hasher.digest(),
            rec.frames_sha256
        ));
    }
    Ok(vtk.frames().len())
}

/// Pours and settles the packing `spec` discharges from ([`RealisationSpec::packing`]).
fn settle_packing(
    spec: &RealisationSpec,
    progress: &mut dyn FnMut(Phase, Real),
) -> Result<Settled, String> {
    let p = spec.packing();
    settle(&p.cell, &p.material, &p.protocol, progress).map_err(|e| e.to_string())
}

/// [`run_one`], from a settled scene of the same packing key when given (its
/// settling error, if settling failed): the record is the same bits either way.
fn run_one_from(
    loaded: &Loaded,
    plan: &Plan,
    spec: &RealisationSpec,
    dir: &Path,
    settled: Option<&Result<Settled, String>>,
    progress: &mut dyn FnMut(Phase, Real),
) -> std::io::Result<Record> {
    let m = &loaded.manifest;
    let material: Material = spec.material;
    let d = m.grain_diameter;
    let grain_volume = crate::analysis::rate::grain_volume(d);
    let frames = FrameSchedule {
        interval: plan.frames.interval,
        count: plan.frames.count as u32,
    };
    let mut hasher = FrameHasher::default();
    let mut profiles = spec
        .profiles
        .then(|| Profiles::new(&spec.cell, d, 0.5 * d, plan.frames.skip as u32))
        .map(|p| match plan.frames.profile_window {
            Some(w) => p.in_window(w, spec.protocol.end_count as u32, grain_volume),
            None => p,
        });
    let trajectory = spec
        .mcap
        .then(|| format!("trajectories/{}.mcap", spec.stem()));
    let mut mcap = trajectory.as_ref().map(|t| {
        let c = spec.container;
        let meta: BTreeMap<String, String> = [
            ("experiment", m.name.clone()),
            ("tier", plan.tier.clone()),
            ("variant", spec.variant.clone().unwrap_or_default()),
            (
                "system",
                format!(
                    "{} D = {} d, alpha = {} deg",
                    crate::analysis::container_name(c),
                    spec.outlet_d,
                    spec.angle_deg
                ),
            ),
            ("replica", spec.replica.to_string()),
            ("seed", spec.protocol.seed.to_string()),
            ("spec_sha256", spec_sha256(plan, spec)),
            ("silo_version", crate::ENGINE_VERSION.to_string()),
            (
                "frame",
                "silo: metres, x across, y between the plates, z up, origin at the outlet's centre"
                    .to_string(),
            ),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        McapRecorder::new(&dir.join(t)).with_metadata(meta)
    });
    let mut recorders: Vec<&mut dyn Recorder> = vec![&mut hasher];
    if let Some(p) = profiles.as_mut() {
        recorders.push(p);
    }
    if let Some(w) = mcap.as_mut() {
        recorders.push(w);
    }
    let pr = &spec.protocol;
    // A settling error is the realisation's error, whether it settled alone or not.
    let settled = match settled {
        Some(s) => s.clone(),
        None => settle_packing(spec, progress),
    };
    let mut resettling = None;
    let result = settled.map(|mut s| {
        if spec.start.is_some() {
            resettling = crate::protocol::adopt(&mut s, &material, pr, progress)?;
        }
        discharge(s, &spec.cell, pr, frames, &mut recorders, progress)
    });
    drop(recorders);
    let mut rec = Record {
        format: "silo-realisation-v1".into(),
        engine_version: crate::ENGINE_VERSION.into(),
        spec_sha256: spec_sha256(plan, spec),
        container: spec.container,
        outlet_d: spec.outlet_d,
        angle_deg: spec.angle_deg,
        replica: spec.replica,
        seed: pr.seed,
        seed_string: Some(pr.seed.to_string()),
        grains: pr.grains as u32,
        grain_volume,
        end_count: pr.end_count as u32,
        dt: pr.params(&material).dt,
        outcome: Outcome::Failed,
        error: None,
        settling: None,
        steps: 0,
        grain_steps: 0,
        discharge_time: 0.0,
        remaining: vec![],
        rate: None,
        profiles: None,
        frames: 0,
        frames_sha256: None,
        final_state_hash: None,
        trajectory: None,
        variant: spec.variant.clone(),
        packing_sha256: spec.start.as_ref().map(|_| packing_key(spec)),
        resettling: None,
    };
    match result {
        Err(settle_error) => {
            rec.outcome = Outcome::Failed;
            rec.error = Some(settle_error);
        }
        Ok(Ok(rep)) => {
            rec.outcome = rep.outcome;
            if rep.outcome == Outcome::Finished {
                let (lo, hi) = crate::analysis::rate::RATE_WINDOW;
                rec.rate = fit_rate(&rep.remaining, grain_volume, pr.end_count as u32, lo, hi);
            }
            rec.settling = Some(rep.settling);
            rec.resettling = resettling;
            rec.steps = rep.steps;
            rec.grain_steps = rep.grain_steps;
            rec.discharge_time = rep.discharge_time;
            rec.remaining = rep.remaining;
            rec.profiles = profiles;
            rec.frames = hasher.frames;
            rec.frames_sha256 = hasher.digest().map(str::to_string);
            rec.final_state_hash = Some(rep.final_hash);
            rec.trajectory = trajectory;
        }
        // Only the MCAP writer does I/O among the recorders: name its file.
        Ok(Err(crate::protocol::RunError::Record(e))) => {
            let file = trajectory
                .as_ref()
                .map_or_else(|| dir.to_path_buf(), |t| dir.join(t));
            return Err(std::io::Error::new(
                e.kind(),
                format!("{}: {e}", file.display()),
            ));
        }
        Ok(Err(e)) => {
            rec.outcome = Outcome::Failed;
            rec.error = Some(e.to_string());
        }
    }
    Ok(rec)
}

/// Runs (the missing part of) a tier and, once complete, writes its summary and sums.
///
/// A realisation is skipped only when [`check_realisation`] verifies its record and
/// outputs; any other record is run again and the reason printed. Where the record
/// verified and only an output was missing (a fresh clone has no trajectories), the
/// rerun must give the record's very bytes back, or the run fails with
/// [`RunnerError::NotReproduced`].
pub fn run(loaded: &Loaded, opts: &RunOptions) -> Result<RunResult, RunnerError> {
    let plan = loaded.plan(&opts.tier)?;
    let total = plan.realisations.len();
    let range = opts.only.clone().unwrap_or(0..total);
    if range.start > range.end || range.end > total {
        return Err(RunnerError::Range {
            start: range.start,
            end: range.end,
            total,
        });
    }
    // The tier folder and its subfolders are never links (nothing is written through
    // one); missing subfolders are made when a file is first written into them.
    let dir = crate::record::make_dirs(&opts.out, &[&loaded.manifest.name, &plan.tier])
        .map_err(RunnerError::Output)?;
    for sub in ["realisations", "trajectories", "timings", "ledger"] {
        crate::record::check_real_dir(&dir.join(sub), false).map_err(RunnerError::Output)?;
    }
    let say = |line: &str| {
        if opts.progress {
            crate::say(line);
        }
    };
    // One whole-tier run at a time; shards (`--only`) side by side.
    let lock = crate::record::lock_for_run(&dir, opts.only.as_ref()).map_err(RunnerError::Lock)?;
    if lock.exclusive {
        let n = crate::record::remove_orphans(
            &dir,
            &["realisations", "trajectories", "timings", "ledger"],
        );
        if n > 0 {
            say(&format!("removed {n} temporary files left by killed runs"));
        }
    }
    let sums = match crate::record::read_sums(&dir) {
        Ok(s) => s,
        Err(crate::record::SumsError::Io(_, e)) if e.kind() == std::io::ErrorKind::NotFound => {
            BTreeMap::new()
        }
        Err(e) => {
            say(&format!(
                "{e}: ignored; every record is checked against its ledger"
            ));
            BTreeMap::new()
        }
    };
    let mut todo: Vec<Todo> = vec![];
    let mut redone = vec![];
    for spec in &plan.realisations[range.clone()] {
        match check_realisation(&dir, &plan, spec, &sums) {
            Found::Done { .. } => {}
            Found::Missing => todo.push((spec, None)),
            Found::Redo { why, expect } => {
                say(&format!("#{} {}: redone: {why}", spec.index, spec.stem()));
                redone.push((spec.index, why));
                todo.push((spec, expect));
            }
        }
    }
    let skipped = range.len() - todo.len();

    let groups = packing_groups(&todo);
    let work = Work {
        loaded,
        plan: &plan,
        dir: &dir,
        progress: Progress::new(
            &todo,
            opts.progress,
            log_every(std::env::var(LOG_EVERY_VAR).ok().as_deref()).unwrap_or_else(|e| {
                crate::say(&format!("{e}; using {LOG_EVERY_DEFAULT} s"));
                Some(std::time::Duration::from_secs_f64(LOG_EVERY_DEFAULT))
            }),
        ),
        failed: Mutex::new(vec![]),
        not_reproduced: Mutex::new(vec![]),
        first_error: Mutex::new(None),
    };
    let queue = Queue::new(&groups);
    let jobs = opts.jobs.max(1).min(todo.len().max(1));
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| work.work(&queue));
        }
    });
    work.progress.bar.finish_and_clear();
    if let Some(e) = work.first_error.into_inner().unwrap() {
        return Err(e);
    }
    // What this run has just written, the ledger it wrote vouches for: the lines of
    // SHA256SUMS for those files named the bytes the run replaced.
    let mut sums = sums;
    for (spec, _) in &todo {
        sums.remove(&format!("realisations/{}.json", spec.stem()));
        sums.remove(&format!("trajectories/{}.mcap", spec.stem()));
    }
    let mut missing = vec![];
    let mut checked = vec![];
    for spec in &plan.realisations {
        match check_realisation(&dir, &plan, spec, &sums) {
            Found::Done { record, files } => checked.push((spec, *record, files)),
            _ => missing.push(spec.index),
        }
    }
    // A record that did not reproduce leaves the folder as it was: nothing is pinned.
    let not_reproduced = work.not_reproduced.into_inner().unwrap();
    if !not_reproduced.is_empty() {
        return Err(RunnerError::NotReproduced(not_reproduced));
    }
    let finalised = missing.is_empty();
    if finalised {
        finalise(loaded, &plan, &dir, &checked)?;
    }
    drop(lock);
    let mut failed = work.failed.into_inner().unwrap();
    failed.sort();
    Ok(RunResult {
        dir,
        total,
        ran: todo.len(),
        skipped,
        missing,
        finalised,
        failed,
        redone,
    })
}

/// Realisations that settle to the same packing (common random numbers) form a group:
/// settled once, then each discharges its own clone, on whichever worker is free (see
/// [`Work::work`]). Groups keep index order.
fn packing_groups<'a, 'b>(todo: &'b [Todo<'a>]) -> Vec<Vec<&'b Todo<'a>>> {
    let mut groups: Vec<Vec<&Todo>> = vec![];
    let mut by_key: BTreeMap<String, usize> = BTreeMap::new();
    for item in todo {
        let k = packing_key(item.0);
        match by_key.get(&k) {
            Some(&g) => groups[g].push(item),
            None => {
                by_key.insert(k, groups.len());
                groups.push(vec![item]);
            }
        }
    }
    groups
}

/// The environment variable that sets the interval (s) of the progress lines a run
/// prints when stderr is not a terminal (a pipe, `nohup`, a Slurm task's log); 0 turns
/// them off. Default [`LOG_EVERY_DEFAULT`].
pub const LOG_EVERY_VAR: &str = "SILO_PROGRESS_SECONDS";

/// Seconds between progress lines in a log, unless [`LOG_EVERY_VAR`] says otherwise.
pub const LOG_EVERY_DEFAULT: Real = 30.0;

/// The interval of progress lines from the value of [`LOG_EVERY_VAR`] (`None`: unset):
/// `Ok(None)` for 0 (no lines), an error naming the variable and the range otherwise.
pub fn log_every(value: Option<&str>) -> Result<Option<std::time::Duration>, String> {
    let Some(v) = value else {
        return Ok(Some(std::time::Duration::from_secs_f64(LOG_EVERY_DEFAULT)));
    };
    match v.trim().parse::<Real>() {
        Ok(0.0) => Ok(None),
        Ok(x) if (0.1..=86_400.0).contains(&x) => Ok(Some(std::time::Duration::from_secs_f64(x))),
        _ => Err(format!(
            "{LOG_EVERY_VAR}={v:?}: seconds between progress lines, 0 (none) or in [0.1, 86400]"
        )),
    }
}

/// Progress lines for a log (stderr not a terminal): one every `every`, and one at each
/// phase change of a realisation.
struct LogLines {
    every: std::time::Duration,
    start: Instant,
    /// When the last line was printed, and each running realisation's phase then.
    last: Mutex<(Instant, BTreeMap<usize, Phase>)>,
}

/// A run's progress bar. It counts expected grain-steps (simulated time × grains /
/// Δt), so that its ETA moves from the first seconds on, not only when a realisation
/// ends; on a pipe it is hidden, each finished realisation is a line, and progress
/// lines ([`LogLines`]) say where the running ones are.
struct Progress {
    bar: indicatif::ProgressBar,
    /// Whether lines are printed at all (`RunOptions::progress`).
    say: bool,
    /// Per realisation: expected grain-steps, grain-steps per simulated second, and
    /// the expected settling time (the discharge's clock starts at the opening).
    expected: BTreeMap<usize, (Real, Real, Real)>,
    /// Expected grain-steps of the realisations finished.
    finished_steps: Mutex<Real>,
    /// Where each running realisation is: phase and simulated time.
    running: Mutex<BTreeMap<usize, (Phase, Real)>>,
    /// Progress lines, when stderr is not a terminal.
    log: Option<LogLines>,
    /// The realisations' stems, for the lines.
    stems: BTreeMap<usize, String>,
}

impl Progress {
    fn new(todo: &[Todo], say: bool, log_every: Option<std::time::Duration>) -> Progress {
        let expected: BTreeMap<usize, (Real, Real, Real)> = todo
            .iter()
            .map(|(s, _)| {
                let per_second = s.protocol.grains as Real / s.protocol.params(&s.material).dt;
                let (settle, discharge) = crate::campaign::expected_times(s);
                (
                    s.index,
                    ((settle + discharge) * per_second, per_second, settle),
                )
            })
            .collect();
        let expected_total: Real = expected.values().map(|e| e.0).sum();
        let bar = if say && std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(expected_total.max(1.0) as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:30} {percent}% of the expected grain-steps, {elapsed} elapsed, ETA {eta} | {msg}",
                )
                .expect("template"),
            );
            b
        } else {
            indicatif::ProgressBar::hidden()
        };
        let log = (say && bar.is_hidden())
            .then_some(log_every)
            .flatten()
            .map(|every| LogLines {
                every,
                start: Instant::now(),
                last: Mutex::new((Instant::now(), BTreeMap::new())),
            });
        Progress {
            bar,
            say,
            expected,
            finished_steps: Mutex::new(0.0),
            running: Mutex::new(BTreeMap::new()),
            log,
            stems: todo.iter().map(|(s, _)| (s.index, s.stem())).collect(),
        }
    }

    /// The total expected grain-steps of the run.
    fn total(&self) -> Real {
        self.expected.values().map(|e| e.0).sum::<Real>().max(1.0)
    }

    /// A progress line, when one is due: every `every`, or when a running realisation
    /// changed phase since the last line.
    fn log_line(&self, running: &BTreeMap<usize, (Phase, Real)>) {
        let Some(log) = &self.log else { return };
        let mut last = log.last.lock().unwrap();
        let phases: BTreeMap<usize, Phase> = running.iter().map(|(i, (ph, _))| (*i, *ph)).collect();
        let changed = phases.iter().any(|(i, ph)| last.1.get(i) != Some(ph));
        if !changed && last.0.elapsed() < log.every {
            return;
        }
        let done = self.position(running) as Real / self.total();
        let elapsed = log.start.elapsed().as_secs_f64();
        let eta = if done > 0.0 {
            format!("ETA {}", clock(elapsed * (1.0 - done) / done))
        } else {
            "ETA unknown".into()
        };
        let now: Vec<String> = running
            .iter()
            .map(|(&i, &(ph, t))| {
                let phase = match ph {
                    Phase::Settling => "settling",
                    _ => "discharge",
                };
                format!(
                    "#{i} {} {phase} t = {t:.2} s ({:.0}%)",
                    self.stems[&i],
                    100.0 * self.done_steps(i, ph, t) / self.expected[&i].0
                )
            })
            .collect();
        crate::say(&format!(
            "progress: {:.1}% of the expected grain-steps, {} elapsed, {eta} | {}",
            100.0 * done,
            clock(elapsed),
            now.join(", ")
        ));
        *last = (Instant::now(), phases);
    }

    /// The expected grain-steps realisation `index` has done at phase `ph`, simulated
    /// time `t` (the discharge's clock starts at the opening), at most its expected cost.
    fn done_steps(&self, index: usize, ph: Phase, t: Real) -> Real {
        let (cost, per_second, settle) = self.expected[&index];
        let sim = match ph {
            Phase::Settling => t,
            _ => settle + t,
        };
        (sim * per_second).min(cost)
    }

    /// Expected grain-steps done: the finished realisations' and the running ones' so far.
    fn position(&self, running: &BTreeMap<usize, (Phase, Real)>) -> u64 {
        let now: Real = running
            .iter()
            .map(|(&i, &(ph, t))| self.done_steps(i, ph, t))
            .sum();
        (*self.finished_steps.lock().unwrap() + now) as u64
    }

    /// Realisation `index` is at phase `ph`, simulated time `t`.
    fn update(&self, index: usize, ph: Phase, t: Real) {
        let mut r = self.running.lock().unwrap();
        r.insert(index, (ph, t));
        let show = r
            .iter()
            .map(|(i, (ph, t))| match ph {
                Phase::Settling => format!("#{i} settling {t:.2} s"),
                _ => format!("#{i} discharge {t:.2} s"),
            })
            .collect::<Vec<_>>()
            .join(", ");
        self.bar.set_message(show);
        self.bar.set_position(self.position(&r));
        self.log_line(&r);
    }

    /// Realisation `index` stopped running.
    fn stopped(&self, index: usize) {
        self.running.lock().unwrap().remove(&index);
    }

    /// Realisation `index` is written: its line, and its share of the bar.
    fn finished(&self, index: usize, line: String) {
        if !self.bar.is_hidden() {
            self.bar.println(line);
        } else if self.say {
            crate::say(&line);
        }
        *self.finished_steps.lock().unwrap() += self.expected[&index].0;
        self.bar
            .set_position(self.position(&self.running.lock().unwrap()));
    }
}

/// Seconds as `1h02m03s`, `2m03s` or `3s`.
fn clock(seconds: Real) -> String {
    let s = seconds.max(0.0).round() as u64;
    let (h, m, s) = (s / 3600, (s / 60) % 60, s % 60);
    if h > 0 {
        format!("{h}h{m:02}m{s:02}s")
    } else if m > 0 {
        format!("{m}m{s:02}s")
    } else {
        format!("{s}s")
    }
}

/// What a run's workers share: the plan, its folder, the progress bar and what they
/// found.
struct Work<'a> {
    loaded: &'a Loaded,
    plan: &'a Plan,
    dir: &'a Path,
    progress: Progress,
    failed: Mutex<Vec<usize>>,
    not_reproduced: Mutex<Vec<String>>,
    first_error: Mutex<Option<RunnerError>>,
}

/// A queued piece of a run's work: a group not started yet, or one realisation of a
/// group whose packing is settled.
enum Queued<'g, 'a> {
    Group(&'g [&'g Todo<'a>]),
    Settled(&'g Todo<'a>, Arc<Result<Settled, String>>),
}

/// What a worker takes from the queue: a group's packing to settle (while the guard
/// lives, the group counts as being settled), or a realisation to run, from its group's
/// settled packing when it has one.
enum Task<'q, 'g, 'a> {
    Settle(&'g [&'g Todo<'a>], InSettling<'q, 'g, 'a>),
    Run(&'g Todo<'a>, Option<Arc<Result<Settled, String>>>),
}

/// The work left, and how many groups are being settled: a worker that finds the queue
/// empty waits while any is, since their realisations are still to come.
struct Queue<'g, 'a> {
    state: Mutex<(VecDeque<Queued<'g, 'a>>, usize)>,
    changed: Condvar,
}

impl<'g, 'a> Queue<'g, 'a> {
    fn new(groups: &'g [Vec<&'g Todo<'a>>]) -> Self {
        Queue {
            state: Mutex::new((groups.iter().map(|g| Queued::Group(g)).collect(), 0)),
            changed: Condvar::new(),
        }
    }

    /// The next task, or `None` once nothing is left and nothing is coming.
    fn take(&self) -> Option<Task<'_, 'g, 'a>> {
        let mut state = self.state.lock().unwrap();
        loop {
            match state.0.pop_front() {
                Some(Queued::Group(g)) if g.len() > 1 => {
                    state.1 += 1;
                    return Some(Task::Settle(g, InSettling(self)));
                }
                Some(Queued::Group(g)) => return Some(Task::Run(g[0], None)),
                Some(Queued::Settled(item, settled)) => {
                    return Some(Task::Run(item, Some(settled)))
                }
                None if state.1 == 0 => return None,
                None => state = self.changed.wait(state).unwrap(),
            }
        }
    }
}

/// A group being settled. [`InSettling::done`] queues its realisations; dropped either
/// way (or in a panic), it wakes the waiting workers.
struct InSettling<'q, 'g, 'a>(&'q Queue<'g, 'a>);

impl<'g, 'a> InSettling<'_, 'g, 'a> {
    /// Puts the group's realisations `items` at the front of the queue, in order, for
    /// any worker.
    fn done(self, items: &'g [&'g Todo<'a>], settled: &Arc<Result<Settled, String>>) {
        let mut state = self.0.state.lock().unwrap();
        for item in items.iter().rev() {
            state
                .0
                .push_front(Queued::Settled(item, Arc::clone(settled)));
        }
    }
}

impl Drop for InSettling<'_, '_, '_> {
    fn drop(&mut self) {
        self.0.state.lock().unwrap().1 -= 1;
        self.0.changed.notify_all();
    }
}

impl Work<'_> {
    /// One worker: takes tasks until none is left. A group that shares a packing is
    /// settled once; its other realisations then go to the front of the queue, for
    /// another worker to take meanwhile, and its first runs here (each realisation
    /// discharges its own clone of the packing, so which worker runs it changes no
    /// bit).
    fn work(&self, queue: &Queue<'_, '_>) {
        while let Some(task) = queue.take() {
            let ok = match task {
                Task::Settle(group, guard) => {
                    // A group's settling is timed with its first realisation.
                    let start = Instant::now();
                    let first = group[0].0;
                    let packing = first.packing();
                    let settled = Arc::new(
                        settle(
                            &packing.cell,
                            &packing.material,
                            &packing.protocol,
                            &mut |ph, t| self.progress.update(first.index, ph, t),
                        )
                        .map_err(|e| e.to_string()),
                    );
                    guard.done(&group[1..], &settled);
                    self.one(group[0], Some(&settled), start)
                }
                Task::Run(item, settled) => self.one(item, settled.as_deref(), Instant::now()),
            };
            if !ok {
                return;
            }
        }
    }

    /// Runs one realisation (from `settled` when its group's packing is given) and
    /// writes its record; `start` is when its wall time began. False once any worker
    /// has met an error.
    fn one(
        &self,
        &(spec, ref expect): &Todo,
        settled: Option<&Result<Settled, String>>,
        start: Instant,
    ) -> bool {
        if self.first_error.lock().unwrap().is_some() {
            return false;
        }
        let result = run_one_from(
            self.loaded,
            self.plan,
            spec,
            self.dir,
            settled,
            &mut |ph, t| self.progress.update(spec.index, ph, t),
        );
        self.progress.stopped(spec.index);
        let wall = start.elapsed().as_secs_f64();
        // Compared before anything is written: a record that does not give the verified
        // bytes back is put beside them, and the folder is left as it was.
        let written = result.and_then(|rec| {
            let json = record_json(&rec)?;
            match expect {
                Some(old) if *old != json => reject(self.dir, spec, &rec, &json)?,
                _ => write_realisation(self.dir, spec, &rec, &json, wall)?,
            }
            Ok((rec, json))
        });
        match written {
            Ok((rec, json)) => {
                if rec.outcome == Outcome::Failed {
                    self.failed.lock().unwrap().push(spec.index);
                }
                let mut line = format!(
                    "#{} {}: {}{} ({wall:.1} s)",
                    spec.index,
                    spec.stem(),
                    rec.outcome,
                    rec.rate
                        .map_or(String::new(), |r| format!(", W = {:.4e} m³/s", r.rate)),
                );
                match expect {
                    Some(old) if *old == json => {
                        line.push_str("; record byte-identical to the one on disk")
                    }
                    Some(_) => {
                        line.push_str(
                            "; record DIFFERS from the one on disk, which is kept; the rerun's \
                             is beside it (.json.rejected)",
                        );
                        self.not_reproduced.lock().unwrap().push(format!(
                            "{}/realisations/{}.json",
                            self.dir.display(),
                            spec.stem()
                        ));
                    }
                    None => {}
                }
                self.progress.finished(spec.index, line);
            }
            Err(e) => {
                *self.first_error.lock().unwrap() = Some(RunnerError::Output(e));
            }
        }
        true
    }
}

/// The bytes of a record file.
fn record_json(rec: &Record) -> std::io::Result<Vec<u8>> {
    Ok((serde_json::to_string_pretty(rec).map_err(std::io::Error::other)? + "\n").into_bytes())
}

/// Puts a rerun's record that is not the verified one on disk beside it, as
/// `realisations/<stem>.json.rejected` (and its trajectory, which the rerun wrote, as
/// `trajectories/<stem>.mcap.rejected`); the record, its ledger and `SHA256SUMS` stay.
fn reject(dir: &Path, spec: &RealisationSpec, rec: &Record, json: &[u8]) -> std::io::Result<()> {
    let stem = spec.stem();
    if let Some(t) = &rec.trajectory {
        let (from, to) = (dir.join(t), dir.join(format!("{t}.rejected")));
        crate::record::check_writable_name(&to)?;
        std::fs::rename(&from, &to)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", from.display())))?;
    }
    let rejected = dir
        .join("realisations")
        .join(format!("{stem}.json.rejected"));
    crate::record::write_atomic(&rejected, json)
}

/// Writes a realisation's record `json` and its ledger (`timings/<stem>.json`: wall
/// time, grain-steps, and the hashes of the record and trajectory just written).
fn write_realisation(
    dir: &Path,
    spec: &RealisationSpec,
    rec: &Record,
    json: &[u8],
    wall: f64,
) -> std::io::Result<()> {
    use crate::record::{bytes_sha256, file_sha256};
    let stem = spec.stem();
    let rec_path = dir.join("realisations").join(format!("{stem}.json"));
    // Before the ledger: a folder at the record's name fails the run here,
    // with nothing written.
    crate::record::check_writable_name(&rec_path)?;
    let mut ledger = String::new();
    if let Some(t) = &rec.trajectory {
        let p = dir.join(t);
        let h = file_sha256(&p)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", p.display())))?;
        ledger.push_str(&format!("{h}  {t}\n"));
    }
    ledger.push_str(&format!(
        "{}  realisations/{stem}.json\n",
        bytes_sha256(json)
    ));
    // The ledger first: a record on disk always has the hash it is checked against.
    write_atomic(
        &dir.join("ledger").join(format!("{stem}.sha256")),
        ledger.as_bytes(),
    )?;
    let timing = format!(
        "{{\"index\":{},\"wall_time_s\":{wall:.3},\"grain_steps\":{}}}\n",
        spec.index, rec.grain_steps
    );
    write_atomic(
        &dir.join("timings").join(format!("{stem}.json")),
        timing.as_bytes(),
    )?;
    write_atomic(&rec_path, json)
}

/// Writes `manifest.ron`, `run.json`, `summary.csv` and `SHA256SUMS` of a complete
/// tier, from the records and hashes [`check_realisation`] has just verified (`checked`,
/// in plan order) and the files written here: nothing unchecked is pinned.
pub fn finalise(
    loaded: &Loaded,
    plan: &Plan,
    dir: &Path,
    checked: &[Checked],
) -> Result<(), RunnerError> {
    use crate::record::bytes_sha256;
    let mut entries: BTreeMap<String, String> = BTreeMap::new();
    let mut put = |rel: &str, bytes: &[u8]| -> Result<(), RunnerError> {
        write_atomic(&dir.join(rel), bytes).map_err(RunnerError::Output)?;
        entries.insert(rel.to_string(), bytes_sha256(bytes));
        Ok(())
    };
    put("manifest.ron", &loaded.bytes)?;

    let run = serde_json::json!({
        "format": "silo-run-v1",
        "engine_version": crate::ENGINE_VERSION,
        "experiment": loaded.manifest.name,
        "tier": plan.tier,
        "manifest_sha256": plan.manifest_sha256,
        "realisations": plan.realisations.len(),
        "reductions": plan.reductions,
    });
    let text = serde_json::to_string_pretty(&run).expect("json") + "\n";
    put("run.json", text.as_bytes())?;

    let mut csv = String::from(
        "index,container,outlet_d,angle_deg,replica,seed,outcome,settle_time_s,settle_kinetic_energy_j,\
         settle_max_speed_m_s,settle_speed_p99_m_s,settle_landed_at_s,steps,discharge_time_s,grains_left,rate_m3_s,rate_t_start_s,rate_t_end_s,final_state_hash",
    );
    let with_variants = plan.realisations.iter().any(|s| s.variant.is_some());
    csv.push_str(if with_variants { ",variant\n" } else { "\n" });
    let mut pinned: Vec<(String, String)> = vec![];
    for (spec, rec, files) in checked {
        pinned.extend(files.iter().cloned());
        let opt = |v: Option<Real>| v.map_or(String::new(), |v| v.to_string());
        let sci = |v: Option<Real>| v.map_or(String::new(), |v| format!("{v:e}"));
        let s = rec.settling.as_ref();
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            spec.index,
            serde_json::to_value(rec.container)
                .expect("json")
                .as_str()
                .unwrap_or(""),
            rec.outlet_d,
            rec.angle_deg,
            rec.replica,
            rec.seed,
            rec.outcome,
            opt(s.map(|s| s.time)),
            sci(s.map(|s| s.kinetic_energy)),
            sci(s.map(|s| s.max_speed)),
            sci(s.map(|s| s.speed_p99)),
            opt(s.and_then(|s| s.landed_at)),
            rec.steps,
            rec.discharge_time,
            rec.remaining
                .last()
                .map_or(String::new(), |r| r.1.to_string()),
            sci(rec.rate.map(|r| r.rate)),
            opt(rec.rate.map(|r| r.t_start)),
            opt(rec.rate.map(|r| r.t_end)),
            rec.final_state_hash.as_deref().unwrap_or(""),
        ));
        if with_variants {
            csv.pop();
            csv.push_str(&format!(",{}\n", rec.variant.as_deref().unwrap_or("")));
        }
    }
    put("summary.csv", csv.as_bytes())?;
    entries.extend(pinned);
    write_sums_of(dir, &entries).map_err(RunnerError::Output)?;
    // SHA256SUMS now vouches for every record: the ledgers of the partial runs go.
    let _ = std::fs::remove_dir_all(dir.join("ledger"));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The key is the typed spec's serialisation: the committed records' keys still
    /// hold (checked on every resume), and every field of the protocol and the cell
    /// is in it, a field added later included, because the test walks the serialised
    /// fields rather than a list.
    #[test]
    fn every_field_of_the_spec_changes_the_key() {
        let loaded = crate::manifest::load(Path::new("experiments/fig3_discharge.ron")).unwrap();
        let plan = loaded.plan("smoke").unwrap();
        let spec = &plan.realisations[0];
        let base = spec_sha256(&plan, spec);
        let mut seen = 0;
        for part in ["protocol", "cell"] {
            let value = match part {
                "protocol" => serde_json::to_value(&spec.protocol).unwrap(),
                _ => serde_json::to_value(&spec.cell).unwrap(),
            };
            for field in value.as_object().unwrap().keys() {
                let mut v = value.clone();
                v[field] = match &v[field] {
                    serde_json::Value::Number(n) if n.is_u64() => (n.as_u64().unwrap() + 1).into(),
                    serde_json::Value::Number(n) => (n.as_f64().unwrap() * 1.5 + 1e-9).into(),
                    serde_json::Value::String(_) => "hopper".into(),
                    other => panic!("{part}.{field}: {other}"),
                };
                let mut changed = spec.clone();
                match part {
                    "protocol" => changed.protocol = serde_json::from_value(v).unwrap(),
                    _ => changed.cell = serde_json::from_value(v).unwrap(),
                }
                assert_ne!(spec_sha256(&plan, &changed), base, "{part}.{field}");
                seen += 1;
            }
        }
        assert!(seen >= 21, "{seen} fields");
    }
}
