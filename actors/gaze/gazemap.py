"""Gaze-Map: Algorithm 4, a spatial and temporal map of where the human looks.

Each step takes the current gaze focus g(i). A run of foci whose every new point lies
within `epsilon` of the run's weighted running mean (later points weigh more) for `nu`
steps is a fixation, at H_g = the run's mean. A fixation where the mixture's density
rho(H_g) = sum_k w_k N(H_g; mu_k, sigma_k^2 I3) is under delta0 * sum_k w_k opens a new
component; otherwise it reinforces the NEAREST component: its weight grows, it becomes
the most recent (w_r = max w_r + 0.5), and it either widens (when H_g is within d0 of its
mean) or its mean moves toward H_g. Every step all weights decay by (1 - beta).

The spec's corrections are applied: a new component is added (union, not intersection),
the nearest component is argmin (not argmax) of the distance, the Gaussian's normaliser is
(2 pi)^1.5 sigma^3 and its exponent divides by sigma^2.

[choice] A fixation keeps firing on every step while it lasts (the box's test sits inside
the loop), so a place's weight measures dwell time, not the number of glances.

The step is the native core's (``native/src/gazemap.rs``). The default rates assume the map
steps at about 20 Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from actors.gaze._arrays import FloatArray, IntArray, as_float, is_float3
from actors.gaze.errors import GazeInputError, require
from eica_async import native as _native


@dataclass(frozen=True, slots=True)
class GazeMapParams:
    """All of Algorithm 4's parameters; rates are per step (nominally 20 steps a second)."""

    epsilon: float = 0.08
    """m: a focus this close to the run's weighted mean continues a fixation (head jitter at
    ~1 m is a few cm; a glance between parts of the machine moves farther)."""
    nu: int = 6
    """steps the test must hold before a run is a fixation (0.3 s at 20 Hz, about the shortest
    human fixation)."""
    w0: float = 1.0
    """spatial weight of a new component (the unit of weight: one fixation step)."""
    sigma0: float = 0.05
    """m: spread of a new component, about the size of a button or the knob."""
    delta0: float = 5.0
    """1/m^3: rho(H_g) / sum w under this means a new place [choice: a lone component of spread
    sigma0 (peak density 508/m^3) claims fixations out to about 3 sigma0]."""
    eta_w: float = 1.0
    """weight gain of a reinforced component: eta(d) = eta_w exp(-d^2 / 2 sigma^2) [choice: a
    fixation on the component's centre adds one unit, a far one less]."""
    d0: float = 0.05
    """m: a fixation nearer than this to the component's mean widens it; farther moves it."""
    eta_sigma: float = 0.01
    """spread growth: sigma += eta_sigma * d [choice: the box's sigma + eta_sigma(d), linear]."""
    sigma_max: float = 0.15
    """m: spreads stop growing here [choice: bounds the growth-only rule; a large object]."""
    eta_mu: float = 0.05
    """mean step: mu += eta_mu (H_g - mu) [choice: the box adds eta_mu(d) along H_g - mu]."""
    beta: float = 0.02
    """decay of every spatial weight per step (half-life ~1.7 s at 20 Hz: the map follows what
    is important now, as the paper asks)."""
    beta_r: float = 0.0
    """decay of the temporal weights w_r per step [choice: none; only their order matters
    (most recent = argmax), and a uniform decay would not change it]."""
    recency_step: float = 0.5
    """w_r of a visited component = max w_r + this (the box's 0.5)."""
    max_components: int = 32
    """capacity; a new place at capacity replaces the weakest component [choice]."""
    min_weight: float = 1e-3
    """components whose weight decays under this are dropped [choice: one unit of weight left
    unvisited goes in ~17 s at 20 Hz]."""

    def __post_init__(self) -> None:
        n = "GazeMapParams"
        for key in ("epsilon", "w0", "sigma0", "delta0", "eta_w", "sigma_max", "recency_step"):
            require(getattr(self, key) > 0.0, n, key, "> 0", getattr(self, key))
        for key in ("d0", "eta_sigma", "min_weight"):
            require(getattr(self, key) >= 0.0, n, key, ">= 0", getattr(self, key))
        require(self.nu >= 1, n, "nu", ">= 1", self.nu)
        require(0.0 <= self.eta_mu <= 1.0, n, "eta_mu", "in [0, 1]", self.eta_mu)
        require(0.0 <= self.beta < 1.0, n, "beta", "in [0, 1)", self.beta)
        require(0.0 <= self.beta_r < 1.0, n, "beta_r", "in [0, 1)", self.beta_r)
        require(self.sigma_max >= self.sigma0, n, "sigma_max", ">= sigma0", self.sigma_max)
        require(self.max_components >= 1, n, "max_components", ">= 1", self.max_components)


