//! Coverage of the reported uncertainties (issue #15): synthetic realisations with a
//! known scatter, analysed as the real ones are, must put the truth inside the 68% and
//! 95% intervals at those rates, within the test's own binomial error (3 sigma).

use silo::analysis::beverloo::analyse_container;
use silo::analysis::stats::{pooled_relative_sd, t_quantile};
use silo::analysis::{mean_se, System, SystemRates};
use silo::engine::geometry::Container;
use silo::rng::Stream;

/// Relative scatter of one realisation's W, as pooled from the quick tier (~4.6%).
const SIGMA: f64 = 0.046;

/// Systems with the given true means and replicas, their rates drawn with SIGMA, and
/// the pooled SEs set as `system_rates` sets them.
fn draw(rng: &mut Stream, truth: &[(System, f64, usize)]) -> Vec<SystemRates> {
    let mut out: Vec<SystemRates> = truth
        .iter()
        .map(|&(system, w, n)| {
            let rates: Vec<f64> = (0..n).map(|_| w * (1.0 + SIGMA * rng.normal())).collect();
            SystemRates {
                system,
                realisations: n,
                finished: n,
                jammed: 0,
                other: 0,
                mean: mean_se(&rates).0,
                rates,
                se: f64::NAN,
                se_own: f64::NAN,
                rel_sd: f64::NAN,
                df: 0,
                grain_d: f64::NAN,
            }
        })
        .collect();
    let samples: Vec<&[f64]> = out.iter().map(|s| s.rates.as_slice()).collect();
    let (rel, df) = pooled_relative_sd(&samples);
    for s in &mut out {
        s.rel_sd = rel;
        s.df = df;
        s.se = s.mean * rel / (s.rates.len() as f64).sqrt();
    }
    out
}

/// Whether `hits` of `trials` is within 3 binomial standard errors of rate `p`.
fn covers(hits: usize, trials: usize, p: f64) -> bool {
    let rate = hits as f64 / trials as f64;
    (rate - p).abs() <= 3.0 * (p * (1.0 - p) / trials as f64).sqrt()
}

#[test]
fn pooled_t_intervals_of_w_cover_at_their_rates_even_with_one_or_two_runs() {
    let mut rng = Stream::new(15);
    let truth: Vec<(System, f64, usize)> = (0..12)
        .map(|k| {
            let s = System::of_parts(
                Container::Silo,
                5.0 + 0.5 * (k % 4) as f64,
                15.0 * (k / 4) as f64,
            );
            (s, 3e-7 * (1.0 + 0.1 * k as f64), [1, 2, 2, 3][k % 4])
        })
        .collect();
    let (mut h68, mut h95, mut n) = (0, 0, 0);
    for _ in 0..400 {
        for (s, &(_, w, _)) in draw(&mut rng, &truth).iter().zip(&truth) {
            assert!(s.se > 0.0, "a system with one run never has SE 0");
            let err = (s.mean - w).abs();
            h68 += (err <= s.ci(0.68)) as usize;
            h95 += (err <= s.ci(0.95)) as usize;
            n += 1;
        }
    }
    assert!(covers(h68, n, 0.68), "68%: {h68} of {n}");
    assert!(covers(h95, n, 0.95), "95%: {h95} of {n}");
}

