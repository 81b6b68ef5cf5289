//! The Python face of the head kinematics (`actors/robovie/kinematics.py` subclasses
//! `HeadKinematics`). Array methods take any array-like of shape (..., 3), cast to float64
//! as `np.asarray(x, dtype=float)` does; a last axis other than 3 is a `ValueError`.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArrayDyn, PyArrayLikeDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::kinematics::{rotation, Head, Mat3, Vec3};

type Floats<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;
type Pose3 = ((f64, f64, f64), (f64, f64, f64));

fn three(v: Vec<f64>, what: &str) -> PyResult<Vec3> {
    <Vec3>::try_from(v)
        .map_err(|v| PyValueError::new_err(format!("{what}: expected 3 numbers, got {}", v.len())))
}

/// The (..., 3) rows of `a` as [x, y, z], and the leading shape.
fn rows(a: &Floats<'_>, what: &str) -> PyResult<(Vec<usize>, Vec<Vec3>)> {
    let a = a.as_array();
    let shape = a.shape();
    if shape.last() != Some(&3) {
        return Err(PyValueError::new_err(format!(
            "{what}: expected shape (..., 3), got {shape:?}"
        )));
    }
    let lead = shape[..shape.len() - 1].to_vec();
    let flat: Vec<f64> = a.iter().copied().collect(); // logical (C) order
    Ok((
        lead,
        flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    ))
}

fn shaped<'py>(
    py: Python<'py>,
    mut shape: Vec<usize>,
    tail: &[usize],
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    shape.extend_from_slice(tail);
    let a = ArrayD::from_shape_vec(IxDyn(&shape), data)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}

fn flat_mat(m: &Mat3, out: &mut Vec<f64>) {
    for row in m {
        out.extend_from_slice(row);
    }
}

/// Forward and inverse head kinematics. `neck_base`, `eye_offset`: m, world and head frame;
/// `lo`, `hi`: [yaw, pitch, roll] joint limits, rad. Angles in rad, points in m.
#[pyclass(module = "eica_async._native", subclass, frozen)]
pub struct HeadKinematics {
    head: Head,
}

#[pymethods]
impl HeadKinematics {
    #[new]
    fn new(
        neck_base: Vec<f64>,
        eye_offset: Vec<f64>,
        lo: Vec<f64>,
        hi: Vec<f64>,
    ) -> PyResult<Self> {
        Ok(HeadKinematics {
            head: Head {
                neck_base: three(neck_base, "neck_base")?,
                eye_offset: three(eye_offset, "eye_offset")?,
                lo: three(lo, "lo")?,
                hi: three(hi, "hi")?,
            },
        })
    }

    /// (3,) lower joint limits [yaw, pitch, roll], rad.
    #[getter]
    fn lo<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.head.lo)
    }

    /// (3,) upper joint limits, rad.
    #[getter]
    fn hi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.head.hi)
    }

    /// Head rotations (..., 3, 3) from neck angles (..., 3) as [yaw, pitch, roll].
    fn rotation<'py>(
        &self,
        py: Python<'py>,
        neck: Floats<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (lead, rs) = rows(&neck, "neck")?;
        let mut out = Vec::with_capacity(rs.len() * 9);
        for a in rs {
            flat_mat(&rotation(a[0], a[1], a[2]), &mut out);
        }
        shaped(py, lead, &[3, 3], out)
    }

    /// (head position (..., 3), rotation (..., 3, 3)) in the world frame.
    #[allow(clippy::type_complexity)]
    fn pose<'py>(
        &self,
        py: Python<'py>,
        neck: Floats<'py>,
    ) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>)> {
        let (lead, rs) = rows(&neck, "neck")?;
        let mut pos = Vec::with_capacity(rs.len() * 3);
        let mut rot = Vec::with_capacity(rs.len() * 9);
        for a in rs {
            let (p, r) = self.head.pose(a);
            pos.extend_from_slice(&p);
            flat_mat(&r, &mut rot);
        }
        Ok((
            shaped(py, lead.clone(), &[3], pos)?,
            shaped(py, lead, &[3, 3], rot)?,
        ))
    }

    /// Unit forward vector (..., 3) of the head in the world frame.
    fn line_of_sight<'py>(
        &self,
        py: Python<'py>,
        neck: Floats<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (lead, rs) = rows(&neck, "neck")?;
        let mut out = Vec::with_capacity(rs.len() * 3);
        for a in rs {
            let r = rotation(a[0], a[1], a[2]);
            out.extend_from_slice(&[r[0][0], r[1][0], r[2][0]]);
        }
        shaped(py, lead, &[3], out)
    }

    /// One pose as floats: (head position (x, y, z) m, line of sight (x, y, z)).
    /// Tuples, as the stub says (a `[f64; 3]` would reach Python as a list).
    fn pose_of(&self, yaw: f64, pitch: f64, roll: f64) -> Pose3 {
        let (p, r) = self.head.pose([yaw, pitch, roll]);
        ((p[0], p[1], p[2]), (r[0][0], r[1][0], r[2][0]))
    }

    /// Neck angles (yaw, pitch, roll) rad that look at the world point (x, y, z) m.
    fn neck_angles_for_point(&self, x: f64, y: f64, z: f64) -> (f64, f64, f64) {
        let [a, b, c] = self.head.look_at([x, y, z]);
        (a, b, c)
    }

    /// Neck angles (..., 3) that look at `point` (..., 3), clamped to the limits, roll 0.
    fn neck_angles_for_target<'py>(
        &self,
        py: Python<'py>,
        point: Floats<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (lead, rs) = rows(&point, "point")?;
        let mut out = Vec::with_capacity(rs.len() * 3);
        for p in rs {
            out.extend_from_slice(&self.head.look_at(p));
        }
        shaped(py, lead, &[3], out)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<HeadKinematics>()?;
    Ok(())
}
