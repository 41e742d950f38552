//! Hostile input and damaged folders (issue #18): names that would escape their
//! folder or a shell word, values that would hang or crash, damaged and stale run
//! folders, and a seeded fuzz of parse → validate → plan. Each family here fails if
//! the guard it tests is taken away.

use silo::manifest::load;
use silo::runner::{run, RunOptions, RunnerError};
use std::path::{Path, PathBuf};
use std::process::Command;

const FIG3: &str = "experiments/fig3_discharge.ron";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn fig3_with(from: &str, to: &str) -> String {
    let t = std::fs::read_to_string(FIG3).unwrap();
    assert!(t.contains(from), "{from}");
    t.replacen(from, to, 1)
}

fn smoke(out: &Path) -> Result<silo::runner::RunResult, RunnerError> {
    let loaded = load(Path::new(FIG3)).unwrap();
    run(
        &loaded,
        &RunOptions {
            tier: "smoke".into(),
            out: out.to_path_buf(),
            jobs: 2,
            only: None,
            progress: false,
        },
    )
}

fn sums(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("SHA256SUMS")).unwrap()
}

/// A finished smoke tier folder, run once for the whole test binary.
fn shared_smoke() -> &'static Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hostile-shared");
        if out.exists() {
            std::fs::remove_dir_all(&out).unwrap();
        }
        let r = smoke(&out).unwrap();
        assert!(r.finalised && r.failed.is_empty(), "{r:?}");
        r.dir
    })
}

/// A copy of the shared smoke folder at `out/fig3_discharge/smoke`, where `smoke(out)`
/// resumes it; returns the tier folder.
fn finished_smoke(out: &Path) -> PathBuf {
    fn copy_dir(from: &Path, to: &Path) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                copy_dir(&e.path(), &to.join(e.file_name()));
            } else if e.file_name() != ".lock" {
                std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
            }
        }
    }
    let to = out.join("fig3_discharge/smoke");
    copy_dir(shared_smoke(), &to);
    to
}

/// Runs `silo` with `args`, killed after `limit` seconds: (exit code, None when it had
/// to be killed; stdout and stderr together).
fn silo_within(args: &[&std::ffi::OsStr], limit: u64) -> (Option<i32>, String) {
    use std::io::Read as _;
    let mut child = Command::new(env!("CARGO_BIN_EXE_silo"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if start.elapsed().as_secs() >= limit {
            child.kill().unwrap();
            child.wait().unwrap();
            return (None, format!("{args:?}: still running after {limit} s"));
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let mut text = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    (code, text)
}

fn os(s: &str) -> &std::ffi::OsStr {
    std::ffi::OsStr::new(s)
}

#[test]
fn hostile_names_are_refused_before_anything_is_written() {
    let d = tempfile::tempdir().unwrap();
    for name in [
        "../../x",
        "/abs",
        "$(touch${IFS}FILE)",
        "a b",
        "it's",
        ".",
        ".hidden",
        "",
    ] {
        let q = format!("{name:?}");
        let text = fig3_with("\"smoke\": (", &format!("{q}: ("));
        let p = write(d.path(), "t.ron", &text);
        let e = load(&p).unwrap_err().to_string();
        assert!(
            e.contains("tiers.") && e.contains("a word of ASCII"),
            "{name}: {e}"
        );
        let text = fig3_with("name: \"fig3_discharge\"", &format!("name: {q}"));
        let e = load(&write(d.path(), "n.ron", &text))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("name = ") && e.contains("a word of ASCII"),
            "{name}: {e}"
        );
    }
    let ok = ["smoke", "quick-2", "v1.5", "A_b"];
    assert!(ok.iter().all(|n| silo::manifest::is_word(n)));
    assert_eq!(
        std::fs::read_dir(d.path()).unwrap().count(),
        2,
        "nothing else written"
    );
}

#[test]
fn slurm_scripts_quote_every_value_and_refuse_what_sbatch_lines_cannot_hold() {
    let d = tempfile::tempdir().unwrap();
    let loaded = load(Path::new(FIG3)).unwrap();
    let opts = |out: &Path, partition: Option<&str>, time: &str| silo::campaign::SlurmOptions {
        tier: "smoke".into(),
        out: out.to_path_buf(),
        tasks: 2,
        partition: partition.map(str::to_string),
        time: time.into(),
        extra: vec!["--account=proj-1".into(), "--mem=4G".into()],
    };
    let exe = Path::new("/opt/it's here/silo");
    let s = silo::campaign::write_slurm(&loaded, &opts(d.path(), Some("long"), "1-00:00:00"), exe)
        .unwrap();
    assert!(s.array.contains("--tier 'smoke'"), "{}", s.array);
    assert!(s.array.contains(r"'/opt/it'\''s here/silo'"), "{}", s.array);
    assert!(s.finish.contains("--tier 'smoke'"));
    // bash reads the quoted word back as the value itself.
    let back = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "printf %s {}",
            silo::campaign::shell_quote("$(touch x) 'a' \"b\"")
        ))
        .current_dir(d.path())
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&back.stdout),
        "$(touch x) 'a' \"b\""
    );
    assert!(!d.path().join("x").exists());
    for (p, t) in [
        (Some("a b"), "24:00:00"),
        (Some("$(x)"), "24:00:00"),
        (None, "1:00 x"),
    ] {
        let e = silo::campaign::write_slurm(&loaded, &opts(d.path(), p, t), exe).unwrap_err();
        assert!(e.contains("--partition") || e.contains("--time"), "{e}");
    }
    assert!(s
        .array
        .contains("#SBATCH --account=proj-1\n#SBATCH --mem=4G\n"));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let mut bad = opts(d.path(), None, "24:00:00");
    bad.extra = vec!["--mem=4G; rm -rf x".into()];
    let e = silo::campaign::write_slurm(&loaded, &bad, exe).unwrap_err();
    assert!(e.contains("--sbatch"), "{e}");
    // The paper tier in 4 tasks of one minute: far shorter than its estimate.
    let mut short = opts(d.path(), None, "1");
    short.tier = "paper".into();
    short.tasks = 4;
    let s = silo::campaign::write_slurm(&loaded, &short, exe).unwrap();
    assert!(
        s.warnings[0].contains("shorter than the longest shard"),
        "{:?}",
        s.warnings
    );
    assert_eq!(
        silo::campaign::slurm_seconds("2-03:04:05"),
        Some(2 * 86400 + 3 * 3600 + 245)
    );
    assert_eq!(silo::campaign::slurm_seconds("90"), Some(5400));
    assert_eq!(silo::campaign::slurm_seconds("1:00 x"), None);
    let spaced = d.path().join("with space");
    let e =
        silo::campaign::write_slurm(&loaded, &opts(&spaced, None, "24:00:00"), exe).unwrap_err();
    assert!(e.contains("--out"), "{e}");
}

