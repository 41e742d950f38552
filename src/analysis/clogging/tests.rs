//! The clogging study's statistics on synthetic avalanches: every interval's coverage,
//! the tail test's size and power, the choice between the two forms of ⟨s⟩(D), the
//! collapse verdicts and their power at the paper tier's design, and what a point
//! without a complete avalanche gives.

use super::collapse::{self, lr_test, poisson_draw, verdict_of, Candidate, Verdict};
use super::fits::{compare, fit_exp, Favoured, Obs};
use super::rates::two_rates;
use super::sizes::{points, tail_tests, Point, TailVerdict};
use super::study::study;
use super::weibull;
use crate::analysis::synthetic::record;
use crate::analysis::System;
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::protocol::{Avalanche, ClogReport, Outcome};
use crate::record::Record;
use crate::rng::Stream;

/// Whether `hits` of `trials` is within 3 binomial standard errors of rate `p`.
fn near(hits: usize, trials: usize, p: Real) -> bool {
    let rate = hits as Real / trials as Real;
    (rate - p).abs() <= 3.0 * (p * (1.0 - p) / trials as Real).sqrt()
}

/// Whether `hits` of `trials` is no more than 3 binomial standard errors below `p`.
fn at_least(hits: usize, trials: usize, p: Real) -> bool {
    hits as Real / trials as Real >= p - 3.0 * (p * (1.0 - p) / trials as Real).sqrt()
}

/// A Weibull size of shape `k` and mean `mean` (continuous), whole grains: ⌊X⌋. At
/// k = 1 this is the geometric size of a constant clog chance per grain, with mean
/// 1/(e^{1/mean} − 1).
fn size(rng: &mut Stream, k: Real, mean: Real) -> u32 {
    let scale = mean / libm::tgamma(1.0 + 1.0 / k);
    let u = rng.uniform(0.0, 1.0);
    (scale * libm::pow(-libm::log1p(-u), 1.0 / k)) as u32
}

/// The true mean of [`size`] at k = 1: a geometric mean.
fn geometric_mean(mean: Real) -> Real {
    1.0 / libm::expm1(1.0 / mean)
}

/// One run of the protocol: avalanches until `target` clogs or `cap` grains, the one
/// flowing at the cap censored there. (complete sizes, the censored size.)
fn run(rng: &mut Stream, k: Real, mean: Real, target: usize, cap: u64) -> (Vec<u32>, u32) {
    let (mut sizes, mut total) = (vec![], 0u64);
    while sizes.len() < target {
        let s = size(rng, k, mean);
        if total + s as u64 > cap {
            return (sizes, (cap - total) as u32);
        }
        total += s as u64;
        sizes.push(s);
    }
    (sizes, 0)
}

/// A point of `runs` runs of the protocol at (`container`, D, α).
fn point(system: System, runs: Vec<(Vec<u32>, u32)>) -> Point {
    let mut p = Point {
        system,
        runs: runs.len(),
        failed: 0,
        sizes: vec![],
        censored: vec![],
        flow_rate: Real::NAN,
    };
    for (s, c) in runs {
        p.sizes.extend(s);
        p.censored.push(c);
    }
    p
}

/// The paper tier's design of one angle (experiments/clogging.ron: 50 avalanches or
/// 81 s a run, 2 replicas at D ≤ 3 d, 1 above): per D, (D, replicas, the grains 81 s
/// of flow give), W from the manifest's cost estimate.
fn design(w: [Real; 4]) -> Vec<(Real, usize, u64)> {
    [2.5, 3.0, 4.0, 5.0]
        .iter()
        .zip(w)
        .map(|(&d, w)| (d, if d <= 3.0 { 2 } else { 1 }, (81.0 * w) as u64))
        .collect()
}

/// W (grains/s) at D = 2.5, 3, 4, 5 d of the flat silo and of the 70° bevel, from the
/// manifest's cost estimate.
const W_FLAT: [Real; 4] = [90.0, 157.0, 325.0, 530.0];
const W_70: [Real; 4] = [221.0, 309.0, 510.0, 743.0];

/// The flat silo's ⟨s⟩(D) as the manifest's estimate has it at 2.5 and 5 d (139 and
/// 2600 grains), by exp(C D²): C = ln(2600/139)/18.75 per d².
fn flat_mean(x: Real) -> Real {
    let c = libm::log(2600.0 / 139.0) / (25.0 - 6.25);
    139.0 * libm::exp(c * (x * x - 6.25))
}

