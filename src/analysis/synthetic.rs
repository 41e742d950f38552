//! Synthetic records: data made up for the statistics' tests, read by the analysis as it
//! reads real records.

use crate::math::Real;
use crate::record::Record;

/// A record of 600 grains, 100 left at t = 1, of `container` ("silo" or "hopper") at
/// outlet `outlet_d` (d) and angle `angle_deg` (degrees), replica `replica` poured with
/// `seed`, of the variant `variant` (None: the manifest's own values): finished with
/// the rate `w` (m³/s), or jammed where `w` is None. Every other field is a placeholder.
pub fn record(
    variant: Option<&str>,
    container: &str,
    outlet_d: Real,
    angle_deg: Real,
    replica: u32,
    seed: u64,
    w: Option<Real>,
) -> Record {
    let mut v = serde_json::json!({
        "format": "t", "engine_version": "t", "spec_sha256": "t", "container": container,
        "outlet_d": outlet_d, "angle_deg": angle_deg, "replica": replica,
        "seed": seed,
        "grains": 600, "grain_volume": 1.0, "end_count": 100, "dt": 1.0,
        "outcome": if w.is_some() { "finished" } else { "jammed" },
        "error": null, "settling": null, "steps": 0, "grain_steps": 0,
        "discharge_time": 0.0, "remaining": [[0.0, 600], [1.0, 100]],
        "rate": w.map(|w| serde_json::json!({"rate": w, "t_start": 0.0, "t_end": 1.0, "points": 10})),
        "profiles": null, "frames": 0, "frames_sha256": null,
        "final_state_hash": null, "trajectory": null
    });
    if let Some(name) = variant {
        v["variant"] = serde_json::json!(name);
    }
    serde_json::from_value(v).expect("a synthetic record is a record")
}
