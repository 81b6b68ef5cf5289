//! The Python face of the bus master and the simulated link (`actors/robovie/master.py`,
//! `link.py` subclass these). One bus cycle is one call: `BusMaster.cycle` runs the sync
//! write, the sync read, the link and the servos in Rust. Python is called back only for
//! what Python configured: fault injection hooks, a link written in Python (a real port),
//! and the event records of detected faults.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::buffer::PyBuffer;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex, MutexGuard};

use pyo3::create_exception;
use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyTuple};
use smallvec::SmallVec;

use crate::dynamixel::bus::Bus;
use crate::dynamixel::bus::Reply;
use crate::dynamixel::joints::{Drive, JointMap};
use crate::dynamixel::link::SimPort;
use crate::dynamixel::link::{Impair, SimLink as RustLink};
use crate::dynamixel::master::{Detected, Event, Link, Master, MasterError, Report, Row};
use crate::dynamixel::paced::{lock, LineThread, Pace, Shared};
use crate::py_bus::{packet_error, ServoBus};

create_exception!(
    _native,
    LineStopped,
    PyRuntimeError,
    "The servo line's thread has ended: with why (an error in a cycle, or it was stopped)."
);

/// The simulated half-duplex serial link over a `ServoBus` (see link.rs). `bus`: the
/// `ServoBus`, or an object whose `core` is one and whose `receive(data, t, t_first)` is
/// called instead of the native bus while that `ServoBus.hooked` is set (fault injection).
#[pyclass(module = "eica_async._native", subclass)]
pub struct SimLink {
    /// Shared with the servo line's thread while it runs (`BusMaster.start_line`).
    inner: Shared<RustLink>,
    core: Py<ServoBus>,
    bus: Py<PyAny>,
    /// `impair(data, t, direction) -> bytes | None`, direction "to_bus" or "to_host".
    impair: Option<Py<PyAny>>,
}

#[pymethods]
impl SimLink {
    #[new]
    #[pyo3(signature = (bus, baud, *_args, **_kwargs))]
    fn new(
        bus: &Bound<'_, PyAny>,
        baud: i64,
        _args: &Bound<'_, PyTuple>,
        _kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let baud = u32::try_from(baud)
            .ok()
            .filter(|&b| b > 0)
            .ok_or_else(|| PyValueError::new_err(format!("baud must be > 0, got {baud}")))?;
        let core: Py<ServoBus> = match bus.cast::<ServoBus>() {
            Ok(c) => c.clone().unbind(),
            Err(_) => bus
                .getattr("core")?
                .cast::<ServoBus>()
                .map_err(|_| PyTypeError::new_err("bus.core must be a ServoBus"))?
                .clone()
                .unbind(),
        };
        Ok(SimLink {
            inner: Arc::new(Mutex::new(RustLink::new(baud))),
            core,
            bus: bus.clone().unbind(),
            impair: None,
        })
    }

    /// Install (or remove, with None) the link's fault injector.
    fn set_impair(&mut self, impair: Option<Py<PyAny>>) {
        self.impair = impair;
    }

    #[getter]
    fn baud(&self) -> u32 {
        lock(&self.inner).baud
    }

    /// When the wire is next free, s.
    #[getter]
    fn free_at(&self) -> f64 {
        lock(&self.inner).free_at
    }

    /// (bytes_to_bus, bytes_to_host, packets_to_bus, packets_to_host, dropped, corrupted,
    /// flushed_bytes, busy_s).
    fn stats_tuple(&self) -> (u64, u64, u64, u64, u64, u64, u64, f64) {
        let s = lock(&self.inner).stats;
        (
            s.bytes_to_bus,
            s.bytes_to_host,
            s.packets_to_bus,
            s.packets_to_host,
            s.dropped,
            s.corrupted,
            s.flushed_bytes,
            s.busy_s,
        )
    }

    /// Transfer time of `nbytes` bytes, s.
    fn transfer_time(&self, nbytes: usize) -> f64 {
        lock(&self.inner).transfer_time(nbytes)
    }

    /// Transmit `data` from `t` (s); the time its last byte left (s).
    fn send(&mut self, py: Python<'_>, data: &[u8], t: f64) -> PyResult<f64> {
        port(py, self)?.send(data, t)
    }

    /// (bytes arrived by `deadline`, when the last arrived; -1.0: none).
    fn read_until<'py>(&mut self, py: Python<'py>, deadline: f64) -> (Bound<'py, PyBytes>, f64) {
        let (data, last) = lock(&self.inner).read_until(deadline);
        (PyBytes::new(py, &data), last)
    }

    /// Drop what is waiting; how many bytes.
    fn clear_rx(&mut self) -> usize {
        lock(&self.inner).clear_rx()
    }
}

/// The link as the master drives it, over the native bus or the Python hooks.
struct Port<'a, 'py> {
    py: Python<'py>,
    link: MutexGuard<'a, RustLink>,
    core: &'a Py<ServoBus>,
    bus: &'a Py<PyAny>,
    hooked: bool,
    impair: Option<&'a Py<PyAny>>,
}

fn port<'a, 'py>(py: Python<'py>, l: &'a SimLink) -> PyResult<Port<'a, 'py>> {
    let hooked = l.core.bind(py).try_borrow()?.hooked;
    Ok(Port {
        py,
        link: lock(&l.inner),
        core: &l.core,
        bus: &l.bus,
        hooked,
        impair: l.impair.as_ref(),
    })
}

