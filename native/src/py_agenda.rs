//! `DeadlineQueue`: the virtual scheduler's queue of `(deadline, generation, handle)`
//! (`crate::agenda`). It holds the handles, which hold the scheduler: the queue takes part
//! in the cycle collector (`__traverse__`, `__clear__`).

use pyo3::exceptions::PyIndexError;
use pyo3::gc::PyVisit;
use pyo3::prelude::*;
use pyo3::PyTraverseError;

use crate::agenda::Agenda;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<DeadlineQueue>()?;
    Ok(())
}

/// Entries `(deadline, generation, handle)` served in (deadline, insertion) order.
#[pyclass(module = "eica_async._native")]
#[derive(Default)]
struct DeadlineQueue {
    inner: Agenda<(i64, Py<PyAny>)>,
}

#[pymethods]
impl DeadlineQueue {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    /// Queue at `when` (seconds), after the entries already there.
    fn push(&mut self, when: f64, generation: i64, handle: Py<PyAny>) {
        self.inner.push(when, (generation, handle));
    }

    /// Queue at `when` (seconds), before the entries already there.
    fn push_first(&mut self, when: f64, generation: i64, handle: Py<PyAny>) {
        self.inner.push_first(when, (generation, handle));
    }

    /// The earliest entry `(deadline, generation, handle)`, taken off; `IndexError` when
    /// empty (as `heapq.heappop`).
    fn pop(&mut self) -> PyResult<(f64, i64, Py<PyAny>)> {
        match self.inner.pop() {
            Some((when, (gen, handle))) => Ok((when, gen, handle)),
            None => Err(PyIndexError::new_err("pop from an empty DeadlineQueue")),
        }
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __traverse__(&self, visit: PyVisit<'_>) -> Result<(), PyTraverseError> {
        for (_, handle) in self.inner.items() {
            visit.call(handle)?;
        }
        Ok(())
    }

    fn __clear__(&mut self) {
        self.inner.clear();
    }
}
