//! The Python face of the servo bus (`actors/robovie/protocol.py`, `servo.py`, `bus.py` are
//! thin seams over it). Errors come back as Python exceptions, never as panics.

use pyo3::create_exception;
use pyo3::exceptions::{PyIndexError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyList, PyTuple};

use std::sync::{Arc, Mutex, MutexGuard};

use crate::dynamixel::bus::Bus;
use crate::dynamixel::paced::{lock, Shared};
use crate::dynamixel::protocol::{
    self as p, ErrorKind, Item, PacketError as RustPacketError, StreamParser,
};
use crate::dynamixel::servo::ServoSpec;
use crate::dynamixel::table::TABLE_SIZE;

create_exception!(
    _native,
    PacketError,
    PyValueError,
    "Bytes that are not a valid Protocol 2.0 packet; args: (kind, message, servo_id), kind one of 'crc', 'framing', 'invalid'."
);

fn kind_name(k: ErrorKind) -> &'static str {
    match k {
        ErrorKind::Crc => "crc",
        ErrorKind::Framing => "framing",
        ErrorKind::Invalid => "invalid",
    }
}

pub(crate) fn packet_error(e: RustPacketError) -> PyErr {
    PacketError::new_err((kind_name(e.kind), e.message, e.servo_id))
}

/// `value` if it is a positive finite number, else a ValueError naming `what`.
fn positive(value: f64, what: &str) -> PyResult<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(PyValueError::new_err(format!(
            "{what} must be a positive number, got {value}"
        )))
    }
}

fn byte(value: i64, what: &str) -> PyResult<u8> {
    u8::try_from(value).map_err(|_| PyValueError::new_err(format!("{what} {value} out of range")))
}

/// An instruction packet (stuffed, with its CRC). Raises PacketError('invalid', ...) for an
/// ID outside 0..=254 or a packet longer than 1024 bytes.
#[pyfunction]
fn encode_packet<'py>(
    py: Python<'py>,
    servo_id: i64,
    instruction: i64,
    params: &[u8],
) -> PyResult<Bound<'py, PyBytes>> {
    let sid = u8::try_from(servo_id)
        .ok()
        .filter(|&s| s <= p::BROADCAST_ID)
        .ok_or_else(|| {
            PacketError::new_err((
                "invalid",
                format!("servo id {servo_id} out of range"),
                py.None(),
            ))
        })?;
    let pkt = p::encode(sid, byte(instruction, "instruction")?, params).map_err(packet_error)?;
    Ok(PyBytes::new(py, &pkt))
}

/// A status packet from `servo_id` with ERROR byte `error`.
#[pyfunction]
fn encode_status_packet<'py>(
    py: Python<'py>,
    servo_id: i64,
    error: i64,
    params: &[u8],
) -> PyResult<Bound<'py, PyBytes>> {
    let pkt = p::encode_status(
        byte(servo_id, "servo id")?,
        byte(error, "error byte")?,
        params,
    )
    .map_err(packet_error)?;
    Ok(PyBytes::new(py, &pkt))
}

/// Decode exactly one whole packet: (servo_id, instruction, params, error). Raises
/// PacketError('crc' | 'framing', message, servo_id).
#[pyfunction]
fn decode_packet<'py>(
    py: Python<'py>,
    packet: &[u8],
) -> PyResult<(u8, u8, Bound<'py, PyBytes>, u8)> {
    let pkt = p::decode(packet).map_err(packet_error)?;
    Ok((
        pkt.servo_id,
        pkt.instruction,
        PyBytes::new(py, &pkt.params),
        pkt.error,
    ))
}

/// Byte stuffing of an INST+PARAM region.
#[pyfunction]
fn stuff<'py>(py: Python<'py>, region: &[u8]) -> Bound<'py, PyBytes> {
    PyBytes::new(py, &p::stuff(region))
}

/// The inverse of `stuff`; PacketError('framing', ...) for a lone FF FF FD.
#[pyfunction]
fn unstuff<'py>(py: Python<'py>, region: &[u8]) -> PyResult<Bound<'py, PyBytes>> {
    Ok(PyBytes::new(py, &p::unstuff(region).map_err(packet_error)?))
}

fn items<'py>(py: Python<'py>, items: Vec<Item>) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for item in items {
        match item {
            Ok(pkt) => out.append((
                pkt.servo_id,
                pkt.instruction,
                PyBytes::new(py, &pkt.params),
                pkt.error,
            ))?,
            Err(e) => out.append((kind_name(e.kind), e.message, e.servo_id))?,
        }
    }
    Ok(out)
}

