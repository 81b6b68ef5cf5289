"""The test oracles of ``actors/gaze/attention.py``: its NumPy 3-vector helpers and index-tip
mean as they were before they became plain floats (main at bd63f42), and `GazeInference` in
plain Python as it was before it moved into the native core (main at 9989772,
docs/decisions/0212), with the plain-float Rodrigues rotation it used; the plain-float 3-vector
helpers and `attended_focus`'s arc search as they were before the arc search moved into the
native core (main at e0e9e95, docs/decisions/0213), but for one product: the arc's offset is
summed in plain floats where that code called `np.dot` (the native core's order; they agree to
rounding, `test_gaze_attention_vectors`); `pointed_part` and `attended_focus`'s composition
(the arc search, the hand test, the snap) as they were before they moved into the native core
(main at 044f035, docs/decisions/0219), on the native gaze focus and arc search their oracles
above and in ``test_gaze_native_kernels`` hold, with the squares written as products (the
native core's; ``x ** 2`` is libm's ``pow``, which may round otherwise)."""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from actors.gaze.attention import L_INDEX, R_INDEX, AttentionParams, Vec, _unit3
from actors.gaze.messages import MarkerFrame
from eica_async import native as _native


def index_tips(frames: list[MarkerFrame]) -> list[Vec]:
    out: list[Vec] = []
    for i in (L_INDEX, R_INDEX):
        seen = [f.positions[i] for f in frames if f.valid[i]]
        if seen:
            x, y, z = np.mean(np.asarray(seen, dtype=np.float64), axis=0).tolist()
            out.append((x, y, z))
    return out


def unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0.0 else np.full(3, math.nan)


def norm(v: np.ndarray) -> float:
    return float(np.linalg.norm(v))


def angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.acos(min(1.0, max(-1.0, float(np.dot(a, b)))))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.cross(a, b)


def rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.asarray(v * c + np.cross(axis, v) * s + axis * float(np.dot(axis, v)) * (1 - c))


