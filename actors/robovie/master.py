"""The bus master: Protocol 2.0 transactions over a link, and fault detection every cycle.

One ``cycle`` is what the executer does each bus cycle: a sync write of the goal
positions, then a sync read of 20 bytes from address 116 (goal position, moving,
current, present velocity, present position) from every servo. Faults are
detected inside that cycle and reported as ``BusEvent``s and in the per-servo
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

The master talks to anything with the ``Link`` methods (``send``, ``read_until``,
``clear_rx``, ``transfer_time``); times are explicit (virtual for the simulated
link). ``master.t`` is the time the last transaction ended.
"""

from __future__ import annotations

import enum
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from . import protocol as p
from .servo import Addr, HwError

STATE_ADDR = int(Addr.GOAL_POSITION)
STATE_LEN = 20  # 116..135: goal, tick, moving, moving status, PWM, current, velocity, position
_STATUS_OVERHEAD = 11  # a status packet's bytes besides its parameters
_HDR3 = b"\xff\xff\xfd"
# The 20 bytes read every cycle as a numpy record (the careful path; the fast path reads
# the three registers it needs with one struct call).
STATE_DT = np.dtype([("goal", "<i4"), ("tick", "<u2"), ("moving", "u1"), ("moving_status", "u1"),
                     ("pwm", "<i2"), ("current", "<i2"), ("velocity", "<i4"),
                     ("position", "<i4")])
_CRC = p.crc16_fast
_I32 = np.dtype("<i4")
# Where the registers read every cycle sit in each status packet (header 7, INST, ERROR).
_GOAL_AT, _VELOCITY_AT, _POSITION_AT = 9, 9 + 12, 9 + 16
_U16 = struct.Struct("<H")
_ADDR_LEN = struct.Struct("<HH")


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
class BusEvent:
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
    last_event: BusEvent | None


class CycleReport(NamedTuple):
    """One cycle's outcome (an immutable record, built every bus cycle: a NamedTuple is
    cheaper to construct than a frozen dataclass). The arrays are read-only."""

    t_start: float
    t_end: float
    overrun: bool  # the cycle's traffic took longer than one bus cycle
    fresh: np.ndarray  # (n,) bool: read this cycle
    goal_raw: np.ndarray  # (n,) int32, last known
    present_raw: np.ndarray  # (n,) int32, last known
    velocity_raw: np.ndarray  # (n,) int32, last known (0.229 rpm units)
    events: tuple[BusEvent, ...]  # detected since the previous report (incl. single transactions)


