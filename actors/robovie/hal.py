"""The hardware abstraction: what the executer needs from a robot, and the simulated backend.

``ExecuterBackend`` is the seam: connect, apply joint goals, read joint state
(positions, velocities, servo errors), safe stop (hold or torque off), reboot a
servo, health. ``SimulatedServoBackend`` implements it as
``LineMaster`` → ``SerialLink`` (virtual time, fault injection) → ``SimulatedServoLine``
(Protocol 2.0 servos). Goals only come in as ``safety.Targets`` (the governor's
output), and are clamped once more to each servo's raw limits here; the servos
clamp to their own Min/Max Position Limit registers as a third line.

WHERE A REAL SERIAL BACKEND GOES (not provided; nothing here pretends to be one):
the same ``LineMaster`` runs unchanged over a real port. What is needed is a class
implementing ``master.Link`` over ``serial.Serial(port, baud, timeout=0)``:
``send(data, t)`` writes and flushes the packet and returns the real (monotonic)
time its last byte is out (``t + len·10/baud``); ``read_until(deadline)`` reads
what is in the OS buffer until the real clock passes ``deadline``;
``clear_rx()`` is ``reset_input_buffer()``; ``transfer_time`` as in ``SerialLink``.
A ``RealServoBackend`` would then be this module's ``SimulatedServoBackend`` minus the
construction of the simulated servo line and link, taking that link, and the clock's
``now()`` for times. ``serial_sim`` shows the ROBOTIS SDK speaking to our servos, so
the packets are the ones real Protocol 2.0 servos (Dynamixel X series, with the IDs,
zero offsets and limits of ``configs/robovie2.toml``) accept.
"""

from __future__ import annotations

import dataclasses
import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from eica_async import EicaError

from .faults import Dice, FaultConfig, FaultLog
from .link import LinkStats, SerialLink
from .master import LineEvent, LineMaster, ServoHealth
from .model import RAD_PER_COUNT, RAD_S_PER_VELOCITY_UNIT, RobovieModel
from .safety import Targets
from .servo import Addr, ServoBank, servo_params
from .servoline import SimulatedServoLine


class BackendError(EicaError):
    """A backend that cannot serve the configured robot (e.g. a servo of the wrong model)."""


class StopMode(enum.Enum):
    HOLD = "hold"
    TORQUE_OFF = "torque_off"


class ServoState(NamedTuple):
    """One cycle's measured state (an immutable record built every cycle: a NamedTuple is
    cheaper to build than a frozen dataclass)."""

    t: float
    names: tuple[str, ...]
    positions: np.ndarray  # (n,) rad, last known
    velocities: np.ndarray  # (n,) rad/s, last known
    fresh: np.ndarray  # (n,) bool: read this cycle
    hardware_error: np.ndarray  # (n,) int, read-only: latched Hardware Error Status (0: none)
    torque_on: bool
    events: tuple[LineEvent, ...]  # faults detected this cycle


@dataclass(frozen=True, slots=True)
class BackendHealth:
    servos: tuple[ServoHealth, ...]
    cycles: int
    overruns: int  # cycles whose line traffic took longer than the line cycle
    link: LinkStats


class ExecuterBackend(ABC):
    """What the executer actor drives; the simulated servo line is one implementation."""

    @abstractmethod
    def connect(self, now: float) -> ServoState:
        """Find the servos, hold them where they are, torque on; the first state."""

    @abstractmethod
    def apply(self, targets: Targets, now: float) -> None:
        """Write the governor's goals (only where ``targets.write_mask``)."""

    @abstractmethod
    def read_state(self, now: float) -> ServoState:
        """Read positions, velocities and errors; faults found are in ``events``."""

    @abstractmethod
    def safe_stop(self, now: float, mode: StopMode) -> None:
        """Immediate servo-level stop: hold at the present positions, or torque off."""

    @abstractmethod
    def reboot(self, joint: str, now: float) -> bool:
        """Reboot one servo (clears a hardware error), torque back on with no motion."""

    @abstractmethod
    def health(self) -> BackendHealth: ...


