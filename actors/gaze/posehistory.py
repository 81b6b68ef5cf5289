"""Human-Head's memory: the last 30 s of the explainer's head poses at 50 Hz."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from actors.gaze._arrays import BoolArray, FloatArray, IntArray, as_float, is_float3
from actors.gaze.errors import GazeInputError, require


class PoseHistory:
    """A ring buffer of the last `duration_s` of poses sampled at `rate_hz` (time, position,
    line of sight), with vectorised queries in chronological order.

    The ring holds Python floats and 3-tuples, as Human-Head's poses come: a pose is stored
    50 times a second and read rarely, so a query builds its arrays."""

    def __init__(self, duration_s: float = 30.0, rate_hz: float = 50.0) -> None:
        require(duration_s > 0.0, "PoseHistory", "duration_s", "> 0", duration_s)
        require(rate_hz > 0.0, "PoseHistory", "rate_hz", "> 0", rate_hz)
        self.rate_hz = rate_hz
        self.capacity = max(1, round(duration_s * rate_hz))
        nan3 = (math.nan, math.nan, math.nan)
        self._t: list[float] = [math.nan] * self.capacity
        self._p: list[tuple[float, float, float]] = [nan3] * self.capacity
        self._d: list[tuple[float, float, float]] = [nan3] * self.capacity
        self._head = 0
        self._count = 0
        self._slot = -np.inf

    def __len__(self) -> int:
        return self._count

    def offer(self, now: float, position: Any, direction: Any) -> bool:
        """Store the pose if it opens a new 1/rate_hz slot; True if stored.
        [choice: slots on a fixed time grid keep the mean rate exactly rate_hz whatever the
        input rate, e.g. 460 Hz markers give 50 samples a second, not 46.]"""
        slot = float(math.floor(now * self.rate_hz))
        if slot <= self._slot:
            return False
        # Human-Head's poses come as 3-tuples of floats, stored as they are; anything
        # else is checked (and converted) first
        if not (is_float3(position) and is_float3(direction)):
            position = _float3(as_float(position, (3,), "position"))
            direction = _float3(as_float(direction, (3,), "direction"))
        self._slot = slot
        i = self._head
        self._t[i] = float(now)
        self._p[i] = position
        self._d[i] = direction
        self._head = (i + 1) % self.capacity
        self._count = min(self._count + 1, self.capacity)
        return True

    def extend(self, times: Any, positions: Any, directions: Any) -> int:
        """`offer` for a stack of poses in time order; returns how many were stored."""
        t = as_float(times, (None,), "times")
        p = as_float(positions, (t.shape[0], 3), "positions")
        d = as_float(directions, (t.shape[0], 3), "directions")
        if t.size > 1 and np.any(np.diff(t) < 0.0):
            raise GazeInputError("times: must be non-decreasing")
        slots = np.floor(t * self.rate_hz)
        prev = np.concatenate(([self._slot], slots[:-1]))
        keep = np.flatnonzero(slots > np.maximum.accumulate(prev))
        if keep.size == 0:
            return 0
        self._slot = float(slots[keep[-1]])
        stored = keep[-self.capacity :]
        idx = (self._head + np.arange(stored.size)) % self.capacity
        for i, tt, pp, dd in zip(idx.tolist(), t[stored].tolist(), p[stored].tolist(),
                                 d[stored].tolist(), strict=True):
            self._t[i], self._p[i], self._d[i] = tt, _float3(pp), _float3(dd)
        self._head = int((self._head + stored.size) % self.capacity)
        self._count = min(self._count + stored.size, self.capacity)
        return int(keep.size)

    def _order(self) -> IntArray:
        start = self._head - self._count
        return (start + np.arange(self._count)) % self.capacity

    def _arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The whole ring as (capacity,), (capacity, 3), (capacity, 3) arrays."""
        return (np.array(self._t, dtype=np.float64), np.array(self._p, dtype=np.float64),
                np.array(self._d, dtype=np.float64))

    def times(self) -> FloatArray:
        """(K,) sample times, oldest first."""
        return np.array(self._t, dtype=np.float64)[self._order()]

    def positions(self) -> FloatArray:
        """(K, 3) head positions, oldest first."""
        return np.array(self._p, dtype=np.float64)[self._order()]

    def directions(self) -> FloatArray:
        """(K, 3) lines of sight, oldest first."""
        return np.array(self._d, dtype=np.float64)[self._order()]

    def latest(self) -> tuple[float, FloatArray, FloatArray] | None:
        """The newest (time, position, direction), or None when empty."""
        if self._count == 0:
            return None
        i = (self._head - 1) % self.capacity
        return (float(self._t[i]), np.array(self._p[i], dtype=np.float64),
                np.array(self._d[i], dtype=np.float64))

    def window(self, t0: float, t1: float = np.inf) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Samples with t0 <= time <= t1: (times, positions, directions), oldest first."""
        order = self._order()
        times, pos, dirs = self._arrays()
        t = times[order]
        lo, hi = np.searchsorted(t, t0, "left"), np.searchsorted(t, t1, "right")
        sel = order[lo:hi]
        return times[sel], pos[sel], dirs[sel]

    def at(self, times: Any) -> tuple[FloatArray, FloatArray, BoolArray]:
        """For each query time, the newest sample at or before it: (positions, directions,
        found); rows not found (before the oldest sample) are NaN."""
        q = np.atleast_1d(np.asarray(times, dtype=np.float64))
        order = self._order()
        if order.size == 0:
            nan = np.full((q.size, 3), np.nan)
            return nan, nan.copy(), np.zeros(q.size, dtype=np.bool_)
        times, p, d = self._arrays()
        j = np.searchsorted(times[order], q, "right") - 1
        found = j >= 0
        sel = order[np.maximum(j, 0)]
        pos = np.where(found[:, None], p[sel], np.nan)
        dirs = np.where(found[:, None], d[sel], np.nan)
        return pos, dirs, found


def _float3(v: Any) -> tuple[float, float, float]:
    x, y, z = (float(c) for c in v)
    return (x, y, z)
