"""Human-Head's step around the fit in plain Python and NumPy, as main's
``actors/gaze/perception.py`` had it at c4659aa before the native core
(``eica_async._native.HeadStream``) took it over: the frames' mean, the pose held through
frames that give none, the fit residual's running average and the two-stage low-pass. Kept
as the test oracle; the fit itself is the native one (``oracle_headtracker`` checks it)."""

from __future__ import annotations

import math

import numpy as np

from actors.gaze.headpose import HeadFitParams
from actors.gaze.headtracker import HeadTracker, polar_rotation

Vec3 = tuple[float, float, float]
_SUM = np.add.reduce


def mean_head(positions: list[np.ndarray], valid: list[np.ndarray], n: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """Per head marker (the first ``n``), the mean of its valid samples, and which have one."""
    if len(positions) == 1:
        return positions[0][:n], valid[0][:n]
    pos = np.array(positions)[:, :n].astype(np.float64)
    ok = np.array(valid)[:, :n]
    count = _SUM(ok, axis=0)
    total = _SUM(np.where(ok[..., None], pos, 0.0), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / count[:, None]
    return mean, count > 0


def blend_direction(old: Vec3, new: Vec3, a: float) -> Vec3:
    (du, dv, dw), (u, v, w) = old, new
    du, dv, dw = du + a * (u - du), dv + a * (v - dv), dw + a * (w - dw)
    d3 = np.array((du, dv, dw))
    norm = math.sqrt(d3.dot(d3)) or 1.0
    return (du / norm, dv / norm, dw / norm)


def line_of_sight(cross: np.ndarray) -> Vec3:
    u, v, w = polar_rotation(cross)[:, 0].tolist()
    return (u, v, w)


class OracleHumanHead:
    """The old step's numbers: ``step`` returns what ``HeadStream.step`` returns."""

    def __init__(self, layout: np.ndarray, fit: HeadFitParams, *, stale_after_s: float = 0.5,
                 smoothing_s: float = 0.3, noise_ref_m: float = 0.0,
                 max_smoothing_s: float = 1.0, noise_window_s: float = 1.0,
                 smooth_cross: bool = True) -> None:
        self.tracker = HeadTracker(layout, fit)
        self.n = layout.shape[0]
        self.stale_after_s, self.smoothing_s, self.noise_ref_m = (stale_after_s, smoothing_s,
                                                                  noise_ref_m)
        self.max_smoothing_s, self.noise_window_s = max_smoothing_s, noise_window_s
        self.smooth_cross = smooth_cross
        self.filtered: tuple[Vec3, Vec3, float] | None = None
        self.cross: np.ndarray | None = None
        self.residual: tuple[float, float] | None = None

    def step(self, positions: list[np.ndarray], valid: list[np.ndarray], now: float
             ) -> tuple[float, tuple[Vec3, Vec3] | None] | None:
        observed, ok = mean_head(positions, valid, self.n)
        pose = self.tracker.update(observed, ok, now)
        if pose is None:
            return None
        if now - pose.time > self.stale_after_s:
            return (pose.time, None)
        fit = self.tracker.last_fit
        if fit is not None and fit.pose is pose:
            self.track_residual(fit.rms, now)
        cross = self.tracker.cross if self.smooth_cross else None
        x, y, z = pose.position.tolist()
        u, v, w = pose.direction.tolist()
        return (pose.time, self.smooth((x, y, z), (u, v, w), cross, now))

    def noise_ratio(self) -> float:
        ref = self.noise_ref_m
        if ref <= 0.0 or self.residual is None or self.residual[0] <= ref:
            return 1.0
        return self.residual[0] / ref

    def track_residual(self, rms: float, now: float) -> None:
        if not math.isfinite(rms):
            return
        window = self.noise_window_s
        if self.residual is None or window <= 0.0:
            self.residual = (rms, now)
            return
        avg, t0 = self.residual
        a = 1.0 - math.exp(-max(0.0, now - t0) / window)
        self.residual = (avg + a * (rms - avg), now)

    def smooth(self, position: Vec3, direction: Vec3, cross: np.ndarray | None, now: float
               ) -> tuple[Vec3, Vec3]:
        x, y, z = position
        tau = min(self.max_smoothing_s, self.smoothing_s * self.noise_ratio())
        if tau <= 0.0 or self.filtered is None:
            self.cross = None if cross is None else cross.copy()
            d = line_of_sight(cross) if cross is not None else direction
            self.filtered = ((x, y, z), d, now)
            return (x, y, z), d
        (px, py, pz), old, t0 = self.filtered
        a = 1.0 - math.exp(-max(0.0, now - t0) / tau)
        pos = (px + a * (x - px), py + a * (y - py), pz + a * (z - pz))
        if cross is not None and self.cross is not None:
            half = 1.0 - math.exp(-max(0.0, now - t0) / (0.5 * tau))
            self.cross += half * (cross - self.cross)
            d = blend_direction(old, line_of_sight(self.cross), half)
        else:
            d = blend_direction(old, direction, a)
        self.filtered = (pos, d, now)
        return pos, d