#[test]
fn values_that_would_hang_crash_or_exhaust_are_refused_with_their_range() {
    let d = tempfile::tempdir().unwrap();
    let cases = [
        (
            "grain_diameter: 1e-3",
            "grain_diameter: 1e300",
            "grain_diameter",
        ),
        ("young: 1e8", "young: 1e300", "material.young"),
        (
            "dt_fraction: 0.1",
            "dt_fraction: 1e-300",
            "protocol.dt_fraction",
        ),
        (
            "record_interval: 0.01",
            "record_interval: 1e300",
            "protocol.record_interval",
        ),
        (
            "record_interval: 0.01",
            "record_interval: 0.5",
            "record_interval (s)",
        ),
        (
            "jam_interval: 0.05",
            "jam_interval: 50.0",
            "jam_interval (s)",
        ),
        ("grains: 6000,", "grains: 4294967295,", "protocol.grains"),
        (
            "realisations: 91,",
            "realisations: 4294967295,",
            "systems[0].realisations",
        ),
        ("end_count: 1000,", "end_count: 0,", "protocol.end_count"),
        ("gap_d: 1.1", "gap_d: 1e6", "cell.gap_d"),
        ("width_d: 60.0", "width_d: 1e300", "cell.width_d"),
        (
            "discharge_time_max: 30.0,",
            "discharge_time_max: 1e9,",
            "discharge_time_max",
        ),
        ("grains: 6000,", "grains: 900000,", "estimated cost"),
        ("angles_deg: [0, 45],", "angles_deg: [],", "no realisation"),
        (
            "angles_deg: [0, 45],",
            "angles_deg: [0, 45, 0],",
            "tiers.smoke.angles_deg[2]",
        ),
        (
            "outlets_d: [5.5], realisations: 91,\n",
            "outlets_d: [5.5, 5.5], realisations: 91,\n",
            "systems[0].outlets_d[1]",
        ),
        (
            "grains: 6000,",
            "grains: 6000.0,",
            "write it without a decimal point",
        ),
        (
            "\"smoke\": (",
            "\"quick\": (",
            "tier `quick` is given twice",
        ),
    ];
    for (from, to, field) in cases {
        let p = write(d.path(), "m.ron", &fig3_with(from, to));
        let start = std::time::Instant::now();
        let e = load(&p).unwrap_err().to_string();
        assert!(e.contains(field), "{to}: {e}");
        assert!(
            e.starts_with(&p.display().to_string()),
            "names the file: {e}"
        );
        assert!(start.elapsed().as_secs() < 5, "{to}: slow refusal");
    }
    // A byte-order mark is read past.
    let bom = format!("\u{feff}{}", std::fs::read_to_string(FIG3).unwrap());
    assert!(load(&write(d.path(), "bom.ron", &bom)).is_ok());
}

#[test]
fn variant_errors_name_their_own_field() {
    let d = tempfile::tempdir().unwrap();
    let sa = Path::new("experiments/speed_accuracy.ron");
    let base = std::fs::read_to_string(sa).unwrap();
    let idx = 0;
    // One more variant, first in the list (its index is then 0).
    let at = base.find("\n    variants: [\n").unwrap() + "\n    variants: [\n".len();
    for (v, field) in [
        (
            "width_factor: 1e300",
            format!("variants[{idx}].width_factor"),
        ),
        (
            "grains_factor: 1e300",
            format!("variants[{idx}].grains_factor"),
        ),
        (
            "young_factor: 1e300",
            format!("variants[{idx}].young_factor"),
        ),
        ("set: (skin_d: 1e300)", format!("variants[{idx}].skin_d")),
    ] {
        let text = format!(
            "{}        (name: \"hostile\", knob: \"k\", value: \"v\", {v}),\n{}",
            &base[..at],
            &base[at..]
        );
        let e = load(&write(d.path(), "v.ron", &text))
            .unwrap_err()
            .to_string();
        assert!(e.contains(&field), "{v}: {e}");
    }
}

