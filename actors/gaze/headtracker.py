"""Human-Head's stream fit: one frame at a time, as the perception process gets them.

The same Kabsch fit as ``headpose.fit_pose``, written for the per-call cost (it runs once
per head frame): the layout's terms are cached per mask of valid markers, numpy's linear
algebra gufuncs are called without their Python wrappers, and the outlier test's
leave-one-out refits are one stacked SVD of singular values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from actors.gaze._arrays import BoolArray, FloatArray, IntArray, as_bool, as_float
from actors.gaze.errors import GazeInputError, require
from actors.gaze.headpose import HeadFitParams, HeadPose, PoseFit, spread


class HeadTracker:
    """Fits a stream of frames and holds the last pose through frames that give none."""

    def __init__(self, layout: Any, params: HeadFitParams | None = None) -> None:
        self._layout = as_float(layout, (None, 3), "layout")
        require(
            self._layout.shape[0] >= 3, "HeadTracker", "layout", ">= 3 markers", self._layout.shape
        )
        self._params = params or HeadFitParams()
        self._cache: dict[bytes, _MaskTerms] = {}
        self._loo_cache: dict[bytes, _LeaveOneOut] = {}
        # With a finite layout and finite observations every fit's matrix is finite, so the
        # per-frame SVD can skip the checks for anything else.
        self._finite_layout = bool(np.isfinite(self._layout).all())
        self.pose: HeadPose | None = None
        """The latest pose, possibly held from an earlier frame (compare its time with now)."""
        self.last_fit: PoseFit | None = None
        self.cross: FloatArray | None = None
        """The cross-covariance (3, 3) of the latest pose's fit: the layout's centred points
        against the observed ones, over the markers the fit used (its rotation is this
        matrix's polar factor); a low-pass of it averages marker noise before the fit's
        nonlinearity."""
        self._counts = {"frames": 0, "fitted": 0, "no_pose": 0, "outliers": 0, "bad_input": 0}

    def update(self, observed: Any, valid: Any = None, now: float = 0.0) -> HeadPose | None:
        """Fit one frame (N, 3) at time `now`; returns the current (fresh or held) pose.
        Raises `GazeInputError` (and counts it) for a frame of the wrong shape."""
        try:
            obs = _frame(observed, self._layout.shape)
            mask = _ALL_AXIS(np.isfinite(obs), axis=-1)  # finite_rows without its wrapper
            if valid is not None:
                ok = valid if isinstance(valid, np.ndarray) and valid.dtype == np.bool_ and \
                    valid.shape == mask.shape else as_bool(valid, (obs.shape[0],), "valid")
                mask &= ok
        except GazeInputError:
            self._counts["bad_input"] += 1
            raise
        self._counts["frames"] += 1
        fit, cross = self._fit(obs, mask, now)
        if fit.pose is not None and fit.rms > self._params.max_rms:
            fit = PoseFit(None, fit.rms, fit.n_used, fit.rejected)
        self.last_fit = fit
        if fit.pose is None:
            self._counts["no_pose"] += 1
        else:
            self._counts["fitted"] += 1
            self._counts["outliers"] += int(fit.rejected >= 0)
            self.pose, self.cross = fit.pose, cross
        return self.pose

    def stats(self) -> dict[str, int]:
        """Counts of frames, fitted frames, frames without a pose, outliers dropped, bad inputs."""
        return dict(self._counts)

    def _fit(self, obs: FloatArray, mask: BoolArray, now: float
             ) -> tuple[PoseFit, FloatArray | None]:
        fit, worst, cross = self._fit_mask(obs, mask, now)
        p = self._params
        if not (p.reject_outlier and fit.pose is not None and fit.n_used > p.min_markers):
            return fit, cross
        if worst <= p.outlier_threshold:
            return fit, cross
        # Leave each valid marker out in turn; the first usable candidate of least RMS wins.
        # The candidates' RMS come from one stacked SVD (singular values only), and only the
        # winner is fitted in full, by the same code as every other fit.
        key = mask.tobytes()
        loo = self._loo_cache.get(key)
        if loo is None:
            loo = _LeaveOneOut.of(self._layout, mask, self._params, self._cache)
            self._loo_cache[key] = loo
        k = loo.choose(obs[mask], self._finite_layout)
        if k < 0:
            return fit, cross
        marker = int(loo.marker[k])
        sub = mask.copy()
        sub[marker] = False
        cand, _, sub_cross = self._fit_mask(obs, sub, now)
        if cand.pose is None:
            return fit, cross
        return PoseFit(cand.pose, cand.rms, cand.n_used, marker), sub_cross

    def _fit_mask(self, obs: FloatArray, mask: BoolArray, now: float
                  ) -> tuple[PoseFit, float, FloatArray | None]:
        """The single-frame Kabsch fit with the layout's terms cached per mask (at most 2^N
        masks); returns the fit, its worst marker residual and its cross-covariance. Written
        for the per-call cost: this runs once per head frame."""
        key = mask.tobytes()
        terms = self._cache.get(key)
        if terms is None:
            terms = _MaskTerms.of(self._layout, mask, self._params)
            self._cache[key] = terms
        if not terms.usable:
            return PoseFit(None, float("nan"), terms.n, -1), float("nan"), None
        # every marker valid (the usual frame): obs itself, not a copy, if laid out as one
        q = obs if terms.n == obs.shape[0] and obs.flags.c_contiguous else obs[mask]
        q_bar = terms.ones @ q
        qc = q - q_bar
        cross = terms.centred_t @ qc
        rot = polar_rotation(cross, self._finite_layout)
        pos = q_bar - rot @ terms.mean
        diff = terms.centred @ rot.T - qc
        r2 = _SUM(diff * diff, axis=1).tolist()  # ndarray.sum without its Python wrapper
        rms = math.sqrt(sum(r2) / terms.n)
        return PoseFit(HeadPose(now, pos, rot), rms, terms.n, -1), math.sqrt(max(r2)), cross


def polar_rotation(cross: FloatArray, finite: bool = False) -> FloatArray:
    """The rotation R minimising sum |R p_i - q_i|^2 for the cross-covariance
    ``cross`` = sum p_i q_i^T (Kabsch): V diag(1, 1, d) U^T from its SVD."""
    u, _, vt = _svd(cross, finite)
    rot: FloatArray = vt.T @ u.T
    if _det3(rot) < 0.0:
        vt[2] *= -1.0
        rot = vt.T @ u.T
    return rot


_ALL_AXIS = np.logical_and.reduce
_SUM = np.add.reduce


def _frame(observed: Any, shape: tuple[int, ...]) -> FloatArray:
    # The common case (a float64 array of the right shape) skips the general conversion.
    ready = isinstance(observed, np.ndarray) and observed.dtype == np.float64
    if ready and observed.shape == shape:
        return observed  # type: ignore[no-any-return]
    return as_float(observed, shape, "observed")


try:  # np.linalg.svd's own gufunc: its Python wrapper costs as much again as a 3x3 SVD
    from numpy.linalg import _umath_linalg

    _SVD_F: Any = _umath_linalg.svd_f
except (ImportError, AttributeError):  # pragma: no cover - other numpy layouts
    _SVD_F = None


def _svd(h: FloatArray, finite: bool = False) -> tuple[FloatArray, FloatArray, FloatArray]:
    """np.linalg.svd(h) for finite float64 (..., 3, 3) stacks without the wrapper's checks
    (``finite``: the caller knows ``h`` is); anything else, and a failed factorisation, goes
    through np.linalg.svd and its errors."""
    if _SVD_F is not None and h.dtype == np.float64 and (
            finite or math.isfinite(float(h.sum()))):
        u, s, vt = _SVD_F(h)
        first = s.flat[0]
        if first == first:  # a failed factorisation is all NaN
            return u, s, vt
    u, s, vt = np.linalg.svd(h)
    return u, s, vt


_DET: Any = getattr(_umath_linalg, "det", None) if _SVD_F is not None else None


def _det(m: FloatArray) -> FloatArray:
    """Determinants of a float64 (k, 3, 3) stack (np.linalg.det's gufunc, without the wrapper)."""
    out: FloatArray = _DET(m) if _DET is not None else np.linalg.det(m)
    return out


_SVALS: Any = getattr(_umath_linalg, "svd", None) if _SVD_F is not None else None


def _svd_values(h: FloatArray, finite: bool = False) -> FloatArray:
    """Singular values of a float64 (k, 3, 3) stack, as ``_svd`` (values only: cheaper)."""
    if _SVALS is not None and (finite or math.isfinite(float(h.sum()))):
        sv: FloatArray = _SVALS(h)
        first = sv.flat[0]
        if first == first:
            return sv
    out: FloatArray = np.linalg.svd(h, compute_uv=False).astype(np.float64, copy=False)
    return out


def _det3(m: FloatArray) -> float:
    (a, b, c), (d, e, f), (g, h, i) = m.tolist()
    return float(a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g))


