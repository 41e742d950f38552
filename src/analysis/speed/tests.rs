//! The speed–accuracy verdicts at the edges of their margins.

use super::*;
use crate::analysis::stats::{t_quantile, Equivalence, Estimate};
use crate::math::Real;

/// A ratio's Δ whose 90% interval ends just inside ±[`RATIO_MARGIN`] is equivalent;
/// just outside, not (and not different while its 95% interval holds 0).
#[test]
fn the_ratio_verdict_is_its_90_percent_interval_against_the_margin() {
    let df = 3.0;
    let h = t_quantile(0.95, df) * 0.01;
    let point = |value: Real| RatioPoint {
        variant: "v".into(),
        outlet_d: 6.5,
        angle_deg: 45.0,
        ratio: Estimate {
            value: 1.2,
            se: 0.01,
            df,
        },
        replicas: 4,
        delta: Some(Estimate {
            value,
            se: 0.01,
            df,
        }),
        paired: true,
    };
    assert_eq!(
        point(RATIO_MARGIN - h - 1e-6).equivalence(),
        Equivalence::Equivalent
    );
    assert_eq!(
        point(RATIO_MARGIN - h + 1e-6).equivalence(),
        Equivalence::Unresolved
    );
    assert_eq!(
        point(-(RATIO_MARGIN - h - 1e-6)).equivalence(),
        Equivalence::Equivalent
    );
    let wide = RatioPoint {
        delta: Some(Estimate {
            value: 0.01,
            se: 0.03,
            df,
        }),
        ..point(0.0)
    };
    assert_eq!(wide.equivalence(), Equivalence::Unresolved);
    assert_eq!(
        RatioPoint {
            delta: None,
            ..point(0.0)
        }
        .equivalence(),
        Equivalence::NotTestable
    );
}

/// A paired ΔW/W's interval is the paired t interval: pairs whose mean difference
/// sits just inside ±[`W_MARGIN`] by its 90% half-width are equivalent, just outside
/// not.
#[test]
fn the_paired_w_verdict_is_its_90_percent_interval_against_the_margin() {
    let verdict = |shift: Real| {
        let d = [shift - 0.002, shift, shift + 0.002];
        let sides: Vec<(Option<Real>, Option<Real>)> =
            d.iter().map(|&x| (Some(1.0), Some(1.0 + x))).collect();
        crate::analysis::paired::compare(&sides, |a, b| b / a - 1.0)
            .estimate
            .equivalence(W_MARGIN)
    };
    let h = t_quantile(0.95, 2.0) * 0.002 / (3.0 as Real).sqrt();
    assert_eq!(verdict(W_MARGIN - h - 1e-6), Equivalence::Equivalent);
    assert_ne!(verdict(W_MARGIN - h + 1e-6), Equivalence::Equivalent);
}

/// A `speed_accuracy` manifest whose only variant is `v`.
fn manifest_with(v: crate::manifest::Variant) -> crate::manifest::Manifest {
    let text = include_str!("../../../experiments/speed_accuracy.ron");
    let mut m = crate::manifest::parse(text, std::path::Path::new("speed_accuracy.ron"))
        .expect("the committed manifest parses");
    m.variants = vec![v];
    m
}

/// A run folder's records, made up: per replica and angle (0°, 45° of the silo at
/// D = 6.5 d, one seed per replica), the reference's W and the knob `k`'s.
fn paired_set(rates: &[[(Option<Real>, Option<Real>); 2]]) -> crate::analysis::RunSet {
    use crate::analysis::synthetic::record;
    let mut records = vec![];
    for (rep, pair) in rates.iter().enumerate() {
        for (a, &(w_ref, w_k)) in [0.0, 45.0].iter().zip(pair) {
            let seed = 1000 + rep as u64;
            records.push(record(None, "silo", 6.5, *a, rep as u32, seed, w_ref));
            records.push(record(Some("k"), "silo", 6.5, *a, rep as u32, seed, w_k));
        }
    }
    crate::analysis::RunSet {
        experiment: EXPERIMENT.into(),
        tier: "synthetic".into(),
        dir: std::path::PathBuf::from("/nonexistent"),
        reductions: vec![],
        planned: records.len(),
        records,
        ignored: vec![],
    }
}

