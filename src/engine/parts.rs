//! The step for grains of one size, split into parts that threads can take, with the
//! same bits for any number of parts.
//!
//! Each part owns a range of grain slots and the pairs whose grain i is in it (the pair
//! list is sorted by i, so these are a range of it too); the cuts share out pairs and
//! grains together. A step is three parallel stages:
//! - **drift** (each part its range of grains): half kick, drift, wrap, checks, and
//!   each grain's weight into its force, the start of its contact sums;
//! - **contacts** (each part its grains, and the pairs that reach them): gravity into its
//!   grains' force where no drift put it there; then the pairs whose grain i is an
//!   earlier part's and whose grain j is its own ("incoming": the earlier part computes
//!   them too, for its grain i), added to grain j only; then its own pairs, added to
//!   grain i and, where grain j is its own too, to grain j; then its grains' wall
//!   contacts. All through the batched law ([`crate::engine::kernel`]). Each pair's
//!   spring is advanced in place in the list by one part, the owner of grain i; the
//!   incoming pairs' springs are copied into their other part before any part starts (so
//!   none reads a spring that its owner is advancing). Each grain's wall springs are
//!   written by its part. Between the steps of one
//!   [`Scene::run_steps`](crate::engine::scene::Scene::run_steps) each part keeps its new
//!   wall springs and walks them at the next step, while the cuts stay the same (the list
//!   stays in that thread's cache); the scene's list is made from them whenever something
//!   else needs it (see `Parts::settle_walls`);
//! - **kick** (each part its grains): the closing half kick, once the guard has
//!   passed; between the steps of one `run_steps`, the next drift takes it instead.
//!
//! Only a grain's part writes its force, so no cache line goes back and forth between
//! threads. A grain g's pairs in pair-list order are (i, g) for i < g, by i, then
//! (g, j), by j: those with i in earlier parts come first, then its own part's. So each
//! grain's force is summed in the order of the one-contact loop (gravity, its pairs in
//! pair-list order, its walls in wall order) whatever the number of parts; an incoming
//! pair, computed from the same inputs by the same operations, gives the same bits in
//! both parts. The largest overlap is the first largest in list order (each part keeps
//! the first of its own pairs and walls, the parts are merged front to back with a
//! strict comparison). A part count of one runs every stage on the calling thread.
//!
//! This file is the machinery of `Executor::Parts` ([`crate::engine::executor`]): the
//! cuts, the threads, and what each stage hands to its parts. The contact stage of one
//! part is [`crate::engine::staging`]'s, the kicks and the drift
//! [`crate::engine::integrate`]'s.

use crate::engine::contact::{WallSpring, Worst};
use crate::engine::geometry::{TwoPlanes, Wall};
use crate::engine::grid::Reference;
use crate::engine::integrate::{drift_part, half_kick, Kick, Moves};
use crate::engine::isa::Isa;
use crate::engine::kernel::Shape;
use crate::engine::material::{ContactParams, WallConstants};
use crate::engine::particles::Particles;
use crate::engine::staging::{contacts, gather_incoming, Ctx, ForcesStart, Part};
use crate::engine::team::{self, Team};
use crate::math::{Real, Vec3};
use std::sync::Mutex;
use std::sync::OnceLock;

/// The parts of a scene's step and the threads that run them.
#[derive(Debug)]
pub struct Parts {
    /// The threads asked for (the caller's included).
    threads: usize,
    /// One per core the threads may use ([`team::parts_for`]), unless made with
    /// [`Parts::with_parts`].
    parts: Vec<Part>,
    /// The threads, started at the first stage that needs them (more than one part).
    team: OnceLock<Team>,
    /// The grain count and list version the cuts were made for (`None`: grains only).
    cut_for: Option<(usize, u64)>,
    /// Each part's new wall springs of the last force evaluation, where
    /// [`WallsAt::Parts`] (else buffers): each part then walks its own, in its own
    /// thread's cache, as long as the cuts stay the same.
    wall_prev: Vec<Vec<WallSpring>>,
    /// Where the last force evaluation's wall springs are.
    walls_at: WallsAt,
}

/// Where the newest wall springs are: in the scene's list, or still with the parts
/// that made them (`Parts::wall_prev`), until [`Parts::settle_walls`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum WallsAt {
    /// The scene's list is the newest.
    Scene,
    /// The parts' lists are.
    Parts,
}

