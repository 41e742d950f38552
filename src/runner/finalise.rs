//! Finalising a complete tier: `manifest.ron`, `run.json`, `summary.csv` and
//! `SHA256SUMS`, from the records a resume has just verified.

use super::resume::Checked;
use super::RunnerError;
use crate::manifest::{Loaded, Plan};
use crate::math::Real;
use crate::record::{write_atomic, write_sums_of};
use std::collections::BTreeMap;
use std::path::Path;

/// Writes `manifest.ron`, `run.json`, `summary.csv` and `SHA256SUMS` of a complete
/// tier, from the records and hashes [`check_realisation`](super::check_realisation) has just verified (`checked`,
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
