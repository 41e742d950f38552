//! The batched contact law (`silo::engine::kernel`) against the one-contact law it replaces for
//! grains of one size: a flowing silo and a draining hopper, stepped both ways, must
//! stay the same bits, step after step; and the same bits on 1, 2 and 3 threads
//! (`silo::engine::parts`).

mod common;
use common::*;
use silo::engine::geometry::{Cell, Container};
use silo::engine::material::Material;
use silo::engine::scene::{Params, Scene};
use silo::fixture::{load, silo_5k_flowing_scene};
use silo::pour::pour;
use std::path::Path;

fn same_bits_both_ways(base: Scene, steps: usize, every: usize) {
    let mut batched = base.clone();
    let mut one = base;
    one.set_one_by_one(true);
    for k in 0..steps {
        batched.step().expect("batched step");
        one.step().expect("one-by-one step");
        if k % every == every - 1 {
            assert_eq!(batched.state_hash(), one.state_hash(), "step {k}");
        }
    }
    assert_eq!(batched.state_hash(), one.state_hash());
    assert!(
        batched.removed > 0,
        "no grain left: the removal path was not run"
    );
}

#[test]
fn flowing_silo_is_the_same_bits_batched_and_one_by_one() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/fixtures/silo_5k_flowing.bin");
    let scene = silo_5k_flowing_scene(load(&path).expect("fixture"));
    // 0.004 s: several list rebuilds, grains leaving through the outlet.
    same_bits_both_ways(scene, 3000, 500);
}

/// 120 grains of material `m` poured into a 12 d hopper at 45° with a 3 d outlet,
/// open: inclined walls, side walls, the outlet's corner, every kind of wall.
fn draining_hopper(m: Material) -> Scene {
    let cell = Cell::new(Container::Hopper, 12.0 * D, 1.1 * D, 3.0 * D, 45.0, 0.0, D).unwrap();
    let grains = pour(&cell, &m, 120, D, 5, 0.05).unwrap();
    let mut s = Scene::new(
        grains,
        cell.walls(false),
        None,
        m,
        Params::for_grains(&m, D, 0.1),
    );
    s.params.remove_below = Some(cell.lip_z() - 2.0 * D);
    s
}

#[test]
fn draining_hopper_is_the_same_bits_batched_and_one_by_one() {
    same_bits_both_ways(draining_hopper(material(0.5, 0.5)), 20000, 2000);
}

/// A material per wall kind, each unlike the others and the grains': glass-like
/// plates, a rigid floor, elastic side walls.
fn walls_of_three_materials() -> Material {
    use silo::engine::material::{Elasticity, WallKinds, WallMaterial};
    let elastic = |young, poisson| Elasticity::Elastic { young, poisson };
    let wall = |elasticity, restitution, friction| {
        Some(WallMaterial {
            elasticity,
            restitution,
            friction,
        })
    };
    Material {
        wall_kinds: WallKinds {
            plates: wall(elastic(6.3e10, 0.23), 0.9, 0.2),
            floor: wall(Elasticity::Rigid, 0.4, 0.6),
            sides: wall(elastic(1e9, 0.3), 0.7, 0.3),
        },
        ..material(0.5, 0.5)
    }
}

/// Walls whose kinds have different materials, each contact evaluated with its own
/// wall's constants: the flowing silo (plates staged in vector registers, and the
/// floor) and the draining hopper (every kind) stay the same bits batched and one
/// contact at a time, and the silo on 1 and 2 threads; the materials act (another
/// state than the grains' material gives).
#[test]
fn walls_of_several_materials_are_the_same_bits_batched_and_one_by_one() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/fixtures/silo_5k_flowing.bin");
    let base = silo_5k_flowing_scene(load(&path).expect("fixture"));
    let mut kinds = base.clone();
    kinds.set_material(walls_of_three_materials());
    let c = kinds.wall_contacts();
    assert!(c[0] == c[1] && c[0] != c[2], "plates alike, floor not");
    let mut runs = vec![];
    for threads in [1, 2] {
        let (mut s, mut uniform) = (kinds.clone(), base.clone());
        s.set_threads_and_parts(threads, threads).expect("threads");
        s.run_steps(400).expect("steps");
        uniform.run_steps(400).expect("steps");
        assert_ne!(
            s.state_hash(),
            uniform.state_hash(),
            "the wall materials act"
        );
        runs.push(s.state_hash());
    }
    assert_eq!(runs[0], runs[1], "2 threads");
    same_bits_both_ways(kinds, 3000, 500);

    let s = draining_hopper(walls_of_three_materials());
    let c = s.wall_contacts();
    assert!(
        c[2] != c[0] && c[3] != c[0] && c[3] != c[2],
        "three materials"
    );
    same_bits_both_ways(s, 20000, 2000);
}

