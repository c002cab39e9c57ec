//! Running a kernel job from Python: the job runs on a worker thread (and the rayon pool)
//! while the calling thread waits with the GIL released. Every [`TICK`] the calling thread
//! takes the GIL back for a moment to look at the `CancelToken`, at Ctrl-C
//! (`PyErr_CheckSignals`, which only the main thread can see), and to call the progress
//! callback, so the callback always runs on the caller's thread (Blender's UI thread, say).
//! The kernel's `job::Job` holds the worker threads, the stop flag and the fraction done;
//! whatever stops the job (the token, Ctrl-C, an exception of the callback) cancels it. A
//! panic in the job is caught and becomes `tessera.InternalError`.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex, PoisonError};
use std::time::Duration;

use pyo3::prelude::*;
use tessera_core::job::{Control, Job, MAX_THREADS};
use tessera_core::{Error, Result};

use crate::error;

/// How often the waiting caller looks at cancellation, signals and progress.
const TICK: Duration = Duration::from_millis(20);

/// Shortest time between two calls of the progress callback (unless the job ends).
const PROGRESS_INTERVAL: Duration = Duration::from_millis(50);

/// A cancellation flag shared between Python threads and running jobs.
#[pyclass(name = "CancelToken", module = "tessera", frozen)]
#[derive(Default)]
pub struct CancelToken {
    flag: Arc<AtomicBool>,
}

#[pymethods]
impl CancelToken {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    /// Ask every job using this token to stop (they raise `CancelledError`).
    fn cancel(&self) {
        self.flag.store(true, Ordering::SeqCst);
    }

    /// Whether `cancel()` was called.
    #[getter]
    fn cancelled(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }

    fn __repr__(&self) -> String {
        format!("CancelToken(cancelled={})", if self.cancelled() { "True" } else { "False" })
    }
}

/// How a job reports and who may stop it.
#[derive(Default)]
pub struct Options<'py> {
    /// Called with the fraction done, on the calling thread.
    pub progress: Option<Bound<'py, PyAny>>,
    /// The user's cancellation token.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Worker threads for this job (`None`: rayon's global pool, one per core).
    pub threads: Option<usize>,
}

impl<'py> Options<'py> {
    /// Options from the keyword arguments shared by the entry points.
    pub fn new(
        py: Python<'py>,
        progress: Option<Bound<'py, PyAny>>,
        cancel: Option<&Bound<'py, CancelToken>>,
        threads: Option<i64>,
    ) -> PyResult<Self> {
        let threads = match threads {
            None => None,
            Some(n) if n >= 1 => Some(usize::try_from(n).unwrap_or(MAX_THREADS + 1)),
            Some(n) => {
                return Err(error::input(
                    py,
                    format!("threads = {n}: give 1 to {MAX_THREADS} worker threads"),
                ))
            }
        };
        // The kernel checks the upper bound (`Job::new`).
        Job::new(threads).map_err(|e| error::to_py(py, e))?;
        if let Some(p) = &progress {
            if !p.is_callable() {
                return Err(error::input(py, "progress must be callable with one float".into()));
            }
        }
        Ok(Options { progress, cancel: cancel.map(|t| t.get().flag.clone()), threads })
    }
}

/// Run `work` with the GIL released, reporting and cancellable as `options` say.
///
/// Errors: the kernel's (as `TesseraError`s); the exception of the progress callback or
/// `KeyboardInterrupt` if one of them stopped the job; `InternalError` for a panic.
pub fn run<T, F>(py: Python<'_>, options: &Options<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: for<'c> FnOnce(Control<'c>) -> Result<T> + Send,
{
    let job = Job::new(options.threads).map_err(|e| error::to_py(py, e))?;
    if options.cancel.as_ref().is_some_and(|c| c.load(Ordering::SeqCst)) {
        job.cancel();
    }
    let (sender, receiver) = mpsc::channel();
    // `allow_threads` needs a `Sync` view of the receiver; only this thread ever locks it.
    let receiver = Mutex::new(receiver);

    std::thread::scope(|scope| {
        let job = &job;
        std::thread::Builder::new()
            .name("tessera-job".into())
            .spawn_scoped(scope, move || {
                let outcome = catch_unwind(AssertUnwindSafe(|| job.run(work)));
                // The receiver outlives this thread (the scope joins it first).
                let _ = sender.send(outcome);
            })
            .map_err(|e| error::input(py, format!("cannot start the job thread: {e}")))?;

        let mut stopped_by: Option<PyErr> = None;
        let mut reported = -1.0f64;
        let mut last_call: Option<std::time::Instant> = None;
        let outcome = loop {
            match py
                .allow_threads(|| receiver.lock().unwrap_or_else(PoisonError::into_inner).recv_timeout(TICK))
            {
                Ok(outcome) => break outcome,
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    break Err(
                        Box::new("the job thread ended without a result") as Box<dyn std::any::Any + Send>
                    );
                }
            }
            if stopped_by.is_some() {
                continue;
            }
            if options.cancel.as_ref().is_some_and(|c| c.load(Ordering::SeqCst)) {
                job.cancel();
            }
            if let Err(e) = py.check_signals() {
                stopped_by = Some(e);
                job.cancel();
                continue;
            }
            if let Some(callback) = &options.progress {
                let fraction = job.progress();
                let due = last_call.is_none_or(|t| t.elapsed() >= PROGRESS_INTERVAL);
                if fraction > reported && due {
                    reported = fraction;
                    last_call = Some(std::time::Instant::now());
                    if let Err(e) = callback.call1((fraction,)) {
                        stopped_by = Some(e);
                        job.cancel();
                    }
                }
            }
        };
        if let Some(e) = stopped_by {
            return Err(e);
        }
        let value = match outcome {
            Ok(Ok(value)) => value,
            Ok(Err(Error::Cancelled)) => return Err(error::to_py(py, Error::Cancelled)),
            Ok(Err(e)) => return Err(error::to_py(py, e)),
            Err(payload) => return Err(error::panic_to_py(py, payload.as_ref())),
        };
        if let Some(callback) = &options.progress {
            if reported < 1.0 {
                callback.call1((1.0,))?;
            }
        }
        Ok(value)
    })
}

/// Run a short kernel call on this thread, a caught panic becoming `InternalError`.
pub fn guard<T>(py: Python<'_>, work: impl FnOnce() -> Result<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(work)) {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(e)) => Err(error::to_py(py, e)),
        Err(payload) => Err(error::panic_to_py(py, payload.as_ref())),
    }
}
