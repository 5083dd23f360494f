//! Work split into tasks fixed by the data (blocks of slots, chunks of a neighbour
//! list), never by the thread count, with each task's result kept in its own place and
//! gathered in task order: so a run gives the same numbers to the bit on one thread or
//! many (docs/scaling.md).
//!
//! The threads are a [`Team`]: `--threads` workers (the caller among them) that wait
//! for the next stage by spinning, not by sleeping. A stage of a step lasts tens of
//! microseconds, and the serial work between two stages about as long; a pool whose
//! idle workers go to sleep (rayon's) pays a wake-up at each stage, which on the
//! development VM costs more than the stage gains (docs/performance.md, "Threads").
//! A worker idle for longer than [`PARK_AFTER`] parks, and the next stage wakes it.

use std::cell::UnsafeCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long an idle worker waits for the next stage before it parks.
pub const PARK_AFTER: Duration = Duration::from_millis(20);

/// Spins between two looks at the clock (and, after the first, yields to the OS).
const SPINS: u32 = 256;

/// Where a stage's tasks run.
#[derive(Debug, Clone, Default)]
pub enum Threads {
    /// In order on the calling thread.
    #[default]
    One,
    /// Side by side on a team's threads.
    Team(Arc<Team>),
}

impl Threads {
    /// `One` for a count of 1, a new team for more.
    pub fn new(count: usize) -> std::io::Result<Self> {
        Ok(if count > 1 {
            Threads::Team(Arc::new(Team::new(count)?))
        } else {
            Threads::One
        })
    }

    /// Whether the tasks run in order on the calling thread.
    pub fn is_one(&self) -> bool {
        matches!(self, Threads::One)
    }

    /// Threads the tasks may run on.
    pub fn count(&self) -> usize {
        match self {
            Threads::One => 1,
            Threads::Team(team) => team.count(),
        }
    }

    /// `f` of each task, the results in task order into `out` (its room reused).
    pub fn map_in_order<T, R, F>(&self, tasks: Vec<T>, f: F, out: &mut Vec<R>)
    where
        T: Send,
        R: Send,
        F: Fn(T) -> R + Sync,
    {
        out.clear();
        match self {
            Threads::One => out.extend(tasks.into_iter().map(f)),
            Threads::Team(team) => {
                let slots = Slots::new(tasks);
                let results = Slots::new((0..slots.len()).map(|_| None).collect());
                team.run(slots.len(), &|k| {
                    // SAFETY: the team runs each index once.
                    let result = f(unsafe { slots.take(k) });
                    unsafe { results.put(k, Some(result)) };
                });
                out.extend(
                    results
                        .into_inner()
                        .into_iter()
                        .map(|r| r.expect("every task ran")),
                );
            }
        }
    }

    /// `f` of each task, for tasks that write their results into what they hold.
    pub fn for_each<T, F>(&self, tasks: Vec<T>, f: F)
    where
        T: Send,
        F: Fn(T) + Sync,
    {
        match self {
            Threads::One => tasks.into_iter().for_each(f),
            Threads::Team(team) => {
                let slots = Slots::new(tasks);
                // SAFETY: the team runs each index once.
                team.run(slots.len(), &|k| f(unsafe { slots.take(k) }));
            }
        }
    }
}

/// Values taken (or put) once each, by index, from several threads.
struct Slots<T>(Vec<UnsafeCell<Option<T>>>);

// SAFETY: each index is accessed by one thread at a time (the team hands each out
// once), and the values are `Send`.
unsafe impl<T: Send> Sync for Slots<T> {}

impl<T> Slots<T> {
    fn new(values: Vec<T>) -> Self {
        Slots(
            values
                .into_iter()
                .map(|v| UnsafeCell::new(Some(v)))
                .collect(),
        )
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    /// SAFETY: no other thread accesses index `k` meanwhile.
    unsafe fn take(&self, k: usize) -> T {
        (*self.0[k].get()).take().expect("each task once")
    }
    /// SAFETY: no other thread accesses index `k` meanwhile.
    unsafe fn put(&self, k: usize, value: T) {
        *self.0[k].get() = Some(value);
    }
    fn into_inner(self) -> Vec<T> {
        self.0
            .into_iter()
            .map(|c| c.into_inner().expect("each value put"))
            .collect()
    }
}

/// Worker threads that run a stage's tasks with the calling thread: each takes the
/// tasks of its share (a contiguous range), then helps with the others' until none is left;
/// the call returns when every worker is done.
pub struct Team {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Team({} threads)", self.count())
    }
}