/// The points of one angle at the paper design, each D's mean size `mean(D)`.
fn angle_points(
    rng: &mut Stream,
    system: (Container, Real),
    w: [Real; 4],
    mean: impl Fn(Real) -> Real,
) -> Vec<Point> {
    design(w)
        .into_iter()
        .map(|(d, reps, cap)| {
            let runs = (0..reps).map(|_| run(rng, 1.0, mean(d), 50, cap)).collect();
            point(System::of_parts(system.0, d, system.1), runs)
        })
        .collect()
}

/// The ⟨s⟩ interval covers the true mean at 95% on exponential (geometric) sizes with
/// the protocol's censoring: runs that stop at 50 clogs or at the cap, the open
/// avalanche censored, two replicas pooled (⟨s⟩ = 139, mostly stopped by the target)
/// and one run stopped by its cap (⟨s⟩ = 2600, ~16 avalanches); p and λ are monotone
/// in ⟨s⟩, so their intervals cover with it.
#[test]
fn the_mean_size_interval_covers_at_95_with_censoring() {
    let mut rng = Stream::new(4101);
    let trials = 2000;
    let sys = System::of_parts(Container::Silo, 2.5, 0.0);
    for (mean, reps, cap) in [(139.0, 2, 7290), (2600.0, 1, 42930), (30.0, 1, 400)] {
        let truth = geometric_mean(mean);
        let (mut hits, mut censored, mut n) = (0, 0, 0);
        for _ in 0..trials {
            let p = point(
                sys,
                (0..reps)
                    .map(|_| run(&mut rng, 1.0, mean, 50, cap))
                    .collect(),
            );
            let (_, lo, hi) = p.mean_size();
            hits += usize::from(lo <= truth && truth <= hi);
            censored += usize::from(p.censored.iter().any(|&c| c > 0));
            n += p.complete() as usize;
        }
        println!(
            "⟨s⟩ = {mean}: covered {hits} of {trials}; runs censored in {censored}; mean n {:.1}",
            n as Real / trials as Real
        );
        assert!(near(hits, trials, 0.95), "⟨s⟩ = {mean}: {hits} of {trials}");
        assert!(censored > trials / 4, "the cap must censor: {censored}");
    }
}

/// The interval used where the tail test rejects exponential sizes (the Weibull fit's
/// mean, profile likelihood) covers at 95% on Weibull sizes (k = 0.5, 0.7 and 2) at 50
/// avalanches, a run stopped by its cap (censored) among them.
#[test]
fn the_weibull_interval_covers_non_exponential_sizes() {
    let mut rng = Stream::new(4102);
    let trials = 1000;
    let sys = System::of_parts(Container::Silo, 2.5, 0.0);
    for k in [0.5, 0.7, 2.0] {
        let mean = 300.0;
        let truth = (0..200_000)
            .map(|_| size(&mut rng, k, mean) as Real)
            .sum::<Real>()
            / 2e5;
        let mut hits = 0;
        for _ in 0..trials {
            let p = point(sys, vec![run(&mut rng, k, mean, 50, 14_000)]);
            let (_, lo, hi) = weibull::mean_interval(&p.sizes, &p.censored);
            hits += usize::from(lo <= truth && truth <= hi);
        }
        println!("Weibull k = {k}: covered {hits} of {trials}");
        assert!(near(hits, trials, 0.95), "k = {k}: {hits} of {trials}");
    }
}

/// The tail test holds its 5% on exponential sizes at the fewest avalanches it is made
/// with (20) and at about 45, censoring included, and finds clearly non-exponential sizes
/// (Weibull k = 0.5, and k = 2) at 50 avalanches.
#[test]
fn the_tail_test_holds_its_size_and_finds_a_weibull_tail() {
    let mut rng = Stream::new(4103);
    let trials = 1000;
    let sys = System::of_parts(Container::Silo, 2.5, 0.0);
    let rejections = |rng: &mut Stream, k: Real, target: usize, cap: u64| {
        (0..trials)
            .filter(|_| {
                let p = point(sys, vec![run(rng, k, 200.0, target, cap)]);
                p.tail().is_some_and(|h| h.weibull_test.1 < 0.05)
            })
            .count()
    };
    let small = rejections(&mut rng, 1.0, 20, u64::MAX);
    let fifty = rejections(&mut rng, 1.0, 50, 9000);
    let stretched = rejections(&mut rng, 0.5, 50, u64::MAX);
    let compressed = rejections(&mut rng, 2.0, 50, u64::MAX);
    println!(
        "tail test: size {small} (n = 20), {fifty} (n ≈ 45, censored) of {trials}; \
         power {stretched} (k = 0.5), {compressed} (k = 2)"
    );
    assert!(near(small, trials, 0.05), "size at n = 20: {small}");
    assert!(near(fifty, trials, 0.05), "size at n ≈ 45: {fifty}");
    assert!(stretched > 9 * trials / 10, "k = 0.5 found in {stretched}");
    assert!(compressed > 9 * trials / 10, "k = 2 found in {compressed}");
}

