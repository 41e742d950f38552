//! The findings' tests: Holm over the table, the steps of the rise, the simulated power,
//! the C̃ and δk rows.

use super::*;
use crate::analysis::beverloo::Beverloo;
use crate::analysis::stats::Verdict;
use crate::analysis::stats::{Estimate, Evidence};
use crate::analysis::{pool, System, SystemRates};
use crate::engine::geometry::Container;
use crate::math::Real;

fn sys(c: Container, d: Real, a: Real) -> System {
    System::of_parts(c, d, a)
}

/// Rows from chosen evidence: Holm adjusts over the testable rows only, the
/// verdict follows the adjusted values, and a row that passes alone fails in a
/// family (p = 0.013 among 13 tests).
#[test]
fn holm_over_the_table_decides_the_verdicts() {
    let row = |f: Real, a: Real| Row {
        finding: "x".into(),
        paper: "y".into(),
        ours: "z".into(),
        test: "t".into(),
        power: Power::Text("—".into()),
        evidence: Some(Evidence {
            for_claim: f,
            against: a,
        }),
        why: String::new(),
    };
    let mut rows: Vec<Row> = (0..12).map(|_| row(1e-6, 1.0)).collect();
    rows.push(row(0.013, 1.0));
    let mut blank = row(1.0, 1.0);
    blank.evidence = None;
    blank.why = "reason".into();
    rows.push(blank);
    let v = verdicts(&rows);
    assert_eq!(v[0], Verdict::Reproduced);
    // Sorted last of 13: (13 − 13 + 1) × 0.013 = 0.013 < 0.05: still reproduced
    // after twelve tiny ones; alone among equals it would need 13 × 0.013.
    assert_eq!(v[12], Verdict::Reproduced);
    assert_eq!(v[13], Verdict::NotTestable);
    let mut rows: Vec<Row> = (0..12).map(|_| row(0.5, 1.0)).collect();
    rows.push(row(0.013, 1.0));
    let v = verdicts(&rows);
    assert_eq!(v[12], Verdict::Consistent, "13 × 0.013 = 0.169");
    assert_eq!(adjusted(&rows)[12].unwrap().for_claim, 13.0 * 0.013);
    // Contradicted wins over reproduced.
    let v = verdicts(&[row(1e-6, 1e-6)]);
    assert_eq!(v[0], Verdict::Contradicted);
    let t = table(&rows, None, &[]);
    assert!(
        t.contains("0.013 / 1.000 | 0.169 / 1.000 | consistent"),
        "{t}"
    );
}

fn rates_of(spec: &[(System, Real, &[Real])], sp: Real) -> Vec<SystemRates> {
    let mut v: Vec<SystemRates> = spec
        .iter()
        .map(|(s, w, z)| SystemRates::of_rates(*s, z.iter().map(|z| w * (1.0 + sp * z)).collect()))
        .collect();
    pool(&mut v);
    v
}

/// The monotonic rise uses every step of every outlet: one flat step among rising
/// ones makes it consistent; one falling step contradicts it.
#[test]
fn every_angle_step_enters_the_rise() {
    let z: &[Real] = &[-1.0, 0.0, 1.0, -0.5, 0.5];
    let s = |d, a| sys(Container::Silo, d, a);
    let base = [
        (s(5.0, 0.0), 1.0, z),
        (s(5.0, 45.0), 1.2, z),
        (s(5.0, 70.0), 1.4, z),
        (s(6.0, 0.0), 1.0, z),
        (s(6.0, 15.0), 1.0, z),
        (s(6.0, 45.0), 1.2, z),
    ];
    let r = rates_of(&base, 0.02);
    let steps = rise_steps(&r, Container::Silo);
    assert_eq!(steps.len(), 4, "{steps:?}");
    let e = all_up(&steps).unwrap();
    assert_eq!(e.verdict(0.05), Verdict::Consistent, "{e:?}");
    let mut falling = base;
    falling[4].1 = 0.8;
    let e = all_up(&rise_steps(&rates_of(&falling, 0.02), Container::Silo)).unwrap();
    assert_eq!(e.verdict(0.05), Verdict::Contradicted, "{e:?}");
    let mut rising = base;
    rising[4].1 = 1.1;
    let e = all_up(&rise_steps(&rates_of(&rising, 0.02), Container::Silo)).unwrap();
    assert_eq!(e.verdict(0.05), Verdict::Reproduced, "{e:?}");
    // A system with one run and no pooled scatter: not testable.
    let one = rates_of(
        &[(s(5.0, 0.0), 1.0, &[0.0]), (s(5.0, 45.0), 1.2, &[0.0])],
        0.02,
    );
    assert!(all_up(&rise_steps(&one, Container::Silo)).is_none());
}

