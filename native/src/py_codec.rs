//! The codec's ndarray ext hook (`eica_async/_core/codec.py` hands it to msgspec's
//! decoder): `NdarrayExt(code, max_bytes, error, header, dtype_of)`, called as
//! `hook(code, data) -> ndarray`. A payload as the encoder writes it is read here and its
//! array made on memory of its own (writable, as before): by rust-numpy for the native
//! plain dtypes (the very dtype objects numpy names them by), by one call of
//! `numpy.ndarray` on a bytearray for the others; any other payload goes the general way,
//! `numpy.frombuffer(...).reshape(...)` on what `header` (msgspec) reads, so numpy and
//! msgspec say what is wrong with it. Errors
//! are `error` (`CodecError`): "bad ndarray ext: ..." for what numpy or msgspec raise, as
//! the Python hook had them. Never a panic.

use std::collections::HashMap;
use std::sync::Mutex;

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{Element, PyArray};
use pyo3::buffer::PyBuffer;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyByteArray, PyTuple};

use crate::codec::{array_bytes, ndarray_header};

/// Dtype names kept (they come from payloads: the memo stays small).
const MEMO: usize = 64;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NdarrayExt>()?;
    Ok(())
}

struct Dtype {
    descr: Py<PyAny>,
    /// the item size when an array of it is made by shape alone (0: it goes the general way,
    /// as a subarray dtype, whose shape `frombuffer` adds to the array's, or a 0-byte item)
    itemsize: usize,
    kind: Kind,
}

type Test = fn(Python<'_>, &Bound<'_, PyAny>) -> bool;

/// A dtype that is the very object numpy has for a Rust type (native byte order).
#[derive(Clone, Copy)]
enum Kind {
    F64,
    F32,
    I64,
    I32,
    I16,
    I8,
    U64,
    U32,
    U16,
    U8,
    Bool,
    Other,
}

impl Kind {
    fn of(py: Python<'_>, descr: &Bound<'_, PyAny>) -> Self {
        fn is<T: Element>(py: Python<'_>, descr: &Bound<'_, PyAny>) -> bool {
            descr.is(numpy::dtype::<T>(py))
        }
        let kinds: [(Test, Kind); 11] = [
            (is::<f64>, Kind::F64),
            (is::<f32>, Kind::F32),
            (is::<i64>, Kind::I64),
            (is::<i32>, Kind::I32),
            (is::<i16>, Kind::I16),
            (is::<i8>, Kind::I8),
            (is::<u64>, Kind::U64),
            (is::<u32>, Kind::U32),
            (is::<u16>, Kind::U16),
            (is::<u8>, Kind::U8),
            (is::<bool>, Kind::Bool),
        ];
        kinds
            .iter()
            .find(|(test, _)| test(py, descr))
            .map_or(Kind::Other, |(_, k)| *k)
    }
}

#[pyclass(name = "NdarrayExt", module = "eica_async._native", frozen)]
pub struct NdarrayExt {
    code: i64,
    max_bytes: usize,
    error: Py<PyAny>,
    header: Py<PyAny>,
    dtype_of: Py<PyAny>,
    memo: Mutex<HashMap<String, Dtype>>,
    numpy: PyOnceLock<(Py<PyAny>, Py<PyAny>)>,
}

#[pymethods]
impl NdarrayExt {
    #[new]
    #[pyo3(signature = (code, max_bytes, error, header, dtype_of))]
    fn new(
        code: i64,
        max_bytes: usize,
        error: Py<PyAny>,
        header: Py<PyAny>,
        dtype_of: Py<PyAny>,
    ) -> Self {
        Self {
            code,
            max_bytes,
            error,
            header,
            dtype_of,
            memo: Mutex::new(HashMap::new()),
            numpy: PyOnceLock::new(),
        }
    }

    fn __call__<'py>(
        &self,
        py: Python<'py>,
        code: i64,
        data: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if code != self.code {
            return Err(self.error(py, format!("unknown ext type {code}")));
        }
        let raw = PyBuffer::<u8>::get(data)?.to_vec(py)?;
        if raw.len() > self.max_bytes {
            return Err(self.error(
                py,
                format!("an array of {} bytes > {}", raw.len(), self.max_bytes),
            ));
        }
        self.array(py, data, &raw)
            .map_err(|e| self.explained(py, e))
    }
}

