"""The point of the human's current gaze focus, g(i) of Algorithm 4.

[choice] The head's line of sight is a ray; its depth is unknown. When the ray passes
within `angular_tolerance` of one of the known scene points (the machine's parts, and the
robot's head if the caller lists it), the focus is the point of the ray nearest to the one
it passes closest in angle; otherwise it is the point `fallback_distance` along the ray.
The nearest ray point, not the scene point itself, is used so that the gaze map sees the
head's real scatter (and its noise) and not a snapped, cleaned-up location; the scene
point only fixes the depth. With no scene points at all (the paper's knowledge-blind robot)
every focus lies on a sphere around the head, which still separates places by direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from actors.gaze._arrays import FloatArray, IntArray, as_float, is_float3
from actors.gaze.errors import require
from eica_async import native as _native


@dataclass(frozen=True, slots=True)
class GazeFocusParams:
    """How the gaze focus point is found along the head's line of sight."""

    angular_tolerance: float = math.radians(15.0)
    """rad: a scene point this close in angle to the ray is the one looked at [choice: the head
    turns only part of the way to a gaze target, the eyes do the rest, typically 10-20 deg]."""
    fallback_distance: float = 1.0
    """m: focus depth along the ray when no scene point is near it (about the table's distance)."""
    min_depth: float = 0.1
    """m: scene points nearer than this along the ray (or behind the head) are not candidates."""

    def __post_init__(self) -> None:
        name = "GazeFocusParams"
        tol = self.angular_tolerance
        require(0.0 < tol < math.pi, name, "angular_tolerance", "in (0, pi)", tol)
        require(
            self.fallback_distance > 0.0, name, "fallback_distance", "> 0", self.fallback_distance
        )
        require(self.min_depth >= 0.0, name, "min_depth", ">= 0", self.min_depth)


@dataclass(frozen=True, slots=True, eq=False)
class GazeFocus:
    """One gaze focus: the point, which scene point it is on (-1: none) and the angle to it."""

    point: FloatArray
    target: int
    angle: float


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
    """The gaze focus of one head: position (3,), line of sight (3,), scene points (M, 3);
    the same as one row of `gaze_focus_batch`, computed by the native core."""
    p = params or _DEFAULT
    point, target, angle = _native.gaze_focus(
        _vec3(position, "position"), _vec3(direction, "direction"),
        [] if targets is None else _rows3(targets),
        p.angular_tolerance, p.fallback_distance, p.min_depth)
    return GazeFocus(np.array(point), target, angle)


def _rows3(targets: Any) -> list[tuple[float, float, float]]:
    """Scene points (M, 3) as rows of plain floats: a list of float 3-tuples (as the Gaze-Map
    process builds it) as it is, anything else checked and converted."""
    if type(targets) is list and all(is_float3(t) for t in targets):
        return targets
    scene = as_float(targets, (None, 3), "targets")
    return [(a, b, c) for a, b, c in scene.tolist()]


def gaze_focus_batch(
    positions: Any, directions: Any, targets: Any = None, params: GazeFocusParams | None = None
) -> tuple[FloatArray, IntArray, FloatArray]:
    """Gaze focus for F heads at once: (points (F, 3), target index (F,) with -1 for none,
    angle to the target (F,), NaN for none). Rows with a NaN pose give NaN points."""
    p = params or GazeFocusParams()
    pos = as_float(positions, (None, 3), "positions")
    dirs = as_float(directions, (pos.shape[0], 3), "directions")
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    points = pos + p.fallback_distance * unit
    f = pos.shape[0]
    target = np.full(f, -1, dtype=np.int64)
    angle = np.full(f, np.nan)
    if targets is None:
        return points, target, angle
    scene = as_float(targets, (None, 3), "targets")
    if scene.shape[0] == 0:
        return points, target, angle
    rel = scene[None] - pos[:, None]  # (F, M, 3)
    depth = np.einsum("fmk,fk->fm", rel, unit)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = depth / np.linalg.norm(rel, axis=2)
    ang = np.arccos(np.clip(cos, -1.0, 1.0))
    ang = np.where((depth >= p.min_depth) & (ang <= p.angular_tolerance), ang, np.inf)
    best = np.argmin(ang, axis=1)
    rows = np.arange(f)
    hit = np.isfinite(ang[rows, best])
    near = pos + depth[rows, best][:, None] * unit
    points = np.where(hit[:, None], near, points)
    target = np.where(hit, best, -1)
    angle = np.where(hit, ang[rows, best], np.nan)
    return points, target, angle
