//! Job control: worker threads, progress and cancellation of a kernel job, in one place for
//! every front end (the CLI, Python, C++ and through them Blender and FreeCAD).
//!
//! A long kernel function takes a [`Control`]: a borrowed cancellation flag and progress
//! callback, checked with [`Control::checkpoint`]. A front end that runs a job from another
//! thread (a host's UI thread waiting on it, a C++ caller polling it) owns a [`Job`]: the
//! flag and the fraction done as atomics, and the number of worker threads; [`Job::run`]
//! hands the work its `Control` inside a thread pool of that size. Results never depend on
//! the thread count.

use std::num::NonZeroUsize;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crate::error::{Error, Result};

/// Most worker threads one job may ask for.
pub const MAX_THREADS: usize = 1024;

/// Progress reporting and cancellation for a long job, borrowed from its owner.
#[derive(Clone, Copy, Default)]
pub struct Control<'a> {
    /// Set to `true` from another thread to stop the job with [`Error::Cancelled`].
    pub cancel: Option<&'a AtomicBool>,
    /// Called with a fraction in `0..=1` as the job advances.
    pub progress: Option<&'a (dyn Fn(f64) + Sync)>,
}

impl Control<'_> {
    /// Whether the job was asked to stop.
    pub fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// Report `fraction` done, or [`Error::Cancelled`] when the job was asked to stop.
    /// Long loops call it between units of work (it is two loads and a call).
    pub fn checkpoint(&self, fraction: f64) -> Result<()> {
        if self.cancelled() {
            return Err(Error::Cancelled);
        }
        self.report(fraction);
        Ok(())
    }

    /// Report `fraction` done without checking for cancellation.
    pub fn report(&self, fraction: f64) {
        if let Some(p) = self.progress {
            p(fraction);
        }
    }
}

/// The state of a job that another thread may cancel or poll while it runs.
#[derive(Debug)]
pub struct Job {
    threads: Option<NonZeroUsize>,
    stop: AtomicBool,
    // Non-negative f64s order like their bit patterns, so `fetch_max` keeps the largest.
    done: AtomicU64,
}

impl Default for Job {
    fn default() -> Self {
        Job { threads: None, stop: AtomicBool::new(false), done: AtomicU64::new(0f64.to_bits()) }
    }
}

impl Job {
    /// A job on `threads` worker threads (`None` or `Some(0)`: rayon's global pool, one per
    /// core). Errors: [`Error::Input`] past [`MAX_THREADS`].
    pub fn new(threads: Option<usize>) -> Result<Job> {
        let threads = match threads {
            Some(n) if n > MAX_THREADS => {
                return Err(Error::Input(format!("threads = {n}: give 1 to {MAX_THREADS} worker threads")))
            }
            Some(n) => NonZeroUsize::new(n),
            None => None,
        };
        Ok(Job { threads, ..Job::default() })
    }

    /// Ask the work running with this job to stop (it returns [`Error::Cancelled`]). A
    /// cancelled job stays cancelled.
    pub fn cancel(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }

    /// Whether [`Job::cancel`] was called.
    pub fn cancelled(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    /// The largest fraction done (`0..=1`) reported by the work run with this job.
    pub fn progress(&self) -> f64 {
        f64::from_bits(self.done.load(Ordering::Relaxed))
    }

    /// The worker threads asked for (`None`: the global pool).
    pub fn threads(&self) -> Option<NonZeroUsize> {
        self.threads
    }

    /// Run `work` with this job's [`Control`], in a pool of the job's worker threads.
    /// Errors: `work`'s, or [`Error::Input`] when the pool cannot be started.
    pub fn run<T: Send>(&self, work: impl FnOnce(Control<'_>) -> Result<T> + Send) -> Result<T> {
        let report = |fraction: f64| {
            if fraction.is_finite() && fraction >= 0.0 {
                self.done.fetch_max(fraction.min(1.0).to_bits(), Ordering::Relaxed);
            }
        };
        let control = Control { cancel: Some(&self.stop), progress: Some(&report) };
        with_threads(self.threads, || work(control))
    }
}

impl Job {
    /// [`Job::run`] on the calling thread, without a pool of the job's threads: for work that
    /// starts its own pool of [`Job::threads`] (a pipeline of producers and a writer).
    pub fn run_here<T>(&self, work: impl FnOnce(Control<'_>) -> Result<T>) -> Result<T> {
        let report = |fraction: f64| {
            if fraction.is_finite() && fraction >= 0.0 {
                self.done.fetch_max(fraction.min(1.0).to_bits(), Ordering::Relaxed);
            }
        };
        work(Control { cancel: Some(&self.stop), progress: Some(&report) })
    }
}

/// A pool of `threads` workers (rayon's default size for `None`). Errors: [`Error::Input`]
/// when the pool cannot be started.
pub fn pool(threads: Option<NonZeroUsize>) -> Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("tessera-{i}"));
    if let Some(n) = threads {
        builder = builder.num_threads(n.get());
    }
    builder.build().map_err(|e| {
        let n = threads.map_or("the default number of".to_string(), |n| n.to_string());
        Error::Input(format!("cannot start {n} worker threads: {e}"))
    })
}

/// Run `work` on a pool of `threads` workers, or on rayon's global pool for `None`.
pub fn with_threads<T: Send>(
    threads: Option<NonZeroUsize>,
    work: impl FnOnce() -> Result<T> + Send,
) -> Result<T> {
    match threads {
        None => work(),
        Some(_) => pool(threads)?.install(work),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cancelled_job_stops_at_its_next_checkpoint() {
        let job = Job::new(Some(2)).expect("two threads");
        let result: Result<()> = job.run(|control| {
            control.checkpoint(0.25)?;
            job.cancel();
            control.checkpoint(0.5)?;
            Ok(())
        });
        assert!(matches!(result, Err(Error::Cancelled)));
        assert_eq!(job.progress(), 0.25);
    }

    #[test]
    fn progress_never_goes_back_and_stays_in_range() {
        let job = Job::new(None).expect("global pool");
        job.run(|control| {
            control.report(0.7);
            control.report(0.2);
            control.report(f64::NAN);
            control.report(3.0);
            Ok(())
        })
        .expect("no error");
        assert_eq!(job.progress(), 1.0);
    }

    #[test]
    fn too_many_threads_is_an_input_error() {
        match Job::new(Some(MAX_THREADS + 1)) {
            Err(Error::Input(m)) => assert!(m.contains("threads"), "{m}"),
            other => panic!("expected an input error, got {other:?}"),
        }
    }
}