fn py_replies(got: &Bound<'_, PyAny>, out: &mut Vec<Reply>) -> PyResult<()> {
    for r in got.try_iter()? {
        let r = r?;
        let (start, data, servo_id, late, packets): (f64, Bound<'_, PyBytes>, u8, bool, u32) =
            r.extract()?;
        out.push(Reply {
            start,
            data: data.as_bytes().to_vec(),
            servo_id,
            packets,
            late,
        });
    }
    Ok(())
}

impl Link for Port<'_, '_> {
    type Error = PyErr;

    fn send(&mut self, data: &[u8], t: f64) -> PyResult<f64> {
        let (py, core, bus, hooked) = (self.py, self.core, self.bus, self.hooked);
        let mut servos = |d: &[u8],
                          t: f64,
                          t_first: f64,
                          out: &mut Vec<Reply>,
                          spare: &mut Vec<u8>|
         -> PyResult<()> {
            if hooked {
                let got = bus
                    .bind(py)
                    .call_method1("receive", (PyBytes::new(py, d), t, t_first))?;
                py_replies(&got, out)
            } else {
                let c = core.bind(py).try_borrow()?;
                c.bus().receive_into(d, t, Some(t_first), true, out, spare);
                Ok(())
            }
        };
        match self.impair {
            None => self.link.send(data, t, &mut servos, None),
            Some(f) => {
                let mut imp = |d: &[u8], t: f64, to_bus: bool| -> PyResult<Option<Vec<u8>>> {
                    let dir = if to_bus { "to_bus" } else { "to_host" };
                    let got = f.bind(py).call1((PyBytes::new(py, d), t, dir))?;
                    if got.is_none() {
                        return Ok(None);
                    }
                    Ok(Some(got.cast::<PyBytes>()?.as_bytes().to_vec()))
                };
                self.link.send(
                    data,
                    t,
                    &mut servos,
                    Some(&mut imp as &mut Impair<'_, PyErr>),
                )
            }
        }
    }

    fn read_until(&mut self, deadline: f64, out: &mut Vec<u8>) -> PyResult<f64> {
        Ok(self.link.read_into(deadline, out))
    }

    fn clear_rx(&mut self) -> PyResult<usize> {
        Ok(self.link.clear_rx())
    }

    fn transfer_time(&mut self, nbytes: usize) -> PyResult<f64> {
        Ok(self.link.transfer_time(nbytes))
    }
}

/// Any Python object with the `master.Link` methods (a real port).
struct PyLink<'a, 'py> {
    obj: &'a Bound<'py, PyAny>,
}

impl Link for PyLink<'_, '_> {
    type Error = PyErr;

    fn send(&mut self, data: &[u8], t: f64) -> PyResult<f64> {
        let py = self.obj.py();
        self.obj
            .call_method1("send", (PyBytes::new(py, data), t))?
            .extract()
    }

    fn read_until(&mut self, deadline: f64, out: &mut Vec<u8>) -> PyResult<f64> {
        let (data, last): (Bound<'_, PyBytes>, f64) = self
            .obj
            .call_method1("read_until", (deadline,))?
            .extract()?;
        out.extend_from_slice(data.as_bytes());
        Ok(last)
    }

    fn clear_rx(&mut self) -> PyResult<usize> {
        self.obj.call_method0("clear_rx")?.extract()
    }

    fn transfer_time(&mut self, nbytes: usize) -> PyResult<f64> {
        self.obj.call_method1("transfer_time", (nbytes,))?.extract()
    }
}

fn master_err(e: MasterError<PyErr>) -> PyErr {
    match e {
        MasterError::Link(e) => e,
        MasterError::Packet(e) => packet_error(e),
        MasterError::Value(m) => PyValueError::new_err(m),
        MasterError::UnknownServo(sid) => PyKeyError::new_err(sid),
    }
}

/// A report's array, made into a new NumPy array on each access (a caller that reads none
/// pays for none).
pub struct Lazy<T>(Row<T>);

impl<'py, T: numpy::Element + Copy> IntoPyObject<'py> for &Lazy<T> {
    type Target = PyArray1<T>;
    type Output = Bound<'py, PyArray1<T>>;
    type Error = std::convert::Infallible;

    fn into_pyobject(self, py: Python<'py>) -> Result<Self::Output, Self::Error> {
        Ok(PyArray1::from_slice(py, &self.0))
    }
}

/// One cycle's outcome: (n,) bool `fresh` (read this cycle), (n,) int32 `goal_raw`,
/// `present_raw` (counts), `velocity_raw` (0.229 rpm units), each the last known value, a
/// new array on each access; `events`: detected since the previous report.
#[pyclass(module = "eica_async._native", frozen, get_all)]
pub struct CycleReport {
    t_start: f64,
    t_end: f64,
    /// The cycle's traffic took longer than one bus cycle.
    overrun: bool,
    fresh: Lazy<bool>,
    goal_raw: Lazy<i32>,
    present_raw: Lazy<i32>,
    velocity_raw: Lazy<i32>,
    events: Py<PyTuple>,
}

#[pymethods]
impl CycleReport {
    fn __repr__(&self) -> String {
        format!(
            "CycleReport(t_start={}, t_end={}, overrun={}, ...)",
            self.t_start, self.t_end, self.overrun
        )
    }
}

// the constructor pyo3 generates from the fields takes all eight
#[allow(clippy::too_many_arguments)]
mod servo_state {
    use pyo3::prelude::*;
    use pyo3::types::PyTuple;

    /// One executer step's measured state (`hal.ServoState`): `t` s (when the read ended),
    /// joint `names`, (n,) float64 `positions` rad and `velocities` rad/s (last known), (n,)
    /// bool `fresh` (read this cycle), (n,) int64 read-only `hardware_error` (latched Hardware
    /// Error Status, 0: none), `torque_on`, and the `events` (faults) detected since the last.
    /// A backend written in Python builds one with the same arguments, in that order.
    #[pyclass(module = "eica_async._native", frozen, get_all, new = "from_fields")]
    pub struct ServoState {
        pub(crate) t: f64,
        pub(crate) names: Py<PyTuple>,
        pub(crate) positions: Py<PyAny>,
        pub(crate) velocities: Py<PyAny>,
        pub(crate) fresh: Py<PyAny>,
        pub(crate) hardware_error: Py<PyAny>,
        pub(crate) torque_on: bool,
        pub(crate) events: Py<PyTuple>,
    }

    #[pymethods]
    impl ServoState {
        fn __repr__(&self) -> String {
            format!(
                "ServoState(t={}, torque_on={}, ...)",
                self.t, self.torque_on
            )
        }
    }
}
pub use servo_state::ServoState;

/// The bus master for servos `ids` (in joint order) on `link`: a `SimLink` (all native), or
/// any object with `send`, `read_until`, `clear_rx`, `transfer_time`. `make_event(t,
/// servo_id, kind, detail)` builds the record of a detected fault (kind: a `Detected`
/// value); times in s.
#[pyclass(module = "eica_async._native", subclass)]
pub struct BusMaster {
    /// The master and the joints' drive: the one owner of the line, shared with the line's
    /// thread while it runs (locked in the order master, link, bus, by either side).
    core: Shared<Core>,
    link: Py<PyAny>,
    sim: Option<Py<SimLink>>,
    make_event: Option<Py<PyAny>>,
    hw_out: Option<(u64, Py<PyArray1<i64>>)>,
    /// The joints' names (`set_joints`).
    names: Option<Py<PyTuple>>,
    /// The servo line paced on its own thread (`start_line`), until `stop_line`.
    line: Option<LineThread>,
    /// The counters of the thread last started (kept after it stops).
    pace: Option<Arc<Pace>>,
}

/// What the master's methods and the line's thread share.
struct Core {
    master: Master,
    /// The joints' step state (`set_joints`).
    drive: Option<Drive>,
    /// The governor's targets posted for the line's next cycle (`post`).
    posted: Option<Posted>,
    /// The line's last cycle, until `latest` takes it.
    latest: Option<Report>,
    /// Faults the line detected since `latest` last took them (at most `MAX_EVENTS`).
    events: Vec<Event>,
    /// Posted targets not written because they were older than the watchdog when the line
    /// came to them.
    stale: u64,
    /// Events not kept because `events` was full.
    lost_events: u64,
}

/// Targets posted for the line: (q rad, write mask, torque on), at `t`.
struct Posted {
    t: f64,
    q: Angles,
    mask: Option<Mask>,
    torque_on: bool,
}

/// Faults kept for `latest` (a line whose executer stopped reading keeps only the first).
const MAX_EVENTS: usize = 4096;

type Done<T> = Result<T, MasterError<PyErr>>;
/// (goals in counts, finite) of `to_raw`.
type RawGoals<'py> = (Bound<'py, PyArray1<i32>>, Bound<'py, PyArray1<bool>>);

/// `f` over the master's link: the native `SimLink`, or a link written in Python.
fn with_link<T>(
    py: Python<'_>,
    link: &Py<PyAny>,
    sim: &Option<Py<SimLink>>,
    f: impl FnOnce(&mut dyn Link<Error = PyErr>) -> Done<T>,
) -> PyResult<T> {
    match sim {
        Some(s) => {
            let l = s.bind(py).try_borrow_mut()?;
            let mut p = port(py, &l)?;
            f(&mut p)
        }
        None => f(&mut PyLink { obj: link.bind(py) }),
    }
    .map_err(master_err)
}

fn no_joints() -> PyErr {
    PyValueError::new_err("no joints: call set_joints first")
}

fn line_error(e: MasterError<std::convert::Infallible>) -> String {
    match e {
        MasterError::Link(never) => match never {},
        MasterError::Packet(p) => p.message,
        MasterError::Value(m) => m,
        MasterError::UnknownServo(sid) => format!("unknown servo {sid}"),
    }
}

/// One cycle of the line's thread at line time `t`: targets posted since the last cycle
/// written, once, as the executer's own step writes them (unless older than `watchdog_s`:
/// then the servos keep the goals they have); the state read and kept for `latest`, its
/// faults added to the ones waiting.
fn line_cycle(
    core: &Mutex<Core>,
    link: &Mutex<RustLink>,
    bus: &Mutex<Bus>,
    t: f64,
    watchdog_s: f64,
) -> Result<(), String> {
    let mut c = lock(core);
    let (mut l, mut b) = (lock(link), lock(bus));
    let mut port = SimPort {
        link: &mut l,
        bus: &mut b,
    };
    let Core {
        master,
        drive,
        posted,
        latest,
        events,
        stale,
        lost_events,
    } = &mut *c;
    let d = drive.as_mut().ok_or("no joints")?;
    match posted.take() {
        Some(p) if t - p.t <= watchdog_s => d
            .apply(master, &mut port, &p.q, p.mask.as_deref(), p.torque_on, t)
            .map_err(line_error)?,
        Some(_) => *stale += 1,
        None => {}
    }
    let mut r = d.read(master, &mut port, t).map_err(line_error)?;
    if events.len() + r.events.len() <= MAX_EVENTS {
        events.append(&mut r.events);
    } else {
        *lost_events += r.events.len() as u64;
        r.events.clear();
    }
    *latest = Some(r);
    Ok(())
}

/// The (n,) int64 read-only Hardware Error Status array of `m`, the same object until it
/// changes (`out` keeps it).
fn hw_errors<'py>(
    py: Python<'py>,
    out: &mut Option<(u64, Py<PyArray1<i64>>)>,
    m: &Master,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    if let Some((v, a)) = out {
        if *v == m.hw_version {
            return Ok(a.bind(py).clone());
        }
    }
    let a = PyArray1::from_slice(py, &m.hw);
    let kw = PyDict::new(py);
    kw.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kw))?;
    *out = Some((m.hw_version, a.clone().unbind()));
    Ok(a)
}

