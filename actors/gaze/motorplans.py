"""The four motor plans as small explicit state machines.

Each plan's `step(now, inputs)` returns the point (x, y, z) the robot's head should look at,
or None when the plan has nothing to say (the actor then emits no action). `state` names
the current state; `transitions` counts state changes. All plans read one `PlanInputs`
record. Points are tuples of floats, as the bus messages carry them: a plan only holds,
compares and hands on a handful of points, with no numeric work worth an array.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from actors.gaze.errors import GazeInputError, require

Point = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class PlanInputs:
    """What the motor plans see at one step (None = not available). Points may be any
    3-sequence of numbers (a message's tuple, a (3,) array); the plans read them as floats."""

    human_face: Sequence[float] | None = None
    """the human head's position (3,), from Human-Head."""
    gaze_focus: Sequence[float] | None = None
    """the human's current gaze focus point (3,)."""
    strongest_id: int | None = None
    """id of the gaze map's strongest component."""
    strongest_mu: Sequence[float] | None = None
    """that component's mean (3,)."""
    places: Sequence[Sequence[float]] = ()
    """(K, 3) salient places for lookAround, most salient first (e.g. the map's means)."""


class _Machine:
    """State bookkeeping shared by the plans."""

    def __init__(self, initial: Enum) -> None:
        self.state = initial
        self.since = -math.inf
        """time the current state was entered."""
        self.transitions = 0

    def _go(self, state: Enum, now: float) -> None:
        if state is not self.state:
            self.state = state
            self.since = now
            self.transitions += 1


# -- lookAround ----------------------------------------------------------------------------


class LookAroundState(Enum):
    SCANNING = "scanning"
    """no salient place known: sweep fixed scan points in front of the robot"""
    VISITING = "visiting"
    """dwell on each salient place in turn"""


@dataclass(frozen=True, slots=True)
class LookAroundParams:
    """lookAround: visit salient places in turn, or sweep the scene when none is known."""

    dwell_s: float = 1.5
    """s: time spent on each salient place before the next."""
    scan_dwell_s: float = 1.0
    """s: time spent on each idle scan point."""
    scan_yaws: tuple[float, ...] = tuple(math.radians(a) for a in (-40.0, -15.0, 15.0, 40.0))
    """rad: directions (about the robot's +x axis) of the idle scan points, left to right."""
    scan_distance: float = 1.5
    """m: distance of the idle scan points from the robot."""
    scan_height: float = 0.9
    """m: height of the idle scan points (about a table's top)."""

    def __post_init__(self) -> None:
        n = "LookAroundParams"
        require(self.dwell_s > 0.0, n, "dwell_s", "> 0", self.dwell_s)
        require(self.scan_dwell_s > 0.0, n, "scan_dwell_s", "> 0", self.scan_dwell_s)
        require(len(self.scan_yaws) >= 1, n, "scan_yaws", "at least one", self.scan_yaws)
        require(self.scan_distance > 0.0, n, "scan_distance", "> 0", self.scan_distance)


class LookAround(_Machine):
    """SCANNING <-> VISITING as salient places appear and vanish; within a state the target
    moves on to the next point each dwell time, cyclically."""

    def __init__(self, params: LookAroundParams | None = None) -> None:
        super().__init__(LookAroundState.SCANNING)
        self.params = p = params or LookAroundParams()
        yaws = np.asarray(p.scan_yaws)
        self._scan: tuple[Point, ...] = tuple(zip(
            (p.scan_distance * np.cos(yaws)).tolist(),
            (p.scan_distance * np.sin(yaws)).tolist(),
            [float(p.scan_height)] * len(yaws), strict=True))
        self._index = 0
        self._dwell_from = -math.inf

    def step(self, now: float, inputs: PlanInputs) -> Point | None:
        places = inputs.places
        state = LookAroundState.VISITING if len(places) else LookAroundState.SCANNING
        if state is not self.state:
            self._go(state, now)
            self._index, self._dwell_from = 0, now
        points: Sequence[Sequence[float]] = (
            places if state is LookAroundState.VISITING else self._scan)
        dwell = (
            self.params.dwell_s if state is LookAroundState.VISITING else (self.params.scan_dwell_s)
        )
        if math.isinf(self._dwell_from):
            self._dwell_from = now
        if now - self._dwell_from >= dwell:
            self._index += 1
            self._dwell_from = now
        return _point(points[self._index % len(points)], "places")


# -- followFace ----------------------------------------------------------------------------


class FollowFaceState(Enum):
    SEARCHING = "searching"
    """no face seen (or lost for too long): no target"""
    TRACKING = "tracking"
    """the face is seen: look at it"""
    LOST = "lost"
    """the face was seen lately: keep looking where it was"""


@dataclass(frozen=True, slots=True)
class FollowFaceParams:
    """followFace: follow the human's face."""

    lost_timeout_s: float = 1.0
    """s: how long the last face position is held when the face pose goes missing."""

    def __post_init__(self) -> None:
        require(
            self.lost_timeout_s >= 0.0,
            "FollowFaceParams",
            "lost_timeout_s",
            ">= 0",
            self.lost_timeout_s,
        )


class FollowFace(_Machine):
    """SEARCHING -> TRACKING on a face; TRACKING -> LOST when it goes missing; LOST ->
    TRACKING when it returns, -> SEARCHING after `lost_timeout_s`."""

    def __init__(self, params: FollowFaceParams | None = None) -> None:
        super().__init__(FollowFaceState.SEARCHING)
        self.params = params or FollowFaceParams()
        self._last: Point | None = None
        self._seen = -math.inf

    def step(self, now: float, inputs: PlanInputs) -> Point | None:
        face = None if inputs.human_face is None else _point(inputs.human_face, "human_face")
        if face is not None and _finite(face):
            self._last, self._seen = face, now
            self._go(FollowFaceState.TRACKING, now)
            return self._last
        if self._last is not None and now - self._seen <= self.params.lost_timeout_s:
            self._go(FollowFaceState.LOST, now)
            return self._last
        self._go(FollowFaceState.SEARCHING, now)
        self._last = None
        return None


# -- followObject --------------------------------------------------------------------------


class FollowObjectState(Enum):
    IDLE = "idle"
    """the gaze map is empty: no target"""
    TRACKING = "tracking"
    """look at the strongest mode's mean"""


@dataclass(frozen=True, slots=True)
class FollowObjectParams:
    """followObject: follow the salient object, the gaze map's strongest mode."""

    min_hold_s: float = 0.5
    """s: least time on one mode before switching to a new strongest one [choice: two modes of
    nearly equal weight would otherwise make the head flick between them]."""

    def __post_init__(self) -> None:
        require(self.min_hold_s >= 0.0, "FollowObjectParams", "min_hold_s", ">= 0", self.min_hold_s)


class FollowObject(_Machine):
    """IDLE <-> TRACKING; while TRACKING, a new strongest mode is taken once the current
    one has been held `min_hold_s`."""

    def __init__(self, params: FollowObjectParams | None = None) -> None:
        super().__init__(FollowObjectState.IDLE)
        self.params = params or FollowObjectParams()
        self.target_id: int | None = None
        self._target: Point | None = None
        self._held_from = -math.inf

    def step(self, now: float, inputs: PlanInputs) -> Point | None:
        sid, mu = inputs.strongest_id, inputs.strongest_mu
        if sid is None or mu is None:
            self._go(FollowObjectState.IDLE, now)
            self.target_id, self._target = None, None
            return None
        if sid == self.target_id:
            self._target = _point(mu, "strongest_mu")  # the mode's mean moves
        elif self.target_id is None or now - self._held_from >= self.params.min_hold_s:
            self.target_id, self._target = sid, _point(mu, "strongest_mu")
            self._held_from = now
        self._go(FollowObjectState.TRACKING, now)
        return self._target


# -- followGaze ----------------------------------------------------------------------------


class FollowGazeState(Enum):
    IDLE = "idle"
    """no gaze focus: no target"""
    SETTLING = "settling"
    """a focus at a new place: wait until it holds still (keep the last settled target)"""
    FOLLOWING = "following"
    """look at the focus"""


@dataclass(frozen=True, slots=True)
class FollowGazeParams:
    """followGaze: look where the human looks, once the focus is stable."""

    settle_s: float = 0.2
    """s: a focus must stay within `stable_radius` this long before it is followed."""
    stable_radius: float = 0.1
    """m: a focus moving farther than this from the followed point starts a new settling."""
    lost_s: float = 0.5
    """s: how long the followed point is held when the focus goes missing."""

    def __post_init__(self) -> None:
        n = "FollowGazeParams"
        require(self.settle_s >= 0.0, n, "settle_s", ">= 0", self.settle_s)
        require(self.stable_radius > 0.0, n, "stable_radius", "> 0", self.stable_radius)
        require(self.lost_s >= 0.0, n, "lost_s", ">= 0", self.lost_s)


class FollowGaze(_Machine):
    """IDLE -> SETTLING on a focus; SETTLING -> FOLLOWING once it stays within the radius
    for `settle_s` (a jump restarts settling); FOLLOWING -> SETTLING on a jump; any -> IDLE
    when the focus has been missing for `lost_s`."""

    def __init__(self, params: FollowGazeParams | None = None) -> None:
        super().__init__(FollowGazeState.IDLE)
        self.params = params or FollowGazeParams()
        self._target: Point | None = None
        self._anchor: Point | None = None
        self._seen = -math.inf

    def step(self, now: float, inputs: PlanInputs) -> Point | None:
        p = self.params
        f = None if inputs.gaze_focus is None else _point(inputs.gaze_focus, "gaze_focus")
        if f is None or not _finite(f):
            if now - self._seen > p.lost_s:
                self._go(FollowGazeState.IDLE, now)
                self._target = self._anchor = None
            return self._target
        self._seen = now
        if self.state is FollowGazeState.FOLLOWING and self._near(f, self._target):
            self._target = f
            return f
        if self.state is not FollowGazeState.SETTLING or not self._near(f, self._anchor):
            self._go(FollowGazeState.SETTLING, now)
            self._anchor = f
            self.since = now
        if now - self.since >= p.settle_s:
            self._go(FollowGazeState.FOLLOWING, now)
            self._target = f
        return self._target

    def _near(self, a: Point, b: Point | None) -> bool:
        if b is None:
            return False
        (ax, ay, az), (bx, by, bz) = a, b
        dx, dy, dz = ax - bx, ay - by, az - bz
        return math.sqrt(dx * dx + dy * dy + dz * dz) <= self.params.stable_radius


def _point(v: Sequence[float], what: str) -> Point:
    """A 3-sequence of numbers as a point of floats; `GazeInputError` for anything else."""
    try:
        x, y, z = v
        return float(x), float(y), float(z)
    except (TypeError, ValueError) as exc:
        raise GazeInputError(f"{what}: expected a point (x, y, z), got {v!r}") from exc


def _finite(p: Point) -> bool:
    return math.isfinite(p[0]) and math.isfinite(p[1]) and math.isfinite(p[2])
