"""Human-Head's memory: the last 30 s of the explainer's head poses at 50 Hz."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from actors.gaze._arrays import BoolArray, FloatArray, IntArray, as_float, is_float3
from actors.gaze.errors import GazeInputError, require


class PoseHistory:
    """A ring buffer of the last `duration_s` of poses sampled at `rate_hz` (time, position,
    line of sight), with vectorised queries in chronological order."""

    def __init__(self, duration_s: float = 30.0, rate_hz: float = 50.0) -> None:
        require(duration_s > 0.0, "PoseHistory", "duration_s", "> 0", duration_s)
        require(rate_hz > 0.0, "PoseHistory", "rate_hz", "> 0", rate_hz)
        self.rate_hz = rate_hz
        self.capacity = max(1, round(duration_s * rate_hz))
        self._t = np.full(self.capacity, np.nan)
        self._p = np.full((self.capacity, 3), np.nan)
        self._d = np.full((self.capacity, 3), np.nan)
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
            position = as_float(position, (3,), "position")
            direction = as_float(direction, (3,), "direction")
        self._slot = slot
        i = self._head
        self._t[i] = now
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
        self._t[idx], self._p[idx], self._d[idx] = t[stored], p[stored], d[stored]
        self._head = int((self._head + stored.size) % self.capacity)
        self._count = min(self._count + stored.size, self.capacity)
        return int(keep.size)

    def _order(self) -> IntArray:
        start = self._head - self._count
        return (start + np.arange(self._count)) % self.capacity

    def times(self) -> FloatArray:
        """(K,) sample times, oldest first."""
        return self._t[self._order()]

    def positions(self) -> FloatArray:
        """(K, 3) head positions, oldest first."""
        return self._p[self._order()]

    def directions(self) -> FloatArray:
        """(K, 3) lines of sight, oldest first."""
        return self._d[self._order()]

    def latest(self) -> tuple[float, FloatArray, FloatArray] | None:
        """The newest (time, position, direction), or None when empty."""
        if self._count == 0:
            return None
        i = (self._head - 1) % self.capacity
        return float(self._t[i]), self._p[i].copy(), self._d[i].copy()

    def window(self, t0: float, t1: float = np.inf) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Samples with t0 <= time <= t1: (times, positions, directions), oldest first."""
        order = self._order()
        t = self._t[order]
        lo, hi = np.searchsorted(t, t0, "left"), np.searchsorted(t, t1, "right")
        sel = order[lo:hi]
        return self._t[sel], self._p[sel], self._d[sel]

    def at(self, times: Any) -> tuple[FloatArray, FloatArray, BoolArray]:
        """For each query time, the newest sample at or before it: (positions, directions,
        found); rows not found (before the oldest sample) are NaN."""
        q = np.atleast_1d(np.asarray(times, dtype=np.float64))
        order = self._order()
        if order.size == 0:
            nan = np.full((q.size, 3), np.nan)
            return nan, nan.copy(), np.zeros(q.size, dtype=np.bool_)
        j = np.searchsorted(self._t[order], q, "right") - 1
        found = j >= 0
        sel = order[np.maximum(j, 0)]
        pos = np.where(found[:, None], self._p[sel], np.nan)
        dirs = np.where(found[:, None], self._d[sel], np.nan)
        return pos, dirs, found
