"""The control processes' decision logic: Look-At-Human, Be-Polite, Mutual-Attention.

Each is a small class whose `step(now, ...)` takes the perception it needs and returns
the CHANGE of the four motor plans' intentionalities (an `IntentionChange`); the actor
around it sends that as intentionality control messages. Intentionalities are taken to
live in [0, 1]; clamping them is the runtime's job.

[choice] The paper's increments (eps_ff, eps_fg, eps_fo, ...) are rates per second here,
multiplied by the time since the previous step (capped at `max_dt_s`), so the behaviour
does not change with a process's attentionality (how often it steps).

[choice] `ang`, the "angle between the lines of sight" of human and robot, is the sum of
each head's angle off the line joining the two heads: 0 exactly in mutual gaze, and large
when either looks away (the raw angle between the two directions would also be 0 for two
heads looking past each other in parallel).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from actors.gaze._arrays import BoolArray, FloatArray
from actors.gaze.errors import GazeInputError, require


class Plan(StrEnum):
    """The four motor plans, by the names the paper gives them."""

    LOOK_AROUND = "lookAround"
    FOLLOW_FACE = "followFace"
    FOLLOW_OBJECT = "followObject"
    FOLLOW_GAZE = "followGaze"


_PLAN_NAMES = tuple(p.value for p in Plan)


@dataclass(frozen=True, slots=True)
class IntentionChange:
    """Changes (deltas) of the four motor plans' intentionalities."""

    look_around: float = 0.0
    follow_face: float = 0.0
    follow_object: float = 0.0
    follow_gaze: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """{plan name: delta} for the plans whose delta is not zero."""
        deltas = (self.look_around, self.follow_face, self.follow_object, self.follow_gaze)
        return {plan: d for plan, d in zip(_PLAN_NAMES, deltas, strict=True) if d != 0.0}

    def is_zero(self) -> bool:
        """True when no plan changes."""
        return (self.look_around == 0.0 and self.follow_face == 0.0
                and self.follow_object == 0.0 and self.follow_gaze == 0.0)

    def __add__(self, other: IntentionChange) -> IntentionChange:
        return IntentionChange(
            self.look_around + other.look_around,
            self.follow_face + other.follow_face,
            self.follow_object + other.follow_object,
            self.follow_gaze + other.follow_gaze,
        )


NO_CHANGE = IntentionChange()


# -- geometry ------------------------------------------------------------------------------


def angle_to(pos_a: Any, dir_a: Any, pos_b: Any) -> FloatArray:
    """Angle (rad) between a's line of sight and the direction from a to b, over stacks
    (..., 3), for whole runs; one point at a step is `sight_angle`'s."""
    a = np.asarray(pos_a, dtype=np.float64)
    d = np.asarray(dir_a, dtype=np.float64)
    rel = np.asarray(pos_b, dtype=np.float64) - a
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = (rel * d).sum(axis=-1) / (np.linalg.norm(rel, axis=-1) * np.linalg.norm(d, axis=-1))
    ang: FloatArray = np.arccos(np.clip(cos, -1.0, 1.0))
    return ang


def sight_angle(pos_a: Sequence[float], dir_a: Sequence[float], pos_b: Sequence[float]) -> float:
    """`angle_to` for one point: the angle (rad) between a's line of sight and the direction
    from a to b; NaN when either has no direction (zero length) or a value is NaN."""
    (ax, ay, az), (dx, dy, dz), (bx, by, bz) = (
        _point(pos_a, "pos_a"), _point(dir_a, "dir_a"), _point(pos_b, "pos_b"))
    rx, ry, rz = bx - ax, by - ay, bz - az
    dot = rx * dx + ry * dy + rz * dz
    den = math.sqrt(rx * rx + ry * ry + rz * rz) * math.sqrt(dx * dx + dy * dy + dz * dz)
    if den == 0.0:  # x / 0 as numpy has it: NaN for 0 / 0, else +-inf (clipped to +-1)
        cos = math.nan if dot == 0.0 or dot != dot else math.copysign(1.0, dot)
    else:
        cos = dot / den
    return math.acos(-1.0 if cos < -1.0 else 1.0 if cos > 1.0 else cos)


def _point(v: Sequence[float], what: str) -> tuple[float, float, float]:
    try:
        x, y, z = v
        return float(x), float(y), float(z)
    except (TypeError, ValueError) as exc:
        raise GazeInputError(f"{what}: expected a 3-vector, got {v!r}") from exc


def looking_at(pos_a: Sequence[float], dir_a: Sequence[float], pos_b: Sequence[float],
               tol: float) -> bool:
    """Whether a (position, line of sight) looks at point b within `tol` rad."""
    return sight_angle(pos_a, dir_a, pos_b) <= tol


def looking_at_batch(pos_a: Any, dir_a: Any, pos_b: Any, tol: float) -> BoolArray:
    """`looking_at` over stacks (F, 3); NaN rows are not looking."""
    hit: BoolArray = angle_to(pos_a, dir_a, pos_b) <= tol
    return hit