/// A stage: its task count and what runs a task, its lifetime erased while the stage
/// is published (the caller does not return before every worker has left it).
struct Stage {
    tasks: usize,
    run: *const (dyn Fn(usize) + Sync),
}

struct Shared {
    /// Bumped to publish a stage.
    epoch: AtomicU64,
    /// Written by the caller only while no worker is in a stage; read by a worker
    /// after it has seen the epoch that published it.
    stage: UnsafeCell<Stage>,
    /// The next task index of each thread's share (the caller's first).
    next: Vec<Padded>,
    /// Workers not yet done with the current stage.
    busy: AtomicUsize,
    /// Whether a task panicked.
    panicked: AtomicBool,
    /// Whether a stage is running (a stage started meanwhile, from one of its tasks or
    /// from another thread holding the team, runs on its caller alone).
    running: AtomicBool,
    stop: AtomicBool,
    /// Which workers are parked (or about to).
    parked: Vec<AtomicBool>,
}

// SAFETY: `stage` is accessed only under the protocol documented on it; the closure it
// points to is `Sync`.
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}

impl Team {
    /// A team of `count` threads: the caller and `count - 1` workers.
    pub fn new(count: usize) -> std::io::Result<Self> {
        let helpers = count.max(1) - 1;
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            stage: UnsafeCell::new(Stage {
                tasks: 0,
                run: &nothing as &(dyn Fn(usize) + Sync),
            }),
            next: (0..=helpers).map(|_| Padded::default()).collect(),
            busy: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            running: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            parked: (0..helpers).map(|_| AtomicBool::new(false)).collect(),
        });
        let workers = (0..helpers)
            .map(|k| {
                let shared = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("plugflow-{}", k + 1))
                    .spawn(move || work(&shared, k))
            })
            .collect::<std::io::Result<Vec<_>>>()?;
        Ok(Team { shared, workers })
    }

    /// Threads in the team, the caller's included.
    pub fn count(&self) -> usize {
        self.workers.len() + 1
    }

    /// Runs `run(k)` for `k` in `0..tasks` on the team; returns when all are done.
    /// Panics if a task panicked.
    pub fn run(&self, tasks: usize, run: &(dyn Fn(usize) + Sync)) {
        let shared = &*self.shared;
        if self.workers.is_empty() || tasks <= 1 || shared.running.swap(true, Ordering::Acquire) {
            (0..tasks).for_each(run);
            return;
        }
        // SAFETY: no worker is in a stage (the last call waited for `busy == 0`), so
        // none reads `stage` until the epoch below publishes it; the lifetime is erased
        // because this call does not return before every worker has left the stage.
        unsafe {
            let run: &'static (dyn Fn(usize) + Sync) = std::mem::transmute(run);
            *shared.stage.get() = Stage { tasks, run };
        }
        let count = self.count();
        for (p, next) in shared.next.iter().enumerate() {
            next.0
                .store(share(tasks, count, p).start, Ordering::Relaxed);
        }
        shared.busy.store(self.workers.len(), Ordering::Relaxed);
        shared.epoch.fetch_add(1, Ordering::SeqCst);
        for (worker, parked) in self.workers.iter().zip(&shared.parked) {
            if parked.load(Ordering::SeqCst) {
                worker.thread().unpark();
            }
        }
        take_tasks(shared, tasks, run, 0);
        let mut waited = Waiting::new();
        while shared.busy.load(Ordering::Acquire) != 0 {
            waited.spin();
        }
        shared.running.store(false, Ordering::Release);
        if shared.panicked.swap(false, Ordering::Relaxed) {
            panic!("a task of a parallel stage panicked");
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        for worker in self.workers.drain(..) {
            worker.thread().unpark();
            let _ = worker.join();
        }
    }
}

/// The stage a team starts with (never run).
fn nothing(_: usize) {}

/// Thread `p`'s share of `tasks` among `count`: a contiguous range, so that the tasks
/// of successive stages over the same spheres (a block kicked, its pairs screened, its
/// flight) mostly fall to the thread whose cache holds them.
fn share(tasks: usize, count: usize, p: usize) -> std::ops::Range<usize> {
    tasks * p / count..tasks * (p + 1) / count
}

/// Thread `p` takes the task indices of its share, then helps with the others'
/// (each index is taken once: the next index of a share is claimed by one atomic
/// add), running each (a panic is noted).
fn take_tasks(shared: &Shared, tasks: usize, run: &(dyn Fn(usize) + Sync), p: usize) {
    let count = shared.next.len();
    for q in (p..count).chain(0..p) {
        let end = share(tasks, count, q).end;
        loop {
            let k = shared.next[q].0.fetch_add(1, Ordering::Relaxed);
            if k >= end {
                break;
            }
            if catch_unwind(AssertUnwindSafe(|| run(k))).is_err() {
                shared.panicked.store(true, Ordering::Relaxed);
            }
        }
    }
}

