"""The safety governor: whatever comes in, what goes out is within every joint's limits.

``SafetyGovernor.step(now, integrated=..., reflex=..., measured=...)`` is called
once per line cycle by the executer with explicit time and returns ``Targets``.

Inputs. Two paths: integrated actions and reflex actions (the priority path). A
command is a mapping joint name → position (rad). A command with any unknown
name, a non-number, NaN or ±inf is rejected whole and counted by reason (a partly
broken command is a sign of a broken sender); accepted values outside the position
limits are clamped and counted. A reflex wins, on the joints it names, for its hold
time; after that the joint returns to the latest integrated target.

Output guarantee (the invariant the stateful tests check every cycle): for every
joint, the commanded position is within [min, max], the velocity
``(q_k − q_{k−1}) / dt`` within ±max_vel and the acceleration
``(v_k − v_{k−1}) / dt`` within ±max_acc. The trajectory is shaped per joint: the
velocity is the largest one (towards the target) from which the joint can still
stop, at max_acc, before the target and before either position limit, taken within
the acceleration bound of the last velocity. Stopping from it is always possible
(backward-Euler steps: ``q + v·dt + v²/2a`` does not grow when braking at ``a``),
so the position limits hold without ever clamping the position. Steps shorter than
``MIN_DT_S`` are ignored (they would only amplify rounding).

Safety states:

- watchdog: no fresh accepted command for ``watchdog_s`` → hold (targets dropped,
  the joints brake to a stop within their acceleration limits); a fresh command
  resumes.
- e-stop (latched): hold (braking as above; "within one line cycle" means braking
  starts in the cycle the e-stop arrives) or torque off (``torque_on`` False in the
  very next output; the commanded trajectory brakes virtually). Commands are
  refused until ``reset(now, current)``, which restarts every joint at the given
  current (measured) positions with zero velocity and no targets: no motion.
- ``commander_lost(now)`` → hold and refuse both paths until
  ``commander_restored(now)``.
- a joint whose servo reports a hardware error is masked out of the writes
  (``write_mask`` False) until its error clears (reboot); it then restarts at its
  measured position with zero velocity, i.e. no motion.

A restart (reset, reboot) is the one place the trajectory may jump: to where the
servo already is. Such joints are listed in ``Targets.restarted`` for that step.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from eica_async import native as _native

from .model import RobovieModel

MIN_DT_S = 1e-4


class Mode(enum.Enum):
    TRACKING = "tracking"
    HOLD_WATCHDOG = "hold_watchdog"
    HOLD_COMMANDER_LOST = "hold_commander_lost"
    ESTOP_HOLD = "estop_hold"
    ESTOP_TORQUE_OFF = "estop_torque_off"


class EstopMode(enum.Enum):
    HOLD = "hold"
    TORQUE_OFF = "torque_off"


class Reject(enum.Enum):
    MALFORMED = "malformed"  # not a mapping
    UNKNOWN_JOINT = "unknown_joint"
    NOT_A_NUMBER = "not_a_number"  # a non-numeric value
    NON_FINITE = "non_finite"  # NaN or ±inf
    LATCHED = "latched"  # refused while e-stopped or the commander is lost
    BAD_HOLD = "bad_hold"  # a reflex hold time that is not a finite number >= 0


class MeasuredState(Protocol):
    """What the governor needs from the backend's joint state (``hal.ServoState`` fits)."""

    @property
    def positions(self) -> np.ndarray: ...

    @property
    def hardware_error(self) -> np.ndarray: ...


class Targets(NamedTuple):
    """One step's output, built every line cycle: plain tuples, which the backend's native
    step takes as they are; ``positions`` and ``velocities`` give them as arrays."""

    t: float
    names: tuple[str, ...]
    q: tuple[float, ...]  # (n,) rad, within limits
    v: tuple[float, ...]  # (n,) rad/s
    write_mask: np.ndarray  # (n,) bool, read-only: joints whose goal may be written
    torque_on: bool
    mode: Mode
    restarted: tuple[str, ...] = ()

    @property
    def positions(self) -> np.ndarray:
        """(n,) rad, within limits."""
        return np.array(self.q)

    @property
    def velocities(self) -> np.ndarray:
        """(n,) rad/s."""
        return np.array(self.v)

    def as_dict(self) -> dict[str, float]:
        return dict(zip(self.names, self.q, strict=True))