#[test]
fn the_command_line_refuses_bad_selections_before_printing_anything() {
    let silo = env!("CARGO_BIN_EXE_silo");
    let d = tempfile::tempdir().unwrap();
    let o = Command::new(silo)
        .args(["run", FIG3, "--tier", "smoke", "--jobs", "0", "--out"])
        .arg(d.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--jobs"));
    let o = Command::new(silo)
        .args(["run", FIG3, "--tier", "smoke", "--only", "0..99", "--out"])
        .arg(d.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.starts_with("silo run: --only 0..99"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    // A closed or full standard error or output is not a panic.
    let bad = write(d.path(), "bad.ron", "Experiment(");
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = Command::new(silo)
        .args(["run"])
        .arg(&bad)
        .stderr(full)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = Command::new(silo)
        .args(["verify", "results/quick"])
        .stdout(full)
        .output()
        .unwrap();
    assert_ne!(
        o.status.code(),
        Some(101),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The benchmark and demonstration commands (`peer-run`, `drain`, `scaling`,
/// `campaign slurm`) check their options against the manifests' ranges, and a fixture
/// file before any step: each refusal is one line naming the option or the file, with
/// no panic and nothing run (each would otherwise run for hours, forever, or on NaN).
#[test]
fn the_bench_commands_refuse_values_and_fixtures_outside_their_ranges() {
    let silo = env!("CARGO_BIN_EXE_silo");
    let d = tempfile::tempdir().unwrap();
    let fixture = "benches/fixtures/silo_5k_flowing.bin";
    let refused = |args: &[&str], says: &str| {
        let o = Command::new(silo).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            matches!(o.status.code(), Some(1 | 2)),
            "{args:?}: {:?} {err}",
            o.status
        );
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(
            o.stdout.is_empty(),
            "{args:?} printed {:?}",
            String::from_utf8_lossy(&o.stdout)
        );
    };
    for (args, says) in [
        (vec!["--time", "nan"], "--time"),
        (vec!["--time", "inf"], "--time"),
        (vec!["--time", "1e300"], "grain-steps"),
        (vec!["--time", "1e-9"], "one step"),
        (vec!["--skin", "nan"], "(0, 2] d"),
        (vec!["--skin", "0"], "(0, 2] d"),
        (vec!["--skin", "1e9"], "(0, 2] d"),
    ] {
        let mut a = vec!["peer-run", fixture];
        a.extend(args);
        refused(&a, says);
    }
    for (args, says) in [
        (vec!["--grains", "10000000000"], "--grains"),
        (vec!["--grains", "0"], "--grains"),
        (vec!["--grains", "20", "--end", "20"], "--end 20"),
        (vec!["--dt-fraction", "0"], "[0.001, 1]"),
        (vec!["--dt-fraction", "nan"], "[0.001, 1]"),
        (vec!["--settle-max", "nan"], "(0, 100] s"),
    ] {
        let mut a = vec!["drain"];
        a.extend(args);
        refused(&a, says);
    }
    refused(&["scaling", "--steps", "0"], "--steps");
    refused(&["scaling", "--steps", "100000000000000"], "--steps");
    let out = d.path().to_str().unwrap();
    for (flag, value) in [("--tasks", "0"), ("--time", "99999999999999999-00")] {
        let a = [
            "campaign", "slurm", FIG3, "--tier", "smoke", "--out", out, flag, value,
        ];
        refused(&a, flag);
    }
    // Damaged fixtures: each error names the file, and the grain where it is one.
    let good = std::fs::read(fixture).unwrap();
    let missing = d.path().join("missing.bin");
    let path = |name: &str, bytes: &[u8]| {
        let p = d.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let mut huge = good.clone();
    huge[8..16].copy_from_slice(&u64::MAX.to_le_bytes());
    // A crafted count whose 92 n wraps around to the file's true size.
    let mut wraps = good.clone();
    let n = (good.len() as u64 - 16) / 92 + (1 << 62);
    wraps[8..16].copy_from_slice(&n.to_le_bytes());
    let mut nan_radius = good.clone();
    nan_radius[16 + 76..16 + 84].copy_from_slice(&f64::NAN.to_le_bytes());
    let mut inf_speed = good.clone();
    inf_speed[16 + 92 + 28..16 + 92 + 36].copy_from_slice(&f64::INFINITY.to_le_bytes());
    let cases = [
        (missing.clone(), "No such file"),
        (path("huge.bin", &huge), "at most 1000000"),
        (path("wraps.bin", &wraps), "at most 1000000"),
        (path("short.bin", &good[..good.len() - 1]), "truncated"),
        (path("nan.bin", &nan_radius), "grain 0"),
        (path("inf.bin", &inf_speed), "grain 1"),
        (PathBuf::from("/dev/zero"), "longer than"),
    ];
    for (file, says) in &cases {
        let f = file.to_str().unwrap();
        for cmd in [
            vec!["peer-run", f],
            vec!["peer-data", f, out],
            vec!["scaling", "--fixture", f],
        ] {
            refused(&cmd, says);
            refused(&cmd, f);
        }
    }
}

/// A tier folder keeps the manifest bytes its realisations were made from, not the
/// file read again at the end (edited meanwhile, or a pipe that reads empty twice); a
/// manifest read stops at its size bound, so a device is refused, not read forever.
#[test]
fn a_folder_keeps_the_manifest_it_ran_and_a_manifest_read_is_bounded() {
    let d = tempfile::tempdir().unwrap();
    let original = std::fs::read(FIG3).unwrap();
    let path = d.path().join("fig3.ron");
    std::fs::write(&path, &original).unwrap();
    let loaded = load(&path).unwrap();
    let mut edited = original.clone();
    edited.extend_from_slice(b"// edited while it ran\n");
    std::fs::write(&path, &edited).unwrap();
    let out = d.path().join("out");
    let opts = RunOptions {
        tier: "smoke".into(),
        out: out.clone(),
        jobs: 2,
        only: None,
        progress: false,
    };
    run(&loaded, &opts).unwrap();
    let dir = out.join("fig3_discharge/smoke");
    assert_eq!(std::fs::read(dir.join("manifest.ron")).unwrap(), original);
    assert!(silo::verify::verify_tree(&dir).1);

    let silo = env!("CARGO_BIN_EXE_silo");
    let o = Command::new(silo)
        .args(["run", "/dev/zero"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("/dev/zero: cannot read: longer than"), "{err}");
}

#[test]
fn a_resume_trusts_only_what_it_checks_and_redoes_the_rest() {
    let out = tempfile::tempdir().unwrap();
    let first = smoke(out.path()).unwrap();
    let dir = first.dir.clone();
    let pinned = sums(&dir);
    let rec0 = dir.join("realisations/silo-D5.5-a0-r000.json");
    let traj0 = dir.join("trajectories/silo-D5.5-a0-r000.mcap");
    let rec_bytes = std::fs::read(&rec0).unwrap();

    // A truncated trajectory: redone, the record comes back byte for byte, and the
    // timing of the run that made the record stays (a committed folder's timings are
    // its cost record; a rerun for the trajectory alone must leave git status clean).
    let t = std::fs::read(&traj0).unwrap();
    std::fs::write(&traj0, &t[..t.len() / 2]).unwrap();
    let timing0 = dir.join("timings/silo-D5.5-a0-r000.json");
    let original_timing = "{\"index\":0,\"wall_time_s\":1234.500,\"grain_steps\":1}\n";
    std::fs::write(&timing0, original_timing).unwrap();
    let r = smoke(out.path()).unwrap();
    assert_eq!((r.ran, r.redone.len()), (1, 1), "{:?}", r.redone);
    assert!(
        r.redone[0].1.contains("differs from its hash"),
        "{:?}",
        r.redone
    );
    assert_eq!(sums(&dir), pinned);
    assert_eq!(std::fs::read(&traj0).unwrap(), t);
    assert_eq!(std::fs::read_to_string(&timing0).unwrap(), original_timing);

    // A record edited to another outcome: redone, not re-pinned.
    let edited = String::from_utf8(rec_bytes.clone())
        .unwrap()
        .replace("\"finished\"", "\"jammed\"");
    std::fs::write(&rec0, edited).unwrap();
    let r = smoke(out.path()).unwrap();
    assert_eq!(r.ran, 1, "{:?}", r.redone);
    assert_eq!(std::fs::read(&rec0).unwrap(), rec_bytes);
    // Not a rerun of a verified record: the run times itself.
    assert_ne!(std::fs::read_to_string(&timing0).unwrap(), original_timing);
    assert_eq!(sums(&dir), pinned);

    // A record whose seed_string is not its seed, its hash put into SHA256SUMS (an
    // edit of both): redone by the seed check, and the sums back as they were.
    let text = String::from_utf8(rec_bytes.clone()).unwrap();
    let seed = text
        .split("\"seed_string\": \"")
        .nth(1)
        .and_then(|t| t.split('"').next())
        .expect("a seed_string")
        .to_string();
    let edited = text.replace(
        &format!("\"seed_string\": \"{seed}\""),
        "\"seed_string\": \"12345\"",
    );
    std::fs::write(&rec0, &edited).unwrap();
    let old_hash = silo::record::bytes_sha256(&rec_bytes);
    let new_hash = silo::record::bytes_sha256(edited.as_bytes());
    std::fs::write(dir.join("SHA256SUMS"), pinned.replace(&old_hash, &new_hash)).unwrap();
    let r = smoke(out.path()).unwrap();
    assert_eq!((r.ran, r.redone.len()), (1, 1), "{:?}", r.redone);
    assert!(
        r.redone[0]
            .1
            .contains("seed_string `12345` is not its seed"),
        "{:?}",
        r.redone
    );
    assert_eq!(std::fs::read(&rec0).unwrap(), rec_bytes);
    assert_eq!(sums(&dir), pinned);

    // A deleted trajectory (a fresh clone): redone, named by file, record identical.
    std::fs::remove_file(&traj0).unwrap();
    let r = smoke(out.path()).unwrap();
    assert_eq!(r.ran, 1);
    assert!(
        r.redone[0].1.contains("silo-D5.5-a0-r000.mcap: missing"),
        "{:?}",
        r.redone
    );
    assert_eq!(sums(&dir), pinned);

    // A record replaced by a named pipe, then a trajectory by a link to /dev/zero: a
    // read of either would block or never end. verify refuses both, a resume redoes
    // them, and the folder is as it was.
    let refused_then_redone = || {
        let (report, ok) = silo::verify::verify_tree(&dir);
        assert!(!ok && report.contains("not a regular file"), "{report}");
        let r = smoke(out.path()).unwrap();
        assert_eq!((r.ran, r.redone.len()), (1, 1), "{:?}", r.redone);
        assert!(
            r.redone[0].1.contains("not a regular file"),
            "{:?}",
            r.redone
        );
    };
    std::fs::remove_file(&rec0).unwrap();
    assert!(Command::new("mkfifo")
        .arg(&rec0)
        .status()
        .unwrap()
        .success());
    refused_then_redone();
    assert_eq!(std::fs::read(&rec0).unwrap(), rec_bytes);
    std::fs::remove_file(&traj0).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &traj0).unwrap();
    refused_then_redone();
    assert!(std::fs::symlink_metadata(&traj0).unwrap().is_file());
    assert_eq!(sums(&dir), pinned);
    assert!(silo::verify::verify_tree(&dir).1);

    // A finished folder keeps no ledgers (a fresh clone has none): SHA256SUMS vouches.
    assert!(!dir.join("ledger").exists());
    std::fs::remove_dir_all(dir.join("timings")).unwrap();
    let r = smoke(out.path()).unwrap();
    assert_eq!(r.ran, 0);
    assert_eq!(sums(&dir), pinned);

    // Stray temporary files of a killed run are removed by the next whole run.
    let orphan = dir.join("realisations/.x.json.4242.tmp");
    std::fs::write(&orphan, b"half").unwrap();
    smoke(out.path()).unwrap();
    assert!(!orphan.exists());
}

#[test]
fn a_record_whose_missing_output_does_not_regenerate_fails_the_run() {
    let out = tempfile::tempdir().unwrap();
    let dir = smoke(out.path()).unwrap().dir;
    // As if committed by other code: the record differs, SHA256SUMS agrees with it,
    // and its trajectory is missing. The rerun cannot give those bytes back.
    let rel = "realisations/silo-D5.5-a0-r000.json";
    let text = std::fs::read_to_string(dir.join(rel)).unwrap();
    let forged = text.replacen("\"steps\": ", "\"steps\": 1", 1);
    std::fs::write(dir.join(rel), &forged).unwrap();
    let old = silo::record::bytes_sha256(text.as_bytes());
    let new = silo::record::bytes_sha256(forged.as_bytes());
    let s = sums(&dir).replace(&old, &new);
    std::fs::write(dir.join("SHA256SUMS"), s).unwrap();
    std::fs::remove_file(dir.join("trajectories/silo-D5.5-a0-r000.mcap")).unwrap();
    match smoke(out.path()) {
        Err(RunnerError::NotReproduced(v)) => assert!(v[0].ends_with(rel), "{v:?}"),
        other => panic!("expected NotReproduced, got {other:?}"),
    }
}

/// Issue #38, item 5: the run said "not reproduced" after it had overwritten the record
/// and re-pinned SHA256SUMS, so a second run exited 0. The rerun's record now goes
/// beside the original, which stays with its SHA256SUMS; every later run fails the
/// same way, and verify names the rejected file.
#[test]
fn a_rerun_that_does_not_reproduce_is_written_beside_and_changes_nothing() {
    let out = tempfile::tempdir().unwrap();
    let dir = finished_smoke(out.path());
    let rel = "realisations/silo-D5.5-a0-r000.json";
    let traj = "trajectories/silo-D5.5-a0-r000.mcap";
    let text = std::fs::read_to_string(dir.join(rel)).unwrap();
    let forged = text.replacen("\"steps\": ", "\"steps\": 1", 1);
    std::fs::write(dir.join(rel), &forged).unwrap();
    let old = silo::record::bytes_sha256(text.as_bytes());
    let new = silo::record::bytes_sha256(forged.as_bytes());
    let forged_sums = sums(&dir).replace(&old, &new);
    std::fs::write(dir.join("SHA256SUMS"), &forged_sums).unwrap();
    std::fs::remove_file(dir.join(traj)).unwrap();
    let summary = std::fs::read(dir.join("summary.csv")).unwrap();
    for round in 0..2 {
        let e = match smoke(out.path()) {
            Err(e @ RunnerError::NotReproduced(_)) => e.to_string(),
            other => panic!("round {round}: expected NotReproduced, got {other:?}"),
        };
        let kept = dir.join(rel).display().to_string();
        assert!(
            e.contains(&kept) && e.contains(&format!("{kept}.rejected")),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(dir.join(rel)).unwrap(), forged);
        assert_eq!(
            sums(&dir),
            forged_sums,
            "round {round}: SHA256SUMS re-pinned"
        );
        assert_eq!(std::fs::read(dir.join("summary.csv")).unwrap(), summary);
        assert!(
            !dir.join("ledger").exists(),
            "round {round}: a ledger written"
        );
        let rejected = std::fs::read_to_string(dir.join(format!("{rel}.rejected"))).unwrap();
        assert_eq!(rejected, text, "the rerun's record is the true one");
        assert!(dir.join(format!("{traj}.rejected")).exists());
        assert!(
            !dir.join(traj).exists(),
            "the rerun's trajectory left at its name"
        );
    }
    let (report, ok) = silo::verify::verify_tree(&dir);
    assert!(
        !ok && report.contains(".json.rejected: a rerun's output"),
        "{report}"
    );
}

/// Issue #38, item 6: a record edited and a ledger written to match it: verify failed,
/// then the resume took it as "already done and verified" (it accepted a hash matching
/// either list). Where SHA256SUMS lists a file, only SHA256SUMS vouches for it.
#[test]
fn a_ledger_does_not_outvote_sha256sums() {
    let out = tempfile::tempdir().unwrap();
    let dir = finished_smoke(out.path());
    let pinned = sums(&dir);
    let stem = "silo-D5.5-a0-r000";
    let rel = format!("realisations/{stem}.json");
    let good = std::fs::read(dir.join(&rel)).unwrap();
    let edited = String::from_utf8(good.clone())
        .unwrap()
        .replace("\"finished\"", "\"jammed\"");
    std::fs::write(dir.join(&rel), &edited).unwrap();
    let traj = format!("trajectories/{stem}.mcap");
    let th = silo::record::file_sha256(&dir.join(&traj)).unwrap();
    std::fs::create_dir_all(dir.join("ledger")).unwrap();
    std::fs::write(
        dir.join(format!("ledger/{stem}.sha256")),
        format!(
            "{th}  {traj}\n{}  {rel}\n",
            silo::record::bytes_sha256(edited.as_bytes())
        ),
    )
    .unwrap();
    let (report, ok) = silo::verify::verify_tree(&dir);
    assert!(
        !ok && report.contains(&format!("{rel}: FAILED")),
        "{report}"
    );
    assert!(
        report.contains(&format!("unlisted: ledger/{stem}.sha256")),
        "{report}"
    );
    let r = smoke(out.path()).unwrap();
    assert_eq!((r.ran, r.skipped), (1, 3), "{:?}", r.redone);
    assert!(r.redone[0].1.contains("SHA256SUMS"), "{:?}", r.redone);
    assert_eq!(std::fs::read(dir.join(&rel)).unwrap(), good);
    assert_eq!(sums(&dir), pinned);
    assert!(silo::verify::verify_tree_with(&dir, true).1);
}

#[test]
fn verify_means_complete() {
    let silo = env!("CARGO_BIN_EXE_silo");
    let out = tempfile::tempdir().unwrap();
    let dir = smoke(out.path()).unwrap().dir;
    let verify = |p: &Path| {
        let o = Command::new(silo).arg("verify").arg(p).output().unwrap();
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stdout).to_string(),
        )
    };
    let (ok, text) = verify(out.path());
    assert!(
        ok && text.contains("all 4 planned realisations listed"),
        "{text}"
    );
    let pinned = sums(&dir);

    // Trajectories absent: OK, and said.
    let traj = dir.join("trajectories");
    let kept = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(&traj).unwrap() {
        let e = e.unwrap();
        std::fs::rename(e.path(), kept.path().join(e.file_name())).unwrap();
    }
    let (ok, text) = verify(&dir);
    assert!(
        ok && text.contains("trajectories absent by design"),
        "{text}"
    );

    // A record deleted together with its line: the plan misses it.
    let rec = "realisations/hopper-D5.5-a45-r000.json";
    let without: String = pinned
        .lines()
        .filter(|l| !l.ends_with(rec))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("SHA256SUMS"), &without).unwrap();
    std::fs::remove_file(dir.join(rec)).unwrap();
    let (ok, text) = verify(&dir);
    assert!(!ok && text.contains("not listed in SHA256SUMS"), "{text}");

    // An empty list, an absolute path, a `..`: refused.
    for bad in [
        String::new(),
        format!("{}  /etc/hostname\n", "0".repeat(64)),
        format!("{}  ../x\n", "0".repeat(64)),
    ] {
        std::fs::write(dir.join("SHA256SUMS"), &bad).unwrap();
        let (ok, text) = verify(&dir);
        assert!(!ok, "{bad:?}: {text}");
    }
    // Uppercase hex verifies.
    std::fs::write(
        dir.join("SHA256SUMS"),
        pinned
            .to_uppercase()
            .replace("REALISATIONS", "realisations"),
    )
    .unwrap();
    let up = silo::record::read_sums(&dir);
    assert!(up.is_ok());

    // Two links to `.` do not make the walk run forever.
    std::os::unix::fs::symlink(".", out.path().join("loop1")).unwrap();
    std::os::unix::fs::symlink("..", dir.join("loop2")).unwrap();
    let start = std::time::Instant::now();
    let _ = verify(out.path());
    assert!(start.elapsed().as_secs() < 10);
    let a = silo::analysis::load_runs(out.path());
    assert!(a.is_err() || a.is_ok());
    assert!(start.elapsed().as_secs() < 10);
}

#[test]
fn analyse_reads_only_the_plans_realisations_and_names_the_others() {
    let out = tempfile::tempdir().unwrap();
    let dir = smoke(out.path()).unwrap().dir;
    let stale = dir.join("realisations/silo-D5.5-a30-r000.json");
    std::fs::copy(dir.join("realisations/silo-D5.5-a0-r000.json"), &stale).unwrap();
    let sets = silo::analysis::load_runs(out.path()).unwrap();
    assert_eq!(sets[0].records.len(), 4);
    assert_eq!(sets[0].ignored, vec![stale]);
}

/// A tiny, seeded generator (splitmix64) for the fuzz below.
struct Mix(u64);
impl Mix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn pick<'a>(&mut self, v: &[&'a str]) -> &'a str {
        v[(self.next() % v.len() as u64) as usize]
    }
}

