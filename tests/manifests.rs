//! Manifests: every bad input stops before any computation with a message naming the
//! file, the place and the allowed range; each case is a file in `tests/bad_manifests/`
//! with its message pinned in `snapshots/`.

use silo::manifest::load;
use std::path::Path;

/// The smoke tier's plan of a manifest's edited text.
fn smoke_plan(text: &str, path: &Path) -> silo::manifest::Plan {
    let l = silo::manifest::Loaded {
        manifest: silo::manifest::parse(text, path).unwrap(),
        path: path.into(),
        bytes: vec![],
    };
    l.plan("smoke").unwrap()
}

fn message(name: &str) -> String {
    let path = Path::new("tests/bad_manifests").join(name);
    match load(&path) {
        Ok(_) => panic!("{name} was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_manifests_are_rejected_with_clear_messages() {
    let mut names: Vec<String> = std::fs::read_dir("tests/bad_manifests")
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(names.len() >= 10);
    for name in names {
        let msg = message(&name);
        assert!(msg.starts_with("tests/bad_manifests/"), "{msg}");
        insta::with_settings!({snapshot_path => "../snapshots", prepend_module_to_snapshot => false}, {
            insta::assert_snapshot!(format!("bad_manifest__{}", name.trim_end_matches(".ron")), msg);
        });
    }
}

#[test]
fn a_tier_that_does_not_exist_is_refused_before_running() {
    let loaded = load(Path::new("experiments/fig3_discharge.ron")).unwrap();
    let err = loaded.plan("huge").unwrap_err().to_string();
    insta::with_settings!({snapshot_path => "../snapshots", prepend_module_to_snapshot => false}, {
        insta::assert_snapshot!("bad_manifest__tier_that_does_not_exist", err);
    });
    // The command line refuses it before running anything, with exit code 2.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_silo"))
        .args([
            "run",
            "experiments/fig3_discharge.ron",
            "--tier",
            "huge",
            "--out",
        ])
        .arg(std::env::temp_dir().join("silo-no-such-tier"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("tier `huge` does not exist"));
    assert!(
        !std::env::temp_dir().join("silo-no-such-tier").exists(),
        "nothing written"
    );
}

#[test]
fn every_manifest_loads_and_its_paper_tier_has_the_papers_counts() {
    // 91 realisations for D = 5, 5.5, 6 d, 21 for 6.5 and 7 d, 15 angles 0°–70°.
    let rates = load(Path::new("experiments/fig4_5_rates.ron")).unwrap();
    let plan = rates.plan("paper").unwrap();
    assert!(plan.reductions.is_empty());
    let silo = plan
        .realisations
        .iter()
        .filter(|r| r.container == silo::engine::geometry::Container::Silo)
        .count();
    let hopper = plan.realisations.len() - silo;
    assert_eq!(silo, 3 * 15 * 91 + 2 * 15 * 21);
    assert_eq!(hopper, 3 * 15 * 91);
    // With Fig. 3's and Figs. 6–8's manifests the experiments cover the paper's systems.
    for name in ["fig3_discharge", "fig4_5_rates", "fig6_8_profiles"] {
        let l = load(&Path::new("experiments").join(format!("{name}.ron"))).unwrap();
        assert_eq!(l.manifest.name, name);
        for tier in ["smoke", "quick", "paper"] {
            let p = l.plan(tier).unwrap();
            assert!(!p.realisations.is_empty(), "{name} {tier}");
            // Indices are dense and seeds are distinct.
            let mut seeds: Vec<u64> = p.realisations.iter().map(|r| r.protocol.seed).collect();
            seeds.sort();
            seeds.dedup();
            assert_eq!(seeds.len(), p.realisations.len());
            assert!(p.realisations.iter().enumerate().all(|(k, r)| r.index == k));
            if tier != "paper" {
                assert!(
                    !p.reductions.is_empty(),
                    "{name} {tier} must list its reductions"
                );
            }
        }
    }
}

#[test]
fn seeds_do_not_depend_on_the_tier() {
    // The same system and replica draws the same pour in every tier.
    let l = load(Path::new("experiments/fig3_discharge.ron")).unwrap();
    let paper = l.plan("paper").unwrap();
    let smoke = l.plan("smoke").unwrap();
    for s in &smoke.realisations {
        let p = paper
            .realisations
            .iter()
            .find(|p| {
                p.container == s.container
                    && p.outlet_d == s.outlet_d
                    && p.angle_deg == s.angle_deg
                    && p.replica == s.replica
            })
            .unwrap();
        assert_eq!(p.protocol.seed, s.protocol.seed);
    }
}

#[test]
fn speed_accuracy_reference_is_the_papers_scene_at_a_twentieth_of_the_rayleigh_time() {
    let l = load(Path::new("experiments/speed_accuracy.ron")).unwrap();
    let p = l.plan("paper").unwrap();
    assert!(p.reductions.is_empty());
    let refs: Vec<_> = p
        .realisations
        .iter()
        .filter(|r| r.variant.is_none())
        .collect();
    // Three systems at D = 5.5 d, and the full tier's silo at D = 6.5 d, 0° and 45°.
    assert_eq!(refs.len(), 3 * 20 + 2 * 20);
    for r in &refs {
        assert_eq!(r.protocol.grains, 6000);
        assert_eq!(r.protocol.end_count, 1000);
        assert_eq!(r.protocol.dt_fraction, 0.05);
        assert!((r.cell.width - 0.06).abs() < 1e-15);
        assert!(r.outlet_d == 5.5 || r.outlet_d == 6.5);
        assert_eq!(r.material, silo::engine::material::Material::PAPER);
        assert!(r.start.is_none());
    }
    let full = l.plan("full").unwrap();
    let full_variants = l.manifest.tiers["full"].variants.clone().unwrap();
    let of = |v: &str| {
        p.realisations
            .iter()
            .find(|r| r.variant.as_deref() == Some(v))
            .unwrap_or_else(|| panic!("{v}"))
    };
    // A softer material, with the time step a fixed fraction of its Rayleigh time.
    assert_eq!(of("young0.1").material.young, 1e7);
    assert_eq!(of("young0.1").protocol.dt_fraction, 0.05);
    // A narrower cell keeps the column's height: grains and end count scale with it.
    let w = of("width0.75");
    assert!((w.cell.width - 0.045).abs() < 1e-15);
    assert_eq!((w.protocol.grains, w.protocol.end_count), (4500, 750));
    let g = of("grains0.67");
    assert_eq!((g.protocol.grains, g.protocol.end_count), (4000, 667));
    assert!((of("removal2").protocol.removal_depth - 2e-3).abs() < 1e-15);
    // Every variant but common random numbers runs on the silo at α = 0 only, and its
    // replicas keep the reference's seeds.
    for r in p.realisations.iter().filter(|r| r.variant.is_some()) {
        if full_variants.contains(r.variant.as_ref().unwrap()) {
            // The full tier's: the silo at D = 6.5 d, both angles; a paired one starts
            // from its reference replica's packing.
            assert_eq!(
                (r.container, r.outlet_d),
                (silo::engine::geometry::Container::Silo, 6.5)
            );
            let paired = r.variant.as_deref().unwrap().starts_with("p-");
            assert_eq!(r.start.is_some(), paired, "{}", r.stem());
            continue;
        }
        if r.variant.as_deref() == Some("crn") {
            assert_eq!(r.container, silo::engine::geometry::Container::Silo);
            continue;
        }
        assert_eq!(
            (r.container, r.angle_deg),
            (silo::engine::geometry::Container::Silo, 0.0)
        );
        let twin = refs
            .iter()
            .find(|q| q.angle_deg == 0.0 && q.container == r.container && q.replica == r.replica)
            .unwrap();
        assert_eq!(twin.protocol.seed, r.protocol.seed);
    }
    // The quick tier runs every variant but the full tier's, the full tier those only,
    // on its one outlet, each replica of the two angles from one packing.
    let quick = l.plan("quick").unwrap();
    for v in &l.manifest.variants {
        let runs = |plan: &silo::manifest::Plan| {
            plan.realisations
                .iter()
                .any(|r| r.variant.as_ref() == Some(&v.name))
        };
        let in_full = full_variants.contains(&v.name);
        assert_eq!(runs(&quick), !in_full, "{}", v.name);
        assert_eq!(runs(&full), in_full, "{}", v.name);
    }
    assert!(full.realisations.iter().all(|r| r.outlet_d == 6.5));
    // One packing per replica for the reference and every paired knob; an
    // independent knob at full width (the time step from the pour on) settles its own,
    // one per replica too.
    let packings = |paired: bool| -> std::collections::BTreeSet<String> {
        full.realisations
            .iter()
            .filter(|r| r.protocol.grains == 6000)
            .filter(|r| r.variant.is_none() || r.start.is_some() == paired)
            .map(silo::record::packing_key)
            .collect()
    };
    assert_eq!(
        packings(true).len(),
        6,
        "one packing per replica at full width"
    );
    let own = packings(false);
    assert_eq!(
        own.len(),
        12,
        "the independent knob's 6 and the reference's 6"
    );
    assert!(packings(true).is_subset(&own));
}

/// The figures' `full` tier (#36) runs the model the full-scale speed–accuracy chart
/// names (`results/full/REPORT.md`: half the width at 0.4 T_R, its own packing): every
/// realisation of it has that knob's protocol, cell and material, but for its seed, so
/// that neither can drift from the other.
#[test]
fn the_full_tier_of_the_figures_is_the_charts_chosen_model() {
    let chart = load(Path::new("experiments/speed_accuracy.ron")).unwrap();
    let chart_full = chart.plan("full").unwrap().realisations;
    let knob = |name: &str| {
        chart_full
            .iter()
            .find(|r| r.variant.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("the chart's {name}"))
            .clone()
    };
    let model = knob("width0.5-dt0.4");
    assert!(model.start.is_none(), "the model settles its own packing");
    assert_eq!(
        (model.protocol.grains, model.protocol.dt_fraction),
        (3000, 0.4)
    );
    let mut planned = 0;
    for name in ["fig3_discharge", "fig4_5_rates", "fig6_8_profiles"] {
        let l = load(&Path::new("experiments").join(format!("{name}.ron"))).unwrap();
        let full = l.plan("full").unwrap();
        assert!(!full.realisations.is_empty(), "{name}");
        for r in &full.realisations {
            let mut p = r.protocol.clone();
            p.seed = model.protocol.seed;
            assert_eq!(p, model.protocol, "{name}: {}", r.stem());
            assert_eq!(r.cell.width, model.cell.width, "{name}: {}", r.stem());
            assert_eq!(r.cell.gap, model.cell.gap, "{name}: {}", r.stem());
            assert_eq!(
                r.cell.bevel_run,
                model.cell.bevel_run,
                "{name}: {}",
                r.stem()
            );
            assert_eq!(r.material, model.material, "{name}: {}", r.stem());
            assert!(
                r.start.is_none() && r.variant.is_none(),
                "{name}: {}",
                r.stem()
            );
        }
        planned += full.realisations.len();
    }
    // The check of the model where it extrapolates runs that very model against the
    // full width at the same time step from the pour on (the chart's dt0.4-own).
    let check = load(Path::new("experiments/model_check.ron")).unwrap();
    let own = knob("dt0.4-own");
    let runs = check.plan("full").unwrap().realisations;
    assert_eq!(
        runs.len(),
        2 * 4 * 8,
        "4 systems, 8 replicas, reference and model"
    );
    for r in &runs {
        let twin = if r.variant.is_some() { &model } else { &own };
        let mut p = r.protocol.clone();
        p.seed = twin.protocol.seed;
        assert_eq!(p, twin.protocol, "model_check: {}", r.stem());
        assert_eq!(r.cell.width, twin.cell.width, "model_check: {}", r.stem());
        assert_eq!(r.material, twin.material, "model_check: {}", r.stem());
    }
    // Figs. 4–5: 3 silo and 3 hopper outlets at 3 angles, 24 each, and the silo's 6.5
    // and 7 d at the paper's 21 (a tier never runs more than the paper); Figs. 6–8:
    // 3 × 6 × 6; Fig. 3: 2 containers × 4 angles × 3.
    assert_eq!(planned, (6 * 24 + 2 * 21) * 3 + 3 * 6 * 6 + 2 * 4 * 3);
}

#[test]
fn tiers_and_variants_set_the_same_values_variants_last() {
    // Tier and Variant share one overrides type: a tier may set what only a variant
    // could (the time step), a variant what only a tier could (grains), and the
    // variant's value wins where both set one.
    let path = Path::new("experiments/speed_accuracy.ron");
    let text = std::fs::read_to_string(path).unwrap();
    // The smoke tier is the one of 150 grains.
    let tier_dt = "set: (\n                dt_fraction: 0.07,\n                grains: 150,";
    assert!(
        text.contains("set: (\n                grains: 150,"),
        "the smoke tier moved"
    );
    let text = text.replacen("set: (\n                grains: 150,", tier_dt, 1);
    let text = text.replacen(
        "(name: \"dt0.2\", knob: \"time step\", value: \"0.2 T_R\", systems: [0], realisations: 4, set: (dt_fraction: 0.2",
        "(name: \"dt0.2\", knob: \"time step\", value: \"0.2 T_R\", systems: [0], realisations: 4, set: (dt_fraction: 0.2, grains: 140, end_count: 50",
        1,
    );
    assert!(
        text.contains("grains: 140"),
        "the manifest's dt0.2 variant moved"
    );
    let plan = smoke_plan(&text, path);
    assert!(
        plan.reductions
            .iter()
            .any(|r| r == "time step (Rayleigh times): 0.05 → 0.07"),
        "{:?}",
        plan.reductions
    );
    let of = |v: Option<&str>| {
        plan.realisations
            .iter()
            .find(|r| r.variant.as_deref() == v)
            .unwrap()
            .protocol
            .clone()
    };
    let (reference, dt02) = (of(None), of(Some("dt0.2")));
    assert_eq!(reference.dt_fraction, 0.07);
    assert_eq!(dt02.dt_fraction, 0.2);
    assert_eq!(dt02.grains, 140);
    assert_eq!(reference.grains, 150);
}

/// docs/manifest.md is `silo manifest-reference`'s text, and names every field the
/// schema has: each key of a manifest that uses them all (speed_accuracy's variants and
/// tiers), every override, and every field of the material, cell, protocol, systems
/// and frames, as serde writes them.
#[test]
fn the_manifest_reference_is_generated_and_names_every_field() {
    let text = std::fs::read_to_string("docs/manifest.md").unwrap();
    assert_eq!(
        text,
        silo::manifest::reference(),
        "regenerate with `silo manifest-reference > docs/manifest.md`"
    );
    let l = load(Path::new("experiments/speed_accuracy.ron")).unwrap();
    let v = serde_json::to_value(&l.manifest).unwrap();
    let keys =
        |x: &serde_json::Value| -> Vec<String> { x.as_object().unwrap().keys().cloned().collect() };
    let check = |section: &str, names: Vec<String>| {
        let listed = silo::manifest::reference_fields(section);
        for k in names {
            assert!(
                listed.contains(&k.as_str()),
                "{section}: {k} is not in docs/manifest.md"
            );
        }
    };
    check("Top level", keys(&v));
    check("Material", keys(&v["material"]));
    check("Cell", keys(&v["cell"]));
    check("Protocol", keys(&v["protocol"]));
    check("Systems", keys(&v["systems"][0]));
    let mut frames = keys(&v["frames"]);
    frames.push("profile_window".into());
    check("Frames", frames);
    // A tier's and a variant's own fields (serde writes all of them, set or not).
    check("Tiers", keys(&v["tiers"]["quick"]));
    check("Variants", keys(&v["variants"][0]));
    // Every override is a protocol field, or the cell's width, under the same name, or
    // (the look at the exits) a field of the protocol's `clogging`.
    for o in silo::manifest::Overrides::fields() {
        let both = [
            silo::manifest::reference_fields("Protocol"),
            silo::manifest::reference_fields("Cell"),
        ]
        .concat();
        let nested = format!("clogging.{o}");
        assert!(
            both.contains(&o) || both.contains(&nested.as_str()),
            "override {o}"
        );
    }
}

/// Campaign folders hold version-1 copies of their manifests (`manifest.ron`) and resume
/// from them: `tests/manifests/v1/` keeps each experiment as it was before version 2,
/// and each reads as the very manifest its version-2 file in `experiments/` is.
#[test]
fn a_version_1_manifest_reads_as_its_version_2_form() {
    for name in [
        "fig3_discharge",
        "fig4_5_rates",
        "fig6_8_profiles",
        "scale",
        "speed_accuracy",
    ] {
        let file = format!("{name}.ron");
        let v1 = load(&Path::new("tests/manifests/v1").join(&file)).unwrap();
        let v2 = load(&Path::new("experiments").join(&file)).unwrap();
        assert!(String::from_utf8_lossy(&v1.bytes).contains("version: 1,"));
        assert!(String::from_utf8_lossy(&v2.bytes).contains("version: 2,"));
        assert_eq!(v1.manifest, v2.manifest, "{name}");
        for tier in v2.manifest.tiers.keys() {
            let (a, b) = (v1.plan(tier).unwrap(), v2.plan(tier).unwrap());
            assert_eq!(a.realisations, b.realisations, "{name} {tier}");
            assert_eq!(a.reductions, b.reductions, "{name} {tier}");
        }
    }
}

/// A variant's `friction` sets μ of its own realisations' material and of no other's,
/// so its records are new ones and the reference's stay as they were.
#[test]
fn a_friction_variant_changes_its_own_material_only() {
    let path = Path::new("experiments/speed_accuracy.ron");
    let text = std::fs::read_to_string(path).unwrap();
    let from = "(name: \"dt0.2\", knob: \"time step\", value: \"0.2 T_R\",";
    assert!(text.contains(from), "the manifest's dt0.2 variant moved");
    let text = text.replacen(from, &format!("{from} friction: 0.2,"), 1);
    let plan = smoke_plan(&text, path);
    let unchanged = silo::manifest::load(path).unwrap().plan("smoke").unwrap();
    for (r, before) in plan.realisations.iter().zip(&unchanged.realisations) {
        let mu = if r.variant.as_deref() == Some("dt0.2") {
            0.2
        } else {
            0.5
        };
        assert_eq!(r.material.friction, mu, "{:?}", r.variant);
        let (a, b) = (
            silo::record::spec_sha256(&plan, r),
            silo::record::spec_sha256(&unchanged, before),
        );
        assert_eq!(
            a == b,
            mu == 0.5,
            "{:?}: the key moves with μ only",
            r.variant
        );
    }
}

/// A wall material (`material.wall`, or a kind's in `material.wall_kinds`) is in the
/// key of every realisation it reaches, and only there: without it the key is what it
/// was, so every committed record keeps its key; a variant's Young's factor and
/// friction reach an elastic wall too, a kind's as `wall`'s.
#[test]
fn a_wall_material_is_in_the_key_only_where_set() {
    use silo::engine::material::{Elasticity, WallKind, WallMaterial};
    let path = Path::new("experiments/speed_accuracy.ron");
    let text = std::fs::read_to_string(path).unwrap();
    let from = "restitution: 0.5, friction: 0.5)";
    assert!(text.contains(from), "the manifest's material moved");
    let unchanged = silo::manifest::load(path).unwrap().plan("smoke").unwrap();
    let steel = "elastic(young: 2e11, poisson: 0.3)";
    let wall = |e: &str| format!("(elasticity: {e}, restitution: 0.9, friction: 0.3)");
    let cases = [
        (format!("wall: {}", wall("rigid")), vec!["wall"]),
        (format!("wall: {}", wall(steel)), vec!["wall"]),
        (
            format!(
                "wall_kinds: (plates: {}, floor: {})",
                wall(steel),
                wall("rigid")
            ),
            vec!["wall_kinds.plates", "wall_kinds.floor"],
        ),
        (
            format!(
                "wall: {}, wall_kinds: (sides: {})",
                wall("rigid"),
                wall(steel)
            ),
            vec!["wall", "wall_kinds.sides"],
        ),
    ];
    for (given, places) in cases {
        let with = format!("restitution: 0.5, friction: 0.5, {given})");
        let plan = smoke_plan(&text.replacen(from, &with, 1), path);
        for (r, before) in plan.realisations.iter().zip(&unchanged.realisations) {
            let walls: Vec<_> = r.material.wall_materials().collect();
            let at: Vec<&str> = walls.iter().map(|(at, _)| *at).collect();
            assert_eq!(at, places, "{given}");
            assert_eq!(before.material.wall_materials().count(), 0);
            for (_, w) in walls {
                assert_eq!((w.restitution, w.friction), (0.9, 0.3));
                if let Elasticity::Elastic { young, .. } = w.elasticity {
                    let factor = r.material.young / before.material.young;
                    assert_eq!(young, 2e11 * factor, "{:?}", r.variant);
                }
            }
            if given.contains("plates") {
                assert_eq!(r.material.wall_of(WallKind::Plates).friction, 0.3);
                assert_eq!(r.material.wall_of(WallKind::Sides), r.material.walls());
            }
            assert_ne!(
                silo::record::spec_sha256(&plan, r),
                silo::record::spec_sha256(&unchanged, before)
            );
            assert_ne!(
                silo::record::packing_key(r),
                silo::record::packing_key(before)
            );
        }
    }
    // Unset, neither is serialised (so no committed key moves).
    let json = serde_json::to_value(unchanged.realisations[0].material).unwrap();
    assert!(json.get("wall").is_none() && json.get("wall_kinds").is_none());
    // The reference names the wall material's fields, the elastic wall's among them.
    let w = WallMaterial {
        elasticity: Elasticity::Elastic {
            young: 2e11,
            poisson: 0.3,
        },
        restitution: 0.9,
        friction: 0.3,
    };
    let v = serde_json::to_value(w).unwrap();
    let mut names: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
    names.extend(
        v["elasticity"]["elastic"]
            .as_object()
            .unwrap()
            .keys()
            .cloned(),
    );
    let listed = silo::manifest::reference_fields("Wall material");
    for k in names {
        assert!(listed.contains(&k.as_str()), "Wall material: {k}");
    }
}

/// The reference names every wall kind, as serde writes them, and a bad kind's field
/// is refused naming it (`material.wall_kinds.plates.poisson`, in
/// `tests/bad_manifests/`).
#[test]
fn the_reference_names_every_wall_kind() {
    use silo::engine::material::{Material, WallKind, WallKinds};
    let w = Some(Material::PAPER.walls());
    let all = WallKinds {
        plates: w,
        floor: w,
        sides: w,
    };
    let v = serde_json::to_value(all).unwrap();
    let names: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(names.len(), WallKind::ALL.len());
    let listed = silo::manifest::reference_fields("Wall kinds");
    for kind in WallKind::ALL {
        assert!(names.contains(&&kind.name().to_string()), "{kind:?}");
        assert!(listed.contains(&kind.name()), "Wall kinds: {}", kind.name());
    }
    assert!(silo::manifest::reference_fields("Material").contains(&"wall_kinds"));
    assert!(message("wall_kinds_plates_poisson_above_half.ron")
        .contains("material.wall_kinds.plates.poisson = 0.73"));
}
