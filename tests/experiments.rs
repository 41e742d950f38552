//! The experiments' smoke tiers end to end: byte-identical outputs across runs, job
//! counts, shards and interruptions; MCAP files read back; key numbers pinned in
//! `snapshots/`.

use silo::manifest::load;
use silo::record::Record;
use silo::runner::{run, RunOptions};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const MANIFESTS: [&str; 7] = [
    "fig3_discharge",
    "fig4_5_rates",
    "fig6_8_profiles",
    "scale",
    "dk_curve",
    "clogging",
    "model_check",
];

fn manifest(name: &str) -> PathBuf {
    Path::new("experiments").join(format!("{name}.ron"))
}

fn smoke(
    name: &str,
    out: &Path,
    jobs: usize,
    only: Option<std::ops::Range<usize>>,
) -> silo::runner::RunResult {
    let loaded = load(&manifest(name)).unwrap();
    let opts = RunOptions {
        tier: "smoke".into(),
        out: out.to_path_buf(),
        jobs,
        only,
        progress: false,
    };
    run(&loaded, &opts).unwrap()
}

/// Each manifest's smoke tier, run once in this process (`--jobs 2`) for every test that
/// only reads it; a test that changes a folder works on its own copy ([`copy_smoke`]).
/// The folders live in cargo's scratch space for tests (`target/tmp`) and are cleared on
/// first use, so nothing is kept from an earlier build.
fn shared_smoke(name: &str) -> &'static Path {
    static DIRS: [OnceLock<PathBuf>; MANIFESTS.len()] =
        [const { OnceLock::new() }; MANIFESTS.len()];
    let k = MANIFESTS.iter().position(|m| *m == name).unwrap();
    DIRS[k].get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join("experiments-shared")
            .join(name);
        if out.exists() {
            std::fs::remove_dir_all(&out).unwrap();
        }
        let r = smoke(name, &out, 2, None);
        assert!(r.finalised && r.failed.is_empty(), "{name}: {r:?}");
        r.dir
    })
}

/// A copy of a shared smoke folder at `runs/<name>/smoke` under `out`, the layout
/// `silo analyse` reads.
fn copy_smoke(name: &str, out: &Path) -> PathBuf {
    fn copy_dir(from: &Path, to: &Path) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                copy_dir(&e.path(), &to.join(e.file_name()));
            } else {
                std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
            }
        }
    }
    let to = out.join("runs").join(name).join("smoke");
    copy_dir(shared_smoke(name), &to);
    to
}

fn sums(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("SHA256SUMS")).unwrap()
}

fn records(dir: &Path) -> Vec<Record> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir.join("realisations"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    let mut recs: Vec<Record> = paths
        .iter()
        .map(|p| serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap())
        .collect();
    recs.sort_by_key(|r| {
        (
            r.container as u8,
            r.outlet_d.to_bits(),
            r.angle_deg.to_bits(),
            r.replica,
        )
    });
    recs
}

#[test]
fn smoke_tiers_are_byte_identical_across_runs_and_job_counts_and_pinned() {
    for name in MANIFESTS {
        let a = shared_smoke(name);
        let b = tempfile::tempdir().unwrap();
        let rb = smoke(name, b.path(), 1, None);
        assert!(rb.finalised && rb.failed.is_empty());
        let (sa, sb) = (sums(a), sums(&rb.dir));
        assert_eq!(sa, sb, "{name}: --jobs 2 and --jobs 1 differ");
        // A second run over a finished folder runs nothing and changes nothing.
        let again = smoke(name, b.path(), 2, None);
        assert_eq!(again.ran, 0);
        assert_eq!(sums(&again.dir), sa);
        // `silo verify`'s check passes.
        let (bad, n) = silo::record::verify_sums(a).unwrap();
        assert!(bad.is_empty() && n > 3, "{bad:?}");

        let mut key = String::new();
        for r in records(a) {
            key.push_str(&format!(
                "{:?} D={} a={} r={} seed={}: {} after {} steps, {} left, settled {:?} s, W = {:?} m^3/s\n",
                r.container,
                r.outlet_d,
                r.angle_deg,
                r.replica,
                r.seed,
                r.outcome,
                r.steps,
                r.remaining.last().unwrap().1,
                r.settling.map(|s| s.time),
                r.rate.map(|f| f.rate),
            ));
        }
        insta::with_settings!({snapshot_path => "../snapshots", prepend_module_to_snapshot => false}, {
            insta::assert_snapshot!(format!("{name}__smoke__SHA256SUMS"), sa);
            insta::assert_snapshot!(format!("{name}__smoke__key_numbers"), key);
        });
    }
}

#[test]
fn fig3_smoke_drains_at_a_positive_rate_with_falling_counts() {
    for rec in records(shared_smoke("fig3_discharge")) {
        assert_eq!(
            rec.outcome,
            silo::protocol::Outcome::Finished,
            "{}",
            rec.spec_sha256
        );
        let rate = rec.rate.expect("finished realisations have a rate");
        assert!(rate.rate > 0.0 && rate.points >= 3, "{rate:?}");
        assert!(
            rec.remaining
                .windows(2)
                .all(|w| w[1].1 <= w[0].1 && w[1].0 > w[0].0),
            "N(t) must not rise"
        );
        assert!(rec.remaining[0].1 > rec.remaining.last().unwrap().1);
        let s = rec.settling.unwrap();
        assert!(s.time > 0.0 && s.kinetic_energy >= 0.0 && s.max_speed >= 0.0);
    }
}

