//! The clogging protocol (issue #41, SPEC §9): a clog is a true arch, the flow between
//! clogs has the rate of an uninterrupted discharge, and a run is the same bits on any
//! number of threads.

use silo::engine::geometry::{Cell, Container};
use silo::engine::material::Material;
use silo::protocol::{discharge, settle, Clogging, FrameSchedule, Outcome, Protocol, Report};

const D: f64 = 1e-3;

/// No scheduled frames (the clogs' frames go to no recorder here).
const FRAMES: FrameSchedule = FrameSchedule {
    interval: 0.01,
    count: 0,
};

/// A small scene's protocol: `grains` grains, the smoke tiers' settling, the jam
/// threshold per grain as theirs.
fn protocol(grains: usize, seed: u64) -> Protocol {
    let mut pr = Protocol::paper(grains, seed);
    pr.end_count = grains / 4;
    pr.settle_time_max = 0.15;
    pr.settle_energy = 2.5e-5 * grains as f64 / 150.0;
    pr
}

/// The silo 20 d wide with outlet `outlet_d` d and bevel angle `angle` (degrees).
fn cell(outlet_d: f64, angle: f64) -> Cell {
    Cell::new(
        Container::Silo,
        20.0 * D,
        1.1 * D,
        outlet_d * D,
        angle,
        0.5 * D,
        D,
    )
    .unwrap()
}

/// Settles `pr` in `cell` and discharges it on `threads` threads.
fn run(cell: &Cell, pr: &Protocol, threads: usize) -> Report {
    let mut s = settle(cell, &Material::PAPER, pr, &mut |_, _| {}).unwrap();
    s.scene.set_threads(threads).unwrap();
    discharge(s, cell, pr, FRAMES, &mut [], &mut |_, _| {}).unwrap()
}

#[test]
fn clogs_are_true_arches_and_a_run_is_the_same_bits_on_two_threads() {
    let c = cell(2.5, 0.0);
    let mut pr = protocol(150, 7);
    pr.clogging = Some(Clogging {
        avalanches: 4,
        exit_sample: None,
    });
    pr.discharge_time_max = 3.0;
    let rep = run(&c, &pr, 1);
    assert_eq!(
        rep.outcome,
        Outcome::Finished,
        "4 clogs at 2.5 d within 3 s"
    );
    let cl = rep.clogging.as_ref().unwrap();
    assert_eq!(cl.avalanches.len(), 4);
    assert_eq!(
        (cl.open_size, cl.open_start),
        (0, cl.avalanches[3].clogged_at)
    );
    let per_jam = (pr.jam_interval / pr.record_interval).round() as usize;
    let mut start = 0.0;
    for a in &cl.avalanches {
        // A true arch: no grain left over the jam interval before the clog was seen,
        // and the grains were still.
        let k = rep
            .remaining
            .iter()
            .position(|r| r.0 == a.clogged_at)
            .unwrap();
        let window = &cl.departed[k - per_jam..=k];
        assert!(window.iter().all(|&n| n == cl.departed[k]), "{window:?}");
        assert!(a.kinetic_energy < pr.settle_energy);
        assert_eq!(a.start, start);
        assert!(a.start <= a.last_exit && a.last_exit + pr.jam_interval <= a.clogged_at + 1e-4);
        start = a.clogged_at;
        // Its arch spans the opening, left to right, over the lip, its grains touching.
        let arch = a.arch.as_ref().expect("an arch spans the outlet");
        let (first, last) = (arch.positions[0], arch.positions[arch.grains() - 1]);
        assert!(
            arch.grains() >= 2 && first[0] < 0.0 && last[0] > 0.0,
            "{arch:?}"
        );
        for w in arch.positions.windows(2) {
            let gap = ((w[0][0] - w[1][0]).powi(2) + (w[0][2] - w[1][2]).powi(2)).sqrt();
            assert!(gap < 1.02 * D, "{arch:?}");
        }
        assert!(arch.angles_deg.iter().all(|a| (0.0..360.0).contains(a)));
        let max = arch.angles_deg.iter().copied().fold(0.0, f64::max);
        assert_eq!(arch.max_angle_deg, max);
    }
    let sizes: u32 = cl.avalanches.iter().map(|a| a.size).sum();
    assert_eq!(sizes, *cl.departed.last().unwrap());
    // The head stays: grains that left come back on top.
    assert!(cl.reinserted > 0);
    assert!(rep.remaining.iter().all(|r| r.1 as usize + 15 >= pr.grains));
    // Two threads: the same report, bit for bit.
    assert_eq!(run(&c, &pr, 2), rep);
}

/// Mean and standard error of `x`.
fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