/// Replica `rep` of a knob within 0.3% of its reference at both angles, its scatter
/// small and different at the two angles (so that every estimate has an error).
fn tight(rep: usize) -> [(Option<Real>, Option<Real>); 2] {
    let w = 3.0e-6 * (1.0 + 0.01 * rep as Real);
    let (x, y) = (
        1.0 + 0.001 * (rep % 2) as Real,
        1.0 + 0.0015 * (rep % 3) as Real,
    );
    [(Some(w), Some(w * x)), (Some(1.15 * w), Some(1.15 * w * y))]
}

/// A decision-table row made up for the Holm and planning tests: a paired knob `k` on
/// two systems, 4 replicas, no jams, at `level` with raw p-values `raw` (equivalent,
/// differs), not yet adjusted.
fn made_up_knob(level: Estimate, raw: (Real, Real)) -> Knob {
    Knob {
        value: String::new(),
        systems: 2,
        level,
        replicas: 4,
        jams: (0, 1),
        reference_jams: (0, 1),
        raw,
        cost_ratio: 0.5,
        cost: 1e9,
        ..super::decision::not_run(&paired_knob())
    }
}

fn paired_knob() -> crate::manifest::Variant {
    crate::manifest::Variant {
        name: "k".into(),
        knob: "time step".into(),
        value: "made up".into(),
        paired: Some(true),
        ..Default::default()
    }
}

/// The knob's level over two angles that share a packing: its 90% interval covers the
/// true mean deviation at its nominal rate when the two angles' discharge noise is
/// correlated, because each replica's two differences are averaged before the t
/// interval; treating the 8 differences as independent (the defect this replaces)
/// covers far less. The synthetic pairs share a packing effect between reference and
/// knob and between the angles; the knob multiplies W by (1 + δ_angle)(1 + ε), ε
/// correlated ρ between the angles.
#[test]
fn the_knob_level_covers_with_correlated_angles_and_the_naive_pool_does_not() {
    let mut rng = crate::rng::Stream::new(35);
    let manifest = manifest_with(paired_knob());
    let mut run = |delta: [Real; 2], rho: Real, trials: usize| -> (Real, Real) {
        let truth = 0.5 * (delta[0] + delta[1]);
        let (mut ours, mut naive) = (0, 0);
        for _ in 0..trials {
            let rates: Vec<[(Option<Real>, Option<Real>); 2]> = (0..4)
                .map(|_| {
                    let packing = 0.02 * rng.normal();
                    let z = rng.normal();
                    let mut pair = [(None, None); 2];
                    for (a, w0) in [3.0e-6, 3.45e-6].into_iter().enumerate() {
                        let w_ref = w0 * (1.0 + packing + 0.01 * rng.normal());
                        let e = 0.01 * (rho * z + (1.0 - rho * rho).sqrt() * rng.normal());
                        pair[a] = (Some(w_ref), Some(w_ref * (1.0 + delta[a]) * (1.0 + e)));
                    }
                    pair
                })
                .collect();
            let study = study(&paired_set(&rates), &manifest);
            let k = study.knob("k").expect("the knob's row");
            assert_eq!((k.replicas, k.dropped, k.systems), (4, 0, 2));
            ours += ((k.level.value - truth).abs() <= k.level.half_width(0.90)) as usize;
            let d: Vec<Real> = rates
                .iter()
                .flatten()
                .map(|&(a, b)| b.unwrap() / a.unwrap() - 1.0)
                .collect();
            let e = crate::analysis::paired::mean_estimate(&d);
            naive += ((e.value - truth).abs() <= e.half_width(0.90)) as usize;
        }
        (
            ours as Real / trials as Real,
            naive as Real / trials as Real,
        )
    };
    let n = 2000;
    let band = 3.0 * (0.09 / n as Real).sqrt();
    let (ours, naive) = run([0.005, 0.005], 0.8, n);
    println!("90% coverage, angles correlated 0.8: ours {ours}, naive {naive}");
    assert!((ours - 0.90).abs() <= band, "correlated: ours {ours}");
    assert!(naive < 0.85, "correlated: naive {naive} should under-cover");
    let (ours, _) = run([0.02, -0.01], 0.3, n);
    println!("90% coverage, unequal angles: ours {ours}");
    assert!((ours - 0.90).abs() <= band, "unequal angles: ours {ours}");
}

