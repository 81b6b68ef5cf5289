//! The gaze controller's kernels in `eica_async._native`: Human-Head's marker fit and its
//! step around it, Gaze-Map's Algorithm 4 step and the gaze focus, Speaking's spectral
//! voice-activity detector.
//! The Python seams (`actors/gaze/headtracker.py`) check shapes and raise the gaze core's
//! own errors; what reaches here is checked again and refused with a `ValueError`, never a
//! panic.

use nalgebra::{Matrix3, Vector3};
use numpy::ndarray::{Array1, Array2, ArrayView2};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::gazemap::{FocusParams, MapParams};
use crate::head::{self, FitParams, HeadModel};
use crate::humanhead::{MarkerSums, SmoothParams, Step};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<HeadStream>()?;
    m.add_class::<PyGazeMap>()?;
    m.add_function(wrap_pyfunction!(gaze_focus, m)?)?;
    m.add_class::<PySpectralVad>()?;
    m.add_function(wrap_pyfunction!(polar_rotation, m)?)?;
    m.add_class::<PyGazeInference>()?;
    m.add_class::<FocusSettings>()?;
    m.add_function(wrap_pyfunction!(index_tips, m)?)?;
    m.add_function(wrap_pyfunction!(arc_focus, m)?)?;
    m.add_function(wrap_pyfunction!(pointed_part, m)?)?;
    m.add_function(wrap_pyfunction!(attended_focus, m)?)?;
    m.add_function(wrap_pyfunction!(attention_focus, m)?)?;
    m.add_class::<PyScenePoints>()?;
    Ok(())
}

fn points(a: &ArrayView2<'_, f64>, what: &str) -> PyResult<Vec<Vector3<f64>>> {
    if a.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "{what}: expected shape (N, 3), got {:?}",
            a.shape()
        )));
    }
    Ok(a.rows()
        .into_iter()
        .map(|r| Vector3::new(r[0], r[1], r[2]))
        .collect())
}

fn matrix3<'py>(py: Python<'py>, m: &Matrix3<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((3, 3), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// The pose of one fit: (position (3,), rotation (3, 3), cross-covariance (3, 3)).
type PoseArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
);

/// The proper rotation (3, 3) nearest the cross-covariance `cross` (3, 3) = sum p_i q_i^T
/// (Kabsch: R minimising sum |R p_i - q_i|^2); all NaN when `cross` is not finite.
#[pyfunction]
fn polar_rotation<'py>(
    py: Python<'py>,
    cross: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let c = cross.as_array();
    if c.shape() != [3, 3] {
        return Err(PyValueError::new_err(format!(
            "cross: expected shape (3, 3), got {:?}",
            c.shape()
        )));
    }
    let m = Matrix3::from_fn(|i, j| c[(i, j)]);
    Ok(matrix3(py, &head::polar_rotation(&m)))
}

// --- Human-Head's step (native/src/humanhead.rs) ---------------------------------------

/// A block of sound samples: float32 or float64, widened to f64 exactly.
#[derive(FromPyObject)]
enum Samples<'py> {
    F32(Bound<'py, PyArray1<f32>>),
    F64(Bound<'py, PyArray1<f64>>),
}

/// One frame's marker coordinates: float32 (as the player and recordings carry them) or
/// float64.
#[derive(FromPyObject)]
enum Coords<'py> {
    F32(Bound<'py, PyArray2<f32>>),
    F64(Bound<'py, PyArray2<f64>>),
}

/// A marker frame's arrays (`MarkerFrame.positions`, `.valid`): a TypeError naming the
/// frame for arrays of another kind.
fn frame_arrays<'py>(
    frame: &Bound<'py, PyAny>,
    k: usize,
) -> PyResult<(Coords<'py>, Bound<'py, PyArray1<bool>>)> {
    let py = frame.py();
    let positions = frame
        .getattr(pyo3::intern!(py, "positions"))?
        .extract()
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "frames[{k}].positions: expected a float32 or float64 array of shape (M, 3)"
            ))
        })?;
    let valid = frame
        .getattr(pyo3::intern!(py, "valid"))?
        .cast_into::<PyArray1<bool>>()
        .map_err(|_| {
            PyTypeError::new_err(format!("frames[{k}].valid: expected a bool array (M,)"))
        })?;
    Ok((positions, valid))
}