#[test]
fn fuzzed_manifests_give_ok_or_a_clean_error_quickly() {
    let hostile = [
        "NaN",
        "inf",
        "-inf",
        "1e300",
        "-1e300",
        "1e-300",
        "0",
        "-1",
        "0.0",
        "4294967295",
        "18446744073709551615",
        "9223372036854775807",
        "-9223372036854775808",
        "1.5",
        "2",
        "1e6",
        "\"x\"",
        "[]",
        "()",
        "[0, 0]",
        "0.6",
        "1e-12",
    ];
    let mut bases = vec![];
    for f in std::fs::read_dir("experiments").unwrap() {
        bases.push(std::fs::read_to_string(f.unwrap().path()).unwrap());
    }
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("fuzz.ron");
    let mut rng = Mix(20261215);
    let start = std::time::Instant::now();
    let mut refused = 0;
    let cases = 400;
    for case in 0..cases {
        let base = &bases[case % bases.len()];
        // Replace 1-3 numeric literals with hostile values, sometimes drop or double a line.
        let mut text = base.clone();
        for _ in 0..1 + rng.next() % 3 {
            let nums: Vec<(usize, usize)> = {
                let b = text.as_bytes();
                let mut v = vec![];
                let mut i = 0;
                while i < b.len() {
                    if b[i].is_ascii_digit() && (i == 0 || !b[i - 1].is_ascii_alphanumeric()) {
                        let s = i;
                        while i < b.len()
                            && (b[i].is_ascii_alphanumeric() || b[i] == b'.' || b[i] == b'-')
                        {
                            i += 1;
                        }
                        v.push((s, i));
                    }
                    i += 1;
                }
                v
            };
            if nums.is_empty() {
                break;
            }
            let (s, e) = nums[(rng.next() % nums.len() as u64) as usize];
            text.replace_range(s..e, rng.pick(&hostile));
        }
        if rng.next().is_multiple_of(4) {
            let lines: Vec<&str> = text.lines().collect();
            let k = (rng.next() % lines.len() as u64) as usize;
            let mut v: Vec<&str> = lines.clone();
            if rng.next().is_multiple_of(2) {
                v.remove(k);
            } else {
                v.insert(k, lines[k]);
            }
            text = v.join("\n");
        }
        std::fs::write(&path, &text).unwrap();
        let t0 = std::time::Instant::now();
        let result = std::panic::catch_unwind(|| {
            load(&path).map(|l| {
                for tier in l.manifest.tiers.keys() {
                    let plan = l.plan(tier).expect("validated tiers plan");
                    assert!(!plan.realisations.is_empty());
                    for s in &plan.realisations {
                        let cost = silo::manifest::estimated_grain_steps(&s.protocol, &s.material);
                        assert!(cost <= silo::manifest::MAX_GRAIN_STEPS, "{cost}");
                    }
                }
            })
        });
        let r = result.unwrap_or_else(|_| panic!("case {case} panicked:\n{text}"));
        if let Err(e) = r {
            refused += 1;
            assert!(
                e.to_string().starts_with(&path.display().to_string()),
                "{e}"
            );
        }
        assert!(
            t0.elapsed().as_secs() < 2,
            "case {case} took {:?}",
            t0.elapsed()
        );
    }
    assert!(
        refused > cases / 4,
        "the fuzz hardly touched the validation: {refused}"
    );
    assert!(start.elapsed().as_secs() < 120);
}