#[test]
fn beverloo_errors_cover_c_k_and_dk_at_their_rates() {
    let d: f64 = 1e-3;
    let g: f64 = 9.81;
    let c: f64 = 0.0132; // C̃ (the fit's units, as in its doc test)
    let ks = [(0.0, 1.4), (45.0, 0.9), (70.0, 0.5)];
    let w = |dd: f64, k: f64| c * g.sqrt() * ((dd - k) * d).powf(1.5);
    let mut truth = vec![];
    for &(a, k) in &ks {
        for dd in [5.0, 6.0, 7.0] {
            truth.push((System::of_parts(Container::Silo, dd, a), w(dd, k), 2));
        }
    }
    let mut rng = Stream::new(16);
    let trials = 300;
    // The data sets drawn in order from one stream, the fits (80 ms each) on two
    // threads: the counts are those of one loop.
    let sets: Vec<_> = (0..trials).map(|_| draw(&mut rng, &truth)).collect();
    let count = |sets: &[Vec<SystemRates>]| {
        let mut n = [0usize; 4];
        for rates in sets {
            let b = analyse_container(rates, Container::Silo, d);
            assert!(b.error.is_none(), "{:?}", b.error);
            let t68 = t_quantile(0.84, b.df as f64);
            let t95 = t_quantile(0.975, b.df as f64);
            let (dk, se) = b.dk[1];
            let true_dk = ks[0].1 - ks[1].1;
            n[0] += ((dk - true_dk).abs() <= t68 * se) as usize;
            n[1] += ((dk - true_dk).abs() <= t95 * se) as usize;
            let (k, se) = b.k_free[2];
            n[2] += ((k - ks[2].1).abs() <= t68 * se) as usize;
            let (cf, se) = b.c[0];
            n[3] += ((cf - c).abs() <= t68 * se) as usize;
        }
        n
    };
    let (first, second) = sets.split_at(trials / 2);
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(|| count(first));
        let b = count(second);
        (a.join().unwrap(), b)
    });
    let [dk68, dk95, k68, c68] = [0, 1, 2, 3].map(|k| a[k] + b[k]);
    assert!(
        covers(dk68, trials, 0.68),
        "δk(45°) 68%: {dk68} of {trials}"
    );
    assert!(
        covers(dk95, trials, 0.95),
        "δk(45°) 95%: {dk95} of {trials}"
    );
    assert!(covers(k68, trials, 0.68), "k(70°) 68%: {k68} of {trials}");
    assert!(covers(c68, trials, 0.68), "C̃(0°) 68%: {c68} of {trials}");
}

/// The scale study's comparisons (`analysis::scale`): the relative difference of W
/// between two scenes and the difference of W(α)/W(0) between them, each from pooled
/// errors with Welch degrees of freedom, cover the truth at their rates, with the
/// designs of `experiments/scale.ron` (4 full-scale and 8 reduced runs per system),
/// and a scene whose W is 5% off is called different, never equivalent, often enough.
#[test]
fn scale_differences_and_ratios_cover_at_their_rates() {
    use silo::analysis::stats::{difference, ratio, Equivalence, Estimate};
    let est = |s: &SystemRates| Estimate {
        value: s.mean,
        se: s.se,
        df: s.df as f64,
    };
    let mut rng = Stream::new(16);
    // Seven systems; the first is the flat silo the others' ratios are taken against.
    let systems: Vec<(System, f64)> = (0..7)
        .map(|k| {
            let s = System::of_parts(Container::Silo, 5.5, 10.0 * k as f64);
            (s, 3.3e-7 * (1.0 + 0.07 * k as f64))
        })
        .collect();
    let (mut w90, mut w95, mut r90, mut r95, mut n, mut nr) = (0, 0, 0, 0, 0, 0);
    let (mut called_equal, mut called_different, mut m) = (0, 0, 0);
    for round in 0..300 {
        // The reduced scene's W is the paper's × (1 + bias): 0 in half the rounds.
        let bias = if round % 2 == 0 { 0.0 } else { 0.05 };
        let paper = draw(
            &mut rng,
            &systems.iter().map(|&(s, w)| (s, w, 4)).collect::<Vec<_>>(),
        );
        let reduced = draw(
            &mut rng,
            &systems
                .iter()
                .map(|&(s, w)| (s, w * (1.0 + bias), 8))
                .collect::<Vec<_>>(),
        );
        for k in 0..systems.len() {
            let (p, q) = (est(&paper[k]), est(&reduced[k]));
            let rel = ratio(q, p);
            let d = Estimate {
                value: rel.value - 1.0,
                ..rel
            };
            let err = (d.value - bias).abs();
            w90 += (err <= d.half_width(0.90)) as usize;
            w95 += (err <= d.half_width(0.95)) as usize;
            n += 1;
            if bias > 0.0 {
                m += 1;
                match d.equivalence(0.03) {
                    Equivalence::Equivalent => called_equal += 1,
                    Equivalence::Different => called_different += 1,
                    _ => {}
                }
            }
            if k > 0 {
                // Ratios within each scene: the bias cancels, so the truth is 0.
                let rp = ratio(p, est(&paper[0]));
                let rq = ratio(q, est(&reduced[0]));
                let dr = difference(rq, rp);
                r90 += (dr.value.abs() <= dr.half_width(0.90)) as usize;
                r95 += (dr.value.abs() <= dr.half_width(0.95)) as usize;
                nr += 1;
            }
        }
    }
    // The delta method and Welch df are approximations: at least the nominal rate
    // within the binomial error (over-coverage is conservative, not a defect).
    let at_least = |hits: usize, trials: usize, p: f64| {
        hits as f64 / trials as f64 >= p - 3.0 * (p * (1.0 - p) / trials as f64).sqrt()
    };
    assert!(at_least(w90, n, 0.90), "W 90%: {w90} of {n}");
    assert!(at_least(w95, n, 0.95), "W 95%: {w95} of {n}");
    assert!(at_least(r90, nr, 0.90), "ratio 90%: {r90} of {nr}");
    assert!(at_least(r95, nr, 0.95), "ratio 95%: {r95} of {nr}");
    // Ratios share the flat silo's W within a scene, so they cover above nominal; but
    // not so far above that the intervals are useless.
    assert!((r95 as f64 / nr as f64) < 0.999, "ratio 95%: {r95} of {nr}");
    // A 5% bias against a 3% margin: never called equivalent beyond the test's 5%.
    assert!(
        (called_equal as f64) < 0.05 * m as f64 + 3.0 * (0.05 * 0.95 * m as f64).sqrt(),
        "5% off called equivalent {called_equal} of {m}"
    );
    println!("5% off: different {called_different} of {m}; W 90% {w90}/{n}, ratio 95% {r95}/{nr}");
}