/// A knob's row: fewer than [`MIN_REPLICAS`] complete replicas give no verdict, however
/// tight; a jammed partner drops its replica and is counted; four tight replicas are
/// equivalent; a knob whose every run jammed has no W to test, is not *failed*, and is
/// tested on its jams.
#[test]
fn a_knob_needs_min_replicas_and_a_jam_drops_its_replica() {
    let manifest = manifest_with(paired_knob());
    let verdict = |rates: Vec<[(Option<Real>, Option<Real>); 2]>| {
        let s = study(&paired_set(&rates), &manifest);
        let k = s.knob("k").unwrap().clone();
        (k.verdict, k.replicas, k.dropped)
    };
    assert_eq!(
        verdict((0..4).map(tight).collect()),
        (KnobVerdict::Equivalent, 4, 0)
    );
    assert_eq!(
        verdict((0..3).map(tight).collect()),
        (KnobVerdict::NotTestable, 3, 0)
    );
    let mut jammed: Vec<_> = (0..5).map(tight).collect();
    jammed[2][1].1 = None;
    assert_eq!(verdict(jammed), (KnobVerdict::Equivalent, 4, 1));
    // Every run of the knob jammed: no W to test, but nothing failed, and its 8 jams
    // against the reference's none are tested without a W.
    let all: Vec<_> = (0..4)
        .map(|r| {
            let mut t = tight(r);
            t[0].1 = None;
            t[1].1 = None;
            t
        })
        .collect();
    let s = study(&paired_set(&all), &manifest);
    let k = s.knob("k").unwrap();
    assert_eq!((k.jams.0, k.reference_jams.0), (8, 0), "{:?}", k.jams);
    assert_eq!(k.verdict, KnobVerdict::JamsDiffer);
}

/// Holm over the knobs: one knob at a raw p of 0.03 is equivalent on its own; two at
/// 0.03 and 0.04 are adjusted to 0.06 and 0.06 and neither is; a knob shown equivalent
/// whose jams differ is not usable; a member not yet testable counts.
#[test]
fn the_knobs_verdicts_are_holm_adjusted_over_the_family() {
    let row = |p_eq: Real, jam_p: Real| Knob {
        jam_p,
        ..made_up_knob(
            Estimate {
                value: 0.0,
                se: 0.01,
                df: 3.0,
            },
            (p_eq, 1.0),
        )
    };
    let mut one = vec![row(0.03, 1.0)];
    decision::adjust(&mut one);
    assert_eq!(one[0].verdict, KnobVerdict::Equivalent);
    let mut two = vec![row(0.03, 1.0), row(0.04, 1.0)];
    decision::adjust(&mut two);
    assert!(two.iter().all(|k| k.verdict == KnobVerdict::Unresolved));
    assert!((two[0].adjusted.unwrap().equivalent - 0.06).abs() < 1e-12);
    let mut jams = vec![row(0.001, 0.001)];
    decision::adjust(&mut jams);
    assert_eq!(jams[0].verdict, KnobVerdict::JamsDiffer);
    assert!(!jams[0].usable());
    // A member not yet testable counts (p = 1): the family is the plan.
    let mut mixed = vec![row(0.03, 1.0), row(Real::NAN, 1.0)];
    decision::adjust(&mut mixed);
    assert_eq!(mixed[0].verdict, KnobVerdict::Unresolved);
    assert!((mixed[0].adjusted.unwrap().equivalent - 0.06).abs() < 1e-12);
    assert_eq!(mixed[1].verdict, KnobVerdict::NotTestable);
    // One outside the family (identical, failed, a stop with its twin's W) does not.
    mixed[1].family = false;
    decision::adjust(&mut mixed);
    assert_eq!(mixed[0].verdict, KnobVerdict::Equivalent);
}

