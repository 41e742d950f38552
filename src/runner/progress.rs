//! A run's progress: a bar on a terminal, lines in a log, both counting expected
//! grain-steps.

use super::resume::Todo;
use crate::math::Real;
use crate::protocol::Phase;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Instant;

/// The environment variable that sets the interval (s) of the progress lines a run
/// prints when stderr is not a terminal (a pipe, `nohup`, a Slurm task's log); 0 turns
/// them off. Default [`LOG_EVERY_DEFAULT`].
pub const LOG_EVERY_VAR: &str = "SILO_PROGRESS_SECONDS";

/// Seconds between progress lines in a log, unless [`LOG_EVERY_VAR`] says otherwise.
pub const LOG_EVERY_DEFAULT: Real = 30.0;

/// The interval of progress lines from the value of [`LOG_EVERY_VAR`] (`None`: unset):
/// `Ok(None)` for 0 (no lines), an error naming the variable and the range otherwise.
pub fn log_every(value: Option<&str>) -> Result<Option<std::time::Duration>, String> {
    let Some(v) = value else {
        return Ok(Some(std::time::Duration::from_secs_f64(LOG_EVERY_DEFAULT)));
    };
    match v.trim().parse::<Real>() {
        Ok(0.0) => Ok(None),
        Ok(x) if (0.1..=86_400.0).contains(&x) => Ok(Some(std::time::Duration::from_secs_f64(x))),
        _ => Err(format!(
            "{LOG_EVERY_VAR}={v:?}: seconds between progress lines, 0 (none) or in [0.1, 86400]"
        )),
    }
}

/// Progress lines for a log (stderr not a terminal): one every `every`, and one at each
/// phase change of a realisation.
struct LogLines {
    every: std::time::Duration,
    start: Instant,
    /// When the last line was printed, and each running realisation's phase then.
    last: Mutex<(Instant, BTreeMap<usize, Phase>)>,
}

/// A run's progress bar. It counts expected grain-steps (simulated time × grains /
/// Δt), so that its ETA moves from the first seconds on, not only when a realisation
/// ends; on a pipe it is hidden, each finished realisation is a line, and progress
/// lines ([`LogLines`]) say where the running ones are.
pub(super) struct Progress {
    pub(super) bar: indicatif::ProgressBar,
    /// Whether lines are printed at all (`RunOptions::progress`).
    say: bool,
    /// Per realisation: expected grain-steps, grain-steps per simulated second, and
    /// the expected settling time (the discharge's clock starts at the opening).
    expected: BTreeMap<usize, (Real, Real, Real)>,
    /// Expected grain-steps of the realisations finished.
    finished_steps: Mutex<Real>,
    /// Where each running realisation is: phase and simulated time.
    running: Mutex<BTreeMap<usize, (Phase, Real)>>,
    /// Progress lines, when stderr is not a terminal.
    log: Option<LogLines>,
    /// The realisations' stems, for the lines.
    stems: BTreeMap<usize, String>,
}