/// Draws a discharge of `grains` grains from a Weibull hazard of shape `k` and scale
/// `theta` (grains): (jammed, grains discharged), the jam after ⌊g⌋ grains.
fn weibull_discharge(rng: &mut Stream, k: f64, theta: f64, grains: u32) -> (bool, u32) {
    let u: f64 = rng.range(0.0..1.0);
    let at = theta * (-(-u).ln_1p()).powf(1.0 / k);
    if at < grains as f64 {
        (true, at as u32)
    } else {
        (false, grains)
    }
}

/// The jam hazard (`analysis::jams::Hazard`): discharges drawn with a known hazard.
/// With a constant rate (Weibull k = 1) the two likelihood-ratio tests reject at about
/// their 5% and the profile interval of k covers 1 at 95%; with a falling hazard (k =
/// 0.4, the quick tier's) the interval covers 0.4 at 95%; the start-up and later rates'
/// Garwood intervals cover the true mean rates over their grains at 95% or more.
#[test]
fn the_jam_hazard_fit_covers_and_its_tests_hold_their_size() {
    use silo::analysis::jams::{Hazard, STARTUP_GRAINS};
    let mut rng = Stream::new(37);
    let trials = 400;
    let (grains, runs) = (500u32, 200);
    // Constant: λ = 1e-4 per grain (10 jams expected per trial).
    let (mut rej_w, mut rej_p, mut cover1, mut cover_l) = (0, 0, 0, 0);
    for _ in 0..trials {
        let h = Hazard::of_counts((0..runs).map(|_| weibull_discharge(&mut rng, 1.0, 1e4, grains)));
        rej_w += usize::from(h.weibull_test.1 < 0.05);
        rej_p += usize::from(h.piecewise_test.1 < 0.05);
        cover1 += usize::from(h.shape.1 <= 1.0 && 1.0 <= h.shape.2);
        cover_l += usize::from(h.later.2 <= 1e-4 && 1e-4 <= h.later.3);
    }
    let near = |hits: usize, p: f64| covers(hits, trials, p);
    assert!(near(rej_w, 0.05), "Weibull test size: {rej_w} of {trials}");
    assert!(
        (rej_p as f64) < 0.05 * trials as f64 + 3.0 * (0.05 * 0.95 * trials as f64).sqrt(),
        "start-up/later test size: {rej_p} of {trials}"
    );
    assert!(near(cover1, 0.95), "k = 1 covered {cover1} of {trials}");
    let at_least = |hits: usize, p: f64| {
        hits as f64 / trials as f64 >= p - 3.0 * (p * (1.0 - p) / trials as f64).sqrt()
    };
    assert!(at_least(cover_l, 0.95), "λ₂ covered {cover_l} of {trials}");
    // Falling: k = 0.4, θ such that ~6% of 500-grain discharges jam.
    let (k, theta) = (0.4, 500.0 / (-(0.94f64).ln()).powf(1.0 / 0.4));
    let (mut cover_k, mut power, mut cover_s) = (0, 0, 0);
    // The true mean rate over the first STARTUP_GRAINS grains: H(B)/B per grain at risk
    // (every run is at risk over them but the few that jam inside).
    let b = STARTUP_GRAINS as f64;
    let lambda1 = (b / theta).powf(k) / b;
    for _ in 0..trials {
        let h = Hazard::of_counts((0..runs).map(|_| weibull_discharge(&mut rng, k, theta, grains)));
        cover_k += usize::from(h.shape.1 <= k && k <= h.shape.2);
        power += usize::from(h.changes() < 0.05);
        cover_s += usize::from(h.startup.2 <= lambda1 && lambda1 <= h.startup.3);
    }
    assert!(near(cover_k, 0.95), "k = 0.4 covered {cover_k} of {trials}");
    assert!(at_least(cover_s, 0.95), "λ₁ covered {cover_s} of {trials}");
    assert!(
        power > trials / 2,
        "a falling hazard found in {power} of {trials}"
    );
    println!(
        "constant: Weibull rejects {rej_w}, split {rej_p}, k = 1 covered {cover1}, λ₂ {cover_l}; \
         k = 0.4: covered {cover_k}, λ₁ {cover_s}, found {power} (of {trials})"
    );
}