/// Adds the first `rows` markers of frame `k` to `sums`; a ValueError naming the frame for
/// a shape with fewer rows or not 3 columns. Each array is read by one copy (`to_vec`, or
/// through ndarray when it is not contiguous), not element by element (decision 0167).
fn add_frame<T: numpy::Element + Copy + Into<f64>>(
    sums: &mut MarkerSums,
    coords: &Bound<'_, PyArray2<T>>,
    valid: &Bound<'_, PyArray1<bool>>,
    rows: usize,
    k: usize,
) -> PyResult<()> {
    let shape = coords.shape();
    if shape[1] != 3 || shape[0] < rows {
        return Err(PyValueError::new_err(format!(
            "frames[{k}].positions: expected shape (M >= {rows}, 3), got {shape:?}"
        )));
    }
    if valid.len() != shape[0] {
        return Err(PyValueError::new_err(format!(
            "frames[{k}].valid: expected shape ({},), got {:?}",
            shape[0],
            valid.shape()
        )));
    }
    let xyz = coords
        .to_vec()
        .unwrap_or_else(|_| coords.to_owned_array().iter().copied().collect());
    let ok = valid
        .to_vec()
        .unwrap_or_else(|_| valid.to_owned_array().to_vec());
    sums.add(&xyz, &ok);
    Ok(())
}

fn tuple3(v: &Vector3<f64>) -> (f64, f64, f64) {
    (v[0], v[1], v[2])
}

type Vec3 = (f64, f64, f64);

/// A step's outcome: None (no pose yet), (measured, None) (stale) or (measured, (position,
/// line of sight)).
type StepOut = Option<(f64, Option<(Vec3, Vec3)>)>;

/// Human-Head's marker path in one object: the head's layout (N, 3) and fit, the pose held
/// through frames that give none, the fit residual's running average and the low-pass of
/// the position and line of sight (`actors.gaze.perception.HumanHeadParams`).
#[pyclass(module = "eica_async._native")]
struct HeadStream {
    inner: crate::humanhead::HeadStream,
}