impl Default for Parts {
    fn default() -> Self {
        Parts {
            threads: 1,
            parts: vec![Part::new(0)],
            team: OnceLock::new(),
            cut_for: None,
            wall_prev: vec![vec![]],
            walls_at: WallsAt::Scene,
        }
    }
}

impl Clone for Parts {
    /// A copy with as many parts, whose threads start when it first steps (scratch is
    /// not copied: it is rebuilt each step). Cloning a scene starts no thread.
    fn clone(&self) -> Self {
        let parts = self.parts.len();
        Parts {
            threads: self.threads,
            parts: (0..parts).map(Part::new).collect(),
            team: OnceLock::new(),
            cut_for: None,
            wall_prev: vec![vec![]; parts],
            walls_at: WallsAt::Scene,
        }
    }
}

impl Parts {
    /// The step on `threads` threads (one: the caller's), cut into one part per core
    /// they may use ([`team::parts_for`]); any thread takes any part.
    pub fn new(threads: usize) -> Result<Parts, String> {
        Parts::with_parts(threads, team::parts_for(threads))
    }

    /// [`Parts::new`] cut into `parts` parts whatever the cores (1 to
    /// [`team::PARTS_PER_THREAD`] per thread).
    pub fn with_parts(threads: usize, parts: usize) -> Result<Parts, String> {
        let threads = threads.max(1);
        let most = threads * team::PARTS_PER_THREAD;
        if !(1..=most).contains(&parts) {
            return Err(format!("{parts} parts for {threads} threads: 1 to {most}"));
        }
        let team = OnceLock::new();
        if threads > 1 {
            let t = Team::with_parts(threads, parts)
                .map_err(|e| format!("cannot start {threads} threads: {e}"))?;
            let _ = team.set(t);
        }
        Ok(Parts {
            threads,
            parts: (0..parts).map(Part::new).collect(),
            team,
            cut_for: None,
            wall_prev: vec![vec![]; parts],
            walls_at: WallsAt::Scene,
        })
    }

    /// Number of threads, the caller's included.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Number of parts.
    pub fn parts(&self) -> usize {
        self.parts.len()
    }

    /// The threads, if more than one.
    pub(crate) fn team(&self) -> Option<&Team> {
        team_of(&self.team, self.threads, self.parts.len())
    }

    /// Cuts `n` grains into ranges, one per part, and the pair list (sorted by grain i)
    /// at their starts, so that each part's pairs have their grain i in it. Low slots
    /// are grain i of more pairs than high ones (i < j), so the cuts share out pairs
    /// and grains together (a grain's walls and sums cost about one pair), not grains.
    fn cut(&mut self, n: usize, pairs: &[[u32; 2]]) {
        let t = self.parts.len();
        let before = |g: usize| pairs.partition_point(|p| (p[0] as usize) < g);
        let total = pairs.len() + n;
        let mut start = (0, 0);
        for (k, part) in self.parts.iter_mut().enumerate() {
            let end = if k + 1 == t {
                (n, pairs.len())
            } else {
                let target = total * (k + 1) / t;
                // The first grain whose pairs and grains before it reach the target.
                let (mut lo, mut hi) = (start.0, n);
                while lo < hi {
                    let mid = (lo + hi) / 2;
                    if before(mid) + mid < target {
                        lo = mid + 1;
                    } else {
                        hi = mid;
                    }
                }
                (lo, before(lo))
            };
            part.grains = (start.0, end.0);
            part.pairs = (start.1, end.1);
            start = end;
        }
    }

    /// Runs `f` on every part with its own slices of the grain arrays (`grain`, cut at
    /// the parts' grain ranges) and of the pair springs (cut at its pair range; a
    /// stage without springs passes none), on the team's threads (any part on any).
    fn run<const G: usize, F>(&mut self, grain: [&mut [Vec3]; G], springs: &mut [Vec3], f: &F)
    where
        F: Fn(&mut Part, [&mut [Vec3]; G], &mut [Vec3]) + Sync,
    {
        let team = team_of(&self.team, self.threads, self.parts.len());
        run_parts(&mut self.parts, team, grain, springs, f)
    }
}

/// The team of `threads` threads: none for one, else started on first use (a clone's
/// threads start here; a failure to start them is fatal, as it would be at the clone).
fn team_of(team: &OnceLock<Team>, threads: usize, parts: usize) -> Option<&Team> {
    (threads > 1).then(|| {
        team.get_or_init(|| {
            Team::with_parts(threads, parts)
                .unwrap_or_else(|e| panic!("cannot start the step's {threads} threads: {e}"))
        })
    })
}

