//! A team of threads that wait spinning for the next job: the step hands work to its
//! threads several times per step (every 100–500 µs), and on a virtual machine a
//! thread that went to sleep takes tens of microseconds to wake, longer than some
//! of the work it is woken for. So the helpers spin (then yield, then nap) between
//! jobs, and a job starts on every thread within a microsecond of being posted.
//!
//! A job is a closure `f(k)` run once for every k in 0..threads, k = 0 on the calling
//! thread; [`Team::run`] returns when every k is done, so the closure may borrow from
//! the caller's stack.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The posted job: a pointer to the caller's closure, valid until all helpers are done.
type Job = *const (dyn Fn(usize) + Sync);

struct Shared {
    /// Incremented for each job; helpers run a job when it changes.
    epoch: AtomicU64,
    /// The current job, written before `epoch` is incremented.
    job: Mutex<Option<SendJob>>,
    /// Helpers finished with the current job.
    done: AtomicUsize,
    /// A helper's job panicked.
    panicked: AtomicBool,
    /// The team is being dropped.
    stop: AtomicBool,
}

#[derive(Clone, Copy)]
struct SendJob(Job);
// SAFETY: the closure behind the pointer is `Sync`, and `Team::run` keeps it alive
// until every helper has finished calling it.
unsafe impl Send for SendJob {}

/// Threads that run jobs together with the calling thread.
pub struct Team {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Team({} threads)", self.threads())
    }
}

impl Team {
    /// The calling thread and `threads − 1` helpers.
    pub fn new(threads: usize) -> std::io::Result<Team> {
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            job: Mutex::new(None),
            done: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
        });
        let mut helpers = vec![];
        for k in 1..threads.max(1) {
            let shared = shared.clone();
            helpers.push(
                std::thread::Builder::new()
                    .name(format!("silo-step-{k}"))
                    .spawn(move || helper(&shared, k))?,
            );
        }
        Ok(Team { shared, helpers })
    }

    /// Number of threads, the caller's included.
    pub fn threads(&self) -> usize {
        self.helpers.len() + 1
    }

    /// Runs `f(k)` for every k in 0..threads, k = 0 here, and returns when all are done.
    /// A panic in a helper's `f` is raised here.
    pub fn run(&self, f: &(dyn Fn(usize) + Sync)) {
        if self.helpers.is_empty() {
            return f(0);
        }
        let s = &*self.shared;
        // SAFETY (lifetime): the pointer is used by helpers only between the epoch
        // increment below and their `done` increment, and this function does not
        // return before `done` counts every helper.
        let job: Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(f) };
        *s.job.lock().unwrap_or_else(|e| e.into_inner()) = Some(SendJob(job));
        s.done.store(0, Ordering::Relaxed);
        s.epoch.fetch_add(1, Ordering::Release);
        for h in &self.helpers {
            h.thread().unpark();
        }
        let mine = catch_unwind(AssertUnwindSafe(|| f(0)));
        // Spin, then yield: with more threads than cores, a helper may need this core.
        let mut spins = 0u32;
        while s.done.load(Ordering::Acquire) < self.helpers.len() {
            spins = spins.saturating_add(1);
            if spins < 1 << 12 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        *s.job.lock().unwrap_or_else(|e| e.into_inner()) = None;
        if let Err(p) = mine {
            std::panic::resume_unwind(p);
        }
        if s.panicked.swap(false, Ordering::Relaxed) {
            panic!("a step thread panicked");
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        self.shared.epoch.fetch_add(1, Ordering::Release);
        for h in self.helpers.drain(..) {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

fn helper(s: &Shared, k: usize) {
    let mut seen = 0;
    loop {
        // Spin about 50 µs, then yield for about 2 ms, then nap a millisecond at a time.
        let start = Instant::now();
        let mut spins = 0u32;
        let epoch = loop {
            let e = s.epoch.load(Ordering::Acquire);
            if e != seen {
                break e;
            }
            spins = spins.wrapping_add(1);
            if spins < 1 << 14 {
                std::hint::spin_loop();
            } else if start.elapsed() < Duration::from_millis(2) {
                std::thread::yield_now();
            } else {
                std::thread::park_timeout(Duration::from_millis(1));
            }
        };
        seen = epoch;
        if s.stop.load(Ordering::Acquire) {
            return;
        }
        let job = *s.job.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(SendJob(job)) = job {
            // SAFETY: `Team::run` keeps the closure alive until `done` counts us.
            let f = unsafe { &*job };
            if catch_unwind(AssertUnwindSafe(|| f(k))).is_err() {
                s.panicked.store(true, Ordering::Relaxed);
            }
        }
        s.done.fetch_add(1, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_thread_runs_each_job_once() {
        let team = Team::new(3).unwrap();
        for round in 0..1000 {
            let hits: Vec<AtomicUsize> = (0..3).map(|_| AtomicUsize::new(0)).collect();
            team.run(&|k| {
                hits[k].fetch_add(round, Ordering::Relaxed);
            });
            for h in &hits {
                assert_eq!(h.load(Ordering::Relaxed), round);
            }
        }
    }
}
