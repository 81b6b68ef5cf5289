"""The plain NumPy/Python ``GazeMap`` that the native core replaced (main's
``actors/gaze/gazemap.py`` at c4659aa), kept as the test oracle of
``eica_async._native``; its parameters and events are the product's own."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from actors.gaze._arrays import FloatArray, as_float
from actors.gaze.errors import GazeInputError
from actors.gaze.gazemap import Component, GazeComponents, GazeEvent, GazeMapParams

_NORM = (2.0 * math.pi) ** 1.5
_RESCALE_BELOW = 1e-100


class GazeMap:
    """Algorithm 4's state and step; time is passed in."""

    def __init__(self, params: GazeMapParams | None = None) -> None:
        self.params = p = params or GazeMapParams()
        cap = p.max_components
        self._w = np.zeros(cap)
        self._mu = np.zeros((cap, 3))
        self._sigma = np.zeros(cap)
        self._peak = np.zeros(cap)
        self._neg_half_inv_s2 = np.zeros(cap)
        self._wr = np.zeros(cap)
        self._t = np.zeros(cap)
        self._ids = np.zeros(cap, dtype=np.int64)
        self._n = 0
        self._next_id = 0
        # True weights are stored * scale: decay multiplies one float, not the array.
        self._scale = 1.0
        self._scale_r = 1.0
        self._min_stored = math.inf
        self._run = _Run()
        self.last_component: int | None = None
        """id of the component the last fixation created or reinforced."""
        self.rejected_inputs = 0
        """count of foci that were not finite 3-vectors (treated as no focus)."""
        self.spread_scale = 1.0
        """new components start at ``sigma0`` times this (capped at ``sigma_max``): the caller
        widens them when the gaze focus is known to be noisier than a clean measurement."""

    def __len__(self) -> int:
        return self._n

    def step(self, focus: Any, now: float) -> GazeEvent:
        """One loop of Algorithm 4 with gaze focus g(i) (3,) or None (no focus: the run ends)."""
        event = GazeEvent.NONE
        xyz = self._point(focus)
        if xyz is None:
            self._run.reset()
        elif self._run.extend(xyz, self.params.epsilon):
            event = GazeEvent.GATHERING
            if self._run.passes >= self.params.nu:
                event = self._fixate(self._run.mean(), now)
        self._decay()
        return event

    def _point(self, focus: Any) -> tuple[float, float, float] | None:
        if focus is None:
            return None
        try:
            arr = focus if isinstance(focus, np.ndarray) else as_float(focus, (3,), "focus")
            if arr.shape != (3,):
                raise GazeInputError(f"focus: expected shape (3,), got {arr.shape}")
            x, y, z = (float(v) for v in arr.tolist())
        except (GazeInputError, TypeError, ValueError):
            self.rejected_inputs += 1
            return None
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            self.rejected_inputs += 1
            return None
        return x, y, z

    def _fixate(self, h: FloatArray, now: float) -> GazeEvent:
        n, p = self._n, self.params
        if n == 0:
            self._add(h, now)
            return GazeEvent.CREATED
        w = self._w[:n]
        diff = self._mu[:n] - h
        d2 = np.einsum("ij,ij->i", diff, diff)
        # The scale multiplies both sides of the test, so stored weights do.
        rho = float(np.dot(w * self._peak[:n], np.exp(d2 * self._neg_half_inv_s2[:n])))
        if rho < p.delta0 * float(w.sum()):
            self._add(h, now)
            return GazeEvent.CREATED
        k = int(np.argmin(d2))
        d = math.sqrt(float(d2[k]))
        s = float(self._sigma[k])
        self._w[k] += p.eta_w * math.exp(-0.5 * d * d / (s * s)) / self._scale
        self._wr[k] = self._next_recency()
        self._t[k] = now
        if d < p.d0:
            self._set_sigma(k, min(p.sigma_max, s + p.eta_sigma * d))
        else:
            self._mu[k] += p.eta_mu * (h - self._mu[k])
        self._min_stored = float(self._w[:n].min())
        self.last_component = int(self._ids[k])
        return GazeEvent.UPDATED

    def _next_recency(self) -> float:
        top = float(self._wr[: self._n].max()) * self._scale_r if self._n else 0.0
        return (top + self.params.recency_step) / self._scale_r

    def _add(self, h: FloatArray, now: float) -> None:
        p = self.params
        if self._n == p.max_components:
            self._remove(int(np.argmin(self._w[: self._n])))
        wr = self._next_recency()
        k = self._n
        self._w[k], self._mu[k] = p.w0 / self._scale, h
        scale = self.spread_scale
        self._set_sigma(k, p.sigma0 if scale <= 1.0 else min(p.sigma_max, p.sigma0 * scale))
        self._wr[k], self._t[k], self._ids[k] = wr, now, self._next_id
        self.last_component = self._next_id
        self._next_id += 1
        self._n += 1
        self._min_stored = float(self._w[: self._n].min())

    def _set_sigma(self, k: int, sigma: float) -> None:
        # The Gaussian's per-component constants, kept beside sigma so a step reuses them.
        self._sigma[k] = sigma
        self._peak[k] = 1.0 / (_NORM * sigma**3)
        self._neg_half_inv_s2[k] = -0.5 / (sigma * sigma)

    def _remove(self, k: int) -> None:
        last = self._n - 1
        arrays = (self._w, self._mu, self._sigma, self._peak, self._neg_half_inv_s2, self._wr)
        for arr in (*arrays, self._t, self._ids):
            arr[k] = arr[last]
        self._n = last
        self._min_stored = float(self._w[:last].min()) if last else math.inf

    def _decay(self) -> None:
        p = self.params
        self._scale *= 1.0 - p.beta
        self._scale_r *= 1.0 - p.beta_r
        if self._scale < _RESCALE_BELOW:
            self._w[: self._n] *= self._scale
            self._min_stored *= self._scale
            self._scale = 1.0
        if self._scale_r < _RESCALE_BELOW:
            self._wr[: self._n] *= self._scale_r
            self._scale_r = 1.0
        while self._n and self._min_stored * self._scale < p.min_weight:
            self._remove(int(np.argmin(self._w[: self._n])))

    # -- queries ---------------------------------------------------------------------------

    def components(self) -> GazeComponents:
        """All components as arrays (copies)."""
        n = self._n
        return GazeComponents(
            ids=self._ids[:n].copy(),
            w=self._w[:n] * self._scale,
            mu=self._mu[:n].copy(),
            sigma=self._sigma[:n].copy(),
            w_r=self._wr[:n] * self._scale_r,
            t=self._t[:n].copy(),
        )

    def _component(self, k: int) -> Component:
        return Component(
            id=int(self._ids[k]),
            w=float(self._w[k]) * self._scale,
            mu=self._mu[k].copy(),
            sigma=float(self._sigma[k]),
            w_r=float(self._wr[k]) * self._scale_r,
            t=float(self._t[k]),
        )

    def strongest(self) -> Component | None:
        """The component of greatest spatial weight (argmax w), None when the map is empty."""
        return self._component(int(np.argmax(self._w[: self._n]))) if self._n else None

    def most_recent(self) -> Component | None:
        """The component of greatest temporal weight (argmax w_r), None when empty."""
        return self._component(int(np.argmax(self._wr[: self._n]))) if self._n else None

    def strongest_id(self) -> int:
        """``strongest().id`` without building the component; -1 when the map is empty."""
        return int(self._ids[int(np.argmax(self._w[: self._n]))]) if self._n else -1

    def most_recent_id(self) -> int:
        """``most_recent().id`` without building the component; -1 when the map is empty."""
        return int(self._ids[int(np.argmax(self._wr[: self._n]))]) if self._n else -1

    def max_weight(self) -> float:
        """The greatest spatial weight, 0 when the map is empty."""
        return float(self._w[: self._n].max()) * self._scale if self._n else 0.0

    def total_weight(self) -> float:
        """sum_k w_k."""
        return float(self._w[: self._n].sum()) * self._scale

    def density(self, points: Any) -> FloatArray:
        """rho at each of the points (Q, 3): the weighted isotropic Gaussian mixture."""
        q = as_float(points, (None, 3), "points")
        n = self._n
        w, mu, s = self._w[:n] * self._scale, self._mu[:n], self._sigma[:n]
        d2 = ((q[:, None, :] - mu[None]) ** 2).sum(axis=2)
        dens: FloatArray = (w / (_NORM * s**3) * np.exp(-0.5 * d2 / s**2)).sum(axis=1)
        return dens


