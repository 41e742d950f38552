//! The δk(α; μ) study's statistics on synthetic data: the collapse test's size and
//! power, the δk intervals' coverage, the asymptote's verdicts.

use super::collapse::{test, Curve, Measure};
use super::study::study;
use crate::analysis::beverloo::G;
use crate::analysis::stats::Verdict;
use crate::analysis::synthetic::record;
use crate::math::Real;
use crate::record::Record;
use crate::rng::Stream;

/// The measured shape, roughly: δk = sin²α (0.5 at 45°, 0.88 at 70°, → 1 at 90°).
fn shape(alpha: Real) -> Real {
    alpha.to_radians().sin().powi(2)
}

const ANGLES: [Real; 11] = [
    0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 85.0, 90.0,
];

/// A curve at edge `theta` that collapses with the anchor's (edge 55°) in α/θ_s, with
/// independent N(0, se²) errors, except at α = 0.
fn noisy(theta: Real, se: Real, rng: &mut Stream, centre: Option<&Curve>) -> Curve {
    let angles: Vec<Real> = ANGLES[..10].to_vec();
    let dk = angles
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            let mean = match centre {
                Some(c) => c.dk[i],
                None => shape(a * 55.0 / theta),
            };
            if a == 0.0 {
                0.0
            } else {
                mean + se * rng.normal()
            }
        })
        .collect();
    Curve { angles, dk, theta }
}

/// Under an exact collapse in α/θ_s (edges 55°, 45°, 65°), the ratio test rejects at
/// about its 5% (the linear interpolation's error adds a little); it finds the plain
/// reading's deviation (the curves equal in α instead) most of the time, as its own
/// simulated power says.
#[test]
fn the_collapse_test_holds_its_size_and_finds_the_alternative() {
    let mut rng = Stream::new(11);
    let (trials, se) = (200, 0.03);
    let (mut rejected, mut power, mut rejected_plain) = (0, 0.0, 0);
    for t in 0..trials {
        let anchor = noisy(55.0, se, &mut rng, None);
        let others = vec![
            noisy(45.0, se, &mut rng, None),
            noisy(65.0, se, &mut rng, None),
        ];
        let draws: Vec<(Curve, Vec<Curve>)> = (0..200)
            .map(|_| {
                let a = noisy(55.0, se, &mut rng, Some(&anchor));
                let o = others
                    .iter()
                    .map(|c| noisy(c.theta, se, &mut rng, Some(c)))
                    .collect();
                (a, o)
            })
            .collect();
        let c = test(&anchor, &others, &draws, Measure::Ratio, t).unwrap();
        rejected += usize::from(c.p < 0.05);
        power += c.power / trials as Real;
        let plain = test(&anchor, &others, &draws, Measure::Plain, t).unwrap();
        rejected_plain += usize::from(plain.p < 0.05);
    }
    let size = rejected as Real / trials as Real;
    let limit = 0.05 + 3.0 * (0.05 * 0.95 / trials as Real).sqrt() + 0.02;
    assert!(size < limit, "size {size} (limit {limit})");
    // The plain test sees the real friction effect; the ratio test's power against
    // the plain reading is the same separation seen from the other side.
    let found = rejected_plain as Real / trials as Real;
    assert!(found > 0.8, "plain rejected in {found}");
    assert!(power > 0.8, "simulated power {power}");
}

/// Records of a silo at every angle of [`ANGLES`] (up to 85°) and D = 5, 6, 7 d with
/// `n` realisations, δk(α) = `scale` · sin²α, k(0) = 1.4, C̃ = 0.0132, 3.9% scatter.
fn records(rng: &mut Stream, variant: Option<&str>, scale: Real, n: u32) -> Vec<Record> {
    let d = 1e-3;
    let mut out = vec![];
    for &a in &ANGLES[..10] {
        for outlet in [5.0, 6.0, 7.0] {
            let k = 1.4 - scale * shape(a);
            let w = 0.0132 * G.sqrt() * ((outlet - k) * d).powf(1.5);
            for r in 0..n {
                let w = w * (1.0 + 0.039 * rng.normal());
                out.push(record(variant, "silo", outlet, a, r, 7, Some(w)));
            }
        }
    }
    out
}