/// The scale study's joint bias (`analysis::scale::bias`): synthetic records of a paper
/// scene (4 replicas, five silo systems sharing each replica's packing with ρ = 0.8,
/// two hoppers on their own, a fifth of the runs jammed) and a reduced scene (24
/// replicas, uncorrelated) with a known bias of −2%: the jackknife's 95% interval
/// covers the bias at 95% or more, and the W(α)/W(0) ratios of a scene, paired within
/// the packing, cover theirs.
#[test]
fn the_joint_bias_and_paired_ratios_cover_with_shared_packings() {
    use silo::analysis::scale::{bias, scenes};
    let silo_systems = [(5.0, 0.0), (5.5, 0.0), (5.5, 45.0), (5.5, 70.0), (6.0, 0.0)];
    let truth = |c: &str, d: f64, a: f64| {
        let base = (d - 1.3f64).powf(1.5) * 1e-8;
        match (c, a) {
            ("silo", a) => base * (1.0 + 0.003 * a),
            (_, a) => base * (1.0 + 0.006 * a),
        }
    };
    let record = |variant: Option<&str>, c: &str, d: f64, a: f64, replica: u32, w: Option<f64>| {
        let seed = if c == "silo" {
            replica as u64
        } else {
            1000 + replica as u64
        };
        silo::analysis::synthetic::record(variant, c, d, a, replica, seed, w)
    };
    let mut rng = Stream::new(3737);
    let trials = 400;
    let (mut hits, mut n, mut ratio_hits, mut ratio_n) = (0, 0, 0, 0);
    for _ in 0..trials {
        let mut recs = vec![];
        for (variant, reps, rho, sigma, shift) in [
            (None, 4u32, 0.8, 0.014, 1.0),
            (Some("quick"), 24, 0.0, 0.045, 0.98),
        ] {
            for r in 0..reps {
                let common: f64 = rng.normal();
                let mut draw = |shared: bool| {
                    let z = if shared {
                        rho * common + (1.0f64 - rho * rho).sqrt() * rng.normal()
                    } else {
                        rng.normal()
                    };
                    let jam = variant.is_none() && rng.range(0.0..1.0) < 0.2;
                    (1.0 + sigma * z, jam)
                };
                for &(d, a) in &silo_systems {
                    let (f, jam) = draw(true);
                    let w = truth("silo", d, a) * shift * f;
                    recs.push(record(variant, "silo", d, a, r, (!jam).then_some(w)));
                }
                for a in [45.0, 70.0] {
                    let (f, jam) = draw(false);
                    let w = truth("hopper", 5.5, a) * shift * f;
                    recs.push(record(variant, "hopper", 5.5, a, r, (!jam).then_some(w)));
                }
            }
        }
        if let Some(b) = bias(&recs, "quick") {
            let e = b.estimate;
            n += 1;
            hits += usize::from((e.value + 0.02).abs() <= e.half_width(0.95));
        }
        // Paired ratios of the paper scene against their truth.
        let sc = scenes(&recs);
        for s in &sc[0].systems {
            let (Some(e), Some((pairs, _))) = (s.ratio, s.ratio_pairs) else {
                continue;
            };
            if pairs < 2 {
                continue;
            }
            let sys = s.rates.system;
            let want =
                truth("silo", sys.outlet_d, sys.angle_deg) / truth("silo", sys.outlet_d, 0.0);
            ratio_n += 1;
            ratio_hits += usize::from((e.value - want).abs() <= e.half_width(0.95));
        }
    }
    let at_least = |hits: usize, n: usize, p: f64| {
        hits as f64 / n as f64 >= p - 3.0 * (p * (1.0 - p) / n as f64).sqrt()
    };
    assert!(n > trials * 9 / 10, "bias estimated in {n} of {trials}");
    assert!(at_least(hits, n, 0.95), "bias 95%: {hits} of {n}");
    assert!(
        (hits as f64) < 0.995 * n as f64,
        "bias 95% not useless: {hits} of {n}"
    );
    assert!(ratio_n > trials, "{ratio_n} paired ratios");
    println!("bias 95%: {hits} of {n}; paired ratio 95%: {ratio_hits} of {ratio_n}");
    assert!(
        at_least(ratio_hits, ratio_n, 0.95),
        "paired ratio 95%: {ratio_hits} of {ratio_n}"
    );
}