def line_of_sight_angle(h_pos: Sequence[float], h_dir: Sequence[float],
                        r_pos: Sequence[float], r_dir: Sequence[float]) -> float:
    """`ang` of Algorithms 1-2: the human's and the robot's angles off the line joining their
    heads, summed; 0 in mutual gaze (see module doc)."""
    return sight_angle(h_pos, h_dir, r_pos) + sight_angle(r_pos, r_dir, h_pos)


def reverse_proportion(ang: float, scale: float) -> float:
    """scale / (scale + ang): 1 at ang = 0, 1/2 at ang = scale, falling as 1/ang beyond."""
    return scale / (scale + max(0.0, ang))


class DurationTimer:
    """How long a condition has held without a break, from `update(condition, now)` calls."""

    def __init__(self) -> None:
        self._since = math.nan

    def update(self, condition: bool, now: float) -> float:
        """Record the condition at `now`; returns for how long it has held (0 if not)."""
        if not condition:
            self._since = math.nan
            return 0.0
        if math.isnan(self._since):
            self._since = now
        return now - self._since


class _Stepper:
    """Time since the previous step, for rates per second."""

    def __init__(self, max_dt_s: float) -> None:
        self._last = math.nan
        self._max_dt = max_dt_s

    def dt(self, now: float) -> float:
        last, self._last = self._last, now
        if math.isnan(last):
            return 0.0
        return min(max(0.0, now - last), self._max_dt)


# -- Look-At-Human (Algorithm 1) -----------------------------------------------------------


@dataclass(frozen=True, slots=True)
class LookAtHumanParams:
    """Look-At-Human: pull toward the face after a quiet gaze map and a long utterance."""

    weight_threshold: float = 2.0
    """gaze-map weight every mode must be under [choice: two fixation steps' worth, i.e. no
    place has been looked at lately]."""
    quiet_s: float = 10.0
    """s: how long the map must stay under the threshold (the paper's 10 s)."""
    speaking_s: float = 4.0
    """s: how long the human must have been speaking (the paper's 4 s)."""
    rate_face: float = 0.2
    """1/s: raise of followFace at full gain."""
    rate_others: float = 0.1
    """1/s: lowering of each of the other three plans at full gain."""
    angle_scale: float = math.radians(20.0)
    """rad: the gain halves when `ang` reaches this (the human looking at the robot pulls most)."""
    min_gain: float = 0.25
    """gain left when the human looks far away [choice: some pull remains, the human speaks]."""
    confirm_gain: float = 1.5
    """gain factor while the human confirms (> 1: 'the robot should look at him more')."""
    base_gain: float = 0.4
    """share of the pull that acts when the paper's two conditions do not both hold [choice:
    the text calls Look-At-Human an attractive force toward the face, the approach half of an
    approach-avoidance pair; with the conditions alone (10 s of a quiet map AND 4 s of speech)
    it would almost never act in an explanation, where the speaker glances at the machine
    every few seconds, and nothing would ever bring the head back to the face]."""
    max_dt_s: float = 1.0
    """s: longest step interval credited at once (after a stall)."""

    def __post_init__(self) -> None:
        n = "LookAtHumanParams"
        for key in ("weight_threshold", "angle_scale", "max_dt_s"):
            require(getattr(self, key) > 0.0, n, key, "> 0", getattr(self, key))
        for key in ("quiet_s", "speaking_s", "rate_face", "rate_others"):
            require(getattr(self, key) >= 0.0, n, key, ">= 0", getattr(self, key))
        require(0.0 <= self.min_gain <= 1.0, n, "min_gain", "in [0, 1]", self.min_gain)
        require(self.confirm_gain >= 1.0, n, "confirm_gain", ">= 1", self.confirm_gain)
        require(0.0 <= self.base_gain <= 1.0, n, "base_gain", "in [0, 1]", self.base_gain)


class LookAtHuman:
    """Algorithm 1 (its box is missing; this follows the paper's text)."""

    def __init__(self, params: LookAtHumanParams | None = None) -> None:
        self.params = params or LookAtHumanParams()
        self._quiet = DurationTimer()
        self._clock = _Stepper(self.params.max_dt_s)

    def step(
        self,
        now: float,
        *,
        max_weight: float,
        speaking_duration: float,
        angle: float,
        confirming: bool,
    ) -> IntentionChange:
        """max_weight: the gaze map's strongest weight; speaking_duration: s of the current
        utterance; angle: `line_of_sight_angle`; confirming: the Confirming process."""
        p = self.params
        dt = self._clock.dt(now)
        quiet_for = self._quiet.update(max_weight < p.weight_threshold, now)
        if dt == 0.0:
            return NO_CHANGE
        full = quiet_for > p.quiet_s and speaking_duration > p.speaking_s
        gain = p.min_gain + (1.0 - p.min_gain) * reverse_proportion(angle, p.angle_scale)
        if not full:
            gain *= p.base_gain
        if confirming:
            gain *= p.confirm_gain
        down = -p.rate_others * gain * dt
        return IntentionChange(down, p.rate_face * gain * dt, down, down)


