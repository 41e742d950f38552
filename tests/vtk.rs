//! `silo export vtk`: a realisation of a finished smoke folder rerun and written as VTK
//! XML PolyData; the files read back against the record (issue #19 item 2).

mod common;

use silo::manifest::load;
use silo::record::Record;
use silo::runner::{run, RunOptions};
use std::path::Path;

/// The numbers of a data array `name` in a .vtp file.
fn array(text: &str, name: &str) -> Vec<f64> {
    let tag = format!("Name=\"{name}\"");
    let at = text.find(&tag).unwrap_or_else(|| panic!("no array {name}"));
    let start = at + text[at..].find('>').unwrap() + 1;
    let end = start + text[start..].find("</DataArray>").unwrap();
    text[start..end]
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect()
}

/// `pvd` opened at timestep `t` as ParaView's reader does (the datasets listed with
/// exactly that timestep), each file read by VTK's own XML PolyData reader
/// (`python/check_vtk.py`; the `vtk` package from PyPI in the test's own virtual
/// environment): two parts, the grains (at most `grains` points) and the walls
/// (polygons).
fn vtk_reads(pvd: &Path, t: f64, grains: u32) {
    let py = common::python_venv("python-vtk", &["vtk"]);
    let o = std::process::Command::new(&py)
        .arg("python/check_vtk.py")
        .arg(pvd)
        .arg(format!("{t}"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let parts: Vec<(u64, u64)> = text
        .lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            match w[..] {
                ["part", _, points, polys] => Some((points.parse().ok()?, polys.parse().ok()?)),
                _ => None,
            }
        })
        .collect();
    assert_eq!(parts.len(), 2, "{text}");
    assert!(
        parts[0].0 > 0 && parts[0].0 <= grains as u64,
        "grains: {text}"
    );
    assert!(parts[1].1 > 0, "walls have polygons: {text}");
}

#[test]
fn a_smoke_realisation_exports_to_vtk_frames_that_match_its_record() {
    let tmp = tempfile::tempdir().unwrap();
    let loaded = load(Path::new("experiments/fig3_discharge.ron")).unwrap();
    let opts = RunOptions {
        tier: "smoke".into(),
        out: tmp.path().join("runs"),
        jobs: 1,
        only: Some(0..1),
        progress: false,
    };
    let r = run(&loaded, &opts).unwrap();
    let stem = {
        let plan = loaded.plan("smoke").unwrap();
        plan.realisations[0].stem()
    };
    let rec: Record = serde_json::from_str(
        &std::fs::read_to_string(r.dir.join("realisations").join(format!("{stem}.json"))).unwrap(),
    )
    .unwrap();
    // An unfinished folder (no run.json) is refused, by name.
    let out = tmp.path().join("vtk");
    let err = silo::runner::export_vtk(&r.dir, &stem, &out).unwrap_err();
    assert!(err.contains("run.json"), "{err}");
    // The whole tier, then the export.
    let opts = RunOptions { only: None, ..opts };
    let r = run(&loaded, &opts).unwrap();
    assert!(r.finalised);
    // An output path that cannot be a folder is refused before the rerun (not by the
    // recorder at the outlet's opening, after the settling).
    let file = tmp.path().join("a-file");
    std::fs::write(&file, b"").unwrap();
    let err = silo::runner::export_vtk(&r.dir, &stem, &file).unwrap_err();
    assert!(err.starts_with(&format!("{}: ", file.display())), "{err}");
    assert!(!err.contains("recording failed"), "{err}");
    let n = silo::runner::export_vtk(&r.dir, &stem, &out).unwrap();
    assert_eq!(n as u32, rec.frames);
    // The time series: every frame, and the walls at every frame's timestep (ParaView
    // matches timesteps exactly), frame k at the round time k × the interval.
    let pvd = std::fs::read_to_string(out.join("discharge.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet ").count(), 2 * n);
    let interval = loaded.manifest.frames.interval;
    for k in 0..n {
        let t = format!("{}", (k as f64 * interval * 1e9).round() / 1e9);
        let grains =
            format!("<DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"grains_{k:05}.vtp\"/>");
        let walls = format!("<DataSet timestep=\"{t}\" group=\"\" part=\"1\" file=\"walls.vtp\"/>");
        assert!(pvd.contains(&grains), "{grains}\n{pvd}");
        assert!(pvd.contains(&walls), "{walls}");
        let frame = std::fs::read_to_string(out.join(format!("grains_{k:05}.vtp"))).unwrap();
        assert_eq!(array(&frame, "TimeValue")[0], t.parse::<f64>().unwrap());
        // The simulated time is a whole number of steps, round(interval/Δt) a frame: within
        // half a step per frame of the round one.
        let sim = array(&frame, "simulated_time")[0];
        assert!(
            (sim - k as f64 * interval).abs() <= (0.5 * k as f64 + 1e-6) * rec.dt,
            "{k}: {sim}"
        );
    }
    // VTK's own reader of collections loads both parts at a frame's timestep.
    vtk_reads(&out.join("discharge.pvd"), interval * 2.0, rec.grains);
    // The first frame: every grain, ids 0..N once each, speed = |velocity|.
    let first = std::fs::read_to_string(out.join("grains_00000.vtp")).unwrap();
    let ids = array(&first, "id");
    assert_eq!(ids.len() as u32, rec.grains);
    let mut sorted: Vec<u32> = ids.iter().map(|&x| x as u32).collect();
    sorted.sort_unstable();
    assert_eq!(sorted, (0..rec.grains).collect::<Vec<_>>());
    let (pos, vel, speed, radius) = (
        array(&first, "Points"),
        array(&first, "velocity"),
        array(&first, "speed"),
        array(&first, "radius"),
    );
    assert_eq!(pos.len(), 3 * ids.len());
    assert_eq!(vel.len(), 3 * ids.len());
    for k in 0..ids.len() {
        let v = (vel[3 * k].powi(2) + vel[3 * k + 1].powi(2) + vel[3 * k + 2].powi(2)).sqrt();
        assert!(
            (v - speed[k]).abs() <= 1e-12 * v.max(1e-30),
            "{v} vs {}",
            speed[k]
        );
        assert_eq!(radius[k], 0.5e-3);
    }
    // The last frame has the remaining count the record ends with, or fewer grains
    // above the lip than in the box (those below it are removed later).
    let last = std::fs::read_to_string(out.join(format!("grains_{:05}.vtp", n - 1))).unwrap();
    let remaining = array(&last, "remaining")[0] as u32;
    assert!(remaining <= rec.grains && array(&last, "id").len() as u32 >= remaining);
    // A record whose trajectory hash is not the rerun's is refused.
    let p = r.dir.join("realisations").join(format!("{stem}.json"));
    let text = std::fs::read_to_string(&p).unwrap();
    let bad = text.replace(rec.frames_sha256.as_deref().unwrap(), &"0".repeat(64));
    std::fs::write(&p, bad).unwrap();
    let err = silo::runner::export_vtk(&r.dir, &stem, &tmp.path().join("vtk2")).unwrap_err();
    assert!(err.contains("not the record's"), "{err}");
}