/// Bartlett's test of equal scatter (`stats::bartlett`): equal scatters reject at about
/// 5%, scatters of 6% against 3.5% (the quick scene's flat and bevelled outlets) with
/// 24 runs each nearly always.
#[test]
fn bartletts_test_holds_its_size_and_sees_unequal_scatter() {
    use silo::analysis::stats::bartlett;
    let mut rng = Stream::new(7);
    let trials = 1000;
    let (mut equal, mut unequal) = (0, 0);
    for _ in 0..trials {
        let mut draw = |sd: f64| {
            (0..24)
                .map(|_| 1.0 + sd * rng.normal())
                .collect::<Vec<f64>>()
        };
        let same: Vec<Vec<f64>> = (0..7).map(|_| draw(0.045)).collect();
        let diff: Vec<Vec<f64>> = (0..7)
            .map(|k| draw(if k < 3 { 0.06 } else { 0.035 }))
            .collect();
        let same_refs: Vec<&[f64]> = same.iter().map(|x| x.as_slice()).collect();
        let diff_refs: Vec<&[f64]> = diff.iter().map(|x| x.as_slice()).collect();
        equal += usize::from(bartlett(&same_refs).unwrap().2 < 0.05);
        unequal += usize::from(bartlett(&diff_refs).unwrap().2 < 0.05);
    }
    println!("Bartlett: equal rejected {equal}, unequal {unequal} of {trials}");
    assert!(covers(equal, trials, 0.05), "size: {equal} of {trials}");
    assert!(unequal > trials * 9 / 10, "power: {unequal} of {trials}");
}