class BusMaster:
    """Master for servos ``ids`` (in joint order) on one link."""

    def __init__(
        self,
        link: Link,
        ids: Sequence[int],
        cycle_s: float,
        timeout_margin_s: float = 0.0005,
        return_delay_s: float = 0.0,
    ) -> None:
        self.link = link
        self.ids = tuple(ids)
        self.cycle_s = cycle_s
        self.margin = timeout_margin_s
        self.return_delay = return_delay_s
        self.t = 0.0
        n = len(self.ids)
        self._pos = {s: i for i, s in enumerate(self.ids)}
        # Last known goal, present position, present velocity: read-only arrays, replaced and
        # never changed in place, as reports hand them out.
        zeros = np.zeros(n, dtype=np.int32)
        zeros.flags.writeable = False
        self._state: tuple[np.ndarray, np.ndarray, np.ndarray] = (zeros, zeros, zeros)
        # Per servo: the goal written and not yet read back (None: nothing to check).
        self._none: tuple[int | None, ...] = (None,) * n
        self._pending: tuple[int | None, ...] = self._none
        self.blocked = np.zeros(n, dtype=bool)  # changed only through _set_blocked
        self._blocked_any = False
        self._hw = np.zeros(n, dtype=np.int64)
        self._hw_out: np.ndarray | None = None  # a read-only copy of _hw, until it changes
        self._temp: list[int | None] = [None] * n
        self._responding = np.zeros(n, dtype=bool)
        self._missed = np.zeros(n, dtype=np.int64)
        self._faults = {k: np.zeros(n, dtype=np.int64) for k in Detected}
        self._last: list[BusEvent | None] = [None] * n
        self._events: list[BusEvent] = []
        self._rec = np.zeros(n, dtype=[("id", "u1"), ("v", "<i4")])
        self._rec["id"] = self.ids
        self._sync_read_all = p.sync_read(STATE_ADDR, STATE_LEN, self.ids)
        self._status_size = size = _STATUS_OVERHEAD + STATE_LEN
        self._read_wait = self._wait(n * size, n)
        self._all_ok = np.ones(n, dtype=bool)
        self._all_ok.flags.writeable = False
        self._spans = [(i * size, i * size + size - 2) for i in range(n)]
        self._block_size = n * size
        # A status packet of the sync read as a numpy record (the registers used), and the
        # goals of all packets with one struct call.
        self._packet_dt = np.dtype({"names": ["goal", "velocity", "position"],
                                    "formats": [_I32] * 3,
                                    "offsets": [_GOAL_AT, _VELOCITY_AT, _POSITION_AT],
                                    "itemsize": size})
        self._goals_of = struct.Struct(
            "<" + f"{_GOAL_AT}xi{size - _GOAL_AT - 4}x" * n).unpack
        self._reads = 0
        # The goal sync write to every servo: a fixed head, then (id, goal) records.
        self._sw_prefix = _ADDR_LEN.pack(STATE_ADDR, 4)
        sw_len = 3 + len(self._sw_prefix) + 5 * n  # INST + params + CRC
        self._sw_head = bytes([*p.HEADER, p.BROADCAST_ID, sw_len & 0xFF, sw_len >> 8,
                               p.Instruction.SYNC_WRITE]) + self._sw_prefix
        self._sw_head_crc = _CRC(self._sw_head)
        self._sw_ids: list[int] = [x for s in self.ids for x in (s, 0)]
        self._sw_pack = struct.Struct("<" + "Bi" * n).pack
        # The sync read's answer: per packet head, ERROR, the 20 state bytes, CRC; and the
        # three registers used (goal, velocity, position), each with one struct call.
        self._split = struct.Struct("<" + "8sB20sH" * n).unpack
        self._heads = tuple(
            bytes([*p.HEADER, s, (STATE_LEN + 4) & 0xFF, (STATE_LEN + 4) >> 8, p.STATUS])
            for s in self.ids)
        self._crcs = p.PacketCrcs([_CRC(h + b"\x00") for h in self._heads])  # up to ERROR = 0
        # Byte images of "all true" / "all false" masks: comparing bytes is cheaper than
        # .all()/.any() on an 11-element array.
        self._true_bytes = bytes([1] * n)
        self._full_mask: np.ndarray | None = None  # see ``write_goals``
        self._false_bytes = bytes(n)
        self._zeros = (0,) * n

    # -- the cycle ------------------------------------------------------------------------

    def cycle(self, now: float, goals_raw: np.ndarray | None = None,
              mask: np.ndarray | None = None) -> CycleReport:
        """Sync write ``goals_raw`` (where ``mask``) then sync read the state, from ``now``."""
        t0 = now if now > self.t else self.t
        if goals_raw is not None:
            self.write_goals(goals_raw, mask, t0)
        return self.read_state(self.t, t_start=t0)

    def write_goals(self, goals_raw: np.ndarray | list[int], mask: np.ndarray | None,
                    now: float) -> None:
        """Sync write Goal Position to the masked servos that are not blocked (``goals_raw``:
        an array, or a list of ints)."""
        if mask is not None:
            if mask is self._full_mask and not mask.flags.writeable:
                mask = None
            elif mask.tobytes() == self._true_bytes:
                if not mask.flags.writeable:
                    self._full_mask = mask  # read-only and all true: known by identity now
                mask = None
        if mask is None and not self._blocked_any:
            ok = None
        else:
            ok = ~self.blocked if mask is None else mask & ~self.blocked
            okb = ok.tobytes()
            if okb == self._false_bytes:
                return
            if okb == self._true_bytes:
                ok = None
        t0 = now if now > self.t else self.t
        self.link.clear_rx()
        gl: list[int] = goals_raw if isinstance(goals_raw, list) else goals_raw.tolist()
        if ok is None:
            vals = self._sw_ids
            vals[1::2] = gl
            try:
                recs = self._sw_pack(*vals)
            except struct.error:  # not int32 values: cast as numpy casts into an int32 field
                gl = np.asarray(goals_raw).astype(np.int32).tolist()
                vals[1::2] = gl
                recs = self._sw_pack(*vals)
            if _HDR3 in recs:  # needs byte stuffing (the fixed head cannot take part in it)
                tx = p.encode(p.BROADCAST_ID, p.Instruction.SYNC_WRITE, self._sw_prefix + recs)
            else:
                tx = self._sw_head + recs + _U16.pack(_CRC(recs, self._sw_head_crc))
            self._pending = tuple(gl)
        else:
            rec = self._rec
            rec["v"] = goals_raw
            gl = rec["v"].tolist()
            tx = p.encode(p.BROADCAST_ID, p.Instruction.SYNC_WRITE,
                          self._sw_prefix + rec[ok].tobytes())
            self._pending = tuple(g if o else q for g, o, q in zip(
                gl, ok.tolist(), self._pending, strict=True))
        self.t = self.link.send(tx, t0)

    def _set_blocked(self, i: int, blocked: bool) -> None:
        self.blocked[i] = blocked
        self._blocked_any = bool(self.blocked.any())

    def read_state(self, now: float, t_start: float | None = None) -> CycleReport:
        """Sync read every servo's state; detect and report faults (same cycle)."""
        t0 = now if now > self.t else self.t
        link = self.link
        link.clear_rx()
        t_tx = link.send(self._sync_read_all, t0)
        deadline = t_tx + self._read_wait
        rx, t_last = link.read_until(deadline)
        errs = self._fast_block(rx)
        if errs is not None:
            self.t = t_last
            ok = self._all_ok
            # The registers straight from the received bytes: read-only strided views of them.
            regs = np.frombuffer(rx, self._packet_dt)
            self._state = (regs["goal"], regs["position"], regs["velocity"])
            self._responding = ok
            self._reads += 1
            goals = self._goals_of(rx)
            if goals != self._pending:
                self._check_goals(goals, None)
            self._pending = self._none
            if errs != self._zeros:
                self._alerts(ok, np.array(errs))
        else:
            ok, errs_a, data = self._slow_block(rx, t_tx)
            self.t = t_last if ok.all() else deadline
            self._missed += ~ok
            self._absorb(ok, data)
            if errs_a.any():
                self._alerts(ok, errs_a)
        start = t0 if t_start is None else t_start
        if self._events:
            events, self._events = tuple(self._events), []
        else:
            events = ()
        goal, present, velocity = self._state
        return CycleReport(start, self.t, self.t - start > self.cycle_s, ok, goal, present,
                           velocity, events)

    def _alerts(self, ok: np.ndarray, errs: np.ndarray) -> None:
        alerts = ok & (errs & p.ALERT_BIT).astype(bool) & ~self.blocked
        for i in np.flatnonzero(alerts).tolist():
            self._hardware_error(i)

    def _wait(self, nbytes: int, npackets: int) -> float:
        return self.return_delay * npackets + self.link.transfer_time(nbytes) + self.margin

    def _fast_block(self, rx: bytes) -> tuple[int, ...] | None:
        """The common case in a few calls: every answer present, in order, unstuffed, valid,
        with no error number (an alert bit may be set). Its ERROR bytes; None if not that
        case."""
        if len(rx) != self._block_size or rx.count(_HDR3) != len(self.ids):
            return None
        split = self._split(rx)
        if split[0::4] != self._heads:
            return None
        errs = split[1::4]
        if errs == self._zeros:
            # Head and ERROR are the fixed bytes whose CRC is precomputed: continue from it.
            crcs = self._crcs(split[2::4])
        elif all(e == p.ALERT_BIT or e == 0 for e in errs):
            crcs = [_CRC(rx[a:b]) for a, b in self._spans]
        else:
            return None  # an error number: the careful path reports it
        if crcs != list(split[3::4]):
            return None
        return errs

    def _slow_block(self, rx: bytes, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = len(self.ids)
        ok = np.zeros(n, dtype=bool)
        errs = np.zeros(n, dtype=np.int64)
        data = np.zeros(n, dtype=STATE_DT)
        parser = p.StreamParser()
        blamed: dict[int, Detected] = {}
        reported: set[int] = set()
        for item in [*parser.feed(rx), *parser.flush()]:
            if isinstance(item, p.ProtocolError):
                if item.servo_id is not None:
                    kind = Detected.CRC_ERROR if isinstance(item, p.CrcError) else \
                        Detected.FRAMING_ERROR
                    blamed.setdefault(item.servo_id, kind)
                continue
            i = self._pos.get(item.servo_id)
            if i is None or ok[i] or not item.is_status:
                continue
            if item.error_number:
                self._event(i, t, Detected.STATUS_ERROR, f"error {item.error_number}")
                reported.add(i)
                continue
            if len(item.params) != STATE_LEN:
                self._event(i, t, Detected.FRAMING_ERROR, f"{len(item.params)} data bytes")
                reported.add(i)
                continue
            ok[i], errs[i] = True, item.error
            data[i] = np.frombuffer(item.params, dtype=STATE_DT)[0]
        for i in np.flatnonzero(~ok).tolist():
            if i not in reported:
                self._event(i, t, blamed.get(self.ids[i], Detected.NO_RESPONSE))
        return ok, errs, data

    def _absorb(self, ok: np.ndarray, data: np.ndarray) -> None:
        """Take the state of the servos that answered (the careful path)."""
        self._responding = ok
        self._reads += 1
        goal, present, velocity = (a.copy() for a in self._state)
        goal[ok] = data["goal"][ok]
        present[ok] = data["position"][ok]
        velocity[ok] = data["velocity"][ok]
        for a in (goal, present, velocity):
            a.flags.writeable = False
        self._state = (goal, present, velocity)
        self._check_goals(tuple(data["goal"].tolist()), ok.tolist())

    def _check_goals(self, goals: tuple[int, ...], ok: list[bool] | None) -> None:
        """GOAL_MISMATCH for each servo read (all if ``ok`` is None) whose goal differs from
        the one written; those read are checked off, the others stay pending."""
        pending = list(self._pending)
        for i, (g, w) in enumerate(zip(goals, self._pending, strict=True)):
            if w is None or (ok is not None and not ok[i]):
                continue
            if g != w:
                self._event(i, self.t, Detected.GOAL_MISMATCH, f"wrote {w}, read {g}")
            pending[i] = None
        self._pending = tuple(pending)

    def _hardware_error(self, i: int) -> None:
        sid = self.ids[i]
        bits = self.read(sid, int(Addr.HARDWARE_ERROR_STATUS), 1, self.t)
        temp = self.read(sid, int(Addr.PRESENT_TEMPERATURE), 1, self.t)
        self._set_blocked(i, True)
        self._hw[i] = bits[0] if bits else -1
        self._hw_out = None
        self._temp[i] = temp[0] if temp else None
        names = "|".join(str(b.name).lower() for b in HwError if bits and bits[0] & b) or "unknown"
        self._event(i, self.t, Detected.HARDWARE_ERROR, f"{names}, {self._temp[i]} °C")

    def _event(self, i: int, t: float, kind: Detected, detail: str = "") -> None:
        ev = BusEvent(t, self.ids[i], kind, detail)
        self._events.append(ev)
        self._faults[kind][i] += 1
        self._last[i] = ev

    # -- single transactions ----------------------------------------------------------------

    def _transact(self, tx: bytes, sid: int, nparams: int, now: float) -> p.Packet | None:
        """Send ``tx`` to one servo and wait for its status (with ``nparams`` data bytes)."""
        t0 = max(now, self.t)
        self.link.clear_rx()
        t_tx = self.link.send(tx, t0)
        deadline = t_tx + self._wait(_STATUS_OVERHEAD + nparams, 1)
        rx, t_last = self.link.read_until(deadline)
        parser = p.StreamParser()
        i = self._pos.get(sid)
        for item in [*parser.feed(rx), *parser.flush()]:
            if isinstance(item, p.Packet) and item.is_status and item.servo_id == sid:
                self.t = t_last
                if item.error_number and i is not None:
                    self._event(i, t_last, Detected.STATUS_ERROR, f"error {item.error_number}")
                return item
            if isinstance(item, p.ProtocolError) and i is not None:
                kind = Detected.CRC_ERROR if isinstance(item, p.CrcError) else \
                    Detected.FRAMING_ERROR
                self._event(i, t_tx, kind, str(item))
        self.t = deadline
        if i is not None:
            self._event(i, deadline, Detected.NO_RESPONSE)
        return None

    def ping(self, sid: int, now: float) -> int | None:
        """Model number of servo ``sid``, or None if it did not answer."""
        st = self._transact(p.ping(sid), sid, 3, now)
        return int.from_bytes(st.params[:2], "little") if st and len(st.params) >= 3 else None

    def read(self, sid: int, address: int, length: int, now: float) -> bytes | None:
        st = self._transact(p.read(sid, address, length), sid, length, now)
        if st is None or st.error_number or len(st.params) != length:
            return None
        return st.params

    def write(self, sid: int, address: int, data: bytes, now: float) -> bool:
        st = self._transact(p.write(sid, address, data), sid, 0, now)
        return st is not None and not st.error_number

    def reboot(self, sid: int, now: float) -> bool:
        """Reboot servo ``sid``; on success its hardware error is cleared and writes unblocked."""
        st = self._transact(p.reboot(sid), sid, 0, now)
        if st is None or st.error_number:
            return False
        i = self._pos[sid]
        self._set_blocked(i, False)
        self._hw[i] = 0
        self._hw_out = None
        return True

    def sync_write(self, address: int, length: int, items: Sequence[tuple[int, bytes]],
                   now: float) -> None:
        self.link.clear_rx()
        self.t = self.link.send(p.sync_write(address, length, items), max(now, self.t))

    def sync_read(self, address: int, length: int, ids: Sequence[int], now: float) -> dict[
            int, bytes]:
        """Data from each servo that answered validly (others are reported as events)."""
        t0 = max(now, self.t)
        self.link.clear_rx()
        t_tx = self.link.send(p.sync_read(address, length, ids), t0)
        deadline = t_tx + self._wait(len(ids) * (_STATUS_OVERHEAD + length), len(ids))
        rx, _ = self.link.read_until(deadline)
        self.t = deadline
        out: dict[int, bytes] = {}
        parser = p.StreamParser()
        for item in [*parser.feed(rx), *parser.flush()]:
            if isinstance(item, p.Packet) and item.is_status and item.servo_id in ids and \
                    not item.error_number and len(item.params) == length:
                out.setdefault(item.servo_id, item.params)
        for sid in ids:
            if sid not in out and sid in self._pos:
                self._event(self._pos[sid], deadline, Detected.NO_RESPONSE)
        return out

    # -- health ----------------------------------------------------------------------------

    def hardware_errors(self) -> np.ndarray:
        """(n,) latched Hardware Error Status per servo (−1: alert seen, bits unreadable).

        Read-only; the same array until an error is latched or cleared (it is read every
        cycle and seldom changes)."""
        out = self._hw_out
        if out is None:
            out = self._hw_out = self._hw.copy()
            out.flags.writeable = False
        return out

    def health(self) -> tuple[ServoHealth, ...]:
        return tuple(
            ServoHealth(
                servo_id=sid,
                responding=bool(self._responding[i]),
                hardware_error=int(self._hw[i]),
                temperature_c=self._temp[i],
                writes_blocked=bool(self.blocked[i]),
                ok_reads=self._reads - int(self._missed[i]),
                faults={k.value: int(v[i]) for k, v in self._faults.items()},
                last_event=self._last[i],
            )
            for i, sid in enumerate(self.ids)
        )