/// The jams' test needs no W: a member whose every run jammed (no W test) is adjusted
/// with the family on its jams alone, and its jams p-value weighs on the others'; it is
/// *jams differ* where that rejects, else stays *not testable*; with no jam on either
/// side it has nothing to test and no adjusted p-value.
#[test]
fn a_knob_with_no_w_is_tested_on_its_jams() {
    let w = Estimate {
        value: 0.0,
        se: 0.01,
        df: 3.0,
    };
    let none = decision::not_run(&paired_knob()).level;
    let jammed = |a: usize, b: usize| {
        let (jams, reference_jams) = ((a, 1000), (b, 1000));
        Knob {
            jams,
            reference_jams,
            jam_p: poisson_rates_p(a, 1000, b, 1000),
            ..made_up_knob(none, (Real::NAN, Real::NAN))
        }
    };
    let mut rows = vec![
        Knob {
            jam_p: 0.03,
            ..made_up_knob(w, (0.001, 1.0))
        },
        jammed(9, 0),
    ];
    decision::adjust(&mut rows);
    let p = poisson_rates_p(9, 1000, 0, 1000);
    assert!((p - 2.0 * 0.5f64.powi(9)).abs() < 1e-12);
    let a = rows[1].adjusted.expect("its jams are adjusted");
    assert!((a.jams - 2.0 * p).abs() < 1e-12, "Holm over two: {a:?}");
    assert!(a.equivalent.is_nan() && a.differs.is_nan());
    assert_eq!(rows[1].verdict, KnobVerdict::JamsDiffer);
    assert!(!rows[1].usable());
    // The tested member's jams are adjusted with the jammed member's p in the family.
    let t = rows[0].adjusted.unwrap();
    assert!((t.jams - 0.03).abs() < 1e-12, "second of two: {t:?}");
    assert_eq!(rows[0].verdict, KnobVerdict::JamsDiffer);
    // Equal jams: not testable, with its adjusted jams p shown.
    let mut rows = vec![jammed(8, 8)];
    decision::adjust(&mut rows);
    assert_eq!(rows[0].verdict, KnobVerdict::NotTestable);
    assert_eq!(rows[0].adjusted.unwrap().jams, 1.0);
    // No jam on either side: nothing to test.
    let mut rows = vec![jammed(0, 0)];
    decision::adjust(&mut rows);
    assert_eq!(rows[0].verdict, KnobVerdict::NotTestable);
    assert!(rows[0].adjusted.is_none());
}

/// The jam test per grain: exact, symmetric in its sides, and at its size under the
/// null (equal rates) within the binomial error or below (exact tests are
/// conservative).
#[test]
fn the_jam_rate_test_holds_its_size() {
    assert_eq!(poisson_rates_p(3, 1000, 3, 1000), 1.0);
    let (a, b) = (
        poisson_rates_p(7, 2000, 1, 1000),
        poisson_rates_p(1, 1000, 7, 2000),
    );
    assert!((a - b).abs() < 1e-12, "{a} {b}");
    let mut rng = crate::rng::Stream::new(36);
    let poisson = |rng: &mut crate::rng::Stream, mean: Real| {
        let (mut k, mut t) = (0, 0.0);
        loop {
            t -= (1.0 - rng.range(0.0..1.0)).ln() / mean;
            if t > 1.0 {
                return k;
            }
            k += 1;
        }
    };
    let n = 4000;
    let rejected = (0..n)
        .filter(|_| {
            let (x, y) = (poisson(&mut rng, 4.0), poisson(&mut rng, 6.0));
            poisson_rates_p(x, 20_000, y, 30_000) < 0.05
        })
        .count();
    let size = rejected as Real / n as Real;
    assert!(
        size <= 0.05 + 3.0 * (0.0475 / n as Real).sqrt(),
        "size {size}"
    );
    assert!(size > 0.01, "size {size}: the test never rejects");
}

