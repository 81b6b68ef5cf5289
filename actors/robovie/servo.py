"""Simulated Dynamixel X-series servos (XM430-W350, XM540-W270; Protocol 2.0).

The servos of one servo line live in the native core (``native/src/dynamixel``): each has the
whole control table of its model as the ROBOTIS e-Manual lists it (every register with its
initial value, access and range; EEPROM below address 64, writable only with torque off),
the checks the firmware makes on every access (Access, Data Length, Data Range, Data
Limit, Result Fail) and a motor. ``ServoBank`` is the Python handle on them;
``SimulatedServo`` a per-servo view. What the simulation leaves out is listed in
docs/decisions/0200-simulated-x-series-servos.md.

Motion per line step: the velocity-based profile (Profile Velocity / Profile Acceleration,
0 = unbounded) moves the Position Trajectory toward the goal, clamped to the position
limits; a first-order lag (time constant ``lag_tau_s``, discretised exactly) drives the
motor toward it, its speed clamped to the Velocity Limit register. With torque off the
joint does not move (no gravity model). A hardware error whose bit is set in Shutdown
turns torque off and is latched until a reboot; a reboot puts RAM back to its initial
values and the goal at the present position, so torque on then is no motion.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from eica_async import native as _native

from .model import RAD_S_PER_VELOCITY_UNIT, JointSpec

TABLE_SIZE = _native.TABLE_SIZE
RETURN_DELAY_UNIT_S = 2e-6  # Return Delay Time register unit
MAX_RETURN_DELAY = 254


class Addr(enum.IntEnum):
    """Control-table addresses (X-series, Protocol 2.0)."""

    MODEL_NUMBER = 0
    MODEL_INFORMATION = 2
    FIRMWARE_VERSION = 6
    ID = 7
    BAUD_RATE = 8
    RETURN_DELAY_TIME = 9
    DRIVE_MODE = 10
    OPERATING_MODE = 11
    SECONDARY_ID = 12
    PROTOCOL_TYPE = 13
    HOMING_OFFSET = 20
    MOVING_THRESHOLD = 24
    TEMPERATURE_LIMIT = 31
    MAX_VOLTAGE_LIMIT = 32
    MIN_VOLTAGE_LIMIT = 34
    PWM_LIMIT = 36
    CURRENT_LIMIT = 38
    VELOCITY_LIMIT = 44
    MAX_POSITION_LIMIT = 48
    MIN_POSITION_LIMIT = 52
    STARTUP_CONFIGURATION = 60
    SHUTDOWN = 63
    TORQUE_ENABLE = 64
    LED = 65
    STATUS_RETURN_LEVEL = 68
    REGISTERED_INSTRUCTION = 69
    HARDWARE_ERROR_STATUS = 70
    VELOCITY_I_GAIN = 76
    VELOCITY_P_GAIN = 78
    POSITION_D_GAIN = 80
    POSITION_I_GAIN = 82
    POSITION_P_GAIN = 84
    FEEDFORWARD_2ND_GAIN = 88
    FEEDFORWARD_1ST_GAIN = 90
    BUS_WATCHDOG = 98
    GOAL_PWM = 100
    GOAL_CURRENT = 102
    GOAL_VELOCITY = 104
    PROFILE_ACCELERATION = 108
    PROFILE_VELOCITY = 112
    GOAL_POSITION = 116
    REALTIME_TICK = 120
    MOVING = 122
    MOVING_STATUS = 123
    PRESENT_PWM = 124
    PRESENT_CURRENT = 126
    PRESENT_VELOCITY = 128
    PRESENT_POSITION = 132
    VELOCITY_TRAJECTORY = 136
    POSITION_TRAJECTORY = 140
    PRESENT_INPUT_VOLTAGE = 144
    PRESENT_TEMPERATURE = 146
    BACKUP_READY = 147
    INDIRECT_ADDRESS_1 = 168
    INDIRECT_DATA_1 = 224
    INDIRECT_ADDRESS_29 = 578
    INDIRECT_DATA_29 = 634


class HwError(enum.IntFlag):
    """Bits of the Hardware Error Status register."""

    INPUT_VOLTAGE = 0x01
    OVERHEATING = 0x04
    ENCODER = 0x08
    ELECTRICAL_SHOCK = 0x10
    OVERLOAD = 0x20


AMBIENT_C = 35
OVERHEAT_C = 85


@dataclass(frozen=True, slots=True)
class ServoParams:
    """A servo as configured for the robot: its EEPROM (ID, limits, Return Delay Time) and
    its motor (lag time constant, top speed)."""

    servo_id: int
    model_number: int
    tau_s: float
    speed_limit: float  # rad/s
    min_raw: int
    max_raw: int
    initial_raw: int
    return_delay_s: float = 0.0


def servo_params(joint: JointSpec, initial: float = 0.0,
                 return_delay_s: float = 0.0) -> ServoParams:
    lo, hi = joint.raw_limits
    return ServoParams(
        joint.servo_id, joint.model_number, joint.lag_tau_s, joint.servo_speed, lo, hi,
        min(max(joint.to_raw(initial), lo), hi), return_delay_s,
    )


def _spec(p: ServoParams) -> tuple[int, int, float, int, int, int, int, int]:
    delay = min(MAX_RETURN_DELAY, round(p.return_delay_s / RETURN_DELAY_UNIT_S))
    return (p.servo_id, p.model_number, p.tau_s, int(p.speed_limit / RAD_S_PER_VELOCITY_UNIT),
            p.min_raw, p.max_raw, p.initial_raw, delay)


class ServoBank:
    """All simulated servos on one servo line (the native ``ServoBus``), in joint order.

    ``core`` is the native object; the bus (``servoline.SimulatedServoLine``) feeds it packets, and
    these methods are the direct access tests and fault injection use."""

    def __init__(self, params: Sequence[ServoParams], cycle_s: float = 0.005) -> None:
        self.core = _native.ServoBus([_spec(p) for p in params], cycle_s)
        self.ids = np.array([p.servo_id for p in params], dtype=np.int64)
        self._n = len(params)

    def __len__(self) -> int:
        return self._n

    def step(self, dt: float) -> None:
        """Advance every servo by ``dt`` seconds (outside the bus clock)."""
        self.core.step_by(dt, 1)

    def step_n(self, dt: float, n: int) -> None:
        """``n`` steps of ``dt``."""
        if n > 0:
            self.core.step_by(dt, n)

    @property
    def motor_positions(self) -> tuple[float, ...]:
        """The motors' exact positions (counts, float; the register holds them rounded)."""
        return tuple(self.core.motor_positions())

    def register(self, address: int, size: int = 4, signed: bool | None = None) -> np.ndarray:
        """(n,) int64: one register of every servo (raw bytes, no access checks)."""
        signed = size == 4 if signed is None else signed
        return np.array([int.from_bytes(self.core.peek(i, address, size), "little", signed=signed)
                         for i in range(self._n)], dtype=np.int64)

    @property
    def any_hw_error(self) -> bool:
        return self.core.any_hw_error

    def raise_hw_error(self, i: int, bits: HwError) -> None:
        self.core.raise_hw_error(i, int(bits))

    def hw_error(self, i: int) -> int:
        return self.core.hw_error(i)

    def reboot(self, i: int) -> None:
        self.core.reboot(i)

    def read(self, i: int, address: int, length: int) -> tuple[int, bytes]:
        """A read as the firmware does it: (0, bytes) or (status error number, b"")."""
        return self.core.read(i, address, length)

    def write(self, i: int, address: int, data: bytes) -> int:
        """A write as the firmware does it: 0 or the status error number (nothing written)."""
        return self.core.write(i, address, data)