/// A sync read's window sorted out per servo: (outcomes, details, data), see
/// native/src/dynamixel/master.rs (`length` data bytes per servo of `ids`).
#[pyfunction]
fn sort_status_block<'py>(
    py: Python<'py>,
    rx: &[u8],
    ids: &[u8],
    length: usize,
) -> PyResult<(
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
)> {
    if length > p::MAX_LENGTH {
        return Err(PyValueError::new_err(format!(
            "length {length} is longer than a packet"
        )));
    }
    let (o, d, data) = crate::dynamixel::master::sort_status_block(rx, ids, length);
    Ok((
        PyBytes::new(py, &o),
        PyBytes::new(py, &d),
        PyBytes::new(py, &data),
    ))
}

/// The resynchronising stream parser. `feed`/`flush` return, in stream order, packets as
/// (servo_id, instruction, params, error) and errors as (kind, message, servo_id).
#[pyclass(module = "eica_async._native")]
struct PacketParser {
    inner: StreamParser,
}

#[pymethods]
impl PacketParser {
    #[new]
    fn new() -> Self {
        PacketParser {
            inner: StreamParser::new(),
        }
    }

    fn feed<'py>(&mut self, py: Python<'py>, data: &[u8]) -> PyResult<Bound<'py, PyList>> {
        items(py, self.inner.feed(data))
    }

    fn flush<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        items(py, self.inner.flush())
    }

    #[getter]
    fn pending(&self) -> usize {
        self.inner.pending()
    }
    /// (garbage bytes, CRC errors, framing errors) since the start.
    fn counts(&self) -> (u64, u64, u64) {
        let p = &self.inner;
        (p.garbage_bytes, p.crc_errors, p.framing_errors)
    }
}

/// Simulated X-series servos on one bus (see native/src/dynamixel/bus.rs).
#[pyclass(module = "eica_async._native")]
pub struct ServoBus {
    /// Shared with the servo line's thread while it runs (`BusMaster.start_line`).
    pub(crate) inner: Shared<Bus>,
    /// True: a `SimLink` hands this bus's packets to the Python bus object's `receive`
    /// (fault injection, or a tap) instead of to the native servos directly.
    #[pyo3(get, set)]
    pub(crate) hooked: bool,
}

type Spec = (u8, u16, f64, i64, i64, i64, i64, u8);

impl ServoBus {
    pub(crate) fn bus(&self) -> MutexGuard<'_, Bus> {
        lock(&self.inner)
    }

    fn index(bus: &Bus, i: usize) -> PyResult<usize> {
        if i < bus.servos.len() {
            Ok(i)
        } else {
            Err(PyIndexError::new_err(format!(
                "servo index {i} out of range"
            )))
        }
    }

    fn span(address: usize, length: usize) -> PyResult<std::ops::Range<usize>> {
        if address + length > TABLE_SIZE {
            return Err(PyValueError::new_err(format!(
                "{address}+{length} is outside the {TABLE_SIZE}-byte table"
            )));
        }
        Ok(address..address + length)
    }
}

#[pymethods]
impl ServoBus {
    /// `specs`: per servo (id, model number, lag tau s, Velocity Limit, min raw, max raw,
    /// initial raw, Return Delay Time); `cycle_s`: the bus step, s.
    #[new]
    fn new(specs: Vec<Spec>, cycle_s: f64) -> PyResult<Self> {
        positive(cycle_s, "cycle_s")?;
        let mut out = Vec::with_capacity(specs.len());
        for s in specs {
            // `Spec`'s order is the argument's (above)
            positive(s.2, &format!("servo {}: tau", s.0))?;
            out.push(ServoSpec {
                servo_id: s.0,
                model_number: s.1,
                tau_s: s.2,
                velocity_limit: s.3,
                min_raw: s.4,
                max_raw: s.5,
                initial_raw: s.6,
                return_delay: s.7,
            });
        }
        Ok(ServoBus {
            inner: Arc::new(Mutex::new(Bus::new(&out, cycle_s))),
            hooked: false,
        })
    }

    fn __len__(&self) -> usize {
        self.bus().servos.len()
    }

    /// Each servo's ID register, in bank order.
    fn ids(&self) -> Vec<u8> {
        self.bus().servos.iter().map(|s| s.id()).collect()
    }

    /// When the next bus step is due, s.
    #[getter]
    fn next_step_t(&self) -> f64 {
        self.bus().next_step_t
    }

    /// (bus steps run, packets received, of them bad) since the start.
    fn counts(&self) -> (u64, u64, u64) {
        let b = self.bus();
        (b.steps, b.packets_in, b.bad_packets_in)
    }

    /// Run every bus step due at or before `t` (s).
    fn advance_to(&mut self, t: f64) {
        self.bus().advance_to(t);
    }

