//! A team of threads that run the parts of a job: the step hands work to its threads
//! several times per step (every 50–500 µs), and on a virtual machine a thread that
//! went to sleep takes tens of microseconds to wake (its virtual CPU may have been
//! given back to the host), longer than some of the work it is woken for. So a thread
//! that waits (a helper for the next job, the caller for the last part) polls a few
//! hundred times, then yields its core to any other thread that can run there, and
//! parks only after 2 ms.
//!
//! A job is a closure `f(p)` to run once for every part p in 0..parts. Thread k takes
//! its own parts (p ≡ k modulo the thread count) first, then any part nobody has
//! claimed yet: a thread that the system has not scheduled (more threads than free
//! cores) leaves its parts to those that run instead of holding the job up, and a
//! waiting thread yields its core to one that still works. [`Team::run`] returns when
//! every part is done, so the closure may borrow from the caller's stack.
//!
//! Which thread runs a part never changes what it computes: the parts of every stage
//! write disjoint data.

use std::any::Any;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::{JoinHandle, Thread};
use std::time::{Duration, Instant};

/// The most parts of one job, per thread of the team.
pub const PARTS_PER_THREAD: usize = 8;

/// How long a waiting thread polls and yields before it parks: longer than the serial
/// work between two hand-overs of a step, so that a helper is awake when the next job
/// comes. While it yields, a thread that holds a part and shares its core runs (three
/// threads on two cores ran as fast as two with it: 34.5–38.1 M grain-steps/s against
/// 29.6–38.0; parking after 50 µs gave the same with three and about 2% less with two
/// on this project's VM, within its noise).
const SPIN: Duration = Duration::from_micros(2000);

/// How many parts a job for `threads` threads is cut into: one per core they may use
/// (`available_parallelism`, which follows the process's CPU affinity and quota), at
/// most one per thread. More parts than cores would leave one part waiting for a core
/// while the others are done (three parts on two cores run at about two thirds of the
/// rate of two); the threads beyond the cores find no part and park.
pub fn parts_for(threads: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(threads, |n| n.get());
    threads.min(cores).max(1)
}

/// The posted job: a pointer to the caller's closure, valid while a part is unfinished.
type Job = *const (dyn Fn(usize) + Sync);

struct Posted {
    /// The job's number: 1, 2, … in the order posted.
    number: u64,
    job: SendJob,
    parts: usize,
    caller: Thread,
}

struct Shared {
    /// The number of the last job posted.
    current: AtomicU64,
    /// Per part slot, the number of the last job that claimed it. Thread claims part p
    /// of job n by raising slot p to n (`fetch_max`): it has it if the slot was below
    /// n. A job is over only once each of its parts' slots has reached its number, so
    /// a thread that read an old job can never take a part of it, or of a new one.
    slots: Box<[AtomicU64]>,
    /// The current job (`None` between jobs).
    posted: Mutex<Option<Posted>>,
    /// Parts of the current job finished.
    done: AtomicUsize,
    /// The first panic of a part of the current job.
    panic: Mutex<Option<Box<dyn Any + Send>>>,
    /// The team is being dropped.
    stop: AtomicBool,
}

#[derive(Clone, Copy)]
struct SendJob(Job);
// SAFETY: the closure behind the pointer is `Sync`, and `Team::run` keeps it alive
// until every part is done; a part is only run after its claim succeeded (see
// `Shared::slots`), which cannot happen once the job is over.
unsafe impl Send for SendJob {}

