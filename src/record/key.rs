//! The keys records and packings are found by: SHA-256 of canonical JSON (keys sorted
//! at every level, as `serde_json::Value` writes them) of typed values, so that a field
//! added to what they are built from is in the key without anyone listing it. Where a
//! key takes only part of a type (the frames, the settling's share of the protocol, the
//! closed box of a cell), it names every field of that type, those it leaves out as
//! `_`: a field added there does not compile until it is put in the key or left out of
//! it on purpose.

use crate::engine::geometry::{Cell, Container};
use crate::engine::material::Material;
use crate::manifest::{FrameSpec, Plan, RealisationSpec};
use crate::math::Real;
use crate::protocol::Protocol;
use serde::Serialize;

/// Everything that defines a realisation, as typed values: its key is their serde
/// serialisation, so a field added to the material, the cell or the protocol is in the
/// key without anyone listing it.
#[derive(Serialize)]
struct SpecKey<'a> {
    format: &'static str,
    engine_version: &'static str,
    material: &'a Material,
    cell: &'a Cell,
    protocol: &'a Protocol,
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

impl FramesKey {
    /// The key's share of `frames`, for a realisation that takes profiles or not.
    fn of(frames: &FrameSpec, profiles: bool) -> FramesKey {
        let FrameSpec {
            interval,
            count,
            skip,
            profile_window,
            // Which replicas take profiles or write MCAP: in the key as the spec's own
            // `profiles` and `mcap`.
            profile_realisations: _,
            mcap_realisations: _,
        } = *frames;
        FramesKey {
            interval,
            count,
            skip,
            profile_window: profile_window.filter(|_| profiles),
        }
    }
}

/// SHA-256 of everything that defines a realisation, as canonical JSON (keys sorted at
/// every level, as `serde_json::Value` writes them): the engine version, the material,
/// the cell, the protocol (with its seed), the frames and what is recorded. Editing a
/// manifest elsewhere (another tier, a description) leaves it unchanged, so finished
/// realisations stay finished.
pub fn spec_sha256(plan: &Plan, spec: &RealisationSpec) -> String {
    let key = SpecKey {
        format: "silo-spec-v1",
        engine_version: crate::ENGINE_VERSION,
        material: &spec.material,
        cell: &spec.cell,
        protocol: &spec.protocol,
        frames: FramesKey::of(&plan.frames, spec.profiles),
        profiles: spec.profiles,
        mcap: spec.mcap,
        stem: spec.stem(),
        start: spec.start.as_ref().map(|_| packing_key(spec)),
    };
    canonical_sha256(&serde_json::to_value(&key).expect("a spec serialises"))
}

/// SHA-256 (lowercase hex) of a JSON value as `serde_json` writes it: keys sorted at
/// every level, no white space.
fn canonical_sha256(canon: &serde_json::Value) -> String {
    use sha2::{Digest, Sha256};
    crate::engine::scene::hex(&Sha256::digest(canon.to_string().as_bytes()))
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
    hopper: Option<&'a Cell>,
}

impl BoxKey<'_> {
    /// The closed box of `cell`.
    fn of(cell: &Cell) -> BoxKey<'_> {
        let Cell {
            container,
            width,
            gap,
            grain_diameter,
            // Under the closed silo's lid, so not in its box; the hopper's whole cell is.
            outlet: _,
            angle_deg: _,
            bevel_run: _,
        } = *cell;
        BoxKey {
            width,
            gap,
            grain_diameter,
            hopper: (container != Container::Silo).then_some(cell),
        }
    }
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

impl SettleKey {
    /// The pour's and the settling's share of `p`.
    fn of(p: &Protocol) -> SettleKey {
        let Protocol {
            grains,
            diameter,
            seed,
            dt_fraction,
            skin,
            max_overlap,
            settle_energy,
            settle_speed,
            settle_time_max,
            record_interval,
            // Read only once the lid is open.
            jam_interval: _,
            end_count: _,
            discharge_time_max: _,
            removal_depth: _,
            stop_at_window: _,
            clogging: _,
        } = *p;
        SettleKey {
            grains,
            diameter,
            seed,
            dt_fraction,
            skin,
            max_overlap,
            settle_energy,
            settle_speed,
            settle_time_max,
            record_interval,
        }
    }
}