#[test]
fn fisher_exact_matches_published_values() {
    use silo::analysis::speed::fisher_exact;
    // Fisher's lady tasting tea: 3 of 4 cups right against 1 of 4, two-sided
    // p = 34/70 = 0.4857 (R: fisher.test(matrix(c(3, 1, 1, 3), 2))).
    assert!((fisher_exact(3, 4, 1, 4) - 34.0 / 70.0).abs() < 1e-12);
    // Wikipedia's dieting example: 1 of 12 men against 9 of 12 women, two-sided
    // p = 0.002759 (R gives 0.002759).
    let p = fisher_exact(1, 12, 9, 12);
    assert!((p - 0.002759).abs() < 5e-7, "{p}");
    // Symmetric in the two groups, 1 for equal fractions.
    assert_eq!(fisher_exact(9, 12, 1, 12), p);
    assert!((fisher_exact(2, 10, 2, 10) - 1.0).abs() < 1e-12);
}

/// The fitted minimum of v_z(x = 0) against α (Fig. 7a): on synthetic profiles with a
/// known parabola, six realisations per angle at the quick tier's six angles, each
/// angle's mean and standard error estimated from its own realisations (as the
/// profiles' are), the 95% bootstrap interval of where the curve is lowest covers the
/// truth at that rate.
#[test]
fn the_fitted_minimums_interval_covers_the_true_minimum_at_95() {
    use silo::analysis::profiles::fitted_minimum;
    let angles = [0.0, 15.0, 30.0, 45.0, 60.0, 70.0];
    let mut rng = Stream::new(77);
    let trials = 300usize;
    let n = 6;
    let sigma = 0.005;
    let mut hits = 0;
    for k in 0..trials as u64 {
        let pts: Vec<(f64, f64, f64)> = angles
            .iter()
            .map(|&a: &f64| {
                let v = 0.10 + 2e-5 * (a - 30.0).powi(2);
                let runs: Vec<f64> = (0..n).map(|_| v + sigma * rng.normal()).collect();
                let (m, se) = mean_se(&runs);
                (a, m, se)
            })
            .collect();
        let m = fitted_minimum(&pts, (n - 1) as f64, k).unwrap();
        if m.interval.0 <= 30.0 && 30.0 <= m.interval.1 {
            hits += 1;
        }
    }
    assert!(
        covers(hits, trials, 0.95),
        "95% interval covered {hits} of {trials}"
    );
}

/// The minimum's verdicts: a clear minimum at 30° is reproduced, a rate that only rises
/// with α (lowest at 0°) contradicts it, a flat curve buried in noise is consistent.
#[test]
fn the_minimums_verdicts_follow_from_the_data() {
    use silo::analysis::profiles::fitted_minimum;
    use silo::analysis::stats::Verdict;
    let angles = [0.0, 15.0, 30.0, 45.0, 60.0, 70.0];
    let curve = |f: &dyn Fn(f64) -> f64, se: f64| -> Vec<(f64, f64, f64)> {
        angles.iter().map(|&a| (a, f(a), se)).collect()
    };
    let clear = curve(&|a| 0.10 + 2e-5 * (a - 30.0).powi(2), 5e-4);
    assert_eq!(
        fitted_minimum(&clear, f64::INFINITY, 1).unwrap().verdict,
        Verdict::Reproduced
    );
    let rising = curve(&|a| 0.10 + 4e-4 * a, 5e-4);
    assert_eq!(
        fitted_minimum(&rising, f64::INFINITY, 1).unwrap().verdict,
        Verdict::Contradicted
    );
    let flat = curve(&|a| 0.10 + 1e-6 * (a - 30.0).powi(2), 0.01);
    assert_eq!(
        fitted_minimum(&flat, f64::INFINITY, 1).unwrap().verdict,
        Verdict::Consistent
    );
    // Too few angles, or none above 30°: no test.
    assert!(fitted_minimum(&clear[..3], f64::INFINITY, 1).is_none());
    assert!(fitted_minimum(
        &clear[..3]
            .iter()
            .chain(&clear[..1])
            .copied()
            .collect::<Vec<_>>(),
        f64::INFINITY,
        1
    )
    .is_none());
}

