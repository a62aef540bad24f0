//! A team of worker threads for the step (feature `parallel`, native only), in the manner of an
//! OpenMP team: `threads − 1` helpers live as long as the world and, between jobs, spin for a
//! while before they park. A step hands them work two or three times, and a pool whose workers
//! sleep between jobs (rayon) pays a wake-up at each hand-over, a large share of a step of a few
//! thousand grains (docs/performance.md). The main thread runs part 0 of every job itself and
//! waits for the rest.
//!
//! The partition of the work is fixed by the caller (part t of a job always runs the same
//! grains), so results do not depend on which thread runs what.

use std::cell::UnsafeCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long a helper spins for the next job before it parks.
const SPIN: Duration = Duration::from_millis(2);

/// Whether the machine has fewer cores than a team of `threads`: then a waiting thread yields its
/// core at each try (a spinner would starve the thread it waits for); else it only spins, since
/// a `sched_yield` per try costs kernel time for nothing when every part has its own core.
fn oversubscribed(threads: usize) -> bool {
    std::thread::available_parallelism().map_or(true, |n| threads > n.get())
}

type Job = *const (dyn Fn(usize) + Sync);

struct Shared {
    parts: usize,
    /// Bumped (Release) after `job` is written; helpers read `job` after seeing it (Acquire).
    epoch: AtomicU64,
    job: UnsafeCell<Option<Job>>,
    done: AtomicUsize,
    panicked: AtomicBool,
    shutdown: AtomicBool,
    parked: AtomicUsize,
    /// See [`oversubscribed`].
    yields: bool,
    lock: Mutex<()>,
    wake: Condvar,
    /// Held for the whole of a job: a team shared by cloned worlds runs one job at a time.
    busy: Mutex<()>,
}

// SAFETY: `job` is written only by the owner while no job runs (all helpers have reported done
// for the previous epoch) and read by helpers only between seeing a new epoch and reporting done;
// the closure it points to is `Sync` and outlives the job (`Team::run` waits for every part).
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}

/// The team.
pub(crate) struct Team {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
}

impl Team {
    /// A team of `threads` (≥ 2) parts: this thread and `threads − 1` helpers.
    pub(crate) fn new(threads: usize) -> std::io::Result<Team> {
        let shared = Arc::new(Shared {
            parts: threads,
            epoch: AtomicU64::new(0),
            job: UnsafeCell::new(None),
            done: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            shutdown: AtomicBool::new(false),
            parked: AtomicUsize::new(0),
            yields: oversubscribed(threads),
            lock: Mutex::new(()),
            wake: Condvar::new(),
            busy: Mutex::new(()),
        });
        let mut helpers = Vec::with_capacity(threads - 1);
        for part in 1..threads {
            let s = shared.clone();
            helpers.push(std::thread::Builder::new().name(format!("grainlab-{part}")).spawn(move || helper(&s, part))?);
        }
        Ok(Team { shared, helpers })
    }

    /// Number of parts of every job.
    pub(crate) fn parts(&self) -> usize {
        self.shared.parts
    }

    /// Runs `f(part)` for every part 0..parts (part 0 on this thread) and returns when all are
    /// done. A panic in a helper's part is raised here.
    pub(crate) fn run(&self, f: &(dyn Fn(usize) + Sync)) {
        let s = &*self.shared;
        let _busy = s.busy.lock().unwrap_or_else(|e| e.into_inner());
        s.done.store(0, Ordering::Relaxed);
        // SAFETY: no job is running (the previous `run` waited for all parts); the pointer is
        // cleared before this function returns, while `f` is still alive.
        unsafe {
            let job: Job = std::mem::transmute::<&(dyn Fn(usize) + Sync), &'static (dyn Fn(usize) + Sync)>(f);
            *s.job.get() = Some(job);
        }
        // SeqCst with the helper's `parked` increment and epoch check: one of the two sides
        // sees the other's store, so a parking helper is never left unwoken.
        s.epoch.fetch_add(1, Ordering::SeqCst);
        if s.parked.load(Ordering::SeqCst) > 0 {
            let _g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.wake.notify_all();
        }
        let mine = catch_unwind(AssertUnwindSafe(|| f(0)));
        wait_until(s.yields, || s.done.load(Ordering::Acquire) >= s.parts - 1);
        // SAFETY: every helper has finished this job.
        unsafe { *s.job.get() = None };
        if let Err(p) = mine {
            std::panic::resume_unwind(p);
        }
        if s.panicked.swap(false, Ordering::AcqRel) {
            panic!("a grainlab worker thread panicked");
        }
    }
}

fn helper(s: &Shared, part: usize) {
    let mut seen = 0u64;
    loop {
        let start = Instant::now();
        let mut spins = 0u32;
        loop {
            if s.shutdown.load(Ordering::Acquire) {
                return;
            }
            if s.epoch.load(Ordering::Acquire) != seen {
                break;
            }
            spins += 1;
            if spins.is_multiple_of(64) && start.elapsed() > SPIN {
                let mut g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
                s.parked.fetch_add(1, Ordering::SeqCst);
                while s.epoch.load(Ordering::SeqCst) == seen && !s.shutdown.load(Ordering::Acquire) {
                    g = s.wake.wait_timeout(g, Duration::from_millis(50)).unwrap_or_else(|e| e.into_inner()).0;
                }
                s.parked.fetch_sub(1, Ordering::AcqRel);
            } else if spins < 256 || !s.yields {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        seen = s.epoch.load(Ordering::Acquire);
        // SAFETY: see `Shared`; the job is set before the epoch it belongs to.
        if let Some(job) = unsafe { *s.job.get() } {
            let f = unsafe { &*job };
            if catch_unwind(AssertUnwindSafe(|| f(part))).is_err() {
                s.panicked.store(true, Ordering::Release);
            }
        }
        s.done.fetch_add(1, Ordering::AcqRel);
    }
}

/// Waits until `ready()`: spins, and with `yields` (more threads than cores, see
/// [`oversubscribed`]) yields the core at each try after a brief spin, so that a spinning waiter
/// does not starve the thread it waits for.
#[inline]
pub(crate) fn wait_until(yields: bool, mut ready: impl FnMut() -> bool) {
    let mut tries = 0u32;
    while !ready() {
        tries = tries.saturating_add(1);
        if tries < 256 || !yields {
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }
}

impl Team {
    /// Whether this team's waiters yield their core (see [`oversubscribed`]).
    pub(crate) fn yields(&self) -> bool {
        self.shared.yields
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::Release);
        {
            let _g = self.shared.lock.lock().unwrap_or_else(|e| e.into_inner());
            self.shared.wake.notify_all();
        }
        for h in self.helpers.drain(..) {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_part_runs_once_per_job() {
        let team = Team::new(3).unwrap();
        let counts: Vec<AtomicUsize> = (0..3).map(|_| AtomicUsize::new(0)).collect();
        for _ in 0..1000 {
            team.run(&|p| {
                counts[p].fetch_add(1, Ordering::Relaxed);
            });
        }
        // And after the helpers have parked.
        std::thread::sleep(SPIN * 3);
        team.run(&|p| {
            counts[p].fetch_add(1, Ordering::Relaxed);
        });
        assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 1001));
    }

    #[test]
    fn a_helpers_panic_reaches_the_caller() {
        let team = Team::new(2).unwrap();
        let r = catch_unwind(AssertUnwindSafe(|| team.run(&|p| assert!(p != 1, "part 1 fails"))));
        assert!(r.is_err());
        team.run(&|_| {});
    }
}
