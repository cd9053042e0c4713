//! Errors and the call guard: [`ErrorKind`] (the exception families of `usanet.errors`),
//! [`to_py`] ([`EnvError`] to a Python exception), and [`guarded`] (a native call without
//! the GIL in this process's rayon pool, panics turned into `InternalError`).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::{Arc, Mutex, PoisonError};

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

use usanet::env::EnvError;

/// The exception families of `usanet.errors`: the classes are defined in Python (so that they
/// can derive from `gymnasium.error`) and raised from here.
#[derive(Clone, Copy, Debug)]
pub(crate) enum ErrorKind {
    Usanet,
    Spec,
    Scene,
    InvalidAction,
    Goal,
    ResetNeeded,
    Internal,
}

/// Every class of [`ErrorKind`], imported from `usanet.errors` on first use.
pub(crate) static ERROR_CLASSES: [PyOnceLock<Py<PyType>>; 7] = [const { PyOnceLock::new() }; 7];

impl ErrorKind {
    /// The class's name in `usanet.errors`.
    fn class_name(self) -> &'static str {
        match self {
            ErrorKind::Usanet => "UsanetError",
            ErrorKind::Spec => "SpecError",
            ErrorKind::Scene => "SceneError",
            ErrorKind::InvalidAction => "InvalidActionError",
            ErrorKind::Goal => "GoalError",
            ErrorKind::ResetNeeded => "ResetNeededError",
            ErrorKind::Internal => "InternalError",
        }
    }

    /// An exception of this family with `message`; a `RuntimeError` (with the import error
    /// as its cause) only if `usanet.errors` cannot be imported, i.e. a broken install.
    pub(crate) fn err(self, py: Python<'_>, message: impl Into<String>) -> PyErr {
        let message = message.into();
        let name = self.class_name();
        match ERROR_CLASSES[self as usize].import(py, "usanet.errors", name) {
            Ok(class) => PyErr::from_type(class.clone(), message),
            Err(cause) => {
                let e = PyRuntimeError::new_err(format!(
                    "{message} (raised as RuntimeError: cannot import usanet.errors.{name}; \
                     reinstall the usanet wheel)"
                ));
                e.set_cause(py, Some(cause));
                e
            }
        }
    }
}

pub(crate) fn to_py(py: Python<'_>, e: EnvError) -> PyErr {
    let msg = e.to_string();
    let kind = match e {
        EnvError::InvalidAction(_) | EnvError::BatchSize { .. } => ErrorKind::InvalidAction,
        EnvError::NeedsReset(_) => ErrorKind::ResetNeeded,
        EnvError::UnknownGoal { .. }
        | EnvError::UnresolvedGoal { .. }
        | EnvError::NoStart { .. }
        | EnvError::Unreachable { .. }
        | EnvError::ExpertNoPath { .. }
        | EnvError::Plan(_)
        | EnvError::Language(_) => ErrorKind::Goal,
        EnvError::MissingScene { .. }
        | EnvError::EpisodeSceneMissing { .. }
        | EnvError::Scene(_)
        | EnvError::Physics(_)
        | EnvError::Generate(_) => ErrorKind::Scene,
        EnvError::Sensor(_) | EnvError::Embed(_) | EnvError::Map(_) | EnvError::Store(_) => {
            ErrorKind::Usanet
        }
        _ => ErrorKind::Spec,
    };
    kind.err(py, msg)
}

/// This process's rayon pool and the id of the process that built it.
///
/// rayon's global pool is not fork-safe: a child forked after the parent used it (gymnasium's
/// `AsyncVectorEnv` with the default `fork` context) inherits the pool's state but none of its
/// threads, so the first parallel loop in the child waits forever. Every native call runs in
/// this pool instead, rebuilt on first use in each new process. The lock is only taken with
/// the GIL held, so a fork (which holds the GIL) never copies it locked.
pub(crate) static POOL: Mutex<Option<(u32, Arc<rayon::ThreadPool>)>> = Mutex::new(None);

/// The rayon pool of the current process (see [`POOL`]); `RAYON_NUM_THREADS` sets its size.
pub(crate) fn pool(py: Python<'_>) -> PyResult<Arc<rayon::ThreadPool>> {
    let pid = std::process::id();
    let mut slot = POOL.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some((owner, pool)) = slot.as_ref()
        && *owner == pid
    {
        return Ok(pool.clone());
    }
    // A pool inherited through fork has no threads here: dropping it would signal them, so
    // it is leaked instead.
    if let Some(inherited) = slot.take() {
        std::mem::forget(inherited);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .thread_name(|i| format!("usanet-{i}"))
        .build()
        .map(Arc::new)
        .map_err(|e| {
            ErrorKind::Internal.err(py, format!("cannot start the rayon thread pool: {e}"))
        })?;
    *slot = Some((pid, pool.clone()));
    Ok(pool)
}

/// Runs `f` without the GIL in this process's rayon pool, turning errors and panics into
/// Python exceptions.
pub(crate) fn guarded<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, EnvError> + Send,
) -> PyResult<T> {
    let pool = pool(py)?;
    py.detach(|| pool.install(|| catch_unwind(AssertUnwindSafe(f))))
        .map_err(|p| {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            ErrorKind::Internal.err(py, format!("internal error (Rust panic): {what}"))
        })?
        .map_err(|e| to_py(py, e))
}

/// Raises a Rust panic inside a guarded call (tests that panics become exceptions).
#[pyfunction]
pub(crate) fn _panic_for_tests(py: Python<'_>) -> PyResult<()> {
    guarded(py, || -> Result<(), EnvError> {
        panic!("deliberate test panic")
    })
}
