//! Campaigns on a cluster: a tier as a Slurm job array of `silo run --only A..B`
//! shards and a final job that completes the folder, verifies and analyses it.
//!
//! Shards write into one shared output folder; a realisation's record is its
//! completion mark, so a failed or timed-out task is simply resubmitted and finished
//! realisations are never rerun (see [`crate::runner`]).
//!
//! `silo campaign status` reports on these campaigns, and on local run folders
//! ([`local_status`]).

mod local;

pub use local::{is_run_folder, local_status, run_status, RunStatus};

use crate::manifest::{Loaded, Plan};
use crate::math::Real;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Splits the realisations of a plan into at most `tasks` contiguous ranges of similar
/// estimated cost. A realisation's cost is taken as its settling time limit plus its
/// discharge time from Beverloo's law with the paper's constants,
/// (N − end) / (1.3 √g (D − 1.4 d)^{3/2} / v_grain): close enough to balance shards.
pub fn shards(plan: &Plan, tasks: usize) -> Vec<Range<usize>> {
    let cost: Vec<Real> = plan
        .realisations
        .iter()
        .map(|r| {
            let (settle, discharge) = r.protocol.expected_times(r.outlet_d);
            settle + discharge
        })
        .collect();
    let n = cost.len();
    let tasks = tasks.clamp(1, n.max(1));
    let total: Real = cost.iter().sum();
    let mut out = vec![];
    let (mut start, mut acc) = (0, 0.0);
    for (i, c) in cost.iter().enumerate() {
        acc += c;
        let left_tasks = tasks - out.len();
        let left_items = n - i - 1;
        let target = total * (out.len() + 1) as Real / tasks as Real;
        if out.len() + 1 < tasks && (acc >= target || left_items < left_tasks) {
            out.push(start..i + 1);
            start = i + 1;
        }
    }
    if start < n {
        out.push(start..n);
    }
    out
}

/// Options of `silo campaign slurm`.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    /// Tier.
    pub tier: String,
    /// Output root (shared by every task).
    pub out: PathBuf,
    /// Array tasks.
    pub tasks: usize,
    /// Partition, if any.
    pub partition: Option<String>,
    /// Time limit per task, HH:MM:SS (or D-HH:MM:SS).
    pub time: String,
    /// More `sbatch` options, each one word such as `--account=proj` or `--mem=4G`,
    /// written as `#SBATCH` lines into both scripts.
    pub extra: Vec<String>,
}

/// Grain-steps per second of one core assumed for the time estimate: below what
/// `make bench-peer` measures on this project's machines (about 20 M), for margin.
pub const ASSUMED_RATE: Real = 15e6;

/// Seconds of a Slurm time limit (`MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM`,
/// `D-HH:MM:SS`), if it parses.
pub fn slurm_seconds(t: &str) -> Option<u64> {
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (d.parse::<u64>().ok()?, r),
        None => (0, t),
    };
    let parts: Vec<u64> = rest
        .split(':')
        .map(|p| p.parse().ok())
        .collect::<Option<_>>()?;
    let (h, m, s) = match (t.contains('-'), parts.as_slice()) {
        (false, &[m]) => (0, m, 0),
        (false, &[m, s]) => (0, m, s),
        (_, &[h, m, s]) => (h, m, s),
        (true, &[h]) => (h, 0, 0),
        (true, &[h, m]) => (h, m, 0),
        _ => return None,
    };
    // Checked: a limit too large for the sum is no limit Slurm takes either.
    [(days, 86400), (h, 3600), (m, 60), (s, 1)]
        .into_iter()
        .try_fold(0u64, |sum, (x, unit)| sum.checked_add(x.checked_mul(unit)?))
}

