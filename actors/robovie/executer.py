"""The Robovie II executer: the only component that moves the robot.

It takes the integrator's command per channel and the reflexes' overrides
(priority path), turns a head gaze target into neck angles, passes everything
through the safety governor (limits on position, velocity and acceleration,
watchdog, latched e-stop, commander loss, faulted servos) and writes the
result on the servo line; every cycle it publishes the joint states (Robot-Head
turns them into the head's pose: one source of it).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

from eica_async import (
    ChannelCommand,
    Command,
    ConfigPath,
    EStop,
    EStopReset,
    Executer,
    RealClock,
    ReflexAction,
    SafeStop,
    Topic,
)

from .hal import ExecuterBackend, ServoState, SimulatedServoBackend, StopMode
from .kinematics import HeadKinematics
from .messages import JointState
from .model import DEFAULT_MODEL, RobovieModel
from .safety import EstopMode, SafetyGovernor
from .topics import JOINTS

NECK = ("neck_yaw", "neck_pitch", "neck_roll")


@dataclasses.dataclass(frozen=True, slots=True)
class RobovieExecuterParams:
    model: ConfigPath = DEFAULT_MODEL
    #: s without a fresh command before the robot holds its position
    watchdog_s: float = 0.2
    #: what a latched e-stop does: "hold" every servo, or "torque_off"
    estop_mode: str = "hold"
    head_channel: str = "head"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.estop_mode not in ("hold", "torque_off"):
            raise ValueError(f"estop_mode must be 'hold' or 'torque_off', got {self.estop_mode!r}")


class RobovieExecuter(Executer):
    Params: ClassVar[type[Any]] = RobovieExecuterParams
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (JOINTS,)

    async def on_start(self) -> None:
        await super().on_start()
        p: RobovieExecuterParams = self.params
        self.model = RobovieModel.load(p.model)
        self.kin = HeadKinematics(self.model)
        self.backend: ExecuterBackend = SimulatedServoBackend(self.model, seed=p.seed)
        self.state: ServoState = self.backend.connect(self.now)
        self.governor = SafetyGovernor(self.model, p.watchdog_s, EstopMode(p.estop_mode),
                                       initial=self.state.positions)
        self.rejected = 0
        self._last_stamp: dict[str, float] = {}
        self._joints_key = self.key(JOINTS)
        self._neck = [self.model.index(n) for n in NECK]
        self._head = p.head_channel
        # In real time the line runs on its own thread at its cycle (decision 0148); virtual
        # time (replays, tests, the evaluation) steps it here, deterministic.
        self._paced = isinstance(self.ctx.clock, RealClock) and \
            self.backend.start_line(self.now, p.watchdog_s)
        if self._paced:
            self.closers.append(_LineStop(self.backend))  # also on a failure, before a restart

    async def on_stop(self) -> None:
        if getattr(self, "_paced", False):
            self.backend.stop_line()  # before the session closes
        await super().on_stop()

    # --- inputs --------------------------------------------------------------
    def on_reflex(self, msg: ReflexAction) -> None:
        joints = self._joints_for(msg.channel, msg.command)
        if joints is None or not self.governor.reflex(self.now, joints, msg.hold):
            self.rejected += 1

    def on_safety(self, msg: EStop | EStopReset | SafeStop) -> None:
        if isinstance(msg, EStopReset):
            self.governor.reset(self.now, self.state.positions)
        else:  # an e-stop, or a safe stop asked for by an escalating node: latched hold
            self.governor.estop(self.now)
            if isinstance(msg, EStop) and self.governor.estop_mode is EstopMode.TORQUE_OFF:
                self.backend.safe_stop(self.now, StopMode.TORQUE_OFF)

    def on_commander(self, alive: bool) -> None:
        if alive:
            self.governor.commander_restored(self.now)
        else:
            self.log.warning("commander lost: holding")
            self.governor.commander_lost(self.now)

    def _joints_for(self, channel: str, command: Command) -> dict[str, float] | None:
        """Joint targets from a command: a gaze target {x, y, z} on the head, or joint angles."""
        if self._is_gaze(channel, command):
            angles = self._gaze_angles(command)
            return None if angles is None else dict(zip(NECK, angles, strict=True))
        return dict(command)

    def _is_gaze(self, channel: str, command: Command) -> bool:
        return channel == self._head and "x" in command and "y" in command and "z" in command

    def _gaze_angles(self, command: Command) -> tuple[float, float, float] | None:
        """The neck angles that look at a gaze target {x, y, z}; None unless finite numbers."""
        try:
            x, y, z = float(command["x"]), float(command["y"]), float(command["z"])
        except (TypeError, ValueError):
            return None
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return None
        return self.kin.neck_angles_for_point(x, y, z)

    # --- the cycle -----------------------------------------------------------
    async def execute(self, now: float) -> None:
        for channel, cmd in self.latest.items():
            if self._last_stamp.get(channel) == cmd.stamp:
                continue  # only fresh commands feed the watchdog
            self._last_stamp[channel] = cmd.stamp
            self._command(now, cmd)
        targets = self.governor.step(now, measured=self.state)
        if self._paced:
            self.backend.post(targets, now)  # written at the line's next cycle
            state = self.backend.latest()
            if state is not None:
                self.state = state
        else:
            self.state = self.backend.step(targets, now)  # goals written, state read: one call
        self._publish(now, targets.mode.value)

    def _command(self, now: float, cmd: ChannelCommand) -> None:
        c = cmd.command
        if self._is_gaze(cmd.channel, c):
            # what is in `latest` passed `check` (finite numbers), and the inverse kinematics
            # of finite numbers gives finite floats: handed over by joint index, the
            # governor's per-value checks (name, type, finiteness) cannot fail and are skipped
            angles = self.kin.neck_angles_for_point(float(c["x"]), float(c["y"]),
                                                    float(c["z"]))
            if not self.governor.command_joints(now, self._neck, angles):
                self.rejected += 1
            return
        if not self.governor.command(now, dict(c)):  # joint angles
            self.rejected += 1

    def _publish(self, now: float, mode: str) -> None:
        s = self.state
        self.ctx.bus.publish(self._joints_key, JointState(now, s.names, s.positions,
                                                          s.velocities, s.hardware_error, mode))


class _LineStop:
    """Closes with the executer's inputs: stops the backend's line thread."""

    def __init__(self, backend: ExecuterBackend) -> None:
        self.backend = backend

    def close(self) -> None:
        self.backend.stop_line()
