//! The update's second thread: a fork-join over the calling thread and one persistent worker
//! that spins for its next job.
//!
//! Why not rayon: the update hands work over twice per call, every ≈ 100 µs, and rayon's
//! workers sleep on a futex between jobs, so each hand-off pays a wake-up of the other core
//! (tens of µs on a VM, docs/td3.md "Two threads"). Here the worker spins on an atomic for
//! [`SPIN`] after each job, so during training a hand-off is a cache-line transfer; it parks
//! only when no job came for that long (validation, checkpoints, the end of a run).
//!
//! Invariants, which make the lifetime erasure in [`Pair::join`] sound:
//! - one job at a time: `join` takes `&mut self`;
//! - `join` returns (or unwinds) only after the worker has finished the job, so every borrow
//!   the job holds outlives its use (a guard waits even when the caller's half panics);
//! - a panic in the worker's half is caught there and resumed on the caller.
//!
//! The worker flushes subnormals for good ([`FlushSubnormals::forever`]), as the caller does for
//! the update, so both halves compute the same bits as on one thread.

use super::kernels::FlushSubnormals;
use std::any::Any;
use std::fmt;
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicPtr, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

/// How long the worker spins for the next job before it parks: several updates' worth, so it
/// never parks between two updates of a training loop.
const SPIN: Duration = Duration::from_micros(500);

/// The job slot and the hand-shake flags, shared by caller and worker.
struct Shared {
    /// A `*mut &mut (dyn FnMut() + Send)` on the caller's stack while a job is posted; null
    /// otherwise.
    job: AtomicPtr<()>,
    /// Set by the worker when the posted job has finished.
    done: AtomicBool,
    /// Set by the worker before it parks (the caller then unparks it).
    parked: AtomicBool,
    /// Set on drop: the worker returns.
    exit: AtomicBool,
    /// The payload of a panic in the worker's half, for the caller to resume.
    panic: Mutex<Option<Box<dyn Any + Send>>>,
}

/// The calling thread plus one spinning worker thread (see the module docs).
pub(crate) struct Pair {
    shared: Arc<Shared>,
    worker: Option<JoinHandle<()>>,
}

impl fmt::Debug for Pair {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Pair").finish_non_exhaustive()
    }
}

impl Pair {
    /// Starts the worker thread (named `name`).
    pub(crate) fn new(name: &str) -> std::io::Result<Pair> {
        let shared = Arc::new(Shared {
            job: AtomicPtr::new(std::ptr::null_mut()),
            done: AtomicBool::new(false),
            parked: AtomicBool::new(false),
            exit: AtomicBool::new(false),
            panic: Mutex::new(None),
        });
        let theirs = Arc::clone(&shared);
        let worker = thread::Builder::new()
            .name(name.to_owned())
            .spawn(move || work(&theirs))?;
        Ok(Pair {
            shared,
            worker: Some(worker),
        })
    }

    /// Runs `a` on this thread and `b` on the worker, and returns both results once both are
    /// done. A panic in either half is resumed here, after both halves have stopped.
    pub(crate) fn join<RA, RB: Send>(
        &mut self,
        a: impl FnOnce() -> RA,
        b: impl FnOnce() -> RB + Send,
    ) -> (RA, RB) {
        let mut b = Some(b);
        let mut rb = None;
        let mut call = || {
            if let Some(b) = b.take() {
                rb = Some(b());
            }
        };
        let mut job: &mut (dyn FnMut() + Send) = &mut call;
        let ptr = (&mut job as *mut &mut (dyn FnMut() + Send)).cast::<()>();
        let shared = &*self.shared;
        shared.done.store(false, Ordering::Relaxed);
        // SeqCst with the worker's `parked` store and its re-check of `job`: either the worker
        // sees the job before it parks, or this thread sees `parked` and unparks it.
        shared.job.store(ptr, Ordering::SeqCst);
        if shared.parked.load(Ordering::SeqCst) {
            if let Some(w) = &self.worker {
                w.thread().unpark();
            }
        }
        let wait = WaitForWorker(shared);
        let ra = a();
        drop(wait);
        if let Some(payload) = take_panic(shared) {
            panic::resume_unwind(payload);
        }
        match rb {
            Some(rb) => (ra, rb),
            // The worker ran the job to its end without a panic, so `rb` is set.
            None => unreachable!("the worker finished without a result or a panic"),
        }
    }
}

/// Waits, on drop, until the worker has finished the posted job: `join` cannot return or
/// unwind while the job still borrows its frame.
struct WaitForWorker<'a>(&'a Shared);

