//! The queue a run's workers take their realisations from: realisations that settle
//! to the same packing form a group, settled once, whose realisations then discharge
//! their own clones on whichever worker is free.

use super::one::run_one_from;
use super::progress::{log_every, Progress, LOG_EVERY_DEFAULT, LOG_EVERY_VAR};
use super::resume::Todo;
use super::{RunOptions, RunnerError};
use crate::manifest::{Loaded, Plan};
use crate::protocol::{settle, Outcome, Settled};
use crate::record::{packing_key, record_json, reject, write_realisation};
use std::collections::{BTreeMap, VecDeque};
use std::path::Path;
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

/// Runs the realisations `todo` on `opts.jobs` workers, writing each record into `dir`
/// as it is done. Returns the realisations that failed and the records that did not
/// reproduce the verified ones on disk; an error once any worker has met one.
pub(super) fn work_through(
    loaded: &Loaded,
    plan: &Plan,
    dir: &Path,
    todo: &[Todo],
    opts: &RunOptions,
) -> Result<(Vec<usize>, Vec<String>), RunnerError> {
    let groups = packing_groups(todo);
    let work = Work {
        loaded,
        plan,
        dir,
        progress: Progress::new(
            todo,
            opts.progress,
            log_every(std::env::var(LOG_EVERY_VAR).ok().as_deref()).unwrap_or_else(|e| {
                crate::say(&format!("{e}; using {LOG_EVERY_DEFAULT} s"));
                Some(std::time::Duration::from_secs_f64(LOG_EVERY_DEFAULT))
            }),
        ),
        failed: Mutex::new(vec![]),
        not_reproduced: Mutex::new(vec![]),
        first_error: Mutex::new(None),
    };
    let queue = Queue::new(&groups);
    let jobs = opts.jobs.max(1).min(todo.len().max(1));
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| work.work(&queue));
        }
    });
    work.progress.bar.finish_and_clear();
    if let Some(e) = work.first_error.into_inner().unwrap() {
        return Err(e);
    }
    Ok((
        work.failed.into_inner().unwrap(),
        work.not_reproduced.into_inner().unwrap(),
    ))
}

/// Realisations that settle to the same packing (common random numbers) form a group:
/// settled once, then each discharges its own clone, on whichever worker is free (see
/// [`Work::work`]). Groups keep index order.
fn packing_groups<'a, 'b>(todo: &'b [Todo<'a>]) -> Vec<Vec<&'b Todo<'a>>> {
    let mut groups: Vec<Vec<&Todo>> = vec![];
    let mut by_key: BTreeMap<String, usize> = BTreeMap::new();
    for item in todo {
        let k = packing_key(item.0);
        match by_key.get(&k) {
            Some(&g) => groups[g].push(item),
            None => {
                by_key.insert(k, groups.len());
                groups.push(vec![item]);
            }
        }
    }
    groups
}

/// What a run's workers share: the plan, its folder, the progress bar and what they
/// found.
struct Work<'a> {
    loaded: &'a Loaded,
    plan: &'a Plan,
    dir: &'a Path,
    progress: Progress,
    failed: Mutex<Vec<usize>>,
    not_reproduced: Mutex<Vec<String>>,
    first_error: Mutex<Option<RunnerError>>,
}

/// A queued piece of a run's work: a group not started yet, or one realisation of a
/// group whose packing is settled.
enum Queued<'g, 'a> {
    Group(&'g [&'g Todo<'a>]),
    Settled(&'g Todo<'a>, Arc<Result<Settled, String>>),
}

/// What a worker takes from the queue: a group's packing to settle (while the guard
/// lives, the group counts as being settled), or a realisation to run, from its group's
/// settled packing when it has one.
enum Task<'q, 'g, 'a> {
    Settle(&'g [&'g Todo<'a>], InSettling<'q, 'g, 'a>),
    Run(&'g Todo<'a>, Option<Arc<Result<Settled, String>>>),
}

/// The work left, and how many groups are being settled: a worker that finds the queue
/// empty waits while any is, since their realisations are still to come.
struct Queue<'g, 'a> {
    state: Mutex<(VecDeque<Queued<'g, 'a>>, usize)>,
    changed: Condvar,
}

impl<'g, 'a> Queue<'g, 'a> {
    fn new(groups: &'g [Vec<&'g Todo<'a>>]) -> Self {
        Queue {
            state: Mutex::new((groups.iter().map(|g| Queued::Group(g)).collect(), 0)),
            changed: Condvar::new(),
        }
    }