#[test]
fn disjoint_shards_merged_give_the_same_sums_as_one_run() {
    let name = "fig3_discharge";
    let whole = shared_smoke(name);
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let ra = smoke(name, a.path(), 1, Some(0..1));
    assert!(!ra.finalised && ra.missing == vec![1, 2, 3]);
    assert!(
        !ra.dir.join("SHA256SUMS").exists(),
        "no sums before every realisation is done"
    );
    let rb = smoke(name, b.path(), 2, Some(1..4));
    // Merge b into a, then let the runner finish the folder: it has nothing to run.
    // The ledgers come along: they are what vouches for unfinished folders' records.
    for sub in ["realisations", "trajectories", "timings", "ledger"] {
        for e in std::fs::read_dir(rb.dir.join(sub)).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), ra.dir.join(sub).join(e.file_name())).unwrap();
        }
    }
    // Issue #40 item 7: a successful run left its `.lock` behind. A shard leaves it
    // (shards beside it may hold it); a whole-tier run that ends well removes it.
    let lock = |dir: &Path| std::fs::symlink_metadata(dir.join(".lock")).is_ok();
    assert!(lock(&ra.dir), "a shard removed the lock the shards share");
    let merged = smoke(name, a.path(), 1, None);
    assert_eq!(merged.ran, 0);
    assert_eq!(sums(&merged.dir), sums(whole));
    assert!(
        !lock(&merged.dir) && !lock(whole),
        "a finished run left its .lock"
    );
}

#[test]
fn a_run_killed_midway_resumes_to_the_same_sums() {
    let name = "fig3_discharge";
    let whole = shared_smoke(name);
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join(name).join("smoke");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_silo"))
        .args([
            "run",
            "experiments/fig3_discharge.ron",
            "--tier",
            "smoke",
            "--jobs",
            "1",
            "--out",
        ])
        .arg(out.path())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill it with SIGKILL once the first realisation is recorded, mid-way through the
    // second one.
    let start = std::time::Instant::now();
    loop {
        let done = std::fs::read_dir(dir.join("realisations")).map_or(0, |d| d.count());
        if done >= 1 {
            std::thread::sleep(std::time::Duration::from_millis(700));
            break;
        }
        assert!(start.elapsed().as_secs() < 120, "no realisation finished");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done_before = records(&dir).len();
    assert!(
        (1..4).contains(&done_before),
        "killed too late: {done_before} done"
    );
    assert!(!dir.join("SHA256SUMS").exists());
    let resumed = smoke(name, out.path(), 2, None);
    assert_eq!(
        resumed.skipped, done_before,
        "finished work must not be redone"
    );
    assert_eq!(resumed.ran, 4 - done_before);
    assert_eq!(sums(&resumed.dir), sums(whole));
}

#[test]
fn mcap_trajectory_reads_back_with_its_schema_channels_and_frames() {
    let dir = shared_smoke("fig3_discharge");
    let rec = records(dir).into_iter().next().unwrap();
    let path = dir.join(
        rec.trajectory
            .as_ref()
            .expect("smoke writes one MCAP per system"),
    );
    let bytes = std::fs::read(&path).unwrap();
    let mut topics = std::collections::BTreeMap::<String, u32>::new();
    let mut first_grains: Option<serde_json::Value> = None;
    let mut first_state: Option<serde_json::Value> = None;
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let schema = msg.channel.schema.as_ref().unwrap();
        assert_eq!(msg.channel.message_encoding, "json");
        assert_eq!(schema.encoding, "jsonschema");
        match msg.channel.topic.as_str() {
            "/grains" | "/walls" => assert_eq!(schema.name, "foxglove.SceneUpdate"),
            "/remaining" => assert_eq!(schema.name, "silo.Remaining"),
            "/grains/state" => {
                assert_eq!(schema.name, "silo.Grains");
                assert_eq!(schema.data.as_ref(), silo::record::STATE_SCHEMA.as_bytes());
            }
            t => panic!("unexpected topic {t}"),
        }
        if msg.channel.topic == "/grains" && first_grains.is_none() {
            first_grains = Some(serde_json::from_slice(&msg.data).unwrap());
        }
        if msg.channel.topic == "/grains/state" && first_state.is_none() {
            first_state = Some(serde_json::from_slice(&msg.data).unwrap());
        }
        *topics.entry(msg.channel.topic.clone()).or_default() += 1;
    }
    assert_eq!(topics["/walls"], 1);
    assert_eq!(topics["/grains"], rec.frames);
    assert_eq!(topics["/remaining"], rec.frames);
    assert_eq!(topics["/grains/state"], rec.frames);
    assert_eq!(rec.frames, 20);
    let scene = first_grains.unwrap();
    let spheres = scene["entities"][0]["spheres"].as_array().unwrap();
    assert_eq!(spheres.len(), 150, "every grain is a sphere at t = 0");
    assert!(spheres[0]["pose"]["position"]["z"].is_number());
    assert!(spheres[0]["color"]["r"].is_number());
    // The state columns: one entry per grain, ids 0..150 once each, in the spheres'
    // order (id order), at the same positions.
    let state = first_state.unwrap();
    let ids: Vec<u64> = state["id"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(ids, (0..150).collect::<Vec<u64>>());
    for col in ["x", "y", "z", "vx", "vy", "vz"] {
        assert_eq!(state[col].as_array().unwrap().len(), 150, "{col}");
    }
    for (k, s) in spheres.iter().enumerate() {
        assert_eq!(state["z"][k], s["pose"]["position"]["z"], "grain {k}");
        assert_eq!(state["x"][k], s["pose"]["position"]["x"], "grain {k}");
    }
    assert_eq!(state["t"].as_f64(), Some(0.0));
    // The header names the library, fixed so that the bytes are stable.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.channels.len(), 4);
    // The metadata record says which realisation the file is.
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "silo.realisation");
    let m = &meta.metadata;
    assert_eq!(m["experiment"], "fig3_discharge");
    assert_eq!(m["tier"], "smoke");
    assert_eq!(m["seed"], rec.seed.to_string());
    assert_eq!(m["spec_sha256"], rec.spec_sha256);
    assert_eq!(m["replica"], "0");
    assert_eq!(m["silo_version"], silo::ENGINE_VERSION);
    assert!(m["system"].starts_with("silo D = 5.5 d"), "{}", m["system"]);
    assert!(bytes.windows(12).any(|w| w == b"silo-mcap-v1"));
}

