"""Human-Head's stream fit: one frame at a time, as the perception process gets them.

The same Kabsch fit as ``headpose.fit_pose`` (with the leave-one-out refit of one outlying
marker), done per frame by the native core (``eica_async._native.HeadStream``, the one
Human-Head steps with), which also holds the last pose through frames that give none and
counts; this module checks the inputs and gives the results their Python types.
"""

from __future__ import annotations

import math
from typing import Any

from actors.gaze._arrays import FloatArray, as_bool, as_float
from actors.gaze.errors import GazeInputError, require
from actors.gaze.headpose import FittedPose, HeadFitParams, PoseFit
from eica_async import native as _native


class HeadTracker:
    """Fits a stream of frames and holds the last pose through frames that give none."""

    def __init__(self, layout: Any, params: HeadFitParams | None = None) -> None:
        self._layout = as_float(layout, (None, 3), "layout")
        require(
            self._layout.shape[0] >= 3, "HeadTracker", "layout", ">= 3 markers", self._layout.shape
        )
        self._params = p = params or HeadFitParams()
        self._fitter = _native.HeadStream(
            self._layout, min_markers=p.min_markers, min_spread=p.min_spread,
            reject_outlier=p.reject_outlier, outlier_threshold=p.outlier_threshold,
            max_rms=p.max_rms, stale_after_s=math.inf, smoothing_s=0.0, noise_ref_m=0.0,
            max_smoothing_s=0.0, noise_window_s=0.0, smooth_cross=False)
        self.pose: FittedPose | None = None
        """The latest pose, possibly held from an earlier frame (compare its time with now)."""
        self.last_fit: PoseFit | None = None
        self.cross: FloatArray | None = None
        """The cross-covariance (3, 3) of the latest pose's fit: the layout's centred points
        against the observed ones, over the markers the fit used (its rotation is this
        matrix's polar factor); a low-pass of it averages marker noise before the fit's
        nonlinearity."""
        self._bad_input = 0

    def update(self, observed: Any, valid: Any = None, now: float = 0.0) -> FittedPose | None:
        """Fit one frame (N, 3) at time `now`; returns the current (fresh or held) pose.
        Markers with a non-finite coordinate, or False in `valid` (N,), count as missing.
        Raises `GazeInputError` (and counts it) for a frame of the wrong shape."""
        n = self._layout.shape[0]
        try:
            obs = as_float(observed, (n, 3), "observed")
            ok = None if valid is None else as_bool(valid, (n,), "valid")
        except GazeInputError:
            self._bad_input += 1
            raise
        arrays, rms, n_used, rejected = self._fitter.fit(obs, ok, now)
        if arrays is None:
            self.last_fit = PoseFit(None, rms, n_used, rejected)
            return self.pose
        position, rotation, cross = arrays
        self.pose, self.cross = FittedPose(now, position, rotation), cross
        self.last_fit = PoseFit(self.pose, rms, n_used, rejected)
        return self.pose

    def stats(self) -> dict[str, int]:
        """Counts of frames, fitted frames, frames without a pose, outliers dropped, bad inputs."""
        frames, fitted, no_pose, outliers = self._fitter.counts()
        return {"frames": frames, "fitted": fitted, "no_pose": no_pose, "outliers": outliers,
                "bad_input": self._bad_input}


def polar_rotation(cross: Any) -> FloatArray:
    """The rotation R (3, 3) minimising sum |R p_i - q_i|^2 for the cross-covariance
    ``cross`` (3, 3) = sum p_i q_i^T (Kabsch): the proper rotation nearest it, all NaN when
    ``cross`` is not finite. Raises `GazeInputError` for another shape."""
    return _native.polar_rotation(as_float(cross, (3, 3), "cross"))