#[test]
fn an_unfinished_folder_verifies_against_its_ledgers_and_says_so() {
    let silo = env!("CARGO_BIN_EXE_silo");
    let out = tempfile::tempdir().unwrap();
    let loaded = load(Path::new(FIG3)).unwrap();
    let opts = RunOptions {
        tier: "smoke".into(),
        out: out.path().to_path_buf(),
        jobs: 1,
        only: Some(0..2),
        progress: false,
    };
    let dir = run(&loaded, &opts).unwrap().dir;
    assert!(!dir.join("SHA256SUMS").exists());
    let verify = || {
        let o = Command::new(silo)
            .arg("verify")
            .arg(out.path())
            .output()
            .unwrap();
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stdout).to_string(),
        )
    };
    let (ok, text) = verify();
    assert!(
        ok && text.contains("UNFINISHED") && text.contains("4 files OK"),
        "{text}"
    );
    // Committed without timings (they are not): the ledgers alone let a resume go on.
    std::fs::remove_dir_all(dir.join("timings")).unwrap();
    let resumed = run(&loaded, &opts).unwrap();
    assert_eq!(resumed.ran, 0);
    // A damaged record fails, and so does one no ledger vouches for.
    let rec = dir.join("realisations/silo-D5.5-a0-r000.json");
    let good = std::fs::read(&rec).unwrap();
    std::fs::write(&rec, b"{}").unwrap();
    let (ok, text) = verify();
    assert!(!ok && text.contains("differs from its ledger"), "{text}");
    std::fs::write(&rec, &good).unwrap();
    std::fs::remove_file(dir.join("ledger/silo-D5.5-a0-r000.sha256")).unwrap();
    let (ok, text) = verify();
    assert!(!ok && text.contains("no ledger vouches"), "{text}");
}