/// Poisson clog counts at exposures `s` from the mean size `mean(x)` at each x.
fn counts(rng: &mut Stream, xs: &[(Real, Real)], mean: &dyn Fn(Real) -> Real) -> Vec<Obs> {
    xs.iter()
        .map(|&(x, s)| Obs {
            x,
            n: poisson_draw(rng.uniform(0.0, 1.0), s / mean(x)),
            s,
        })
        .collect()
}

/// The power law through the same ⟨s⟩ at 2.5 and 5 d as [`flat_mean`], D_c = 6 d.
fn power_mean(x: Real) -> Real {
    let gamma = libm::log(2600.0 / 139.0) / libm::log(3.5);
    2600.0 * libm::pow(6.0 - x, -gamma)
}

/// A form under test: its name, ⟨s⟩(x), its verdict, the design's sizes.
type Form<'a> = (&'a str, &'a dyn Fn(Real) -> Real, Favoured, [Real; 6]);

/// Data drawn from each form at a design where the forms differ (six sizes, 400
/// avalanches expected at each: exp(C D²) over 1.5–6.5 d, the power law over 2.5–5.5
/// d towards its D_c = 6 d) give that form in most trials and the other in few; at
/// the paper tier's design (2.5–5 d, ~100, 99, 32, 16 avalanches) the rates are
/// measured and printed.
#[test]
fn the_form_comparison_picks_the_form_the_data_come_from() {
    let mut rng = Stream::new(4104);
    let trials = 200;
    let forms: [Form; 2] = [
        (
            "exp",
            &flat_mean,
            Favoured::Exp,
            [1.5, 2.5, 3.5, 4.5, 5.5, 6.5],
        ),
        (
            "power",
            &power_mean,
            Favoured::Power,
            [2.5, 3.0, 3.5, 4.0, 4.5, 5.5],
        ),
    ];
    for (name, mean, right, wide) in forms {
        let xs: Vec<(Real, Real)> = wide.iter().map(|&x| (x, 400.0 * mean(x))).collect();
        let (mut hit, mut wrong) = (0, 0);
        for _ in 0..trials {
            let f = compare(&counts(&mut rng, &xs, mean)).favoured;
            hit += usize::from(f == right);
            wrong += usize::from(f != right && f != Favoured::Neither);
        }
        let paper: Vec<(Real, Real)> = [(2.5, 100.0), (3.0, 99.0), (4.0, 32.0), (5.0, 16.0)]
            .iter()
            .map(|&(x, n)| (x, n * mean(x)))
            .collect();
        let (mut p_hit, mut p_wrong) = (0, 0);
        for _ in 0..trials {
            let f = compare(&counts(&mut rng, &paper, mean)).favoured;
            p_hit += usize::from(f == right);
            p_wrong += usize::from(f != right && f != Favoured::Neither);
        }
        println!(
            "{name}: right {hit}, wrong {wrong} of {trials}; at the paper design right \
             {p_hit}, wrong {p_wrong}"
        );
        assert!(hit >= 9 * trials / 10, "{name}: right in {hit}");
        assert!(wrong <= trials / 20, "{name}: wrong in {wrong}");
    }
}

/// W (grains/s) at D = 2.5, 3, 4, 5 d per angle, from the manifest's cost estimate.
const W_DESIGN: [(Container, Real, [Real; 4]); 6] = [
    (Container::Silo, 0.0, W_FLAT),
    (Container::Silo, 30.0, [122.0, 195.0, 373.0, 586.0]),
    (Container::Silo, 45.0, [161.0, 241.0, 430.0, 651.0]),
    (Container::Silo, 70.0, W_70),
    (Container::Hopper, 45.0, [174.0, 255.0, 446.0, 670.0]),
    (Container::Hopper, 70.0, [335.0, 434.0, 656.0, 907.0]),
];