    /// The next task, or `None` once nothing is left and nothing is coming.
    fn take(&self) -> Option<Task<'_, 'g, 'a>> {
        let mut state = self.state.lock().unwrap();
        loop {
            match state.0.pop_front() {
                Some(Queued::Group(g)) if g.len() > 1 => {
                    state.1 += 1;
                    return Some(Task::Settle(g, InSettling(self)));
                }
                Some(Queued::Group(g)) => return Some(Task::Run(g[0], None)),
                Some(Queued::Settled(item, settled)) => {
                    return Some(Task::Run(item, Some(settled)))
                }
                None if state.1 == 0 => return None,
                None => state = self.changed.wait(state).unwrap(),
            }
        }
    }
}

/// A group being settled. [`InSettling::done`] queues its realisations; dropped either
/// way (or in a panic), it wakes the waiting workers.
struct InSettling<'q, 'g, 'a>(&'q Queue<'g, 'a>);

impl<'g, 'a> InSettling<'_, 'g, 'a> {
    /// Puts the group's realisations `items` at the front of the queue, in order, for
    /// any worker.
    fn done(self, items: &'g [&'g Todo<'a>], settled: &Arc<Result<Settled, String>>) {
        let mut state = self.0.state.lock().unwrap();
        for item in items.iter().rev() {
            state
                .0
                .push_front(Queued::Settled(item, Arc::clone(settled)));
        }
    }
}

impl Drop for InSettling<'_, '_, '_> {
    fn drop(&mut self) {
        self.0.state.lock().unwrap().1 -= 1;
        self.0.changed.notify_all();
    }
}

impl Work<'_> {
    /// One worker: takes tasks until none is left. A group that shares a packing is
    /// settled once; its other realisations then go to the front of the queue, for
    /// another worker to take meanwhile, and its first runs here (each realisation
    /// discharges its own clone of the packing, so which worker runs it changes no
    /// bit).
    fn work(&self, queue: &Queue<'_, '_>) {
        while let Some(task) = queue.take() {
            let ok = match task {
                Task::Settle(group, guard) => {
                    // A group's settling is timed with its first realisation.
                    let start = Instant::now();
                    let first = group[0].0;
                    let packing = first.packing();
                    let settled = Arc::new(
                        settle(
                            &packing.cell,
                            &packing.material,
                            &packing.protocol,
                            &mut |ph, t| self.progress.update(first.index, ph, t),
                        )
                        .map_err(|e| e.to_string()),
                    );
                    guard.done(&group[1..], &settled);
                    self.one(group[0], Some(&settled), start)
                }
                Task::Run(item, settled) => self.one(item, settled.as_deref(), Instant::now()),
            };
            if !ok {
                return;
            }
        }
    }

    /// Runs one realisation (from `settled` when its group's packing is given) and
    /// writes its record; `start` is when its wall time began. False once any worker
    /// has met an error.
    fn one(
        &self,
        &(spec, ref expect): &Todo,
        settled: Option<&Result<Settled, String>>,
        start: Instant,
    ) -> bool {
        if self.first_error.lock().unwrap().is_some() {
            return false;
        }
        let result = run_one_from(
            self.loaded,
            self.plan,
            spec,
            self.dir,
            settled,
            &mut |ph, t| self.progress.update(spec.index, ph, t),
        );
        self.progress.stopped(spec.index);
        let wall = start.elapsed().as_secs_f64();
        // Compared before anything is written: a record that does not give the verified
        // bytes back is put beside them, and the folder is left as it was.
        let written = result.and_then(|rec| {
            let json = record_json(&rec)?;
            match expect {
                Some(old) if *old != json => reject(self.dir, spec, &rec, &json)?,
                _ => write_realisation(self.dir, spec, &rec, &json, wall, expect.is_some())?,
            }
            Ok((rec, json))
        });
        match written {
            Ok((rec, json)) => {
                if rec.outcome == Outcome::Failed {
                    self.failed.lock().unwrap().push(spec.index);
                }
                let mut line = format!(
                    "#{} {}: {}{} ({wall:.1} s)",
                    spec.index,
                    spec.stem(),
                    rec.outcome,
                    rec.rate
                        .map_or(String::new(), |r| format!(", W = {:.4e} m³/s", r.rate)),
                );
                match expect {
                    Some(old) if *old == json => {
                        line.push_str("; record byte-identical to the one on disk")
                    }
                    Some(_) => {
                        line.push_str(
                            "; record DIFFERS from the one on disk, which is kept; the rerun's \
                             is beside it (.json.rejected)",
                        );
                        self.not_reproduced.lock().unwrap().push(format!(
                            "{}/realisations/{}.json",
                            self.dir.display(),
                            spec.stem()
                        ));
                    }
                    None => {}
                }
                self.progress.finished(spec.index, line);
            }
            Err(e) => {
                *self.first_error.lock().unwrap() = Some(RunnerError::Output(e));
            }
        }
        true
    }
}
