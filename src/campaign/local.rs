//! `silo campaign status` of a local run folder (`silo run`'s `OUT/<experiment>/<tier>/`,
//! no Slurm campaign): realisations done, failed and pending from the records and the
//! plan, whether a run is writing the folder now, and how long the pending ones should
//! take at the finished ones' rate.

use crate::manifest::Plan;
use crate::math::Real;
use crate::protocol::Outcome;
use std::fmt::Write as _;
use std::path::Path;

/// Whether `d` is a local run folder: it has a `realisations/` folder (not a link) and
/// no Slurm campaign (`slurm/campaign.json`).
pub fn is_run_folder(d: &Path) -> bool {
    let real_dir = |p: &Path| std::fs::symlink_metadata(p).is_ok_and(|m| m.is_dir());
    real_dir(&d.join("realisations")) && !d.join("slurm/campaign.json").is_file()
}

/// What the records of a run folder say about its plan.
#[derive(Debug, Default, PartialEq)]
pub struct RunStatus {
    /// Realisations in the plan.
    pub total: usize,
    /// With a record of their spec, failed ones included.
    pub done: usize,
    /// Of those, jammed.
    pub jammed: usize,
    /// Of those, failed (the record says why).
    pub failed: Vec<usize>,
    /// Without a record of their spec, in index order.
    pub pending: Vec<usize>,
    /// Of those, with a record of another spec (another manifest or engine), which a
    /// run redoes.
    pub stale: usize,
    /// Grain-steps and wall time (s) of the done ones whose timing is known.
    pub measured: (Real, Real),
    /// How many done ones have a timing (`timings/<stem>.json`).
    pub timed: usize,
    /// The pending ones' expected grain-steps, by the protocol's estimate
    /// ([`crate::manifest::RealisationSpec::expected_grain_steps`]).
    pub expected: Real,
    /// The same, calibrated on the done ones' own cost: each pending realisation's
    /// estimate times (grain-steps ÷ estimate) summed over the done ones of its variant
    /// (of all the done ones where its variant has none); `expected` when none is done.
    pub calibrated: Real,
}

/// Reads the records of `dir` against `plan`.
pub fn run_status(dir: &Path, plan: &Plan) -> RunStatus {
    let mut s = RunStatus {
        total: plan.realisations.len(),
        ..RunStatus::default()
    };
    // Per variant: (grain-steps, estimate) of the done; (variant, estimate) of the pending.
    let mut done: Vec<(Option<String>, Real, Real)> = vec![];
    let mut pending: Vec<(Option<String>, Real)> = vec![];
    for spec in &plan.realisations {
        let key = crate::record::spec_sha256(plan, spec);
        match crate::record::read_record(dir, spec, &key) {
            Some(r) => {
                s.done += 1;
                done.push((
                    spec.variant.clone(),
                    r.grain_steps as Real,
                    spec.expected_grain_steps(),
                ));
                match r.outcome {
                    Outcome::Jammed => s.jammed += 1,
                    Outcome::Failed => s.failed.push(spec.index),
                    _ => {}
                }
                if let Some(wall) = crate::analysis::wall_time(dir, &r) {
                    s.measured.0 += r.grain_steps as Real;
                    s.measured.1 += wall;
                    s.timed += 1;
                }
            }
            None => {
                let file = dir
                    .join("realisations")
                    .join(format!("{}.json", spec.stem()));
                s.stale += usize::from(std::fs::symlink_metadata(file).is_ok());
                s.pending.push(spec.index);
                s.expected += spec.expected_grain_steps();
                pending.push((spec.variant.clone(), spec.expected_grain_steps()));
            }
        }
    }
    s.calibrated = calibrated(&done, &pending);
    s
}

/// The pending realisations' estimates `(variant, estimate)`, each times the done ones'
/// grain-steps over their estimates `(variant, grain-steps, estimate)` summed over its
/// variant, or over all the done where its variant has none (1 where none is done).
fn calibrated(done: &[(Option<String>, Real, Real)], pending: &[(Option<String>, Real)]) -> Real {
    let factor = |v: Option<&Option<String>>| {
        let (a, e) = done
            .iter()
            .filter(|d| v.is_none_or(|v| &d.0 == v))
            .fold((0.0, 0.0), |(a, e), d| (a + d.1, e + d.2));
        (e > 0.0).then_some(a / e)
    };
    let all = factor(None).unwrap_or(1.0);
    pending
        .iter()
        .map(|(v, e)| e * factor(Some(v)).unwrap_or(all))
        .sum()
}