/// The paper tier's points, every angle collapsing exactly in D + δk + `shift` onto
/// the flat silo's [`flat_mean`].
fn paper_points(rng: &mut Stream, shift: Real) -> Vec<Point> {
    let mut out = vec![];
    for (c, a, w) in W_DESIGN {
        let dk = collapse::dk_input(c, a).unwrap();
        let off = if a == 0.0 { 0.0 } else { dk + shift };
        out.extend(angle_points(rng, (c, a), w, |d| flat_mean(d + off)));
    }
    out.sort_by_key(|p| p.system.sort_key());
    out
}

/// The paper tier's design, every angle collapsing exactly in D + δk: the power of each
/// collapse test (Δ₈₀, the shift it sees with 80% power at the Bonferroni level over
/// the 10 tests) is about 0.35–0.4 d, so the tests resolve the angles whose δk is 0.53 d
/// or more (the real opening rejected, the effective one *collapses*) and not the 30°
/// bevel's 0.25 d; no effective opening is rejected.
#[test]
fn at_the_paper_design_the_collapse_tests_resolve_the_steep_angles() {
    let mut rng = Stream::new(4105);
    let t = std::time::Instant::now();
    let rows = collapse::study(&paper_points(&mut rng, 0.0), None, 4141);
    println!("study: {:.2} s", t.elapsed().as_secs_f64());
    for r in &rows {
        println!(
            "{:?} {}° {:?}: p {:?} adj {:.4} Δ80 {:.3} {}",
            r.curve.0,
            r.curve.1,
            r.candidate,
            r.test.map(|t| (t.p, t.df, t.left_out)),
            r.adjusted,
            r.shift80,
            r.verdict.word()
        );
        let dk = r.dk.unwrap();
        match r.candidate {
            Candidate::Projected => assert_eq!(r.verdict, Verdict::NotTestable),
            Candidate::Effective if dk > 0.5 => assert_eq!(r.verdict, Verdict::Collapses),
            Candidate::Effective => assert_eq!(r.verdict, Verdict::NotResolved, "{r:?}"),
            Candidate::Opening if dk > 0.5 => {
                assert_eq!(r.verdict, Verdict::DoesNotCollapse)
            }
            Candidate::Opening => {}
        }
        if r.candidate != Candidate::Projected {
            assert!((0.25..0.53).contains(&r.shift80), "{r:?}");
        }
    }
}

/// The collapse verdicts' rates, flat silo and 70° bevel at the paper design: data
/// that collapse exactly in D + δk give *collapses* for D + δk at the nominal 95% and
/// *does not collapse* for D; data that collapse in D (shifted by −δk) the reverse.
#[test]
fn the_collapse_verdicts_come_at_their_rates() {
    let mut rng = Stream::new(4106);
    let trials: usize = 300;
    let pick = [W_DESIGN[0], W_DESIGN[3]];
    for shift in [0.0, -0.91] {
        let (mut eff, mut real) = ([0usize; 4], [0usize; 4]);
        for t in 0..trials {
            let mut pts = vec![];
            for (c, a, w) in pick {
                let off = if a == 0.0 { 0.0 } else { 0.91 + shift };
                pts.extend(angle_points(&mut rng, (c, a), w, |d| flat_mean(d + off)));
            }
            for r in collapse::study(&pts, None, 7000 + t as u64) {
                let k = r.verdict as usize;
                match r.candidate {
                    Candidate::Effective => eff[k] += 1,
                    Candidate::Opening => real[k] += 1,
                    Candidate::Projected => {}
                }
            }
        }
        println!(
            "shift {shift}: D + δk [collapses, does not, not resolved, not testable] \
             {eff:?}, D {real:?} of {trials}"
        );
        let (right, wrong) = if shift == 0.0 {
            (eff, real)
        } else {
            (real, eff)
        };
        assert!(near(right[0], trials, 0.95), "shift {shift}: {right:?}");
        assert!(wrong[1] >= 95 * trials / 100, "shift {shift}: {wrong:?}");
    }
}

/// A clogging record (synthetic placeholders elsewhere) of `sizes` closed avalanches and
/// an open one of `open` grains, timed out at 10 s.
fn clog_record(
    container: &str,
    d: Real,
    a: Real,
    replica: u32,
    sizes: &[u32],
    open: u32,
) -> Record {
    let mut r = record(None, container, d, a, replica, 41, None);
    r.outcome = Outcome::TimedOut;
    r.discharge_time = 10.0;
    let avalanche = |s: u32| Avalanche {
        size: s,
        start: 0.0,
        last_exit: 0.05,
        duration: 0.05,
        clogged_at: 0.1,
        kinetic_energy: 0.0,
        arch: None,
    };
    r.clogging = Some(ClogReport {
        departed: vec![],
        reinserted: 0,
        avalanches: sizes.iter().map(|&s| avalanche(s)).collect(),
        open_size: open,
        open_start: 9.0,
        exits: None,
    });
    r
}

