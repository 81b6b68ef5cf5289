"""The plain NumPy/Python ``gaze_focus`` that the native core replaced (main's
``actors/gaze/gazefocus.py`` at c4659aa), kept as the test oracle of
``eica_async._native``; its parameters and events are the product's own."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from actors.gaze._arrays import as_float, is_float3
from actors.gaze.gazefocus import GazeFocus, GazeFocusParams

_DEFAULT = GazeFocusParams()


def _vec3(value: Any, what: str) -> tuple[float, float, float]:
    """A 3-vector as plain floats; tuples of floats (as messages carry them) pass as they are."""
    if is_float3(value):
        return value  # type: ignore[no-any-return]
    a, b, c = as_float(value, (3,), what).tolist()
    return a, b, c


def gaze_focus(
    position: Any, direction: Any, targets: Any = None, params: GazeFocusParams | None = None
) -> GazeFocus:
    """The gaze focus of one head: position (3,), line of sight (3,), scene points (M, 3).
    The same as one row of `gaze_focus_batch`, written for the per-call cost: a handful of
    scene points is cheaper in Python floats than in a chain of numpy calls."""
    p = params or _DEFAULT
    px, py, pz = _vec3(position, "position")
    dx, dy, dz = _vec3(direction, "direction")
    norm = math.sqrt(dx * dx + dy * dy + dz * dz)
    if norm > 0.0:
        ux, uy, uz = dx / norm, dy / norm, dz / norm
    else:  # no direction: no point along it either (numpy's 0/0 without the warning)
        ux = uy = uz = math.nan
    if targets is None:
        return _fallback(px, py, pz, ux, uy, uz, p)
    best, best_ang, best_depth = -1, math.inf, 0.0
    tol, min_depth = p.angular_tolerance, p.min_depth
    for k, (x, y, z) in enumerate(_rows3(targets)):
        rx, ry, rz = x - px, y - py, z - pz
        depth = rx * ux + ry * uy + rz * uz
        if depth < min_depth:
            continue
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        if r == 0.0:
            continue  # the head itself: no direction to it (NaN in the batch form)
        ang = math.acos(min(max(depth / r, -1.0), 1.0))
        if ang <= tol and ang < best_ang:  # NaN angles fail the first test
            best, best_ang, best_depth = k, ang, depth
    if best < 0:
        return _fallback(px, py, pz, ux, uy, uz, p)
    point = np.array([px + best_depth * ux, py + best_depth * uy, pz + best_depth * uz])
    return GazeFocus(point, best, best_ang)


def _rows3(targets: Any) -> list[tuple[float, float, float]] | list[list[float]]:
    """Scene points (M, 3) as rows of plain floats: a non-empty list of float 3-tuples (as the
    Gaze-Map process builds it) as it is, anything else checked and converted."""
    if type(targets) is list and targets and all(is_float3(t) for t in targets):
        return targets
    scene = targets if isinstance(targets, np.ndarray) and targets.dtype == np.float64 and \
        targets.ndim == 2 and targets.shape[1] == 3 else as_float(targets, (None, 3), "targets")
    rows: list[list[float]] = scene.tolist()
    return rows


def _fallback(px: float, py: float, pz: float, ux: float, uy: float, uz: float,
              p: GazeFocusParams) -> GazeFocus:
    d = p.fallback_distance
    return GazeFocus(np.array([px + d * ux, py + d * uy, pz + d * uz]), -1, math.nan)