/// The runs holding `dir`'s lock now (see [`crate::record::lock_folder`]: on `.lock`
/// and on the folder itself), read from the kernel's table of locks (`/proc/locks`),
/// so without touching the lock (probing it could refuse a run that starts at that
/// instant): the pids holding it exclusively (a whole-tier run) and those holding it
/// shared (shards), each once. Empty where the table is not readable, or the holders
/// are on another host.
pub fn lock_holders(dir: &Path) -> (Vec<u32>, Vec<u32>) {
    use std::os::unix::fs::MetadataExt;
    // `MAJOR:MINOR:INODE`, the numbers of the device in hex, as the table writes them.
    let id = |p: &Path| {
        std::fs::symlink_metadata(p).ok().map(|m| {
            let dev = m.dev();
            let major = ((dev >> 8) & 0xfff) | ((dev >> 32) & !0xfff);
            let minor = (dev & 0xff) | ((dev >> 12) & !0xff);
            format!("{major:02x}:{minor:02x}:{}", m.ino())
        })
    };
    let ids: Vec<String> = [id(dir), id(&crate::record::lock_path(dir))]
        .into_iter()
        .flatten()
        .collect();
    let table = std::fs::read_to_string("/proc/locks").unwrap_or_default();
    let (mut exclusive, mut shared) = (vec![], vec![]);
    for line in table.lines() {
        // `1: FLOCK  ADVISORY  WRITE 12345 fe:00:5308418 0 EOF`; a waiter's has `->`.
        let f: Vec<&str> = line.split_whitespace().collect();
        let [_, "FLOCK", _, kind, pid, file, ..] = f[..] else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if ids.iter().any(|i| i == file) {
            let to = if kind == "WRITE" {
                &mut exclusive
            } else {
                &mut shared
            };
            if !to.contains(&pid) {
                to.push(pid);
            }
        }
    }
    (exclusive, shared)
}

/// [`lock_holders`] in words.
fn running(dir: &Path) -> String {
    let list = |p: &[u32]| {
        p.iter()
            .map(|p| p.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    match lock_holders(dir) {
        (w, _) if !w.is_empty() => format!("running: a whole-tier run (pid {})", list(&w)),
        (_, r) if !r.is_empty() => format!("running: {} shards (pids {})", r.len(), list(&r)),
        _ => "no run holds it now".into(),
    }
}

/// Seconds as "1 h 05 min", "4 min 10 s" or "12 s".
fn duration(s: Real) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, s % 3600 / 60),
    }
}

/// The report of the local run folder `dir`: its plan from [`crate::manifest::load_for_run_folder`], then what
/// [`run_status`] finds, the run writing it, the pending and failed indices, the time
/// the timed ones took (the cost measured so far) and the time the pending ones should
/// take on one core at the finished ones' rate.
pub fn local_status(dir: &Path, manifest: Option<&Path>) -> Result<String, String> {
    let (loaded, from) = crate::manifest::load_for_run_folder(dir, manifest)?;
    let tier = dir
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| format!("{}: no tier name", dir.display()))?;
    let plan = loaded.plan(tier).map_err(|e| e.to_string())?;
    let s = run_status(dir, &plan);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: local run of {}: {} of {} done ({} jammed, {} failed), {} pending{}; {}",
        dir.display(),
        from.display(),
        s.done,
        s.total,
        s.jammed,
        s.failed.len(),
        s.pending.len(),
        if s.stale > 0 {
            format!(" ({} with a record of another spec, to be redone)", s.stale)
        } else {
            String::new()
        },
        running(dir),
    );
    if !s.pending.is_empty() {
        let _ = writeln!(out, "pending indices: {}", super::ranges(&s.pending));
    }
    if !s.failed.is_empty() {
        let _ = writeln!(out, "failed indices: {}", super::ranges(&s.failed));
    }
    let (steps, wall) = s.measured;
    if wall > 0.0 {
        let _ = writeln!(
            out,
            "spent: {} of one core on the {} timed of the {} done ({:.3e} grain-steps, {:.2} \
             M grain-steps/s; wall times from timings/, measured where they ran)",
            duration(wall),
            s.timed,
            s.done,
            steps,
            steps / wall / 1e6
        );
    }
    if !s.pending.is_empty() && steps > 0.0 && wall > 0.0 {
        let rate = steps / wall;
        let _ = writeln!(
            out,
            "ETA: about {} of one core for the pending ones ({:.3e} grain-steps: the \
             protocol's estimate of {:.3e} scaled, variant by variant, by what the finished \
             ones cost against theirs; at the finished ones' {:.2} M grain-steps/s; divide \
             by the jobs in parallel)",
            duration(s.calibrated / rate),
            s.calibrated,
            s.expected,
            rate / 1e6
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::calibrated;

    /// A pending realisation's estimate is scaled by what its variant's done ones cost
    /// against theirs, else by all the done ones', else kept.
    #[test]
    fn the_eta_scales_each_estimate_by_its_variants_measured_cost() {
        let v = |s: &str| Some(s.to_string());
        let done = [(v("a"), 50.0, 100.0), (None, 300.0, 100.0)];
        // a: × 0.5; the reference: × 3; b has none done: × 350/200.
        let pending = [(v("a"), 10.0), (None, 10.0), (v("b"), 10.0)];
        let c = calibrated(&done, &pending);
        assert!((c - (5.0 + 30.0 + 17.5)).abs() < 1e-9, "{c}");
        assert_eq!(calibrated(&[], &pending), 30.0);
    }
}