/// Records in, study and report out: replicas pool, the open avalanche is censored
/// (in S, not in n), a failed run is counted and left out, a point without a
/// complete avalanche is *not testable* everywhere with no NaN in a verdict, and a
/// record without a clogging report is refused with a message naming it.
#[test]
fn records_pool_and_a_point_without_a_clog_is_not_testable() {
    let mut failed = clog_record("silo", 3.0, 0.0, 2, &[5], 0);
    failed.outcome = Outcome::Failed;
    let records = vec![
        clog_record("silo", 2.5, 0.0, 0, &[10, 20, 30], 7),
        clog_record("silo", 2.5, 0.0, 1, &[40], 3),
        clog_record("silo", 3.0, 0.0, 0, &[], 500),
        failed,
        clog_record("silo", 2.5, 45.0, 0, &[1, 2], 0),
    ];
    let s = study(&records, None, None).unwrap();
    let p = &s.points[0];
    assert_eq!((p.runs, p.complete(), p.exposure()), (2, 4, 110));
    assert_eq!(p.censored, vec![7, 3]);
    assert!((p.mean_size().0 - 27.5).abs() < 1e-12);
    // n = 4: Garwood [1.0899, 10.2416] clogs, so ⟨s⟩ in [110/10.2416, 110/1.0899].
    let (_, lo, hi) = p.mean_size();
    assert!(
        (lo - 10.7405).abs() < 1e-3 && (hi - 100.93).abs() < 1e-2,
        "{lo} {hi}"
    );
    let empty = s.points.iter().find(|p| p.system.outlet_d == 3.0).unwrap();
    assert_eq!((empty.runs, empty.failed, empty.complete()), (1, 1, 0));
    assert!(empty.mean_size().0.is_infinite());
    assert_eq!(s.tails[1].3, TailVerdict::NotTestable);
    let md = super::report::report(&s, "runs/clogging/x", "x", 5, 5);
    let csv = super::report::points_csv(&s, "x");
    for text in [&md, &csv] {
        let mut words = text.split(|c: char| !c.is_alphanumeric());
        assert!(!words.any(|w| w == "NaN" || w == "inf"), "{text}");
    }
    // A record of another protocol.
    let mut plain = record(None, "silo", 2.5, 0.0, 0, 1, Some(1e-7));
    plain.replica = 3;
    let err = points(&[plain]).unwrap_err();
    assert!(
        err.contains("replica 3") && err.contains("no clogging report"),
        "{err}"
    );
    let _ = tail_tests(&s.points);
}

/// The step-5 comparison: the exact conditional test holds its 5% at the paper
/// tier's counts at 5 d (~16 clogs in 42,000 grains against a quick tier of ~2,200
/// grains at the same rate) and its rate-ratio interval covers at 95% or more
/// (Clopper–Pearson: conservative).
#[test]
fn the_two_rate_test_holds_its_size_and_its_ratio_covers() {
    let mut rng = Stream::new(4107);
    let trials = 2000;
    let lambda = 1.0 / 2600.0;
    let (e1, e2) = (42_000.0, 2_200.0);
    let (mut rejected, mut covered, mut made) = (0, 0, 0);
    for _ in 0..trials {
        let k1 = poisson_draw(rng.uniform(0.0, 1.0), lambda * e1);
        let k2 = poisson_draw(rng.uniform(0.0, 1.0), lambda * e2);
        let Some(((_, lo, hi), p)) = two_rates(k1, e1, k2, e2) else {
            continue;
        };
        made += 1;
        rejected += usize::from(p < 0.05);
        covered += usize::from(lo <= 1.0 && 1.0 <= hi);
    }
    println!("two rates: rejected {rejected}, covered {covered} of {made}");
    assert!(
        (rejected as Real) <= 0.05 * made as Real + 3.0 * (0.05 * 0.95 * made as Real).sqrt(),
        "size: {rejected} of {made}"
    );
    assert!(at_least(covered, made, 0.95), "covered {covered} of {made}");
    // A real difference: 4 jams in 2,200 grains (the quick tier at 5 d) against 16 clogs
    // in 42,000 is p < 0.05.
    assert!(two_rates(16, e1, 4, e2).unwrap().1 < 0.05);
}

