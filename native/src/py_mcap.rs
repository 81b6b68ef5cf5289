//! The Python face of the MCAP scan (`eica_async/record/_mcap_scan.py` is its seam). A file
//! it cannot read is `McapScanError` (a `ValueError`); what `decompress` raises comes back
//! as it was raised. Never a panic.

use std::collections::HashMap;

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::pybacked::PyBackedBytes;
use pyo3::types::{PyBytes, PyList, PyString, PyTuple};

use crate::mcap::{self, Failure};

create_exception!(
    _native,
    McapScanError,
    PyValueError,
    "What is wrong with an MCAP file (the caller adds its name)."
);

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("McapScanError", m.py().get_type::<McapScanError>())?;
    m.add_function(wrap_pyfunction!(mcap_scan, m)?)?;
    Ok(())
}

/// The data section of `data` (a whole MCAP file), every CRC checked:
/// `(records, entries)`, `records` the header, channel and metadata records as
/// `(opcode, body)` in file order, `entries` the messages on channels of `encoding` as
/// `(topic, log_time, sequence, payload)` in (log time, sequence) order.
/// `decompress(compression, data, uncompressed_size) -> bytes` unpacks a compressed chunk.
#[pyfunction]
#[pyo3(signature = (data, decompress, encoding))]
fn mcap_scan<'py>(
    py: Python<'py>,
    data: &[u8],
    decompress: &Bound<'py, PyAny>,
    encoding: &str,
) -> PyResult<(Bound<'py, PyList>, Bound<'py, PyList>)> {
    let found = mcap::scan(data, |compression, packed, size| {
        decompress
            .call1((compression, PyBytes::new(py, packed), size))?
            .extract::<PyBackedBytes>()
            .map_err(PyErr::from)
    })
    .map_err(|e| match e {
        Failure::Scan(what) => McapScanError::new_err(what),
        Failure::Decompress(err) => err,
    })?;
    let records = PyList::empty(py);
    for (opcode, span) in &found.records {
        records.append((*opcode, PyBytes::new(py, found.bytes(data, *span))))?;
    }
    let ordered = found.in_order(encoding).map_err(McapScanError::new_err)?;
    // one string per channel, shared by its entries
    let mut topics: HashMap<u16, Bound<'py, PyString>> = HashMap::new();
    let mut entries = Vec::with_capacity(ordered.len());
    for (channel, m) in ordered {
        let topic = topics
            .entry(channel.id)
            .or_insert_with(|| PyString::new(py, &channel.topic))
            .clone();
        let payload = PyBytes::new(py, found.bytes(data, m.data));
        entries.push(PyTuple::new(
            py,
            [
                topic.into_any(),
                m.log_time.into_pyobject(py)?.into_any(),
                m.sequence.into_pyobject(py)?.into_any(),
                payload.into_any(),
            ],
        )?);
    }
    Ok((records, PyList::new(py, entries)?))
}