#[pymethods]
impl HeadStream {
    #[new]
    #[pyo3(signature = (layout, *, min_markers, min_spread, reject_outlier, outlier_threshold,
                        max_rms, stale_after_s, smoothing_s, noise_ref_m, max_smoothing_s,
                        noise_window_s, smooth_cross))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        layout: PyReadonlyArray2<'_, f64>,
        min_markers: usize,
        min_spread: f64,
        reject_outlier: bool,
        outlier_threshold: f64,
        max_rms: f64,
        stale_after_s: f64,
        smoothing_s: f64,
        noise_ref_m: f64,
        max_smoothing_s: f64,
        noise_window_s: f64,
        smooth_cross: bool,
    ) -> PyResult<Self> {
        let layout = points(&layout.as_array(), "layout")?;
        let fit = FitParams {
            min_markers,
            min_spread,
            reject_outlier,
            outlier_threshold,
        };
        let smooth = SmoothParams {
            smoothing_s,
            noise_ref_m,
            max_smoothing_s,
            noise_window_s,
            smooth_cross,
        };
        let model = HeadModel::new(layout, fit);
        Ok(HeadStream {
            inner: crate::humanhead::HeadStream::new(model, max_rms, stale_after_s, smooth),
        })
    }

    /// How many markers the layout has (N).
    #[getter]
    fn markers(&self) -> usize {
        self.inner.markers()
    }

    /// Fit one frame `observed` (N, 3) float64, m, with `valid` (N,) bool or None, at `now`
    /// s; a pose replaces the held one. Returns ``(pose, rms, n_used, rejected)``: pose ``(position (3,),
    /// rotation (3, 3), cross (3, 3))`` or None (also when the RMS residual exceeds
    /// `max_rms`), rms in m (NaN without a pose), rejected the dropped outlier's index or -1.
    #[pyo3(signature = (observed, valid = None, now = 0.0))]
    fn fit<'py>(
        &mut self,
        py: Python<'py>,
        observed: PyReadonlyArray2<'py, f64>,
        valid: Option<PyReadonlyArray1<'py, bool>>,
        now: f64,
    ) -> PyResult<(Option<PoseArrays<'py>>, f64, usize, i64)> {
        let n = self.inner.markers();
        let obs = observed.as_array();
        if obs.shape() != [n, 3] {
            return Err(PyValueError::new_err(format!(
                "observed: expected shape ({n}, 3), got {:?}",
                obs.shape()
            )));
        }
        let obs = points(&obs, "observed")?;
        let mask = match &valid {
            None => None,
            Some(v) if v.as_array().len() == n => {
                Some(v.as_array().iter().copied().collect::<Vec<_>>())
            }
            Some(v) => {
                return Err(PyValueError::new_err(format!(
                    "valid: expected shape ({n},), got {:?}",
                    v.shape()
                )))
            }
        };
        let fit = self.inner.fit(&obs, mask.as_deref(), now);
        let pose = fit.pose.map(|p| {
            let position = Array1::from_iter(p.position.iter().copied()).into_pyarray(py);
            (position, matrix3(py, &p.rotation), matrix3(py, &p.cross))
        });
        Ok((
            pose,
            fit.rms,
            fit.n_used,
            fit.rejected.map_or(-1, |k| k as i64),
        ))
    }

    /// One Human-Head step at `now` s on the marker frames received since the last one
    /// (`MarkerFrame`s: `positions` (M, 3) float32 or float64, m, the head's N markers first,
    /// and their validity `valid` (M,) bool). The frames' mean (per marker, over its valid
    /// samples) is fitted. Returns None before any pose, ``(measured, None)`` when the held
    /// pose (fitted at ``measured`` s) is older than ``stale_after_s``, else ``(measured,
    /// (position, line of sight))`` low-passed, m and a unit vector.
    fn step(&mut self, frames: &Bound<'_, PyAny>, now: f64) -> PyResult<StepOut> {
        let n = self.inner.markers();
        let mut sums = MarkerSums::new(n);
        for (k, frame) in frames.try_iter()?.enumerate() {
            match frame_arrays(&frame?, k)? {
                (Coords::F32(a), valid) => add_frame(&mut sums, &a, &valid, n, k)?,
                (Coords::F64(a), valid) => add_frame(&mut sums, &a, &valid, n, k)?,
            }
        }
        let (mean, ok) = sums.mean();
        Ok(match self.inner.step(&mean, Some(&ok), now) {
            Step::NoPose => None,
            Step::Stale(measured) => Some((measured, None)),
            Step::Fresh {
                measured,
                position,
                direction,
            } => Some((measured, Some((tuple3(&position), tuple3(&direction))))),
        })
    }

    /// The low-pass of a pose that did not come from the markers (a head-pose tracker's):
    /// position (m) and line of sight at `now` s, smoothed as the fits are (no covariance).
    fn smooth(&mut self, position: Vec3, direction: Vec3, now: f64) -> (Vec3, Vec3) {
        let (p, d) = self.inner.smoother.smooth(
            Vector3::new(position.0, position.1, position.2),
            Vector3::new(direction.0, direction.1, direction.2),
            None,
            now,
        );
        (tuple3(&p), tuple3(&d))
    }

    /// Start the low-pass afresh with the next pose (after a dropout).
    fn restart(&mut self) {
        self.inner.smoother.restart();
    }

    /// The averaged fit residual over ``noise_ref_m`` when above it, else 1.0.
    #[getter]
    fn noise_ratio(&self) -> f64 {
        self.inner.smoother.noise_ratio()
    }

    /// m: the averaged fit residual (0.0 before the first fit).
    #[getter]
    fn residual_m(&self) -> f64 {
        self.inner.smoother.residual_m()
    }

    /// s: the time the held pose was fitted at, None before any.
    #[getter]
    fn held_time(&self) -> Option<f64> {
        self.inner.held().map(|(t, _)| *t)
    }

    /// Counts: frames fitted, those that gave a pose, those that gave none, outliers dropped.
    fn counts(&self) -> (u64, u64, u64, u64) {
        let c = &self.inner.counts;
        (c.frames, c.fitted, c.no_pose, c.outliers)
    }
}

// --- Gaze-Map's step and the gaze focus (native/src/gazemap.rs) -------------------------

/// One component as Python gets it: (id, w, mu (x, y, z) m, sigma m, w_r, t s).
type ComponentTuple = (i64, f64, Vec3, f64, f64, f64);

fn component_tuple(c: &crate::gazemap::Component) -> ComponentTuple {
    (c.id, c.w, (c.mu[0], c.mu[1], c.mu[2]), c.sigma, c.w_r, c.t)
}