/// The key of a realisation's settled packing ([`RealisationSpec::packing`]): SHA-256
/// of everything the pour and the settling depend on. Realisations with equal keys
/// settle to the same bits, so one settled scene, cloned, serves them all: silo
/// systems of one replica under common random numbers (same seed, grains, width,
/// material and settling criteria), and a paired variant with its reference.
pub fn packing_key(spec: &RealisationSpec) -> String {
    let crate::manifest::Packing {
        cell,
        material,
        protocol,
    } = &spec.packing();
    let key = PackingKey {
        format: "silo-packing-v1",
        engine_version: crate::ENGINE_VERSION,
        material,
        cell: BoxKey::of(cell),
        protocol: SettleKey::of(protocol),
    };
    canonical_sha256(&serde_json::to_value(&key).expect("a packing key serialises"))
}
#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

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

    /// A value changed as the spec-key test changes it.
    fn bumped(v: &serde_json::Value) -> serde_json::Value {
        match v {
            serde_json::Value::Number(n) if n.is_u64() => (n.as_u64().unwrap() + 1).into(),
            serde_json::Value::Number(n) => (n.as_f64().unwrap() * 1.5 + 1e-9).into(),
            other => panic!("{other}"),
        }
    }

    /// The packing key is the settling's share of the protocol, as a type: every field
    /// of that share (a field added to it included, since the test walks its
    /// serialisation) changes the key, and every other field of the protocol leaves it.
    #[test]
    fn the_packing_key_holds_the_pour_and_settling_fields() {
        let loaded = crate::manifest::load(Path::new("experiments/fig3_discharge.ron")).unwrap();
        let plan = loaded.plan("smoke").unwrap();
        let spec = &plan.realisations[0];
        let base = packing_key(spec);
        let share = serde_json::to_value(SettleKey::of(&spec.protocol)).unwrap();
        let value = serde_json::to_value(&spec.protocol).unwrap();
        for field in share.as_object().unwrap().keys() {
            assert!(value.get(field).is_some(), "{field} is not the protocol's");
        }
        let mut settling = 0;
        for field in value.as_object().unwrap().keys() {
            let mut v = value.clone();
            v[field] = bumped(&v[field]);
            let mut changed = spec.clone();
            changed.protocol = serde_json::from_value(v).unwrap();
            let in_key = share.get(field).is_some();
            assert_eq!(packing_key(&changed) != base, in_key, "protocol.{field}");
            settling += usize::from(in_key);
        }
        assert_eq!(settling, 10);
        let mut open = spec.clone();
        open.protocol.stop_at_window = true;
        assert_eq!(packing_key(&open), base, "stop_at_window");
        open.protocol.clogging = Some(crate::protocol::Clogging {
            avalanches: 5,
            exit_sample: None,
        });
        assert_eq!(packing_key(&open), base, "clogging");
    }

    /// The clogging protocol enters a realisation's key only where it is set: a spec
    /// without it has the key it had before the field existed (its protocol serialises
    /// without it), and setting it, or changing its target, changes the key.
    #[test]
    fn the_clogging_protocol_is_in_the_key_only_where_set() {
        let loaded = crate::manifest::load(Path::new("experiments/fig3_discharge.ron")).unwrap();
        let plan = loaded.plan("smoke").unwrap();
        let mut spec = plan.realisations[0].clone();
        let value = serde_json::to_value(&spec.protocol).unwrap();
        assert!(value.get("clogging").is_none());
        let base = spec_sha256(&plan, &spec);
        spec.protocol.clogging = Some(crate::protocol::Clogging {
            avalanches: 5,
            exit_sample: None,
        });
        let five = spec_sha256(&plan, &spec);
        spec.protocol.clogging = Some(crate::protocol::Clogging {
            avalanches: 6,
            exit_sample: None,
        });
        let six = spec_sha256(&plan, &spec);
        assert!(base != five && five != six && base != six);
    }

    /// Every field of the frames' share of the key changes a realisation's key (the
    /// test walks the serialised share, so a field added to it is walked too).
    #[test]
    fn every_field_of_the_frames_key_changes_the_key() {
        let loaded = crate::manifest::load(Path::new("experiments/fig3_discharge.ron")).unwrap();
        let mut plan = loaded.plan("smoke").unwrap();
        plan.frames.profile_window = Some((0.2, 0.8));
        let spec = plan.realisations[0].clone();
        let spec = RealisationSpec {
            profiles: true,
            ..spec
        };
        let base = spec_sha256(&plan, &spec);
        let share = serde_json::to_value(FramesKey::of(&plan.frames, true)).unwrap();
        let fields: Vec<&String> = share.as_object().unwrap().keys().collect();
        assert_eq!(fields, ["count", "interval", "profile_window", "skip"]);
        for field in fields {
            let mut changed = plan.clone();
            match field.as_str() {
                "count" => changed.frames.count += 1,
                "interval" => changed.frames.interval *= 1.5,
                "profile_window" => changed.frames.profile_window = Some((0.1, 0.8)),
                "skip" => changed.frames.skip += 1,
                other => panic!("frames.{other}: add it to this test"),
            }
            assert_ne!(spec_sha256(&changed, &spec), base, "frames.{field}");
        }
        // Which replicas take profiles or write MCAP enters as the spec's own flags.
        let mut changed = plan.clone();
        changed.frames.mcap_realisations += 1;
        changed.frames.profile_realisations += 1;
        assert_eq!(spec_sha256(&changed, &spec), base);
    }
}