impl BusMaster {
    fn n(&self) -> usize {
        lock(&self.core).master.ids.len()
    }

    fn run<T>(
        &mut self,
        py: Python<'_>,
        f: impl FnOnce(&mut Master, &mut dyn Link<Error = PyErr>) -> Done<T>,
    ) -> PyResult<T> {
        let mut c = lock(&self.core);
        with_link(py, &self.link, &self.sim, |l| f(&mut c.master, l))
    }

    /// `run` with the joints' `Drive` (a `ValueError` before `set_joints`). Goals written
    /// here take the place of any the line's thread was given (`post`).
    fn drive<T>(
        &mut self,
        py: Python<'_>,
        f: impl FnOnce(&mut Drive, &mut Master, &mut dyn Link<Error = PyErr>) -> Done<T>,
    ) -> PyResult<T> {
        let mut c = lock(&self.core);
        let Core {
            master,
            drive,
            posted,
            ..
        } = &mut *c;
        let d = drive.as_mut().ok_or_else(no_joints)?;
        *posted = None;
        with_link(py, &self.link, &self.sim, |l| f(d, master, l))
    }

    #[link_section = ".text.eica_servo"]
    fn events<'py>(&self, py: Python<'py>, events: &[Event]) -> PyResult<Bound<'py, PyTuple>> {
        if events.is_empty() {
            return Ok(PyTuple::empty(py));
        }
        let evs = events
            .iter()
            .map(|e| self.event(py, e))
            .collect::<PyResult<Vec<_>>>()?;
        PyTuple::new(py, evs)
    }

    /// The `ServoState` of report `r` in joint units.
    fn state(&mut self, py: Python<'_>, r: &Report) -> PyResult<ServoState> {
        let names = self.names.as_ref().ok_or_else(no_joints)?.clone_ref(py);
        let events = self.events(py, &r.events)?.unbind();
        let c = lock(&self.core);
        let d = c.drive.as_ref().ok_or_else(no_joints)?;
        let hardware_error = hw_errors(py, &mut self.hw_out, &c.master)?
            .into_any()
            .unbind();
        Ok(ServoState {
            t: r.t_end,
            names,
            positions: PyArray1::from_slice(py, &d.map.positions(&r.present))
                .into_any()
                .unbind(),
            velocities: PyArray1::from_slice(py, &d.map.velocities(&r.velocity))
                .into_any()
                .unbind(),
            fresh: PyArray1::from_slice(py, &r.fresh).into_any().unbind(),
            hardware_error,
            torque_on: d.torque,
            events,
        })
    }

    fn drive_counter(&self, f: impl Fn(&Drive) -> u64) -> u64 {
        lock(&self.core).drive.as_ref().map_or(0, f)
    }

    fn event<'py>(&self, py: Python<'py>, e: &Event) -> PyResult<Bound<'py, PyAny>> {
        let args = (e.t, e.servo_id, e.kind.value(), e.detail.as_str());
        match &self.make_event {
            Some(f) => f.bind(py).call1(args),
            None => Ok(args.into_pyobject(py)?.into_any()),
        }
    }

    #[link_section = ".text.eica_servo"]
    fn report(&self, py: Python<'_>, r: Report) -> PyResult<CycleReport> {
        Ok(CycleReport {
            events: self.events(py, &r.events)?.unbind(),
            t_start: r.t_start,
            t_end: r.t_end,
            overrun: r.overrun,
            fresh: Lazy(r.fresh),
            goal_raw: Lazy(r.goal),
            present_raw: Lazy(r.present),
            velocity_raw: Lazy(r.velocity),
        })
    }

    /// Ok while the line's thread runs (or none was started); else why it ended, raised
    /// once as `LineStopped` (the thread is joined and forgotten).
    fn line_alive(&mut self) -> PyResult<()> {
        match &mut self.line {
            Some(l) if l.finished() => {
                let why = l.stop().err().unwrap_or_else(|| "it was stopped".into());
                self.line = None;
                Err(LineStopped::new_err(why))
            }
            _ => Ok(()),
        }
    }
}

