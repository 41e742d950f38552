//! The scale study's tests: the Garwood interval, the equivalence verdicts, the profile
//! and noise distances, shared packings, pooling.

use super::*;
use crate::analysis::profiles::Profile;
use crate::analysis::stats::{poisson_interval, Estimate};
use crate::analysis::stats::{welch_df, Equivalence};
use crate::analysis::System;
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::record::Record;

#[test]
fn garwood_interval_matches_known_values() {
    // Standard table values (95%): k = 0 → [0, 3.689]; k = 1 → [0.0253, 5.572];
    // k = 10 → [4.795, 18.39].
    let (lo, hi) = poisson_interval(0, 0.95);
    assert_eq!(lo, 0.0);
    assert!((hi - 3.689).abs() < 1e-3, "{hi}");
    let (lo, hi) = poisson_interval(1, 0.95);
    assert!(
        (lo - 0.0253).abs() < 1e-4 && (hi - 5.572).abs() < 1e-3,
        "{lo} {hi}"
    );
    let (lo, hi) = poisson_interval(10, 0.95);
    assert!(
        (lo - 4.795).abs() < 1e-3 && (hi - 18.39).abs() < 1e-2,
        "{lo} {hi}"
    );
}

#[test]
fn equivalence_needs_a_narrow_interval_inside_the_margin() {
    let e = |value, se, df| Estimate { value, se, df };
    assert_eq!(
        e(0.0, 0.005, 20.0).equivalence(0.03),
        Equivalence::Equivalent
    );
    assert_eq!(
        e(0.05, 0.005, 20.0).equivalence(0.03),
        Equivalence::Different
    );
    assert_eq!(
        e(0.0, 0.05, 20.0).equivalence(0.03),
        Equivalence::Unresolved
    );
    assert_eq!(
        e(0.0, Real::NAN, 0.0).equivalence(0.03),
        Equivalence::NotTestable
    );
    // Inside the margin but not surely so: not resolved; surely off zero: different.
    assert_eq!(
        e(0.02, 0.01, 20.0).equivalence(0.03),
        Equivalence::Unresolved
    );
    assert_eq!(
        e(0.025, 0.01, 20.0).equivalence(0.03),
        Equivalence::Different
    );
}

#[test]
fn profile_distance_is_relative_and_limited_to_the_centre() {
    let d = 1e-3;
    let prof = |v: Vec<Real>| Profile {
        system: System::of_parts(Container::Silo, 5.5, 0.0),
        realisations: 1,
        x: (0..v.len()).map(|b| (b as Real + 0.5) * 0.5 * d).collect(),
        slices: vec![0.0, 2.0 * d],
        vz: vec![v.clone()],
        vx: vec![v.clone()],
        vz_se: vec![vec![Real::NAN; v.len()]],
        vx_se: vec![vec![Real::NAN; v.len()]],
        each_vz: vec![],
        window: None,
    };
    let a = prof(vec![1.0; 20]);
    assert_eq!(profile_distance(&a, &a, 0, d), 0.0);
    // 10% higher everywhere: 0.1; a change beyond 5 d does not count.
    let mut b = vec![1.1; 20];
    b[15] = 100.0;
    assert!((profile_distance(&prof(b), &a, 0, d) - 0.1).abs() < 1e-12);
}

#[test]
fn welch_df_of_equal_parts_adds_up() {
    assert!((welch_df(&[(1.0, 5.0), (1.0, 5.0)]) - 10.0).abs() < 1e-12);
    assert!(welch_df(&[(1.0, 5.0), (1.0, 0.0)]).is_nan());
}

/// A record for the tests: a silo's seed is its replica (one packing per replica),
/// a hopper's its own.
fn rec(variant: Option<&str>, c: &str, d: Real, a: Real, replica: u32, w: Option<Real>) -> Record {
    let seed = if c == "silo" {
        replica as u64
    } else {
        100 + replica as u64
    };
    crate::analysis::synthetic::record(variant, c, d, a, replica, seed, w)
}

