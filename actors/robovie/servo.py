"""Simulated Dynamixel-X-style position servos with a control table.

The servos on one bus share one ``ServoBank``: n control tables of 148 bytes in one
``bytearray`` (with a numpy view of it) plus the float state of their motors.
``SimulatedServo`` is a per-servo view of it. The per-cycle paths use plain floats,
slices and ``struct`` rather than numpy: for 11 servos numpy's per-call overhead is larger
than the work, and far larger with the cold caches of a loop that sleeps between cycles.

Control table (the subset of the XM430/XM540 table we simulate; addresses and sizes
are the real ones, so ``dynamixel_sdk`` code written for X-series servos works)::

    0 Model Number (2, R)   6 Firmware Version (1, R)   7 ID (1, R here)
    11 Operating Mode (1)   31 Temperature Limit (1)    44 Velocity Limit (4)
    48 Max Position Limit (4)  52 Min Position Limit (4)  63 Shutdown (1)
    64 Torque Enable (1)    65 LED (1)                  70 Hardware Error Status (1, R)
    112 Profile Velocity (4, not modelled)  116 Goal Position (4)
    126 Present Current (2, R)  128 Present Velocity (4, R)  132 Present Position (4, R)
    146 Present Temperature (1, R)

Motor model: a position servo, first-order lag (time constant ``lag_tau_s``) with a
rate limit (the Velocity Limit register), integrated exactly per step of ``dt``. With
torque off the joint does not move (no gravity model). A hardware error (overload,
overheating) disables torque, as the real shutdown logic does, and is latched until
a reboot; after a reboot the goal equals the present position so re-enabling torque
causes no motion.
"""

from __future__ import annotations

import enum
import math
import operator
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .model import RAD_PER_COUNT, RAD_S_PER_VELOCITY_UNIT, JointSpec

TABLE_SIZE = 148  # multiple of 4 so the table can be viewed as little-endian int32 words
_VEL_UNITS = RAD_PER_COUNT / RAD_S_PER_VELOCITY_UNIT  # counts/s → 0.229 rpm units
_VEL_POS = struct.Struct("<ii")  # Present Velocity (128) and Present Position (132), adjacent
_VEL_AT = 128


class Addr(enum.IntEnum):
    MODEL_NUMBER = 0
    FIRMWARE_VERSION = 6
    ID = 7
    OPERATING_MODE = 11
    TEMPERATURE_LIMIT = 31
    VELOCITY_LIMIT = 44
    MAX_POSITION_LIMIT = 48
    MIN_POSITION_LIMIT = 52
    SHUTDOWN = 63
    TORQUE_ENABLE = 64
    LED = 65
    HARDWARE_ERROR_STATUS = 70
    PROFILE_VELOCITY = 112
    GOAL_POSITION = 116
    PRESENT_CURRENT = 126
    PRESENT_VELOCITY = 128
    PRESENT_POSITION = 132
    PRESENT_TEMPERATURE = 146


class HwError(enum.IntFlag):
    """Bits of the Hardware Error Status register."""

    INPUT_VOLTAGE = 0x01
    OVERHEATING = 0x04
    ENCODER = 0x08
    ELECTRICAL_SHOCK = 0x10
    OVERLOAD = 0x20


# Writable byte ranges (start, end exclusive); everything else is read-only.
# EEPROM (< 64) is writable only with torque off, like the real servo.
_WRITABLE = ((11, 12), (31, 32), (44, 56), (63, 66), (112, 120))
_EEPROM_END = 64
FIRMWARE_VERSION = 46
AMBIENT_C = 35
OVERHEAT_C = 85


class AccessError(Exception):
    """Internal: a write the control table refuses (reported as status error 7)."""