/// The scripts of a campaign and where they were written.
#[derive(Clone, Debug)]
pub struct Scripts {
    /// The folder holding them (`<tier folder>/slurm`).
    pub dir: PathBuf,
    /// The array job.
    pub array: String,
    /// The final job.
    pub finish: String,
    /// The shards, in task order.
    pub shards: Vec<Range<usize>>,
    /// Warnings for the user (e.g. a time limit shorter than the estimate).
    pub warnings: Vec<String>,
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// A value as one POSIX shell word: single-quoted, with each `'` written `'\''`.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn quote(p: &Path) -> String {
    shell_quote(&p.display().to_string())
}

/// Checks what goes into `#SBATCH` lines, which sbatch splits at white space and does
/// not unquote: the time limit, the partition and the folder of the outputs.
fn check_sbatch(opts: &SlurmOptions, dir: &Path) -> Result<(), String> {
    let t = &opts.time;
    let time_ok = !t.is_empty()
        && t.len() <= 16
        && t.chars()
            .all(|c| c.is_ascii_digit() || c == ':' || c == '-');
    if !time_ok {
        return Err(format!(
            "--time `{t}`: a Slurm time limit such as 24:00:00 or 2-00:00:00 (digits, ':' and '-')"
        ));
    }
    if slurm_seconds(t).is_none() {
        return Err(format!(
            "--time `{t}`: not a Slurm time limit (e.g. 24:00:00, 2-00:00:00)"
        ));
    }
    if let Some(p) = &opts.partition {
        if !crate::manifest::is_word(p) {
            return Err(format!("--partition `{p}`: {}", crate::manifest::WORD));
        }
    }
    for o in &opts.extra {
        let ok = o.starts_with("--")
            && o.len() > 2
            && o.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_=.,:/@+".contains(c));
        if !ok {
            return Err(format!(
                "--sbatch `{o}`: one sbatch option as a single word, `--name=value` of letters, \
                 digits and - _ = . , : / @ + (it becomes an #SBATCH line)"
            ));
        }
    }
    let d = dir.display().to_string();
    if d.chars()
        .any(|c| c.is_whitespace() || c.is_control() || "'\"\\$`%".contains(c))
    {
        return Err(format!(
            "--out: `{d}` holds white space, a quote, '$', '`', '%' or '\\', which an #SBATCH \
             --output line cannot carry; choose a plainer folder"
        ));
    }
    Ok(())
}

/// Writes `array.sbatch`, `finish.sbatch` and `campaign.json` into the tier folder's
/// `slurm/` and returns them.
pub fn write_slurm(loaded: &Loaded, opts: &SlurmOptions, silo: &Path) -> Result<Scripts, String> {
    let plan = loaded.plan(&opts.tier).map_err(|e| e.to_string())?;
    let out = absolute(&opts.out);
    let tier_dir = crate::record::tier_dir(&out, &loaded.manifest.name, &plan.tier);
    let dir = tier_dir.join("slurm");
    let manifest = absolute(&loaded.path);
    let silo = absolute(silo);
    check_paths(&out, &manifest, &silo)?;
    check_sbatch(opts, &dir)?;
    if plan.realisations.is_empty() {
        return Err(format!("tier `{}` plans no realisation", plan.tier));
    }
    crate::record::make_dirs(&out, &[&loaded.manifest.name, &plan.tier, "slurm"])
        .map_err(|e| e.to_string())?;
    let shards = shards(&plan, opts.tasks);
    let (array, finish) = scripts(
        loaded,
        &plan,
        opts,
        &shards,
        &Places {
            dir: &dir,
            tier_dir: &tier_dir,
            out: &out,
            manifest: &manifest,
            silo: &silo,
        },
    );
    // As strings (checked UTF-8 above): `json!` would panic on a path that is not.
    let path_text = |p: &Path| p.to_str().unwrap_or_default().to_string();
    let meta = serde_json::json!({
        "format": "silo-campaign-v1",
        "manifest": path_text(&manifest),
        "tier": plan.tier,
        "out": path_text(&out),
        "realisations": plan.realisations.len(),
        "shards": shards.iter().map(|r| [r.start, r.end]).collect::<Vec<_>>(),
    });
    for (f, text) in [
        ("array.sbatch", array.clone()),
        ("finish.sbatch", finish.clone()),
        (
            "campaign.json",
            serde_json::to_string_pretty(&meta).map_err(|e| e.to_string())? + "\n",
        ),
    ] {
        crate::record::write_atomic(&dir.join(f), text.as_bytes())
            .map_err(|e| format!("{}: {e}", dir.join(f).display()))?;
    }
    let warnings = time_warning(&plan, &shards, &opts.time)
        .into_iter()
        .collect();
    Ok(Scripts {
        dir,
        array,
        finish,
        shards,
        warnings,
    })
}