/// A stop whose W is its twin's bit for bit takes its twin's verdict and stays out of
/// Holm's family (the twin's adjusted p is its raw one, as alone); one differing W
/// makes it a knob of its own, tested in the family. A stop still missing a run its
/// twin has may yet differ: not testable, and a member (p = 1), so that the family does
/// not depend on the order the runs land in.
#[test]
fn a_stop_with_its_twins_w_is_one_hypothesis_not_two() {
    let stop = crate::manifest::Variant {
        name: "k-stop".into(),
        stop_at_window: Some(true),
        ..paired_knob()
    };
    let mut manifest = manifest_with(paired_knob());
    manifest.variants.push(stop);
    let with_stop = |change: bool, missing: bool| {
        let mut set = paired_set(&(0..4).map(tight).collect::<Vec<_>>());
        let mut copies: Vec<crate::record::Record> = set
            .records
            .iter()
            .filter(|r| r.variant.as_deref() == Some("k") && !(missing && r.replica == 3))
            .cloned()
            .map(|mut r| {
                r.variant = Some("k-stop".into());
                r
            })
            .collect();
        if change {
            let f = copies[0].rate.as_mut().unwrap();
            f.rate *= 1.0 + 1e-12;
        }
        set.records.append(&mut copies);
        study(&set, &manifest)
    };
    let s = with_stop(false, false);
    let (k, stop) = (s.knob("k").unwrap(), s.knob("k-stop").unwrap());
    assert_eq!(stop.same_w_as.as_deref(), Some("k"));
    assert_eq!(stop.verdict, k.verdict);
    assert_eq!(k.verdict, KnobVerdict::Equivalent);
    assert_eq!(k.adjusted.unwrap().equivalent, k.raw.0, "a family of one");
    let s = with_stop(true, false);
    let (k, stop) = (s.knob("k").unwrap(), s.knob("k-stop").unwrap());
    assert_eq!(stop.same_w_as, None);
    assert!(
        k.adjusted.unwrap().equivalent > k.raw.0,
        "a family of two: Holm doubles the smaller p"
    );
    let s = with_stop(false, true);
    let (k, stop) = (s.knob("k").unwrap(), s.knob("k-stop").unwrap());
    assert_eq!(
        (stop.same_w_as.as_deref(), stop.verdict),
        (None, KnobVerdict::NotTestable)
    );
    assert!(stop.family, "an incomplete stop is a member");
    assert_eq!(
        k.adjusted.unwrap().equivalent,
        2.0 * k.raw.0,
        "a family of two, the stop at p = 1"
    );
}

/// The planning bound inverts its test: at the n it names, the level passes at
/// α/family, one replica fewer it does not; a larger family needs more.
#[test]
fn the_replicas_for_a_verdict_invert_the_equivalence_test() {
    let level = Estimate {
        value: 0.015,
        se: 0.006,
        df: 3.0,
    };
    let k = Knob {
        verdict: KnobVerdict::Unresolved,
        ..made_up_knob(level, (0.5, 0.5))
    };
    let p_at = |n: usize, m: usize| {
        let e = Estimate {
            value: level.value,
            se: level.se * (4.0 / n as Real).sqrt(),
            df: n as Real - 1.0,
        };
        crate::analysis::stats::p_equivalent(e, W_MARGIN) < 0.05 / m as Real
    };
    let (n1, n6) = (
        k.replicas_for_verdict(1).unwrap(),
        k.replicas_for_verdict(6).unwrap(),
    );
    assert!(p_at(n1, 1) && !p_at(n1 - 1, 1), "{n1}");
    assert!(p_at(n6, 6) && !p_at(n6 - 1, 6), "{n6}");
    assert!(n6 > n1, "{n1} {n6}");
}