/// The components as arrays: ids (K,) int64, w (K,), mu (K, 3) m, sigma (K,) m, w_r (K,),
/// t (K,) s.
type ComponentArrays<'py> = (
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// Algorithm 4's state and step (`actors.gaze.gazemap.GazeMap` is its Python face); the
/// parameters are `GazeMapParams`', checked there.
#[pyclass(name = "GazeMap", module = "eica_async._native")]
struct PyGazeMap {
    inner: crate::gazemap::GazeMap,
}

#[pymethods]
impl PyGazeMap {
    #[new]
    #[pyo3(signature = (*, epsilon, nu, w0, sigma0, delta0, eta_w, d0, eta_sigma, sigma_max,
                        eta_mu, beta, beta_r, recency_step, max_components, min_weight))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        epsilon: f64,
        nu: usize,
        w0: f64,
        sigma0: f64,
        delta0: f64,
        eta_w: f64,
        d0: f64,
        eta_sigma: f64,
        sigma_max: f64,
        eta_mu: f64,
        beta: f64,
        beta_r: f64,
        recency_step: f64,
        max_components: usize,
        min_weight: f64,
    ) -> PyResult<Self> {
        if max_components == 0 {
            return Err(PyValueError::new_err(
                "max_components: expected >= 1, got 0",
            ));
        }
        let p = MapParams {
            epsilon,
            nu,
            w0,
            sigma0,
            delta0,
            eta_w,
            d0,
            eta_sigma,
            sigma_max,
            eta_mu,
            beta,
            beta_r,
            recency_step,
            max_components,
            min_weight,
        };
        Ok(PyGazeMap {
            inner: crate::gazemap::GazeMap::new(p),
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// One step with gaze focus `focus` (x, y, z) m, finite, or None (no focus), at `now`
    /// s; returns what it did: 0 none, 1 gathering, 2 created, 3 updated.
    fn step(&mut self, focus: Option<Vec3>, now: f64) -> PyResult<u8> {
        let g = focus.map(|(x, y, z)| [x, y, z]);
        if g.is_some_and(|g| !g.iter().all(|c| c.is_finite())) {
            return Err(PyValueError::new_err("focus: not finite"));
        }
        Ok(self.inner.step(g, now) as u8)
    }

    /// The id of the component the last fixation created or reinforced (None before any).
    #[getter]
    fn last_component(&self) -> Option<i64> {
        self.inner.last_component
    }

    /// The factor on ``sigma0`` of new components (when above 1).
    #[getter]
    fn get_spread_scale(&self) -> f64 {
        self.inner.spread_scale
    }

    #[setter]
    fn set_spread_scale(&mut self, value: f64) {
        self.inner.spread_scale = value;
    }

    /// All components as arrays (copies).
    fn components<'py>(&self, py: Python<'py>) -> ComponentArrays<'py> {
        let cs: Vec<_> = self.inner.components().collect();
        let mu = Array2::from_shape_fn((cs.len(), 3), |(i, j)| cs[i].mu[j]);
        (
            Array1::from_iter(cs.iter().map(|c| c.id)).into_pyarray(py),
            Array1::from_iter(cs.iter().map(|c| c.w)).into_pyarray(py),
            mu.into_pyarray(py),
            Array1::from_iter(cs.iter().map(|c| c.sigma)).into_pyarray(py),
            Array1::from_iter(cs.iter().map(|c| c.w_r)).into_pyarray(py),
            Array1::from_iter(cs.iter().map(|c| c.t)).into_pyarray(py),
        )
    }

    /// The component of greatest spatial weight, None when the map is empty.
    fn strongest(&self) -> Option<ComponentTuple> {
        self.inner.strongest().as_ref().map(component_tuple)
    }

    /// The component of greatest temporal weight, None when the map is empty.
    fn most_recent(&self) -> Option<ComponentTuple> {
        self.inner.most_recent().as_ref().map(component_tuple)
    }

    /// The greatest spatial weight, 0.0 when the map is empty.
    fn max_weight(&self) -> f64 {
        self.inner.max_weight()
    }

    /// sum_k w_k.
    fn total_weight(&self) -> f64 {
        self.inner.total_weight()
    }

    /// rho at each of the points (Q, 3) float64, m: the mixture's density, 1/m^3.
    fn density<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = points.as_array();
        if q.ncols() != 3 {
            return Err(PyValueError::new_err(format!(
                "points: expected shape (N, 3), got {:?}",
                q.shape()
            )));
        }
        let rho = q
            .rows()
            .into_iter()
            .map(|r| self.inner.density([r[0], r[1], r[2]]));
        Ok(Array1::from_iter(rho).into_pyarray(py))
    }
}