class SimulatedServo:
    """One servo of a bank: its control table and motor state."""

    def __init__(self, bank: ServoBank, index: int) -> None:
        self._bank, self._i = bank, index

    @property
    def servo_id(self) -> int:
        return int(self._bank.ids[self._i])

    def read(self, address: int, length: int) -> bytes:
        """Raw table bytes (no access checks)."""
        return self._bank.core.peek(self._i, address, length)

    def read_int(self, address: int, length: int) -> int:
        return int.from_bytes(self.read(address, length), "little", signed=length == 4)

    def write(self, address: int, data: bytes) -> int:
        """A write as the firmware does it: 0 or the status error number."""
        return self._bank.write(self._i, address, data)

    @property
    def present_position(self) -> int:
        return self.read_int(Addr.PRESENT_POSITION, 4)

    @property
    def goal_position(self) -> int:
        return self.read_int(Addr.GOAL_POSITION, 4)

    @property
    def torque_enabled(self) -> bool:
        return bool(self.read_int(Addr.TORQUE_ENABLE, 1))

    @property
    def hardware_error(self) -> HwError:
        return HwError(self._bank.hw_error(self._i))

    def raise_hw_error(self, bits: HwError) -> None:
        self._bank.raise_hw_error(self._i, bits)

    def reboot(self) -> None:
        self._bank.reboot(self._i)
