"""The NumPy Human-Head fit that the native core (``eica_async._native.HeadStream``) replaced,
kept as the test oracle: the same algorithm as main's ``actors/gaze/headtracker.py`` at
4d1755a, with numpy's public linear algebra instead of its private gufuncs and without the
per-mask caches (they changed the cost, not the result)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from actors.gaze._arrays import BoolArray, FloatArray
from actors.gaze.headpose import HeadFitParams, spread


class OracleFit(NamedTuple):
    position: FloatArray | None
    rotation: FloatArray | None
    cross: FloatArray | None
    rms: float
    n_used: int
    rejected: int


def polar_rotation(cross: FloatArray) -> FloatArray:
    """V diag(1, 1, d) U^T from the SVD of ``cross`` (np.linalg.svd)."""
    u, _, vt = np.linalg.svd(cross)
    rot: FloatArray = vt.T @ u.T
    if np.linalg.det(rot) < 0.0:
        vt[2] *= -1.0
        rot = vt.T @ u.T
    return rot


def fit(layout: FloatArray, obs: FloatArray, valid: BoolArray | None,
        p: HeadFitParams) -> OracleFit:
    """One frame's fit, as main's ``HeadTracker._fit`` (before ``max_rms``)."""
    mask = np.isfinite(obs).all(axis=-1)
    if valid is not None:
        mask &= valid
    first, worst = _fit_mask(layout, obs, mask, p)
    if not (p.reject_outlier and first.position is not None and first.n_used > p.min_markers):
        return first
    if worst <= p.outlier_threshold:
        return first
    k = _choose(layout, obs, mask, p)
    if k < 0:
        return first
    sub = mask.copy()
    sub[k] = False
    cand, _ = _fit_mask(layout, obs, sub, p)
    if cand.position is None:
        return first
    return cand._replace(rejected=k)


def _usable(pts: FloatArray, p: HeadFitParams) -> tuple[FloatArray, bool]:
    n = pts.shape[0]
    mean = pts.mean(axis=0) if n else np.zeros(3)
    ok = n >= p.min_markers and float(spread((pts - mean)[None], np.array([n]))[0]) >= (
        p.min_spread)
    return mean, ok


def _fit_mask(layout: FloatArray, obs: FloatArray, mask: BoolArray, p: HeadFitParams
              ) -> tuple[OracleFit, float]:
    pts = layout[mask]
    n = int(pts.shape[0])
    mean, ok = _usable(pts, p)
    if not ok:
        return OracleFit(None, None, None, math.nan, n, -1), math.nan
    q = obs[mask]
    q_bar = q.mean(axis=0)
    qc = q - q_bar
    centred = pts - mean
    cross = centred.T @ qc
    rot = polar_rotation(cross)
    pos = q_bar - rot @ mean
    diff = centred @ rot.T - qc
    r2 = (diff * diff).sum(axis=1)
    rms = math.sqrt(float(r2.sum()) / n)
    return OracleFit(pos, rot, cross, rms, n, -1), math.sqrt(float(r2.max()))


def _choose(layout: FloatArray, obs: FloatArray, mask: BoolArray, p: HeadFitParams) -> int:
    """The marker whose leave-one-out fit has the least squared residual, |p_c|^2 + |q_c|^2
    - 2 (s1 + s2 + d s3), among the determined ones (the first of equals); -1 if none."""
    best, least = -1, math.inf
    for k in np.flatnonzero(mask).tolist():
        sub = mask.copy()
        sub[k] = False
        pts = layout[sub]
        mean, ok = _usable(pts, p)
        if not ok:
            continue
        q = obs[sub]
        pc, qc = pts - mean, q - q.mean(axis=0)
        h = pc.T @ qc
        sv = np.linalg.svd(h, compute_uv=False)
        d = -1.0 if np.linalg.det(h) < 0.0 else 1.0
        e = float((pc * pc).sum() + (qc * qc).sum() - 2.0 * (sv[0] + sv[1] + d * sv[2]))
        if e < least:
            best, least = k, e
    return best