/// `values` as (n,) of T, cast as numpy assigns (`out[...] = values`); an int32 or bool
/// array of the right length is taken as it is.
fn cast_into<'py, T: numpy::Element + Copy>(
    values: &Bound<'py, PyAny>,
    n: usize,
) -> PyResult<Vec<T>> {
    if let Ok(a) = values.extract::<PyReadonlyArray1<'py, T>>() {
        if let Ok(s) = a.as_slice() {
            if s.len() == n {
                return Ok(s.to_vec());
            }
        }
    }
    let out = PyArray1::<T>::zeros(values.py(), n, false);
    out.as_any().set_item(values.py().Ellipsis(), values)?;
    Ok(out.readonly().as_array().to_vec())
}

/// An (n,) NumPy array of dtype T, read element by element: no borrow tracking, no
/// allocation, and not through the buffer protocol, whose export builds and frees a format
/// string and shape per call (a 200 Hz cycle pays every line of code it runs cold). None for
/// anything else.
#[link_section = ".text.eica_servo"]
fn numpy_row<T: numpy::Element + Copy>(
    values: &Bound<'_, PyAny>,
    n: usize,
) -> Option<SmallVec<[T; 16]>> {
    let a = values.cast::<PyArray1<T>>().ok()?;
    if numpy::PyUntypedArrayMethods::len(a) != n {
        return None;
    }
    (0..n).map(|i| a.get_owned(i)).collect()
}

