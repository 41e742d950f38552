//! The Python path (issue #19): every record of the smoke tiers validates against
//! `schemas/realisation.schema.json` and loads with `python/silo_records.py` (pandas);
//! a damaged record fails; every message of the smoke tier's MCAP trajectories validates
//! against Foxglove's official JSON schemas (`python/check_mcap.py`, which fetches the npm
//! package @foxglove/schemas once and checks its registry checksum) or, for silo's own
//! channels, against the schema the file carries. The test installs its Python
//! dependencies (jsonschema, pandas, mcap) into a virtual environment under `target/`
//! the first time.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn python() -> PathBuf {
    common::python_venv("python-tests", &["jsonschema", "pandas", "mcap"])
}

/// Runs the smoke tier of each named manifest into `out`.
fn smoke(out: &Path, names: &[&str]) {
    tiers(
        out,
        &names.iter().map(|&n| (n, "smoke")).collect::<Vec<_>>(),
    );
}

/// Runs each (manifest, tier) into `out`.
fn tiers(out: &Path, runs: &[(&str, &str)]) {
    for &(name, tier) in runs {
        let loaded =
            silo::manifest::load(&Path::new("experiments").join(format!("{name}.ron"))).unwrap();
        let opts = silo::runner::RunOptions {
            tier: tier.into(),
            out: out.to_path_buf(),
            jobs: 2,
            only: None,
            progress: false,
        };
        silo::runner::run(&loaded, &opts).unwrap();
    }
}

#[test]
fn records_validate_against_the_schema_and_load_in_pandas() {
    let out = tempfile::tempdir().unwrap();
    tiers(
        out.path(),
        &[
            ("fig3_discharge", "smoke"),
            ("fig6_8_profiles", "smoke"),
            ("speed_accuracy", "smoke"),
            ("clogging", "smoke"),
            ("clogging", "smoke-exits"),
        ],
    );
    let py = python();
    let check = |dir: &Path| {
        Command::new(&py)
            .arg("python/check_records.py")
            .arg(dir)
            .output()
            .unwrap()
    };
    let o = check(out.path());
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains(" passed, 0 failed"), "{text}");
    // A record with an outcome the schema does not know fails.
    let rec = out
        .path()
        .join("fig3_discharge/smoke/realisations/silo-D5.5-a0-r000.json");
    let bad = std::fs::read_to_string(&rec)
        .unwrap()
        .replacen("\"finished\"", "\"maybe\"", 1)
        .replacen("\"jammed\"", "\"maybe\"", 1);
    std::fs::write(&rec, bad).unwrap();
    let o = check(out.path());
    assert!(
        !o.status.success(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

#[test]
fn mcap_messages_validate_against_foxglove_official_schemas() {
    let out = tempfile::tempdir().unwrap();
    smoke(out.path(), &["fig3_discharge"]);
    let dir = out.path().join("fig3_discharge/smoke/trajectories");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 4, "one trajectory per system");
    let py = python();
    let cache = Path::new(env!("CARGO_TARGET_TMPDIR")).join("foxglove-schemas");
    let o = Command::new(&py)
        .arg("python/check_mcap.py")
        .arg(&cache)
        .args(&files)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for line in [
        "/grains: foxglove.SceneUpdate",
        "/walls: foxglove.SceneUpdate",
        "/grains/state: silo.Grains",
        "/remaining: silo.Remaining",
    ] {
        assert!(text.contains(line), "{line} missing: {text}");
    }
    assert!(text.contains(" messages valid, 0 failed"), "{text}");
}
