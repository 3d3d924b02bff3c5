//! Threads that step a batch of runs in lockstep (the Python `VecEnv` and `SimBatch`): every
//! step hands out indices 0..n and waits for all of them.
//!
//! A step of ten control ticks lasts about half a millisecond, and the caller's own work between
//! two steps (the policy, the Python side) a tenth of one. A pool whose threads sleep between
//! jobs, as rayon's do, pays a wake-up on the critical path of every step: on a 2-core VM
//! 28–55 µs of a 460 µs step (its 2-thread step 1.79–1.89× one, where threads that spin reach
//! 1.97–2.00×). Here the workers spin for [`SPIN`] after each step before they sleep, as
//! OpenMP runtimes do by default, and the calling thread steps indices itself instead of
//! waiting idle. Which thread steps which index changes nothing in the results: each index is
//! stepped once per call, by one thread, on state no other index touches.

use std::any::Any;
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long a worker spins for the next step before it sleeps until woken.
pub const SPIN: Duration = Duration::from_micros(500);

/// The job of one call, as the workers see it: a thin pointer to the caller's `&dyn Fn`.
type Job<'a> = &'a (dyn Fn(usize) + Sync);

struct Shared {
    /// Bumped (Release) once the call's job, `len` and `next` are in place.
    generation: AtomicU64,
    /// The current call's `&Job`, null between calls.
    job: AtomicPtr<()>,
    len: AtomicUsize,
    /// The next index to claim.
    next: AtomicUsize,
    /// Workers done with the current call.
    finished: AtomicUsize,
    stop: AtomicBool,
    panic: Mutex<Option<Box<dyn Any + Send>>>,
}

impl Shared {
    /// Claims and runs indices until none is left; a panic is kept for the caller to raise.
    fn work(&self, job: Job<'_>) {
        let len = self.len.load(Ordering::Relaxed);
        let claimed = panic::catch_unwind(AssertUnwindSafe(|| {
            loop {
                let i = self.next.fetch_add(1, Ordering::Relaxed);
                if i >= len {
                    break;
                }
                job(i);
            }
        }));
        if let Err(payload) = claimed {
            // Nothing else claims after a panic here: the other threads finish their own.
            self.panic
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .get_or_insert(payload);
        }
    }
}

/// `threads` threads in all: the caller and `threads − 1` workers.
pub struct Lockstep {
    shared: Arc<Shared>,
    workers: Vec<(Thread, JoinHandle<()>)>,
}

impl Lockstep {
    /// A pool of `threads` threads counting the caller's (`threads ≤ 1`: the caller alone);
    /// the workers are named `{name}-{i}`.
    pub fn new(threads: usize, name: &str) -> std::io::Result<Self> {
        let shared = Arc::new(Shared {
            generation: AtomicU64::new(0),
            job: AtomicPtr::new(std::ptr::null_mut()),
            len: AtomicUsize::new(0),
            next: AtomicUsize::new(0),
            finished: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            panic: Mutex::new(None),
        });
        let mut pool = Self {
            shared,
            workers: Vec::new(),
        };
        for i in 1..threads.max(1) {
            let shared = Arc::clone(&pool.shared);
            // On an error the workers made so far are stopped by `pool`'s drop.
            let handle = thread::Builder::new()
                .name(format!("{name}-{i}"))
                .spawn(move || worker(&shared))?;
            pool.workers.push((handle.thread().clone(), handle));
        }
        Ok(pool)
    }

