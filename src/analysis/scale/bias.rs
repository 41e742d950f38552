//! A reduced scene's bias against the paper scene over all systems, jointly.

use crate::analysis::stats::Estimate;
use crate::analysis::System;
use crate::math::Real;
use crate::record::Record;

/// A reduced scene's bias against the paper scene over all systems, jointly.
#[derive(Clone, Debug, PartialEq)]
pub struct Bias {
    /// The mean over the systems of W/W_paper − 1 (each system one vote), with its
    /// jackknife error and Welch df.
    pub estimate: Estimate,
    /// Systems in the mean (two or more rates in both scenes).
    pub systems: Vec<System>,
    /// Systems left out (fewer than two rates in a scene: a jackknife without them
    /// would empty it).
    pub left_out: Vec<System>,
    /// Replicas (independent packings) in the paper scene and in this one.
    pub replicas: (usize, usize),
}

/// The mean over `systems` of W/W_paper − 1 for the reduced scene `variant`, with a
/// delete-one-replica jackknife in each scene: the replica is the independent unit
/// (the systems of one replica share its packing), so leaving one out at a time keeps
/// every correlation between systems in the error. Var = Σ over the two scenes of
/// (R − 1)/R Σᵣ (b₍₋ᵣ₎ − b̄₍·₎)², df by Welch–Satterthwaite from R − 1 each. None
/// without two systems or two replicas a side. Coverage checked on synthetic data with
/// correlated systems in `tests/statistics.rs`.
pub fn bias(records: &[Record], variant: &str) -> Option<Bias> {
    // Per scene: system → [(replica, rate)].
    let table = |v: Option<&str>| {
        let mut t: Vec<(System, Vec<(u32, Real)>)> = vec![];
        for r in records.iter().filter(|r| r.variant.as_deref() == v) {
            let Some(f) = r.rate else { continue };
            let s = System::of(r);
            match t.iter_mut().find(|x| x.0 == s) {
                Some(x) => x.1.push((r.replica, f.rate)),
                None => t.push((s, vec![(r.replica, f.rate)])),
            }
        }
        t.sort_by_key(|x| x.0.sort_key());
        t
    };
    let (p, q) = (table(None), table(Some(variant)));
    let mut systems = vec![];
    let mut left_out = vec![];
    for (s, ps) in &p {
        match q.iter().find(|x| x.0 == *s) {
            Some((_, qs)) if ps.len() >= 2 && qs.len() >= 2 => systems.push(*s),
            Some(_) => left_out.push(*s),
            None => {}
        }
    }
    if systems.len() < 2 {
        return None;
    }
    let pick = |t: &[(System, Vec<(u32, Real)>)], s: &System| {
        t.iter()
            .find(|x| x.0 == *s)
            .map(|x| x.1.clone())
            .unwrap_or_default()
    };
    let mean_without = |v: &[(u32, Real)], drop: Option<u32>| {
        let w: Vec<Real> = v
            .iter()
            .filter(|x| Some(x.0) != drop)
            .map(|x| x.1)
            .collect();
        w.iter().sum::<Real>() / w.len() as Real
    };
    let b = |drop_p: Option<u32>, drop_q: Option<u32>| {
        systems
            .iter()
            .map(|s| mean_without(&pick(&q, s), drop_q) / mean_without(&pick(&p, s), drop_p) - 1.0)
            .sum::<Real>()
            / systems.len() as Real
    };
    let replicas = |t: &[(System, Vec<(u32, Real)>)]| {
        let mut r: Vec<u32> = systems
            .iter()
            .flat_map(|s| pick(t, s).into_iter().map(|x| x.0))
            .collect();
        r.sort_unstable();
        r.dedup();
        r
    };
    let (rp, rq) = (replicas(&p), replicas(&q));
    if rp.len() < 2 || rq.len() < 2 {
        return None;
    }
    let jack = |reps: &[u32], f: &dyn Fn(u32) -> Real| {
        let v: Vec<Real> = reps.iter().map(|&r| f(r)).collect();
        let n = v.len() as Real;
        let m = v.iter().sum::<Real>() / n;
        (n - 1.0) / n * v.iter().map(|x| (x - m).powi(2)).sum::<Real>()
    };
    let vp = jack(&rp, &|r| b(Some(r), None));
    let vq = jack(&rq, &|r| b(None, Some(r)));
    Some(Bias {
        estimate: Estimate {
            value: b(None, None),
            se: (vp + vq).sqrt(),
            df: crate::analysis::stats::welch_df(&[
                (vp, (rp.len() - 1) as Real),
                (vq, (rq.len() - 1) as Real),
            ]),
        },
        systems,
        left_out,
        replicas: (rp.len(), rq.len()),
    })
}