# -- Be-Polite (Algorithm 2) ---------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class BePoliteParams:
    """Be-Polite: after tau_p of looking at the human, push followFace down."""

    tau_p: float = 25.0
    """s: eye contact the robot keeps before politeness acts (the paper: ~25 s)."""
    eps_ff: float = 0.1
    """1/s: lowering of followFace at f(ang) = 1 while confirming."""
    mu_c: float = 2.0
    """factor on the lowering when NOT confirming; >= 1 so a confirming human is left less
    (Algorithm 2 multiplies the not-confirming branch by mu_c)."""
    angle_scale: float = math.radians(20.0)
    """rad: f(ang) = scale / (scale + ang) halves here."""
    max_dt_s: float = 1.0
    """s: longest step interval credited at once (after a stall)."""

    def __post_init__(self) -> None:
        n = "BePoliteParams"
        require(self.tau_p >= 0.0, n, "tau_p", ">= 0", self.tau_p)
        require(self.eps_ff >= 0.0, n, "eps_ff", ">= 0", self.eps_ff)
        require(self.mu_c >= 1.0, n, "mu_c", ">= 1 (less push when confirming)", self.mu_c)
        require(self.angle_scale > 0.0, n, "angle_scale", "> 0", self.angle_scale)
        require(self.max_dt_s > 0.0, n, "max_dt_s", "> 0", self.max_dt_s)


class BePolite:
    """Algorithm 2. [choice] f(ang) is the text's 'reverse proportion', scale/(scale + ang),
    not the box's |ang|: staring back into a human's eyes (ang ~ 0) is what politeness
    breaks off soonest; a robot looking at a human who looks elsewhere may keep looking."""

    def __init__(self, params: BePoliteParams | None = None) -> None:
        self.params = params or BePoliteParams()
        self._looking = DurationTimer()
        self._clock = _Stepper(self.params.max_dt_s)

    def step(
        self, now: float, *, robot_looking_at_human: bool, angle: float, confirming: bool
    ) -> IntentionChange:
        """robot_looking_at_human: from Robot-Head and Human-Head (`looking_at`); angle:
        `line_of_sight_angle`; confirming: the Confirming process."""
        p = self.params
        dt = self._clock.dt(now)
        looked_for = self._looking.update(robot_looking_at_human, now)
        if looked_for <= p.tau_p or dt == 0.0:
            return NO_CHANGE
        push = p.eps_ff * reverse_proportion(angle, p.angle_scale) * dt
        return IntentionChange(follow_face=-(push if confirming else p.mu_c * push))


# -- Mutual-Attention (Algorithm 3) --------------------------------------------------------


@dataclass(frozen=True, slots=True)
class MutualAttentionParams:
    """Mutual-Attention: follow the human's attention to the place that is both the most
    important and the most recent."""

    tau_ma: float = 2.0
    """s: the human must have been speaking this long [choice: an explanation under way, not a
    passing remark; the paper does not give tau_ma]."""
    eps_fg: float = 0.15
    """1/s: raise of followGaze while the human confirms."""
    eps_fo: float = 0.15
    """1/s: raise of followObject while the human does not confirm."""
    min_weight: float = 5.0
    """the strongest mode's weight must be at least this [choice: argmax w == argmax w_r holds
    trivially once the human has looked at one place, and stays true long after he has looked
    back at the robot; requiring the mode to be strong (a quarter second of recent dwell at
    20 Hz) makes the process follow attention that is happening now]."""
    max_dt_s: float = 1.0
    """s: longest step interval credited at once (after a stall)."""

    def __post_init__(self) -> None:
        n = "MutualAttentionParams"
        for key in ("tau_ma", "eps_fg", "eps_fo"):
            require(getattr(self, key) >= 0.0, n, key, ">= 0", getattr(self, key))
        require(self.max_dt_s > 0.0, n, "max_dt_s", "> 0", self.max_dt_s)


class MutualAttention:
    """Algorithm 3."""

    def __init__(self, params: MutualAttentionParams | None = None) -> None:
        self.params = params or MutualAttentionParams()
        self._clock = _Stepper(self.params.max_dt_s)

    def step(
        self,
        now: float,
        *,
        strongest: int | None,
        most_recent: int | None,
        speaking_duration: float,
        confirming: bool,
        strongest_weight: float = math.inf,
    ) -> IntentionChange:
        """strongest / most_recent: ids of the gaze map's argmax w and argmax w_r (None when
        the map is empty); speaking_duration: s of the current utterance; strongest_weight:
        the weight of the strongest mode."""
        p = self.params
        dt = self._clock.dt(now)
        same = strongest is not None and strongest == most_recent
        same = same and strongest_weight >= p.min_weight
        if not same or speaking_duration <= p.tau_ma or dt == 0.0:
            return NO_CHANGE
        if confirming:
            return IntentionChange(follow_gaze=p.eps_fg * dt)
        return IntentionChange(follow_object=p.eps_fo * dt)