/// The Poisson draws have their mean and variance on both branches (term by term,
/// and by the gamma function above a mean of 600).
#[test]
fn poisson_draws_have_their_moments() {
    let mut rng = Stream::new(4108);
    for mu in [3.7, 150.0, 2500.0] {
        let n = 20_000;
        let x: Vec<Real> = (0..n)
            .map(|_| poisson_draw(rng.uniform(0.0, 1.0), mu) as Real)
            .collect();
        let m = x.iter().sum::<Real>() / n as Real;
        let v = x.iter().map(|a| (a - m) * (a - m)).sum::<Real>() / (n - 1) as Real;
        assert!(
            (m - mu).abs() < 4.0 * (mu / n as Real).sqrt(),
            "μ = {mu}: mean {m}"
        );
        assert!((v / mu - 1.0).abs() < 0.05, "μ = {mu}: variance {v}");
    }
    assert_eq!(poisson_draw(0.5, 0.0), 0);
}

/// The fits on exact data (each count its expectation): exp(C D²) gives back C and A,
/// the power law its D_c and γ; with a clog at one size only there is no exp fit.
#[test]
fn the_fits_give_back_exact_data() {
    let xs = [2.5, 3.0, 4.0, 5.0];
    let exact = |mean: &dyn Fn(Real) -> Real| -> Vec<Obs> {
        xs.iter()
            .map(|&x| Obs {
                x,
                n: 1000,
                s: 1000.0 * mean(x),
            })
            .collect()
    };
    let e = fit_exp(&exact(&flat_mean)).unwrap();
    let c = libm::log(2600.0 / 139.0) / 18.75;
    assert!((e.c().0 - c).abs() < 1e-9, "{:?}", e.c());
    assert!((e.ln_a() - (libm::log(139.0) - 6.25 * c)).abs() < 1e-9);
    let f = compare(&exact(&power_mean));
    let p = f.power.unwrap();
    let gamma = libm::log(2600.0 / 139.0) / libm::log(3.5);
    assert!(
        (p.dc - 6.0).abs() < 1e-4 && (p.gamma().0 - gamma).abs() < 1e-3,
        "{p:?}"
    );
    assert_eq!(f.favoured, Favoured::Power);
    let one = [
        Obs {
            x: 2.5,
            n: 3,
            s: 100.0,
        },
        Obs {
            x: 3.0,
            n: 0,
            s: 100.0,
        },
    ];
    assert!(fit_exp(&one).is_none());
    assert!(lr_test(&one, &one).is_none());
}

/// Step 5's rows: a flat-silo point against the quick runs of its D (a jammed run one
/// jam over the grains it discharged, start-up jams counted), the quick runs of other
/// sizes and angles left out, the flat silo's sizes without quick runs named.
#[test]
fn the_jam_comparison_counts_each_quick_run_once() {
    let sys = |d: Real| System::of_parts(Container::Silo, d, 0.0);
    let pts = vec![
        point(sys(2.5), vec![(vec![100; 50], 0)]),
        point(sys(5.0), vec![(vec![2000; 16], 10_000)]),
    ];
    let mut quick: Vec<Record> = (0..8)
        .map(|i| record(None, "silo", 5.0, 0.0, i, 1, (i % 2 == 0).then_some(1e-7)))
        .collect();
    quick[1].remaining = vec![(0.0, 600), (0.05, 590)];
    quick.push(record(None, "silo", 5.0, 45.0, 0, 1, None));
    quick.push(record(None, "silo", 6.0, 0.0, 0, 1, None));
    let (rows, missing) = super::rates::compare(&pts, &quick);
    assert_eq!(missing, vec![2.5]);
    assert_eq!(rows.len(), 1);
    let r = &rows[0];
    assert_eq!(
        (r.clogs, r.quick, r.startup_jams),
        ((16, 42_000), (8, 4, 3510), 1)
    );
    let ((ratio, lo, hi), p) = r.test.unwrap();
    let want = (16.0 / 42_000.0) / (4.0 / 3510.0);
    assert!(
        (ratio - want).abs() < 1e-12 && lo < ratio && ratio < hi,
        "{ratio} {lo} {hi}"
    );
    assert!(p > 0.0 && p <= 1.0, "{p}");
}