/// Equal effective openings: profiles that differ inside D/2 in L1 and agree above 4 d
/// are reproduced; identical ones contradict "differ inside"; ones that differ above
/// 4 d contradict "agree above"; a single realisation is not testable.
#[test]
fn equal_openings_verdicts_follow_from_the_data() {
    use silo::analysis::profiles::{equal_openings, Profile};
    use silo::analysis::stats::Verdict;
    let d = 1e-3;
    let x: Vec<f64> = (0..20).map(|b| (b as f64 + 0.5) * 0.5 * d).collect();
    let mut rng = Stream::new(8);
    // Six realisations; L1 inside |x| < D/2 scaled by `inner`, the layers above 4 d by
    // `upper`, 1% noise per realisation.
    let mut make = |outlet: f64, angle: f64, inner: f64, upper: f64, n: usize, l2: f64| {
        let each: Vec<Vec<Vec<f64>>> = (0..n)
            .map(|_| {
                (0..5)
                    .map(|s| {
                        let f = 1.0 + 0.01 * rng.normal();
                        x.iter()
                            .map(|&xx| {
                                let base = 0.1 * f;
                                if s == 0 && xx < 0.5 * 5.5 * d {
                                    base * inner
                                } else if s == 1 && xx < 0.5 * 5.5 * d {
                                    // L2 inside: `inner` raised to `l2` (0: no difference).
                                    base * inner.powf(l2)
                                } else if s >= 2 {
                                    base * upper
                                } else {
                                    base
                                }
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        Profile {
            system: System::of_parts(Container::Silo, outlet, angle),
            realisations: n,
            x: x.clone(),
            slices: (0..6).map(|s| 2.0 * s as f64 * d).collect(),
            vz: each[0].clone(),
            vx: each[0].clone(),
            vz_se: each[0].clone(),
            vx_se: each[0].clone(),
            each_vz: each,
            window: Some((0.2, 0.8)),
        }
    };
    let q = make(6.0, 0.0, 1.0, 1.0, 6, 0.0);
    let differ_inside = make(5.5, 45.0, 0.85, 1.0, 6, 0.0);
    let same = make(5.5, 45.0, 1.0, 1.0, 6, 0.0);
    let differ_above = make(5.5, 45.0, 0.85, 1.2, 6, 0.0);
    let one = make(5.5, 45.0, 0.85, 1.0, 1, 0.0);
    let v = |p: &Profile| equal_openings(p, &q, d).unwrap().verdict;
    assert_eq!(v(&differ_inside), Verdict::Reproduced);
    assert_eq!(v(&same), Verdict::Contradicted);
    assert_eq!(v(&differ_above), Verdict::Contradicted);
    assert_eq!(v(&one), Verdict::NotTestable);
    // L2 (issue #37 item 8): the L1 difference (× 0.85) remaining in L2 reproduces "it
    // remains"; none in L2 (1% noise) contradicts it, equivalent within ±5%; a smaller
    // one (× 0.92) is still resolved at 1% noise.
    let l2 = |p: &Profile| equal_openings(p, &q, d).unwrap().l2_verdict;
    assert_eq!(l2(&make(5.5, 45.0, 0.85, 1.0, 6, 1.0)), Verdict::Reproduced);
    assert_eq!(l2(&differ_inside), Verdict::Contradicted);
    assert_eq!(l2(&make(5.5, 45.0, 0.85, 1.0, 6, 0.5)), Verdict::Reproduced);
    assert_eq!(l2(&one), Verdict::NotTestable);
    // A 2% difference in L2 at 6% noise per realisation cannot be told either way.
    let noisy = |l2f: f64, rng: &mut Stream| {
        let each: Vec<Vec<Vec<f64>>> = (0..6)
            .map(|_| {
                (0..5)
                    .map(|s| {
                        let f = 1.0 + 0.06 * rng.normal();
                        x.iter()
                            .map(|&xx| 0.1 * f * if s == 1 && xx < 2.75 * d { l2f } else { 1.0 })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        Profile {
            system: System::of_parts(Container::Silo, 5.5, 45.0),
            realisations: 6,
            x: x.clone(),
            slices: (0..6).map(|s| 2.0 * s as f64 * d).collect(),
            vz: each[0].clone(),
            vx: each[0].clone(),
            vz_se: each[0].clone(),
            vx_se: each[0].clone(),
            each_vz: each,
            window: Some((0.2, 0.8)),
        }
    };
    let mut rng2 = Stream::new(9);
    let wide = noisy(0.98, &mut rng2);
    let qn = noisy(1.0, &mut rng2);
    assert_eq!(
        equal_openings(&wide, &qn, d).unwrap().l2_verdict,
        Verdict::Consistent
    );
}

/// The paired interval of ΔW/W (issue #35): pairs of rates that share a packing, drawn
/// correlated (ρ = 0.8, as runs on one packing are at full scale) around a known
/// relative shift, cover the shift at 90% and 95% with 3 and 4 pairs, and a jammed
/// partner drops its pair without biasing what is left. The same draws analysed as two
/// independent means give intervals about 1/√(1 − ρ) wider.
#[test]
fn paired_intervals_of_correlated_runs_cover_at_their_rates() {
    use silo::analysis::paired::compare;
    let mut rng = Stream::new(35);
    let (sigma, rho, shift) = (0.014, 0.8, 0.01);
    for n in [3usize, 4, 8] {
        let trials = 4000;
        let (mut hit90, mut hit95, mut widths, mut widths_ind) = (0, 0, 0.0, 0.0);
        for _ in 0..trials {
            let sides: Vec<(Option<f64>, Option<f64>)> = (0..n + 1)
                .map(|k| {
                    let common = rng.normal();
                    let a = 1.0 + sigma * common;
                    let b = (1.0 + shift)
                        * (1.0 + sigma * (rho * common + (1.0 - rho * rho).sqrt() * rng.normal()));
                    // One replica's reference jammed: no rate, its pair is dropped.
                    (if k == n { None } else { Some(a) }, Some(b))
                })
                .collect();
            let p = compare(&sides, |a, b| b / a - 1.0);
            assert_eq!((p.pairs, p.dropped), (n, 1));
            let e = p.estimate;
            let (h90, h95) = (e.half_width(0.90), e.half_width(0.95));
            hit90 += usize::from((e.value - shift).abs() <= h90);
            hit95 += usize::from((e.value - shift).abs() <= h95);
            widths += h90;
            let (xa, xb): (Vec<f64>, Vec<f64>) = sides[..n]
                .iter()
                .map(|s| (s.0.unwrap(), s.1.unwrap()))
                .unzip();
            let sa = mean_se(&xa).1;
            let sb = mean_se(&xb).1;
            widths_ind += t_quantile(0.95, (2 * n - 2) as f64) * (sa * sa + sb * sb).sqrt();
        }
        assert!(
            covers(hit90, trials, 0.90),
            "n = {n}: 90% covered {hit90}/{trials}"
        );
        assert!(
            covers(hit95, trials, 0.95),
            "n = {n}: 95% covered {hit95}/{trials}"
        );
        // Pairing narrows the interval by about √(1 − ρ) ≈ 0.45 (at small n the t
        // quantiles of n − 1 and 2n − 2 degrees of freedom widen the paired one more).
        let narrowing = widths / widths_ind;
        assert!(
            narrowing < 0.75,
            "n = {n}: paired/independent widths {narrowing}"
        );
    }
}