/// The gaze focus of a head at `position` (x, y, z) m looking along `direction` (any
/// length) among the scene points `targets` [(x, y, z), ...] m: ``(point (x, y, z), target
/// index or -1, angle rad or NaN)`` (`actors.gaze.gazefocus.gaze_focus`).
#[pyfunction]
#[pyo3(signature = (position, direction, targets, angular_tolerance, fallback_distance,
                    min_depth, /))]
fn gaze_focus(
    position: Vec3,
    direction: Vec3,
    targets: Vec<Vec3>,
    angular_tolerance: f64,
    fallback_distance: f64,
    min_depth: f64,
) -> (Vec3, i64, f64) {
    let p = FocusParams {
        angular_tolerance,
        fallback_distance,
        min_depth,
    };
    let scene: Vec<[f64; 3]> = targets.iter().map(|&(x, y, z)| [x, y, z]).collect();
    let f = crate::gazemap::gaze_focus(
        [position.0, position.1, position.2],
        [direction.0, direction.1, direction.2],
        &scene,
        &p,
    );
    let point = (f.point[0], f.point[1], f.point[2]);
    (point, f.target.map_or(-1, |k| k as i64), f.angle)
}

// --- Gaze-Map's line-of-sight estimate (native/src/attention.rs) ------------------------

/// The inverse eye-head model (`actors.gaze.attention.GazeInference` is its Python face;
/// `AttentionParams` checks the numbers: angles rad, times s).
#[pyclass(name = "GazeInference", module = "eica_async._native")]
struct PyGazeInference {
    inner: crate::attention::Inference,
}

fn v3(v: Vec3) -> [f64; 3] {
    [v.0, v.1, v.2]
}

fn t3(v: [f64; 3]) -> Vec3 {
    (v[0], v[1], v[2])
}

#[pymethods]
impl PyGazeInference {
    #[new]
    #[pyo3(signature = (*, enabled, head_share, eye_only_range, eye_range, min_move,
                        settle_angle, settle_s, noise_exponent, confirm, adapt, scales,
                        prior_scale, evidence_cap, evidence_half_life_s))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        enabled: bool,
        head_share: f64,
        eye_only_range: f64,
        eye_range: f64,
        min_move: f64,
        settle_angle: f64,
        settle_s: f64,
        noise_exponent: f64,
        confirm: bool,
        adapt: bool,
        scales: Vec<f64>,
        prior_scale: f64,
        evidence_cap: f64,
        evidence_half_life_s: f64,
    ) -> PyResult<Self> {
        if scales.is_empty() {
            return Err(PyValueError::new_err(
                "scales: expected one or more numbers",
            ));
        }
        let params = crate::attention::InferenceParams {
            enabled,
            head_share,
            eye_only_range,
            eye_range,
            min_move,
            settle_angle,
            settle_s,
            noise_exponent,
            confirm,
            adapt,
            scales,
            prior_scale,
            evidence_cap,
            evidence_half_life_s,
        };
        Ok(PyGazeInference {
            inner: crate::attention::Inference::new(params),
        })
    }

    /// The estimated unit line of sight for the head's `direction` at `now` s, given
    /// Human-Head's noise ratio `noise`; all NaN for a direction that is not finite.
    fn step(&mut self, now: f64, direction: Vec3, noise: f64) -> Vec3 {
        t3(self.inner.step(now, &v3(direction), noise))
    }

    /// The unit `h` turned by the current offset times `scale`.
    fn estimate(&self, h: Vec3) -> Vec3 {
        t3(self.inner.estimate(&v3(h)))
    }

    /// A hand at the part seen along unit `seen` while the head looks along `direction`.
    fn evidence(&mut self, now: f64, direction: Vec3, seen: Vec3) {
        self.inner.evidence(now, &v3(direction), &v3(seen));
    }

    #[getter]
    fn resting(&self) -> bool {
        self.inner.resting()
    }

    #[getter]
    fn scale(&self) -> f64 {
        self.inner.scale
    }

    #[getter]
    fn movements(&self) -> i64 {
        self.inner.movements
    }

    #[getter]
    fn undone(&self) -> i64 {
        self.inner.undone
    }
}