impl NdarrayExt {
    fn array<'py>(
        &self,
        py: Python<'py>,
        data: &Bound<'py, PyAny>,
        raw: &[u8],
    ) -> PyResult<Bound<'py, PyAny>> {
        let (ndarray, frombuffer) = self.numpy(py)?;
        let Some(h) = ndarray_header(raw) else {
            let header = self.header.bind(py).call1((data,))?;
            let (name, shape, buf): (String, Bound<'py, PyAny>, Bound<'py, PyAny>) =
                header.extract()?;
            let (descr, _, _) = self.dtype(py, &name)?;
            return frombuffer
                .bind(py)
                .call1((buf, descr))?
                .call_method1("reshape", (shape,));
        };
        let (descr, itemsize, kind) = self.dtype(py, h.dtype)?;
        if itemsize > 0 && array_bytes(&h.shape, itemsize) == Some(h.data.len()) {
            if let Some(a) = typed(py, kind, &h.shape, h.data)? {
                return Ok(a);
            }
            let shape = PyTuple::new(py, &h.shape)?;
            let buf = PyByteArray::new(py, h.data);
            return ndarray.bind(py).call1((shape, descr, buf));
        }
        let shape = PyTuple::new(py, &h.shape)?;
        let buf = PyByteArray::new(py, h.data);
        // numpy says what is wrong (a size that is no multiple of the item's, a shape of
        // other size) or what a -1 dimension is
        frombuffer
            .bind(py)
            .call1((buf, descr))?
            .call_method1("reshape", (shape,))
    }

    fn numpy<'a>(&'a self, py: Python<'_>) -> PyResult<&'a (Py<PyAny>, Py<PyAny>)> {
        // numpy is imported with the first array: a node that meets none never loads it
        self.numpy.get_or_try_init(py, || {
            let numpy = py.import("numpy")?;
            Ok::<_, PyErr>((
                numpy.getattr("ndarray")?.unbind(),
                numpy.getattr("frombuffer")?.unbind(),
            ))
        })
    }

    /// The checked dtype of `name` (`dtype_of` asked once per name) and its item size.
    fn dtype<'py>(
        &self,
        py: Python<'py>,
        name: &str,
    ) -> PyResult<(Bound<'py, PyAny>, usize, Kind)> {
        if let Some(d) = self.lock().get(name) {
            return Ok((d.descr.bind(py).clone(), d.itemsize, d.kind));
        }
        // asked without the lock held: the call runs Python, which may switch threads
        let descr = self.dtype_of.bind(py).call1((name,))?;
        let plain = descr.getattr("ndim")?.extract::<usize>()? == 0;
        let itemsize = if plain {
            descr.getattr("itemsize")?.extract::<usize>()?
        } else {
            0
        };
        let kind = if plain {
            Kind::of(py, &descr)
        } else {
            Kind::Other
        };
        let mut memo = self.lock();
        if memo.len() < MEMO {
            memo.insert(
                name.to_owned(),
                Dtype {
                    descr: descr.clone().unbind(),
                    itemsize,
                    kind,
                },
            );
        }
        Ok((descr, itemsize, kind))
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Dtype>> {
        // a panic never happens while it is held; a poisoned memo is still a valid map
        self.memo.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn error(&self, py: Python<'_>, what: String) -> PyErr {
        match self.error.bind(py).call1((what,)) {
            Ok(value) => PyErr::from_value(value),
            Err(e) => e,
        }
    }

    /// `error` as it is, anything else as "bad ndarray ext: ..." caused by it.
    fn explained(&self, py: Python<'_>, e: PyErr) -> PyErr {
        if e.is_instance(py, self.error.bind(py)) {
            return e;
        }
        let what = match e.value(py).str() {
            Ok(s) => s.to_string(),
            Err(_) => String::from("<unprintable>"),
        };
        let out = self.error(py, format!("bad ndarray ext: {what}"));
        out.set_cause(py, Some(e));
        out
    }
}

/// The array of `kind` made by rust-numpy from `data` (its size checked against `shape`);
/// `None` for a dtype it has no Rust type for, and for bools other than 0 and 1 (numpy keeps
/// those bytes as they are).
fn typed<'py>(
    py: Python<'py>,
    kind: Kind,
    shape: &[i64],
    data: &[u8],
) -> PyResult<Option<Bound<'py, PyAny>>> {
    let dims: Vec<usize> = shape
        .iter()
        .map(|&d| usize::try_from(d).unwrap_or(0))
        .collect();
    Ok(Some(match kind {
        Kind::F64 => of(py, &dims, data, f64::from_ne_bytes)?,
        Kind::F32 => of(py, &dims, data, f32::from_ne_bytes)?,
        Kind::I64 => of(py, &dims, data, i64::from_ne_bytes)?,
        Kind::I32 => of(py, &dims, data, i32::from_ne_bytes)?,
        Kind::I16 => of(py, &dims, data, i16::from_ne_bytes)?,
        Kind::I8 => of(py, &dims, data, i8::from_ne_bytes)?,
        Kind::U64 => of(py, &dims, data, u64::from_ne_bytes)?,
        Kind::U32 => of(py, &dims, data, u32::from_ne_bytes)?,
        Kind::U16 => of(py, &dims, data, u16::from_ne_bytes)?,
        Kind::U8 => of(py, &dims, data, u8::from_ne_bytes)?,
        Kind::Bool if data.iter().all(|&b| b <= 1) => of(py, &dims, data, |[b]: [u8; 1]| b == 1)?,
        Kind::Bool | Kind::Other => return Ok(None),
    }))
}

fn of<'py, T: Element, const N: usize>(
    py: Python<'py>,
    dims: &[usize],
    data: &[u8],
    from: fn([u8; N]) -> T,
) -> PyResult<Bound<'py, PyAny>> {
    let items = data
        .chunks_exact(N)
        .map(|c| {
            let mut b = [0u8; N];
            b.copy_from_slice(c);
            from(b)
        })
        .collect();
    let array = ArrayD::from_shape_vec(IxDyn(dims), items)
        .map_err(|e| PyValueError::new_err(format!("ndarray: {e}")))?;
    Ok(PyArray::from_owned_array(py, array).into_any())
}