/// [`Parts::run`] on the parts and team borrowed apart from the rest of [`Parts`].
fn run_parts<const G: usize, F>(
    parts: &mut [Part],
    team: Option<&Team>,
    grain: [&mut [Vec3]; G],
    springs: &mut [Vec3],
    f: &F,
) where
    F: Fn(&mut Part, [&mut [Vec3]; G], &mut [Vec3]) + Sync,
{
    if parts.len() == 1 {
        // One part: it owns everything.
        return f(&mut parts[0], grain, springs);
    }
    let mut rest = grain;
    let mut rest_springs = springs;
    let with_springs = !rest_springs.is_empty();
    let mut jobs = Vec::with_capacity(parts.len());
    for part in parts.iter_mut() {
        let g = part.grains.1 - part.grains.0;
        let mine: [&mut [Vec3]; G] = std::array::from_fn(|k| take_front(&mut rest[k], g));
        let p = if with_springs {
            part.pairs.1 - part.pairs.0
        } else {
            0
        };
        let sp = take_front(&mut rest_springs, p);
        jobs.push(Mutex::new(Some((part, mine, sp))));
    }
    let job = |k: usize| {
        let job = jobs[k].lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some((part, g, sp)) = job {
            f(part, g, sp);
        }
    };
    match team {
        Some(team) => team.run(jobs.len(), &job),
        // Several parts on one thread: one after the other.
        None => (0..jobs.len()).for_each(job),
    }
}

/// The first `n` values of `s`, leaving the rest in `s`.
fn take_front<'a>(s: &mut &'a mut [Vec3], n: usize) -> &'a mut [Vec3] {
    let (front, back) = std::mem::take(s).split_at_mut(n);
    *s = back;
    front
}

/// The scene's pieces a force evaluation needs, borrowed apart.
pub(crate) struct Forces<'a> {
    /// The grain–grain contact constants.
    pub c: ContactParams,
    /// The grain–wall contact constants: one set, or each wall's.
    pub wall_c: WallConstants<'a>,
    pub dt: Real,
    pub periodic: Option<Real>,
    pub gravity: Vec3,
    /// The one radius and mass of every grain.
    pub r: Real,
    pub m: Real,
    /// What the grains' forces hold (see [`Moves::weight`]).
    pub start: ForcesStart,
    pub pos: &'a [Vec3],
    pub vel: &'a [Vec3],
    pub omega: &'a [Vec3],
    pub force: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
    pub pairs: &'a [[u32; 2]],
    /// An upper bound of j − i over `pairs`.
    pub span: usize,
    /// The list's version ([`crate::engine::grid::Neighbours`]): the cuts are kept while it
    /// and the grain count stay the same.
    pub version: u64,
    /// The pair springs, this step's, advanced in place.
    pub springs: &'a mut [Vec3],
    pub walls: &'a [Wall],
    pub wall_springs: &'a mut Vec<WallSpring>,
}

impl Parts {
    /// Stage 5 of the step for grains of one size: F, T at the current state, the
    /// springs advanced. The new wall springs stay with the parts (see
    /// [`Parts::settle_walls`]). Returns the largest overlap.
    pub(crate) fn forces(&mut self, s: Forces<'_>) -> Worst {
        let n = s.pos.len();
        if self.cut_for != Some((n, s.version)) {
            // The parts' wall springs were made for the old cuts.
            self.settle_walls(s.wall_springs);
            self.cut(n, s.pairs);
            self.cut_for = Some((n, s.version));
        }
        let ctx = Ctx {
            c: s.c,
            wall_c: s.wall_c,
            dt: s.dt,
            periodic: s.periodic,
            r: s.r,
            weight: s.m * s.gravity,
            start: s.start,
            // R* = RR/(R+R), m* = mm/(m+m): the one-contact loop's expressions.
            pair_shape: Shape {
                r_eff: s.r * s.r / (s.r + s.r),
                m_eff: s.m * s.m / (s.m + s.m),
                w_scale: 1.0,
                r_torque: s.r,
                reach: Some(s.r + s.r),
            },
            wall_shape: Shape {
                r_eff: s.r,
                m_eff: s.m,
                w_scale: s.r,
                r_torque: s.r,
                reach: None,
            },
            pos: s.pos,
            vel: s.vel,
            omega: s.omega,
            pairs: s.pairs,
            isa: Isa::detect(),
            two_planes: TwoPlanes::of(s.walls),
            walls: s.walls,
            wall_springs: &s.wall_springs[..],
            wall_prev: (self.walls_at == WallsAt::Parts).then_some(&self.wall_prev[..]),
        };
        // Each part advances its own pairs' springs in place: the incoming pairs' are
        // copied first.
        for part in &mut self.parts {
            gather_incoming(part, s.pairs, s.springs, s.span);
        }
        let team = team_of(&self.team, self.threads, self.parts.len());
        run_parts(
            &mut self.parts,
            team,
            [&mut *s.force, &mut *s.torque],
            s.springs,
            &|part, [f, t], sp| contacts(part, &ctx, f, t, sp),
        );
        // The new wall springs stay with the parts (the old lists become their
        // buffers); the scene's list is made from them when it is next needed.
        for (part, prev) in self.parts.iter_mut().zip(self.wall_prev.iter_mut()) {
            std::mem::swap(&mut part.wall_next, prev);
        }
        self.walls_at = WallsAt::Parts;
        let mut pairs = Worst::default();
        let mut walls = Worst::default();
        for part in &self.parts {
            pairs.merge(part.worst_pairs);
            walls.merge(part.worst_walls);
        }
        if walls.overlap > pairs.overlap {
            walls
        } else {
            pairs
        }
    }