/// The knob's "equivalent" is its two one-sided tests at 5%: in a family of one, a
/// level whose 90% interval ends just inside ±[`W_MARGIN`] is equivalent, just outside
/// it is not.
#[test]
fn a_knob_is_equivalent_just_inside_the_margin_and_not_just_outside() {
    let verdict = |value: Real| {
        let level = Estimate {
            value,
            se: 0.004,
            df: 3.0,
        };
        let mut k = vec![made_up_knob(
            level,
            (
                crate::analysis::stats::p_equivalent(level, W_MARGIN),
                crate::analysis::stats::p_two_sided(level),
            ),
        )];
        decision::adjust(&mut k);
        k[0].verdict
    };
    let h = t_quantile(0.95, 3.0) * 0.004;
    assert_eq!(verdict(W_MARGIN - h - 1e-6), KnobVerdict::Equivalent);
    assert_ne!(verdict(W_MARGIN - h + 1e-6), KnobVerdict::Equivalent);
    assert_eq!(verdict(-(W_MARGIN - h - 1e-6)), KnobVerdict::Equivalent);
}

/// The conclusion calls the error the tier's limit only where even the narrowest 90%
/// interval of a knob's ΔW/W is as wide as the ±3% margin; narrower, it says what does
/// hold an unresolved knob back.
#[test]
fn the_conclusion_blames_the_error_only_where_intervals_are_wider_than_the_margin() {
    let manifest = manifest_with(paired_knob());
    let says = |rates: Vec<[(Option<Real>, Option<Real>); 2]>| {
        let set = paired_set(&rates);
        super::report::report_section(&study(&set, &manifest), &set)
    };
    let narrow = says((0..4).map(tight).collect());
    assert!(
        narrow.contains("The error in W alone is not what holds a knob back"),
        "{narrow}"
    );
    assert!(!narrow.contains("statistical error itself"), "{narrow}");
    // The knob off by ±8% or ±4% from replica to replica: its interval is wider than ±3%.
    let wide = (0..4)
        .map(|rep| {
            let f = 1.0 + [0.08, -0.08, 0.04, -0.04][rep];
            tight(rep).map(|(w_ref, w_k)| (w_ref, w_k.map(|w| w * f)))
        })
        .collect();
    let wide = says(wide);
    assert!(
        wide.contains("The statistical error itself is the limit of this tier"),
        "{wide}"
    );
}

/// A paired knob's price is tested by the variant that turns the same values from the
/// pour on: unpaired, not a stop, the same overrides and factors; no other.
#[test]
fn a_paired_knob_is_priced_by_its_unpaired_twin_only() {
    use crate::manifest::{Overrides, Variant};
    let dt = |x| Overrides {
        dt_fraction: Some(x),
        ..Default::default()
    };
    let paired = Variant {
        set: dt(0.4),
        ..paired_knob()
    };
    let unpaired = |name: &str| Variant {
        name: name.into(),
        paired: None,
        ..paired.clone()
    };
    let other = Variant {
        set: dt(0.2),
        ..unpaired("other")
    };
    let stop = Variant {
        stop_at_window: Some(true),
        ..unpaired("stop")
    };
    let softer = Variant {
        young_factor: Some(0.1),
        ..unpaired("softer")
    };
    let all = [paired.clone(), stop, other, softer, unpaired("own")];
    let found = super::paired::own_of(&paired, &all).map(|v| v.name.as_str());
    assert_eq!(found, Some("own"));
    assert!(super::paired::own_of(&paired, &all[..4]).is_none());
}