/// Exit blocks of a run at outlet `d_out` (d): `blocks` blocks, each bin b a Poisson
/// count of mean `per_bin` of grains at speed 0.1 m/s whose direction from the vertical
/// is normal about `theta(b)` (radians) with spread `spread`. Symmetric scatter keeps
/// the mean velocity's direction at θ(b), so the true D⊥ is D · Σ Δx cos θ(b) / Σ Δx.
fn exit_blocks(
    rng: &mut Stream,
    d_out: Real,
    blocks: usize,
    per_bin: Real,
    theta: &dyn Fn(usize) -> Real,
    spread: Real,
) -> Vec<crate::protocol::exits::ExitBlock> {
    let bins = ((0.5 * d_out - 0.5) / crate::protocol::exits::BIN_D).ceil() as usize;
    (0..blocks)
        .map(|_| {
            let mut b = crate::protocol::exits::ExitBlock {
                count: vec![0; bins],
                inward: vec![0.0; bins],
                downward: vec![0.0; bins],
                cos: vec![0.0; bins],
            };
            for k in 0..bins {
                let n = poisson_draw(rng.uniform(0.0, 1.0), per_bin);
                for _ in 0..n {
                    // Box–Muller for the direction's scatter.
                    let (u1, u2) = (rng.uniform(1e-12, 1.0), rng.uniform(0.0, 1.0));
                    let z = (-2.0 * libm::log(u1)).sqrt() * libm::cos(std::f64::consts::TAU * u2);
                    let th = theta(k) + spread * z;
                    b.count[k] += 1;
                    b.inward[k] += 0.1 * libm::sin(th);
                    b.downward[k] += 0.1 * libm::cos(th);
                    b.cos[k] += libm::cos(th);
                }
            }
            b
        })
        .collect()
}

/// D⊥ of exact exits (every grain at its bin's direction) is D · mean cos θ(b), the
/// last bin weighted by its width; the jackknife of identical blocks is 0.
#[test]
fn the_projected_opening_of_exact_exits() {
    use super::exits::projection;
    let mut rng = Stream::new(1);
    // D = 2.5 d: bins [0, .25), [.25, .5), [.5, .75) d, all whole.
    let theta = |b: usize| [0.0, 0.3, 0.6][b];
    let blocks = exit_blocks(&mut rng, 2.5, 4, 50.0, &theta, 0.0);
    let p = projection(System::of_parts(Container::Silo, 2.5, 0.0), &blocks).unwrap();
    let want = 2.5 * (1.0 + libm::cos(0.3) + libm::cos(0.6)) / 3.0;
    assert!((p.opening - want).abs() < 1e-12, "{} {want}", p.opening);
    assert!((p.edge_deg - 0.6f64.to_degrees()).abs() < 1e-9);
    // Identical blocks: the jackknife sees no scatter.
    let same = vec![blocks[0].clone(); 5];
    let q = projection(System::of_parts(Container::Silo, 2.5, 0.0), &same).unwrap();
    assert!(q.se.abs() < 1e-12 && q.blocks == 5);
    // One block: no scatter to estimate, so no interval (NaN, shown as "—").
    let one = projection(System::of_parts(Container::Silo, 2.5, 0.0), &blocks[..1]).unwrap();
    assert!(one.se.is_nan() && one.lo.is_nan() && one.hi.is_nan() && one.blocks == 1);
    // Two blocks: the smallest jackknife, finite.
    let two = projection(System::of_parts(Container::Silo, 2.5, 0.0), &blocks[..2]).unwrap();
    assert!(two.se.is_finite() && two.lo <= two.opening && two.opening <= two.hi);
    // Without a crossing there is none.
    let mut empty = blocks[0].clone();
    empty.count.iter_mut().for_each(|c| *c = 0);
    assert!(projection(System::of_parts(Container::Silo, 2.5, 0.0), &[empty]).is_none());
}

/// The jackknife interval of D⊥ covers the true D⊥ at 95% (within 3 binomial standard
/// errors, 1000 runs) at the exits tier's thinnest design, D = 2.5 d with ~10 blocks
/// of ~15 grains a bin, and at D = 5 d (8 bins, ~60 a bin), the directions scattered by
/// 0.4 rad about a converging mean.
#[test]
fn the_projected_opening_interval_covers_at_95() {
    use super::exits::projection;
    let mut rng = Stream::new(4107);
    for (d_out, per_bin) in [(2.5, 15.0), (5.0, 60.0)] {
        let bins = ((0.5 * d_out - 0.5) / 0.25) as usize;
        let theta = move |b: usize| 0.8 * (b as Real + 0.5) / bins as Real;
        let truth = d_out * (0..bins).map(|b| libm::cos(theta(b))).sum::<Real>() / bins as Real;
        let trials = 1000;
        let mut hits = 0;
        for _ in 0..trials {
            let blocks = exit_blocks(&mut rng, d_out, 10, per_bin, &theta, 0.4);
            let p = projection(System::of_parts(Container::Silo, d_out, 0.0), &blocks).unwrap();
            hits += usize::from(p.lo <= truth && truth <= p.hi);
        }
        println!("D = {d_out} d: {hits} of {trials} cover D⊥ = {truth:.4} d");
        assert!(
            near(hits, trials, 0.95),
            "D = {d_out} d: {hits} of {trials}"
        );
    }
}