    /// Stage 7 for grains of one mass, each part its grains: v += (Δt/2)(1/m) F,
    /// ω += (Δt/2)(1/I) T, with `kick` = Δt/2 · (1/m, 1/I).
    pub(crate) fn kick(&mut self, p: &mut Particles, kick: Kick) {
        self.run(
            [
                &mut p.force[..],
                &mut p.torque[..],
                &mut p.vel[..],
                &mut p.omega[..],
            ],
            &mut [],
            &|_, [f, t, v, w], _| half_kick(v, w, f, t, kick),
        );
    }

    /// Makes `scene`'s wall springs, sorted by (slot, wall), the parts' new ones if
    /// these are still with them (the first part's list becomes the scene's, the
    /// others' are appended); else leaves it.
    pub(crate) fn settle_walls(&mut self, scene: &mut Vec<WallSpring>) {
        if std::mem::replace(&mut self.walls_at, WallsAt::Scene) == WallsAt::Scene {
            return;
        }
        std::mem::swap(scene, &mut self.wall_prev[0]);
        for prev in &self.wall_prev[1..] {
            scene.extend_from_slice(prev);
        }
    }

    /// Stages 1–2 for grains of one mass, with the constants `moves`: v += (Δt/2)(1/m) F,
    /// ω += (Δt/2)(1/I) T ([`Kicks::ClosingAndOpening`](crate::engine::integrate::Kicks): two such additions, the last
    /// step's closing kick and this one's), x += Δt v, x wrapped; F then the weight and T zero
    /// ([`Moves::weight`]). Returns whether a grain is below the removal height and the
    /// list's new travel bound
    /// ([`crate::engine::grid::Neighbours::travel`]), `None` where a grain moved farther
    /// than the pair list allows (`reference`: the positions at the list's build, see
    /// [`crate::engine::grid::Neighbours::stale`]; `None`: stale), or the slot of the
    /// first grain whose state is not finite.
    pub(crate) fn drift(
        &mut self,
        p: &mut Particles,
        moves: &Moves,
        reference: Option<Reference<'_>>,
    ) -> Result<(bool, Option<Real>), usize> {
        // The last force evaluation's cuts (it was of these grains), or even ones.
        if self.parts.last().map(|p| p.grains.1) != Some(p.len()) {
            self.cut(p.len(), &[]);
            self.cut_for = None;
        }
        self.run(
            [
                &mut p.pos[..],
                &mut p.vel[..],
                &mut p.omega[..],
                &mut p.force[..],
                &mut p.torque[..],
            ],
            &mut [],
            &|part, [x, v, w, f, t], _| {
                let reference = reference.map(|r| Reference {
                    pos: &r.pos[part.grains.0..part.grains.1],
                    ..r
                });
                let d = drift_part(x, v, w, f, t, moves, reference);
                part.below = d.below;
                part.bad = d.bad.map(|k| part.grains.0 + k);
                part.travel = d.travel;
            },
        );
        let (mut below, mut travel) = (false, Some(0.0));
        for part in &self.parts {
            if let Some(bad) = part.bad {
                return Err(bad);
            }
            below |= part.below;
            travel = travel.zip(part.travel).map(|(a, b): (Real, Real)| a.max(b));
        }
        Ok((below, travel))
    }
}