    /// Threads that step indices, the caller's included.
    pub fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Calls `job(i)` once for every `i` in `0..n`, on the pool's threads, and returns when all
    /// have returned. A panic in any of them is raised here, after the others are done.
    /// `&mut self`: one call at a time, which the shared counters and the job slot rely on.
    pub fn run(&mut self, n: usize, job: impl Fn(usize) + Sync) {
        if self.workers.is_empty() || n <= 1 {
            (0..n).for_each(job);
            return;
        }
        let s = &*self.shared;
        let job: Job<'_> = &job;
        s.len.store(n, Ordering::Relaxed);
        s.next.store(0, Ordering::Relaxed);
        s.finished.store(0, Ordering::Relaxed);
        s.job
            .store(&job as *const Job<'_> as *mut (), Ordering::Relaxed);
        // Publishes the four stores above to every worker that sees the new generation.
        s.generation.fetch_add(1, Ordering::Release);
        for (t, _) in &self.workers {
            t.unpark();
        }
        s.work(job);
        let start = Instant::now();
        while s.finished.load(Ordering::Acquire) < self.workers.len() {
            if start.elapsed() < SPIN {
                std::hint::spin_loop();
            } else {
                // More threads than cores: a worker may need this core to finish.
                thread::yield_now();
            }
        }
        // Every worker is back to waiting: none reads `job` again before the next call.
        s.job.store(std::ptr::null_mut(), Ordering::Relaxed);
        if let Some(payload) = s.panic.lock().unwrap_or_else(|e| e.into_inner()).take() {
            panic::resume_unwind(payload);
        }
    }
}

fn worker(s: &Shared) {
    let mut seen = 0;
    loop {
        let start = Instant::now();
        let mut spins = 0u32;
        loop {
            let g = s.generation.load(Ordering::Acquire);
            if g != seen {
                seen = g;
                break;
            }
            spins = spins.wrapping_add(1);
            // The clock is read every 64 spins; past `SPIN`, sleep until `run` or drop unparks
            // (an unpark before the park makes it return at once, so no step is missed).
            if spins.is_multiple_of(64) && start.elapsed() > SPIN {
                thread::park();
            } else {
                std::hint::spin_loop();
            }
        }
        if s.stop.load(Ordering::Acquire) {
            return;
        }
        let job = s.job.load(Ordering::Relaxed) as *const Job<'_>;
        // SAFETY: `run` stored a pointer to its `job` reference before this generation's
        // Release and does not return, so `job` and what it borrows live, until this worker
        // has counted itself in `finished` below.
        let job: Job<'_> = unsafe { *job };
        s.work(job);
        s.finished.fetch_add(1, Ordering::Release);
    }
}

impl Drop for Lockstep {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        self.shared.generation.fetch_add(1, Ordering::Release);
        for (t, handle) in self.workers.drain(..) {
            t.unpark();
            let _ = handle.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every index of every call stepped exactly once, whatever the threads and the sizes.
    #[test]
    fn each_index_once_per_call() {
        for threads in [1, 2, 3, 5] {
            let mut pool = Lockstep::new(threads, "test").unwrap();
            assert_eq!(pool.threads(), threads);
            for n in [0, 1, 2, 3, 7, 64] {
                for _ in 0..50 {
                    let hits: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
                    pool.run(n, |i| {
                        hits[i].fetch_add(1, Ordering::Relaxed);
                    });
                    assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1));
                }
            }
        }
    }

    /// Workers asleep past `SPIN` are woken by the next call.
    #[test]
    fn wakes_sleeping_workers() {
        let mut pool = Lockstep::new(3, "test").unwrap();
        let seen = Mutex::new(std::collections::HashSet::new());
        for _ in 0..3 {
            thread::sleep(SPIN * 4);
            pool.run(3, |_| {
                thread::sleep(Duration::from_millis(2));
                seen.lock().unwrap().insert(thread::current().id());
            });
        }
        // Each call's three indices of 2 ms went to three threads at once, most calls.
        assert!(seen.lock().unwrap().len() >= 2);
    }

    #[test]
    fn a_panic_in_a_job_is_raised_by_run_and_the_pool_goes_on() {
        let mut pool = Lockstep::new(2, "test").unwrap();
        let r = panic::catch_unwind(AssertUnwindSafe(|| {
            pool.run(8, |i| {
                if i == 5 {
                    panic!("index five");
                }
            })
        }));
        let payload = r.expect_err("the panic reached the caller");
        assert_eq!(payload.downcast_ref::<&str>(), Some(&"index five"));
        let count = AtomicUsize::new(0);
        pool.run(10, |_| {
            count.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(count.load(Ordering::Relaxed), 10);
    }
}