/// Issue #35: the full tier was finished at 4 replicas, then its manifest raised them to
/// 6. A run under the new manifest reopens the finished folder (it must not go on
/// claiming the old plan is complete), keeps every old record without rerunning it, and
/// ends with the very bytes one run of the new plan gives.
#[test]
fn a_finished_folder_whose_manifest_plans_more_reopens_and_ends_as_one_run() {
    let name = "fig3_discharge";
    let text = std::fs::read_to_string(manifest(name)).unwrap();
    let one = "\"smoke\": (\n            description: \"seconds: a tiny scene for the tests\",\n            realisations: 1,";
    assert!(text.contains(one), "the smoke tier moved");
    let edited = tempfile::tempdir().unwrap();
    let path = edited.path().join("fig3_discharge.ron");
    let two = one.replace("realisations: 1", "realisations: 2");
    std::fs::write(&path, text.replacen(one, &two, 1)).unwrap();
    let loaded = load(&path).unwrap();
    let run_two = |out: &Path, only| {
        let opts = RunOptions {
            tier: "smoke".into(),
            out: out.to_path_buf(),
            jobs: 2,
            only,
            progress: false,
        };
        run(&loaded, &opts).unwrap()
    };
    let out = tempfile::tempdir().unwrap();
    let dir = copy_smoke(name, out.path());
    let old = records(&dir).len();
    assert_eq!(old, 4);
    // Replica 0 at the silo's 0° is index 0 in the new plan: done, nothing to run; the
    // folder reopens.
    let first = run_two(&out.path().join("runs"), Some(0..1));
    assert_eq!((first.ran, first.skipped, first.finalised), (0, 1, false));
    for gone in ["SHA256SUMS", "run.json", "summary.csv", "manifest.ron"] {
        assert!(!dir.join(gone).exists(), "{gone} still claims the old plan");
    }
    let ledgers: Vec<String> = std::fs::read_dir(dir.join("ledger"))
        .unwrap()
        .map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap())
        .collect();
    assert_eq!(ledgers.len(), old, "a ledger per old record");
    assert!(
        ledgers
            .iter()
            .any(|l| l.lines().count() == 2 && l.contains("  trajectories/")),
        "the trajectory's hash came back with its record's"
    );
    let verify = |strict: bool| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_silo"));
        c.arg("verify");
        if strict {
            c.arg("--strict");
        }
        c.arg(out.path()).output().unwrap()
    };
    let v = verify(true);
    assert!(
        v.status.success(),
        "{}{}",
        String::from_utf8_lossy(&v.stdout),
        String::from_utf8_lossy(&v.stderr)
    );
    // The rest runs, the old records stay, and the folder ends as one run of the new
    // plan would leave it.
    let rest = run_two(&out.path().join("runs"), None);
    assert_eq!((rest.ran, rest.skipped, rest.finalised), (4, 4, true));
    let fresh = tempfile::tempdir().unwrap();
    let whole = run_two(fresh.path(), None);
    assert_eq!(sums(&rest.dir), sums(&whole.dir));
    assert!(verify(true).status.success());
}

#[test]
fn verify_reports_a_changed_file() {
    let out = tempfile::tempdir().unwrap();
    let dir = copy_smoke("fig6_8_profiles", out.path());
    let csv = dir.join("summary.csv");
    let mut text = std::fs::read_to_string(&csv).unwrap();
    text.push_str("tampered\n");
    std::fs::write(&csv, text).unwrap();
    let (bad, _) = silo::record::verify_sums(&dir).unwrap();
    assert_eq!(bad.len(), 1);
    assert!(bad[0].starts_with("summary.csv: FAILED"), "{bad:?}");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_silo"))
        .arg("verify")
        .arg(out.path())
        .output()
        .unwrap();
    assert!(!status.status.success());
    assert!(String::from_utf8_lossy(&status.stdout).contains("summary.csv: FAILED"));
}