def _w32(table: np.ndarray, addr: int) -> np.ndarray:
    return table.view("<i4")[:, addr // 4]


@dataclass(frozen=True, slots=True)
class ServoParams:
    servo_id: int
    model_number: int
    tau_s: float
    speed_limit: float  # rad/s
    min_raw: int
    max_raw: int
    initial_raw: int


def servo_params(joint: JointSpec, initial: float = 0.0) -> ServoParams:
    lo, hi = joint.raw_limits
    return ServoParams(
        joint.servo_id, joint.model_number, joint.lag_tau_s, joint.servo_speed, lo, hi,
        min(max(joint.to_raw(initial), lo), hi),
    )


class ServoBank:
    """All simulated servos on one bus (state of arrays, stepped together).

    The control tables live in one ``bytearray`` with a numpy (n, 148) view of it
    (``table``): the packet paths of the bus read and write the bytes with plain
    slices and ``struct`` (for 11 servos that is cheaper than numpy, and much
    cheaper when the caches are cold, as they are at every cycle of a 200 Hz loop),
    while tests and rare paths use the numpy view; both see the same memory.
    """

    def __init__(self, params: Sequence[ServoParams]) -> None:
        n = len(params)
        self.ids = np.array([p.servo_id for p in params], dtype=np.int64)
        self.index_of = {p.servo_id: i for i, p in enumerate(params)}
        self.buf = bytearray(n * TABLE_SIZE)
        self.table = np.frombuffer(self.buf, dtype=np.uint8).reshape(n, TABLE_SIZE)
        # Native int32 view of the tables; strided slices of it move whole registers.
        self._ints = memoryview(self.buf).cast("i")
        self._n = n
        self._tau = np.array([p.tau_s for p in params])
        self._pos = [float(p.initial_raw) for p in params]  # counts, float
        self._words = self.table.view("<i4")  # (n, 37) little-endian int32 view of the tables
        self._goals = struct.Struct("<" + f"{Addr.GOAL_POSITION}xi{TABLE_SIZE - 120}x" * n)
        self._ints_le = struct.Struct(f"<{n}i")
        self._dt = -1.0
        self._dirty = True
        # servo index -> its goal register while it sits still there; the others (see
        # ``step_n``)
        self._rest: dict[int, int] = {}
        self._active: list[int] = list(range(n))
        self._rest_get: Callable[[tuple[int, ...]], tuple[int, ...]] | None = None
        self._rest_goals: tuple[int, ...] = ()
        self._no_errors = bytes(n)
        self._records4 = struct.Struct("<" + "xi" * n)  # a sync write body of 4-byte fields
        for i, p in enumerate(params):
            self._init_table(i, p)
            self._write_present(i, 0.0)

    def __len__(self) -> int:
        return self._n

    def _init_table(self, i: int, p: ServoParams) -> None:
        t = self.table
        t[i, Addr.MODEL_NUMBER : Addr.MODEL_NUMBER + 2] = list(p.model_number.to_bytes(2, "little"))
        t[i, Addr.FIRMWARE_VERSION] = FIRMWARE_VERSION
        t[i, Addr.ID] = p.servo_id
        t[i, Addr.OPERATING_MODE] = 3  # position control
        t[i, Addr.TEMPERATURE_LIMIT] = 80
        t[i, Addr.SHUTDOWN] = int(HwError.OVERHEATING | HwError.ELECTRICAL_SHOCK | HwError.OVERLOAD)
        t[i, Addr.PRESENT_TEMPERATURE] = AMBIENT_C
        words = t.view("<i4")
        words[i, Addr.VELOCITY_LIMIT // 4] = int(p.speed_limit / RAD_S_PER_VELOCITY_UNIT)
        words[i, Addr.MAX_POSITION_LIMIT // 4] = p.max_raw
        words[i, Addr.MIN_POSITION_LIMIT // 4] = p.min_raw
        words[i, Addr.GOAL_POSITION // 4] = p.initial_raw
        self._pos[i] = float(p.initial_raw)

    # -- dynamics --------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        """Advance every servo by ``dt`` seconds."""
        self.step_n(dt, 1)

    def step_n(self, dt: float, n: int) -> None:
        """``n`` steps of ``dt`` with no control-table access in between (nothing can read the
        present registers in between, so they are written once at the end).

        Per servo and step, in float64: goal clamped to [min, max] limit, velocity
        ``(goal - pos)·k`` clamped to ±velocity limit, ``pos += velocity·dt``. Plain Python
        floats do exactly the IEEE operations numpy did (same order, no fused operations), so
        the trajectories are bit-identical to the vectorised form; for 11 servos this is
        cheaper, above all with cold caches.

        A servo exactly at its (clamped) goal stays there: every step gives v = 0·k = 0
        (inside ±vmax) and p + 0·dt = p (p is never −0.0: it starts from an integer, and a
        sum rounds to −0.0 only when both terms are −0.0), so its present registers read
        (0, round(p)). Such a servo is written once and then left alone until its goal
        register changes or the table is written otherwise (``_dirty``): most servos (the
        arms, in the gaze controller) sit still most of the time. The present registers
        are the bank's own (read-only on the bus), so what they hold stays right.
        """
        if n <= 0:
            return
        if self._dirty or dt != self._dt:
            self._refresh(dt)
        goals = self._goals.unpack_from(self.buf)
        if self._rest_get is not None and self._rest_get(goals) != self._rest_goals:
            self._wake(goals)
        buf, put, vu, pos = self.buf, _VEL_POS.pack_into, _VEL_UNITS, self._pos
        lo_, hi_, k_, vmin_, vmax_, at_, still_ = self._consts
        settled: list[int] = []
        for i in self._active:
            g = goals[i]
            p = pos[i]
            # max then min, as np.minimum(np.maximum(g, lo), hi) (also when lo > hi)
            lo = lo_[i]
            if g < lo:
                g = lo
            hi = hi_[i]
            if g > hi:
                g = hi
            if g == p and still_[i]:
                put(buf, at_[i], 0, p.__round__())
                settled.append(i)
                continue
            k, vmin, vmax = k_[i], vmin_[i], vmax_[i]
            for _ in range(n):  # n = 1 in the bus cycle
                v = (g - p) * k
                if v < vmin:
                    v = vmin
                if v > vmax:
                    v = vmax
                p += v * dt
            pos[i] = p
            # float.__round__ is round() (half-even, as np.rint) minus the builtin's lookup
            put(buf, at_[i], (v * vu).__round__(), p.__round__())
        if settled:
            self._settle(settled, goals)

    def _settle(self, idle: list[int], goals: tuple[int, ...]) -> None:
        """Servos ``idle`` sit still at their goal registers' present values."""
        rest = self._rest
        for i in idle:
            rest[i] = goals[i]
        self._active = [i for i in self._active if i not in rest]
        self._arm_rest()

    def _wake(self, goals: tuple[int, ...]) -> None:
        """Resting servos whose goal register changed move again."""
        rest = self._rest
        for i in [i for i, g in rest.items() if goals[i] != g]:
            del rest[i]
        self._active = [i for i in range(self._n) if i not in rest]
        self._arm_rest()

    def _arm_rest(self) -> None:
        idx = sorted(self._rest)
        # each index twice: an itemgetter of one index gives the bare item, not a tuple
        self._rest_get = operator.itemgetter(*idx, *idx) if idx else None
        self._rest_goals = tuple(self._rest[i] for i in idx) * 2

    @property
    def motor_positions(self) -> tuple[float, ...]:
        """The motors' exact positions (counts, float; the register holds them rounded)."""
        return tuple(self._pos)

    def _refresh(self, dt: float) -> None:
        """Re-derive the step constants from the control table (after writes to it)."""
        w = self._words
        lo = w[:, Addr.MIN_POSITION_LIMIT // 4].astype(float).tolist()
        hi = w[:, Addr.MAX_POSITION_LIMIT // 4].astype(float).tolist()
        vmax = w[:, Addr.VELOCITY_LIMIT // 4] * (RAD_S_PER_VELOCITY_UNIT / RAD_PER_COUNT)
        torque = self.table[:, Addr.TORQUE_ENABLE] == 1
        # Exact discretisation of the lag; with torque off the joint stays where it is.
        k = -np.expm1(-dt / self._tau) / dt * torque
        at = [i * TABLE_SIZE + _VEL_AT for i in range(self._n)]
        # per servo, as parallel lists: min/max position, lag gain, ±velocity limit, the
        # offset of its Present Velocity register, and whether v = 0 is inside ±vmax and
        # the gain finite (then a servo at its goal stays exactly there)
        k_l, vmin_l, vmax_l = k.tolist(), (-vmax).tolist(), vmax.tolist()
        still = [a <= 0.0 <= b and math.isfinite(g)
                 for a, b, g in zip(vmin_l, vmax_l, k_l, strict=True)]
        self._consts = (lo, hi, k_l, vmin_l, vmax_l, at, still)
        self._dt = dt
        self._dirty = False
        # every servo steps again until it is seen still (see ``step_n``)
        self._rest.clear()
        self._active = list(range(self._n))
        self._arm_rest()

    def _write_present(self, i: int, velocity: float) -> None:
        """Present Velocity and Present Position of servo ``i`` from its motor state."""
        _VEL_POS.pack_into(self.buf, i * TABLE_SIZE + _VEL_AT, round(velocity * _VEL_UNITS),
                           round(self._pos[i]))

    # -- faults and reboot ------------------------------------------------------------------

    @property
    def any_hw_error(self) -> bool:
        """Some servo has a latched hardware error (a strided bytes compare, no numpy)."""
        return self.buf[Addr.HARDWARE_ERROR_STATUS :: TABLE_SIZE] != self._no_errors

    def raise_hw_error(self, i: int, bits: HwError) -> None:
        self._dirty = True
        t = self.table
        t[i, Addr.HARDWARE_ERROR_STATUS] |= int(bits)
        if bits & HwError.OVERHEATING:
            t[i, Addr.PRESENT_TEMPERATURE] = OVERHEAT_C
        if t[i, Addr.SHUTDOWN] & int(bits):
            t[i, Addr.TORQUE_ENABLE] = 0

    def hw_error(self, i: int) -> int:
        return self.buf[i * TABLE_SIZE + Addr.HARDWARE_ERROR_STATUS]

    def reboot(self, i: int) -> None:
        self._dirty = True
        t = self.table
        t[i, Addr.HARDWARE_ERROR_STATUS] = 0
        t[i, Addr.TORQUE_ENABLE] = 0
        t[i, Addr.PRESENT_TEMPERATURE] = AMBIENT_C  # the simulated motor cools at once
        _w32(t, Addr.GOAL_POSITION)[i] = round(self._pos[i])
        self._write_present(i, 0.0)

    # -- control table access ---------------------------------------------------------------

    def read(self, i: int, address: int, length: int) -> bytes:
        if address < 0 or length < 0 or address + length > TABLE_SIZE:
            raise AccessError(f"read {address}+{length} outside the table")
        o = i * TABLE_SIZE + address
        return bytes(self.buf[o : o + length])

    def check_write(self, i: int, address: int, length: int) -> None:
        end = address + length
        if not any(a <= address and end <= b for a, b in _WRITABLE):
            raise AccessError(f"write {address}+{length} touches read-only bytes")
        if address < _EEPROM_END and self.table[i, Addr.TORQUE_ENABLE]:
            raise AccessError("EEPROM write with torque on")

    def write(self, i: int, address: int, data: bytes) -> None:
        self.check_write(i, address, len(data))
        if address <= Addr.TORQUE_ENABLE < address + len(data) and self.hw_error(i):
            # Torque cannot come back while a hardware error is latched.
            patched = bytearray(data)
            patched[Addr.TORQUE_ENABLE - address] = 0
            data = bytes(patched)
        o = i * TABLE_SIZE + address
        self.buf[o : o + len(data)] = data
        self._dirty = True

    def write_rows(self, rows: np.ndarray | slice, address: int, data: np.ndarray) -> None:
        """Vectorised write of ``data`` (k, length) into servos ``rows`` (RAM 112..119 only)."""
        self.table[rows, address : address + data.shape[1]] = data

    def write_all(self, address: int, length: int, records: bytes) -> None:
        """Write every servo's ``length`` bytes at ``address`` (RAM 112..119 only) from
        ``records``: per servo in bank order, one ID byte then the data (a sync write body)."""
        if address % 4 == 0 and length == 4:
            # one register per servo: the 4-byte fields to the int32 registers in one move
            vals = self._records4.unpack(records)
            self._ints[address // 4 :: TABLE_SIZE // 4] = memoryview(
                self._ints_le.pack(*vals)).cast("i")
            return
        buf, size = self.buf, length + 1
        for i in range(self._n):
            o, j = i * TABLE_SIZE + address, i * size + 1
            buf[o : o + length] = records[j : j + length]

class SimulatedServo:
    """One servo of a bank: its control table and motor state."""

    def __init__(self, bank: ServoBank, index: int) -> None:
        self._bank, self._i = bank, index

    @property
    def servo_id(self) -> int:
        return int(self._bank.ids[self._i])

    def read(self, address: int, length: int) -> bytes:
        return self._bank.read(self._i, address, length)

    def read_int(self, address: int, length: int) -> int:
        return int.from_bytes(self.read(address, length), "little", signed=length == 4)

    def write(self, address: int, data: bytes) -> None:
        self._bank.write(self._i, address, data)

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
