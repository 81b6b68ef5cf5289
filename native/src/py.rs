//! The Python face of the core: `eica_async._native`. Every function checks its inputs and
//! returns a Python exception (never a panic) for what it cannot take.

use pyo3::prelude::*;

use crate::crc16;

/// CRC-16 of Dynamixel Protocol 2.0 (CRC-16/UMTS) of `data`, continued from `init` when
/// given (`crc16(b, crc16(a)) == crc16(a + b)`).
#[pyfunction]
#[pyo3(name = "crc16", signature = (data, init = None, /))]
fn crc16_of(data: &[u8], init: Option<u16>) -> u16 {
    match init {
        Some(value) => crc16::continue_from(value, data),
        None => crc16::checksum(data),
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(crc16_of, m)?)?;
    crate::py_bus::register(m)?;
    crate::py_master::register(m)?;
    crate::py_kinematics::register(m)?;
    crate::py_gaze::register(m)?;
    crate::py_safety::register(m)?;
    crate::py_mcap::register(m)?;
    crate::py_codec::register(m)?;
    crate::py_agenda::register(m)?;
    Ok(())
}