/// Every wall kind given the grains' own material, and `wall` too, is one material:
/// the flowing silo gives the bits of walls without a material of their own.
#[test]
fn walls_all_of_the_grains_material_give_the_bits_of_no_wall_material() {
    use silo::engine::material::WallKinds;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/fixtures/silo_5k_flowing.bin");
    let mut plain = silo_5k_flowing_scene(load(&path).expect("fixture"));
    assert_eq!(*plain.material(), Material::PAPER);
    let mut given = plain.clone();
    let own = Some(Material::PAPER.walls());
    given.set_material(Material {
        wall: own,
        wall_kinds: WallKinds {
            plates: own,
            floor: own,
            sides: own,
        },
        ..Material::PAPER
    });
    plain.run_steps(300).expect("steps");
    given.run_steps(300).expect("steps");
    assert_eq!(plain.state_hash(), given.state_hash());
}

#[test]
fn flowing_silo_is_the_same_bits_on_one_two_and_three_threads() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/fixtures/silo_5k_flowing.bin");
    let base = silo_5k_flowing_scene(load(&path).expect("fixture"));
    let mut hashes = vec![];
    // Cut into as many parts as threads whatever this machine's cores (`set_threads`
    // would cut three threads on two cores into two parts).
    for threads in [1, 2, 3] {
        let mut s = base.clone();
        s.set_threads_and_parts(threads, threads).expect("threads");
        assert_eq!((s.threads(), s.parts()), (threads, threads));
        let mut trail = vec![];
        for _ in 0..4 {
            s.run_steps(400).expect("steps");
            trail.push(s.state_hash());
        }
        assert!(s.removed > 0, "no grain left: the removal path was not run");
        hashes.push(trail);
    }
    assert_eq!(hashes[0], hashes[1], "2 threads");
    assert_eq!(hashes[0], hashes[2], "3 threads");
}

/// Every `#[target_feature(enable = …)]` in the engine enables only features that the
/// run-time check of its path detects: an AVX-512 path only features of
/// `AVX512_FEATURES` (all detected before `Isa::Avx512` is reported), any other only
/// those of `AVX2_FEATURES`. Fails when a feature is added to an attribute alone.
#[test]
fn every_enabled_feature_is_detected_before_its_path_runs() {
    use silo::engine::isa::{AVX2_FEATURES, AVX512_FEATURES};
    // Every source file, so that a path added anywhere is checked.
    fn sources(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                sources(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let mut files = vec![];
    sources(std::path::Path::new("src"), &mut files);
    files.sort();
    let mut seen = 0;
    for file in &files {
        let file = file.display();
        let text = std::fs::read_to_string(file.to_string()).unwrap();
        for (at, _) in text.match_indices("#[target_feature(") {
            let rest = &text[at..];
            let start = rest.find("enable = \"").unwrap() + "enable = \"".len();
            let list = &rest[start..start + rest[start..].find('"').unwrap()];
            let features: Vec<&str> = list.split(',').map(str::trim).collect();
            let allowed: &[&str] = if features.iter().any(|f| f.starts_with("avx512")) {
                &AVX512_FEATURES
            } else {
                &AVX2_FEATURES
            };
            for f in &features {
                assert!(
                    allowed.contains(f),
                    "{file}: `{f}` enabled but not detected"
                );
            }
            seen += 1;
        }
    }
    assert!(seen >= 4, "found {seen} target_feature attributes");
    // build.rs, which marks the vector-staging tests ignored where a feature is
    // missing, checks the AVX2 list (it cannot import it).
    let build = std::fs::read_to_string("build.rs").unwrap();
    let checked = build.matches("has!(\"").count();
    assert_eq!(
        checked,
        AVX2_FEATURES.len(),
        "build.rs checks {checked} features"
    );
    for f in AVX2_FEATURES {
        assert!(
            build.contains(&format!("has!(\"{f}\")")),
            "build.rs does not check {f}"
        );
    }
    // What this processor has, for the test log.
    println!(
        "isa: {:?}; missing for AVX-512: {:?}",
        silo::engine::isa::Isa::detect(),
        AVX512_FEATURES
            .iter()
            .filter(|f| !silo::engine::isa::has_feature(f))
            .collect::<Vec<_>>()
    );
}
