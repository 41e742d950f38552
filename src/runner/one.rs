//! One realisation: run from its spec (or from its group's settled packing) into its
//! record, and rerun from a finished folder as VTK frames.

use crate::engine::material::Material;
use crate::manifest::{Loaded, Plan, RealisationSpec};
use crate::math::Real;
use crate::protocol::{discharge, settle, FrameSchedule, Outcome, Phase, Settled};
use crate::rate::fit_rate;
use crate::record::{
    packing_key, spec_sha256, FrameHasher, McapRecorder, Profiles, Record, Recorder,
};
use std::collections::BTreeMap;
use std::path::Path;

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
    let frames = frame_schedule(&plan);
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
pub(super) fn run_one_from(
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
    let grain_volume = crate::rate::grain_volume(d);
    let frames = frame_schedule(plan);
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
    let mut mcap = trajectory
        .as_ref()
        .map(|t| mcap_recorder(loaded, plan, spec, &dir.join(t)));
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
    let mut rec = blank_record(plan, spec, grain_volume);
    match result {
        Err(settle_error) => {
            rec.outcome = Outcome::Failed;
            rec.error = Some(settle_error);
        }
        Ok(Ok(rep)) => {
            rec.outcome = rep.outcome;
            if rep.outcome == Outcome::Finished && rep.clogging.is_none() {
                let (lo, hi) = crate::rate::RATE_WINDOW;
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
            rec.clogging = rep.clogging;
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

/// The MCAP writer of `spec`'s trajectory at `path`, with the metadata a viewer shows.
fn mcap_recorder(
    loaded: &Loaded,
    plan: &Plan,
    spec: &RealisationSpec,
    path: &Path,
) -> McapRecorder {
    let m = &loaded.manifest;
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
    McapRecorder::new(path).with_metadata(meta)
}

/// The record of `spec` before it has run: what its spec says, an outcome of
/// `failed` and nothing measured.
fn blank_record(plan: &Plan, spec: &RealisationSpec, grain_volume: Real) -> Record {
    let pr = &spec.protocol;
    Record {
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
        dt: pr.dt(&spec.material),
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
        clogging: None,
    }
}

/// When the discharge hands frames to the recorders, from the plan's frames.
fn frame_schedule(plan: &Plan) -> FrameSchedule {
    FrameSchedule {
        interval: plan.frames.interval,
        count: plan.frames.count as u32,
    }
}