/// Issue #38, item 1: a `.lock` linked to a file elsewhere had its target overwritten
/// with the run's pid. A link at the lock's name, at a folder's name below `--out` or
/// at a temporary file's name is now refused or removed, and its target never written.
#[test]
fn links_in_a_run_folder_are_never_written_through() {
    let d = tempfile::tempdir().unwrap();
    let decoy = d.path().join("decoy");
    std::fs::write(&decoy, "keep\n").unwrap();
    let keep = || assert_eq!(std::fs::read_to_string(&decoy).unwrap(), "keep\n");

    // The issue's case, from the command line, into a finished folder.
    let out = d.path().join("D");
    let dir = finished_smoke(&out);
    std::os::unix::fs::symlink(&decoy, dir.join(".lock")).unwrap();
    let (code, text) = silo_within(
        &[
            os("run"),
            os(FIG3),
            os("--tier"),
            os("smoke"),
            os("--out"),
            out.as_os_str(),
        ],
        60,
    );
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains(".lock: a symbolic link where silo keeps its lock"),
        "{text}"
    );
    keep();

    // A folder below --out that is a link: refused, and nothing lands where it points.
    let elsewhere = tempfile::tempdir().unwrap();
    for (root, link) in [("o1", "fig3_discharge"), ("o2", "fig3_discharge/smoke")] {
        let root = d.path().join(root);
        let at = root.join(link);
        std::fs::create_dir_all(at.parent().unwrap()).unwrap();
        std::os::unix::fs::symlink(elsewhere.path(), &at).unwrap();
        let e = smoke(&root).unwrap_err().to_string();
        assert!(
            e.contains("a symbolic link where silo expects a folder"),
            "{e}"
        );
    }
    let o3 = d.path().join("o3");
    let tier = o3.join("fig3_discharge/smoke");
    std::fs::create_dir_all(&tier).unwrap();
    std::os::unix::fs::symlink(elsewhere.path(), tier.join("realisations")).unwrap();
    let e = smoke(&o3).unwrap_err().to_string();
    assert!(e.contains("realisations: a symbolic link"), "{e}");
    assert_eq!(std::fs::read_dir(elsewhere.path()).unwrap().count(), 0);

    // Links planted at the temporary names this very process will write (a shard's
    // run, which removes no orphans): removed, never followed.
    let o4 = d.path().join("o4");
    let tier = o4.join("fig3_discharge/smoke");
    let stem = "silo-D5.5-a0-r000";
    let pid = std::process::id();
    for (sub, name) in [
        ("realisations", format!("{stem}.json")),
        ("trajectories", format!("{stem}.mcap")),
        ("ledger", format!("{stem}.sha256")),
        ("timings", format!("{stem}.json")),
    ] {
        std::fs::create_dir_all(tier.join(sub)).unwrap();
        let tmp = tier.join(sub).join(format!(".{name}.{pid}.tmp"));
        std::os::unix::fs::symlink(&decoy, tmp).unwrap();
    }
    let loaded = load(Path::new(FIG3)).unwrap();
    let opts = RunOptions {
        tier: "smoke".into(),
        out: o4.clone(),
        jobs: 1,
        only: Some(0..1),
        progress: false,
    };
    assert_eq!(run(&loaded, &opts).unwrap().ran, 1);
    keep();
    let rec = tier.join(format!("realisations/{stem}.json"));
    assert!(std::fs::symlink_metadata(&rec).unwrap().is_file());
}

