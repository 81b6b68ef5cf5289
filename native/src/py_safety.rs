//! The Python face of the safety governor's core (`actors/robovie/safety.py`'s
//! `SafetyGovernor` holds one). A wrong length or joint index is a `ValueError`, a
//! non-number a `TypeError`; nothing panics across the FFI.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::safety::{Governor, GovernorError, Limits, Watchdog};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<GovernorCore>()?;
    Ok(())
}

fn value_error(e: GovernorError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// (watchdog, restarted) of a step: the watchdog as the stub's int (0 fed, 1 held,
/// 2 tripped in this step).
type StepOut<'py> = (
    Bound<'py, PyTuple>,
    Bound<'py, PyTuple>,
    Bound<'py, PyTuple>,
    u8,
);

/// The per-joint state and step of the safety governor: limits `lo`, `hi` (rad), `vmax`
/// (rad/s), `amax` (rad/s²), the start `q0` (rad, within the limits), `watchdog_s` and
/// `min_dt_s` (s), one value per joint each.
#[pyclass(module = "eica_async._native")]
pub struct GovernorCore {
    inner: Governor,
}

#[pymethods]
impl GovernorCore {
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        lo: Vec<f64>,
        hi: Vec<f64>,
        vmax: Vec<f64>,
        amax: Vec<f64>,
        q0: Vec<f64>,
        watchdog_s: f64,
        min_dt_s: f64,
    ) -> PyResult<Self> {
        let lim = Limits { lo, hi, vmax, amax };
        Ok(GovernorCore {
            inner: Governor::new(lim, q0, watchdog_s, min_dt_s).map_err(value_error)?,
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Integrated targets `values` (rad) for joints `indices`, clamped into the limits;
    /// feeds the watchdog. Returns how many were clamped (a NaN counts, and holds).
    fn command(&mut self, now: f64, indices: Vec<usize>, values: Vec<f64>) -> PyResult<usize> {
        self.inner
            .command(now, &indices, &values)
            .map_err(value_error)
    }

    /// Reflex targets `values` (rad) for joints `indices`, clamped, held until
    /// `now + hold_s`; feeds the watchdog. Returns how many were clamped.
    fn reflex(
        &mut self,
        now: f64,
        indices: Vec<usize>,
        values: Vec<f64>,
        hold_s: f64,
    ) -> PyResult<usize> {
        self.inner
            .reflex(now, &indices, &values, hold_s)
            .map_err(value_error)
    }

    /// No targets on either path: every joint brakes to a stop.
    fn drop_targets(&mut self) {
        self.inner.drop_targets();
    }

    /// Restart every joint at `current` (n,) rad (a non-finite value, or None: where it
    /// is commanded), at rest, with no targets; the watchdog holds until a fresh command.
    #[pyo3(signature = (now, current = None))]
    fn reset(&mut self, now: f64, current: Option<Vec<f64>>) -> PyResult<()> {
        self.inner
            .reset(now, current.as_deref())
            .map_err(value_error)
    }

    /// The servos' (n,) hardware-error flags and measured (n,) positions (rad): a joint
    /// whose error cleared restarts where it is; a faulted joint holds.
    fn track_faults(&mut self, error: Vec<bool>, positions: Vec<f64>) -> PyResult<()> {
        self.inner
            .track_faults(&error, &positions)
            .map_err(value_error)
    }

    /// One cycle at `now` (s): (q (n,) rad, v (n,) rad/s, the restarted joints' indices,
    /// the watchdog: 0 fed, 1 holding, 2 tripped in this step).
    fn step<'py>(&mut self, py: Python<'py>, now: f64) -> PyResult<StepOut<'py>> {
        let (watchdog, restarted) = self.inner.step(now);
        let code = match watchdog {
            Watchdog::Fed => 0,
            Watchdog::Held => 1,
            Watchdog::Tripped => 2,
        };
        let restarted = if restarted.is_empty() {
            PyTuple::empty(py)
        } else {
            PyTuple::new(py, restarted)?
        };
        Ok((
            PyTuple::new(py, self.inner.q())?,
            PyTuple::new(py, self.inner.v())?,
            restarted,
            code,
        ))
    }

    /// The commanded positions (n,) rad.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.inner.q())
    }

    /// The commanded velocities (n,) rad/s.
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.inner.v())
    }

    /// Holding for want of a fresh command (since a trip, the start or a reset).
    #[getter]
    fn watchdog_tripped(&self) -> bool {
        self.inner.watchdog_tripped()
    }

    /// s without a fresh command before the watchdog trips.
    #[getter]
    fn watchdog_s(&self) -> f64 {
        self.inner.watchdog_s
    }

    #[setter]
    fn set_watchdog_s(&mut self, value: f64) {
        self.inner.watchdog_s = value;
    }
}