class GazeEvent(Enum):
    """What one step did."""

    NONE = "none"
    """no focus, or a focus that broke the run (a saccade): a new run starts"""
    GATHERING = "gathering"
    """the focus continues a run that is not yet a fixation"""
    CREATED = "created"
    """a fixation at a new place: a component was added"""
    UPDATED = "updated"
    """a fixation at a known place: its nearest component was reinforced"""


@dataclass(frozen=True, slots=True, eq=False)
class Component:
    """One component: a stable id, spatial weight, mean, spread, temporal weight, last visit."""

    id: int
    w: float
    mu: FloatArray
    sigma: float
    w_r: float
    t: float


@dataclass(frozen=True, slots=True, eq=False)
class GazeComponents:
    """All components as arrays (K rows), a snapshot."""

    ids: IntArray
    w: FloatArray
    mu: FloatArray
    sigma: FloatArray
    w_r: FloatArray
    t: FloatArray


class GazeMap:
    """Algorithm 4's state and step; time is passed in. The arithmetic is the native core's
    (``eica_async._native.GazeMap``); this class checks the foci and gives the results
    their Python types."""

    def __init__(self, params: GazeMapParams | None = None) -> None:
        self.params = p = params or GazeMapParams()
        self._core = _native.GazeMap(
            epsilon=p.epsilon, nu=p.nu, w0=p.w0, sigma0=p.sigma0, delta0=p.delta0,
            eta_w=p.eta_w, d0=p.d0, eta_sigma=p.eta_sigma, sigma_max=p.sigma_max,
            eta_mu=p.eta_mu, beta=p.beta, beta_r=p.beta_r, recency_step=p.recency_step,
            max_components=p.max_components, min_weight=p.min_weight)
        self.rejected_inputs = 0
        """count of foci that were not finite 3-vectors (treated as no focus)."""

    @property
    def last_component(self) -> int | None:
        """id of the component the last fixation created or reinforced."""
        return self._core.last_component

    @property
    def spread_scale(self) -> float:
        """new components start at ``sigma0`` times this (capped at ``sigma_max``): the caller
        widens them when the gaze focus is known to be noisier than a clean measurement."""
        return self._core.spread_scale

    @spread_scale.setter
    def spread_scale(self, value: float) -> None:
        self._core.spread_scale = float(value)

    def __len__(self) -> int:
        return len(self._core)

    def step(self, focus: Any, now: float) -> GazeEvent:
        """One loop of Algorithm 4 with gaze focus g(i) (3,) or None (no focus: the run ends)."""
        return _EVENTS[self._core.step(self._point(focus), now)]

    def _point(self, focus: Any) -> tuple[float, float, float] | None:
        if focus is None:
            return None
        if is_float3(focus):  # as messages and the gaze focus carry it
            x, y, z = focus
            if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
                return focus  # type: ignore[no-any-return]
            self.rejected_inputs += 1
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

    # -- queries ---------------------------------------------------------------------------

    def components(self) -> GazeComponents:
        """All components as arrays (copies)."""
        return GazeComponents(*self._core.components())

    def snapshot(self) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray,
                                int, int, float]:
        """What Gaze-Map publishes each step, in one call: (ids, w, mu, sigma, w_r) as
        `components`, then `strongest_id`, `most_recent_id` and `max_weight`."""
        core = self._core
        ids, w, mu, sigma, w_r, _ = core.components()
        strongest, recent = core.strongest(), core.most_recent()
        return (ids, w, mu, sigma, w_r, -1 if strongest is None else strongest[0],
                -1 if recent is None else recent[0], core.max_weight())

    def strongest(self) -> Component | None:
        """The component of greatest spatial weight (argmax w), None when the map is empty."""
        return _component(self._core.strongest())

    def most_recent(self) -> Component | None:
        """The component of greatest temporal weight (argmax w_r), None when empty."""
        return _component(self._core.most_recent())

    def strongest_id(self) -> int:
        """``strongest().id``; -1 when the map is empty."""
        c = self._core.strongest()
        return -1 if c is None else c[0]

    def most_recent_id(self) -> int:
        """``most_recent().id``; -1 when the map is empty."""
        c = self._core.most_recent()
        return -1 if c is None else c[0]

    def max_weight(self) -> float:
        """The greatest spatial weight, 0 when the map is empty."""
        return self._core.max_weight()

    def total_weight(self) -> float:
        """sum_k w_k."""
        return self._core.total_weight()

    def density(self, points: Any) -> FloatArray:
        """rho at each of the points (Q, 3): the weighted isotropic Gaussian mixture."""
        return self._core.density(as_float(points, (None, 3), "points"))


_EVENTS = (GazeEvent.NONE, GazeEvent.GATHERING, GazeEvent.CREATED, GazeEvent.UPDATED)


def _component(c: tuple[int, float, tuple[float, float, float], float, float, float] | None
               ) -> Component | None:
    if c is None:
        return None
    cid, w, mu, sigma, w_r, t = c
    return Component(id=cid, w=w, mu=np.array(mu), sigma=sigma, w_r=w_r, t=t)