#[test]
fn the_flow_between_clogs_has_the_rate_of_an_uninterrupted_discharge() {
    // Regression: reinserted grains stacked above the column's highest grain rained
    // from ever higher and raised W by 17%; they now land from about a diameter.
    let c = cell(5.0, 0.0);
    let v = silo::rate::grain_volume(D);
    // Three packings, each on its own thread (the test's cost is three discharges
    // twice over; the results are collected in seed order).
    let one = |seed: u64| -> (f64, f64) {
        // From the same settled packing: the uninterrupted discharge's W (SPEC §7) …
        let mut pr = protocol(300, seed);
        let s = settle(&c, &Material::PAPER, &pr, &mut |_, _| {}).unwrap();
        let once = discharge(s.clone(), &c, &pr, FRAMES, &mut [], &mut |_, _| {}).unwrap();
        assert_eq!(once.outcome, Outcome::Finished);
        let fit = silo::rate::fit_rate(&once.remaining, v, pr.end_count as u32, 0.2, 0.8);
        let plain = fit.unwrap().rate / v;
        // … and the clogging protocol's flow between clogs, in grains/s.
        pr.clogging = Some(Clogging {
            avalanches: 100,
            exit_sample: None,
        });
        pr.discharge_time_max = 0.8;
        let rep = discharge(s, &c, &pr, FRAMES, &mut [], &mut |_, _| {}).unwrap();
        (
            plain,
            rep.clogging.unwrap().flow_rate(rep.discharge_time).unwrap(),
        )
    };
    let both: Vec<(f64, f64)> = std::thread::scope(|sc| {
        let runs: Vec<_> = (1..4).map(|seed| sc.spawn(move || one(seed))).collect();
        runs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let (plain, clogging): (Vec<f64>, Vec<f64>) = both.into_iter().unzip();
    let ((wp, sp), (wc, sc)) = (mean_se(&plain), mean_se(&clogging));
    // Within the 95% interval of the difference (t at 4 degrees of freedom).
    let half = 2.78 * (sp * sp + sc * sc).sqrt();
    assert!(
        (wc - wp).abs() < half,
        "W = {wp:.1} ± {sp:.1} uninterrupted, {wc:.1} ± {sc:.1} between clogs: {plain:?} {clogging:?}"
    );
}

/// In a steep hopper whose column does not reach up its inclined walls, a grain put
/// back on top lands on the wall, never inside it: the clogging study's reduced scene
/// (180 grains, 20 d) at 70° failed on its first reinsertions before (a grain a radius
/// deep in wall 2 at t = 0.36 s, the overlap guard stopping the run).
#[test]
fn grains_put_back_in_a_steep_hopper_land_on_its_wall() {
    let c = Cell::new(
        Container::Hopper,
        20.0 * D,
        1.1 * D,
        2.5 * D,
        70.0,
        0.5 * D,
        D,
    )
    .unwrap();
    let mut pr = protocol(180, 41);
    pr.settle_time_max = 0.4;
    pr.settle_energy = 3e-5;
    pr.end_count = 30;
    pr.clogging = Some(Clogging {
        avalanches: 3,
        exit_sample: None,
    });
    pr.discharge_time_max = 1.0;
    let rep = run(&c, &pr, 1);
    assert_ne!(rep.outcome, Outcome::Failed, "{rep:?}");
    let cl = rep.clogging.as_ref().unwrap();
    assert!(cl.reinserted > 0, "grains were put back: {}", cl.reinserted);
}

/// The look at the exits (SPEC §9, `protocol::exits`) changes nothing: the run with it
/// has the same avalanches and final state as the run without. It sees every grain
/// that left once (a grain may bounce back above the lip and cross again, so at
/// least once), and the flat outlet's flow converges: grains off the centre move
/// inwards as they leave, and every cos θ lies in (0, 1].
#[test]
fn the_look_at_the_exits_changes_nothing_and_sees_every_exit() {
    let c = cell(3.0, 0.0);
    let mut pr = protocol(150, 11);
    pr.clogging = Some(Clogging {
        avalanches: 3,
        exit_sample: None,
    });
    pr.discharge_time_max = 2.0;
    let plain = run(&c, &pr, 1);
    pr.clogging = Some(Clogging {
        avalanches: 3,
        exit_sample: Some(5e-4),
    });
    let looked = run(&c, &pr, 2);
    assert_eq!(plain.final_hash, looked.final_hash);
    let (a, b) = (
        plain.clogging.as_ref().unwrap(),
        looked.clogging.as_ref().unwrap(),
    );
    assert_eq!(a.avalanches, b.avalanches);
    assert_eq!(a.departed, b.departed);
    assert!(a.exits.is_none());
    let ex = b.exits.as_ref().unwrap();
    let left = *b.departed.last().unwrap() as u64;
    assert!(left >= 20, "{left} grains left");
    let sum = |f: &dyn Fn(&silo::protocol::exits::ExitBlock, usize) -> f64, bin: usize| -> f64 {
        ex.blocks.iter().map(|k| f(k, bin)).sum()
    };
    let bins = ex.blocks[0].count.len();
    assert_eq!(bins, 4, "|x| up to D/2 − R = 1 d in quarter diameters");
    let count: Vec<f64> = (0..bins)
        .map(|b| sum(&|k, b| k.count[b] as f64, b))
        .collect();
    let total: f64 = count.iter().sum();
    assert!(
        total >= left as f64 && total <= 1.05 * left as f64 + 2.0,
        "{total} crossings, {left} left"
    );
    for (b, &n) in count.iter().enumerate() {
        let cos = sum(&|k, b| k.cos[b], b);
        assert!(cos > 0.0 && cos <= n + 1e-9, "bin {b}");
    }
    let outer = (2..bins).map(|b| sum(&|k, b| k.inward[b], b)).sum::<f64>();
    assert!(
        outer > 0.0,
        "the flow converges: Σu = {outer} m/s off the centre"
    );
}