/// Issue #38, item 2: with `manifest.ron` replaced by a named pipe, `verify`,
/// `analyse` and `export vtk` blocked for ever in the manifest's open. Each now refuses
/// it at once.
#[test]
fn a_pipe_in_a_run_folder_is_refused_without_waiting() {
    let out = tempfile::tempdir().unwrap();
    let dir = finished_smoke(out.path());
    let manifest = dir.join("manifest.ron");
    std::fs::remove_file(&manifest).unwrap();
    assert!(Command::new("mkfifo")
        .arg(&manifest)
        .status()
        .unwrap()
        .success());
    let vtk = out.path().join("vtk");
    for args in [
        vec![os("verify"), dir.as_os_str()],
        vec![os("analyse"), out.path().as_os_str()],
        vec![
            os("export"),
            os("vtk"),
            dir.as_os_str(),
            os("silo-D5.5-a0-r000"),
            os("--out"),
            vtk.as_os_str(),
        ],
    ] {
        let (code, text) = silo_within(&args, 30);
        assert_eq!(code, Some(1), "{args:?}: {text}");
        assert!(
            text.contains("a named pipe, not a regular file"),
            "{args:?}: {text}"
        );
    }
    // A named manifest is the user's: a pipe given on the command line is read.
    let loaded = silo::manifest::load_from_folder(&manifest);
    assert!(loaded.is_err());
}

/// Issue #38, item 3: `campaign slurm` panicked (exit 101) on a non-UTF-8 `--out` or
/// manifest path, after making the folder. Every subcommand, given such paths, ends
/// with a message and no panic.
#[test]
fn paths_that_are_not_utf8_give_a_message_not_a_panic() {
    use std::os::unix::ffi::OsStrExt;
    let d = tempfile::tempdir().unwrap();
    let odd = d.path().join(std::ffi::OsStr::from_bytes(b"odd-\xff\xfe"));
    let odd_manifest = d.path().join(std::ffi::OsStr::from_bytes(b"m-\xff.ron"));
    std::fs::copy(FIG3, &odd_manifest).unwrap();
    let o = odd.as_os_str();
    let m = odd_manifest.as_os_str();
    let smoke_args = [os("--tier"), os("smoke")];
    let cases: Vec<(Vec<&std::ffi::OsStr>, &str)> = vec![
        (
            vec![
                os("campaign"),
                os("slurm"),
                os(FIG3),
                smoke_args[0],
                smoke_args[1],
                os("--out"),
                o,
            ],
            "not valid UTF-8",
        ),
        (
            vec![
                os("campaign"),
                os("slurm"),
                m,
                smoke_args[0],
                smoke_args[1],
                os("--out"),
                d.path().as_os_str(),
            ],
            "not valid UTF-8",
        ),
        (vec![os("campaign"), os("status"), o], "odd-"),
        (vec![os("run"), o], "odd-"),
        (
            vec![
                os("run"),
                m,
                smoke_args[0],
                smoke_args[1],
                os("--only"),
                os("0..0"),
                os("--out"),
                o,
            ],
            "SHA256SUMS not written",
        ),
        (vec![os("verify"), o], "no SHA256SUMS found"),
        (vec![os("analyse"), o], "odd-"),
        (
            vec![os("export"), os("vtk"), o, os("x"), os("--out"), o],
            "odd-",
        ),
        (vec![os("peer-data"), o, o], "odd-"),
        (vec![os("peer-run"), o], "odd-"),
        (vec![os("scaling"), os("--fixture"), o], "odd-"),
        (
            vec![os("fixture"), os("--flowing-from"), o, os("--out"), o],
            "odd-",
        ),
    ];
    for (args, says) in cases {
        let (code, text) = silo_within(&args, 60);
        assert!(matches!(code, Some(0..=2)), "{args:?}: {code:?} {text}");
        assert!(!text.contains("panicked"), "{args:?}: {text}");
        assert!(text.contains(says), "{args:?}: {text}");
    }
    // The refused campaign made no folder.
    assert!(!odd.join("fig3_discharge/smoke/slurm").exists());
}