class _Run:
    """The current run of foci: the weighted sum (weights j + 1) for the fixation test, the
    plain sum for H_g, and how many consecutive points passed the test. Plain floats: a
    3-vector is cheaper in Python arithmetic than in numpy."""

    __slots__ = ("count", "passes", "sw", "sx", "sy", "sz", "wx", "wy", "wz")

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.count = 0
        self.passes = 0
        self.sw = 0.0
        self.sx = self.sy = self.sz = 0.0
        self.wx = self.wy = self.wz = 0.0

    def extend(self, xyz: tuple[float, float, float], epsilon: float) -> bool:
        """Test g(i) against the weighted mean of g(0..i-1) and add it; False when the point
        broke the run. [choice] The breaking point starts the next run as its g(0), so a
        saccade to a new place does not lose a step."""
        x, y, z = xyz
        if self.count:
            sw = self.sw
            dx, dy, dz = x - self.wx / sw, y - self.wy / sw, z - self.wz / sw
            if dx * dx + dy * dy + dz * dz >= epsilon * epsilon:
                self.reset()
                self._add(x, y, z)
                return False
            self.passes += 1
        self._add(x, y, z)
        return self.count > 1

    def _add(self, x: float, y: float, z: float) -> None:
        self.count += 1
        k = float(self.count)  # the box's weight j + 1 for g(j), j = count - 1
        self.sw += k
        self.wx += k * x
        self.wy += k * y
        self.wz += k * z
        self.sx += x
        self.sy += y
        self.sz += z

    def mean(self) -> FloatArray:
        c = float(self.count)
        return np.array([self.sx / c, self.sy / c, self.sz / c])