/// Power by simulation of the test as implemented against the independent-steps
/// formula: with two outlets (one step) they agree within the simulation's error;
/// with three, the two steps share the middle outlet's ratio and are negatively
/// correlated, so both rising is rarer than the product of their powers.
#[test]
fn simulated_power_matches_the_formula_only_where_steps_are_independent() {
    let design = |outlets: &[Real]| RateModel {
        sp: 0.041,
        df: 96,
        k0: 1.33,
        design: outlets
            .iter()
            .flat_map(|&d| [0.0, 70.0].map(|a| (System::of_parts(Container::Silo, d, a), 8usize)))
            .chain((0..12).map(|k| (System::of_parts(Container::Hopper, 5.0, k as Real), 8usize)))
            .collect(),
    };
    let test = larger_test(Container::Silo);
    let share = |p: &[Real]| p.iter().filter(|&&x| x < 0.05).count() as Real / p.len() as Real;
    let two = design(&[5.0, 6.0]);
    assert_eq!(two.design.len(), 16);
    let sim = share(&two.simulate(&test, None, 4000, 1));
    let df = (16 * 7) as Real;
    let formula = RateModel {
        df: df as usize,
        ..two.clone()
    }
    .larger_formula(&[5.0, 6.0], 8.0);
    assert!(
        (sim - formula).abs() < 0.03,
        "one step: simulated {sim}, formula {formula}"
    );
    let three = design(&[5.0, 6.0, 7.0]);
    let sim = share(&three.simulate(&test, None, 4000, 2));
    let formula = RateModel {
        df: (18 * 7) as usize,
        ..three.clone()
    }
    .larger_formula(&[5.0, 6.0, 7.0], 8.0);
    assert!(
        sim < formula - 0.03,
        "two steps sharing a ratio: simulated {sim}, formula {formula}"
    );
    // More runs, more power; n for 80% is where the simulation says.
    let n = three.n_for_80(&test, 0.05).unwrap();
    let at = |n: usize| share(&three.simulate(&test, Some(n), 4000, 3));
    assert!(
        at(n + 2) >= 0.77 && at(n.saturating_sub(3).max(2)) < 0.8,
        "n = {n}"
    );
}