def rotate_floats(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues in plain floats, in numpy's order of operations: v turned by `angle` about
    unit `axis`."""
    c, s = math.cos(angle), math.sin(angle)
    vx, vy, vz = v.tolist()
    kx, ky, kz = axis.tolist()
    d, q = kx * vx + ky * vy + kz * vz, 1 - c  # numpy's order: ((k * d) * q)
    return np.array((vx * c + (ky * vz - kz * vy) * s + kx * d * q,
                     vy * c + (kz * vx - kx * vz) * s + ky * d * q,
                     vz * c + (kx * vy - ky * vx) * s + kz * d * q))


class GazeInference:
    """The estimate of the explainer's line of sight from his head's, step by step."""

    def __init__(self, params: AttentionParams | None = None) -> None:
        self.params = params or AttentionParams()
        self._rest: np.ndarray | None = None  # where the head rested before this movement
        self._moving = False
        self._history: deque[tuple[float, np.ndarray]] = deque()
        self._axis = np.zeros(3)  # the eyes' offset: a rotation about this unit axis ...
        self._offset = 0.0  # ... by this angle (rad), applied to the head's line of sight
        self.movements = 0
        self.undone = 0
        self._before: tuple[np.ndarray, float] = (self._axis, self._offset)
        p = self.params
        self._scores = np.zeros(len(p.scales))  # decayed sums of capped angles per scale
        self._scores_t = math.nan
        self.scale = p.prior_scale

    def step(self, now: float, direction: Any, noise: float = 1.0) -> np.ndarray:
        h = _unit(np.asarray(direction, dtype=np.float64))
        if not np.all(np.isfinite(h)):
            return h
        p = self.params
        if not p.enabled:
            return h
        scale = max(1.0, noise if math.isfinite(noise) else 1.0) ** p.noise_exponent
        min_move, settle = p.min_move * scale, p.settle_angle * scale
        self._remember(now, h)
        if self._rest is None:
            self._rest = h
        moved = _angle(self._rest, h)
        if not self._moving and moved > min_move:
            self._moving = True
            self.movements += 1
            self._before = (self._axis, self._offset)
        if self._moving:
            self._set_offset(self._rest, h)
            if self._settled(settle):
                self._moving = False
                if p.confirm and moved <= min_move:
                    self._axis, self._offset = self._before  # noise, not a gaze shift
                    self.movements -= 1
                    self.undone += 1
                self._rest = h
        elif self._settled(settle):
            self._rest = h  # resting: follow the head's slow drift
        return self.estimate(h)

    def estimate(self, h: np.ndarray) -> np.ndarray:
        if self._offset == 0.0 or self.scale == 0.0:
            return h
        return rotate_floats(h, self._axis, self._offset * self.scale)

    @property
    def resting(self) -> bool:
        return not self._moving

    def evidence(self, now: float, direction: Any, seen: np.ndarray) -> None:
        p = self.params
        if not (p.enabled and p.adapt) or self._moving:
            return
        h = _unit(np.asarray(direction, dtype=np.float64))
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(seen))):
            return
        if not math.isnan(self._scores_t):
            self._scores *= 0.5 ** (max(0.0, now - self._scores_t) / p.evidence_half_life_s)
        self._scores_t = now
        for k, x in enumerate(p.scales):
            d = h if self._offset == 0.0 or x == 0.0 else rotate_floats(h, self._axis,
                                                                         self._offset * x)
            self._scores[k] += min(_angle(d, seen), p.evidence_cap)
        self.scale = float(p.scales[int(np.argmin(self._scores))])

    def _set_offset(self, start: np.ndarray, h: np.ndarray) -> None:
        p = self.params
        turn = _angle(start, h)
        axis = _cross(start, h)
        norm = _norm(axis)
        if norm < 1e-9:
            return
        self._axis = axis / norm
        self._offset = min(p.shift_for(turn) - turn, p.eye_range)

    def _remember(self, now: float, h: np.ndarray) -> None:
        hist = self._history
        hist.append((now, h))
        while len(hist) > 2 and now - hist[1][0] >= self.params.settle_s:
            hist.popleft()

    def _settled(self, settle_angle: float) -> bool:
        hist = self._history
        if hist[-1][0] - hist[0][0] < self.params.settle_s:
            return False
        return _angle(hist[0][1], hist[-1][1]) < settle_angle


# --- the plain-float helpers and the arc search (main at e0e9e95) -------------------------


def _unit(v: np.ndarray) -> np.ndarray:
    x, y, z = v.tolist()
    return np.array(_unit3(x, y, z))


def _norm(v: np.ndarray) -> float:
    x, y, z = v.tolist()
    return math.sqrt(x * x + y * y + z * z)


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    ax, ay, az = a.tolist()
    bx, by, bz = b.tolist()
    return math.acos(min(1.0, max(-1.0, ax * bx + ay * by + az * bz)))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az = a.tolist()
    bx, by, bz = b.tolist()
    return np.array((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx))


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    ax, ay, az = a.tolist()
    bx, by, bz = b.tolist()
    return ax * bx + ay * by + az * bz


def arc_focus(position: Any, head: Any, est: Any, targets: Any, tolerance: float
              ) -> tuple[int, float]:
    """The target nearest in angle to the great-circle arc from `head` to `est` (both seen
    from `position`), if within `tolerance`: (index, angle); (-1, NaN) for none."""
    a = _unit(np.asarray(head, dtype=np.float64))
    b = _unit(np.asarray(est, dtype=np.float64))
    span = _angle(a, b)
    n = _cross(a, b)
    nn = _norm(n)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))) or nn < 1e-9:
        return -1, math.nan
    n /= nn
    pos = np.asarray(position, dtype=np.float64)
    best, best_d = -1, tolerance
    for k, t in enumerate(np.asarray(targets, dtype=np.float64).reshape(-1, 3)):
        u = _unit(t - pos)
        if not np.all(np.isfinite(u)):
            continue
        off = _dot(u, n)
        proj = _unit(u - off * n)
        if abs(_angle(a, proj) + _angle(proj, b) - span) < 1e-6:
            d = math.asin(min(1.0, abs(off)))  # beside the arc
        else:
            d = min(_angle(u, a), _angle(u, b))  # past one of its ends
        if d <= best_d:
            best, best_d = k, d
    return (best, best_d) if best >= 0 else (-1, math.nan)


def pointed_part(tips: list[Vec], parts: list[Vec], radius: float) -> int:
    best, best_d = -1, radius
    for tx, ty, tz in tips:
        for k, (x, y, z) in enumerate(parts):
            dx, dy, dz = tx - x, ty - y, tz - z
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            if d <= best_d:
                best, best_d = k, d
    return best


def attended_focus(pos: Vec, est: Vec, rows: list[Vec], n_parts: int, pointed: int,
                   params: AttentionParams, focus_params: Any, head: Vec | None
                   ) -> tuple[Vec, int, float]:
    point, target, angle = _native.gaze_focus(
        pos, est, rows, focus_params.angular_tolerance, focus_params.fallback_distance,
        focus_params.min_depth)
    if target < 0 and params.arc_search and head is not None and rows:
        k, d = _native.arc_focus(pos, head, est, rows, focus_params.angular_tolerance)
        if k >= 0:
            point, target, angle = rows[k], k, d
    if pointed < 0 or pointed >= n_parts or target == pointed:
        return _snapped(point, target, angle, rows) if params.snap else (point, target, angle)
    px, py, pz = pos
    x, y, z = rows[pointed]
    rx, ry, rz = x - px, y - py, z - pz
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    depth = rx * est[0] + ry * est[1] + rz * est[2]
    if r == 0.0 or depth <= 0.0:
        return point, target, angle
    ang = math.acos(min(1.0, depth / r))
    if ang > params.hand_tolerance:
        return _snapped(point, target, angle, rows) if params.snap else (point, target, angle)
    return (x, y, z), pointed, ang


def _snapped(point: Vec, target: int, angle: float, rows: list[Vec]
             ) -> tuple[Vec, int, float]:
    return (point, target, angle) if target < 0 else (rows[target], target, angle)