/// Issue #38, item 4: `silo verify` passed (a) beside a tier folder that had lost its
/// SHA256SUMS and records, (b) with run.json deleted, which skipped the completeness
/// check, (c) with a SHA256SUMS that listed only the trajectories. It also passed over
/// unlisted files (item 7), links to copies outside the folder included.
#[test]
fn verify_notices_what_is_lost_and_names_what_is_unlisted() {
    let root = tempfile::tempdir().unwrap();
    let verify = |p: &Path, strict: bool| silo::verify::verify_tree_with(p, strict);
    let a = finished_smoke(&root.path().join("a"));
    let b = finished_smoke(&root.path().join("b"));
    assert!(verify(root.path(), true).1);
    // (a) One of two tier folders loses its SHA256SUMS and records.
    std::fs::remove_file(b.join("SHA256SUMS")).unwrap();
    std::fs::remove_dir_all(b.join("realisations")).unwrap();
    let (text, ok) = verify(root.path(), false);
    assert!(
        !ok && text.contains("no SHA256SUMS and no ledger/: nothing vouches"),
        "{text}"
    );
    assert!(text.contains(&b.display().to_string()), "{text}");

    // (b) run.json deleted with its line, then a record with its line.
    let pinned = sums(&a);
    let drop_lines = |text: &str, ends: &[&str]| -> String {
        text.lines()
            .filter(|l| !ends.iter().any(|e| l.ends_with(e)))
            .map(|l| format!("{l}\n"))
            .collect()
    };
    let rec = "realisations/hopper-D5.5-a45-r000.json";
    std::fs::remove_file(a.join("run.json")).unwrap();
    std::fs::write(a.join("SHA256SUMS"), drop_lines(&pinned, &["run.json"])).unwrap();
    let (text, ok) = verify(&a, false);
    assert!(!ok && text.contains("run.json: not listed"), "{text}");
    std::fs::remove_file(a.join(rec)).unwrap();
    std::fs::write(
        a.join("SHA256SUMS"),
        drop_lines(&pinned, &["run.json", rec]),
    )
    .unwrap();
    let (text, ok) = verify(&a, false);
    assert!(
        !ok && text.contains(&format!("{rec}: planned realisation #")),
        "{text}"
    );

    // (c) Only the trajectories' lines left, everything else deleted.
    let only_mcap: String = pinned
        .lines()
        .filter(|l| l.ends_with(".mcap"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(only_mcap.lines().count(), 4);
    for f in ["manifest.ron", "summary.csv"] {
        std::fs::remove_file(a.join(f)).unwrap();
    }
    std::fs::remove_dir_all(a.join("realisations")).unwrap();
    std::fs::remove_dir_all(a.join("trajectories")).unwrap();
    std::fs::write(a.join("SHA256SUMS"), only_mcap).unwrap();
    let (text, ok) = verify(&a, false);
    assert!(!ok && text.contains("SHA256SUMS lists no record"), "{text}");

    // Unlisted files are named, and fail under --strict; a link that leaves the folder
    // fails either way.
    let c = finished_smoke(&root.path().join("c"));
    std::fs::write(c.join("junk.txt"), b"x").unwrap();
    let extra = c.join("realisations/silo-D5.5-a30-r000.json");
    std::fs::copy(c.join("realisations/silo-D5.5-a0-r000.json"), &extra).unwrap();
    let (text, ok) = verify(&c, false);
    assert!(ok, "{text}");
    assert!(text.contains("unlisted: junk.txt"), "{text}");
    assert!(
        text.contains("unlisted: realisations/silo-D5.5-a30-r000.json"),
        "{text}"
    );
    let (text, ok) = verify(&c, true);
    assert!(
        !ok && text.contains("junk.txt: listed in no SHA256SUMS"),
        "{text}"
    );
    std::fs::remove_file(&extra).unwrap();
    std::fs::remove_file(c.join("junk.txt")).unwrap();
    let copy = root.path().join("copy.json");
    let r0 = c.join("realisations/silo-D5.5-a0-r000.json");
    std::fs::copy(&r0, &copy).unwrap();
    std::fs::remove_file(&r0).unwrap();
    std::os::unix::fs::symlink(&copy, &r0).unwrap();
    let (text, ok) = verify(&c, false);
    assert!(
        !ok && text.contains("a symbolic link, not a regular file"),
        "{text}"
    );
    assert!(text.contains("leaves the folder"), "{text}");
}

/// Issue #38, item 7: the lower cases, each with a clear message or a repair.
#[test]
fn the_lower_cases_are_refused_clearly_or_repaired() {
    let out = tempfile::tempdir().unwrap();
    let dir = finished_smoke(out.path());
    let rec = dir.join("realisations/silo-D5.5-a0-r000.json");
    let good = std::fs::read(&rec).unwrap();

    // A no-op resume writes nothing: no ledger/ made, no file replaced (so it works on
    // a read-only mount).
    let inodes = |d: &Path| -> Vec<(PathBuf, u64)> {
        let mut v = vec![];
        for sub in ["", "realisations", "trajectories"] {
            for e in std::fs::read_dir(d.join(sub)).unwrap() {
                let e = e.unwrap();
                if e.file_type().unwrap().is_file() && e.file_name() != ".lock" {
                    let m = e.metadata().unwrap();
                    v.push((e.path(), std::os::unix::fs::MetadataExt::ino(&m)));
                }
            }
        }
        v.sort();
        v
    };
    let before = inodes(&dir);
    let r = smoke(out.path()).unwrap();
    assert_eq!(r.ran, 0);
    assert!(!dir.join("ledger").exists(), "a no-op resume made ledger/");
    assert_eq!(inodes(&dir), before, "a no-op resume rewrote a file");

    // A record replaced by a folder: a clear refusal, nothing left behind.
    std::fs::remove_file(&rec).unwrap();
    std::fs::create_dir(&rec).unwrap();
    let e = smoke(out.path()).unwrap_err().to_string();
    assert!(e.contains("a folder where silo writes a file"), "{e}");
    assert!(!dir.join("ledger").exists());
    let tmp = std::fs::read_dir(dir.join("realisations"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .ends_with(".tmp")
        })
        .count();
    assert_eq!(tmp, 0, "a temporary file left");
    std::fs::remove_dir(&rec).unwrap();
    std::fs::write(&rec, &good).unwrap();

    // The Slurm finish step (`--only 0..0`), with no shard running, removes what a
    // killed shard left.
    let orphan = dir.join("realisations/.x.json.4242.tmp");
    std::fs::write(&orphan, b"half").unwrap();
    let loaded = load(Path::new(FIG3)).unwrap();
    let finish = RunOptions {
        tier: "smoke".into(),
        out: out.path().to_path_buf(),
        jobs: 1,
        only: Some(0..0),
        progress: false,
    };
    run(&loaded, &finish).unwrap();
    assert!(!orphan.exists());

    // `.lock` deleted under a running run: a second run is still refused.
    let held = silo::record::lock_folder(&dir, true).unwrap();
    std::fs::remove_file(dir.join(".lock")).unwrap();
    match smoke(out.path()) {
        Err(RunnerError::Lock(e)) => assert!(e.contains("another silo run"), "{e}"),
        other => panic!("expected a lock refusal, got {other:?}"),
    }
    drop(held);

    // `peer-run --parts 2048` is a refusal like the others: exit status 2.
    let (code, text) = silo_within(
        &[
            os("peer-run"),
            os("benches/fixtures/silo_5k_flowing.bin"),
            os("--parts"),
            os("2048"),
        ],
        60,
    );
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("silo peer-run:"), "{text}");

    // 1e300 in an error is 1e300, not 301 digits.
    let huge = d_manifest("grain_diameter: 1e-3", "grain_diameter: 1e300");
    let e = load(&huge.1).unwrap_err().to_string();
    assert!(e.contains("grain_diameter = 1e300 is out of range"), "{e}");

    // `campaign slurm --time 0` is Slurm's "no limit": not warned as too short.
    let d = tempfile::tempdir().unwrap();
    let opts = silo::campaign::SlurmOptions {
        tier: "paper".into(),
        out: d.path().to_path_buf(),
        tasks: 4,
        partition: None,
        time: "0".into(),
        extra: vec![],
    };
    let s = silo::campaign::write_slurm(&loaded, &opts, Path::new("/bin/silo")).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
}

/// A manifest like fig3's with `from` replaced by `to`, in a folder of its own.
fn d_manifest(from: &str, to: &str) -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "m.ron", &fig3_with(from, to));
    (d, p)
}

/// `campaign status` walked its folder following links (a loop ran it for ever) and
/// read the manifest that `campaign.json` names with a blocking open (a pipe hung it).
/// A link to the manifest is followed; a pipe is refused at once.
#[test]
fn campaign_status_ends_on_a_link_loop_and_refuses_a_piped_manifest() {
    let d = tempfile::tempdir().unwrap();
    let real = d.path().join("real.ron");
    std::fs::copy(FIG3, &real).unwrap();
    let named = d.path().join("named.ron");
    std::os::unix::fs::symlink(&real, &named).unwrap();
    let out = d.path().join("out");
    let loaded = load(&named).unwrap();
    let opts = silo::campaign::SlurmOptions {
        tier: "smoke".into(),
        out: out.clone(),
        tasks: 2,
        partition: None,
        time: "1:00:00".into(),
        extra: vec![],
    };
    silo::campaign::write_slurm(&loaded, &opts, Path::new("/bin/silo")).unwrap();
    // Two links to `.`: followed, the walk has 2^40 paths.
    std::os::unix::fs::symlink(".", out.join("loop1")).unwrap();
    std::os::unix::fs::symlink(".", out.join("loop2")).unwrap();
    let (code, text) = silo_within(&[os("campaign"), os("status"), out.as_os_str()], 30);
    assert_eq!(code, Some(0), "{text}");
    assert_eq!(text.matches("0 of 4 done").count(), 1, "{text}");
    std::fs::remove_file(&real).unwrap();
    assert!(Command::new("mkfifo")
        .arg(&real)
        .status()
        .unwrap()
        .success());
    let (code, text) = silo_within(&[os("campaign"), os("status"), out.as_os_str()], 30);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("a named pipe, not a regular file"), "{text}");
}