@dataclass(slots=True)
class GovernorStats:
    accepted: int = 0
    rejected: dict[str, int] = field(default_factory=dict)
    clamped: int = 0
    watchdog_trips: int = 0
    estops: int = 0
    resets: int = 0
    commander_losses: int = 0


class SafetyGovernor:
    """Limits, priorities and safety latches between commands and the servo goals.

    The per-joint state and its step (limits, rates, watchdog, restarts) are the native
    ``GovernorCore``'s; here are what a command may be, the latches and the counters.
    """

    def __init__(
        self,
        model: RobovieModel,
        watchdog_s: float = 0.2,
        estop_mode: EstopMode | str = EstopMode.HOLD,
        reflex_hold_s: float = 0.5,
        initial: np.ndarray | None = None,
    ) -> None:
        self.names = model.names
        self._index = {n: i for i, n in enumerate(self.names)}
        self.lo, self.hi = model.min_pos, model.max_pos
        self.vmax, self.amax = model.max_vel, model.max_acc
        self.estop_mode = EstopMode(estop_mode)
        self.reflex_hold_s = reflex_hold_s
        n = len(self.names)
        self._n = n
        start = np.zeros(n) if initial is None else np.asarray(initial, dtype=float)
        q0 = np.minimum(np.maximum(np.nan_to_num(start), self.lo), self.hi)
        self._core = _native.GovernorCore(self.lo.tolist(), self.hi.tolist(),
                                          self.vmax.tolist(), self.amax.tolist(), q0.tolist(),
                                          watchdog_s, MIN_DT_S)
        self._estop = False
        self._lost = False
        self._any_faulted = False
        self._write_mask = np.ones(n, dtype=bool)
        self._write_mask.flags.writeable = False
        self._clean_hw: np.ndarray | None = None  # see ``step``
        self.stats = GovernorStats()

    @property
    def watchdog_s(self) -> float:
        """s without a fresh command before the robot holds."""
        return self._core.watchdog_s

    @watchdog_s.setter
    def watchdog_s(self, value: float) -> None:
        self._core.watchdog_s = value

    # -- inputs -----------------------------------------------------------------------------

    def command(self, now: float, targets: object) -> bool:
        """An integrated action's joint targets. True if accepted."""
        vals = self._validate(targets)
        if vals is None:
            return False
        self.stats.clamped += self._core.command(now, *vals)
        self.stats.accepted += 1
        return True

    def command_joints(self, now: float, indices: Sequence[int], values: Sequence[float]) -> bool:
        """``command`` for targets that are floats already, by joint index (the executer's
        inverse kinematics gives such): the same clamping, counting and effect, without
        looking names up or checking each value's type. True if accepted."""
        if self._estop or self._lost:
            self._reject(Reject.LATCHED)
            return False
        self.stats.clamped += self._core.command(now, indices, values)
        self.stats.accepted += 1
        return True

    def reflex(self, now: float, targets: object, hold_s: float | None = None) -> bool:
        """A reflex override: wins on its joints until ``now + hold_s``. True if accepted."""
        hold = self.reflex_hold_s if hold_s is None else hold_s
        if isinstance(hold, bool) or not isinstance(hold, int | float) or \
                not math.isfinite(hold) or hold < 0:
            self._reject(Reject.BAD_HOLD)
            return False
        vals = self._validate(targets)
        if vals is None:
            return False
        self.stats.clamped += self._core.reflex(now, *vals, float(hold))
        self.stats.accepted += 1
        return True

    def _reject(self, why: Reject) -> None:
        self.stats.rejected[why.value] = self.stats.rejected.get(why.value, 0) + 1

    def _validate(self, targets: object) -> tuple[list[int], list[float]] | None:
        """(joint indices, finite values) of a command, or None (refused whole, counted)."""
        if self._estop or self._lost:
            self._reject(Reject.LATCHED)
            return None
        if not isinstance(targets, Mapping):
            self._reject(Reject.MALFORMED)
            return None
        indices: list[int] = []
        values: list[float] = []
        index = self._index
        for name, value in targets.items():
            i = index.get(name) if isinstance(name, str) else None
            if i is None:
                self._reject(Reject.UNKNOWN_JOINT)
                return None
            if type(value) is not float and (isinstance(value, bool) or not isinstance(
                    value, int | float | np.floating | np.integer)):
                self._reject(Reject.NOT_A_NUMBER)
                return None
            x = float(value)
            if not math.isfinite(x):
                self._reject(Reject.NON_FINITE)
                return None
            indices.append(i)
            values.append(x)
        return indices, values

    # -- safety latches ----------------------------------------------------------------------

    def estop(self, now: float) -> None:
        """Latch the e-stop: hold (or torque off) from the next step on."""
        if not self._estop:
            self.stats.estops += 1
        self._estop = True
        self._core.drop_targets()

    def reset(self, now: float, current: np.ndarray | None = None) -> None:
        """Release the e-stop (and any hold); restart at ``current`` positions, no motion."""
        self.stats.resets += 1
        self._estop = False
        c = None if current is None else np.asarray(current, dtype=float)
        self._core.reset(now, c.tolist() if c is not None and c.shape == (self._n,) else None)

    def commander_lost(self, now: float) -> None:
        if not self._lost:
            self.stats.commander_losses += 1
        self._lost = True
        self._core.drop_targets()

    def commander_restored(self, now: float) -> None:
        self._lost = False

    @property
    def estopped(self) -> bool:
        return self._estop

    # -- the cycle ---------------------------------------------------------------------------

    def step(
        self,
        now: float,
        *,
        integrated: object = None,
        reflex: object = None,
        reflex_hold_s: float | None = None,
        measured: MeasuredState | None = None,
    ) -> Targets:
        """Take this cycle's commands (either may be None) and return safe targets for ``now``."""
        if integrated is not None:
            self.command(now, integrated)
        if reflex is not None:
            self.reflex(now, reflex, reflex_hold_s)
        # The backend hands out one read-only error array for as long as no error changes:
        # the same object as last time, seen all zero then, needs no second look.
        if measured is not None and (measured.hardware_error is not self._clean_hw
                                     or self._any_faulted):
            self._track_faults(measured)
        q, v, restarted, watchdog = self._core.step(now)
        if watchdog == 2:
            self.stats.watchdog_trips += 1
        names = self.names
        return Targets(now, names, q, v, self._write_mask,
                       not (self._estop and self.estop_mode is EstopMode.TORQUE_OFF),
                       self._mode(watchdog != 0),
                       tuple([names[i] for i in restarted]) if restarted else ())

    @property
    def mode(self) -> Mode:
        return self._mode(self._core.watchdog_tripped)

    def _mode(self, watchdog_tripped: bool) -> Mode:
        if self._estop:
            return Mode.ESTOP_TORQUE_OFF if self.estop_mode is EstopMode.TORQUE_OFF else \
                Mode.ESTOP_HOLD
        if self._lost:
            return Mode.HOLD_COMMANDER_LOST
        if watchdog_tripped:
            return Mode.HOLD_WATCHDOG
        return Mode.TRACKING

    def _track_faults(self, measured: MeasuredState) -> None:
        hw = measured.hardware_error
        if not self._any_faulted and isinstance(hw, np.ndarray) and hw.shape == (self._n,) \
                and not hw.any():
            # the usual case: no servo reports an error, none did before; an array that
            # cannot change is remembered, so that the same one is not looked at again
            self._clean_hw = None if hw.flags.writeable else hw
            return
        self._clean_hw = None
        err = (np.asarray(hw) != 0).tolist()
        self._core.track_faults(err, np.asarray(measured.positions, dtype=float).tolist())
        self._any_faulted = any(err)
        mask = ~np.array(err, dtype=bool)
        mask.flags.writeable = False
        self._write_mask = mask