impl Drop for WaitForWorker<'_> {
    fn drop(&mut self) {
        while !self.0.done.load(Ordering::Acquire) {
            std::hint::spin_loop();
        }
    }
}

fn take_panic(shared: &Shared) -> Option<Box<dyn Any + Send>> {
    shared.panic.lock().map_or(None, |mut p| p.take())
}

impl Drop for Pair {
    fn drop(&mut self) {
        self.shared.exit.store(true, Ordering::SeqCst);
        if let Some(w) = self.worker.take() {
            w.thread().unpark();
            // A worker never panics outside a job (caught), so there is no payload to resume.
            let _ = w.join();
        }
    }
}

/// The worker's loop: spin for a job, run it, signal `done`; park after [`SPIN`] without one.
fn work(shared: &Shared) {
    FlushSubnormals::forever();
    let mut idle_since = Instant::now();
    let mut spins = 0u32;
    loop {
        let ptr = shared.job.load(Ordering::Acquire);
        if !ptr.is_null() {
            // SAFETY: `join` posted a pointer to a live `&mut dyn FnMut() + Send` and does not
            // return or unwind before `done` is set below (`WaitForWorker`), so the closure and
            // everything it borrows are alive and used by this thread alone until then.
            let job = unsafe { &mut *ptr.cast::<&mut (dyn FnMut() + Send)>() };
            if let Err(payload) = panic::catch_unwind(AssertUnwindSafe(job)) {
                if let Ok(mut p) = shared.panic.lock() {
                    *p = Some(payload);
                }
            }
            shared.job.store(std::ptr::null_mut(), Ordering::Relaxed);
            shared.done.store(true, Ordering::Release);
            idle_since = Instant::now();
            spins = 0;
            continue;
        }
        if shared.exit.load(Ordering::Acquire) {
            return;
        }
        spins = spins.wrapping_add(1);
        // Reading the clock costs more than a spin: look every 64.
        if spins.is_multiple_of(64) && idle_since.elapsed() > SPIN {
            shared.parked.store(true, Ordering::SeqCst);
            if shared.job.load(Ordering::SeqCst).is_null() && !shared.exit.load(Ordering::SeqCst) {
                thread::park();
            }
            shared.parked.store(false, Ordering::SeqCst);
            idle_since = Instant::now();
        } else {
            std::hint::spin_loop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_halves_run_and_return_their_results() {
        let mut pair = Pair::new("test-pair").unwrap();
        let mut left = vec![0u64; 1000];
        let mut right = vec![0u64; 1000];
        for round in 0..2000u64 {
            let (sa, sb) = pair.join(
                || {
                    left.iter_mut().for_each(|x| *x += round);
                    left.iter().sum::<u64>()
                },
                || {
                    right.iter_mut().for_each(|x| *x += 2 * round);
                    right.iter().sum::<u64>()
                },
            );
            // Σ_{r ≤ round} r = round (round + 1) / 2 per element.
            let tri = round * (round + 1) / 2;
            assert_eq!((sa, sb), (1000 * tri, 2000 * tri));
        }
    }

    #[test]
    fn the_worker_runs_on_another_thread_and_wakes_after_parking() {
        let mut pair = Pair::new("test-pair").unwrap();
        let me = thread::current().id();
        for _ in 0..3 {
            let (_, id) = pair.join(|| (), || thread::current().id());
            assert_ne!(id, me);
            // Longer than SPIN: the worker parks, and the next join must unpark it.
            thread::sleep(SPIN * 4);
        }
    }

    #[test]
    fn a_panic_in_the_workers_half_reaches_the_caller_and_the_pair_still_works() {
        let mut pair = Pair::new("test-pair").unwrap();
        let caught = panic::catch_unwind(AssertUnwindSafe(|| {
            pair.join(|| 1, || -> u32 { panic!("worker half") })
        }));
        let payload = caught.expect_err("the worker's panic is resumed");
        assert_eq!(payload.downcast_ref::<&str>(), Some(&"worker half"));
        assert_eq!(pair.join(|| 2, || 3), (2, 3));
    }

    #[test]
    fn a_panic_in_the_callers_half_waits_for_the_worker() {
        let mut pair = Pair::new("test-pair").unwrap();
        let mut written = [0u8; 64];
        let caught = panic::catch_unwind(AssertUnwindSafe(|| {
            pair.join(
                || -> u32 { panic!("caller half") },
                || {
                    thread::sleep(Duration::from_millis(20));
                    written.fill(7);
                },
            )
        }));
        assert!(caught.is_err());
        // The worker finished writing before the caller unwound past the borrow.
        assert_eq!(written, [7u8; 64]);
    }
}