impl Progress {
    pub(super) fn new(
        todo: &[Todo],
        say: bool,
        log_every: Option<std::time::Duration>,
    ) -> Progress {
        let expected: BTreeMap<usize, (Real, Real, Real)> = todo
            .iter()
            .map(|(s, _)| {
                let (settle, _) = s.protocol.expected_times(s.outlet_d);
                (
                    s.index,
                    (s.expected_grain_steps(), s.grain_steps_per_second(), settle),
                )
            })
            .collect();
        let expected_total: Real = expected.values().map(|e| e.0).sum();
        let bar = if say && std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(expected_total.max(1.0) as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:30} {percent}% of the expected grain-steps, {elapsed} elapsed, ETA {eta} | {msg}",
                )
                .expect("template"),
            );
            b
        } else {
            indicatif::ProgressBar::hidden()
        };
        let log = (say && bar.is_hidden())
            .then_some(log_every)
            .flatten()
            .map(|every| LogLines {
                every,
                start: Instant::now(),
                last: Mutex::new((Instant::now(), BTreeMap::new())),
            });
        Progress {
            bar,
            say,
            expected,
            finished_steps: Mutex::new(0.0),
            running: Mutex::new(BTreeMap::new()),
            log,
            stems: todo.iter().map(|(s, _)| (s.index, s.stem())).collect(),
        }
    }

    /// The total expected grain-steps of the run.
    fn total(&self) -> Real {
        self.expected.values().map(|e| e.0).sum::<Real>().max(1.0)
    }

    /// A progress line, when one is due: every `every`, or when a running realisation
    /// changed phase since the last line.
    fn log_line(&self, running: &BTreeMap<usize, (Phase, Real)>) {
        let Some(log) = &self.log else { return };
        let mut last = log.last.lock().unwrap();
        let phases: BTreeMap<usize, Phase> = running.iter().map(|(i, (ph, _))| (*i, *ph)).collect();
        let changed = phases.iter().any(|(i, ph)| last.1.get(i) != Some(ph));
        if !changed && last.0.elapsed() < log.every {
            return;
        }
        let done = self.position(running) as Real / self.total();
        let elapsed = log.start.elapsed().as_secs_f64();
        let eta = if done > 0.0 {
            format!("ETA {}", clock(elapsed * (1.0 - done) / done))
        } else {
            "ETA unknown".into()
        };
        let now: Vec<String> = running
            .iter()
            .map(|(&i, &(ph, t))| {
                let phase = match ph {
                    Phase::Settling => "settling",
                    _ => "discharge",
                };
                format!(
                    "#{i} {} {phase} t = {t:.2} s ({:.0}%)",
                    self.stems[&i],
                    100.0 * self.done_steps(i, ph, t) / self.expected[&i].0
                )
            })
            .collect();
        crate::say(&format!(
            "progress: {:.1}% of the expected grain-steps, {} elapsed, {eta} | {}",
            100.0 * done,
            clock(elapsed),
            now.join(", ")
        ));
        *last = (Instant::now(), phases);
    }

    /// The expected grain-steps realisation `index` has done at phase `ph`, simulated
    /// time `t` (the discharge's clock starts at the opening), at most its expected cost.
    fn done_steps(&self, index: usize, ph: Phase, t: Real) -> Real {
        let (cost, per_second, settle) = self.expected[&index];
        let sim = match ph {
            Phase::Settling => t,
            _ => settle + t,
        };
        (sim * per_second).min(cost)
    }

    /// Expected grain-steps done: the finished realisations' and the running ones' so far.
    fn position(&self, running: &BTreeMap<usize, (Phase, Real)>) -> u64 {
        let now: Real = running
            .iter()
            .map(|(&i, &(ph, t))| self.done_steps(i, ph, t))
            .sum();
        (*self.finished_steps.lock().unwrap() + now) as u64
    }

    /// Realisation `index` is at phase `ph`, simulated time `t`.
    pub(super) fn update(&self, index: usize, ph: Phase, t: Real) {
        let mut r = self.running.lock().unwrap();
        r.insert(index, (ph, t));
        let show = r
            .iter()
            .map(|(i, (ph, t))| match ph {
                Phase::Settling => format!("#{i} settling {t:.2} s"),
                _ => format!("#{i} discharge {t:.2} s"),
            })
            .collect::<Vec<_>>()
            .join(", ");
        self.bar.set_message(show);
        self.bar.set_position(self.position(&r));
        self.log_line(&r);
    }

    /// Realisation `index` stopped running.
    pub(super) fn stopped(&self, index: usize) {
        self.running.lock().unwrap().remove(&index);
    }

    /// Realisation `index` is written: its line, and its share of the bar.
    pub(super) fn finished(&self, index: usize, line: String) {
        if !self.bar.is_hidden() {
            self.bar.println(line);
        } else if self.say {
            crate::say(&line);
        }
        *self.finished_steps.lock().unwrap() += self.expected[&index].0;
        self.bar
            .set_position(self.position(&self.running.lock().unwrap()));
    }
}

/// Seconds as `1h02m03s`, `2m03s` or `3s`.
fn clock(seconds: Real) -> String {
    let s = seconds.max(0.0).round() as u64;
    let (h, m, s) = (s / 3600, (s / 60) % 60, s % 60);
    if h > 0 {
        format!("{h}h{m:02}m{s:02}s")
    } else if m > 0 {
        format!("{m}m{s:02}s")
    } else {
        format!("{s}s")
    }
}