/// The δk(85°) interval covers the truth at about 95% at the quick tier's design
/// (3 sizes, 8 realisations, 3.9% scatter), with a 95% half-width of about 0.085 d
/// (printed: the design's precision); the asymptote's verdicts follow the data: at
/// 32 realisations a curve reaching 0.99 d is *reproduced*, one overshooting to 1.3 d
/// *contradicted*.
#[test]
fn the_dk_intervals_cover_and_the_asymptote_verdicts_follow() {
    let mut rng = Stream::new(12);
    let trials = 40;
    let truth = shape(85.0);
    let (mut covered, mut width) = (0, 0.0);
    for _ in 0..trials {
        let recs = records(&mut rng, None, 1.0, 8);
        let s = study(&recs, &[(None, 0.5)], 1e-3, 1.0);
        let t = &s.asymptote_tests[0];
        let h = t.offset.half_width(0.95);
        covered += usize::from((t.offset.value + 1.0 - truth).abs() <= h);
        width += h / trials as Real;
    }
    println!("δk(85°) at 8 per system: mean 95% half-width {width:.3} d");
    assert!(width > 0.06 && width < 0.11, "half-width {width}");
    let p = covered as Real / trials as Real;
    assert!(
        p >= 0.95 - 3.0 * (0.05 * 0.95 / trials as Real).sqrt(),
        "coverage {p}"
    );
    let mut recs = records(&mut rng, None, 1.0, 32);
    recs.extend(records(&mut rng, Some("over"), 1.3 / truth, 32));
    let s = study(&recs, &[(None, 0.5), (Some("over".into()), 0.2)], 1e-3, 1.0);
    let t = &s.asymptote_tests;
    assert_eq!(t[0].verdict(), Verdict::Reproduced, "{t:?}");
    assert_eq!(t[1].verdict(), Verdict::Contradicted, "{t:?}");
    assert!(t[1].offset.value > 0.2 && t[0].power > 0.9, "{t:?}");
    // No profiles: no edge, so no collapse test.
    assert!(s.collapse.iter().all(|c| c.1.is_none()));
}

/// The asymptote's row at its edges: a 90% interval of δk − 2τ ending just inside
/// +0.1 d passes the equivalence test, one just outside does not; a 95% interval just
/// excluding 0 is against the claim, one just including it is not.
#[test]
fn the_asymptote_row_decides_at_its_edges() {
    use super::study::{asymptote_evidence, ASYMPTOTE_MARGIN};
    use crate::analysis::stats::{t_quantile, Estimate};
    let df = 200.0;
    let (t90, t95) = (t_quantile(0.95, df), t_quantile(0.975, df));
    let se = 0.03;
    let e = |value| Estimate { value, se, df };
    let inside = asymptote_evidence(e(ASYMPTOTE_MARGIN - t90 * se - 1e-4));
    let outside = asymptote_evidence(e(ASYMPTOTE_MARGIN - t90 * se + 1e-4));
    assert!(
        inside.for_claim < 0.05 && outside.for_claim > 0.05,
        "{inside:?} {outside:?}"
    );
    let excludes = asymptote_evidence(e(-(t95 * se + 1e-4)));
    let includes = asymptote_evidence(e(-(t95 * se - 1e-4)));
    assert!(
        excludes.against < 0.05 && includes.against > 0.05,
        "{excludes:?} {includes:?}"
    );
    let none = asymptote_evidence(Estimate {
        value: 0.0,
        se: f64::NAN,
        df,
    });
    assert_eq!((none.for_claim, none.against), (1.0, 1.0));
}