/// Goals in counts as (n,) int32: an int32 NumPy row of n as `numpy_row` reads it; another
/// int32 buffer of n through the buffer protocol; anything else is cast as `cast_into` casts.
#[link_section = ".text.eica_servo"]
fn goals_into(values: &Bound<'_, PyAny>, n: usize) -> PyResult<Goals> {
    if let Some(v) = numpy_row::<i32>(values, n) {
        return Ok(v);
    }
    if let Ok(b) = PyBuffer::<i32>::get(values) {
        if b.dimensions() == 1 && b.item_count() == n {
            return b.to_vec(values.py()).map(Goals::from_vec);
        }
    }
    cast_into::<i32>(values, n).map(Goals::from_vec)
}

/// One goal per servo, inline for a line of up to 16.
type Goals = SmallVec<[i32; 16]>;

/// (q rad, write mask, torque on) of the governor's `Targets` (or any object with them).
/// The governor's `q` is a tuple of floats and its mask a bool array, read as they are;
/// other sequences and arrays are converted as before.
fn governed(targets: &Bound<'_, PyAny>) -> PyResult<(Angles, Option<Mask>, bool)> {
    let py = targets.py();
    let q = targets.getattr(pyo3::intern!(py, "q"))?;
    let q: Angles = match q.cast::<PyTuple>() {
        Ok(t) => t
            .iter()
            .map(|x| x.extract::<f64>())
            .collect::<PyResult<_>>()?,
        Err(_) => Angles::from_vec(q.extract()?),
    };
    let mask = targets.getattr(pyo3::intern!(py, "write_mask"))?;
    let mask = if mask.is_none() {
        None
    } else {
        Some(match numpy_row::<bool>(&mask, q.len()) {
            Some(m) => m,
            None => Mask::from_vec(cast_into::<bool>(&mask, q.len())?),
        })
    };
    let on = targets.getattr(pyo3::intern!(py, "torque_on"))?.extract()?;
    Ok((q, mask, on))
}

/// One angle (rad) or write flag per joint, inline for up to 16 joints.
type Angles = SmallVec<[f64; 16]>;
type Mask = SmallVec<[bool; 16]>;

#[pymethods]
impl BusMaster {
    #[new]
    #[pyo3(signature = (link, ids, cycle_s, timeout_margin_s = 0.0005, return_delay_s = 0.0, make_event = None))]
    fn new(
        py: Python<'_>,
        link: &Bound<'_, PyAny>,
        ids: Vec<u8>,
        cycle_s: f64,
        timeout_margin_s: f64,
        return_delay_s: f64,
        make_event: Option<Py<PyAny>>,
    ) -> PyResult<Self> {
        let sim = link.cast::<SimLink>().ok().map(|s| s.clone().unbind());
        let build = |l: &mut dyn Link<Error = PyErr>| {
            Master::new(l, &ids, cycle_s, timeout_margin_s, return_delay_s)
        };
        let inner = match &sim {
            Some(s) => {
                let l = s.bind(py).try_borrow_mut()?;
                let mut p = port(py, &l)?;
                build(&mut p)
            }
            None => build(&mut PyLink { obj: link }),
        }
        .map_err(master_err)?;
        Ok(BusMaster {
            core: Arc::new(Mutex::new(Core {
                master: inner,
                drive: None,
                posted: None,
                latest: None,
                events: Vec::new(),
                stale: 0,
                lost_events: 0,
            })),
            link: link.clone().unbind(),
            sim,
            make_event,
            hw_out: None,
            names: None,
            line: None,
            pace: None,
        })
    }