/// Threads that run jobs together with the calling thread.
pub struct Team {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
    /// Held through [`Team::run`]: one job at a time.
    running: Mutex<()>,
    /// How many parts its jobs are cut into.
    parts: usize,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Team({} threads)", self.threads())
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Team {
    /// The calling thread and `threads − 1` helpers, for jobs of [`parts_for`] parts.
    pub fn new(threads: usize) -> std::io::Result<Team> {
        Team::with_parts(threads, parts_for(threads))
    }

    /// [`Team::new`], for jobs of `parts` parts whatever the cores (tests cut the step
    /// into more parts than this machine has cores: the bits must not change).
    pub fn with_parts(threads: usize, parts: usize) -> std::io::Result<Team> {
        let threads = threads.max(1);
        let parts = parts.clamp(1, threads * PARTS_PER_THREAD);
        let shared = Arc::new(Shared {
            current: AtomicU64::new(0),
            slots: (0..threads * PARTS_PER_THREAD)
                .map(|_| AtomicU64::new(0))
                .collect(),
            posted: Mutex::new(None),
            done: AtomicUsize::new(0),
            panic: Mutex::new(None),
            stop: AtomicBool::new(false),
        });
        let mut helpers = vec![];
        for k in 1..threads {
            let shared = shared.clone();
            helpers.push(
                std::thread::Builder::new()
                    .name(format!("silo-step-{k}"))
                    .spawn(move || helper(&shared, k, threads))?,
            );
        }
        Ok(Team {
            shared,
            helpers,
            running: Mutex::new(()),
            parts,
        })
    }

    /// Number of threads, the caller's included.
    pub fn threads(&self) -> usize {
        self.helpers.len() + 1
    }

    /// How many parts its jobs are cut into ([`parts_for`] its threads, unless made
    /// [`Team::with_parts`]).
    pub fn parts(&self) -> usize {
        self.parts
    }

    /// The most parts one job may have.
    pub fn max_parts(&self) -> usize {
        self.shared.slots.len()
    }

    /// Runs `f(p)` once for every part p in 0..parts (at most [`Team::max_parts`]),
    /// on whichever threads are free, thread k taking parts p ≡ k first, and returns
    /// when all are done. A panic in a part is raised here.
    pub fn run(&self, parts: usize, f: &(dyn Fn(usize) + Sync)) {
        assert!(
            parts <= self.max_parts(),
            "{parts} parts: at most {}",
            self.max_parts()
        );
        if self.helpers.is_empty() {
            return (0..parts).for_each(f);
        }
        let _one = lock(&self.running);
        let s = &*self.shared;
        let number = s.current.load(Ordering::Relaxed) + 1;
        // SAFETY (lifetime): the pointer is dereferenced only by a thread that claimed
        // a part of this job, and this function does not return before every part is
        // done (see `SendJob`).
        let job: Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(f) };
        s.done.store(0, Ordering::Relaxed);
        *lock(&s.posted) = Some(Posted {
            number,
            job: SendJob(job),
            parts,
            caller: std::thread::current(),
        });
        s.current.store(number, Ordering::Release);
        for h in &self.helpers {
            h.thread().unpark();
        }
        work(s, number, f, parts, 0, self.threads(), false);
        wait(|| s.done.load(Ordering::Acquire) == parts);
        *lock(&s.posted) = None;
        if let Some(p) = lock(&s.panic).take() {
            std::panic::resume_unwind(p);
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        for h in self.helpers.drain(..) {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

/// Spins for up to [`SPIN`], then parks until `ready` holds (whoever makes it hold
/// unparks this thread; a stale wake-up only costs one more check).
fn wait(ready: impl Fn() -> bool) {
    let start = Instant::now();
    let mut spins = 0u32;
    while !ready() {
        spins = spins.saturating_add(1);
        if spins < 256 {
            std::hint::spin_loop();
        } else if start.elapsed() < SPIN {
            std::thread::yield_now();
        } else {
            std::thread::park();
        }
    }
}

/// Thread `k` of `threads` on job `number`: claims and runs its parts, its own (p ≡ k)
/// first, until none is left unclaimed; a `helper` that finishes the job's last part
/// unparks the job's caller.
fn work(
    s: &Shared,
    number: u64,
    f: &(dyn Fn(usize) + Sync),
    parts: usize,
    k: usize,
    threads: usize,
    helper: bool,
) {
    let own = (k..parts).step_by(threads);
    let others = (0..parts).filter(|p| p % threads != k);
    for p in own.chain(others) {
        if s.slots[p].fetch_max(number, Ordering::AcqRel) >= number {
            continue;
        }
        if let Err(e) = catch_unwind(AssertUnwindSafe(|| f(p))) {
            lock(&s.panic).get_or_insert(e);
        }
        if s.done.fetch_add(1, Ordering::AcqRel) + 1 == parts && helper {
            // The job is still posted: its caller waits for this part.
            if let Some(p) = lock(&s.posted).as_ref().filter(|p| p.number == number) {
                p.caller.unpark();
            }
        }
    }
}

fn helper(s: &Shared, k: usize, threads: usize) {
    let mut seen = 0u64;
    loop {
        wait(|| s.stop.load(Ordering::Acquire) || s.current.load(Ordering::Acquire) != seen);
        if s.stop.load(Ordering::Acquire) {
            return;
        }
        let posted = {
            let posted = lock(&s.posted);
            // With no job posted, the last one is over: `current` is its number
            // (a new one is posted under this lock before `current` moves).
            seen = posted
                .as_ref()
                .map_or(s.current.load(Ordering::Acquire), |p| p.number);
            posted.as_ref().map(|p| (p.number, p.job, p.parts))
        };
        if let Some((number, job, parts)) = posted {
            // SAFETY: dereferenced only in `work` after a successful claim (`SendJob`).
            let f = unsafe { &*job.0 };
            work(s, number, f, parts, k, threads, true);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_part_runs_once_whatever_the_threads() {
        for threads in [1, 2, 3, 5] {
            let team = Team::new(threads).unwrap();
            for round in 0..500 {
                let parts = (1 + round % 9).min(team.max_parts());
                let hits: Vec<AtomicUsize> = (0..parts).map(|_| AtomicUsize::new(0)).collect();
                team.run(parts, &|p| {
                    hits[p].fetch_add(round, Ordering::Relaxed);
                });
                for h in &hits {
                    assert_eq!(h.load(Ordering::Relaxed), round);
                }
            }
        }
    }

    #[test]
    fn a_busy_thread_leaves_its_parts_to_the_others() {
        // Two threads, four parts: the caller's own are 0 and 2, the helper's 1 and 3.
        // Part 0 waits until the three others are done, so the helper must take part 2
        // (the caller's) as well as its own.
        let team = Team::new(2).unwrap();
        let others = AtomicUsize::new(0);
        let by = Mutex::new(vec![]);
        team.run(4, &|p| {
            if p == 0 {
                let start = Instant::now();
                while others.load(Ordering::Acquire) < 3 {
                    assert!(
                        start.elapsed() < Duration::from_secs(20),
                        "part 2 was not taken"
                    );
                    std::hint::spin_loop();
                }
            } else {
                lock(&by).push((p, std::thread::current().name().map(String::from)));
                others.fetch_add(1, Ordering::Release);
            }
        });
        let by = by.into_inner().unwrap();
        assert_eq!(by.len(), 3);
        assert!(by
            .iter()
            .all(|(_, name)| name.as_deref() == Some("silo-step-1")));
    }

    #[test]
    fn a_panicking_part_is_raised_by_run() {
        let team = Team::new(2).unwrap();
        for bad in [0, 1] {
            let r = catch_unwind(AssertUnwindSafe(|| {
                team.run(2, &|p| {
                    if p == bad {
                        panic!("part {bad}");
                    }
                })
            }));
            let msg = r.expect_err("the panic is raised");
            assert_eq!(
                msg.downcast_ref::<String>().map(String::as_str),
                Some(&*format!("part {bad}"))
            );
        }
        // The team still works.
        let hits = AtomicUsize::new(0);
        team.run(4, &|_| {
            hits.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(hits.load(Ordering::Relaxed), 4);
    }
}