/// One marker of a frame: row `i` of its `positions` (M, 3) float32/float64, m, and
/// `valid[i]`; a ValueError naming the frame (`frames[k]`, or `frame` for None) when the
/// arrays are too short or misshapen (the name is formatted only then: this runs for every
/// marker read of a step).
fn marker(
    positions: &Coords<'_>,
    valid: &Bound<'_, PyArray1<bool>>,
    i: usize,
    k: Option<usize>,
) -> PyResult<Option<[f64; 3]>> {
    let what = || match k {
        Some(k) => format!("frames[{k}]"),
        None => "frame".to_owned(),
    };
    let shape = match positions {
        Coords::F32(a) => a.shape(),
        Coords::F64(a) => a.shape(),
    };
    if shape.len() != 2 || shape[1] != 3 || shape[0] <= i {
        return Err(PyValueError::new_err(format!(
            "{}.positions: expected shape (M > {i}, 3), got {shape:?}",
            what()
        )));
    }
    match valid.get_owned([i]) {
        Some(true) => {}
        Some(false) => return Ok(None),
        None => {
            return Err(PyValueError::new_err(format!(
                "{}.valid: expected shape ({},), got {:?}",
                what(),
                shape[0],
                valid.shape()
            )))
        }
    }
    let row = |c: usize| match positions {
        Coords::F32(a) => a.get_owned([i, c]).map(f64::from),
        Coords::F64(a) => a.get_owned([i, c]),
    };
    match (row(0), row(1), row(2)) {
        (Some(x), Some(y), Some(z)) => Ok(Some([x, y, z])),
        _ => Err(PyValueError::new_err(format!(
            "{}.positions: row {i} unreadable",
            what()
        ))),
    }
}

/// The index tips (markers `left` and `right`) seen in `frames` (objects with `positions`
/// (M, 3) float32/float64, m, and `valid` (M,) bool), each the mean of its valid samples
/// in frame order: ``[(x, y, z), ...]`` m, left then right, leaving out a tip never seen.
#[pyfunction]
#[pyo3(signature = (frames, left, right, /))]
fn index_tips(frames: &Bound<'_, PyAny>, left: usize, right: usize) -> PyResult<Vec<Vec3>> {
    Ok(tips_of(frames, left, right)?.into_iter().map(t3).collect())
}

fn tips_of(frames: &Bound<'_, PyAny>, left: usize, right: usize) -> PyResult<Vec<[f64; 3]>> {
    let py = frames.py();
    let (pos_name, valid_name) = (pyo3::intern!(py, "positions"), pyo3::intern!(py, "valid"));
    let mut sums = crate::attention::TipSums::default();
    for (k, frame) in frames.try_iter()?.enumerate() {
        let frame = frame?;
        let positions: Coords<'_> = frame.getattr(pos_name)?.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "frames[{k}].positions: expected a float32 or float64 array of shape (M, 3)"
            ))
        })?;
        let valid = frame.getattr(valid_name)?;
        let valid = valid.cast::<PyArray1<bool>>().map_err(|_| {
            PyValueError::new_err(format!("frames[{k}].valid: expected a bool array (M,)"))
        })?;
        for (slot, i) in [left, right].into_iter().enumerate() {
            if let Some(row) = marker(&positions, valid, i, Some(k))? {
                sums.add(slot, row);
            }
        }
    }
    Ok(sums.means())
}

/// The part of `parts` [(x, y, z), ...] m an index tip of `tips` is within `radius` m of
/// (the nearest, the last of equals), -1 for none (native/src/attention.rs).
#[pyfunction]
#[pyo3(signature = (tips, parts, radius, /))]
fn pointed_part(tips: Vec<Vec3>, parts: Vec<Vec3>, radius: f64) -> i64 {
    let tips: Vec<[f64; 3]> = tips.into_iter().map(v3).collect();
    let parts: Vec<[f64; 3]> = parts.into_iter().map(v3).collect();
    crate::attention::pointed_part(&tips, &parts, radius).map_or(-1, |k| k as i64)
}