    /// `n` steps of `dt` s outside the bus clock (the Realtime Tick is left alone).
    #[pyo3(signature = (dt, n = 1))]
    fn step_by(&mut self, dt: f64, n: u64) -> PyResult<()> {
        self.bus().step_by(positive(dt, "dt")?, n);
        Ok(())
    }

    /// The bus step, s.
    #[getter]
    fn get_cycle_s(&self) -> f64 {
        self.bus().cycle_s
    }

    #[setter]
    fn set_cycle_s(&mut self, cycle_s: f64) -> PyResult<()> {
        self.bus().cycle_s = positive(cycle_s, "cycle_s")?;
        Ok(())
    }

    /// One bus step; its time (s).
    fn step_once(&mut self) -> f64 {
        self.bus().step_once()
    }

    /// Bytes that reached the servos from `t_first` to `t` (s); the status packets to send:
    /// (start s, bytes, servo id, packets), `packets` > 1 for equal-sized answers of
    /// consecutive servos merged (when `merge`).
    #[pyo3(signature = (data, t, t_first = None, merge = true))]
    fn receive<'py>(
        &mut self,
        py: Python<'py>,
        data: &[u8],
        t: f64,
        t_first: Option<f64>,
        merge: bool,
    ) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for r in self.bus().receive(data, t, t_first, merge) {
            out.append(PyTuple::new(
                py,
                [
                    r.start.into_pyobject(py)?.into_any(),
                    PyBytes::new(py, &r.data).into_any(),
                    r.servo_id.into_pyobject(py)?.into_any(),
                    r.packets.into_pyobject(py)?.into_any(),
                ],
            )?)?;
        }
        Ok(out)
    }

    /// Raw control-table bytes of servo `i` (no access checks; Indirect Data as stored).
    fn peek<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        address: usize,
        length: usize,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let bus = self.bus();
        let i = Self::index(&bus, i)?;
        Ok(PyBytes::new(
            py,
            &bus.servos[i].table[Self::span(address, length)?],
        ))
    }

    /// Raw write into servo `i`'s table, bypassing every check (tests, fault set-up).
    fn poke(&mut self, i: usize, address: usize, data: &[u8]) -> PyResult<()> {
        let mut bus = self.bus();
        let i = Self::index(&bus, i)?;
        let span = Self::span(address, data.len())?;
        bus.servos[i].table[span].copy_from_slice(data);
        Ok(())
    }

    /// A read as the firmware does it: (0, the bytes), or (status error number, b"").
    fn read<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        address: u16,
        length: u16,
    ) -> PyResult<(u8, Bound<'py, PyBytes>)> {
        let bus = self.bus();
        let i = Self::index(&bus, i)?;
        Ok(match bus.servos[i].read(address, length) {
            Ok(d) => (0, PyBytes::new(py, &d)),
            Err(e) => (e, PyBytes::new(py, b"")),
        })
    }

    /// A write as the firmware does it: 0, or the status error number (nothing written).
    fn write(&mut self, i: usize, address: u16, data: &[u8]) -> PyResult<u8> {
        let mut bus = self.bus();
        let i = Self::index(&bus, i)?;
        Ok(bus.servos[i].write(address, data))
    }

    fn raise_hw_error(&mut self, i: usize, bits: u8) -> PyResult<()> {
        let mut bus = self.bus();
        let i = Self::index(&bus, i)?;
        bus.servos[i].raise_hw_error(bits);
        Ok(())
    }

    fn hw_error(&self, i: usize) -> PyResult<u8> {
        let bus = self.bus();
        Ok(bus.servos[Self::index(&bus, i)?].hw_error())
    }

    #[getter]
    fn any_hw_error(&self) -> bool {
        self.bus().servos.iter().any(|s| s.hw_error() != 0)
    }

    fn reboot(&mut self, i: usize) -> PyResult<()> {
        let mut bus = self.bus();
        let i = Self::index(&bus, i)?;
        bus.servos[i].reboot();
        Ok(())
    }

    /// The motors' exact positions (counts, float; Present Position holds them rounded).
    fn motor_positions(&self) -> Vec<f64> {
        self.bus().servos.iter().map(|s| s.pos).collect()
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(encode_packet, m)?)?;
    m.add_function(wrap_pyfunction!(encode_status_packet, m)?)?;
    m.add_function(wrap_pyfunction!(decode_packet, m)?)?;
    m.add_function(wrap_pyfunction!(stuff, m)?)?;
    m.add_function(wrap_pyfunction!(unstuff, m)?)?;
    m.add_function(wrap_pyfunction!(sort_status_block, m)?)?;
    m.add_class::<PacketParser>()?;
    m.add_class::<ServoBus>()?;
    m.add("PacketError", m.py().get_type::<PacketError>())?;
    m.add("TABLE_SIZE", TABLE_SIZE)?;
    Ok(())
}