class SimulatedServoBackend(ExecuterBackend):
    """The executer backend over the simulated Protocol 2.0 servo line."""

    def __init__(
        self,
        model: RobovieModel,
        faults: FaultConfig | None = None,
        seed: int = 0,
        initial: np.ndarray | None = None,
    ) -> None:
        self.model = model
        self.names = model.names
        faults = model.faults if faults is None else faults
        dice = Dice(np.random.default_rng(seed))
        self.fault_log = FaultLog()
        q0 = np.zeros(len(model.joints)) if initial is None else np.asarray(initial, dtype=float)
        bank = ServoBank([servo_params(j, float(q), model.servo_line.return_delay_s)
                          for j, q in zip(model.joints, q0, strict=True)], model.servo_line.cycle_s)
        self.line = SimulatedServoLine(bank, model.servo_line.cycle_s, faults, dice, self.fault_log)
        self.link = SerialLink(self.line, model.servo_line.baud, faults, dice, self.fault_log)
        self.master = LineMaster(self.link, model.servo_ids, model.servo_line.cycle_s,
                                model.servo_line.timeout_margin_s, model.servo_line.return_delay_s)
        self._zero = np.array([j.zero_raw for j in model.joints], dtype=float)
        self._dir = np.array([j.direction for j in model.joints], dtype=float)
        self._dir_rad = self._dir * RAD_PER_COUNT
        self._vel_scale = RAD_S_PER_VELOCITY_UNIT * self._dir
        lims = np.array([j.raw_limits for j in model.joints])
        self._raw_lo, self._raw_hi = lims[:, 0], lims[:, 1]
        self._torque = False
        self._cycles = 0
        self._overruns = 0
        self._last: ServoState | None = None

    # -- conversions ----------------------------------------------------------------------------

    def to_raw(self, positions: np.ndarray) -> np.ndarray:
        raw = np.rint(self._zero + self._dir * (np.asarray(positions) / RAD_PER_COUNT))
        out: np.ndarray = np.minimum(np.maximum(raw, self._raw_lo), self._raw_hi).astype(np.int32)
        return out

    def from_raw(self, raw: np.ndarray) -> np.ndarray:
        out: np.ndarray = (raw - self._zero) * self._dir_rad
        return out

    # -- the seam ------------------------------------------------------------------------------

    def connect(self, now: float) -> ServoState:
        for sid, joint in zip(self.model.servo_ids, self.model.joints, strict=True):
            found = self.master.ping(sid, now)
            if found is not None and found != joint.model_number:
                raise BackendError(
                    f"servo {sid} is model {found}, config says {joint.model_number}")
        state = self.read_state(self.master.t)
        # Goal := present before torque on, so switching torque on does not move anything.
        self.master.write_goals(self.to_raw(state.positions), None, self.master.t)
        self._torque_all(True, self.master.t)
        return state

    def apply(self, targets: Targets, now: float) -> None:
        if not targets.torque_on:
            if self._torque:
                self._torque_all(False, now)
            return
        self.master.write_goals(self.to_raw(np.asarray(targets.q)), targets.write_mask, now)
        if not self._torque:
            self._torque_all(True, self.master.t)

    def read_state(self, now: float) -> ServoState:
        rep = self.master.read_state(now)
        self._cycles += 1
        self._overruns += rep.overrun
        state = ServoState(rep.t_end, self.names, self.from_raw(rep.present_raw),
                           rep.velocity_raw * self._vel_scale, rep.fresh,
                           self.master.hardware_errors(), self._torque, rep.events)
        self._last = state
        return state

    def safe_stop(self, now: float, mode: StopMode) -> None:
        if mode is StopMode.TORQUE_OFF:
            self._torque_all(False, now)
            return
        present = self._last.positions if self._last is not None else None
        if present is not None:
            self.master.write_goals(self.to_raw(present), None, now)

    def reboot(self, joint: str, now: float) -> bool:
        sid = self.model.joint(joint).servo_id
        if not self.master.reboot(sid, now):
            return False
        # After a reboot the servo's goal equals its present position: torque on is no motion.
        return not self._torque or self.master.write(sid, int(Addr.TORQUE_ENABLE), b"\x01",
                                                     self.master.t)

    def health(self) -> BackendHealth:
        return BackendHealth(self.master.health(), self._cycles, self._overruns,
                             dataclasses.replace(self.link.stats))

    def _torque_all(self, on: bool, now: float) -> None:
        ids = [s for s, b in zip(self.model.servo_ids, self.master.blocked, strict=True)
               if not (on and b)]
        self.master.sync_write(int(Addr.TORQUE_ENABLE), 1, [(s, bytes((on,))) for s in ids], now)
        self._torque = on