/// How the hands, the arc and the line of sight settle the attended focus: an
/// `AttentionParams`' say (`hand_tolerance` rad, `arc_search`, `snap`) and a
/// `GazeFocusParams`' (`angular_tolerance` rad, `fallback_distance` m, `min_depth` m), both
/// checked there; built once by the actor and handed to every focus call.
#[pyclass(name = "FocusSettings", module = "eica_async._native", frozen)]
struct FocusSettings {
    hand: crate::attention::HandParams,
    focus: FocusParams,
}

#[pymethods]
impl FocusSettings {
    #[new]
    #[pyo3(signature = (*, hand_tolerance, arc_search, snap, angular_tolerance,
                        fallback_distance, min_depth))]
    fn new(
        hand_tolerance: f64,
        arc_search: bool,
        snap: bool,
        angular_tolerance: f64,
        fallback_distance: f64,
        min_depth: f64,
    ) -> Self {
        FocusSettings {
            hand: crate::attention::HandParams {
                hand_tolerance,
                arc_search,
                snap,
            },
            focus: FocusParams {
                angular_tolerance,
                fallback_distance,
                min_depth,
            },
        }
    }
}

/// `attended_focus` (native/src/attention.rs): the focus along the estimate `est` from
/// `position` among `targets` m, the first `n_parts` of them parts, a part `pointed` at
/// (-1: none), the head's line of sight `head` (None: no arc search), under `settings`:
/// ``(point, target or -1, angle rad or NaN)``.
#[pyfunction]
#[pyo3(signature = (position, est, targets, n_parts, pointed, head, settings, /))]
fn attended_focus(
    position: Vec3,
    est: Vec3,
    targets: Vec<Vec3>,
    n_parts: usize,
    pointed: i64,
    head: Option<Vec3>,
    settings: &FocusSettings,
) -> PyResult<(Vec3, i64, f64)> {
    let targets: Vec<[f64; 3]> = targets.into_iter().map(v3).collect();
    let pointed = usize::try_from(pointed).ok();
    focus_of(
        &v3(position),
        &v3(est),
        &targets,
        n_parts,
        pointed,
        head.map(v3),
        settings,
    )
}

/// Gaze-Map's attended focus in one call (`AttentionMapProcess.focus`): the index tips of
/// `frames` (markers `left` and `right`, as `index_tips`), the part of the first `n_parts`
/// of `targets` they point at (within `radius` m: `pointed_part`), then `attended_focus`
/// with it: ``(pointed or -1, point, target or -1, angle rad or NaN)``.
#[pyfunction]
#[pyo3(signature = (frames, left, right, targets, n_parts, position, est, head, radius,
                    settings, /))]
#[allow(clippy::too_many_arguments)] // the frames' markers, the scene and the head's pose
fn attention_focus(
    frames: &Bound<'_, PyAny>,
    left: usize,
    right: usize,
    targets: Vec<Vec3>,
    n_parts: usize,
    position: Vec3,
    est: Vec3,
    head: Option<Vec3>,
    radius: f64,
    settings: &FocusSettings,
) -> PyResult<(i64, Vec3, i64, f64)> {
    let targets: Vec<[f64; 3]> = targets.into_iter().map(v3).collect();
    let tips = tips_of(frames, left, right)?;
    let parts = &targets[..n_parts.min(targets.len())];
    let pointed = crate::attention::pointed_part(&tips, parts, radius);
    let (point, target, angle) = focus_of(
        &v3(position),
        &v3(est),
        &targets,
        n_parts,
        pointed,
        head.map(v3),
        settings,
    )?;
    Ok((pointed.map_or(-1, |k| k as i64), point, target, angle))
}

fn focus_of(
    position: &[f64; 3],
    est: &[f64; 3],
    targets: &[[f64; 3]],
    n_parts: usize,
    pointed: Option<usize>,
    head: Option<[f64; 3]>,
    settings: &FocusSettings,
) -> PyResult<(Vec3, i64, f64)> {
    if n_parts > targets.len() {
        return Err(PyValueError::new_err(format!(
            "n_parts: {n_parts} parts among {} targets",
            targets.len()
        )));
    }
    let f = crate::attention::attended_focus(
        position,
        est,
        targets,
        pointed.filter(|&k| k < n_parts),
        head.as_ref(),
        &settings.hand,
        &settings.focus,
    );
    Ok((t3(f.point), f.target.map_or(-1, |k| k as i64), f.angle))
}