@dataclass(frozen=True, slots=True, eq=False)
class _MaskTerms:
    """What a mask of valid markers fixes about the layout: its centroid, centred points and
    whether the fit is determined (enough markers, not collinear)."""

    n: int
    mean: FloatArray
    centred: FloatArray
    centred_t: FloatArray
    ones: FloatArray
    usable: bool

    @staticmethod
    def of(layout: FloatArray, mask: BoolArray, p: HeadFitParams) -> _MaskTerms:
        pts = layout[mask]
        n = int(pts.shape[0])
        mean = pts.mean(axis=0) if n else np.zeros(3)
        centred = pts - mean
        usable = n >= p.min_markers and float(spread(centred[None], np.array([n]))[0]) >= (
            p.min_spread
        )
        ones = np.full(n, 1.0 / max(n, 1))
        return _MaskTerms(n, mean, centred, np.ascontiguousarray(centred.T), ones, usable)


@dataclass(frozen=True, slots=True, eq=False)
class _LeaveOneOut:
    """The layout terms of every leave-one-out candidate of a mask with m valid markers,
    stacked so that the m refits are a handful of numpy calls (candidate k drops the k-th
    valid marker: its weight row is zero there, so it adds nothing to the fit)."""

    marker: IntArray  # (m,) index (in the layout) of the marker candidate k drops
    weights: FloatArray  # (m, m): 1/(m-1) on the markers candidate k keeps, 0 on the dropped one
    keep: FloatArray  # (m, m): 1 where candidate k keeps the marker
    centred_t: FloatArray  # (m, 3, m) layout points minus each candidate's centroid (zero
    #                        on the dropped one), transposed
    usable: tuple[bool, ...]  # (m,) whether each candidate's fit is determined
    p_sq: FloatArray  # (m,) sum of the squared centred layout points each candidate keeps

    @staticmethod
    def of(layout: FloatArray, mask: BoolArray, p: HeadFitParams,
           cache: dict[bytes, _MaskTerms]) -> _LeaveOneOut:
        idx = np.flatnonzero(mask)
        m = int(idx.size)
        pts = layout[idx]
        keep = 1.0 - np.eye(m)
        means, usable = np.zeros((m, 3)), np.zeros(m, dtype=np.bool_)
        for k, marker in enumerate(idx.tolist()):
            sub = mask.copy()
            sub[marker] = False
            terms = cache.get(sub.tobytes())
            if terms is None:
                terms = _MaskTerms.of(layout, sub, p)
                cache[sub.tobytes()] = terms
            means[k], usable[k] = terms.mean, terms.usable
        centred = (pts[None] - means[:, None]) * keep[:, :, None]
        return _LeaveOneOut(idx, keep / max(m - 1, 1), keep,
                            np.ascontiguousarray(centred.transpose(0, 2, 1)),
                            tuple(usable.tolist()), np.einsum("kij,kij->k", centred, centred))

    def choose(self, q: FloatArray, finite: bool = False) -> int:
        """Index of the first usable candidate of least RMS for the valid observations ``q``
        (m, 3), -1 when none is usable (``finite``: the layout is finite). Kabsch's least
        squared residual is |p_c|^2 + |q_c|^2 - 2 (s1 + s2 + d s3), d the sign of det H."""
        q_bar = self.weights @ q  # (m, 3)
        qc = q[None] - q_bar[:, None]  # (m, m, 3)
        h = self.centred_t @ qc
        sv = _svd_values(h, finite)
        d = np.where(_det(h) < 0.0, -1.0, 1.0)
        e = np.einsum("kij,kij,ki->k", qc, qc, self.keep) + self.p_sq - 2.0 * (
            sv[:, 0] + sv[:, 1] + d * sv[:, 2])
        k, least = -1, math.inf
        for i, (ok, e_k) in enumerate(zip(self.usable, e.tolist(), strict=True)):
            if ok and e_k < least:  # NaN never wins
                k, least = i, e_k
        return k