/// A tier's folder beside `quick` (as `results/full` is beside `results/quick`) shows
/// the quick tier's findings in a column of its own, from the quick folder's
/// `tables/findings.csv` as its `SHA256SUMS` vouches for it, and says where the verdicts
/// differ; the same runs in both give the same verdicts.
#[test]
fn a_tier_beside_quick_shows_the_quick_tiers_findings() {
    let out = tempfile::tempdir().unwrap();
    let (quick, full) = (out.path().join("quick"), out.path().join("full"));
    for name in ["fig3_discharge", "fig4_5_rates", "fig6_8_profiles"] {
        copy_smoke(name, &quick);
        copy_smoke(name, &full);
    }
    silo::analysis::report::analyse(&quick).unwrap();
    let own = std::fs::read_to_string(quick.join("REPORT.md")).unwrap();
    assert!(
        !own.contains("tier `quick`: ours; verdict"),
        "not beside itself"
    );
    silo::analysis::report::analyse(&full).unwrap();
    let report = std::fs::read_to_string(full.join("REPORT.md")).unwrap();
    assert!(
        report.contains("| verdict | tier `quick`: ours; verdict |"),
        "{report}"
    );
    assert!(report.contains("Every verdict is the same in both tiers."));
    // Tampered after its folder's SHA256SUMS: left out, and the report says why.
    let csv = quick.join("tables/findings.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, text.replacen("consistent", "reproduced", 1)).unwrap();
    silo::analysis::report::analyse(&full).unwrap();
    let report = std::fs::read_to_string(full.join("REPORT.md")).unwrap();
    assert!(!report.contains("tier `quick`: ours; verdict"));
    assert!(
        report.contains("The quick tier's findings are not beside these: `../quick/tables/findings.csv`: its hash"),
        "{report}"
    );
}

#[test]
fn analysis_of_the_smoke_tiers_is_byte_stable_and_complete() {
    let out = tempfile::tempdir().unwrap();
    for name in MANIFESTS {
        copy_smoke(name, out.path());
    }
    let files = silo::analysis::report::analyse(out.path()).unwrap();
    let first = std::fs::read_to_string(out.path().join("SHA256SUMS")).unwrap();
    for f in [
        "figures/fig3_discharge.svg",
        "figures/fig4_rates.svg",
        "figures/fig5_beverloo.svg",
        "figures/fig6_profiles.svg",
        "figures/fig7_centre_edge.svg",
        "figures/fig8_equivalent_openings.svg",
        "tables/rates.csv",
        "tables/beverloo.csv",
        "tables/profiles.csv",
        "tables/findings.csv",
        "REPORT.md",
    ] {
        assert!(
            files.iter().any(|p| p.to_str() == Some(f)),
            "{f} not written"
        );
        assert!(first.contains(f), "{f} not in SHA256SUMS");
    }
    assert!(first.contains("runs/fig3_discharge/smoke/SHA256SUMS"));
    silo::analysis::report::analyse(out.path()).unwrap();
    assert_eq!(
        std::fs::read_to_string(out.path().join("SHA256SUMS")).unwrap(),
        first
    );
    let report = std::fs::read_to_string(out.path().join("REPORT.md")).unwrap();
    assert!(report.contains("## The paper's findings beside ours"));
    // The model check: its section and table (one replica: nothing testable yet).
    assert!(
        report.contains(
            "## Where the full tier's model extrapolates (run `model_check`, tier `smoke`)"
        ),
        "{report}"
    );
    assert!(first.contains("tables/model_check.csv"));
    assert!(report.contains("The model is not shown equivalent to the full width on: "));
    // The header names the command that regenerates this tier's folder.
    assert!(
        report.contains("regenerate everything with `make reproduce TIER=smoke`"),
        "{report}"
    );
    // The jams section names the scene its records poured, not a tier's constant.
    assert!(
        report.contains("scene's runs (150 grains poured, end count 60;"),
        "{report}"
    );
    // It names the containers whose findings rest on a knob not shown equivalent.
    assert!(
        report.contains(
            "The findings table's rows on the hopper's and silo's W, ratios and jams use every outlet size"
        ),
        "{report}"
    );
    assert!(
        report.contains("- grains poured: 6000 → 150"),
        "reductions are printed"
    );
    // Figs. 4–5 run two sizes in the smoke tier; the fit takes D = 5.5 d from the runs
    // of the same scene (Figs. 3 and 6–8) and so has three, with C̃ per angle.
    assert!(
        report.contains("(fig3_discharge, fig4_5_rates, fig6_8_profiles: the same grains"),
        "{report}"
    );
    assert!(report.contains("- silo: common C̃ = ") && report.contains("free fit per angle"));
    let svg = std::fs::read_to_string(out.path().join("figures/fig4_rates.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("W (cm³/s)"));
}

#[test]
fn speed_accuracy_smoke_skin_is_exact_packings_are_shared_and_the_chart_is_stable() {
    let out = tempfile::tempdir().unwrap();
    let runs = out.path().join("runs");
    let r = smoke("speed_accuracy", &runs, 2, None);
    assert!(r.finalised && r.failed.is_empty());
    let recs = records(&r.dir);
    let find = |v: Option<&str>, angle: f64| {
        recs.iter()
            .find(|r| {
                r.variant.as_deref() == v
                    && r.angle_deg == angle
                    && r.container == silo::engine::geometry::Container::Silo
            })
            .unwrap()
    };
    let reference = find(None, 0.0);
    // The skin decides only which pairs are looked at, never the forces: same bits.
    let skin = find(Some("skin0.4"), 0.0);
    assert_eq!(skin.final_state_hash, reference.final_state_hash);
    assert_eq!(skin.remaining, reference.remaining);
    // Common random numbers: one seed and one settled packing for both silo angles;
    // the reference's systems have their own seeds.
    let (c0, c45) = (find(Some("crn"), 0.0), find(Some("crn"), 45.0));
    assert_eq!(c0.seed, c45.seed);
    assert_eq!(c0.settling, c45.settling);
    assert_ne!(reference.seed, find(None, 45.0).seed);
    // The runner settles that packing once and clones it into both (the SHA256SUMS
    // pinned below were made before it did, one settling per realisation).
    let plan = load(&manifest("speed_accuracy"))
        .unwrap()
        .plan("smoke")
        .unwrap();
    let key = |v: Option<&str>, angle: f64, c: silo::engine::geometry::Container| {
        let spec = plan
            .realisations
            .iter()
            .find(|r| r.variant.as_deref() == v && r.angle_deg == angle && r.container == c)
            .unwrap();
        silo::record::packing_key(spec)
    };
    use silo::engine::geometry::Container::{Hopper, Silo};
    assert_eq!(key(Some("crn"), 0.0, Silo), key(Some("crn"), 45.0, Silo));
    assert_ne!(key(None, 0.0, Silo), key(None, 45.0, Silo));
    // The closed hopper depends on D and α: its key holds the whole cell.
    assert_ne!(key(None, 45.0, Hopper), key(None, 45.0, Silo));
    // The time-step variant runs at 0.2 T_R against the reference's 0.05 T_R.
    let dt = find(Some("dt0.2"), 0.0);
    assert!((dt.dt / reference.dt - 4.0).abs() < 1e-12);

    let files = silo::analysis::report::analyse(out.path()).unwrap();
    let sums = std::fs::read_to_string(out.path().join("SHA256SUMS")).unwrap();
    for f in ["tables/speed_accuracy.csv", "figures/speed_accuracy.svg"] {
        assert!(files.iter().any(|p| p.to_str() == Some(f)), "{f}");
        assert!(sums.contains(f), "{f} not in SHA256SUMS");
    }
    // Wall times are measured, so they are written but not hashed.
    assert!(out.path().join("tables/speed_accuracy_wall.csv").is_file());
    assert!(!sums.contains("speed_accuracy_wall.csv"));
    silo::analysis::report::analyse(out.path()).unwrap();
    assert_eq!(
        std::fs::read_to_string(out.path().join("SHA256SUMS")).unwrap(),
        sums
    );
    let report = std::fs::read_to_string(out.path().join("REPORT.md")).unwrap();
    assert!(report.contains("## Speed against accuracy (run `speed_accuracy`, tier `smoke`)"));
    assert!(
        report.contains("- Not approximations (n(t) and W bit for bit the reference's, replica by replica; only the wall time changes): `skin0.4`")
    );
    let table = std::fs::read_to_string(out.path().join("tables/speed_accuracy.csv")).unwrap();
    insta::with_settings!({snapshot_path => "../snapshots", prepend_module_to_snapshot => false}, {
        insta::assert_snapshot!("speed_accuracy__smoke__SHA256SUMS", std::fs::read_to_string(r.dir.join("SHA256SUMS")).unwrap());
        insta::assert_snapshot!("speed_accuracy__smoke__table", table);
    });
}

/// The shipped Foxglove layout frames a 3D panel on the silo (a camera a few cm away,
/// a near clip below a grain) and names the topics the trajectories have.
#[test]
fn the_foxglove_layout_frames_the_silo_and_names_real_topics() {
    use silo::record::{column_height, contrast, foxglove_layout, hex_colour, speed_colour};
    // The committed layouts are `silo layout`'s for the quick and the paper scene.
    for (file, tier) in [
        ("foxglove/silo-layout.json", "quick"),
        ("foxglove/silo-layout-paper.json", "paper"),
    ] {
        let plan = load(&manifest("fig3_discharge"))
            .unwrap()
            .plan(tier)
            .unwrap();
        let (c, p) = (&plan.realisations[0].cell, &plan.realisations[0].protocol);
        let height = column_height(p.grains, p.diameter, c.width, c.gap);
        let text = std::fs::read_to_string(file).unwrap();
        assert_eq!(
            text,
            foxglove_layout(c.width, height, p.diameter),
            "{file}: regenerate with `silo layout experiments/fig3_discharge.ron --tier {tier}`"
        );
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let three = &v["configById"]["3D!silo"];
        let cam = &three["cameraState"];
        // Foxglove orbits about targetOffset: the column's middle, above the outlet.
        let z = cam["targetOffset"][2].as_f64().unwrap();
        assert!(z > 0.0 && z < height, "{file}: target at z = {z}");
        // The span from below the outlet to the column's top, and the width, fit the view.
        let distance = cam["distance"].as_f64().unwrap();
        let half = distance * (cam["fovy"].as_f64().unwrap().to_radians() / 2.0).tan();
        assert!(
            half >= 0.5 * (height + 6.0 * p.diameter) && half >= 0.5 * c.width,
            "{file}"
        );
        assert!(
            half < 1.5 * (height + c.width),
            "{file}: too far ({distance} m)"
        );
        assert!(
            cam["near"].as_f64().unwrap() < p.diameter,
            "near clip below a grain"
        );
        assert_eq!(three["followTf"], "silo");
        for topic in [silo::record::GRAINS_TOPIC, silo::record::WALLS_TOPIC] {
            assert_eq!(three["topics"][topic]["visible"], true, "{topic}");
        }
        // Both ends of the speed ramp stand out from the background, at least 3:1.
        let bg = hex_colour(three["scene"]["backgroundColor"].as_str().unwrap()).unwrap();
        for speed in [0.0, 1.0] {
            let k = contrast(speed_colour(speed), bg);
            assert!(k >= 3.0, "{file}: speed {speed}: contrast {k}");
        }
        let plot = &v["configById"]["Plot!remaining"]["paths"][0]["value"];
        assert_eq!(
            plot.as_str().unwrap(),
            format!("{}.remaining", silo::record::REMAINING_TOPIC)
        );
        assert_eq!(v["layout"]["first"], "3D!silo");
    }
    // The contrast formula against WCAG's published extremes.
    assert!((contrast([0.0; 3], [1.0; 3]) - 21.0).abs() < 1e-9);
}

/// `silo analyse` on a folder holding only `name`'s smoke runs (that experiment's own
/// analysis): its table, figure, REPORT.md and SHA256SUMS written, the same bytes on a
/// second analysis; returns the REPORT.
fn analysed_alone(name: &str, out: &Path) -> String {
    let (table, figure) = (format!("tables/{name}.csv"), format!("figures/{name}.svg"));
    analysed_alone_writing(name, out, &[&table, &figure])
}

/// [`analysed_alone`] for an analysis that writes `outputs` beside REPORT.md and
/// SHA256SUMS.
fn analysed_alone_writing(name: &str, out: &Path, outputs: &[&str]) -> String {
    copy_smoke(name, out);
    let files = silo::analysis::report::analyse(out).unwrap();
    for f in outputs.iter().copied().chain(["REPORT.md", "SHA256SUMS"]) {
        assert!(
            files.iter().any(|p| p.to_str() == Some(f)),
            "{f} not written"
        );
    }
    let first = std::fs::read_to_string(out.join("SHA256SUMS")).unwrap();
    silo::analysis::report::analyse(out).unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("SHA256SUMS")).unwrap(),
        first
    );
    std::fs::read_to_string(out.join("REPORT.md")).unwrap()
}

/// The scale study's analysis (`silo analyse` on a folder holding only the scale runs):
/// the smoke tier's paper and quick scenes on all seven systems give a REPORT section,
/// `tables/scale.csv` with a row per scene and system, a figure, and the same bytes on a
/// second analysis.
#[test]
fn scale_smoke_analysis_compares_every_scene_with_the_paper_scene() {
    let out = tempfile::tempdir().unwrap();
    let report = analysed_alone("scale", out.path());
    assert!(report.contains("## Scale: the reduced scenes against the paper's scene"));
    assert!(report.contains("(all 14 planned)"), "{report}");
    let csv = std::fs::read_to_string(out.path().join("tables/scale.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 14, "{csv}");
    assert_eq!(rows.iter().filter(|l| l.starts_with("paper,")).count(), 7);
    assert_eq!(rows.iter().filter(|l| l.starts_with("quick,")).count(), 7);
    // One run per system and scene: no scatter estimate, so no verdict but "not testable".
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = head.iter().position(|h| *h == "rate_verdict").unwrap();
    for l in rows.iter().filter(|l| l.starts_with("quick,")) {
        let verdict = l.split(',').nth(col).unwrap();
        assert!(verdict.is_empty() || verdict == "not testable", "{l}");
    }
}

/// An unfinished tier folder (records, no `run.json` or `manifest.ron` yet, as while
/// `silo run` is under way) is analysed with the plan of `experiments/<name>.ron`: its
/// records present, checked against that plan, the report saying how many are in.
#[test]
fn an_unfinished_folder_is_analysed_with_the_records_present() {
    let out = tempfile::tempdir().unwrap();
    let dir = copy_smoke("fig3_discharge", out.path());
    for f in ["run.json", "manifest.ron", "SHA256SUMS", "summary.csv"] {
        std::fs::remove_file(dir.join(f)).unwrap();
    }
    let mut left: Vec<PathBuf> = std::fs::read_dir(dir.join("realisations"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    left.sort();
    let planned = left.len();
    std::fs::remove_file(&left[0]).unwrap();
    silo::analysis::report::analyse(out.path()).unwrap();
    let report = std::fs::read_to_string(out.path().join("REPORT.md")).unwrap();
    let said = format!(
        "{} of the {planned} planned realisations are in",
        planned - 1
    );
    assert!(report.contains(&said), "{report}");
    // A record that another plan made is refused, not analysed.
    let text = std::fs::read_to_string(&left[1]).unwrap();
    let forged = text.replacen("\"spec_sha256\": \"", "\"spec_sha256\": \"0", 1);
    assert_ne!(forged, text);
    std::fs::write(&left[1], forged).unwrap();
    let err = silo::analysis::report::analyse(out.path())
        .unwrap_err()
        .to_string();
    assert!(err.contains("another spec"), "{err}");
}

/// The δk(α; μ) study's analysis (`silo analyse` on a folder holding only the
/// dk_curve runs): the smoke tier has one outlet size, so no Beverloo fit and every test
/// "not testable", said so; the stagnant zone's edge is measured for each μ from the
/// profiles; the same bytes on a second analysis.
#[test]
fn dk_curve_smoke_analysis_says_what_it_cannot_fit_and_measures_the_edges() {
    let out = tempfile::tempdir().unwrap();
    let report = analysed_alone("dk_curve", out.path());
    assert!(
        report.contains("6 of 6 planned realisations present"),
        "{report}"
    );
    for mu in ["0.5", "0.2", "0.8"] {
        assert!(
            report.contains(&format!("- μ = {mu}: no Beverloo fit")),
            "{report}"
        );
        let row = format!("\n| {mu} | ");
        let line = report
            .split(&row)
            .nth(1)
            .unwrap_or_else(|| panic!("{report}"));
        let theta: f64 = line.split(' ').next().unwrap().parse().unwrap();
        assert!((20.0..=90.0).contains(&theta), "μ = {mu}: θ_s {theta}");
    }
    assert_eq!(report.matches("| not testable |").count(), 3, "{report}");
}

/// The clogging study's analysis (`silo analyse` on a folder holding only the clogging
/// runs, issue #41 steps 4–5): the smoke tier's three points (2.5 d: the flat silo, the
/// 45° bevel and hopper, a few avalanches each) give the per-point table with their
/// avalanches pooled and censored, and every test below its minimum says *not
/// testable*; the quick tier's runs are not beside the folder, and step 5 says so;
/// the same bytes on a second analysis.
#[test]
fn clogging_smoke_analysis_writes_its_section_and_says_what_it_cannot_test() {
    let out = tempfile::tempdir().unwrap();
    let report = analysed_alone_writing(
        "clogging",
        out.path(),
        &[
            "tables/clogging_points.csv",
            "tables/clogging_fits.csv",
            "tables/clogging_collapse.csv",
            "tables/clogging_jams.csv",
            "figures/clogging.svg",
        ],
    );
    assert!(
        report.starts_with("# Beyond the paper: clogging"),
        "{report}"
    );
    assert!(
        report.contains("3 of 3 planned realisations present"),
        "{report}"
    );
    let csv = std::fs::read_to_string(out.path().join("tables/clogging_points.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 3, "{csv}");
    // Each point's n and S are its record's avalanches and open one.
    for rec in records(shared_smoke("clogging")) {
        let c = rec.clogging.as_ref().unwrap();
        let s: u32 = c.avalanches.iter().map(|a| a.size).sum::<u32>() + c.open_size;
        let key = format!(
            "smoke,{},{},{},1,0,{},{},{s},",
            if rec.container == silo::engine::geometry::Container::Silo {
                "silo"
            } else {
                "hopper"
            },
            rec.angle_deg,
            rec.outlet_d,
            c.avalanches.len(),
            c.open_size
        );
        assert!(
            rows.iter().any(|r| r.starts_with(&key)),
            "{key} not in\n{csv}"
        );
    }
    assert_eq!(
        report.matches("| not testable at this n |").count(),
        6,
        "{report}"
    );
    assert!(report.contains("not testable: no exit velocities beside"));
    assert!(report.contains("Not compared: `../quick/runs/fig4_5_rates/quick`"));
    assert!(!report.contains("NaN"), "{report}");
}

/// The tier `smoke-exits` beside `smoke` (`silo analyse` pairs a tier T with T-exits):
/// its runs are the smoke runs looking at their exits, so their avalanches are the
/// smoke runs', clog for clog; the section on the exits gives each point's D⊥ below D
/// (converging flow) and the table a row per point; the collapse's third candidate is
/// no longer missing its exits (here it has no flat fit: one D).
#[test]
fn clogging_smoke_exits_give_each_point_its_projected_opening() {
    let out = tempfile::tempdir().unwrap();
    copy_smoke("clogging", out.path());
    let loaded = load(&manifest("clogging")).unwrap();
    let opts = RunOptions {
        tier: "smoke-exits".into(),
        out: out.path().join("runs"),
        jobs: 2,
        only: None,
        progress: false,
    };
    let r = run(&loaded, &opts).unwrap();
    assert!(r.finalised && r.failed.is_empty(), "{r:?}");
    let files = silo::analysis::report::analyse(out.path()).unwrap();
    assert!(files
        .iter()
        .any(|p| p.to_str() == Some("tables/clogging_exits.csv")));
    let report = std::fs::read_to_string(out.path().join("REPORT.md")).unwrap();
    assert!(
        report.contains("## Exit velocities: tier `smoke-exits` (`runs/clogging/smoke-exits`), for tier `smoke`"),
        "{report}"
    );
    assert!(
        report.contains(
            "of 3 runs with a run of the same system and replica in tier `smoke`, 3 have"
        ),
        "{report}"
    );
    assert!(!report.contains("no exit velocities beside"), "{report}");
    assert!(!report.contains("NaN"), "{report}");
    let csv = std::fs::read_to_string(out.path().join("tables/clogging_exits.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 3, "{csv}");
    for row in rows {
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!(f[0], "smoke-exits");
        let (d, perp): (f64, f64) = (f[2].parse().unwrap(), f[6].parse().unwrap());
        assert!(perp > 0.5 * d && perp < d, "{row}");
    }
}

/// The `full` tier's design in seconds (`smoke-full`): a paired variant starts from the
/// reference's own packing, bit for bit; stopping at the rate window's end gives the
/// very W of the discharge that goes on; a softer material is settled again first.
#[test]
fn paired_variants_start_from_the_reference_packing_and_the_window_stop_keeps_w() {
    use silo::record::{packing_key, spec_sha256};
    use silo::runner::run_one;
    let loaded = load(&manifest("speed_accuracy")).unwrap();
    let plan = loaded.plan("smoke-full").unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paired-smoke");
    std::fs::create_dir_all(&dir).unwrap();
    let find = |v: Option<&str>| {
        plan.realisations
            .iter()
            .find(|r| r.variant.as_deref() == v && r.angle_deg == 0.0)
            .unwrap()
    };
    let reference = find(None);
    let paired = find(Some("p-dt0.2"));
    assert!(reference.start.is_none() && paired.start.is_some());
    // The paired spec settles nothing of its own: its packing is the reference's.
    assert_eq!(paired.packing(), reference.packing());
    assert_eq!(packing_key(paired), packing_key(reference));
    // Independent scenes (another width) have packings of their own.
    let wide = find(Some("width0.67-dt0.1"));
    assert!(wide.start.is_none());
    assert_ne!(packing_key(wide), packing_key(reference));

    let go = |spec: &silo::manifest::RealisationSpec| {
        run_one(&loaded, &plan, spec, &dir, &mut |_, _| {}).unwrap()
    };
    let r0 = go(reference);
    assert_eq!(r0.outcome, silo::protocol::Outcome::Finished);
    // Pairing with nothing changed is the reference itself, every bit of the discharge:
    // the packing handed over is the one the reference discharges from.
    let mut null = paired.clone();
    null.protocol = reference.protocol.clone();
    let rn = go(&null);
    assert_eq!(rn.remaining, r0.remaining);
    assert_eq!(rn.frames_sha256, r0.frames_sha256);
    assert_eq!(rn.final_state_hash, r0.final_state_hash);
    assert_eq!(rn.rate, r0.rate);
    assert_eq!(rn.settling, r0.settling);
    assert_eq!(
        rn.packing_sha256.as_deref(),
        Some(packing_key(reference).as_str())
    );
    // A paired spec's key names its start, and differs from the same spec unpaired.
    let mut unpaired = null.clone();
    unpaired.start = None;
    assert_ne!(spec_sha256(&plan, &null), spec_sha256(&plan, &unpaired));

    // The real knob: its own discharge from the reference's settled state.
    let rp = go(paired);
    assert_eq!(rp.settling, r0.settling);
    assert!((rp.dt / r0.dt - 4.0).abs() < 1e-12);
    assert_ne!(rp.remaining, r0.remaining);
    assert!(rp.resettling.is_none());

    // Stopping at the window's end: the same W, bit for bit, and N(t) a prefix.
    let mut stop = reference.clone();
    stop.protocol.stop_at_window = true;
    assert_ne!(spec_sha256(&plan, &stop), spec_sha256(&plan, reference));
    let rs = go(&stop);
    assert_eq!(rs.outcome, silo::protocol::Outcome::Finished);
    assert_eq!(rs.rate, r0.rate);
    assert!(rs.rate.is_some());
    assert!(
        rs.remaining.len() < r0.remaining.len(),
        "{} points",
        rs.remaining.len()
    );
    assert_eq!(rs.remaining[..], r0.remaining[..rs.remaining.len()]);
    assert!(rs.grain_steps < r0.grain_steps);
    // The profiles are taken in the window only: the same sums, bins and frames (only
    // the count of frames seen, in the window or not, is shorter).
    let without_seen = |r: &Record| {
        let mut v = serde_json::to_value(&r.profiles).unwrap();
        v.as_object_mut().unwrap().remove("seen");
        v
    };
    assert_eq!(without_seen(&rs), without_seen(&r0));

    // Young's modulus: the packing is settled again at the softer material first.
    let soft = find(Some("p-young0.1"));
    let ry = go(soft);
    assert_eq!(ry.settling, r0.settling);
    let again = ry.resettling.expect("settled again at 1e7 Pa");
    assert!(again.time > 0.0 && again.kinetic_energy < soft.protocol.settle_energy);
}

/// A batch log (stderr a pipe, as under `nohup` or Slurm) gets progress lines while a
/// realisation runs, with the phase, simulated time, share of the expected grain-steps
/// and an ETA, at the interval `SILO_PROGRESS_SECONDS` sets; a bad value is refused
/// before anything runs.
#[test]
fn a_run_into_a_pipe_prints_progress_lines_with_an_eta() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("progress-pipe");
    let _ = std::fs::remove_dir_all(&out);
    let run = |every: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_silo"))
            .args([
                "run",
                "experiments/fig3_discharge.ron",
                "--tier",
                "smoke",
                "--jobs",
                "1",
                "--only",
                "0..1",
                "--out",
            ])
            .arg(&out)
            .env("SILO_PROGRESS_SECONDS", every)
            .output()
            .unwrap()
    };
    let o = run("0.2");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("progress: "))
        .collect();
    assert!(lines.len() >= 2, "{err}");
    assert!(lines.iter().any(|l| l.contains("settling")), "{err}");
    assert!(lines.iter().any(|l| l.contains("discharge t = ")), "{err}");
    assert!(
        lines
            .iter()
            .all(|l| l.contains("% of the expected grain-steps") && l.contains("ETA")),
        "{err}"
    );
    let bad = run("soon");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("SILO_PROGRESS_SECONDS=\"soon\""));
}

/// Issue #40 item 6: `silo campaign status` refused a local run folder ("no campaign
/// (slurm/campaign.json) found"). It now reads the folder's records against its plan:
/// a finished one from its own `manifest.ron`, an unfinished one (a shard's) from the
/// manifest in `experiments/`, or `--manifest`; a run holding the folder is seen.
#[test]
fn campaign_status_reports_a_local_run_folder() {
    let name = "fig3_discharge";
    let whole = shared_smoke(name);
    let status = |dir: &Path, manifest: Option<&Path>| silo::campaign::status(dir, manifest);
    let done = status(whole, None).unwrap();
    assert!(
        done.contains(": local run of ")
            && done.contains(
                "manifest.ron: 4 of 4 done (0 jammed, 0 failed), 0 pending; no run holds it now"
            ),
        "{done}"
    );
    assert!(!done.contains("ETA"), "{done}");
    assert!(done.contains("on the 4 timed of the 4 done"), "{done}");
    // A shard's folder: one record, no manifest.ron yet; the output root is walked.
    let a = tempfile::tempdir().unwrap();
    let ra = smoke(name, a.path(), 1, Some(0..1));
    let part = status(a.path(), None).unwrap();
    assert!(
        part.contains("local run of experiments/fig3_discharge.ron: 1 of 4 done")
            && part.contains("3 pending")
            && part.contains("pending indices: 1..4")
            && part.contains("ETA: about ")
            && part.contains("spent: ")
            && part.contains(" of one core on the 1 timed of the 1 done ("),
        "{part}"
    );
    let s = silo::campaign::run_status(
        &ra.dir,
        &load(&manifest(name)).unwrap().plan("smoke").unwrap(),
    );
    assert_eq!((s.done, s.pending.clone(), s.stale), (1, vec![1, 2, 3], 0));
    assert!(
        s.measured.0 > 0.0 && s.measured.1 > 0.0 && s.expected > 0.0,
        "{s:?}"
    );
    // A run holding the folder is seen, without the status touching the lock.
    let held = silo::record::lock_folder(&ra.dir, true).unwrap();
    let busy = status(&ra.dir, None).unwrap();
    assert!(
        busy.contains(&format!(
            "running: a whole-tier run (pid {})",
            std::process::id()
        )),
        "{busy}"
    );
    drop(held);
    // Another experiment's manifest is refused, naming both.
    let other = manifest("scale");
    let e = status(&ra.dir, Some(&other)).unwrap_err();
    assert!(
        e.contains("the folder is of experiment `fig3_discharge`"),
        "{e}"
    );
}