/// The C̃ row's edges: the stated test is the 95% interval inside ±10% of 1.32, so an
/// interval from 1.1877 is consistent and one from 1.1890 reproduced; wholly outside
/// is contradicted; no error is not testable.
#[test]
fn the_c_row_tests_its_interval_against_the_band() {
    let b = |c: Real, e: Real| Beverloo {
        angles: vec![0.0],
        c: vec![(c, e)],
        k_free: vec![(1.3, 0.1)],
        c_common: (c, e),
        k: vec![(1.3, 0.1)],
        dk: vec![(0.0, 0.0)],
        df: 207,
        ..Default::default()
    };
    let units = 1e9 / 1e3f64.powf(1.5) / 10.0;
    let t = crate::analysis::stats::t_quantile(0.975, 207.0);
    // An interval [lo, lo + 0.1699] in "cm".
    let row = |lo: Real| {
        let h = 0.08495;
        beverloo_rows(&b((lo + h) / units, h / t / units)).remove(0)
    };
    let v = |r: &Row| r.evidence.unwrap().verdict(0.05);
    assert_eq!(v(&row(1.1877)), Verdict::Consistent);
    assert_eq!(v(&row(1.1890)), Verdict::Reproduced);
    assert_eq!(v(&row(1.50)), Verdict::Contradicted);
    assert_eq!(
        v(&row(1.10)),
        Verdict::Consistent,
        "straddles the lower edge"
    );
    assert!(row(1.1877).test.contains("1.1880 – 1.4520"));
    assert!(
        row(1.1877).ours.contains("(1.1877 – 1.3576)"),
        "{}",
        row(1.1877).ours
    );
    let none = beverloo_rows(&b(4e-4, Real::NAN)).remove(0);
    assert!(none.evidence.is_none());
    // δk rows: the 95% interval inside 0.5 ± 10% (0.45 – 0.55) → reproduced; wholly
    // outside → contradicted; straddling an edge or too wide → consistent. A narrow
    // interval a few hundredths from 0.5 is inside the band, not a contradiction.
    let dk = |v: Real, e: Real| {
        let mut x = b(4e-4, 1e-5);
        x.angles = vec![0.0, 45.0, 70.0];
        x.dk = vec![(0.0, 0.0), (v, e), (0.9, 0.04)];
        beverloo_rows(&x).remove(1)
    };
    let w = |v: Real, h: Real| dk(v, h / t).evidence.unwrap().verdict(0.05);
    assert_eq!(w(0.47, 0.0199), Verdict::Reproduced);
    assert_eq!(w(0.47, 0.0201), Verdict::Consistent, "reaches below 0.45");
    assert_eq!(w(0.2, 0.09), Verdict::Contradicted);
    assert_eq!(w(0.3, 0.3), Verdict::Consistent);
    assert_eq!(w(0.56, 0.02), Verdict::Consistent, "straddles 0.55");
    assert_eq!(w(0.57, 0.0199), Verdict::Contradicted, "wholly above 0.55");
    let row = dk(0.47, 0.01);
    assert!(
        row.test.contains("inside 0.5 ± 10% (0.450 – 0.550"),
        "{}",
        row.test
    );
    assert!(matches!(row.power, Power::Band { centre, .. } if centre == 0.5));
}

/// The band rows' power: the normal approximation ([`band_power`]) against a
/// simulation of the verdict it predicts, estimates drawn about the paper's value with
/// their error and the row's own test ([`within`]) applied; and no power where the
/// interval is wider than the band.
#[test]
fn the_band_power_matches_a_simulation_of_its_test() {
    use crate::analysis::stats::within;
    let mut rng = crate::rng::Stream::new(5);
    let normal = |rng: &mut crate::rng::Stream| {
        let (u, v) = (1.0 - rng.range(0.0..1.0), rng.range(0.0..1.0));
        (-2.0 * libm::log(u)).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    for (centre, se, alpha) in [(0.5, 0.02, 0.05), (0.9, 0.03, 0.05), (0.5, 0.015, 0.01)] {
        let df = 200.0;
        let n = 20000;
        let hits = (0..n)
            .filter(|_| {
                let e = Estimate {
                    value: centre + se * normal(&mut rng),
                    se,
                    df,
                };
                within(e, centre, PAPER_MARGIN).unwrap().for_claim < alpha
            })
            .count();
        let sim = hits as Real / n as Real;
        let p = band_power(se, centre, PAPER_MARGIN, df, alpha);
        assert!(
            (sim - p).abs() < 4.0 * (p * (1.0 - p) / n as Real).sqrt() + 1e-3,
            "centre {centre}, se {se}, α {alpha}: simulated {sim}, formula {p}"
        );
    }
    assert_eq!(band_power(0.05, 0.5, PAPER_MARGIN, 200.0, 0.05), 0.0);
}