/// With D⊥ beside, the third candidate is tested: data that collapse exactly in D⊥ (the
/// flat silo's and the 70° bevel's ⟨s⟩ both the flat curve at their D⊥, the bevel's
/// D⊥ 0.9 d above the flat silo's at each D) give *collapses* for D⊥ (its distance the
/// 0.9 d) and *does not collapse* for D; without an exits table it is not testable.
#[test]
fn the_projected_candidate_is_tested_where_the_exits_are_beside() {
    use super::exits::Projection;
    let mut rng = Stream::new(4108);
    let ratio_flat = |d: Real| 1.0 - 0.25 / d;
    let perp = |a: Real, d: Real| d * ratio_flat(d) + if a == 0.0 { 0.0 } else { 0.9 };
    let mut pts = vec![];
    let mut table = vec![];
    for (c, a, w) in [W_DESIGN[0], W_DESIGN[3]] {
        // ⟨s⟩ at D⊥ on the flat curve, which runs in D⊥ as flat_mean runs in D.
        pts.extend(angle_points(&mut rng, (c, a), w, |d| {
            flat_mean(d + (perp(a, d) - d * ratio_flat(d)))
        }));
        for d in [2.5, 3.0, 4.0, 5.0] {
            let o = perp(a, d);
            table.push(Projection {
                system: System::of_parts(c, d, a),
                crossings: 1000,
                blocks: 10,
                opening: o,
                se: 0.01,
                lo: o - 0.02,
                hi: o + 0.02,
                edge_deg: 30.0,
                cos_grains: 0.9,
            });
        }
    }
    pts.sort_by_key(|p| p.system.sort_key());
    let rows = collapse::study(&pts, Some(&table), 4142);
    let row = |c: Candidate| rows.iter().find(|r| r.candidate == c).unwrap();
    let proj = row(Candidate::Projected);
    println!("{proj:?}");
    assert!((proj.distance.unwrap() - 0.9).abs() < 1e-12);
    assert_eq!(proj.verdict, Verdict::Collapses, "{proj:?}");
    assert_eq!(row(Candidate::Opening).verdict, Verdict::DoesNotCollapse);
    let none = collapse::study(&pts, None, 4142);
    let p = none
        .iter()
        .find(|r| r.candidate == Candidate::Projected)
        .unwrap();
    assert_eq!(p.verdict, Verdict::NotTestable);
    assert!(p.why.contains("exits"));
}

/// The collapse verdict at its edges: Holm p just below 0.05 rejects, just at it does
/// not; Δ₈₀ just inside the distance (either sign) collapses, just outside is not
/// resolved; without a distance, or at 0, nothing is resolved.
#[test]
fn the_collapse_verdict_at_its_edges() {
    let eps = 1e-9;
    assert_eq!(
        verdict_of(0.05 - eps, 0.1, Some(0.5)),
        Verdict::DoesNotCollapse
    );
    assert_eq!(verdict_of(0.05, 0.1, Some(0.5)), Verdict::Collapses);
    assert_eq!(verdict_of(0.5, 0.5, Some(0.5)), Verdict::Collapses);
    assert_eq!(verdict_of(0.5, 0.5 - eps, Some(-0.5)), Verdict::Collapses);
    assert_eq!(verdict_of(0.5, 0.5 + eps, Some(0.5)), Verdict::NotResolved);
    assert_eq!(verdict_of(0.5, 0.5 + eps, Some(-0.5)), Verdict::NotResolved);
    assert_eq!(verdict_of(0.5, 0.0, Some(0.0)), Verdict::NotResolved);
    assert_eq!(verdict_of(0.5, 0.0, None), Verdict::NotResolved);
    assert_eq!(
        verdict_of(0.5, Real::INFINITY, Some(1.0)),
        Verdict::NotResolved
    );
}