/// Shared packings (issue #37 item 6): two silo systems on the same four packings
/// and a hopper on its own four pool with 3 + 3 df (packings less one per group),
/// not the runs' 9; the silo's W(α)/W(0) is the mean of the ratios within each
/// packing, with a jammed partner's replica dropped and counted.
#[test]
fn shared_packings_are_paired_and_counted_once() {
    let w0 = [1.00, 1.05, 0.97, 1.02];
    let mut records = vec![];
    for (r, &w) in w0.iter().enumerate() {
        let r = r as u32;
        records.push(rec(None, "silo", 5.5, 0.0, r, (r != 3).then_some(w)));
        records.push(rec(
            None,
            "silo",
            5.5,
            45.0,
            r,
            Some(1.2 * w * (1.0 + 0.001 * r as Real)),
        ));
        records.push(rec(
            None,
            "hopper",
            5.5,
            45.0,
            r,
            Some(1.25 + 0.01 * r as Real),
        ));
    }
    let sc = scenes(&records);
    let p = &sc[0].pooling;
    assert_eq!((p.df, p.df_runs, p.packings), (6, 8, 8), "{p:?}");
    let s = sc[0]
        .systems
        .iter()
        .find(|s| s.rates.system.angle_deg == 45.0 && s.rates.system.container == Container::Silo)
        .unwrap();
    assert_eq!(s.ratio_pairs, Some((3, 1)));
    let want = (0..3)
        .map(|r| 1.2 * (1.0 + 0.001 * r as Real))
        .sum::<Real>()
        / 3.0;
    let e = s.ratio.unwrap();
    assert!((e.value - want).abs() < 1e-12 && e.df == 2.0, "{e:?}");
    // The packing effect cancels in the pairs: the ratio's error is far below the
    // 2.5% scatter of W itself.
    assert!(e.se < 0.002, "{e:?}");
    // The hopper's ratio to the flat silo is of independent means (no pairs).
    let h = sc[0]
        .systems
        .iter()
        .find(|s| s.rates.system.container == Container::Hopper)
        .unwrap();
    assert!(h.ratio.is_some() && h.ratio_pairs.is_none());
}

/// Pooling only where Bartlett's test does not reject equal relative scatter:
/// scatters of 1% and 8% over 12 runs each are each system's own.
#[test]
fn unequal_scatter_is_not_pooled() {
    let mut rng = crate::rng::Stream::new(5);
    let mut records = vec![];
    for r in 0..12u32 {
        records.push(rec(
            None,
            "hopper",
            5.5,
            45.0,
            r,
            Some(1.0 + 0.01 * rng.normal()),
        ));
        records.push(rec(
            None,
            "hopper",
            5.5,
            70.0,
            r,
            Some(1.0 + 0.08 * rng.normal()),
        ));
    }
    let sc = scenes(&records);
    assert!(!sc[0].pooling.pooled, "{:?}", sc[0].pooling);
    assert!(sc[0].pooling.bartlett.unwrap().2 < 0.001);
    for s in &sc[0].systems {
        assert_eq!(s.rates.df, 11);
        assert!((s.rates.se - s.rates.se_own).abs() < 1e-15);
    }
    // Equal scatter pools.
    let mut records = vec![];
    for r in 0..12u32 {
        for a in [45.0, 70.0] {
            records.push(rec(
                None,
                "hopper",
                5.5,
                a,
                r,
                Some(1.0 + 0.03 * rng.normal()),
            ));
        }
    }
    assert!(scenes(&records)[0].pooling.pooled);
}

/// The noise beside a profile distance: √(2/π) √(se₁² + se₂²) per bin over Σ v.
#[test]
fn the_noise_distance_comes_from_the_standard_errors() {
    let d = 1e-3;
    let prof = |se: Real| Profile {
        system: System::of_parts(Container::Silo, 5.5, 0.0),
        realisations: 4,
        x: (0..20).map(|b| (b as Real + 0.5) * 0.5 * d).collect(),
        slices: vec![0.0, 2.0 * d],
        vz: vec![vec![1.0; 20]],
        vx: vec![vec![1.0; 20]],
        vz_se: vec![vec![se; 20]],
        vx_se: vec![vec![se; 20]],
        each_vz: vec![],
        window: None,
    };
    let n = noise_distance(&prof(0.03), &prof(0.04), 0, d);
    assert!(
        (n - (2.0 / std::f64::consts::PI).sqrt() * 0.05).abs() < 1e-12,
        "{n}"
    );
    assert!(noise_distance(&prof(Real::NAN), &prof(0.04), 0, d).is_nan());
}
