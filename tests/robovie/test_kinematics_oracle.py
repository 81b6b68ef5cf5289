"""The native head kinematics against the NumPy/Python oracle (``oracle_kinematics``): the
array paths and the one-point paths, on random, NaN, inf, huge, zero-length and empty
inputs."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from actors.robovie import HeadKinematics, RobovieModel

from .oracle_kinematics import OracleKinematics

EXAMPLES = int(os.environ.get("EICA_HYPOTHESIS_EXAMPLES", "60"))
MODEL = RobovieModel.load()
KIN, REF = HeadKinematics(MODEL), OracleKinematics(MODEL)
BASE = np.array(MODEL.head.neck_base)

_ANY = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -0.0, 1e300, -1e300, 1e-300, np.pi, -np.pi])
_SHAPES = hnp.array_shapes(min_dims=0, max_dims=2, min_side=0, max_side=4).map(
    lambda s: (*s, 3))


def _close(a: object, b: object) -> None:
    # the same libm functions; NumPy's vectorised sin/cos may differ in the last bit
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-12, atol=1e-12,
                               equal_nan=True)


@settings(max_examples=EXAMPLES, deadline=None)
@given(hnp.arrays(np.float64, _SHAPES, elements=_ANY))
def test_array_paths_match(a: np.ndarray) -> None:
    with np.errstate(all="ignore"):
        _close(KIN.rotation(a), REF.rotation(a))
        pos, rot = KIN.pose(a)
        rpos, rrot = REF.pose(a)
        _close(pos, rpos)
        _close(rot, rrot)
        _close(KIN.line_of_sight(a), REF.line_of_sight(a))
        _close(KIN.neck_angles_for_target(a), REF.neck_angles_for_target(a))
        assert KIN.neck_angles_for_target(a).shape == a.shape


@settings(max_examples=EXAMPLES, deadline=None)
@given(_ANY, _ANY, _ANY)
def test_one_point_paths_match(x: float, y: float, z: float) -> None:
    try:
        want = REF.pose_of(x, y, z)
    except ValueError:  # math.cos(inf); the native path gives NaN, as the array path does
        pos, rot = REF.pose(np.array([x, y, z]))
        want = (tuple(pos), tuple(rot[:, 0]))
    assert _same(KIN.pose_of(x, y, z), want)
    assert _same(KIN.neck_angles_for_point(x, y, z), REF.neck_angles_for_point(x, y, z))


def _same(a: object, b: object) -> bool:
    return bool(np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                               equal_nan=True))


def test_a_target_at_the_neck_and_degenerate_points() -> None:
    for p in (BASE, BASE + np.array([0.0, 0.0, 1e-12]), BASE + np.array([0.0, 0.0, -1.0])):
        assert _same(KIN.neck_angles_for_point(*p), REF.neck_angles_for_point(*p))
        _close(KIN.neck_angles_for_target(p), REF.neck_angles_for_target(p))


def test_lists_and_ints_are_cast_and_bad_shapes_refused() -> None:
    _close(KIN.pose([0, 1, 0])[1], REF.pose([0, 1, 0])[1])
    with pytest.raises(ValueError, match=r"expected shape \(\.\.\., 3\)"):
        KIN.pose(np.zeros((2, 4)))
    with pytest.raises(ValueError, match=r"expected shape"):
        KIN.neck_angles_for_target(1.0)