/// An atomic counter alone on its cache line (two threads' counters never share one).
#[derive(Default)]
#[repr(align(128))]
struct Padded(AtomicUsize);

/// A worker: waits for each stage, takes its tasks, says it is done.
fn work(shared: &Shared, k: usize) {
    let mut seen = 0;
    loop {
        let mut waited = Waiting::new();
        loop {
            if shared.stop.load(Ordering::Acquire) {
                return;
            }
            let epoch = shared.epoch.load(Ordering::Acquire);
            if epoch != seen {
                seen = epoch;
                break;
            }
            if waited.spin() > PARK_AFTER {
                shared.parked[k].store(true, Ordering::SeqCst);
                if shared.epoch.load(Ordering::SeqCst) == seen
                    && !shared.stop.load(Ordering::SeqCst)
                {
                    std::thread::park();
                }
                shared.parked[k].store(false, Ordering::SeqCst);
                waited = Waiting::new();
            }
        }
        // SAFETY: the epoch just seen published this stage, and the caller does not
        // write it again before this worker is done with it (`busy`).
        let (tasks, run) = unsafe {
            let stage = &*shared.stage.get();
            (stage.tasks, &*stage.run)
        };
        take_tasks(shared, tasks, run, k + 1);
        shared.busy.fetch_sub(1, Ordering::Release);
    }
}

/// A wait by spinning, then spinning with yields to the OS.
struct Waiting {
    start: Option<Instant>,
    spins: u32,
}

impl Waiting {
    fn new() -> Self {
        Waiting {
            start: None,
            spins: 0,
        }
    }

    /// One round of the wait; returns how long it has waited (zero at first).
    fn spin(&mut self) -> Duration {
        std::hint::spin_loop();
        self.spins += 1;
        if self.spins < SPINS {
            return Duration::ZERO;
        }
        self.spins = 0;
        match self.start {
            None => {
                self.start = Some(Instant::now());
                Duration::ZERO
            }
            Some(start) => {
                std::thread::yield_now();
                start.elapsed()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_results_come_in_task_order_on_any_team() {
        let tasks: Vec<usize> = (0..100).collect();
        let square = |k: usize| k * k;
        let mut one = Vec::new();
        Threads::One.map_in_order(tasks.clone(), square, &mut one);
        assert_eq!(one[7], 49);
        for count in [2, 3, 4] {
            let threads = Threads::new(count).unwrap();
            assert_eq!(threads.count(), count);
            for _ in 0..50 {
                let mut many = Vec::new();
                threads.map_in_order(tasks.clone(), square, &mut many);
                assert_eq!(many, one);
            }
        }
    }

    #[test]
    fn every_task_runs_once_after_the_workers_parked() {
        let threads = Threads::new(3).unwrap();
        let counts: Vec<AtomicUsize> = (0..64).map(|_| AtomicUsize::new(0)).collect();
        for round in 0..3 {
            if round == 1 {
                std::thread::sleep(PARK_AFTER * 3);
            }
            let tasks: Vec<&AtomicUsize> = counts.iter().collect();
            threads.for_each(tasks, |c| {
                c.fetch_add(1, Ordering::Relaxed);
            });
        }
        assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 3));
    }

    #[test]
    fn a_stage_started_inside_a_stage_runs_on_its_caller() {
        let threads = Threads::new(2).unwrap();
        let outer: Vec<usize> = (0..8).collect();
        let mut sums = Vec::new();
        threads.map_in_order(
            outer,
            |k| {
                let mut inner = Vec::new();
                threads.map_in_order((0..k).collect(), |j| j * j, &mut inner);
                inner.iter().sum::<usize>()
            },
            &mut sums,
        );
        assert_eq!(sums, [0, 0, 1, 5, 14, 30, 55, 91]);
    }

    #[test]
    fn a_panicking_task_panics_the_caller_and_the_team_goes_on() {
        let threads = Threads::new(2).unwrap();
        let tasks: Vec<usize> = (0..16).collect();
        let caught = catch_unwind(AssertUnwindSafe(|| {
            threads.for_each(tasks.clone(), |k| assert_ne!(k, 11, "task 11"));
        }));
        assert!(caught.is_err());
        let mut out = Vec::new();
        threads.map_in_order(tasks, |k| k + 1, &mut out);
        assert_eq!(out[15], 16);
    }
}
