"""The former Python/NumPy joint conversions of the executer backend (``hal.py`` before the
native ``BusMaster.step``), kept as the oracle of ``native/src/dynamixel/joints.rs``: angles
to goal counts (rounded half to even, clamped into each joint's raw limits; a non-finite
angle refused) and counts back to angles and velocities."""

from __future__ import annotations

import numpy as np

from actors.robovie.model import RAD_PER_COUNT, RAD_S_PER_VELOCITY_UNIT, RobovieModel


class OracleJoints:
    def __init__(self, model: RobovieModel) -> None:
        self._zero = np.array([j.zero_raw for j in model.joints], dtype=float)
        self._dir = np.array([j.direction for j in model.joints], dtype=float)
        self._dir_rad = self._dir * RAD_PER_COUNT
        self._vel_scale = RAD_S_PER_VELOCITY_UNIT * self._dir
        lims = np.array([j.raw_limits for j in model.joints])
        self._raw_lo, self._raw_hi = lims[:, 0], lims[:, 1]

    def to_raw(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((n,) int32 goals, 0 where refused; (n,) bool finite)."""
        q = np.asarray(positions, dtype=float)
        ok = np.isfinite(q)
        with np.errstate(all="ignore"):
            raw = np.rint(self._zero + self._dir * (np.where(ok, q, 0.0) / RAD_PER_COUNT))
        out = np.minimum(np.maximum(raw, self._raw_lo), self._raw_hi).astype(np.int32)
        return np.where(ok, out, 0).astype(np.int32), ok

    def positions(self, raw: np.ndarray) -> np.ndarray:
        out: np.ndarray = (np.asarray(raw) - self._zero) * self._dir_rad
        return out

    def velocities(self, raw: np.ndarray) -> np.ndarray:
        out: np.ndarray = np.asarray(raw) * self._vel_scale
        return out
