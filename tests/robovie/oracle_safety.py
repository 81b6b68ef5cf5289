"""The former pure-Python safety governor (``actors/robovie/safety.py`` before its per-joint
state and step moved into ``native/src/safety.rs``), kept as the oracle the native one is
held to, bit for bit (``test_safety_oracle.py``). Its inputs, outputs and counters are the
product's own types."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from actors.robovie.model import RobovieModel
from actors.robovie.safety import (
    MIN_DT_S,
    EstopMode,
    GovernorStats,
    MeasuredState,
    Mode,
    Reject,
    Targets,
)


class OracleGovernor:
    """Limits, priorities and safety latches between commands and the servo goals.

    The per-joint state is kept in plain Python lists: with 11 joints, float arithmetic in
    Python is several times cheaper than a chain of numpy calls on 11-element arrays, and a
    joint that holds at rest (most of them, most of the time) is skipped exactly.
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
        self._lo, self._hi = self.lo.tolist(), self.hi.tolist()
        self._vmax, self._amax = self.vmax.tolist(), self.amax.tolist()
        # joints whose limits make "at rest at its target" exact (see ``_advance``)
        self._rest_ok = [math.isfinite(a) and a > 1e-6 and vm > 0.0
                         for a, vm in zip(self._amax, self._vmax, strict=True)]
        self.watchdog_s = watchdog_s
        self.estop_mode = EstopMode(estop_mode)
        self.reflex_hold_s = reflex_hold_s
        n = len(self.names)
        self._n = n
        start = np.zeros(n) if initial is None else np.asarray(initial, dtype=float)
        self._q: list[float] = np.minimum(np.maximum(np.nan_to_num(start), self.lo),
                                          self.hi).tolist()
        self._v: list[float] = [0.0] * n
        self._t: float | None = None
        self._integrated = [math.nan] * n  # NaN: no target (hold)
        self._reflex = [math.nan] * n
        self._reflex_until = [-math.inf] * n
        self._any_reflex = False  # some reflex target set since the last drop
        self._last_fresh = -math.inf
        self._estop = False
        self._lost = False
        self._faulted = [False] * n
        self._any_faulted = False
        self._write_mask = np.ones(n, dtype=bool)
        self._write_mask.flags.writeable = False
        self._clean_hw: np.ndarray | None = None  # see ``step``
        self._watchdog_tripped = True  # nothing commanded yet: hold
        self._restarted: list[str] = []
        self._restart_q = list(self._q)
        self.stats = GovernorStats()

    # -- inputs -----------------------------------------------------------------------------

    def command(self, now: float, targets: object) -> bool:
        """An integrated action's joint targets. True if accepted."""
        vals = self._validate(targets)
        if vals is None:
            return False
        integrated = self._integrated
        for i, v in vals.items():
            integrated[i] = v
        self._fresh(now)
        return True

    def command_joints(self, now: float, indices: Sequence[int], values: Sequence[float]) -> bool:
        """``command`` for targets that are finite floats already, by joint index (the
        executer's inverse kinematics gives such): the same clamping, counting and effect,
        without looking names up or checking each value's type. True if accepted."""
        if self._estop or self._lost:
            self._reject(Reject.LATCHED)
            return False
        lo, hi, integrated = self._lo, self._hi, self._integrated
        clamped = 0
        for i, x in zip(indices, values, strict=True):
            c = min(max(x, lo[i]), hi[i])
            clamped += c != x
            integrated[i] = c
        self.stats.clamped += clamped
        self._fresh(now)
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
        for i, v in vals.items():
            self._reflex[i] = v
            self._reflex_until[i] = now + hold
            self._any_reflex = True
        self._fresh(now)
        return True

    def _fresh(self, now: float) -> None:
        self.stats.accepted += 1
        self._last_fresh = max(self._last_fresh, now)
        self._watchdog_tripped = False

    def _reject(self, why: Reject) -> None:
        self.stats.rejected[why.value] = self.stats.rejected.get(why.value, 0) + 1

    def _validate(self, targets: object) -> dict[int, float] | None:
        if self._estop or self._lost:
            self._reject(Reject.LATCHED)
            return None
        if not isinstance(targets, Mapping):
            self._reject(Reject.MALFORMED)
            return None
        out: dict[int, float] = {}
        clamped = 0
        index, lo, hi = self._index, self._lo, self._hi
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
            c = min(max(x, lo[i]), hi[i])
            clamped += c != x
            out[i] = c
        self.stats.clamped += clamped
        return out

    # -- safety latches ----------------------------------------------------------------------

    def estop(self, now: float) -> None:
        """Latch the e-stop: hold (or torque off) from the next step on."""
        if not self._estop:
            self.stats.estops += 1
        self._estop = True
        self._drop_targets()

    def reset(self, now: float, current: np.ndarray | None = None) -> None:
        """Release the e-stop (and any hold); restart at ``current`` positions, no motion."""
        self.stats.resets += 1
        self._estop = False
        self._drop_targets()
        if current is not None:
            c = np.asarray(current, dtype=float)
            if c.shape == (self._n,):
                for i, x in enumerate(c.tolist()):
                    if math.isfinite(x):
                        self._q[i] = min(max(x, self._lo[i]), self._hi[i])
        self._v = [0.0] * self._n
        self._restart_q = list(self._q)
        self._restarted = list(self.names)
        self._watchdog_tripped = True  # resume only on a fresh command
        self._t = now

    def commander_lost(self, now: float) -> None:
        if not self._lost:
            self.stats.commander_losses += 1
        self._lost = True
        self._drop_targets()

    def commander_restored(self, now: float) -> None:
        self._lost = False

    def _drop_targets(self) -> None:
        n = self._n
        self._integrated = [math.nan] * n
        self._reflex = [math.nan] * n
        self._reflex_until = [-math.inf] * n
        self._any_reflex = False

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
        if not self._watchdog_tripped and now - self._last_fresh > self.watchdog_s:
            self._trip_watchdog()
        t = self._t
        if t is None:
            self._t = now
        elif now - t >= MIN_DT_S:
            self._advance(self._desired(now) if self._any_reflex else self._integrated, now - t)
            self._t = now
        restarted: tuple[str, ...] = ()
        if self._restarted:
            restarted = tuple(self._restarted)
            # A restarted joint shows exactly where it restarted, at rest, for this step.
            for name in restarted:
                i = self._index[name]
                self._q[i] = self._restart_q[i]
                self._v[i] = 0.0
            self._restarted = []
        return Targets(now, self.names, tuple(self._q), tuple(self._v), self._write_mask,
                       not (self._estop and self.estop_mode is EstopMode.TORQUE_OFF),
                       self.mode, restarted)

    @property
    def mode(self) -> Mode:
        if self._estop:
            return Mode.ESTOP_TORQUE_OFF if self.estop_mode is EstopMode.TORQUE_OFF else \
                Mode.ESTOP_HOLD
        if self._lost:
            return Mode.HOLD_COMMANDER_LOST
        if self._watchdog_tripped:
            return Mode.HOLD_WATCHDOG
        return Mode.TRACKING

    def _trip_watchdog(self) -> None:
        self._watchdog_tripped = True
        self.stats.watchdog_trips += 1
        self._drop_targets()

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
        pos = np.asarray(measured.positions, dtype=float).tolist()
        for i in range(self._n):
            if self._faulted[i] and not err[i]:  # cleared (rebooted): restart, no motion
                if math.isfinite(pos[i]):
                    self._q[i] = min(max(pos[i], self._lo[i]), self._hi[i])
                self._v[i] = 0.0
                self._restart_q[i] = self._q[i]
                self._integrated[i] = math.nan
                self._reflex[i] = math.nan
                self._restarted.append(self.names[i])
        self._faulted = [bool(e) for e in err]
        self._any_faulted = any(self._faulted)
        mask = ~np.array(self._faulted, dtype=bool)
        mask.flags.writeable = False
        self._write_mask = mask

    def _desired(self, now: float) -> list[float]:
        """Per joint target (NaN = hold): reflex while its hold lasts, else integrated."""
        if not self._any_reflex:
            return self._integrated
        return [r if until > now else x for r, until, x in
                zip(self._reflex, self._reflex_until, self._integrated, strict=True)]

    def _advance(self, target: list[float], dt: float) -> None:
        q, v, faulted = self._q, self._v, self._faulted
        lo, hi, vmax, amax = self._lo, self._hi, self._vmax, self._amax
        sqrt = math.sqrt
        dt2 = dt * dt
        still = dt2 * 1e-12  # times a: see "at rest at its target" below
        rest_ok = self._rest_ok
        for i in range(self._n):
            goal = target[i]
            hold = goal != goal or faulted[i]  # NaN: no target
            vi = v[i]
            if vi == 0.0:
                if hold:
                    continue  # at rest and holding: the step below leaves q and v as they are
                qi = q[i]
                if goal == qi and rest_ok[i]:
                    # At rest at its target, away from both limits: the step below gives
                    # v_new = 0 (toward is 0; lo_v < 0 < hi_v, since the braking speeds
                    # rh > 0 > rl once the distance to a limit exceeds a·dt²·1e-12: then
                    # dt² + 2d/a exceeds dt² by more than sqrt's and dt²'s rounding), so
                    # q + 0·dt and v = 0, exactly; "+ 0.0" as there (−0.0 becomes 0.0).
                    m = amax[i] * still
                    if hi[i] - qi > m and qi - lo[i] > m:
                        q[i] = qi + 0.0
                        v[i] = 0.0
                        continue
            qi, a, vm = q[i], amax[i], vmax[i]
            # Largest speed that can still stop (at a) within a distance d: v·dt + v²/2a = d.
            if hold:
                toward = 0.0
            else:
                err = goal - qi
                d = err if err >= 0.0 else -err
                r = a * (sqrt(dt2 + 2.0 * d / a) - dt)
                r = r if r < vm else vm
                toward = r if err > 0.0 else (-r if err < 0.0 else 0.0)
            lo_v = vi - a * dt
            lo_v = lo_v if lo_v > -vm else -vm
            hi_v = vi + a * dt
            hi_v = hi_v if hi_v < vm else vm
            # Never plan to go where braking could not stop before a position limit.
            dh = hi[i] - qi
            rh = a * (sqrt(dt2 + 2.0 * (dh if dh > 0.0 else 0.0) / a) - dt)
            hi_v = hi_v if hi_v < rh else rh
            hi_v = hi_v if hi_v > lo_v else lo_v
            dl = qi - lo[i]
            rl = -(a * (sqrt(dt2 + 2.0 * (dl if dl > 0.0 else 0.0) / a) - dt))
            lo_v = lo_v if lo_v > rl else rl
            lo_v = lo_v if lo_v < hi_v else hi_v
            v_new = toward if toward > lo_v else lo_v
            v_new = v_new if v_new < hi_v else hi_v
            q_new = qi + v_new * dt
            q_new = q_new if q_new > lo[i] else lo[i]
            q_new = q_new if q_new < hi[i] else hi[i]
            v[i] = (q_new - qi) / dt
            q[i] = q_new