/// The arc search of `attended_focus` (native/src/attention.rs): the scene point of
/// `targets` [(x, y, z), ...] m nearest in angle to the arc from the head's line of sight
/// `head` to the estimate `est` (any length), seen from `position` m, if within `tolerance`
/// rad: ``(index, angle rad)``, or ``(-1, NaN)`` for none.
#[pyfunction]
#[pyo3(signature = (position, head, est, targets, tolerance, /))]
fn arc_focus(
    position: Vec3,
    head: Vec3,
    est: Vec3,
    targets: Vec<Vec3>,
    tolerance: f64,
) -> (i64, f64) {
    let scene: Vec<[f64; 3]> = targets.into_iter().map(v3).collect();
    match crate::attention::arc_focus(&v3(position), &v3(head), &v3(est), &scene, tolerance) {
        Some((k, d)) => (k as i64, d),
        None => (-1, f64::NAN),
    }
}

/// Gaze-Map's scene points: markers `first .. first + count` of each frame, averaged with
/// time constant `smoothing_s` s (native/src/scene.rs).
#[pyclass(name = "ScenePoints", module = "eica_async._native")]
struct PyScenePoints {
    first: usize,
    count: usize,
    inner: crate::scene::SceneSmoother,
}

#[pymethods]
impl PyScenePoints {
    #[new]
    #[pyo3(signature = (first, count, smoothing_s))]
    fn new(first: usize, count: usize, smoothing_s: f64) -> Self {
        PyScenePoints {
            first,
            count,
            inner: crate::scene::SceneSmoother::new(smoothing_s),
        }
    }

    /// One frame (`positions` (M, 3) float32/float64 m, `valid` (M,) bool) at `now` s: the
    /// averaged points seen so far, ``[(x, y, z), ...]`` m, in marker order.
    fn update(
        &mut self,
        positions: Coords<'_>,
        valid: &Bound<'_, PyArray1<bool>>,
        now: f64,
    ) -> PyResult<Vec<Vec3>> {
        let mut rows = Vec::with_capacity(self.count);
        for i in self.first..self.first + self.count {
            let row = marker(&positions, valid, i, None)?;
            rows.push(match row {
                Some(p) => (p, true),
                None => ([f64::NAN; 3], false),
            });
        }
        Ok(self.inner.update(&rows, now).into_iter().map(t3).collect())
    }
}

// --- Speaking's spectral detector (native/src/speech.rs) ---------------------------------

/// The spectral voice-activity detector's frames (`SpectralSpeechDetector` is its Python
/// face and derives every constant).
#[pyclass(name = "SpectralVad", module = "eica_async._native")]
struct PySpectralVad {
    inner: crate::speech::SpectralVad,
}

#[pymethods]
impl PySpectralVad {
    #[new]
    #[pyo3(signature = (window, band, *, sample_rate, scale, rise, snr, min_energy,
                        min_band_ratio, onset_frames))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        window: PyReadonlyArray1<'_, f64>,
        band: PyReadonlyArray1<'_, bool>,
        sample_rate: f64,
        scale: f64,
        rise: f64,
        snr: f64,
        min_energy: f64,
        min_band_ratio: f64,
        onset_frames: u64,
    ) -> PyResult<Self> {
        let p = crate::speech::SpectralParams {
            sample_rate,
            window: window.as_array().to_vec(),
            band: band.as_array().to_vec(),
            scale,
            rise,
            snr,
            min_energy,
            min_band_ratio,
            onset_frames,
        };
        crate::speech::SpectralVad::new(p)
            .map(|inner| PySpectralVad { inner })
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Feed the block of samples (1-D float32, as the sound channel carries them, or
    /// float64; full scale 1.0) that ends at `now` s; returns per complete frame ``(voiced,
    /// time its last sample was taken s)``.
    fn feed(&mut self, samples: Samples<'_>, now: f64) -> Vec<(bool, f64)> {
        let block: Vec<f64> = match samples {
            Samples::F32(a) => a.to_owned_array().iter().map(|&x| f64::from(x)).collect(),
            Samples::F64(a) => a.to_owned_array().to_vec(),
        };
        self.inner.feed(&block, now)
    }

    /// The tracked band energy of the background (NaN before the first frame).
    #[getter]
    fn noise_floor(&self) -> f64 {
        self.inner.noise_floor()
    }

    /// Frames analysed so far.
    #[getter]
    fn frames(&self) -> u64 {
        self.inner.frames
    }
}
