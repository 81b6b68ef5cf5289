"""The hardware abstraction: what the executer needs from a robot, and the simulated backend.

``ExecuterBackend`` is the seam: connect, apply joint goals, read joint state
(positions, velocities, servo errors), both at once (``step``), safe stop (hold or
torque off), reboot a servo, health. ``SimulatedServoBackend`` implements it as
``LineMaster`` → ``SerialLink`` (virtual time, fault injection) → ``SimulatedServoLine``
(Protocol 2.0 servos). Goals only come in as ``safety.Targets`` (the governor's
output); the native master converts them to counts, clamped once more to each servo's
raw limits (a non-finite angle is refused and counted, never sent), and the servos
clamp to their own Min/Max Position Limit registers as a third line. The executer's
step (``ExecuterBackend.step``: the goals written, the state read) is one native call.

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

import numpy as np

from eica_async import EicaError
from eica_async import native as _native

from .faults import Dice, FaultConfig, FaultLog
from .link import LinkStats, SerialLink
from .master import LineMaster, ServoHealth
from .model import RAD_PER_COUNT, RAD_S_PER_VELOCITY_UNIT, RobovieModel
from .safety import Targets
from .servo import Addr, ServoBank, servo_params
from .servoline import SimulatedServoLine


class BackendError(EicaError):
    """A backend that cannot serve the configured robot (e.g. a servo of the wrong model)."""


class StopMode(enum.Enum):
    HOLD = "hold"
    TORQUE_OFF = "torque_off"


#: One cycle's measured state, a native record: ``t`` s, ``names``, (n,) ``positions`` rad
#: and ``velocities`` rad/s (last known), (n,) bool ``fresh`` (read this cycle), (n,) int
#: read-only ``hardware_error`` (latched Hardware Error Status, 0: none), ``torque_on`` and
#: ``events`` (the ``LineEvent``s detected this cycle). Built positionally in that order.
ServoState = _native.ServoState


@dataclass(frozen=True, slots=True)
class BackendHealth:
    servos: tuple[ServoHealth, ...]
    cycles: int
    overruns: int  # cycles whose line traffic took longer than the line cycle
    link: LinkStats
    refused_goals: int = 0  # goal angles that were not finite (never sent)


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

    def step(self, targets: Targets, now: float) -> ServoState:
        """One executer cycle: ``apply`` then ``read_state`` (a backend may do both at once)."""
        self.apply(targets, now)
        return self.read_state(now)

    @abstractmethod
    def safe_stop(self, now: float, mode: StopMode) -> None:
        """Immediate servo-level stop: hold at the present positions, or torque off."""

    @abstractmethod
    def reboot(self, joint: str, now: float) -> bool:
        """Reboot one servo (clears a hardware error), torque back on with no motion."""

    @abstractmethod
    def health(self) -> BackendHealth: ...

    # -- real time: the line paced on its own (decision 0148) -----------------------------------

    def start_line(self, now: float, watchdog_s: float) -> bool:
        """Run the servo line on its own at its cycle from ``now`` (the clock's real time), if
        this backend can: then the executer ``post``s the governor's targets and takes the
        ``latest`` state instead of calling ``step``; each post is written once, at the
        line's next cycle, unless it is older than ``watchdog_s`` by then. False (the
        default): the executer keeps stepping the line itself."""
        return False

    def post(self, targets: Targets, now: float) -> None:
        """Hand the line the governor's targets, written at its next cycle."""
        raise NotImplementedError

    def latest(self) -> ServoState | None:
        """The line's last read state with the faults detected since the previous call, or
        None if it has read nothing since. Raises ``LineStopped`` if the line has stopped."""
        raise NotImplementedError

    def stop_line(self) -> None:  # noqa: B027 (a backend that never starts one has none)
        """Stop the line started by ``start_line`` and wait for it; nothing if none runs."""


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
        lims = np.array([j.raw_limits for j in model.joints])
        self.master.set_joints(model.names, [j.zero_raw for j in model.joints],
                               [j.direction for j in model.joints], lims[:, 0].tolist(),
                               lims[:, 1].tolist(), RAD_PER_COUNT, RAD_S_PER_VELOCITY_UNIT)
        self._last: ServoState | None = None

    # -- the seam ------------------------------------------------------------------------------

    def connect(self, now: float) -> ServoState:
        for sid, joint in zip(self.model.servo_ids, self.model.joints, strict=True):
            found = self.master.ping(sid, now)
            if found is not None and found != joint.model_number:
                raise BackendError(
                    f"servo {sid} is model {found}, config says {joint.model_number}")
        state = self.read_state(self.master.t)
        # Goal := present before torque on, so switching torque on does not move anything.
        self.master.write_positions(state.positions.tolist(), None, self.master.t)
        self.master.torque_all(True, self.master.t)
        return state

    def apply(self, targets: Targets, now: float) -> None:
        self.master.apply(now, targets)

    def read_state(self, now: float) -> ServoState:
        self._last = state = self.master.read_joints(now)
        return state

    def step(self, targets: Targets, now: float) -> ServoState:
        self._last = state = self.master.step(now, targets)
        return state

    def safe_stop(self, now: float, mode: StopMode) -> None:
        if mode is StopMode.TORQUE_OFF:
            self.master.torque_all(False, now)
            return
        if self._last is not None:
            self.master.write_positions(self._last.positions.tolist(), None, now)

    def reboot(self, joint: str, now: float) -> bool:
        sid = self.model.joint(joint).servo_id
        if not self.master.reboot(sid, now):
            return False
        # After a reboot the servo's goal equals its present position: torque on is no motion.
        return not self.master.torque_on or self.master.write(
            sid, int(Addr.TORQUE_ENABLE), b"\x01", self.master.t)

    def start_line(self, now: float, watchdog_s: float) -> bool:
        """The native line's own thread, unless faults are injected (they run in Python)."""
        if self.line.hooked or self.link.faults.link_faults:
            return False
        self.master.start_line(now, watchdog_s)
        return True

    def post(self, targets: Targets, now: float) -> None:
        self.master.post(now, targets)

    def latest(self) -> ServoState | None:
        state = self.master.latest()
        if state is not None:
            self._last = state
        return state

    def stop_line(self) -> None:
        self.master.stop_line()

    def health(self) -> BackendHealth:
        m = self.master
        return BackendHealth(m.health(), m.cycles, m.overruns,
                             dataclasses.replace(self.link.stats), m.refused_goals)