    #[getter]
    fn link(&self, py: Python<'_>) -> Py<PyAny> {
        self.link.clone_ref(py)
    }

    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, &lock(&self.core).master.ids)
    }

    /// The bus cycle, s.
    #[getter]
    fn cycle_s(&self) -> f64 {
        lock(&self.core).master.cycle_s
    }

    /// The time the last transaction ended, s.
    #[getter]
    fn get_t(&self) -> f64 {
        lock(&self.core).master.t
    }

    #[setter]
    fn set_t(&mut self, t: f64) {
        lock(&self.core).master.t = t;
    }

    /// (n,) bool: no goal writes (a hardware error, until a reboot succeeds).
    #[getter]
    fn blocked<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, &lock(&self.core).master.blocked)
    }

    /// Sync write `goals_raw` (where `mask`) then sync read the state, from `now` (s).
    #[pyo3(signature = (now, goals_raw = None, mask = None))]
    fn cycle(
        &mut self,
        py: Python<'_>,
        now: f64,
        goals_raw: Option<&Bound<'_, PyAny>>,
        mask: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<CycleReport> {
        let n = self.n();
        let goals = goals_raw.map(|g| goals_into(g, n)).transpose()?;
        let mask = mask.map(|m| cast_into::<bool>(m, n)).transpose()?;
        if goals.is_some() {
            lock(&self.core).posted = None;
        }
        let r = self.run(py, |m, l| {
            m.cycle(l, now, goals.as_deref(), mask.as_deref())
        })?;
        self.report(py, r)
    }

    /// Sync write Goal Position (`goals_raw`, cast into int32 as numpy casts) to the masked
    /// servos that are not blocked, from `now` (s).
    fn write_goals(
        &mut self,
        py: Python<'_>,
        goals_raw: &Bound<'_, PyAny>,
        mask: Option<&Bound<'_, PyAny>>,
        now: f64,
    ) -> PyResult<()> {
        let n = self.n();
        let goals = goals_into(goals_raw, n)?;
        let mask = mask.map(|m| cast_into::<bool>(m, n)).transpose()?;
        lock(&self.core).posted = None;
        self.run(py, |m, l| m.write_goals(l, &goals, mask.as_deref(), now))
    }

    /// Sync read every servo's state; detect and report faults (same cycle).
    #[pyo3(signature = (now, t_start = None))]
    fn read_state(
        &mut self,
        py: Python<'_>,
        now: f64,
        t_start: Option<f64>,
    ) -> PyResult<CycleReport> {
        let r = self.run(py, |m, l| m.read_state(l, now, t_start))?;
        self.report(py, r)
    }

    /// Model number of servo `sid`, or None if it did not answer.
    fn ping(&mut self, py: Python<'_>, sid: u8, now: f64) -> PyResult<Option<u16>> {
        self.run(py, |m, l| m.ping(l, sid, now))
    }

    /// `length` bytes from `address` of servo `sid`, or None (no valid answer).
    fn read<'py>(
        &mut self,
        py: Python<'py>,
        sid: u8,
        address: u16,
        length: u16,
        now: f64,
    ) -> PyResult<Option<Bound<'py, PyBytes>>> {
        let got = self.run(py, |m, l| m.read(l, sid, address, length, now))?;
        Ok(got.map(|d| PyBytes::new(py, &d)))
    }

    /// Write `data` at `address` of servo `sid`; whether it answered without error.
    fn write(
        &mut self,
        py: Python<'_>,
        sid: u8,
        address: u16,
        data: &[u8],
        now: f64,
    ) -> PyResult<bool> {
        self.run(py, |m, l| m.write(l, sid, address, data, now))
    }

    /// Reboot servo `sid`; on success its hardware error is cleared and writes unblocked.
    fn reboot(&mut self, py: Python<'_>, sid: u8, now: f64) -> PyResult<bool> {
        self.run(py, |m, l| m.reboot(l, sid, now))
    }

    /// `items`: (servo id, `length` bytes) per servo.
    fn sync_write(
        &mut self,
        py: Python<'_>,
        address: u16,
        length: u16,
        items: Vec<(u8, Vec<u8>)>,
        now: f64,
    ) -> PyResult<()> {
        self.run(py, |m, l| m.sync_write(l, address, length, &items, now))
    }

    /// {servo id: data} of each servo that answered validly (the others are events).
    fn sync_read<'py>(
        &mut self,
        py: Python<'py>,
        address: u16,
        length: u16,
        ids: Vec<u8>,
        now: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let got = self.run(py, |m, l| m.sync_read(l, address, length, &ids, now))?;
        let out = PyDict::new(py);
        for (sid, data) in got {
            out.set_item(sid, PyBytes::new(py, &data))?;
        }
        Ok(out)
    }

    /// The joints of the servos, in the same order: `names`, and per joint the zero offset
    /// (counts), direction (1 or -1) and raw position limits (counts); `rad_per_count` rad
    /// per position count, `rad_s_per_unit` rad/s per Present Velocity unit. Needed by the
    /// joint-unit methods (`step`, `apply`, `read_joints`, `write_positions`, `to_raw`,
    /// `torque_all`); torque is taken to be off until switched.
    #[allow(clippy::too_many_arguments)]
    fn set_joints(
        &mut self,
        names: Bound<'_, PyTuple>,
        zero_raw: Vec<i64>,
        direction: Vec<i64>,
        raw_lo: Vec<i64>,
        raw_hi: Vec<i64>,
        rad_per_count: f64,
        rad_s_per_unit: f64,
    ) -> PyResult<()> {
        let map = JointMap::new(
            &zero_raw,
            &direction,
            &raw_lo,
            &raw_hi,
            rad_per_count,
            rad_s_per_unit,
        )
        .map_err(PyValueError::new_err)?;
        if self.line.is_some() {
            return Err(PyValueError::new_err(
                "the servo line is running on its thread: stop_line first",
            ));
        }
        let n = self.n();
        if map.len() != n || names.len() != n {
            return Err(PyValueError::new_err(format!(
                "{} names and {} joints for {n} servos",
                names.len(),
                map.len()
            )));
        }
        self.names = Some(names.unbind());
        lock(&self.core).drive = Some(Drive::new(map));
        Ok(())
    }

    /// Goals in counts for angles `q` (n,) rad: ((n,) int32 rounded and clamped into each
    /// joint's raw limits, (n,) bool finite); a non-finite angle's count is 0 (refused).
    fn to_raw<'py>(&self, py: Python<'py>, q: Vec<f64>) -> PyResult<RawGoals<'py>> {
        let c = lock(&self.core);
        let d = c.drive.as_ref().ok_or_else(no_joints)?;
        let n = d.map.len();
        if q.len() != n {
            return Err(PyValueError::new_err(format!(
                "{} positions for {n} joints",
                q.len()
            )));
        }
        let (mut raw, mut ok) = (vec![0; n], vec![false; n]);
        d.map.to_raw(&q, &mut raw, &mut ok);
        Ok((PyArray1::from_vec(py, raw), PyArray1::from_vec(py, ok)))
    }

    /// Sync write the goals of angles `q` (n,) rad where `mask` (n,) bool, finite and not
    /// blocked, clamped into the raw limits, from `now` (s). Non-finite angles are counted
    /// (`refused_goals`).
    fn write_positions(
        &mut self,
        py: Python<'_>,
        q: Vec<f64>,
        mask: Option<&Bound<'_, PyAny>>,
        now: f64,
    ) -> PyResult<()> {
        let mask = mask.map(|m| cast_into::<bool>(m, q.len())).transpose()?;
        self.drive(py, |d, m, l| {
            d.write_positions(m, l, &q, mask.as_deref(), now)
        })
    }

    /// Torque on (every servo not blocked) or off (all) by one sync write, from `now` (s).
    fn torque_all(&mut self, py: Python<'_>, on: bool, now: f64) -> PyResult<()> {
        self.drive(py, |d, m, l| d.torque_all(m, l, on, now))
    }

    /// The governor's output `targets` (its `q` (n,) rad, `write_mask` (n,) bool or None,
    /// `torque_on`), from `now` (s): `torque_on` False switches torque off (once) and writes
    /// nothing; else `write_positions(q, write_mask)`, then torque on if it was off.
    fn apply(&mut self, py: Python<'_>, now: f64, targets: &Bound<'_, PyAny>) -> PyResult<()> {
        let (q, mask, on) = governed(targets)?;
        self.drive(py, |d, m, l| d.apply(m, l, &q, mask.as_deref(), on, now))
    }

    /// Sync read every servo from `now` (s): the state in joint units, faults in `events`.
    fn read_joints(&mut self, py: Python<'_>, now: f64) -> PyResult<ServoState> {
        let r = self.drive(py, |d, m, l| d.read(m, l, now))?;
        self.state(py, &r)
    }

    /// The executer backend's whole step, one call: `apply(now, targets)` then
    /// `read_joints(now)`.
    fn step(
        &mut self,
        py: Python<'_>,
        now: f64,
        targets: &Bound<'_, PyAny>,
    ) -> PyResult<ServoState> {
        let (q, mask, on) = governed(targets)?;
        let r = self.drive(py, |d, m, l| {
            d.apply(m, l, &q, mask.as_deref(), on, now)?;
            d.read(m, l, now)
        })?;
        self.state(py, &r)
    }

    /// Torque is on (as last switched by `torque_all`, `apply` or `step`).
    #[getter]
    fn torque_on(&self) -> bool {
        lock(&self.core).drive.as_ref().is_some_and(|d| d.torque)
    }

    /// State reads in joint units (`read_joints`, `step`).
    #[getter]
    fn cycles(&self) -> u64 {
        self.drive_counter(|d| d.cycles)
    }

    /// Those of `cycles` whose traffic took longer than one bus cycle.
    #[getter]
    fn overruns(&self) -> u64 {
        self.drive_counter(|d| d.overruns)
    }

    /// Goal angles refused because they were not finite.
    #[getter]
    fn refused_goals(&self) -> u64 {
        self.drive_counter(|d| d.refused)
    }

    /// (n,) int64 latched Hardware Error Status per servo (-1: alert seen, bits unreadable).
    /// Read-only; the same array until an error is latched or cleared.
    fn hardware_errors<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let c = lock(&self.core);
        hw_errors(py, &mut self.hw_out, &c.master)
    }

    /// Run the servo line on its own thread in real time: a cycle every `period_s` (default
    /// `cycle_s`) from now, at line time `t0` + k `period_s` (`t0`: the caller's clock now),
    /// each writing the targets `post`ed since the previous cycle, once (unless older than
    /// `watchdog_s`: then the servos keep their goals), and reading the state `latest`
    /// hands out. Only over the native `SimLink` with no Python hooks (fault injection runs in
    /// Python: such a line is stepped by its caller). Goals written by the other methods
    /// take the place of the posted ones until the next `post`.
    #[pyo3(signature = (t0, watchdog_s, period_s = None))]
    fn start_line(
        &mut self,
        py: Python<'_>,
        t0: f64,
        watchdog_s: f64,
        period_s: Option<f64>,
    ) -> PyResult<()> {
        if self.line.is_some() {
            return Err(PyValueError::new_err("the servo line is already running"));
        }
        let period = period_s.unwrap_or_else(|| lock(&self.core).master.cycle_s);
        for (what, v) in [("period_s", period), ("watchdog_s", watchdog_s)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PyValueError::new_err(format!(
                    "{what} must be a positive number, got {v}"
                )));
            }
        }
        if !t0.is_finite() {
            return Err(PyValueError::new_err(format!(
                "t0 must be finite, got {t0}"
            )));
        }
        let sim = self.sim.as_ref().ok_or_else(|| {
            PyValueError::new_err(
                "only a line over the native SimLink runs on its own thread; \
                 a link written in Python is stepped by its caller",
            )
        })?;
        let l = sim.bind(py).try_borrow()?;
        let servos = l.core.bind(py).try_borrow()?;
        if l.impair.is_some() || servos.hooked {
            return Err(PyValueError::new_err(
                "the line has Python hooks (fault injection): it is stepped by its caller",
            ));
        }
        if lock(&self.core).drive.is_none() {
            return Err(no_joints());
        }
        let (core, link, bus) = (self.core.clone(), l.inner.clone(), servos.inner.clone());
        let thread = LineThread::spawn(period, t0, move |t, _| {
            line_cycle(&core, &link, &bus, t, watchdog_s)
        })
        .map_err(|e| LineStopped::new_err(format!("the servo line's thread: {e}")))?;
        self.pace = Some(thread.pace.clone());
        self.line = Some(thread);
        Ok(())
    }

    /// Stop the line's thread and wait for it (a period and a cycle at most); raises
    /// `LineStopped` if it had ended with an error. Nothing to do when none runs.
    fn stop_line(&mut self, py: Python<'_>) -> PyResult<()> {
        match self.line.take() {
            None => Ok(()),
            Some(mut l) => py.detach(move || l.stop()).map_err(LineStopped::new_err),
        }
    }

    /// The line's thread is running.
    #[getter]
    fn line_running(&mut self) -> bool {
        self.line_alive().is_ok() && self.line.is_some()
    }

    /// (line cycles run, deadlines skipped by late cycles, posts dropped as older than the
    /// watchdog, fault events dropped unread) of the thread last started.
    fn line_stats(&self) -> (u64, u64, u64, u64) {
        let (cycles, skipped) = self.pace.as_ref().map_or((0, 0), |p| {
            (
                p.cycles.load(Ordering::Relaxed),
                p.skipped.load(Ordering::Relaxed),
            )
        });
        let c = lock(&self.core);
        (cycles, skipped, c.stale, c.lost_events)
    }

    /// Hand the governor's output `targets` (as `apply` takes them) to the line's thread,
    /// posted at `now` (s); checked here, written at the line's next cycle. Raises
    /// `LineStopped` if the thread has ended.
    fn post(&mut self, now: f64, targets: &Bound<'_, PyAny>) -> PyResult<()> {
        self.line_alive()?;
        if self.line.is_none() {
            return Err(LineStopped::new_err("the servo line is not running"));
        }
        let (q, mask, torque_on) = governed(targets)?;
        let mut c = lock(&self.core);
        let Core { master, drive, .. } = &mut *c;
        let d = drive.as_ref().ok_or_else(no_joints)?;
        d.check::<PyErr>(master, &q, mask.as_deref())
            .map_err(master_err)?;
        c.posted = Some(Posted {
            t: now,
            q,
            mask,
            torque_on,
        });
        Ok(())
    }

    /// The state the line's thread read last, with every fault it detected since the
    /// previous call, or None if it has run no cycle since. Raises `LineStopped` if the
    /// thread has ended (with why).
    fn latest(&mut self, py: Python<'_>) -> PyResult<Option<ServoState>> {
        self.line_alive()?;
        if self.line.is_none() {
            return Err(LineStopped::new_err("the servo line is not running"));
        }
        let r = {
            let mut c = lock(&self.core);
            match c.latest.take() {
                None => return Ok(None),
                Some(mut r) => {
                    r.events = std::mem::take(&mut c.events);
                    r
                }
            }
        };
        self.state(py, &r).map(Some)
    }

    /// Per servo: (servo id, responding, hardware error, temperature °C or None, writes
    /// blocked, ok reads, fault counts by `Detected` value, last event or None).
    fn health_rows<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        // copied out first: `make_event` is Python and must not run under the lock
        let m = lock(&self.core).master.clone();
        let out = PyList::empty(py);
        for i in 0..m.ids.len() {
            let faults = PyDict::new(py);
            for k in Detected::ALL {
                faults.set_item(k.value(), m.faults[i][k as usize])?;
            }
            let last = match &m.last[i] {
                Some(e) => Some(self.event(py, e)?),
                None => None,
            };
            out.append((
                m.ids[i],
                m.responding[i],
                m.hw[i],
                m.temperature[i],
                m.blocked[i],
                m.reads - m.missed[i],
                faults,
                last,
            ))?;
        }
        Ok(out)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<SimLink>()?;
    m.add_class::<BusMaster>()?;
    m.add_class::<CycleReport>()?;
    m.add_class::<ServoState>()?;
    m.add("LineStopped", m.py().get_type::<LineStopped>())?;
    Ok(())
}