/// Checks the paths the scripts and `campaign.json` hold as text: each must be UTF-8
/// and free of control characters.
fn check_paths(out: &Path, manifest: &Path, silo: &Path) -> Result<(), String> {
    // The scripts and campaign.json hold the paths as text: each must be UTF-8, checked
    // before anything is written.
    for (what, p) in [("--out", out), ("the manifest", manifest), ("silo", silo)] {
        let Some(text) = p.to_str() else {
            return Err(format!(
                "{what}: `{}` is not valid UTF-8, which a Slurm script and campaign.json \
                 cannot hold; choose a path of UTF-8 characters",
                p.display()
            ));
        };
        if text.chars().any(char::is_control) {
            return Err(format!(
                "{what}: `{}` holds a control character (a newline would end a script \
                 line); choose a plainer path",
                p.display()
            ));
        }
    }
    Ok(())
}

/// The paths the scripts name, absolute.
struct Places<'a> {
    /// The scripts' folder, `<tier folder>/slurm`.
    dir: &'a Path,
    /// The tier folder.
    tier_dir: &'a Path,
    /// The output root.
    out: &'a Path,
    /// The manifest.
    manifest: &'a Path,
    /// The `silo` binary.
    silo: &'a Path,
}

/// The array job's and the final job's scripts.
fn scripts(
    loaded: &Loaded,
    plan: &Plan,
    opts: &SlurmOptions,
    shards: &[Range<usize>],
    at: &Places,
) -> (String, String) {
    let Places {
        dir,
        tier_dir,
        out,
        manifest,
        silo,
    } = *at;
    // Both are words (checked by the manifest's validation), safe in #SBATCH lines.
    let name = format!("silo-{}-{}", loaded.manifest.name, plan.tier);
    let mut header = format!(
        "#!/bin/bash\n#SBATCH --time={}\n#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n",
        opts.time
    );
    if let Some(p) = &opts.partition {
        let _ = writeln!(header, "#SBATCH --partition={p}");
    }
    for o in &opts.extra {
        let _ = writeln!(header, "#SBATCH {o}");
    }
    let mut array = header.clone();
    let _ = writeln!(array, "#SBATCH --job-name={name}");
    let _ = writeln!(array, "#SBATCH --array=0-{}", shards.len() - 1);
    let _ = writeln!(
        array,
        "#SBATCH --output={}",
        quote(&dir.join("task-%a.out")).trim_matches('\'')
    );
    let _ = writeln!(
        array,
        "# {} realisations in {} shards of similar cost.",
        plan.realisations.len(),
        shards.len()
    );
    let _ = writeln!(
        array,
        "RANGES=({})",
        shards
            .iter()
            .map(|r| format!("{}..{}", r.start, r.end))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let _ = writeln!(
        array,
        "exec {} run {} --tier {} --out {} --jobs 1 --only \"${{RANGES[$SLURM_ARRAY_TASK_ID]}}\"",
        quote(silo),
        quote(manifest),
        shell_quote(&plan.tier),
        quote(out)
    );
    let mut finish = header;
    let _ = writeln!(finish, "#SBATCH --job-name={name}-finish");
    let _ = writeln!(
        finish,
        "#SBATCH --output={}",
        quote(&dir.join("finish.out")).trim_matches('\'')
    );
    let _ = writeln!(finish, "# After the array (afterany): complete the tier folder, verify it, analyse the output root.");
    let _ = writeln!(finish, "set -e");
    let _ = writeln!(
        finish,
        "{} run {} --tier {} --out {} --jobs 1 --only 0..0",
        quote(silo),
        quote(manifest),
        shell_quote(&plan.tier),
        quote(out)
    );
    let _ = writeln!(finish, "{} verify {}", quote(silo), quote(tier_dir));
    let _ = writeln!(finish, "{} analyse {}", quote(silo), quote(out));
    (array, finish)
}

/// The warning when the longest shard's expected time at [`ASSUMED_RATE`] is longer
/// than the time limit `time`.
fn time_warning(plan: &Plan, shards: &[Range<usize>], time: &str) -> Option<String> {
    // The longest shard's expected time at ASSUMED_RATE, against the limit.
    let longest = shards
        .iter()
        .map(|r| {
            plan.realisations[r.clone()]
                .iter()
                .map(|r| r.protocol.expected_grain_steps(&r.material, r.outlet_d))
                .sum::<Real>()
        })
        .fold(0.0, Real::max)
        / ASSUMED_RATE;
    // `--time 0` is Slurm's "no limit": nothing to warn of.
    let limit = match slurm_seconds(time) {
        Some(0) => Real::INFINITY,
        s => s.unwrap_or(0) as Real,
    };
    (longest > limit).then(|| {
        format!(
            "--time {} is shorter than the longest shard's estimate, {:.1} h at {:.0} M \
             grain-steps/s per core: raise --time or --tasks (a task that runs out is \
             resumed by resubmitting; finished realisations are kept)",
            time,
            longest / 3600.0,
            ASSUMED_RATE / 1e6
        )
    })
}

/// Submits the array, then the final job with `afterany` on it; returns both job ids.
pub fn submit(scripts: &Scripts) -> Result<(String, String), String> {
    let sbatch = |args: &[&str]| -> Result<String, String> {
        let out = std::process::Command::new("sbatch")
            .arg("--parsable")
            .args(args)
            .output()
            .map_err(|e| format!("sbatch: {e}"))?;
        if !out.status.success() {
            return Err(format!(
                "sbatch failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
        let id = String::from_utf8_lossy(&out.stdout)
            .trim()
            .split(';')
            .next()
            .unwrap_or("")
            .to_string();
        Ok(id)
    };
    let array = scripts.dir.join("array.sbatch");
    let finish = scripts.dir.join("finish.sbatch");
    let a = sbatch(&[array.to_str().unwrap_or_default()])?;
    let dep = format!("--dependency=afterany:{a}");
    let f = sbatch(&[&dep, finish.to_str().unwrap_or_default()])?;
    let ids = format!("{{\"array\":\"{a}\",\"finish\":\"{f}\"}}\n");
    crate::record::write_atomic(&scripts.dir.join("jobs.json"), ids.as_bytes())
        .map_err(|e| e.to_string())?;
    Ok((a, f))
}

/// `silo campaign status`: for every Slurm campaign under `dir`, realisations done,
/// running (from `squeue`, where available), missing, jammed, and the missing indices;
/// for every local run folder under it (`silo run`'s, without `slurm/campaign.json`),
/// what [`local_status`] reports, its plan read from its own `manifest.ron`, else
/// `manifest`, else `experiments/<experiment>.ron`.
pub fn status(dir: &Path, manifest: Option<&Path>) -> Result<String, String> {
    let (metas, locals) = campaign_folders(dir);
    if metas.is_empty() && locals.is_empty() {
        return Err(format!(
            "{}: no campaign (slurm/campaign.json) and no run folder (realisations/) found",
            dir.display()
        ));
    }
    let mut report = String::new();
    for meta in metas {
        report.push_str(&slurm_status(&meta)?);
    }
    for d in locals {
        report.push_str(&local_status(&d, manifest)?);
    }
    Ok(report)
}

/// The Slurm campaigns (their `slurm/campaign.json`) and the local run folders under
/// `dir`, itself included, each list sorted. Links are not followed (a loop cannot make
/// the walk run for ever), nor are `realisations/` folders walked.
fn campaign_folders(dir: &Path) -> (Vec<PathBuf>, Vec<PathBuf>) {
    let (mut metas, mut locals) = (vec![], vec![]);
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let m = d.join("slurm/campaign.json");
        if m.is_file() {
            metas.push(m);
        } else if is_run_folder(&d) {
            locals.push(d.clone());
        }
        if let Ok(entries) = std::fs::read_dir(&d) {
            stack.extend(
                entries
                    .flatten()
                    .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
                    .map(|e| e.path())
                    .filter(|p| !p.ends_with("realisations")),
            );
        }
    }
    metas.sort();
    locals.sort();
    (metas, locals)
}

/// The status lines of the Slurm campaign whose `campaign.json` is `meta`.
fn slurm_status(meta: &Path) -> Result<String, String> {
    let mut report = String::new();
    let text = crate::record::read_text(meta).map_err(|e| format!("{}: {e}", meta.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", meta.display()))?;
    let manifest = PathBuf::from(v["manifest"].as_str().unwrap_or_default());
    let tier = v["tier"].as_str().unwrap_or_default().to_string();
    let out = PathBuf::from(v["out"].as_str().unwrap_or_default());
    let loaded = crate::manifest::load_named(&manifest).map_err(|e| e.to_string())?;
    let plan = loaded.plan(&tier).map_err(|e| e.to_string())?;
    let tdir = crate::record::tier_dir(&out, &loaded.manifest.name, &plan.tier);
    let s = run_status(&tdir, &plan);
    let running = crate::record::read_text(&meta.with_file_name("jobs.json"))
        .ok()
        .and_then(|j| serde_json::from_str::<serde_json::Value>(&j).ok())
        .and_then(|j| j["array"].as_str().map(str::to_string))
        .and_then(|id| {
            let o = std::process::Command::new("squeue")
                .args(["-h", "-j", &id, "-t", "RUNNING", "-o", "%i"])
                .output()
                .ok()?;
            o.status
                .success()
                .then(|| String::from_utf8_lossy(&o.stdout).lines().count())
        });
    let _ = writeln!(
        report,
        "{}: {} of {} done ({} jammed), {} missing, {} array tasks running",
        tdir.display(),
        s.done,
        s.total,
        s.jammed,
        s.pending.len(),
        running.map_or("unknown (no squeue)".into(), |n| n.to_string())
    );
    if !s.pending.is_empty() {
        let _ = writeln!(report, "missing indices: {}", ranges(&s.pending));
    }
    Ok(report)
}

/// "0..3, 7..8" for [0, 1, 2, 7].
pub(crate) fn ranges(v: &[usize]) -> String {
    let mut out: Vec<String> = vec![];
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        out.push(format!("{}..{}", v[i], v[j] + 1));
        i = j + 1;
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_realisation_once_in_order() {
        let loaded = crate::manifest::load(Path::new("experiments/fig4_5_rates.ron")).unwrap();
        let plan = loaded.plan("paper").unwrap();
        for tasks in [1, 4, 64, 10_000] {
            let s = shards(&plan, tasks);
            assert!(s.len() <= tasks.min(plan.realisations.len()));
            assert_eq!(s[0].start, 0);
            assert_eq!(s.last().unwrap().end, plan.realisations.len());
            assert!(s
                .windows(2)
                .all(|w| w[0].end == w[1].start && w[0].start < w[0].end));
        }
        assert_eq!(ranges(&[0, 1, 2, 7, 9, 10]), "0..3, 7..8, 9..11");
    }
}
