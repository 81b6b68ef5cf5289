"""The line master: Protocol 2.0 transactions over a link, and fault detection every cycle.

One ``cycle`` is what the executer does each line cycle: a sync write of the goal
positions, then a sync read of 20 bytes from address 116 (goal position, tick, moving,
moving status, PWM, current, present velocity, present position) from every servo. Faults
are detected inside that cycle and reported as ``LineEvent``s and in the per-servo
``ServoHealth`` record:

- no valid status before the deadline → ``NO_RESPONSE`` (drops, time-outs,
  a corrupted instruction that the servos discarded);
- a status that fails its CRC or framing → ``CRC_ERROR`` / ``FRAMING_ERROR``;
- a status with an error number → ``STATUS_ERROR``;
- the goal read back differs from the goal written this cycle → ``GOAL_MISMATCH``
  (the only sign of a lost or corrupted broadcast sync write: it has no status);
- the alert bit in a status → the master reads Hardware Error Status and Present
  Temperature at once (same cycle) → ``HARDWARE_ERROR``; the servo then gets no
  goal writes until ``reboot`` succeeds.

A lost sync write that would have written the goal the servo already had leaves
no trace and does no harm; it cannot be detected and is not reported.

The master is the native core's (``native/src/dynamixel/master.rs``): one ``cycle`` is
one native call, with the simulated link and servos (``link.SerialLink``) in it. It talks
to anything with the ``Link`` methods (``send``, ``read_until``, ``clear_rx``,
``transfer_time``), e.g. a real port written in Python, through those methods. Times are
explicit (virtual for the simulated link). ``master.t`` is the time the last transaction
ended.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from eica_async import native as _native

from .servo import Addr

STATE_ADDR = int(Addr.GOAL_POSITION)
STATE_LEN = 20  # 116..135: goal, tick, moving, moving status, PWM, current, velocity, position


class Link(Protocol):
    def send(self, data: bytes, t: float) -> float: ...
    def read_until(self, deadline: float) -> tuple[bytes, float]: ...
    def clear_rx(self) -> int: ...
    def transfer_time(self, nbytes: int) -> float: ...


class Detected(enum.Enum):
    NO_RESPONSE = "no_response"
    CRC_ERROR = "crc_error"
    FRAMING_ERROR = "framing_error"
    STATUS_ERROR = "status_error"
    GOAL_MISMATCH = "goal_mismatch"
    HARDWARE_ERROR = "hardware_error"


@dataclass(frozen=True, slots=True)
class LineEvent:
    t: float
    servo_id: int
    kind: Detected
    detail: str = ""


@dataclass(frozen=True, slots=True)
class ServoHealth:
    servo_id: int
    responding: bool  # gave a valid status in the last read
    hardware_error: int  # latched Hardware Error Status bits (0: none)
    temperature_c: int | None  # last read Present Temperature (read when an alert is seen)
    writes_blocked: bool  # True from a hardware error until a successful reboot
    ok_reads: int
    faults: Mapping[str, int]  # count per ``Detected`` value
    last_event: LineEvent | None


# One cycle's outcome: t_start, t_end, overrun, and the (n,) arrays fresh (bool), goal_raw,
# present_raw, velocity_raw (int32, last known), events (tuple[LineEvent, ...]).
CycleReport = _native.CycleReport


def _event(t: float, servo_id: int, kind: str, detail: str) -> LineEvent:
    return LineEvent(t, servo_id, Detected(kind), detail)


class LineMaster(_native.BusMaster):
    """Master for servos ``ids`` (in joint order) on one link (see ``_native.BusMaster`` for
    ``cycle``, ``write_goals``, ``read_state``, ``ping``, ``read``, ``write``, ``reboot``,
    ``sync_write``, ``sync_read`` and ``hardware_errors``)."""

    def __new__(
        cls,
        link: Link,
        ids: Sequence[int],
        cycle_s: float,
        timeout_margin_s: float = 0.0005,
        return_delay_s: float = 0.0,
    ) -> LineMaster:
        return super().__new__(cls, link, list(ids), cycle_s, timeout_margin_s,
                               return_delay_s, _event)

    def health(self) -> tuple[ServoHealth, ...]:
        return tuple(ServoHealth(*row) for row in self.health_rows())
